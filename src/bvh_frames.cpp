#include "src/bvh_frames.h"

#include <algorithm>

namespace bvhfit {

void MakeBvhLocalFrames(const RawBvh& bvh, BvhLocalFrames* out) {
  out->num_joints = bvh.num_joints();
  out->num_frames = bvh.num_frames;
  const size_t n = static_cast<size_t>(out->num_joints);
  out->local.resize(n * static_cast<size_t>(std::max<std::int64_t>(0, bvh.num_frames)));
  std::vector<Transform> frame;
  for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
    BvhFrameLocal(bvh, f, &frame);
    std::copy(frame.begin(), frame.end(), out->local.begin() + static_cast<std::ptrdiff_t>(f * out->num_joints));
  }
}

void BvhFrameWorldFrom(const RawBvh& bvh, const BvhLocalFrames& frames, std::int64_t frame,
                       std::vector<Transform>* world_from_joint) {
  // As BvhFrameWorld: parents come first, so each local becomes its world in place.
  const Transform* local = frames.Frame(frame);
  std::vector<Transform>& t = *world_from_joint;
  t.assign(local, local + frames.num_joints);
  for (size_t i = 0; i < t.size(); ++i) {
    const int p = bvh.joints[i].parent;
    if (p != kNoParent) t[i] = t[static_cast<size_t>(p)] * t[i];
  }
}

}  // namespace bvhfit
