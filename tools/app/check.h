// `bvhfit check`: which lines of a (hand-tuned) cfg are wrong, and by how much.
//
// Per cfg line, over every frame of the source clip, in degrees (world limb directions as
// cfg/limb_error.h defines them). A line's limbs move with every line above it in world
// space, so the raw ("applied") error of an elbow also holds the shoulder's mistakes. Two
// views take that out, and a line's own error is the smaller of the two:
//  - chain: every OTHER line is replaced by the solver's line, then each limb of the line
//    is compared with the same limb under the solved cfg. 0 for the solved line itself; a
//    line that differs by a rotation E moves a limb by at most angle(E) (exactly that when
//    the limb is perpendicular to E's axis). Against the solved limbs rather than the
//    source's because where the rigs' proportions differ (a chest whose neck and shoulders
//    cannot all point as the source's) no line reaches 0 against the source.
//  - parent: the cfg as applied, each limb of the line turned by the rotation that best
//    corrects its parent line's limbs (shortest arc for one limb, Kabsch for several),
//    then compared with the same limb under the solved cfg. This view accepts a valid hand
//    cfg that splits twist differently from the solver (a shoulder with another twist and
//    an elbow that makes up for it), which the chain view would blame on the elbow; the
//    chain view in turn is exact where a parent is wrong.
//  - applied: the cfg as it is, judged by the one measure of cfg/bone_measure.h (the line's
//    bone against the source's: leaves by their tail, hips and chest by their body frame;
//    what a viewer sees; shown, not judged, since it carries every error above the line).
// A line is over the threshold when its own mean error is. A line without a limb (a leaf
// such as the head when nothing below it is mapped) is judged by "vs solved" instead:
//  - vs solved: the largest geodesic angle, over the zero pose and every frame, between the
//    local rotations the line and the solved line for the same target node produce
//    (D*P*F*R*F^-1 with each line's own source bone R). Two lines are the same cfg line
//    exactly when this is 0 (at the zero pose it compares P, over frames F), whatever Euler
//    numbers they are written with; unlike limb errors it sees twist. The solved line is
//    printed as the suggested replacement.
// Without a solve (the mapping or solver fails) only the parent view is left, measured
// against the source's limbs.
//
// Structural problems carry their cfg line numbers: lines that do not parse (all of them),
// source or target indices out of range, a target node driven twice (Torque applies the
// last line; `apply` refuses), a source bone whose role (heuristics/mapping.h) differs from
// the role of the target node it drives.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cfg/apply.h"
#include "cfg/bone_measure.h"
#include "cfg/cfg.h"
#include "solver/solve.h"
#include "src/bvh.h"
#include "src/rig.h"
#include "src/status.h"

namespace bvhfit::app {

struct CheckOptions {
  double threshold_deg = 5.0;
  Mat3 target_from_source_axes = Mat3::Identity();  // C
  bool classic = false;                             // as `apply --classic`
  // For the comparison solve and the measures' reference pose: rest, as `solve` and
  // `retarget` default to, so that the solver's own cfg is judged as they measured it.
  SourcePoseKind source_pose = SourcePoseKind::kRest;
  std::int64_t reference_frame = 0;
  // The retarget measures (below) apply the cfg as `apply` would write it: `scale` "S" or
  // "auto", empty = the scale in the cfg's comment line, else auto; `floor` source | none;
  // --feet, --stride and --root-motion as apply's defaults (tools/app/app_apply.h ApplyArgs).
  std::string scale;
  std::string floor = "source";
};

// A problem tied to a cfg line (0 for the file as a whole).
struct CheckProblem {
  int line_number = 0;
  std::string kind;     // "parse", "source-index", "target-index", "duplicate-target", "role", "solve", "missing",
                        // "empty" (no bone line at all)
  std::string message;  // "file:line:column: what" for parse errors
  bool bad_input = false;  // the cfg cannot be applied as it is (`apply` would refuse): exit 2
};

struct CheckLine {
  int line_number = 0;
  int source = -1, target = -1;
  std::string source_name, target_name;
  std::string source_role, target_role;  // empty when the heuristics gave none
  // Limb-direction errors over the frames (see the top of this file); NaN without a limb.
  double own_mean_deg = 0.0, own_max_deg = 0.0;
  std::int64_t own_worst_frame = -1;
  std::string own_basis;        // "solved-chain" or "parent": the view that gave own_*
  double chain_mean_deg = 0.0;  // the two views' means
  double parent_mean_deg = 0.0;
  double applied_mean_deg = 0.0, applied_max_deg = 0.0;
  std::int64_t applied_worst_frame = -1;
  // Versus the solved line of the same target node; NaN when the solver has none.
  double solved_delta_deg = 0.0;
  std::string suggested_line;  // the solved line in Torque's shape (WriteCfg), or empty
  bool measured = false;       // false for lines skipped by a structural problem
  bool over = false;
};

struct CheckReport {
  std::string source_path, target_path, cfg_path;
  double threshold_deg = 5.0;
  std::int64_t frames = 0;
  std::string source_pose_used;  // of the comparison solve
  std::vector<CheckLine> lines;  // in file order, every line that parsed
  std::vector<CheckProblem> problems;
  // The retarget summary's measures of the cfg as applied (cfg/bone_measure.h, the same
  // MeasureRetarget as `retarget`: bone directions, hips rotation change, the floor: lowest
  // leg vertex and whole mesh, planted-foot slide of source and target). Shown, never judged:
  // they do not change the exit code. `measured` false: measure_why_not says why.
  bool measured = false;
  std::string measure_why_not;
  std::string measure_setup;  // the scale, floor, feet, stride and root motion the cfg was applied with
  BoneMeasureStats measure;

  int OverCount() const;
  bool HasBadInput() const;
};

// Parses every line on its own so that all bad lines are reported, not only the first.
// `out` gets the lines that parse; `problems` one "parse" entry per line that does not.
// The file as a whole failing (unreadable) is the returned Status.
Status ParseCfgLenient(const std::string& text, const std::string& file_name, Cfg* out,
                       std::vector<CheckProblem>* problems);

// Loads nothing: the inputs are given. `cfg_text` is the cfg file's contents.
Status CheckCfg(const RawBvh& source, const Rig& target, const std::string& cfg_text, const CheckOptions& options,
                CheckReport* report);

// 0 every line under the threshold and no problem, 1 a line over it or any problem that is
// not bad input (role, missing line, no comparison solve), 2 bad input (a problem whose
// `bad_input` is set: what `apply` refuses). The retarget measures (floor, feet, hips) never
// change it: a hand cfg is judged by its lines; a sinking foot can come from the rigs.
int CheckExitCode(const CheckReport& report);

std::string FormatCheckTable(const CheckReport& report);
std::string CheckReportToJson(const CheckReport& report);

}  // namespace bvhfit::app
