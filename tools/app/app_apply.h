// `bvhfit apply SOURCE.bvh TARGET --cfg FILE -o OUT.{bvh,gltf,glb}` as a function: the
// CLI only parses options (tools/cli/cmd_apply.cpp).
#pragma once

#include <string>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "src/bvh_frames.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "src/status.h"
#include "tools/app/app_feet.h"

namespace bvhfit::app {

struct RigFloor;  // tools/app/app.h

struct ApplyArgs {
  std::string source;          // .bvh, or .amc (CMU ASF/AMC, src/asf.h)
  std::string asf;             // --asf SKELETON.asf for an .amc source (else found beside it)
  std::string target;          // .bvh, .gltf, .glb
  std::string cfg;             // empty: Torque's lookup (<motion>.cfg, else default.cfg)
  std::string output;          // .bvh, .gltf, .glb
  // "y", "z", "auto"; empty: the C recorded in a bvhfit cfg's comment line, else auto.
  std::string target_up;
  // "S" or "auto"; empty: the scale recorded in a bvhfit cfg's comment line, else auto.
  std::string scale;
  std::string source_up = "auto";  // y | z | auto (src/bvh_axes.h ApplySourceUp)
  std::string floor = "source";    // source | none (tools/app/app.h FloorFromOption)
  bool classic = false;        // Torque exactly: skipped source bones are not composed
  std::string feet;                   // none | follow | plant; empty: follow, none with --classic (app_feet.h)
  std::string root_motion = "keep";   // keep | in-place | extract (cfg/root_motion.h)
  std::string stride;                 // feet | scaled; empty: feet, scaled with --classic (cfg/root_path.h)
  RigLoadOptions rig;          // --rest, --skin
  bool cyclic = false;         // .dsq output: Torque's Cyclic flag
  bool blend = false;          // .dsq output: Torque's Blend flag
  std::string animation;       // the animation's name; empty: the source file's stem
  std::string torque = "t3d";  // .dsq output: tge | t3d (tools/app/app.h CheckTorqueEngine)
};

// .bvh, .gltf, .glb, .dsq, or an Assimp output (.dae, .fbx); else an error naming `output`.
Status CheckApplyOutputFormat(const std::string& output);

// The apply options of `args` for loaded inputs: C and scale (from the cfg's comment line
// when `args` leaves them empty and the cfg records them), classic, the floor offset, and
// `--feet` / `--root-motion` (what they did in `feet`, optional).
// Each note (optional) says what was chosen and why. `written` (optional): as for
// ChooseFloorAndFeet, every frame as written.
Status ChooseApplyOptions(const ApplyArgs& args, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                          ApplyOptions* options, std::string* up_note = nullptr, std::string* scale_note = nullptr,
                          std::string* floor_note = nullptr, FeetSetup* feet = nullptr,
                          TargetMotion* written = nullptr);

// What every apply chooses once C and scale are set (apply, retarget, bvhfit::api): classic,
// the floor (app.h FloorFromOption), then --feet and --root-motion (app_feet.h
// FeetFromOptions, with --stride's root path; `out_path` decides what extract may do). An
// option that acts after the rotation retarget belongs here, so that apply, retarget and the
// API all get it. `rig_floor` (app.h PrepareRigFloor) and `source_feet` (app_feet.h
// FindSourceFeet), optional: made beforehand by a caller; the results are the same.
// `written` (optional): filled with every frame as the chosen options apply it, hooks run
// (ApplyCfg(source, rig, cfg, *options) after the call), made by applying the clip once:
// the stride and the feet are made from those frames, which a caller then writes and
// measures instead of applying the clip again. The cfg must fit both (ValidateCfg).
// `frames` (optional): MakeBvhLocalFrames(source), read instead of its channels.
Status ChooseFloorAndFeet(const std::string& floor, bool classic, const std::string& feet,
                          const std::string& root_motion, const std::string& stride, const std::string& out_path,
                          const RawBvh& source,
                          const Rig& rig, const Cfg& cfg, ApplyOptions* options, std::string* floor_note = nullptr,
                          FeetSetup* feet_setup = nullptr, const RigFloor* rig_floor = nullptr,
                          const SourceFeet* source_feet = nullptr, TargetMotion* written = nullptr,
                          const BvhLocalFrames* frames = nullptr);

// An Assimp output (.dae, .fbx) needs an Assimp rig, a glTF output a glTF rig; else an
// error naming `output` and `target_path`.
Status CheckOutputSuitsRig(const std::string& output, const std::string& target_path, const Rig& rig);

// What WriteApplied chose, for the summary.
struct AppliedOutput {
  ApplyOptions options;
  std::string up_note, scale_note, floor_note;
  std::string animation;
  FeetSetup feet;
};
// Everything `apply` checks and chooses before it writes (WriteApplied, and
// bvhfit::api::PrepareApply for frames without a file): a source with frames, the cfg
// against both skeletons (errors name `cfg_name`), then ChooseApplyOptions.
// `written` (optional): as for ChooseFloorAndFeet.
Status PrepareApplied(const ApplyArgs& args, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                      const std::string& cfg_name, AppliedOutput* out, TargetMotion* written = nullptr);
// The half of `apply` after the inputs are loaded (`source` already turned Y-up): checks
// the output (format; not one of the rig's files; CheckOutputSuitsRig), then PrepareApplied
// (the cfg, errors naming `cfg_name`, and the options), and writes args.output.
Status WriteApplied(const ApplyArgs& args, const RawBvh& source, const Rig& rig, const Cfg& cfg,
                    const std::string& cfg_name, AppliedOutput* out);

// Prints a summary (C, scale and why; frames; output) to stdout, warnings and errors to
// stderr. Returns kExitOk, or kExitBadInput with no output file written.
int RunApply(const ApplyArgs& args);

}  // namespace bvhfit::app
