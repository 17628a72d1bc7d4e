// The classic cfg: Torque's Euler matrix, its toEuler, the reader and the writer.
// Expected values are worked out by hand in the comments, not taken from the code.
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "cfg/cfg.h"
#include "tests/test_util.h"

namespace bvhfit {
namespace {

using testing::TempDir;

void ExpectVecNear(const Vec3& a, const Vec3& b, double tol = 1e-12) {
  EXPECT_LT((a - b).norm(), tol) << "a=" << a.transpose() << " b=" << b.transpose();
}

TEST(TorqueEuler, ArmOutBecomesArmDown) {
  // Spec: M(0,90,0) = Ry(-90). Ry(t) = [[c,0,s],[0,1,0],[-s,0,c]], c = 0, s = -1:
  // rows (0,0,-1), (0,1,0), (1,0,0); times (-1,0,0) gives (0,0,-1).
  ExpectVecNear(TorqueEulerMatrix({0, 90, 0}) * Vec3(-1, 0, 0), Vec3(0, 0, -1));
}

TEST(TorqueEuler, EveryAngleIsNegated) {
  // M(90,0,0) = Rx(-90): (0,1,0) -> (0, cos(-90), sin(-90)) = (0,0,-1).
  ExpectVecNear(TorqueEulerMatrix({90, 0, 0}) * Vec3(0, 1, 0), Vec3(0, 0, -1));
  // M(0,0,90) = Rz(-90): (1,0,0) -> (cos(-90), sin(-90), 0) = (0,-1,0).
  ExpectVecNear(TorqueEulerMatrix({0, 0, 90}) * Vec3(1, 0, 0), Vec3(0, -1, 0));
}

TEST(TorqueEuler, OrderIsYThenXThenZ) {
  // M(90,90,0) = Ry(-90) * Rx(-90). Rx(-90) takes (0,1,0) to (0,0,-1); Ry(-90) (rows
  // (0,0,-1),(0,1,0),(1,0,0)) takes that to (1,0,0). The other order would give (0,0,-1).
  ExpectVecNear(TorqueEulerMatrix({90, 90, 0}) * Vec3(0, 1, 0), Vec3(1, 0, 0));
  // M(0,90,90) = Ry(-90) * Rz(-90): (0,1,0) -> Rz(-90) -> (1,0,0) -> Ry(-90) -> (0,0,1).
  ExpectVecNear(TorqueEulerMatrix({0, 90, 90}) * Vec3(0, 1, 0), Vec3(0, 0, 1));
}

double WrapDeg(double d) {
  while (d > 180) d -= 360;
  while (d <= -180) d += 360;
  return d;
}

TEST(TorqueEuler, ToEulerInvertsTheMatrixForXBelow90) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x_deg(-89.5, 89.5), yz_deg(-179.5, 179.5);
  for (int trial = 0; trial < 2000; ++trial) {
    const EulerDeg e{x_deg(rng), yz_deg(rng), yz_deg(rng)};
    const EulerDeg back = TorqueToEuler(TorqueEulerMatrix(e));
    EXPECT_NEAR(back.x, e.x, 1e-9);
    EXPECT_NEAR(WrapDeg(back.y - e.y), 0.0, 1e-9);
    EXPECT_NEAR(WrapDeg(back.z - e.z), 0.0, 1e-9);
  }
}

TEST(TorqueEuler, MatrixOfToEulerIsTheSameRotationForAnyRotation) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 2000; ++trial) {
    const Quat q = Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
    const Mat3 m = q.toRotationMatrix();
    EXPECT_LT((TorqueEulerMatrix(TorqueToEuler(m)) - m).norm(), 1e-9);
  }
}

TEST(TorqueEuler, GimbalLockBranch) {
  // x = +-90: y is set to 0 and z absorbs the rest; the rotation must survive.
  for (double x : {90.0, -90.0}) {
    const Mat3 m = TorqueEulerMatrix({x, 30, 40});
    const EulerDeg e = TorqueToEuler(m);
    EXPECT_NEAR(e.x, x, 1e-6);
    EXPECT_EQ(e.y, 0.0);
    EXPECT_LT((TorqueEulerMatrix(e) - m).norm(), 1e-9);
  }
}

TEST(CfgRead, BlogLeftArmLines) {
  // The blog's left-arm chain for globally aligned target axes: shoulder P = M(0,90,0),
  // F = M(0,-90,0); elbow and wrist P = I, F = M(0,-90,0).
  const std::string text =
      "# left arm, from the blog\n"
      "10;30;(0.0,90.0,0.0);(0.0,0.0,0.0);(0.0,-90.0,0.0);(0.0,0.0,0.0);\n"
      "11;31;(0.0,0.0,0.0);(0.0,0.0,0.0);(0.0,-90.0,0.0);(0.0,0.0,0.0);\n"
      "12;32;(0.0,0.0,0.0);(0.0,0.0,0.0);(0.0,-90.0,0.0);(0.0,0.0,0.0);\n";
  Cfg cfg;
  ASSERT_TRUE(ParseCfg(text, "arm.cfg", &cfg).ok());
  EXPECT_EQ(cfg.comment, "# left arm, from the blog");
  ASSERT_EQ(cfg.lines.size(), 3u);
  EXPECT_EQ(cfg.lines[0].source, 10);
  EXPECT_EQ(cfg.lines[0].target, 30);
  EXPECT_EQ(cfg.lines[0].line_number, 2);
  EXPECT_EQ(cfg.lines[2].line_number, 4);
  // Shoulder bvhPose: arm out (-1,0,0) -> arm down (0,0,-1).
  ExpectVecNear(cfg.lines[0].Pose() * Vec3(-1, 0, 0), Vec3(0, 0, -1));
  // axesFix M(0,-90,0) = Ry(90): rows (0,0,1),(0,1,0),(-1,0,0): (-1,0,0) -> (0,0,1),
  // so the shoulder's P*F is the identity and F undoes P.
  ExpectVecNear(cfg.lines[0].Fix() * Vec3(-1, 0, 0), Vec3(0, 0, 1));
  EXPECT_LT((cfg.lines[0].Pose() * cfg.lines[0].Fix() - Mat3::Identity()).norm(), 1e-12);
  EXPECT_LT((cfg.lines[1].Pose() - Mat3::Identity()).norm(), 1e-12);
  EXPECT_LT((cfg.lines[2].Fix() - cfg.lines[0].Fix()).norm(), 1e-12);
}

TEST(CfgRead, FirstLineIsAlwaysSkippedEvenWhenItLooksLikeData) {
  Cfg cfg;
  ASSERT_TRUE(ParseCfg("0;0;(1,2,3);(0,0,0);(0,0,0);(0,0,0);\n5;6;(1,2,3);(4,5,6);(7,8,9);(10,11,12);\n",
                       "a.cfg", &cfg)
                  .ok());
  ASSERT_EQ(cfg.lines.size(), 1u);
  EXPECT_EQ(cfg.lines[0].source, 5);
  EXPECT_EQ(cfg.lines[0].fix_b.z, 12.0);
}

TEST(CfgRead, LenientOnSpacesCrlfMissingSemicolonAndBlankLines) {
  const std::string text =
      "header\r\n"
      "  3 ; 4 ; ( 1.5 , -2 , +3e1 ) ; (0,0,0);(0,0,0);(0,0,0)\r\n"
      "\r\n"
      "# a comment line\r\n"
      "\t7;8;(0,0,0);(0,0,0);(0,0,0);(.5,1.,-0.25); // trailing note\r\n";
  Cfg cfg;
  const Status s = ParseCfg(text, "b.cfg", &cfg);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(cfg.comment, "header");
  ASSERT_EQ(cfg.lines.size(), 2u);
  EXPECT_EQ(cfg.lines[0].source, 3);
  EXPECT_EQ(cfg.lines[0].target, 4);
  EXPECT_EQ(cfg.lines[0].pose_a.x, 1.5);
  EXPECT_EQ(cfg.lines[0].pose_a.y, -2.0);
  EXPECT_EQ(cfg.lines[0].pose_a.z, 30.0);
  EXPECT_EQ(cfg.lines[1].line_number, 5);
  EXPECT_EQ(cfg.lines[1].fix_b.x, 0.5);
  EXPECT_EQ(cfg.lines[1].fix_b.y, 1.0);
  EXPECT_EQ(cfg.lines[1].fix_b.z, -0.25);
}

TEST(CfgRead, ErrorsNameFileLineAndColumn) {
  struct Case {
    std::string line;
    std::string expected_prefix;
  };
  // Columns counted by hand, 1-based.
  const Case cases[] = {
      // "0;1;(0,0,0);(0,0,0);(0,0,0)" is 27 characters; the missing ';' is at column 28.
      {"0;1;(0,0,0);(0,0,0);(0,0,0)(0,0,0);", "c.cfg:2:28: expected ';'"},
      {"1;x;(0,0,0);(0,0,0);(0,0,0);(0,0,0);", "c.cfg:2:3: expected an integer (target node index)"},
      {"1;2;(0,0);(0,0,0);(0,0,0);(0,0,0);", "c.cfg:2:9: expected ','"},
      {"1;2;(0,0,nan);(0,0,0);(0,0,0);(0,0,0);", "c.cfg:2:10: expected a number"},
      {"1;2;(0,0,0);(0,0,0);(0,0,0);", "c.cfg:2:29: expected '('"},
      {"1;2;(0,0,0);(0,0,0);(0,0,0);(0,0,0); junk", "c.cfg:2:38: expected the end of the line"},
      {"99999999999;2;(0,0,0);(0,0,0);(0,0,0);(0,0,0);", "c.cfg:2:1: expected an integer (source bone index) that"},
  };
  for (const Case& c : cases) {
    Cfg cfg;
    const Status s = ParseCfg("#\n" + c.line + "\n", "c.cfg", &cfg);
    ASSERT_FALSE(s.ok()) << c.line;
    EXPECT_EQ(s.message().rfind(c.expected_prefix, 0), 0u) << s.message();
  }
}

TEST(CfgWrite, ExactTorqueShape) {
  Cfg cfg;
  cfg.comment = "# made by hand";
  CfgLine line;
  line.source = 10;
  line.target = 30;
  line.pose_a = {0, 90, 0};
  line.fix_a = {0, -90, 0};
  line.fix_b = {-0.00001, 1e-7, 12.345678};  // rounds to 0 (no "-0.0000") and 12.3457
  cfg.lines.push_back(line);
  EXPECT_EQ(WriteCfg(cfg),
            "# made by hand\n"
            "10;30;(0.0000,90.0000,0.0000);(0.0000,0.0000,0.0000);(0.0000,-90.0000,0.0000);"
            "(0.0000,0.0000,12.3457);\n");
}

TEST(CfgWrite, TorqueSscanfReadsEveryLineWeWrite) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> deg(-180, 180);
  Cfg cfg;
  cfg.comment = "# random";
  for (int i = 0; i < 50; ++i) {
    CfgLine line;
    line.source = i;
    line.target = 100 - i;
    for (EulerDeg* e : {&line.pose_a, &line.pose_b, &line.fix_a, &line.fix_b}) *e = {deg(rng), deg(rng), deg(rng)};
    cfg.lines.push_back(line);
  }
  const std::string text = WriteCfg(cfg);
  // Torque's own reading: sscanf with its format must fill all 14 fields on each line.
  size_t pos = text.find('\n') + 1;
  int index = 0;
  while (pos < text.size()) {
    const size_t end = text.find('\n', pos);
    const std::string one = text.substr(pos, end - pos);
    int s = -1, t = -1;
    float v[12];
    const int n = std::sscanf(one.c_str(), "%d;%d;(%f,%f,%f);(%f,%f,%f);(%f,%f,%f);(%f,%f,%f);", &s, &t, &v[0], &v[1],
                              &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8], &v[9], &v[10], &v[11]);
    EXPECT_EQ(n, 14) << one;
    EXPECT_EQ(s, cfg.lines[index].source);
    EXPECT_NEAR(v[11], cfg.lines[index].fix_b.z, 1e-4);
    pos = end + 1;
    ++index;
  }
  EXPECT_EQ(index, 50);
  // And our reader returns the same rotations (to the written precision).
  Cfg back;
  ASSERT_TRUE(ParseCfg(text, "r.cfg", &back).ok());
  ASSERT_EQ(back.lines.size(), cfg.lines.size());
  for (size_t i = 0; i < back.lines.size(); ++i) {
    EXPECT_EQ(back.lines[i].target, cfg.lines[i].target);
    EXPECT_LT((back.lines[i].Pose() - cfg.lines[i].Pose()).norm(), 1e-5);
    EXPECT_LT((back.lines[i].Fix() - cfg.lines[i].Fix()).norm(), 1e-5);
  }
  EXPECT_EQ(WriteCfg(back), text);  // written numbers are a fixed point of read+write
}

TEST(CfgComment, RecordsAndRecoversProvenance) {
  CfgProvenance p;
  p.source = "walk;1.bvh";  // ';' would break the field split: it is replaced
  p.target = "Wizard.glb";
  p.target_from_source_axes = TorqueZUpFromYUp();
  p.scale = 0.0254;
  const std::string comment = MakeCfgComment(p);
  EXPECT_EQ(comment.rfind("# bvhfit cfg; source=walk_1.bvh; target=Wizard.glb; C=[[-1,0,0],[0,0,1],[0,1,0]]", 0), 0u)
      << comment;
  EXPECT_NE(comment.find("z-up, Torque"), std::string::npos);
  CfgProvenance back;
  ASSERT_TRUE(ParseCfgComment(comment, &back));
  EXPECT_EQ(back.target, "Wizard.glb");
  EXPECT_EQ(back.scale, 0.0254);
  EXPECT_EQ(back.target_from_source_axes, TorqueZUpFromYUp());
  EXPECT_FALSE(ParseCfgComment("# hand made for Kork", &back));
  // The comment survives a write and a read as the first line.
  Cfg cfg;
  cfg.comment = comment;
  Cfg read;
  ASSERT_TRUE(ParseCfg(WriteCfg(cfg), "x.cfg", &read).ok());
  EXPECT_EQ(read.comment, comment);
}

TEST(CfgLookup, MotionCfgThenDefaultCfgThenNothing) {
  TempDir dir;
  const std::string motion = dir.File("walk.bvh");
  testing::WriteFile(motion, "");
  EXPECT_EQ(FindCfgForMotion(motion), "");
  testing::WriteFile(dir.File("default.cfg"), "#\n");
  EXPECT_EQ(FindCfgForMotion(motion), dir.File("default.cfg"));
  testing::WriteFile(dir.File("walk.cfg"), "#\n");
  EXPECT_EQ(FindCfgForMotion(motion), dir.File("walk.cfg"));
}

TEST(CfgRead, MissingFileIsAnErrorNamingIt) {
  Cfg cfg;
  const Status s = ReadCfgFile("/nonexistent/x.cfg", &cfg);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/x.cfg"), std::string::npos);
}

}  // namespace
}  // namespace bvhfit
