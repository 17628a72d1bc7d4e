#include "src/rig_measure.h"

#include <algorithm>
#include <limits>

#include <fmt/format.h>

namespace bvhfit {
namespace {

std::vector<int> Subtree(const Skeleton& s, int root) {
  std::vector<int> out{root};
  for (int i = root + 1; i < s.size(); ++i) {
    // Depth-first order: a subtree is a contiguous run after its root.
    int p = s.parents[i];
    while (p != kNoParent && p > root) p = s.parents[p];
    if (p == root) out.push_back(i);
    else break;
  }
  return out;
}

struct PelvisSplit {
  int pelvis = 0;
  int upper = -1;           // child subtree root of the upper body
  std::vector<int> legs;    // child subtree roots of the legs
};

PelvisSplit SplitAtPelvis(const Skeleton& s, const BodyParts& parts) {
  PelvisSplit split;
  if (parts.pelvis >= 0 && parts.pelvis < s.size() && parts.upper >= 0 && !parts.legs.empty()) {
    split.pelvis = parts.pelvis;
    split.upper = parts.upper;
    split.legs = parts.legs;
    return split;
  }
  split.pelvis = FindPelvis(s);
  size_t best = 0;
  for (int c : s.Children(split.pelvis)) {
    const size_t size = Subtree(s, c).size();
    if (size > best) {
      best = size;
      split.upper = c;
    }
  }
  for (int c : s.Children(split.pelvis)) {
    if (c != split.upper && !s.Children(c).empty()) split.legs.push_back(c);
  }
  return split;
}

}  // namespace

int FindPelvis(const Skeleton& s) {
  for (int i = 0; i < s.size(); ++i) {
    int deep = 0;
    for (int c : s.Children(i)) deep += s.Children(c).empty() ? 0 : 1;
    if (deep >= 2) return i;
  }
  for (int i = 0; i < s.size(); ++i) {
    if (s.Children(i).size() >= 3) return i;
  }
  return 0;
}

Vec3 GuessUpAxis(const Skeleton& s, std::string* reason) { return GuessUpAxis(s, BodyParts{}, reason); }

namespace {

// Where the legs hang, as a unit vector: the mean of each leg's direction from its first
// joint to its joint farthest from there, when every leg has a length and the mean is at
// least kLegsAgree long (the legs point one way: standing, not spread apart); else zero.
constexpr double kLegsAgree = 0.8;

Vec3 LegsHangDirection(const Skeleton& s, const std::vector<Vec3>& pos, const std::vector<int>& legs) {
  Vec3 sum = Vec3::Zero();
  for (int leg : legs) {
    Vec3 farthest = Vec3::Zero();
    for (int j : Subtree(s, leg)) {
      const Vec3 d = pos[j] - pos[leg];
      if (d.squaredNorm() > farthest.squaredNorm()) farthest = d;
    }
    if (farthest.norm() < 1e-12) return Vec3::Zero();
    sum += farthest.normalized();
  }
  const Vec3 mean = legs.empty() ? Vec3::Zero() : Vec3(sum / static_cast<double>(legs.size()));
  return mean.norm() >= kLegsAgree ? Vec3(mean.normalized()) : Vec3::Zero();
}

// Where the legs start: the pelvis joint, or, when the upper body and every leg start
// together at one point away from it, that point. A Blender bone's node sits at its head
// and its children at its tail: greenman's 'root' lies 0.88 behind the body, along the
// floor, where its spine and both legs start, and counting that bone into the leg made the
// leg 1.43 instead of 0.54 (auto scale 2.6x too large: the root lowered 1.1 into the floor,
// hops 2.6x too high).
Vec3 LegsAttachPoint(const std::vector<Transform>& world, const PelvisSplit& split) {
  const Vec3 pelvis = world[split.pelvis].translation;
  if (split.upper < 0 || split.legs.empty()) return pelvis;
  std::vector<Vec3> starts{world[split.upper].translation};
  for (int leg : split.legs) starts.push_back(world[leg].translation);
  double away = 0.0, spread = 0.0;
  for (const Vec3& p : starts) {
    away = std::max(away, (p - pelvis).norm());
    spread = std::max(spread, (p - starts.front()).norm());
  }
  // Together: within 1% of their distance from the pelvis joint.
  return away > 0.0 && spread <= 0.01 * away ? starts.front() : pelvis;
}

}  // namespace

Vec3 GuessUpAxis(const Skeleton& s, const BodyParts& parts, std::string* reason) {
  if (s.size() == 0) return Vec3::UnitY();
  const std::vector<Vec3> pos = RestWorldPositions(s);
  const PelvisSplit split = SplitAtPelvis(s, parts);
  // Legs that hang one way say where down is, for any legged body: a quadruped's spine
  // runs level, so its upper body lies ahead of its legs, not above them (Fox: +Z in a
  // Y-up scene), while its legs still hang down. Legs spread apart in the rest pose
  // (greenman's point 150 degrees apart) say nothing; the upper body decides then.
  const Vec3 hang = LegsHangDirection(s, pos, split.legs);
  if (hang.norm() > 0.5) {
    int axis = 0;
    hang.cwiseAbs().maxCoeff(&axis);
    Vec3 out = Vec3::Zero();
    out[axis] = hang[axis] < 0 ? 1.0 : -1.0;
    if (reason) {
      *reason = fmt::format("the legs of '{}' hang along {}{} (direction {:.2f} {:.2f} {:.2f})", s.names[split.pelvis],
                            hang[axis] > 0 ? '+' : '-', "XYZ"[axis], hang.x(), hang.y(), hang.z());
    }
    return out;
  }
  Vec3 up = Vec3::Zero();
  if (split.upper >= 0 && !split.legs.empty()) {
    Vec3 upper = Vec3::Zero(), legs = Vec3::Zero();
    const std::vector<int> up_joints = Subtree(s, split.upper);
    for (int j : up_joints) upper += pos[j];
    upper /= static_cast<double>(up_joints.size());
    int count = 0;
    for (int leg : split.legs) {
      for (int j : Subtree(s, leg)) {
        legs += pos[j];
        ++count;
      }
    }
    legs /= count;
    up = upper - legs;
  }
  if (up.norm() < 1e-12) {
    if (reason) *reason = "no pelvis with legs and an upper body found; assuming Y up";
    return Vec3::UnitY();
  }
  int axis = 0;
  up.cwiseAbs().maxCoeff(&axis);
  Vec3 out = Vec3::Zero();
  out[axis] = up[axis] > 0 ? 1.0 : -1.0;
  if (reason) {
    *reason = fmt::format("upper body of '{}' lies along {}{} from its legs (direction {:.2f} {:.2f} {:.2f})",
                          s.names[split.pelvis], up[axis] > 0 ? '+' : '-', "XYZ"[axis], up.x() / up.norm(),
                          up.y() / up.norm(), up.z() / up.norm());
  }
  return out;
}

Mat3 GuessTargetFromSourceAxes(const Rig& target, std::string* reason) {
  return GuessTargetFromSourceAxes(target, BodyParts{}, reason);
}

Mat3 GuessTargetFromSourceAxes(const Rig& target, const BodyParts& parts, std::string* reason) {
  std::string why;
  const Vec3 up = GuessUpAxis(target.skeleton, parts, &why);
  const bool z_up = std::abs(up.z()) > 0.5;
  // A BVH is read back as a source with YUpFromZUp (--source-up): writing one with its
  // inverse keeps the facing through a round trip and in every BVH viewer.
  const bool bvh = target.format == "bvh";
  if (reason) {
    *reason = fmt::format("{}: {} -> target {}", target.path, why,
                          !z_up ? "y-up (identity C)"
                          : bvh ? "z-up BVH (C = the inverse of --source-up z's turn, (x,y,z) -> (x,-z,y): facing "
                                  "kept as bvhfit, Blender and three.js read Z-up BVH)"
                                : "z-up (Torque C)");
  }
  if (!z_up) return Mat3::Identity();
  return ZUpTargetFromSourceAxes(target);
}

Mat3 ZUpTargetFromSourceAxes(const Rig& target) {
  return target.format == "bvh" ? Mat3(YUpFromZUp().transpose()) : TorqueZUpFromYUp();
}

double EstimateLegLength(const Skeleton& s, const Vec3& up) { return EstimateLegLength(s, BodyParts{}, up); }

double EstimateLegLength(const Skeleton& s, const BodyParts& parts, const Vec3& up) {
  if (s.size() == 0) return 0.0;
  const std::vector<Transform> world = RestWorld(s);
  const PelvisSplit split = SplitAtPelvis(s, parts);
  const Vec3 pelvis = LegsAttachPoint(world, split);
  double chain_best = 0.0;
  for (int leg : split.legs) {
    Vec3 prev = pelvis;
    int segments = 0;
    double length = 0.0;
    for (int j = leg; j != -1 && segments < 3;) {
      const double d = (world[j].translation - prev).norm();
      if (d > 1e-9) {
        length += d;
        ++segments;
        prev = world[j].translation;
      }
      // Follow the child with the largest subtree (the leg, not a helper twig).
      int next = -1;
      size_t best = 0;
      for (int c : s.Children(j)) {
        const size_t size = Subtree(s, c).size();
        if (size > best) {
          best = size;
          next = c;
        }
      }
      j = next;
    }
    chain_best = std::max(chain_best, length);
  }
  double lowest = std::numeric_limits<double>::infinity();
  for (int j = 0; j < s.size(); ++j) {
    lowest = std::min(lowest, world[j].translation.dot(up));
    if (j < static_cast<int>(s.end_sites.size())) {
      for (const Vec3& e : s.end_sites[j]) lowest = std::min(lowest, world[j].Apply(e).dot(up));
    }
  }
  const double height = pelvis.dot(up) - lowest;
  return std::max(chain_best, height);
}

}  // namespace bvhfit

namespace bvhfit {
namespace {

bool IsAncestor(const Skeleton& s, int ancestor, int joint) {
  for (int a = s.parents[joint]; a != kNoParent; a = s.parents[a]) {
    if (a == ancestor) return true;
  }
  return false;
}

}  // namespace

double MedianSegmentLength(const Skeleton& s, const std::vector<Transform>& world) {
  std::vector<double> lengths;
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.parents[j];
    if (p == kNoParent) continue;
    const double d = (world[j].translation - world[p].translation).norm();
    if (d > 1e-9) lengths.push_back(d);
  }
  if (lengths.empty()) return 0.0;
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  return lengths[lengths.size() / 2];
}

Vec3 LeafBoneTail(const Skeleton& s, const std::vector<Transform>& world, int joint, std::string* how) {
  const Vec3 head = world[joint].translation;
  if (joint < static_cast<int>(s.end_sites.size()) && !s.end_sites[joint].empty()) {
    if (how) *how = "End Site";
    return world[joint].Apply(s.end_sites[joint].front());
  }
  const int parent = s.parents[joint];
  const Vec3 own_y = world[joint].rotation * Vec3::UnitY();
  Vec3 axis = own_y;
  double parent_length = 0.0;
  if (parent != kNoParent) {
    const Vec3 from_parent = head - world[parent].translation;
    parent_length = from_parent.norm();
    const Vec3 parent_y = world[parent].rotation * Vec3::UnitY();
    if (parent_length > 1e-9 && parent_y.dot(from_parent / parent_length) < std::cos(DegToRad(25.0))) {
      axis = from_parent / parent_length;  // the rig does not aim bones along +Y
    }
  }
  if (parent_length > 1e-9) {
    int best = -1;
    double best_angle = DegToRad(25.0);
    for (int k = 0; k < s.size(); ++k) {
      if (k == joint || IsAncestor(s, joint, k) || IsAncestor(s, k, joint)) continue;
      const Vec3 v = world[k].translation - head;
      const double along = v.dot(axis);
      if (along < 0.2 * parent_length || along > 2.0 * parent_length) continue;
      const double angle = DirectionAngle(v, axis);
      if (angle < best_angle) {
        best_angle = angle;
        best = k;
      }
    }
    if (best >= 0) {
      if (how) *how = fmt::format("detached node '{}' at the bone's end", s.names[best]);
      return world[best].translation;
    }
    if (how) *how = "bone axis, parent's length";
    return head + axis * parent_length;
  }
  const double median = MedianSegmentLength(s, world);
  if (how) *how = median > 0 ? "bone axis, the rig's median length" : "no length";
  return head + axis * median;
}

}  // namespace bvhfit
