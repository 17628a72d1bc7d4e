// retarget's inputs prepared beside their reads (issue 16): the rig's floor and skinned mesh
// made on the rig's core and handed to the floor, the feet and the measure, the source's legs
// and contacts found on the clip's core and handed to the feet. Each prepared path must give
// what the plain path (everything found where it is used) gives, on real rigs and clips.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "src/skinned_mesh.h"
#include "tests/real_data.h"
#include "tests/solved_pair.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;
namespace data = testing::data;
using testing::SolveWithRetargetDefaults;

constexpr double kTolerance = 1e-9;

const char* const kRigs[] = {data::kRobot, data::kCesium, "gltf/raylib_cc0/girl.glb"};
const char* const kClips[] = {data::kCmu, data::kBandaiWalk};

// retarget's floor and feet for `feet` (none|plant), plain or from prepared inputs.
ApplyOptions FloorAndFeet(const app::SolvedPair& solved, const std::string& feet, const app::RigFloor* rig_floor,
                          const app::SourceFeet* source_feet, std::string* floor_note, std::string* feet_note) {
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  app::FeetSetup setup;
  const Status s = app::ChooseFloorAndFeet("source", false, feet, "keep", "", "out.glb", solved.source, solved.rig,
                                           solved.cfg, &apply, floor_note, &setup, rig_floor, source_feet);
  EXPECT_TRUE(s.ok()) << s.message();
  *feet_note = setup.note;
  return apply;
}

void ExpectSameNumber(double a, double b, const std::string& what) {
  if (std::isnan(a) || std::isnan(b)) {
    EXPECT_EQ(std::isnan(a), std::isnan(b)) << what << ": " << a << " vs " << b;
  } else {
    EXPECT_NEAR(a, b, kTolerance) << what;
  }
}

void ExpectSameMeasure(const BoneMeasureStats& plain, const BoneMeasureStats& fast, const std::string& pair) {
  ASSERT_EQ(plain.bones.size(), fast.bones.size()) << pair;
  EXPECT_EQ(plain.frames, fast.frames) << pair;
  ExpectSameNumber(plain.mean_deg, fast.mean_deg, pair + " mean");
  ExpectSameNumber(plain.p95_deg, fast.p95_deg, pair + " p95");
  ExpectSameNumber(plain.max_deg, fast.max_deg, pair + " max");
  ExpectSameNumber(plain.hips_change_max_deg, fast.hips_change_max_deg, pair + " hips change");
  EXPECT_EQ(plain.hips_change_frames_over_5, fast.hips_change_frames_over_5) << pair;
  for (size_t i = 0; i < plain.bones.size(); ++i) {
    ExpectSameNumber(plain.bones[i].mean_deg, fast.bones[i].mean_deg, pair + " bone mean");
    ExpectSameNumber(plain.bones[i].max_deg, fast.bones[i].max_deg, pair + " bone max");
    EXPECT_EQ(plain.bones[i].worst_frame, fast.bones[i].worst_frame) << pair;
  }
  ExpectSameNumber(plain.floor_min_leg, fast.floor_min_leg, pair + " floor min");
  ExpectSameNumber(plain.floor_mean_leg, fast.floor_mean_leg, pair + " floor mean");
  ExpectSameNumber(plain.floor_any_min_leg, fast.floor_any_min_leg, pair + " whole mesh");
  ExpectSameNumber(plain.source_floor_min_leg, fast.source_floor_min_leg, pair + " source floor");
  EXPECT_EQ(plain.floor_worst_frame, fast.floor_worst_frame) << pair;
  EXPECT_EQ(plain.floor_worst_joint, fast.floor_worst_joint) << pair;
  EXPECT_EQ(plain.floor_any_worst_joint, fast.floor_any_worst_joint) << pair;
  EXPECT_EQ(plain.floor_how, fast.floor_how) << pair;
  EXPECT_EQ(plain.not_measured, fast.not_measured) << pair;
  ASSERT_EQ(plain.feet.size(), fast.feet.size()) << pair;
  for (size_t i = 0; i < plain.feet.size(); ++i) {
    EXPECT_EQ(FormatFootMeasure(plain.feet[i]), FormatFootMeasure(fast.feet[i])) << pair;
  }
}

TEST(RetargetPrepared, TheRigsMeshReadOnceGivesTheMeasureThePlainResults) {
  for (const char* rig : kRigs) {
    for (const char* clip : kClips) {
      const std::string pair = std::string(clip) + " onto " + rig;
      const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(rig));
      const app::RigFloor rig_floor = app::PrepareRigFloor(solved.rig);
      ASSERT_TRUE(rig_floor.mesh) << pair << ": every rig here has a skinned mesh";
      std::string floor_note, feet_note;
      const ApplyOptions apply = FloorAndFeet(solved, "none", nullptr, nullptr, &floor_note, &feet_note);
      const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / 300);  // a test-sized sample
      BoneMeasureStats plain, fast;
      const std::vector<MeasuredPair> pairs = app::MeasuredPairs(solved.mapping);
      ASSERT_TRUE(MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, pairs, solved.report.reference_frame,
                                  step, &plain).ok());
      ASSERT_TRUE(MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, pairs, solved.report.reference_frame,
                                  step, &fast, rig_floor.mesh).ok());
      ASSERT_TRUE(std::isfinite(plain.floor_min_leg)) << pair << ": " << plain.floor_how;
      ExpectSameMeasure(plain, fast, pair);
    }
  }
}

TEST(RetargetPrepared, OnePreparedMeasureServesEveryFloorAsAFreshMeasure) {
  // retarget prepares the measure before the floor is chosen: what it prepares must not
  // depend on the floor, feet or stride, so one preparation measured under two floors gives
  // what a measure made from scratch for each gives.
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(data::kCmu), SharedDataset(data::kRobot));
  const app::RigFloor rig_floor = app::PrepareRigFloor(solved.rig);
  const std::vector<MeasuredPair> pairs = app::MeasuredPairs(solved.mapping);
  const std::int64_t step = 9;
  const std::shared_ptr<const PreparedMeasure> prepared = PrepareMeasure(
      solved.source, solved.rig, solved.options.target_from_source_axes, pairs, solved.report.reference_frame, step,
      rig_floor.mesh);
  ASSERT_TRUE(prepared);
  for (const char* floor : {"source", "none"}) {
    ApplyOptions apply;
    apply.target_from_source_axes = solved.options.target_from_source_axes;
    apply.scale = solved.options.scale;
    ASSERT_TRUE(app::ChooseFloorAndFeet(floor, false, "none", "keep", "", "out.glb", solved.source, solved.rig,
                                        solved.cfg, &apply).ok());
    BoneMeasureStats fresh, reused;
    ASSERT_TRUE(MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, pairs, solved.report.reference_frame,
                                step, &fresh).ok());
    ASSERT_TRUE(MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, *prepared, &reused).ok());
    ExpectSameMeasure(fresh, reused, std::string("--floor ") + floor);
    EXPECT_NE(fresh.floor_how.find(std::string(floor) == "source" ? "the floor --floor source stands the output on"
                                                                   : "vs the rest floor"),
              std::string::npos)
        << fresh.floor_how;
  }
  // Prepared for another C: refused, not measured against the wrong axes.
  ApplyOptions turned;
  turned.target_from_source_axes = Mat3(Eigen::AngleAxisd(0.5, Vec3::UnitY()));
  turned.scale = solved.options.scale;
  BoneMeasureStats stats;
  const Status s = MeasureRetarget(solved.source, solved.rig, solved.cfg, turned, *prepared, &stats);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("another C"), std::string::npos) << s.message();
}

TEST(RetargetPrepared, FloorAndFeetFromPreparedInputsApplyAsThePlainOnes) {
  for (const char* rig : kRigs) {
    for (const char* clip : kClips) {
      for (const char* feet : {"none", "plant"}) {
        const std::string pair = std::string(clip) + " onto " + rig + " --feet " + feet;
        const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(rig));
        const app::RigFloor rig_floor = app::PrepareRigFloor(solved.rig);
        const app::SourceFeet source_feet = app::FindSourceFeet(solved.source);
        ASSERT_TRUE(source_feet.contacts_status.ok()) << pair << ": " << source_feet.contacts_status.message();
        std::string plain_floor, plain_feet, fast_floor, fast_feet;
        const ApplyOptions plain = FloorAndFeet(solved, feet, nullptr, nullptr, &plain_floor, &plain_feet);
        const ApplyOptions fast = FloorAndFeet(solved, feet, &rig_floor, &source_feet, &fast_floor, &fast_feet);
        EXPECT_EQ(plain_floor, fast_floor) << pair;
        EXPECT_EQ(plain_feet, fast_feet) << pair;
        EXPECT_NE(plain_feet.find("stride: feet"), std::string::npos) << pair << ": " << plain_feet;
        EXPECT_LE((plain.root_offset - fast.root_offset).norm(), kTolerance) << pair;
        ExpectSameNumber(plain.floor_height, fast.floor_height, pair + " floor height");
        EXPECT_EQ(static_cast<bool>(plain.feet), static_cast<bool>(fast.feet)) << pair;
        // The poses the writers get: grounding, stride and (plant) the foot plan included.
        std::vector<Transform> a, b;
        double worst = 0;
        for (std::int64_t f = 0; f < solved.source.num_frames; f += 37) {
          ApplyFrame(solved.source, solved.rig, solved.cfg, plain, f, &a);
          ApplyFrame(solved.source, solved.rig, solved.cfg, fast, f, &b);
          ASSERT_EQ(a.size(), b.size());
          for (size_t j = 0; j < a.size(); ++j) {
            worst = std::max({worst, (a[j].translation - b[j].translation).norm(),
                              a[j].rotation.angularDistance(b[j].rotation)});
          }
        }
        EXPECT_LE(worst, kTolerance) << pair;
      }
    }
  }
}

TEST(RetargetPrepared, APreparedSourceWithoutContactsKeepsTheScaledRootWithItsReason) {
  // Source feet that could not be found travel with their reason: --stride feet (retarget's
  // default) then keeps the scaled root and says why, as when FeetFromOptions finds none.
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(data::kCmu), SharedDataset(data::kRobot));
  app::SourceFeet prepared = app::FindSourceFeet(solved.source);
  ASSERT_TRUE(prepared.contacts_status.ok()) << prepared.contacts_status.message();
  prepared.legs.feet.clear();  // as a source with no joint in a foot role
  prepared.contacts_status = app::FindSourceContacts(solved.source, prepared.legs, &prepared.contacts);
  ASSERT_FALSE(prepared.contacts_status.ok());
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  app::FeetSetup setup;
  ASSERT_TRUE(app::ChooseFloorAndFeet("source", false, "none", "keep", "", "out.glb", solved.source, solved.rig,
                                      solved.cfg, &apply, nullptr, &setup, nullptr, &prepared)
                  .ok());
  EXPECT_NE(setup.note.find("stride: scaled (no foot contacts to keep still: " + prepared.contacts_status.message()),
            std::string::npos)
      << setup.note;
  EXPECT_FALSE(static_cast<bool>(apply.after_frame)) << "no stride, no plant, root motion kept: nothing runs after the frame";
}

TEST(RetargetPrepared, PreparedFeetMeasureGivesWhatTheFeetOfPairsGiveUnderFollow) {
  // The measure's feet (cfg/foot_measure.h) prepared from the source and the pairs alone,
  // then measured through one apply plan, against MeasureFeetOfPairs on the options
  // retarget writes with by default (--feet follow, --stride feet: an after_frame hook with a
  // per-thread scratch, so one plan for every frame must still give each frame's own pose),
  // and against the target's slide
  // worked out frame by frame.
  for (const char* clip : kClips) {
    const std::string pair = std::string(clip) + " onto RobotExpressive";
    const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(data::kRobot));
    std::string floor_note, feet_note;
    const ApplyOptions apply = FloorAndFeet(solved, "", nullptr, nullptr, &floor_note, &feet_note);
    ASSERT_NE(feet_note.find("feet: follow"), std::string::npos) << pair << ": " << feet_note;
    std::vector<int> ps, pt;
    std::vector<std::string> roles;
    for (const MeasuredPair& p : app::MeasuredPairs(solved.mapping)) ps.push_back(p.source), pt.push_back(p.target), roles.push_back(p.role);
    const PreparedFeetMeasure prepared = PrepareFeetOfPairs(solved.source, ps, pt, roles);
    ASSERT_TRUE(prepared.why_not.empty()) << pair << ": " << prepared.why_not;
    ASSERT_EQ(prepared.source_paths.size(), 2u) << pair;
    const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
    std::vector<FootMeasure> fast, plain;
    std::string why;
    ASSERT_TRUE(MeasurePreparedFeet(solved.source, solved.rig, plan, apply, prepared, 100, &fast, &why).ok());
    ASSERT_TRUE(MeasureFeetOfPairs(solved.source, solved.rig, solved.cfg, apply, ps, pt, roles, 100, &plain, &why).ok());
    ASSERT_EQ(fast.size(), 2u) << pair;
    ASSERT_EQ(fast.size(), plain.size()) << pair;
    // The target's slide by hand: every frame applied on its own (ApplyFrame makes its plan).
    const TargetFeetFrame frame = TargetFeetFrameFor(solved.rig, prepared.contacts.floor_height, apply);
    const std::int64_t n = solved.source.num_frames, step = (n + 99) / 100;
    for (size_t i = 0; i < fast.size(); ++i) {
      EXPECT_EQ(FormatFootMeasure(fast[i]), FormatFootMeasure(plain[i])) << pair;
      const int foot = prepared.target_legs[i].foot;
      ASSERT_GE(foot, 0) << pair;
      double sum = 0;
      std::int64_t count = 0;
      for (std::int64_t f = 0; f < n; f += step) {
        for (const ContactInterval& c : prepared.contacts.feet[i].planted()) {
          if (f < c.first || f + 1 > c.last) continue;
          std::vector<Transform> local, a, b;
          ApplyFrame(solved.source, solved.rig, solved.cfg, apply, f, &local);
          LocalToWorld(solved.rig.skeleton, local, &a);
          ApplyFrame(solved.source, solved.rig, solved.cfg, apply, f + 1, &local);
          LocalToWorld(solved.rig.skeleton, local, &b);
          const Vec3 up = frame.up.normalized(), move = b[foot].translation - a[foot].translation;
          sum += (move - move.dot(up) * up).norm() / solved.source.frame_time_s / frame.leg_length;
          ++count;
        }
      }
      ASSERT_GT(count, 0) << pair;
      EXPECT_EQ(fast[i].target.slide_frames, count) << pair;
      EXPECT_NEAR(fast[i].target.slide_mean_leg_per_s, sum / static_cast<double>(count), 1e-12) << pair;
    }
  }
}

TEST(RetargetPrepared, PreparedFeetWithoutAFootPairSayWhy) {
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(data::kCmu), SharedDataset(data::kRobot));
  std::vector<int> ps, pt;
  std::vector<std::string> roles;
  for (const MeasuredPair& p : app::MeasuredPairs(solved.mapping)) {
    if (p.role.find("Foot") != std::string::npos) continue;  // as a rig whose feet were not mapped
    ps.push_back(p.source), pt.push_back(p.target), roles.push_back(p.role);
  }
  const PreparedFeetMeasure prepared = PrepareFeetOfPairs(solved.source, ps, pt, roles);
  EXPECT_NE(prepared.why_not.find("no mapped pair has the role of a foot"), std::string::npos) << prepared.why_not;
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
  std::vector<FootMeasure> out(1);
  std::string why;
  ASSERT_TRUE(MeasurePreparedFeet(solved.source, solved.rig, plan, apply, prepared, 0, &out, &why).ok());
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(why, prepared.why_not);
}

}  // namespace
}  // namespace bvhfit

namespace bvhfit {
namespace {

// The report without its timing (solve_ms differs from run to run).
std::string ReportWithoutTime(const std::string& path) {
  std::string text = testing::ReadFile(path);
  const size_t at = text.find("\"solve_ms\"");
  if (at == std::string::npos) return text;
  const size_t end = text.find_first_of(",}", at);
  return text.erase(at, end - at);
}

TEST(RetargetInMemory, AClipAppliedOnceWritesAndMeasuresWhatTheStreamedRetargetDoes) {
  // retarget keeps a clip that fits in memory: its joint transforms made once, the clip
  // applied once (on two threads), the stride and feet made from those frames, the hooks run
  // on them, then the writer and the measure read them. A longer clip is streamed: each of
  // those steps applies the channels itself. Both must write the same bytes and report the
  // same measure, on real clips and rigs, in both output formats and with each foot mode.
  // (Not Wizard: a detached thumb there moves by ~1e-7 of its offset in frames that the
  // streamed .bvh writer's 8 sample frames miss, so its file gives that node no position
  // channels where the kept one, which looks at every frame as batch does, writes them with
  // the same printed numbers.)
  const char* const rigs[] = {data::kRobot, data::kCesium, "gltf/raylib_cc0/girl.glb"};
  const char* const clips[] = {data::kCmu, data::kBandaiWalk, data::kDaz};
  int compared = 0;
  for (const char* rig : rigs) {
    for (const char* clip : clips) {
      // .bvh with the default feet (follow), .glb with plant and none in turn.
      const char* const glb_feet = compared % 4 == 0 ? "plant" : "none";
      for (const auto& [ext, feet] : {std::pair{".bvh", ""}, std::pair{".glb", glb_feet}}) {
        {
          const std::string pair = std::string(clip) + " onto " + rig + " to " + ext + " feet '" + feet + "'";
          testing::TempDir dir;
          std::string out[2], cfg[2], report[2];
          for (int streamed = 0; streamed < 2; ++streamed) {
            app::SolveArgs args;
            args.source = SharedDataset(clip);
            args.target = SharedDataset(rig);
            args.feet = feet;
            const std::string stem = dir.File(streamed ? "streamed" : "kept");
            args.output = stem + ext;
            args.report = stem + ".json";
            if (streamed) args.keep_frames_max_bytes = 0;
            const Status s = app::Retarget(args);
            ASSERT_TRUE(s.ok()) << pair << ": " << s.message();
            out[streamed] = testing::ReadFile(args.output);
            cfg[streamed] = testing::ReadFile(stem + ".cfg");
            report[streamed] = ReportWithoutTime(args.report);
          }
          ASSERT_GT(out[0].size(), 1000u) << pair;
          EXPECT_TRUE(out[0] == out[1]) << pair << ": the kept clip's output differs from the streamed one's";
          EXPECT_EQ(cfg[0], cfg[1]) << pair;
          EXPECT_EQ(report[0], report[1]) << pair << ": the measure differs";
          ++compared;
        }
      }
    }
  }
  EXPECT_EQ(compared, 3 * 3 * 2);
}

}  // namespace
}  // namespace bvhfit
