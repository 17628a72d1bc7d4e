// The one place where bvhfit's quaternions (Eigen: stored x,y,z,w) meet Ceres' parameter
// blocks (stored w,x,y,z, the order ceres/rotation.h and ceres::QuaternionManifold use).
// Nothing else in the solver indexes a quaternion by number; round trip tested in
// tests/solver_ceres_quat_test.cpp.
#pragma once

#include "src/conventions.h"

namespace bvhfit {

// A Ceres quaternion parameter block: w,x,y,z.
struct CeresQuat {
  double wxyz[4] = {1.0, 0.0, 0.0, 0.0};
};

inline CeresQuat ToCeresQuat(const Quat& q) {
  CeresQuat out;
  out.wxyz[0] = q.w();
  out.wxyz[1] = q.x();
  out.wxyz[2] = q.y();
  out.wxyz[3] = q.z();
  return out;
}

// Normalised: the manifold keeps blocks unit, but a caller may pass a raw block.
inline Quat FromCeresQuat(const double wxyz[4]) {
  return Quat(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized();
}

}  // namespace bvhfit
