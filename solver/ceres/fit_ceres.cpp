// Inside libbvhfit_ceres.so (src/module.h): the Ceres problem of FitAlignments
// (solver/fit.cpp holds the closed form it starts from and the residuals after it).
#include "solver/fit_ceres.h"

#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <chrono>

#include "solver/ceres_quat.h"
#include "solver/cost_functors.h"

namespace bvhfit {

Status RefineAlignmentsWithCeres(const CeresFitInput& in, AlignmentFit* out) {
  const std::vector<AlignmentNode>& nodes = *in.nodes;
  const FitOptions& options = *in.options;
  const std::vector<bool>& twist_free = *in.twist_free;
  const std::vector<Vec3>& limb = *in.limb;
  const std::vector<bool>& has_twist_reference = *in.has_twist_reference;
  const std::vector<Quat>& twist_reference = *in.twist_reference;
  const int n = static_cast<int>(nodes.size());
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
  return Status::Ok();
}

}  // namespace bvhfit
