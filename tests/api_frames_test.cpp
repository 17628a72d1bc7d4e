// bvhfit::api::ApplyFrames works through the plan PrepareApply made once (cfg/apply.h
// MakeApplyPlan), as the header promises: it allocates nothing per frame of its own, so a
// clip costs what `apply`'s planned loop costs (it used to make a whole plan for every
// frame: 0.25x the speed of ApplyCfg without the floor, 0.67x with it). Its own binary: it
// counts every allocation.
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "bvhfit/bvhfit.h"
#include "cfg/apply.h"
#include "src/asf.h"
#include "src/bvh_axes.h"
#include "tests/test_util.h"
#include "tools/app/app_apply.h"

#include "tests/allocation_counter.h"  // g_allocations

namespace bvhfit::testing {
namespace {

namespace api = bvhfit::api;

// Allocations of one ApplyFrames call of `count` frames from frame `first`.
long long AllocationsOf(const api::ApplyPlan& plan, std::int64_t first, std::int64_t count) {
  std::vector<double> rotations(static_cast<size_t>(count) * plan.num_nodes() * 4);
  std::vector<double> translations(static_cast<size_t>(count) * plan.num_nodes() * 3);
  const long long before = g_allocations.load();
  const api::Status s = api::ApplyFrames(plan, first, count, rotations.data(), translations.data());
  const long long made = g_allocations.load() - before;
  EXPECT_TRUE(s) << s.message;
  return made;
}

// Allocations of `apply`'s own planned loop (cfg/apply.h) over the same frames.
long long LoopAllocationsOf(const ApplyPlan& plan, const RawBvh& source, std::int64_t first, std::int64_t count) {
  const long long before = g_allocations.load();
  {
    ApplyScratch scratch;
    std::vector<Transform> local(plan.target_rest_local.size());
    for (std::int64_t f = first; f < first + count; ++f) ApplyPlannedFrame(plan, source, f, &scratch, local.data());
  }
  return g_allocations.load() - before;
}

TEST(ApiFrames, NoAllocationPerFrame) {
  const std::string source_path = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  const std::string target_path = SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb");
  if (!FileExists(source_path) || !FileExists(target_path)) GTEST_SKIP() << "needs ../shared/datasets";
  api::Source source;
  api::Rig rig;
  api::Mapping mapping;
  api::Solution solution;
  ASSERT_TRUE(api::LoadSource(source_path, {}, &source));
  ASSERT_TRUE(api::LoadRig(target_path, {}, &rig));
  ASSERT_TRUE(api::Map(source, rig, {}, &mapping));
  ASSERT_TRUE(api::Solve(source, rig, mapping, {}, &solution));
  ASSERT_GT(source.num_frames(), 1000);
  // The default (floor source: the lift and the feet kept above the floor), Torque's
  // plain root, classic, and the options after the rotation retarget.
  api::ApplyOptions plain, classic, planted;
  plain.floor = "none";
  classic.classic = true;
  planted.feet = "plant";
  planted.root_motion = "in-place";
  // The same inputs as `apply` holds them.
  RawBvh bvh;
  ASSERT_TRUE(ReadMotionSource({source_path}, "", &bvh).ok());
  ASSERT_TRUE(ApplySourceUp("auto", &bvh).ok());
  Rig target;
  ASSERT_TRUE(LoadRig(target_path, RigLoadOptions{}, &target).ok());
  Cfg cfg;
  ASSERT_TRUE(ParseCfg(api::CfgText(solution.cfg), "cfg", &cfg).ok());
  for (const api::ApplyOptions& options : {api::ApplyOptions(), plain, classic, planted}) {
    SCOPED_TRACE("floor " + options.floor + (options.classic ? ", classic" : "") + ", feet " + options.feet);
    api::ApplyPlan plan;
    const api::Status s = api::PrepareApply(source, rig, solution.cfg, options, &plan);
    ASSERT_TRUE(s) << s.message;
    app::ApplyArgs args;
    args.source = source_path;
    args.target = target_path;
    args.floor = options.floor;
    args.classic = options.classic;
    args.feet = options.feet;
    args.root_motion = options.root_motion;
    ApplyOptions chosen;
    ASSERT_TRUE(app::ChooseApplyOptions(args, bvh, target, cfg, &chosen).ok());
    const ApplyPlan loop = MakeApplyPlan(bvh, target, cfg, chosen);
    for (std::int64_t first : {std::int64_t{0}, std::int64_t{1500}}) {
      // Beyond the first frame (scratch sizing), the API adds nothing to the loop's own.
      const long long api_per_clip = AllocationsOf(plan, first, 1000) - AllocationsOf(plan, first, 1);
      const long long loop_per_clip = LoopAllocationsOf(loop, bvh, first, 1000) - LoopAllocationsOf(loop, bvh, first, 1);
      EXPECT_EQ(api_per_clip, loop_per_clip) << "from frame " << first;
      // Without the feet kept above the floor (cfg/foot_ground.h), nothing at all per frame.
      if (options.floor == "none" || options.classic) {
        EXPECT_EQ(api_per_clip, 0) << "from frame " << first;
      }
    }
  }
}

}  // namespace
}  // namespace bvhfit::testing
