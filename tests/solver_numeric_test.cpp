// The solver's guards against numbers that would reach Ceres as NaN (Ceres aborts on a
// CHECK, exit 134, instead of returning an error): a source pose whose positions
// overflow, a target rest that does, and a NaN direction handed to the fit directly.
// Readers refuse such files first (tests/badinput_bvh_test.cpp); these cover inputs
// made in code or by other readers, which reach the solver without that check.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "solver/solve.h"
#include "tests/solver_rigs.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

// A source and a matching target (the source's rest pose), identity-mapped.
struct Pair {
  RawBvh source;
  testing::TargetCase target;
};
Pair MakePair(unsigned seed) {
  std::mt19937 rng(seed);
  Pair p;
  p.source = testing::RandomBvh(rng, 8, 3, 40.0);
  p.target = testing::TargetFromSource(rng, p.source, testing::SourceWorld(p.source, -1), Mat3::Identity(), 1.0, {}, {});
  return p;
}

TEST(SolverGuard, TheUnchangedPairSolves) {
  Pair p = MakePair(1);
  Cfg cfg;
  SolveReport report;
  const Status s = SolveCfg(p.source, p.target.rig, p.target.mapping, SolveOptions{}, &cfg, &report);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_FALSE(cfg.lines.empty());
}

TEST(SolverGuard, OverflowingSourcePositionsAreAnErrorNamingTheJoint) {
  // Each OFFSET finite (1e308), their sum down the chain not: the rest pose (and every
  // frame) puts the joints at infinity.
  for (SourcePoseKind pose : {SourcePoseKind::kRest, SourcePoseKind::kFrame}) {
    Pair p = MakePair(2);
    int deepest = 0;
    for (int j = 1; j < p.source.num_joints(); ++j) {
      if (p.source.joints[j].parent == deepest) deepest = j;
    }
    for (int j = deepest; j != kNoParent; j = p.source.joints[j].parent) p.source.joints[j].offset = Vec3(0, 1e308, 0);
    SolveOptions options;
    options.source_pose = pose;
    Cfg cfg;
    SolveReport report;
    const Status s = SolveCfg(p.source, p.target.rig, p.target.mapping, options, &cfg, &report);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("source joint"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("'j"), std::string::npos) << "names the joint: " << s.message();
  }
}

TEST(SolverGuard, OverflowingTargetRestIsAnErrorNamingTheNode) {
  Pair p = MakePair(3);
  p.target.rig.skeleton.rest_local[1].translation = Vec3(std::numeric_limits<double>::infinity(), 0, 0);
  Cfg cfg;
  SolveReport report;
  const Status s = SolveCfg(p.source, p.target.rig, p.target.mapping, SolveOptions{}, &cfg, &report);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("synthetic"), std::string::npos) << "names the rig: " << s.message();
  EXPECT_NE(s.message().find(p.target.rig.skeleton.names[1]), std::string::npos) << s.message();
}

TEST(SolverGuard, NonFiniteDirectionsNeverReachCeres) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int which = 0; which < 3; ++which) {
    SCOPED_TRACE(which);
    std::vector<AlignmentNode> nodes(2);
    nodes[0].target = 0;
    nodes[0].target_dirs = {Vec3::UnitY(), Vec3::UnitX()};
    nodes[0].source_dirs = {Vec3::UnitY(), Vec3::UnitX()};
    nodes[1].target = 1;
    nodes[1].parent = 0;
    nodes[1].has_tip = true;
    nodes[1].target_tip_dir = Vec3::UnitZ();
    nodes[1].source_tip_dir = Vec3::UnitZ();
    if (which == 0) nodes[0].source_dirs[1] = Vec3(nan, 0, 0);
    if (which == 1) nodes[0].target_dirs[0] = Vec3(0, std::numeric_limits<double>::infinity(), 0);
    if (which == 2) nodes[1].source_tip_dir = Vec3(0, 0, nan);
    AlignmentFit fit;
    const Status s = FitAlignments(nodes, FitOptions{}, &fit);
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("not finite"), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace bvhfit
