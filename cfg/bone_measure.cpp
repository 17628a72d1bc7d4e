#include "cfg/bone_measure.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "cfg/apply_frames.h"
#include "cfg/foot_ground.h"
#include "src/rig_measure.h"
#include "src/skinned_mesh.h"

namespace bvhfit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Extent(const std::vector<Transform>& world) {
  if (world.empty()) return 0.0;
  Vec3 lo = world[0].translation, hi = lo;
  for (const Transform& t : world) lo = lo.cwiseMin(t.translation), hi = hi.cwiseMax(t.translation);
  return (hi - lo).norm();
}

bool IsDescendant(const Skeleton& s, int node, int ancestor) {
  for (int a = s.parents[node]; a != kNoParent; a = s.parents[a]) {
    if (a == ancestor) return true;
  }
  return false;
}

int Depth(const Skeleton& s, int node) {
  int d = 0;
  for (int a = s.parents[node]; a != kNoParent; a = s.parents[a]) ++d;
  return d;
}

// Children of `joint` at a distance, with zero-length children (CMU's LeftFingerBase at
// the hand) replaced by their own, as far down as needed. World positions.
std::vector<int> EffectiveChildren(const Skeleton& s, const std::vector<Transform>& world, int joint, double eps) {
  std::vector<int> out, stack = s.Children(joint);
  while (!stack.empty()) {
    const int c = stack.back();
    stack.pop_back();
    if ((world[c].translation - world[joint].translation).norm() > eps) {
      out.push_back(c);
    } else {
      for (int g : s.Children(c)) stack.push_back(g);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// A frame from a side (x) and an up (y) direction; false when they are (nearly) parallel
// or either has no length.
bool MakeFrame(const Vec3& side, const Vec3& up, Quat* frame) {
  if (side.norm() < 1e-3 * up.norm() || up.norm() < 1e-3 * side.norm() || side.norm() < 1e-12) return false;
  const Vec3 x = side.normalized();
  const Vec3 y_raw = up.normalized() - x * x.dot(up.normalized());
  if (y_raw.norm() < std::sin(DegToRad(20.0))) return false;
  const Vec3 y = y_raw.normalized();
  Mat3 m;
  m.col(0) = x, m.col(1) = y, m.col(2) = x.cross(y);
  *frame = Quat(m).normalized();
  return true;
}

const std::vector<std::string>& UpRoles() {
  static const std::vector<std::string> roles = {"Neck", "Head", "UpperChest", "Chest", "Spine"};
  return roles;
}

struct Sides {
  const BoneMeasureInput& in;
  std::vector<int> target_of_source, source_of_target;
  std::vector<int> source_mapped_parent;  // nearest mapped source ancestor (source index)
  std::vector<int> target_mapped_parent;  // nearest mapped target ancestor (target index)
  double source_eps = 0, target_eps = 0;
  Vec3 target_bone_axis = Vec3::Zero();  // LocalBoneAxis of the target, zero when none

  Vec3 SourcePos(int s) const { return in.target_from_source_axes * in.source_reference_world[s].translation; }
  Vec3 TargetPos(int t) const { return in.target_rest_world[t].translation; }
  // A world point (target axes) as a point fixed to source joint s.
  JointPoint SourceLocal(int s, const Vec3& world_target_axes) const {
    const Vec3 p = in.target_from_source_axes.transpose() * world_target_axes;
    return JointPoint{s, in.source_reference_world[s].Inverse().Apply(p)};
  }
  JointPoint TargetLocal(int t, const Vec3& world) const {
    return JointPoint{t, in.target_rest_world[t].Inverse().Apply(world)};
  }
  Vec3 SourcePoint(const JointPoint& p) const {
    return in.target_from_source_axes * in.source_reference_world[p.joint].Apply(p.local);
  }
  Vec3 TargetPoint(const JointPoint& p) const { return in.target_rest_world[p.joint].Apply(p.local); }
};

bool TryBodyFrame(const Sides& sd, BoneMeasureSpec* spec) {
  const BoneMeasureInput& in = sd.in;
  const Skeleton& ts = *in.target;
  const int t = spec->target, s = spec->source;
  // Left*/Right* pairs whose lowest common mapped ancestor is T, shallowest first: the
  // hips' thighs; the chest's clavicles, else its upper arms (CMU's clavicles start at
  // one point, which gives no side).
  struct Side {
    int depth, left, right;
  };
  std::vector<Side> sides;
  for (size_t l = 0; l < in.pairs.size(); ++l) {
    const std::string& role = in.pairs[l].role;
    if (role.rfind("Left", 0) != 0 || role.size() <= 4) continue;
    const std::string right_role = "Right" + role.substr(4);
    for (size_t r = 0; r < in.pairs.size(); ++r) {
      if (in.pairs[r].role != right_role) continue;
      const int tl = in.pairs[l].target, tr = in.pairs[r].target;
      int lca = ts.parents[tl];
      while (lca != kNoParent && !(tr == lca || IsDescendant(ts, tr, lca))) lca = ts.parents[lca];
      while (lca != kNoParent && sd.source_of_target[lca] < 0) lca = ts.parents[lca];
      if (lca != t) continue;
      sides.push_back(Side{Depth(ts, tl) + Depth(ts, tr) - 2 * Depth(ts, t), static_cast<int>(l), static_cast<int>(r)});
    }
  }
  std::stable_sort(sides.begin(), sides.end(), [](const Side& a, const Side& b) { return a.depth < b.depth; });
  std::vector<int> ups;  // up points in role order
  for (const std::string& role : UpRoles()) {
    for (size_t u = 0; u < in.pairs.size(); ++u) {
      if (in.pairs[u].role == role && IsDescendant(ts, in.pairs[u].target, t)) ups.push_back(static_cast<int>(u));
    }
  }
  for (const Side& side : sides) {
    for (int up : ups) {
      const MeasuredPair &pl = in.pairs[side.left], &pr = in.pairs[side.right], &pu = in.pairs[up];
      Quat ft, fs;
      if (!MakeFrame(sd.TargetPos(pl.target) - sd.TargetPos(pr.target), sd.TargetPos(pu.target) - sd.TargetPos(t),
                     &ft) ||
          !MakeFrame(sd.SourcePos(pl.source) - sd.SourcePos(pr.source), sd.SourcePos(pu.source) - sd.SourcePos(s),
                     &fs)) {
        continue;
      }
      spec->kind = BoneMeasureKind::kBodyFrame;
      spec->how = fmt::format("body frame: side {} -> {}, up {}", ts.names[pr.target], ts.names[pl.target],
                              ts.names[pu.target]);
      spec->target_rest_frame = ft;
      spec->source_reference_frame = fs;
      spec->target_bone_from_frame = (in.target_rest_world[t].rotation.conjugate() * ft).normalized();
      const Quat c(in.target_from_source_axes);
      spec->source_bone_from_frame =
          (in.source_reference_world[s].rotation.conjugate() * c.conjugate() * fs).normalized();
      return true;
    }
  }
  return false;
}

// True when the target node has a tail made of geometry (a child joint or an End Site),
// not only a local-axis convention.
bool HasGeometricTail(const Sides& sd, int t) {
  const Skeleton& ts = *sd.in.target;
  if (!EffectiveChildren(ts, sd.in.target_rest_world, t, sd.target_eps).empty()) return true;
  for (const Vec3& e : ts.end_sites[t]) {
    if (e.norm() > sd.target_eps) return true;
  }
  return false;
}

// Case 3 of the header, target side: the tail point fixed to T, or false.
bool TargetOwnTail(const Sides& sd, int t, JointPoint* tail, std::string* how) {
  const Skeleton& ts = *sd.in.target;
  const std::vector<Transform>& w = sd.in.target_rest_world;
  const std::vector<int> kids = EffectiveChildren(ts, w, t, sd.target_eps);
  const Vec3 head = w[t].translation;
  const bool has_axis = sd.target_bone_axis.norm() > 0.5;
  const Vec3 axis_world = w[t].rotation * sd.target_bone_axis;
  const std::string axis_name = sd.target_bone_axis == Vec3::UnitY()
                                    ? "local +Y axis (Blender's glTF convention)"
                                    : fmt::format("local ({:g}, {:g}, {:g}) axis (the rig's bone axis)",
                                                  sd.target_bone_axis.x(), sd.target_bone_axis.y(),
                                                  sd.target_bone_axis.z());
  if (kids.size() == 1) {
    *tail = sd.TargetLocal(t, w[kids[0]].translation);
    *how = "child " + ts.names[kids[0]];
    return true;
  }
  if (kids.size() > 1) {
    if (has_axis) {
      int best = -1;
      double best_deg = 15.0;
      for (int k : kids) {
        const double deg = RadToDeg(DirectionAngle(w[k].translation - head, axis_world));
        if (deg < best_deg) best_deg = deg, best = k;
      }
      if (best >= 0) {
        *tail = sd.TargetLocal(t, w[best].translation);
        *how = "child " + ts.names[best] + " (along the bone axis)";
        return true;
      }
    }
    Vec3 mean = Vec3::Zero();
    for (int k : kids) mean += w[k].translation;
    mean /= static_cast<double>(kids.size());
    if ((mean - head).norm() <= sd.target_eps) return false;
    *tail = sd.TargetLocal(t, mean);
    *how = fmt::format("mean of {} children", kids.size());
    return true;
  }
  if (!ts.end_sites[t].empty()) {
    Vec3 mean = Vec3::Zero();
    for (const Vec3& e : ts.end_sites[t]) mean += e;
    mean /= static_cast<double>(ts.end_sites[t].size());
    if (mean.norm() > sd.target_eps) {
      *tail = JointPoint{t, mean};
      *how = "End Site";
      return true;
    }
  }
  if (has_axis) {
    const int p = ts.parents[t];
    const double length = p == kNoParent ? 1.0 : std::max((head - w[p].translation).norm(), sd.target_eps * 10);
    *tail = JointPoint{t, sd.target_bone_axis * length};
    *how = axis_name;
    return true;
  }
  return false;
}

// Case 3, source side.
bool SourceOwnTail(const Sides& sd, int s, JointPoint* tail, std::string* how) {
  const Skeleton& ss = *sd.in.source;
  const std::vector<Transform>& w = sd.in.source_reference_world;
  const std::vector<int> kids = EffectiveChildren(ss, w, s, sd.source_eps / 1.0);
  if (!kids.empty()) {
    Vec3 mean = Vec3::Zero();
    for (int k : kids) mean += w[k].translation;
    mean /= static_cast<double>(kids.size());
    if ((mean - w[s].translation).norm() > sd.source_eps) {
      tail->joint = s;
      tail->local = w[s].Inverse().Apply(mean);
      *how = kids.size() == 1 ? "child " + ss.names[kids[0]] : fmt::format("mean of {} children", kids.size());
      return true;
    }
  }
  if (!ss.end_sites[s].empty()) {
    Vec3 mean = Vec3::Zero();
    for (const Vec3& e : ss.end_sites[s]) mean += e;
    mean /= static_cast<double>(ss.end_sites[s].size());
    if (mean.norm() > sd.source_eps) {
      *tail = JointPoint{s, mean};
      *how = "End Site";
      return true;
    }
  }
  return false;
}

// A foot's tail within this angle of its shin's direction does not point along the foot.
constexpr double kFootAlongShinDeg = 30.0;
// ... and a target foot this much further off its shin has a direction of its own
// (CesiumMan's ankle -> toe joint is 40 deg off its shin).
constexpr double kFootOffShinMoreDeg = 20.0;

// Whether the source foot's own tail `st` continues its shin while the target foot's `tt`
// turns away from its shin (angles at the source's reference pose and the target's rest).
// Biovision-style ankles end in an End Site 3 units straight under the ankle (a sole
// marker, not the toes): aiming a real foot, which points forward from the ankle, along it
// points the target's toes at the floor in every frame (Biovision 10_01 -> CesiumMan and
// RiggedFigure: toes 0.17-0.20 leg lengths under the floor while the source stands on its
// own). Such a foot has no direction to aim at; `why` says so.
bool SourceFootTailAlongShin(const Sides& sd, const BoneMeasureSpec& spec, const JointPoint& tt, const JointPoint& st,
                             std::string* why) {
  if (spec.role != "LeftFoot" && spec.role != "RightFoot") return false;
  const int ps = sd.source_mapped_parent[spec.source], pt = sd.target_mapped_parent[spec.target];
  if (ps < 0 || pt < 0) return false;
  const Vec3 shin_s = sd.SourcePos(spec.source) - sd.SourcePos(ps), shin_t = sd.TargetPos(spec.target) - sd.TargetPos(pt);
  const Vec3 foot_s = sd.SourcePoint(st) - sd.SourcePos(spec.source);
  const Vec3 foot_t = sd.TargetPoint(tt) - sd.TargetPos(spec.target);
  if (shin_s.norm() <= sd.source_eps || shin_t.norm() <= sd.target_eps) return false;
  const double source_deg = RadToDeg(DirectionAngle(foot_s, shin_s)), target_deg = RadToDeg(DirectionAngle(foot_t, shin_t));
  if (!(source_deg < kFootAlongShinDeg && target_deg > source_deg + kFootOffShinMoreDeg)) return false;
  *why = fmt::format("the source's foot ends along its shin ({:.0f} deg off it: a marker under the ankle, not the toes) "
                     "while the target's foot turns {:.0f} deg off its shin: turned with its source bone at its rest "
                     "relation to its parent, not aimed; no tail to measure",
                     source_deg, target_deg);
  return true;
}

void BuildSegment(const Sides& sd, BoneMeasureSpec* spec) {
  const BoneMeasureInput& in = sd.in;
  const Skeleton& ss = *in.source;
  const int s = spec->source, t = spec->target;
  // Mapped bones below S in the source tree.
  std::vector<const MeasuredPair*> below;
  for (const MeasuredPair& p : in.pairs) {
    if (p.source >= 0 && p.source < ss.size() && sd.source_mapped_parent[p.source] == s &&
        sd.source_of_target[p.target] == p.source) {
      below.push_back(&p);
    }
  }
  const Vec3 head_t = sd.TargetPos(t), head_s = sd.SourcePos(s);
  auto finish = [&](const JointPoint& tt, const JointPoint& st, const std::string& how) {
    const Vec3 dt = sd.TargetPoint(tt) - head_t, ds = sd.SourcePoint(st) - head_s;
    if (dt.norm() <= sd.target_eps || ds.norm() <= sd.source_eps) return false;
    spec->kind = BoneMeasureKind::kSegment;
    spec->target_tail = tt, spec->source_tail = st;
    spec->target_rest_dir = dt.normalized(), spec->source_reference_dir = ds.normalized();
    spec->how = how;
    return true;
  };
  if (below.size() == 1) {
    // The mapped bone below is the tail unless the source reaches it through an unmapped
    // joint that branches (CMU's LeftHand, on the way from LeftForeArm to LThumb) while the
    // target has a child of its own off the path to it (RobotExpressive's palms beside the
    // thumb): then both sides' own next joints (the wrists) are the tail (case 3).
    bool branches_below = false;
    for (int a = ss.parents[below[0]->source]; a != kNoParent && a != s; a = ss.parents[a]) {
      branches_below |= ss.Children(a).size() > 1;
    }
    bool target_side_child = false;
    const Skeleton& ts = *in.target;
    for (int c : EffectiveChildren(ts, in.target_rest_world, t, sd.target_eps)) {
      target_side_child |= c != below[0]->target && !IsDescendant(ts, below[0]->target, c);
    }
    // Unmapped source joints between that turn (CMU's Neck1, MHX's spine03, MakeHuman's
    // twist bones) still move the tail: the segment is measured between the same two mapped
    // joints on both sides, as a viewer sees it; the fit aims at its mean over the clip.
    int between = 0;
    bool turns_between = false;
    for (int a = ss.parents[below[0]->source]; a != kNoParent && a != s; a = ss.parents[a]) {
      ++between;
      turns_between |= a < static_cast<int>(in.source_turns.size()) && in.source_turns[a];
    }
    if (!(branches_below && target_side_child) &&
        finish(JointPoint{below[0]->target, Vec3::Zero()}, JointPoint{below[0]->source, Vec3::Zero()},
               "mapped child " + in.target->names[below[0]->target] +
                   (between == 0 ? ""
                                 : fmt::format(" (source: through {} unmapped joint{}{})", between, between > 1 ? "s" : "",
                                               turns_between ? " that turn in the clip" : "")))) {
      spec->source_tail_through_unmapped = between > 0;
      return;
    }
  } else if (below.size() > 1) {
    Vec3 mt = Vec3::Zero(), ms = Vec3::Zero();
    std::vector<Vec3> cdt, cds;
    for (const MeasuredPair* p : below) {
      const Vec3 dt = sd.TargetPos(p->target) - head_t, ds = sd.SourcePos(p->source) - head_s;
      mt += sd.TargetPos(p->target), ms += sd.SourcePos(p->source);
      if (dt.norm() > sd.target_eps && ds.norm() > sd.source_eps) cdt.push_back(dt.normalized()), cds.push_back(ds.normalized());
    }
    mt /= static_cast<double>(below.size()), ms /= static_cast<double>(below.size());
    if (finish(sd.TargetLocal(t, mt), sd.SourceLocal(s, ms), fmt::format("mean of {} mapped children", below.size()))) {
      spec->target_rest_child_dirs = cdt, spec->source_reference_child_dirs = cds;
      return;
    }
  }
  JointPoint tt, st;
  std::string how_t, how_s;
  const bool has_t = TargetOwnTail(sd, t, &tt, &how_t);
  const bool has_s = SourceOwnTail(sd, s, &st, &how_s);
  // A target leaf whose only tail is its local axis (no child joint, no End Site) is not
  // aimed along the source's tail: the axis is an exporter's convention, not the bone's
  // anatomy (RobotExpressive's IK feet point their +Y along the floor while a source foot
  // points from the ankle down to the toes, so aiming one at the other dips the toes into
  // the floor). It keeps its rest relation to its parent and turns as the source bone turns.
  const bool axis_only = has_t && !HasGeometricTail(sd, t);
  std::string along_shin;
  const bool foot_along_shin = has_t && has_s && !axis_only && SourceFootTailAlongShin(sd, *spec, tt, st, &along_shin);
  if (has_t && has_s && !axis_only && !foot_along_shin && finish(tt, st, "target " + how_t + ", source " + how_s)) {
    return;
  }
  spec->kind = BoneMeasureKind::kNotMeasured;
  if (foot_along_shin) {
    spec->how = along_shin;
  } else if (axis_only && has_s) {
    spec->how = "leaf with no child joint and no End Site on the target (only its " + how_t +
                "): turned with its source bone at its rest relation to its parent, not aimed; no tail to measure";
  } else if (!has_t) {
    spec->how = "no tail on the target: no child joint, no End Site, and the rig has no local bone axis (no local "
                "axis points at the child of most single-child bones)";
  } else if (!has_s) {
    spec->how = "no tail on the source: no child joint and no End Site";
  } else {
    spec->how = "the tail has no length";
  }
}


// The floor figure's fixed parts (BoneMeasureStats::floor_*), from the rest pose: the
// skinned mesh, the target's up, its rest floor and leg length. `how` says what was
// measured, or why nothing can be.
struct TargetFloor {
  bool ok = false;
  std::shared_ptr<const SkinnedMesh> mesh;  // the caller's, else loaded here
  Vec3 up = Vec3::UnitY();
  double rest_floor = kNaN, leg = kNaN;
  std::vector<int> leg_vertices;  // weighted most to a leg (see IsLegRole)
  LowestVertexSearch all_search, leg_search;
  std::string how;
  bool hips_found = false;  // the leg is measured from the Hips node (else the pelvis)
};

bool IsLegRole(const std::string& role) {
  for (const char* r : {"LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToes", "RightUpperLeg", "RightLowerLeg",
                        "RightFoot", "RightToes"}) {
    if (role == r) return true;
  }
  return false;
}

// Vertices of the legs: weighted most to a node a leg role maps, or to one below it (IK
// feet under the root count: they carry a role of their own).
std::vector<int> LegVertices(const SkinnedMesh& mesh, const Skeleton& s, const std::vector<BoneMeasureSpec>& specs) {
  std::vector<bool> leg(s.size(), false);
  for (const BoneMeasureSpec& spec : specs) {
    if (spec.target >= 0 && spec.target < s.size() && IsLegRole(spec.role)) leg[spec.target] = true;
  }
  for (int j = 0; j < s.size(); ++j) {
    if (s.parents[j] != kNoParent && leg[s.parents[j]]) leg[j] = true;  // parents come first
  }
  std::vector<int> out;
  for (size_t v = 0; v < mesh.weights.size(); ++v) {
    const int j = HeaviestJoint(mesh, static_cast<int>(v));
    if (j >= 0 && j < s.size() && leg[j]) out.push_back(static_cast<int>(v));
  }
  return out;
}

// Everything but the floor the output stands on (PlaceTargetFloor).
TargetFloor PrepareTargetFloor(const Rig& target, int hips_target, const std::vector<BoneMeasureSpec>& specs,
                               const std::shared_ptr<const SkinnedMesh>& target_mesh) {
  TargetFloor f;
  if (target.format != "gltf" || target.skin < 0) {
    f.how = "no skin (the rig has no skinned mesh)";
    return f;
  }
  if (target_mesh) {
    f.mesh = target_mesh;
  } else {
    auto mesh = std::make_shared<SkinnedMesh>();
    if (Status s = LoadSkinnedMesh(target, mesh.get()); !s) {
      f.how = "no skin: " + s.message();
      return f;
    }
    f.mesh = std::move(mesh);
  }
  const SkinnedMesh& mesh = *f.mesh;
  f.up = GuessUpAxis(target.skeleton);
  const std::vector<Transform> rest = RestWorld(target.skeleton);
  f.rest_floor = LowestSkinnedHeight(mesh, rest, f.up);
  // The leg as three.js's check takes it: the Hips node's rest height above the floor.
  const double hips_height =
      hips_target >= 0 ? rest[hips_target].translation.dot(f.up) : rest[FindPelvis(target.skeleton)].translation.dot(f.up);
  f.leg = hips_height - f.rest_floor;
  if (!std::isfinite(f.rest_floor) || !(f.leg > 0)) {
    f.how = "the hips are not above the skinned rest mesh's lowest vertex: no leg length";
    return f;
  }
  f.leg_vertices = LegVertices(mesh, target.skeleton, specs);
  f.all_search = PrepareLowestVertexSearch(mesh);
  f.leg_search = PrepareLowestVertexSearch(mesh, &f.leg_vertices);
  f.ok = true;
  f.hips_found = hips_target >= 0;
  return f;
}

// The floor the output stands on when --floor source placed it (ApplyOptions::floor_height):
// the rest floor of a rig whose bind pose floats above its node pose is not the ground.
// The floor the feet are kept on (cfg/foot_ground.h KeptFloorHeight): the scaled source
// ground can sit 0.06-0.08 leg lengths above the rest floor (Daz 02_02, Biovision 10_01),
// and judging against it put 10 of the 25 pairs under the goal while three.js, judging the
// same file against the rest floor, put every one within it.
void PlaceTargetFloor(double floor_height, TargetFloor* f) {
  if (!f->ok) return;
  const bool placed = std::isfinite(floor_height);
  if (placed) f->rest_floor = KeptFloorHeight(floor_height, f->rest_floor, f->leg);
  f->how = fmt::format("lowest of {} leg vertices ({} skinned in all) vs {}, in leg lengths ({} node {:.4g} above the "
                       "rest floor)",
                       f->leg_vertices.size(), f->mesh->bind_positions.size(),
                       placed ? "the floor --floor source stands the output on" : "the rest floor",
                       f->hips_found ? "Hips" : "pelvis", f->leg);
}

// The source side: the joints of the Hips' subtree (a dummy root at the origin, Bandai's
// joint_Root, is no foot). Its floor is where it usually stands: the median over the
// measured frames of each frame's lowest joint or End Site (the planted foot), not its
// zero pose, which need not stand at all (Bandai's has every bone along X); its leg the
// median height of the Hips above that frame's lowest point.
double LowestInside(const Skeleton& s, const std::vector<Transform>& world, const std::vector<bool>& inside) {
  double lowest = std::numeric_limits<double>::infinity();
  for (int j = 0; j < s.size(); ++j) {
    if (!inside[j]) continue;
    lowest = std::min(lowest, world[j].translation.y());  // the source is Y-up (src/conventions.h)
    for (const Vec3& e : s.end_sites[j]) lowest = std::min(lowest, world[j].Apply(e).y());
  }
  return lowest;
}

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Lowest per-frame point below the source's usual floor, in its legs; NaN when unknown.
double SourceFloorMinLeg(const std::vector<double>& lowest, const std::vector<double>& hips_height) {
  if (lowest.empty()) return kNaN;
  const double floor = Median(lowest);
  std::vector<double> leg(lowest.size());
  for (size_t i = 0; i < lowest.size(); ++i) leg[i] = hips_height[i] - lowest[i];
  const double l = Median(leg);
  if (!std::isfinite(floor) || !(l > 0)) return kNaN;
  return (*std::min_element(lowest.begin(), lowest.end()) - floor) / l;
}

}  // namespace

std::vector<bool> SourceJointsThatTurn(const RawBvh& source, const BvhLocalFrames* frames) {
  const int n = source.num_joints();
  std::vector<bool> turns(n, false);
  if (source.num_frames < 2) return turns;
  if (frames && !frames->Fits(source)) frames = nullptr;
  std::vector<Transform> first_storage, now_storage;
  const Transform* first = nullptr;
  if (frames) {
    first = frames->Frame(0);
  } else {
    BvhFrameLocal(source, 0, &first_storage);
    first = first_storage.data();
  }
  const std::int64_t step = std::max<std::int64_t>(1, source.num_frames / 2000);
  for (std::int64_t f = step; f < source.num_frames; f += step) {
    const Transform* now = nullptr;
    if (frames) {
      now = frames->Frame(f);
    } else {
      BvhFrameLocal(source, f, &now_storage);
      now = now_storage.data();
    }
    for (int j = 0; j < n; ++j) {
      if (!turns[j] && RadToDeg(AngleBetween(now[j].rotation, first[j].rotation)) > 0.01) turns[j] = true;
    }
  }
  return turns;
}

Vec3 LocalBoneAxis(const Skeleton& skeleton, const std::vector<Transform>& rest_world) {
  const double eps = 1e-6 * std::max(Extent(rest_world), 1e-12);
  const Vec3 axes[6] = {Vec3::UnitY(), -Vec3::UnitY(), Vec3::UnitX(), -Vec3::UnitX(), Vec3::UnitZ(), -Vec3::UnitZ()};
  int total = 0, along[6] = {0, 0, 0, 0, 0, 0};
  for (int j = 0; j < skeleton.size(); ++j) {
    const std::vector<int> kids = EffectiveChildren(skeleton, rest_world, j, eps);
    if (kids.size() != 1) continue;
    ++total;
    const Vec3 d = rest_world[kids[0]].translation - rest_world[j].translation;
    for (int a = 0; a < 6; ++a) along[a] += RadToDeg(DirectionAngle(d, rest_world[j].rotation * axes[a])) < 5.0;
  }
  for (int a = 0; a < 6; ++a) {
    if (total >= 3 && along[a] >= 0.8 * total) return axes[a];
  }
  return Vec3::Zero();
}

bool BonesAlongLocalY(const Skeleton& skeleton, const std::vector<Transform>& rest_world) {
  return LocalBoneAxis(skeleton, rest_world) == Vec3::UnitY();
}

std::vector<BoneMeasureSpec> BuildBoneMeasures(const BoneMeasureInput& in) {
  const int ns = in.source->size(), nt = in.target->size();
  Sides sd{in, std::vector<int>(ns, -1), std::vector<int>(nt, -1), std::vector<int>(ns, -1), std::vector<int>(nt, -1)};
  std::vector<bool> valid(in.pairs.size(), false);
  for (size_t i = 0; i < in.pairs.size(); ++i) {
    const MeasuredPair& p = in.pairs[i];
    valid[i] = p.source >= 0 && p.source < ns && p.target >= 0 && p.target < nt &&
               static_cast<int>(in.source_reference_world.size()) == ns &&
               static_cast<int>(in.target_rest_world.size()) == nt;
    if (!valid[i] || sd.source_of_target[p.target] >= 0 || sd.target_of_source[p.source] >= 0) continue;
    sd.source_of_target[p.target] = p.source;
    sd.target_of_source[p.source] = p.target;
  }
  for (int s = 0; s < ns; ++s) {
    for (int a = in.source->parents[s]; a != kNoParent; a = in.source->parents[a]) {
      if (sd.target_of_source[a] >= 0) {
        sd.source_mapped_parent[s] = a;
        break;
      }
    }
  }
  for (int t = 0; t < nt; ++t) {
    for (int a = in.target->parents[t]; a != kNoParent; a = in.target->parents[a]) {
      if (sd.source_of_target[a] >= 0) {
        sd.target_mapped_parent[t] = a;
        break;
      }
    }
  }
  sd.source_eps = 1e-5 * std::max(Extent(in.source_reference_world), 1e-12);
  sd.target_eps = 1e-5 * std::max(Extent(in.target_rest_world), 1e-12);
  if (static_cast<int>(in.target_rest_world.size()) == nt) sd.target_bone_axis = LocalBoneAxis(*in.target, in.target_rest_world);

  std::vector<BoneMeasureSpec> specs(in.pairs.size());
  for (size_t i = 0; i < in.pairs.size(); ++i) {
    BoneMeasureSpec& spec = specs[i];
    spec.source = in.pairs[i].source, spec.target = in.pairs[i].target, spec.role = in.pairs[i].role;
    if (!valid[i]) {
      spec.how = "the pair's indices are out of range";
      continue;
    }
    if (sd.source_of_target[spec.target] != spec.source) {
      spec.how = "the target node is driven by another pair";
      continue;
    }
    if (TryBodyFrame(sd, &spec)) continue;
    BuildSegment(sd, &spec);
  }
  return specs;
}

void BoneErrorsDeg(const std::vector<BoneMeasureSpec>& specs, const Mat3& c, const std::vector<Transform>& sw,
                   const std::vector<Transform>& tw, std::vector<double>* errors_deg) {
  errors_deg->assign(specs.size(), kNaN);
  const Quat cq(c);
  const int ns = static_cast<int>(sw.size()), nt = static_cast<int>(tw.size());
  for (size_t i = 0; i < specs.size(); ++i) {
    const BoneMeasureSpec& spec = specs[i];
    if (spec.kind == BoneMeasureKind::kNotMeasured || spec.source >= ns || spec.target >= nt) continue;
    if (spec.kind == BoneMeasureKind::kBodyFrame) {
      const Quat ft = tw[spec.target].rotation * spec.target_bone_from_frame;
      const Quat fs = cq * sw[spec.source].rotation * spec.source_bone_from_frame;
      (*errors_deg)[i] = RadToDeg(AngleBetween(ft, fs));
      continue;
    }
    if (spec.target_tail.joint >= nt || spec.source_tail.joint >= ns) continue;
    const Vec3 dt = tw[spec.target_tail.joint].Apply(spec.target_tail.local) - tw[spec.target].translation;
    const Vec3 ds = c * (sw[spec.source_tail.joint].Apply(spec.source_tail.local) - sw[spec.source].translation);
    if (dt.norm() < 1e-12 || ds.norm() < 1e-12) continue;
    (*errors_deg)[i] = RadToDeg(DirectionAngle(dt, ds));
  }
}

int HipsSpecIndex(const std::vector<BoneMeasureSpec>& specs) {
  for (size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].role == "Hips") return static_cast<int>(i);
  }
  return -1;
}

double HipsChangeDeg(const BoneMeasureSpec& hips, const Mat3& c, const std::vector<Transform>& source_first,
                     const std::vector<Transform>& target_first, const std::vector<Transform>& source_now,
                     const std::vector<Transform>& target_now) {
  const Quat cq(c);
  const Quat target_change = target_now[hips.target].rotation * target_first[hips.target].rotation.conjugate();
  const Quat source_change =
      cq * source_now[hips.source].rotation * source_first[hips.source].rotation.conjugate() * cq.conjugate();
  return RadToDeg(AngleBetween(target_change, source_change));
}


// The measure samples at most this many frames of a clip for the feet (cfg/foot_measure.h).
constexpr std::int64_t kFeetMeasureFrames = 500;

struct PreparedMeasure {
  Mat3 target_from_source_axes = Mat3::Identity();
  std::vector<MeasuredPair> pairs;
  std::int64_t step = 1;
  Skeleton source_skeleton;
  std::vector<BoneMeasureSpec> specs;
  int hips = -1;  // HipsSpecIndex(specs)
  TargetFloor floor;  // floor_height not placed yet
  // Per measured frame (0, step, 2 step, ...): the source's world pose, and with a Hips pair
  // the lowest joint or End Site of its subtree and the Hips height.
  std::vector<std::vector<Transform>> source_world;
  std::vector<double> source_lowest, source_hips;
  // The feet measure's source half: contacts and foot paths (PrepareFeetOfPairs of pairs).
  PreparedFeetMeasure feet;
};

namespace {

// The specs of `pairs`, judged from the source's reference pose (its zero pose when
// reference_frame is outside the clip) against the target's rest.
std::vector<BoneMeasureSpec> SpecsOfPairs(const RawBvh& source, const Skeleton& source_skeleton, const Rig& target,
                                          const Mat3& target_from_source_axes, const std::vector<MeasuredPair>& pairs,
                                          std::int64_t reference_frame, const BvhLocalFrames* frames) {
  BoneMeasureInput in;
  in.source = &source_skeleton;
  in.target = &target.skeleton;
  if (reference_frame >= 0 && reference_frame < source.num_frames) {
    BvhFrameWorld(source, reference_frame, &in.source_reference_world);
  } else {
    in.source_reference_world = RestWorld(source_skeleton);
  }
  in.target_rest_world = RestWorld(target.skeleton);
  in.target_from_source_axes = target_from_source_axes;
  in.pairs = pairs;
  in.source_turns = SourceJointsThatTurn(source, frames);
  return BuildBoneMeasures(in);
}

// The source's world pose at every measured frame, and with a Hips pair its lowest point
// and Hips height there (the source's own floor figure).
void SampleSourceFrames(const RawBvh& source, const BvhLocalFrames* frames, PreparedMeasure* p) {
  const Skeleton& sskel = p->source_skeleton;
  const int hips_source = p->hips >= 0 ? p->specs[p->hips].source : -1;
  std::vector<bool> hips_subtree(sskel.size(), false);
  for (int j = 0; j < sskel.size() && hips_source >= 0; ++j) {
    hips_subtree[j] = j == hips_source || IsDescendant(sskel, j, hips_source);
  }
  p->source_world.reserve(static_cast<size_t>((source.num_frames + p->step - 1) / p->step));
  for (std::int64_t f = 0; f < source.num_frames; f += p->step) {
    p->source_world.emplace_back();
    std::vector<Transform>& sw = p->source_world.back();
    if (frames) {
      BvhFrameWorldFrom(source, *frames, f, &sw);
    } else {
      BvhFrameWorld(source, f, &sw);
    }
    if (hips_source >= 0) {
      p->source_lowest.push_back(LowestInside(sskel, sw, hips_subtree));
      p->source_hips.push_back(sw[hips_source].translation.y());
    }
  }
}

PreparedFeetMeasure FeetOfMeasuredPairs(const RawBvh& source, const std::vector<MeasuredPair>& pairs,
                                        const BvhLocalFrames* frames) {
  std::vector<int> pair_source, pair_target;
  std::vector<std::string> roles;
  for (const MeasuredPair& p : pairs) pair_source.push_back(p.source), pair_target.push_back(p.target), roles.push_back(p.role);
  return PrepareFeetOfPairs(source, pair_source, pair_target, roles, frames);
}

}  // namespace

std::shared_ptr<const PreparedMeasure> PrepareMeasure(const RawBvh& source, const Rig& target,
                                                      const Mat3& target_from_source_axes,
                                                      const std::vector<MeasuredPair>& pairs,
                                                      std::int64_t reference_frame, std::int64_t step,
                                                      const std::shared_ptr<const SkinnedMesh>& target_mesh,
                                                      const BvhLocalFrames* frames) {
  if (frames && !frames->Fits(source)) frames = nullptr;
  auto p = std::make_shared<PreparedMeasure>();
  p->target_from_source_axes = target_from_source_axes;
  p->pairs = pairs;
  p->step = std::max<std::int64_t>(1, step);
  p->source_skeleton = BvhSkeleton(source);
  p->specs = SpecsOfPairs(source, p->source_skeleton, target, target_from_source_axes, pairs, reference_frame, frames);
  p->hips = HipsSpecIndex(p->specs);
  p->floor = PrepareTargetFloor(target, p->hips >= 0 ? p->specs[p->hips].target : -1, p->specs, target_mesh);
  SampleSourceFrames(source, frames, p.get());
  p->feet = FeetOfMeasuredPairs(source, pairs, frames);
  return p;
}

Status MeasureRetarget(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const std::vector<MeasuredPair>& pairs, std::int64_t reference_frame, std::int64_t step,
                       BoneMeasureStats* out, const std::shared_ptr<const SkinnedMesh>& target_mesh) {
  *out = BoneMeasureStats{};
  if (Status st = ValidateCfg(cfg, source, target, "cfg"); !st) return st;
  const std::shared_ptr<const PreparedMeasure> prepared =
      PrepareMeasure(source, target, apply.target_from_source_axes, pairs, reference_frame, step, target_mesh);
  return MeasureRetarget(source, target, cfg, apply, *prepared, out);
}

namespace {

// The sums of the per-frame measures, until FinishBoneStats turns them into the stats.
struct MeasureSums {
  std::vector<double> bone_sum;  // per spec
  std::vector<double> all;       // every finite bone error of every frame
  double hips_max = kNaN;
  double floor_sum = 0, floor_min = std::numeric_limits<double>::infinity();
  std::vector<Transform> target_first;                 // the target's world pose at frame 0
  const std::vector<Transform>* source_first = nullptr;  // the source's (prepared)
};

// The lowest vertex at one frame (target world `tw`): the whole mesh's and the legs'.
void MeasureFloorAtFrame(const TargetFloor& floor, const Skeleton& target, const std::vector<Transform>& tw,
                         std::int64_t frame, MeasureSums* sums, BoneMeasureStats* out) {
  int joint = -1;
  const double any =
      (LowestSkinnedHeight(*floor.mesh, floor.all_search, tw, floor.up, nullptr, &joint) - floor.rest_floor) / floor.leg;
  if (!(out->floor_any_min_leg <= any)) {
    out->floor_any_min_leg = any;
    out->floor_any_worst_joint = joint >= 0 ? target.names[joint] : std::string("(no joint)");
  }
  if (floor.leg_vertices.empty()) return;
  const double h =
      (LowestSkinnedHeight(*floor.mesh, floor.leg_search, tw, floor.up, nullptr, &joint) - floor.rest_floor) / floor.leg;
  sums->floor_sum += h;
  if (h < sums->floor_min) {
    sums->floor_min = h, out->floor_worst_frame = frame;
    out->floor_worst_joint = joint >= 0 ? target.names[joint] : std::string("(no joint)");
  }
}

// The bone directions and the hips change at one frame (source world `sw`, target `tw`).
void MeasureBonesAtFrame(const Mat3& c, int hips, const std::vector<Transform>& sw, const std::vector<Transform>& tw,
                         std::int64_t frame, std::vector<double>* errors, MeasureSums* sums, BoneMeasureStats* out) {
  if (frame == 0) sums->target_first = tw, sums->source_first = &sw;
  BoneErrorsDeg(out->specs, c, sw, tw, errors);
  for (size_t i = 0; i < errors->size(); ++i) {
    const double e = (*errors)[i];
    if (!std::isfinite(e)) continue;
    BoneMeasureStats::Bone& b = out->bones[i];
    sums->bone_sum[i] += e;
    ++b.frames;
    if (!(b.max_deg >= e)) b.max_deg = e, b.worst_frame = frame;
    sums->all.push_back(e);
  }
  if (hips >= 0) {
    const double h = HipsChangeDeg(out->specs[hips], c, *sums->source_first, sums->target_first, sw, tw);
    sums->hips_max = std::max(sums->hips_max, h);
    out->hips_change_frames_over_5 += h > 5.0;
  }
}

// Applies through `plan` (or reads `written`) at every measured frame and adds up the floor,
// bones and hips.
void MeasureFrames(const RawBvh& source, const Rig& target, const ApplyPlan& plan, const TargetMotion* written,
                   const Mat3& c, const PreparedMeasure& prepared, const TargetFloor& floor, MeasureSums* sums,
                   BoneMeasureStats* out) {
  ApplyScratch scratch;
  std::vector<Transform> local(plan.target_rest_local.size()), tw;
  std::vector<double> errors;
  for (std::int64_t f = 0, k = 0; f < source.num_frames; f += prepared.step, ++k) {
    PlannedOrWrittenFrame(plan, source, written, f, &scratch, local.data());
    LocalToWorld(target.skeleton, local, &tw);
    if (floor.ok) MeasureFloorAtFrame(floor, target.skeleton, tw, f, sums, out);
    MeasureBonesAtFrame(c, prepared.hips, prepared.source_world[static_cast<size_t>(k)], tw, f, &errors, sums, out);
    ++out->frames;
  }
}

// The stats from the sums: the floor figures, per-bone means, what was not measured, the
// worst bone, and mean / p95 / max over every bone and frame.
void FinishBoneStats(const Skeleton& target, const PreparedMeasure& prepared, const TargetFloor& floor,
                     MeasureSums* sums, BoneMeasureStats* out) {
  out->hips_change_max_deg = sums->hips_max;
  out->floor_how = floor.how;
  if (floor.ok && floor.leg_vertices.empty()) out->floor_how = "no skinned vertex belongs to a mapped leg";
  if (floor.ok && !floor.leg_vertices.empty() && out->frames > 0) {
    out->floor_min_leg = sums->floor_min;
    out->floor_mean_leg = sums->floor_sum / static_cast<double>(out->frames);
  }
  out->source_floor_min_leg = SourceFloorMinLeg(prepared.source_lowest, prepared.source_hips);
  double worst = -1;
  for (size_t i = 0; i < out->bones.size(); ++i) {
    BoneMeasureStats::Bone& b = out->bones[i];
    const BoneMeasureSpec& spec = out->specs[i];
    if (b.frames > 0) b.mean_deg = sums->bone_sum[i] / static_cast<double>(b.frames);
    if (spec.kind == BoneMeasureKind::kNotMeasured) {
      out->not_measured.push_back(fmt::format("{}: {}", spec.target >= 0 && spec.target < target.size()
                                                            ? target.names[spec.target]
                                                            : std::to_string(spec.target),
                                              spec.how));
    }
    if (b.frames > 0 && b.max_deg > worst) worst = b.max_deg, out->worst_bone = target.names[spec.target];
  }
  if (prepared.hips < 0) out->not_measured.push_back("hips rotation change: no pair has the Hips role");
  if (!std::isfinite(out->floor_min_leg)) out->not_measured.push_back("lowest skinned vertex height: " + out->floor_how);
}

void FinishDirectionStats(std::vector<double>* all, BoneMeasureStats* out) {
  if (all->empty()) return;
  double total = 0;
  for (double v : *all) total += v;
  out->mean_deg = total / static_cast<double>(all->size());
  std::sort(all->begin(), all->end());
  out->p95_deg = (*all)[std::min(all->size() - 1, static_cast<size_t>(0.95 * static_cast<double>(all->size())))];
  out->max_deg = all->back();
}

}  // namespace

Status MeasureRetarget(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                       const PreparedMeasure& prepared, BoneMeasureStats* out, const TargetMotion* written) {
  *out = BoneMeasureStats{};
  if (Status st = ValidateCfg(cfg, source, target, "cfg"); !st) return st;
  if (prepared.target_from_source_axes != apply.target_from_source_axes) {
    return Status::Error("the measure was prepared for another C (target_from_source_axes) than the apply's");
  }
  out->specs = prepared.specs;
  out->bones.assign(out->specs.size(), BoneMeasureStats::Bone{});
  MeasureSums sums;
  sums.bone_sum.assign(out->specs.size(), 0.0);
  sums.hips_max = prepared.hips >= 0 ? 0.0 : kNaN;
  TargetFloor floor = prepared.floor;  // the rest floor replaced by where the output stands (prepared is shared)
  if (floor.ok) PlaceTargetFloor(apply.floor_height, &floor);
  if (written && (written->num_frames != source.num_frames || written->num_nodes != target.skeleton.size())) {
    return Status::Error("the written motion given to the measure is not this clip's on this rig");
  }
  const ApplyPlan plan = MakeApplyPlan(source, target, cfg, apply);
  MeasureFrames(source, target, plan, written, apply.target_from_source_axes, prepared, floor, &sums, out);
  FinishBoneStats(target.skeleton, prepared, floor, &sums, out);
  std::string why_not;
  if (Status st = MeasurePreparedFeet(source, target, plan, apply, prepared.feet, kFeetMeasureFrames, &out->feet,
                                      &why_not, written);
      !st) {
    return st;
  }
  if (out->feet.empty()) out->not_measured.push_back("planted-foot slide and floor penetration: " + why_not);
  FinishDirectionStats(&sums.all, out);
  return Status::Ok();
}

std::string FormatMeasureLine(const BoneMeasureStats& stats) {
  int measured = 0;
  for (const BoneMeasureStats::Bone& b : stats.bones) measured += b.frames > 0;
  if (!std::isfinite(stats.mean_deg)) return "bone directions: not measured (no bone has a tail)";
  std::string line = fmt::format("bone directions: mean {:.2f}, p95 {:.2f}, max {:.2f} deg over {} bones x {} frames",
                                 stats.mean_deg, stats.p95_deg, stats.max_deg, measured, stats.frames);
  if (std::isfinite(stats.hips_change_max_deg)) {
    line += fmt::format("; hips rotation change vs source max {:.2f} deg", stats.hips_change_max_deg);
  } else {
    line += "; hips rotation change: not measured (no Hips)";
  }
  return line;
}

std::string FormatFloorLine(const BoneMeasureStats& stats) {
  if (!std::isfinite(stats.floor_min_leg)) return "lowest leg vertex: not measured: " + stats.floor_how;
  std::string line = fmt::format("lowest leg vertex {:+.3f} leg lengths vs the floor (frame {}, {}; mean {:+.3f}); "
                                 "whole mesh {:+.3f} ({})",
                                 stats.floor_min_leg, stats.floor_worst_frame, stats.floor_worst_joint,
                                 stats.floor_mean_leg, stats.floor_any_min_leg, stats.floor_any_worst_joint);
  if (std::isfinite(stats.source_floor_min_leg)) {
    line += fmt::format("; source's own feet {:+.3f} of its leg vs the floor it stands on", stats.source_floor_min_leg);
  } else {
    line += "; source's own feet: not measured (no Hips pair)";
  }
  return line;
}

}  // namespace bvhfit
