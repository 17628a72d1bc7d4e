// BVH reader: every real file, the quirks one by one, kinematics against hand-worked values,
// position-mode detection with an independent geometric check, and one test per bad-input class.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "src/bvh.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::AllSharedBvhFiles;
using testing::SharedDataset;

// Lines are numbered in the comments because the error tests name them.
const char* const kSmall =
    "HIERARCHY\n"                                                          // 1
    "ROOT Hips\n"                                                          // 2
    "{\n"                                                                  // 3
    "  OFFSET 0 0 0\n"                                                     // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"  // 5
    "  JOINT Chest\n"                                                      // 6
    "  {\n"                                                                // 7
    "    OFFSET 0 10 0\n"                                                  // 8
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"                       // 9
    "    End Site\n"                                                       // 10
    "    {\n"                                                              // 11
    "      OFFSET 0 5 0\n"                                                 // 12
    "    }\n"                                                              // 13
    "  }\n"                                                                // 14
    "}\n"                                                                  // 15
    "MOTION\n"                                                             // 16
    "Frames: 2\n"                                                          // 17
    "Frame Time: 0.5\n"                                                    // 18
    "1 2 3 0 0 0 0 0 0\n"                                                  // 19
    "4 5 6 90 0 0 10 20 30\n";                                             // 20

Status Parse(const std::string& text, RawBvh* bvh, BvhReadOptions options = {}) {
  return ParseBvh(text, "mem.bvh", options, bvh);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The channel rotations composed by the definition (Eigen's quaternion product of each
// rotation channel's axis rotation, in file order), against which BvhJointRotation's
// product without zero terms is checked.
Quat GenericJointRotation(const BvhJoint& joint, const double* row) {
  Quat q = Quat::Identity();
  for (size_t k = 0; k < joint.channels.size(); ++k) {
    const int c = static_cast<int>(joint.channels[k]);
    if (c < 3 || c > 5) continue;  // rotation channels only
    const double half = DegToRad(row[joint.first_column + static_cast<int>(k)]) * 0.5;
    const Vec3 axis = Vec3::Unit(c - 3);
    q = q * Quat(std::cos(half), std::sin(half) * axis.x(), std::sin(half) * axis.y(), std::sin(half) * axis.z());
  }
  return q.normalized();
}

// The angle of a^-1 * b in radians, precise near 0 (acos of the dot is not: 3e-8 there).
double PreciseAngleBetween(const Quat& a, const Quat& b) {
  const Quat d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

TEST(BvhRotation, EveryChannelOrderGivesTheGenericProductsNumbers) {
  // Every order of 1 to 4 rotation channels (repeats included) mixed with position
  // channels, angles from exact 0, +-90, +-180 to 1e4 degrees: within 1e-12 rad, and in
  // fact the same doubles (only exactly-zero terms are left out of the sums).
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> degrees(-720.0, 720.0);
  const double special[] = {0.0, -0.0, 90.0, -90.0, 180.0, -180.0, 1e4, 1e-9};
  const BvhChannel kinds[] = {BvhChannel::kXrotation, BvhChannel::kYrotation, BvhChannel::kZrotation,
                              BvhChannel::kXposition};
  int cases = 0, exact = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    BvhJoint joint;
    const int n = 1 + trial % 5;
    for (int k = 0; k < n; ++k) joint.channels.push_back(kinds[rng() % 4]);
    joint.first_column = 2;
    std::vector<double> row(2 + n);
    for (double& v : row) v = rng() % 4 == 0 ? special[rng() % 8] : degrees(rng);
    const Quat got = BvhJointRotation(joint, row.data());
    const Quat want = GenericJointRotation(joint, row.data());
    ASSERT_LE(PreciseAngleBetween(got, want), 1e-12) << "trial " << trial;
    ++cases;
    exact += got.coeffs() == want.coeffs();
  }
  EXPECT_EQ(exact, cases);
}

TEST(BvhRotation, FrameWorldIsTheLocalsComposedOnEveryRealFile) {
  // BvhFrameWorld composes in place (no local vector per call): the same doubles as
  // composing BvhFrameLocal's transforms parent first, into a vector of any prior size.
  for (const std::string& path : AllSharedBvhFiles()) {
    SCOPED_TRACE(path);
    RawBvh bvh;
    ASSERT_TRUE(ReadBvhFile(path, BvhReadOptions{}, &bvh).ok());
    std::vector<Transform> world(3), local;  // stale contents, wrong size
    for (std::int64_t f : {std::int64_t{0}, bvh.num_frames / 2, std::max<std::int64_t>(0, bvh.num_frames - 1)}) {
      BvhFrameWorld(bvh, f, &world);
      BvhFrameLocal(bvh, f, &local);
      ASSERT_EQ(world.size(), local.size());
      std::vector<Transform> want(local.size());
      for (size_t i = 0; i < local.size(); ++i) {
        const int p = bvh.joints[i].parent;
        want[i] = p == kNoParent ? local[i] : want[static_cast<size_t>(p)] * local[i];
        ASSERT_TRUE(world[i].rotation.coeffs() == want[i].rotation.coeffs() && world[i].translation == want[i].translation)
            << "frame " << f << " joint " << i;
      }
    }
  }
}

TEST(BvhParse, SmallFileStructure) {
  RawBvh bvh;
  ASSERT_TRUE(Parse(kSmall, &bvh)) << Parse(kSmall, &bvh).message();
  ASSERT_EQ(bvh.num_joints(), 2);
  EXPECT_EQ(bvh.joints[0].name, "Hips");
  EXPECT_EQ(bvh.joints[0].parent, kNoParent);
  EXPECT_EQ(bvh.joints[1].name, "Chest");
  EXPECT_EQ(bvh.joints[1].parent, 0);
  EXPECT_EQ(bvh.joints[1].line, 6);
  EXPECT_EQ(bvh.joints[1].first_column, 6);
  ASSERT_EQ(bvh.joints[1].end_sites.size(), 1u);
  EXPECT_EQ(bvh.joints[1].end_sites[0], Vec3(0, 5, 0));
  EXPECT_EQ(bvh.num_columns, 9);
  EXPECT_EQ(bvh.num_frames, 2);
  EXPECT_EQ(bvh.frame_time_s, 0.5);
  EXPECT_EQ(bvh.Row(1)[3], 90.0);
  EXPECT_TRUE(bvh.warnings.empty());
}

// Frame 1 worked by hand (R = Rz*Rx*Ry for "Zrotation Xrotation Yrotation", intrinsic):
// root at (4,5,6) with Rz(90), which sends (0,10,0) to (-10,0,0): Chest at (-6,5,6).
// End Site: Ry(30)(0,5,0) = (0,5,0); Rx(20) -> (0, 5cos20, 5sin20) = (0, 4.69846, 1.71010);
// Rz(90+10) -> (-4.69846 sin100, 4.69846 cos100, 1.71010) = (-4.62708, -0.81588, 1.71010);
// plus Chest: (-10.62708, 4.18412, 7.71010).
TEST(BvhParse, KinematicsMatchHandWorkedFrame) {
  RawBvh bvh;
  ASSERT_TRUE(Parse(kSmall, &bvh));
  std::vector<Transform> world;
  BvhFrameWorld(bvh, 1, &world);
  EXPECT_NEAR((world[0].translation - Vec3(4, 5, 6)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((world[1].translation - Vec3(-6, 5, 6)).norm(), 0.0, 1e-9);
  const Vec3 end_site = world[1].Apply(bvh.joints[1].end_sites[0]);
  EXPECT_NEAR((end_site - Vec3(-10.62708, 4.18412, 7.71010)).norm(), 0.0, 1e-4);
  // Root OFFSET is not added to the root's position channels (bvh.h explains why).
  RawBvh moved;
  ASSERT_TRUE(Parse(Replace(kSmall, "  OFFSET 0 0 0", "  OFFSET 100 100 100"), &moved));
  BvhFrameWorld(moved, 1, &world);
  EXPECT_NEAR((world[0].translation - Vec3(4, 5, 6)).norm(), 0.0, 1e-9);
}

TEST(BvhParse, QuirksAllAccepted) {
  std::string text = kSmall;
  text = "\xEF\xBB\xBF" + text;                                       // UTF-8 BOM
  text = Replace(text, "ROOT Hips\n", "ROOT Hips\r\n");               // CRLF mixed with LF
  text = Replace(text, "  JOINT Chest\n", "\tJOINT Chest\r");         // lone CR and a tab
  text = Replace(text, "Frames: 2", "Frames:\t2");
  text = Replace(text, "Frame Time: 0.5", "Frame Time: .5");
  text = Replace(text, "4 5 6 90 0 0 10 20 30", "+4\t5.0E+000 6 90 -.0 -5.35E-015 10 20 30  ");
  RawBvh bvh;
  const Status s = Parse(text, &bvh);
  ASSERT_TRUE(s) << s.message();
  EXPECT_EQ(bvh.num_joints(), 2);
  EXPECT_EQ(bvh.joints[1].line, 6);
  EXPECT_EQ(bvh.joints[1].name, "Chest");  // the lone CR ends the name and line 6
  EXPECT_EQ(bvh.frame_time_s, 0.5);
  EXPECT_EQ(bvh.Row(1)[0], 4.0);
  EXPECT_EQ(bvh.Row(1)[1], 5.0);
  EXPECT_EQ(bvh.Row(1)[5], -5.35e-15);
}

TEST(BvhParse, SeveralRootsNineChannelsAndSpacedNames) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n OFFSET 1 2 3\n CHANNELS 9 Xposition Yposition Zposition Xrotation Yrotation "
      "Zrotation Xscale Yscale Zscale\n}\nROOT Second Root {\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation "
      "Zrotation\n JOINT c { OFFSET 0 1 0 CHANNELS 0 End Site { OFFSET 0 1 0 } }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 1 1 1 0 0 0\n";
  RawBvh bvh;
  const Status s = Parse(text, &bvh);
  ASSERT_TRUE(s) << s.message();
  ASSERT_EQ(bvh.num_joints(), 3);
  EXPECT_EQ(bvh.joints[1].name, "Second Root");
  EXPECT_EQ(bvh.joints[1].parent, kNoParent);
  EXPECT_EQ(bvh.joints[2].parent, 1);
  EXPECT_EQ(bvh.joints[0].channels.size(), 9u);
  EXPECT_EQ(bvh.num_columns, 12);
}

TEST(BvhParse, FrameCountMismatchUsesCompleteLinesAndWarns) {
  RawBvh bvh;
  // 3 frames of 9 values could still fit in the bytes that follow (a miscount, not nonsense).
  for (const char* declared : {"Frames: 3", "Frames: 1"}) {
    ASSERT_TRUE(Parse(Replace(kSmall, "Frames: 2", declared), &bvh)) << declared;
    EXPECT_EQ(bvh.num_frames, 2);
    EXPECT_EQ(bvh.Row(1)[3], 90.0);
    ASSERT_EQ(bvh.warnings.size(), 1u);
    EXPECT_NE(bvh.warnings[0].find("mem.bvh:17:"), std::string::npos) << bvh.warnings[0];
  }
  EXPECT_EQ(bvh.declared_frames, 1);
}

// Expected counts from SOURCES.txt, each checked independently with
// `grep -c -E '^\s*(ROOT|JOINT)' FILE` (all agreed).
TEST(BvhParse, EveryRealFileHasTheRightJointCount) {
  const std::map<std::string, int> expected = {
      {"assimp_boxing/Boxing_Toes.bvh", 21},
      {"assimp_cmu/01_01.bvh", 31},
      {"assimp_cmu/01_03.bvh", 31},
      {"bandai_namco/dataset-1_bow_active_001.bvh", 22},
      {"bandai_namco/dataset-1_dash_normal_001.bvh", 22},
      {"bandai_namco/dataset-1_run_normal_001.bvh", 22},
      {"bandai_namco/dataset-1_walk_normal_002.bvh", 22},
      {"bandai_namco/dataset-2_wave-left-hand_active_011.bvh", 22},
      {"biovision_classic/debug.bvh", 19},
      {"biovision_classic/example1.bvh", 18},
      {"makehuman_cmu/02_02_cmu_daz.bvh", 43},
      {"makehuman_cmu/03_03_cmu_daz_fingers.bvh", 43},
      {"makehuman_cmu/10_01_cmu_biovision_style.bvh", 19},
      {"makehuman_cmu/12_03_cmu_mb.bvh", 31},
      {"makehuman_rigs/benchmark_default163.bvh", 163},
      {"makehuman_rigs/face-poseunits_default163.bvh", 163},
      {"makehuman_rigs/mh-rigging351-benchmark1.bvh", 163},
      {"makehuman_rigs/tpose_default163.bvh", 173},
      {"makehuman_rigs/walk1_mhx_dummy.bvh", 75},
  };
  const std::vector<std::string> files = AllSharedBvhFiles();
  ASSERT_EQ(files.size(), expected.size()) << "a real BVH file was added or removed";
  for (const auto& [relative, joints] : expected) {
    RawBvh bvh;
    const Status s = ReadBvhFile(SharedDataset("bvh/" + relative), {}, &bvh);
    ASSERT_TRUE(s) << s.message();
    EXPECT_EQ(bvh.num_joints(), joints) << relative;
    EXPECT_GT(bvh.num_frames, 0) << relative;
    EXPECT_EQ(bvh.values.size(), static_cast<size_t>(bvh.num_frames * bvh.num_columns)) << relative;
    for (int i = 0; i < bvh.num_joints(); ++i) EXPECT_LT(bvh.joints[i].parent, i) << relative;
  }
}

// Frame counts SOURCES.txt states, and the one mismatch it documents (Boxing: 3069 declared, 3070 present).
TEST(BvhParse, RealFrameCountsAndFrameTimes) {
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_boxing/Boxing_Toes.bvh"), {}, &bvh));
  EXPECT_EQ(bvh.declared_frames, 3069);
  EXPECT_EQ(bvh.num_frames, 3070);
  EXPECT_EQ(bvh.warnings.size(), 1u);
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_cmu/01_01.bvh"), {}, &bvh));
  EXPECT_EQ(bvh.num_frames, 2752);
  EXPECT_EQ(bvh.frame_time_s, 0.0083333);  // written ".0083333"
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/makehuman_cmu/12_03_cmu_mb.bvh"), {}, &bvh));  // mixed CRLF/LF
  EXPECT_EQ(bvh.num_frames, 566);
  EXPECT_TRUE(bvh.warnings.empty());
}

// Elevation of the bone from `a` to `b` above the plane normal to `up`, degrees, at frame 0.
double BoneElevationDeg(const RawBvh& bvh, const std::string& a, const std::string& b, const Vec3& up) {
  int ia = -1, ib = -1;
  for (int i = 0; i < bvh.num_joints(); ++i) {
    if (bvh.joints[i].name == a) ia = i;
    if (bvh.joints[i].name == b) ib = i;
  }
  EXPECT_GE(ia, 0) << a;
  EXPECT_GE(ib, 0) << b;
  if (ia < 0 || ib < 0) return NAN;
  std::vector<Transform> world;
  BvhFrameWorld(bvh, 0, &world);
  const Vec3 d = world[ib].translation - world[ia].translation;
  return RadToDeg(std::asin(d.normalized().dot(up)));
}

double BoneLength(const RawBvh& bvh, int joint) {
  std::vector<Transform> local;
  BvhFrameLocal(bvh, 0, &local);
  return local[joint].translation.norm();
}

// MakeHuman: the single frame turns the A-pose rest (upper arm about -48 deg) into a T-pose,
// but only when the near-zero position channels are ADDED to the OFFSET (Z-up file).
TEST(BvhPositionMode, MakeHumanTPoseIsDetectedAdditive) {
  const std::string path = SharedDataset("bvh/makehuman_rigs/tpose_default163.bvh");
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(path, {}, &bvh));
  EXPECT_EQ(bvh.position_mode, PositionMode::kAdd);
  EXPECT_TRUE(bvh.position_mode_detected);
  const double elevation = BoneElevationDeg(bvh, "upperarm01.L", "lowerarm01.L", Vec3::UnitZ());
  EXPECT_LT(std::abs(elevation), 15.0) << "arm should be about horizontal in the T-pose frame";
  // The rest skeleton alone (zero pose) is the A-pose: the frame really did the work.
  const std::vector<Vec3> rest = RestWorldPositions(BvhSkeleton(bvh));
  const Skeleton sk = BvhSkeleton(bvh);
  const Vec3 d = rest[sk.Find("lowerarm01.L")] - rest[sk.Find("upperarm01.L")];
  EXPECT_LT(RadToDeg(std::asin(d.normalized().z())), -30.0);
  // Forcing "replace" collapses the bones to the near-zero channel values.
  BvhReadOptions forced;
  forced.position_mode = PositionMode::kReplace;
  RawBvh collapsed;
  ASSERT_TRUE(ReadBvhFile(path, forced, &collapsed));
  EXPECT_FALSE(collapsed.position_mode_detected);
  const int lower = sk.Find("lowerarm01.L");
  EXPECT_LT(BoneLength(collapsed, lower), 0.1 * BoneLength(bvh, lower));
}

// Bandai: positions repeat the OFFSETs (replace). Frame 0 has the arms down (about -70 to -79).
TEST(BvhPositionMode, BandaiIsDetectedReplace) {
  for (const std::string& path : AllSharedBvhFiles()) {
    if (path.find("bandai_namco") == std::string::npos) continue;
    RawBvh bvh;
    ASSERT_TRUE(ReadBvhFile(path, {}, &bvh));
    EXPECT_EQ(bvh.position_mode, PositionMode::kReplace) << path;
    EXPECT_TRUE(bvh.position_mode_detected) << path;
    const int upper = BvhSkeleton(bvh).Find("LowerArm_L");  // its OFFSET is the upper arm bone
    ASSERT_GE(upper, 0);
    const double rest_length = bvh.joints[upper].offset.norm();
    EXPECT_NEAR(BoneLength(bvh, upper), rest_length, 0.01 * rest_length) << path;
    BvhReadOptions forced;
    forced.position_mode = PositionMode::kAdd;
    RawBvh doubled;
    ASSERT_TRUE(ReadBvhFile(path, forced, &doubled));
    EXPECT_NEAR(BoneLength(doubled, upper), 2 * rest_length, 0.02 * rest_length) << path;
  }
  RawBvh walk;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh"), {}, &walk));
  EXPECT_LT(BoneElevationDeg(walk, "UpperArm_L", "LowerArm_L", Vec3::UnitY()), -45.0);
}

TEST(BvhParse, UpAxisGuess) {
  RawBvh bvh;
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/assimp_cmu/01_01.bvh"), {}, &bvh));
  EXPECT_EQ(GuessBvhUpAxis(bvh).Name(), "+Y");
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/makehuman_rigs/benchmark_default163.bvh"), {}, &bvh));
  EXPECT_EQ(GuessBvhUpAxis(bvh).Name(), "+Z");  // SOURCES.txt: Z-up
  ASSERT_TRUE(ReadBvhFile(SharedDataset("bvh/makehuman_rigs/mh-rigging351-benchmark1.bvh"), {}, &bvh));
  EXPECT_EQ(GuessBvhUpAxis(bvh).Name(), "+Y");  // SOURCES.txt: same names, Y-up
}

// ---- Bad input: one test per class; each message must name file and line. ----

void ExpectErrorAt(const std::string& text, const std::string& location, const std::string& words,
                   BvhReadOptions options = {}) {
  RawBvh bvh;
  const Status s = Parse(text, &bvh, options);
  ASSERT_FALSE(s.ok()) << "accepted bad input";
  EXPECT_EQ(s.message().rfind("mem.bvh:" + location, 0), 0u) << s.message();
  EXPECT_NE(s.message().find(words), std::string::npos) << s.message();
}

// Every number form a frame line may hold (signs, leading zeros, 0 to 20 decimals, long
// mantissas past 2^53, exponents, "5." and ".5") reads as glibc's strtod reads it, bit
// for bit: the plain-decimal fast path and fast_float must both round correctly.
TEST(BvhParse, NumbersReadAsStrtodReadsThem) {
  std::mt19937_64 random(53);
  auto digits = [&](int n) {
    std::string d;
    for (int i = 0; i < n; ++i) d.push_back(static_cast<char>('0' + random() % 10));
    return d;
  };
  int checked = 0;
  for (int i = 0; i < 300000; ++i) {
    std::string text = random() % 3 == 0 ? "-" : (random() % 20 == 0 ? "+" : "");
    const int whole = static_cast<int>(random() % 8 == 0 ? random() % 20 : random() % 5);
    text += random() % 10 == 0 ? "0" + digits(whole) : digits(whole);
    const int decimals = static_cast<int>(random() % 4 == 0 ? random() % 24 : random() % 9);
    if (random() % 10 != 0) text += "." + digits(decimals);
    if (random() % 15 == 0) text += fmt::format("e{}", static_cast<int>(random() % 40) - 20);
    char* stop = nullptr;
    const double expected = std::strtod(text.c_str(), &stop);
    const bool strtod_whole = stop == text.c_str() + text.size() && stop != text.c_str() && std::isfinite(expected) &&
                              text.find_first_of("0123456789") != std::string::npos;
    double value = 0.0;
    const bool parsed = ParseBvhNumber(text, &value);
    ASSERT_EQ(parsed, strtod_whole) << text;
    if (!parsed) continue;
    ASSERT_EQ(std::signbit(value), std::signbit(expected)) << text;
    ASSERT_EQ(value, expected) << text;
    ++checked;
  }
  EXPECT_GT(checked, 250000);
}

TEST(BvhBadInput, TruncatedInFrameLine) {
  const std::string text(kSmall);
  ExpectErrorAt(text.substr(0, text.size() - 9), "20:", "expected 9 values on frame line 2, found 6");
}

TEST(BvhBadInput, TruncatedInHierarchy) {
  const std::string text(kSmall);
  ExpectErrorAt(text.substr(0, text.find("    End Site")), "10:1: unexpected end of file",
                "expected '}' closing Chest opened at line 6");
}

TEST(BvhBadInput, WrongValueCountOnAFrameLine) {
  ExpectErrorAt(Replace(kSmall, "1 2 3 0 0 0 0 0 0\n", "1 2 3 0 0 0 0 0\n"), "19:", "expected 9 values on frame line 1, found 8");
  ExpectErrorAt(Replace(kSmall, "1 2 3 0 0 0 0 0 0\n", "1 2 3 0 0 0 0 0 0 7\n"), "19:19:", "found more");
}

TEST(BvhBadInput, NanAndInfinity) {
  ExpectErrorAt(Replace(kSmall, "4 5 6 90", "4 5 nan 90"), "20:5:", "expected a finite number (value 3 of frame line 2), found 'nan'");
  ExpectErrorAt(Replace(kSmall, "4 5 6 90", "4 5 6 inf"), "20:7:", "expected a finite number");
  ExpectErrorAt(Replace(kSmall, "4 5 6 90", "4 5 6 1e999"), "20:7:", "expected a finite number");
  ExpectErrorAt(Replace(kSmall, "OFFSET 0 10 0", "OFFSET 0 -inf 0"), "8:14:", "expected a finite number (OFFSET component)");
  ExpectErrorAt(Replace(kSmall, "4 5 6 90", "4 5 6 9x0"), "20:7:", "found '9x0'");
}

TEST(BvhBadInput, UnknownChannelName) {
  ExpectErrorAt(Replace(kSmall, "CHANNELS 3 Zrotation Xrotation", "CHANNELS 3 Zrotation Wrotation"), "9:26:",
                "expected a channel name");
  ExpectErrorAt(Replace(kSmall, "CHANNELS 3 Zrotation", "CHANNELS 12 Zrotation"), "9:14:", "expected a channel count");
}

TEST(BvhBadInput, UnbalancedBraces) {
  ExpectErrorAt(Replace(kSmall, "}\nMOTION", "}\n}\nMOTION"), "16:1:", "unbalanced '}'");
  ExpectErrorAt(Replace(kSmall, "  }\n}\nMOTION", "  }\nMOTION"), "15:1:", "expected '}' closing Hips opened at line 2");
  ExpectErrorAt(Replace(kSmall, "  JOINT Chest\n  {\n", "  JOINT Chest\n"), "7:5:", "expected '{' after JOINT Chest");
}

std::string DeepBvh(int depth) {
  std::string text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 1; i < depth; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  text += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int i = 0; i < depth; ++i) text += "}\n";
  text += "MOTION\nFrames: 1\nFrame Time: 0.1\n10 20 30\n";
  return text;
}

// 100,000 levels: refused at the first joint past max_depth, with its line. JOINT j<k> sits on
// line 6 + 3 * (k - 1); the 1025th open block is j1024, on line 6 + 3 * 1023 = 3075.
TEST(BvhBadInput, HundredThousandDeepHierarchy) {
  ExpectErrorAt(DeepBvh(100000), "3075:1:", "expected at most 1024 nested joints");
}

// The parser has no recursion: with the limit lifted the same file parses, and so does FK.
TEST(BvhParse, HundredThousandDeepHierarchyParsesWithoutRecursion) {
  RawBvh bvh;
  BvhReadOptions options;
  options.max_depth = 200000;
  options.max_joints = 200000;
  const Status s = Parse(DeepBvh(100000), &bvh, options);
  ASSERT_TRUE(s) << s.message();
  ASSERT_EQ(bvh.num_joints(), 100000);
  EXPECT_EQ(bvh.joints.back().parent, 99998);
  std::vector<Transform> world;
  BvhFrameWorld(bvh, 0, &world);
  EXPECT_NEAR(world.back().translation.norm(), 99999.0, 1e-3);  // a rigid straight chain of unit bones
}

TEST(BvhBadInput, AbsurdFrameCount) {
  ExpectErrorAt(Replace(kSmall, "Frames: 2", "Frames: 1000000000000"), "17:9:", "expected a frame count the file can hold");
  ExpectErrorAt(Replace(kSmall, "Frames: 2", "Frames: 99999999999999999999999"), "17:9:", "expected a non-negative frame count");
  ExpectErrorAt(Replace(kSmall, "Frames: 2", "Frames: -3"), "17:9:", "expected a non-negative frame count");
}

TEST(BvhBadInput, MessagesEscapeAndCutWhatTheFileSays) {
  ExpectErrorAt(Replace(kSmall, "HIERARCHY", std::string("\x1b[2J\0\x07", 6)), "1:1:", "found '\\x1b[2J\\x00\\x07'");
  const std::string name(3000, 'n');
  RawBvh bvh;
  const Status s = Parse(Replace(kSmall, "  JOINT Chest\n  {\n", "  JOINT " + name + "\n"), &bvh);
  ASSERT_FALSE(s.ok());
  EXPECT_LT(s.message().size(), 200u) << s.message();
  EXPECT_NE(s.message().find("nnn..."), std::string::npos) << s.message();
}

TEST(BvhBadInput, ChannelsAfterAChildJoint) {
  // Columns follow joint order, so a joint's CHANNELS must precede its children.
  ExpectErrorAt(Replace(Replace(kSmall, "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n", ""),
                        "  }\n}\nMOTION", "  }\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n}\nMOTION"),
                "14:3:", "expected CHANNELS before the joint's first child JOINT");
}

TEST(BvhBadInput, MissingMotionAndBadHeader) {
  const std::string text(kSmall);
  ExpectErrorAt(text.substr(0, text.find("MOTION")), "16:1:", "expected ROOT or MOTION, found end of file");
  ExpectErrorAt(Replace(kSmall, "HIERARCHY", "HIERARCHX"), "1:1:", "expected HIERARCHY");
  ExpectErrorAt(Replace(kSmall, "Frame Time: 0.5", "Frame Time: 0"), "18:13:", "expected a positive frame time");
}

}  // namespace
}  // namespace bvhfit
