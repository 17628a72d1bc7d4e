// The only conversions between Eigen quaternions and number arrays (conventions.h:
// Eigen stores x,y,z,w but its constructor takes w,x,y,z). glTF and the JSON reports
// use x,y,z,w order. Round-trip tested in tests/rig_quat_io_test.cpp.
#pragma once

#include <array>

#include "src/conventions.h"

namespace bvhfit {

// glTF order: [x, y, z, w].
inline Quat QuatFromXyzw(double x, double y, double z, double w) { return Quat(w, x, y, z); }
inline Quat QuatFromXyzw(const std::array<double, 4>& xyzw) { return Quat(xyzw[3], xyzw[0], xyzw[1], xyzw[2]); }
inline std::array<double, 4> QuatToXyzw(const Quat& q) { return {q.x(), q.y(), q.z(), q.w()}; }

// Ceres order: [w, x, y, z].
inline Quat QuatFromWxyz(const std::array<double, 4>& wxyz) { return Quat(wxyz[0], wxyz[1], wxyz[2], wxyz[3]); }
inline std::array<double, 4> QuatToWxyz(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }

}  // namespace bvhfit
