#include "cfg/root_motion.h"

#include <cmath>

#include <fmt/format.h>

#include "src/rig_measure.h"

namespace bvhfit {
namespace {

Vec3 Horizontal(const Vec3& v, const Vec3& up) { return v - v.dot(up) * up; }

// The highest ancestor of `hips` that the output writes as a bone and that stands at the
// floor at rest, or -1. `reason` says why there is none.
int FindRootBone(const Rig& rig, int hips, bool bvh_output, const Vec3& up, std::string* reason) {
  const Skeleton& s = rig.skeleton;
  if (bvh_output && rig.format != "bvh") {
    *reason = "BVH output of a glTF rig is rooted at the hips (the nodes above them are folded into its channels), "
              "so no root bone could carry the motion; expected .glb/.gltf/.dsq output, or --root-motion in-place";
    return -1;
  }
  const std::vector<Transform> rest = RestWorld(s);
  const double floor = RestFloorHeight(rig, up);
  const double leg = EstimateLegLength(s, up);
  int best = -1;
  for (int a = s.parents[hips]; a != kNoParent; a = s.parents[a]) {
    const bool written = rig.format == "bvh" || (a < static_cast<int>(rig.is_skin_joint.size()) && rig.is_skin_joint[a]);
    if (written && leg > 0 && std::abs(rest[a].translation.dot(up) - floor) <= 0.1 * leg) best = a;
  }
  if (best < 0) {
    *reason = fmt::format("{} has no bone above the hips ('{}') at its floor (an UE-style 'root', Godot's 'Root'); "
                          "expected such a rig, or --root-motion in-place",
                          rig.path, s.names[hips]);
  }
  return best;
}

}  // namespace

bool ParseRootMotionMode(const std::string& text, RootMotionMode* mode) {
  if (text == "keep") *mode = RootMotionMode::kKeep;
  else if (text == "in-place") *mode = RootMotionMode::kInPlace;
  else if (text == "extract") *mode = RootMotionMode::kExtract;
  else return false;
  return true;
}

Status PlanRootMotion(RootMotionMode mode, const RawBvh& source, const Rig& target, const Cfg& cfg,
                      const ApplyOptions& apply, bool bvh_output, RootMotion* out) {
  *out = RootMotion{};
  out->mode = mode;
  if (mode == RootMotionMode::kKeep) {
    out->note = "keep (the hips move as the source's)";
    return Status::Ok();
  }
  const Skeleton& s = target.skeleton;
  const char* name = mode == RootMotionMode::kInPlace ? "in-place" : "extract";
  if (RootTranslationNode(source, cfg, apply) < 0) {
    return Status::Error(fmt::format("--root-motion {}: no cfg line moves the root of {}; expected a line for the "
                                     "source's root or hips", name, target.path));
  }
  // The pelvis, not the root line's node: a source with a dummy root (Bandai's joint_Root)
  // drives the rig's floor-level Root, and the body's motion is the hips'.
  out->hips = FindPelvis(s);
  out->up = GuessUpAxis(s);
  const std::vector<Transform> rest = RestWorld(s);
  out->hips_rest_world = rest[out->hips];
  for (int j = 0; j < s.size(); ++j) {
    if (s.parents[j] == kNoParent) out->top_level.push_back(j);
  }
  if (mode == RootMotionMode::kInPlace) {
    out->note = fmt::format("in-place (the horizontal motion of '{}' removed)", s.names[out->hips]);
    return Status::Ok();
  }
  std::string reason;
  out->root_bone = FindRootBone(target, out->hips, bvh_output, out->up, &reason);
  if (out->root_bone < 0) return Status::Error("--root-motion extract: " + reason);
  out->root_bone_rest_world = rest[out->root_bone];
  out->forward_rest = out->up.unitOrthogonal();
  out->note = fmt::format("extract ('{}' carries the horizontal motion and facing yaw of '{}')",
                          s.names[out->root_bone], s.names[out->hips]);
  return Status::Ok();
}

void ApplyRootMotion(const RootMotion& plan, const Skeleton& rig, std::int64_t frame,
                     std::vector<Transform>* target_local) {
  if (plan.mode == RootMotionMode::kKeep || plan.hips < 0) return;
  std::vector<Transform>& local = *target_local;
  std::vector<Transform> world;
  LocalToWorld(rig, local, &world);
  const Transform& hips = world[plan.hips];
  const Vec3 moved = Horizontal(hips.translation - plan.hips_rest_world.translation, plan.up);
  if (plan.mode == RootMotionMode::kInPlace) {
    // Top-level nodes have the world as their parent frame.
    for (int j : plan.top_level) local[j].translation -= moved;
    return;
  }
  const Vec3 facing = Horizontal(hips.rotation * plan.hips_rest_world.rotation.conjugate() * plan.forward_rest, plan.up);
  double yaw = 0.0;
  if (facing.norm() > 1e-9) {
    yaw = std::atan2(plan.up.dot(plan.forward_rest.cross(facing)), plan.forward_rest.dot(facing));
  }
  Transform root_world;
  root_world.rotation = (Quat(Eigen::AngleAxisd(yaw, plan.up)) * plan.root_bone_rest_world.rotation).normalized();
  root_world.translation = plan.root_bone_rest_world.translation + moved;
  const int r = plan.root_bone;
  const int parent = rig.parents[r];
  local[r] = (parent == kNoParent ? Transform::Identity() : world[parent]).Inverse() * root_world;
  // Everything below the root bone keeps its world pose: its children are re-expressed.
  const Transform root_from_world = root_world.Inverse();
  for (int c : rig.Children(r)) local[c] = root_from_world * world[c];
}

}  // namespace bvhfit
