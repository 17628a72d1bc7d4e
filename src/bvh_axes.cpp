#include "src/bvh_axes.h"

#include <cmath>

#include <fmt/format.h>

namespace bvhfit {
namespace {

// Channel kind (0 position, 1 rotation, 2 scale) and axis (0 X, 1 Y, 2 Z).
int Kind(BvhChannel c) { return static_cast<int>(c) / 3; }
int Axis(BvhChannel c) { return static_cast<int>(c) % 3; }
BvhChannel Channel(int kind, int axis) { return static_cast<BvhChannel>(kind * 3 + axis); }

// For a signed permutation: U e_a = sign[a] e_target[a].
bool SignedPermutation(const Mat3& u, int target[3], double sign[3]) {
  for (int a = 0; a < 3; ++a) {
    int found = -1;
    for (int b = 0; b < 3; ++b) {
      const double v = u(b, a);
      if (std::abs(std::abs(v) - 1.0) < 1e-9) {
        if (found >= 0) return false;
        found = b;
        sign[a] = v > 0 ? 1.0 : -1.0;
      } else if (std::abs(v) > 1e-9) {
        return false;
      }
    }
    if (found < 0) return false;
    target[a] = found;
  }
  return target[0] != target[1] && target[1] != target[2] && target[0] != target[2] && u.determinant() > 0;
}

}  // namespace

Status ChangeBvhAxes(const Mat3& u, RawBvh* bvh) {
  int target[3];
  double sign[3];
  if (!SignedPermutation(u, target, sign)) {
    return Status::Error("the axis change is not a proper signed permutation (one +-1 per row and column, det +1)");
  }
  for (BvhJoint& joint : bvh->joints) {
    joint.offset = u * joint.offset;
    for (Vec3& e : joint.end_sites) e = u * e;
    for (size_t k = 0; k < joint.channels.size(); ++k) {
      const BvhChannel c = joint.channels[k];
      const int a = Axis(c);
      joint.channels[k] = Channel(Kind(c), target[a]);
      if (Kind(c) == 2 || sign[a] > 0) continue;  // scales have no sign
      const int column = joint.first_column + static_cast<int>(k);
      for (std::int64_t f = 0; f < bvh->num_frames; ++f) {
        double& v = bvh->Row(f)[column];
        v = -v;
      }
    }
  }
  return Status::Ok();
}

Status ApplySourceUp(const std::string& source_up, RawBvh* bvh, std::string* note) {
  bool convert = false;
  std::string why;
  if (source_up == "y") {
    why = "--source-up y: motion kept as read";
  } else if (source_up == "z") {
    convert = true;
    why = "--source-up z: Z-up source turned Y-up, (x,y,z) -> (x,z,-y)";
  } else if (source_up == "auto") {
    const UpAxisGuess guess = GuessBvhUpAxis(*bvh);
    convert = guess.axis == 2 && guess.sign > 0;
    why = fmt::format("--source-up auto: {} ({}) -> {}", guess.Name(), guess.reason,
                      convert ? "Z-up source turned Y-up, (x,y,z) -> (x,z,-y)" : "kept as read");
  } else {
    return Status::Error(fmt::format("--source-up {}: expected y, z or auto", source_up));
  }
  if (convert) {
    if (Status s = ChangeBvhAxes(YUpFromZUp(), bvh); !s) return s;
  }
  if (note) *note = why;
  return Status::Ok();
}

}  // namespace bvhfit
