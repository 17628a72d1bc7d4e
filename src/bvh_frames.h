// Every frame's joint transforms of a clip, made once (issue 16). A clip's rotations are
// read by several passes (its contacts, its apply, the measure); each channel's sine and
// cosine is the larger part of what a pass costs, so a caller that runs several passes
// over one clip makes them once here and every pass reads the same numbers.
#pragma once

#include <cstdint>
#include <vector>

#include "src/bvh.h"
#include "src/conventions.h"

namespace bvhfit {

struct BvhLocalFrames {
  int num_joints = 0;
  std::int64_t num_frames = 0;
  // BvhFrameLocal of every frame, frame-major: local[frame * num_joints + joint].
  std::vector<Transform> local;
  const Transform* Frame(std::int64_t frame) const { return local.data() + frame * num_joints; }
  // Whether these are `bvh`'s frames by shape (the caller keeps them with their clip).
  bool Fits(const RawBvh& bvh) const {
    return num_joints == bvh.num_joints() && num_frames == bvh.num_frames && num_frames > 0 &&
           local.size() == static_cast<size_t>(num_frames) * static_cast<size_t>(num_joints);
  }
};

// BvhFrameLocal(bvh, f) for every frame f into out (its buffer keeps its capacity).
void MakeBvhLocalFrames(const RawBvh& bvh, BvhLocalFrames* out);

// BvhFrameWorld(bvh, frame) composed from the made frames: the same numbers.
void BvhFrameWorldFrom(const RawBvh& bvh, const BvhLocalFrames& frames, std::int64_t frame,
                       std::vector<Transform>* world_from_joint);

}  // namespace bvhfit
