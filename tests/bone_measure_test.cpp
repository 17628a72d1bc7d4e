// The one measure (cfg/bone_measure.h) and the fit that aligns it, on small rigs whose
// answers are worked out by hand: a robot-like target whose hip joints sit ABOVE the pelvis
// node and whose "Hips" child points down and back (RobotExpressive's layout), a shin whose
// end is marked only by a detached IK foot, and leaves measured along the rig's local bone axis.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "solver/solve.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

// Source: a standing figure, zero pose upright; frame 1 turns the hips 30 deg about +Y
// and bends the left knee 40 deg.
constexpr const char* kSource = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 1 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftUpLeg
  {
    OFFSET 0.1 -0.05 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftLeg
    {
      OFFSET 0 -0.45 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftFoot
      {
        OFFSET 0 -0.45 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -0.05 0.15
        }
      }
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -0.1 -0.05 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightLeg
    {
      OFFSET 0 -0.45 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT RightFoot
      {
        OFFSET 0 -0.45 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 -0.05 0.15
        }
      }
    }
  }
  JOINT LowerBack
  {
    OFFSET 0 0.05 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Spine
    {
      OFFSET 0 0.1 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Neck
      {
        OFFSET 0 0.4 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT Head
        {
          OFFSET 0 0.1 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          End Site
          {
            OFFSET 0 0.2 0
          }
        }
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.033333
0 1 0 0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0
0 1 0 0 0 30  0 0 0  0 40 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0
)";

// Target: RobotExpressive's layout. Body's hip joints are 0.1 ABOVE it, its Pelvis child
// points down and back, the shins have no child, and the feet hang under the root at the
// shins' ends (IK targets).
constexpr const char* kRobot = R"(HIERARCHY
ROOT Root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Body
  {
    OFFSET 0 2 0.1
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Pelvis
    {
      OFFSET 0 -0.1 -0.1
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Chest
      {
        OFFSET 0 0.6 0.1
        CHANNELS 3 Zrotation Xrotation Yrotation
        JOINT Neck
        {
          OFFSET 0 0.7 0
          CHANNELS 3 Zrotation Xrotation Yrotation
          JOINT Head
          {
            OFFSET 0 0.3 0
            CHANNELS 3 Zrotation Xrotation Yrotation
            End Site
            {
              OFFSET 0 0.5 0
            }
          }
        }
      }
    }
    JOINT UpperLeg.L
    {
      OFFSET 0.6 0.1 -0.1
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LowerLeg.L
      {
        OFFSET 0 -0.9 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 0 0
        }
      }
    }
    JOINT UpperLeg.R
    {
      OFFSET -0.6 0.1 -0.1
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LowerLeg.R
      {
        OFFSET 0 -0.9 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 0 0
        }
      }
    }
  }
  JOINT Foot.L
  {
    OFFSET 0.6 0.3 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -0.1 0.4
    }
  }
  JOINT Foot.R
  {
    OFFSET -0.6 0.3 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -0.1 0.4
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.033333
0 0 0 0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0
)";

struct Pair {
  RawBvh source;
  Rig robot;
  Mapping mapping;
};

void LoadPair(Pair* p) {
  ASSERT_TRUE(ParseBvh(kSource, "source.bvh", BvhReadOptions{}, &p->source).ok());
  RawBvh robot_bvh;
  const Status parsed = ParseBvh(kRobot, "robot.bvh", BvhReadOptions{}, &robot_bvh);
  ASSERT_TRUE(parsed.ok()) << parsed.message();
  p->robot = RigFromBvh(robot_bvh, "robot.bvh");
  const Skeleton s = BvhSkeleton(p->source);
  const Skeleton& t = p->robot.skeleton;
  const std::vector<std::pair<std::pair<const char*, const char*>, const char*>> pairs = {
      {{"Hips", "Body"}, "Hips"},          {{"LeftUpLeg", "UpperLeg.L"}, "LeftUpperLeg"},
      {{"LeftLeg", "LowerLeg.L"}, "LeftLowerLeg"}, {{"LeftFoot", "Foot.L"}, "LeftFoot"},
      {{"RightUpLeg", "UpperLeg.R"}, "RightUpperLeg"}, {{"RightLeg", "LowerLeg.R"}, "RightLowerLeg"},
      {{"RightFoot", "Foot.R"}, "RightFoot"}, {{"LowerBack", "Pelvis"}, ""},
      {{"Spine", "Chest"}, "Spine"},       {{"Neck", "Neck"}, "Neck"},
      {{"Head", "Head"}, "Head"}};
  for (const auto& [names, role] : pairs) {
    const int si = s.Find(names.first), ti = t.Find(names.second);
    ASSERT_GE(si, 0) << names.first;
    ASSERT_GE(ti, 0) << names.second;
    p->mapping.pairs.push_back(BonePair{si, ti, role, 1.0, "test"});
  }
}

std::vector<MeasuredPair> Pairs(const Mapping& m) {
  std::vector<MeasuredPair> out;
  for (const BonePair& p : m.pairs) out.push_back(MeasuredPair{p.source, p.target, p.role});
  return out;
}

BoneMeasureInput Input(const Pair& p, const Skeleton& source_skeleton) {
  BoneMeasureInput in;
  in.source = &source_skeleton;
  in.target = &p.robot.skeleton;
  in.source_reference_world = RestWorld(source_skeleton);
  in.target_rest_world = RestWorld(p.robot.skeleton);
  in.pairs = Pairs(p.mapping);
  return in;
}

const BoneMeasureSpec& SpecOf(const std::vector<BoneMeasureSpec>& specs, const Skeleton& t, const char* name) {
  for (const BoneMeasureSpec& s : specs) {
    if (s.target == t.Find(name)) return s;
  }
  static const BoneMeasureSpec none;
  ADD_FAILURE() << "no spec for " << name;
  return none;
}

TEST(BoneMeasure, KindsOnTheRobotLayout) {
  Pair p;
  LoadPair(&p);
  const Skeleton s = BvhSkeleton(p.source);
  const std::vector<BoneMeasureSpec> specs = BuildBoneMeasures(Input(p, s));
  const Skeleton& t = p.robot.skeleton;
  const BoneMeasureSpec& body = SpecOf(specs, t, "Body");
  EXPECT_EQ(body.kind, BoneMeasureKind::kBodyFrame) << body.how;
  // Side +X (right hip to left hip), up toward the neck: both frames are the identity,
  // though Body's children point elsewhere than the source Hips' children.
  EXPECT_QUAT_NEAR(body.target_rest_frame, Quat::Identity(), 1e-12);
  EXPECT_QUAT_NEAR(body.source_reference_frame, Quat::Identity(), 1e-12);
  const BoneMeasureSpec& shin = SpecOf(specs, t, "LowerLeg.L");
  ASSERT_EQ(shin.kind, BoneMeasureKind::kSegment) << shin.how;
  EXPECT_EQ(shin.target_tail.joint, t.Find("Foot.L"));  // the detached foot marks its end
  EXPECT_LT((shin.target_rest_dir - Vec3(0, -1, 0)).norm(), 1e-12);
  const BoneMeasureSpec& head = SpecOf(specs, t, "Head");
  ASSERT_EQ(head.kind, BoneMeasureKind::kSegment) << head.how;
  EXPECT_NE(head.how.find("End Site"), std::string::npos) << head.how;
  const BoneMeasureSpec& foot = SpecOf(specs, t, "Foot.L");
  ASSERT_EQ(foot.kind, BoneMeasureKind::kSegment) << foot.how;
  // (0, -0.1, 0.4) against (0, -0.05, 0.15), both in the y-z plane.
  EXPECT_NEAR(RadToDeg(DirectionAngle(foot.target_rest_dir, foot.source_reference_dir)),
              std::abs(RadToDeg(std::atan2(0.4, -0.1) - std::atan2(0.15, -0.05))), 1e-9);
}

TEST(BoneMeasure, ExactAnglesOfKnownPoses) {
  Pair p;
  LoadPair(&p);
  const Skeleton s = BvhSkeleton(p.source);
  const Skeleton& t = p.robot.skeleton;
  const std::vector<BoneMeasureSpec> specs = BuildBoneMeasures(Input(p, s));
  const std::vector<Transform> source_rest = RestWorld(s);
  std::vector<Transform> target = RestWorld(t);
  // Body turned 30 deg about +Y, nothing else moved: its frame is 30 deg off.
  target[t.Find("Body")].rotation = Quat(Eigen::AngleAxisd(DegToRad(30), Vec3::UnitY()));
  // The left foot node moved so that the shin points 21 deg forward of straight down.
  const Vec3 knee = target[t.Find("LowerLeg.L")].translation;
  target[t.Find("Foot.L")].translation =
      knee + 0.9 * Vec3(0, -std::cos(DegToRad(21)), std::sin(DegToRad(21)));
  std::vector<double> e;
  BoneErrorsDeg(specs, Mat3::Identity(), source_rest, target, &e);
  for (size_t i = 0; i < specs.size(); ++i) {
    const std::string& name = t.names[specs[i].target];
    if (name == "Body") {
      EXPECT_NEAR(e[i], 30.0, 1e-9);
    } else if (name == "LowerLeg.L") {
      EXPECT_NEAR(e[i], 21.0, 1e-9);
    } else if (name == "Pelvis" || name == "UpperLeg.L" || name == "UpperLeg.R" || name == "LowerLeg.R") {
      // The rest of the robot did not move; its proportions differ from the source's, so
      // these are some finite angle.
      EXPECT_TRUE(std::isfinite(e[i])) << name;
    }
  }
}

TEST(BoneMeasure, LeavesAlongTheRigsBoneAxisOnlyWhenItHasOne) {
  // A chain of 4 nodes whose local +Y points at the child, then a leaf with no child.
  Skeleton along_y;
  along_y.end_sites.clear();
  for (int i = 0; i < 5; ++i) {
    Transform local;
    local.translation = i == 0 ? Vec3::Zero() : Vec3(0, 1, 0);
    along_y.Add("n" + std::to_string(i), i - 1, local);
  }
  Skeleton along_x = along_y;  // the same chain along +X, identity rotations: axis +X
  for (int i = 1; i < 5; ++i) along_x.rest_local[i].translation = Vec3(1, 0, 0);
  Skeleton no_axis = along_x;  // each node turned its own way about Z: no common axis
  for (int i = 0; i < 5; ++i) no_axis.rest_local[i].rotation = Quat(Eigen::AngleAxisd(DegToRad(50.0 * i), Vec3::UnitZ()));
  // Keep the positions of along_x: a node's offset is in its parent's turned frame.
  for (int i = 1; i < 5; ++i) {
    no_axis.rest_local[i].translation =
        Quat(Eigen::AngleAxisd(DegToRad(-50.0 * (i - 1) * i / 2.0 + 0.0), Vec3::UnitZ())) * Vec3(1, 0, 0);
  }
  const std::vector<Transform> wy = RestWorld(along_y), wx = RestWorld(along_x), wn = RestWorld(no_axis);
  EXPECT_TRUE(BonesAlongLocalY(along_y, wy));
  EXPECT_FALSE(BonesAlongLocalY(along_x, wx));
  EXPECT_EQ(LocalBoneAxis(along_x, wx), Vec3::UnitX());
  EXPECT_EQ(LocalBoneAxis(no_axis, wn), Vec3::Zero());

  // Source: the same chain along +Y with an End Site on the leaf.
  Skeleton source = along_y;
  source.end_sites.assign(5, {});
  source.end_sites[4] = {Vec3(0, 1, 0)};
  BoneMeasureInput in;
  in.source = &source;
  in.target = &along_y;
  in.source_reference_world = RestWorld(source);
  in.target_rest_world = wy;
  for (int i = 0; i < 5; ++i) in.pairs.push_back(MeasuredPair{i, i, ""});
  const std::vector<BoneMeasureSpec> specs = BuildBoneMeasures(in);
  // A leaf whose only tail is the axis convention is not aimed (an IK foot's +Y lies along
  // the floor while the source foot points down to the toes): it keeps its rest relation
  // to its parent, and is listed as not measured with that reason, never as 0.
  ASSERT_EQ(specs[4].kind, BoneMeasureKind::kNotMeasured) << specs[4].how;
  EXPECT_NE(specs[4].how.find("not aimed"), std::string::npos) << specs[4].how;
  ASSERT_EQ(specs[3].kind, BoneMeasureKind::kSegment) << specs[3].how;  // it has a child: measured
  std::vector<Transform> posed = wy;
  posed[4].rotation = Quat(Eigen::AngleAxisd(DegToRad(40), Vec3::UnitX()));
  std::vector<double> e;
  BoneErrorsDeg(specs, Mat3::Identity(), in.source_reference_world, posed, &e);
  EXPECT_TRUE(std::isnan(e[4]));
  EXPECT_NEAR(e[2], 0.0, 1e-9);

  // Without a common bone axis the leaf has no tail: listed as not measured, never 0.
  Skeleton source_x = along_x;
  source_x.end_sites.assign(5, {});
  source_x.end_sites[4] = {Vec3(1, 0, 0)};
  in.source = &source_x;
  in.target = &no_axis;
  in.source_reference_world = RestWorld(source_x);
  in.target_rest_world = wn;
  const std::vector<BoneMeasureSpec> specs_x = BuildBoneMeasures(in);
  EXPECT_EQ(specs_x[4].kind, BoneMeasureKind::kNotMeasured);
  EXPECT_NE(specs_x[4].how.find("bone axis"), std::string::npos) << specs_x[4].how;
  BoneErrorsDeg(specs_x, Mat3::Identity(), in.source_reference_world, wn, &e);
  EXPECT_TRUE(std::isnan(e[4]));
}

// The fit on the robot layout: the source's zero pose leaves Body at its rest rotation
// (a least-squares fit of Body's children turned it over: hips above the body), and every
// measured bone is exact at both frames, including the shin whose end is the IK foot.
TEST(BoneMeasureFit, RobotLayoutIsExactAndUpright) {
  Pair p;
  LoadPair(&p);
  Cfg cfg;
  SolveReport report;
  ASSERT_TRUE(SolveCfg(p.source, p.robot, p.mapping, SolveOptions{}, &cfg, &report).ok());
  const Skeleton& t = p.robot.skeleton;
  std::vector<Transform> local, world;
  ApplyFrame(p.source, p.robot, cfg, ApplyOptions{}, 0, &local);
  LocalToWorld(t, local, &world);
  const int body = t.Find("Body");
  EXPECT_LT(RadToDeg(AngleBetween(world[body].rotation, RestWorld(t)[body].rotation)), 1e-6);
  BoneMeasureStats stats;
  ASSERT_TRUE(MeasureRetarget(p.source, p.robot, cfg, ApplyOptions{}, Pairs(p.mapping), -1, 1, &stats).ok());
  EXPECT_EQ(stats.frames, 2);
  for (size_t i = 0; i < stats.specs.size(); ++i) {
    EXPECT_NE(stats.specs[i].kind, BoneMeasureKind::kNotMeasured) << t.names[stats.specs[i].target];
    EXPECT_LT(stats.bones[i].max_deg, 1e-6) << t.names[stats.specs[i].target] << " " << stats.specs[i].how;
  }
  EXPECT_LT(stats.hips_change_max_deg, 1e-6);
  // Frame 1 bends the left knee 40 deg: the IK foot is at the shin's end and has turned
  // with it since frame 0 (composed apply, cfg/apply.h).
  const std::vector<Transform> world0 = world;
  ApplyFrame(p.source, p.robot, cfg, ApplyOptions{}, 1, &local);
  LocalToWorld(t, local, &world);
  const std::vector<Transform> rest = RestWorld(t);
  const int shin = t.Find("LowerLeg.L"), foot = t.Find("Foot.L");
  const Vec3 in_shin = rest[shin].Inverse().Apply(rest[foot].translation);
  EXPECT_LT((world[foot].translation - world[shin].Apply(in_shin)).norm(), 1e-9);
  const Quat expected_turn = Quat(Eigen::AngleAxisd(DegToRad(30), Vec3::UnitY())) *
                             Quat(Eigen::AngleAxisd(DegToRad(40), Vec3::UnitX()));
  EXPECT_QUAT_NEAR(world[foot].rotation * world0[foot].rotation.conjugate(), expected_turn, 1e-9);
}

// A chain whose middle joint is mapped on neither side: the source's Neck is bent 30 deg
// about X in every frame (its zero pose is straight), the target is the same skeleton at
// rest. Composed apply gives the Neck's turn to the Head, so Spine -> Head can only follow
// the source's if the Spine is aimed at where the Head is in the clip, not in the zero pose
// (MHX's skipped spine03 onto CesiumMan: 6.4 deg in three.js while bvhfit said 0.00, having
// judged Spine -> Neck on the source against Spine -> Head on the target).
constexpr const char* kBentNeck = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 1 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 0.2 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Neck
    {
      OFFSET 0 0.4 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT Head
      {
        OFFSET 0 0.4 0
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {
          OFFSET 0 0.2 0
        }
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.033333
0 1 0 0 0 0  0 0 0  0 30 0  0 0 0
0 1 0 0 0 10  0 0 5  0 30 0  0 0 0
0 1 0.1 0 0 -10  0 5 0  0 30 0  0 -20 0
)";

struct BentNeck {
  RawBvh source;
  Rig target;
  Mapping mapping;  // Hips, Spine, Head; Neck unmapped on both sides
};

void LoadBentNeck(BentNeck* p) {
  ASSERT_TRUE(ParseBvh(kBentNeck, "bent.bvh", BvhReadOptions{}, &p->source).ok());
  p->target = RigFromBvh(p->source, "bent.bvh");
  const Skeleton s = BvhSkeleton(p->source);
  for (const auto& [name, role] : std::vector<std::pair<const char*, const char*>>{
           {"Hips", "Hips"}, {"Spine", "Spine"}, {"Head", "Head"}}) {
    p->mapping.pairs.push_back(BonePair{s.Find(name), p->target.skeleton.Find(name), role, 1.0, "test"});
  }
}

TEST(BoneMeasure, SegmentThroughAnUnmappedJointEndsAtTheSameMappedJointOnBothSides) {
  BentNeck p;
  LoadBentNeck(&p);
  const Skeleton s = BvhSkeleton(p.source);
  BoneMeasureInput in;
  in.source = &s;
  in.target = &p.target.skeleton;
  in.source_reference_world = RestWorld(s);
  in.target_rest_world = RestWorld(p.target.skeleton);
  in.pairs = Pairs(p.mapping);
  in.source_turns = SourceJointsThatTurn(p.source);
  const std::vector<BoneMeasureSpec> specs = BuildBoneMeasures(in);
  const BoneMeasureSpec& spine = SpecOf(specs, p.target.skeleton, "Spine");
  ASSERT_EQ(spine.kind, BoneMeasureKind::kSegment) << spine.how;
  EXPECT_EQ(spine.source_tail.joint, s.Find("Head")) << spine.how;
  EXPECT_LT(spine.source_tail.local.norm(), 1e-12);
  EXPECT_EQ(spine.target_tail.joint, p.target.skeleton.Find("Head")) << spine.how;
  EXPECT_TRUE(spine.source_tail_through_unmapped);
  // Hips -> Spine has nothing between: no clip mean needed.
  EXPECT_FALSE(SpecOf(specs, p.target.skeleton, "Hips").source_tail_through_unmapped);
}

TEST(BoneMeasureFit, SegmentThroughABentUnmappedJointFollowsTheClip) {
  BentNeck p;
  LoadBentNeck(&p);
  Cfg cfg;
  SolveReport report;
  ASSERT_TRUE(SolveCfg(p.source, p.target, p.mapping, SolveOptions{}, &cfg, &report).ok());
  const Skeleton s = BvhSkeleton(p.source);
  const Skeleton& t = p.target.skeleton;
  const int ss = s.Find("Spine"), sh = s.Find("Head"), ts = t.Find("Spine"), th = t.Find("Head");
  BoneMeasureStats stats;
  ASSERT_TRUE(MeasureRetarget(p.source, p.target, cfg, ApplyOptions{}, Pairs(p.mapping), -1, 1, &stats).ok());
  const BoneMeasureSpec& spine = SpecOf(stats.specs, t, "Spine");
  const size_t spine_index = static_cast<size_t>(&spine - stats.specs.data());
  double worst_deg = 0.0;
  for (std::int64_t f = 0; f < p.source.num_frames; ++f) {
    std::vector<Transform> source_world, local, target_world;
    BvhFrameWorld(p.source, f, &source_world);
    ApplyFrame(p.source, p.target, cfg, ApplyOptions{}, f, &local);
    LocalToWorld(t, local, &target_world);
    // Worked out by hand, independent of the measure: the Neck's 30 deg bend is the same in
    // every frame, so the fitted Spine points at the Head exactly in each.
    const double deg = RadToDeg(DirectionAngle(target_world[th].translation - target_world[ts].translation,
                                               source_world[sh].translation - source_world[ss].translation));
    EXPECT_LT(deg, 1e-6) << "frame " << f;
    worst_deg = std::max(worst_deg, deg);
  }
  // The measure says what a viewer sees.
  EXPECT_NEAR(stats.bones[spine_index].max_deg, worst_deg, 1e-6) << spine.how;
}

}  // namespace
}  // namespace bvhfit
