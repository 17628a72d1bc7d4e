// The body lift of `--floor source` (cfg/foot_ground.h GroundFeet): the root height is
// corrected once from the two rest poses, which holds only while the legs keep their rest
// shape. Knees bent in a clip's stance or a kneel put a target whose leg proportions (and
// skin below the knee) differ from the source's under the floor while the source's knee or
// toes touch its floor; such frames lift the whole body by the shortfall, and only those.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "cfg/foot_ground.h"
#include "src/rig_measure.h"
#include "src/skinned_mesh.h"
#include "tests/real_data.h"
#include "tests/solved_pair.h"
#include "tests/test_util.h"
#include "tools/app/app.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;
using testing::SolveWithRetargetDefaults;
using testing::SourcePath;
namespace data = testing::data;

constexpr const char* kBoxing = "bvh/assimp_boxing/Boxing_Toes.bvh";
constexpr const char* kGirl = "gltf/raylib_cc0/girl.glb";

ApplyOptions Grounded(const app::SolvedPair& solved) {
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  const Status s = app::FloorFromOption("source", solved.source, solved.rig, solved.cfg, &apply);
  EXPECT_TRUE(s.ok()) << s.message();
  return apply;
}

// The same grounding without the body lift (what `--floor source` did before it).
ApplyOptions WithoutLift(const ApplyOptions& grounded) {
  ApplyOptions out = grounded;
  if (grounded.feet) {
    auto feet = std::make_shared<FootGround>(*grounded.feet);
    feet->lifted.clear();
    out.feet = feet;
  }
  return out;
}

BoneMeasureStats Measure(const app::SolvedPair& solved, const ApplyOptions& apply, std::int64_t step) {
  BoneMeasureStats stats;
  const Status s = MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, app::MeasuredPairs(solved.mapping),
                                   solved.report.reference_frame, step, &stats);
  EXPECT_TRUE(s.ok()) << s.message();
  return stats;
}

std::vector<Transform> World(const app::SolvedPair& solved, const ApplyOptions& apply, std::int64_t f) {
  std::vector<Transform> local, world;
  ApplyFrame(solved.source, solved.rig, solved.cfg, apply, f, &local);
  LocalToWorld(solved.rig.skeleton, local, &world);
  return world;
}

TEST(FloorLift, KneelingBoxerOntoGirlStandsOnTheFloorNotInIt) {
  // assimp's boxing clip kneels (knee and toes on its floor, frames 2700-2800): the girl's
  // legs went 0.30 leg lengths under her rest floor in three.js.
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(kBoxing), SharedDataset(kGirl));
  const ApplyOptions grounded = Grounded(solved);
  ASSERT_NE(grounded.feet, nullptr);
  ASSERT_FALSE(grounded.feet->lifted.empty()) << "the body lift is set up";
  const ApplyOptions unlifted = WithoutLift(grounded);
  const BoneMeasureStats before = Measure(solved, unlifted, 3);
  const BoneMeasureStats after = Measure(solved, grounded, 3);
  std::printf("  boxing -> girl: lowest leg vertex %.3f without the lift (%s, frame %lld), %.3f with (mean %.3f -> "
              "%.3f); source's own %.3f\n",
              before.floor_min_leg, before.floor_worst_joint.c_str(), static_cast<long long>(before.floor_worst_frame),
              after.floor_min_leg, before.floor_mean_leg, after.floor_mean_leg, after.source_floor_min_leg);
  EXPECT_LT(before.floor_min_leg, -0.2);  // the cause, measured
  EXPECT_GE(after.floor_min_leg, -0.07);  // issue 13's goal
  // The lift moves positions only: every direction the measure judges stays.
  EXPECT_NEAR(after.mean_deg, before.mean_deg, 1e-6);
  EXPECT_NEAR(after.max_deg, before.max_deg, 1e-6);
}

// Per frame: a frame whose legs stand above the allowed height is given back bit for bit
// (airborne frames stay airborne, standing ones keep their heights); a lifted frame is
// lifted straight up, every node by the same amount, exactly onto the allowed height and
// no higher.
TEST(FloorLift, OnlyFramesBelowTheFloorMoveAndOnlyOntoIt) {
  for (const char* clip : {kBoxing, data::kCmu}) {
    SCOPED_TRACE(clip);
    const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(kGirl));
    const ApplyOptions grounded = Grounded(solved);
    ASSERT_NE(grounded.feet, nullptr);
    const ApplyOptions unlifted = WithoutLift(grounded);
    const FootGround& g = *grounded.feet;
    SkinnedMesh mesh;
    ASSERT_TRUE(LoadSkinnedMesh(solved.rig, &mesh).ok());
    int kept = 0, lifted = 0;
    const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / 300);
    for (std::int64_t f = 0; f < solved.source.num_frames; f += step) {
      const std::vector<Transform> a = World(solved, unlifted, f), b = World(solved, grounded, f);
      // The reference that skins every leg vertex, independent of the prepared search (float
      // vertices: heights within 1e-6).
      const double low_a = LowestSkinnedHeight(mesh, a, g.up, nullptr, nullptr, &g.leg_vertices);
      const double low_b = LowestSkinnedHeight(mesh, b, g.up, nullptr, nullptr, &g.leg_vertices);
      if (low_a >= g.lowest_allowed) {
        ++kept;
        for (size_t n = 0; n < a.size(); ++n) {
          ASSERT_EQ(a[n].translation, b[n].translation) << "frame " << f << " " << solved.rig.skeleton.names[n];
          ASSERT_EQ(a[n].rotation.coeffs(), b[n].rotation.coeffs()) << "frame " << f;
        }
      } else {
        ++lifted;
        const int hips = RootTranslationNode(solved.source, solved.cfg, grounded);
        ASSERT_GE(hips, 0);
        const Vec3 lift = b[hips].translation - a[hips].translation;
        for (size_t n = 0; n < a.size(); ++n) {
          // A still top-level container (girl's Armature) keeps its place; all below it moves.
          const bool still_top = solved.rig.skeleton.parents[n] == kNoParent && static_cast<int>(n) != hips;
          const Vec3 expected = still_top ? Vec3::Zero() : lift;
          ASSERT_LT((b[n].translation - a[n].translation - expected).norm(), 1e-9) << "frame " << f;
          ASSERT_LT(a[n].rotation.angularDistance(b[n].rotation), 1e-9) << "frame " << f;
        }
        EXPECT_LT((lift - lift.dot(g.up) * g.up).norm(), 1e-9) << "straight up, frame " << f;
        EXPECT_NEAR(lift.dot(g.up), g.lowest_allowed - low_a, 1e-6) << "frame " << f;
        EXPECT_NEAR(low_b, g.lowest_allowed, 1e-6) << "frame " << f;
      }
    }
    std::printf("  %s -> girl: %d sampled frames kept, %d lifted\n", clip, kept, lifted);
    EXPECT_GT(kept, 0);
    if (std::string(clip) == kBoxing) EXPECT_GT(lifted, 0);
  }
}

TEST(FloorLift, ARootLoweredUnderTheFloorIsLiftedBackOntoIt) {
  // The generated demo rig: a root a third of a leg too low sinks the legs by that much
  // without the lift and stands them on the allowed height with it.
  const app::SolvedPair solved =
      SolveWithRetargetDefaults(SourcePath("datasets/walk_cmu31.bvh"), SourcePath("datasets/demo_rig.gltf"));
  ApplyOptions grounded = Grounded(solved);
  ASSERT_NE(grounded.feet, nullptr);
  ASSERT_FALSE(grounded.feet->lifted.empty());
  const BoneMeasureStats standing = Measure(solved, grounded, 1);
  ASSERT_TRUE(std::isfinite(standing.floor_min_leg)) << standing.floor_how;
  const double leg = EstimateLegLength(solved.rig.skeleton, grounded.feet->up);
  grounded.root_offset -= 0.33 * leg * grounded.feet->up;
  const BoneMeasureStats sunk = Measure(solved, WithoutLift(grounded), 1);
  const BoneMeasureStats lifted = Measure(solved, grounded, 1);
  std::printf("  demo rig: lowest leg vertex standing %.3f, root lowered %.3f, lifted %.3f leg lengths\n",
              standing.floor_min_leg, sunk.floor_min_leg, lifted.floor_min_leg);
  EXPECT_LT(sunk.floor_min_leg, standing.floor_min_leg - 0.2);
  EXPECT_GE(lifted.floor_min_leg, -0.07);
  EXPECT_LT(lifted.floor_min_leg, 0.0) << "lifted onto the allowed height, not above the floor";
}

// Two measures of one file must not disagree: three.js's check judges the lowest leg vertex
// against the rest floor; bvhfit's figure judged it against the scaled source ground, which
// sits above the rest floor for Daz 02_02 and Biovision 10_01 (the feet are kept on the lower
// of the two): 10 of the 25 pairs read under the goal while three.js put every one within it.
// It judges against the floor the feet are kept on, the same figure as against the rest floor
// wherever the ground lies above it.
TEST(FloorMeasure, JudgesAgainstTheFloorTheFeetAreKeptOn) {
  for (const char* clip : {data::kDaz, "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"}) {
    SCOPED_TRACE(clip);
    const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(data::kRobot));
    const ApplyOptions grounded = Grounded(solved);
    const app::RigFloor rig_floor = app::PrepareRigFloor(solved.rig);
    ASSERT_TRUE(rig_floor.mesh != nullptr);
    const double leg = EstimateLegLength(solved.rig.skeleton, rig_floor.up);
    ASSERT_GT(grounded.floor_height, rig_floor.mesh_rest_floor + 0.02 * leg) << "the ground above the rest floor";
    ApplyOptions against_rest = grounded;
    against_rest.floor_height = std::numeric_limits<double>::quiet_NaN();
    const BoneMeasureStats placed = Measure(solved, grounded, 4), rest = Measure(solved, against_rest, 4);
    std::printf("  %s -> robot: ground %.3f above the rest floor; lowest leg vertex %.3f (%s)\n", clip,
                (grounded.floor_height - rig_floor.mesh_rest_floor) / leg, placed.floor_min_leg, placed.floor_how.c_str());
    EXPECT_EQ(placed.floor_min_leg, rest.floor_min_leg);
    EXPECT_EQ(placed.floor_mean_leg, rest.floor_mean_leg);
    EXPECT_GE(placed.floor_min_leg, -0.07);
  }
}

// The floor kept and judged (KeptFloorHeight): the rest floor while the placed ground is
// within half a leg of it, on either side; a rest pose floating a whole leg above the ground
// (raylib's girl, bind over node pose) gives the lower of the two.
TEST(FloorMeasure, KeptFloorIsTheRestFloorUnlessTheRestPoseFloats) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(KeptFloorHeight(0.08, 0.0, 1.0), 0.0);   // ground above the rest floor
  EXPECT_EQ(KeptFloorHeight(-0.04, 0.0, 1.0), 0.0);  // ground below it
  EXPECT_EQ(KeptFloorHeight(nan, 0.25, 1.0), 0.25);  // nothing placed
  EXPECT_EQ(KeptFloorHeight(0.0, 0.62, 0.62), 0.0);  // the girl: the rest pose floats
  // The measure judges a lowered placed ground against the rest floor as well.
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(data::kDaz), SharedDataset(data::kRobot));
  const ApplyOptions grounded = Grounded(solved);
  const app::RigFloor rig_floor = app::PrepareRigFloor(solved.rig);
  const double leg = EstimateLegLength(solved.rig.skeleton, rig_floor.up);
  ApplyOptions below = grounded, against_rest = grounded;
  below.floor_height = rig_floor.mesh_rest_floor - 0.05 * leg;
  against_rest.floor_height = nan;
  EXPECT_EQ(Measure(solved, below, 8).floor_min_leg, Measure(solved, against_rest, 8).floor_min_leg);
}

TEST(FloorLift, FloorNoneAndClassicKeepThePlainScaledRoot) {
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(kBoxing), SharedDataset(kGirl));
  ApplyOptions none;
  none.target_from_source_axes = solved.options.target_from_source_axes;
  none.scale = solved.options.scale;
  ASSERT_TRUE(app::FloorFromOption("none", solved.source, solved.rig, solved.cfg, &none).ok());
  EXPECT_EQ(none.feet, nullptr);
  EXPECT_EQ(none.root_offset, Vec3::Zero());
  ApplyOptions classic = none;
  classic.classic = true;
  ASSERT_TRUE(app::FloorFromOption("source", solved.source, solved.rig, solved.cfg, &classic).ok());
  EXPECT_EQ(classic.feet, nullptr);
}

}  // namespace
}  // namespace bvhfit
