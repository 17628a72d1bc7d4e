// Each subcommand group registers itself on the CLI11 app. Each Register* lives in its
// own tools/cli/cmd_*.cpp and only wires options to a library call in tools/app/.
// Exit codes for every subcommand: 0 success, 1 a check found problems, 2 bad input.
#pragma once

#include <string>

namespace CLI {
class App;
}

namespace bvhfit::cli {

void RegisterBvhCommands(CLI::App& app);     // info, clean, crop          (cmd_bvh.cpp)
void RegisterApplyCommand(CLI::App& app);    // apply                      (cmd_apply.cpp)
void RegisterMapCommand(CLI::App& app);      // map                        (cmd_map.cpp)
void RegisterSolveCommands(CLI::App& app);   // solve, retarget            (cmd_solve.cpp)
void RegisterCheckBatchCommands(CLI::App& app);  // check, batch           (cmd_check_batch.cpp)
void RegisterRenderCommand(CLI::App& app);   // render                     (cmd_render.cpp)
void RegisterConvertCommand(CLI::App& app);  // convert (ASF/AMC -> BVH)   (cmd_convert.cpp)

// `--feet none|follow|plant` and `--root-motion keep|in-place|extract` (apply, retarget, batch;
// tools/app/app_feet.h)                                                 (cmd_feet.cpp)
void AddFeetOptions(CLI::App* cmd, std::string* feet, std::string* root_motion, std::string* stride);

// Set by subcommand callbacks; main returns it.
int& ExitCode();

}  // namespace bvhfit::cli
