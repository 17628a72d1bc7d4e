// The alignment fit: closed-form initialisation, then one Ceres problem over every
// mapped target node's world alignment A.
#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <chrono>
#include <cmath>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "solver/ceres_quat.h"
#include "solver/cost_functors.h"
#include "solver/solve.h"

namespace bvhfit {
namespace {

// The rotation R minimising sum |R t_i - s_i|^2 (Kabsch / Wahba): with H = sum s_i t_i^T
// = U S V^T, R = U diag(1, 1, det(U V^T)) V^T. `second_over_first` reports how well the
// pairs fix the twist (the second singular value relative to the first: 0 when every
// pair is parallel).
Quat Kabsch(const std::vector<Vec3>& target_dirs, const std::vector<Vec3>& source_dirs, double* second_over_first) {
  Mat3 h = Mat3::Zero();
  for (size_t i = 0; i < target_dirs.size(); ++i) h += source_dirs[i] * target_dirs[i].transpose();
  const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 u = svd.matrixU(), v = svd.matrixV();
  Mat3 fix = Mat3::Identity();
  fix(2, 2) = (u * v.transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Vector3d sv = svd.singularValues();
  *second_over_first = sv(0) > 0 ? sv(1) / sv(0) : 0.0;
  return Quat(Mat3(u * fix * v.transpose())).normalized();
}

// The dominant right and left singular vectors of H = sum s_i t_i^T: the target and
// source directions that a set of (nearly) collinear pairs agrees on.
void PrincipalAxes(const std::vector<Vec3>& target_dirs, const std::vector<Vec3>& source_dirs, Vec3* target,
                   Vec3* source) {
  Mat3 h = Mat3::Zero();
  for (size_t i = 0; i < target_dirs.size(); ++i) h += source_dirs[i] * target_dirs[i].transpose();
  const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *target = svd.matrixV().col(0);
  *source = svd.matrixU().col(0);
}

// The rotation closest to `base` that sends target_dir onto source_dir (both unit): the
// shortest arc from base * target_dir to source_dir, composed after base. This is the
// minimal-twist solution the TwistPriorCost converges to for a single child.
Quat ShortestArcFrom(const Quat& base, const Vec3& target_dir, const Vec3& source_dir) {
  const Vec3 from = base * target_dir;
  return (Quat::FromTwoVectors(from, source_dir) * base).normalized();
}

double AngleDeg(const Vec3& a, const Vec3& b) { return RadToDeg(DirectionAngle(a, b)); }

// Children whose directions span less than this (second singular value over the first)
// do not fix the twist: the node gets the minimal-twist prior instead.
constexpr double kMinSpread = 1e-3;

// Ceres aborts (a CHECK, not an error) on a NaN residual or parameter: every input
// direction must be finite before it gets there.
bool DirectionsAreFinite(const AlignmentNode& node) {
  auto unit = [](const Vec3& d) { return d.allFinite(); };
  for (const Vec3& d : node.target_dirs) if (!unit(d)) return false;
  for (const Vec3& d : node.source_dirs) if (!unit(d)) return false;
  return !node.has_tip || (unit(node.target_tip_dir) && unit(node.source_tip_dir));
}

}  // namespace

Status FitAlignments(const std::vector<AlignmentNode>& nodes, const FitOptions& options, AlignmentFit* out) {
  const int n = static_cast<int>(nodes.size());
  out->world_alignment.assign(n, Quat::Identity());
  out->residual_deg.assign(n, 0.0);
  out->twist.assign(n, "");
  out->iterations = 0;
  out->solve_ms = 0.0;
  for (int i = 0; i < n; ++i) {
    if (nodes[i].parent >= i) return Status::Error(fmt::format("fit: node {} has parent {} (must be < index)", i, nodes[i].parent));
    if (nodes[i].target_dirs.size() != nodes[i].source_dirs.size()) {
      return Status::Error(fmt::format("fit: node {} has unmatched direction lists", i));
    }
    if (!DirectionsAreFinite(nodes[i])) {
      return Status::Error(fmt::format("fit: node {} (target {}) has a direction that is not finite (NaN or infinite)",
                                       i, nodes[i].target));
    }
  }

  // Closed form, parents first, so each single-child node can start from its parent's A.
  // For consistent data (the same limb directions up to one rotation per node) this is
  // already the optimum; Ceres then only polishes inconsistent real rigs.
  std::vector<bool> twist_free(n, true);
  std::vector<Vec3> limb(n, Vec3::Zero());  // the direction a twist-free node's twist is about
  std::vector<bool> has_twist_reference(n, false);
  std::vector<Quat> twist_reference(n, Quat::Identity());
  for (int i = 0; i < n; ++i) {
    const AlignmentNode& node = nodes[i];
    const Quat parent_alignment = node.parent >= 0 ? out->world_alignment[node.parent] : Quat::Identity();
    const int k = static_cast<int>(node.target_dirs.size());
    double spread = 0.0;
    Quat a = parent_alignment;
    if (node.has_frame) {
      out->world_alignment[i] = node.frame_alignment.normalized();
      out->twist[i] = "body frame (side and up, exact)";
      twist_free[i] = false;
      continue;
    }
    if (k == 1 && node.twist_target_dirs.size() >= 2 &&
        node.twist_target_dirs.size() == node.twist_source_dirs.size()) {
      double twist_spread = 0.0;
      const Quat base = Kabsch(node.twist_target_dirs, node.twist_source_dirs, &twist_spread);
      if (twist_spread > kMinSpread) {
        a = ShortestArcFrom(base, node.target_dirs[0], node.source_dirs[0]);
        limb[i] = node.target_dirs[0];
        has_twist_reference[i] = true;
        twist_reference[i] = base;
        out->twist[i] = fmt::format("mean of {} children, twist from their spread", node.twist_target_dirs.size());
        out->world_alignment[i] = a;
        continue;
      }
    }
    if (k >= 2) a = Kabsch(node.target_dirs, node.source_dirs, &spread);
    if (k >= 2 && spread > kMinSpread) {
      out->twist[i] = fmt::format("children ({} mapped)", k);
      twist_free[i] = false;
    } else if (k >= 1) {
      // One child, or children along one line (parallel or opposite): the principal
      // axis of H = sum s t^T (H = sigma u v^T) is the one direction they fix.
      Vec3 t = node.target_dirs[0], s = node.source_dirs[0];
      if (k >= 2) PrincipalAxes(node.target_dirs, node.source_dirs, &t, &s);
      a = ShortestArcFrom(parent_alignment, t.normalized(), s.normalized());
      limb[i] = t.normalized();
      out->twist[i] = k == 1 ? "one child: minimal twist from parent" : "parallel children: minimal twist from parent";
      if (node.parent < 0) out->twist[i] = "one child: minimal rotation from rest (root)";
    } else if (node.has_tip) {
      a = ShortestArcFrom(parent_alignment, node.target_tip_dir, node.source_tip_dir);
      limb[i] = node.target_tip_dir;
      out->twist[i] = "leaf: End Site direction, minimal twist from parent";
    } else {
      out->twist[i] = "leaf: follows parent";
    }
    out->world_alignment[i] = a;
  }

  if (options.use_ceres && n > 0) {
    // Gauge: the residuals compare world directions, so there is no global gauge (the
    // source's directions are absolute). Each node with a single child (or parallel
    // children, or a tip only) keeps a 1-dof twist about its limb that no direction sees;
    // TwistPriorCost fixes it to the minimal rotation relative to the parent. Nodes
    // without any direction (leaves with nothing to compare) follow their parent
    // (FollowParentCost). Nodes with several non-parallel children have no free
    // direction and get no prior.
    std::vector<CeresQuat> blocks(n);
    for (int i = 0; i < n; ++i) blocks[i] = ToCeresQuat(out->world_alignment[i]);
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    ceres::QuaternionManifold manifold;
    for (int i = 0; i < n; ++i) {
      const AlignmentNode& node = nodes[i];
      problem.AddParameterBlock(blocks[i].wxyz, 4, &manifold);
      if (node.has_frame) {
        problem.SetParameterBlockConstant(blocks[i].wxyz);  // exact: nothing to refine
        continue;
      }
      for (size_t j = 0; j < node.target_dirs.size(); ++j) {
        problem.AddResidualBlock(DirectionCost::Create(node.target_dirs[j], node.source_dirs[j], 1.0),
                                 new ceres::HuberLoss(options.huber_scale), blocks[i].wxyz);
      }
      if (node.target_dirs.empty() && node.has_tip) {
        problem.AddResidualBlock(DirectionCost::Create(node.target_tip_dir, node.source_tip_dir, options.tip_weight),
                                 new ceres::HuberLoss(options.huber_scale), blocks[i].wxyz);
      }
      if (!twist_free[i]) continue;  // several children fix A completely
      const double w = options.twist_prior_weight;
      if (has_twist_reference[i]) {
        problem.AddResidualBlock(TwistPriorToConstantCost::Create(twist_reference[i], limb[i], w), nullptr,
                                 blocks[i].wxyz);
      } else if (limb[i].norm() > 0.5) {
        if (node.parent >= 0 && twist_free[node.parent]) {
          problem.AddResidualBlock(TwistPriorCost::Create(limb[i], w), nullptr, blocks[node.parent].wxyz,
                                   blocks[i].wxyz);
        } else {
          // A parent fixed by its own children is the twist reference as it stands (its
          // closed form): a child whose data fights its prior must not pull it.
          const Quat reference = node.parent >= 0 ? out->world_alignment[node.parent] : Quat::Identity();
          problem.AddResidualBlock(TwistPriorToConstantCost::Create(reference, limb[i], w), nullptr, blocks[i].wxyz);
        }
      } else if (node.parent >= 0) {
        problem.AddResidualBlock(FollowParentCost::Create(w), nullptr, blocks[node.parent].wxyz, blocks[i].wxyz);
      } else {
        problem.SetParameterBlockConstant(blocks[i].wxyz);  // a lone root with nothing: identity
      }
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    solver_options.logging_type = ceres::SILENT;
    solver_options.max_num_iterations = 100;
    // Consistent data start at the optimum (closed form) and stop at once. On real rigs
    // the Huber tails make LM converge only linearly near the end; a relative cost change
    // of 1e-9 is far below anything visible (angles move by ~1e-5 degrees).
    solver_options.function_tolerance = 1e-9;
    solver_options.gradient_tolerance = 1e-12;
    solver_options.parameter_tolerance = 1e-12;
    solver_options.num_threads = 1;
    ceres::Solver::Summary summary;
    const auto start = std::chrono::steady_clock::now();
    ceres::Solve(solver_options, &problem, &summary);
    out->solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    out->iterations = static_cast<int>(summary.iterations.size());
    if (!summary.IsSolutionUsable()) return Status::Error("fit: the solver failed: " + summary.message);
    for (int i = 0; i < n; ++i) out->world_alignment[i] = FromCeresQuat(blocks[i].wxyz);
  }

  for (int i = 0; i < n; ++i) {
    const AlignmentNode& node = nodes[i];
    double worst = 0.0;
    for (size_t j = 0; j < node.target_dirs.size(); ++j) {
      worst = std::max(worst, AngleDeg(out->world_alignment[i] * node.target_dirs[j], node.source_dirs[j]));
    }
    if (node.target_dirs.empty() && node.has_tip) {
      worst = AngleDeg(out->world_alignment[i] * node.target_tip_dir, node.source_tip_dir);
    }
    out->residual_deg[i] = worst;
  }
  return Status::Ok();
}

}  // namespace bvhfit
