// Random source BVHs and matching target rigs built in code, for the solver tests.
// The target is the source skeleton posed differently (its rest pose), taken into target
// axes, scaled, with random local axes (same joint positions), helper nodes inserted and
// some source joints left out. The ground truth is therefore known: after the solved
// cfg is applied, every mapped target limb must point where the source limb points.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "heuristics/mapping.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "src/skeleton.h"

namespace bvhfit::testing {

inline Quat RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Quat(g(rng), g(rng), g(rng), g(rng)).normalized();
}

// One joint of a BVH skeleton written out in a test: name, parent index, OFFSET (BVH axes).
struct BvhJointSpec {
  const char* name;
  int parent;
  Vec3 offset;
};

// Appends `joints` to `bvh` with ZXY rotation channels (a root also gets XYZ position
// channels first when `root_positions`), their columns in order, and sets num_columns.
inline void AddBvhJoints(const std::vector<BvhJointSpec>& joints, bool root_positions, RawBvh* bvh) {
  int column = bvh->num_columns;
  for (const BvhJointSpec& j : joints) {
    BvhJoint bj;
    bj.name = j.name;
    bj.parent = j.parent;
    bj.offset = j.offset;
    if (root_positions && j.parent < 0) {
      bj.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    }
    bj.channels.insert(bj.channels.end(), {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation});
    bj.first_column = column;
    column += static_cast<int>(bj.channels.size());
    bvh->joints.push_back(bj);
  }
  bvh->num_columns = column;
}

// A BVH with `num_joints` joints in a random tree (every joint gets a random channel
// order; the root 6 channels), random OFFSETs and `num_frames` frames of random
// rotations (degrees, up to +-`max_deg`). `still` joints keep zero rotation in every frame.
inline RawBvh RandomBvh(std::mt19937& rng, int num_joints, int num_frames, double max_deg,
                        const std::vector<int>& still = {}) {
  RawBvh bvh;
  std::uniform_real_distribution<double> off(-10.0, 10.0), ang(-max_deg, max_deg);
  const BvhChannel rot[3] = {BvhChannel::kXrotation, BvhChannel::kYrotation, BvhChannel::kZrotation};
  int column = 0;
  for (int i = 0; i < num_joints; ++i) {
    BvhJoint j;
    j.name = "j" + std::to_string(i);
    // Early joints get more children, so the tree has branching nodes, chains and leaves.
    j.parent = i == 0 ? kNoParent : std::uniform_int_distribution<int>(std::max(0, i - 4), i - 1)(rng);
    j.offset = i == 0 ? Vec3::Zero() : Vec3(off(rng), off(rng), off(rng));
    if (i == 0) {
      j.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    }
    int order[3] = {0, 1, 2};
    std::shuffle(order, order + 3, rng);
    for (int k : order) j.channels.push_back(rot[k]);
    j.first_column = column;
    column += static_cast<int>(j.channels.size());
    if (rng() % 3 == 0) j.end_sites.push_back(Vec3(off(rng), off(rng), off(rng)));
    bvh.joints.push_back(j);
  }
  bvh.num_columns = column;
  bvh.num_frames = num_frames;
  bvh.frame_time_s = 1.0 / 30;
  bvh.values.assign(static_cast<size_t>(num_frames) * column, 0.0);
  for (int f = 0; f < num_frames; ++f) {
    double* row = bvh.Row(f);
    for (int i = 0; i < num_joints; ++i) {
      const BvhJoint& j = bvh.joints[i];
      const bool is_still = std::find(still.begin(), still.end(), i) != still.end();
      for (size_t k = 0; k < j.channels.size(); ++k) {
        const bool is_rotation = j.channels[k] == BvhChannel::kXrotation || j.channels[k] == BvhChannel::kYrotation ||
                                 j.channels[k] == BvhChannel::kZrotation;
        row[j.first_column + k] = is_rotation ? (is_still ? 0.0 : ang(rng)) : off(rng);
      }
    }
  }
  return bvh;
}

struct TargetCase {
  Rig rig;
  Mapping mapping;
};

// The target: the source's joints (except `dropped`) at their world positions in
// `pose` (source world transforms of some frame), in target axes (`c`), times `scale`,
// with random world rest rotations, and with a helper node inserted above every joint
// listed in `helpers_above`.
inline TargetCase TargetFromSource(std::mt19937& rng, const RawBvh& source, const std::vector<Transform>& pose,
                                   const Mat3& c, double scale, const std::vector<int>& dropped,
                                   const std::vector<int>& helpers_above) {
  TargetCase out;
  Skeleton& skel = out.rig.skeleton;
  out.rig.path = "synthetic";
  out.rig.format = "gltf";
  const int n = source.num_joints();
  std::vector<int> target_of(n, -1);
  std::vector<Transform> world;  // target world rest of each added node
  auto add = [&](const std::string& name, int parent, const Vec3& position, const Quat& rotation) {
    Transform w{rotation, position};
    Transform local = parent < 0 ? w : world[parent].Inverse() * w;
    world.push_back(w);
    return skel.Add(name, parent, local);
  };
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int s = 0; s < n; ++s) {
    if (std::find(dropped.begin(), dropped.end(), s) != dropped.end()) continue;
    int parent = -1;
    for (int a = source.joints[s].parent; a != kNoParent; a = source.joints[a].parent) {
      if (target_of[a] >= 0) {
        parent = target_of[a];
        break;
      }
    }
    const Vec3 position = c * pose[s].translation * scale;
    if (std::find(helpers_above.begin(), helpers_above.end(), s) != helpers_above.end() && parent >= 0) {
      const Vec3 between = world[parent].translation + unit(rng) * (position - world[parent].translation);
      parent = add("helper_" + source.joints[s].name, parent, between, RandomRotation(rng));
    }
    target_of[s] = add("t_" + source.joints[s].name, parent, position, RandomRotation(rng));
    for (const Vec3& e : source.joints[s].end_sites) {
      // The same End Site, in the target node's frame at the target's rest pose.
      const Vec3 tip_world = c * pose[s].Apply(e) * scale;
      skel.end_sites[target_of[s]].push_back(world[target_of[s]].Inverse().Apply(tip_world));
    }
  }
  for (int s = 0; s < n; ++s) {
    if (target_of[s] < 0) continue;
    BonePair pair;
    pair.source = s;
    pair.target = target_of[s];
    pair.role = source.joints[s].name;
    pair.confidence = 1.0;
    pair.reason = "test";
    out.mapping.pairs.push_back(pair);
  }
  std::sort(out.mapping.pairs.begin(), out.mapping.pairs.end(),
            [](const BonePair& a, const BonePair& b) { return a.target < b.target; });
  return out;
}

inline std::vector<Transform> SourceWorld(const RawBvh& source, std::int64_t frame) {
  std::vector<Transform> local, world;
  if (frame < 0) {
    return RestWorld(BvhSkeleton(source));
  }
  BvhFrameLocal(source, frame, &local);
  LocalToWorld(BvhSkeleton(source), local, &world);
  return world;
}

// Worst angle, degrees, between every mapped target limb (nearest mapped ancestor ->
// node) and the source limb of the same two bones, at `frame` after applying `cfg`.
inline double WorstLimbErrorDeg(const RawBvh& source, const Rig& target, const Mapping& mapping, const Cfg& cfg,
                                const ApplyOptions& options, std::int64_t frame, std::int64_t source_frame) {
  std::vector<Transform> target_local, target_world;
  ApplyFrame(source, target, cfg, options, frame, &target_local);
  LocalToWorld(target.skeleton, target_local, &target_world);
  const std::vector<Transform> source_world = SourceWorld(source, source_frame);
  std::vector<int> source_of(target.skeleton.size(), -1);
  for (const BonePair& p : mapping.pairs) source_of[p.target] = p.source;
  double worst = 0.0;
  for (int t = 0; t < target.skeleton.size(); ++t) {
    if (source_of[t] < 0) continue;
    int p = target.skeleton.parents[t];
    while (p != kNoParent && source_of[p] < 0) p = target.skeleton.parents[p];
    if (p == kNoParent) continue;
    const Vec3 dt = target_world[t].translation - target_world[p].translation;
    const Vec3 ds = options.target_from_source_axes *
                    (source_world[source_of[t]].translation - source_world[source_of[p]].translation);
    if (dt.norm() < 1e-9 || ds.norm() < 1e-9) continue;
    worst = std::max(worst, RadToDeg(DirectionAngle(dt, ds)));
  }
  return worst;
}

}  // namespace bvhfit::testing
