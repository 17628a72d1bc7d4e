// The one place that fixes bvhfit's math conventions. Every other header refers here.
//
// - Vectors are column vectors; rotations act as `v' = R * v`.
// - Right-handed frames. A transform named `a_from_b` maps coordinates in frame b to
//   frame a. Skeletons compose `world_from_joint = world_from_parent * parent_from_joint`.
// - Angles are radians inside the library. Degrees exist only at file boundaries
//   (BVH channels, cfg Euler triples, reports), converted with DegToRad/RadToDeg.
// - Lengths keep the units of the file they came from (BVH: whatever the author used,
//   usually cm or inches; glTF: metres). Scale factors between files are explicit.
// - Quaternions are Eigen::Quaterniond (unit). Eigen stores x,y,z,w but its constructor
//   takes (w,x,y,z); never index one by number outside src/quat_io.h, which has the
//   only conversions to and from arrays and is round-trip tested.
// - BVH rotation channels are intrinsic rotations applied in file order: channels
//   "Zrotation Xrotation Yrotation" give R = Rz * Rx * Ry.
// - Up axis: BVH and glTF are Y-up. A target may be Z-up (Torque). The axis change C
//   is an explicit rotation `target_from_source_axes` passed to whoever needs it.
//   A Z-up source BVH is turned Y-up once, right after reading (YUpFromZUp below,
//   src/bvh_axes.h `--source-up`); everything after that sees a Y-up source.
// - Skeletons are depth-first arrays: parent < index, kNoParent = -1 for roots.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bvhfit {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

constexpr int kNoParent = -1;
constexpr double kPi = 3.14159265358979323846;

inline double DegToRad(double degrees) { return degrees * (kPi / 180.0); }
inline double RadToDeg(double radians) { return radians * (180.0 / kPi); }

// Rigid transform without scale: p' = rotation * p + translation.
struct Transform {
  Quat rotation = Quat::Identity();
  Vec3 translation = Vec3::Zero();

  static Transform Identity() { return Transform{}; }
  Vec3 Apply(const Vec3& p) const { return rotation * p + translation; }
  Transform operator*(const Transform& rhs) const {
    return Transform{(rotation * rhs.rotation).normalized(), rotation * rhs.translation + translation};
  }
  Transform Inverse() const {
    const Quat inv = rotation.conjugate();
    return Transform{inv, -(inv * translation)};
  }
};

// Elementary counter-clockwise rotations about the principal axes (radians).
inline Quat RotX(double radians) { return Quat(Eigen::AngleAxisd(radians, Vec3::UnitX())); }
inline Quat RotY(double radians) { return Quat(Eigen::AngleAxisd(radians, Vec3::UnitY())); }
inline Quat RotZ(double radians) { return Quat(Eigen::AngleAxisd(radians, Vec3::UnitZ())); }

// Geodesic angle between two rotations, radians in [0, pi]. q and -q are equal.
inline double AngleBetween(const Quat& a, const Quat& b) {
  const double d = std::abs(a.normalized().dot(b.normalized()));
  return 2.0 * std::acos(std::min(1.0, d));
}

// Angle between two directions, radians; 0 when either is (near) zero length.
inline double DirectionAngle(const Vec3& a, const Vec3& b) {
  const double na = a.norm(), nb = b.norm();
  if (na < 1e-12 || nb < 1e-12) return 0.0;
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Axis conversions between up conventions (proper rotations, det +1).
// Torque's C: BVH Y-up to Z-up, (x,y,z) -> (-x, z, y). See ../shared/docs/cfg-format.md.
inline Mat3 TorqueZUpFromYUp() {
  Mat3 c;
  c << -1, 0, 0,
        0, 0, 1,
        0, 1, 0;
  return c;
}

// A Z-up BVH source (Blender, MakeHuman MHX) to Y-up: -90 degrees about X,
// (x,y,z) -> (x, z, -y). +Z up becomes +Y up and Blender's -Y forward becomes +Z, glTF's
// forward (the same change Blender's own glTF exporter makes).
inline Mat3 YUpFromZUp() {
  Mat3 u;
  u << 1, 0, 0,
       0, 0, 1,
       0, -1, 0;
  return u;
}

}  // namespace bvhfit
