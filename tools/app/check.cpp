#include "tools/app/check.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string_view>

#include <fmt/format.h>
#include <Eigen/SVD>
#include <nlohmann/json.hpp>

#include "cfg/bone_measure.h"
#include "cfg/limb_error.h"
#include "heuristics/mapping.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_feet.h"
#include "tools/app/app_solve.h"
#include "src/skeleton.h"

namespace bvhfit::app {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Running mean / max / argmax of a per-frame angle, skipping NaN frames.
struct Stat {
  double sum = 0.0, max = -1.0;
  std::int64_t count = 0, worst = -1;
  void Add(double v, std::int64_t frame) {
    if (!std::isfinite(v)) return;
    sum += v;
    ++count;
    if (v > max) {
      max = v;
      worst = frame;
    }
  }
  double Mean() const { return count ? sum / count : kNaN; }
  double Max() const { return count ? max : kNaN; }
};

// The line's local rotation without D (which both lines of one node share):
// P * F * R * F^-1 with R = C * Rbvh * C^T.
Mat3 LineLocal(const CfgLine& line, const Mat3& c, const Mat3& r_bvh) {
  const Mat3 f = line.Fix();
  return line.Pose() * f * (c * r_bvh * c.transpose()) * f.transpose();
}

// Mean over the limbs of the angle between each limb's direction in two poses of the same
// target (world_from_node, only translations used). NaN when no limb has a length.
double LimbDeviationDeg(const std::vector<CfgLimb>& limbs, const std::vector<Transform>& a,
                        const std::vector<Transform>& b) {
  double sum = 0.0;
  int n = 0;
  for (const CfgLimb& limb : limbs) {
    const Vec3 da = a[limb.target_to].translation - a[limb.target_from].translation;
    const Vec3 db = b[limb.target_to].translation - b[limb.target_from].translation;
    if (da.norm() < 1e-9 || db.norm() < 1e-9) continue;
    sum += RadToDeg(DirectionAngle(da, db));
    ++n;
  }
  return n ? sum / n : kNaN;
}

// The rotation R that best turns unit vectors `from` onto `to` (least squares, Kabsch):
// the shortest arc for one pair, identity for none.
Mat3 BestRotation(const std::vector<Vec3>& from, const std::vector<Vec3>& to) {
  if (from.empty()) return Mat3::Identity();
  if (from.size() == 1) return Quat::FromTwoVectors(from[0], to[0]).toRotationMatrix();
  Mat3 h = Mat3::Zero();
  for (size_t i = 0; i < from.size(); ++i) h += to[i] * from[i].transpose();
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

double RotationAngleDeg(const Mat3& a, const Mat3& b) { return RadToDeg(AngleBetween(Quat(a), Quat(b))); }

// "1 line", "0 lines", "2 lines".
std::string Plural(size_t n, const char* noun) { return fmt::format("{} {}{}", n, noun, n == 1 ? "" : "s"); }

std::string Deg(double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "-"; }

// The retarget summary's measures of the usable lines as `apply` would write them (see
// CheckReport::measure): the scale as apply chooses it, the floor option, apply's default
// feet, stride and root motion, at most kMeasureFrames evenly spaced frames. Not measured
// when the cfg cannot be applied.
Status MeasureAsApplied(const RawBvh& source, const Rig& target, const Cfg& valid, const CheckOptions& options,
                        const std::vector<MeasuredPair>& pairs, std::int64_t reference_frame, CheckReport* report) {
  report->measured = false;
  if (report->HasBadInput()) {
    report->measure_why_not = "the cfg cannot be applied as it is (see the problems)";
    return Status::Ok();
  }
  if (valid.lines.empty()) {
    report->measure_why_not = "no usable cfg line";
    return Status::Ok();
  }
  ApplyOptions apply;
  apply.target_from_source_axes = options.target_from_source_axes;
  apply.classic = options.classic;
  CfgProvenance provenance;
  std::string scale_note = "scale from the cfg's comment line";
  if (options.scale.empty() && ParseCfgComment(valid.comment, &provenance)) {
    apply.scale = provenance.scale;
  } else if (Status s = ScaleFromOption(options.scale.empty() ? "auto" : options.scale, source, target, &apply.scale,
                                        &scale_note);
             !s) {
    return s;
  }
  // After the rotations, what `apply` does with check's --floor and its own defaults for the
  // rest (the stride's root path moves planted feet, so the slide is the written output's).
  const ApplyArgs defaults;
  FeetSetup feet;
  if (Status s = ChooseFloorAndFeet(options.floor, options.classic, defaults.feet, defaults.root_motion,
                                    defaults.stride, target.path, source, target, valid, &apply, nullptr, &feet);
      !s) {
    return s;
  }
  report->measure_setup = fmt::format("scale {:.6g} ({}), --floor {}{}; {}", apply.scale, scale_note, options.floor,
                                      options.classic ? ", --classic" : "", feet.note);
  const std::int64_t step = std::max<std::int64_t>(1, (source.num_frames + kMeasureFrames - 1) / kMeasureFrames);
  if (Status s = MeasureRetarget(source, target, valid, apply, pairs, reference_frame, step, &report->measure); !s) {
    return s;
  }
  report->measured = true;
  return Status::Ok();
}

std::string FormatMeasures(const CheckReport& report) {
  if (!report.measured) return "retarget measures: not measured: " + report.measure_why_not + "\n";
  const BoneMeasureStats& m = report.measure;
  std::string out = fmt::format("retarget measures of the cfg as applied ({}):\n", report.measure_setup);
  out += "  " + FormatMeasureLine(m) + "\n";
  out += "  " + FormatFloorLine(m) + "\n";
  for (const FootMeasure& foot : m.feet) out += "  feet: " + FormatFootMeasure(foot) + "\n";
  for (const std::string& n : m.not_measured) out += "  not measured: " + n + "\n";
  return out;
}

nlohmann::json MeasuresJson(const CheckReport& report) {
  using json = nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  if (!report.measured) return json{{"measured", false}, {"why_not", report.measure_why_not}};
  const BoneMeasureStats& m = report.measure;
  json feet = json::array();
  for (const FootMeasure& f : m.feet) {
    auto side = [&](const FootSideMeasure& x) {
      return json{{"slide_mean_leg_per_s", num(x.slide_mean_leg_per_s)},
                  {"slide_max_leg_per_s", num(x.slide_max_leg_per_s)},
                  {"penetration_max_leg", num(x.penetration_max_leg)}};
    };
    feet.push_back({{"foot", f.name}, {"source", side(f.source)}, {"target", side(f.target)}});
  }
  // The keys of `retarget --report`'s "measure".
  return json{{"measured", true},
              {"applied_with", report.measure_setup},
              {"mean_deg", num(m.mean_deg)},
              {"p95_deg", num(m.p95_deg)},
              {"max_deg", num(m.max_deg)},
              {"frames", m.frames},
              {"hips_change_max_deg", num(m.hips_change_max_deg)},
              {"hips_change_frames_over_5", m.hips_change_frames_over_5},
              {"floor",
               {{"min_leg", num(m.floor_min_leg)},
                {"mean_leg", num(m.floor_mean_leg)},
                {"worst_frame", m.floor_worst_frame},
                {"worst_joint", m.floor_worst_joint},
                {"whole_mesh_min_leg", num(m.floor_any_min_leg)},
                {"whole_mesh_worst_joint", m.floor_any_worst_joint},
                {"how", m.floor_how},
                {"source_min_leg", num(m.source_floor_min_leg)}}},
              {"feet", feet},
              {"not_measured", m.not_measured}};
}

}  // namespace

int CheckReport::OverCount() const {
  return static_cast<int>(std::count_if(lines.begin(), lines.end(), [](const CheckLine& l) { return l.over; }));
}

bool CheckReport::HasBadInput() const {
  return std::any_of(problems.begin(), problems.end(), [](const CheckProblem& p) { return p.bad_input; });
}

Status ParseCfgLenient(const std::string& text, const std::string& file_name, Cfg* out,
                       std::vector<CheckProblem>* problems) {
  out->comment.clear();
  out->lines.clear();
  size_t start = 0;
  int line_number = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string_view line = std::string_view(text).substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (line_number == 1) {
      out->comment = std::string(line);
      if (!out->comment.empty() && out->comment.back() == '\r') out->comment.pop_back();
      continue;
    }
    // The cfg reader's own rules and messages, one line at a time at its own line number
    // (linear in the file: no re-reading of the lines before it).
    CfgLine parsed;
    bool is_bone_line = false;
    if (const Status s = ParseCfgBodyLine(line, file_name, line_number, &parsed, &is_bone_line); !s) {
      problems->push_back(CheckProblem{line_number, "parse", s.message(), true});
      continue;
    }
    if (is_bone_line) out->lines.push_back(parsed);
  }
  return Status::Ok();
}

namespace {

// The cfg file as `check` reads it: every line that parses, a "parse" problem per line that
// does not, and an "empty" one when no bone line is left without any parse problem.
Status ParseHandCfg(const std::string& cfg_text, const std::string& cfg_name, Cfg* hand,
                    std::vector<CheckProblem>* problems) {
  if (Status s = ParseCfgLenient(cfg_text, cfg_name, hand, problems); !s) return s;
  // Empty, comment-only or CR-only (no '\n': all one comment line): `apply` refuses it.
  const bool any_parse_problem =
      std::any_of(problems->begin(), problems->end(), [](const CheckProblem& p) { return p.kind == "parse"; });
  if (hand->lines.empty() && !any_parse_problem) {
    problems->push_back(
        {0, "empty",
         fmt::format("{}: expected at least one bone line `S;T;(a);(b);(c);(d);` after the comment line", cfg_name),
         true});
  }
  return Status::Ok();
}

// Per hand line: whether it can be applied. Indices out of range and a target driven twice
// (Torque applies lines in order, so the last wins; the earlier one is unusable) are
// problems naming the cfg line.
std::vector<bool> FindStructureProblems(const Cfg& hand, int num_source, const Skeleton& target,
                                        const std::string& cfg_name, std::vector<CheckProblem>* problems) {
  const int num_target = target.size();
  auto at = [&](int line_number) { return fmt::format("{}:{}", cfg_name, line_number); };
  std::vector<bool> usable(hand.lines.size(), true);
  std::map<int, int> last_line_of_target;
  for (size_t i = 0; i < hand.lines.size(); ++i) {
    const CfgLine& l = hand.lines[i];
    if (l.source < 0 || l.source >= num_source) {
      problems->push_back({l.line_number, "source-index",
                           fmt::format("{}: source bone index {} is out of range: the source has {} joints (0..{})",
                                       at(l.line_number), l.source, num_source, num_source - 1),
                           true});
      usable[i] = false;
    }
    if (l.target < 0 || l.target >= num_target) {
      problems->push_back({l.line_number, "target-index",
                           fmt::format("{}: target node index {} is out of range: the target has {} nodes (0..{})",
                                       at(l.line_number), l.target, num_target, num_target - 1),
                           true});
      usable[i] = false;
    }
    if (!usable[i]) continue;
    auto it = last_line_of_target.find(l.target);
    if (it != last_line_of_target.end()) {
      const CfgLine& earlier = hand.lines[static_cast<size_t>(it->second)];
      problems->push_back(
          {l.line_number, "duplicate-target",
           fmt::format("{}: target node {} ({}) is driven twice, also by line {}; Torque keeps the last line",
                       at(l.line_number), l.target, target.names[l.target], earlier.line_number),
           true});
      usable[static_cast<size_t>(it->second)] = false;
    }
    last_line_of_target[l.target] = static_cast<int>(i);
  }
  return usable;
}

// The mapping's roles and the comparison solve (check.h): what every line is judged against.
struct Comparison {
  std::vector<std::string> source_role, target_role;  // per joint / node; empty: none
  Cfg solved;
  bool have_solved = false;
  std::int64_t reference_frame = -1;  // the comparison solve's source pose
  std::string source_pose_used;
  std::map<int, int> solved_line_of_target;
};

Comparison SolveComparison(const RawBvh& source, const Skeleton& source_skeleton, const Rig& target,
                           const CheckOptions& options, std::vector<CheckProblem>* problems) {
  Comparison out;
  out.source_role.resize(source.num_joints());
  out.target_role.resize(target.skeleton.size());
  Mapping mapping;
  MapOptions map_options;
  map_options.target_hints = HintsFromRig(target);
  if (Status s = MapSkeletons(source_skeleton, target.skeleton, map_options, &mapping); !s) {
    problems->push_back({0, "solve", "mapping failed, no roles and no solved lines: " + s.message(), false});
    return out;
  }
  for (const BonePair& pair : mapping.pairs) {
    if (pair.source >= 0 && pair.source < source.num_joints()) out.source_role[pair.source] = pair.role;
    if (pair.target >= 0 && pair.target < target.skeleton.size()) out.target_role[pair.target] = pair.role;
  }
  SolveOptions solve_options;
  solve_options.target_from_source_axes = options.target_from_source_axes;
  solve_options.source_pose = options.source_pose;
  solve_options.reference_frame = options.reference_frame;
  SolveReport solve_report;
  if (Status s = SolveCfg(source, target, mapping, solve_options, &out.solved, &solve_report); !s) {
    problems->push_back({0, "solve", "solve failed, no solved lines to compare: " + s.message(), false});
    return out;
  }
  out.have_solved = true;
  out.source_pose_used = solve_report.source_pose_used;
  out.reference_frame = solve_report.reference_frame;
  for (size_t i = 0; i < out.solved.lines.size(); ++i) {
    out.solved_line_of_target[out.solved.lines[i].target] = static_cast<int>(i);
  }
  return out;
}

// The cfg that is measured: the usable lines only (one per target node), and where each
// hand line went (-1: skipped).
struct UsableCfg {
  Cfg valid;
  std::vector<int> valid_index_of_hand;
};

UsableCfg KeepUsableLines(const Cfg& hand, const std::vector<bool>& usable) {
  UsableCfg out;
  out.valid.comment = hand.comment;
  out.valid_index_of_hand.assign(hand.lines.size(), -1);
  for (size_t i = 0; i < hand.lines.size(); ++i) {
    if (!usable[i]) continue;
    out.valid_index_of_hand[i] = static_cast<int>(out.valid.lines.size());
    out.valid.lines.push_back(hand.lines[i]);
  }
  return out;
}

// The applied view is the one measure (cfg/bone_measure.h): every line's bone, leaves and
// body frames included, against the source's at the comparison solve's reference pose.
BoneMeasureInput AppliedMeasureInput(const RawBvh& source, const Skeleton& source_skeleton, const Rig& target,
                                     const Cfg& valid, const Comparison& comparison, const Mat3& c) {
  BoneMeasureInput input;
  input.source = &source_skeleton;
  input.target = &target.skeleton;
  if (comparison.reference_frame >= 0) {
    BvhFrameWorld(source, comparison.reference_frame, &input.source_reference_world);
  } else {
    input.source_reference_world = RestWorld(source_skeleton);
  }
  input.target_rest_world = RestWorld(target.skeleton);
  input.target_from_source_axes = c;
  input.source_turns = SourceJointsThatTurn(source);
  for (const CfgLine& l : valid.lines) {
    input.pairs.push_back(MeasuredPair{l.source, l.target, comparison.target_role[l.target]});
  }
  return input;
}

// A line whose source bone's role differs from its target node's, and a node the solver
// drives that no line does.
void FindRoleAndMissingProblems(const Skeleton& source_skeleton, const Skeleton& target, const Cfg& valid,
                                const Comparison& comparison, const std::string& cfg_name,
                                std::vector<CheckProblem>* problems) {
  for (const CfgLine& l : valid.lines) {
    const std::string& sr = comparison.source_role[l.source];
    const std::string& tr = comparison.target_role[l.target];
    if (!sr.empty() && !tr.empty() && sr != tr) {
      problems->push_back(
          {l.line_number, "role",
           fmt::format("{}:{}: source bone {} ({}) looks like {}, but it drives target node {} ({}), which looks like {}",
                       cfg_name, l.line_number, l.source, source_skeleton.names[l.source], sr, l.target,
                       target.names[l.target], tr),
           false});
    }
  }
  if (!comparison.have_solved) return;
  std::vector<bool> driven(target.size(), false);
  for (const CfgLine& l : valid.lines) driven[l.target] = true;
  for (const CfgLine& l : comparison.solved.lines) {
    if (l.target >= 0 && l.target < target.size() && !driven[l.target]) {
      problems->push_back(
          {0, "missing",
           fmt::format("{}: no line drives target node {} ({}); the solver maps source bone {} ({}) to it", cfg_name,
                       l.target, target.names[l.target], l.source, source_skeleton.names[l.source]),
           false});
    }
  }
}

// The chain view of one line: the solved cfg with this line in place of the solver's (or
// added), and the line's limbs in it.
struct OwnCfg {
  Cfg cfg;
  int index = -1;  // of the line under test in cfg.lines
  std::vector<CfgLimb> limbs;
};

std::vector<OwnCfg> MakeOwnCfgs(const Cfg& valid, const Comparison& comparison, const Skeleton& target) {
  std::vector<OwnCfg> own(valid.lines.size());
  if (!comparison.have_solved) return own;
  for (size_t v = 0; v < valid.lines.size(); ++v) {
    OwnCfg& o = own[v];
    o.cfg.comment = comparison.solved.comment;
    for (const CfgLine& l : comparison.solved.lines) {
      if (l.target == valid.lines[v].target) {
        o.index = static_cast<int>(o.cfg.lines.size());
        o.cfg.lines.push_back(valid.lines[v]);
      } else {
        o.cfg.lines.push_back(l);
      }
    }
    if (o.index < 0) {
      o.index = static_cast<int>(o.cfg.lines.size());
      o.cfg.lines.push_back(valid.lines[v]);
    }
    for (const CfgLimb& limb : CfgLimbs(o.cfg, target)) {
      if (limb.line == o.index) o.limbs.push_back(limb);
    }
  }
  return own;
}

// The parent view's limbs of the cfg as applied: per line, its limbs and the line whose
// limb ends at it.
struct ParentView {
  std::vector<CfgLimb> limbs;
  std::vector<int> parent_of;              // per valid line, -1: none
  std::vector<std::vector<int>> limbs_of;  // per valid line: indices into `limbs`
};

ParentView MakeParentView(const Cfg& valid, const Skeleton& target) {
  ParentView out;
  out.limbs = CfgLimbs(valid, target);
  out.parent_of.assign(valid.lines.size(), -1);
  out.limbs_of.resize(valid.lines.size());
  for (size_t k = 0; k < out.limbs.size(); ++k) {
    out.parent_of[out.limbs[k].child_line] = out.limbs[k].line;
    out.limbs_of[out.limbs[k].line].push_back(static_cast<int>(k));
  }
  return out;
}

// The per-line statistics over the frames (see check.h).
struct LineStats {
  std::vector<Stat> applied, chain, parent;
  std::vector<double> delta_deg;  // vs solved, NaN without a solved line
};

// "Given its parent": the cfg as applied, each line's limbs turned by the rotation that best
// corrects its parent line's limbs, against the solved limbs (the source's without a solve).
void AddParentViewFrame(const ParentView& view, const Mat3& c, bool have_solved,
                        const std::vector<Transform>& source_world, const std::vector<Transform>& target_world,
                        const std::vector<Transform>& solved_world, std::int64_t frame, std::vector<Stat>* parent) {
  const size_t num_limbs = view.limbs.size();
  std::vector<Vec3> limb_target(num_limbs), limb_source(num_limbs);
  std::vector<bool> limb_ok(num_limbs);
  for (size_t k = 0; k < num_limbs; ++k) {
    const CfgLimb& limb = view.limbs[k];
    limb_target[k] = target_world[limb.target_to].translation - target_world[limb.target_from].translation;
    // Against the solved limbs when there is a solve (see check.h), else the source's.
    limb_source[k] = have_solved
                         ? Vec3(solved_world[limb.target_to].translation - solved_world[limb.target_from].translation)
                         : Vec3(c * (source_world[limb.source_to].translation -
                                     source_world[limb.source_from].translation));
    limb_ok[k] = limb_target[k].norm() > 1e-9 && limb_source[k].norm() > 1e-9;
  }
  const size_t num_lines = view.limbs_of.size();
  std::vector<Mat3> parent_fix(num_lines);
  for (size_t v = 0; v < num_lines; ++v) {
    std::vector<Vec3> from, to;
    for (int k : view.limbs_of[v]) {
      if (!limb_ok[k]) continue;
      from.push_back(limb_target[k].normalized());
      to.push_back(limb_source[k].normalized());
    }
    parent_fix[v] = BestRotation(from, to);
  }
  for (size_t v = 0; v < num_lines; ++v) {
    const Mat3 fix = view.parent_of[v] >= 0 ? parent_fix[view.parent_of[v]] : Mat3::Identity();
    double sum = 0.0;
    int n = 0;
    for (int k : view.limbs_of[v]) {
      if (!limb_ok[k]) continue;
      sum += RadToDeg(DirectionAngle(fix * limb_target[k], limb_source[k]));
      ++n;
    }
    if (n) (*parent)[v].Add(sum / n, frame);
  }
}

// Vs solved: the largest angle so far between the local rotations (without D) of each line
// and the solved line for its node, at this frame.
void AddSolvedDeltaFrame(const RawBvh& source, const Cfg& valid, const Comparison& comparison, const Mat3& c,
                         std::int64_t frame, std::vector<double>* delta_deg) {
  const double* row = source.Row(frame);
  for (size_t v = 0; v < valid.lines.size(); ++v) {
    if (!std::isfinite((*delta_deg)[v])) continue;
    const CfgLine& mine = valid.lines[v];
    const CfgLine& theirs = comparison.solved.lines[static_cast<size_t>(comparison.solved_line_of_target.at(mine.target))];
    const Mat3 r_mine = BvhJointRotation(source.joints[mine.source], row).toRotationMatrix();
    const Mat3 r_theirs = BvhJointRotation(source.joints[theirs.source], row).toRotationMatrix();
    (*delta_deg)[v] = std::max((*delta_deg)[v], RotationAngleDeg(LineLocal(mine, c, r_mine), LineLocal(theirs, c, r_theirs)));
  }
}

// Every view of every usable line over every frame of the source.
LineStats MeasureLines(const RawBvh& source, const Rig& target, const Cfg& valid, const Comparison& comparison,
                       const std::vector<BoneMeasureSpec>& applied_specs, const CheckOptions& options) {
  const int num_valid = static_cast<int>(valid.lines.size());
  const Mat3& c = options.target_from_source_axes;
  ApplyOptions apply_options;
  apply_options.target_from_source_axes = c;
  apply_options.classic = options.classic;
  const std::vector<OwnCfg> own = MakeOwnCfgs(valid, comparison, target.skeleton);
  const ParentView parent_view = MakeParentView(valid, target.skeleton);
  LineStats stats;
  stats.applied.resize(num_valid);
  stats.chain.resize(num_valid);
  stats.parent.resize(num_valid);
  stats.delta_deg.assign(num_valid, kNaN);
  // At the zero pose (R = I) the local rotations compare P alone.
  for (int v = 0; v < num_valid; ++v) {
    auto it = comparison.solved_line_of_target.find(valid.lines[v].target);
    if (it == comparison.solved_line_of_target.end()) continue;
    stats.delta_deg[v] =
        RotationAngleDeg(valid.lines[v].Pose(), comparison.solved.lines[static_cast<size_t>(it->second)].Pose());
  }
  std::vector<Transform> source_world, target_local, target_world, solved_world;
  for (std::int64_t f = 0; f < source.num_frames; ++f) {
    BvhFrameWorld(source, f, &source_world);
    if (comparison.have_solved) {
      ApplyFrame(source, target, comparison.solved, apply_options, f, &target_local);
      LocalToWorld(target.skeleton, target_local, &solved_world);
    }
    if (num_valid > 0) {
      ApplyFrame(source, target, valid, apply_options, f, &target_local);
      LocalToWorld(target.skeleton, target_local, &target_world);
      std::vector<double> e;
      BoneErrorsDeg(applied_specs, c, source_world, target_world, &e);
      for (int v = 0; v < num_valid; ++v) stats.applied[v].Add(e[v], f);
      AddParentViewFrame(parent_view, c, comparison.have_solved, source_world, target_world, solved_world, f,
                         &stats.parent);
    }
    for (int v = 0; v < num_valid && comparison.have_solved; ++v) {
      if (own[v].limbs.empty()) continue;
      ApplyFrame(source, target, own[v].cfg, apply_options, f, &target_local);
      LocalToWorld(target.skeleton, target_local, &target_world);
      stats.chain[v].Add(LimbDeviationDeg(own[v].limbs, target_world, solved_world), f);
    }
    AddSolvedDeltaFrame(source, valid, comparison, c, f, &stats.delta_deg);
  }
  return stats;
}

// The solved line in Torque's shape (WriteCfg), or empty without one.
std::string SuggestedLine(const Comparison& comparison, int target) {
  auto it = comparison.solved_line_of_target.find(target);
  if (it == comparison.solved_line_of_target.end()) return "";
  Cfg one;
  one.lines.push_back(comparison.solved.lines[static_cast<size_t>(it->second)]);
  const std::string text = WriteCfg(one);
  const size_t nl = text.find('\n');
  std::string line = nl == std::string::npos ? text : text.substr(nl + 1);
  while (!line.empty() && line.back() == '\n') line.pop_back();
  return line;
}

// One hand line's row of the report; `v` its index among the usable lines (-1: skipped).
CheckLine MakeCheckLine(const CfgLine& l, int v, const Skeleton& source_skeleton, const Skeleton& target,
                        const Comparison& comparison, const LineStats& stats, double threshold_deg) {
  CheckLine out;
  out.line_number = l.line_number;
  out.source = l.source;
  out.target = l.target;
  if (l.source >= 0 && l.source < source_skeleton.size()) {
    out.source_name = source_skeleton.names[l.source];
    out.source_role = comparison.source_role[l.source];
  }
  if (l.target >= 0 && l.target < target.size()) {
    out.target_name = target.names[l.target];
    out.target_role = comparison.target_role[l.target];
  }
  out.own_mean_deg = out.own_max_deg = out.chain_mean_deg = out.parent_mean_deg = out.applied_mean_deg =
      out.applied_max_deg = out.solved_delta_deg = kNaN;
  if (v < 0) return out;
  out.measured = true;
  out.applied_mean_deg = stats.applied[v].Mean();
  out.applied_max_deg = stats.applied[v].Max();
  out.applied_worst_frame = stats.applied[v].worst;
  out.chain_mean_deg = stats.chain[v].Mean();
  out.parent_mean_deg = stats.parent[v].Mean();
  // The line is as good as the better of the two views (see check.h).
  const bool chain_wins = std::isfinite(out.chain_mean_deg) &&
                          (!std::isfinite(out.parent_mean_deg) || out.chain_mean_deg <= out.parent_mean_deg);
  const Stat& o = chain_wins ? stats.chain[v] : stats.parent[v];
  out.own_basis = o.count == 0 ? "" : chain_wins ? "solved-chain" : "parent";
  out.own_mean_deg = o.Mean();
  out.own_max_deg = o.Max();
  out.own_worst_frame = o.worst;
  out.solved_delta_deg = stats.delta_deg[v];
  out.suggested_line = SuggestedLine(comparison, l.target);
  out.over = std::isfinite(out.own_mean_deg)       ? out.own_mean_deg > threshold_deg
             : std::isfinite(out.solved_delta_deg) ? out.solved_delta_deg > threshold_deg
                                                   : false;
  return out;
}

}  // namespace

Status CheckCfg(const RawBvh& source, const Rig& target, const std::string& cfg_text, const CheckOptions& options,
                CheckReport* report) {
  report->threshold_deg = options.threshold_deg;
  report->frames = source.num_frames;
  report->lines.clear();
  report->problems.clear();
  const std::string cfg_name = report->cfg_path.empty() ? "cfg" : report->cfg_path;
  Cfg hand;
  if (Status s = ParseHandCfg(cfg_text, cfg_name, &hand, &report->problems); !s) return s;
  const Skeleton source_skeleton = BvhSkeleton(source);
  const std::vector<bool> usable =
      FindStructureProblems(hand, source.num_joints(), target.skeleton, cfg_name, &report->problems);
  const Comparison comparison = SolveComparison(source, source_skeleton, target, options, &report->problems);
  report->source_pose_used = comparison.source_pose_used;
  const UsableCfg usable_cfg = KeepUsableLines(hand, usable);
  const Cfg& valid = usable_cfg.valid;
  const BoneMeasureInput measure_input =
      AppliedMeasureInput(source, source_skeleton, target, valid, comparison, options.target_from_source_axes);
  const std::vector<BoneMeasureSpec> applied_specs = BuildBoneMeasures(measure_input);
  FindRoleAndMissingProblems(source_skeleton, target.skeleton, valid, comparison, cfg_name, &report->problems);
  const LineStats stats = MeasureLines(source, target, valid, comparison, applied_specs, options);
  for (size_t i = 0; i < hand.lines.size(); ++i) {
    report->lines.push_back(MakeCheckLine(hand.lines[i], usable_cfg.valid_index_of_hand[i], source_skeleton,
                                          target.skeleton, comparison, stats, options.threshold_deg));
  }
  std::stable_sort(report->problems.begin(), report->problems.end(),
                   [](const CheckProblem& a, const CheckProblem& b) { return a.line_number < b.line_number; });
  return MeasureAsApplied(source, target, valid, options, measure_input.pairs, comparison.reference_frame, report);
}

int CheckExitCode(const CheckReport& report) {
  if (report.HasBadInput()) return 2;
  // Any problem (a role mismatch, a node the solver drives that no line does, a comparison
  // that could not be solved) is something the check found: the README's exit 1.
  if (report.OverCount() > 0 || !report.problems.empty()) return 1;
  return 0;
}

std::string FormatCheckTable(const CheckReport& report) {
  std::string out = fmt::format("check {} on {} -> {}: {} frames, threshold {:.2f} deg{}\n", report.cfg_path,
                                report.source_path, report.target_path, report.frames, report.threshold_deg,
                                report.source_pose_used.empty() ? "" : ", solved with source pose " + report.source_pose_used);
  out += fmt::format("{:>5} {:<22} {:<22} {:>8} {:>8} {:>6} {:>8} {:>8} {:>8} {:>8}  {}\n", "line", "source", "target",
                     "own mean", "own max", "worst", "chain", "parent", "applied", "vs solv", "verdict");
  for (const CheckLine& l : report.lines) {
    const std::string src = fmt::format("{} {}", l.source, l.source_name);
    const std::string tgt = fmt::format("{} {}", l.target, l.target_name);
    const std::string verdict = !l.measured ? "not measured" : l.over ? "OVER" : "ok";
    out += fmt::format("{:>5} {:<22.22} {:<22.22} {:>8} {:>8} {:>6} {:>8} {:>8} {:>8} {:>8}  {}\n", l.line_number, src,
                       tgt, Deg(l.own_mean_deg), Deg(l.own_max_deg),
                       l.own_worst_frame >= 0 ? std::to_string(l.own_worst_frame) : "-", Deg(l.chain_mean_deg),
                       Deg(l.parent_mean_deg),
                       Deg(l.applied_mean_deg),
                       Deg(l.solved_delta_deg), verdict);
    if (l.over && !l.suggested_line.empty()) out += fmt::format("      suggested: {}\n", l.suggested_line);
  }
  for (const CheckProblem& p : report.problems) out += fmt::format("{}: {}\n", p.kind, p.message);
  out += FormatMeasures(report);
  out += fmt::format("{} of {} over {:.2f} deg, {}\n", report.OverCount(), Plural(report.lines.size(), "line"),
                     report.threshold_deg, Plural(report.problems.size(), "problem"));
  return out;
}

std::string CheckReportToJson(const CheckReport& report) {
  using json = nlohmann::json;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json j;
  j["source"] = report.source_path;
  j["target"] = report.target_path;
  j["cfg"] = report.cfg_path;
  j["threshold_deg"] = report.threshold_deg;
  j["frames"] = report.frames;
  j["source_pose_used"] = report.source_pose_used;
  j["exit_code"] = CheckExitCode(report);
  json lines = json::array();
  for (const CheckLine& l : report.lines) {
    lines.push_back({{"line", l.line_number},
                     {"source", l.source},
                     {"source_name", l.source_name},
                     {"source_role", l.source_role},
                     {"target", l.target},
                     {"target_name", l.target_name},
                     {"target_role", l.target_role},
                     {"measured", l.measured},
                     {"own_mean_deg", num(l.own_mean_deg)},
                     {"own_max_deg", num(l.own_max_deg)},
                     {"own_worst_frame", l.own_worst_frame},
                     {"own_basis", l.own_basis},
                     {"chain_mean_deg", num(l.chain_mean_deg)},
                     {"parent_mean_deg", num(l.parent_mean_deg)},
                     {"applied_mean_deg", num(l.applied_mean_deg)},
                     {"applied_max_deg", num(l.applied_max_deg)},
                     {"applied_worst_frame", l.applied_worst_frame},
                     {"solved_delta_deg", num(l.solved_delta_deg)},
                     {"suggested_line", l.suggested_line},
                     {"over", l.over}});
  }
  j["lines"] = lines;
  json problems = json::array();
  for (const CheckProblem& p : report.problems) {
    problems.push_back({{"line", p.line_number}, {"kind", p.kind}, {"message", p.message}, {"bad_input", p.bad_input}});
  }
  j["problems"] = problems;
  j["measure"] = MeasuresJson(report);
  return j.dump(2) + "\n";
}

}  // namespace bvhfit::app
