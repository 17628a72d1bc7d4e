// The core property of the solved cfg: applied as Torque applies it (cfg/apply.h), the
// target's world limb directions at the reference pose equal the source's. Over random
// rigs (random local axes, random rest poses, Z-up, scale, helper nodes, dropped joints,
// a moving dummy root) and reference poses (the zero pose and a frame). Plus the blog's
// BrokeAss case, worked out by hand.
#include <random>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "solver/solve.h"
#include "tests/solver_rigs.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::RandomBvh;
using testing::SourceWorld;
using testing::TargetFromSource;
using testing::WorstLimbErrorDeg;

struct Trial {
  bool z_up = false;
  bool reference_frame = false;
  bool helpers = false;
  bool drop = false;
};

void RunTrial(std::mt19937& rng, const Trial& trial, int index) {
  const int num_joints = 6 + index % 30;
  // Joints left out of the target keep still in every frame: a target without them can
  // follow the source exactly (their rotation would otherwise bend a limb the target
  // cannot bend).
  std::vector<int> dropped;
  if (trial.drop) {
    for (int s = 1; s < num_joints; ++s) {
      if (rng() % 5 == 0) dropped.push_back(s);
    }
  }
  RawBvh source = RandomBvh(rng, num_joints, 4, 120.0, dropped);
  // Frame 0 is the zero pose (so the rest reference can be applied as a frame).
  for (int i = 0; i < num_joints; ++i) {
    for (size_t k = 0; k < source.joints[i].channels.size(); ++k) {
      const BvhChannel ch = source.joints[i].channels[k];
      if (ch != BvhChannel::kXposition && ch != BvhChannel::kYposition && ch != BvhChannel::kZposition) {
        source.Row(0)[source.joints[i].first_column + k] = 0.0;
      }
    }
  }
  const Mat3 c = trial.z_up ? TorqueZUpFromYUp() : Mat3::Identity();
  std::vector<int> helpers;
  if (trial.helpers) {
    for (int s = 1; s < num_joints; ++s) {
      if (rng() % 4 == 0) helpers.push_back(s);
    }
  }
  // The target's rest pose is the source in frame 3 (a different pose from any reference).
  testing::TargetCase target = TargetFromSource(rng, source, SourceWorld(source, 3), c, 0.01 + index, dropped, helpers);

  SolveOptions options;
  options.target_from_source_axes = c;
  options.source_pose = trial.reference_frame ? SourcePoseKind::kFrame : SourcePoseKind::kRest;
  options.reference_frame = 1;
  Cfg cfg;
  SolveReport report;
  ASSERT_TRUE(SolveCfg(source, target.rig, target.mapping, options, &cfg, &report).ok());
  ASSERT_EQ(cfg.lines.size(), target.mapping.pairs.size());
  ApplyOptions apply;
  apply.target_from_source_axes = c;
  const std::int64_t ref_frame = trial.reference_frame ? 1 : 0;
  const double at_ref = WorstLimbErrorDeg(source, target.rig, target.mapping, cfg, apply, ref_frame, ref_frame);
  EXPECT_LT(at_ref, 0.01) << "trial " << index << " joints " << num_joints;
  // Every other frame too: the closed form is exact for the whole motion, not only at
  // the reference (the target has every moving joint of the source).
  for (std::int64_t f = 0; f < source.num_frames; ++f) {
    EXPECT_LT(WorstLimbErrorDeg(source, target.rig, target.mapping, cfg, apply, f, f), 0.01)
        << "trial " << index << " frame " << f;
  }
  for (const BoneSolveReport& bone : report.bones) EXPECT_LT(bone.residual_deg, 0.01) << bone.target_name;
}

TEST(SolvedCfg, ReproducesSourceLimbDirectionsOnRandomRigs) {
  std::mt19937 rng(11);
  int index = 0;
  for (int variant = 0; variant < 16; ++variant) {
    const Trial trial{(variant & 1) != 0, (variant & 2) != 0, (variant & 4) != 0, (variant & 8) != 0};
    for (int repeat = 0; repeat < 4; ++repeat) RunTrial(rng, trial, index++);
  }
}

// A dummy root above the mapped root that rotates (Bandai's joint_Root): apply composes
// it into the mapped root, and the cfg must account for it at the reference frame.
TEST(SolvedCfg, MovingDummyRootIsFoldedIn) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 10; ++trial) {
    RawBvh source = RandomBvh(rng, 12, 3, 90.0);
    testing::TargetCase target = TargetFromSource(rng, source, SourceWorld(source, 2), Mat3::Identity(), 1.0, {0}, {});
    SolveOptions options;
    options.source_pose = SourcePoseKind::kFrame;
    options.reference_frame = 1;
    Cfg cfg;
    SolveReport report;
    ASSERT_TRUE(SolveCfg(source, target.rig, target.mapping, options, &cfg, &report).ok());
    for (std::int64_t f = 0; f < 3; ++f) {
      EXPECT_LT(WorstLimbErrorDeg(source, target.rig, target.mapping, cfg, ApplyOptions{}, f, f), 0.01);
    }
  }
}

// ---- The blog's BrokeAss case ----
//
// Target: a Torque (Z-up) T-pose rig whose nodes all have global axes (rest rotations
// identity): the left arm points along -X. Source: a BVH whose zero pose has the arms
// hanging down (-Y in BVH axes, -Z in Torque axes after C). By hand: the collar is
// horizontal on both sides, so its A is identity; the upper arm must turn (-1,0,0) onto
// (0,0,-1): the shortest arc is -90 degrees about Y, which is Torque's M(0,90,0)
// (M(x,y,z) = Ry(-y) Rx(-x) Rz(-z)). With W = D = I the spec gives P = A_p^-1 A and
// F = A^-1, so shoulder P = M(0,90,0), F = M(0,-90,0); the elbow and wrist carry the same
// A: P = I, F = M(0,-90,0).
struct BrokeAss {
  RawBvh source;
  Rig target;
  Mapping mapping;
  int shoulder = -1, elbow = -1, wrist = -1;  // target node indices
};

BrokeAss MakeBrokeAss() {
  BrokeAss b;
  // Source joints in BVH axes (Y up, character's left at +X): name, parent, OFFSET.
  const std::vector<testing::BvhJointSpec> joints = {
      {"Hips", -1, {0, 40, 0}},         {"Chest", 0, {0, 10, 0}},       {"Neck", 1, {0, 10, 0}},
      {"Head", 2, {0, 5, 0}},           {"LeftCollar", 1, {3, 8, 0}},   {"LeftShoulder", 4, {5, 0, 0}},
      {"LeftElbow", 5, {0, -12, 0}},    {"LeftWrist", 6, {0, -10, 0}},  {"RightCollar", 1, {-3, 8, 0}},
      {"RightShoulder", 8, {-5, 0, 0}}, {"RightElbow", 9, {0, -12, 0}}, {"RightWrist", 10, {0, -10, 0}},
      {"LeftHip", 0, {4, 0, 0}},        {"LeftKnee", 12, {0, -18, 0}},  {"LeftAnkle", 13, {0, -18, 0}},
      {"RightHip", 0, {-4, 0, 0}},      {"RightKnee", 15, {0, -18, 0}}, {"RightAnkle", 16, {0, -18, 0}},
  };
  testing::AddBvhJoints(joints, /*root_positions=*/true, &b.source);
  b.source.joints[3].end_sites.push_back({0, 5, 0});
  b.source.joints[7].end_sites.push_back({0, -5, 0});   // left hand, hanging down
  b.source.joints[11].end_sites.push_back({0, -5, 0});
  b.source.num_frames = 1;
  b.source.frame_time_s = 1.0 / 30;
  b.source.values.assign(b.source.num_columns, 0.0);

  // Target: the same skeleton in a T-pose, in Torque axes (x,y,z) -> (-x,z,y), global axes.
  const Mat3 c = TorqueZUpFromYUp();
  Skeleton& t = b.target.skeleton;
  b.target.path = "brokeass";
  b.target.format = "gltf";
  for (size_t i = 0; i < joints.size(); ++i) {
    Vec3 offset = joints[i].offset;
    const std::string name = joints[i].name;
    if (name.find("Elbow") != std::string::npos || name.find("Wrist") != std::string::npos) {
      offset = Vec3(offset.norm() * (name[0] == 'L' ? 1 : -1), 0, 0);  // arm out sideways
    }
    Transform rest;
    rest.translation = c * offset;
    t.Add("Bip01 " + name, joints[i].parent, rest);
  }
  t.end_sites[7].push_back(c * Vec3(5, 0, 0));   // hand tip, along the arm
  t.end_sites[11].push_back(c * Vec3(-5, 0, 0));
  t.end_sites[3].push_back(c * Vec3(0, 5, 0));
  for (int i = 0; i < t.size(); ++i) {
    BonePair p;
    p.source = i;
    p.target = i;
    p.role = joints[i].name;
    p.confidence = 1.0;
    b.mapping.pairs.push_back(p);
  }
  b.shoulder = 5;
  b.elbow = 6;
  b.wrist = 7;
  return b;
}

double RotationDeg(const Mat3& a, const Mat3& b) { return RadToDeg(AngleBetween(Quat(a), Quat(b))); }

TEST(SolvedCfg, BrokeAssComesOutAsTheBlogsCfg) {
  const BrokeAss b = MakeBrokeAss();
  SolveOptions options;
  options.target_from_source_axes = TorqueZUpFromYUp();
  Cfg cfg;
  SolveReport report;
  ASSERT_TRUE(SolveCfg(b.source, b.target, b.mapping, options, &cfg, &report).ok());
  auto line_of = [&](int target) -> const CfgLine& {
    for (const CfgLine& l : cfg.lines) {
      if (l.target == target) return l;
    }
    ADD_FAILURE() << "no line for target " << target;
    return cfg.lines[0];
  };
  const Mat3 m_0_90_0 = TorqueEulerMatrix({0, 90, 0});
  const Mat3 m_0_m90_0 = TorqueEulerMatrix({0, -90, 0});
  EXPECT_LT(RotationDeg(line_of(b.shoulder).Pose(), m_0_90_0), 1e-6);
  EXPECT_LT(RotationDeg(line_of(b.shoulder).Fix(), m_0_m90_0), 1e-6);
  for (int node : {b.elbow, b.wrist}) {
    EXPECT_LT(RotationDeg(line_of(node).Pose(), Mat3::Identity()), 1e-6) << node;
    EXPECT_LT(RotationDeg(line_of(node).Fix(), m_0_m90_0), 1e-6) << node;
  }
  // Readable as the blog wrote it: the shoulder's pose is (0,90,0) in one of its slots.
  const CfgLine& shoulder = line_of(b.shoulder);
  EXPECT_EQ(shoulder.pose_a.x + shoulder.pose_b.x, 0.0);
  EXPECT_EQ(shoulder.pose_a.y + shoulder.pose_b.y, 90.0);
  EXPECT_EQ(shoulder.fix_a.y + shoulder.fix_b.y, -90.0);
  // And the right arm mirrors it: M(0,-90,0) to bring (+1,0,0) down.
  EXPECT_LT(RotationDeg(line_of(9).Pose(), TorqueEulerMatrix({0, -90, 0})), 1e-6);
}

}  // namespace
}  // namespace bvhfit
