#include "cfg/apply.h"

#include "cfg/foot_ground.h"

#include <fmt/format.h>

namespace bvhfit {
namespace {

// The line that moves the target's root translation, or -1 (see apply.h).
int RootLine(const RawBvh& source, const Cfg& cfg, bool classic, const std::vector<bool>& mapped) {
  int best = -1;
  for (size_t i = 0; i < cfg.lines.size(); ++i) {
    const int s = cfg.lines[i].source;
    if (classic) {
      if (s == 0) return static_cast<int>(i);
      continue;
    }
    bool has_mapped_ancestor = false;
    for (int a = source.joints[s].parent; a != kNoParent; a = source.joints[a].parent) {
      if (mapped[a]) {
        has_mapped_ancestor = true;
        break;
      }
    }
    if (!has_mapped_ancestor && (best < 0 || s < cfg.lines[best].source)) best = static_cast<int>(i);
  }
  return best;
}

// World transform of target node `t` from the locals of this frame.
Transform WorldOf(const Skeleton& rig, const std::vector<Transform>& local, int t) {
  Transform world = local[t];
  for (int a = rig.parents[t]; a != kNoParent; a = rig.parents[a]) world = local[a] * world;
  return world;
}

// Detached nodes (apply.h): a driven node whose source bone's nearest mapped ancestor
// drives a node that is not among its own ancestors (RobotExpressive's Foot.L sits under
// the root as an IK target while its source LeftFoot hangs below LeftLeg). Without this
// it keeps its rest place while the leg walks away from it. It is put where it sits at
// rest relative to that node (the "anchor").
void PlaceDetachedNodes(const RawBvh& source, const Rig& target, const Cfg& cfg, const std::vector<bool>& mapped,
                        std::vector<Transform>* target_local) {
  const Skeleton& rig = target.skeleton;
  std::vector<int> target_of_source(source.num_joints(), -1);
  for (const CfgLine& line : cfg.lines) target_of_source[line.source] = line.target;
  std::vector<Transform> rest_world;
  for (const CfgLine& line : cfg.lines) {
    int source_anchor = source.joints[line.source].parent;
    while (source_anchor != kNoParent && !mapped[source_anchor]) source_anchor = source.joints[source_anchor].parent;
    if (source_anchor == kNoParent) continue;
    const int anchor = target_of_source[source_anchor];
    bool below_anchor = false;
    for (int a = rig.parents[line.target]; a != kNoParent; a = rig.parents[a]) below_anchor |= a == anchor;
    if (below_anchor || anchor == line.target) continue;
    bool anchor_below = false;  // the anchor inside the node's own subtree: leave it be
    for (int a = rig.parents[anchor]; a != kNoParent; a = rig.parents[a]) anchor_below |= a == line.target;
    if (anchor_below) continue;
    if (rest_world.empty()) rest_world = RestWorld(rig);
    const Vec3 offset = rest_world[anchor].Inverse().Apply(rest_world[line.target].translation);
    const Vec3 world_position = WorldOf(rig, *target_local, anchor).Apply(offset);
    const int parent = rig.parents[line.target];
    const Transform world_from_parent = parent == kNoParent ? Transform::Identity() : WorldOf(rig, *target_local, parent);
    (*target_local)[line.target].translation = world_from_parent.Inverse().Apply(world_position);
  }
}

}  // namespace

Status ValidateCfg(const Cfg& cfg, const RawBvh& source, const Rig& target, const std::string& cfg_name) {
  if (cfg.lines.empty()) {
    return Status::Error(fmt::format("{}: expected at least one bone line `S;T;(a);(b);(c);(d);` after the comment line",
                                     cfg_name));
  }
  const int num_source = source.num_joints();
  const int num_target = target.skeleton.size();
  std::vector<int> driven_by(num_target, -1);
  for (size_t i = 0; i < cfg.lines.size(); ++i) {
    const CfgLine& line = cfg.lines[i];
    if (line.source < 0 || line.source >= num_source) {
      return Status::AtLocation(cfg_name, line.line_number, 1,
                                fmt::format("source bone index {} does not exist; expected 0..{} (the BVH has {} joints)",
                                            line.source, num_source - 1, num_source));
    }
    if (line.target < 0 || line.target >= num_target) {
      return Status::AtLocation(cfg_name, line.line_number, 0,
                                fmt::format("target node index {} does not exist; expected 0..{} ({} has {} nodes, "
                                            "see `bvhfit info`)", line.target, num_target - 1, target.path, num_target));
    }
    if (driven_by[line.target] >= 0) {
      const CfgLine& first = cfg.lines[driven_by[line.target]];
      return Status::AtLocation(cfg_name, line.line_number, 0,
                                fmt::format("target node {} ({}) is already driven by line {}; expected each target once",
                                            line.target, target.skeleton.names[line.target], first.line_number));
    }
    driven_by[line.target] = static_cast<int>(i);
  }
  return Status::Ok();
}

void ApplyFrame(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                std::int64_t frame, std::vector<Transform>* target_local) {
  const Skeleton& rig = target.skeleton;
  *target_local = rig.rest_local;
  std::vector<Transform> source_local;
  BvhFrameLocal(source, frame, &source_local);
  std::vector<bool> mapped(source.num_joints(), false);
  for (const CfgLine& line : cfg.lines) mapped[line.source] = true;

  const Mat3& c = options.target_from_source_axes;
  std::vector<Quat> source_world_rotation;
  std::vector<int> source_of_target;
  if (!options.classic) {
    source_world_rotation.resize(source_local.size());
    for (size_t j = 0; j < source_local.size(); ++j) {
      const int p = source.joints[j].parent;
      source_world_rotation[j] = p == kNoParent ? source_local[j].rotation
                                                : (source_world_rotation[p] * source_local[j].rotation).normalized();
    }
    source_of_target.assign(rig.size(), -1);
    for (const CfgLine& line : cfg.lines) source_of_target[line.target] = line.source;
  }
  for (const CfgLine& line : cfg.lines) {
    Mat3 r_bvh = source_local[line.source].rotation.toRotationMatrix();
    if (!options.classic) {
      // R relative to the source bone of the nearest mapped TARGET ancestor (apply.h).
      int anchor = -1;
      for (int a = rig.parents[line.target]; a != kNoParent && anchor < 0; a = rig.parents[a]) anchor = source_of_target[a];
      const Quat anchor_world = anchor < 0 ? Quat::Identity() : source_world_rotation[anchor];
      r_bvh = (anchor_world.conjugate() * source_world_rotation[line.source]).toRotationMatrix();
    }
    const Mat3 r = c * r_bvh * c.transpose();
    const Mat3 d = rig.rest_local[line.target].rotation.toRotationMatrix();
    const Mat3 f = line.Fix();
    // F^-1 = F^T: M(c) * M(d) is a product of rotations.
    const Mat3 local = d * line.Pose() * f * r * f.transpose();
    (*target_local)[line.target].rotation = Quat(local).normalized();
  }

  const int root_line = RootLine(source, cfg, options.classic, mapped);
  if (root_line >= 0) {
    const CfgLine& line = cfg.lines[root_line];
    Vec3 p_bvh;
    if (options.classic) {
      p_bvh = source_local[0].translation;
    } else {
      Transform world_from_bone = source_local[line.source];
      for (int a = source.joints[line.source].parent; a != kNoParent; a = source.joints[a].parent) {
        world_from_bone = source_local[a] * world_from_bone;
      }
      p_bvh = world_from_bone.translation;
    }
    const Vec3 world_position = c * p_bvh * options.scale + options.root_offset;
    Transform world_from_parent = Transform::Identity();
    std::vector<int> chain;
    for (int a = rig.parents[line.target]; a != kNoParent; a = rig.parents[a]) chain.push_back(a);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) world_from_parent = world_from_parent * (*target_local)[*it];
    (*target_local)[line.target].translation = world_from_parent.Inverse().Apply(world_position);
  }
  if (!options.classic) PlaceDetachedNodes(source, target, cfg, mapped, target_local);
  if (!options.classic && options.feet) GroundFeet(*options.feet, rig, target_local);
}

int RootTranslationNode(const RawBvh& source, const Cfg& cfg, const ApplyOptions& options) {
  std::vector<bool> mapped(source.num_joints(), false);
  for (const CfgLine& line : cfg.lines) mapped[line.source] = true;
  const int root_line = RootLine(source, cfg, options.classic, mapped);
  return root_line < 0 ? -1 : cfg.lines[root_line].target;
}

Status ApplyCfg(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                TargetMotion* out) {
  if (Status s = ValidateCfg(cfg, source, target, "cfg"); !s) return s;
  out->num_nodes = target.skeleton.size();
  out->num_frames = source.num_frames;
  out->frame_time_s = source.frame_time_s;
  out->translation_node = RootTranslationNode(source, cfg, options);
  out->local.clear();
  out->local.reserve(static_cast<size_t>(out->num_nodes) * static_cast<size_t>(source.num_frames));
  std::vector<Transform> frame_local;
  for (std::int64_t f = 0; f < source.num_frames; ++f) {
    ApplyFrame(source, target, cfg, options, f, &frame_local);
    out->local.insert(out->local.end(), frame_local.begin(), frame_local.end());
  }
  return Status::Ok();
}

}  // namespace bvhfit
