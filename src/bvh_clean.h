// Editing a RawBvh without changing what it shows: `clean` (the blog's cleanupBVH) and
// `crop` (as bvhacker does). Both return a new RawBvh; writing it (and the number of
// decimals) is WriteBvh's job.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "src/bvh.h"
#include "src/status.h"

namespace bvhfit {

struct BvhCleanOptions {
  // Digits the result will be written with. Also the tolerance (half a unit of the last
  // digit) under which a position channel counts as constant and a scale as 1.
  int decimals = 3;
  double epsilon = 1e-6;        // |value| < epsilon becomes exactly 0 (file units / degrees)
  bool keep_positions = false;  // keep position channels on non-root joints
};

// What CleanBvh changed, in words and counts.
struct BvhCleanReport {
  std::vector<std::string> changes;  // one line per change, for people
  std::int64_t values_zeroed = 0;    // |v| < epsilon set to 0
  int folded_position_joints = 0;    // constant position channels moved into OFFSET
  int dropped_varying_position_joints = 0;
  double max_dropped_position_error = 0.0;  // largest |translation - new OFFSET| lost, file units
  // Per joint: the largest per-axis translation change folding caused (0 where nothing was
  // folded). A joint's world position can move by at most the sum of these up its chain
  // (times sqrt(3)), plus rounding.
  std::vector<double> position_error;
  int dropped_scale_channels = 0;    // scale channels that were 1 on every frame
};

// Cleans `in` (any position mode) into `out`:
//  - non-root joints keep only their rotation channels (and scale channels that are not 1).
//    Their position channels are folded into OFFSET: the new OFFSET is the mean effective
//    translation (per in.position_mode), exact when the channel was constant; when it
//    varied, the largest deviation lost is reported. keep_positions keeps them instead.
//  - scale channels that are 1 on every frame are dropped (bvhfit's kinematics ignore scale).
//  - values with |v| < epsilon become 0.
// The root keeps its position and rotation channels. World joint positions are unchanged
// except for the reported losses, epsilon and the rounding to `decimals` when written.
Status CleanBvh(const RawBvh& in, const BvhCleanOptions& options, RawBvh* out, BvhCleanReport* report);

// Parses "A:B" (0-based frame indices, both inclusive; "A:" means to the last frame and
// ":B" from the first) against a clip of `num_frames` frames.
Status ParseFrameRange(const std::string& text, std::int64_t num_frames, std::int64_t* first, std::int64_t* last);

// Keeps frames first..last (inclusive). Hierarchy, channels and frame time are unchanged.
Status CropBvh(const RawBvh& in, std::int64_t first, std::int64_t last, RawBvh* out);

}  // namespace bvhfit
