// The Ceres fit: per mapped target node a world alignment rotation A, turned into the
// classic cfg's closed form (../shared/docs/cfg-format.md).
#pragma once

#include <string>
#include <vector>

#include "cfg/cfg.h"
#include "heuristics/mapping.h"
#include "src/bvh.h"
#include "src/rig.h"

namespace bvhfit {

enum class SourcePoseKind { kRest, kFrame, kAuto };

struct SolveOptions {
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  SourcePoseKind source_pose = SourcePoseKind::kRest;
  std::int64_t reference_frame = 0;                 // for kFrame
};

struct BoneSolveReport {
  int source = -1, target = -1;
  std::string source_name, target_name, role;
  double residual_deg = 0.0;   // limb-direction error after the fit
  std::string twist;           // how its twist was decided
  double confidence = 0.0;     // mapping confidence
};

struct SolveReport {
  std::vector<BoneSolveReport> bones;
  std::string source_pose_used;  // "rest" or "frame:N", with the reason when auto chose
  std::vector<std::string> notes;
};

Status SolveCfg(const RawBvh& source, const Rig& target, const Mapping& mapping, const SolveOptions& options,
                Cfg* cfg, SolveReport* report);

}  // namespace bvhfit
