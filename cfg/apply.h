// Applying a cfg to a BVH motion, bit-for-bit as Torque's importBvh does:
//   local_T(frame) = D_T * P * F * R * F^-1,   R = C * Rbvh(frame) * C^T
// (../shared/docs/cfg-format.md). C is `target_from_source_axes`.
#pragma once

#include <cstdint>
#include <vector>

#include "cfg/cfg.h"
#include "src/bvh.h"
#include "src/rig.h"

namespace bvhfit {

struct ApplyOptions {
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  double scale = 1.0;          // target length units per source length unit
  // Torque exactly: unmapped source bones between mapped ones are ignored. When false,
  // their rotations are composed into the next mapped descendant.
  bool classic = false;
};

// The retargeted motion on the target rig: parent_from_joint for every target node and
// frame (row-major: frame * num_nodes + node). Rotations and translations in target units.
struct TargetMotion {
  int num_nodes = 0;
  std::int64_t num_frames = 0;
  double frame_time_s = 0.0;
  std::vector<Transform> local;
  const Transform* Frame(std::int64_t f) const { return local.data() + f * num_nodes; }
};

// Validates the cfg against both skeletons (indices in range, no target driven twice);
// errors name the cfg line.
Status ValidateCfg(const Cfg& cfg, const RawBvh& source, const Rig& target, const std::string& cfg_name);

// One frame, for streaming writers: parent_from_joint of every target node.
void ApplyFrame(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                std::int64_t frame, std::vector<Transform>* target_local);

Status ApplyCfg(const RawBvh& source, const Rig& target, const Cfg& cfg, const ApplyOptions& options,
                TargetMotion* out);

}  // namespace bvhfit
