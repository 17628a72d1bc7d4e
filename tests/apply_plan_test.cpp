// The planned apply (cfg/apply.h MakeApplyPlan + ApplyPlannedFrame, which ApplyFrame and
// ApplyCfg run) against a straightforward reference: the per-frame ApplyFrame as it was
// before the plan, which works everything out again on every frame. They must agree bit
// for bit on every real clip, rig and mode, and the planned loop must not allocate.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <new>

#include "cfg/apply.h"
#include "src/bvh_axes.h"
#include "tests/test_util.h"
#include "tools/app/app.h"
#include "tools/app/app_solve.h"

#include "tests/allocation_counter.h"  // g_allocations

namespace bvhfit {
namespace {

using testing::SharedDataset;

// ---- The reference: ApplyFrame before the plan, kept as it was -----------------------

int ReferenceRootLine(const RawBvh& source, const Cfg& cfg, bool classic, const std::vector<bool>& mapped) {
  int best = -1;
  for (size_t i = 0; i < cfg.lines.size(); ++i) {
    const int s = cfg.lines[i].source;
    if (classic) {
      if (s == 0) return static_cast<int>(i);
      continue;
    }
    bool has_mapped_ancestor = false;
    for (int a = source.joints[s].parent; a != kNoParent; a = source.joints[a].parent) {
      if (mapped[a]) {
        has_mapped_ancestor = true;
        break;
      }
    }
    if (!has_mapped_ancestor && (best < 0 || s < cfg.lines[best].source)) best = static_cast<int>(i);
  }
  return best;
}

Transform ReferenceWorldOf(const Skeleton& rig, const std::vector<Transform>& local, int t) {
  Transform world = local[t];
  for (int a = rig.parents[t]; a != kNoParent; a = rig.parents[a]) world = local[a] * world;
  return world;
}

void ReferencePlaceDetachedNodes(const RawBvh& source, const Rig& target, const Cfg& cfg,
                                 const std::vector<bool>& mapped, std::vector<Transform>* target_local) {
  const Skeleton& rig = target.skeleton;
  std::vector<int> target_of_source(source.num_joints(), -1);
  for (const CfgLine& line : cfg.lines) target_of_source[line.source] = line.target;
  std::vector<Transform> rest_world;
  for (const CfgLine& line : cfg.lines) {
    int source_anchor = source.joints[line.source].parent;
    while (source_anchor != kNoParent && !mapped[source_anchor]) source_anchor = source.joints[source_anchor].parent;
    if (source_anchor == kNoParent) continue;
    const int anchor = target_of_source[source_anchor];
    bool below_anchor = false;
    for (int a = rig.parents[line.target]; a != kNoParent; a = rig.parents[a]) below_anchor |= a == anchor;
    if (below_anchor || anchor == line.target) continue;
    bool anchor_below = false;
    for (int a = rig.parents[anchor]; a != kNoParent; a = rig.parents[a]) anchor_below |= a == line.target;
    if (anchor_below) continue;
    if (rest_world.empty()) rest_world = RestWorld(rig);
    const Vec3 offset = rest_world[anchor].Inverse().Apply(rest_world[line.target].translation);
    const Vec3 world_position = ReferenceWorldOf(rig, *target_local, anchor).Apply(offset);
    const int parent = rig.parents[line.target];
    const Transform world_from_parent =
        parent == kNoParent ? Transform::Identity() : ReferenceWorldOf(rig, *target_local, parent);
    (*target_local)[line.target].translation = world_from_parent.Inverse().Apply(world_position);
  }
}

void ReferenceApplyFrame(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                         std::int64_t frame, std::vector<Transform>* target_local) {
  const Skeleton& rig = target.skeleton;
  *target_local = rig.rest_local;
  std::vector<Transform> source_local;
  BvhFrameLocal(source, frame, &source_local);
  std::vector<bool> mapped(source.num_joints(), false);
  for (const CfgLine& line : cfg.lines) mapped[line.source] = true;
  const Mat3& c = options.target_from_source_axes;
  std::vector<Quat> source_world_rotation;
  std::vector<int> source_of_target;
  if (!options.classic) {
    source_world_rotation.resize(source_local.size());
    for (size_t j = 0; j < source_local.size(); ++j) {
      const int p = source.joints[j].parent;
      source_world_rotation[j] = p == kNoParent ? source_local[j].rotation
                                                : (source_world_rotation[p] * source_local[j].rotation).normalized();
    }
    source_of_target.assign(rig.size(), -1);
    for (const CfgLine& line : cfg.lines) source_of_target[line.target] = line.source;
  }
  for (const CfgLine& line : cfg.lines) {
    Mat3 r_bvh = source_local[line.source].rotation.toRotationMatrix();
    if (!options.classic) {
      int anchor = -1;
      for (int a = rig.parents[line.target]; a != kNoParent && anchor < 0; a = rig.parents[a]) anchor = source_of_target[a];
      const Quat anchor_world = anchor < 0 ? Quat::Identity() : source_world_rotation[anchor];
      r_bvh = (anchor_world.conjugate() * source_world_rotation[line.source]).toRotationMatrix();
    }
    const Mat3 r = c * r_bvh * c.transpose();
    const Mat3 d = rig.rest_local[line.target].rotation.toRotationMatrix();
    const Mat3 f = line.Fix();
    const Mat3 local = d * line.Pose() * f * r * f.transpose();
    (*target_local)[line.target].rotation = Quat(local).normalized();
  }
  const int root_line = ReferenceRootLine(source, cfg, options.classic, mapped);
  if (root_line >= 0) {
    const CfgLine& line = cfg.lines[root_line];
    Vec3 p_bvh;
    if (options.classic) {
      p_bvh = source_local[0].translation;
    } else {
      Transform world_from_bone = source_local[line.source];
      for (int a = source.joints[line.source].parent; a != kNoParent; a = source.joints[a].parent) {
        world_from_bone = source_local[a] * world_from_bone;
      }
      p_bvh = world_from_bone.translation;
    }
    const Vec3 world_position = c * p_bvh * options.scale + options.root_offset;
    Transform world_from_parent = Transform::Identity();
    std::vector<int> chain;
    for (int a = rig.parents[line.target]; a != kNoParent; a = rig.parents[a]) chain.push_back(a);
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) world_from_parent = world_from_parent * (*target_local)[*it];
    (*target_local)[line.target].translation = world_from_parent.Inverse().Apply(world_position);
  }
  if (!options.classic) ReferencePlaceDetachedNodes(source, target, cfg, mapped, target_local);
}

// ---- Cases ---------------------------------------------------------------------------

bool SameBits(const Transform& a, const Transform& b) {
  return std::memcmp(a.rotation.coeffs().data(), b.rotation.coeffs().data(), 4 * sizeof(double)) == 0 &&
         std::memcmp(a.translation.data(), b.translation.data(), 3 * sizeof(double)) == 0;
}

struct Pair {
  RawBvh source;
  Rig rig;
  Cfg cfg;
  ApplyOptions apply;
};

// The clip solved onto the rig as `retarget` does; false when the pair does not solve
// (a clip no bone of which maps onto a rig), which the callers count.
bool Solve(const std::string& clip, const std::string& rig_path, Pair* p) {
  if (!ReadBvhFile(clip, BvhReadOptions{}, &p->source).ok()) return false;
  if (!ApplySourceUp("auto", &p->source).ok()) return false;
  if (!LoadRig(rig_path, RigLoadOptions{}, &p->rig).ok()) return false;
  SolveOptions options;
  std::string note;
  if (!app::TargetAxesFromOption("auto", p->rig, &options.target_from_source_axes, &note).ok()) return false;
  if (!app::ScaleFromOption("auto", p->source, p->rig, &options.scale, &note).ok()) return false;
  app::SolvedPair solved;
  if (!app::MapAndSolve(p->source, p->rig, MapOptions{}, options, &solved).ok()) return false;
  p->cfg = solved.cfg;
  p->apply.target_from_source_axes = options.target_from_source_axes;
  p->apply.scale = options.scale;
  p->apply.root_offset = Vec3(0.013, -0.07, 0.021);  // a floor lift, so the offset path is covered
  return true;
}

// Every `stride`-th frame of the pair, both modes: the plan's numbers are the reference's.
void ExpectSameAsReference(const Pair& p, std::int64_t stride, const std::string& what) {
  for (bool classic : {false, true}) {
    ApplyOptions options = p.apply;
    options.classic = classic;
    const ApplyPlan plan = MakeApplyPlan(p.source, p.rig, p.cfg, options);
    ApplyScratch scratch;
    std::vector<Transform> planned(p.rig.skeleton.size()), reference;
    int differing = 0;
    for (std::int64_t f = 0; f < p.source.num_frames; f += stride) {
      ApplyPlannedFrame(plan, p.source, f, &scratch, planned.data());
      ReferenceApplyFrame(p.source, p.rig, p.cfg, options, f, &reference);
      ASSERT_EQ(reference.size(), planned.size());
      for (size_t j = 0; j < planned.size(); ++j) {
        if (!SameBits(planned[j], reference[j]) && differing++ < 3) {
          ADD_FAILURE() << what << (classic ? " classic" : " composed") << " frame " << f << " node " << j << " ("
                        << p.rig.skeleton.names[j] << "): planned " << planned[j].rotation.coeffs().transpose() << " / "
                        << planned[j].translation.transpose() << ", reference "
                        << reference[j].rotation.coeffs().transpose() << " / " << reference[j].translation.transpose();
        }
      }
    }
    EXPECT_EQ(differing, 0) << what << (classic ? " classic" : " composed");
  }
}

TEST(ApplyPlan, BitForBitWithTheReferenceOnEveryClipAndRig) {
  const std::vector<std::string> rigs = {
      "gltf/quaternius_cc0/RobotExpressive_robot.glb", "gltf/quaternius_cc0/Wizard.glb",
      "gltf/raylib_cc0/girl.glb", "gltf/khronos_cesium/CesiumMan_embedded.gltf", "gltf/khronos_cesium/RiggedFigure.glb"};
  int pairs = 0, with_detached = 0;
  for (const std::string& clip : testing::AllSharedBvhFiles()) {
    for (const std::string& rig : rigs) {
      Pair p;
      if (!Solve(clip, SharedDataset(rig), &p)) continue;
      // About 60 frames of each pair (all of a short clip): the arithmetic does not
      // depend on which frame it is, the values do.
      const std::int64_t stride = std::max<std::int64_t>(1, p.source.num_frames / 60);
      ExpectSameAsReference(p, stride, clip + " onto " + rig);
      ++pairs;
      ApplyOptions composed = p.apply;
      if (!MakeApplyPlan(p.source, p.rig, p.cfg, composed).detached.empty()) ++with_detached;
    }
  }
  // Every clip maps onto the humanoid rigs, and the IK-footed robot and Wizard have
  // detached nodes: the comparison covered each path.
  EXPECT_GE(pairs, 19 * 4);
  EXPECT_GE(with_detached, 19);
}

TEST(ApplyPlan, ApplyCfgAndApplyFrameGiveTheReferenceOnEveryFrame) {
  Pair p;
  ASSERT_TRUE(Solve(SharedDataset("bvh/assimp_cmu/01_01.bvh"),
                    SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), &p));
  TargetMotion motion;
  ASSERT_TRUE(ApplyCfg(p.source, p.rig, p.cfg, p.apply, &motion).ok());
  ASSERT_EQ(motion.num_frames, p.source.num_frames);
  std::vector<Transform> reference, single;
  int differing = 0;
  for (std::int64_t f = 0; f < p.source.num_frames; ++f) {
    ReferenceApplyFrame(p.source, p.rig, p.cfg, p.apply, f, &reference);
    if (f % 97 == 0) {
      ApplyFrame(p.source, p.rig, p.cfg, p.apply, f, &single);
      for (size_t j = 0; j < reference.size(); ++j) differing += !SameBits(single[j], reference[j]);
    }
    for (int j = 0; j < motion.num_nodes; ++j) differing += !SameBits(motion.Frame(f)[j], reference[j]);
  }
  EXPECT_EQ(differing, 0);
}

TEST(ApplyPlan, TheFrameLoopDoesNotAllocate) {
  Pair p;
  ASSERT_TRUE(Solve(SharedDataset("bvh/assimp_cmu/01_01.bvh"),
                    SharedDataset("gltf/quaternius_cc0/RobotExpressive_robot.glb"), &p));
  for (bool classic : {false, true}) {
    ApplyOptions options = p.apply;
    options.classic = classic;
    const ApplyPlan plan = MakeApplyPlan(p.source, p.rig, p.cfg, options);
    ASSERT_EQ(plan.detached.empty(), classic);  // the composed robot has its IK feet to place
    ApplyScratch scratch;
    std::vector<Transform> local(p.rig.skeleton.size());
    ApplyPlannedFrame(plan, p.source, 0, &scratch, local.data());  // sizes the scratch
    const long long before = g_allocations.load();
    for (std::int64_t f = 1; f < p.source.num_frames; ++f) ApplyPlannedFrame(plan, p.source, f, &scratch, local.data());
    EXPECT_EQ(g_allocations.load() - before, 0) << (classic ? "classic" : "composed");
  }
}

}  // namespace
}  // namespace bvhfit
