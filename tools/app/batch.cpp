#include "tools/app/batch.h"
#include "tools/app/app.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <limits>
#include <memory>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cfg/apply.h"
#include "cfg/limb_error.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/bvh_axes.h"
#include "src/io.h"
#include "src/rig_measure.h"
#include "tools/app/output.h"

namespace bvhfit::app {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

bool HasBvhExtension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".bvh";
}

bool IsHidden(const fs::path& p) {
  const std::string name = p.filename().string();
  return !name.empty() && name[0] == '.';
}

}  // namespace

Status DiscoverInputs(const std::vector<std::string>& arguments, std::vector<BatchInput>* out) {
  out->clear();
  for (const std::string& argument : arguments) {
    std::error_code ec;
    // symlink_status first: a dangling symlink is still an input (it fails when read, and
    // is reported like any unreadable clip), not a missing argument.
    const fs::file_status link = fs::symlink_status(argument, ec);
    if (ec || !fs::exists(link)) {
      return Status::Error(fmt::format("{}: no such file or folder", argument));
    }
    if (fs::is_directory(argument, ec)) {
      // The walk itself must not stop at an unreadable sub-folder: skip_permission_denied,
      // and errors while iterating end the walk with a clear message rather than a throw.
      fs::recursive_directory_iterator it(argument, fs::directory_options::skip_permission_denied, ec);
      if (ec) return Status::Error(fmt::format("{}: cannot list folder: {}", argument, ec.message()));
      for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (ec) return Status::Error(fmt::format("{}: cannot list folder: {}", argument, ec.message()));
        const fs::path& p = it->path();
        if (IsHidden(p)) {
          if (it->is_directory(ec)) it.disable_recursion_pending();
          continue;
        }
        std::error_code type_ec;
        if (it->is_directory(type_ec)) continue;
        if (!HasBvhExtension(p)) continue;
        out->push_back(BatchInput{p.string(), fs::path(p).lexically_relative(argument).generic_string()});
      }
    } else {
      out->push_back(BatchInput{argument, fs::path(argument).filename().generic_string()});
    }
  }
  std::sort(out->begin(), out->end(),
            [](const BatchInput& a, const BatchInput& b) { return std::tie(a.relative, a.path) < std::tie(b.relative, b.path); });
  for (size_t i = 1; i < out->size(); ++i) {
    if ((*out)[i].relative == (*out)[i - 1].relative) {
      if (SameFile((*out)[i].path, (*out)[i - 1].path)) {
        out->erase(out->begin() + static_cast<long>(i));
        --i;
        continue;
      }
      return Status::Error(fmt::format("{} and {}: both would be written to the same output '{}'; pass their common "
                                       "parent folder instead",
                                       (*out)[i - 1].path, (*out)[i].path, (*out)[i].relative));
    }
  }
  return Status::Ok();
}

Status ParseShard(const std::string& text, Shard* out) {
  int index = 0, count = 0;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%d/%d%c", &index, &count, &tail) != 2 || count < 1 || index < 0 ||
      index >= count) {
    return Status::Error(fmt::format("--shard {}: expected I/N with 0 <= I < N (e.g. 0/4 ... 3/4)", text));
  }
  out->index = index;
  out->count = count;
  return Status::Ok();
}

std::uint64_t StableHash64(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a offset basis
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;  // FNV prime
  }
  return h;
}

bool InShard(const std::string& relative, const Shard& shard) {
  return shard.count <= 1 || StableHash64(relative) % static_cast<std::uint64_t>(shard.count) ==
                                 static_cast<std::uint64_t>(shard.index);
}

int BatchReport::Count(std::string_view status) const {
  return static_cast<int>(std::count_if(clips.begin(), clips.end(), [&](const ClipReport& c) { return c.status == status; }));
}

std::string BatchReportName(const Shard& shard) {
  if (shard.count <= 1) return "report.json";
  return fmt::format("report.shard-{}-of-{}.json", shard.index, shard.count);
}

// ---- JSON ----

namespace {

// Limb errors are NaN when nothing could be measured; JSON has no NaN, so null.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double NumberOr(const json& j, const char* key, double fallback) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

json ClipToJson(const ClipReport& c) {
  json j;
  j["input"] = c.input;
  j["input_path"] = c.input_path;
  j["target"] = c.target;
  j["output"] = c.output;
  j["status"] = c.status;
  j["frames"] = c.frames;
  j["bones"] = c.bones;
  j["time_s"] = Number(c.time_s);
  j["limb_error_mean_deg"] = Number(c.limb_error_mean_deg);
  j["limb_error_max_deg"] = Number(c.limb_error_max_deg);
  j["error"] = c.error;
  j["cfg"] = c.cfg;
  j["cfg_source"] = c.cfg_source;
  j["skeleton"] = c.skeleton;
  j["input_size"] = c.input_size;
  j["input_mtime_ns"] = c.input_mtime_ns;
  j["cfg_mtime_ns"] = c.cfg_mtime_ns;
  return j;
}

ClipReport ClipFromJson(const json& j) {
  ClipReport c;
  c.input = j.value("input", "");
  c.input_path = j.value("input_path", "");
  c.target = j.value("target", "");
  c.output = j.value("output", "");
  c.status = j.value("status", "");
  c.frames = j.value("frames", std::int64_t{0});
  c.bones = j.value("bones", 0);
  c.time_s = NumberOr(j, "time_s", 0.0);
  c.limb_error_mean_deg = NumberOr(j, "limb_error_mean_deg", NAN);
  c.limb_error_max_deg = NumberOr(j, "limb_error_max_deg", NAN);
  c.error = j.value("error", "");
  c.cfg = j.value("cfg", "");
  c.cfg_source = j.value("cfg_source", "");
  c.skeleton = j.value("skeleton", "");
  c.input_size = j.value("input_size", std::int64_t{-1});
  c.input_mtime_ns = j.value("input_mtime_ns", std::int64_t{-1});
  c.cfg_mtime_ns = j.value("cfg_mtime_ns", std::int64_t{-1});
  return c;
}

void SortClips(std::vector<ClipReport>* clips) {
  std::stable_sort(clips->begin(), clips->end(), [](const ClipReport& a, const ClipReport& b) {
    return std::tie(a.input, a.target) < std::tie(b.input, b.target);
  });
}

}  // namespace

std::string BatchReportToJson(const BatchReport& report) {
  json j;
  j["tool"] = "bvhfit batch";
  j["version"] = 1;
  j["targets"] = report.targets;
  j["format"] = report.format;
  j["shard"] = {{"index", report.shard.index}, {"count", report.shard.count}};
  if (!report.merged_from.empty()) j["merged_from"] = report.merged_from;
  j["wall_time_s"] = report.wall_time_s;
  json summary;
  summary["total"] = report.clips.size();
  summary["ok"] = report.Count("ok");
  summary["failed"] = report.Count("failed");
  summary["skipped"] = report.Count("skipped");
  std::int64_t frames = 0;
  for (const ClipReport& c : report.clips) frames += c.status == "failed" ? 0 : c.frames;
  summary["frames"] = frames;
  j["summary"] = summary;
  json clips = json::array();
  for (const ClipReport& c : report.clips) clips.push_back(ClipToJson(c));
  j["clips"] = clips;
  return j.dump(2) + "\n";
}

Status ParseBatchReport(const std::string& text, const std::string& file_name, BatchReport* out) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return Status::Error(fmt::format("{}: not a JSON object", file_name));
  if (j.value("tool", "") != "bvhfit batch" || !j.contains("clips") || !j["clips"].is_array()) {
    return Status::Error(fmt::format("{}: expected a bvhfit batch report (\"tool\": \"bvhfit batch\", \"clips\": [...])",
                                     file_name));
  }
  *out = BatchReport();
  try {
    if (j.contains("targets")) out->targets = j["targets"].get<std::vector<std::string>>();
    out->format = j.value("format", "");
    if (j.contains("shard") && j["shard"].is_object()) {
      out->shard.index = j["shard"].value("index", 0);
      out->shard.count = j["shard"].value("count", 1);
    }
    if (j.contains("merged_from")) out->merged_from = j["merged_from"].get<std::vector<std::string>>();
    out->wall_time_s = NumberOr(j, "wall_time_s", 0.0);
    for (const json& c : j["clips"]) {
      if (!c.is_object()) return Status::Error(fmt::format("{}: every entry of \"clips\" must be an object", file_name));
      out->clips.push_back(ClipFromJson(c));
    }
  } catch (const json::exception& e) {
    return Status::Error(fmt::format("{}: malformed report: {}", file_name, e.what()));
  }
  return Status::Ok();
}

Status ReadBatchReport(const std::string& path, BatchReport* out) {
  std::string text;
  if (Status s = ReadFileToString(path, &text); !s) return s;
  return ParseBatchReport(text, path, out);
}

Status MergeBatchReports(const std::vector<std::string>& paths, BatchReport* merged) {
  *merged = BatchReport();
  std::map<std::pair<std::string, std::string>, ClipReport> by_key;
  std::set<std::string> targets;
  for (const std::string& path : paths) {
    BatchReport part;
    if (Status s = ReadBatchReport(path, &part); !s) return s;
    if (merged->format.empty()) merged->format = part.format;
    for (const std::string& t : part.targets) targets.insert(t);
    merged->wall_time_s = std::max(merged->wall_time_s, part.wall_time_s);  // shards run side by side
    merged->merged_from.push_back(path);
    for (ClipReport& c : part.clips) {
      auto key = std::make_pair(c.input, c.target);
      auto it = by_key.find(key);
      if (it == by_key.end() || c.status != "skipped" || it->second.status == "skipped") {
        by_key[key] = std::move(c);
      }
    }
  }
  merged->targets.assign(targets.begin(), targets.end());
  for (auto& [key, clip] : by_key) merged->clips.push_back(std::move(clip));
  SortClips(&merged->clips);
  return Status::Ok();
}

std::string FormatBatchSummary(const BatchReport& report) {
  std::string out;
  out += fmt::format("{:<40} {:>6} {:>7} {:>8} {:>10} {:>9} {:>9}\n", "target", "ok", "failed", "skipped", "frames",
                     "mean deg", "max deg");
  std::vector<std::string> targets = report.targets;
  for (const ClipReport& c : report.clips) {
    if (std::find(targets.begin(), targets.end(), c.target) == targets.end()) targets.push_back(c.target);
  }
  for (const std::string& target : targets) {
    int ok = 0, failed = 0, skipped = 0;
    std::int64_t frames = 0;
    double sum = 0.0, max = 0.0;
    int measured = 0;
    for (const ClipReport& c : report.clips) {
      if (c.target != target) continue;
      ok += c.status == "ok";
      failed += c.status == "failed";
      skipped += c.status == "skipped";
      if (c.status == "failed") continue;
      frames += c.frames;
      if (std::isfinite(c.limb_error_mean_deg)) {
        sum += c.limb_error_mean_deg;
        ++measured;
      }
      if (std::isfinite(c.limb_error_max_deg)) max = std::max(max, c.limb_error_max_deg);
    }
    std::string name = fs::path(target).filename().string();
    out += fmt::format("{:<40} {:>6} {:>7} {:>8} {:>10} {:>9} {:>9}\n", name, ok, failed, skipped, frames,
                       measured ? fmt::format("{:.2f}", sum / measured) : "-", measured ? fmt::format("{:.2f}", max) : "-");
  }
  out += fmt::format("total: {} clips, {} ok, {} failed, {} skipped, {:.1f} s\n", report.clips.size(), report.Count("ok"),
                     report.Count("failed"), report.Count("skipped"), report.wall_time_s);
  for (const ClipReport& c : report.clips) {
    if (c.status == "failed") out += fmt::format("FAILED {} -> {}: {}\n", c.input, fs::path(c.target).filename().string(), c.error);
  }
  return out;
}

// ---- The pool ----

namespace {

class Progress {
 public:
  Progress(int total, ProgressStyle style) : total_(total), style_(style) {
    if (style_ == ProgressStyle::kAuto) style_ = ::isatty(STDERR_FILENO) ? ProgressStyle::kBar : ProgressStyle::kLines;
    start_ = std::chrono::steady_clock::now();
  }
  ~Progress() {
    if (style_ == ProgressStyle::kBar && drawn_) std::fputc('\n', stderr);
  }

  void Done(const std::string& what, const std::string& status) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    failed_ += status == "failed";
    if (style_ == ProgressStyle::kLines) {
      std::fprintf(stderr, "batch: [%d/%d] %-7s %s\n", done_, total_, status.c_str(), what.c_str());
    } else if (style_ == ProgressStyle::kBar) {
      const auto now = std::chrono::steady_clock::now();
      // Redraw at most 10 times a second, and always for the last clip.
      if (done_ != total_ && drawn_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
      last_draw_ = now;
      drawn_ = true;
      const double elapsed = std::chrono::duration<double>(now - start_).count();
      const double eta = done_ ? elapsed / done_ * (total_ - done_) : 0.0;
      constexpr int kWidth = 30;
      const int filled = total_ ? kWidth * done_ / total_ : kWidth;
      std::fprintf(stderr, "\r[%s%s] %d/%d clips, %d failed, %.0f s elapsed, ETA %.0f s\x1b[K",
                   std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(), done_, total_, failed_,
                   elapsed, eta);
    }
    std::fflush(stderr);
  }

 private:
  int total_;
  ProgressStyle style_;
  std::mutex mutex_;
  int done_ = 0, failed_ = 0;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace

void RunPool(int count, const DriverOptions& options, const std::function<void(int)>& step,
             const std::function<void(int, const std::string&)>& on_exception,
             const std::function<std::string(int)>& describe, const std::function<std::string(int)>& status_of) {
  int jobs = options.jobs > 0 ? options.jobs : static_cast<int>(std::thread::hardware_concurrency());
  jobs = std::max(1, std::min(jobs, count));
  Progress progress(count, options.progress);
  std::atomic<int> next{0};
  auto worker = [&]() {
    for (int i = next++; i < count; i = next++) {
      // Error isolation: whatever one clip throws is its own failure, never the run's.
      try {
        step(i);
      } catch (const std::exception& e) {
        on_exception(i, std::string("internal error: ") + e.what());
      } catch (...) {
        on_exception(i, "internal error: unknown exception");
      }
      progress.Done(describe(i), status_of(i));
    }
  };
  if (jobs == 1) {
    worker();
    return;
  }
  std::vector<std::thread> threads;
  for (int t = 0; t < jobs; ++t) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
}

std::string BatchOutputRelative(const std::string& input_relative, const std::string& target,
                                const std::string& extension, bool several_targets) {
  fs::path rel(input_relative);
  rel.replace_extension(extension);
  if (several_targets) rel = fs::path(fs::path(target).stem()) / rel;
  return rel.generic_string();
}

std::string SkeletonKey(const std::vector<std::string>& names, const std::vector<int>& parents,
                        const std::vector<double>& offsets_xyz) {
  std::string canonical;
  for (size_t i = 0; i < names.size(); ++i) {
    canonical += names[i];
    canonical += '\0';
    canonical += std::to_string(i < parents.size() ? parents[i] : -2);
    for (int k = 0; k < 3; ++k) {
      const size_t at = 3 * i + static_cast<size_t>(k);
      // 1e-3 file units absorbs printf noise (-5.35E-015) without merging real skeletons.
      const long long rounded = at < offsets_xyz.size() ? std::llround(offsets_xyz[at] * 1000.0) : 0;
      canonical += ',' + std::to_string(rounded);
    }
    canonical += ';';
  }
  return fmt::format("{:016x}", StableHash64(canonical));
}

}  // namespace bvhfit::app

// ---- The retarget step ----

namespace bvhfit::app {

Status RetargetClipToFile(const RawBvh& source, const Rig& target, const Cfg& cfg, const std::string& cfg_name,
                          const Mat3& target_from_source_axes, const std::string& scale, const std::string& output_path,
                          ClipMeasure* measure, const std::string& floor) {
  if (Status s = ValidateCfg(cfg, source, target, cfg_name); !s) return s;
  ApplyOptions apply;
  apply.target_from_source_axes = target_from_source_axes;
  if (Status s = ScaleFromOption(scale, source, target, &apply.scale); !s) return s;
  if (Status s = FloorFromOption(floor, source, target, cfg, &apply); !s) return s;
  TargetMotion motion;
  if (Status s = ApplyCfg(source, target, cfg, apply, &motion); !s) return s;

  std::error_code ec_unused;
  // Measure before writing: the numbers describe exactly the motion that is written.
  const std::vector<CfgLimb> limbs = CfgLimbs(cfg, target.skeleton);
  double sum = 0.0, max = -1.0;
  std::int64_t counted = 0;
  std::vector<Transform> source_world, target_local(static_cast<size_t>(motion.num_nodes)), target_world;
  for (std::int64_t f = 0; f < motion.num_frames && !limbs.empty(); ++f) {
    BvhFrameWorld(source, f, &source_world);
    target_local.assign(motion.Frame(f), motion.Frame(f) + motion.num_nodes);
    LocalToWorld(target.skeleton, target_local, &target_world);
    const std::vector<double> per_line =
        PerLineLimbErrorDeg(cfg, limbs, target_from_source_axes, source_world, target_world);
    const double mean = MeanFiniteDeg(per_line);
    if (!std::isfinite(mean)) continue;
    sum += mean;
    ++counted;
    for (double v : per_line) {
      if (std::isfinite(v)) max = std::max(max, v);
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  measure->limb_error_mean_deg = counted ? sum / counted : nan;
  measure->limb_error_max_deg = counted ? max : nan;
  fs::create_directories(fs::path(output_path).parent_path(), ec_unused);
  return WriteTargetMotion(output_path, target, motion, fs::path(output_path).stem().string());
}

namespace {

std::int64_t MtimeNs(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return -1;
  return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
}

std::int64_t SizeOf(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return -1;
  return static_cast<std::int64_t>(st.st_size);
}

std::string KeyOf(const RawBvh& bvh) {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<double> offsets;
  for (const BvhJoint& j : bvh.joints) {
    names.push_back(j.name);
    parents.push_back(j.parent);
    for (int k = 0; k < 3; ++k) offsets.push_back(j.offset[k]);
  }
  return SkeletonKey(names, parents, offsets);
}

// The hierarchy of a BVH without its frames: reads up to the MOTION keyword and parses that
// with "Frames: 0", so a skeleton key costs a few KB of reading, not the whole clip.
Status ReadBvhHierarchy(const std::string& path, RawBvh* out) {
  if (Status s = CheckInputFile(path); !s) return s;  // a FIFO would block the fopen below
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::Error(fmt::format("{}: cannot open for reading: {}", path, std::strerror(errno)));
  std::string text;
  char buffer[1 << 14];
  size_t n, motion = std::string::npos;
  while (motion == std::string::npos && (n = std::fread(buffer, 1, sizeof buffer, f)) > 0) {
    const size_t from = text.size() > 8 ? text.size() - 8 : 0;
    text.append(buffer, n);
    motion = text.find("MOTION", from);
  }
  std::fclose(f);
  if (motion == std::string::npos) return ReadBvhFile(path, BvhReadOptions{}, out);  // let the parser say what is wrong
  text.resize(motion);
  text += "MOTION\nFrames: 0\nFrame Time: 0.0333333\n";
  return ParseBvh(text, path, BvhReadOptions{}, out);
}

struct Target {
  std::string path;
  Rig rig;
  Mat3 target_from_source_axes = Mat3::Identity();
  std::string extension;  // ".glb" or ".bvh"
  std::string subdir;     // "" or "<rig stem>/" with several targets
};

// One solved cfg per (target, source skeleton key), solved once and shared by the workers.
struct SolvedCfg {
  std::once_flag once;
  Status status;
  Cfg cfg;
  std::string file;  // relative to the output folder
};

}  // namespace

Status RunBatch(const BatchOptions& options, BatchReport* report) {
  const auto start = std::chrono::steady_clock::now();
  *report = BatchReport();
  report->targets = options.targets;
  report->format = options.format;
  report->shard = options.shard;
  if (options.targets.empty()) return Status::Error("batch: --target RIG is required");
  if (options.output_dir.empty()) return Status::Error("batch: -o OUTDIR is required");
  if (!options.format.empty() && options.format != "glb" && options.format != "bvh" && options.format != "dsq") {
    return Status::Error(fmt::format("--format {}: expected glb, bvh or dsq", options.format));
  }
  std::vector<BatchInput> all;
  if (Status s = DiscoverInputs(options.inputs, &all); !s) return s;
  if (all.empty()) return Status::Error("batch: no .bvh clips found in the inputs");

  // Outputs never land on or among the inputs: an OUTDIR inside an input folder would also
  // feed this run's outputs to the next run as inputs.
  std::error_code ec;
  const fs::path out_abs = fs::weakly_canonical(options.output_dir, ec);
  for (const std::string& input : options.inputs) {
    if (!fs::is_directory(input, ec)) continue;
    const fs::path in_abs = fs::weakly_canonical(input, ec);
    const auto rel = out_abs.lexically_relative(in_abs);
    if (!rel.empty() && *rel.begin() != "..") {
      return Status::Error(fmt::format("-o {}: the output folder is inside the input folder {}; choose another",
                                       options.output_dir, input));
    }
  }

  std::vector<Target> targets(options.targets.size());
  RigLoadOptions rig_options;
  if (!ParseRestSource(options.rest, &rig_options.rest)) {
    return Status::Error(fmt::format("--rest {}: expected bind or node", options.rest));
  }
  for (size_t t = 0; t < targets.size(); ++t) {
    Target& target = targets[t];
    target.path = options.targets[t];
    if (Status s = LoadRig(target.path, rig_options, &target.rig); !s) return s;
    if (Status s = TargetAxesFromOption(options.target_up, target.rig, &target.target_from_source_axes); !s) return s;
    const std::string format = !options.format.empty() ? options.format : target.rig.format == "gltf" ? "glb" : "bvh";
    if (format == "glb" && target.rig.format != "gltf") {
      return Status::Error(fmt::format("--format glb: {} is not a glTF rig; glb output adds the motion to the rig's own "
                                       "glTF file (use --format bvh)",
                                       target.path));
    }
    target.extension = "." + format;
    if (targets.size() > 1) target.subdir = fs::path(target.path).stem().string() + "/";
  }
  fs::create_directories(options.output_dir, ec);
  if (!fs::is_directory(options.output_dir)) {
    return Status::Error(fmt::format("-o {}: cannot create the output folder: {}", options.output_dir, ec.message()));
  }

  // Previous results, for --resume: the last report of this shard, then its journal (the
  // clips an interrupted run finished after that report).
  const std::string report_path = (fs::path(options.output_dir) / BatchReportName(options.shard)).string();
  const std::string journal_path =
      (fs::path(options.output_dir) / ("." + BatchReportName(options.shard) + ".journal")).string();
  std::map<std::pair<std::string, std::string>, ClipReport> previous;
  if (options.resume) {
    BatchReport old;
    if (fs::exists(report_path) && ReadBatchReport(report_path, &old).ok()) {
      for (ClipReport& c : old.clips) previous[{c.input, c.target}] = std::move(c);
    }
    std::string journal;
    if (ReadFileToString(journal_path, &journal).ok()) {
      size_t at = 0;
      while (at < journal.size()) {
        size_t end = journal.find('\n', at);
        if (end == std::string::npos) break;  // a torn last line: that clip is redone
        const json j = json::parse(journal.substr(at, end - at), nullptr, false);
        at = end + 1;
        if (j.is_object()) {
          ClipReport c = ClipFromJson(j);
          previous[{c.input, c.target}] = std::move(c);
        }
      }
    }
  }
  std::FILE* journal = std::fopen(journal_path.c_str(), options.resume ? "ab" : "wb");
  std::mutex journal_mutex;

  std::vector<int> tasks;
  for (int i = 0; i < static_cast<int>(all.size()); ++i) {
    if (InShard(all[i].relative, options.shard)) tasks.push_back(i);
  }
  const size_t num_targets = targets.size();
  std::vector<std::vector<ClipReport>> results(tasks.size(), std::vector<ClipReport>(num_targets));

  // Skeleton keys of every clip (the whole list, not this shard's share), read lazily the
  // first time a clip needs a solve: the reference clip of a key is the first clip in sorted
  // order that has it, so every shard solves from the same clip and writes the same cfg.
  std::once_flag keys_once;
  std::vector<std::string> key_of_input(all.size());
  auto ensure_keys = [&]() {
    std::call_once(keys_once, [&]() {
      for (size_t i = 0; i < all.size(); ++i) {
        RawBvh header;
        if (ReadBvhHierarchy(all[i].path, &header).ok()) key_of_input[i] = KeyOf(header);
      }
    });
  };
  std::mutex solved_mutex;
  std::map<std::pair<size_t, std::string>, std::unique_ptr<SolvedCfg>> solved;

  auto get_solved = [&](size_t t, const std::string& key, int input_index, const RawBvh& clip) -> SolvedCfg& {
    SolvedCfg* entry;
    {
      std::lock_guard<std::mutex> lock(solved_mutex);
      auto& slot = solved[{t, key}];
      if (!slot) slot = std::make_unique<SolvedCfg>();
      entry = slot.get();
    }
    std::call_once(entry->once, [&]() {
      const Target& target = targets[t];
      entry->file = target.subdir + key + ".cfg";
      const std::string cfg_path = (fs::path(options.output_dir) / entry->file).string();
      if (options.resume && fs::exists(cfg_path)) {
        entry->status = ReadCfgFile(cfg_path, &entry->cfg);
        if (entry->status.ok()) return;
      }
      ensure_keys();
      // The first clip in sorted order with this skeleton that reads.
      RawBvh reference_storage;
      const RawBvh* reference = nullptr;
      std::string reference_name;
      for (size_t i = 0; i < all.size() && !reference; ++i) {
        if (key_of_input[i] != key) continue;
        if (static_cast<int>(i) == input_index) {
          reference = &clip;
        } else if (ReadBvhFile(all[i].path, BvhReadOptions{}, &reference_storage).ok() &&
                   KeyOf(reference_storage) == key &&
                   ApplySourceUp(options.source_up, &reference_storage).ok()) {
          reference = &reference_storage;
        } else {
          continue;
        }
        reference_name = all[i].relative;
      }
      if (!reference) {
        reference = &clip;
        reference_name = all[input_index].relative;
      }
      Mapping mapping;
      MapOptions map_options;
      map_options.target_hints = HintsFromRig(target.rig);
      if (Status s = MapSkeletons(BvhSkeleton(*reference), target.rig.skeleton, map_options, &mapping); !s) {
        entry->status = s;
        return;
      }
      SolveOptions solve_options;
      solve_options.target_from_source_axes = target.target_from_source_axes;
      solve_options.source_pose = SourcePoseKind::kAuto;
      solve_options.source_name = reference_name;
      solve_options.target_name = fs::path(target.path).filename().string();
      SolveReport solve_report;
      if (Status s = SolveCfg(*reference, target.rig, mapping, solve_options, &entry->cfg, &solve_report); !s) {
        entry->status = s;
        return;
      }
      fs::create_directories(fs::path(cfg_path).parent_path(), ec);
      entry->status = WriteFileAtomic(cfg_path, WriteCfg(entry->cfg));
    });
    return *entry;
  };

  auto output_path_of_cfg = [&](const std::string& relative) {
    return (fs::path(options.output_dir) / relative).string();
  };
  auto step = [&](int task) {
    const int index = tasks[static_cast<size_t>(task)];
    const BatchInput& input = all[static_cast<size_t>(index)];
    std::vector<ClipReport>& out = results[static_cast<size_t>(task)];
    const std::int64_t input_size = SizeOf(input.path), input_mtime = MtimeNs(input.path);
    const std::string clip_cfg = FindCfgForMotion(input.path);
    const std::int64_t cfg_mtime = clip_cfg.empty() ? -1 : MtimeNs(clip_cfg);
    bool all_done = true;
    for (size_t t = 0; t < num_targets; ++t) {
      ClipReport& c = out[t];
      c.input = input.relative;
      c.input_path = input.path;
      c.target = targets[t].path;
      c.output = BatchOutputRelative(input.relative, targets[t].path, targets[t].extension, num_targets > 1);
      c.input_size = input_size;
      c.input_mtime_ns = input_mtime;
      c.cfg_mtime_ns = cfg_mtime;
      // Complete = the output exists (it only appears by rename, so it is whole) and an
      // earlier run recorded it as done from the same input and cfg.
      auto it = previous.find({c.input, c.target});
      if (options.resume && it != previous.end() && (it->second.status == "ok" || it->second.status == "skipped") &&
          it->second.output == c.output && it->second.input_size == input_size &&
          it->second.input_mtime_ns == input_mtime && it->second.cfg_mtime_ns == cfg_mtime &&
          fs::exists(fs::path(options.output_dir) / c.output)) {
        c = it->second;
        c.status = "skipped";
        c.time_s = 0.0;
        continue;
      }
      all_done = false;
    }
    if (all_done) return;

    auto fail_rest = [&](const std::string& message) {
      for (ClipReport& c : out) {
        if (c.status.empty()) {
          c.status = "failed";
          c.error = message;
        }
      }
    };
    const auto clip_start = std::chrono::steady_clock::now();
    RawBvh clip;
    if (Status s = ReadBvhFile(input.path, BvhReadOptions{}, &clip); !s) return fail_rest(s.message());
    const std::string key = KeyOf(clip);  // of the file as written, as the hierarchy-only keys above
    if (Status s = ApplySourceUp(options.source_up, &clip); !s) return fail_rest(s.message());
    Cfg found;
    if (!clip_cfg.empty()) {
      if (Status s = ReadCfgFile(clip_cfg, &found); !s) return fail_rest(s.message());
    }
    const double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clip_start).count();

    for (size_t t = 0; t < num_targets; ++t) {
      ClipReport& c = out[t];
      if (!c.status.empty()) continue;
      const auto target_start = std::chrono::steady_clock::now();
      const Target& target = targets[t];
      c.frames = clip.num_frames;
      c.skeleton = key;
      const Cfg* cfg = &found;
      if (!clip_cfg.empty()) {
        c.cfg = clip_cfg;
        c.cfg_source = fs::path(clip_cfg).filename() == "default.cfg" ? "default" : "clip";
      } else {
        SolvedCfg& s = get_solved(t, key, index, clip);
        c.cfg = s.file;
        c.cfg_source = "solved";
        if (!s.status.ok()) {
          c.status = "failed";
          c.error = "solve: " + s.status.message();
          continue;
        }
        cfg = &s.cfg;
      }
      c.bones = static_cast<int>(cfg->lines.size());
      const std::string output_path = (fs::path(options.output_dir) / c.output).string();
      if (Status s = CheckOutputNotInput(output_path, {input.path}); !s) {
        c.status = "failed";
        c.error = s.message();
        continue;
      }
      ClipMeasure measure;
      if (Status s = RetargetClipToFile(clip, target.rig, *cfg, c.cfg_source == "solved" ? output_path_of_cfg(c.cfg) : c.cfg,
                                        target.target_from_source_axes, options.scale, output_path, &measure,
                                        options.floor);
          !s) {
        c.status = "failed";
        c.error = s.message();
        continue;
      }
      c.status = "ok";
      c.limb_error_mean_deg = measure.limb_error_mean_deg;
      c.limb_error_max_deg = measure.limb_error_max_deg;
      c.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - target_start).count() +
                 read_s / static_cast<double>(num_targets);
    }
    if (journal) {
      std::lock_guard<std::mutex> lock(journal_mutex);
      for (const ClipReport& c : out) {
        if (c.status == "skipped") continue;
        const std::string line = ClipToJson(c).dump() + "\n";
        std::fwrite(line.data(), 1, line.size(), journal);
      }
      std::fflush(journal);
    }
  };
  auto on_exception = [&](int task, const std::string& message) {
    for (ClipReport& c : results[static_cast<size_t>(task)]) {
      if (c.status.empty() || c.status == "ok") {
        c.status = "failed";
        c.error = message;
      }
    }
  };
  auto describe = [&](int task) { return all[static_cast<size_t>(tasks[static_cast<size_t>(task)])].relative; };
  auto status_of = [&](int task) {
    std::string worst = "skipped";
    for (const ClipReport& c : results[static_cast<size_t>(task)]) {
      if (c.status == "failed") return std::string("failed");
      if (c.status == "ok") worst = "ok";
    }
    return worst;
  };
  RunPool(static_cast<int>(tasks.size()), options.driver, step, on_exception, describe, status_of);
  if (journal) std::fclose(journal);

  for (auto& per_clip : results) {
    for (ClipReport& c : per_clip) report->clips.push_back(std::move(c));
  }
  SortClips(&report->clips);
  report->wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (Status s = WriteFileAtomic(report_path, BatchReportToJson(*report)); !s) return s;
  // The report now holds every entry the journal had.
  std::remove(journal_path.c_str());
  return Status::Ok();
}

}  // namespace bvhfit::app
