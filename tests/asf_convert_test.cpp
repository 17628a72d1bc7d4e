// ASF/AMC -> BVH. Expected values are worked out by hand (comments), and a round trip
// compares the BVH's world joint positions with a forward kinematics written here from the
// Acclaim spec, independent of src/asf.cpp (own matrices, own composition).
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "src/asf.h"
#include "src/bvh.h"
#include "tests/dsq_reader.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using bvhfit::testing::FileExists;
using bvhfit::testing::ReadFile;
using bvhfit::testing::RunCli;
using bvhfit::testing::TempDir;
using bvhfit::testing::WriteFile;

constexpr char kHandAsf[] = R"(# A hand-checked skeleton: a spine with a head, and one leg.
:version 1.10
:name hand
:units
  mass 1.0
  length 1.0
  angle deg
:documentation
  Two bones up, one bone out.
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name spine
    direction 0 1 0
    length 2
    axis 0 0 0 XYZ
    dof rx ry rz
    limits (-180.0 180.0)
           (-90.0 90.0)
           (-180.0 180.0)
  end
  begin
    id 2
    name head
    direction 0 2 0
    length 1
    axis 0 0 90 XYZ
    dof rx
    limits (-inf inf)
  end
  begin
    id 3
    name lleg
    direction 1 0 0
    length 3
    axis 0 0 0 XYZ
    dof rz
  end
:hierarchy
  begin
    root spine lleg
    spine head
  end
)";

constexpr char kHandAmc[] = R"(#!OML:ASF hand.asf
:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 10 20 30
spine 5 -10 15
head 30
lleg 45
2
root 0 0 0 0 0 0
spine 0 0 0
head -60
lleg 90
3
root 0 0 0 0 0 0
spine 0 0 0
head 0
lleg 190
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(AsfParse, FieldsOfTheHandSkeleton) {
  AsfSkeleton s;
  const Status status = ParseAsf(kHandAsf, "hand.asf", &s);
  ASSERT_TRUE(status.ok()) << status.message();
  EXPECT_EQ(s.version, "1.10");
  EXPECT_EQ(s.name, "hand");
  EXPECT_EQ(s.documentation, "Two bones up, one bone out.");
  EXPECT_TRUE(s.angles_in_degrees);
  EXPECT_EQ(s.length_unit, 1.0);
  ASSERT_EQ(s.root_order.size(), 6u);
  EXPECT_EQ(s.root_order[3], AsfDof::kRx);
  ASSERT_EQ(s.bones.size(), 3u);
  // Depth-first along :hierarchy: spine, its child head, then lleg.
  EXPECT_EQ(s.bones[0].name, "spine");
  EXPECT_EQ(s.bones[1].name, "head");
  EXPECT_EQ(s.bones[2].name, "lleg");
  EXPECT_EQ(s.bones[0].parent, kNoParent);
  EXPECT_EQ(s.bones[1].parent, 0);
  EXPECT_EQ(s.bones[2].parent, kNoParent);
  // head's direction (0,2,0) is normalised; its axis is 90 degrees = pi/2 about z.
  EXPECT_NEAR((s.bones[1].direction - Vec3(0, 1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(s.bones[1].axis_rad.z(), kPi / 2, 1e-15);
  EXPECT_EQ(s.bones[1].id, 2);
  // Limits in radians: spine ry (-90, 90) degrees = (-pi/2, pi/2); head (-inf, inf).
  ASSERT_EQ(s.bones[0].limits.size(), 3u);
  EXPECT_NEAR(s.bones[0].limits[1][0], -kPi / 2, 1e-15);
  EXPECT_NEAR(s.bones[0].limits[1][1], kPi / 2, 1e-15);
  ASSERT_EQ(s.bones[1].limits.size(), 1u);
  EXPECT_TRUE(std::isinf(s.bones[1].limits[0][0]) && s.bones[1].limits[0][0] < 0);
  EXPECT_TRUE(s.bones[2].limits.empty());
}

TEST(AsfConvert, HandSkeletonGivesTheHandWorkedBvh) {
  AsfSkeleton s;
  ASSERT_TRUE(ParseAsf(kHandAsf, "hand.asf", &s).ok());
  AmcMotion m;
  const Status read = ParseAmc(kHandAmc, "hand.amc", s, &m);
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(m.num_frames, 3);
  EXPECT_EQ(m.first_frame_number, 1);
  RawBvh bvh;
  AsfToBvhOptions options;
  options.frame_time_s = 1.0 / 120.0;
  ASSERT_TRUE(AsfAmcToBvh(s, m, options, &bvh).ok());

  // Joints at bone starts, depth-first: root, spine, head, lleg.
  ASSERT_EQ(bvh.num_joints(), 4);
  EXPECT_EQ(bvh.joints[0].name, "root");
  EXPECT_EQ(bvh.joints[1].name, "spine");
  EXPECT_EQ(bvh.joints[2].name, "head");
  EXPECT_EQ(bvh.joints[3].name, "lleg");
  EXPECT_EQ(bvh.joints[1].parent, 0);
  EXPECT_EQ(bvh.joints[2].parent, 1);
  EXPECT_EQ(bvh.joints[3].parent, 0);
  // OFFSET = the parent bone's direction * length: head sits at spine's end (0,1,0)*2;
  // spine and lleg hang from the root, which has no length.
  EXPECT_EQ(bvh.joints[0].offset, Vec3(0, 0, 0));
  EXPECT_EQ(bvh.joints[1].offset, Vec3(0, 0, 0));
  EXPECT_EQ(bvh.joints[2].offset, Vec3(0, 2, 0));
  EXPECT_EQ(bvh.joints[3].offset, Vec3(0, 0, 0));
  // Leaves end at their own direction * length: head (0,1,0)*1, lleg (1,0,0)*3.
  EXPECT_TRUE(bvh.joints[1].end_sites.empty());
  ASSERT_EQ(bvh.joints[2].end_sites.size(), 1u);
  EXPECT_EQ(bvh.joints[2].end_sites[0], Vec3(0, 1, 0));
  ASSERT_EQ(bvh.joints[3].end_sites.size(), 1u);
  EXPECT_EQ(bvh.joints[3].end_sites[0], Vec3(3, 0, 0));
  // Root: 3 positions + Z Y X rotations; others Z Y X. 6 + 3 + 3 + 3 = 15 columns.
  ASSERT_EQ(bvh.joints[0].channels.size(), 6u);
  EXPECT_EQ(bvh.joints[0].channels[3], BvhChannel::kZrotation);
  EXPECT_EQ(bvh.joints[0].channels[5], BvhChannel::kXrotation);
  EXPECT_EQ(bvh.joints[2].channels.size(), 3u);
  EXPECT_EQ(bvh.num_columns, 15);
  EXPECT_EQ(bvh.num_frames, 3);
  EXPECT_DOUBLE_EQ(bvh.frame_time_s, 1.0 / 120.0);

  // Frame 1, by hand:
  //  root: position (1,2,3); rotations about fixed X then Y then Z = Rz(30) Ry(20) Rx(10),
  //        which is BVH "Z Y X" = (30, 20, 10).
  //  spine: C = I, M = Rz(15) Ry(-10) Rx(5) -> (15, -10, 5).
  //  head: C = Rz(90) maps x to y, so C Rx(30) C^-1 is 30 degrees about y -> (0, 30, 0).
  //  lleg: Rz(45) -> (45, 0, 0).
  const std::vector<std::vector<double>> expected = {
      {1, 2, 3, 30, 20, 10, 15, -10, 5, 0, 30, 0, 45, 0, 0},
      // Frame 2: everything zero but head Rx(-60) -> about y by -60, lleg Rz(90).
      {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -60, 0, 90, 0, 0},
      // Frame 3: lleg Rz(190). The principal angle is -170, but 190 is nearer the previous 90.
      {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 190, 0, 0},
  };
  for (int f = 0; f < 3; ++f) {
    for (int c = 0; c < 15; ++c) {
      EXPECT_NEAR(bvh.Row(f)[c], expected[f][c], 1e-9) << "frame " << f << " column " << c;
    }
  }
}

TEST(AsfConvert, CmuUnitsAndRadians) {
  // CMU's length 0.45: metres per unit = 0.0254 / 0.45 = 0.056444...
  const std::string asf = Replace(kHandAsf, "length 1.0", "length 0.45");
  AsfSkeleton s;
  ASSERT_TRUE(ParseAsf(asf, "cmu.asf", &s).ok());
  EXPECT_NEAR(CmuMetresPerAsfUnit(s), 0.0254 / 0.45, 1e-15);
  // An AMC in radians: pi/2 on lleg's rz is 90 degrees in the BVH.
  const std::string amc = ":RADIANS\n1\nroot 0 0 0 0 0 0\nspine 0 0 0\nhead 0\nlleg 1.5707963267948966\n";
  AmcMotion m;
  ASSERT_TRUE(ParseAmc(amc, "r.amc", s, &m).ok());
  RawBvh bvh;
  AsfToBvhOptions options;
  options.length_scale = CmuMetresPerAsfUnit(s);
  ASSERT_TRUE(AsfAmcToBvh(s, m, options, &bvh).ok());
  EXPECT_NEAR(bvh.Row(0)[12], 90.0, 1e-9);
  // head's OFFSET: spine length 2 units * 0.056444 m.
  EXPECT_NEAR(bvh.joints[2].offset.y(), 2 * 0.0254 / 0.45, 1e-12);
}

// ---------------------------------------------------------------------------------------
// Independent forward kinematics from the Acclaim spec.

Mat3 ElemX(double deg) {
  const double c = std::cos(deg * kPi / 180), s = std::sin(deg * kPi / 180);
  Mat3 m;
  m << 1, 0, 0, 0, c, -s, 0, s, c;
  return m;
}
Mat3 ElemY(double deg) {
  const double c = std::cos(deg * kPi / 180), s = std::sin(deg * kPi / 180);
  Mat3 m;
  m << c, 0, s, 0, 1, 0, -s, 0, c;
  return m;
}
Mat3 ElemZ(double deg) {
  const double c = std::cos(deg * kPi / 180), s = std::sin(deg * kPi / 180);
  Mat3 m;
  m << c, -s, 0, s, c, 0, 0, 0, 1;
  return m;
}
Mat3 Elem(char axis, double deg) { return axis == 'x' ? ElemX(deg) : axis == 'y' ? ElemY(deg) : ElemZ(deg); }

struct TestBone {
  std::string name;
  int parent;  // -1: the root
  Vec3 direction;
  double length;
  Vec3 axis_deg;
  std::string axis_order;
  std::vector<std::string> dofs;  // "rx", "tz", ...
};

struct TestFigure {
  Vec3 root_position;
  Vec3 root_orientation_deg;
  std::string root_axis;
  std::vector<std::string> root_order;  // "TX", "RZ", ...
  std::vector<TestBone> bones;          // parents before children
};

// Fixed axes applied in the written order: "ZYX" -> first Z, then Y, then X = X * Y * Z.
Mat3 FixedAxes(const Vec3& deg, const std::string& order) {
  Mat3 m = Mat3::Identity();
  for (char c : order) {
    const char a = static_cast<char>(std::tolower(c));
    m = Elem(a, deg[a - 'x']) * m;
  }
  return m;
}

std::string ToAsf(const TestFigure& fig) {
  std::string out = ":version 1.10\n:name fk\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n:root\n  order";
  for (const auto& o : fig.root_order) out += " " + o;
  out += fmt::format("\n  axis {}\n  position {} {} {}\n  orientation {} {} {}\n:bonedata\n", fig.root_axis,
                     fig.root_position.x(), fig.root_position.y(), fig.root_position.z(), fig.root_orientation_deg.x(),
                     fig.root_orientation_deg.y(), fig.root_orientation_deg.z());
  for (std::size_t i = 0; i < fig.bones.size(); ++i) {
    const TestBone& b = fig.bones[i];
    out += fmt::format("  begin\n    id {}\n    name {}\n    direction {:.17g} {:.17g} {:.17g}\n    length {}\n"
                       "    axis {} {} {} {}\n",
                       i + 1, b.name, b.direction.x(), b.direction.y(), b.direction.z(), b.length, b.axis_deg.x(),
                       b.axis_deg.y(), b.axis_deg.z(), b.axis_order);
    if (!b.dofs.empty()) {
      out += "    dof";
      for (const auto& d : b.dofs) out += " " + d;
      out += "\n    limits";
      for (std::size_t k = 0; k < b.dofs.size(); ++k) out += (k ? "           " : " ") + std::string("(-180 180)\n");
    }
    out += "  end\n";
  }
  out += ":hierarchy\n  begin\n";
  for (int p = -1; p < static_cast<int>(fig.bones.size()); ++p) {
    std::string line;
    for (const TestBone& b : fig.bones)
      if (b.parent == p) line += " " + b.name;
    if (!line.empty()) out += "    " + (p < 0 ? std::string("root") : fig.bones[p].name) + line + "\n";
  }
  out += "  end\n";
  return out;
}

struct TestFrame {
  std::vector<double> root;                // in root_order
  std::vector<std::vector<double>> bones;  // in each bone's dof order
};

std::string ToAmc(const TestFigure& fig, const std::vector<TestFrame>& frames) {
  std::string out = "# generated\n:FULLY-SPECIFIED\n:DEGREES\n";
  for (std::size_t f = 0; f < frames.size(); ++f) {
    out += fmt::format("{}\nroot", f + 1);
    for (double v : frames[f].root) out += fmt::format(" {:.17g}", v);
    out += "\n";
    for (std::size_t i = 0; i < fig.bones.size(); ++i) {
      if (fig.bones[i].dofs.empty()) continue;
      out += fig.bones[i].name;
      for (double v : frames[f].bones[i]) out += fmt::format(" {:.17g}", v);
      out += "\n";
    }
  }
  return out;
}

// Start and end point of every bone (index 0 = the root's position, then bone i at 1 + i),
// from the spec: R_b = R_parent * C M C^-1, start = parent end + R_parent * C * t,
// end = start + R_b * direction * length.
void AcclaimForwardKinematics(const TestFigure& fig, const TestFrame& frame, std::vector<Vec3>* starts,
                              std::vector<Vec3>* ends) {
  const Mat3 o = FixedAxes(fig.root_orientation_deg, fig.root_axis);
  Mat3 m_root = Mat3::Identity();
  Vec3 t_root = Vec3::Zero();
  for (std::size_t k = 0; k < fig.root_order.size(); ++k) {
    const char kind = static_cast<char>(std::tolower(fig.root_order[k][0]));
    const char axis = static_cast<char>(std::tolower(fig.root_order[k][1]));
    if (kind == 'r') m_root = Elem(axis, frame.root[k]) * m_root;
    else t_root[axis - 'x'] = frame.root[k];
  }
  std::vector<Mat3> world(fig.bones.size() + 1);
  starts->assign(fig.bones.size() + 1, Vec3::Zero());
  ends->assign(fig.bones.size() + 1, Vec3::Zero());
  world[0] = o * m_root;
  (*starts)[0] = (*ends)[0] = fig.root_position + o * t_root;
  for (std::size_t i = 0; i < fig.bones.size(); ++i) {
    const TestBone& b = fig.bones[i];
    const Mat3 c = FixedAxes(b.axis_deg, b.axis_order);
    Mat3 m = Mat3::Identity();
    Vec3 t = Vec3::Zero();
    for (std::size_t k = 0; k < b.dofs.size(); ++k) {
      const char axis = b.dofs[k][1];
      if (b.dofs[k][0] == 'r') m = Elem(axis, frame.bones[i][k]) * m;
      else t[axis - 'x'] = frame.bones[i][k];
    }
    const int p = b.parent + 1;
    world[i + 1] = world[p] * c * m * c.transpose();
    (*starts)[i + 1] = (*ends)[p] + world[p] * c * t;
    (*ends)[i + 1] = (*starts)[i + 1] + world[i + 1] * b.direction.normalized() * b.length;
  }
}

TestFigure RandomFigure(std::mt19937* rng) {
  std::uniform_real_distribution<double> angle(-60, 60), unit(-1, 1), len(0.5, 4);
  const char* orders[] = {"XYZ", "ZYX", "YZX", "XZY", "YXZ", "ZXY"};
  std::uniform_int_distribution<int> pick(0, 5);
  TestFigure fig;
  fig.root_position = Vec3(1.5, -2.0, 0.25);
  fig.root_orientation_deg = Vec3(10, -20, 30);
  fig.root_axis = "ZYX";
  fig.root_order = {"TX", "TY", "TZ", "RZ", "RX", "RY"};
  const std::vector<std::vector<std::string>> dof_sets = {
      {"rx", "ry", "rz"}, {"rz", "rx", "ry"}, {"ry"}, {"rx", "rz"}, {}, {"tx", "ty", "tz", "rx", "ry", "rz"}};
  for (int i = 0; i < 9; ++i) {
    TestBone b;
    b.name = "bone" + std::to_string(i);
    b.parent = i == 0 ? -1 : (i < 3 ? -1 : static_cast<int>(std::uniform_int_distribution<int>(0, i - 1)(*rng)));
    b.direction = Vec3(unit(*rng), unit(*rng), unit(*rng)).normalized();
    b.length = len(*rng);
    b.axis_deg = Vec3(angle(*rng), angle(*rng), angle(*rng));
    b.axis_order = orders[pick(*rng)];
    b.dofs = dof_sets[i % dof_sets.size()];
    fig.bones.push_back(b);
  }
  return fig;
}

std::vector<TestFrame> RandomFrames(const TestFigure& fig, int n, std::mt19937* rng) {
  // Wide angles so Euler extraction meets gimbal-adjacent and wrapped cases.
  std::uniform_real_distribution<double> angle(-170, 170), move(-5, 5);
  std::vector<TestFrame> frames(n);
  for (TestFrame& f : frames) {
    for (const auto& o : fig.root_order) f.root.push_back(o[0] == 'T' ? move(*rng) : angle(*rng));
    for (const TestBone& b : fig.bones) {
      std::vector<double> v;
      for (const auto& d : b.dofs) v.push_back(d[0] == 't' ? move(*rng) : angle(*rng));
      f.bones.push_back(v);
    }
  }
  return frames;
}

// The BVH's world points against the spec's, matched by bone name (the converter orders
// joints depth-first, the figure lists them as generated): every joint is its bone's start,
// every End Site its leaf bone's end.
void ExpectBvhMatchesAcclaim(const RawBvh& bvh, const TestFigure& fig, const std::vector<TestFrame>& frames,
                             double scale, double tol) {
  ASSERT_EQ(bvh.num_frames, static_cast<std::int64_t>(frames.size()));
  ASSERT_EQ(bvh.num_joints(), static_cast<int>(fig.bones.size()) + 1);
  std::vector<int> figure_index(bvh.num_joints(), -1);  // 0 = root, 1 + i = bone i
  for (int j = 0; j < bvh.num_joints(); ++j) {
    if (bvh.joints[j].name == "root") figure_index[j] = 0;
    for (std::size_t i = 0; i < fig.bones.size(); ++i)
      if (fig.bones[i].name == bvh.joints[j].name) figure_index[j] = static_cast<int>(i) + 1;
    ASSERT_GE(figure_index[j], 0) << bvh.joints[j].name;
  }
  for (std::size_t f = 0; f < frames.size(); ++f) {
    std::vector<Vec3> starts, ends;
    AcclaimForwardKinematics(fig, frames[f], &starts, &ends);
    std::vector<Transform> world;
    BvhFrameWorld(bvh, static_cast<std::int64_t>(f), &world);
    for (int j = 0; j < bvh.num_joints(); ++j) {
      const int i = figure_index[j];
      EXPECT_LT((world[j].translation - starts[i] * scale).norm(), tol) << "frame " << f << " " << bvh.joints[j].name;
      bool leaf = i > 0;
      for (const TestBone& b : fig.bones) leaf = leaf && b.parent != i - 1;
      ASSERT_EQ(bvh.joints[j].end_sites.size(), leaf ? 1u : 0u) << bvh.joints[j].name;
      if (leaf) {
        EXPECT_LT((world[j].Apply(bvh.joints[j].end_sites[0]) - ends[i] * scale).norm(), tol)
            << "frame " << f << " end of " << bvh.joints[j].name;
      }
    }
  }
}

TEST(AsfConvert, RoundTripMatchesAcclaimForwardKinematicsOnEveryFrame) {
  std::mt19937 rng(2024);
  for (int trial = 0; trial < 4; ++trial) {
    const TestFigure fig = RandomFigure(&rng);
    const std::vector<TestFrame> frames = RandomFrames(fig, 40, &rng);
    AsfSkeleton s;
    const Status ps = ParseAsf(ToAsf(fig), "fk.asf", &s);
    ASSERT_TRUE(ps.ok()) << ps.message();
    AmcMotion m;
    const Status pm = ParseAmc(ToAmc(fig, frames), "fk.amc", s, &m);
    ASSERT_TRUE(pm.ok()) << pm.message();
    RawBvh bvh;
    ASSERT_TRUE(AsfAmcToBvh(s, m, AsfToBvhOptions{}, &bvh).ok());
    ExpectBvhMatchesAcclaim(bvh, fig, frames, 1.0, 1e-9);

    // Through BVH text and back (the file a user gets), with CMU's metres.
    AsfToBvhOptions metres;
    metres.length_scale = CmuMetresPerAsfUnit(s);
    ASSERT_TRUE(AsfAmcToBvh(s, m, metres, &bvh).ok());
    BvhWriteOptions w;
    w.decimals = -1;  // shortest exact text
    const std::string text = WriteBvhToString(bvh, w);
    RawBvh reread;
    BvhReadOptions r;
    r.position_mode = PositionMode::kAdd;  // bone translation dofs are written as deltas
    const Status rs = ParseBvh(text, "fk.bvh", r, &reread);
    ASSERT_TRUE(rs.ok()) << rs.message();
    ExpectBvhMatchesAcclaim(reread, fig, frames, 0.0254 / 0.45, 1e-9);
  }
}

TEST(AsfConvert, EulerAnglesStayContinuous) {
  // A bone spinning about its (tilted) axis frame in 7-degree steps: the BVH angles must
  // never jump by more than the motion itself (no 360 wraps).
  TestFigure fig;
  fig.root_position = Vec3::Zero();
  fig.root_orientation_deg = Vec3::Zero();
  fig.root_axis = "XYZ";
  fig.root_order = {"RX", "RY", "RZ"};
  fig.bones.push_back(TestBone{"arm", -1, Vec3(1, 0, 0), 2.0, Vec3(0, 0, 35), "XYZ", {"rx", "ry", "rz"}});
  std::vector<TestFrame> frames;
  for (int f = 0; f < 150; ++f) {
    frames.push_back(TestFrame{{0, 0, 0}, {{7.0 * f, 20.0, 3.0 * f}}});
  }
  AsfSkeleton s;
  ASSERT_TRUE(ParseAsf(ToAsf(fig), "spin.asf", &s).ok());
  AmcMotion m;
  ASSERT_TRUE(ParseAmc(ToAmc(fig, frames), "spin.amc", s, &m).ok());
  RawBvh bvh;
  ASSERT_TRUE(AsfAmcToBvh(s, m, AsfToBvhOptions{}, &bvh).ok());
  ExpectBvhMatchesAcclaim(bvh, fig, frames, 1.0, 1e-9);
  const int c = bvh.joints[1].first_column;
  for (std::int64_t f = 1; f < bvh.num_frames; ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(std::abs(bvh.Row(f)[c + k] - bvh.Row(f - 1)[c + k]), 30.0) << "frame " << f << " channel " << k;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Bad input: located errors.

std::string ErrorOf(const std::string& asf, const std::string& amc = "") {
  AsfSkeleton s;
  Status st = ParseAsf(asf, "bad.asf", &s);
  if (!st.ok() || amc.empty()) return st.ok() ? "" : st.message();
  AmcMotion m;
  st = ParseAmc(amc, "bad.amc", s, &m);
  return st.ok() ? "" : st.message();
}


TEST(AsfBadInput, ErrorsNameFileLineAndColumn) {
  // Line numbers counted in kHandAsf: line 19 is "    direction 0 1 0" of spine.
  EXPECT_EQ(ErrorOf(Replace(kHandAsf, "direction 0 1 0", "direction 0 one 0")),
            "bad.asf:19:17: expected a number, found 'one'");
  // Line 42 is "    dof rz" of lleg.
  EXPECT_EQ(ErrorOf(Replace(kHandAsf, "dof rz", "dof rq")),
            "bad.asf:42:9: expected tx, ty, tz, rx, ry, rz or l, found 'rq'");
  // Line 47 "    spine head": an unknown child.
  EXPECT_EQ(ErrorOf(Replace(kHandAsf, "spine head", "spine neck")),
            "bad.asf:47:11: expected a bone from :bonedata, found 'neck'");
  EXPECT_NE(ErrorOf(Replace(kHandAsf, "    root spine lleg", "    root spine")).find("bad.asf:36:"),
            std::string::npos);  // lleg (begun on line 36) is not reachable
  EXPECT_NE(ErrorOf(Replace(kHandAsf, ":hierarchy", ":hierarchyy")).find("bad.asf:44:1: expected a section keyword"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kHandAsf, "    dof rx ry rz\n", "    dof rx ry\n")).find("expected 2 limits"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kHandAsf, "dof rz", "dof rz l")).find("bad.asf:42:12: dof 'l'"), std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kHandAsf, "  end\n:hierarchy", ":hierarchy")).find("expected 'end'"), std::string::npos);
}

TEST(AsfBadInput, AmcErrors) {
  // Line 6 of kHandAmc is "spine 5 -10 15".
  EXPECT_EQ(ErrorOf(kHandAsf, Replace(kHandAmc, "spine 5 -10 15", "spine 5 -10")),
            "bad.amc:6:12: expected 3 values for 'spine' (its dofs), found 2");
  EXPECT_EQ(ErrorOf(kHandAsf, Replace(kHandAmc, "spine 5 -10 15", "spine 5 x 15")),
            "bad.amc:6:9: expected a number, found 'x'");
  EXPECT_EQ(ErrorOf(kHandAsf, Replace(kHandAmc, "head 30", "neck 30")),
            "bad.amc:7:1: expected a bone of bad.asf or 'root', found 'neck'");
  EXPECT_EQ(ErrorOf(kHandAsf, Replace(kHandAmc, "\n2\n", "\n5\n")), "bad.amc:9:1: expected frame number 2, found 5");
  // :FULLY-SPECIFIED and frame 3 lacks lleg.
  EXPECT_EQ(ErrorOf(kHandAsf, Replace(kHandAmc, "lleg 190\n", "")),
            "bad.amc:14:1: frame 3 (:FULLY-SPECIFIED) has no line for 'lleg'");
  EXPECT_EQ(ErrorOf(kHandAsf, "root 1 2 3 4 5 6\n"), "bad.amc:1:1: expected a frame number before bone data, found 'root'");
  EXPECT_NE(ErrorOf(kHandAsf, ":FULLY-SPECIFIED\n").find("expected at least one frame"), std::string::npos);
}

TEST(AsfBadInput, MutatedFilesGiveLocatedErrorsOrValidMotion) {
  // Thousands of random edits (byte flips, deletions, truncations, duplicated lines): every
  // outcome is either a valid motion or an error that names the file; never a crash.
  std::mt19937 rng(77);
  const std::string asf0 = kHandAsf, amc0 = kHandAmc;
  const std::string alphabet = " \n\t():#-.0123456789eEinfrxyzTXbeginendrootl";
  auto mutate = [&](std::string text) {
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits && !text.empty(); ++e) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 4) {
        case 0: text[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: text.erase(at, 1 + rng() % 8); break;
        case 2: text.resize(at); break;
        default: {
          const std::size_t end = text.find('\n', at);
          if (end != std::string::npos) text.insert(end + 1, text.substr(at, end + 1 - at));
        }
      }
    }
    return text;
  };
  int ok = 0, failed = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const bool asf_side = trial % 2 == 0;
    const std::string asf = asf_side ? mutate(asf0) : asf0;
    const std::string amc = asf_side ? amc0 : mutate(amc0);
    AsfSkeleton s;
    Status st = ParseAsf(asf, "m.asf", &s);
    AmcMotion m;
    if (st.ok()) st = ParseAmc(amc, "m.amc", s, &m);
    RawBvh bvh;
    if (st.ok()) st = AsfAmcToBvh(s, m, AsfToBvhOptions{}, &bvh);
    if (st.ok()) {
      ++ok;
      ASSERT_EQ(bvh.values.size(), static_cast<std::size_t>(bvh.num_frames * bvh.num_columns));
      for (double v : bvh.values) ASSERT_TRUE(std::isfinite(v));
    } else {
      ++failed;
      const std::string& msg = st.message();
      ASSERT_TRUE(msg.rfind("m.asf:", 0) == 0 || msg.rfind("m.amc:", 0) == 0) << msg;
    }
  }
  // Both outcomes occur, so the loop tests something either way.
  EXPECT_GT(ok, 100);
  EXPECT_GT(failed, 100);
}

// ---------------------------------------------------------------------------------------
// Motion sources and the CLI.

TEST(MotionSource, DispatchesByExtensionAndFindsTheSkeleton) {
  TempDir dir;
  WriteFile(dir.File("07.asf"), kHandAsf);
  WriteFile(dir.File("07_03.amc"), kHandAmc);
  RawBvh a, b, c;
  ASSERT_TRUE(ReadMotionSource({dir.File("07_03.amc")}, dir.File("07.asf"), &a).ok());
  ASSERT_TRUE(ReadMotionSource({dir.File("07.asf"), dir.File("07_03.amc")}, "", &b).ok());
  // CMU naming: 07_03.amc finds 07.asf beside it.
  const Status found = ReadMotionSource({dir.File("07_03.amc")}, "", &c);
  ASSERT_TRUE(found.ok()) << found.message();
  EXPECT_EQ(a.values, b.values);
  EXPECT_EQ(a.values, c.values);
  EXPECT_EQ(a.num_joints(), 4);
  RawBvh d;
  WriteFile(dir.File("lonely.amc"), kHandAmc);
  EXPECT_NE(ReadMotionSource({dir.File("lonely.amc")}, "", &d).message().find("--asf"), std::string::npos);
  EXPECT_FALSE(ReadMotionSource({dir.File("07.asf")}, "", &d).ok());
}

TEST(ConvertCli, WritesTheBvhAndRefusesBadInput) {
  TempDir dir;
  WriteFile(dir.File("hand.asf"), kHandAsf);
  WriteFile(dir.File("hand.amc"), kHandAmc);
  const std::string out = dir.File("hand.bvh");
  const auto ok = RunCli({"convert", dir.File("hand.amc"), "--asf", dir.File("hand.asf"), "-o", out});
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  RawBvh bvh;
  const Status read = ReadBvhFile(out, BvhReadOptions{}, &bvh);
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(bvh.num_joints(), 4);
  EXPECT_EQ(bvh.num_frames, 3);
  // Frame 1 of the hand-worked values above: head is 30 degrees about y, lleg 45 about z.
  EXPECT_NEAR(bvh.Row(0)[bvh.joints[2].first_column + 1], 30.0, 1e-4);
  EXPECT_NEAR(bvh.Row(0)[bvh.joints[3].first_column + 0], 45.0, 1e-4);
  EXPECT_NEAR(bvh.frame_time_s, 1.0 / 120.0, 1e-6);

  // The pair as two arguments, and a frame rate.
  const std::string out2 = dir.File("hand60.bvh");
  const auto pair = RunCli({"convert", dir.File("hand.asf"), dir.File("hand.amc"), "--fps", "60", "-o", out2});
  ASSERT_EQ(pair.exit_code, 0) << pair.err;
  RawBvh bvh60;
  ASSERT_TRUE(ReadBvhFile(out2, BvhReadOptions{}, &bvh60).ok());
  EXPECT_NEAR(bvh60.frame_time_s, 1.0 / 60.0, 1e-6);
  // Rates whose frame time the BVH reader would refuse (1e-6 .. 3600 s) are refused here,
  // so convert never writes a BVH that does not read back.
  for (const std::string fps : {"1e7", "1e-300", "0", "nan"}) {
    const std::string far_out = dir.File("far.bvh");
    const auto far = RunCli({"convert", dir.File("hand.amc"), "--asf", dir.File("hand.asf"), "--fps", fps, "-o", far_out});
    EXPECT_EQ(far.exit_code, 2) << fps << ": " << far.err;
    EXPECT_NE(far.err.find("--fps"), std::string::npos) << far.err;
    EXPECT_FALSE(FileExists(far_out)) << fps;
  }

  // A bad ASF: exit 2, a located message, no output file.
  WriteFile(dir.File("bad.asf"), Replace(kHandAsf, "dof rz", "dof rq"));
  const std::string bad_out = dir.File("bad.bvh");
  const auto bad = RunCli({"convert", dir.File("hand.amc"), "--asf", dir.File("bad.asf"), "-o", bad_out});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("bad.asf:42:9:"), std::string::npos) << bad.err;
  EXPECT_FALSE(FileExists(bad_out));
  // An output format convert does not write is refused, not filled with BVH text.
  const auto glb = RunCli({"convert", dir.File("hand.amc"), "--asf", dir.File("hand.asf"), "-o", dir.File("hand.glb")});
  EXPECT_EQ(glb.exit_code, 2);
  EXPECT_NE(glb.err.find("unknown output format '.glb'"), std::string::npos) << glb.err;
  EXPECT_FALSE(FileExists(dir.File("hand.glb")));
  // Output onto an input is refused.
  const auto same = RunCli({"convert", dir.File("hand.amc"), "--asf", dir.File("hand.asf"), "-o", dir.File("hand.amc")});
  EXPECT_EQ(same.exit_code, 2);
  EXPECT_EQ(ReadFile(dir.File("hand.amc")), kHandAmc);
}

TEST(AsfSources, ApplyTakesAnAmcWithItsAsf) {
  // The hand figure converted to BVH is the target; an identity cfg with C = I and scale 1
  // makes every node's local rotation the BVH joint's own (Torque's D P F R F^-1 with
  // D = P = F = I), so the DSQ from the .amc must hold the converted BVH's rotations.
  TempDir dir;
  WriteFile(dir.File("hand.asf"), kHandAsf);
  WriteFile(dir.File("hand.amc"), kHandAmc);
  const std::string rig = dir.File("rig.bvh");
  ASSERT_EQ(RunCli({"convert", dir.File("hand.amc"), "--asf", dir.File("hand.asf"), "-o", rig}).exit_code, 0);
  WriteFile(dir.File("id.cfg"), "# identity\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n1;1;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n"
                                "2;2;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n3;3;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  const std::string out = dir.File("hand.dsq");
  const auto r = RunCli({"apply", dir.File("hand.amc"), "--asf", dir.File("hand.asf"), rig, "--cfg", dir.File("id.cfg"),
                         "--target-up", "y", "--scale", "1", "-o", out});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(rig, BvhReadOptions{}, &bvh).ok());
  bvhfit::testing::DsqFile d;
  ASSERT_TRUE(bvhfit::testing::ReadDsq(ReadFile(out), &d));
  EXPECT_EQ(d.sequence_name, "hand");
  ASSERT_EQ(d.node_names, (std::vector<std::string>{"root", "spine", "head", "lleg"}));
  ASSERT_EQ(d.num_keyframes, 3);
  for (int j = 0; j < 4; ++j) {
    for (int f = 0; f < 3; ++f) {
      const Mat3 expected = BvhJointRotation(bvh.joints[j], bvh.Row(f)).toRotationMatrix();
      EXPECT_LT((bvhfit::testing::TorqueQuatToMatrix(d.rotations[j * 3 + f]) - expected).cwiseAbs().maxCoeff(), 1.2e-4);
    }
  }
  // Frame 1's root position (1, 2, 3) from the AMC.
  EXPECT_NEAR(d.translations[0][0], 1.0, 1e-6);
  EXPECT_NEAR(d.translations[0][2], 3.0, 1e-6);
}

}  // namespace
}  // namespace bvhfit
