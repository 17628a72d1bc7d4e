#include "cfg/foot_plant.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "src/rig_measure.h"

namespace bvhfit {

// Chosen on the 25 real pairs (5 rigs x 5 clips), three.js measuring at 40 times. The pair
// that binds is RobotExpressive x Biovision 10_01: both feet planted for 4 s while the
// pelvis winds up, on hips 5-6x wider (per leg length) than the scaled source's, so the
// feet need corrections up to 0.16 leg lengths. The pelvis turn first: the goal allows the
// hips' rotation change 5 deg from the source's, and the turn is measured from the first
// frame, so two budgets of it must fit: 2 (slide 2.56x -> 2.21x the source's at a leg budget
// of 2.25, 3 / 4: 2.06x / 1.94x). The legs then need ~12: leg budget 2.25 / 4 / 6 / 10 / 12 /
// unlimited -> slide 2.21 / 1.86 / 1.61 / 1.29 / 1.15 / 1.00x (retarget's summary). Issue
// 13's goal per pair (pooled over its segments) holds there with room (mean 0.65, p95 4.03
// deg), but that pair's thighs are then off more than the rest (segment mean 3.18, p95
// 10.98); every other pair's worst segment stays under 1 (mean) and 3.7 (p95), lower than
// with the 2.25 budget alone, since the turn leaves the legs less to do. bvhfit-eval --feet
// with both: every pair's slide 0.95-1.15x the source's (RobotExpressive x CMU 01_01 1.00,
// x Biovision 10_01 1.15), hips change vs the source's at most 3.87 deg (girl x CMU 01_01),
// no knee flips.
const double kFollowDirectionBudgetDeg = 12.0;
const double kFollowPelvisTurnBudgetDeg = 2.0;

namespace {

// Signed angle (radians) turning direction a into b about unit axis n (a, b perpendicular to n).
double SignedAngleAbout(const Vec3& a, const Vec3& b, const Vec3& n) {
  return std::atan2(n.dot(a.cross(b)), a.dot(b));
}

// Recomputes world transforms of `node` and everything below it after its local changed.
// Depth-first arrays (parent < index) make this one forward loop.
// `posed` (FootPlan::posed; empty: every node): only these are recomputed; every ancestor
// of a posed node is posed, so the ones below `node` are all reached.
void RefreshSubtree(const Skeleton& rig, const std::vector<Transform>& local, int node, std::vector<Transform>* world,
                    std::vector<char>* dirty, const std::vector<char>& posed = {}) {
  dirty->assign(rig.size(), 0);
  (*dirty)[node] = 1;
  const int p = rig.parents[node];
  (*world)[node] = p == kNoParent ? local[node] : (*world)[p] * local[node];
  const bool all = posed.empty();
  for (int j = node + 1; j < rig.size(); ++j) {
    const int q = rig.parents[j];
    if (q == kNoParent || !(*dirty)[q] || !(all || posed[j])) continue;
    (*dirty)[j] = 1;
    (*world)[j] = (*world)[q] * local[j];
  }
}

// The world transforms of FootPlan::posed's nodes (every node when it is empty), as
// LocalToWorld computes them; the others are left as they were and never read.
void PoseWorld(const Skeleton& rig, const std::vector<Transform>& local, const std::vector<char>& posed,
               std::vector<Transform>* world) {
  if (posed.empty()) {
    LocalToWorld(rig, local, world);
    return;
  }
  world->resize(rig.size());
  for (int j = 0; j < rig.size(); ++j) {
    if (!posed[j]) continue;
    const int p = rig.parents[j];
    (*world)[j] = p == kNoParent ? local[j] : (*world)[p] * local[j];
  }
}

Quat ParentWorldRotation(const Skeleton& rig, const std::vector<Transform>& world, int node) {
  const int p = rig.parents[node];
  return p == kNoParent ? Quat::Identity() : world[p].rotation;
}

bool IsBelow(const Skeleton& rig, int node, int ancestor) {
  for (int a = rig.parents[node]; a != kNoParent; a = rig.parents[a]) {
    if (a == ancestor) return true;
  }
  return false;
}

double Smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// How far (along up) the hips must drop so `goal` is within `reach` of `hip`; 0 when it is.
double DropToReach(const Vec3& hip, const Vec3& goal, double reach, const Vec3& up) {
  const Vec3 v = goal - hip;
  if (v.norm() <= reach) return 0.0;
  const double a = v.dot(up);
  const double disc = a * a - v.squaredNorm() + reach * reach;
  // |v + d up| = reach; the smaller root is where the hip first gets close enough. Without
  // one (too far sideways) dropping to the goal's height is the nearest it gets.
  const double d = disc >= 0 ? -a - std::sqrt(disc) : -a;
  return std::max(0.0, d);
}

struct LegState {
  Vec3 goal = Vec3::Zero();
  bool active = false;
  Vec3 effector_in_shin = Vec3::Zero();
  Quat foot_world_rotation = Quat::Identity();
};

struct PlanScratch {
  std::vector<Transform> world;
  std::vector<LegState> state;
  std::vector<char> dirty;
  std::vector<Vec3> lever, correction, ankle;  // per leg, for the pelvis turn
  std::vector<double> weight;
};

// Per thread and kept: ApplyFootPlan runs on every frame of every writer and API call,
// maybe on several threads at once, and an apply loop allocates nothing after its first
// frame. BuildFootPlan sizes the planning thread's, so its first frame does not either.
PlanScratch& ThreadScratch() {
  thread_local PlanScratch scratch;
  return scratch;
}

// FootPlan::posed for `plan` (legs, hips and pelvis filled): the nodes ApplyFootPlan reads
// the world transform of, with their ancestors.
std::vector<char> PosedNodes(const FootPlan& plan, const Skeleton& rig) {
  std::vector<char> posed(rig.size(), 0);
  auto mark = [&](int j) {
    if (j < 0 || j >= rig.size()) return;
    posed[j] = 1;
    if (rig.parents[j] != kNoParent) posed[rig.parents[j]] = 1;  // ParentWorldRotation
  };
  for (const PlantedLeg& leg : plan.legs) {
    mark(leg.chain.upper), mark(leg.chain.lower), mark(leg.chain.foot);
  }
  mark(plan.hips);
  mark(plan.pelvis);
  if (plan.pelvis >= 0) {
    for (int j = plan.pelvis + 1; j < rig.size(); ++j) {
      if (rig.parents[j] == plan.pelvis) posed[j] = 1;
    }
  }
  for (int j = rig.size() - 1; j >= 0; --j) {  // parent < index: one pass from the end
    if (posed[j] && rig.parents[j] != kNoParent) posed[rig.parents[j]] = 1;
  }
  return posed;
}

void ReserveScratch(int nodes, size_t legs) {
  PlanScratch& s = ThreadScratch();
  s.world.reserve(static_cast<size_t>(nodes));
  s.dirty.reserve(static_cast<size_t>(nodes));
  s.state.reserve(legs);
  s.lever.reserve(legs);
  s.correction.reserve(legs);
  s.ankle.reserve(legs);
  s.weight.reserve(legs);
}

}  // namespace

LegChain TargetChainOf(const LegChain& source_chain, const Cfg& cfg) {
  LegChain t;
  t.name = source_chain.name;
  for (const CfgLine& line : cfg.lines) {
    if (line.source < 0) continue;
    if (line.source == source_chain.upper) t.upper = line.target;
    if (line.source == source_chain.lower) t.lower = line.target;
    if (line.source == source_chain.foot) t.foot = line.target;
    if (line.source == source_chain.toe) t.toe = line.target;
  }
  return t;
}

TwoBoneIkResult SolveTwoBoneIk(const Vec3& hip, const Vec3& knee, const Vec3& ankle, const Vec3& target,
                               const Vec3& straight_normal) {
  TwoBoneIkResult r;
  r.knee = knee;
  r.ankle = ankle;
  const double l1 = (knee - hip).norm(), l2 = (ankle - knee).norm();
  const Vec3 to_ankle = ankle - hip;
  if (l1 < 1e-12 || l2 < 1e-12 || to_ankle.norm() < 1e-12) return r;
  const Vec3 u0 = to_ankle.normalized();
  // The chain's plane normal, oriented so that u0 x n0 points to the knee's side.
  Vec3 n0 = (knee - hip).cross(to_ankle);
  if (n0.norm() < std::sin(DegToRad(0.5)) * l1 * to_ankle.norm()) {
    n0 = straight_normal - straight_normal.dot(u0) * u0;
    if (n0.norm() < 1e-9) n0 = u0.unitOrthogonal();
  }
  n0.normalize();
  const Vec3 to_target = target - hip;
  const double d_wanted = to_target.norm();
  const Vec3 u = d_wanted > 1e-12 ? Vec3(to_target / d_wanted) : u0;
  const double d_min = std::abs(l1 - l2), d_max = l1 + l2;
  const double d = std::clamp(d_wanted, d_min, d_max);
  r.reached = d_wanted >= d_min - 1e-9 * d_max && d_wanted <= d_max + 1e-9 * d_max;
  const Quat swing = Quat::FromTwoVectors(u0, u);
  const Vec3 n = (swing * n0).normalized();
  const Vec3 b = u.cross(n);  // toward the knee's side
  const double cos_a = std::clamp((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0, 1.0);
  const double sin_a = std::sqrt(std::max(0.0, 1.0 - cos_a * cos_a));
  r.knee = hip + l1 * (cos_a * u + sin_a * b);
  const Vec3 swung_thigh = swing * (knee - hip);
  const Quat bend1(Eigen::AngleAxisd(SignedAngleAbout(swung_thigh, r.knee - hip, n), n));
  r.thigh_delta = (bend1 * swing).normalized();
  const Vec3 end = hip + d * u;
  const Vec3 shin_now = r.thigh_delta * (ankle - knee);
  r.shin_delta = Quat(Eigen::AngleAxisd(SignedAngleAbout(shin_now, end - r.knee, n), n)).normalized();
  r.ankle = r.knee + r.shin_delta * shin_now;
  return r;
}

namespace {

double AngleBetween(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// How far (radians) the IK to `goal` turns the thigh or the shin, whichever turns more.
double LegTurn(const Vec3& hip, const Vec3& knee, const Vec3& ankle, const Vec3& goal, const Vec3& straight_normal) {
  const TwoBoneIkResult ik = SolveTwoBoneIk(hip, knee, ankle, goal, straight_normal);
  return std::max(AngleBetween(knee - hip, ik.knee - hip), AngleBetween(ankle - knee, ik.ankle - ik.knee));
}

}  // namespace

Vec3 GoalWithinBudget(const Vec3& hip, const Vec3& knee, const Vec3& ankle, const Vec3& goal,
                      const Vec3& straight_normal, double budget_rad) {
  if (!(budget_rad < std::numeric_limits<double>::infinity())) return goal;
  if (LegTurn(hip, knee, ankle, goal, straight_normal) <= budget_rad) return goal;
  // The turn is 0 at the ankle and over budget at the goal: the fraction where it reaches
  // the budget. 40 halvings leave 1e-12 of the correction, far below a file's decimals.
  const Vec3 correction = goal - ankle;
  double within = 0.0, over = 1.0;
  for (int k = 0; k < 40; ++k) {
    const double t = 0.5 * (within + over);
    (LegTurn(hip, knee, ankle, ankle + t * correction, straight_normal) <= budget_rad ? within : over) = t;
  }
  return ankle + within * correction;
}

double PlantWeight(const PlantedLeg& leg, std::int64_t blend_frames, std::int64_t frame, int* contact) {
  *contact = -1;
  double best = 0.0;
  const auto& c = leg.contacts;
  // The contact starting after `frame` and the one before it are the only candidates.
  auto it = std::upper_bound(c.begin(), c.end(), frame, [](std::int64_t f, const ContactInterval& i) { return f < i.first; });
  for (auto k : {it - c.begin() - 1, it - c.begin()}) {
    if (k < 0 || k >= static_cast<std::ptrdiff_t>(c.size())) continue;
    const ContactInterval& i = c[k];
    const std::int64_t dist = frame < i.first ? i.first - frame : (frame > i.last ? frame - i.last : 0);
    const double w = dist == 0 ? 1.0 : Smoothstep(1.0 - static_cast<double>(dist) / static_cast<double>(blend_frames + 1));
    if (w > best) best = w, *contact = static_cast<int>(k);
  }
  return best;
}

namespace {

Vec3 Horizontal(const Vec3& v, const Vec3& up) { return v - v.dot(up) * up; }

// The output's world pose at a frame: ApplyFrame with the options, or, when the caller made
// the output without its hook (`uncorrected`), that frame with the hook run on it (what
// ApplyFrame does after the same rotations and grounding).
struct OutputFrames {
  const RawBvh& source;
  const Rig& target;
  const Cfg& cfg;
  const ApplyOptions& apply;
  const TargetMotion* uncorrected;  // null or every frame, matching source and target
  void World(std::int64_t f, std::vector<Transform>* local, std::vector<Transform>* world) const {
    if (uncorrected) {
      local->assign(uncorrected->Frame(f), uncorrected->Frame(f) + uncorrected->num_nodes);
      if (apply.after_frame) apply.after_frame(f, local);
    } else {
      ApplyFrame(source, target, cfg, apply, f, local);
    }
    LocalToWorld(target.skeleton, *local, world);
  }
};

// kFollow's per-leg plan: the source's ankle path in the target's world, and per contact
// the anchor that makes the correction smallest (the mean over sampled contact frames of
// the output's foot less that path, horizontal) with the corrections at its two ends.
void FollowContacts(const OutputFrames& output, const ApplyOptions& apply, const std::vector<Vec3>& source_ankle,
                    int samples_per_contact, const FootPlan& plan, PlantedLeg* leg) {
  leg->followed_world.resize(source_ankle.size());
  for (size_t f = 0; f < source_ankle.size(); ++f) {
    leg->followed_world[f] = apply.target_from_source_axes * source_ankle[f] * apply.scale;
  }
  std::vector<Transform> local, world;
  auto output_foot = [&](std::int64_t f) {
    output.World(f, &local, &world);
    return world[leg->chain.foot].translation;
  };
  for (const ContactInterval& c : leg->contacts) {
    const int n = static_cast<int>(std::min<std::int64_t>(std::max(1, samples_per_contact), c.frames()));
    Vec3 sum = Vec3::Zero(), first = Vec3::Zero(), last = Vec3::Zero();
    for (int k = 0; k < n; ++k) {
      const std::int64_t f = n == 1 ? c.first : c.first + (c.last - c.first) * k / (n - 1);
      const Vec3 offset = Horizontal(output_foot(f) - leg->followed_world[f], plan.up);
      sum += offset;
      if (k == 0) first = offset;
      if (k == n - 1) last = offset;
    }
    const Vec3 anchor = sum / n;
    leg->plant_world.push_back(anchor);
    leg->start_correction.push_back(anchor - first);
    leg->end_correction.push_back(anchor - last);
  }
}

}  // namespace

namespace {

// The nearest node above every leg's upper node (the pelvis the legs hang from), -1 if none.
int CommonAncestor(const Skeleton& rig, const std::vector<PlantedLeg>& legs) {
  for (int a = rig.parents[legs.front().chain.upper]; a != kNoParent; a = rig.parents[a]) {
    bool all = true;
    for (const PlantedLeg& leg : legs) all = all && IsBelow(rig, leg.chain.upper, a);
    if (all) return a;
  }
  return -1;
}

}  // namespace

double PelvisTurnRad(const std::vector<Vec3>& lever_world, const std::vector<Vec3>& correction_world,
                     const std::vector<double>& weight, const Vec3& up, double budget_rad) {
  if (!(budget_rad > 0.0)) return 0.0;
  double along = 0.0, levers = 0.0;
  for (size_t i = 0; i < lever_world.size(); ++i) {
    // A turn by a small angle moves the hip (and a leg keeping its direction) by angle * up x lever.
    const Vec3 tangent = up.cross(Horizontal(lever_world[i], up));
    along += weight[i] * correction_world[i].dot(tangent);
    levers += tangent.squaredNorm();
  }
  if (!(levers > 0.0)) return 0.0;
  return budget_rad * std::tanh(along / levers / budget_rad);
}

Status BuildFootPlan(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& apply,
                     const SourceContacts& contacts, const std::vector<LegChain>& legs, const Vec3& target_up,
                     double target_floor_height, const FootPlantOptions& options, FootPlan* out,
                     const TargetMotion* uncorrected) {
  *out = FootPlan{};
  const Skeleton& rig = target.skeleton;
  const bool prepared = uncorrected && uncorrected->num_frames == source.num_frames &&
                        uncorrected->num_nodes == rig.size() &&
                        uncorrected->local.size() >= static_cast<size_t>(source.num_frames) * static_cast<size_t>(rig.size());
  const OutputFrames output{source, target, cfg, apply, prepared ? uncorrected : nullptr};
  out->up = target_up.normalized();
  out->floor_height = target_floor_height;
  out->hips = RootTranslationNode(source, cfg, apply);
  out->reach_fraction = options.reach_fraction;
  out->blend_frames = std::max<std::int64_t>(1, std::llround(options.blend_s / source.frame_time_s));
  out->goal = options.goal;
  // Only following is limited: a plant is asked for by name, and holding is its point.
  if (options.goal == PlantGoal::kFollow && std::isfinite(options.direction_budget_deg)) {
    out->direction_budget_rad = DegToRad(std::max(0.0, options.direction_budget_deg));
  }
  const std::vector<Transform> rest_world = RestWorld(rig);
  const double rest_floor = RestFloorHeight(target, out->up);
  const bool follow = options.goal == PlantGoal::kFollow;
  std::vector<Transform> local, world;
  for (size_t i = 0; i < legs.size() && i < contacts.feet.size(); ++i) {
    const LegChain& chain = legs[i];
    if (!chain.complete()) continue;
    if (chain.upper >= rig.size() || chain.lower >= rig.size() || chain.foot >= rig.size()) {
      return Status::Error(fmt::format("--feet plant: leg '{}' names a node {} does not have", chain.name, target.path));
    }
    PlantedLeg leg;
    leg.chain = chain;
    leg.contacts = contacts.feet[i].planted();
    leg.clearance = std::max(0.0, rest_world[chain.foot].translation.dot(out->up) - rest_floor);
    if (follow) {
      const double rest_leg = (rest_world[chain.lower].translation - rest_world[chain.upper].translation).norm() +
                              (rest_world[chain.foot].translation - rest_world[chain.lower].translation).norm();
      // Far below what any file's decimals carry: a rig that already follows is left bit for bit.
      out->min_correction = std::max(out->min_correction, 1e-9 * rest_leg);
      FollowContacts(output, apply, AnklePath(source, contacts.feet[i]), options.samples_per_contact, *out, &leg);
      out->legs.push_back(std::move(leg));
      continue;
    }
    for (const ContactInterval& c : leg.contacts) {
      const int n = static_cast<int>(std::min<std::int64_t>(options.samples_per_contact, c.frames()));
      Vec3 sum = Vec3::Zero();
      for (int k = 0; k < n; ++k) {
        const std::int64_t f = n == 1 ? c.first : c.first + (c.last - c.first) * k / (n - 1);
        output.World(f, &local, &world);
        sum += world[chain.foot].translation;
      }
      Vec3 p = sum / n;
      // A planted foot never stands lower than its rest height above the floor. It is not
      // pulled down to it either: a retarget whose feet float is the floor's business
      // (--floor), and reaching down would bend the legs away from the source's.
      const double lowest = out->floor_height + leg.clearance;
      const double raise = std::max(0.0, lowest - p.dot(out->up));
      p += raise * out->up;
      leg.plant_world.push_back(p);
      leg.raise.push_back(raise);
    }
    out->legs.push_back(std::move(leg));
  }
  if (follow && out->legs.size() >= 2 && options.pelvis_turn_budget_deg > 0.0) {
    out->pelvis = CommonAncestor(rig, out->legs);
    if (out->pelvis >= 0) out->pelvis_turn_budget_rad = DegToRad(options.pelvis_turn_budget_deg);
  }
  out->posed = PosedNodes(*out, rig);
  ReserveScratch(rig.size(), out->legs.size());
  return Status::Ok();
}

double PlantLift(const FootPlan& plan, std::int64_t frame) {
  double lift = 0.0;
  for (const PlantedLeg& leg : plan.legs) {
    const auto& c = leg.contacts;
    if (c.empty() || leg.raise.size() != c.size()) continue;
    auto it = std::upper_bound(c.begin(), c.end(), frame,
                               [](std::int64_t f, const ContactInterval& i) { return f < i.first; });
    const std::ptrdiff_t next = it - c.begin(), previous = next - 1;
    double r;
    if (previous < 0) {
      r = leg.raise.front();
    } else if (frame <= c[previous].last || next >= static_cast<std::ptrdiff_t>(c.size())) {
      r = leg.raise[previous];
    } else {
      const double t = static_cast<double>(frame - c[previous].last) /
                       static_cast<double>(c[next].first - c[previous].last);
      r = leg.raise[previous] + t * (leg.raise[next] - leg.raise[previous]);
    }
    lift = std::max(lift, r);
  }
  return lift;
}

namespace {

// Raises plan.hips by PlantLift (world and local updated); the lift, 0 without hips.
double LiftBody(const FootPlan& plan, const Skeleton& rig, std::int64_t frame, std::vector<Transform>* local,
                std::vector<Transform>* world) {
  const double lift = plan.hips >= 0 ? PlantLift(plan, frame) : 0.0;
  if (lift > 0.0) {
    (*local)[plan.hips].translation += ParentWorldRotation(rig, *world, plan.hips).conjugate() * (lift * plan.up);
    PoseWorld(rig, *local, plan.posed, world);
  }
  return lift;
}

}  // namespace

namespace {

// kFollow: inside a contact the source's path from its anchor (horizontal; the height is
// the output's); outside, the corrections at the ends of the contacts before and after,
// each faded out over blend_frames (smoothstep) and, in a gap shorter than two blends,
// weighted and normalised so the goal never jumps between two contacts.
Vec3 FollowGoal(const FootPlan& plan, const PlantedLeg& leg, std::int64_t frame, const Vec3& ankle) {
  const auto& c = leg.contacts;
  if (c.empty() || frame < 0 || frame >= static_cast<std::int64_t>(leg.followed_world.size())) return ankle;
  auto it = std::upper_bound(c.begin(), c.end(), frame,
                             [](std::int64_t f, const ContactInterval& i) { return f < i.first; });
  const std::ptrdiff_t next = it - c.begin(), previous = next - 1;
  if (previous >= 0 && frame <= c[previous].last) {
    return ankle + Horizontal(leg.plant_world[previous] + leg.followed_world[frame] - ankle, plan.up);
  }
  const double span = static_cast<double>(plan.blend_frames + 1);
  double wa = 0.0, wb = 0.0;
  if (previous >= 0) wa = Smoothstep(1.0 - static_cast<double>(frame - c[previous].last) / span);
  if (next < static_cast<std::ptrdiff_t>(c.size())) {
    wb = Smoothstep(1.0 - static_cast<double>(c[next].first - frame) / span);
  }
  if (wa <= 0.0 && wb <= 0.0) return ankle;
  Vec3 correction = Vec3::Zero();
  if (wa > 0.0) correction += wa * leg.end_correction[previous];
  if (wb > 0.0) correction += wb * leg.start_correction[next];
  return ankle + correction / std::max(1.0, wa + wb);
}

// Where the foot node of `leg` should be at `frame`, given where the output has it.
Vec3 LegGoal(const FootPlan& plan, const PlantedLeg& leg, std::int64_t frame, const Vec3& ankle) {
  if (plan.goal == PlantGoal::kFollow) return FollowGoal(plan, leg, frame, ankle);
  int contact = -1;
  const double w = PlantWeight(leg, plan.blend_frames, frame, &contact);
  Vec3 goal = contact >= 0 ? Vec3(ankle + w * (leg.plant_world[contact] - ankle)) : ankle;
  const double lowest = plan.floor_height + leg.clearance;
  if (goal.dot(plan.up) < lowest) goal += (lowest - goal.dot(plan.up)) * plan.up;
  return goal;
}

// The character's left (left hip less right hip), for a leg too straight to have a plane of its own.
Vec3 CharacterLeft(const FootPlan& plan, const std::vector<Transform>& world) {
  Vec3 left = Vec3::Zero();
  for (const PlantedLeg& leg : plan.legs) {
    const double sign = leg.chain.name == "left" ? 1.0 : (leg.chain.name == "right" ? -1.0 : 0.0);
    left += sign * world[leg.chain.upper].translation;
  }
  return left;
}

// Whether no leg is near a contact at `frame` (following then leaves the frame as it is).
bool NoContactNear(const FootPlan& plan, std::int64_t frame) {
  for (const PlantedLeg& leg : plan.legs) {
    int contact = -1;
    PlantWeight(leg, plan.blend_frames, frame, &contact);
    if (contact >= 0) return false;
  }
  return true;
}

// kFollow: turns plan.pelvis about up (PelvisTurnRad on the goals in scratch->state, made
// before the turn), its children keeping their world rotations; a leg's goal then moves
// with its ankle by 1 - its weight (a free leg's stays where the turn carries it, a
// planted one's stays put), so goals stay continuous across the blends. Whether it turned.
bool TurnPelvis(const FootPlan& plan, const Skeleton& rig, std::int64_t frame, std::vector<Transform>* local,
                std::vector<Transform>* world, PlanScratch* scratch) {
  if (plan.pelvis < 0 || !(plan.pelvis_turn_budget_rad > 0.0)) return false;
  const size_t legs = plan.legs.size();
  scratch->lever.assign(legs, Vec3::Zero());
  scratch->correction.assign(legs, Vec3::Zero());
  scratch->weight.assign(legs, 0.0);
  scratch->ankle.assign(legs, Vec3::Zero());
  const Vec3 origin = (*world)[plan.pelvis].translation;
  bool needed = false;
  for (size_t i = 0; i < legs; ++i) {
    const PlantedLeg& leg = plan.legs[i];
    const LegState& s = scratch->state[i];
    int contact = -1;
    scratch->weight[i] = PlantWeight(leg, plan.blend_frames, frame, &contact);
    scratch->lever[i] = (*world)[leg.chain.upper].translation - origin;
    scratch->ankle[i] = (*world)[leg.chain.lower].Apply(s.effector_in_shin);
    scratch->correction[i] = Horizontal(s.goal - scratch->ankle[i], plan.up);
    needed = needed || scratch->correction[i].norm() > plan.min_correction;
  }
  if (!needed) return false;  // a rig that already follows is left bit for bit
  const double angle = PelvisTurnRad(scratch->lever, scratch->correction, scratch->weight, plan.up,
                                     plan.pelvis_turn_budget_rad);
  if (angle == 0.0) return false;
  const Quat turn(Eigen::AngleAxisd(angle, plan.up));
  const int pelvis = plan.pelvis;
  const Quat pelvis_world = (turn * (*world)[pelvis].rotation).normalized();
  (*local)[pelvis].rotation = (ParentWorldRotation(rig, *world, pelvis).conjugate() * pelvis_world).normalized();
  for (int j = pelvis + 1; j < rig.size(); ++j) {
    if (rig.parents[j] != pelvis) continue;
    (*local)[j].rotation = (pelvis_world.conjugate() * (*world)[j].rotation).normalized();
  }
  RefreshSubtree(rig, *local, pelvis, world, &scratch->dirty, plan.posed);
  for (size_t i = 0; i < legs; ++i) {
    LegState& s = scratch->state[i];
    const Vec3 ankle = (*world)[plan.legs[i].chain.lower].Apply(s.effector_in_shin);
    s.goal += (1.0 - scratch->weight[i]) * (ankle - scratch->ankle[i]);
  }
  return true;
}

// Each leg's ankle in its shin's frame and its foot's world rotation, as the rotations put them.
void StartLegStates(const FootPlan& plan, const std::vector<Transform>& world, std::vector<LegState>* state) {
  state->assign(plan.legs.size(), LegState{});
  for (size_t i = 0; i < plan.legs.size(); ++i) {
    const LegChain& chain = plan.legs[i].chain;
    (*state)[i].effector_in_shin = world[chain.lower].Inverse().Apply(world[chain.foot].translation);
    (*state)[i].foot_world_rotation = world[chain.foot].rotation;
  }
}

// Marks the legs whose goal is worth a correction, bounds each goal by the direction budget,
// and returns how far the hips must drop (along up) for every such goal to be in reach.
double BudgetGoalsAndDrop(const FootPlan& plan, const std::vector<Transform>& world, const Vec3& left,
                          std::vector<LegState>* state) {
  double drop = 0.0;
  for (size_t i = 0; i < plan.legs.size(); ++i) {
    const PlantedLeg& leg = plan.legs[i];
    LegState& s = (*state)[i];
    const Vec3 ankle = world[leg.chain.lower].Apply(s.effector_in_shin);
    s.active = (s.goal - ankle).norm() > plan.min_correction;
    if (!s.active) continue;
    const Vec3 hip = world[leg.chain.upper].translation, knee = world[leg.chain.lower].translation;
    // The budget first, so the hips drop only for a goal the leg is allowed to reach.
    s.goal = GoalWithinBudget(hip, knee, ankle, s.goal, left, plan.direction_budget_rad);
    double reach = plan.reach_fraction * ((knee - hip).norm() + (ankle - knee).norm());
    // A followed foot is never pulled in for being as far as the rotations already put it
    // (a straight source leg): only a goal beyond that drops the hips.
    if (plan.goal == PlantGoal::kFollow) reach = std::max(reach, (ankle - hip).norm());
    drop = std::max(drop, DropToReach(hip, s.goal, reach, plan.up));
  }
  return drop;
}

// Two-bone IK of leg i toward its goal (or where it is, when inactive); the foot keeps its
// retargeted world rotation, and one outside the leg is carried to the shin's end.
void SolveLeg(const FootPlan& plan, const Skeleton& rig, size_t i, const LegState& s, const Vec3& left,
              std::vector<Transform>* local_frame, std::vector<Transform>* world_frame, std::vector<char>* dirty) {
  std::vector<Transform>& local = *local_frame;
  std::vector<Transform>& world = *world_frame;
  const LegChain& chain = plan.legs[i].chain;
  const Vec3 ankle = world[chain.lower].Apply(s.effector_in_shin);
  Vec3 goal = s.active ? s.goal : ankle;
  // The drop may have lowered a free foot into the floor (a held one; following keeps heights).
  const double lowest = plan.floor_height + plan.legs[i].clearance;
  if (plan.goal == PlantGoal::kHold && goal.dot(plan.up) < lowest) goal += (lowest - goal.dot(plan.up)) * plan.up;
  // Again after the drop (which moved hip, knee and ankle but turned nothing): the bound
  // holds for the legs as they are solved. Without a drop this is the goal as it was.
  if (s.active) {
    goal = GoalWithinBudget(world[chain.upper].translation, world[chain.lower].translation, ankle, goal, left,
                            plan.direction_budget_rad);
  }
  const TwoBoneIkResult ik =
      SolveTwoBoneIk(world[chain.upper].translation, world[chain.lower].translation, ankle, goal, left);
  local[chain.upper].rotation =
      (ParentWorldRotation(rig, world, chain.upper).conjugate() * ik.thigh_delta * world[chain.upper].rotation)
          .normalized();
  RefreshSubtree(rig, local, chain.upper, &world, dirty, plan.posed);
  local[chain.lower].rotation =
      (ParentWorldRotation(rig, world, chain.lower).conjugate() * ik.shin_delta * world[chain.lower].rotation)
          .normalized();
  RefreshSubtree(rig, local, chain.lower, &world, dirty, plan.posed);
  const int parent = rig.parents[chain.foot];
  const Transform world_from_parent = parent == kNoParent ? Transform::Identity() : world[parent];
  local[chain.foot].rotation = (world_from_parent.rotation.conjugate() * s.foot_world_rotation).normalized();
  if (!IsBelow(rig, chain.foot, chain.lower)) {
    local[chain.foot].translation = world_from_parent.Inverse().Apply(world[chain.lower].Apply(s.effector_in_shin));
  }
  RefreshSubtree(rig, local, chain.foot, &world, dirty, plan.posed);
}

}  // namespace

void ApplyFootPlan(const FootPlan& plan, const Skeleton& rig, std::int64_t frame, std::vector<Transform>* target_local) {
  if (plan.legs.empty()) return;
  if (plan.goal == PlantGoal::kFollow && NoContactNear(plan, frame)) return;
  std::vector<Transform>& local = *target_local;
  PlanScratch& scratch = ThreadScratch();
  std::vector<Transform>& world = scratch.world;
  PoseWorld(rig, local, plan.posed, &world);
  std::vector<LegState>& state = scratch.state;
  StartLegStates(plan, world, &state);
  // The body first (a rigid lift keeps every leg's direction), then the legs for the rest.
  // A foot outside the leg (an IK foot under the root) may stay behind: it is placed at
  // the shin's end below, as every leg is once anything moved.
  const double lift = LiftBody(plan, rig, frame, &local, &world);
  for (size_t i = 0; i < plan.legs.size(); ++i) {
    state[i].goal = LegGoal(plan, plan.legs[i], frame, world[plan.legs[i].chain.lower].Apply(state[i].effector_in_shin));
  }
  const bool turned = TurnPelvis(plan, rig, frame, &local, &world, &scratch);
  const double drop = BudgetGoalsAndDrop(plan, world, CharacterLeft(plan, world), &state);
  bool any = drop > 0.0 || lift > 0.0 || turned;  // moved hips leave detached feet behind: place them
  for (const LegState& s : state) any = any || s.active;
  if (!any) return;
  if (drop > 0.0 && plan.hips >= 0) {
    local[plan.hips].translation += ParentWorldRotation(rig, world, plan.hips).conjugate() * (-drop * plan.up);
    RefreshSubtree(rig, local, plan.hips, &world, &scratch.dirty, plan.posed);
  }
  const Vec3 left = CharacterLeft(plan, world);
  for (size_t i = 0; i < plan.legs.size(); ++i) SolveLeg(plan, rig, i, state[i], left, &local, &world, &scratch.dirty);
}

}  // namespace bvhfit
