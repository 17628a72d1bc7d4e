#include "cfg/apply.h"
#include "cfg/apply_frames.h"

#include <algorithm>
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

namespace {

std::vector<int> AncestorsOf(const std::vector<int>& parents, int node) {
  std::vector<int> chain;
  for (int a = parents[node]; a != kNoParent; a = parents[a]) chain.push_back(a);
  return chain;
}

// The source joint's parent_from_joint at one frame row, exactly as BvhFrameLocal makes it.
Transform SourceLocal(const RawBvh& source, int j, const double* row) {
  const BvhJoint& joint = source.joints[j];
  Transform t;
  t.translation = joint.offset;
  t.rotation = Quat::Identity();
  if (!row) return t;
  const bool replace = joint.parent == kNoParent || source.position_mode == PositionMode::kReplace;
  for (size_t k = 0; k < joint.channels.size(); ++k) {
    const BvhChannel c = joint.channels[k];
    if (c > BvhChannel::kZposition) continue;
    const int axis = static_cast<int>(c);
    const double v = row[joint.first_column + static_cast<int>(k)];
    t.translation[axis] = replace ? v : joint.offset[axis] + v;
  }
  t.rotation = BvhJointRotation(joint, row);
  return t;
}

// The detached nodes of PlaceDetachedNodes, with their anchors and rest offsets.
std::vector<ApplyPlan::Detached> PlanDetachedNodes(const RawBvh& source, const Rig& target, const Cfg& cfg,
                                                    const std::vector<bool>& mapped) {
  const Skeleton& rig = target.skeleton;
  std::vector<int> target_of_source(source.num_joints(), -1);
  for (const CfgLine& line : cfg.lines) target_of_source[line.source] = line.target;
  std::vector<ApplyPlan::Detached> detached;
  std::vector<Transform> rest_world;
  for (const CfgLine& line : cfg.lines) {
    int source_anchor = source.joints[line.source].parent;
    while (source_anchor != kNoParent && !mapped[source_anchor]) source_anchor = source.joints[source_anchor].parent;
    if (source_anchor == kNoParent) continue;
    const int anchor = target_of_source[source_anchor];
    const std::vector<int> target_ancestors = AncestorsOf(rig.parents, line.target);
    const std::vector<int> anchor_ancestors = AncestorsOf(rig.parents, anchor);
    if (anchor == line.target || std::count(target_ancestors.begin(), target_ancestors.end(), anchor) > 0) continue;
    if (std::count(anchor_ancestors.begin(), anchor_ancestors.end(), line.target) > 0) continue;
    if (rest_world.empty()) rest_world = RestWorld(rig);
    ApplyPlan::Detached d;
    d.target = line.target;
    d.anchor = anchor;
    d.offset_in_anchor = rest_world[anchor].Inverse().Apply(rest_world[line.target].translation);
    d.anchor_ancestors = anchor_ancestors;
    d.parent = rig.parents[line.target];
    if (d.parent != kNoParent) d.parent_ancestors = AncestorsOf(rig.parents, d.parent);
    detached.push_back(std::move(d));
  }
  return detached;
}

// WorldOf over a precomputed chain (the node's ancestors, nearest first).
Transform WorldAlong(const Transform* local, int node, const std::vector<int>& ancestors) {
  Transform world = local[node];
  for (int a : ancestors) world = local[a] * world;
  return world;
}

}  // namespace

ApplyPlan MakeApplyPlan(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options) {
  const Skeleton& rig = target.skeleton;
  ApplyPlan plan;
  plan.classic = options.classic;
  plan.target_from_source_axes = options.target_from_source_axes;
  plan.scale = options.scale;
  plan.root_offset = options.root_offset;
  plan.target_rest_local = rig.rest_local;
  std::vector<bool> mapped(source.num_joints(), false);
  for (const CfgLine& line : cfg.lines) mapped[line.source] = true;
  std::vector<int> source_of_target(rig.size(), -1);
  for (const CfgLine& line : cfg.lines) source_of_target[line.target] = line.source;
  plan.source_needed.assign(source.num_joints(), false);
  auto need_with_ancestors = [&](int j) {
    for (int a = j; a != kNoParent && !plan.source_needed[a]; a = source.joints[a].parent) plan.source_needed[a] = true;
  };
  for (const CfgLine& line : cfg.lines) {
    ApplyPlan::Line l;
    l.source = line.source;
    l.target = line.target;
    if (!options.classic) {
      for (int a = rig.parents[line.target]; a != kNoParent && l.anchor_source < 0; a = rig.parents[a]) {
        l.anchor_source = source_of_target[a];
      }
      need_with_ancestors(line.source);  // world rotations compose every ancestor
    } else {
      plan.source_needed[line.source] = true;
    }
    const Mat3 f = line.Fix();
    l.rest_pose_fix = rig.rest_local[line.target].rotation.toRotationMatrix() * line.Pose() * f;
    l.fix_transposed = f.transpose();
    plan.lines.push_back(l);
  }
  plan.root_line = RootLine(source, cfg, options.classic, mapped);
  if (plan.root_line >= 0) {
    const CfgLine& line = cfg.lines[plan.root_line];
    plan.translation_node = line.target;
    plan.root_target_ancestors = AncestorsOf(rig.parents, line.target);
    if (options.classic) {
      plan.source_needed[0] = true;
    } else {
      for (int a = source.joints[line.source].parent; a != kNoParent; a = source.joints[a].parent) {
        plan.root_source_ancestors.push_back(a);
      }
      need_with_ancestors(line.source);
    }
  }
  if (!options.classic) plan.detached = PlanDetachedNodes(source, target, cfg, mapped);
  if (!options.classic) {
    plan.feet = options.feet;
    plan.skeleton = &rig;
    plan.after_frame = options.after_frame;
  }
  return plan;
}

void ApplyPlannedFrame(const ApplyPlan& plan, const RawBvh& source, std::int64_t frame, ApplyScratch* scratch,
                       Transform* target_local) {
  const size_t num_source = plan.source_needed.size();
  std::vector<Transform>& source_local = scratch->source_local;
  source_local.resize(num_source);
  const double* row = source.num_frames > 0 ? source.Row(frame) : nullptr;
  for (size_t j = 0; j < num_source; ++j) {
    if (plan.source_needed[j]) source_local[j] = SourceLocal(source, static_cast<int>(j), row);
  }
  ApplyPlannedFrameFromLocal(plan, source, frame, source_local.data(), scratch, target_local);
}

void ApplyPlannedFrameFromLocal(const ApplyPlan& plan, const RawBvh& source, std::int64_t frame,
                                const Transform* source_local, ApplyScratch* scratch, Transform* target_local) {
  // Only the plan's needed joints of `source_local` are read (ApplyPlannedFrame fills no others).
  const size_t num_source = plan.source_needed.size();
  std::copy(plan.target_rest_local.begin(), plan.target_rest_local.end(), target_local);
  std::vector<Quat>& world_rotation = scratch->source_world_rotation;
  if (!plan.classic) {
    world_rotation.resize(num_source);
    for (size_t j = 0; j < num_source; ++j) {
      if (!plan.source_needed[j]) continue;
      const int p = source.joints[j].parent;
      world_rotation[j] = p == kNoParent ? source_local[j].rotation
                                         : (world_rotation[p] * source_local[j].rotation).normalized();
    }
  }
  const Mat3& c = plan.target_from_source_axes;
  for (const ApplyPlan::Line& line : plan.lines) {
    Mat3 r_bvh;
    if (plan.classic) {
      r_bvh = source_local[line.source].rotation.toRotationMatrix();
    } else {
      const Quat anchor_world = line.anchor_source < 0 ? Quat::Identity() : world_rotation[line.anchor_source];
      r_bvh = (anchor_world.conjugate() * world_rotation[line.source]).toRotationMatrix();
    }
    const Mat3 r = c * r_bvh * c.transpose();
    const Mat3 local = line.rest_pose_fix * r * line.fix_transposed;
    target_local[line.target].rotation = Quat(local).normalized();
  }
  if (plan.root_line >= 0) {
    const ApplyPlan::Line& line = plan.lines[plan.root_line];
    Vec3 p_bvh;
    if (plan.classic) {
      p_bvh = source_local[0].translation;
    } else {
      Transform world_from_bone = source_local[line.source];
      for (int a : plan.root_source_ancestors) world_from_bone = source_local[a] * world_from_bone;
      p_bvh = world_from_bone.translation;
    }
    const Vec3 world_position = c * p_bvh * plan.scale + plan.root_offset;
    Transform world_from_parent = Transform::Identity();
    const std::vector<int>& chain = plan.root_target_ancestors;
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) world_from_parent = world_from_parent * target_local[*it];
    target_local[line.target].translation = world_from_parent.Inverse().Apply(world_position);
  }
  for (const ApplyPlan::Detached& d : plan.detached) {
    const Vec3 world_position = WorldAlong(target_local, d.anchor, d.anchor_ancestors).Apply(d.offset_in_anchor);
    const Transform world_from_parent =
        d.parent == kNoParent ? Transform::Identity() : WorldAlong(target_local, d.parent, d.parent_ancestors);
    target_local[d.target].translation = world_from_parent.Inverse().Apply(world_position);
  }
  if (plan.feet || plan.after_frame) {  // grounding, --feet, --root-motion: they work on a vector
    std::vector<Transform>& hooked = scratch->after_frame_local;
    hooked.assign(target_local, target_local + plan.target_rest_local.size());
    if (plan.feet) GroundFeet(*plan.feet, *plan.skeleton, &hooked);
    if (plan.after_frame) plan.after_frame(frame, &hooked);
    std::copy(hooked.begin(), hooked.end(), target_local);
  }
}

void ApplyFrame(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                std::int64_t frame, std::vector<Transform>* target_local) {
  const ApplyPlan plan = MakeApplyPlan(source, target, cfg, options);
  ApplyScratch scratch;
  target_local->resize(plan.target_rest_local.size());
  ApplyPlannedFrame(plan, source, frame, &scratch, target_local->data());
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
  const ApplyPlan plan = MakeApplyPlan(source, target, cfg, options);
  out->local.resize(static_cast<size_t>(out->num_nodes) * static_cast<size_t>(source.num_frames));
  ApplyScratch scratch;
  for (std::int64_t f = 0; f < source.num_frames; ++f) {
    ApplyPlannedFrame(plan, source, f, &scratch, out->local.data() + f * out->num_nodes);
  }
  return Status::Ok();
}

}  // namespace bvhfit
