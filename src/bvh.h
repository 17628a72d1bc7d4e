// BVH motion: what the file says (RawBvh), how to read and write it, and its kinematics.
// Conventions: src/conventions.h. Channel values stay in file units and degrees here;
// BvhFrameLocal converts them to Transforms (radians) in one place.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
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
//
// Why the root replaces: 10_01 has root OFFSET (-6.31, 38.34, 31.82) and frame 0 root
// position (23.36, 39.77, -32.10); both Y values are the hip height (the legs are ~38 long),
// so adding them would float the figure a full leg length above the ground. Assimp's
// BVHLoader (keyed position components overwrite the node translation) and Blender's importer
// (positions taken as absolute) read it the same way. Only axes that have a channel are
// replaced; an axis without a channel keeps its OFFSET component.
//
// kAuto decides from the data (ParseBvh): over every non-root position channel it compares
// sum |value - OFFSET| (small for replace) with sum |value| (small for add); ties go to add.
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
  // True when kAuto decided it from non-root position channels. False when the caller forced
  // a mode, or when the file has no non-root position channel (the mode then changes nothing).
  bool position_mode_detected = false;
  std::int64_t declared_frames = 0;                // what "Frames:" said (may differ)
  std::vector<std::string> warnings;               // e.g. declared frame count mismatch

  // 1 after a whole read. A summary read (BvhReadOptions::max_stored_frames) keeps only
  // frames 0, frame_stride, 2 * frame_stride, ...: Row(k) is then frame k * frame_stride.
  std::int64_t frame_stride = 1;

  int num_joints() const { return static_cast<int>(joints.size()); }
  std::int64_t num_stored_frames() const {
    return num_columns > 0 ? static_cast<std::int64_t>(values.size()) / num_columns : num_frames;
  }
  const double* Row(std::int64_t frame) const { return values.data() + frame * num_columns; }
  double* Row(std::int64_t frame) { return values.data() + frame * num_columns; }
};

struct BvhReadOptions {
  PositionMode position_mode = PositionMode::kAuto;
  // Nesting deeper than this is refused with a located error. Real skeletons nest < 64
  // levels; the parser itself uses an explicit stack, so this only bounds silly input.
  int max_depth = 1024;
  // More joints than this are refused: the largest real rig here has 173, and later stages
  // (mapping, solving) are not meant for tens of thousands.
  int max_joints = 10000;
  // 0 keeps every frame. N > 0 reads a summary: every line is still validated, but only
  // about N evenly spaced frames (frame 0 always) are kept, and the file is read in chunks,
  // so memory does not grow with the file (`info`).
  std::int64_t max_stored_frames = 0;
  // Frame times outside [min, max] seconds are refused where "Frame Time:" says them:
  // 1e-6 s (1 MHz) is far above any capture rate and keeps fps and key times finite;
  // 3600 s (one frame an hour) keeps durations printable and within float32 for glTF.
  double min_frame_time_s = 1e-6;
  double max_frame_time_s = 3600.0;
  // Every world position the file can produce (OFFSETs summed down a chain, End Sites,
  // position channel values at any frame) must lie within this distance of the origin.
  // Each number may be finite while their sum or square is not (OFFSET 1e308 twice);
  // below 1e150, lengths, their squares and products of two stay finite in double. The
  // check uses a bound (the sum of |components| along each chain), so it never misses.
  double max_world_extent = 1e150;
};

// Parses BVH text. `file_name` is used only in messages ("file:line:column: expected ...").
// On error `out` is left in an unspecified state and the status names the location.
Status ParseBvh(std::string_view text, const std::string& file_name, const BvhReadOptions& options,
                RawBvh* out);
Status ReadBvhFile(const std::string& path, const BvhReadOptions& options, RawBvh* out);

struct BvhWriteOptions {
  // Digits after the point for every number (OFFSETs and channel values). Trailing zeros
  // are trimmed ("12.5", "0"), so a value is exact to +-0.5 * 10^-decimals.
  // A negative value writes the shortest text that reads back to the same double.
  int decimals = 6;
};
// Writes a BVH with the same hierarchy, channel layouts and frame time. Frames are
// streamed to `out` (no whole-file string is built), so huge files stay within memory.
Status WriteBvh(const RawBvh& bvh, const BvhWriteOptions& options, std::FILE* out);
std::string WriteBvhToString(const RawBvh& bvh, const BvhWriteOptions& options);
// One number as the writer writes it into `out` (at least kBvhNumberChars bytes); returns
// the end. decimals >= 0: std::to_chars's fixed text with that many digits after the
// point, trailing zeros and a trailing point trimmed; < 0: the shortest text that reads
// back to v; "-0" is written "0".
constexpr int kBvhNumberChars = 400;
char* FormatBvhNumber(double v, int decimals, char* out);
// The same file for a motion made one frame at a time: the hierarchy, channels and frame
// time of `header` (its values are not read) and `num_frames` rows, row f being what
// `row(f, values)` puts in header.num_columns doubles. Holds one row, never the motion.
using BvhRowFunction = std::function<void(std::int64_t frame, double* values)>;
Status WriteBvhRows(const RawBvh& header, std::int64_t num_frames, const BvhRowFunction& row,
                    const BvhWriteOptions& options, std::FILE* out);

// The rest skeleton: rest rotations identity, translations = OFFSETs, End Sites kept.
Skeleton BvhSkeleton(const RawBvh& bvh);

// parent_from_joint of every joint at `frame`, applying rotation channels in file order
// (intrinsic) and position channels per bvh.position_mode (root: position replaces OFFSET).
// Scale channels are ignored (bvhfit's Transform is rigid).
void BvhFrameLocal(const RawBvh& bvh, std::int64_t frame, std::vector<Transform>* parent_from_joint);

// The joint's rotation from its channels in one row (identity when it has none).
Quat BvhJointRotation(const BvhJoint& joint, const double* row);

// world_from_joint of every joint at `frame` (BvhFrameLocal composed down the hierarchy).
void BvhFrameWorld(const RawBvh& bvh, std::int64_t frame, std::vector<Transform>* world_from_joint);

// `text` safe to print in a message or a terminal: bytes outside printable ASCII become
// \xNN (file names and joint names may hold ESC, NUL or Latin-1), cut after `max_bytes`.
std::string PrintableForMessage(std::string_view text, size_t max_bytes = 40);

// Parses one number the way the reader does (optional sign, leading '.', exponents; finite
// only). Returns false when `text` is not exactly one such number.
bool ParseBvhNumber(std::string_view text, double* value);

// The up axis the figure stands along: +Y, -Y, +Z, ... ("+Y" = index 1, sign +1). Uses the
// pose of frame 0 (the zero pose when there are no frames, because some files, e.g. Bandai,
// have a zero pose that is not a standing figure): the direction from the mean of the
// foot/ankle/toe joints to the head joint, by name; without such names, the axis of the
// largest extent. `reason` says which rule decided.
struct UpAxisGuess {
  int axis = 1;   // 0 = X, 1 = Y, 2 = Z
  int sign = 1;   // +1 or -1
  std::string reason;
  std::string Name() const;  // "+Y"
};
UpAxisGuess GuessBvhUpAxis(const RawBvh& bvh);

}  // namespace bvhfit
