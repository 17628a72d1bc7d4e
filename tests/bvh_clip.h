// Writing short copies of real clips for the tests that run the CLI on folders of them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "src/bvh.h"
#include "tests/test_util.h"

namespace bvhfit::testing {

// Keeps the first `max_frames` frames of `bvh` (all of them when it has fewer).
inline void KeepFirstFrames(std::int64_t max_frames, RawBvh* bvh) {
  if (bvh->num_frames > max_frames) {
    bvh->num_frames = max_frames;
    bvh->values.resize(static_cast<size_t>(max_frames * bvh->num_columns));
  }
}

// Writes `bvh` to `to`, making its folder first; `decimals` as BvhWriteOptions (-1: exact).
inline void WriteBvhClip(const RawBvh& bvh, const std::string& to, int decimals) {
  std::filesystem::create_directories(std::filesystem::path(to).parent_path());
  BvhWriteOptions options;
  options.decimals = decimals;
  WriteFile(to, WriteBvhToString(bvh, options));
}

}  // namespace bvhfit::testing
