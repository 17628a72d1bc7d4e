// bvhfit-bench apply [SOURCE.bvh TARGET]...: apply's throughput per core in bone-frames
// per second (cfg lines x frames / CPU second of this thread), composed and classic:
// the planned frame loop alone (cfg/apply.h ApplyPlannedFrame into one reused frame),
// and ApplyCfg (plan + every frame into a TargetMotion). Goal >= 5e6, aim 1e7. Default
// pairs: CMU 01_01 and Daz 02_02 onto RobotExpressive (detached IK feet) and Wizard.
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/apply_frames.h"
#include "tools/app/app_solve.h"
#include "tools/bench/bench.h"

namespace bvhfit::bench {
namespace {

double ThreadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Bone-frames per CPU second of `run` (one pass over the clip), best of repeated
// batches of passes lasting about 0.2 s each, about a second in all.
template <typename Run>
double BoneFramesPerSecond(double bone_frames_per_pass, Run run) {
  double best = 0.0, spent = 0.0;
  while (spent < 1.0) {
    int passes = 0;
    const double start = ThreadCpuSeconds();
    double now = start;
    while (now - start < 0.2) {
      run();
      ++passes;
      now = ThreadCpuSeconds();
    }
    spent += now - start;
    best = std::max(best, passes * bone_frames_per_pass / (now - start));
  }
  return best;
}

}  // namespace

int BenchApply(const Args& args) {
  std::vector<std::pair<std::string, std::string>> pairs;
  const std::string data = SharedDatasetsDir();
  if (args.empty()) {
    for (const char* clip : {"/bvh/assimp_cmu/01_01.bvh", "/bvh/makehuman_cmu/02_02_cmu_daz.bvh"}) {
      for (const char* rig : {"/gltf/quaternius_cc0/RobotExpressive_robot.glb", "/gltf/quaternius_cc0/Wizard.glb"}) {
        pairs.emplace_back(data + clip, data + rig);
      }
    }
  } else if (args.size() % 2 == 0) {
    for (size_t i = 0; i < args.size(); i += 2) pairs.emplace_back(args[i], args[i + 1]);
  } else {
    std::fprintf(stderr, "usage: bvhfit-bench apply [SOURCE.bvh TARGET]...\n");
    return 2;
  }
  std::printf("apply: bone-frames per CPU second of one core (goal >= 5e6, aim 1e7), %s\n", LoadAverage().c_str());
  for (const auto& [source, target] : pairs) {
    app::SolveArgs solve_args;
    solve_args.source = source;
    solve_args.target = target;
    solve_args.source_pose = "auto";
    app::SolvedPair solved;
    if (Status s = app::LoadAndSolve(solve_args, &solved); !s) {
      std::fprintf(stderr, "bvhfit-bench apply: %s\n", s.message().c_str());
      return 2;
    }
    const double bone_frames = static_cast<double>(solved.cfg.lines.size()) * solved.source.num_frames;
    std::printf("  %s onto %s (%lld frames x %zu bones):\n", source.substr(source.find_last_of('/') + 1).c_str(),
                target.substr(target.find_last_of('/') + 1).c_str(), static_cast<long long>(solved.source.num_frames),
                solved.cfg.lines.size());
    for (bool classic : {false, true}) {
      ApplyOptions apply;
      apply.target_from_source_axes = solved.options.target_from_source_axes;
      apply.scale = solved.options.scale;
      apply.classic = classic;
      const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
      ApplyScratch scratch;
      std::vector<Transform> frame(solved.rig.skeleton.size());
      const double loop = BoneFramesPerSecond(bone_frames, [&] {
        for (std::int64_t f = 0; f < solved.source.num_frames; ++f) {
          ApplyPlannedFrame(plan, solved.source, f, &scratch, frame.data());
        }
      });
      TargetMotion motion;
      const double whole = BoneFramesPerSecond(bone_frames, [&] {
        if (!ApplyCfg(solved.source, solved.rig, solved.cfg, apply, &motion).ok()) std::abort();
      });
      // batch's loop: the clip's joint transforms made once (src/bvh_frames.h) for its
      // several passes, so the loop reads them instead of each channel's sine and cosine.
      BvhLocalFrames made;
      MakeBvhLocalFrames(solved.source, &made);
      const double from_made = BoneFramesPerSecond(bone_frames, [&] {
        for (std::int64_t f = 0; f < solved.source.num_frames; ++f) {
          ApplyPlannedFrameFromLocal(plan, solved.source, f, made.Frame(f), &scratch, frame.data());
        }
      });
      const double making = BoneFramesPerSecond(bone_frames, [&] { MakeBvhLocalFrames(solved.source, &made); });
      std::printf("    %-8s frame loop %.3g bone-frames/s (%s), ApplyCfg %.3g; from frames made once %.3g (making "
                  "them %.3g)\n",
                  classic ? "classic" : "composed", loop, loop >= 1e7 ? "aim met" : loop >= 5e6 ? "goal met" : "goal MISSED",
                  whole, from_made, making);
    }
  }
  return 0;
}

}  // namespace bvhfit::bench
