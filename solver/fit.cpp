// The alignment fit: closed-form initialisation, then one Ceres problem over every
// mapped target node's world alignment A (solver/ceres/fit_ceres.cpp, in the module
// libbvhfit_ceres.so).
#include <cmath>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "solver/fit_ceres.h"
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

namespace {

// Parents before children, and matched, finite directions; else an error naming the node.
Status CheckAlignmentNodes(const std::vector<AlignmentNode>& nodes) {
  const int n = static_cast<int>(nodes.size());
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

  return Status::Ok();
}

// What the closed form leaves for the refinement: which nodes' twist is free, about which
// limb direction, and the reference a twist-from-spread node keeps.
struct ClosedFormTwist {
  std::vector<bool> twist_free;
  std::vector<Vec3> limb;  // the direction a twist-free node's twist is about
  std::vector<bool> has_twist_reference;
  std::vector<Quat> twist_reference;
};

// Closed form, parents first, so each single-child node can start from its parent's A.
// For consistent data (the same limb directions up to one rotation per node) this is
// already the optimum; Ceres then only polishes inconsistent real rigs.
void ClosedFormAlignments(const std::vector<AlignmentNode>& nodes, AlignmentFit* out, ClosedFormTwist* state) {
  const int n = static_cast<int>(nodes.size());
  state->twist_free.assign(n, true);
  state->limb.assign(n, Vec3::Zero());
  state->has_twist_reference.assign(n, false);
  state->twist_reference.assign(n, Quat::Identity());
  for (int i = 0; i < n; ++i) {
    const AlignmentNode& node = nodes[i];
    const Quat parent_alignment = node.parent >= 0 ? out->world_alignment[node.parent] : Quat::Identity();
    const int k = static_cast<int>(node.target_dirs.size());
    double spread = 0.0;
    Quat a = parent_alignment;
    if (node.has_frame) {
      out->world_alignment[i] = node.frame_alignment.normalized();
      out->twist[i] = "body frame (side and up, exact)";
      state->twist_free[i] = false;
      continue;
    }
    if (k == 1 && node.twist_target_dirs.size() >= 2 &&
        node.twist_target_dirs.size() == node.twist_source_dirs.size()) {
      double twist_spread = 0.0;
      const Quat base = Kabsch(node.twist_target_dirs, node.twist_source_dirs, &twist_spread);
      if (twist_spread > kMinSpread) {
        a = ShortestArcFrom(base, node.target_dirs[0], node.source_dirs[0]);
        state->limb[i] = node.target_dirs[0];
        state->has_twist_reference[i] = true;
        state->twist_reference[i] = base;
        out->twist[i] = fmt::format("mean of {} children, twist from their spread", node.twist_target_dirs.size());
        out->world_alignment[i] = a;
        continue;
      }
    }
    if (k >= 2) a = Kabsch(node.target_dirs, node.source_dirs, &spread);
    if (k >= 2 && spread > kMinSpread) {
      out->twist[i] = fmt::format("children ({} mapped)", k);
      state->twist_free[i] = false;
    } else if (k >= 1) {
      // One child, or children along one line (parallel or opposite): the principal
      // axis of H = sum s t^T (H = sigma u v^T) is the one direction they fix.
      Vec3 t = node.target_dirs[0], s = node.source_dirs[0];
      if (k >= 2) PrincipalAxes(node.target_dirs, node.source_dirs, &t, &s);
      a = ShortestArcFrom(parent_alignment, t.normalized(), s.normalized());
      state->limb[i] = t.normalized();
      out->twist[i] = k == 1 ? "one child: minimal twist from parent" : "parallel children: minimal twist from parent";
      if (node.parent < 0) out->twist[i] = "one child: minimal rotation from rest (root)";
    } else if (node.has_tip) {
      a = ShortestArcFrom(parent_alignment, node.target_tip_dir, node.source_tip_dir);
      state->limb[i] = node.target_tip_dir;
      out->twist[i] = "leaf: End Site direction, minimal twist from parent";
    } else {
      out->twist[i] = "leaf: follows parent";
    }
    out->world_alignment[i] = a;
  }
}

// Each node's worst angle between its aligned target directions (or tip) and the source's.
void ResidualsDeg(const std::vector<AlignmentNode>& nodes, AlignmentFit* out) {
  const int n = static_cast<int>(nodes.size());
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
}

}  // namespace

Status FitAlignments(const std::vector<AlignmentNode>& nodes, const FitOptions& options, AlignmentFit* out) {
  const int n = static_cast<int>(nodes.size());
  out->world_alignment.assign(n, Quat::Identity());
  out->residual_deg.assign(n, 0.0);
  out->twist.assign(n, "");
  out->iterations = 0;
  out->solve_ms = 0.0;
  if (Status s = CheckAlignmentNodes(nodes); !s) return s;
  ClosedFormTwist state;
  ClosedFormAlignments(nodes, out, &state);
  if (options.use_ceres && n > 0) {
    // Ceres runs in libbvhfit_ceres.so (solver/fit_ceres.h), loaded on the first fit.
    const void* table = nullptr;
    if (Status s = LoadModuleTable(kCeresModuleFile, kCeresFactory, sizeof(CeresFitModule), "fit: the solve", &table);
        !s) {
      return s;
    }
    const CeresFitInput input{&nodes,          &options, &state.twist_free, &state.limb, &state.has_twist_reference,
                              &state.twist_reference};
    if (Status s = static_cast<const CeresFitModule*>(table)->refine(input, out); !s) return s;
  }
  ResidualsDeg(nodes, out);
  return Status::Ok();
}

void PrefetchCeresModule() {
  const void* table = nullptr;
  (void)LoadModuleTable(kCeresModuleFile, kCeresFactory, sizeof(CeresFitModule), "fit: the solve", &table);
}

}  // namespace bvhfit
