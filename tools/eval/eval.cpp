// bvhfit-eval [--frames N] [--datasets DIR]: accuracy of map + solve + apply.
//
// Synthetic cases with ground truth: every target rig is built from a real source
// skeleton (../shared/datasets BVH), so which target node stands for which source joint
// is known. Variants: renamed into Unreal-style names, random local axes (same joint
// positions), another rest pose (A-pose, arms down, a weapon-holding pose), Z-up
// (Torque's C), scaled, helper nodes inserted, extremities dropped, and all at once.
// Score: per frame and per scored segment (a target node with a true source joint and its
// nearest mapped target ancestor; body only, no fingers), the angle in degrees between
// the retargeted target's world segment and the source's (in target axes). Goal: mean
// < 0.5 and max < 2 degrees on every synthetic case.
//
// --truth-mapping drives the synthetic targets with the true correspondence instead of
// the mapping heuristics (the solver's accuracy alone).
//
// Real rigs: the 5x5 table of issue 13 (RobotExpressive, Wizard, girl, CesiumMan,
// RiggedFigure x CMU 01_01, Daz 02_02, Bandai walk, Biovision 10_01, MakeHuman 12_03),
// judged by the one measure of cfg/bone_measure.h over every mapped bone (leaves by their
// tail, hips and chest by their body frame), plus the hips rotation change against the
// source's; the 12-pair average of the anchor; bones without a tail are listed.
// Each pair is applied as `retarget` writes it (floor source, the default stride and feet).
// Goal: every pair mean < 2 and p95 < 8 degrees, 12-pair average < 1, hips within 5.
// The floor column and line are of the file `retarget` writes with its defaults (what
// three.js's check loads: source pose rest, floor, feet follow and stride), the lowest leg
// vertex through the skin; goal: never more than 0.07 leg lengths below the floor.
//
// --feet: the goal benchmarks of issues 13 and 20 instead, on the same 5x5 real pairs,
// each run three ways (floor source, the default `--stride feet`, cfg/root_path.h):
// `--feet none` (rotations-only legs), `--feet follow` (the default) and `--feet plant`
// (cfg/foot_plant.h): planted-foot slide (leg lengths per second, mean over both feet,
// source and target; issue 13: the default's at most 1.2x the source's), floor
// penetration (leg lengths, max), the legs' bone-measure error (mean over the UpperLeg/
// LowerLeg bones) added against none, knee flips (frames where a leg bent over 5 degrees
// in both runs has its knee on the other side of the leg plane) and the apply throughput
// ratio (none's time / this one's, plans included). Issue 20 compares plant with none.
#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

// The goal of issue 13: the lowest vertex never more than this many target leg lengths
// below the rest floor.
constexpr double kFloorGoalLeg = 0.07;

struct Stats {
  std::vector<double> values;
  void Add(double v) { values.push_back(v); }
  void Add(const Stats& o) { values.insert(values.end(), o.values.begin(), o.values.end()); }
  // NaN when nothing was measured (printed as "nan", never as 0).
  double Mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? std::nan("") : s / values.size();
  }
  double Percentile(double p) {
    if (values.empty()) return std::nan("");
    std::sort(values.begin(), values.end());
    return values[std::min(values.size() - 1, static_cast<size_t>(p * values.size()))];
  }
  double Max() const { return values.empty() ? std::nan("") : *std::max_element(values.begin(), values.end()); }
  double Min() const { return values.empty() ? std::nan("") : *std::min_element(values.begin(), values.end()); }
};

bool IsBodyRole(const std::string& role) {
  // "Root" (a dummy above the hips) is not a limb: the hips' offset from it is a
  // translation that a rotation-only retarget does not carry.
  if (role == "Root") return false;
  for (const char* f : {"Thumb", "Index", "Middle", "Ring", "Little", "Eye", "Jaw"}) {
    if (role.find(f) != std::string::npos) return false;
  }
  return !role.empty();
}

const std::map<std::string, std::string>& UnrealNames() {
  static const std::map<std::string, std::string> names = {
      {"Hips", "pelvis"},          {"Spine", "spine_01"},        {"Chest", "spine_02"},
      {"UpperChest", "spine_03"},  {"Neck", "neck_01"},          {"Head", "head"},
      {"LeftShoulder", "clavicle_l"}, {"LeftUpperArm", "upperarm_l"}, {"LeftLowerArm", "lowerarm_l"},
      {"LeftHand", "hand_l"},      {"RightShoulder", "clavicle_r"}, {"RightUpperArm", "upperarm_r"},
      {"RightLowerArm", "lowerarm_r"}, {"RightHand", "hand_r"},  {"LeftUpperLeg", "thigh_l"},
      {"LeftLowerLeg", "calf_l"},  {"LeftFoot", "foot_l"},       {"LeftToes", "ball_l"},
      {"RightUpperLeg", "thigh_r"}, {"RightLowerLeg", "calf_r"}, {"RightFoot", "foot_r"},
      {"RightToes", "ball_r"},
  };
  return names;
}

Quat RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Quat(g(rng), g(rng), g(rng), g(rng)).normalized();
}

struct Variant {
  std::string name;
  bool rename = false, reaxes = false, zup = false, helpers = false, drop = false;
  double scale = 1.0;
  std::string pose;  // "", "A", "down", "weapon"
};

// The source's own roles (mapping the source onto itself).
std::vector<std::string> SourceRoles(const Skeleton& skeleton) {
  std::vector<std::string> roles(skeleton.size());
  Mapping self;
  if (!MapSkeletons(skeleton, skeleton, MapOptions{}, &self)) return roles;
  for (const BonePair& p : self.pairs) {
    if (p.source == p.target) roles[p.source] = p.role;
  }
  return roles;
}

struct SyntheticTarget {
  Rig rig;
  std::vector<int> truth;  // per target node: the source joint it stands for, or -1
  Mat3 c = Mat3::Identity();
};

SyntheticTarget BuildTarget(const RawBvh& source, const std::vector<Vec3>& reference_positions,
                            const std::vector<std::string>& roles, const Variant& v, std::mt19937& rng) {
  const Skeleton sskel = BvhSkeleton(source);
  const int n = sskel.size();
  std::vector<Vec3> pos = reference_positions;
  // Another rest pose: turn the arm subtrees about the joint (BVH axes, Y up; the arms
  // are along +-X in the standing figures here, so a turn about Z lowers them).
  auto rotate_subtree = [&](int joint, const Quat& delta) {
    if (joint < 0) return;
    const Vec3 pivot = pos[joint];
    for (int d = joint + 1; d < n; ++d) {
      bool below = false;
      for (int a = sskel.parents[d]; a != kNoParent; a = sskel.parents[a]) below |= a == joint;
      if (below) pos[d] = pivot + delta * (pos[d] - pivot);
    }
  };
  auto find_role = [&](const std::string& role) {
    for (int i = 0; i < n; ++i) {
      if (roles[i] == role) return i;
    }
    return -1;
  };
  auto lower_arm = [&](const char* side_role, double degrees) {
    const int j = find_role(side_role);
    if (j < 0) return;
    const int child = [&] {
      for (int c = j + 1; c < n; ++c) {
        if (sskel.parents[c] == j && (pos[c] - pos[j]).norm() > 1e-9) return c;
      }
      return -1;
    }();
    if (child < 0) return;
    const Vec3 arm = pos[child] - pos[j];
    const Vec3 down(0, -1, 0);
    const Vec3 axis = arm.cross(down);
    if (axis.norm() < 1e-9) return;
    rotate_subtree(j, Quat(Eigen::AngleAxisd(DegToRad(degrees), axis.normalized())));
  };
  if (v.pose == "A") lower_arm("LeftUpperArm", 45), lower_arm("RightUpperArm", 45);
  if (v.pose == "down") lower_arm("LeftUpperArm", 80), lower_arm("RightUpperArm", 80);
  if (v.pose == "weapon") {
    lower_arm("LeftUpperArm", 60), lower_arm("RightUpperArm", 30);
    const int elbow = find_role("RightLowerArm");
    if (elbow >= 0) rotate_subtree(elbow, Quat(Eigen::AngleAxisd(DegToRad(-90), Vec3::UnitY())));
    const int elbow_l = find_role("LeftLowerArm");
    if (elbow_l >= 0) rotate_subtree(elbow_l, Quat(Eigen::AngleAxisd(DegToRad(70), Vec3::UnitY())));
  }

  SyntheticTarget out;
  out.c = v.zup ? TorqueZUpFromYUp() : Mat3::Identity();
  out.rig.path = "synthetic:" + v.name;
  out.rig.format = "gltf";
  Skeleton& t = out.rig.skeleton;
  std::vector<int> node_of(n, -1);
  std::vector<Transform> world;
  auto add = [&](const std::string& name, int parent, const Vec3& p, int truth) {
    const Quat r = v.reaxes ? RandomRotation(rng) : Quat::Identity();
    const Transform w{r, p};
    const Transform local = parent < 0 ? w : world[parent].Inverse() * w;
    world.push_back(w);
    out.truth.push_back(truth);
    return t.Add(name, parent, local);
  };
  for (int s = 0; s < n; ++s) {
    const std::string& role = roles[s];
    const bool extremity = !IsBodyRole(role) || role.find("Toes") != std::string::npos;
    bool leaf = true;
    for (int c = s + 1; c < n; ++c) leaf &= sskel.parents[c] != s;
    if (v.drop && extremity && (leaf || !role.empty()) && s != 0) {
      continue;  // dropped: fingers, toes, eyes and role-less leaves (with their descendants)
    }
    int parent = -1;
    bool parent_dropped = false;
    if (sskel.parents[s] != kNoParent) {
      parent = node_of[sskel.parents[s]];
      parent_dropped = parent < 0;
    }
    if (parent_dropped) continue;
    const Vec3 p = out.c * pos[s] * v.scale;
    std::string name = source.joints[s].name;
    if (v.rename) {
      const auto it = UnrealNames().find(role);
      name = it != UnrealNames().end() ? it->second : fmt::format("bone_{:03d}", s);
    }
    if (v.helpers && parent >= 0 && IsBodyRole(role) && (role.find("Arm") != std::string::npos ||
                                                          role.find("Leg") != std::string::npos)) {
      parent = add(name + "_twist", parent, 0.5 * (world[parent].translation + p), -1);
    }
    node_of[s] = add(name, parent, p, s);
  }
  if (v.helpers) {
    // IK pole targets and a weapon socket: leaves that must be skipped.
    add("ik_pole_l", 0, world[0].translation + out.c * Vec3(20, 0, 30) * v.scale, -1);
    add("ik_pole_r", 0, world[0].translation + out.c * Vec3(-20, 0, 30) * v.scale, -1);
  }
  return out;
}

struct CaseResult {
  std::string name;
  Stats stats;
  int segments = 0;
  std::int64_t frames = 0;
  int mapped = 0, mapped_right = 0;
  std::string error;
  std::string worst;  // the segment with the largest error
};

// Per frame and segment: angle between target world segment (p -> t) and the source's.
void Score(const RawBvh& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& apply,
           const std::vector<std::pair<int, int>>& target_segments,
           const std::vector<std::pair<int, int>>& source_segments, std::int64_t max_frames, Stats* stats,
           std::string* worst) {
  double worst_deg = -1;
  const Skeleton sskel = BvhSkeleton(source);
  const std::int64_t step = std::max<std::int64_t>(1, source.num_frames / std::max<std::int64_t>(1, max_frames));
  std::vector<Transform> tl, tw, sl, sw;
  for (std::int64_t f = 0; f < source.num_frames; f += step) {
    ApplyFrame(source, rig, cfg, apply, f, &tl);
    LocalToWorld(rig.skeleton, tl, &tw);
    BvhFrameLocal(source, f, &sl);
    LocalToWorld(sskel, sl, &sw);
    for (size_t k = 0; k < target_segments.size(); ++k) {
      const Vec3 dt = tw[target_segments[k].second].translation - tw[target_segments[k].first].translation;
      const Vec3 ds = apply.target_from_source_axes *
                      (sw[source_segments[k].second].translation - sw[source_segments[k].first].translation);
      if (dt.norm() < 1e-9 || ds.norm() < 1e-9) continue;
      const double deg = RadToDeg(DirectionAngle(dt, ds));
      stats->Add(deg);
      if (deg > worst_deg) {
        worst_deg = deg;
        *worst = fmt::format("{}->{}", rig.skeleton.names[target_segments[k].first],
                             rig.skeleton.names[target_segments[k].second]);
      }
    }
  }
}

// `truth_mapping`: drive every target node that stands for a source joint from that
// joint (the solver alone, without the mapping heuristics' mistakes or gaps).
CaseResult RunSynthetic(const std::string& source_path, const Variant& v, std::int64_t max_frames,
                        bool truth_mapping) {
  CaseResult result;
  result.name = fmt::format("{} / {}", source_path.substr(source_path.find_last_of('/') + 1), v.name);
  RawBvh source;
  if (Status s = ReadBvhFile(source_path, BvhReadOptions{}, &source); !s) {
    result.error = s.message();
    return result;
  }
  const Skeleton sskel = BvhSkeleton(source);
  const std::vector<std::string> roles = SourceRoles(sskel);
  Mapping self;
  for (int i = 0; i < sskel.size(); ++i) {
    if (!roles[i].empty()) self.pairs.push_back(BonePair{i, i, roles[i], 1.0, "self"});
  }
  std::string why;
  const std::int64_t ref = ChooseReferenceFrame(source, self, &why);
  const SourcePose pose = SourceWorldPose(source, ref, Mat3::Identity());
  std::mt19937 rng(7);
  SyntheticTarget target = BuildTarget(source, pose.world_position, roles, v, rng);

  SolveOptions options;
  options.source_pose = SourcePoseKind::kAuto;
  std::string note;
  if (Status s = app::TargetAxesFromOption("auto", target.rig, &options.target_from_source_axes, &note); !s) {
    result.error = s.message();
    return result;
  }
  options.scale = v.scale;
  app::SolvedPair solved;
  if (truth_mapping) {
    for (int t = 0; t < target.rig.skeleton.size(); ++t) {
      if (target.truth[t] >= 0) {
        solved.mapping.pairs.push_back(BonePair{target.truth[t], t, roles[target.truth[t]], 1.0, "truth"});
      }
    }
    if (Status s = SolveCfg(source, target.rig, solved.mapping, options, &solved.cfg, &solved.report); !s) {
      result.error = s.message();
      return result;
    }
  } else if (Status s = app::MapAndSolve(source, target.rig, MapOptions{}, options, &solved); !s) {
    result.error = s.message();
    return result;
  }
  if ((options.target_from_source_axes - target.c).norm() > 1e-9) {
    result.error = "wrong C guessed: " + note;
  }
  // Scored segments: target nodes with a true source joint of a body role, from the
  // nearest mapped ancestor that also has one. Chain joints in between (LowerBack)
  // are not segment ends, so the segments are the same whether they are mapped or not.
  std::vector<bool> mapped(target.rig.skeleton.size(), false);
  for (const BonePair& p : solved.mapping.pairs) {
    mapped[p.target] = true;
    ++result.mapped;
    result.mapped_right += target.truth[p.target] == p.source;
  }
  std::vector<std::pair<int, int>> tseg, sseg;
  for (int t = 0; t < target.rig.skeleton.size(); ++t) {
    if (!mapped[t] || target.truth[t] < 0 || !IsBodyRole(roles[target.truth[t]])) continue;
    int p = target.rig.skeleton.parents[t];
    auto is_end = [&](int n) { return mapped[n] && target.truth[n] >= 0 && IsBodyRole(roles[target.truth[n]]); };
    while (p != kNoParent && !is_end(p)) p = target.rig.skeleton.parents[p];
    if (p == kNoParent) continue;
    tseg.push_back({p, t});
    sseg.push_back({target.truth[p], target.truth[t]});
  }
  result.segments = static_cast<int>(tseg.size());
  ApplyOptions apply;
  apply.target_from_source_axes = options.target_from_source_axes;
  apply.scale = v.scale;
  Score(source, target.rig, solved.cfg, apply, tseg, sseg, max_frames, &result.stats, &result.worst);
  result.frames = std::min<std::int64_t>(source.num_frames, max_frames);
  return result;
}

// A real pair: the pipeline's own mapping, judged by the one measure (cfg/bone_measure.h)
// over every mapped bone.
struct RealResult {
  std::string clip, rig;
  BoneMeasureStats stats;
  std::vector<std::string> target_names;
  std::string error;
};

// The floor figures of `stats` (BoneMeasureStats::floor_*, source_floor_min_leg) replaced
// by those of the motion `retarget` writes with its defaults (source pose rest, --floor
// source, --feet follow, --stride feet): the file three.js's check loads. The direction
// figures stay those of the rotations as retargeted above. Judging the floor of another
// motion (eval's --source-pose auto solve, no stride, no follow) put Bandai -> Wizard 0.24
// leg lengths under the floor while the written file stood on it (three.js +0.00).
void MeasureWrittenFloor(const std::string& source_path, const std::string& rig_path, std::int64_t max_frames,
                         BoneMeasureStats* stats, std::string* error) {
  app::SolveArgs args;  // retarget's defaults
  args.source = source_path;
  args.target = rig_path;
  app::SolvedPair solved;
  if (Status s = app::LoadAndSolve(args, &solved); !s) {
    *error = s.message();
    return;
  }
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  if (Status s = app::ChooseFloorAndFeet("source", false, "", "keep", "", "out.glb", solved.source, solved.rig,
                                         solved.cfg, &apply);
      !s) {
    *error = s.message();
    return;
  }
  const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / std::max<std::int64_t>(1, max_frames));
  BoneMeasureStats written;
  if (Status s = MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, app::MeasuredPairs(solved.mapping),
                                 solved.report.reference_frame, step, &written);
      !s) {
    *error = s.message();
    return;
  }
  stats->floor_min_leg = written.floor_min_leg;
  stats->floor_mean_leg = written.floor_mean_leg;
  stats->floor_worst_frame = written.floor_worst_frame;
  stats->floor_worst_joint = written.floor_worst_joint;
  stats->floor_how = written.floor_how;
  stats->floor_any_min_leg = written.floor_any_min_leg;
  stats->floor_any_worst_joint = written.floor_any_worst_joint;
  stats->source_floor_min_leg = written.source_floor_min_leg;
}

RealResult RunReal(const std::string& source_path, const std::string& rig_path, std::int64_t max_frames) {
  RealResult result;
  result.clip = source_path.substr(source_path.find_last_of('/') + 1);
  result.rig = rig_path.substr(rig_path.find_last_of('/') + 1);
  app::SolveArgs args;
  args.source = source_path;
  args.target = rig_path;
  args.source_pose = "auto";
  app::SolvedPair solved;
  if (Status s = app::LoadAndSolve(args, &solved); !s) {
    result.error = s.message();
    return result;
  }
  result.target_names = solved.rig.skeleton.names;
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  // The floor lift, root path and feet bvhfit's output gets by default, so every figure is
  // the output's (without the feet the table said 0.00 where three.js, playing the written
  // file, sees follow's leg turns: Biovision 10_01 -> robot thighs 1.81 mean).
  if (Status s = app::FloorFromOption("source", solved.source, solved.rig, solved.cfg, &apply); !s) {
    result.error = s.message();
    return result;
  }
  app::FeetSetup feet;
  if (Status s = app::FeetFromOptions("", "keep", false, "out.glb", solved.source, solved.rig, solved.cfg, &apply, &feet);
      !s) {
    result.error = s.message();
    return result;
  }
  const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / std::max<std::int64_t>(1, max_frames));
  if (Status s = MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, app::MeasuredPairs(solved.mapping),
                                 solved.report.reference_frame, step, &result.stats);
      !s) {
    result.error = s.message();
    return result;
  }
  MeasureWrittenFloor(source_path, rig_path, max_frames, &result.stats, &result.error);
  return result;
}

// ---- --feet ----

struct FeetRun {
  double source_slide = std::nan(""), slide = std::nan(""), penetration = std::nan(""), legs_deg = std::nan("");
  double hips_deg = std::nan("");  // the largest hips rotation change against the source's (issue 13: within 5)
};

// One run of a pair with `--feet MODE` on the default stride, and how it compares with
// `--feet none` (the rotations-only legs).
struct FeetModeRun {
  FeetRun run;
  std::int64_t knee_flips = 0, knee_frames = 0;  // against the none run
  double throughput_ratio = std::nan("");  // none's apply time / this one's, plans included
  double frame_ratio = std::nan("");       // the same without the plans (per-frame work only)
  double plan_ms = std::nan("");           // this run's one-off plans (root path and foot plan)
};

struct FeetResult {
  std::string clip, rig, error;
  FeetModeRun none, follow, plant;  // --feet none, follow (the default), plant; all on --stride feet
};

FeetRun MeasureFeetRun(const app::SolvedPair& solved, const ApplyOptions& apply, std::int64_t max_frames,
                       std::string* error) {
  FeetRun run;
  const std::vector<MeasuredPair> pairs = app::MeasuredPairs(solved.mapping);
  std::vector<int> ps, pt;
  std::vector<std::string> roles;
  for (const MeasuredPair& p : pairs) ps.push_back(p.source), pt.push_back(p.target), roles.push_back(p.role);
  std::vector<FootMeasure> feet;
  std::string why;
  if (Status s = MeasureFeetOfPairs(solved.source, solved.rig, solved.cfg, apply, ps, pt, roles, 0, &feet, &why); !s) {
    *error = s.message();
    return run;
  }
  if (feet.empty()) *error = "feet not measured: " + why;
  Stats src, tgt, pen;
  for (const FootMeasure& f : feet) {
    if (std::isfinite(f.source.slide_mean_leg_per_s)) src.Add(f.source.slide_mean_leg_per_s);
    if (std::isfinite(f.target.slide_mean_leg_per_s)) tgt.Add(f.target.slide_mean_leg_per_s);
    if (std::isfinite(f.target.penetration_max_leg)) pen.Add(f.target.penetration_max_leg);
  }
  run.source_slide = src.Mean(), run.slide = tgt.Mean(), run.penetration = pen.Max();
  BoneMeasureStats stats;
  const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / std::max<std::int64_t>(1, max_frames));
  if (Status s = MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, pairs, solved.report.reference_frame,
                                 step, &stats);
      !s) {
    *error = s.message();
    return run;
  }
  Stats legs;
  for (size_t i = 0; i < stats.specs.size(); ++i) {
    const std::string& role = stats.specs[i].role;
    const bool leg = role.find("UpperLeg") != std::string::npos || role.find("LowerLeg") != std::string::npos;
    if (leg && std::isfinite(stats.bones[i].mean_deg)) legs.Add(stats.bones[i].mean_deg);
  }
  run.legs_deg = legs.Mean();
  run.hips_deg = stats.hips_change_max_deg;
  return run;
}

// Seconds for one pass of ApplyFrame over the clip: passes repeated to at least 0.2 s, so
// a 31-frame clip is timed as well as a 2752-frame one on a shared machine.
double ApplySeconds(const app::SolvedPair& solved, const ApplyOptions& apply) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<Transform> local;
  int passes = 0;
  double elapsed = 0.0;
  do {
    for (std::int64_t f = 0; f < solved.source.num_frames; ++f) {
      ApplyFrame(solved.source, solved.rig, solved.cfg, apply, f, &local);
    }
    ++passes;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  } while (elapsed < 0.2);
  return elapsed / passes;
}

// The side of the knee: the leg plane's normal (hip->knee x hip->ankle); zero when the
// leg bends less than 5 degrees.
Vec3 KneeSide(const std::vector<Transform>& world, const LegChain& leg) {
  const Vec3 a = world[leg.upper].translation, b = world[leg.lower].translation, c = world[leg.foot].translation;
  const Vec3 n = (b - a).cross(c - b);
  const double bend = std::atan2(n.norm(), (b - a).dot(c - b));
  return bend > DegToRad(5.0) ? n : Vec3::Zero();
}

// Applies `feet` (FeetFromOptions on `base`) and times one pass over the clip.
Status PrepareFeetRun(const app::SolvedPair& solved, const ApplyOptions& base, const std::string& feet,
                      ApplyOptions* apply, app::FeetSetup* setup, double* plan_s, double* frames_s) {
  *apply = base;
  const auto start = std::chrono::steady_clock::now();
  if (Status s = app::FeetFromOptions(feet, "keep", false, "out.glb", solved.source, solved.rig, solved.cfg, apply,
                                      setup);
      !s) {
    return s;
  }
  *plan_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  *frames_s = ApplySeconds(solved, *apply);
  return Status::Ok();
}

// Frames where a leg bent over 5 degrees in both runs has its knee on the other side.
void CountKneeFlips(const app::SolvedPair& solved, const std::vector<LegChain>& legs, const ApplyOptions& a,
                    const ApplyOptions& b, FeetModeRun* out) {
  std::vector<Transform> local, world_a, world_b;
  for (std::int64_t f = 0; f < solved.source.num_frames; ++f) {
    ApplyFrame(solved.source, solved.rig, solved.cfg, a, f, &local);
    LocalToWorld(solved.rig.skeleton, local, &world_a);
    ApplyFrame(solved.source, solved.rig, solved.cfg, b, f, &local);
    LocalToWorld(solved.rig.skeleton, local, &world_b);
    for (const LegChain& leg : legs) {
      if (!leg.complete()) continue;
      const Vec3 ka = KneeSide(world_a, leg), kb = KneeSide(world_b, leg);
      if (ka.isZero() || kb.isZero()) continue;
      ++out->knee_frames;
      out->knee_flips += ka.dot(kb) < 0;
    }
  }
}

FeetResult RunFeet(const std::string& source_path, const std::string& rig_path, std::int64_t max_frames) {
  FeetResult result;
  result.clip = source_path.substr(source_path.find_last_of('/') + 1);
  result.rig = rig_path.substr(rig_path.find_last_of('/') + 1);
  app::SolveArgs args;
  args.source = source_path;
  args.target = rig_path;
  args.source_pose = "auto";
  app::SolvedPair solved;
  if (Status s = app::LoadAndSolve(args, &solved); !s) {
    result.error = s.message();
    return result;
  }
  ApplyOptions base;
  base.target_from_source_axes = solved.options.target_from_source_axes;
  base.scale = solved.options.scale;
  if (Status s = app::FloorFromOption("source", solved.source, solved.rig, solved.cfg, &base); !s) {
    result.error = s.message();
    return result;
  }
  struct Mode {
    const char* name;
    FeetModeRun* out;
    ApplyOptions apply;
    app::FeetSetup setup;
    double plan_s = 0, frames_s = 0;
  };
  std::vector<Mode> modes = {{"none", &result.none}, {"follow", &result.follow}, {"plant", &result.plant}};
  for (Mode& m : modes) {
    if (Status s = PrepareFeetRun(solved, base, m.name, &m.apply, &m.setup, &m.plan_s, &m.frames_s); !s) {
      result.error = fmt::format("--feet {}: {}", m.name, s.message());
      return result;
    }
  }
  const Mode& none = modes[0];
  for (Mode& m : modes) {
    m.out->throughput_ratio = (none.plan_s + none.frames_s) / (m.plan_s + m.frames_s);
    m.out->frame_ratio = none.frames_s / m.frames_s;
    m.out->plan_ms = 1000.0 * m.plan_s;
    m.out->run = MeasureFeetRun(solved, m.apply, max_frames, &result.error);
    if (m.out != &result.none) CountKneeFlips(solved, none.setup.target_legs, none.apply, m.apply, m.out);
  }
  return result;
}

std::string Fixed(double v, int decimals) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string("n/m");
}

int RunFeetBenchmark(const std::vector<std::string>& rigs, const std::vector<std::string>& clips,
                     std::int64_t max_frames, const std::string& only) {
  std::printf("feet (issues 13, 20), each pair with --feet none / follow (the default) / plant, all on --stride feet: "
              "slide = planted-foot horizontal speed over the source's contacts, leg lengths/s (mean of both feet); "
              "x src = slide / source's slide (issue 13: the default's <= 1.2); pen = deepest foot joint below its "
              "floor height, leg lengths; +legs = UpperLeg/LowerLeg bone measure against none's, deg; flips = frames "
              "whose knee changed side against none's; thru = none's apply time / this one's (plans included), "
              "frame = the same per frame only; hips = largest hips rotation change against the source's, deg "
              "(issue 13: within 5)\n");
  std::printf("%-30s %-26s %7s %23s %17s %20s %11s %7s %11s %11s %15s %11s\n", "clip", "rig", "src sl",
              "slide none/follow/plant", "x src none/fol/pl", "pen none/follow/plant", "+legs fo/pl", "flips",
              "thru fo/pl", "frame fo/pl", "plan ms fo/pl", "hips no/fo");
  Stats follow_legs, plant_legs, plant_slide, follow_ratio, none_ratio, follow_hips;
  int plant_over = 0, follow_over = 0, follow_hips_over = 0, n = 0;
  std::int64_t follow_flips = 0, plant_flips = 0;
  double plant_min_frame = std::numeric_limits<double>::infinity();
  double follow_min_frame = std::numeric_limits<double>::infinity();
  for (const std::string& rig : rigs) {
    for (const std::string& clip : clips) {
      if (clip.find(only) == std::string::npos && rig.find(only) == std::string::npos) continue;
      const FeetResult r = RunFeet(clip, rig, max_frames);
      if (!r.error.empty() && !std::isfinite(r.plant.run.slide)) {
        std::printf("%-30s %-26s ERROR %s\n", r.clip.c_str(), r.rig.c_str(), r.error.c_str());
        ++plant_over, ++follow_over;
        continue;
      }
      ++n;
      const FeetRun &none = r.none.run, &follow = r.follow.run, &plant = r.plant.run;
      const double source = none.source_slide;
      const double d_follow = follow.legs_deg - none.legs_deg, d_plant = plant.legs_deg - none.legs_deg;
      std::printf("%-30s %-26s %7s %7s/%7s/%7s %5s/%5s/%5s %6s/%6s/%6s %5s/%5s %3lld/%-3lld %5.2f/%5.2f %5.2f/%5.2f "
                  "%7.1f/%7.1f %5s/%5s%s\n",
                  r.clip.c_str(), r.rig.c_str(), Fixed(source, 4).c_str(), Fixed(none.slide, 4).c_str(),
                  Fixed(follow.slide, 4).c_str(), Fixed(plant.slide, 4).c_str(), Fixed(none.slide / source, 2).c_str(),
                  Fixed(follow.slide / source, 2).c_str(), Fixed(plant.slide / source, 2).c_str(),
                  Fixed(none.penetration, 4).c_str(), Fixed(follow.penetration, 4).c_str(),
                  Fixed(plant.penetration, 4).c_str(), Fixed(d_follow, 2).c_str(), Fixed(d_plant, 2).c_str(),
                  static_cast<long long>(r.follow.knee_flips), static_cast<long long>(r.plant.knee_flips),
                  r.follow.throughput_ratio, r.plant.throughput_ratio, r.follow.frame_ratio, r.plant.frame_ratio,
                  r.follow.plan_ms, r.plant.plan_ms, Fixed(none.hips_deg, 2).c_str(), Fixed(follow.hips_deg, 2).c_str(),
                  r.error.empty() ? "" : ("  (" + r.error + ")").c_str());
      follow_legs.Add(d_follow);
      plant_legs.Add(d_plant);
      plant_slide.Add(plant.slide);
      none_ratio.Add(none.slide / source);
      follow_ratio.Add(follow.slide / source);
      follow_over += !(follow.slide <= 1.2 * source);
      if (std::isfinite(follow.hips_deg)) follow_hips.Add(follow.hips_deg);
      follow_hips_over += !(follow.hips_deg <= 5.0);
      follow_flips += r.follow.knee_flips;
      plant_flips += r.plant.knee_flips;
      plant_min_frame = std::min(plant_min_frame, r.plant.frame_ratio);
      follow_min_frame = std::min(follow_min_frame, r.follow.frame_ratio);
      const bool ok = plant.slide <= plant.source_slide + 1e-12 && plant.penetration <= 0.005 &&
                      r.plant.knee_flips == 0 && r.plant.frame_ratio >= 0.5;
      plant_over += !ok;
    }
  }
  std::printf("default (--feet follow): slide / source's slide %s..%s (none: %s..%s); pairs over 1.2x the source's "
              "(issue 13's goal): %d of %d; legs error raised by %s deg on average against none (max pair %s), %lld "
              "knee flips, lowest per-frame throughput ratio %.2f; hips change vs the source's at most %s deg, pairs "
              "over 5 (or not measured): %d\n",
              Fixed(follow_ratio.Min(), 2).c_str(), Fixed(follow_ratio.Max(), 2).c_str(),
              Fixed(none_ratio.Min(), 2).c_str(), Fixed(none_ratio.Max(), 2).c_str(), follow_over, n,
              Fixed(follow_legs.Mean(), 2).c_str(), Fixed(follow_legs.Max(), 2).c_str(),
              static_cast<long long>(follow_flips), follow_min_frame, Fixed(follow_hips.Max(), 2).c_str(),
              follow_hips_over);
  std::printf("plant: mean slide %s leg/s (goal < 0.05), legs error raised by %s deg on average against none (goal "
              "<= 2), %lld knee flips, lowest per-frame throughput ratio %.2f (goal >= 0.5; thru counts the one-off "
              "plans too); pairs missing a per-pair goal (slide <= source's, pen <= 0.005, no flip, frame ratio >= "
              "0.5): %d of %d\n",
              Fixed(plant_slide.Mean(), 4).c_str(), Fixed(plant_legs.Mean(), 2).c_str(),
              static_cast<long long>(plant_flips), plant_min_frame, plant_over, n);
  return 0;
}

void Print(CaseResult& r) {
  if (!r.error.empty() && r.stats.values.empty()) {
    std::printf("%-46s ERROR %s\n", r.name.c_str(), r.error.c_str());
    return;
  }
  std::printf("%-46s %6lld %4d %5d/%-3d %8.3f %8.3f %8.3f  worst %s%s\n", r.name.c_str(),
              static_cast<long long>(r.frames), r.segments, r.mapped_right, r.mapped, r.stats.Mean(),
              r.stats.Percentile(0.95), r.stats.Max(), r.worst.c_str(),
              r.error.empty() ? "" : ("  (" + r.error + ")").c_str());
}

// The command line. False (after printing the usage) when it cannot be read.
struct EvalArgs {
  std::string datasets;
  std::int64_t max_frames = 200;
  bool truth_mapping = false, feet = false;
  std::string only;  // --feet: pairs whose clip or rig path contains this
};

bool ParseEvalArgs(int argc, char** argv, EvalArgs* args) {
  args->datasets = std::getenv("BVHFIT_SHARED_DATASETS") ? std::getenv("BVHFIT_SHARED_DATASETS") : "../shared/datasets";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--truth-mapping") {
      args->truth_mapping = true;
    } else if (a == "--feet") {
      args->feet = true;
    } else if (a == "--only" && i + 1 < argc) {
      args->only = argv[++i];
    } else if (a == "--frames" && i + 1 < argc) {
      args->max_frames = std::max(1L, std::atol(argv[++i]));
    } else if (a == "--datasets" && i + 1 < argc) {
      args->datasets = argv[++i];
    } else {
      std::fprintf(stderr, "usage: bvhfit-eval [--frames N] [--datasets DIR] [--truth-mapping] [--feet [--only SUBSTRING]]\n");
      return false;
    }
  }
  return true;
}

// The 5x5 table of issue 13: rigs, then clips; the 12-pair anchor is the first 4 rigs x
// the first 3 clips.
std::vector<std::string> RealRigs(const std::string& datasets) {
  return {datasets + "/gltf/quaternius_cc0/RobotExpressive_robot.glb", datasets + "/gltf/quaternius_cc0/Wizard.glb",
          datasets + "/gltf/raylib_cc0/girl.glb", datasets + "/gltf/khronos_cesium/CesiumMan_embedded.gltf",
          datasets + "/gltf/khronos_cesium/RiggedFigure.glb"};
}

std::vector<std::string> RealClips(const std::string& datasets) {
  return {datasets + "/bvh/assimp_cmu/01_01.bvh", datasets + "/bvh/makehuman_cmu/02_02_cmu_daz.bvh",
          datasets + "/bvh/bandai_namco/dataset-1_walk_normal_002.bvh",
          datasets + "/bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh", datasets + "/bvh/makehuman_cmu/12_03_cmu_mb.bvh"};
}

std::vector<Variant> SyntheticVariants() {
  std::vector<Variant> variants(10);
  variants[0].name = "rename", variants[0].rename = true;
  variants[1].name = "reaxes", variants[1].reaxes = true;
  variants[2].name = "A-pose", variants[2].pose = "A";
  variants[3].name = "arms-down", variants[3].pose = "down";
  variants[4].name = "weapon", variants[4].pose = "weapon";
  variants[5].name = "z-up", variants[5].zup = true;
  variants[6].name = "scale-0.01", variants[6].scale = 0.01;
  variants[7].name = "helpers", variants[7].helpers = true;
  variants[8].name = "drop", variants[8].drop = true;
  Variant& all = variants[9];
  all.name = "all", all.rename = all.reaxes = all.zup = all.helpers = all.drop = true, all.scale = 0.01, all.pose = "A";
  return variants;
}

// Every synthetic source x variant, printed; returns how many cases miss the goal.
int RunSyntheticTable(const std::string& datasets, std::int64_t max_frames, bool truth_mapping) {
  const std::vector<std::string> sources = {
      datasets + "/bvh/assimp_cmu/01_01.bvh",
      datasets + "/bvh/makehuman_cmu/02_02_cmu_daz.bvh",
      datasets + "/bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh",
      datasets + "/bvh/assimp_boxing/Boxing_Toes.bvh",
      datasets + "/bvh/bandai_namco/dataset-1_walk_normal_002.bvh",
  };
  std::printf("%-46s %6s %4s %9s %8s %8s %8s\n", "synthetic case (source / variant)", "frames", "segs", "map ok",
              "mean°", "p95°", "max°");
  Stats overall;
  int failing = 0;
  for (const std::string& s : sources) {
    for (const Variant& v : SyntheticVariants()) {
      CaseResult r = RunSynthetic(s, v, max_frames, truth_mapping);
      Print(r);
      overall.Add(r.stats);
      if (!r.error.empty() || r.stats.values.empty() || r.stats.Mean() >= 0.5 || r.stats.Max() >= 2.0) ++failing;
    }
  }
  std::printf("%-46s %6s %4s %9s %8.3f %8.3f %8.3f\n", "synthetic overall", "", "", "", overall.Mean(),
              overall.Percentile(0.95), overall.Max());
  std::printf("synthetic cases over the goal (mean >= 0.5 or max >= 2 degrees): %d\n\n", failing);
  return failing;
}

// Running totals of the real table against issue 13's goal.
struct RealTotals {
  int pairs = 0, pairs_over = 0, hips_flips = 0, twelve = 0, floors_below = 0, floors_unmeasured = 0;
  double twelve_sum = 0.0;
};

// One row of the real table (and the lines under it); adds it to `totals`.
void PrintRealRow(const RealResult& res, bool in_twelve, RealTotals* totals) {
  ++totals->pairs;
  if (!res.error.empty()) {
    std::printf("%-32s %-28s ERROR %s\n", res.clip.c_str(), res.rig.c_str(), res.error.c_str());
    ++totals->pairs_over;
    return;
  }
  const BoneMeasureStats& st = res.stats;
  int unmeasured = 0;
  for (const BoneMeasureSpec& spec : st.specs) unmeasured += spec.kind == BoneMeasureKind::kNotMeasured;
  auto figure = [](double v, const char* format) {
    return std::isfinite(v) ? fmt::format(fmt::runtime(format), v) : std::string("n/a");
  };
  std::printf("%-32s %-28s %7.2f %7.2f %7.2f %7s %7s %7s  %s; %d bones not measured\n", res.clip.c_str(),
              res.rig.c_str(), st.mean_deg, st.p95_deg, st.max_deg, figure(st.hips_change_max_deg, "{:.2f}").c_str(),
              figure(st.floor_min_leg, "{:+.3f}").c_str(), figure(st.source_floor_min_leg, "{:+.3f}").c_str(),
              st.worst_bone.c_str(), unmeasured);
  std::printf("    %s\n", FormatFloorLine(st).c_str());
  for (const BoneMeasureSpec& spec : st.specs) {
    if (spec.kind == BoneMeasureKind::kNotMeasured) {
      std::printf("    not measured: %s (%s): %s\n", res.target_names[spec.target].c_str(), spec.role.c_str(),
                  spec.how.c_str());
    }
  }
  const bool over = !std::isfinite(st.mean_deg) || st.mean_deg >= 2.0 || st.p95_deg >= 8.0;
  totals->pairs_over += over;
  totals->hips_flips += !(st.hips_change_max_deg <= 5.0);
  if (!std::isfinite(st.floor_min_leg)) {
    ++totals->floors_unmeasured;
  } else {
    totals->floors_below += st.floor_min_leg < -kFloorGoalLeg;
  }
  if (in_twelve && std::isfinite(st.mean_deg)) totals->twelve_sum += st.mean_deg, ++totals->twelve;
}

void PrintRealTotals(const RealTotals& t) {
  std::printf("12-pair average ({CMU 01_01, Daz 02_02, Bandai walk} x {RobotExpressive, Wizard, girl, CesiumMan}): "
              "%.3f deg over %d pairs (goal < 1)\n",
              t.twelve ? t.twelve_sum / t.twelve : std::nan(""), t.twelve);
  std::printf("pairs over the goal (mean >= 2 or p95 >= 8 deg): %d of %d; hips change over 5 deg (or not measured): "
              "%d\n",
              t.pairs_over, t.pairs, t.hips_flips);
  std::printf("lowest vertex more than %.2f leg lengths below the rest floor: %d of %d pairs (%d not measured)\n",
              kFloorGoalLeg, t.floors_below, t.pairs, t.floors_unmeasured);
  std::printf("planted-foot slide: bvhfit-eval --feet\n");
}

// The 5x5 real table, printed with its totals.
void RunRealTable(const std::vector<std::string>& rigs, const std::vector<std::string>& clips, std::int64_t max_frames) {
  std::printf("real rigs: every mapped bone's world direction (body frame for hips/chest) against the source's, "
              "degrees; hips = max hips rotation change vs the source's\n");
  std::printf("%-32s %-28s %7s %7s %7s %7s %7s %7s  %s\n", "clip", "rig", "mean°", "p95°", "max°", "hips°", "floor",
              "src fl", "worst bone / not measured");
  RealTotals totals;
  for (size_t r = 0; r < rigs.size(); ++r) {
    for (size_t c = 0; c < clips.size(); ++c) {
      PrintRealRow(RunReal(clips[c], rigs[r], max_frames), r < 4 && c < 3, &totals);
    }
  }
  PrintRealTotals(totals);
}

}  // namespace
}  // namespace bvhfit

int main(int argc, char** argv) {
  using namespace bvhfit;
  EvalArgs args;
  if (!ParseEvalArgs(argc, argv, &args)) return 2;
  const std::vector<std::string> rigs = RealRigs(args.datasets), clips = RealClips(args.datasets);
  if (args.feet) return RunFeetBenchmark(rigs, clips, args.max_frames, args.only);
  const int failing = RunSyntheticTable(args.datasets, args.max_frames, args.truth_mapping);
  RunRealTable(rigs, clips, args.max_frames);
  return failing == 0 ? 0 : 1;
}
