// `render --mesh` (issue 19): linear blend skinning checked against the bind pose, and
// pixel facts of known poses of the generated demo rig (datasets/demo_rig.gltf, made by
// bvhfit-gen rig): the silhouette moves where the pose moves the joints, a raised arm
// raises the arm's silhouette, and the real rigs' meshes load and skin.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/rig.h"
#include "src/skeleton.h"
#include "tests/render_test_util.h"
#include "tests/test_util.h"
#include "tools/render/mesh.h"
#include "tools/render/render.h"

namespace bvhfit::render {
namespace {

Rig DemoRig() {
  Rig rig;
  const Status s = LoadRig(testing::SourcePath("datasets/demo_rig.gltf"), RigLoadOptions(), &rig);
  EXPECT_TRUE(s.ok()) << s.message();
  return rig;
}

// A silhouette: pixels clearly blue or red (the demo rig's left and right parts; the grid,
// ground and text are grey, the centre parts grey too).
struct Silhouette {
  int count = 0;
  double cx = 0, cy = 0;
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
};

// Inside the row's rectangle only: the legend above it has blue and red squares too.
Silhouette Find(const Image& image, const DrawnTrack& row, int x_lo, int x_hi, bool red) {
  Silhouette s;
  for (int y = std::max(0, static_cast<int>(row.y0)); y < std::min(image.height, static_cast<int>(row.y1)); ++y) {
    for (int x = std::max(0, x_lo); x < std::min(image.width, x_hi); ++x) {
      const std::uint32_t p = image.pixels[static_cast<size_t>(y) * image.width + x];
      const int r = (p >> 16) & 255, b = p & 255;
      if (red ? r - b < 30 : b - r < 30) continue;
      ++s.count;
      s.cx += x, s.cy += y;
      s.x0 = std::min(s.x0, x), s.y0 = std::min(s.y0, y);
      s.x1 = std::max(s.x1, x), s.y1 = std::max(s.y1, y);
    }
  }
  if (s.count > 0) s.cx /= s.count, s.cy /= s.count;
  return s;
}

TEST(RenderMesh, RestPoseSkinsToTheBindPositions) {
  const Rig rig = DemoRig();
  SkinnedMesh mesh;
  const Status s = LoadSkinnedMesh(rig, &mesh);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(mesh.bind_positions.size(), 192u);  // 24 boxes of 8 corners (bvhfit-gen rig), shared by 3 primitives
  EXPECT_EQ(mesh.triangles.size(), 24u * 12u);
  ASSERT_EQ(mesh.rest_positions.size(), mesh.bind_positions.size());
  for (size_t v = 0; v < mesh.bind_positions.size(); ++v) {
    EXPECT_LT((mesh.rest_positions[v] - mesh.bind_positions[v].cast<double>()).norm(), 1e-5) << v;
  }
  // Every vertex fully on one joint (the generator weights each box to its joint).
  for (const auto& w : mesh.weights) EXPECT_FLOAT_EQ(w[0] + w[1] + w[2] + w[3], 1.0f);
}

TEST(RenderMesh, PosedVerticesFollowTheirJointRigidly) {
  const Rig rig = DemoRig();
  SkinnedMesh mesh;
  ASSERT_TRUE(LoadSkinnedMesh(rig, &mesh).ok());
  // Turn the whole body 90 degrees about +Y and lift it 1 m: each vertex must land at the
  // same transform of its rest position.
  std::vector<Transform> world = RestWorld(rig.skeleton);
  const Transform move{RotY(kPi / 2), Vec3(0, 1, 0)};
  for (Transform& t : world) t = move * t;
  std::vector<Vec3> posed;
  SkinVertices(mesh, world, &posed);
  for (size_t v = 0; v < posed.size(); ++v) {
    EXPECT_LT((posed[v] - move.Apply(mesh.rest_positions[v])).norm(), 1e-5) << v;
  }
}

Scene TwoPoseScene(const Rig& rig, const std::vector<Transform>& a, const std::vector<Transform>& b) {
  Scene scene;
  Track track;
  track.label = "mesh";
  track.skeleton = rig.skeleton;
  auto mesh = std::make_shared<SkinnedMesh>();
  EXPECT_TRUE(LoadSkinnedMesh(rig, mesh.get()).ok());
  track.mesh = mesh;
  track.world_from_joint = {a, b};
  scene.tracks.push_back(track);
  scene.frame_numbers = {0, 1};
  return scene;
}

TEST(RenderMesh, SilhouetteMovesWithThePose) {
  const Rig rig = DemoRig();
  const std::vector<Transform> rest = RestWorld(rig.skeleton);
  std::vector<Transform> moved = rest;
  for (Transform& t : moved) t.translation += Vec3(0.3, 0.0, 0.0);
  const Scene scene = TwoPoseScene(rig, rest, moved);
  RenderOptions options;
  options.width_px = 640, options.height_px = 480;
  options.follow_root = false;  // the move must show, not be followed
  std::string png;
  DrawnGeometry geometry;
  ASSERT_TRUE(RenderPngToBytes(scene, options, &png, &geometry).ok());
  if (const char* keep = std::getenv("BVHFIT_KEEP_PNG")) testing::WriteFile(keep, png);
  Image image;
  ASSERT_TRUE(DecodePng(png, &image));
  const DrawnTrack& row = geometry.tracks[0];
  const double cell = (row.x1 - row.x0) / 2;
  for (bool red : {false, true}) {
    const Silhouette s0 = Find(image, row, static_cast<int>(row.x0), static_cast<int>(row.x0 + cell), red);
    const Silhouette s1 = Find(image, row, static_cast<int>(row.x0 + cell), static_cast<int>(row.x1), red);
    ASSERT_GT(s0.count, 200) << (red ? "red" : "blue") << " parts not drawn";
    ASSERT_GT(s1.count, 200);
    // The pelvis' pixel moved by the same amount the silhouette did (the cells differ by
    // one cell width; the pose adds the 0.3 m move).
    const int pelvis = rig.skeleton.Find("pelvis");
    ASSERT_GE(pelvis, 0);
    const Eigen::Vector2d joint_move = row.joint_px[1][pelvis] - row.joint_px[0][pelvis];
    EXPECT_GT(std::abs(joint_move.x() - cell), 10.0) << "the move must be visible";
    EXPECT_NEAR(s1.cx - s0.cx, joint_move.x(), 2.0);
    EXPECT_NEAR(s1.cy - s0.cy, joint_move.y(), 2.0);
    EXPECT_NEAR(s1.count, s0.count, 0.05 * s0.count) << "a rigid move keeps the silhouette's size";
  }
}

TEST(RenderMesh, RaisedArmRaisesItsSilhouette) {
  const Rig rig = DemoRig();
  const Skeleton& sk = rig.skeleton;
  const std::vector<Transform> rest = RestWorld(sk);
  // Raise the right arm (character's right: -X) to horizontal-up: turn the upper arm and
  // everything below it 100 degrees about the forward axis (+Z), around the shoulder.
  const int shoulder = sk.Find("upperarm_r");
  ASSERT_GE(shoulder, 0);
  std::vector<Transform> raised = rest;
  const Vec3 pivot = rest[shoulder].translation;
  const Transform turn{RotZ(-DegToRad(100.0)), pivot - RotZ(-DegToRad(100.0)) * pivot};
  for (int j = 0; j < sk.size(); ++j) {
    for (int a = j; a != kNoParent; a = sk.parents[a]) {
      if (a == shoulder) {
        raised[j] = turn * rest[j];
        break;
      }
    }
  }
  const Scene scene = TwoPoseScene(rig, rest, raised);
  RenderOptions options;
  options.width_px = 640, options.height_px = 480;
  options.follow_root = false;
  std::string png;
  DrawnGeometry geometry;
  ASSERT_TRUE(RenderPngToBytes(scene, options, &png, &geometry).ok());
  Image image;
  ASSERT_TRUE(DecodePng(png, &image));
  const DrawnTrack& row = geometry.tracks[0];
  const double cell = (row.x1 - row.x0) / 2;
  const Silhouette down = Find(image, row, static_cast<int>(row.x0), static_cast<int>(row.x0 + cell), true);
  const Silhouette up = Find(image, row, static_cast<int>(row.x0 + cell), static_cast<int>(row.x1), true);
  const int hand = sk.Find("hand_r");
  const Eigen::Vector2d hand_down = row.joint_px[0][hand], hand_up = row.joint_px[1][hand];
  ASSERT_LT(hand_up.y(), hand_down.y() - 30) << "the pose must raise the hand on screen";
  // The red silhouette's top follows the hand: above the shoulder when raised.
  EXPECT_LT(up.y0, row.joint_px[1][shoulder].y() - 20);
  EXPECT_GT(down.y0, row.joint_px[0][shoulder].y() - 20);
  // The hand's pixel lies inside the silhouette's box in both poses.
  for (const auto& [s, h] : {std::pair{down, hand_down}, std::pair{up, hand_up}}) {
    EXPECT_GE(h.x(), s.x0 - 3);
    EXPECT_LE(h.x(), s.x1 + 3);
    EXPECT_GE(h.y(), s.y0 - 3);
    EXPECT_LE(h.y(), s.y1 + 3);
  }
}

TEST(RenderMesh, RealRigsLoadTheirMeshesAndSkinTheRestPose) {
  for (const char* path : {"gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb",
                           "gltf/raylib_cc0/girl.glb", "gltf/khronos_cesium/CesiumMan_embedded.gltf",
                           "gltf/khronos_cesium/RiggedFigure.glb"}) {
    SCOPED_TRACE(path);
    Rig rig;
    ASSERT_TRUE(LoadRig(testing::SharedDataset(path), RigLoadOptions(), &rig).ok());
    SkinnedMesh mesh;
    const Status s = LoadSkinnedMesh(rig, &mesh);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_GT(mesh.triangles.size(), 100u);
    // The skinned rest mesh wraps the rest skeleton (in the rig's world, with whatever
    // armature transform sits above the skin): the joints lie inside its box, and the box
    // is about the skeleton's size (a wrong space or scale fails both).
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo, jlo = lo, jhi = -lo;
    for (const Vec3& v : mesh.rest_positions) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    const std::vector<Vec3> joints = RestWorldPositions(rig.skeleton);
    int inside = 0, skin_joints = 0;
    for (size_t j = 0; j < joints.size(); ++j) {
      if (!rig.is_skin_joint[j]) continue;
      ++skin_joints;
      jlo = jlo.cwiseMin(joints[j]), jhi = jhi.cwiseMax(joints[j]);
    }
    const Eigen::Vector3d margin = 0.05 * (hi - lo);
    for (size_t j = 0; j < joints.size(); ++j) {
      if (!rig.is_skin_joint[j]) continue;
      const Vec3& p = joints[j];
      inside += (p.array() >= (lo - margin).array()).all() && (p.array() <= (hi + margin).array()).all();
    }
    EXPECT_GE(inside, 0.9 * skin_joints) << inside << " of " << skin_joints << " joints inside the mesh's box";
    const double ratio = (hi - lo).maxCoeff() / (jhi - jlo).maxCoeff();
    EXPECT_GT(ratio, 0.8);
    EXPECT_LT(ratio, 3.0);
  }
}

// The GIF's fixed palette has a ramp per ink; a mesh's own colours get ramps too, so a
// green mesh stays green (before, it fell onto the nearest grey or side-colour ramp).
TEST(RenderMesh, GifKeepsTheMeshColours) {
  const Rig rig = DemoRig();
  const std::vector<Transform> rest = RestWorld(rig.skeleton);
  Scene scene = TwoPoseScene(rig, rest, rest);
  auto green = std::make_shared<SkinnedMesh>(*scene.tracks[0].mesh);
  for (auto& rgb : green->triangle_rgb) rgb = {0.1f, 0.8f, 0.1f};
  scene.tracks[0].mesh = green;
  RenderOptions options;
  options.width_px = 320, options.height_px = 320;
  std::string gif_bytes;
  ASSERT_TRUE(RenderGifToBytes(scene, options, &gif_bytes).ok());
  GifReader reader;
  GifFileType* gif = SlurpGif(gif_bytes, &reader);
  ASSERT_NE(gif, nullptr);
  const ColorMapObject* map = gif->SColorMap ? gif->SColorMap : gif->SavedImages[0].ImageDesc.ColorMap;
  ASSERT_NE(map, nullptr);
  const std::vector<GifByteType> canvas = CompositeGifFrame(gif, 0);
  int green_pixels = 0;
  for (GifByteType index : canvas) {
    const GifColorType& c = map->Colors[index];
    green_pixels += c.Green > c.Red + 80 && c.Green > c.Blue + 80;
  }
  int error = 0;
  DGifCloseFile(gif, &error);
  EXPECT_GT(green_pixels, 500) << "the mesh lost its colour in the GIF palette";
}

}  // namespace
}  // namespace bvhfit::render
