// The per-clip pipeline of `batch` (tools/app/batch.h): what is made once and shared
// (ClipPlan per hierarchy, cfg and target; the rig's floor inputs) must give the outputs a
// clip gets on its own, byte for byte, and the report's bone measure must be the one
// measure's (cfg/bone_measure.h MeasureRetarget) mean and max, bit for bit.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "cfg/apply_frames.h"
#include "cfg/bone_measure.h"
#include "src/bvh.h"
#include "src/bvh_axes.h"
#include "src/bvh_frames.h"
#include "src/contacts.h"
#include "src/rig.h"
#include "tests/test_util.h"
#include "tests/real_data.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"
#include "tools/app/batch.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"

namespace bvhfit {
namespace {
namespace fs = std::filesystem;
using ::bvhfit::testing::ReadFile;
using ::bvhfit::testing::SharedDataset;
using ::bvhfit::testing::TempDir;

using ::bvhfit::testing::data::kRobot;

// Clips that share hierarchies but not motions (Bandai's dash, run and walk; two Biovision
// files), so shared plans meet clips with other floors, reference frames and lengths, plus
// one file copied under a second name.
std::string SharedSkeletonClips(const TempDir& dir) {
  const fs::path clips = dir.File("clips");
  fs::create_directories(clips / "sub");
  for (const char* clip : {"bvh/bandai_namco/dataset-1_dash_normal_001.bvh", "bvh/bandai_namco/dataset-1_run_normal_001.bvh",
                           "bvh/bandai_namco/dataset-1_walk_normal_002.bvh", "bvh/biovision_classic/debug.bvh",
                           "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"}) {
    fs::copy_file(SharedDataset(clip), clips / fs::path(clip).filename());
  }
  fs::copy_file(SharedDataset("bvh/bandai_namco/dataset-1_run_normal_001.bvh"), clips / "sub" / "run_copy.bvh");
  return clips.string();
}

app::BatchReport RunOnRobot(const std::string& clips, const std::string& out, const std::string& format, bool share,
                     const std::string& root_motion = "keep") {
  app::BatchOptions options;
  options.inputs = {clips};
  options.targets = {SharedDataset(kRobot)};
  options.output_dir = out;
  options.format = format;
  options.root_motion = root_motion;
  options.share_clip_plans = share;
  options.driver.jobs = 2;
  options.driver.progress = app::ProgressStyle::kQuiet;
  app::BatchReport report;
  const Status status = app::RunBatch(options, &report);
  EXPECT_TRUE(status.ok()) << status.message();
  return report;
}

// A shared clip read as the CLI reads it (--source-up auto) and solved onto `rig`: the
// cfg and the axis change both pipeline tests start from.
void ReadAndSolve(const char* clip, const Rig& rig, RawBvh* source, Cfg* cfg, Mat3* target_from_source_axes) {
  ASSERT_TRUE(ReadBvhFile(SharedDataset(clip), BvhReadOptions{}, source).ok());
  ASSERT_TRUE(ApplySourceUp("auto", source).ok());
  Mapping mapping;
  ASSERT_TRUE(MapSkeletons(BvhSkeleton(*source), rig.skeleton, MapOptions{}, &mapping).ok());
  SolveOptions solve;
  ASSERT_TRUE(app::TargetAxesFromOption("auto", rig, &solve.target_from_source_axes).ok());
  SolveReport solved;
  ASSERT_TRUE(SolveCfg(*source, rig, mapping, solve, cfg, &solved).ok());
  *target_from_source_axes = solve.target_from_source_axes;
}

TEST(BatchClipPlans, SharedPlansWriteTheBytesEachClipGetsOnItsOwn) {
  TempDir dir;
  const std::string clips = SharedSkeletonClips(dir);
  for (const char* format : {"bvh", "glb"}) {
    SCOPED_TRACE(format);
    const std::string shared_out = dir.File(std::string("shared_") + format);
    const std::string own_out = dir.File(std::string("own_") + format);
    const app::BatchReport shared = RunOnRobot(clips, shared_out, format, true);
    const app::BatchReport own = RunOnRobot(clips, own_out, format, false);
    ASSERT_EQ(shared.clips.size(), 6u);
    ASSERT_EQ(own.clips.size(), shared.clips.size());
    // Five hierarchies among six clips (the copy and Bandai's three share theirs; the two
    // Biovision-style files differ): the cache is used; without it nothing is shared.
    EXPECT_LT(shared.clip_plans, static_cast<int>(shared.clips.size()));
    EXPECT_EQ(own.clip_plans, 0);
    for (size_t i = 0; i < shared.clips.size(); ++i) {
      const app::ClipReport& a = shared.clips[i];
      const app::ClipReport& b = own.clips[i];
      SCOPED_TRACE(a.input);
      ASSERT_EQ(a.status, "ok") << a.error;
      ASSERT_EQ(b.status, "ok") << b.error;
      EXPECT_EQ(a.output, b.output);
      EXPECT_EQ(a.frames, b.frames);
      EXPECT_EQ(a.bones, b.bones);
      EXPECT_EQ(a.cfg_hash, b.cfg_hash);
      // Bit for bit, not within a tolerance (NaN would fail both; every clip here measures).
      EXPECT_EQ(a.limb_error_mean_deg, b.limb_error_mean_deg);
      EXPECT_EQ(a.limb_error_max_deg, b.limb_error_max_deg);
      const std::string bytes = ReadFile(shared_out + "/" + a.output);
      EXPECT_GT(bytes.size(), 1000u);
      EXPECT_TRUE(bytes == ReadFile(own_out + "/" + b.output)) << "outputs differ: " << a.output;
    }
  }
}

TEST(ClipHierarchyBytes, EqualForCopiesAndDifferentForAnyOffset) {
  RawBvh a, b;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/bandai_namco/dataset-1_dash_normal_001.bvh"), BvhReadOptions{}, &a).ok());
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh"), BvhReadOptions{}, &b).ok());
  EXPECT_EQ(app::ClipHierarchyBytes(a), app::ClipHierarchyBytes(b));  // one skeleton, two motions
  RawBvh moved = b;
  moved.joints[3].offset.x() += 1e-9;  // below SkeletonKey's 1e-3 rounding: the same solved cfg, not the same plan
  EXPECT_NE(app::ClipHierarchyBytes(a), app::ClipHierarchyBytes(moved));
  RawBvh renamed = b;
  renamed.joints[2].name += "X";
  EXPECT_NE(app::ClipHierarchyBytes(a), app::ClipHierarchyBytes(renamed));
}

// The report's measure against MeasureRetarget on the same clip, cfg and options, the way
// `retarget` measures (FloorFromOption and FeetFromOptions filled): equal to the last bit.
// 01_01 has 2752 frames, so the measure samples every third frame; the in-place root motion
// sets ApplyOptions::after_frame (the measure then applies its frames again).
TEST(MeasureClipMotion, IsMeasureRetargetsMeanAndMaxBitForBit) {
  struct Case {
    const char* clip;
    const char* root_motion;
  };
  for (const Case& k : {Case{"bvh/assimp_cmu/01_01.bvh", "keep"}, Case{"bvh/bandai_namco/dataset-1_walk_normal_002.bvh", "in-place"}}) {
    SCOPED_TRACE(k.clip);
    TempDir dir;
    fs::create_directories(dir.File("in"));
    const std::string clip_path = dir.File("in/clip.bvh");
    fs::copy_file(SharedDataset(k.clip), clip_path);
    // Solved once, then given as the clip's own cfg, so that both sides read the same text
    // (a solved cfg is used as solved, before its numbers are printed).
    const app::BatchReport solved = RunOnRobot(dir.File("in"), dir.File("solved"), "bvh", true, k.root_motion);
    ASSERT_EQ(solved.clips.size(), 1u);
    ASSERT_EQ(solved.clips[0].status, "ok") << solved.clips[0].error;
    fs::copy_file(dir.File("solved/" + solved.clips[0].cfg), dir.File("in/clip.cfg"));
    const app::BatchReport report = RunOnRobot(dir.File("in"), dir.File("out"), "bvh", true, k.root_motion);
    ASSERT_EQ(report.clips.size(), 1u);
    const app::ClipReport& c = report.clips[0];
    ASSERT_EQ(c.status, "ok") << c.error;
    ASSERT_EQ(c.cfg_source, "clip");

    RawBvh source;
    ASSERT_TRUE(ReadBvhFile(clip_path, BvhReadOptions{}, &source).ok());
    ASSERT_TRUE(ApplySourceUp("auto", &source).ok());
    Rig rig;
    ASSERT_TRUE(LoadRig(SharedDataset(kRobot), RigLoadOptions{}, &rig).ok());
    Cfg cfg;
    ASSERT_TRUE(ParseCfg(ReadFile(dir.File("in/clip.cfg")), c.cfg, &cfg).ok());
    ApplyOptions apply;
    ASSERT_TRUE(app::TargetAxesFromOption("auto", rig, &apply.target_from_source_axes).ok());
    ASSERT_TRUE(app::ScaleFromOption("auto", source, rig, &apply.scale).ok());
    ASSERT_TRUE(app::FloorFromOption("source", source, rig, cfg, &apply).ok());
    app::FeetSetup feet;
    // The default --feet (follow), as batch's options leave it.
    ASSERT_TRUE(app::FeetFromOptions("", k.root_motion, false, "x.bvh", source, rig, cfg, &apply, &feet).ok());
    // The apply the output was made with ran first (after_frame may keep state), as in batch.
    TargetMotion motion;
    ASSERT_TRUE(ApplyCfg(source, rig, cfg, apply, &motion).ok());
    Mapping mapping;
    std::int64_t reference = -1;
    std::string why;
    if (MapSkeletons(BvhSkeleton(source), rig.skeleton, MapOptions{}, &mapping).ok()) {
      reference = ChooseReferenceFrame(source, mapping, &why);
    }
    const std::int64_t step = std::max<std::int64_t>(1, (source.num_frames + 999) / 1000);
    BoneMeasureStats stats;
    ASSERT_TRUE(MeasureRetarget(source, rig, cfg, apply, app::MeasuredPairsForCfg(BvhSkeleton(source), rig.skeleton, cfg),
                                reference, step, &stats)
                    .ok());
    ASSERT_TRUE(std::isfinite(stats.mean_deg));
    EXPECT_EQ(c.limb_error_mean_deg, stats.mean_deg);
    EXPECT_EQ(c.limb_error_max_deg, stats.max_deg);
  }
}

// PrepareRigFloor made once gives FloorFromOption's own result: the same lift, floor and
// grounded feet (compared through the frames they produce).
TEST(PrepareRigFloor, FloorFromOptionGivesTheSameWithAndWithoutIt) {
  Rig rig;
  ASSERT_TRUE(LoadRig(SharedDataset(kRobot), RigLoadOptions{}, &rig).ok());
  const app::RigFloor prepared = app::PrepareRigFloor(rig);
  ASSERT_TRUE(prepared.mesh != nullptr);
  for (const char* clip : {"bvh/bandai_namco/dataset-1_walk_normal_002.bvh", "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"}) {
    SCOPED_TRACE(clip);
    RawBvh source;
    Cfg cfg;
    Mat3 axes;
    ASSERT_NO_FATAL_FAILURE(ReadAndSolve(clip, rig, &source, &cfg, &axes));
    ApplyOptions own, shared;
    own.target_from_source_axes = shared.target_from_source_axes = axes;
    ASSERT_TRUE(app::ScaleFromOption("auto", source, rig, &own.scale).ok());
    shared.scale = own.scale;
    std::string own_note, shared_note;
    ASSERT_TRUE(app::FloorFromOption("source", source, rig, cfg, &own, &own_note).ok());
    ASSERT_TRUE(app::FloorFromOption("source", source, rig, cfg, &shared, &shared_note, &prepared).ok());
    EXPECT_EQ(own_note, shared_note);
    EXPECT_TRUE(own.root_offset == shared.root_offset);
    EXPECT_EQ(own.floor_height, shared.floor_height);
    // With the hierarchy's FloorPlan too (batch's ClipPlan): the same note, lift and floor.
    const app::FloorPlan plan = app::PrepareFloorPlan(source, rig, cfg);
    EXPECT_TRUE(plan.mapped);
    EXPECT_FALSE(plan.driven_feet.empty());
    ApplyOptions planned = shared;
    std::string planned_note;
    ASSERT_TRUE(app::FloorFromOption("source", source, rig, cfg, &planned, &planned_note, &prepared, &plan).ok());
    EXPECT_EQ(own_note, planned_note);
    EXPECT_TRUE(own.root_offset == planned.root_offset);
    EXPECT_EQ(own.floor_height, planned.floor_height);
    ASSERT_TRUE(planned.feet != nullptr);
    {
      TargetMotion a, c;
      ASSERT_TRUE(ApplyCfg(source, rig, cfg, own, &a).ok());
      ASSERT_TRUE(ApplyCfg(source, rig, cfg, planned, &c).ok());
      ASSERT_EQ(a.local.size(), c.local.size());
      for (size_t i = 0; i < a.local.size(); ++i) {
        ASSERT_TRUE(a.local[i].rotation.coeffs() == c.local[i].rotation.coeffs()) << i;
        ASSERT_TRUE(a.local[i].translation == c.local[i].translation) << i;
      }
    }
    ASSERT_TRUE(own.feet != nullptr);
    ASSERT_TRUE(shared.feet != nullptr);
    TargetMotion a, b;
    ASSERT_TRUE(ApplyCfg(source, rig, cfg, own, &a).ok());
    ASSERT_TRUE(ApplyCfg(source, rig, cfg, shared, &b).ok());
    ASSERT_EQ(a.local.size(), b.local.size());
    for (size_t i = 0; i < a.local.size(); ++i) {
      ASSERT_TRUE(a.local[i].rotation.coeffs() == b.local[i].rotation.coeffs()) << i;
      ASSERT_TRUE(a.local[i].translation == b.local[i].translation) << i;
    }
  }
}

// The batch's fast path of the feet: the root path and the foot plan made from frames the
// caller applied already (FeetFromOptions's `uncorrected`), and the output made by running
// the hooks on those frames, against FeetFromOptions and ApplyCfg applying the clip
// themselves: the same notes, root path and output to the last bit, for follow (the
// default) and plant, with and without in-place root motion, on real clips and two rigs.
// The source's contacts keep their ankle paths (FootContacts::ankle_path), the ones
// FootPointPaths gives.
TEST(FeetFromOptions, FramesAppliedBeforehandGiveTheSameHooksAndOutput) {
  for (const char* rig_file : {kRobot, ::bvhfit::testing::data::kCesium}) {
    Rig rig;
    ASSERT_TRUE(LoadRig(SharedDataset(rig_file), RigLoadOptions{}, &rig).ok());
    const app::RigFloor rig_floor = app::PrepareRigFloor(rig);
    for (const char* clip : {"bvh/assimp_cmu/01_01.bvh", "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh",
                             "bvh/bandai_namco/dataset-1_walk_normal_002.bvh"}) {
      SCOPED_TRACE(std::string(rig_file) + " " + clip);
      RawBvh source;
      Cfg cfg;
      Mat3 axes;
      ASSERT_NO_FATAL_FAILURE(ReadAndSolve(clip, rig, &source, &cfg, &axes));
      ApplyOptions base;
      base.target_from_source_axes = axes;
      ASSERT_TRUE(app::ScaleFromOption("auto", source, rig, &base.scale).ok());
      ASSERT_TRUE(app::FloorFromOption("source", source, rig, cfg, &base, nullptr, &rig_floor).ok());
      TargetMotion uncorrected;
      ASSERT_TRUE(ApplyCfg(source, rig, cfg, base, &uncorrected).ok());

      const app::SourceFeet feet = app::FindSourceFeet(source);
      ASSERT_TRUE(feet.contacts_status.ok()) << feet.contacts_status.message();
      const std::vector<std::vector<std::vector<Vec3>>> paths = [&]() {
        std::vector<SourceFoot> points;
        for (const FootContacts& c : feet.contacts.feet) points.push_back(c.foot);
        return FootPointPaths(source, points);
      }();
      ASSERT_EQ(paths.size(), feet.contacts.feet.size());
      for (size_t i = 0; i < paths.size(); ++i) {
        EXPECT_TRUE(feet.contacts.feet[i].ankle_path == paths[i][0]) << "foot " << i;
      }

      // The clip's frames made once (src/bvh_frames.h): contacts, apply, world poses and
      // the turning joints read from them are the ones read from the channels.
      BvhLocalFrames frames;
      MakeBvhLocalFrames(source, &frames);
      ASSERT_TRUE(frames.Fits(source));
      const app::SourceFeet from_frames = app::FindSourceFeet(source, &frames);
      ASSERT_EQ(from_frames.contacts.feet.size(), feet.contacts.feet.size());
      EXPECT_EQ(from_frames.contacts.floor_height, feet.contacts.floor_height);
      for (size_t i = 0; i < feet.contacts.feet.size(); ++i) {
        EXPECT_TRUE(from_frames.contacts.feet[i].ankle_path == feet.contacts.feet[i].ankle_path) << "foot " << i;
      }
      EXPECT_EQ(app::FormatContacts(from_frames.contacts), app::FormatContacts(feet.contacts));
      EXPECT_TRUE(SourceJointsThatTurn(source, &frames) == SourceJointsThatTurn(source));
      {
        const ApplyPlan plan = MakeApplyPlan(source, rig, cfg, base);
        ApplyScratch scratch;
        std::vector<Transform> world_a, world_b, from_local(rig.skeleton.size());
        for (std::int64_t f = 0; f < source.num_frames; f += 7) {
          ApplyPlannedFrameFromLocal(plan, source, f, frames.Frame(f), &scratch, from_local.data());
          for (int n = 0; n < rig.skeleton.size(); ++n) {
            ASSERT_TRUE(from_local[n].rotation.coeffs() == uncorrected.Frame(f)[n].rotation.coeffs()) << f << " " << n;
            ASSERT_TRUE(from_local[n].translation == uncorrected.Frame(f)[n].translation) << f << " " << n;
          }
          BvhFrameWorld(source, f, &world_a);
          BvhFrameWorldFrom(source, frames, f, &world_b);
          ASSERT_EQ(world_a.size(), world_b.size());
          for (size_t j = 0; j < world_a.size(); ++j) {
            ASSERT_TRUE(world_a[j].rotation.coeffs() == world_b[j].rotation.coeffs()) << f << " " << j;
            ASSERT_TRUE(world_a[j].translation == world_b[j].translation) << f << " " << j;
          }
        }
      }

      for (const char* feet_mode : {"", "plant"}) {
        for (const char* root_motion : {"keep", "in-place"}) {
          SCOPED_TRACE(std::string("--feet '") + feet_mode + "' --root-motion " + root_motion);
          ApplyOptions plain = base, fast = base;
          app::FeetSetup a, b;
          ASSERT_TRUE(app::FeetFromOptions(feet_mode, root_motion, false, "x.bvh", source, rig, cfg, &plain, &a).ok());
          ASSERT_TRUE(
              app::FeetFromOptions(feet_mode, root_motion, false, "x.bvh", source, rig, cfg, &fast, &b, "", nullptr,
                                   &uncorrected)
                  .ok());
          EXPECT_EQ(a.note, b.note);
          ASSERT_EQ(a.stride != nullptr, b.stride != nullptr);
          ASSERT_TRUE(a.stride != nullptr);  // every clip here plants its feet
          EXPECT_TRUE(a.stride->offset_world == b.stride->offset_world);
          ASSERT_TRUE(a.plan != nullptr);
          ASSERT_TRUE(b.plan != nullptr);
          ASSERT_EQ(a.plan->legs.size(), b.plan->legs.size());
          for (size_t l = 0; l < a.plan->legs.size(); ++l) {
            EXPECT_TRUE(a.plan->legs[l].plant_world == b.plan->legs[l].plant_world) << "leg " << l;
            EXPECT_TRUE(a.plan->legs[l].start_correction == b.plan->legs[l].start_correction) << "leg " << l;
            EXPECT_TRUE(a.plan->legs[l].end_correction == b.plan->legs[l].end_correction) << "leg " << l;
          }
          ASSERT_TRUE(plain.after_frame != nullptr);
          ASSERT_TRUE(fast.after_frame != nullptr);
          TargetMotion expected;
          ASSERT_TRUE(ApplyCfg(source, rig, cfg, plain, &expected).ok());
          ASSERT_EQ(expected.local.size(), uncorrected.local.size());
          std::vector<Transform> frame;
          for (std::int64_t f = 0; f < expected.num_frames; ++f) {
            frame.assign(uncorrected.Frame(f), uncorrected.Frame(f) + uncorrected.num_nodes);
            fast.after_frame(f, &frame);
            for (int n = 0; n < expected.num_nodes; ++n) {
              const Transform& e = expected.Frame(f)[n];
              ASSERT_TRUE(e.rotation.coeffs() == frame[n].rotation.coeffs()) << "frame " << f << " node " << n;
              ASSERT_TRUE(e.translation == frame[n].translation) << "frame " << f << " node " << n;
            }
          }
        }
      }
    }
  }
}

}  // namespace
}  // namespace bvhfit
