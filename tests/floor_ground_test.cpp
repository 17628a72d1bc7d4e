// The floor (issue 13): the lowest skinned vertex as the bone measure reports it
// (cfg/bone_measure.h, through the skin of src/skinned_mesh.h), the feet kept above the
// floor by `--floor source` (cfg/foot_ground.h), and `render` drawing the lifted output.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "cfg/foot_ground.h"
#include "src/rig_measure.h"
#include "src/skinned_mesh.h"
#include "tests/real_data.h"
#include "tests/solved_pair.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_solve.h"

namespace bvhfit {
namespace {

using testing::RunCli;
using testing::SharedDataset;
using testing::SourcePath;

namespace data = testing::data;
using testing::SolveWithRetargetDefaults;

ApplyOptions Apply(const app::SolvedPair& solved, const std::string& floor) {
  ApplyOptions apply;
  apply.target_from_source_axes = solved.options.target_from_source_axes;
  apply.scale = solved.options.scale;
  std::string note;
  const Status s = app::FloorFromOption(floor, solved.source, solved.rig, solved.cfg, &apply, &note);
  EXPECT_TRUE(s.ok()) << s.message();
  return apply;
}

BoneMeasureStats Measure(const app::SolvedPair& solved, const ApplyOptions& apply, std::int64_t step = 1) {
  BoneMeasureStats stats;
  const Status s = MeasureRetarget(solved.source, solved.rig, solved.cfg, apply, app::MeasuredPairs(solved.mapping),
                                   solved.report.reference_frame, step, &stats);
  EXPECT_TRUE(s.ok()) << s.message();
  return stats;
}

TEST(FloorMeasure, ARigWithoutASkinSaysSoAndIsNeverZero) {
  // A BVH target has joints only: nothing to skin.
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(data::kCmu), SharedDataset(data::kCmu));
  const BoneMeasureStats stats = Measure(solved, ApplyOptions{}, 100);
  EXPECT_TRUE(std::isnan(stats.floor_min_leg));
  EXPECT_NE(stats.floor_how.find("no skin"), std::string::npos) << stats.floor_how;
  bool listed = false;
  for (const std::string& n : stats.not_measured) listed |= n.find("lowest skinned vertex height: no skin") == 0;
  EXPECT_TRUE(listed);
  EXPECT_EQ(FormatFloorLine(stats).find("lowest leg vertex: not measured: no skin"), 0u) << FormatFloorLine(stats);
}

TEST(FloorMeasure, IsTheLowestSkinnedVertexAgainstTheRestFloorInLegLengths) {
  // The generated demo rig (a box per bone, skinned): lowering the root by a tenth of the
  // leg lowers the figure by exactly that, and the figure at its worst frame is the lowest
  // vertex skinned independently of the measure.
  const app::SolvedPair solved =
      SolveWithRetargetDefaults(SourcePath("datasets/walk_cmu31.bvh"), SourcePath("datasets/demo_rig.gltf"));
  ApplyOptions apply = Apply(solved, "none");
  const BoneMeasureStats plain = Measure(solved, apply);
  ASSERT_TRUE(std::isfinite(plain.floor_min_leg)) << plain.floor_how;
  ASSERT_GE(plain.floor_worst_frame, 0);
  // The whole-mesh figure's worst frame: the one with the lowest vertex of all.
  std::int64_t any_frame = -1;
  double any_lowest = 1e300;

  SkinnedMesh mesh;
  ASSERT_TRUE(LoadSkinnedMesh(solved.rig, &mesh).ok());
  const Vec3 up = GuessUpAxis(solved.rig.skeleton);
  std::vector<Vec3> rest_points, points;
  SkinVertices(mesh, RestWorld(solved.rig.skeleton), &rest_points);
  double rest_floor = 1e300;
  for (const Vec3& p : rest_points) rest_floor = std::min(rest_floor, p.dot(up));
  const int hips = HipsSpecIndex(plain.specs);
  ASSERT_GE(hips, 0);
  const double leg = RestWorld(solved.rig.skeleton)[plain.specs[hips].target].translation.dot(up) - rest_floor;
  ASSERT_GT(leg, 0);
  std::vector<Transform> local, world;
  for (std::int64_t f = 0; f < solved.source.num_frames; ++f) {
    ApplyFrame(solved.source, solved.rig, solved.cfg, apply, f, &local);
    LocalToWorld(solved.rig.skeleton, local, &world);
    SkinVertices(mesh, world, &points);
    for (const Vec3& p : points) {
      if (p.dot(up) < any_lowest) any_lowest = p.dot(up), any_frame = f;
    }
  }
  ASSERT_GE(any_frame, 0);
  EXPECT_NEAR(plain.floor_any_min_leg, (any_lowest - rest_floor) / leg, 1e-9);
  EXPECT_GE(plain.floor_min_leg, plain.floor_any_min_leg);  // the legs are part of the mesh

  apply.root_offset = -0.1 * leg * up;
  const BoneMeasureStats lowered = Measure(solved, apply);
  EXPECT_NEAR(lowered.floor_min_leg, plain.floor_min_leg - 0.1, 1e-9);
  EXPECT_NEAR(lowered.floor_mean_leg, plain.floor_mean_leg - 0.1, 1e-9);
  EXPECT_NEAR(lowered.floor_any_min_leg, plain.floor_any_min_leg - 0.1, 1e-9);
  EXPECT_TRUE(std::isfinite(plain.source_floor_min_leg));
  for (const std::string& n : plain.not_measured) EXPECT_EQ(n.find("lowest skinned vertex"), std::string::npos) << n;
}

// Every node's world position in frame f.
std::vector<Vec3> Positions(const app::SolvedPair& solved, const ApplyOptions& apply, std::int64_t f) {
  std::vector<Transform> local, world;
  ApplyFrame(solved.source, solved.rig, solved.cfg, apply, f, &local);
  LocalToWorld(solved.rig.skeleton, local, &world);
  std::vector<Vec3> out;
  for (const Transform& t : world) out.push_back(t.translation);
  return out;
}

TEST(FootGround, LongFeetStayAboveTheFloorWhileTheSourceToesTouchIt) {
  // RobotExpressive's boots are about half a leg long. Bandai's walk and Daz's 02_02 pitch
  // the foot 70 deg toe-down at toe-off with the ankle 0.2-0.3 leg lengths up: the same
  // pitch put the boots' toes 0.3-0.45 leg lengths under the floor (three.js measured
  // -0.45 and -0.29) while the source's own toes stay on its floor.
  for (const char* clip : {data::kBandaiWalk, data::kDaz}) {
    SCOPED_TRACE(clip);
    const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(data::kRobot));
    ApplyOptions grounded = Apply(solved, "source");
    ASSERT_TRUE(grounded.feet != nullptr);
    ApplyOptions turned = grounded;
    turned.feet = nullptr;
    const BoneMeasureStats before = Measure(solved, turned, 2);
    const BoneMeasureStats after = Measure(solved, grounded, 2);
    std::printf("  %s -> robot: lowest vertex %.3f without grounding (%s, frame %lld), %.3f with; source's own %.3f\n",
                clip, before.floor_min_leg, before.floor_worst_joint.c_str(),
                static_cast<long long>(before.floor_worst_frame), after.floor_min_leg, after.source_floor_min_leg);
    EXPECT_LT(before.floor_min_leg, -0.2);  // the cause, measured
    // The goal, or, where the source's own feet go lower below the floor they usually stand
    // on (Daz 02_02: -0.14 of its leg), as low as the source less the 0.02 a foot may go
    // before it is turned.
    EXPECT_GE(after.floor_min_leg, std::min(-0.07, after.source_floor_min_leg - 0.02));
    // Bandai's own feet stay on its floor; Daz's 02_02 reaches 0.14 of its leg below the
    // floor it usually stands on, and the robot's legs stay within the goal anyway.
    if (std::string(clip) == data::kBandaiWalk) EXPECT_GT(after.source_floor_min_leg, -0.07);
    // Only the feet turn: every node keeps its place (ankles, knees, the root motion).
    for (std::int64_t f : {before.floor_worst_frame, solved.source.num_frames / 3}) {
      const std::vector<Vec3> a = Positions(solved, turned, f), b = Positions(solved, grounded, f);
      for (size_t n = 0; n < a.size(); ++n) EXPECT_LT((a[n] - b[n]).norm(), 1e-9) << solved.rig.skeleton.names[n];
    }
    // The directions the measure judges do not move (the robot's feet are leaves).
    EXPECT_NEAR(after.mean_deg, before.mean_deg, 0.01);
  }
}

// Biovision-style ankles end in an End Site straight under the ankle (a sole marker, no
// toes). Aimed along it, CesiumMan's and RiggedFigure's feet (ankle -> toe joint 41 deg off
// the shin) pointed their toes into the floor in every frame: lowest leg vertex -0.17 and
// -0.20 leg lengths under the rest floor (three.js: -0.11, -0.13). Such a foot is not aimed
// (it keeps its rest relation to the shin, listed as not measured with the reason), and a
// foot whose toes nothing drives is grounded like a leaf.
TEST(FootGround, ToelessSourceFeetAreNotAimedAtTheirSoleMarkerAndStayOnTheFloor) {
  for (const char* rig : {"gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"}) {
    SCOPED_TRACE(rig);
    const app::SolvedPair solved =
        SolveWithRetargetDefaults(SharedDataset("bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"), SharedDataset(rig));
    const ApplyOptions grounded = Apply(solved, "source");
    ASSERT_TRUE(grounded.feet != nullptr) << "the toeless feet are grounded";
    EXPECT_EQ(grounded.feet->feet.size(), 2u);
    // Against the rest floor, as three.js measures it (three_check's floor.legs_min_leg).
    ApplyOptions against_rest = grounded;
    against_rest.floor_height = std::numeric_limits<double>::quiet_NaN();
    const BoneMeasureStats stats = Measure(solved, against_rest);
    std::printf("  10_01 -> %s: lowest leg vertex %.3f leg lengths vs the rest floor (%s, frame %lld)\n", rig,
                stats.floor_min_leg, stats.floor_worst_joint.c_str(), static_cast<long long>(stats.floor_worst_frame));
    EXPECT_GE(stats.floor_min_leg, -0.07);
    int feet = 0;
    for (const BoneMeasureSpec& spec : stats.specs) {
      if (spec.role != "LeftFoot" && spec.role != "RightFoot") continue;
      ++feet;
      EXPECT_EQ(spec.kind, BoneMeasureKind::kNotMeasured);
      EXPECT_NE(spec.how.find("the source's foot ends along its shin"), std::string::npos) << spec.how;
    }
    EXPECT_EQ(feet, 2);
    EXPECT_LT(stats.max_deg, 0.01);  // every other bone still follows the source exactly
  }
  // A source with toes (CMU 01_01) still aims the same rigs' feet at its toes.
  const app::SolvedPair cmu = SolveWithRetargetDefaults(SharedDataset(data::kCmu), SharedDataset("gltf/khronos_cesium/CesiumMan_embedded.gltf"));
  const BoneMeasureStats stats = Measure(cmu, Apply(cmu, "source"), 10);
  for (const BoneMeasureSpec& spec : stats.specs) {
    if (spec.role == "LeftFoot" || spec.role == "RightFoot") {
      EXPECT_EQ(spec.kind, BoneMeasureKind::kSegment) << spec.how;
    }
  }
}

// The lowest-vertex search (src/skinned_mesh.h LowestVertexSearch) against the reference
// that skins every vertex: the same height, vertex and joint, bit for bit, on every shared
// glTF rig posed by real clips (grounded feet included), for the whole mesh, each grounded
// foot's vertices and every third vertex, along the rig's up and along a tilted axis.
TEST(LowestVertexSearch, EqualsSkinningEveryVertexOnRealRigsAndClips) {
  const char* rigs[] = {data::kRobot, "gltf/quaternius_cc0/Wizard.glb", "gltf/raylib_cc0/girl.glb",
                        "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"};
  const char* clips[] = {data::kCmu, data::kBandaiWalk, "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"};
  std::int64_t compared = 0, pruned_groups = 0, total_groups = 0;
  for (const char* rig : rigs) {
    for (const char* clip : clips) {
      SCOPED_TRACE(std::string(clip) + " -> " + rig);
      const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(rig));
      const ApplyOptions apply = Apply(solved, "source");
      SkinnedMesh mesh;
      ASSERT_TRUE(LoadSkinnedMesh(solved.rig, &mesh).ok());
      std::vector<std::vector<int>> subsets = {{}};  // {} = every vertex
      if (apply.feet) {
        for (const GroundedFoot& foot : apply.feet->feet) subsets.push_back(foot.vertices);
      }
      std::vector<int> thirds;
      for (int v = 0; v < static_cast<int>(mesh.bind_positions.size()); v += 3) thirds.push_back(v);
      subsets.push_back(thirds);
      std::vector<LowestVertexSearch> searches;
      for (const std::vector<int>& subset : subsets) {
        searches.push_back(PrepareLowestVertexSearch(mesh, subset.empty() ? nullptr : &subset));
      }
      const Vec3 ups[] = {GuessUpAxis(solved.rig.skeleton), Vec3(0.3, 1.0, -0.2).normalized()};
      const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
      ApplyScratch scratch;
      std::vector<Transform> local(plan.target_rest_local.size()), world;
      const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / 400);
      for (std::int64_t f = 0; f < solved.source.num_frames; f += step) {
        ApplyPlannedFrame(plan, solved.source, f, &scratch, local.data());
        LocalToWorld(solved.rig.skeleton, local, &world);
        for (const Vec3& up : ups) {
          for (size_t i = 0; i < subsets.size(); ++i) {
            int v_ref = -2, j_ref = -2, v_fast = -3, j_fast = -3;
            const double ref = LowestSkinnedHeight(mesh, world, up, &v_ref, &j_ref,
                                                   subsets[i].empty() ? nullptr : &subsets[i]);
            const double fast = LowestSkinnedHeight(mesh, searches[i], world, up, &v_fast, &j_fast);
            ASSERT_EQ(ref, fast) << "frame " << f << " subset " << i;
            ASSERT_EQ(v_ref, v_fast) << "frame " << f << " subset " << i;
            ASSERT_EQ(j_ref, j_fast) << "frame " << f << " subset " << i;
            ++compared;
          }
        }
      }
      total_groups += static_cast<std::int64_t>(searches[0].groups.size());
      pruned_groups += static_cast<std::int64_t>(searches[0].groups.size() > 1);
    }
  }
  std::printf("  %lld lowest-vertex searches equal to the reference\n", static_cast<long long>(compared));
  EXPECT_GT(compared, 1000);
  EXPECT_EQ(pruned_groups, 15) << "every rig's mesh splits into groups (" << total_groups << " in all)";
}

// The grounding's threshold queries (SkinnedBelow, LowestSkinnedHeightBelow) against the
// reference that skins every vertex, on every shared glTF rig posed by real clips, for the
// legs and each grounded foot: the same answer at thresholds on, one ulp around, a little
// around and far from the lowest vertex, at the floor the feet are kept on and at NaN.
TEST(LowestVertexSearch, ThresholdQueriesAnswerAsTheReferenceOnRealRigsAndClips) {
  const char* rigs[] = {data::kRobot, "gltf/quaternius_cc0/Wizard.glb", "gltf/raylib_cc0/girl.glb",
                        "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"};
  const char* clips[] = {data::kCmu, "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh"};
  std::int64_t compared = 0, below = 0;
  for (const char* rig : rigs) {
    for (const char* clip : clips) {
      SCOPED_TRACE(std::string(clip) + " -> " + rig);
      const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(rig));
      const ApplyOptions apply = Apply(solved, "source");
      ASSERT_NE(apply.feet, nullptr);
      const FootGround& ground = *apply.feet;
      std::vector<const LowestVertexSearch*> searches;
      std::vector<const std::vector<int>*> subsets;
      for (const GroundedFoot& foot : ground.feet) searches.push_back(&foot.search), subsets.push_back(&foot.vertices);
      if (!ground.lifted.empty()) searches.push_back(&ground.legs), subsets.push_back(&ground.leg_vertices);
      const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
      ApplyScratch scratch;
      std::vector<Transform> local(plan.target_rest_local.size()), world;
      const double leg = std::abs(ground.floor - ground.lowest_allowed) + 1e-3;
      const std::int64_t step = std::max<std::int64_t>(1, solved.source.num_frames / 300);
      for (std::int64_t f = 0; f < solved.source.num_frames; f += step) {
        ApplyPlannedFrame(plan, solved.source, f, &scratch, local.data());
        LocalToWorld(solved.rig.skeleton, local, &world);
        for (size_t i = 0; i < searches.size(); ++i) {
          const double ref = LowestSkinnedHeight(*ground.mesh, world, ground.up, nullptr, nullptr, subsets[i]);
          const double inf = std::numeric_limits<double>::infinity();
          const double thresholds[] = {ref,
                                       std::nextafter(ref, -inf),
                                       std::nextafter(ref, inf),
                                       ref - 0.1 * leg,
                                       ref + 0.1 * leg,
                                       ref + 100 * leg,
                                       ground.lowest_allowed,
                                       ground.floor,
                                       -inf,
                                       inf,
                                       std::numeric_limits<double>::quiet_NaN()};
          for (double t : thresholds) {
            ASSERT_EQ(SkinnedBelow(*ground.mesh, *searches[i], world, ground.up, t), !(ref >= t))
                << "frame " << f << " search " << i << " threshold " << t << " lowest " << ref;
            const double cut = LowestSkinnedHeightBelow(*ground.mesh, *searches[i], world, ground.up, t);
            if (ref < t || std::isnan(t)) {
              ASSERT_EQ(cut, ref) << "frame " << f << " search " << i << " threshold " << t;
              ++below;
            } else {
              ASSERT_GE(cut, t) << "frame " << f << " search " << i << " lowest " << ref;
            }
            ++compared;
          }
        }
      }
    }
  }
  std::printf("  %lld threshold queries answered as the reference (%lld below)\n", static_cast<long long>(compared),
              static_cast<long long>(below));
  EXPECT_GT(compared, 10000);
  EXPECT_GT(below, compared / 4);
}

// The grounding poses only the nodes it reads (FootGround::posed): on every shared glTF rig
// with real clips, each frame grounded so equals the frame grounded with every node posed
// (posed cleared on a copy), to the bit, lift included; and it leaves nodes out.
TEST(FootGround, PosingOnlyTheNodesItReadsGroundsAsPosingAll) {
  const char* rigs[] = {data::kRobot, "gltf/quaternius_cc0/Wizard.glb", "gltf/raylib_cc0/girl.glb",
                        "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"};
  const char* clips[] = {data::kCmu, "bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh", data::kBandaiWalk};
  std::int64_t frames = 0, changed = 0, left_out = 0;
  for (const char* rig : rigs) {
    for (const char* clip : clips) {
      SCOPED_TRACE(std::string(clip) + " -> " + rig);
      const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(clip), SharedDataset(rig));
      ApplyOptions apply = Apply(solved, "source");
      ASSERT_NE(apply.feet, nullptr);
      const std::shared_ptr<const FootGround> kept = apply.feet;
      const FootGround& fast = *kept;
      ASSERT_FALSE(fast.posed.empty());
      left_out += solved.rig.skeleton.size() - static_cast<int>(fast.posed.size());
      FootGround plain = fast;
      plain.posed.clear();
      apply.feet = nullptr;  // the frames before grounding
      const ApplyPlan plan = MakeApplyPlan(solved.source, solved.rig, solved.cfg, apply);
      ApplyScratch scratch;
      std::vector<Transform> raw(plan.target_rest_local.size());
      for (std::int64_t f = 0; f < solved.source.num_frames; f += 2) {
        ApplyPlannedFrame(plan, solved.source, f, &scratch, raw.data());
        std::vector<Transform> a = raw, b = raw;
        double lift_a = -1, lift_b = -2;
        GroundFeet(fast, solved.rig.skeleton, &a, &lift_a);
        GroundFeet(plain, solved.rig.skeleton, &b, &lift_b);
        ASSERT_EQ(lift_a, lift_b) << "frame " << f;
        for (size_t j = 0; j < a.size(); ++j) {
          ASSERT_TRUE(a[j].rotation.coeffs() == b[j].rotation.coeffs()) << "frame " << f << " node " << j;
          ASSERT_TRUE(a[j].translation == b[j].translation) << "frame " << f << " node " << j;
          changed += !(a[j].rotation.coeffs() == raw[j].rotation.coeffs()) || !(a[j].translation == raw[j].translation);
        }
        ++frames;
      }
    }
  }
  std::printf("  %lld frames grounded alike, %lld node transforms changed by the grounding, %lld nodes left unposed\n",
              static_cast<long long>(frames), static_cast<long long>(changed), static_cast<long long>(left_out));
  EXPECT_GT(frames, 5000);
  EXPECT_GT(changed, 100);  // the comparison covers turned feet and lifted bodies, not only untouched frames
  EXPECT_GT(left_out, 0);
}

TEST(LowestVertexSearch, EmptyAndUnskinnedVertices) {
  // No vertex: infinity and -1, as the reference. A vertex without weights stands at its
  // bind position, as in the reference.
  SkinnedMesh mesh;
  mesh.joint_from_bind.assign(1, Eigen::Matrix4d::Identity());
  const std::vector<Transform> world = {Transform::Identity()};
  int v = 7, j = 7;
  const LowestVertexSearch none = PrepareLowestVertexSearch(mesh);
  EXPECT_EQ(LowestSkinnedHeight(mesh, none, world, Vec3::UnitY(), &v, &j), std::numeric_limits<double>::infinity());
  EXPECT_EQ(v, -1);
  EXPECT_EQ(j, -1);
  mesh.bind_positions = {Eigen::Vector3f(0, 2, 0), Eigen::Vector3f(0, -1, 0), Eigen::Vector3f(0, 1, 0)};
  mesh.joints = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};
  mesh.weights = {{1, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}};
  Transform down = Transform::Identity();
  down.translation = Vec3(0, -5, 0);  // moves the skinned vertices, not the unskinned one
  const LowestVertexSearch all = PrepareLowestVertexSearch(mesh);
  EXPECT_EQ(LowestSkinnedHeight(mesh, all, {down}, Vec3::UnitY(), &v, &j), -4.0);
  EXPECT_EQ(v, 2);
  EXPECT_EQ(LowestSkinnedHeight(mesh, all, world, Vec3::UnitY(), &v, &j), -1.0);
  EXPECT_EQ(v, 1);
  EXPECT_EQ(j, -1);
}

TEST(FootGround, ClassicAndFloorNoneLeaveTheFeetAlone) {
  const app::SolvedPair solved = SolveWithRetargetDefaults(SharedDataset(data::kBandaiWalk), SharedDataset(data::kRobot));
  EXPECT_EQ(Apply(solved, "none").feet, nullptr);
  ApplyOptions classic;
  classic.classic = true;
  classic.target_from_source_axes = solved.options.target_from_source_axes;
  classic.scale = solved.options.scale;
  ASSERT_TRUE(app::FloorFromOption("source", solved.source, solved.rig, solved.cfg, &classic).ok());
  EXPECT_EQ(classic.feet, nullptr);
}

TEST(RenderFloor, RenderLiftsTheRootAsApplyDoes) {
  // Bandai -> RobotExpressive: --floor source raises the root by 0.14 (the robot's hips
  // stand higher above its soles than the scaled Bandai hips above its feet). The picture
  // drawn by default must be the lifted output's, and differ from --floor none.
  testing::TempDir dir;
  const std::string out = dir.File("walk.glb");
  const std::string walk = SharedDataset(data::kBandaiWalk), robot = SharedDataset(data::kRobot);
  ASSERT_EQ(RunCli({"retarget", walk, robot, "-o", out}).exit_code, 0);
  const std::string cfg = dir.File("walk.cfg");
  const std::vector<std::string> base = {"render", walk, robot, "--cfg", cfg,
                                         "--mesh", "--frames", "0:40:20", "--size", "400x300"};
  std::vector<std::string> lifted = base, plain = base, named = base;
  lifted.insert(lifted.end(), {"-o", dir.File("lifted.png")});
  named.insert(named.end(), {"--floor", "source", "-o", dir.File("named.png")});
  plain.insert(plain.end(), {"--floor", "none", "-o", dir.File("plain.png")});
  for (const auto& args : {lifted, named, plain}) {
    const testing::CliResult r = RunCli(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_EQ(testing::ReadFile(dir.File("lifted.png")), testing::ReadFile(dir.File("named.png")));
  EXPECT_NE(testing::ReadFile(dir.File("lifted.png")), testing::ReadFile(dir.File("plain.png")));
  const testing::CliResult bad =
      RunCli({"render", walk, robot, "--cfg", cfg, "--floor", "up", "-o", dir.File("bad.png")});
  EXPECT_EQ(bad.exit_code, 2);
}

}  // namespace
}  // namespace bvhfit
