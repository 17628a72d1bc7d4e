// Applying a clip whose joint transforms are made once for several passes
// (src/bvh_frames.h BvhLocalFrames): ApplyPlannedFrame reading them instead of turning each
// channel's angle into a rotation again.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "cfg/apply.h"
#include "src/bvh_frames.h"

namespace bvhfit {

// ApplyPlannedFrame(plan, source, frame, ...) with `source_local_frame` = BvhFrameLocal(source,
// frame) (e.g. BvhLocalFrames::Frame(frame)): the same numbers, bit for bit.
void ApplyPlannedFrameFromLocal(const ApplyPlan& plan, const RawBvh& source, std::int64_t frame,
                                const Transform* source_local_frame, ApplyScratch* scratch, Transform* target_local);

// Every frame of `source` through `plan` into `out`, as ApplyCfg fills it for a plan without
// hooks (a plan's after_frame runs inside ApplyPlannedFrame; RunAfterFrame runs it apart).
// `out` keeps its capacity for the next clip. `frames` (optional): the clip's joint
// transforms, made once (the same numbers). `threads` > 1: the frames are split in that many
// runs, each on its own thread with its own scratch (each frame's numbers are its own, so
// the result is the same bits).
void ApplyAllFrames(const ApplyPlan& plan, const RawBvh& source, ApplyScratch* scratch, TargetMotion* out,
                    const BvhLocalFrames* frames = nullptr, int threads = 1);

// `after_frame` on every frame of `motion`, in frame order, on a copy of the frame as
// ApplyPlannedFrame hands it over (`frame_buffer` keeps its capacity): ApplyAllFrames of a
// plan without hooks, then this, is every frame of the plan with the hook, bit for bit.
// `threads` as for ApplyAllFrames: the hook must then be safe to call from several threads
// at once (the stride, feet and root-motion hooks read only their const plans).
void RunAfterFrame(const std::function<void(std::int64_t, std::vector<Transform>*)>& after_frame,
                   std::vector<Transform>* frame_buffer, TargetMotion* motion, int threads = 1);

// Frame `frame` of the target as written: `written`'s frame when given (the frames already
// applied with their hooks), else applied through `plan`. Either way the same numbers.
void PlannedOrWrittenFrame(const ApplyPlan& plan, const RawBvh& source, const TargetMotion* written,
                           std::int64_t frame, ApplyScratch* scratch, Transform* target_local);

}  // namespace bvhfit
