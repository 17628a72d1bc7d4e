// The solver's math on its own: the one Eigen/Ceres quaternion conversion, the cost
// functors' derivatives, the alignment fit on synthetic directions, and the readable
// Euler split. Nothing here needs a file or the apply step.
#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/rotation.h>

#include <random>

#include "cfg/cfg.h"
#include "solver/ceres_quat.h"
#include "solver/cost_functors.h"
#include "solver/solve.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

Quat RandomQuat(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Quat(g(rng), g(rng), g(rng), g(rng)).normalized();
}

Vec3 RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Vec3(g(rng), g(rng), g(rng)).normalized();
}

double DirDeg(const Vec3& a, const Vec3& b) { return RadToDeg(DirectionAngle(a, b)); }

TEST(CeresQuat, RoundTripAndOrderMatchCeresRotation) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 100; ++trial) {
    const Quat q = RandomQuat(rng);
    const CeresQuat c = ToCeresQuat(q);
    EXPECT_QUAT_NEAR(FromCeresQuat(c.wxyz), q, 1e-12);
    // Ceres' own rotation of a point with the converted block must equal Eigen's.
    const Vec3 v = RandomUnit(rng);
    const double pt[3] = {v.x(), v.y(), v.z()};
    double out[3];
    ceres::QuaternionRotatePoint(c.wxyz, pt, out);
    const Vec3 expected = q * v;
    EXPECT_NEAR(out[0], expected.x(), 1e-12);
    EXPECT_NEAR(out[1], expected.y(), 1e-12);
    EXPECT_NEAR(out[2], expected.z(), 1e-12);
  }
  // A known quaternion: 90 degrees about Z is (w,x,y,z) = (c45, 0, 0, s45) in Ceres order.
  const CeresQuat z90 = ToCeresQuat(RotZ(kPi / 2));
  EXPECT_NEAR(z90.wxyz[0], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(z90.wxyz[3], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(z90.wxyz[1], 0.0, 1e-15);
}

// Autodiff Jacobians (ambient, 4 columns per quaternion block) against central finite
// differences of the same functor.
::testing::AssertionResult AutodiffMatchesNumeric(const ceres::CostFunction& cost, std::vector<double*> params) {
  const int num_residuals = cost.num_residuals();
  const int num_blocks = static_cast<int>(params.size());
  std::vector<std::vector<double>> jac(num_blocks, std::vector<double>(num_residuals * 4));
  std::vector<double*> jac_ptrs;
  for (auto& j : jac) jac_ptrs.push_back(j.data());
  std::vector<double> r(num_residuals), rp(num_residuals), rm(num_residuals);
  if (!cost.Evaluate(params.data(), r.data(), jac_ptrs.data())) return ::testing::AssertionFailure() << "evaluate";
  const double h = 1e-6;
  for (int b = 0; b < num_blocks; ++b) {
    for (int k = 0; k < 4; ++k) {
      const double saved = params[b][k];
      params[b][k] = saved + h;
      cost.Evaluate(params.data(), rp.data(), nullptr);
      params[b][k] = saved - h;
      cost.Evaluate(params.data(), rm.data(), nullptr);
      params[b][k] = saved;
      for (int i = 0; i < num_residuals; ++i) {
        const double numeric = (rp[i] - rm[i]) / (2 * h);
        const double analytic = jac[b][i * 4 + k];
        if (std::abs(numeric - analytic) > 1e-6) {
          return ::testing::AssertionFailure() << "block " << b << " residual " << i << " param " << k << ": autodiff "
                                               << analytic << " numeric " << numeric;
        }
      }
    }
  }
  return ::testing::AssertionSuccess();
}

// Autodiff against finite differences, and Ceres' GradientChecker in the quaternion
// manifold's tangent space (judged by its own verdict only where entries are not ~0).
TEST(CostFunctors, GradientsMatchFiniteDifferences) {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    CeresQuat a = ToCeresQuat(RandomQuat(rng)), b = ToCeresQuat(RandomQuat(rng));
    std::unique_ptr<ceres::CostFunction> direction(DirectionCost::Create(RandomUnit(rng), RandomUnit(rng), 0.7));
    EXPECT_TRUE(AutodiffMatchesNumeric(*direction, {a.wxyz}));
    std::unique_ptr<ceres::CostFunction> twist(TwistPriorCost::Create(RandomUnit(rng), 0.3));
    EXPECT_TRUE(AutodiffMatchesNumeric(*twist, {a.wxyz, b.wxyz}));
    std::unique_ptr<ceres::CostFunction> follow(FollowParentCost::Create(0.3));
    EXPECT_TRUE(AutodiffMatchesNumeric(*follow, {a.wxyz, b.wxyz}));
    std::unique_ptr<ceres::CostFunction> root(TwistPriorToConstantCost::Create(RandomQuat(rng), RandomUnit(rng), 0.3));
    EXPECT_TRUE(AutodiffMatchesNumeric(*root, {b.wxyz}));
  }
  ceres::QuaternionManifold manifold;
  std::vector<const ceres::Manifold*> manifolds = {&manifold};
  CeresQuat a = ToCeresQuat(RandomQuat(rng));
  std::unique_ptr<ceres::CostFunction> direction(DirectionCost::Create(RandomUnit(rng), RandomUnit(rng), 0.7));
  ceres::GradientChecker checker(direction.get(), &manifolds, ceres::NumericDiffOptions());
  ceres::GradientChecker::ProbeResults results;
  std::vector<double*> params = {a.wxyz};
  checker.Probe(params.data(), 1e-6, &results);
  ASSERT_EQ(results.local_jacobians.size(), 1u);
  EXPECT_LT((results.local_jacobians[0] - results.local_numeric_jacobians[0]).cwiseAbs().maxCoeff(), 1e-6);
}

// The functor's value, worked out by hand: A = 90 degrees about Z sends x to y, so
// against a source direction z the residual is (0,1,0) - (0,0,1) = (0,1,-1).
TEST(CostFunctors, DirectionResidualByHand) {
  const DirectionCost cost(Vec3::UnitX(), Vec3::UnitZ(), 2.0);
  const CeresQuat a = ToCeresQuat(RotZ(kPi / 2));
  double r[3];
  ASSERT_TRUE(cost(a.wxyz, r));
  EXPECT_NEAR(r[0], 0.0, 1e-12);
  EXPECT_NEAR(r[1], 2.0, 1e-12);
  EXPECT_NEAR(r[2], -2.0, 1e-12);
  // Twist prior: 60 degrees apart about the limb (Y) gives r = 2 w sin(30) = w; the
  // same turn about X is a pure swing for a Y limb: no twist, r = 0.
  const CeresQuat p = ToCeresQuat(Quat::Identity()), c = ToCeresQuat(RotY(kPi / 3));
  ASSERT_TRUE(TwistPriorCost(Vec3::UnitY(), 0.5)(p.wxyz, c.wxyz, r));
  EXPECT_NEAR(r[0], 0.5, 1e-12);
  const CeresQuat x60 = ToCeresQuat(RotX(kPi / 3));
  ASSERT_TRUE(TwistPriorCost(Vec3::UnitY(), 0.5)(p.wxyz, x60.wxyz, r));
  EXPECT_NEAR(r[0], 0.0, 1e-12);
  // Follow-parent: |r| = 2 w sin(phi/2) for the whole relative turn.
  ASSERT_TRUE(FollowParentCost(0.5)(p.wxyz, x60.wxyz, r));
  EXPECT_NEAR(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 0.5, 1e-12);
}

// A random tree of nodes; each node's true alignment is random; its children's target
// directions are random and the source directions are the truth applied to them.
struct RandomTree {
  std::vector<AlignmentNode> nodes;
  std::vector<Quat> truth;
};

RandomTree MakeTree(std::mt19937& rng, int n) {
  RandomTree tree;
  tree.nodes.resize(n);
  tree.truth.resize(n);
  for (int i = 0; i < n; ++i) {
    tree.nodes[i].target = i;
    tree.nodes[i].parent = i == 0 ? -1 : std::uniform_int_distribution<int>(0, i - 1)(rng);
    tree.truth[i] = RandomQuat(rng);
  }
  for (int i = 1; i < n; ++i) {
    AlignmentNode& parent = tree.nodes[tree.nodes[i].parent];
    const Vec3 t = RandomUnit(rng);
    parent.target_dirs.push_back(t);
    parent.source_dirs.push_back(tree.truth[tree.nodes[i].parent] * t);
  }
  return tree;
}

TEST(FitAlignments, RecoversDirectionsExactlyAndTwistWhereDetermined) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 30; ++trial) {
    RandomTree tree = MakeTree(rng, 5 + trial % 40);
    AlignmentFit fit;
    ASSERT_TRUE(FitAlignments(tree.nodes, FitOptions{}, &fit).ok());
    for (size_t i = 0; i < tree.nodes.size(); ++i) {
      const AlignmentNode& node = tree.nodes[i];
      bool collinear = node.target_dirs.size() >= 2;
      for (size_t j = 1; j < node.target_dirs.size(); ++j) {
        collinear &= std::abs(node.target_dirs[0].dot(node.target_dirs[j])) > 0.999;
      }
      if (collinear) continue;  // only one direction is fixed; the twist prior decides the rest
      // Two or more children that are not (nearly) along one line fix the whole
      // rotation: it is the truth.
      bool spread = false;
      for (size_t j = 1; j < node.target_dirs.size(); ++j) {
        spread |= std::abs(node.target_dirs[0].dot(node.target_dirs[j])) < 0.9;
      }
      if (node.target_dirs.size() == 1) {
        EXPECT_LT(DirDeg(fit.world_alignment[i] * node.target_dirs[0], node.source_dirs[0]), 1e-4);
        EXPECT_LT(fit.residual_deg[i], 1e-4);
      } else if (spread) {
        for (size_t j = 0; j < node.target_dirs.size(); ++j) {
          EXPECT_LT(DirDeg(fit.world_alignment[i] * node.target_dirs[j], node.source_dirs[j]), 1e-4);
        }
        EXPECT_LT(RadToDeg(AngleBetween(fit.world_alignment[i], tree.truth[i])), 1e-4) << "node " << i;
      }
    }
  }
}

// One child: of all rotations that send the limb onto the source's, the fit picks the
// one closest to the parent's alignment. Checked against a scan over the twist.
TEST(FitAlignments, SingleChildTakesMinimalTwistFromParent) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<AlignmentNode> nodes(3);
    const Quat root_truth = RandomQuat(rng);
    nodes[0].parent = -1;
    for (int k = 0; k < 2; ++k) {
      const Vec3 t = RandomUnit(rng);
      nodes[0].target_dirs.push_back(t);
      nodes[0].source_dirs.push_back(root_truth * t);
    }
    nodes[1].parent = 0;
    nodes[1].target_dirs.push_back(RandomUnit(rng));
    nodes[1].source_dirs.push_back(RandomUnit(rng));
    nodes[2].parent = 1;  // a leaf with nothing: follows its parent
    AlignmentFit fit;
    ASSERT_TRUE(FitAlignments(nodes, FitOptions{}, &fit).ok());
    const Quat a = fit.world_alignment[1];
    const Vec3 s = nodes[1].source_dirs[0];
    EXPECT_LT(DirDeg(a * nodes[1].target_dirs[0], s), 1e-3);
    const double best = AngleBetween(fit.world_alignment[0], a);
    for (int step = 1; step < 360; ++step) {
      const Quat twisted = Quat(Eigen::AngleAxisd(DegToRad(step), s)) * a;
      EXPECT_GE(AngleBetween(fit.world_alignment[0], twisted) + 1e-9, best) << "twist " << step;
    }
    EXPECT_LT(RadToDeg(AngleBetween(fit.world_alignment[2], a)), 1e-3);
    EXPECT_EQ(fit.twist[2], "leaf: follows parent");
  }
}

// One odd child (a mismapped bone) must not spoil a node fixed by several good ones.
TEST(FitAlignments, RobustLossResistsOneOutlier) {
  std::mt19937 rng(5);
  std::vector<AlignmentNode> nodes(1);
  const Quat truth = RandomQuat(rng);
  for (int k = 0; k < 5; ++k) {
    const Vec3 t = RandomUnit(rng);
    nodes[0].target_dirs.push_back(t);
    nodes[0].source_dirs.push_back(truth * t);
  }
  // One child pointing 90 degrees off (an antipodal one would not bias Kabsch at all).
  nodes[0].target_dirs.push_back(Vec3::UnitX());
  nodes[0].source_dirs.push_back(truth * Vec3::UnitY());
  AlignmentFit robust, plain;
  ASSERT_TRUE(FitAlignments(nodes, FitOptions{}, &robust).ok());
  FitOptions no_ceres;
  no_ceres.use_ceres = false;  // Kabsch alone: plain least squares
  ASSERT_TRUE(FitAlignments(nodes, no_ceres, &plain).ok());
  EXPECT_LT(AngleBetween(robust.world_alignment[0], truth), AngleBetween(plain.world_alignment[0], truth));
}

TEST(ReadableEulerPair, ProductIsTheRotationAndNeverGimbalSingular) {
  std::mt19937 rng(6);
  for (int trial = 0; trial < 300; ++trial) {
    Mat3 r = RandomQuat(rng).toRotationMatrix();
    if (trial % 3 == 0) {  // force |x| = 90 (+- a little), the singular case
      r = TorqueEulerMatrix({trial % 2 ? 90.0 : -89.9999, 360.0 * rng() / rng.max(), 17.0});
    }
    const Mat3 hint = RandomQuat(rng).toRotationMatrix();
    EulerDeg a, b;
    ReadableEulerPair(r, trial % 2 ? &hint : nullptr, 0.002, &a, &b);
    EXPECT_LT(RadToDeg(AngleBetween(Quat(Mat3(TorqueEulerMatrix(a) * TorqueEulerMatrix(b))), Quat(r))), 0.002);
    EXPECT_LT(std::abs(a.x), 85.0);
    EXPECT_LT(std::abs(b.x), 85.0);
  }
}

TEST(ReadableEulerPair, FirstTripleUndoesTheRestRotation) {
  // P = D^-1 * X with D = M(10,20,30): the first triple is toEuler(D^-1), the second X.
  const Mat3 d = TorqueEulerMatrix({10, 20, 30});
  const Mat3 x = TorqueEulerMatrix({0, 90, 0});
  EulerDeg a, b;
  const Mat3 d_inverse = d.transpose();
  ReadableEulerPair(d_inverse * x, &d_inverse, 0.002, &a, &b);
  EXPECT_LT(RadToDeg(AngleBetween(Quat(TorqueEulerMatrix(a)), Quat(d_inverse))), 1e-6);
  EXPECT_NEAR(b.x, 0.0, 1e-6);
  EXPECT_NEAR(b.y, 90.0, 1e-6);
  EXPECT_NEAR(b.z, 0.0, 1e-6);
}

TEST(ReadableEulerPair, SnapsOnlyWithinTheBudget) {
  EulerDeg a, b;
  // 89.9999 is 0.0001 degrees from 90: snapping costs 0.0001 degrees, under budget.
  ReadableEulerPair(TorqueEulerMatrix({0, 89.9999, 0}), nullptr, 0.002, &a, &b);
  EXPECT_EQ(b.y, 90.0);
  // 89.995 is within 0.01 of 90 but snapping would cost 0.005 degrees: over a 0.002 budget.
  ReadableEulerPair(TorqueEulerMatrix({0, 89.995, 0}), nullptr, 0.002, &a, &b);
  EXPECT_NEAR(b.y, 89.995, 1e-9);
  // ... and under a 0.01 budget it snaps.
  ReadableEulerPair(TorqueEulerMatrix({0, 89.995, 0}), nullptr, 0.01, &a, &b);
  EXPECT_EQ(b.y, 90.0);
}

TEST(ParseSourcePose, AcceptsTheThreeFormsAndRejectsOthers) {
  SourcePoseKind kind;
  std::int64_t frame = -1;
  ASSERT_TRUE(ParseSourcePose("rest", &kind, &frame).ok());
  EXPECT_EQ(kind, SourcePoseKind::kRest);
  ASSERT_TRUE(ParseSourcePose("auto", &kind, &frame).ok());
  EXPECT_EQ(kind, SourcePoseKind::kAuto);
  ASSERT_TRUE(ParseSourcePose("frame:12", &kind, &frame).ok());
  EXPECT_EQ(kind, SourcePoseKind::kFrame);
  EXPECT_EQ(frame, 12);
  for (const char* bad : {"frame:", "frame:-1", "frame:1x", "Rest", "", "frame:99999999999999999999"}) {
    EXPECT_FALSE(ParseSourcePose(bad, &kind, &frame).ok()) << bad;
  }
}

}  // namespace
}  // namespace bvhfit
