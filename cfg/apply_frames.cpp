#include "cfg/apply_frames.h"

#include <algorithm>
#include <exception>
#include <thread>

namespace bvhfit {
namespace {

// body(first, end, part) over [0, n) in `parts` runs of consecutive frames, the first run on
// this thread and each other on its own; an exception from any run is rethrown here once all
// have ended.
template <typename Body>
void ForFrameRuns(std::int64_t n, int parts, const Body& body) {
  parts = static_cast<int>(std::clamp<std::int64_t>(parts, 1, std::max<std::int64_t>(1, n)));
  if (parts == 1) {
    body(0, n, 0);
    return;
  }
  std::vector<std::thread> others;
  std::vector<std::exception_ptr> failed(static_cast<size_t>(parts));
  for (int k = 1; k < parts; ++k) {
    others.emplace_back([&, k] {
      try {
        body(n * k / parts, n * (k + 1) / parts, k);
      } catch (...) {
        failed[static_cast<size_t>(k)] = std::current_exception();
      }
    });
  }
  try {
    body(0, n / parts, 0);
  } catch (...) {
    failed[0] = std::current_exception();
  }
  for (std::thread& t : others) t.join();
  for (const std::exception_ptr& e : failed) {
    if (e) std::rethrow_exception(e);
  }
}

}  // namespace

void ApplyAllFrames(const ApplyPlan& plan, const RawBvh& source, ApplyScratch* scratch, TargetMotion* out,
                    const BvhLocalFrames* frames, int threads) {
  if (frames && !frames->Fits(source)) frames = nullptr;
  out->num_nodes = static_cast<int>(plan.target_rest_local.size());
  out->num_frames = source.num_frames;
  out->frame_time_s = source.frame_time_s;
  out->translation_node = plan.translation_node;
  out->local.resize(static_cast<size_t>(out->num_nodes) * static_cast<size_t>(source.num_frames));
  std::vector<ApplyScratch> more(static_cast<size_t>(std::max(0, threads - 1)));
  ForFrameRuns(source.num_frames, threads, [&](std::int64_t first, std::int64_t end, int part) {
    ApplyScratch* s = part == 0 ? scratch : &more[static_cast<size_t>(part - 1)];
    for (std::int64_t f = first; f < end; ++f) {
      Transform* local = out->local.data() + f * out->num_nodes;
      if (frames) {
        ApplyPlannedFrameFromLocal(plan, source, f, frames->Frame(f), s, local);
      } else {
        ApplyPlannedFrame(plan, source, f, s, local);
      }
    }
  });
}

void RunAfterFrame(const std::function<void(std::int64_t, std::vector<Transform>*)>& after_frame,
                   std::vector<Transform>* frame_buffer, TargetMotion* motion, int threads) {
  const size_t nodes = static_cast<size_t>(motion->num_nodes);
  std::vector<std::vector<Transform>> more(static_cast<size_t>(std::max(0, threads - 1)));
  ForFrameRuns(motion->num_frames, threads, [&](std::int64_t first, std::int64_t end, int part) {
    std::vector<Transform>* buffer = part == 0 ? frame_buffer : &more[static_cast<size_t>(part - 1)];
    for (std::int64_t f = first; f < end; ++f) {
      Transform* local = motion->local.data() + f * motion->num_nodes;
      buffer->assign(local, local + nodes);
      after_frame(f, buffer);
      std::copy(buffer->begin(), buffer->end(), local);
    }
  });
}

void PlannedOrWrittenFrame(const ApplyPlan& plan, const RawBvh& source, const TargetMotion* written,
                           std::int64_t frame, ApplyScratch* scratch, Transform* target_local) {
  if (written) {
    std::copy(written->Frame(frame), written->Frame(frame) + written->num_nodes, target_local);
  } else {
    ApplyPlannedFrame(plan, source, frame, scratch, target_local);
  }
}

}  // namespace bvhfit
