// libFuzzer target: ParseBvh on arbitrary bytes, under every position-channel reading.
// Checks the reader's documented invariants on success so a silent corruption is a
// finding too, not only a crash.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "src/bvh.h"

namespace fuzz_bvh_internal {

inline void Check(bool condition) {
  if (!condition) std::abort();
}

}  // namespace fuzz_bvh_internal

// tests/badinput_regressions_test.cpp includes this file with BVHFIT_FUZZ_ENTRY renamed to
// replay every kept crash input through exactly these checks.
#ifndef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY LLVMFuzzerTestOneInput
#endif

extern "C" int BVHFIT_FUZZ_ENTRY(const std::uint8_t* data, std::size_t size) {
  using namespace bvhfit;
  using fuzz_bvh_internal::Check;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // The first byte picks the position mode so the fuzzer reaches kReplace/kAdd paths
  // without a separate target; the whole input (that byte too) is still the text.
  const PositionMode modes[] = {PositionMode::kAuto, PositionMode::kReplace, PositionMode::kAdd};
  BvhReadOptions options;
  options.position_mode = modes[size > 0 ? data[0] % 3 : 0];
  RawBvh bvh;
  const Status status = ParseBvh(text, "fuzz.bvh", options, &bvh);
  if (!status.ok()) {
    Check(!status.message().empty());
    return 0;
  }
  Check(bvh.position_mode != PositionMode::kAuto);
  Check(bvh.num_frames >= 0);
  Check(static_cast<std::int64_t>(bvh.values.size()) == bvh.num_frames * bvh.num_columns);
  int columns = 0;
  for (int j = 0; j < bvh.num_joints(); ++j) {
    const BvhJoint& joint = bvh.joints[j];
    Check(joint.parent == kNoParent || (joint.parent >= 0 && joint.parent < j));
    Check(joint.first_column == columns);
    columns += static_cast<int>(joint.channels.size());
  }
  Check(columns == bvh.num_columns);
  Check(std::isfinite(bvh.frame_time_s) && bvh.frame_time_s > 0.0);
  for (const double v : bvh.values) Check(std::isfinite(v));
  for (const BvhJoint& joint : bvh.joints) Check(joint.offset.allFinite());
  // Exercise the consumers of a parsed file on a bounded number of frames: kinematics
  // and the writer must accept anything the reader accepted.
  Skeleton skeleton = BvhSkeleton(bvh);
  Check(skeleton.size() == bvh.num_joints());
  std::vector<Transform> local;
  const std::int64_t frames = bvh.num_frames < 4 ? bvh.num_frames : 4;
  for (std::int64_t f = 0; f < frames; ++f) BvhFrameLocal(bvh, f, &local);
  if (bvh.values.size() < 100000) {
    const std::string written = WriteBvhToString(bvh, BvhWriteOptions{});
    RawBvh again;
    // What we write we must read back (round trip of the structure).
    const Status reread = ParseBvh(written, "rewritten.bvh", BvhReadOptions{bvh.position_mode}, &again);
    if (!reread.ok()) {
      std::fprintf(stderr, "re-read failed: %s\n", reread.message().c_str());
      std::abort();
    }
    Check(again.num_joints() == bvh.num_joints());
    Check(again.num_frames == bvh.num_frames);
    Check(again.num_columns == bvh.num_columns);
  }
  return 0;
}
