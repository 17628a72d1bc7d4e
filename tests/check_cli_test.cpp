// `bvhfit check` on a real pair (CMU Daz-style 02_02 onto RobotExpressive): the solver's
// own cfg passes, a copy with a few lines turned by 10-40 degrees fails on exactly those
// lines, and structural problems are reported with their line numbers and exit code 2.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cfg/cfg.h"
#include "cfg/limb_error.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_render.h"
#include "tools/app/app_solve.h"
#include "tools/app/batch.h"
#include "tools/app/check.h"
#include "tools/render/render.h"

namespace bvhfit {
namespace {
using json = nlohmann::json;
using ::bvhfit::testing::RunCli;
using ::bvhfit::testing::SharedDataset;
using ::bvhfit::testing::TempDir;
using ::bvhfit::testing::WriteFile;

constexpr double kThresholdDeg = 5.0;

class CheckTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    source_path_ = new std::string(SharedDataset("bvh/makehuman_cmu/02_02_cmu_daz.bvh"));
    target_path_ = new std::string(SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"));
    source_ = new RawBvh;
    target_ = new Rig;
    solved_ = new Cfg;
    ASSERT_TRUE(ReadBvhFile(*source_path_, BvhReadOptions{}, source_).ok());
    ASSERT_TRUE(LoadRig(*target_path_, RigLoadOptions{}, target_).ok());
    // The same solve `check` runs for its comparison (rest source pose, auto up axis).
    Mat3 c;
    ASSERT_TRUE(app::TargetAxesFromOption("auto", *target_, &c).ok());
    Mapping mapping;
    ASSERT_TRUE(MapSkeletons(BvhSkeleton(*source_), target_->skeleton, MapOptions{}, &mapping).ok());
    SolveOptions options;
    options.target_from_source_axes = c;
    options.source_pose = SourcePoseKind::kRest;
    SolveReport report;
    ASSERT_TRUE(SolveCfg(*source_, *target_, mapping, options, solved_, &report).ok());
    ASSERT_GE(solved_->lines.size(), 10u) << "the pair should map a whole humanoid";
  }
  static void TearDownTestSuite() {
    delete source_path_;
    delete target_path_;
    delete source_;
    delete target_;
    delete solved_;
  }

  // Runs `bvhfit check --json` on cfg text; returns the parsed JSON (null on bad output).
  json Check(const std::string& cfg_text, int* exit_code) {
    WriteFile(dir_.File("hand.cfg"), cfg_text);
    const auto r = RunCli({"check", *source_path_, *target_path_, "--cfg", dir_.File("hand.cfg"), "--threshold",
                           std::to_string(kThresholdDeg), "--json"});
    *exit_code = r.exit_code;
    json j = json::parse(r.out, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << r.out << r.err;
    return j;
  }

  static std::string* source_path_;
  static std::string* target_path_;
  static RawBvh* source_;
  static Rig* target_;
  static Cfg* solved_;
  TempDir dir_;
};
std::string* CheckTest::source_path_ = nullptr;
std::string* CheckTest::target_path_ = nullptr;
RawBvh* CheckTest::source_ = nullptr;
Rig* CheckTest::target_ = nullptr;
Cfg* CheckTest::solved_ = nullptr;

TEST_F(CheckTest, SolvedCfgPasses) {
  int code = -1;
  const json j = Check(WriteCfg(*solved_), &code);
  EXPECT_EQ(code, 0) << j.dump(1);
  ASSERT_EQ(j["lines"].size(), solved_->lines.size());
  for (const json& line : j["lines"]) {
    EXPECT_FALSE(line["over"].get<bool>()) << line.dump();
    // The cfg file rounds angles to 1e-4 degrees; nothing else separates it from the solve.
    if (line["own_mean_deg"].is_number()) {
      EXPECT_LT(line["own_mean_deg"].get<double>(), 0.05) << line.dump();
    }
    ASSERT_TRUE(line["solved_delta_deg"].is_number()) << line.dump();
    EXPECT_LT(line["solved_delta_deg"].get<double>(), 0.05) << line.dump();
  }
  for (const json& p : j["problems"]) EXPECT_NE(p["kind"], "role") << p.dump();
}

class CheckPerturbedTest : public CheckTest, public ::testing::WithParamInterface<unsigned> {};

TEST_P(CheckPerturbedTest, FlagsExactlyThePerturbedLines) {
  std::mt19937 rng(GetParam());
  Cfg hand = *solved_;
  const int n = static_cast<int>(hand.lines.size());
  // Which lines to turn: 4 distinct ones at random.
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  const std::vector<int> perturbed(order.begin(), order.begin() + 4);

  const std::vector<Transform> rest_world = RestWorld(target_->skeleton);
  const std::vector<CfgLimb> limbs = CfgLimbs(hand, target_->skeleton);
  std::uniform_real_distribution<double> angle_deg(10.0, 40.0), unit(-1.0, 1.0);
  std::map<int, double> angle_of_line;  // cfg file line number -> degrees
  for (int i : perturbed) {
    CfgLine& line = hand.lines[i];
    // P' = P * E, so local = D * P * E * F * R * F^-1: at the zero pose every limb of the
    // line turns by E. E's axis is perpendicular to the line's first limb (in the node's
    // rest frame): a turn about the limb itself would be twist, which no limb direction
    // can see (that case is the job of the "vs solved" column).
    Vec3 axis(unit(rng), unit(rng), unit(rng));
    for (const CfgLimb& limb : limbs) {
      if (limb.line != i) continue;
      const Vec3 limb_in_node = rest_world[line.target].rotation.conjugate() *
                                (rest_world[limb.target_to].translation - rest_world[limb.target_from].translation);
      axis -= axis.dot(limb_in_node.normalized()) * limb_in_node.normalized();
      break;
    }
    const double theta = angle_deg(rng);
    const Mat3 e = Eigen::AngleAxisd(DegToRad(theta), axis.normalized()).toRotationMatrix();
    const Mat3 want = line.Pose() * e;
    line.pose_b = TorqueToEuler(TorqueEulerMatrix(line.pose_b) * e);
    ASSERT_LT(RadToDeg(AngleBetween(Quat(line.Pose()), Quat(want))), 1e-6) << "Euler round trip of line " << i;
    // Line numbers in the file: the comment is line 1, cfg line k is line k + 2.
    angle_of_line[i + 2] = theta;
  }
  int code = -1;
  const json j = Check(WriteCfg(hand), &code);
  EXPECT_EQ(code, 1) << j.dump(1);
  std::set<int> over, expected;
  for (const auto& [line, theta] : angle_of_line) expected.insert(line);
  for (const json& line : j["lines"]) {
    const int number = line["line"].get<int>();
    if (line["over"].get<bool>()) over.insert(number);
    auto it = angle_of_line.find(number);
    if (it == angle_of_line.end()) continue;
    // Against the solved chain, a rotation by theta moves a direction by at most theta.
    // At the zero pose the local rotations differ by P*E against P: exactly theta, and by
    // theta at every frame too (P*E*X against P*X). 0.05: the cfg text's 1e-4 degree
    // rounding plus the solver's snapping budget (0.01 degrees per line).
    if (line["chain_mean_deg"].is_number()) {
      EXPECT_LE(line["chain_mean_deg"].get<double>(), it->second + 0.05) << line.dump();
    }
    EXPECT_NEAR(line["solved_delta_deg"].get<double>(), it->second, 0.05) << line.dump();
    EXPECT_FALSE(line["suggested_line"].get<std::string>().empty());
  }
  EXPECT_EQ(over, expected) << j.dump(1);
}

INSTANTIATE_TEST_SUITE_P(Seeds, CheckPerturbedTest, ::testing::Values(20261214u, 7u, 1234567u));

TEST_F(CheckTest, AcceptsTwistMovedBetweenParentAndChild) {
  // A valid hand cfg can split twist differently from the solver. Take a line T with one
  // limb o (in T's rest frame) and re-twist it about o by alpha:
  //   P_T' = P_T * Rot(o, alpha),  F_T' = Rot(o, -alpha) * F_T
  // so local_T' = D*P*Rot*Rot^-1*F*R*F^-1*Rot = local_T * Rot(o, alpha): T's limb keeps its
  // direction in every frame. Each child line c (U = rest rotations of the unmapped nodes
  // between T and c) makes up for it:
  //   P_c' = D_c^-1 * U^-1 * Rot(o, -alpha) * U * D_c * P_c
  // so U * local_c' = Rot(o, -alpha) * U * local_c and the world pose is unchanged.
  int code = -1;
  const json base = Check(WriteCfg(*solved_), &code);
  ASSERT_EQ(code, 0);
  std::map<int, json> base_by_line;
  for (const json& l : base["lines"]) base_by_line[l["line"].get<int>()] = l;

  const std::vector<CfgLimb> limbs = CfgLimbs(*solved_, target_->skeleton);
  const std::vector<Transform> rest_world = RestWorld(target_->skeleton);
  int chosen = -1;
  for (size_t i = 0; i < solved_->lines.size() && chosen < 0; ++i) {
    int count = 0;
    for (const CfgLimb& limb : limbs) count += limb.line == static_cast<int>(i);
    if (count == 1) chosen = static_cast<int>(i);
  }
  ASSERT_GE(chosen, 0);
  Cfg hand = *solved_;
  CfgLine& t_line = hand.lines[chosen];
  Vec3 o = Vec3::Zero();
  std::vector<const CfgLimb*> own_limbs;
  for (const CfgLimb& limb : limbs) {
    if (limb.line != chosen) continue;
    o = (rest_world[t_line.target].rotation.conjugate() *
         (rest_world[limb.target_to].translation - rest_world[limb.target_from].translation))
            .normalized();
    own_limbs.push_back(&limb);
  }
  const double alpha = DegToRad(30.0);
  const Mat3 twist = Eigen::AngleAxisd(alpha, o).toRotationMatrix();
  const Mat3 want_p = t_line.Pose() * twist, want_f = twist.transpose() * t_line.Fix();
  t_line.pose_b = TorqueToEuler(TorqueEulerMatrix(t_line.pose_b) * twist);
  t_line.fix_a = TorqueToEuler(twist.transpose() * TorqueEulerMatrix(t_line.fix_a));
  ASSERT_LT(RadToDeg(AngleBetween(Quat(t_line.Pose()), Quat(want_p))), 1e-6);
  ASSERT_LT(RadToDeg(AngleBetween(Quat(t_line.Fix()), Quat(want_f))), 1e-6);
  for (const CfgLimb* limb : own_limbs) {
    CfgLine& c_line = hand.lines[limb->child_line];
    Mat3 u = Mat3::Identity();  // rest rotations strictly between T and c, top down
    for (int a = target_->skeleton.parents[c_line.target]; a != t_line.target; a = target_->skeleton.parents[a]) {
      u = target_->skeleton.rest_local[a].rotation.toRotationMatrix() * u;
    }
    const Mat3 d = target_->skeleton.rest_local[c_line.target].rotation.toRotationMatrix();
    const Mat3 want = d.transpose() * u.transpose() * twist.transpose() * u * d * c_line.Pose();
    c_line.pose_a = EulerDeg{};
    c_line.pose_b = TorqueToEuler(want);
    ASSERT_LT(RadToDeg(AngleBetween(Quat(c_line.Pose()), Quat(want))), 1e-6);
  }
  const json j = Check(WriteCfg(hand), &code);
  EXPECT_EQ(code, 0) << j.dump(1);
  for (const json& l : j["lines"]) {
    EXPECT_FALSE(l["over"].get<bool>()) << l.dump();
    // The same world motion: the applied errors are those of the solved cfg.
    const json& b = base_by_line[l["line"].get<int>()];
    if (b["applied_mean_deg"].is_number()) {
      EXPECT_NEAR(l["applied_mean_deg"].get<double>(), b["applied_mean_deg"].get<double>(), 0.01) << l.dump();
    }
  }
  // The re-twisted line is a different line (vs solved sees the 30 degrees of twist).
  EXPECT_NEAR(j["lines"][chosen]["solved_delta_deg"].get<double>(), 30.0, 0.05);
}

TEST_F(CheckTest, StructuralProblemsWithLineNumbers) {
  // Lines: 1 comment, 2.. the solved lines, then the bad ones.
  std::string text = WriteCfg(*solved_);
  const int first_bad = static_cast<int>(solved_->lines.size()) + 2;
  const CfgLine& some = solved_->lines[1];
  text += "garbage\n";                                                       // first_bad
  text += "1;2;(0,0,0);(0,0\n";                                              // +1
  text += "999;" + std::to_string(some.target == 0 ? 1 : 0) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";  // +2
  text += std::to_string(some.source) + ";999;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";                   // +3
  text += std::to_string(some.source) + ";" + std::to_string(some.target) + ";(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";  // +4
  int code = -1;
  const json j = Check(text, &code);
  EXPECT_EQ(code, 2) << j.dump(1);
  std::map<int, std::set<std::string>> kinds;
  for (const json& p : j["problems"]) kinds[p["line"].get<int>()].insert(p["kind"].get<std::string>());
  EXPECT_TRUE(kinds[first_bad].count("parse"));
  EXPECT_TRUE(kinds[first_bad + 1].count("parse"));
  EXPECT_TRUE(kinds[first_bad + 2].count("source-index"));
  EXPECT_TRUE(kinds[first_bad + 3].count("target-index"));
  EXPECT_TRUE(kinds[first_bad + 4].count("duplicate-target"));
  // Only those lines have structural problems.
  for (const auto& [line, k] : kinds) {
    if (line < first_bad) {
      for (const std::string& kind : k) EXPECT_TRUE(kind == "missing" || kind == "solve") << line << " " << kind;
    }
  }
  // Parse messages name the file and line.
  for (const json& p : j["problems"]) {
    if (p["kind"] == "parse") {
      EXPECT_NE(p["message"].get<std::string>().find("hand.cfg:" + std::to_string(p["line"].get<int>())),
                std::string::npos)
          << p.dump();
    }
  }
}

TEST_F(CheckTest, SwappedLegsAreImplausibleRoles) {
  Cfg hand = *solved_;
  // Find two lines whose targets the mapping calls LeftUpperLeg / RightUpperLeg.
  Mapping mapping;
  ASSERT_TRUE(MapSkeletons(BvhSkeleton(*source_), target_->skeleton, MapOptions{}, &mapping).ok());
  int left = -1, right = -1;
  for (size_t i = 0; i < hand.lines.size(); ++i) {
    for (const BonePair& p : mapping.pairs) {
      if (p.target != hand.lines[i].target) continue;
      if (p.role == "LeftUpperLeg") left = static_cast<int>(i);
      if (p.role == "RightUpperLeg") right = static_cast<int>(i);
    }
  }
  ASSERT_GE(left, 0);
  ASSERT_GE(right, 0);
  std::swap(hand.lines[left].source, hand.lines[right].source);
  int code = -1;
  const json j = Check(WriteCfg(hand), &code);
  EXPECT_EQ(code, 1) << j.dump(1);
  std::set<int> role_lines;
  for (const json& p : j["problems"]) {
    if (p["kind"] == "role") role_lines.insert(p["line"].get<int>());
  }
  EXPECT_EQ(role_lines, (std::set<int>{left + 2, right + 2}));
}

// Issue 13: `check` shows the retarget summary's measures of the cfg as applied (the floor:
// lowest leg vertex and whole mesh; planted-foot slide of source and target; hips rotation
// change), in text and JSON, with the same numbers as `retarget --report` for the solver's
// own cfg (apply's default stride included: the slide is the written output's). They never
// change the exit code: --floor none sinks Bandai's walk into CesiumMan's floor and check
// still exits as before.
TEST(CheckCli, ShowsTheRetargetMeasuresOfTheCfgAsApplied) {
  TempDir dir;
  const std::string source = SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh");
  const std::string target = SharedDataset("gltf/khronos_cesium/CesiumMan_embedded.gltf");
  const std::string cfg = dir.File("walk.cfg"), report = dir.File("walk.json");
  const auto solve = RunCli({"retarget", source, target, "-o", dir.File("walk.bvh"), "--report", report});
  ASSERT_EQ(solve.exit_code, 0) << solve.err;
  const json solved = json::parse(testing::ReadFile(report))["measure"];
  const auto r = RunCli({"check", source, target, "--cfg", cfg, "--json"});
  ASSERT_NE(r.exit_code, 2) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.contains("measure")) << r.out;
  const json& m = j["measure"];
  ASSERT_TRUE(m["measured"].get<bool>()) << m.dump(2);
  ASSERT_TRUE(m["floor"]["min_leg"].is_number()) << m.dump(2);
  ASSERT_TRUE(m["floor"]["whole_mesh_min_leg"].is_number()) << m.dump(2);
  ASSERT_TRUE(m["hips_change_max_deg"].is_number()) << m.dump(2);
  // The cfg file holds its angles to 4 decimals: the same numbers within that rounding.
  EXPECT_NEAR(m["floor"]["min_leg"].get<double>(), solved["floor"]["min_leg"].get<double>(), 1e-5);
  EXPECT_NEAR(m["floor"]["whole_mesh_min_leg"].get<double>(), solved["floor"]["whole_mesh_min_leg"].get<double>(), 1e-5);
  EXPECT_NEAR(m["hips_change_max_deg"].get<double>(), solved["hips_change_max_deg"].get<double>(), 1e-3);
  EXPECT_NEAR(m["mean_deg"].get<double>(), solved["mean_deg"].get<double>(), 1e-3);
  ASSERT_EQ(m["feet"].size(), 2u) << m.dump(2);
  ASSERT_EQ(solved["feet"].size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    for (const char* side : {"source", "target"}) {
      const json& a = m["feet"][i][side]["slide_mean_leg_per_s"];
      ASSERT_TRUE(a.is_number()) << m.dump(2);
      EXPECT_NEAR(a.get<double>(), solved["feet"][i][side]["slide_mean_leg_per_s"].get<double>(), 1e-5);
    }
  }
  // The text shows the same lines as the retarget summary.
  const auto text = RunCli({"check", source, target, "--cfg", cfg});
  EXPECT_EQ(text.exit_code, r.exit_code);
  EXPECT_NE(text.out.find("retarget measures of the cfg as applied (scale "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("; stride: feet ("), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("  lowest leg vertex "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("whole mesh "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("  feet: "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("hips rotation change vs source max "), std::string::npos) << text.out;
  // --floor none: the plain scaled root sinks the walk, and the exit code does not change.
  const auto sunk = RunCli({"check", source, target, "--cfg", cfg, "--json", "--floor", "none"});
  EXPECT_EQ(sunk.exit_code, r.exit_code) << sunk.out;
  const json ms = json::parse(sunk.out)["measure"];
  EXPECT_LT(ms["floor"]["min_leg"].get<double>(), m["floor"]["min_leg"].get<double>() - 0.1) << ms.dump(2);
  EXPECT_LT(ms["floor"]["min_leg"].get<double>(), -0.07);
}

// `check --picture` draws the cfg as `apply` writes it with check's --floor and apply's
// defaults for the rest (app::PictureMotion, the choice apply and retarget make): --floor
// none draws the plain scaled root (Bandai's walk sinks into CesiumMan's floor), the same
// picture as the one drawn through PictureMotion with those options.
TEST(CheckCli, PictureDrawsTheMotionApplyWrites) {
  TempDir dir;
  const std::string source = SharedDataset("bvh/bandai_namco/dataset-1_walk_normal_002.bvh");
  const std::string target = SharedDataset("gltf/khronos_cesium/CesiumMan_embedded.gltf");
  const std::string cfg = dir.File("walk.cfg");
  ASSERT_EQ(RunCli({"solve", source, target, "-o", cfg}).exit_code, 0);
  const std::string lifted = dir.File("lifted.png"), plain = dir.File("plain.png");
  const auto a = RunCli({"check", source, target, "--cfg", cfg, "--picture", lifted});
  ASSERT_NE(a.exit_code, 2) << a.err;
  const auto b = RunCli({"check", source, target, "--cfg", cfg, "--picture", plain, "--floor", "none"});
  ASSERT_NE(b.exit_code, 2) << b.err;
  EXPECT_FALSE(testing::ReadFile(lifted) == testing::ReadFile(plain)) << "--floor none drew the lifted root";

  RawBvh walk;
  std::string note;
  ASSERT_TRUE(app::LoadSolveSource(source, "", "auto", &walk, &note).ok());
  Rig rig;
  ASSERT_TRUE(LoadRig(target, RigLoadOptions{}, &rig).ok());
  Mat3 c;
  ASSERT_TRUE(app::TargetAxesFromOption("auto", rig, &c).ok());
  const app::ApplyArgs defaults;
  const std::string expected = dir.File("expected.png");
  ASSERT_TRUE(render::WriteRetargetPictureFromCfgText(
                  expected, walk, rig, testing::ReadFile(cfg), cfg, c, false, source,
                  app::PictureMotion("none", false, defaults.feet, defaults.root_motion, defaults.stride, target),
                  app::PictureMeasurePairs())
                  .ok());
  EXPECT_TRUE(testing::ReadFile(plain) == testing::ReadFile(expected)) << "not the motion apply --floor none writes";
}

// Without a skinned mesh (a BVH target) the floor is "not measured" with the reason, in text
// and JSON (null), never 0; a cfg that cannot be applied has no measures, and says why.
TEST(CheckCli, MeasuresThatCannotBeComputedSaySo) {
  TempDir dir;
  const std::string source = SharedDataset("bvh/assimp_cmu/01_01.bvh");
  const std::string cfg = dir.File("self.cfg");
  ASSERT_EQ(RunCli({"solve", source, source, "-o", cfg}).exit_code, 0);
  const auto r = RunCli({"check", source, source, "--cfg", cfg, "--json"});
  ASSERT_NE(r.exit_code, 2) << r.err;
  const json m = json::parse(r.out)["measure"];
  ASSERT_TRUE(m["measured"].get<bool>()) << m.dump(2);
  EXPECT_TRUE(m["floor"]["min_leg"].is_null()) << m.dump(2);
  EXPECT_NE(m["floor"]["how"].get<std::string>().find("no skin"), std::string::npos) << m.dump(2);
  const auto text = RunCli({"check", source, source, "--cfg", cfg});
  EXPECT_NE(text.out.find("  lowest leg vertex: not measured: no skin"), std::string::npos) << text.out;
  std::string bad = testing::ReadFile(cfg);
  bad += "0;999;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n";  // a target index past the rig: apply refuses it
  WriteFile(dir.File("bad.cfg"), bad);
  const auto refused = RunCli({"check", source, source, "--cfg", dir.File("bad.cfg"), "--json"});
  EXPECT_EQ(refused.exit_code, 2);
  const json mr = json::parse(refused.out)["measure"];
  EXPECT_FALSE(mr["measured"].get<bool>());
  EXPECT_NE(mr["why_not"].get<std::string>().find("cannot be applied"), std::string::npos) << mr.dump(2);
}

// Issue 15 item 13: a cfg without a bone line is what `apply` refuses (exit 2, on stderr);
// a missing line is a problem the check found (exit 1); counts are singular when one.
TEST(CheckCli, EmptyCfgIsBadInputAndSaysSoOnStderr) {
  TempDir dir;
  const std::string source = SharedDataset("bvh/biovision_classic/example1.bvh");
  const std::vector<std::string> empties = {"", "# only the comment line\n", "\r\r\r\r", "#\n\n# a comment\n  \n"};
  for (const std::string& text : empties) {
    WriteFile(dir.File("e.cfg"), text);
    const auto r = RunCli({"check", source, source, "--cfg", dir.File("e.cfg")});
    EXPECT_EQ(r.exit_code, 2) << ::testing::PrintToString(text) << r.out;
    EXPECT_NE(r.err.find("e.cfg: expected at least one bone line"), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find(" 1 problems"), std::string::npos) << r.out;
  }
}

TEST_F(CheckTest, MissingLineIsExit1WithSingularCount) {
  Cfg hand = *solved_;
  hand.lines.pop_back();
  WriteFile(dir_.File("hand.cfg"), WriteCfg(hand));
  const auto r = RunCli({"check", *source_path_, *target_path_, "--cfg", dir_.File("hand.cfg")});
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("missing: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", 1 problem\n"), std::string::npos) << r.out;
}

// Item 18: parse errors (exit 2) go to stderr, with file and line.
TEST_F(CheckTest, ParseErrorsGoToStderr) {
  std::string text = WriteCfg(*solved_);
  const int bad_line = static_cast<int>(solved_->lines.size()) + 2;
  text += "garbage\n";
  WriteFile(dir_.File("hand.cfg"), text);
  const auto r = RunCli({"check", *source_path_, *target_path_, "--cfg", dir_.File("hand.cfg"), "--json"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("hand.cfg:" + std::to_string(bad_line) + ":"), std::string::npos) << r.err;
  EXPECT_FALSE(json::parse(r.out, nullptr, false).is_discarded()) << "stdout stays the JSON report";
}

// Item 14: check's time was quadratic in the number of lines (80k blank lines: 18-26 s).
TEST_F(CheckTest, TimeIsLinearInTheLineCount) {
  app::CheckOptions options;
  ASSERT_TRUE(app::TargetAxesFromOption("auto", *target_, &options.target_from_source_axes).ok());
  const std::string cfg = WriteCfg(*solved_);
  auto time_of = [&](const std::string& text, app::CheckReport* report) {
    report->cfg_path = "big.cfg";
    const auto start = std::chrono::steady_clock::now();
    EXPECT_TRUE(app::CheckCfg(*source_, *target_, text, options, report).ok());
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  app::CheckReport small, big;
  const double small_s = time_of(cfg, &small);
  constexpr int kFiller = 40000;  // before the fix 100,000 such lines took 161 s here
  std::string text = cfg;
  for (int i = 0; i < kFiller; ++i) text += i % 2 ? "\n" : "# note\n";
  text += "garbage\n";
  const double big_s = time_of(text, &big);
  // Linear: ~10 ms for the filler; quadratic took tens of seconds.
  EXPECT_LT(big_s - small_s, 3.0) << small_s << " s without the filler, " << big_s << " s with it";
  const int last = static_cast<int>(solved_->lines.size()) + 1 + kFiller + 1;
  ASSERT_FALSE(big.problems.empty());
  EXPECT_EQ(big.problems.back().line_number, last);
  EXPECT_EQ(big.problems.back().message.rfind("big.cfg:" + std::to_string(last) + ":", 0), 0u) << big.problems.back().message;
  EXPECT_EQ(big.lines.size(), small.lines.size());
}

TEST(CheckCli, BadInputIsExit2) {
  TempDir dir;
  WriteFile(dir.File("x.cfg"), "#\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\n");
  const std::string source = SharedDataset("bvh/biovision_classic/example1.bvh");
  EXPECT_EQ(RunCli({"check", dir.File("missing.bvh"), source, "--cfg", dir.File("x.cfg")}).exit_code, 2);
  EXPECT_EQ(RunCli({"check", source, source, "--cfg", dir.File("missing.cfg")}).exit_code, 2);
  EXPECT_EQ(RunCli({"check", source, source}).exit_code, 2);  // --cfg is required
}

}  // namespace
}  // namespace bvhfit
