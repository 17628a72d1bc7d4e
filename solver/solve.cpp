// SolveCfg: reference pose, alignment fit, and the cfg's closed form.
//
// The closed form, extended to a reference frame (cfg-format.md "General form").
//
// Every source quantity is first taken into target axes: g_X(f) = C G_X(f) C^T is the
// world rotation of source bone X at frame f. Let S_T be the source bone driving target
// node T and p the nearest mapped target ancestor of T. The importer applies
//
//     local_T(f) = D_T P F R F^-1,   R = g_{S_p}(f)^-1 g_{S_T}(f)
//
// (R is the bone's own rotation composed with the skipped bones between S_p and S_T;
// for the mapped root it is g_{S_T}(f) itself). Unmapped target nodes keep their rest
// local rotation, so the target world rotation is
//
//     Wt_T(f) = Wt_p(f) U D_T P F R F^-1,          U = rest rotations between p and T.
//
// What we want: at the reference frame r, every mapped target node sits in its rest
// world rotation W_T turned by the fitted alignment A_T (that is what makes the limbs
// point like the source's), and at every other frame it moves with its source bone:
//
//     Wt_T(f) = g_{S_T}(f) Q_T   with   Q_T = g_{S_T}(r)^-1 A_T W_T,
//
// so Wt_T(r) = A_T W_T. Assume it holds for p (induction from the root, where Wt_p is
// replaced by I and Q_p by I). Put F = Q_T^-1:
//
//     Wt_T(f) = g_{S_p}(f) Q_p U D_T P Q_T^-1 g_{S_p}(f)^-1 g_{S_T}(f) Q_T,
//
// which equals g_{S_T}(f) Q_T for every f exactly when Q_p U D_T P Q_T^-1 = I, i.e.
//
//     P = D_T^-1 U^-1 Q_p^-1 Q_T.
//
// With the zero pose as reference g(r) = I, Q_T = A_T W_T, and this is the spec's
// F = (A_T W_T)^-1, P = W_T^-1 A_p^-1 A_T W_T (as W_T = W_p U D_T). With a reference
// frame the source's reference world rotations g(r) are folded into Q, and the cfg is
// still exact at every frame, not only at r.
//
// The mapped root's R: apply composes the rotations of all its unmapped source ancestors
// (Bandai's dummy joint_Root) into it unless --classic, so g is the full world rotation,
// and for other nodes R runs up to the nearest mapped source ancestor, which is S_p
// whenever the mapping keeps the hierarchy (a note says so when it does not).
// In --classic mode apply ignores skipped source bones; the cfg is then exact only when
// they do not move (Torque's own limitation).
#include "solver/solve.h"

#include "cfg/bone_measure.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>

#include <fmt/format.h>

namespace bvhfit {
namespace {

int RoleSource(const Mapping& mapping, const std::vector<std::string>& roles) {
  for (const std::string& role : roles) {
    for (const BonePair& pair : mapping.pairs) {
      if (pair.role == role) return pair.source;
    }
  }
  return -1;
}

// The solve squares lengths and divides by them: a pose whose positions overflow (each
// OFFSET finite, their sum not) would reach Ceres as NaN. Readers bound their numbers
// (BvhReadOptions::max_world_extent); this refuses what still got through, by name.
Status CheckFinitePoses(const SourcePose& source, const std::string& pose_name, const Skeleton& source_skeleton,
                        const std::vector<Transform>& target_world, const Skeleton& target_skeleton,
                        const std::string& target_path) {
  constexpr double kMaxExtent = 1e150;  // squares and products of two stay finite
  auto fits = [&](const Vec3& p) { return p.allFinite() && p.cwiseAbs().maxCoeff() <= kMaxExtent; };
  for (size_t i = 0; i < source.world_position.size(); ++i) {
    if (!fits(source.world_position[i]) || !source.world_rotation[i].coeffs().allFinite()) {
      return Status::Error(fmt::format("solve: source joint {} ('{}') in pose {} is at ({:g}, {:g}, {:g}); expected "
                                       "finite world positions within {:g}",
                                       i, source_skeleton.names[i], pose_name, source.world_position[i].x(),
                                       source.world_position[i].y(), source.world_position[i].z(), kMaxExtent));
    }
  }
  for (size_t i = 0; i < target_world.size(); ++i) {
    if (!fits(target_world[i].translation) || !target_world[i].rotation.coeffs().allFinite()) {
      const Vec3& p = target_world[i].translation;
      return Status::Error(fmt::format("{}: node {} ('{}') rests at ({:g}, {:g}, {:g}); expected finite world "
                                       "positions within {:g}",
                                       target_path, i, target_skeleton.names[i], p.x(), p.y(), p.z(), kMaxExtent));
    }
  }
  return Status::Ok();
}

// Up to 500 evenly spaced frames of the source's world pose (source axes), for the
// directions below.
std::vector<std::vector<Transform>> SampledSourceWorld(const RawBvh& source) {
  const std::int64_t step = std::max<std::int64_t>(1, source.num_frames / 500);
  std::vector<std::vector<Transform>> out;
  for (std::int64_t f = 0; f < source.num_frames; f += step) {
    out.emplace_back();
    BvhFrameWorld(source, f, &out.back());
  }
  return out;
}

// The direction from `joint` to `tail` in joint's own frame (source axes), averaged over
// the sampled frames (unit vectors summed). When unmapped joints between the two turn
// (cfg/bone_measure.h source_tail_through_unmapped), no fixed rotation of `joint` keeps the
// target's segment on the source's in every frame; the mean direction is the one that
// stays closest on average (it minimises the summed 1 - cos of the angle), and it is the
// clip's own direction when the clip is one pose. Zero when the two never sit apart.
Vec3 MeanTailInJoint(const std::vector<std::vector<Transform>>& frames, int joint, int tail) {
  Vec3 sum = Vec3::Zero();
  for (const std::vector<Transform>& world : frames) {
    const Vec3 local = world[joint].rotation.conjugate() * (world[tail].translation - world[joint].translation);
    if (local.norm() > 1e-12) sum += local.normalized();
  }
  return sum.norm() > 1e-12 ? Vec3(sum.normalized()) : Vec3::Zero();
}

}  // namespace

Status ParseSourcePose(const std::string& text, SourcePoseKind* kind, std::int64_t* frame) {
  *frame = 0;
  if (text == "rest") {
    *kind = SourcePoseKind::kRest;
    return Status::Ok();
  }
  if (text == "auto") {
    *kind = SourcePoseKind::kAuto;
    return Status::Ok();
  }
  const std::string prefix = "frame:";
  if (text.compare(0, prefix.size(), prefix) == 0) {
    const char* begin = text.data() + prefix.size();
    const char* end = text.data() + text.size();
    std::int64_t value = -1;
    const auto result = std::from_chars(begin, end, value);
    if (begin != end && result.ec == std::errc() && result.ptr == end && value >= 0) {
      *kind = SourcePoseKind::kFrame;
      *frame = value;
      return Status::Ok();
    }
  }
  return Status::Error(fmt::format("--source-pose: expected rest, frame:N (N >= 0) or auto, got '{}'", text));
}

SourcePose SourceWorldPose(const RawBvh& source, std::int64_t frame, const Mat3& target_from_source_axes) {
  const Skeleton skeleton = BvhSkeleton(source);
  std::vector<Transform> world;
  if (frame < 0) {
    world = RestWorld(skeleton);
  } else {
    std::vector<Transform> local;
    BvhFrameLocal(source, frame, &local);
    LocalToWorld(skeleton, local, &world);
  }
  const Quat c(target_from_source_axes);
  SourcePose pose;
  pose.world_rotation.reserve(world.size());
  pose.world_position.reserve(world.size());
  for (const Transform& t : world) {
    pose.world_rotation.push_back((c * t.rotation * c.conjugate()).normalized());
    pose.world_position.push_back(target_from_source_axes * t.translation);
  }
  return pose;
}

bool IsStandingFigure(const std::vector<Vec3>& pos, const Mapping& mapping, std::string* why) {
  const int hips = RoleSource(mapping, {"Hips"});
  const int head = RoleSource(mapping, {"Head", "Neck", "UpperChest", "Chest"});
  const int left = RoleSource(mapping, {"LeftFoot", "LeftLowerLeg", "LeftToes"});
  const int right = RoleSource(mapping, {"RightFoot", "RightLowerLeg", "RightToes"});
  const int n = static_cast<int>(pos.size());
  auto valid = [n](int i) { return i >= 0 && i < n; };
  if (!valid(hips) || !valid(head) || !valid(left) || !valid(right)) {
    *why = "the mapping has no hips, head and both legs to test";
    return false;
  }
  const Vec3 up = Vec3::UnitY();  // BVH is Y-up (src/conventions.h)
  const Vec3 spine = pos[head] - pos[hips];
  const Vec3 leg_l = pos[left] - pos[hips], leg_r = pos[right] - pos[hips];
  const double leg = 0.5 * (leg_l.norm() + leg_r.norm());
  if (spine.norm() < 1e-9 || leg < 1e-9) {
    *why = "hips, head and feet coincide";
    return false;
  }
  if (spine.dot(up) < 0.7 * spine.norm()) {
    *why = "the head is not above the hips along +Y";
    return false;
  }
  if (-leg_l.dot(up) < 0.5 * leg_l.norm() || -leg_r.dot(up) < 0.5 * leg_r.norm()) {
    *why = "the legs do not point down from the hips";
    return false;
  }
  if (std::abs(leg_l.norm() - leg_r.norm()) > 0.25 * leg || std::abs(leg_l.dot(up) - leg_r.dot(up)) > 0.25 * leg) {
    *why = "the left and right legs are not symmetric";
    return false;
  }
  *why = "standing figure (head above hips, legs down, symmetric)";
  return true;
}

std::int64_t ChooseReferenceFrame(const RawBvh& source, const Mapping& mapping, std::string* why) {
  std::string rest_why;
  if (IsStandingFigure(SourceWorldPose(source, -1, Mat3::Identity()).world_position, mapping, &rest_why)) {
    *why = "auto: the zero pose is a " + rest_why;
    return -1;
  }
  const std::int64_t last = std::min<std::int64_t>(source.num_frames, 30);
  for (std::int64_t f = 0; f < last; ++f) {
    std::string frame_why;
    if (IsStandingFigure(SourceWorldPose(source, f, Mat3::Identity()).world_position, mapping, &frame_why)) {
      *why = fmt::format("auto: the zero pose is not a standing figure ({}); using frame {}", rest_why, f);
      return f;
    }
  }
  *why = fmt::format("auto: the zero pose is not a standing figure ({}) and no frame among the first {} is; "
                     "kept the zero pose",
                     rest_why, last);
  return -1;
}

Status SolveCfg(const RawBvh& source, const Rig& target, const Mapping& mapping, const SolveOptions& options,
                Cfg* cfg, SolveReport* report) {
  const Skeleton& tskel = target.skeleton;
  const Skeleton sskel = BvhSkeleton(source);
  const int num_target = tskel.size();
  const int num_source = sskel.size();
  *report = SolveReport{};
  cfg->lines.clear();

  // Mapping -> per target node its source bone.
  std::vector<int> source_of(num_target, -1);
  std::map<int, const BonePair*> pair_of_target;
  for (const BonePair& pair : mapping.pairs) {
    if (pair.source < 0 || pair.source >= num_source || pair.target < 0 || pair.target >= num_target) {
      return Status::Error(fmt::format("solve: mapping pair {} -> {} is out of range", pair.source, pair.target));
    }
    if (source_of[pair.target] >= 0) {
      return Status::Error(fmt::format("solve: target node {} ('{}') is mapped twice", pair.target,
                                       tskel.names[pair.target]));
    }
    source_of[pair.target] = pair.source;
    pair_of_target[pair.target] = &pair;
  }
  if (pair_of_target.empty()) return Status::Error("solve: the mapping pairs no bones");
  std::vector<bool> source_is_mapped(num_source, false);
  for (const BonePair& pair : mapping.pairs) source_is_mapped[pair.source] = true;

  // Reference pose.
  std::int64_t frame = -1;
  switch (options.source_pose) {
    case SourcePoseKind::kRest:
      report->source_pose_used = "rest";
      break;
    case SourcePoseKind::kFrame:
      if (options.reference_frame < 0 || options.reference_frame >= source.num_frames) {
        return Status::Error(fmt::format("--source-pose frame:{}: the source has {} frames", options.reference_frame,
                                         source.num_frames));
      }
      frame = options.reference_frame;
      report->source_pose_used = fmt::format("frame:{}", frame);
      break;
    case SourcePoseKind::kAuto: {
      std::string why;
      frame = ChooseReferenceFrame(source, mapping, &why);
      report->source_pose_used = (frame < 0 ? std::string("rest") : fmt::format("frame:{}", frame)) + " (" + why + ")";
      break;
    }
  }
  const SourcePose ref = SourceWorldPose(source, frame, options.target_from_source_axes);

  // Target rest world.
  const std::vector<Transform> target_world = RestWorld(tskel);
  if (Status s = CheckFinitePoses(ref, report->source_pose_used, sskel, target_world, tskel, target.path); !s) return s;

  // Mapped nodes in index order (parents first), their nearest mapped ancestors.
  std::vector<int> mapped;
  for (int t = 0; t < num_target; ++t) {
    if (source_of[t] >= 0) mapped.push_back(t);
  }
  std::vector<int> mapped_parent(num_target, -1);  // target index of nearest mapped ancestor
  for (int t : mapped) {
    for (int a = tskel.parents[t]; a != kNoParent; a = tskel.parents[a]) {
      if (source_of[a] >= 0) {
        mapped_parent[t] = a;
        break;
      }
    }
  }

  // What the fit aligns is what cfg/bone_measure.h measures: per pair a body frame
  // (branching nodes) or one segment direction (every other bone), target at rest against
  // the source in its reference pose.
  BoneMeasureInput measure_input;
  measure_input.source = &sskel;
  measure_input.target = &tskel;
  if (frame >= 0) {
    BvhFrameWorld(source, frame, &measure_input.source_reference_world);
  } else {
    measure_input.source_reference_world = RestWorld(sskel);
  }
  measure_input.target_rest_world = target_world;
  measure_input.target_from_source_axes = options.target_from_source_axes;
  for (int t : mapped) measure_input.pairs.push_back(MeasuredPair{source_of[t], t, pair_of_target[t]->role});
  measure_input.source_turns = SourceJointsThatTurn(source);
  const std::vector<BoneMeasureSpec> specs = BuildBoneMeasures(measure_input);

  // The fit runs over the SOURCE tree (parents first in BVH order), so that a detached
  // target node (an IK foot under the root) takes its twist from the bone its source
  // hangs below, not from the root.
  std::vector<int> fit_order(mapped.size());
  for (size_t k = 0; k < mapped.size(); ++k) fit_order[k] = static_cast<int>(k);
  std::stable_sort(fit_order.begin(), fit_order.end(),
                   [&](int a, int b) { return source_of[mapped[a]] < source_of[mapped[b]]; });
  std::vector<int> fit_index_of_source(num_source, -1);
  for (size_t i = 0; i < fit_order.size(); ++i) fit_index_of_source[source_of[mapped[fit_order[i]]]] = static_cast<int>(i);
  std::vector<AlignmentNode> nodes(mapped.size());
  std::vector<std::vector<Transform>> sampled_world;  // SampledSourceWorld, made when needed
  for (size_t i = 0; i < fit_order.size(); ++i) {
    const int k = fit_order[i];
    const BoneMeasureSpec& spec = specs[k];
    AlignmentNode& node = nodes[i];
    node.target = mapped[k];
    for (int a = sskel.parents[spec.source]; a != kNoParent; a = sskel.parents[a]) {
      if (fit_index_of_source[a] >= 0) {
        node.parent = fit_index_of_source[a];
        break;
      }
    }
    if (spec.kind == BoneMeasureKind::kBodyFrame) {
      node.has_frame = true;
      node.frame_alignment = (spec.source_reference_frame * spec.target_rest_frame.conjugate()).normalized();
    } else if (spec.kind == BoneMeasureKind::kSegment) {
      node.target_dirs = {spec.target_rest_dir};
      node.source_dirs = {spec.source_reference_dir};
      if (spec.source_tail_through_unmapped) {
        if (sampled_world.empty()) sampled_world = SampledSourceWorld(source);
        const Vec3 mean_local = MeanTailInJoint(sampled_world, spec.source, spec.source_tail.joint);
        if (mean_local.norm() > 0.5) {
          node.source_dirs = {(options.target_from_source_axes *
                               (measure_input.source_reference_world[spec.source].rotation * mean_local))
                                  .normalized()};
        }
      }
      node.twist_target_dirs = spec.target_rest_child_dirs;
      node.twist_source_dirs = spec.source_reference_child_dirs;
    } else {
      report->notes.push_back(fmt::format("{}: not measured ({}); follows its parent", tskel.names[mapped[k]], spec.how));
    }
  }

  FitOptions fit_options;
  AlignmentFit fit_in_source_order;
  if (Status st = FitAlignments(nodes, fit_options, &fit_in_source_order); !st.ok()) return st;
  AlignmentFit fit;
  fit.world_alignment.resize(mapped.size());
  fit.residual_deg.resize(mapped.size());
  fit.twist.resize(mapped.size());
  for (size_t i = 0; i < fit_order.size(); ++i) {
    fit.world_alignment[fit_order[i]] = fit_in_source_order.world_alignment[i];
    fit.residual_deg[fit_order[i]] = fit_in_source_order.residual_deg[i];
    fit.twist[fit_order[i]] = fit_in_source_order.twist[i] + " [" + specs[fit_order[i]].how + "]";
  }
  report->reference_frame = frame;
  report->solve_ms = fit_in_source_order.solve_ms;
  report->iterations = fit_in_source_order.iterations;

  // Closed form (derivation at the top of this file).
  std::vector<Quat> q(num_target, Quat::Identity());
  for (size_t k = 0; k < mapped.size(); ++k) {
    const int t = mapped[k];
    q[t] = (ref.world_rotation[source_of[t]].conjugate() * fit.world_alignment[k] * target_world[t].rotation).normalized();
  }
  const double snap_budget_deg = 0.002;  // well under the 0.01 degree promise, even down a chain
  for (size_t k = 0; k < mapped.size(); ++k) {
    const int t = mapped[k];
    const int p = mapped_parent[t];
    Quat u = Quat::Identity();  // rest rotations of unmapped nodes strictly between p and T
    for (int a = tskel.parents[t]; a != p && a != kNoParent; a = tskel.parents[a]) u = tskel.rest_local[a].rotation * u;
    const Quat d = tskel.rest_local[t].rotation;
    const Quat qp = p >= 0 ? q[p] : Quat::Identity();
    const Quat pose = (d.conjugate() * u.conjugate() * qp.conjugate() * q[t]).normalized();
    const Quat fix = q[t].conjugate();

    CfgLine line;
    line.source = source_of[t];
    line.target = t;
    const bool has_rest_rotation = AngleBetween(d, Quat::Identity()) > 1e-9;
    const Mat3 d_inverse = d.conjugate().toRotationMatrix();
    ReadableEulerPair(pose.toRotationMatrix(), has_rest_rotation ? &d_inverse : nullptr, snap_budget_deg,
                      &line.pose_a, &line.pose_b);
    ReadableEulerPair(fix.toRotationMatrix(), nullptr, snap_budget_deg, &line.fix_a, &line.fix_b);
    cfg->lines.push_back(line);

    const BonePair& pair = *pair_of_target[t];
    BoneSolveReport bone;
    bone.source = source_of[t];
    bone.target = t;
    bone.source_name = sskel.names[bone.source];
    bone.target_name = tskel.names[t];
    bone.role = pair.role;
    bone.confidence = pair.confidence;
    bone.residual_deg = fit.residual_deg[k];
    bone.twist = fit.twist[k];
    report->bones.push_back(bone);

    if (p >= 0) {
      // The closed form takes R relative to the source bone of p; apply composes R up to
      // the nearest mapped source ancestor. Say so when the two differ (a mapping that
      // crosses branches): that bone's motion is then only approximate.
      int anchor = -1;
      for (int a = sskel.parents[source_of[t]]; a != kNoParent; a = sskel.parents[a]) {
        if (source_is_mapped[a]) {
          anchor = a;
          break;
        }
      }
      if (anchor != source_of[p]) {
        report->notes.push_back(fmt::format("{} -> {}: its nearest mapped source ancestor is not {} (the source of its "
                                            "mapped target parent); composed apply follows it exactly, --classic "
                                            "(Torque) only approximately",
                                            bone.source_name, bone.target_name, sskel.names[source_of[p]]));
      }
    }
  }

  CfgProvenance provenance;
  provenance.source = options.source_name;
  provenance.target = options.target_name.empty() ? target.path : options.target_name;
  provenance.target_from_source_axes = options.target_from_source_axes;
  provenance.scale = options.scale;
  cfg->comment = MakeCfgComment(provenance);
  return Status::Ok();
}

}  // namespace bvhfit
