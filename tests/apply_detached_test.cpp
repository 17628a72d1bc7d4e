// Detached nodes (cfg/apply.h): RobotExpressive's feet are IK targets under the root,
// driven by LeftFoot/RightFoot which hang below the source's LeftLeg/RightLeg. Composed
// apply keeps each foot where it is at rest relative to the lower leg and turns it as its
// source bone turns in world space; classic apply (Torque) leaves it at its rest translation.
#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;

struct Case {
  RawBvh source;
  Rig rig;
  app::SolvedPair solved;
  ApplyOptions apply;
};

void Load(Case* c) {
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_cmu/01_01.bvh"), BvhReadOptions{}, &c->source).ok());
  ASSERT_TRUE(LoadRig(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), RigLoadOptions{}, &c->rig).ok());
  SolveOptions options;
  std::string note;
  ASSERT_TRUE(app::TargetAxesFromOption("auto", c->rig, &options.target_from_source_axes, &note).ok());
  ASSERT_TRUE(app::ScaleFromOption("auto", c->source, c->rig, &options.scale, &note).ok());
  ASSERT_TRUE(app::MapAndSolve(c->source, c->rig, MapOptions{}, options, &c->solved).ok());
  c->apply.target_from_source_axes = options.target_from_source_axes;
  c->apply.scale = options.scale;
}

TEST(ApplyDetached, IkFeetFollowTheLowerLegs) {
  Case c;
  Load(&c);
  const Skeleton& rig = c.rig.skeleton;
  const std::vector<Transform> rest = RestWorld(rig);
  int checked = 0;
  for (const char* side : {"L", "R"}) {
    const int foot = rig.Find(std::string("Foot.") + side), shin = rig.Find(std::string("LowerLeg.") + side);
    ASSERT_GE(foot, 0);
    ASSERT_GE(shin, 0);
    // The foot's rest place in the shin's frame: where it must be on every frame.
    const Vec3 in_shin = rest[shin].Inverse().Apply(rest[foot].translation);
    const double rest_gap = (rest[foot].translation - rest[shin].translation).norm();
    ASSERT_GT(rest_gap, 0.1);  // the feet really are away from the knees
    std::vector<Transform> local, world;
    double max_travel = 0.0;
    for (std::int64_t f = 0; f < c.source.num_frames; f += 7) {
      ApplyFrame(c.source, c.rig, c.solved.cfg, c.apply, f, &local);
      LocalToWorld(rig, local, &world);
      EXPECT_LT((world[foot].translation - world[shin].Apply(in_shin)).norm(), 1e-9 * (1 + rest_gap)) << side << f;
      max_travel = std::max(max_travel, (world[foot].translation - rest[foot].translation).norm());
      ++checked;
    }
    // 01_01 walks and jumps forward: the foot leaves its rest place by far more than a
    // foot length (so following is not the same as staying put).
    EXPECT_GT(max_travel, rest_gap) << side;
  }
  EXPECT_GT(checked, 20);
}

// Orientation, the other half of following (issue 13: the feet kept facing +Z while the
// body turned): the IK foot's world rotation changes exactly as its source bone's does,
// C * G_S(f) * G_S(0)^-1 * C^T, whatever the body around it does.
TEST(ApplyDetached, IkFeetTurnWithTheirSourceBone) {
  Case c;
  Load(&c);
  const Skeleton& rig = c.rig.skeleton;
  const Quat cq(c.apply.target_from_source_axes);
  std::vector<Transform> local, world, world0, source_world, source_world0;
  ApplyFrame(c.source, c.rig, c.solved.cfg, c.apply, 0, &local);
  LocalToWorld(rig, local, &world0);
  BvhFrameWorld(c.source, 0, &source_world0);
  double max_source_turn_deg = 0.0;
  for (const char* side : {"L", "R"}) {
    const int foot = rig.Find(std::string("Foot.") + side);
    const int source_foot = BvhSkeleton(c.source).Find(std::string(side[0] == 'L' ? "Left" : "Right") + "Foot");
    ASSERT_GE(foot, 0);
    ASSERT_GE(source_foot, 0);
    for (std::int64_t f = 0; f < c.source.num_frames; f += 11) {
      ApplyFrame(c.source, c.rig, c.solved.cfg, c.apply, f, &local);
      LocalToWorld(rig, local, &world);
      BvhFrameWorld(c.source, f, &source_world);
      const Quat target_change = world[foot].rotation * world0[foot].rotation.conjugate();
      const Quat source_change =
          cq * source_world[source_foot].rotation * source_world0[source_foot].rotation.conjugate() * cq.conjugate();
      // Within the cfg's Euler rounding (snapped to 0.002 deg, solver/solve.h).
      EXPECT_QUAT_NEAR(target_change, source_change, DegToRad(0.01)) << side << " frame " << f;
      max_source_turn_deg = std::max(max_source_turn_deg, RadToDeg(AngleBetween(source_change, Quat::Identity())));
    }
  }
  EXPECT_GT(max_source_turn_deg, 30.0);  // the clip really turns the feet
}

TEST(ApplyDetached, ClassicLeavesThemAtRest) {
  Case c;
  Load(&c);
  c.apply.classic = true;
  const Skeleton& rig = c.rig.skeleton;
  const int foot = rig.Find("Foot.L");
  ASSERT_GE(foot, 0);
  std::vector<Transform> local;
  for (std::int64_t f = 0; f < c.source.num_frames; f += 50) {
    ApplyFrame(c.source, c.rig, c.solved.cfg, c.apply, f, &local);
    EXPECT_EQ(local[foot].translation, rig.rest_local[foot].translation) << f;
  }
}

TEST(ApplyDetached, NodesInsideTheirChainAreUntouched) {
  // On a rig whose hierarchy matches the source's (the source itself), no node is
  // detached: every non-root translation stays the rest OFFSET.
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_cmu/01_01.bvh"), BvhReadOptions{}, &source).ok());
  const Rig rig = RigFromBvh(source, "01_01.bvh");
  app::SolvedPair solved;
  ASSERT_TRUE(app::MapAndSolve(source, rig, MapOptions{}, SolveOptions{}, &solved).ok());
  std::vector<Transform> local;
  ApplyFrame(source, rig, solved.cfg, ApplyOptions{}, 100, &local);
  for (int j = 1; j < rig.skeleton.size(); ++j) {
    EXPECT_LT((local[j].translation - rig.skeleton.rest_local[j].translation).norm(), 1e-12) << rig.skeleton.names[j];
  }
}

}  // namespace
}  // namespace bvhfit
