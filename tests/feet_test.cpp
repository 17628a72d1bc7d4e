// Issue 20: foot contacts (src/contacts.h), the two-bone leg IK and foot plan
// (cfg/foot_plant.h), root motion (cfg/root_motion.h) and the options that reach them.
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "cfg/foot_measure.h"
#include "cfg/foot_ground.h"
#include "cfg/foot_plant.h"
#include "cfg/root_motion.h"
#include "cfg/root_path.h"
#include "src/bvh.h"
#include "src/bvh_axes.h"
#include "src/contacts.h"
#include "src/io.h"
#include "src/rig_measure.h"
#include "tests/render_test_util.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_solve.h"
#include "tools/app/output.h"

namespace bvhfit {
namespace {

using testing::RunCli;
using testing::SharedDataset;
using testing::TempDir;

// ---- A walk whose contacts are known --------------------------------------------------
//
// Hips (root, positions) with two feet that carry their own position channels (added to
// the OFFSET), so each foot's world path is exactly what the test writes: it stands still
// on the floor (y = 0 at the ankle + clearance) for `stance` frames, then swings forward
// `step` units along +Z in `swing` frames (eased, lifted by a sine). The feet alternate.
// The legs (UpLeg, Leg) are there for the names only; the contacts need just the feet.
struct KnownWalk {
  RawBvh bvh;
  std::vector<std::vector<ContactInterval>> planted;  // [foot]: the frames it stands still
  int left_foot = -1, right_foot = -1;
};

constexpr double kAnkleClearance = 1.5;
constexpr double kLegLength = 30.0;

KnownWalk MakeKnownWalk(double fps, int stance, int swing, int cycles) {
  KnownWalk w;
  RawBvh& b = w.bvh;
  auto add = [&](const std::string& name, int parent, const Vec3& offset, bool positions) {
    BvhJoint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    j.first_column = b.num_columns;
    if (positions) j.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    for (BvhChannel c : {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation}) j.channels.push_back(c);
    b.num_columns += static_cast<int>(j.channels.size());
    b.joints.push_back(j);
    return b.num_joints() - 1;
  };
  const int hips = add("Hips", kNoParent, Vec3::Zero(), true);
  w.left_foot = add("LeftFoot", hips, Vec3(5, -kLegLength, 0), true);
  b.joints[w.left_foot].end_sites.push_back(Vec3(0, -kAnkleClearance, 6));
  w.right_foot = add("RightFoot", hips, Vec3(-5, -kLegLength, 0), true);
  b.joints[w.right_foot].end_sites.push_back(Vec3(0, -kAnkleClearance, 6));
  b.position_mode = PositionMode::kAdd;
  b.frame_time_s = 1.0 / fps;
  const int period = stance + swing;  // one foot's cycle; the other is half a period behind
  b.num_frames = static_cast<std::int64_t>(period) * cycles;
  b.declared_frames = b.num_frames;
  b.values.assign(static_cast<size_t>(b.num_frames * b.num_columns), 0.0);
  const double step = 40.0;
  w.planted.resize(2);
  for (int foot = 0; foot < 2; ++foot) {
    const int shift = foot == 0 ? 0 : period / 2;
    for (std::int64_t f = 0; f < b.num_frames; ++f) {
      const std::int64_t g = f + shift;
      const std::int64_t k = g / period, phase = g % period;
      double z = step * static_cast<double>(k), y = 0;
      if (phase >= stance) {
        const double t = static_cast<double>(phase - stance + 1) / (swing + 1);
        z += step * 0.5 * (1 - std::cos(kPi * t));
        y = 6.0 * std::sin(kPi * t);
      }
      // Hips at the origin: the foot's channels are its world position minus the OFFSET.
      const BvhJoint& j = b.joints[foot == 0 ? w.left_foot : w.right_foot];
      double* row = b.Row(f);
      row[j.first_column + 0] = 0;
      row[j.first_column + 1] = kLegLength + kAnkleClearance + y;
      row[j.first_column + 2] = z;
    }
    // Stance frames: phase < stance.
    for (std::int64_t f = 0; f < b.num_frames;) {
      if ((f + shift) % period >= stance) {
        ++f;
        continue;
      }
      std::int64_t e = f;
      while (e + 1 < b.num_frames && (e + 1 + shift) % period < stance) ++e;
      w.planted[foot].push_back({f, e});
      f = e + 1;
    }
  }
  return w;
}

std::vector<SourceFoot> KnownFeet(const KnownWalk& w) {
  SourceFoot left{"left", {w.left_foot, Vec3::Zero()}, {w.left_foot, Vec3(0, -kAnkleClearance, 6)}};
  SourceFoot right{"right", {w.right_foot, Vec3::Zero()}, {w.right_foot, Vec3(0, -kAnkleClearance, 6)}};
  return {left, right};
}

TEST(Contacts, HysteresisAndMinimumDuration) {
  ContactThresholds t;
  t.height_leg_lengths = 0.1;
  t.speed_leg_lengths_per_s = 1.0;
  t.release_factor = 2.0;
  t.min_duration_s = 0.3;
  // 10 fps: frames 0-4 low and still; 5 slightly above the entry but below the release
  // height (stays planted); 6 leaves; 7-8 low for only 0.2 s (dropped); 9-13 low again.
  const std::vector<double> h = {0, 0, 0, 0, 0, 0.15, 0.5, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<double> v = {0, 0, 0, 0, 0, 0.5, 3.0, 0, 3.0, 0, 0, 0, 0, 0};
  const std::vector<ContactInterval> c = DetectContacts(h, v, 0.1, t);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].first, 0);
  EXPECT_EQ(c[0].last, 5);
  EXPECT_EQ(c[1].first, 9);
  EXPECT_EQ(c[1].last, 13);
  EXPECT_TRUE(InContact(c, 5));
  EXPECT_FALSE(InContact(c, 7));
}

TEST(Contacts, FindsTheKnownContactsOfAWalk) {
  // The right foot starts 30 frames into its cycle: its first stance has 10 frames left.
  const KnownWalk w = MakeKnownWalk(60.0, 40, 20, 4);
  SourceContacts c;
  const Status s = DetectSourceContacts(w.bvh, KnownFeet(w), kLegLength, ContactThresholds{}, &c);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NEAR(c.floor_height, 0.0, 1e-9);
  ASSERT_EQ(c.feet.size(), 2u);
  for (int foot = 0; foot < 2; ++foot) {
    const std::vector<ContactInterval>& found = c.feet[foot].planted();
    const std::vector<ContactInterval>& known = w.planted[foot];
    ASSERT_EQ(found.size(), known.size()) << "foot " << foot;
    for (size_t k = 0; k < known.size(); ++k) {
      // The speed is a central difference over ~1/50 s: a frame or two of the swing's
      // slow start and end count as still, never more.
      EXPECT_NEAR(found[k].first, known[k].first, 2) << "foot " << foot << " contact " << k;
      EXPECT_NEAR(found[k].last, known[k].last, 2) << "foot " << foot << " contact " << k;
    }
    EXPECT_NEAR(c.feet[foot].ankle_clearance, kAnkleClearance, 1e-9);
    EXPECT_NEAR(c.feet[foot].toe_clearance, 0.0, 1e-9);
  }
}

TEST(Contacts, BadInputIsAnError) {
  const KnownWalk w = MakeKnownWalk(30.0, 10, 10, 2);
  SourceContacts c;
  EXPECT_FALSE(DetectSourceContacts(w.bvh, KnownFeet(w), 0.0, ContactThresholds{}, &c).ok());
  std::vector<SourceFoot> bad = KnownFeet(w);
  bad[0].ankle.joint = 99;
  EXPECT_FALSE(DetectSourceContacts(w.bvh, bad, kLegLength, ContactThresholds{}, &c).ok());
}

// ---- Two-bone IK ----------------------------------------------------------------------

Vec3 RandomUnit(std::mt19937* rng) {
  std::normal_distribution<double> n(0, 1);
  Vec3 v(n(*rng), n(*rng), n(*rng));
  return v.normalized();
}

TEST(TwoBoneIk, KeepsLengthsReachesTargetsAndKeepsTheKneeSide) {
  std::mt19937 rng(20);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 500; ++trial) {
    const Vec3 hip = 3.0 * RandomUnit(&rng);
    const double l1 = 0.5 + u(rng), l2 = 0.5 + u(rng);
    const Vec3 thigh_dir = RandomUnit(&rng);
    const Vec3 knee = hip + l1 * thigh_dir;
    // A bent knee: the shin turned 20..150 degrees away from the thigh's line.
    const Vec3 axis = thigh_dir.unitOrthogonal();
    const Quat bend(Eigen::AngleAxisd(DegToRad(20 + 130 * u(rng)), axis));
    const Vec3 ankle = knee + l2 * (bend * thigh_dir);
    const Vec3 n0 = (knee - hip).cross(ankle - hip).normalized();
    // A reachable target in the chain's plane, seen from the hip at a new angle.
    const double d = std::abs(l1 - l2) + (0.05 + 0.9 * u(rng)) * (l1 + l2 - std::abs(l1 - l2));
    const Quat turn(Eigen::AngleAxisd(DegToRad(-60 + 120 * u(rng)), n0));
    const Vec3 target = hip + d * (turn * (ankle - hip).normalized());
    const TwoBoneIkResult r = SolveTwoBoneIk(hip, knee, ankle, target, Vec3::UnitX());
    ASSERT_TRUE(r.reached) << trial;
    EXPECT_NEAR((r.knee - hip).norm(), l1, 1e-9) << trial;
    EXPECT_NEAR((r.ankle - r.knee).norm(), l2, 1e-9) << trial;
    EXPECT_LT((r.ankle - target).norm(), 1e-9) << trial;
    // The rotations move the bones there (what ApplyFootPlan applies to the nodes).
    EXPECT_LT((hip + r.thigh_delta * (knee - hip) - r.knee).norm(), 1e-9) << trial;
    EXPECT_LT((r.knee + r.shin_delta * (r.thigh_delta * (ankle - knee)) - r.ankle).norm(), 1e-9) << trial;
    // Same plane, same side: the bend's normal is unchanged.
    const Vec3 n1 = (r.knee - hip).cross(r.ankle - hip);
    EXPECT_GT(n1.normalized().dot(n0), 1.0 - 1e-9) << trial;
  }
}

TEST(TwoBoneIk, StraightLegBendsTowardTheGivenSideAndFarTargetsStretch) {
  // A straight leg down -Y; the character's left is +X, so the knee goes forward (+Z).
  const Vec3 hip(0, 1, 0), knee(0, 0.5, 0), ankle(0, 0, 0);
  const TwoBoneIkResult bent = SolveTwoBoneIk(hip, knee, ankle, Vec3(0, 0.2, 0), Vec3::UnitX());
  ASSERT_TRUE(bent.reached);
  EXPECT_GT(bent.knee.z(), 0.1);
  EXPECT_LT((bent.ankle - Vec3(0, 0.2, 0)).norm(), 1e-9);
  const TwoBoneIkResult far = SolveTwoBoneIk(hip, knee, ankle, Vec3(0, -2, 0.5), Vec3::UnitX());
  EXPECT_FALSE(far.reached);
  EXPECT_NEAR((far.ankle - hip).norm(), 1.0, 1e-9);
  EXPECT_NEAR((far.ankle - hip).normalized().dot((Vec3(0, -2, 0.5) - hip).normalized()), 1.0, 1e-9);
}

// Two hips 0.3 either side of the pelvis (+X left, Y up). A turn by a about +Y moves the
// left hip by about a * (0, 0, -0.3) and the right one by a * (0, 0, 0.3).
TEST(PelvisTurn, TurnsTowardTheCorrectionsWithinItsBudgetAndFadesWithTheWeights) {
  const Vec3 up = Vec3::UnitY();
  const std::vector<Vec3> levers = {Vec3(0.3, -0.1, 0), Vec3(-0.3, -0.1, 0)};
  const double budget = DegToRad(2.0);
  // Corrections the turn can make exactly: 1 deg.
  const double a = DegToRad(1.0);
  const std::vector<Vec3> exact = {a * Vec3(0, 0, -0.3), a * Vec3(0, 0, 0.3)};
  const double turned = PelvisTurnRad(levers, exact, {1.0, 1.0}, up, budget);
  EXPECT_NEAR(turned, budget * std::tanh(a / budget), 1e-12);
  EXPECT_GT(turned, 0.5 * a);
  // Far beyond the budget (and either way): never past it.
  const std::vector<Vec3> far = {10 * exact[0], 10 * exact[1]};
  EXPECT_LE(PelvisTurnRad(levers, far, {1.0, 1.0}, up, budget), budget);
  EXPECT_GT(PelvisTurnRad(levers, far, {1.0, 1.0}, up, budget), 0.99 * budget);
  EXPECT_GE(PelvisTurnRad(levers, {-far[0], -far[1]}, {1.0, 1.0}, up, budget), -budget);
  // A correction both feet share (the root path's part), or one along the levers, gives no turn.
  EXPECT_NEAR(PelvisTurnRad(levers, {Vec3(0, 0, 0.1), Vec3(0, 0, 0.1)}, {1.0, 1.0}, up, budget), 0.0, 1e-15);
  EXPECT_NEAR(PelvisTurnRad(levers, {Vec3(0.1, 0, 0), Vec3(-0.1, 0, 0)}, {1.0, 1.0}, up, budget), 0.0, 1e-15);
  // Fading weights fade the turn to 0, continuously.
  double previous = turned;
  for (double w = 0.9; w >= -1e-12; w -= 0.1) {
    const double t = PelvisTurnRad(levers, exact, {w, w}, up, budget);
    EXPECT_LE(t, previous + 1e-15);
    EXPECT_LT(std::abs(t - previous), 0.2 * turned);
    previous = t;
  }
  EXPECT_NEAR(previous, 0.0, 1e-15);
  EXPECT_EQ(PelvisTurnRad(levers, exact, {1.0, 1.0}, up, 0.0), 0.0);  // no budget, no turn
  EXPECT_EQ(PelvisTurnRad({Vec3(0, -1, 0)}, {Vec3(0, 0, 1)}, {1.0}, up, budget), 0.0);  // no lever
}

// ---- ApplyFootPlan on a small rig ---------------------------------------------------

// Root (floor) > Hips > {LeftUpLeg > LeftLeg > LeftFoot > LeftToe, RightUpLeg > ...}, with
// rest rotations that are not identity (as glTF rigs have), Y-up, legs 0.9 long.
Skeleton MakeLegRig() {
  Skeleton s;
  const Quat twist(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()));
  const int root = s.Add("Root", kNoParent, Transform::Identity());
  const int hips = s.Add("Hips", root, Transform{twist, Vec3(0, 1.0, 0)});
  for (double side : {1.0, -1.0}) {
    const std::string p = side > 0 ? "Left" : "Right";
    // Each child's translation is expressed in its parent's (twisted) frame.
    const Quat inv = twist.conjugate();
    const int up = s.Add(p + "UpLeg", hips, Transform{Quat::Identity(), inv * Vec3(side * 0.1, -0.05, 0)});
    const int leg = s.Add(p + "Leg", up, Transform{Quat::Identity(), inv * Vec3(0, -0.45, 0.01)});
    const int foot = s.Add(p + "Foot", leg, Transform{Quat::Identity(), inv * Vec3(0, -0.4, -0.01)});
    s.Add(p + "Toe", foot, Transform{Quat::Identity(), inv * Vec3(0, -0.08, 0.12)});
  }
  s.end_sites.assign(s.size(), {});
  return s;
}

TEST(FootPlan, HoldsPlantedFeetExactlyAndKeepsEveryBoneLength) {
  const Skeleton rig = MakeLegRig();
  FootPlan plan;
  plan.hips = rig.Find("Hips");
  plan.up = Vec3::UnitY();
  plan.floor_height = 0.0;
  plan.blend_frames = 3;
  const std::vector<Transform> rest_world = RestWorld(rig);
  for (const std::string side : {"Left", "Right"}) {
    PlantedLeg leg;
    leg.chain = {side == "Left" ? "left" : "right", rig.Find(side + "UpLeg"), rig.Find(side + "Leg"),
                 rig.Find(side + "Foot"), rig.Find(side + "Toe")};
    leg.clearance = rest_world[leg.chain.foot].translation.y();
    leg.contacts = {{10, 20}};
    // Forward and back of the rest place, on the floor: the left one out of reach from
    // the rest hips (the hips must drop), the right one within it.
    const double z = side == "Left" ? 0.5 : -0.15;
    leg.plant_world = {Vec3(rest_world[leg.chain.foot].translation.x(), leg.clearance, z)};
    plan.legs.push_back(leg);
  }
  std::vector<Transform> local, world;
  for (std::int64_t frame : {5, 8, 10, 15, 20, 22, 30}) {
    local = rig.rest_local;
    // The hips sway a little each frame, as a retargeted walk does.
    local[plan.hips].translation += Vec3(0.02 * std::sin(frame), 0.01, 0.0);
    ApplyFootPlan(plan, rig, frame, &local);
    LocalToWorld(rig, local, &world);
    for (int j = 1; j < rig.size(); ++j) {
      if (j == plan.hips) continue;  // the hips' translation is what may move
      EXPECT_NEAR((world[j].translation - world[rig.parents[j]].translation).norm(), rig.rest_local[j].translation.norm(),
                  1e-12)
          << rig.names[j] << " frame " << frame;
    }
    for (const PlantedLeg& leg : plan.legs) {
      if (frame >= 10 && frame <= 20) {
        EXPECT_LT((world[leg.chain.foot].translation - leg.plant_world[0]).norm(), 1e-9)
            << leg.chain.name << " frame " << frame;
      }
      // The foot keeps the world rotation the retarget gave it (rest here).
      EXPECT_LT(AngleBetween(world[leg.chain.foot].rotation, rest_world[leg.chain.foot].rotation), 1e-6);
    }
  }
  // Outside the contacts and their blends nothing changes.
  local = rig.rest_local;
  ApplyFootPlan(plan, rig, 40, &local);
  for (int j = 0; j < rig.size(); ++j) {
    EXPECT_LT(AngleBetween(local[j].rotation, rig.rest_local[j].rotation), 1e-12);
    EXPECT_LT((local[j].translation - rig.rest_local[j].translation).norm(), 1e-12);
  }
}

TEST(FootPlan, BlendWeightRampsInAndOut) {
  PlantedLeg leg;
  leg.contacts = {{10, 20}, {40, 50}};
  int c = -2;
  EXPECT_EQ(PlantWeight(leg, 4, 15, &c), 1.0);
  EXPECT_EQ(c, 0);
  EXPECT_EQ(PlantWeight(leg, 4, 30, &c), 0.0);
  EXPECT_EQ(c, -1);
  const double w1 = PlantWeight(leg, 4, 22, &c), w2 = PlantWeight(leg, 4, 21, &c);
  EXPECT_GT(w1, 0.0);
  EXPECT_LT(w1, w2);
  EXPECT_LT(w2, 1.0);
  EXPECT_GT(PlantWeight(leg, 4, 38, &c), 0.0);
  EXPECT_EQ(c, 1);
}

// ---- Stride (the root's horizontal path) ---------------------------------------------

// A foot that moves while it is planted (a longer leg turning over it than the source's)
// is made to move as the followed (scaled source) foot does, in single support exactly and
// in double support on average; between contacts the offset moves on without jumps, far
// from any contact it no longer changes, and a foot that already follows is left alone.
TEST(RootPath, OffsetsMakePlantedFeetFollowAndStayContinuous) {
  const std::int64_t n = 120;
  const Vec3 up = Vec3::UnitY();
  std::vector<std::vector<Vec3>> paths(2, std::vector<Vec3>(n)), followed(2, std::vector<Vec3>(n));
  for (std::int64_t f = 0; f < n; ++f) {
    const double t = static_cast<double>(f);
    // Both feet creep forward (+Z) while planted and have a little vertical motion, which
    // must stay untouched; the left one also drifts sideways. The source's left foot
    // slides a little itself; its right one stands still.
    paths[0][f] = Vec3(0.01 * t, 0.1 * std::sin(0.2 * t), 0.03 * t);
    paths[1][f] = Vec3(0.5, 0.05 * std::cos(0.3 * t), 0.02 * t + 0.0005 * t * t);
    followed[0][f] = Vec3(0.001 * t, 0.3, 0.0);
    followed[1][f] = Vec3(0.5, 0.0, 1.0);
  }
  const std::vector<std::vector<ContactInterval>> contacts = {{{10, 40}, {80, 100}}, {{30, 60}}};
  const std::int64_t blend = 6;
  const std::vector<Vec3> offset = StrideOffsets(paths, followed, contacts, up, blend);
  ASSERT_EQ(offset.size(), static_cast<size_t>(n));
  EXPECT_EQ(offset[0], Vec3::Zero());
  auto held = [&](int leg, std::int64_t f) {
    for (const ContactInterval& c : contacts[leg]) {
      if (f >= c.first && f + 1 <= c.last) return true;
    }
    return false;
  };
  auto horizontal = [&](const Vec3& d) { return Vec3(d - d.dot(up) * up); };
  double largest_step = 0, fastest_planted = 0;
  for (std::int64_t f = 0; f + 1 < n; ++f) {
    EXPECT_EQ(offset[f].dot(up), 0.0) << f;
    // How far each foot strays from the followed one over this step, with the offset.
    auto stray = [&](int leg) {
      return horizontal(paths[leg][f + 1] + offset[f + 1] - paths[leg][f] - offset[f] -
                        (followed[leg][f + 1] - followed[leg][f]));
    };
    for (int leg = 0; leg < 2; ++leg) {
      if (!held(leg, f)) continue;
      fastest_planted = std::max(
          fastest_planted, horizontal(paths[leg][f + 1] - paths[leg][f] - (followed[leg][f + 1] - followed[leg][f])).norm());
    }
    const bool l = held(0, f), r = held(1, f);
    if (l && !r) {
      EXPECT_LT(stray(0).norm(), 1e-12) << f;
    } else if (r && !l) {
      EXPECT_LT(stray(1).norm(), 1e-12) << f;
    } else if (l && r) {
      EXPECT_LT((stray(0) + stray(1)).norm(), 1e-12) << f;  // the slide is shared
    }
    largest_step = std::max(largest_step, (offset[f + 1] - offset[f]).norm());
  }
  // The correction's velocity never exceeds the largest mismatch of a planted foot (no
  // jumps), and once blend frames have passed after a contact it is 0 (the scaled
  // velocity again).
  EXPECT_LE(largest_step, fastest_planted + 1e-12);
  EXPECT_GT(largest_step, 0.0);
  for (std::int64_t f = 60 + blend; f + 1 < 80 - blend; ++f) EXPECT_EQ(offset[f + 1], offset[f]) << f;
  for (std::int64_t f = 100 + blend; f + 1 < n; ++f) EXPECT_EQ(offset[f + 1], offset[f]) << f;
  // Velocity continuity at the end of a contact: the first free step is close to the last held one.
  const Vec3 last_held = offset[100] - offset[99], first_free = offset[101] - offset[100];
  EXPECT_LT((first_free - last_held).norm(), 0.3 * last_held.norm());
  // Nothing to hold, or feet that already move as the followed ones: no offset.
  for (const std::vector<Vec3>& o : {StrideOffsets(paths, followed, {{}, {}}, up, blend),
                                     StrideOffsets(paths, paths, contacts, up, blend)}) {
    for (const Vec3& v : o) EXPECT_EQ(v, Vec3::Zero());
  }
}

TEST(FootPlan, LiftFollowsTheContactsRaiseContinuously) {
  FootPlan plan;
  PlantedLeg a, b;
  a.contacts = {{10, 20}, {40, 50}};
  a.raise = {0.2, 0.4};
  b.contacts = {{25, 35}};
  b.raise = {0.1};
  plan.legs = {a, b};
  EXPECT_DOUBLE_EQ(PlantLift(plan, 0), 0.2);    // before the first contact: its raise
  EXPECT_DOUBLE_EQ(PlantLift(plan, 15), 0.2);   // inside
  EXPECT_DOUBLE_EQ(PlantLift(plan, 30), 0.3);   // between 20 and 40: linear, the larger leg
  EXPECT_DOUBLE_EQ(PlantLift(plan, 45), 0.4);
  EXPECT_DOUBLE_EQ(PlantLift(plan, 90), 0.4);   // after the last
  for (std::int64_t f = 0; f < 60; ++f) EXPECT_LT(std::abs(PlantLift(plan, f + 1) - PlantLift(plan, f)), 0.011) << f;
  // A hand-made plan without raises lifts nothing.
  PlantedLeg c;
  c.contacts = {{1, 2}};
  FootPlan none;
  none.legs = {c};
  EXPECT_EQ(PlantLift(none, 1), 0.0);
}

// ---- On a real clip ---------------------------------------------------------------------

constexpr const char* kBandaiWalk = "bvh/bandai_namco/dataset-1_walk_normal_002.bvh";
constexpr const char* kMakeHumanWalk = "bvh/makehuman_cmu/12_03_cmu_mb.bvh";  // 4 steps per foot
constexpr const char* kCesium = "gltf/khronos_cesium/CesiumMan_embedded.gltf";
constexpr const char* kRobot = "gltf/quaternius_cc0/RobotExpressive_robot.glb";

struct Planted {
  app::SolvedPair solved;
  ApplyOptions plain, planted;
  app::FeetSetup feet;
};

void PlantOn(const std::string& clip, const std::string& rig, Planted* out, const std::string& source_pose = "rest") {
  app::SolveArgs args;
  args.source = SharedDataset(clip);
  args.target = SharedDataset(rig);
  args.source_pose = source_pose;
  ASSERT_TRUE(app::LoadAndSolve(args, &out->solved).ok());
  ApplyOptions& apply = out->plain;
  apply.target_from_source_axes = out->solved.options.target_from_source_axes;
  apply.scale = out->solved.options.scale;
  ASSERT_TRUE(app::FloorFromOption("source", out->solved.source, out->solved.rig, out->solved.cfg, &apply).ok());
  out->planted = apply;
  const Status s = app::FeetFromOptions("plant", "keep", false, "out.glb", out->solved.source, out->solved.rig,
                                        out->solved.cfg, &out->planted, &out->feet);
  ASSERT_TRUE(s.ok()) << s.message();
}

// `feet` ("" = the default, follow) on the plain options of `p`, with `root_motion` and
// `stride` ("" = the default, feet).
void FeetOn(const Planted& p, const std::string& feet, ApplyOptions* apply, app::FeetSetup* setup,
            const std::string& root_motion = "keep", const std::string& stride = "") {
  const app::SolvedPair& s = p.solved;
  *apply = p.plain;
  const Status st =
      app::FeetFromOptions(feet, root_motion, false, "o.glb", s.source, s.rig, s.cfg, apply, setup, stride);
  ASSERT_TRUE(st.ok()) << st.message();
}

// Mean over both feet of the planted-foot slide of source and target (leg lengths per second).
void MeanSlides(const app::SolvedPair& s, const ApplyOptions& apply, double* source_slide, double* target_slide) {
  std::vector<int> ps, pt;
  std::vector<std::string> roles;
  for (const MeasuredPair& m : app::MeasuredPairs(s.mapping)) {
    ps.push_back(m.source), pt.push_back(m.target), roles.push_back(m.role);
  }
  std::vector<FootMeasure> measured;
  std::string why;
  ASSERT_TRUE(MeasureFeetOfPairs(s.source, s.rig, s.cfg, apply, ps, pt, roles, 0, &measured, &why).ok());
  ASSERT_EQ(measured.size(), 2u) << why;
  *source_slide = *target_slide = 0;
  for (const FootMeasure& f : measured) {
    ASSERT_TRUE(std::isfinite(f.target.slide_mean_leg_per_s));
    *source_slide += f.source.slide_mean_leg_per_s / 2;
    *target_slide += f.target.slide_mean_leg_per_s / 2;
  }
}

// ApplyFootPlan poses only the nodes it reads (FootPlan::posed): with follow and with plant,
// on real clips and rigs, every frame equals the one made with every node posed (posed
// cleared on a copy of the plan), to the bit; and the set leaves nodes out.
TEST(FootPlanReal, PosingOnlyTheNodesItReadsEqualsPosingAll) {
  std::int64_t frames = 0, changed = 0, left_out = 0;
  for (const char* rig : {kCesium, kRobot, "gltf/quaternius_cc0/Wizard.glb"}) {
    for (const char* clip : {kBandaiWalk, kMakeHumanWalk, "bvh/assimp_cmu/01_01.bvh"}) {
      SCOPED_TRACE(std::string(clip) + " -> " + rig);
      Planted p;
      PlantOn(clip, rig, &p);
      if (HasFatalFailure()) return;
      for (const char* feet : {"follow", "plant"}) {
        ApplyOptions apply;
        app::FeetSetup setup;
        FeetOn(p, feet, &apply, &setup);
        if (HasFatalFailure()) return;
        ASSERT_NE(setup.plan, nullptr) << feet;
        const FootPlan& fast = *setup.plan;
        ASSERT_EQ(fast.posed.size(), static_cast<size_t>(p.solved.rig.skeleton.size()));
        for (char c : fast.posed) left_out += c == 0;
        FootPlan plain = fast;
        plain.posed.clear();
        const ApplyPlan plan = MakeApplyPlan(p.solved.source, p.solved.rig, p.solved.cfg, p.plain);
        ApplyScratch scratch;
        std::vector<Transform> raw(plan.target_rest_local.size());
        for (std::int64_t f = 0; f < p.solved.source.num_frames; f += 2) {
          ApplyPlannedFrame(plan, p.solved.source, f, &scratch, raw.data());
          std::vector<Transform> a = raw, b = raw;
          ApplyFootPlan(fast, p.solved.rig.skeleton, f, &a);
          ApplyFootPlan(plain, p.solved.rig.skeleton, f, &b);
          for (size_t j = 0; j < a.size(); ++j) {
            ASSERT_TRUE(a[j].rotation.coeffs() == b[j].rotation.coeffs()) << feet << " frame " << f << " node " << j;
            ASSERT_TRUE(a[j].translation == b[j].translation) << feet << " frame " << f << " node " << j;
            changed += !(a[j].rotation.coeffs() == raw[j].rotation.coeffs());
          }
          ++frames;
        }
      }
    }
  }
  std::printf("  %lld frames alike, %lld node rotations changed by the feet, %lld nodes left unposed\n",
              static_cast<long long>(frames), static_cast<long long>(changed), static_cast<long long>(left_out));
  EXPECT_GT(frames, 5000);
  EXPECT_GT(changed, 1000);
  EXPECT_GT(left_out, 0);
}

TEST(FootPlanReal, PlantedFootStaysOverEachContact) {
  for (const char* rig : {kCesium, kRobot}) {
    Planted p;
    PlantOn(kMakeHumanWalk, rig, &p);
    if (HasFatalFailure()) return;
    ASSERT_NE(p.feet.plan, nullptr);
    ASSERT_EQ(p.feet.plan->legs.size(), 2u) << rig;
    const double leg = p.feet.frame.leg_length;
    ASSERT_GT(leg, 0);
    std::vector<Transform> local, world;
    std::int64_t held = 0, frames = 0;
    for (const PlantedLeg& planted : p.feet.plan->legs) {
      ASSERT_GE(planted.contacts.size(), 3u) << rig << " " << planted.chain.name;
      for (size_t k = 0; k < planted.contacts.size(); ++k) {
        for (std::int64_t f = planted.contacts[k].first; f <= planted.contacts[k].last; ++f) {
          ApplyFrame(p.solved.source, p.solved.rig, p.solved.cfg, p.planted, f, &local);
          LocalToWorld(p.solved.rig.skeleton, local, &world);
          ++frames;
          held += (world[planted.chain.foot].translation - planted.plant_world[k]).norm() < 1e-6 * leg;
        }
      }
    }
    // Every contact frame holds the foot exactly where the plan put it (the hips drop
    // when a leg would not reach).
    EXPECT_EQ(held, frames) << rig;
  }
}

TEST(FootPlanReal, SlideFallsAndLegsStayLong) {
  Planted p;
  PlantOn(kBandaiWalk, kCesium, &p);
  if (HasFatalFailure()) return;
  const app::SolvedPair& s = p.solved;
  std::vector<FootMeasure> plain, planted;
  std::vector<LegChain> legs = p.feet.target_legs;
  ASSERT_TRUE(MeasureFeet(s.source, p.feet.contacts, s.rig, s.cfg, p.plain, legs, p.feet.frame, 0, &plain).ok());
  ASSERT_TRUE(MeasureFeet(s.source, p.feet.contacts, s.rig, s.cfg, p.planted, legs, p.feet.frame, 0, &planted).ok());
  ASSERT_EQ(plain.size(), 2u);
  ASSERT_EQ(planted.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    std::printf("  %s plain:   %s\n  %s planted: %s\n", plain[i].name.c_str(), FormatFootMeasure(plain[i]).c_str(),
                planted[i].name.c_str(), FormatFootMeasure(planted[i]).c_str());
    ASSERT_TRUE(std::isfinite(planted[i].target.slide_mean_leg_per_s));
    // Held for the whole contact: only the frames where a contact starts or ends move.
    EXPECT_LE(planted[i].target.slide_mean_leg_per_s, planted[i].source.slide_mean_leg_per_s + 1e-9);
    EXPECT_LT(planted[i].target.slide_mean_leg_per_s, plain[i].target.slide_mean_leg_per_s);
  }
}

// The default output (FeetFromOptions without --stride: feet) on real pairs: planted-foot
// slide within 1.2x the source's own (issue 13), where the scaled root slid 1.4-4.6x. Not
// RobotExpressive with the clips that stand on both feet (CMU 01_01, Biovision 10_01): its
// hips are 4-7x wider than the scaled source's, so in double support its two feet move
// apart and together as the pelvis turns, which no translation of the root can undo.
TEST(StrideReal, DefaultSlideIsWithinOneAndAFifthOfTheSources) {
  const std::vector<std::pair<const char*, const char*>> pairs = {
      {kBandaiWalk, kRobot}, {kMakeHumanWalk, kRobot}, {"bvh/assimp_cmu/01_01.bvh", kCesium},
      {"bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh", "gltf/raylib_cc0/girl.glb"},
      {kBandaiWalk, "gltf/quaternius_cc0/Wizard.glb"}, {kMakeHumanWalk, kCesium}};
  for (const auto& [clip, rig] : pairs) {
    Planted p;
    PlantOn(clip, rig, &p);
    if (HasFatalFailure()) return;
    ApplyOptions strided;
    app::FeetSetup feet;
    FeetOn(p, "none", &strided, &feet);
    if (HasFatalFailure()) return;
    ASSERT_NE(feet.stride, nullptr) << clip << " " << rig << ": " << feet.note;
    EXPECT_NE(feet.note.find("stride: feet ("), std::string::npos) << feet.note;
    double source_slide = 0, target_slide = 0;
    MeanSlides(p.solved, strided, &source_slide, &target_slide);
    if (HasFatalFailure()) return;
    EXPECT_GT(source_slide, 0.0);
    EXPECT_LE(target_slide, 1.2 * source_slide) << clip << " -> " << rig;
  }
}

// The root path moves the character, never turns a bone: every node's local rotation is
// bit for bit the scaled run's, translations differ only at the top-level nodes and only
// horizontally; `--stride scaled` gives exactly the output without any hook (today's).
TEST(StrideReal, RotationsAreBitIdenticalAndScaledIsTheUncorrectedOutput) {
  Planted p;
  PlantOn(kBandaiWalk, kRobot, &p);
  if (HasFatalFailure()) return;
  const app::SolvedPair& s = p.solved;
  ApplyOptions strided, scaled;
  app::FeetSetup feet, kept;
  FeetOn(p, "none", &strided, &feet);
  FeetOn(p, "none", &scaled, &kept, "keep", "scaled");
  if (HasFatalFailure()) return;
  EXPECT_EQ(kept.stride, nullptr);
  EXPECT_FALSE(static_cast<bool>(scaled.after_frame));
  EXPECT_NE(kept.note.find("stride: scaled"), std::string::npos) << kept.note;
  ASSERT_NE(feet.stride, nullptr);
  const Skeleton& rig = s.rig.skeleton;
  const Vec3 up = GuessUpAxis(rig);
  std::vector<Transform> a, b, c;
  double moved = 0;
  for (std::int64_t f = 0; f < s.source.num_frames; f += 3) {
    ApplyFrame(s.source, s.rig, s.cfg, strided, f, &a);
    ApplyFrame(s.source, s.rig, s.cfg, scaled, f, &b);
    ApplyFrame(s.source, s.rig, s.cfg, p.plain, f, &c);
    for (int j = 0; j < rig.size(); ++j) {
      EXPECT_EQ(a[j].rotation.coeffs(), b[j].rotation.coeffs()) << rig.names[j] << " " << f;
      EXPECT_EQ(b[j].rotation.coeffs(), c[j].rotation.coeffs()) << rig.names[j] << " " << f;
      EXPECT_EQ(b[j].translation, c[j].translation) << rig.names[j] << " " << f;
      const bool shifted = std::count(feet.stride->shifted.begin(), feet.stride->shifted.end(), j) > 0;
      if (!shifted) {
        EXPECT_EQ(a[j].translation, b[j].translation) << rig.names[j] << " " << f;
      }
    }
    // Every node moves by one horizontal offset in the world; a still container (the
    // shape's root node for Torque) keeps its translation.
    std::vector<Transform> wa, wb;
    LocalToWorld(rig, a, &wa);
    LocalToWorld(rig, b, &wb);
    const Vec3 offset = feet.stride->offset_world[f];
    EXPECT_NEAR(offset.dot(up), 0.0, 1e-12);
    for (int j = 0; j < rig.size(); ++j) {
      const bool still = rig.parents[j] == kNoParent &&
                         std::count(feet.stride->shifted.begin(), feet.stride->shifted.end(), j) == 0;
      const Vec3 d = wa[j].translation - wb[j].translation;
      EXPECT_LT((d - (still ? Vec3::Zero() : offset)).norm(), 1e-9) << rig.names[j] << " " << f;
    }
    moved = std::max(moved, offset.norm());
  }
  EXPECT_GT(moved, 0.0);  // it did correct something
}

// Wizard x Bandai: the root line drives the floor-level Root, so the hips hang lower than
// the source's and every planted foot stands ~0.2 leg lengths below the floor. Planting
// lifts the body instead of bending the knees: the shins keep (within a few degrees) the
// direction the default run gives them, where raising the feet alone bent them ~30 deg.
TEST(FootPlanReal, SunkenFeetLiftTheBodyInsteadOfBendingTheLegs) {
  Planted p;
  PlantOn(kBandaiWalk, "gltf/quaternius_cc0/Wizard.glb", &p, "auto");  // as bvhfit-eval solves it
  if (HasFatalFailure()) return;
  // --floor source's body lift (cfg/foot_ground.h) now stands this pair on the floor before
  // plant runs; the sunken case plant must handle is made by turning that lift off.
  ASSERT_NE(p.plain.feet, nullptr);
  auto unlifted = std::make_shared<FootGround>(*p.plain.feet);
  unlifted->lifted.clear();
  p.plain.feet = unlifted;
  p.planted = p.plain;
  ASSERT_TRUE(app::FeetFromOptions("plant", "keep", false, "out.glb", p.solved.source, p.solved.rig, p.solved.cfg,
                                   &p.planted, &p.feet).ok());
  const app::SolvedPair& s = p.solved;
  ApplyOptions strided;
  app::FeetSetup feet;
  FeetOn(p, "none", &strided, &feet);
  if (HasFatalFailure()) return;
  ASSERT_NE(p.feet.plan, nullptr);
  double largest_raise = 0;
  for (const PlantedLeg& leg : p.feet.plan->legs) {
    for (double r : leg.raise) largest_raise = std::max(largest_raise, r);
  }
  EXPECT_GT(largest_raise, 0.1 * p.feet.frame.leg_length);  // the case this is about
  std::vector<Transform> local, a, b;
  double sum_deg = 0;
  int n = 0;
  for (std::int64_t f = 0; f < s.source.num_frames; ++f) {
    ApplyFrame(s.source, s.rig, s.cfg, strided, f, &local);
    LocalToWorld(s.rig.skeleton, local, &a);
    ApplyFrame(s.source, s.rig, s.cfg, p.planted, f, &local);
    LocalToWorld(s.rig.skeleton, local, &b);
    for (const LegChain& leg : p.feet.target_legs) {
      const Vec3 da = a[leg.foot].translation - a[leg.lower].translation;
      const Vec3 db = b[leg.foot].translation - b[leg.lower].translation;
      sum_deg += RadToDeg(std::atan2(da.cross(db).norm(), da.dot(db)));
      ++n;
    }
  }
  ASSERT_GT(n, 0);
  EXPECT_LT(sum_deg / n, 5.0);
}

// ---- --feet follow (the default) ------------------------------------------------------

constexpr const char* kCmuWalk = "bvh/assimp_cmu/01_01.bvh";
constexpr const char* kBiovision = "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh";
constexpr const char* kGirl = "gltf/raylib_cc0/girl.glb";

// The largest turn (degrees) of any planted leg's thigh (hip -> knee) or shin (knee -> foot
// node) between two outputs of the same pair, over every frame; per frame in *per_frame.
double LargestLegTurnDeg(const app::SolvedPair& s, const std::vector<LegChain>& legs, const ApplyOptions& a,
                         const ApplyOptions& b, std::vector<double>* per_frame = nullptr) {
  std::vector<Transform> local, wa, wb;
  double worst = 0;
  if (per_frame) per_frame->assign(s.source.num_frames, 0.0);
  auto angle = [](const Vec3& x, const Vec3& y) { return RadToDeg(std::atan2(x.cross(y).norm(), x.dot(y))); };
  for (std::int64_t f = 0; f < s.source.num_frames; ++f) {
    ApplyFrame(s.source, s.rig, s.cfg, a, f, &local);
    LocalToWorld(s.rig.skeleton, local, &wa);
    ApplyFrame(s.source, s.rig, s.cfg, b, f, &local);
    LocalToWorld(s.rig.skeleton, local, &wb);
    double frame_worst = 0;
    for (const LegChain& leg : legs) {
      if (!leg.complete()) continue;
      const std::pair<int, int> segments[] = {{leg.upper, leg.lower}, {leg.lower, leg.foot}};
      for (const auto& [head, tail] : segments) {
        frame_worst = std::max(frame_worst, angle(wa[tail].translation - wa[head].translation,
                                                  wb[tail].translation - wb[head].translation));
      }
    }
    if (per_frame) (*per_frame)[f] = frame_worst;
    worst = std::max(worst, frame_worst);
  }
  return worst;
}

// A pair planted (PlantOn), with `feet` ("" = the default, follow) and --feet none's output.
struct Followed {
  Planted p;
  ApplyOptions followed, none;
  app::FeetSetup feet, rotations_only;
};
void FollowOn(const std::string& clip, const std::string& rig, Followed* out, const std::string& feet = "") {
  PlantOn(clip, rig, &out->p);
  if (::testing::Test::HasFatalFailure()) return;
  FeetOn(out->p, feet, &out->followed, &out->feet);
  FeetOn(out->p, "none", &out->none, &out->rotations_only);
}

// Issue 13's slide goal on the pairs the root path alone missed (2.11x, 3.42x, 1.34x):
// both feet planted while the pelvis turns, on hips 5-6x wider than the scaled source's.
// The default (no --feet: follow) moves each planted foot as the source's; --feet none is
// the root path alone and still misses, so the pairs are the case this is about.
// RobotExpressive needed the pelvis turn and follow's budgets of cfg/foot_plant.cpp: with
// the legs' 2.25 deg alone it reached 1.26x (x CMU 01_01) and 2.56x (x Biovision 10_01);
// measured now (this test's figures, printed): 1.0-1.15x.
TEST(FollowReal, DefaultSlideIsWithinOneAndAFifthOnTheDoubleSupportPairs) {
  const std::vector<std::pair<const char*, const char*>> pairs = {
      {kCmuWalk, kRobot}, {kBiovision, kRobot}, {kCmuWalk, kGirl}};
  for (const auto& [clip, rig] : pairs) {
    Followed run;
    FollowOn(clip, rig, &run);
    if (HasFatalFailure()) return;
    const app::SolvedPair& s = run.p.solved;
    const ApplyOptions &followed = run.followed, &none = run.none;
    const app::FeetSetup &feet = run.feet, &rotations_only = run.rotations_only;
    EXPECT_NE(feet.note.find("feet: follow (2 legs"), std::string::npos) << feet.note;
    ASSERT_NE(feet.plan, nullptr);
    EXPECT_EQ(rotations_only.plan, nullptr);
    double source_slide = 0, slide = 0, none_source = 0, none_slide = 0;
    MeanSlides(s, followed, &source_slide, &slide);
    MeanSlides(s, none, &none_source, &none_slide);
    if (HasFatalFailure()) return;
    std::printf("  %s -> %s: slide / source's: none %.2f, follow %.2f\n", clip, rig, none_slide / none_source,
                slide / source_slide);
    EXPECT_GT(source_slide, 0.0);
    EXPECT_LE(slide, 1.2 * source_slide) << clip << " -> " << rig;
    EXPECT_LT(slide, none_slide) << clip << " -> " << rig;
    EXPECT_GT(none_slide, 1.2 * none_source) << clip << " -> " << rig << ": no longer a case for the legs";
  }
}

// Inside every contact the followed foot moves horizontally exactly as the source's ankle
// (C * p * scale) from its anchor, wherever the direction budget and the leg's reach leave
// it free (a leg at the budget, turned kFollowDirectionBudgetDeg from --feet none's, or
// stretched to its reach, stops short: a few frames here):
// not held still, not left where the rotations put it; its height is the rotations-only
// output's in every contact frame, and outside contacts and their blends nothing changes.
TEST(FollowReal, PlantedFootMovesAsTheSourcesAndKeepsItsHeight) {
  Followed run;
  FollowOn(kCmuWalk, kRobot, &run, "follow");
  if (HasFatalFailure()) return;
  const app::SolvedPair& s = run.p.solved;
  const ApplyOptions &followed = run.followed, &none = run.none;
  const app::FeetSetup& feet = run.feet;
  ASSERT_NE(feet.plan, nullptr);
  const double leg = feet.frame.leg_length;
  ASSERT_GT(leg, 0);
  const Vec3 up = feet.plan->up;
  auto horizontal = [&](const Vec3& v) { return Vec3(v - v.dot(up) * up); };
  std::vector<double> turn_deg;
  LargestLegTurnDeg(s, feet.target_legs, followed, none, &turn_deg);
  std::vector<Transform> local, world, none_world;
  double worst_follow = 0, worst_height = 0, worst_outside = 0, largest_correction = 0;
  std::int64_t checked = 0, free = 0;
  for (const PlantedLeg& planted : feet.plan->legs) {
    const int foot = planted.chain.foot;
    ASSERT_FALSE(planted.contacts.empty());
    for (size_t k = 0; k < planted.contacts.size(); ++k) {
      const ContactInterval& c = planted.contacts[k];
      for (std::int64_t f = c.first; f <= c.last; ++f) {
        ApplyFrame(s.source, s.rig, s.cfg, followed, f, &local);
        LocalToWorld(s.rig.skeleton, local, &world);
        ApplyFrame(s.source, s.rig, s.cfg, none, f, &local);
        LocalToWorld(s.rig.skeleton, local, &none_world);
        // A leg stretched to its reach (the hips dropped as far as they may) stops short too.
        const int hip = planted.chain.upper, knee = planted.chain.lower;
        const double full = (world[knee].translation - world[hip].translation).norm() +
                            (world[foot].translation - world[knee].translation).norm();
        const bool stretched =
            (world[foot].translation - world[hip].translation).norm() >= (feet.plan->reach_fraction - 1e-6) * full;
        if (turn_deg[f] < kFollowDirectionBudgetDeg - 1e-3 && !stretched) {
          const Vec3 moved = world[foot].translation - planted.followed_world[f];
          const double miss = horizontal(moved - planted.plant_world[k]).norm();
          worst_follow = std::max(worst_follow, miss);
          ++free;
        }
        const Vec3 corrected = world[foot].translation - none_world[foot].translation;
        worst_height = std::max(worst_height, std::abs(corrected.dot(up)));
        largest_correction = std::max(largest_correction, corrected.norm());
        ++checked;
      }
    }
  }
  // Frames far from every contact of both legs are the rotations-only output, bit for bit.
  for (std::int64_t f = 0; f < s.source.num_frames; ++f) {
    bool near = false;
    for (const PlantedLeg& planted : feet.plan->legs) {
      for (const ContactInterval& c : planted.contacts) {
        near = near || (f >= c.first - feet.plan->blend_frames - 1 && f <= c.last + feet.plan->blend_frames + 1);
      }
    }
    if (near) continue;
    ApplyFrame(s.source, s.rig, s.cfg, followed, f, &local);
    LocalToWorld(s.rig.skeleton, local, &world);
    ApplyFrame(s.source, s.rig, s.cfg, none, f, &local);
    LocalToWorld(s.rig.skeleton, local, &none_world);
    for (int j = 0; j < s.rig.skeleton.size(); ++j) {
      worst_outside = std::max(worst_outside, (world[j].translation - none_world[j].translation).norm());
    }
  }
  std::printf("  contact frames %lld, with both legs inside the direction budget %lld\n",
              static_cast<long long>(checked), static_cast<long long>(free));
  EXPECT_GT(free, 100);
  EXPECT_LT(worst_follow, 1e-6 * leg);
  EXPECT_LT(worst_height, 1e-6 * leg);
  EXPECT_EQ(worst_outside, 0.0);
  EXPECT_GT(largest_correction, 0.01 * leg);  // the legs did correct something here
}

// Follow's direction budget: RobotExpressive x Biovision 10_01 stands on both feet for 4 s
// while the pelvis winds up; unlimited (and without the pelvis turn), the IK turned a thigh
// up to 18 deg from the direction the rotations gave it. The default output's thighs and
// shins stay within kFollowDirectionBudgetDeg of --feet none's in every frame, and the
// budget is what binds here (the turn reaches it).
TEST(FollowReal, LegsTurnAtMostTheDirectionBudgetFromTheRotations) {
  Followed run;
  FollowOn(kBiovision, kRobot, &run);
  if (HasFatalFailure()) return;
  const app::SolvedPair& s = run.p.solved;
  const ApplyOptions &followed = run.followed, &none = run.none;
  const app::FeetSetup& feet = run.feet;
  ASSERT_NE(feet.plan, nullptr) << feet.note;
  EXPECT_NEAR(feet.plan->direction_budget_rad, DegToRad(kFollowDirectionBudgetDeg), 1e-15);
  const double worst = LargestLegTurnDeg(s, feet.target_legs, followed, none);
  std::printf("  largest thigh/shin turn from --feet none's: %.4f deg (budget %.2f)\n", worst,
              kFollowDirectionBudgetDeg);
  EXPECT_LE(worst, kFollowDirectionBudgetDeg + 1e-6);
  EXPECT_GT(worst, kFollowDirectionBudgetDeg - 0.1);  // the case this is about
  // --feet plant is asked for by name and keeps its unlimited IK.
  Planted held;
  PlantOn(kBiovision, kRobot, &held);
  if (HasFatalFailure()) return;
  ASSERT_NE(held.feet.plan, nullptr);
  EXPECT_FALSE(std::isfinite(held.feet.plan->direction_budget_rad));
}

// Follow's pelvis turn, where it is needed (RobotExpressive x Biovision 10_01: the robot's
// legs hang from Body, 5-6x wider than the scaled source's hips, while the source winds up
// on both feet): the pelvis turns from --feet none's about up only, by at most
// kFollowPelvisTurnBudgetDeg, and uses it; every node but the pelvis and the legs keeps its
// world rotation exactly (the upper body stays the source's), the legs keep theirs within
// the direction budget (LegsTurnAtMostTheDirectionBudgetFromTheRotations).
TEST(FollowReal, PelvisTurnsAboutUpWithinItsBudgetAndNothingElseAboveTheLegsTurns) {
  Followed run;
  FollowOn(kBiovision, kRobot, &run);
  if (HasFatalFailure()) return;
  const std::shared_ptr<FootPlan>& plan = run.feet.plan;
  ASSERT_NE(plan, nullptr) << run.feet.note;
  const RawBvh& source = run.p.solved.source;
  const Rig& target = run.p.solved.rig;
  const Skeleton& rig = target.skeleton;
  const int pelvis = plan->pelvis;
  ASSERT_GE(pelvis, 0);
  std::vector<char> leg(rig.size(), 0);  // the legs' nodes and everything below them
  for (const PlantedLeg& planted : plan->legs) {
    EXPECT_EQ(rig.parents[planted.chain.upper], pelvis);
    for (int n : {planted.chain.upper, planted.chain.lower, planted.chain.foot, planted.chain.toe}) {
      if (n >= 0) leg[n] = 1;
    }
  }
  for (int j = 0; j < rig.size(); ++j) leg[j] = leg[j] || (rig.parents[j] != kNoParent && leg[rig.parents[j]]);
  const Vec3 up = plan->up;
  const double budget_deg = kFollowPelvisTurnBudgetDeg;
  std::vector<Transform> local, a, b;
  double largest_deg = 0, off_up = 0, others_deg = 0;
  for (std::int64_t f = 0; f < source.num_frames; ++f) {
    ApplyFrame(source, target, run.p.solved.cfg, run.followed, f, &local);
    LocalToWorld(rig, local, &a);
    ApplyFrame(source, target, run.p.solved.cfg, run.none, f, &local);
    LocalToWorld(rig, local, &b);
    const Eigen::AngleAxisd turn((a[pelvis].rotation * b[pelvis].rotation.conjugate()).normalized());
    const double deg = RadToDeg(turn.angle() > M_PI ? 2 * M_PI - turn.angle() : turn.angle());
    largest_deg = std::max(largest_deg, deg);
    if (deg > 1e-6) off_up = std::max(off_up, 1.0 - std::abs(turn.axis().dot(up)));
    for (int j = 0; j < rig.size(); ++j) {
      if (j == pelvis || leg[j]) continue;
      others_deg = std::max(others_deg, RadToDeg(a[j].rotation.angularDistance(b[j].rotation)));
    }
  }
  std::printf("  largest pelvis turn from --feet none's %.3f deg (budget %.2f), other nodes %.2e deg\n", largest_deg,
              budget_deg, others_deg);
  EXPECT_LE(largest_deg, budget_deg + 1e-9);
  EXPECT_GT(largest_deg, 0.5 * budget_deg);  // the case this is about
  EXPECT_LT(off_up, 1e-9);
  EXPECT_LT(others_deg, 1e-9);
}

// On its own skeleton (identity cfg, scale 1) the root path already moves every planted
// foot as the source's, so following changes nothing: the output is --feet none's.
TEST(FollowReal, OntoItsOwnSkeletonTheLegsAreLeftAsTheyAre) {
  for (const char* clip : {kCmuWalk, kBiovision}) {
    RawBvh bvh;
    ASSERT_TRUE(ReadBvhFile(SharedDataset(clip), BvhReadOptions{}, &bvh).ok());
    const Rig rig = RigFromBvh(bvh, SharedDataset(clip));
    Cfg cfg;
    for (int j = 0; j < bvh.num_joints(); ++j) {
      CfgLine line;
      line.source = j, line.target = j;
      cfg.lines.push_back(line);
    }
    ApplyOptions base;
    base.scale = 1.0;
    ApplyOptions followed = base, none = base;
    app::FeetSetup feet, rotations_only;
    Status st = app::FeetFromOptions("follow", "keep", false, "o.bvh", bvh, rig, cfg, &followed, &feet);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_NE(feet.plan, nullptr) << feet.note;
    ASSERT_TRUE(app::FeetFromOptions("none", "keep", false, "o.bvh", bvh, rig, cfg, &none, &rotations_only).ok());
    double extent = 1.0;
    for (const Vec3& q : RestWorldPositions(rig.skeleton)) extent = std::max(extent, q.norm());
    std::vector<Transform> a, b, wa, wb;
    double worst = 0;
    for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
      ApplyFrame(bvh, rig, cfg, followed, f, &a);
      ApplyFrame(bvh, rig, cfg, none, f, &b);
      LocalToWorld(rig.skeleton, a, &wa);
      LocalToWorld(rig.skeleton, b, &wb);
      for (int j = 0; j < rig.skeleton.size(); ++j) {
        worst = std::max(worst, (wa[j].translation - wb[j].translation).norm());
      }
    }
    EXPECT_LT(worst, 1e-9 * extent) << clip;
  }
}

// ---- Root motion --------------------------------------------------------------------

TEST(RootMotion, InPlaceRemovesTheHipsHorizontalMotionOnly) {
  Planted p;
  PlantOn(kBandaiWalk, kCesium, &p);
  if (HasFatalFailure()) return;
  const app::SolvedPair& s = p.solved;
  ApplyOptions in_place;
  app::FeetSetup feet;
  FeetOn(p, "none", &in_place, &feet, "in-place");
  if (HasFatalFailure()) return;
  RootMotion plan;
  ASSERT_TRUE(PlanRootMotion(RootMotionMode::kInPlace, s.source, s.rig, s.cfg, p.plain, false, &plan).ok());
  const int hips = plan.hips;
  ASSERT_GE(hips, 0);
  const Vec3 up = GuessUpAxis(s.rig.skeleton);
  const Vec3 rest = RestWorld(s.rig.skeleton)[hips].translation;
  std::vector<Transform> local, world, kept_world;
  double travelled = 0;
  for (std::int64_t f = 0; f < s.source.num_frames; f += 7) {
    ApplyFrame(s.source, s.rig, s.cfg, in_place, f, &local);
    LocalToWorld(s.rig.skeleton, local, &world);
    ApplyFrame(s.source, s.rig, s.cfg, p.plain, f, &local);
    LocalToWorld(s.rig.skeleton, local, &kept_world);
    const Vec3 d = world[hips].translation - rest;
    EXPECT_LT((d - d.dot(up) * up).norm(), 1e-9) << f;
    EXPECT_NEAR(world[hips].translation.dot(up), kept_world[hips].translation.dot(up), 1e-9) << f;
    const Vec3 moved = kept_world[hips].translation - rest;
    travelled = std::max(travelled, (moved - moved.dot(up) * up).norm());
  }
  EXPECT_GT(travelled, 0.5);  // the walk goes somewhere when kept
}

TEST(RootMotion, ExtractMovesTheFloorRootAndKeepsEveryWorldPose) {
  constexpr const char* kWizard = "gltf/quaternius_cc0/Wizard.glb";
  Planted p;
  PlantOn(kBandaiWalk, kWizard, &p);
  if (HasFatalFailure()) return;
  const app::SolvedPair& s = p.solved;
  ApplyOptions extract, keep;
  app::FeetSetup feet, kept_feet;
  FeetOn(p, "none", &extract, &feet, "extract");
  // The same output with the motion kept on the hips (the default stride in both).
  FeetOn(p, "none", &keep, &kept_feet);
  if (HasFatalFailure()) return;
  ASSERT_NE(kept_feet.stride, nullptr);
  RootMotion plan;
  ASSERT_TRUE(PlanRootMotion(RootMotionMode::kExtract, s.source, s.rig, s.cfg, p.plain, false, &plan).ok());
  ASSERT_GE(plan.root_bone, 0);
  const Skeleton& rig = s.rig.skeleton;
  std::vector<Transform> local, world, kept;
  double travelled = 0;
  for (std::int64_t f = 0; f < s.source.num_frames; f += 5) {
    ApplyFrame(s.source, s.rig, s.cfg, extract, f, &local);
    LocalToWorld(rig, local, &world);
    ApplyFrame(s.source, s.rig, s.cfg, keep, f, &local);
    LocalToWorld(rig, local, &kept);
    // Below the root bone nothing moves in the world; the root bone stays on the floor
    // under the hips' horizontal travel.
    for (int j = 0; j < rig.size(); ++j) {
      bool below = false;
      for (int a = rig.parents[j]; a != kNoParent; a = rig.parents[a]) below |= a == plan.root_bone;
      if (!below) continue;
      EXPECT_LT((world[j].translation - kept[j].translation).norm(), 1e-9) << rig.names[j] << " " << f;
      // acos near 1 rounds to ~1e-8 rad.
      EXPECT_LT(AngleBetween(world[j].rotation, kept[j].rotation), 1e-6) << rig.names[j] << " " << f;
    }
    const Vec3 root_moved = world[plan.root_bone].translation - plan.root_bone_rest_world.translation;
    const Vec3 hips_moved = kept[plan.hips].translation - plan.hips_rest_world.translation;
    EXPECT_NEAR(root_moved.dot(plan.up), 0.0, 1e-9) << f;
    EXPECT_LT((root_moved - (hips_moved - hips_moved.dot(plan.up) * plan.up)).norm(), 1e-9) << f;
    travelled = std::max(travelled, root_moved.norm());
  }
  EXPECT_GT(travelled, 0.3);
}

// ---- Options --------------------------------------------------------------------------

TEST(FeetCli, BadCombinationsExitTwoAndWriteNothing) {
  TempDir dir;
  const std::string clip = SharedDataset(kBandaiWalk), rig = SharedDataset(kCesium);
  const std::string out = dir.File("o.glb");
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"retarget", clip, rig, "-o", out, "--feet", "plant", "--classic"}, "--classic"},
      {{"retarget", clip, rig, "-o", out, "--feet", "follow", "--classic"}, "--feet follow with --classic"},
      {{"batch", clip, "--target", rig, "-o", dir.File("batch"), "--feet", "hold"}, "--feet"},
      {{"retarget", clip, rig, "-o", out, "--root-motion", "in-place", "--classic"}, "--classic"},
      {{"retarget", clip, rig, "-o", out, "--feet", "glue"}, "--feet"},
      {{"retarget", clip, rig, "-o", out, "--root-motion", "away"}, "--root-motion"},
      {{"retarget", clip, rig, "-o", dir.File("o.bvh"), "--root-motion", "extract"}, "extract"},
      {{"retarget", clip, rig, "-o", out, "--stride", "feet", "--classic"}, "--stride feet with --classic"},
      {{"retarget", clip, rig, "-o", out, "--stride", "glide"}, "--stride"},
      {{"batch", clip, "--target", rig, "-o", dir.File("batch"), "--stride", "scale"}, "--stride"},
      {{"info", rig, "--contacts"}, "--contacts"},
  };
  for (const Case& c : cases) {
    const testing::CliResult r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args[0] << " " << c.expect << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(testing::FileExists(out));
    EXPECT_FALSE(testing::FileExists(dir.File("o.bvh")));
  }
}

// `--feet none` is the output the default was before follow: the root path (cfg/root_path.h)
// on rotations-only legs, byte for byte, made here from its parts; the default (follow)
// differs from it on a pair whose planted feet the root path cannot keep.
TEST(FeetCli, NoneIsTheRootPathAloneByteForByte) {
  TempDir dir;
  const std::string clip = SharedDataset(kCmuWalk), rig_path = SharedDataset(kRobot);
  const testing::CliResult solved = RunCli({"solve", clip, rig_path, "-o", dir.File("walk.cfg")});
  ASSERT_EQ(solved.exit_code, 0) << solved.err;
  for (const char* feet : {"none", ""}) {
    std::vector<std::string> args = {"apply", clip, rig_path, "--cfg", dir.File("walk.cfg"), "-o",
                                     dir.File(std::string(*feet ? feet : "default") + ".bvh")};
    if (*feet) args.insert(args.end(), {"--feet", feet});
    const testing::CliResult r = RunCli(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find(*feet ? "feet: none; stride: feet (" : "feet: follow (2 legs"), std::string::npos) << r.out;
  }
  RawBvh source;
  ASSERT_TRUE(ReadBvhFile(clip, BvhReadOptions{}, &source).ok());
  ASSERT_TRUE(ApplySourceUp("auto", &source).ok());
  Rig rig;
  ASSERT_TRUE(LoadRig(rig_path, RigLoadOptions{}, &rig).ok());
  Cfg cfg;
  ASSERT_TRUE(ReadCfgFile(dir.File("walk.cfg"), &cfg).ok());
  app::ApplyArgs args;
  args.source = clip;
  args.target = rig_path;
  args.output = dir.File("parts.bvh");
  args.feet = "none";
  args.stride = "scaled";  // no hook at all: the rotations and the floor
  ApplyOptions apply;
  ASSERT_TRUE(app::ChooseApplyOptions(args, source, rig, cfg, &apply).ok());
  ASSERT_FALSE(static_cast<bool>(apply.after_frame));
  const app::SourceLegs legs = app::FindSourceLegs(source);
  SourceContacts contacts;
  ASSERT_TRUE(app::FindSourceContacts(source, legs, &contacts).ok());
  std::vector<LegChain> target_legs;
  for (const LegChain& chain : legs.chains) target_legs.push_back(TargetChainOf(chain, cfg));
  auto path = std::make_shared<StridePath>();
  ASSERT_TRUE(BuildStridePath(source, rig, cfg, apply, contacts, target_legs,
                              app::TargetFeetFrameOf(rig, contacts, apply).up, StrideOptions{}, path.get())
                  .ok());
  apply.after_frame = [path](std::int64_t frame, std::vector<Transform>* local) {
    ApplyStridePath(*path, frame, local);
  };
  ASSERT_TRUE(app::WriteAppliedMotion(args.output, source, rig, cfg, apply, "01_01").ok());
  const std::string none = testing::ReadFile(dir.File("none.bvh"));
  EXPECT_TRUE(none == testing::ReadFile(args.output));
  EXPECT_FALSE(none == testing::ReadFile(dir.File("default.bvh")));
}

// A source without feet to find: the default keeps rotations-only legs and says why; an
// explicit --feet follow is bad input (exit 2, nothing written).
TEST(FeetCli, DefaultWithoutContactsSaysWhyAndExplicitFollowIsRefused) {
  TempDir dir;
  const std::string stick = dir.File("stick.bvh");
  testing::WriteFile(stick, "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
                            " JOINT B\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
                            "  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 2\n"
                            "Frame Time: 0.1\n0 0 0 0 0 0\n1 0 0 0 0 0\n");
  testing::WriteFile(dir.File("id.cfg"), "# identity\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n"
                                         "1;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  const testing::CliResult ok =
      RunCli({"apply", stick, stick, "--cfg", dir.File("id.cfg"), "-o", dir.File("o.bvh"), "--scale", "1"});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_NE(ok.out.find("feet: none (no foot contacts to follow: "), std::string::npos) << ok.out;
  const testing::CliResult bad = RunCli({"apply", stick, stick, "--cfg", dir.File("id.cfg"), "-o", dir.File("f.bvh"),
                                         "--scale", "1", "--feet", "follow"});
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_NE(bad.err.find("--feet follow: foot contacts: the source has no joint in the role of a foot"),
            std::string::npos)
      << bad.err;
  EXPECT_FALSE(testing::FileExists(dir.File("f.bvh")));
}

TEST(FeetCli, InfoListsContactsAndRetargetReportsTheFeet) {
  const std::string clip = SharedDataset(kBandaiWalk);
  const testing::CliResult text = RunCli({"info", clip, "--contacts"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("left ankle: "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("right toe: "), std::string::npos) << text.out;
  const testing::CliResult json = RunCli({"info", clip, "--contacts", "--json"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_NE(json.out.find("\"contacts\":{\"floor_height\""), std::string::npos) << json.out.substr(0, 400);
  TempDir dir;
  const testing::CliResult r =
      RunCli({"retarget", clip, SharedDataset(kCesium), "-o", dir.File("o.glb"), "--feet", "plant"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("feet: plant (2 legs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("feet: left: planted slide source "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("planted-foot slide: not computed"), std::string::npos) << r.out;
}

TEST(FeetCli, StreamedBvhOutputHoldsThePlantedFeet) {
  // End to end through the frame-by-frame .bvh writer: each planted foot of the written
  // file stays at one place for the whole of each of the source's contacts.
  TempDir dir;
  const std::string clip = SharedDataset(kMakeHumanWalk);
  const testing::CliResult r = RunCli({"retarget", clip, SharedDataset(kRobot), "-o", dir.File("o.bvh"), "--feet", "plant"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  RawBvh source, out;
  ASSERT_TRUE(ReadBvhFile(clip, BvhReadOptions{}, &source).ok());
  ASSERT_TRUE(ReadBvhFile(dir.File("o.bvh"), BvhReadOptions{}, &out).ok());
  ASSERT_EQ(out.num_frames, source.num_frames);
  SourceContacts contacts;
  ASSERT_TRUE(app::FindSourceContacts(source, app::FindSourceLegs(source), &contacts).ok());
  const double leg = EstimateLegLength(BvhSkeleton(out), Vec3::UnitY());
  ASSERT_GT(leg, 0);
  const Skeleton out_skeleton = BvhSkeleton(out);
  int checked = 0;
  for (const FootContacts& foot : contacts.feet) {
    const int joint = out_skeleton.Find(foot.name == "left" ? "Foot.L" : "Foot.R");
    ASSERT_GE(joint, 0) << foot.name;
    std::vector<Transform> world;
    for (const ContactInterval& c : foot.planted()) {
      BvhFrameWorld(out, c.first, &world);
      const Vec3 first = world[joint].translation;
      double drift = 0;
      for (std::int64_t f = c.first; f <= c.last; ++f) {
        BvhFrameWorld(out, f, &world);
        drift = std::max(drift, (world[joint].translation - first).norm());
      }
      // The file's 6 decimals and its Euler angles round to ~1e-6 of a leg.
      EXPECT_LT(drift, 1e-4 * leg) << foot.name << " contact " << c.first << "-" << c.last;
      ++checked;
    }
  }
  EXPECT_GE(checked, 6);
}

TEST(FeetCli, RenderMarksPlantedFeet) {
  TempDir dir;
  for (const bool walk : {true, false}) {
    // A walk has planted feet; a source without feet to find (a hand-made two-joint
    // motion) is drawn without marks.
    std::string source = SharedDataset(kMakeHumanWalk);
    if (!walk) {
      source = dir.File("stick.bvh");
      testing::WriteFile(source, "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
                                 " JOINT B\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
                                 "  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 2\n"
                                 "Frame Time: 0.1\n0 0 0 0 0 0\n1 0 0 0 0 0\n");
    }
    const testing::CliResult r = RunCli({"render", source, "-o", dir.File("s.png"), "--size", "900x300"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    render::Image image;
    ASSERT_TRUE(render::DecodePng(testing::ReadFile(dir.File("s.png")), &image));
    const render::DrawnTrack all{0, 0, static_cast<double>(image.width), static_cast<double>(image.height), {}};
    const int green = render::CountColour(image, all, render::kPlantedColour);
    if (walk) {
      EXPECT_GT(green, 20);
    } else {
      EXPECT_EQ(green, 0);
    }
  }
}

}  // namespace
}  // namespace bvhfit
