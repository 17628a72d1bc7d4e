// The drawing layer on hand-made skeletons: images decode at the requested size, both rows
// carry both side colours, the camera puts head above feet and the character's left on the
// viewer's right in the front view, GIFs hold the requested frames and loop.
#include <gif_lib.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_util.h"
#include "tests/render_test_util.h"
#include "tools/render/render.h"

namespace bvhfit::render {
namespace {

using bvhfit::testing::FileExists;
using bvhfit::testing::TempDir;

// A stick figure facing +Z, Y-up, 1.8 units tall, arms out (T-pose). Character's left is +X.
Skeleton StickFigure() {
  Skeleton s;
  auto at = [](double x, double y, double z) { return Transform{Quat::Identity(), Vec3(x, y, z)}; };
  const int hips = s.Add("Hips", kNoParent, at(0, 1.0, 0));
  const int spine = s.Add("Spine", hips, at(0, 0.3, 0));
  const int head = s.Add("Head", spine, at(0, 0.35, 0));
  s.end_sites[head].push_back(Vec3(0, 0.15, 0));
  const int la = s.Add("LeftArm", spine, at(0.2, 0.25, 0));
  const int lh = s.Add("LeftHand", la, at(0.5, 0, 0));
  s.end_sites[lh].push_back(Vec3(0.1, 0, 0));
  const int ra = s.Add("RightArm", spine, at(-0.2, 0.25, 0));
  const int rh = s.Add("RightHand", ra, at(-0.5, 0, 0));
  s.end_sites[rh].push_back(Vec3(-0.1, 0, 0));
  const int ll = s.Add("LeftUpLeg", hips, at(0.1, 0, 0));
  const int lk = s.Add("LeftLeg", ll, at(0, -0.5, 0));
  const int lf = s.Add("LeftFoot", lk, at(0, -0.5, 0));
  s.end_sites[lf].push_back(Vec3(0, 0, 0.1));
  const int rl = s.Add("RightUpLeg", hips, at(-0.1, 0, 0));
  const int rk = s.Add("RightLeg", rl, at(0, -0.5, 0));
  const int rf = s.Add("RightFoot", rk, at(0, -0.5, 0));
  s.end_sites[rf].push_back(Vec3(0, 0, 0.1));
  return s;
}

// Frame k: the hips walk along +Z and both arms drop by 12*k degrees (about +-Z).
std::vector<Transform> Pose(const Skeleton& s, int k) {
  std::vector<Transform> local = s.rest_local;
  local[s.Find("Hips")].translation.z() += 0.3 * k;
  local[s.Find("LeftArm")].rotation = RotZ(DegToRad(-12.0 * k));
  local[s.Find("RightArm")].rotation = RotZ(DegToRad(12.0 * k));
  std::vector<Transform> world;
  LocalToWorld(s, local, &world);
  return world;
}

Scene TwoRowScene(int frames, UpAxis up = UpAxis::kY) {
  Scene scene;
  scene.title = "test";
  scene.up = up;
  const Mat3 m = up == UpAxis::kY ? Mat3::Identity() : TorqueZUpFromYUp();
  for (int t = 0; t < 2; ++t) {
    Track track;
    track.label = t == 0 ? "source" : "target";
    track.skeleton = StickFigure();
    // Source: Y-up figure taken to the drawing axes; target: already in them.
    if (t == 0) track.drawing_from_track_axes = m;
    for (int k = 0; k < frames; ++k) {
      std::vector<Transform> world = Pose(track.skeleton, k);
      if (t == 1) {
        for (Transform& w : world) w = Transform{Quat(m * w.rotation.toRotationMatrix()), m * w.translation};
      }
      track.world_from_joint.push_back(world);
    }
    scene.tracks.push_back(track);
  }
  for (int k = 0; k < frames; ++k) {
    scene.frame_numbers.push_back(10 * k);
    scene.error_deg.push_back(1.5 * k);
  }
  return scene;
}

TEST(RenderSide, NamesFromRealConventions) {
  // CMU, Daz, Biovision, Bandai, RiggedFigure, MakeHuman, MHX, Quaternius, mixamo, 3ds Max.
  for (const char* left : {"LeftUpLeg", "LHipJoint", "LThumb", "lThigh", "lShldr", "Shoulder_L", "UpperArm_L",
                           "leg_joint_L_1", "upperleg01.L", "__Clavicle_L", "Foot.L", "UpperArmL",
                           "mixamorig:LeftHand", "Bip01 L Thigh"}) {
    EXPECT_EQ(SideFromName(left), Side::kLeft) << left;
  }
  for (const char* right : {"RightUpLeg", "RHipJoint", "RFingers", "rThigh", "Hand_R", "leg_joint_R_2",
                            "upperarm02.R", "__UpLeg_R", "Palm2.R", "Bip01 R Clavicle"}) {
    EXPECT_EQ(SideFromName(right), Side::kRight) << right;
  }
  for (const char* centre : {"Hips", "LowerBack", "Spine1", "Head", "Neck1", "torso_joint_1", "joint_Root", "Body",
                             "Bone", "CS_BVH", "root"}) {
    EXPECT_EQ(SideFromName(centre), Side::kCenter) << centre;
  }
}

TEST(RenderSide, ChildrenInheritAndPositionFallback) {
  Skeleton named = StickFigure();
  const int toe = named.Add("Toe", named.Find("LeftFoot"), Transform{Quat::Identity(), Vec3(0, 0, 0.1)});
  const std::vector<Side> sides = ClassifySides(named, UpAxis::kY);
  EXPECT_EQ(sides[toe], Side::kLeft);
  EXPECT_EQ(sides[named.Find("Head")], Side::kCenter);

  // Unnamed copy (CesiumMan style): +X is left for a Y-up skeleton.
  Skeleton unnamed = StickFigure();
  for (int i = 0; i < unnamed.size(); ++i) unnamed.names[i] = "joint" + std::to_string(i);
  const std::vector<Side> by_position = ClassifySides(unnamed, UpAxis::kY);
  EXPECT_EQ(by_position[named.Find("LeftHand")], Side::kLeft);
  EXPECT_EQ(by_position[named.Find("RightFoot")], Side::kRight);
  EXPECT_EQ(by_position[named.Find("Head")], Side::kCenter);
}

// The PNG of `scene` (width x height px, `view`) and where its joints landed.
DrawnGeometry DrawPng(const Scene& scene, int width, int height, View view = View::kFront, std::string* png = nullptr) {
  RenderOptions options;
  options.width_px = width;
  options.height_px = height;
  options.view = view;
  std::string bytes;
  DrawnGeometry geometry;
  EXPECT_TRUE(RenderPngToBytes(scene, options, &bytes, &geometry).ok());
  if (png) *png = bytes;
  return geometry;
}

TEST(RenderPng, DecodesAtRequestedSizeWithBothColoursInBothRows) {
  const Scene scene = TwoRowScene(6);
  std::string png;
  const DrawnGeometry geometry = DrawPng(scene, 900, 420, View::kFront, &png);
  Image image;
  ASSERT_TRUE(DecodePng(png, &image));
  EXPECT_EQ(image.width, 900);
  EXPECT_EQ(image.height, 420);
  ASSERT_EQ(geometry.tracks.size(), 2u);
  EXPECT_LE(geometry.tracks[0].y1, geometry.tracks[1].y0) << "source row above target row";
  for (int row = 0; row < 2; ++row) {
    EXPECT_GT(CountColour(image, geometry.tracks[row], kLeftColour), 50) << "row " << row;
    EXPECT_GT(CountColour(image, geometry.tracks[row], kRightColour), 50) << "row " << row;
    EXPECT_GT(CountColour(image, geometry.tracks[row], kCenterColour), 20) << "row " << row;
  }
}

// Checks, in every cell of every row, what a person expects of a front view: head above
// the feet, the figure's left hand on the viewer's right, and each joint inside its row.
void ExpectFrontViewGeometry(const Scene& scene, const DrawnGeometry& geometry) {
  const Skeleton& s = scene.tracks[0].skeleton;
  const int head = s.Find("Head"), lf = s.Find("LeftFoot"), rf = s.Find("RightFoot");
  const int lh = s.Find("LeftHand"), rh = s.Find("RightHand");
  for (size_t t = 0; t < geometry.tracks.size(); ++t) {
    const DrawnTrack& dt = geometry.tracks[t];
    ASSERT_EQ(dt.joint_px.size(), scene.frame_numbers.size());
    for (size_t f = 0; f < dt.joint_px.size(); ++f) {
      const auto& px = dt.joint_px[f];
      EXPECT_LT(px[head].y(), px[lf].y()) << "track " << t << " frame " << f;
      EXPECT_LT(px[head].y(), px[rf].y()) << "track " << t << " frame " << f;
      EXPECT_GT(px[lh].x(), px[rh].x()) << "track " << t << " frame " << f;
      for (const auto& p : px) {
        EXPECT_GE(p.y(), dt.y0);
        EXPECT_LE(p.y(), dt.y1);
      }
    }
  }
}

TEST(RenderPng, FrontViewPutsHeadUpAndLeftOnViewersRight) {
  for (UpAxis up : {UpAxis::kY, UpAxis::kZ}) {
    const Scene scene = TwoRowScene(5, up);
    ExpectFrontViewGeometry(scene, DrawPng(scene, 800, 400));
  }
}

TEST(RenderPng, SameCameraForBothRows) {
  // Identical figures in both rows must land at the same place within their cells.
  const Scene scene = TwoRowScene(4, UpAxis::kZ);
  for (View view : {View::kFront, View::kSide, View::kTop, View::kThreeQuarter}) {
    const DrawnGeometry geometry = DrawPng(scene, 800, 400, view);
    ASSERT_EQ(geometry.tracks.size(), 2u) << ViewName(view);
    const double row_offset = geometry.tracks[1].y0 - geometry.tracks[0].y0;
    for (size_t f = 0; f < 4; ++f) {
      for (size_t j = 0; j < geometry.tracks[0].joint_px[f].size(); ++j) {
        const Eigen::Vector2d a = geometry.tracks[0].joint_px[f][j];
        const Eigen::Vector2d b = geometry.tracks[1].joint_px[f][j];
        EXPECT_NEAR(a.x(), b.x(), 1e-6) << ViewName(view);
        EXPECT_NEAR(a.y() + row_offset, b.y(), 1.0) << ViewName(view);
      }
    }
  }
}

TEST(RenderPng, SideAndTopViewsTurnTheCamera) {
  const Scene scene = TwoRowScene(3);
  const Skeleton& s = scene.tracks[0].skeleton;
  const DrawnGeometry side = DrawPng(scene, 600, 400, View::kSide), top = DrawPng(scene, 600, 400, View::kTop);
  ASSERT_FALSE(side.tracks.empty());
  ASSERT_FALSE(top.tracks.empty());
  // Side view from the figure's left: the hands overlap horizontally (the arms are along
  // the view direction at frame 0), the toes (End Sites, not joints) aside, head still up.
  const auto& p = side.tracks[0].joint_px[0];
  EXPECT_NEAR(p[s.Find("LeftHand")].x(), p[s.Find("RightHand")].x(), 1e-6);
  EXPECT_LT(p[s.Find("Head")].y(), p[s.Find("LeftFoot")].y());
  // Top view: the arms span the picture's width, the head is in the middle.
  const auto& q = top.tracks[0].joint_px[0];
  EXPECT_GT(q[s.Find("LeftHand")].x(), q[s.Find("Head")].x() + 10);
  EXPECT_LT(q[s.Find("RightHand")].x(), q[s.Find("Head")].x() - 10);
}

TEST(RenderPng, RejectsBadScenesWithoutWritingAFile) {
  TempDir dir;
  RenderOptions options;
  Scene scene = TwoRowScene(3);
  scene.tracks[1].world_from_joint.pop_back();
  EXPECT_FALSE(RenderToFile(scene, options, dir.File("a.png")).ok());
  scene = TwoRowScene(3);
  scene.tracks[0].world_from_joint[1][2].translation.x() = std::nan("");
  const Status nan_status = RenderToFile(scene, options, dir.File("b.png"));
  EXPECT_FALSE(nan_status.ok());
  EXPECT_NE(nan_status.message().find("not finite"), std::string::npos) << nan_status.message();
  scene = TwoRowScene(3);
  EXPECT_FALSE(RenderToFile(scene, options, dir.File("c.jpg")).ok());
  options.width_px = 100;  // 3 cells of ~29 px fit; 40 do not
  scene = TwoRowScene(40);
  EXPECT_FALSE(RenderToFile(scene, options, dir.File("d.png")).ok());
  for (const char* name : {"a.png", "b.png", "c.jpg", "d.png"}) EXPECT_FALSE(FileExists(dir.File(name))) << name;
}

TEST(RenderGif, HasRequestedFramesSizeDelayAndLoops) {
  Scene scene = TwoRowScene(7);
  scene.gif_frame_time_s = 0.04;  // 4/100 s
  RenderOptions options;
  options.width_px = 320;
  options.height_px = 200;
  std::string gif_bytes;
  DrawnGeometry geometry;
  ASSERT_TRUE(RenderGifToBytes(scene, options, &gif_bytes, &geometry).ok());
  ASSERT_EQ(geometry.tracks.size(), 2u);
  EXPECT_LE(geometry.tracks[0].x1, geometry.tracks[1].x0 + 1e-9) << "source panel left of target";

  GifReader reader{&gif_bytes};
  int error = 0;
  GifFileType* gif = DGifOpen(&reader, ReadGif, &error);
  ASSERT_NE(gif, nullptr) << GifErrorString(error);
  ASSERT_EQ(DGifSlurp(gif), GIF_OK) << GifErrorString(gif->Error);
  EXPECT_EQ(gif->ImageCount, 7);
  EXPECT_EQ(gif->SWidth, 320);
  EXPECT_EQ(gif->SHeight, 200);
  bool loops = false;
  const SavedImage& first = gif->SavedImages[0];
  for (int i = 0; i + 1 < first.ExtensionBlockCount; ++i) {
    const ExtensionBlock& b = first.ExtensionBlocks[i];
    if (b.Function == APPLICATION_EXT_FUNC_CODE && b.ByteCount == 11 &&
        std::memcmp(b.Bytes, "NETSCAPE2.0", 11) == 0) {
      const ExtensionBlock& sub = first.ExtensionBlocks[i + 1];
      loops = sub.ByteCount == 3 && sub.Bytes[0] == 1 && sub.Bytes[1] == 0 && sub.Bytes[2] == 0;
    }
  }
  EXPECT_TRUE(loops) << "NETSCAPE2.0 loop-forever block";
  for (int i = 0; i < gif->ImageCount; ++i) {
    GraphicsControlBlock gcb;
    ASSERT_EQ(DGifSavedExtensionToGCB(gif, i, &gcb), GIF_OK);
    EXPECT_EQ(gcb.DelayTime, 4) << "frame " << i;
  }
  // Both side colours are in both panels of a frame (palette within a few levels).
  const ColorMapObject* map = gif->SColorMap;
  ASSERT_NE(map, nullptr);
  const std::vector<GifByteType> frame3 = CompositeGifFrame(gif, 3);
  EXPECT_EQ(gif->SavedImages[0].ImageDesc.Width, 320) << "the first frame covers the screen";
  for (int p = 0; p < 2; ++p) {
    int left = 0, right = 0;
    for (int y = static_cast<int>(geometry.tracks[p].y0); y < static_cast<int>(geometry.tracks[p].y1); ++y) {
      for (int x = static_cast<int>(geometry.tracks[p].x0); x < static_cast<int>(geometry.tracks[p].x1); ++x) {
        const GifColorType c = map->Colors[frame3[y * 320 + x]];
        const std::uint32_t px = (c.Red << 16) | (c.Green << 8) | c.Blue;
        left += Near(px, kLeftColour, 8);
        right += Near(px, kRightColour, 8);
      }
    }
    EXPECT_GT(left, 10) << "panel " << p;
    EXPECT_GT(right, 10) << "panel " << p;
  }
  int close_error = 0;
  DGifCloseFile(gif, &close_error);
}

TEST(RenderFrames, ParseAndResolve) {
  FrameSelection sel;
  std::vector<std::int64_t> frames;
  ASSERT_TRUE(ParseFrameSelection("0:10:2", &sel).ok());
  ASSERT_TRUE(ResolveFrames(sel, 100, 1 / 30.0, true, &frames).ok());
  EXPECT_EQ(frames, (std::vector<std::int64_t>{0, 2, 4, 6, 8}));
  ASSERT_TRUE(ParseFrameSelection("-1", &sel).ok());
  ASSERT_TRUE(ResolveFrames(sel, 100, 1 / 30.0, true, &frames).ok());
  EXPECT_EQ(frames, (std::vector<std::int64_t>{99}));
  ASSERT_TRUE(ParseFrameSelection("90::5", &sel).ok());
  ASSERT_TRUE(ResolveFrames(sel, 100, 1 / 30.0, true, &frames).ok());
  EXPECT_EQ(frames, (std::vector<std::int64_t>{90, 95}));
  ASSERT_TRUE(ParseFrameSelection(":-90:3", &sel).ok());
  ASSERT_TRUE(ResolveFrames(sel, 100, 1 / 30.0, true, &frames).ok());
  EXPECT_EQ(frames, (std::vector<std::int64_t>{0, 3, 6, 9}));
  // Automatic sheet: 8 frames, first and last included (2752 frames: steps of 2751/7).
  ASSERT_TRUE(ParseFrameSelection("::", &sel).ok());
  ASSERT_TRUE(ResolveFrames(sel, 2752, 1 / 120.0, true, &frames).ok());
  ASSERT_EQ(frames.size(), 8u);
  EXPECT_EQ(frames.front(), 0);
  EXPECT_EQ(frames.back(), 2751);
  EXPECT_EQ(frames[1], 393);  // round(2751 / 7) = round(393.0)
  // Automatic GIF of a 120 fps clip: every 5th frame (120 / 25 = 4.8).
  ASSERT_TRUE(ResolveFrames(sel, 100, 1 / 120.0, false, &frames).ok());
  EXPECT_EQ(frames.size(), 20u);
  EXPECT_EQ(frames[1], 5);

  for (const char* bad : {"a:b", "1:2:3:4", "0:10:0", "0:10:-1", "", "1.5"}) {
    EXPECT_FALSE(ParseFrameSelection(bad, &sel).ok()) << bad;
  }
  ASSERT_TRUE(ParseFrameSelection("50:40", &sel).ok());
  EXPECT_FALSE(ResolveFrames(sel, 100, 1 / 30.0, true, &frames).ok());
  ASSERT_TRUE(ParseFrameSelection("200:", &sel).ok());
  EXPECT_FALSE(ResolveFrames(sel, 100, 1 / 30.0, true, &frames).ok());
}

}  // namespace
}  // namespace bvhfit::render
