// Applying a clip whose joint transforms are made once for several passes
// (src/bvh_frames.h BvhLocalFrames): ApplyPlannedFrame reading them instead of turning each
// channel's angle into a rotation again.
#pragma once

#include <cstdint>

#include "cfg/apply.h"
#include "src/bvh_frames.h"

namespace bvhfit {

// ApplyPlannedFrame(plan, source, frame, ...) with `source_local_frame` = BvhFrameLocal(source,
// frame) (e.g. BvhLocalFrames::Frame(frame)): the same numbers, bit for bit.
void ApplyPlannedFrameFromLocal(const ApplyPlan& plan, const RawBvh& source, std::int64_t frame,
                                const Transform* source_local_frame, ApplyScratch* scratch, Transform* target_local);

}  // namespace bvhfit
