// BVH motion: what the file says (RawBvh), how to read and write it, and its kinematics.
// Conventions: src/conventions.h. Channel values stay in file units and degrees here;
// BvhFrameLocal converts them to Transforms (radians) in one place.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "src/conventions.h"
#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit {

enum class BvhChannel : std::uint8_t {
  kXposition, kYposition, kZposition,
  kXrotation, kYrotation, kZrotation,
  kXscale, kYscale, kZscale,
};
const char* ChannelName(BvhChannel channel);  // "Xposition", ...

// How position channels on NON-root joints are read. Bandai files repeat the OFFSET in
// them (replace); MakeHuman files hold a delta near 0 (add). Root position channels are
// always the root's position (the OFFSET is ignored for the root's motion, as everyone does).
enum class PositionMode { kAuto, kReplace, kAdd };
const char* PositionModeName(PositionMode mode);  // "auto", "replace", "add"

struct BvhJoint {
  std::string name;
  int parent = kNoParent;          // index into RawBvh::joints, parent < index
  Vec3 offset = Vec3::Zero();      // parent_from_joint translation at rest, file units
  std::vector<BvhChannel> channels;
  int first_column = 0;            // column of channels[0] in a frame row
  std::vector<Vec3> end_sites;     // End Site OFFSETs, in this joint's frame
  int line = 0;                    // 1-based line of its ROOT/JOINT keyword
};

// The file as written: joints in file order (ROOT/JOINT declarations; End Sites are
// not joints), one row of `num_columns` values per frame, in file units and degrees.
struct RawBvh {
  std::vector<BvhJoint> joints;
  int num_columns = 0;
  std::int64_t num_frames = 0;     // complete frame lines actually read
  double frame_time_s = 0.0;
  std::vector<double> values;      // num_frames * num_columns, row-major
  PositionMode position_mode = PositionMode::kAdd;  // resolved (never kAuto after reading)
  bool position_mode_detected = false;             // true when kAuto decided it
  std::vector<std::string> warnings;               // e.g. declared frame count mismatch

  int num_joints() const { return static_cast<int>(joints.size()); }
  const double* Row(std::int64_t frame) const { return values.data() + frame * num_columns; }
  double* Row(std::int64_t frame) { return values.data() + frame * num_columns; }
};

struct BvhReadOptions {
  PositionMode position_mode = PositionMode::kAuto;
};

// Parses BVH text. `file_name` is used only in messages ("file:line:column: expected ...").
// On error `out` is left in an unspecified state and the status names the location.
Status ParseBvh(std::string_view text, const std::string& file_name, const BvhReadOptions& options,
                RawBvh* out);
Status ReadBvhFile(const std::string& path, const BvhReadOptions& options, RawBvh* out);

struct BvhWriteOptions {
  int decimals = 6;  // digits after the point for every value
};
// Writes a BVH with the same hierarchy, channel layouts and frame time. Frames are
// streamed to `out` (no whole-file string is built), so huge files stay within memory.
Status WriteBvh(const RawBvh& bvh, const BvhWriteOptions& options, std::FILE* out);
std::string WriteBvhToString(const RawBvh& bvh, const BvhWriteOptions& options);

// The rest skeleton: rest rotations identity, translations = OFFSETs, End Sites kept.
Skeleton BvhSkeleton(const RawBvh& bvh);

// parent_from_joint of every joint at `frame`, applying rotation channels in file order
// (intrinsic) and position channels per bvh.position_mode (root: position replaces OFFSET).
// Scale channels are ignored (bvhfit's Transform is rigid).
void BvhFrameLocal(const RawBvh& bvh, std::int64_t frame, std::vector<Transform>* parent_from_joint);

// The joint's rotation from its channels in one row (identity when it has none).
Quat BvhJointRotation(const BvhJoint& joint, const double* row);

}  // namespace bvhfit
