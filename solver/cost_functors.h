// The solver's residuals: small templated functors for ceres::AutoDiffCostFunction.
// Quaternion blocks are Ceres' w,x,y,z order (solver/ceres_quat.h converts).
// Internal to solver/ (and its tests): Ceres stays out of public headers.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include "src/conventions.h"

namespace bvhfit {

// E = A_p^-1 * A_T (w,x,y,z): a node's alignment relative to its parent's, which the
// twist prior and the follow-parent residual both constrain. A_p^-1 is the conjugate of
// the unit quaternion A_p.
template <typename T>
void RelativeToParent(const T* const parent_wxyz, const T* const child_wxyz, T relative_wxyz[4]) {
  const T parent_conj[4] = {parent_wxyz[0], -parent_wxyz[1], -parent_wxyz[2], -parent_wxyz[3]};
  ceres::QuaternionProduct(parent_conj, child_wxyz, relative_wxyz);
}

// Limb direction residual for one mapped child (or a leaf's tip).
//
// A is the world alignment of target node T (unit quaternion, w,x,y,z). The aligned
// target rest segment is A * d_target, d_target = (p_child - p_T) / |p_child - p_T| in
// the target's rest world. The source segment in the reference pose, taken into target
// axes by C, is d_source (unit). After retargeting, the target segment at the reference
// frame is exactly A * d_target (unmapped nodes between keep their rest locals), so
//
//     r = weight * (A * d_target - d_source)        (3 residuals)
//
// and |r| = weight * 2 sin(theta / 2), theta the angle between the two directions:
// zero exactly when the limb points where the source's does. One such residual fixes
// A up to a twist about d_source; two non-parallel ones fix it completely.
struct DirectionCost {
  DirectionCost(const Vec3& target_dir, const Vec3& source_dir, double weight)
      : target_dir_(target_dir), source_dir_(source_dir), weight_(weight) {}

  template <typename T>
  bool operator()(const T* const alignment_wxyz, T* residual) const {
    const T d[3] = {T(target_dir_.x()), T(target_dir_.y()), T(target_dir_.z())};
    T rotated[3];
    ceres::QuaternionRotatePoint(alignment_wxyz, d, rotated);
    residual[0] = T(weight_) * (rotated[0] - T(source_dir_.x()));
    residual[1] = T(weight_) * (rotated[1] - T(source_dir_.y()));
    residual[2] = T(weight_) * (rotated[2] - T(source_dir_.z()));
    return true;
  }

  static ceres::CostFunction* Create(const Vec3& target_dir, const Vec3& source_dir, double weight) {
    return new ceres::AutoDiffCostFunction<DirectionCost, 3, 4>(
        new DirectionCost(target_dir, source_dir, weight));
  }

  const Vec3 target_dir_;
  const Vec3 source_dir_;
  const double weight_;
};

// Minimal relative twist: keeps A_T's twist about its limb equal to the parent's.
//
// With E = A_p^-1 * A_T (the node's rotation relative to its parent's alignment, acting
// on target rest-world vectors) and d the node's limb direction in the target's rest
// world, the swing-twist split E = swing * twist(d) has twist angle
// 2 atan2(E.xyz . d, E.w). The residual is its sine part, sign-fixed so that q and -q
// (the same rotation) agree:
//
//     r = weight * 2 * sign(E.w) * (E.xyz . d)      (1 residual)
//
// A single child's direction leaves a 1-dof twist of A_T about the limb free (that
// node's gauge). Of all A_T with A_T d = s, exactly one has r = 0: the pure swing
// A_T = shortest_arc(A_p d -> s) * A_p, whose axis is perpendicular to d; it is also
// the one closest to A_p. Because it and the direction residuals vanish together, the
// prior does not bias the direction at all (a full 3-dof prior would pull it by
// ~weight^2).
struct TwistPriorCost {
  TwistPriorCost(const Vec3& limb_dir, double weight) : limb_dir_(limb_dir), weight_(weight) {}

  template <typename T>
  bool operator()(const T* const parent_wxyz, const T* const child_wxyz, T* residual) const {
    T relative[4];
    RelativeToParent(parent_wxyz, child_wxyz, relative);
    residual[0] = TwistResidual(relative, limb_dir_, weight_);
    return true;
  }

  template <typename T>
  static T TwistResidual(const T relative[4], const Vec3& limb, double weight) {
    const T sign = relative[0] < T(0) ? T(-1) : T(1);
    return T(2.0 * weight) * sign * (relative[1] * limb.x() + relative[2] * limb.y() + relative[3] * limb.z());
  }

  static ceres::CostFunction* Create(const Vec3& limb_dir, double weight) {
    return new ceres::AutoDiffCostFunction<TwistPriorCost, 1, 4, 4>(new TwistPriorCost(limb_dir, weight));
  }

  const Vec3 limb_dir_;
  const double weight_;
};

// The same prior against a constant parent alignment: the mapped root's "parent" is the
// identity (the smallest rotation of the rest pose).
struct TwistPriorToConstantCost {
  TwistPriorToConstantCost(const Quat& parent, const Vec3& limb_dir, double weight)
      : parent_(parent), limb_dir_(limb_dir), weight_(weight) {}

  template <typename T>
  bool operator()(const T* const child_wxyz, T* residual) const {
    const T parent[4] = {T(parent_.w()), T(parent_.x()), T(parent_.y()), T(parent_.z())};
    T relative[4];
    RelativeToParent(parent, child_wxyz, relative);
    residual[0] = TwistPriorCost::TwistResidual(relative, limb_dir_, weight_);
    return true;
  }

  static ceres::CostFunction* Create(const Quat& parent, const Vec3& limb_dir, double weight) {
    return new ceres::AutoDiffCostFunction<TwistPriorToConstantCost, 1, 4>(
        new TwistPriorToConstantCost(parent, limb_dir, weight));
  }

  const Quat parent_;
  const Vec3 limb_dir_;
  const double weight_;
};

// A node with nothing to compare (a leaf without End Sites on both sides) follows its
// parent: the whole relative rotation E = A_p^-1 A_T is pulled to identity,
//
//     r = weight * 2 * sign(E.w) * E.xyz            (3 residuals, |r| = 2 w sin(phi/2)).
struct FollowParentCost {
  explicit FollowParentCost(double weight) : weight_(weight) {}

  template <typename T>
  bool operator()(const T* const parent_wxyz, const T* const child_wxyz, T* residual) const {
    T relative[4];
    RelativeToParent(parent_wxyz, child_wxyz, relative);
    const T sign = relative[0] < T(0) ? T(-1) : T(1);
    for (int i = 0; i < 3; ++i) residual[i] = T(2.0 * weight_) * sign * relative[i + 1];
    return true;
  }

  static ceres::CostFunction* Create(double weight) {
    return new ceres::AutoDiffCostFunction<FollowParentCost, 3, 4, 4>(new FollowParentCost(weight));
  }

  const double weight_;
};

}  // namespace bvhfit
