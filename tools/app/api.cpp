// include/bvhfit/bvhfit.h over the application layer. Each call is the function the
// command itself runs, so a change there changes both: LoadSolveSource (solve, retarget,
// check), LoadRig, MapOntoRig (map, solve, retarget), ChooseSolveOptions + SolveMapping +
// MeasureSolvedAsApplied (solve), PrepareApplied (apply before it writes), WriteApplied
// (apply), CheckLoaded (check). The only work here is converting between the public plain
// structs and the internal ones, one conversion per struct.
#include "bvhfit/bvhfit.h"

#include <cctype>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>

#include "cfg/apply.h"
#include "cfg/cfg.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/io.h"
#include "src/quat_io.h"
#include "src/rig.h"
#include "tools/app/app.h"
#include "tools/app/app_apply.h"
#include "tools/app/app_check.h"
#include "tools/app/app_map.h"
#include "tools/app/app_solve.h"
#include "tools/app/check.h"

#ifndef BVHFIT_VERSION_STRING
#define BVHFIT_VERSION_STRING "unknown"
#endif

namespace bvhfit::api {
namespace internal {

struct SourceData {
  RawBvh bvh;  // turned Y-up
  Skeleton skeleton;  // BvhSkeleton(bvh): names and parents as the mapping sees them
  std::string path, asf, source_up_note;
};
struct RigData {
  bvhfit::Rig rig;
};
struct ApplyPlanData {
  std::shared_ptr<const SourceData> source;
  std::shared_ptr<const RigData> rig;
  bvhfit::Cfg cfg;
  bvhfit::ApplyOptions options;
  // Made once here, not per frame (ApplyFrame would make a whole plan on every call); it
  // refers to rig->rig.skeleton, which lives as long as this.
  bvhfit::ApplyPlan plan;
  std::string notes;
};

struct Access {
  static const std::shared_ptr<const SourceData>& Of(const Source& s) { return s.data_; }
  static const std::shared_ptr<const RigData>& Of(const Rig& r) { return r.data_; }
  static const std::shared_ptr<const ApplyPlanData>& Of(const ApplyPlan& p) { return p.data_; }
  static void Set(Source* s, std::shared_ptr<const SourceData> d) { s->data_ = std::move(d); }
  static void Set(Rig* r, std::shared_ptr<const RigData> d) { r->data_ = std::move(d); }
  static void Set(ApplyPlan* p, std::shared_ptr<const ApplyPlanData> d) { p->data_ = std::move(d); }
};

}  // namespace internal

namespace {

using internal::Access;

// Reads "<file>:<line>:<column>: " (Status::AtLocation) or "<file>:<line>: " after the
// start of `rest`; false when `rest` does not start that way.
bool ParseLocation(const std::string& rest, int* line, int* column) {
  size_t i = 0;
  auto number = [&](int* out) {
    if (i >= rest.size() || rest[i] != ':') return false;
    size_t j = i + 1;
    long long v = 0;
    while (j < rest.size() && std::isdigit(static_cast<unsigned char>(rest[j])) && v < 1000000000) {
      v = v * 10 + (rest[j] - '0');
      ++j;
    }
    if (j == i + 1) return false;
    *out = static_cast<int>(v);
    i = j;
    return true;
  };
  if (!number(line)) return false;
  if (!number(column)) *column = 0;
  return i < rest.size() && rest[i] == ':';
}

// The public status of an internal one. `files` are the call's inputs: the one the
// message starts with is `file` (the longest match, so "a.gltf" does not take
// "a.gltf.bin"'s messages), and a location right after it gives line and column.
Status FromStatus(const bvhfit::Status& s, const std::vector<std::string>& files = {}) {
  Status out;
  if (s.ok()) return out;
  out.message = s.message().empty() ? std::string("unknown error") : s.message();
  size_t best = 0;
  for (const std::string& f : files) {
    if (f.empty() || f.size() <= best || out.message.compare(0, f.size(), f) != 0) continue;
    if (out.message.size() > f.size() && out.message[f.size()] != ':') continue;
    best = f.size();
    out.file = f;
  }
  if (!out.file.empty()) {
    int line = 0, column = 0;
    if (ParseLocation(out.message.substr(best), &line, &column)) {
      out.line = line;
      out.column = column;
    }
  }
  return out;
}

Status Error(const std::string& message) { return FromStatus(bvhfit::Status::Error(message)); }

// One conversion per struct, each way.
bvhfit::EulerDeg ToInternal(const EulerDeg& e) { return {e.x, e.y, e.z}; }
EulerDeg FromInternal(const bvhfit::EulerDeg& e) { return {e.x, e.y, e.z}; }

bvhfit::Cfg ToInternal(const Cfg& cfg) {
  bvhfit::Cfg out;
  out.comment = cfg.comment;
  for (const CfgLine& l : cfg.lines) {
    bvhfit::CfgLine line;
    line.source = l.source;
    line.target = l.target;
    line.pose_a = ToInternal(l.pose_a);
    line.pose_b = ToInternal(l.pose_b);
    line.fix_a = ToInternal(l.fix_a);
    line.fix_b = ToInternal(l.fix_b);
    line.line_number = l.line_number;
    out.lines.push_back(line);
  }
  return out;
}

Cfg FromInternal(const bvhfit::Cfg& cfg, const std::string& file_name) {
  Cfg out;
  out.comment = cfg.comment;
  out.file_name = file_name;
  for (const bvhfit::CfgLine& l : cfg.lines) {
    CfgLine line;
    line.source = l.source;
    line.target = l.target;
    line.pose_a = FromInternal(l.pose_a);
    line.pose_b = FromInternal(l.pose_b);
    line.fix_a = FromInternal(l.fix_a);
    line.fix_b = FromInternal(l.fix_b);
    line.line_number = l.line_number;
    out.lines.push_back(line);
  }
  return out;
}

// The name a cfg's errors carry: its file, else "cfg" (as cfg/apply.h's ApplyCfg).
std::string CfgName(const Cfg& cfg) { return cfg.file_name.empty() ? std::string("cfg") : cfg.file_name; }

// A loaded source and rig as the application layer holds them.
struct Loaded {
  const internal::SourceData& source;
  const bvhfit::Rig& rig;
};
Status NeedLoaded(const Source& source, const Rig& rig) {
  if (!source.loaded()) return Error("no source loaded (call LoadSource first)");
  if (!rig.loaded()) return Error("no rig loaded (call LoadRig first)");
  return Status();
}
Loaded Of(const Source& source, const Rig& rig) { return Loaded{*Access::Of(source), Access::Of(rig)->rig}; }

Mapping FromInternal(const bvhfit::Mapping& mapping, const Skeleton& source, const Skeleton& target) {
  Mapping out;
  for (const bvhfit::BonePair& p : mapping.pairs) {
    out.pairs.push_back(BonePair{p.source, p.target, source.names[p.source], target.names[p.target], p.role,
                                 p.confidence, p.reason});
  }
  out.unmapped_source = mapping.unmapped_source;
  out.unmapped_target = mapping.unmapped_target;
  out.warnings = mapping.warnings;
  out.source_is_humanoid = mapping.source_is_humanoid;
  out.target_is_humanoid = mapping.target_is_humanoid;
  out.json = app::MappingJson(source, target, mapping);
  return out;
}

// A (possibly edited) public mapping as the solver takes it; indices are checked.
Status ToInternal(const Mapping& mapping, const Skeleton& source, const Skeleton& target, bvhfit::Mapping* out) {
  for (size_t i = 0; i < mapping.pairs.size(); ++i) {
    const BonePair& p = mapping.pairs[i];
    if (p.source < 0 || p.source >= source.size() || p.target < 0 || p.target >= target.size()) {
      return Error(fmt::format("mapping pair {} ({} -> {}): expected a source joint index in 0..{} and a target "
                               "node index in 0..{}",
                               i, p.source, p.target, source.size() - 1, target.size() - 1));
    }
    bvhfit::BonePair pair;
    pair.source = p.source;
    pair.target = p.target;
    pair.role = p.role;
    pair.confidence = p.confidence;
    pair.reason = p.reason;
    out->pairs.push_back(std::move(pair));
  }
  out->unmapped_source = mapping.unmapped_source;
  out->unmapped_target = mapping.unmapped_target;
  out->warnings = mapping.warnings;
  out->source_is_humanoid = mapping.source_is_humanoid;
  out->target_is_humanoid = mapping.target_is_humanoid;
  return Status();
}

// The public apply options as `apply`'s own arguments (tools/app/app_apply.h), for
// PrepareApplied and WriteApplied. Options after the rotation retarget (floor, feet, root
// motion, and any new one of their kind) are passed through here.
app::ApplyArgs ToInternal(const internal::SourceData& source, const bvhfit::Rig& rig, const ApplyOptions& options) {
  app::ApplyArgs args;
  args.source = source.path;
  args.asf = source.asf;
  args.target = rig.path;
  args.target_up = options.target_up;
  args.scale = options.scale;
  args.floor = options.floor;
  args.classic = options.classic;
  args.feet = options.feet;
  args.root_motion = options.root_motion;
  args.stride = options.stride;
  return args;
}

app::CheckArgs ToInternal(const internal::SourceData& source, const bvhfit::Rig& rig, const std::string& cfg_name,
                          const CheckOptions& options) {
  app::CheckArgs args;
  args.source = source.path;
  args.target = rig.path;
  args.cfg = cfg_name;
  args.threshold_deg = options.threshold_deg;
  args.target_up = options.target_up;
  args.source_pose = options.source_pose;
  args.classic = options.classic;
  args.scale = options.scale;
  args.floor = options.floor;
  return args;
}

}  // namespace

const char* Version() { return BVHFIT_VERSION_STRING; }

// ---- Source, Rig, ApplyPlan accessors ----

Source::Source() = default;
bool Source::loaded() const { return data_ != nullptr; }
const std::string& Source::path() const {
  static const std::string kEmpty;
  return data_ ? data_->path : kEmpty;
}
int Source::num_joints() const { return data_ ? data_->skeleton.size() : 0; }
const std::vector<std::string>& Source::joint_names() const {
  static const std::vector<std::string> kEmpty;
  return data_ ? data_->skeleton.names : kEmpty;
}
std::vector<int> Source::joint_parents() const { return data_ ? data_->skeleton.parents : std::vector<int>(); }
std::int64_t Source::num_frames() const { return data_ ? data_->bvh.num_frames : 0; }
double Source::frame_time_s() const { return data_ ? data_->bvh.frame_time_s : 0.0; }
const std::string& Source::source_up_note() const {
  static const std::string kEmpty;
  return data_ ? data_->source_up_note : kEmpty;
}
const std::vector<std::string>& Source::warnings() const {
  static const std::vector<std::string> kEmpty;
  return data_ ? data_->bvh.warnings : kEmpty;
}

Rig::Rig() = default;
bool Rig::loaded() const { return data_ != nullptr; }
const std::string& Rig::path() const {
  static const std::string kEmpty;
  return data_ ? data_->rig.path : kEmpty;
}
const std::string& Rig::format() const {
  static const std::string kEmpty;
  return data_ ? data_->rig.format : kEmpty;
}
int Rig::num_nodes() const { return data_ ? data_->rig.skeleton.size() : 0; }
const std::vector<std::string>& Rig::node_names() const {
  static const std::vector<std::string> kEmpty;
  return data_ ? data_->rig.skeleton.names : kEmpty;
}
std::vector<int> Rig::node_parents() const { return data_ ? data_->rig.skeleton.parents : std::vector<int>(); }
const std::vector<std::string>& Rig::warnings() const {
  static const std::vector<std::string> kEmpty;
  return data_ ? data_->rig.warnings : kEmpty;
}

ApplyPlan::ApplyPlan() = default;
bool ApplyPlan::ready() const { return data_ != nullptr; }
int ApplyPlan::num_nodes() const { return data_ ? data_->rig->rig.skeleton.size() : 0; }
std::int64_t ApplyPlan::num_frames() const { return data_ ? data_->source->bvh.num_frames : 0; }
double ApplyPlan::frame_time_s() const { return data_ ? data_->source->bvh.frame_time_s : 0.0; }
int ApplyPlan::translation_node() const { return data_ ? data_->plan.translation_node : -1; }
double ApplyPlan::scale() const { return data_ ? data_->options.scale : 0.0; }
const std::string& ApplyPlan::notes() const {
  static const std::string kEmpty;
  return data_ ? data_->notes : kEmpty;
}

// ---- Loading ----

Status LoadSource(const std::string& path, const SourceOptions& options, Source* out) {
  auto data = std::make_shared<internal::SourceData>();
  data->path = path;
  data->asf = options.asf;
  if (bvhfit::Status s = app::LoadSolveSource(path, options.asf, options.source_up, &data->bvh, &data->source_up_note);
      !s) {
    return FromStatus(s, {path, options.asf});
  }
  data->skeleton = BvhSkeleton(data->bvh);
  Access::Set(out, std::move(data));
  return Status();
}

Status LoadRig(const std::string& path, const RigOptions& options, Rig* out) {
  RigLoadOptions rig_options;
  if (!ParseRestSource(options.rest, &rig_options.rest)) {
    return Error("--rest " + options.rest + ": expected bind or node");
  }
  rig_options.skin = options.skin;
  auto data = std::make_shared<internal::RigData>();
  if (bvhfit::Status s = bvhfit::LoadRig(path, rig_options, &data->rig); !s) {
    return FromStatus(s, {path});  // a .gltf's buffer files are named by their own path
  }
  Access::Set(out, std::move(data));
  return Status();
}

// ---- Mapping ----

Status Map(const Source& source, const Rig& rig, const MapOptions& options, Mapping* out) {
  if (Status s = NeedLoaded(source, rig); !s) return s;
  const Loaded in = Of(source, rig);
  bvhfit::MapOptions map_options;
  if (!options.overrides_file.empty()) {
    if (bvhfit::Status s = ReadMapOverrides(options.overrides_file, &map_options.overrides); !s) {
      return FromStatus(s, {options.overrides_file});
    }
  }
  for (size_t i = 0; i < options.overrides.size(); ++i) {
    MapOverride o;
    o.source_name = options.overrides[i].first;
    o.target_name = options.overrides[i].second;
    o.line_number = static_cast<int>(i) + 1;  // errors say "MapOptions.overrides:N"
    o.file_name = "MapOptions.overrides";
    map_options.overrides.push_back(std::move(o));
  }
  bvhfit::Mapping mapping;
  if (bvhfit::Status s = app::MapOntoRig(in.source.skeleton, in.rig, map_options, &mapping); !s) {
    return FromStatus(s, {options.overrides_file, "MapOptions.overrides"});
  }
  *out = FromInternal(mapping, in.source.skeleton, in.rig.skeleton);
  return Status();
}

// ---- Cfg text ----

Status ParseCfg(const std::string& text, const std::string& file_name, Cfg* out) {
  bvhfit::Cfg cfg;
  if (bvhfit::Status s = bvhfit::ParseCfg(text, file_name, &cfg); !s) return FromStatus(s, {file_name});
  *out = FromInternal(cfg, file_name);
  return Status();
}

Status ReadCfgFile(const std::string& path, Cfg* out) {
  bvhfit::Cfg cfg;
  if (bvhfit::Status s = bvhfit::ReadCfgFile(path, &cfg); !s) return FromStatus(s, {path});
  *out = FromInternal(cfg, path);
  return Status();
}

std::string CfgText(const Cfg& cfg) { return WriteCfg(ToInternal(cfg)); }

Status WriteCfgFile(const std::string& path, const Cfg& cfg, const std::vector<std::string>& inputs) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".cfg") return Error(fmt::format("{}: expected a .cfg output", path));
  if (bvhfit::Status s = CheckOutputNotInput(path, inputs); !s) return FromStatus(s);
  return FromStatus(WriteFileAtomic(path, CfgText(cfg)));
}

// ---- Solve ----

Status Solve(const Source& source, const Rig& rig, const Mapping& mapping, const SolveOptions& options,
             Solution* out) {
  if (Status s = NeedLoaded(source, rig); !s) return s;
  const Loaded in = Of(source, rig);
  bvhfit::Mapping internal_mapping;
  if (Status s = ToInternal(mapping, in.source.skeleton, in.rig.skeleton, &internal_mapping); !s) return s;
  app::SolveArgs args;
  args.source = in.source.path;
  args.target = in.rig.path;
  args.source_pose = options.source_pose;
  args.target_up = options.target_up;
  args.scale = options.scale;
  app::SolvedPair solved;  // what `solve` fills: the report and summary read it
  bvhfit::SolveOptions solve_options;
  if (bvhfit::Status s = app::ChooseSolveOptions(args, in.source.bvh, in.rig, &solve_options, &solved.up_note,
                                                 &solved.scale_note);
      !s) {
    return FromStatus(s);
  }
  solved.source_up_note = in.source.source_up_note;
  solved.source = in.source.bvh;  // the measure and report take a SolvedPair by value
  solved.rig = in.rig;
  if (bvhfit::Status s = app::SolveMapping(solved.source, solved.rig, internal_mapping, solve_options, &solved); !s) {
    return FromStatus(s, {in.source.path, in.rig.path});
  }
  if (bvhfit::Status s = app::MeasureSolvedAsApplied(&solved); !s) return FromStatus(s);
  *out = Solution();
  out->cfg = FromInternal(solved.cfg, "");
  out->scale = solved.options.scale;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out->target_from_source_axes[r * 3 + c] = solved.options.target_from_source_axes(r, c);
  }
  out->report_json = app::SolveReportJson(solved);
  out->summary = app::SolveSummary(solved);
  return Status();
}

// ---- Apply ----

Status PrepareApply(const Source& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& options,
                    ApplyPlan* out) {
  if (Status s = NeedLoaded(source, rig); !s) return s;
  auto data = std::make_shared<internal::ApplyPlanData>();
  data->source = Access::Of(source);
  data->rig = Access::Of(rig);
  data->cfg = ToInternal(cfg);
  const RawBvh& bvh = data->source->bvh;
  const bvhfit::Rig& target = data->rig->rig;  // lives as long as the plan (after_frame refers to it)
  const std::string cfg_name = CfgName(cfg);
  app::AppliedOutput applied;  // as `apply` before it writes
  if (bvhfit::Status s = app::PrepareApplied(ToInternal(*data->source, target, options), bvh, target, data->cfg,
                                             cfg_name, &applied);
      !s) {
    return FromStatus(s, {data->source->path, cfg_name});
  }
  data->options = applied.options;
  data->plan = MakeApplyPlan(bvh, target, data->cfg, data->options);
  data->notes = fmt::format("C: {}\nscale = {:.6g} ({})\nfloor: {}\n", applied.up_note, data->options.scale,
                            applied.scale_note, applied.floor_note);
  Access::Set(out, std::move(data));
  return Status();
}

Status ApplyFrames(const ApplyPlan& plan, std::int64_t first, std::int64_t count, double* rotations_xyzw,
                   double* translations) {
  if (!plan.ready()) return Error("no apply plan (call PrepareApply first)");
  const internal::ApplyPlanData& d = *Access::Of(plan);
  const std::int64_t frames = d.source->bvh.num_frames;
  if (first < 0 || count < 0 || first > frames || count > frames - first) {
    return Error(fmt::format("frames {}..{}: expected a range within the source's {} frames (0..{})", first,
                             first + count - 1, frames, frames - 1));
  }
  const int nodes = d.rig->rig.skeleton.size();
  std::vector<Transform> local(static_cast<size_t>(nodes));
  ApplyScratch scratch;  // per call: calls may run on several threads at once
  for (std::int64_t k = 0; k < count; ++k) {
    ApplyPlannedFrame(d.plan, d.source->bvh, first + k, &scratch, local.data());
    for (int n = 0; n < nodes; ++n) {
      const std::size_t i = static_cast<std::size_t>(k) * nodes + n;
      if (rotations_xyzw) {
        const std::array<double, 4> q = QuatToXyzw(local[n].rotation);
        std::memcpy(rotations_xyzw + 4 * i, q.data(), sizeof(q));
      }
      if (translations) {
        for (int a = 0; a < 3; ++a) translations[3 * i + a] = local[n].translation[a];
      }
    }
  }
  return Status();
}

// ---- Outputs ----

Status WriteOutput(const Source& source, const Rig& rig, const Cfg& cfg, const ApplyOptions& apply,
                   const std::string& out_path, const OutputOptions& options) {
  if (Status s = NeedLoaded(source, rig); !s) return s;
  const Loaded in = Of(source, rig);
  const internal::SourceData& src = in.source;
  const bvhfit::Rig& target = in.rig;
  app::ApplyArgs args = ToInternal(src, target, apply);
  args.output = out_path;
  args.animation = options.animation_name;
  args.cyclic = options.dsq_cyclic;
  args.blend = options.dsq_blend;
  args.torque = options.torque;
  std::vector<std::string> inputs = {src.path, target.path};
  if (!src.asf.empty()) inputs.push_back(src.asf);
  if (!cfg.file_name.empty()) inputs.push_back(cfg.file_name);
  if (bvhfit::Status s = CheckOutputNotInput(out_path, inputs); !s) return FromStatus(s);
  app::AppliedOutput applied;
  const std::string cfg_name = CfgName(cfg);
  return FromStatus(app::WriteApplied(args, src.bvh, target, ToInternal(cfg), cfg_name, &applied), {cfg_name});
}

// ---- Check ----

Status Check(const Source& source, const Rig& rig, const std::string& cfg_text, const std::string& cfg_name,
             const CheckOptions& options, CheckResult* out) {
  if (Status s = NeedLoaded(source, rig); !s) return s;
  const Loaded in = Of(source, rig);
  app::CheckReport report;
  if (bvhfit::Status s = app::CheckLoaded(ToInternal(in.source, in.rig, cfg_name, options), in.source.bvh, in.rig,
                                          cfg_text, &report);
      !s) {
    return FromStatus(s, {cfg_name});
  }
  *out = CheckResult();
  out->exit_code = app::CheckExitCode(report);
  out->json = app::CheckReportToJson(report);
  out->table = app::FormatCheckTable(report);
  for (const app::CheckProblem& p : report.problems) {
    if (p.bad_input) out->bad_input.push_back(p.message);
  }
  if (!out->bad_input.empty()) return FromStatus(bvhfit::Status::Error(out->bad_input.front()), {cfg_name});
  return Status();
}

Status CheckCfgFile(const Source& source, const Rig& rig, const std::string& cfg_path, const CheckOptions& options,
                    CheckResult* out) {
  std::string text;
  if (bvhfit::Status s = ReadFileToString(cfg_path, &text); !s) return FromStatus(s, {cfg_path});
  return Check(source, rig, text, cfg_path, options, out);
}

}  // namespace bvhfit::api
