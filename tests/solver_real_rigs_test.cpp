// The fit on the shared real rigs, judged by the one measure (cfg/bone_measure.h): after
// map + solve + composed apply, every mapped bone (leaves by their tail, hips and chest by
// their body frame) points where its source bone points, the hips never flip, and the
// Quaternius rigs' detached IK feet follow the shin's end. Issue 13's symptoms were a
// 143 deg hips flip, a 21 deg shin, a 9.3 deg forearm and feet facing +Z.
#include <gtest/gtest.h>

#include <cmath>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "src/skeleton.h"
#include "tests/test_util.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

using testing::SharedDataset;

const std::vector<std::string>& Rigs() {
  static const std::vector<std::string> rigs = {
      "gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb", "gltf/raylib_cc0/girl.glb",
      "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"};
  return rigs;
}

const std::vector<std::string>& Clips() {
  static const std::vector<std::string> clips = {"bvh/assimp_cmu/01_01.bvh", "bvh/makehuman_cmu/02_02_cmu_daz.bvh",
                                                 "bvh/bandai_namco/dataset-1_walk_normal_002.bvh"};
  return clips;
}

// Bounds reached on every pair above (bvhfit-eval prints the table); the issue's goal is
// a pair mean < 2 and p95 < 8 degrees, hips change within 5 degrees of the source's.
constexpr double kPairMeanDeg = 2.0;
constexpr double kPairP95Deg = 8.0;
constexpr double kHipsChangeDeg = 5.0;

app::SolvedPair Solve(const std::string& clip, const std::string& rig) {
  app::SolveArgs args;
  args.source = SharedDataset(clip);
  args.target = SharedDataset(rig);
  app::SolvedPair solved;
  const Status s = app::LoadAndSolve(args, &solved);
  EXPECT_TRUE(s.ok()) << s.message();
  return solved;
}

TEST(SolverRealRigs, EveryBoneAndBodyFrameFollowsTheSource) {
  for (const std::string& rig : Rigs()) {
    for (const std::string& clip : Clips()) {
      app::SolvedPair solved = Solve(clip, rig);
      ASSERT_TRUE(app::MeasureSolved(false, 150, &solved).ok());
      const BoneMeasureStats& m = solved.measure;
      const std::string pair = clip + " -> " + rig;
      ASSERT_TRUE(std::isfinite(m.mean_deg)) << pair;
      EXPECT_LT(m.mean_deg, kPairMeanDeg) << pair << " worst " << m.worst_bone;
      EXPECT_LT(m.p95_deg, kPairP95Deg) << pair << " worst " << m.worst_bone;
      EXPECT_LE(m.hips_change_max_deg, kHipsChangeDeg) << pair;
      int frames = 0, measured = 0;
      for (size_t i = 0; i < m.specs.size(); ++i) {
        if (m.specs[i].kind == BoneMeasureKind::kBodyFrame) ++frames;
        if (m.specs[i].kind != BoneMeasureKind::kNotMeasured) ++measured;
      }
      EXPECT_GE(frames, 2) << pair << ": hips and chest are judged by their body frames";
      EXPECT_GE(measured, 14) << pair;
    }
  }
}

TEST(SolverRealRigs, QuaterniusIkFeetFollowTheShinEndAndTheFoot) {
  for (const char* rig : {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb"}) {
    app::SolvedPair solved = Solve("bvh/assimp_cmu/01_01.bvh", rig);
    ASSERT_TRUE(app::MeasureSolved(false, 150, &solved).ok());
    const BoneMeasureStats& m = solved.measure;
    const Skeleton& t = solved.rig.skeleton;
    int shins = 0, feet = 0;
    std::vector<int> feet_nodes;
    for (size_t i = 0; i < m.specs.size(); ++i) {
      const BoneMeasureSpec& spec = m.specs[i];
      const std::string& role = spec.role;
      if (role == "LeftLowerLeg" || role == "RightLowerLeg") {
        // The shin's tail is the detached foot node, where the viewer sees it.
        ASSERT_EQ(spec.kind, BoneMeasureKind::kSegment) << rig << " " << t.names[spec.target];
        ASSERT_GE(spec.target_tail.joint, 0);
        EXPECT_NE(t.parents[spec.target_tail.joint], spec.target) << "detached: not the shin's child";
        EXPECT_LT(m.bones[i].max_deg, 1.0) << rig << " " << t.names[spec.target];
        ++shins;
      }
      if (role == "LeftFoot" || role == "RightFoot") {
        // The IK foot has no tail but its +Y, which lies along the floor: not aimed at the
        // source's ankle-to-toe direction (that dipped the toes into the floor), listed.
        EXPECT_EQ(spec.kind, BoneMeasureKind::kNotMeasured) << rig << " " << spec.how;
        EXPECT_NE(spec.how.find("not aimed"), std::string::npos) << spec.how;
        feet_nodes.push_back(spec.target);
        ++feet;
      }
    }
    EXPECT_EQ(shins, 2) << rig;
    EXPECT_EQ(feet, 2) << rig;
    // In the source's reference pose (its zero pose here) each foot is turned from its rest
    // exactly as its shin is: it keeps its rest relation to the leg, flat when the shin
    // stands as at rest. Aiming its +Y at the source's foot turned it by the foot's slant.
    ASSERT_EQ(solved.report.reference_frame, -1) << "01_01's reference is its zero pose";
    RawBvh zero = solved.source;
    zero.num_frames = 1;
    zero.values.assign(static_cast<size_t>(zero.num_columns), 0.0);
    ApplyOptions apply;
    apply.target_from_source_axes = solved.options.target_from_source_axes;
    apply.scale = solved.options.scale;
    std::vector<Transform> local, world;
    ApplyFrame(zero, solved.rig, solved.cfg, apply, 0, &local);
    LocalToWorld(t, local, &world);
    const std::vector<Transform> rest = RestWorld(t);
    for (int foot : feet_nodes) {
      const std::string side = t.names[foot].substr(t.names[foot].size() - 2);  // ".L" / ".R"
      const int shin = t.Find("LowerLeg" + side);
      ASSERT_GE(shin, 0) << rig;
      const Quat foot_turn = world[foot].rotation * rest[foot].rotation.conjugate();
      const Quat shin_turn = world[shin].rotation * rest[shin].rotation.conjugate();
      EXPECT_LT(RadToDeg(AngleBetween(foot_turn, shin_turn)), 0.05) << rig << " " << t.names[foot];
    }
  }
}

}  // namespace
}  // namespace bvhfit
