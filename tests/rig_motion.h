// A rig's size and random target motions around its rest pose, for the tests of the
// motion writers.
#pragma once

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cfg/apply.h"
#include "src/rig.h"
#include "src/skeleton.h"
#include "tests/test_util.h"

namespace bvhfit::testing {

// The largest distance between two joints at rest (the rig's units).
inline double RigSize(const Skeleton& s) {
  double size = 0;
  const std::vector<Vec3> p = RestWorldPositions(s);
  for (const Vec3& a : p) {
    for (const Vec3& b : p) size = std::max(size, (a - b).norm());
  }
  return size;
}

// Loads ../shared/datasets/<relative> with its rest from `rest`.
inline ::testing::AssertionResult LoadSharedRig(const std::string& relative, RestSource rest, Rig* rig) {
  RigLoadOptions options;
  options.rest = rest;
  const Status s = LoadRig(SharedDataset(relative), options, rig);
  if (!s.ok()) return ::testing::AssertionFailure() << s.message();
  return ::testing::AssertionSuccess();
}

// Every joint turns by a random rotation (about 40 degrees, normally distributed) from its
// rest in frames `first_posed_frame` and later; node `carrier` (the root line's target,
// -1 for none) also moves by about 0.3 of the rig's extent. Earlier frames are the rest.
inline TargetMotion RandomRigMotion(const Rig& rig, int frames, int carrier, unsigned seed, double frame_time_s,
                                    int first_posed_frame) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  TargetMotion m;
  m.num_nodes = rig.skeleton.size();
  m.num_frames = frames;
  m.frame_time_s = frame_time_s;
  double extent = 0;
  for (const Vec3& p : RestWorldPositions(rig.skeleton)) extent = std::max(extent, p.norm());
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < m.num_nodes; ++j) {
      Transform t = rig.skeleton.rest_local[j];
      if (f >= first_posed_frame) {
        const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
        t.rotation = (t.rotation * Quat(Eigen::AngleAxisd(0.7 * n(rng), axis))).normalized();
        if (j == carrier) t.translation += 0.3 * extent * Vec3(n(rng), n(rng), n(rng));
      }
      m.local.push_back(t);
    }
  }
  return m;
}

}  // namespace bvhfit::testing
