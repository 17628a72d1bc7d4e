#include "tools/app/batch.h"
#include "tools/app/app.h"
#include "tools/app/app_feet.h"

#include <fcntl.h>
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
#include <condition_variable>
#include <deque>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#define XXH_INLINE_ALL
#include <xxhash.h>

#include "cfg/apply.h"
#include "cfg/apply_frames.h"
#include "cfg/bone_measure.h"
#include "heuristics/mapping.h"
#include "solver/solve.h"
#include "src/bvh_axes.h"
#include "src/gltf_check.h"
#include "src/io.h"
#include "src/temp_registry.h"
#include "src/rig_measure.h"
#include "src/skeleton.h"
#include "tools/app/app_solve.h"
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

Status DiscoverInputs(const std::vector<std::string>& arguments, std::vector<BatchInput>* out,
                      std::vector<SkippedFile>* not_clips) {
  out->clear();
  if (not_clips) not_clips->clear();
  // A regular file or a dangling link is a clip; anything else (FIFO, socket, device) is
  // listed and never opened: opening a FIFO blocks until a writer appears.
  auto add = [&](const fs::path& path, const std::string& relative, const fs::file_status& followed) {
    if (fs::exists(followed) && !fs::is_regular_file(followed)) {
      if (not_clips) not_clips->push_back(SkippedFile{path.string(), relative, "not a regular file"});
      return;
    }
    out->push_back(BatchInput{path.string(), relative});
  };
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
        add(p, fs::path(p).lexically_relative(argument).generic_string(), it->status(type_ec));
      }
    } else {
      std::error_code type_ec;
      add(argument, fs::path(argument).filename().generic_string(), fs::status(argument, type_ec));
    }
  }
  if (not_clips) {
    std::sort(not_clips->begin(), not_clips->end(), [](const SkippedFile& a, const SkippedFile& b) {
      return std::tie(a.relative, a.path) < std::tie(b.relative, b.path);
    });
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

std::string ContentHashHex(std::string_view bytes) {
  return fmt::format("{:016x}", static_cast<std::uint64_t>(XXH3_64bits(bytes.data(), bytes.size())));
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

std::string BatchShardLockName(const Shard& shard) {
  return fmt::format(".bvhfit-batch.shard-{}-of-{}.lock", shard.index, shard.count);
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
  j["hash"] = c.hash;
  j["input_hash"] = c.input_hash;
  j["cfg_hash"] = c.cfg_hash;
  j["rig_hash"] = c.rig_hash;
  j["options"] = c.options;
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
  c.hash = j.value("hash", "fnv1a-64");
  c.input_hash = j.value("input_hash", "");
  c.cfg_hash = j.value("cfg_hash", "");
  c.rig_hash = j.value("rig_hash", "");
  c.options = j.value("options", "");
  c.input_size = j.value("input_size", std::int64_t{-1});
  c.input_mtime_ns = j.value("input_mtime_ns", std::int64_t{-1});
  c.cfg_mtime_ns = j.value("cfg_mtime_ns", std::int64_t{-1});
  return c;
}

// 1-based line and column of byte `offset` (0-based) in `text`.
std::pair<int, int> LineColumnOf(const std::string& text, size_t offset) {
  int line = 1, column = 1;
  const size_t end = std::min(offset, text.size());
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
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
  json skipped_files = json::array();
  for (const SkippedFile& f : report.skipped_files) {
    skipped_files.push_back({{"input", f.relative}, {"input_path", f.path}, {"reason", f.reason}});
  }
  j["skipped_files"] = skipped_files;
  return j.dump(2) + "\n";
}

Status ParseBatchReport(const std::string& text, const std::string& file_name, BatchReport* out) {
  // nlohmann's parser recurses per level: a report is 4 deep, so a deep file is refused
  // before it can exhaust the stack.
  constexpr int kMaxDepth = 64;
  if (Status s = CheckJsonDepth(file_name, text, kMaxDepth); !s) return s;
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    // e.byte: 1-based offset of the byte the parser stopped at (past the end when cut short).
    const auto [line, column] = LineColumnOf(text, e.byte > 0 ? e.byte - 1 : 0);
    const std::string what = e.what();
    const size_t syntax = what.find("syntax error");
    return Status::AtLocation(file_name, line, column,
                              fmt::format("expected a whole bvhfit batch report (JSON): {}",
                                          syntax == std::string::npos ? what : what.substr(syntax)));
  }
  if (!j.is_object()) return Status::AtLocation(file_name, 1, 1, "expected a JSON object (a bvhfit batch report)");
  if (j.value("tool", "") != "bvhfit batch" || !j.contains("clips") || !j["clips"].is_array()) {
    return Status::Error(fmt::format("{}: expected a bvhfit batch report (\"tool\": \"bvhfit batch\", \"clips\": [...])",
                                     file_name));
  }
  *out = BatchReport();
  const char* where = "the header";
  size_t index = 0;
  try {
    if (j.contains("targets")) out->targets = j["targets"].get<std::vector<std::string>>();
    out->format = j.value("format", "");
    if (j.contains("shard") && j["shard"].is_object()) {
      out->shard.index = j["shard"].value("index", 0);
      out->shard.count = j["shard"].value("count", 1);
    }
    if (j.contains("merged_from")) out->merged_from = j["merged_from"].get<std::vector<std::string>>();
    out->wall_time_s = NumberOr(j, "wall_time_s", 0.0);
    where = "clips";
    for (const json& c : j["clips"]) {
      if (!c.is_object()) {
        return Status::Error(fmt::format("{}: \"clips\"[{}]: expected an object (one entry per clip and target)",
                                         file_name, index));
      }
      out->clips.push_back(ClipFromJson(c));
      ++index;
    }
    where = "skipped_files";
    index = 0;
    if (j.contains("skipped_files")) {
      for (const json& f : j["skipped_files"]) {
        out->skipped_files.push_back(
            SkippedFile{f.value("input_path", ""), f.value("input", ""), f.value("reason", "")});
        ++index;
      }
    }
  } catch (const json::exception& e) {
    const std::string what = e.what();
    const size_t bracket = what.find("] ");
    const std::string why = bracket == std::string::npos ? what : what.substr(bracket + 2);
    if (std::string_view(where) == "the header") {
      return Status::Error(fmt::format("{}: malformed report header: {}", file_name, why));
    }
    return Status::Error(fmt::format("{}: \"{}\"[{}]: malformed entry: {}", file_name, where, index, why));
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
    for (SkippedFile& f : part.skipped_files) {
      const bool seen = std::any_of(merged->skipped_files.begin(), merged->skipped_files.end(),
                                    [&](const SkippedFile& g) { return g.path == f.path; });
      if (!seen) merged->skipped_files.push_back(std::move(f));
    }
    for (ClipReport& c : part.clips) {
      auto key = std::make_pair(c.input, c.target);
      auto it = by_key.find(key);
      if (it == by_key.end() || c.status != "skipped" || it->second.status == "skipped") {
        by_key[key] = std::move(c);
      }
    }
  }
  std::sort(merged->skipped_files.begin(), merged->skipped_files.end(), [](const SkippedFile& a, const SkippedFile& b) {
    return std::tie(a.relative, a.path) < std::tie(b.relative, b.path);
  });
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
  for (const SkippedFile& f : report.skipped_files) out += fmt::format("NOT READ {}: {}\n", f.path, f.reason);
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

// A clip's measure looks at most at this many evenly spaced frames.
constexpr std::int64_t kBatchMeasureFrames = 1000;

namespace {

void PutBytes(const void* data, size_t size, std::string* out) { out->append(static_cast<const char*>(data), size); }

}  // namespace

std::string ClipHierarchyBytes(const RawBvh& bvh) {
  std::string out;
  for (const BvhJoint& j : bvh.joints) {
    out += j.name;
    out += '\0';
    PutBytes(&j.parent, sizeof j.parent, &out);
    PutBytes(j.offset.data(), 3 * sizeof(double), &out);
    const int channels = static_cast<int>(j.channels.size());
    PutBytes(&channels, sizeof channels, &out);
    for (BvhChannel c : j.channels) {
      const int v = static_cast<int>(c);
      PutBytes(&v, sizeof v, &out);
    }
    PutBytes(&j.first_column, sizeof j.first_column, &out);
    const int end_sites = static_cast<int>(j.end_sites.size());
    PutBytes(&end_sites, sizeof end_sites, &out);
    for (const Vec3& e : j.end_sites) PutBytes(e.data(), 3 * sizeof(double), &out);
  }
  PutBytes(&bvh.num_columns, sizeof bvh.num_columns, &out);
  const int mode = static_cast<int>(bvh.position_mode);
  PutBytes(&mode, sizeof mode, &out);
  return out;
}

std::string CfgLinesBytes(const Cfg& cfg) {
  std::string out;
  for (const CfgLine& line : cfg.lines) {
    PutBytes(&line.source, sizeof line.source, &out);
    PutBytes(&line.target, sizeof line.target, &out);
    for (const EulerDeg* e : {&line.pose_a, &line.pose_b, &line.fix_a, &line.fix_b}) {
      const double xyz[3] = {e->x, e->y, e->z};
      PutBytes(xyz, sizeof xyz, &out);
    }
  }
  return out;
}

Status MakeClipPlan(const RawBvh& source, const Rig& target, const Cfg& cfg, const Mat3& target_from_source_axes,
                    const std::string& scale, ClipPlan* out) {
  *out = ClipPlan();
  out->source_skeleton = BvhSkeleton(source);
  if (Status s = ScaleFromOption(scale, source, target, &out->scale); !s) return s;
  out->mapped = MapSkeletons(out->source_skeleton, target.skeleton, MapOptions{}, &out->mapping).ok();
  out->pairs = MeasuredPairsForCfg(out->source_skeleton, target.skeleton, cfg);
  ApplyOptions apply;
  apply.target_from_source_axes = target_from_source_axes;
  apply.scale = out->scale;
  out->apply = MakeApplyPlan(source, target, cfg, apply);
  out->floor = PrepareFloorPlan(source, target, cfg);
  out->legs = FindSourceLegs(source);
  return Status::Ok();
}

namespace {

// The shared plan with this clip's own options. MakeApplyPlan only copies these fields
// from the options (the rest comes from the hierarchy, the rig and the cfg), so the result
// is MakeApplyPlan(source, target, cfg, apply) for every clip with the plan's hierarchy.
void PlanForClip(const ApplyPlan& shared, const ApplyOptions& apply, ApplyPlan* out) {
  *out = shared;
  out->target_from_source_axes = apply.target_from_source_axes;
  out->scale = apply.scale;
  out->root_offset = apply.root_offset;
  if (!out->classic) {
    out->feet = apply.feet;
    out->after_frame = apply.after_frame;
  }
}

// A clip's frames are made once only up to this size (a longer clip's passes read its channels).
constexpr size_t kMaxSourceFramesBytes = size_t{256} << 20;

}  // namespace

ClipMeasure MeasureClipMotion(const RawBvh& source, const Rig& target, const ClipPlan& clip_plan, const ApplyPlan& plan,
                              const TargetMotion& motion, ClipBuffers* buffers, const BvhLocalFrames* source_frames) {
  ClipMeasure measure;
  if (source_frames && !source_frames->Fits(source)) source_frames = nullptr;
  // The source's reference pose as the solve picks it (a standing frame when the zero pose
  // is none, as Bandai's, whose bones all lie along X at zero).
  std::string why;
  const std::int64_t reference_frame = clip_plan.mapped ? ChooseReferenceFrame(source, clip_plan.mapping, &why) : -1;
  BoneMeasureInput in;
  in.source = &clip_plan.source_skeleton;
  in.target = &target.skeleton;
  if (reference_frame >= 0 && reference_frame < source.num_frames) {
    BvhFrameWorld(source, reference_frame, &in.source_reference_world);
  } else {
    in.source_reference_world = RestWorld(clip_plan.source_skeleton);
  }
  in.target_rest_world = RestWorld(target.skeleton);
  in.target_from_source_axes = plan.target_from_source_axes;
  in.pairs = clip_plan.pairs;
  in.source_turns = SourceJointsThatTurn(source, source_frames);
  const std::vector<BoneMeasureSpec> specs = BuildBoneMeasures(in);
  const std::int64_t step =
      std::max<std::int64_t>(1, (source.num_frames + kBatchMeasureFrames - 1) / kBatchMeasureFrames);
  std::vector<Transform>& local = buffers->measure_local;
  std::vector<double>& errors = buffers->errors_deg;
  double total = 0.0, max = -std::numeric_limits<double>::infinity();
  std::int64_t count = 0;
  for (std::int64_t f = 0; f < source.num_frames; f += step) {
    // The frames as written, hooks included: the stride, --feet and --root-motion hooks are
    // functions of the frame index and its pose alone (cfg/root_path.h, foot_plant.h,
    // root_motion.h), so applying the frame again (as MeasureRetarget does) gives these bits.
    local.assign(motion.Frame(f), motion.Frame(f) + motion.num_nodes);
    LocalToWorld(target.skeleton, local, &buffers->target_world);
    if (source_frames) {
      BvhFrameWorldFrom(source, *source_frames, f, &buffers->source_world);
    } else {
      BvhFrameWorld(source, f, &buffers->source_world);
    }
    BoneErrorsDeg(specs, plan.target_from_source_axes, buffers->source_world, buffers->target_world, &errors);
    for (double e : errors) {
      if (!std::isfinite(e)) continue;
      // In MeasureRetarget's order (frame by frame, bone by bone), so the sum is its sum.
      buffers->measured_deg.push_back(e);
    }
  }
  for (double e : buffers->measured_deg) {
    total += e;
    max = std::max(max, e);
  }
  count = static_cast<std::int64_t>(buffers->measured_deg.size());
  buffers->measured_deg.clear();
  measure.limb_error_mean_deg = count > 0 ? total / static_cast<double>(count) : std::numeric_limits<double>::quiet_NaN();
  measure.limb_error_max_deg = count > 0 ? max : std::numeric_limits<double>::quiet_NaN();
  return measure;
}

Status RetargetClipToFile(const RawBvh& source, const Rig& target, const RigFloor* rig_floor, const Cfg& cfg,
                          const std::string& cfg_name, const ClipPlan* clip_plan, const Mat3& target_from_source_axes,
                          const ClipOptions& options, const std::string& output_path, ClipBuffers* buffers,
                          ClipMeasure* measure) {
  if (Status s = ValidateCfg(cfg, source, target, cfg_name); !s) return s;
  ClipPlan own;
  if (!clip_plan) {
    if (Status s = MakeClipPlan(source, target, cfg, target_from_source_axes, options.scale, &own); !s) return s;
  }
  const ClipPlan& made = clip_plan ? *clip_plan : own;
  ApplyOptions apply;
  apply.target_from_source_axes = target_from_source_axes;
  apply.scale = made.scale;
  if (Status s = FloorFromOption(options.floor, source, target, cfg, &apply, nullptr, rig_floor,
                                 clip_plan ? &clip_plan->floor : nullptr);
      !s) {
    return s;
  }
  FeetSetup feet_setup;
  ApplyPlan& plan = buffers->plan;
  TargetMotion& motion = buffers->motion;
  const BvhLocalFrames* source_frames = nullptr;  // this clip's, when made
  if (clip_plan) {
    // The rotations, detached nodes and grounding once: the root path and the foot plan are
    // made from exactly these frames (FeetFromOptions would apply the clip again for each),
    // and the output is these frames with the hooks run on them, as ApplyPlannedFrame runs
    // them after the same steps.
    // The clip's joint transforms too, once for its contacts, this apply and the measure.
    const size_t frames_bytes = static_cast<size_t>(std::max<std::int64_t>(0, source.num_frames)) *
                                static_cast<size_t>(source.num_joints()) * sizeof(Transform);
    if (source.num_frames > 0 && frames_bytes <= kMaxSourceFramesBytes) {
      MakeBvhLocalFrames(source, &buffers->source_frames);
      source_frames = &buffers->source_frames;
    }
    PlanForClip(clip_plan->apply, apply, &plan);
    ApplyAllFrames(plan, source, &buffers->scratch, &motion, source_frames);
    // The source's side of the feet (legs, contacts) from the same frames, where the options use it.
    SourceFeet source_feet;
    const SourceFeet* found = nullptr;
    if (options.feet != "none" || options.stride != "scaled") {
      source_feet.legs = clip_plan->legs;  // FindSourceFeet's, from the plan's hierarchy
      source_feet.contacts_status = FindSourceContacts(source, source_feet.legs, &source_feet.contacts, source_frames);
      found = &source_feet;
    }
    if (Status s = FeetFromOptions(options.feet, options.root_motion, false, output_path, source, target, cfg, &apply,
                                   &feet_setup, options.stride, found, &motion);
        !s) {
      return s;
    }
    if (apply.after_frame) RunAfterFrame(apply.after_frame, &buffers->scratch.after_frame_local, &motion);
    plan.after_frame = apply.after_frame;
  } else {
    if (Status s = FeetFromOptions(options.feet, options.root_motion, false, output_path, source, target, cfg, &apply,
                                   &feet_setup, options.stride);
        !s) {
      return s;
    }
    plan = MakeApplyPlan(source, target, cfg, apply);
    ApplyAllFrames(plan, source, &buffers->scratch, &motion);
  }
  // Measured before writing: the numbers describe exactly the motion that is written.
  *measure = MeasureClipMotion(source, target, made, plan, motion, buffers, source_frames);
  std::error_code ec_unused;
  fs::create_directories(fs::path(output_path).parent_path(), ec_unused);
  OutputOptions output;
  output.sync = options.sync_output;
  return WriteTargetMotion(output_path, target, motion, fs::path(output_path).stem().string(), output);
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
// Opened non-blocking and checked to be a regular file: a clip swapped for a FIFO after
// the folder walk must not block the run.
Status ReadBvhHierarchy(const std::string& path, RawBvh* out) {
  InputStream in;  // regular files only: a FIFO or device is refused before it is read
  if (Status s = in.Open(path); !s) return s;
  std::string text;
  size_t motion = std::string::npos;
  while (motion == std::string::npos && !in.at_eof()) {
    const size_t from = text.size() > 8 ? text.size() - 8 : 0;
    if (Status s = in.ReadMore(1 << 14, &text); !s) return s;
    motion = text.find("MOTION", from);
  }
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
  std::string hash;       // ContentHashHex of the rig file
  std::string options;    // BatchOptionsKey
  RigFloor floor;         // PrepareRigFloor: the rig's mesh and rest floors, read once for every clip
};

// One solved cfg per (target, source skeleton key), solved once and shared by the workers.
struct SolvedCfg {
  std::once_flag once;
  Status status;
  Cfg cfg;
  std::string file;  // relative to the output folder
  std::string hash;  // ContentHashHex of the cfg file as written (or found and reused)
};

// The files a run reads, to refuse any output that would land on one of them: by device
// and inode when the output exists (hard links, symlinks), else by canonical path.
class InputFiles {
 public:
  void Add(const std::string& path, const std::string& what) {
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) by_id_.emplace(std::make_pair(st.st_dev, st.st_ino), Describe(path, what));
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(path, ec);
    if (!ec) by_path_.emplace(canonical.string(), Describe(path, what));
  }
  // Empty when `output` is no input, else a message naming the input.
  std::string Clash(const std::string& output) const {
    struct stat st;
    if (::stat(output.c_str(), &st) == 0) {
      auto it = by_id_.find({st.st_dev, st.st_ino});
      if (it != by_id_.end()) return Message(output, it->second);
    }
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(output, ec);
    if (!ec) {
      auto it = by_path_.find(canonical.string());
      if (it != by_path_.end()) return Message(output, it->second);
    }
    return "";
  }

 private:
  static std::string Describe(const std::string& path, const std::string& what) {
    return what.empty() ? path : fmt::format("{} ({})", path, what);
  }
  static std::string Message(const std::string& output, const std::string& input) {
    return fmt::format("{}: output would overwrite the input {}; choose another -o", output, input);
  }
  std::map<std::pair<dev_t, ino_t>, std::string> by_id_;
  std::map<std::string, std::string> by_path_;
};

// The run's hold on OUTDIR (kBatchLockName). Released when the object goes or the process
// ends, whatever ends it.
class OutdirLock {
 public:
  OutdirLock() = default;
  OutdirLock(const OutdirLock&) = delete;
  OutdirLock& operator=(const OutdirLock&) = delete;
  ~OutdirLock() {
    for (int fd : fds_) ::close(fd);
  }

  // F_WRLCK (alone) or F_RDLCK (shared with other shards) on all of `path`.
  Status Take(const std::string& path, short kind, const std::string& output_dir) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return Status::Error(fmt::format("{}: cannot create the batch lock: {}", path, std::strerror(errno)));
    struct flock lock;
    std::memset(&lock, 0, sizeof lock);
    lock.l_type = kind;
    lock.l_whence = SEEK_SET;
    if (::fcntl(fd, F_SETLK, &lock) == 0) {
      fds_.push_back(fd);
      return Status::Ok();
    }
    const int error = errno;
    std::string holder = "another process";
    struct flock probe;
    std::memset(&probe, 0, sizeof probe);
    probe.l_type = kind;
    probe.l_whence = SEEK_SET;
    if (::fcntl(fd, F_GETLK, &probe) == 0 && probe.l_type != F_UNLCK && probe.l_pid > 0) {
      holder = fmt::format("pid {}", probe.l_pid);
    }
    ::close(fd);
    if (error == EACCES || error == EAGAIN) {
      return Status::Error(fmt::format(
          "{}: another bvhfit batch ({}) is writing into {}; wait for it to finish or choose another -o (the lock "
          "goes away with that process, even after kill -9; shards of one job use --shard I/N and run side by side)",
          path, holder, output_dir));
    }
    return Status::Error(fmt::format("{}: cannot lock the output folder: {}", path, std::strerror(error)));
  }

 private:
  std::vector<int> fds_;
};

// "<16 hex digits>.cfg": a solved cfg's name.
bool IsSolvedCfgName(const std::string& name) {
  if (name.size() != 16 + 4 || name.compare(16, 4, ".cfg") != 0) return false;
  return std::all_of(name.begin(), name.begin() + 16, [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

// Removes the temporary files (src/temp_registry.h names) an interrupted earlier run left
// for outputs this run owns: `owned` maps a folder to the output names in it; in the
// folders of `cfg_folders` solved cfg names count as owned too. Returns how many.
int RemoveStaleTemps(const std::map<std::string, std::set<std::string>>& owned, const std::set<std::string>& cfg_folders) {
  int removed = 0;
  std::set<std::string> folders;
  for (const auto& [folder, names] : owned) folders.insert(folder);
  folders.insert(cfg_folders.begin(), cfg_folders.end());
  for (const std::string& folder : folders) {
    std::error_code ec;
    fs::directory_iterator it(folder, ec);
    if (ec) continue;  // not made yet: nothing stale in it
    const auto names = owned.find(folder);
    const bool cfgs = cfg_folders.count(folder) > 0;
    for (; it != fs::directory_iterator(); it.increment(ec)) {
      if (ec) break;
      const std::string output = OutputNameOfTemp(it->path().filename().string());
      if (output.empty()) continue;
      const bool mine = (names != owned.end() && names->second.count(output)) || (cfgs && IsSolvedCfgName(output));
      std::error_code type_ec;
      if (!mine || !fs::is_regular_file(it->symlink_status(type_ec))) continue;
      if (fs::remove(it->path(), type_ec)) ++removed;
    }
  }
  return removed;
}

}  // namespace

std::string BatchOptionsKey(const BatchOptions& options, const std::string& extension) {
  std::string key =
      fmt::format("format={};target_up={};scale={};rest={}", extension, options.target_up, options.scale, options.rest);
  // Only when not the default, so reports written before these options resume unchanged.
  // The default became follow: reports made before it (rotations-only legs) resume under --feet none.
  const std::string feet = options.feet.empty() ? "follow" : options.feet;
  if (feet != "none") key += ";feet=" + feet;
  if (options.root_motion != "keep") key += ";root_motion=" + options.root_motion;
  if (!options.stride.empty() && options.stride != "feet") key += ";stride=" + options.stride;
  return key;
}

Status CheckFiniteWorldPositions(const RawBvh& bvh, const std::string& file_name) {
  auto bad = [&](int joint, const std::string& when) {
    return Status::Error(fmt::format(
        "{}: joint {} ({}) {}: its world position overflows (OFFSETs and positions summed along the chain are not "
        "finite, or their squared length is not); expected values whose sums stay below about 1e154",
        file_name, joint, bvh.joints[static_cast<size_t>(joint)].name, when));
  };
  const std::vector<Vec3> rest = RestWorldPositions(BvhSkeleton(bvh));
  for (size_t j = 0; j < rest.size(); ++j) {
    if (!std::isfinite(rest[j].squaredNorm())) return bad(static_cast<int>(j), "at rest");
  }
  std::vector<Transform> world;
  for (std::int64_t f = 0; f < bvh.num_frames; ++f) {
    BvhFrameWorld(bvh, f, &world);
    for (size_t j = 0; j < world.size(); ++j) {
      if (!std::isfinite(world[j].translation.squaredNorm())) return bad(static_cast<int>(j), fmt::format("in frame {}", f));
    }
  }
  return Status::Ok();
}

namespace {

// Journal lines of clips whose outputs are not synced yet carry the machine's boot id
// (kJournalBoot); a kJournalSynced line says every line above it is durable. --resume
// trusts a line with a boot id only when the machine has not restarted since (a kill -9
// loses nothing the kernel has; a power loss may), and every other line.
constexpr const char* kJournalBoot = "unsynced_boot_id";
constexpr const char* kJournalSynced = "synced";

// /proc/sys/kernel/random/boot_id, or "" (then unsynced lines are never trusted).
std::string BootId() {
  std::ifstream in("/proc/sys/kernel/random/boot_id");
  std::string id;
  std::getline(in, id);
  return id;
}

// The journal that --resume trusts (BatchOptions::durable_group). Each finished clip's
// entries are appended at once, marked with the boot id while its output is not synced;
// when a group is full (or the longest wait has passed since its first entry) one
// syncfs of OUTDIR's filesystem makes every output renamed so far durable and a
// kJournalSynced line is appended. A syncfs that fails turns the group's "ok" entries
// into failures (journaled again, so --resume redoes them). With a group of 1 the
// writers fsync each output and entries go in unmarked.
class DurableJournal {
 public:
  DurableJournal(std::FILE* journal, const std::string& out_dir, int group, double max_wait_s, std::string boot)
      : journal_(journal), group_(group), max_wait_(max_wait_s), boot_(std::move(boot)) {
    if (group_ > 1) dir_fd_ = ::open(out_dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    // The syncs run on their own thread: a syncfs takes ~0.1 s, and the workers keep the
    // cores busy meanwhile instead of waiting for it.
    if (dir_fd_ >= 0) syncer_ = std::thread([this]() { SyncGroups(); });
  }
  ~DurableJournal() {
    StopSyncer();
    if (dir_fd_ >= 0) ::close(dir_fd_);
  }
  DurableJournal(const DurableJournal&) = delete;
  DurableJournal& operator=(const DurableJournal&) = delete;

  // Whether writers may skip their own fsync (this journal syncs them in groups).
  bool grouped() const { return dir_fd_ >= 0; }

  // A finished clip's entries; the caller keeps them alive until Flush returns.
  void Add(std::vector<ClipReport>* entries) {
    Append(*entries, grouped());
    if (!grouped()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (pending_.empty()) first_pending_ = std::chrono::steady_clock::now();
      pending_.push_back(entries);
      const bool full = static_cast<int>(pending_.size()) >= group_ ||
                        std::chrono::steady_clock::now() - first_pending_ > max_wait_;
      if (!full) return;
      groups_.emplace_back();
      groups_.back().swap(pending_);
    }
    wake_.notify_one();
  }

  // Every pending entry made durable and appended (before report.json is written).
  void Flush() {
    StopSyncer();  // the groups handed over are synced first, in order
    std::vector<std::vector<ClipReport>*> group;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      group.swap(pending_);
    }
    if (!group.empty()) SyncAndAppend(group);
  }

  int syncs() const { return syncs_; }
  double sync_seconds() const { return sync_seconds_; }

 private:
  // Lines appended while a syncfs runs are held back and written below its kJournalSynced
  // line: their outputs may have been renamed after the syncfs began.
  void Append(const std::vector<ClipReport>& entries, bool unsynced) {
    std::lock_guard<std::mutex> lock(journal_mutex_);
    if (!journal_) return;
    for (const ClipReport& c : entries) {
      if (c.status == "skipped") continue;
      json j = ClipToJson(c);
      if (unsynced) j[kJournalBoot] = boot_;
      const std::string line = j.dump() + "\n";
      if (syncing_) {
        held_ += line;
      } else {
        std::fwrite(line.data(), 1, line.size(), journal_);
      }
    }
    if (!syncing_) std::fflush(journal_);
  }

  void SyncGroups() {
    for (;;) {
      std::vector<std::vector<ClipReport>*> group;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [this]() { return stop_ || !groups_.empty(); });
        if (groups_.empty()) return;  // stopped with nothing left
        group.swap(groups_.front());
        groups_.pop_front();
      }
      SyncAndAppend(group);
    }
  }

  void StopSyncer() {
    if (!syncer_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    syncer_.join();
  }

  // Every line in the journal before the syncfs begins had its output renamed before that
  // (a clip is journaled after its output is in place), so the syncfs covers it; lines
  // appended meanwhile are held and written below the kJournalSynced line.
  void SyncAndAppend(const std::vector<std::vector<ClipReport>*>& group) {
    {
      std::lock_guard<std::mutex> lock(journal_mutex_);
      syncing_ = true;
    }
    const auto start = std::chrono::steady_clock::now();
    const std::string failure = ::syncfs(dir_fd_) != 0 ? std::strerror(errno) : "";
    {
      std::lock_guard<std::mutex> lock(journal_mutex_);
      syncing_ = false;
      ++syncs_;
      sync_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (journal_) {
        if (failure.empty()) {
          const std::string line = json{{kJournalSynced, true}}.dump() + "\n";
          std::fwrite(line.data(), 1, line.size(), journal_);
        }
        std::fwrite(held_.data(), 1, held_.size(), journal_);
        std::fflush(journal_);
      }
      held_.clear();
    }
    if (failure.empty()) return;
    for (std::vector<ClipReport>* entries : group) {
      bool changed = false;
      for (ClipReport& c : *entries) {
        if (c.status != "ok") continue;
        c.status = "failed";
        c.error = c.output + ": written, but syncfs could not make it durable: " + failure;
        changed = true;
      }
      if (changed) Append(*entries, false);
    }
  }

  std::FILE* journal_;
  const int group_;
  const std::chrono::duration<double> max_wait_;
  const std::string boot_;
  int dir_fd_ = -1;
  std::mutex mutex_;  // pending_, first_pending_, groups_, stop_
  std::vector<std::vector<ClipReport>*> pending_;
  std::chrono::steady_clock::time_point first_pending_;
  std::deque<std::vector<std::vector<ClipReport>*>> groups_;  // full groups for the syncer, oldest first
  bool stop_ = false;
  std::condition_variable wake_;
  std::thread syncer_;
  std::mutex journal_mutex_;  // the journal file, syncing_, held_ and the counters
  bool syncing_ = false;
  std::string held_;  // lines appended during a syncfs
  int syncs_ = 0;
  double sync_seconds_ = 0.0;
};

}  // namespace

namespace {

// --resume: whether `earlier` (an earlier run's entry for a clip and target) still holds
// for `now` (this run's entry with the clip's identity filled: output, input, rig and
// options hashes): the output exists (it only appears by rename, so it is whole) and was
// recorded done from the same clip, cfg, rig and options. `clip_cfg`/`cfg_hash`: the clip's
// own cfg and its hash ("" when it is solved); `solved_cfg_hash(relative)`: the hash of a
// solved cfg in OUTDIR as it is now.
bool EarlierOutputHolds(const ClipReport& earlier, const ClipReport& now, const std::string& clip_cfg,
                        const std::string& cfg_hash,
                        const std::function<std::string(const std::string&)>& solved_cfg_hash, const fs::path& out_dir) {
  const bool same_cfg = !clip_cfg.empty() ? earlier.cfg == clip_cfg && !cfg_hash.empty() && earlier.cfg_hash == cfg_hash
                                          : earlier.cfg_source == "solved" && !earlier.cfg_hash.empty() &&
                                                solved_cfg_hash(earlier.cfg) == earlier.cfg_hash;
  return (earlier.status == "ok" || earlier.status == "skipped") && earlier.output == now.output &&
         !now.input_hash.empty() && earlier.input_hash == now.input_hash && earlier.rig_hash == now.rig_hash &&
         earlier.options == now.options && same_cfg && fs::exists(out_dir / now.output);
}

// The report of a finished run: every (clip, target) entry, sorted, written atomically once
// every output it lists is durable; then the journal goes (the report holds all it had).
Status WriteFinalReport(std::vector<std::vector<ClipReport>>* results, const std::string& report_path,
                        const std::string& journal_path, double wall_time_s, BatchReport* report) {
  for (auto& per_clip : *results) {
    for (ClipReport& c : per_clip) report->clips.push_back(std::move(c));
  }
  SortClips(&report->clips);
  report->wall_time_s = wall_time_s;
  if (Status s = WriteFileAtomic(report_path, BatchReportToJson(*report)); !s) return s;
  // Under the lock no other run shares the journal.
  std::remove(journal_path.c_str());
  return Status::Ok();
}

// What earlier runs of this shard finished, for --resume: the last report, then its
// journal (the clips an interrupted run finished after that report; lines not yet synced
// only while the machine has not restarted since). A damaged report is an error.
struct PreviousRun {
  std::map<std::pair<std::string, std::string>, ClipReport> clips;  // by (input, target)
  std::string journal_text;
  int other_hash = 0;            // entries dropped: hashed by another algorithm
  std::string other_hash_name;   // the first such algorithm ("fnv1a-64": bvhfit before xxh3-64)
};

Status ReadPreviousRun(const std::string& report_path, const std::string& journal_path, const std::string& boot,
                       PreviousRun* out) {
  std::vector<std::pair<std::string, ClipReport>> unsynced;  // journal lines not yet synced, with their boot id
  BatchReport old;
  if (fs::exists(report_path)) {
    // Reports appear only by rename, so a damaged one was damaged by something else:
    // say so rather than silently redoing (or keeping) everything.
    if (Status s = ReadBatchReport(report_path, &old); !s) {
      return Status::Error(s.message() + " (--resume reads this report to skip finished clips; remove it to redo "
                                         "every clip)");
    }
    for (ClipReport& c : old.clips) out->clips[{c.input, c.target}] = std::move(c);
  }
  if (ReadFileToString(journal_path, &out->journal_text).ok()) {
    size_t at = 0;
    while (at < out->journal_text.size()) {
      size_t end = out->journal_text.find('\n', at);
      if (end == std::string::npos) break;  // a torn last line (killed mid-write): that clip is redone
      const json j = json::parse(out->journal_text.substr(at, end - at), nullptr, false);
      at = end + 1;
      if (!j.is_object()) continue;
      if (j.contains(kJournalSynced)) {  // everything above is durable
        for (auto& [line_boot, c] : unsynced) out->clips[{c.input, c.target}] = std::move(c);
        unsynced.clear();
        continue;
      }
      ClipReport c = ClipFromJson(j);
      if (!j.contains(kJournalBoot)) {  // written after its output's fsync, or a failure
        unsynced.erase(std::remove_if(unsynced.begin(), unsynced.end(),
                                      [&](const auto& u) { return u.second.input == c.input && u.second.target == c.target; }),
                       unsynced.end());
        out->clips[{c.input, c.target}] = std::move(c);
      } else {
        unsynced.emplace_back(j.value(kJournalBoot, ""), std::move(c));
      }
    }
    // Not synced, but trusted while the machine has not restarted since (kill -9 loses
    // nothing the kernel holds).
    for (auto& [line_boot, c] : unsynced) {
      if (!boot.empty() && line_boot == boot) out->clips[{c.input, c.target}] = std::move(c);
    }
  }
  // Hashes of another algorithm can never match this run's: such an entry proves nothing,
  // and its clip (and solved cfg) are made again.
  for (auto it = out->clips.begin(); it != out->clips.end();) {
    if (it->second.hash == kContentHash) {
      ++it;
    } else {
      ++out->other_hash;
      if (out->other_hash_name.empty()) out->other_hash_name = it->second.hash;
      it = out->clips.erase(it);
    }
  }
  return Status::Ok();
}

// The run's plain data before any clip is read: the clips (the whole list, sorted, for
// solved cfgs and shards alike) and this shard's share of them, the target rigs with what is
// derived from each once (axes, format, hashes, floor inputs), every file read (no output
// may land on one), each clip's cfg as Torque finds it, and the run's own files. Errors are
// bad setup (exit 2); `skipped_files` gets the *.bvh names that are not clips.
struct BatchCorpus {
  std::vector<BatchInput> all;
  std::vector<int> tasks;  // indices into `all` of this shard's clips
  std::vector<Target> targets;
  InputFiles inputs;
  std::vector<std::string> clip_cfg_of;  // per clip of `all`: <motion>.cfg / default.cfg, or ""
  fs::path out_dir;
  std::string report_path, journal_path, lock_path, shard_lock_path;
};

Status PlanCorpus(const BatchOptions& options, BatchCorpus* corpus, std::vector<SkippedFile>* skipped_files) {
  std::vector<BatchInput>& all = corpus->all;
  std::vector<Target>& targets = corpus->targets;
  InputFiles& inputs = corpus->inputs;
  std::vector<std::string>& clip_cfg_of = corpus->clip_cfg_of;
  fs::path& out_dir = corpus->out_dir;
  std::string& report_path = corpus->report_path;
  std::string& journal_path = corpus->journal_path;
  std::string& lock_path = corpus->lock_path;
  std::string& shard_lock_path = corpus->shard_lock_path;
  std::vector<int>& tasks = corpus->tasks;
  if (options.targets.empty()) return Status::Error("batch: --target RIG is required");
  if (options.output_dir.empty()) return Status::Error("batch: -o OUTDIR is required");
  if (!options.format.empty() && options.format != "glb" && options.format != "bvh" && options.format != "dsq") {
    return Status::Error(fmt::format("--format {}: expected glb, bvh or dsq", options.format));
  }
  if (Status s = app::CheckTorqueEngine(options.torque); !s) return s;
  if (Status s = DiscoverInputs(options.inputs, &all, skipped_files); !s) return s;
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

  targets.resize(options.targets.size());
  RigLoadOptions rig_options;
  if (!ParseRestSource(options.rest, &rig_options.rest)) {
    return Status::Error(fmt::format("--rest {}: expected bind or node", options.rest));
  }
  for (size_t t = 0; t < targets.size(); ++t) {
    Target& target = targets[t];
    target.path = options.targets[t];
    if (Status s = LoadRig(target.path, rig_options, &target.rig); !s) return s;
    // Every solve uses the rig: one that overflows would fail every clip, so it is bad setup.
    const std::vector<Vec3> rest = RestWorldPositions(target.rig.skeleton);
    for (size_t j = 0; j < rest.size(); ++j) {
      if (!std::isfinite(rest[j].squaredNorm())) {
        return Status::Error(fmt::format("{}: node {} ({}): its rest world position overflows; expected positions "
                                         "below about 1e154",
                                         target.path, j, target.rig.skeleton.names[j]));
      }
    }
    if (Status s = TargetAxesFromOption(options.target_up, target.rig, &target.target_from_source_axes); !s) return s;
    const std::string format = !options.format.empty() ? options.format : target.rig.format == "gltf" ? "glb" : "bvh";
    if (format == "glb" && target.rig.format != "gltf") {
      return Status::Error(fmt::format("--format glb: {} is not a glTF rig; glb output adds the motion to the rig's own "
                                       "glTF file (use --format bvh)",
                                       target.path));
    }
    target.extension = "." + format;
    if (targets.size() > 1) target.subdir = fs::path(target.path).stem().string() + "/";
    std::string bytes;
    if (Status s = ReadFileToString(target.path, &bytes); !s) return s;
    target.hash = ContentHashHex(bytes);
    target.options = BatchOptionsKey(options, target.extension);
    target.floor = PrepareRigFloor(target.rig);
  }

  // Everything this run reads; no output may land on any of it.
  clip_cfg_of.assign(all.size(), "");
  for (size_t i = 0; i < all.size(); ++i) {
    inputs.Add(all[i].path, "");
    clip_cfg_of[i] = FindCfgForMotion(all[i].path);
    if (!clip_cfg_of[i].empty()) inputs.Add(clip_cfg_of[i], "the cfg of " + all[i].relative);
  }
  for (const Target& target : targets) inputs.Add(target.path, "the target rig");

  fs::create_directories(options.output_dir, ec);
  if (!fs::is_directory(options.output_dir)) {
    return Status::Error(fmt::format("-o {}: cannot create the output folder: {}", options.output_dir, ec.message()));
  }
  out_dir = options.output_dir;
  report_path = (out_dir / BatchReportName(options.shard)).string();
  journal_path = (out_dir / ("." + BatchReportName(options.shard) + ".journal")).string();
  lock_path = (out_dir / kBatchLockName).string();
  shard_lock_path = (out_dir / BatchShardLockName(options.shard)).string();
  for (const std::string& path : {report_path, journal_path, lock_path, shard_lock_path}) {
    if (const std::string clash = inputs.Clash(path); !clash.empty()) return Status::Error(clash);
  }
  for (int i = 0; i < static_cast<int>(all.size()); ++i) {
    if (InShard(all[i].relative, options.shard)) tasks.push_back(i);
  }
  return Status::Ok();
}

}  // namespace

namespace {

// A worker keeps at most this much of a clip's motion for the next clip.
constexpr size_t kKeptMotionBytes = size_t{64} << 20;

// ClipBuffers for the run's workers: a clip leases one and gives it back, so each worker
// reuses the buffers of its last clip; they go when the run ends.
class BufferPool {
 public:
  class Lease {
   public:
    explicit Lease(BufferPool* pool) : pool_(pool), buffers_(pool->Take()) {}
    ~Lease() { pool_->Give(std::move(buffers_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ClipBuffers& operator*() { return *buffers_; }

   private:
    BufferPool* pool_;
    std::unique_ptr<ClipBuffers> buffers_;
  };

 private:
  std::unique_ptr<ClipBuffers> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return std::make_unique<ClipBuffers>();
    std::unique_ptr<ClipBuffers> b = std::move(free_.back());
    free_.pop_back();
    return b;
  }
  void Give(std::unique_ptr<ClipBuffers> b) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(b));
  }
  std::mutex mutex_;
  std::vector<std::unique_ptr<ClipBuffers>> free_;
};

struct SharedClipPlan {
  std::string identity;  // target index, ClipHierarchyBytes, CfgLinesBytes: compared in full on a hit
  std::once_flag once;
  Status status;
  ClipPlan plan;
};

// The ClipPlans of a run, one per distinct (target, hierarchy, cfg lines), made by the first
// clip that needs one while the others with the same key wait for it. Keyed by a hash of
// the identity; a hit is compared in full, so two hierarchies that share a hash never share
// a plan.
class ClipPlanCache {
 public:
  const SharedClipPlan& Get(size_t target_index, const std::string& hierarchy, const Cfg& cfg, const RawBvh& clip,
                            const Target& target, const BatchOptions& options) {
    std::string identity = std::to_string(target_index);
    identity += '\0';
    identity += hierarchy;
    identity += CfgLinesBytes(cfg);
    SharedClipPlan* entry = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      std::vector<std::unique_ptr<SharedClipPlan>>& bucket = by_hash_[StableHash64(identity)];
      for (const auto& e : bucket) {
        if (e->identity == identity) entry = e.get();
      }
      if (!entry) {
        bucket.push_back(std::make_unique<SharedClipPlan>());
        entry = bucket.back().get();
        entry->identity = std::move(identity);
      }
    }
    std::call_once(entry->once, [&]() {
      entry->status = MakeClipPlan(clip, target.rig, cfg, target.target_from_source_axes, options.scale, &entry->plan);
    });
    return *entry;
  }

  // How many plans were made.
  int made() {
    std::lock_guard<std::mutex> lock(mutex_);
    int n = 0;
    for (const auto& [hash, bucket] : by_hash_) n += static_cast<int>(bucket.size());
    return n;
  }

 private:
  std::mutex mutex_;
  std::map<std::uint64_t, std::vector<std::unique_ptr<SharedClipPlan>>> by_hash_;
};

// OUTDIR held for this run (docs/batch.md "Concurrent runs": one run per OUTDIR, per
// shard with --shard, since a second run would share the journal and the report), then
// cleared of the temporary files an earlier run left when it was killed (kill -9 runs no
// handler) for the outputs this run owns. Under the lock no other run writes them; solved
// cfgs are shared by shards, so only a run without --shard takes theirs.
Status TakeOutdir(const BatchOptions& options, const BatchCorpus& corpus, OutdirLock* lock) {
  const bool sharded = options.shard.count > 1;
  if (Status s = lock->Take(corpus.lock_path, sharded ? F_RDLCK : F_WRLCK, options.output_dir); !s) return s;
  if (sharded) {
    if (Status s = lock->Take(corpus.shard_lock_path, F_WRLCK, options.output_dir); !s) return s;
  }
  std::map<std::string, std::set<std::string>> owned;
  std::set<std::string> cfg_folders;
  auto own = [&](const fs::path& path) { owned[path.parent_path().string()].insert(path.filename().string()); };
  own(corpus.report_path);
  const size_t num_targets = corpus.targets.size();
  for (int index : corpus.tasks) {
    for (const Target& target : corpus.targets) {
      own(corpus.out_dir / BatchOutputRelative(corpus.all[static_cast<size_t>(index)].relative, target.path,
                                               target.extension, num_targets > 1));
    }
  }
  if (!sharded) {
    for (const Target& target : corpus.targets) cfg_folders.insert((corpus.out_dir / target.subdir).parent_path().string());
  }
  if (const int removed = RemoveStaleTemps(owned, cfg_folders); removed > 0) {
    std::fprintf(stderr, "batch: removed %d temporary file%s left by an interrupted run\n", removed,
                 removed == 1 ? "" : "s");
  }
  return Status::Ok();
}

// The solved cfgs of a run, one per (target, source skeleton key), solved by the first
// clip that needs one while the others with that key wait. Solved cfgs an earlier run
// wrote are reused on --resume only when the rig, the options and the file's bytes are
// the same. The reference clip of a key is the first clip in sorted order (of the whole
// list, not this shard's share) that has it, so every shard solves from the same clip and
// writes the same cfg; the keys are read the first time a clip needs a solve.
class SolvedCfgs {
 public:
  SolvedCfgs(const BatchOptions& options, const BatchCorpus& corpus,
             const std::map<std::pair<std::string, std::string>, ClipReport>& previous)
      : options_(options), corpus_(corpus), key_of_input_(corpus.all.size()) {
    for (const auto& [key, c] : previous) {
      if (c.cfg_source == "solved" && (c.status == "ok" || c.status == "skipped") && !c.cfg_hash.empty()) {
        provenance_[c.cfg] = &c;
      }
    }
  }

  SolvedCfg& Get(size_t t, const std::string& key, int input_index, const RawBvh& clip) {
    SolvedCfg* entry;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& slot = solved_[{t, key}];
      if (!slot) slot = std::make_unique<SolvedCfg>();
      entry = slot.get();
    }
    std::call_once(entry->once, [&]() { Solve(t, key, input_index, clip, entry); });
    return *entry;
  }

 private:
  void Solve(size_t t, const std::string& key, int input_index, const RawBvh& clip, SolvedCfg* entry) {
    const Target& target = corpus_.targets[t];
    entry->file = target.subdir + key + ".cfg";
    const std::string cfg_path = (corpus_.out_dir / entry->file).string();
    if (const std::string clash = corpus_.inputs.Clash(cfg_path); !clash.empty()) {
      entry->status = Status::Error(clash);
      return;
    }
    auto made = provenance_.find(entry->file);
    if (options_.resume && made != provenance_.end() && made->second->rig_hash == target.hash &&
        made->second->options == target.options) {
      std::string text;
      if (ReadFileToString(cfg_path, &text).ok() && ContentHashHex(text) == made->second->cfg_hash &&
          ParseCfg(text, cfg_path, &entry->cfg).ok()) {
        entry->hash = made->second->cfg_hash;
        return;
      }
    }
    RawBvh reference_storage;
    std::string reference_name;
    const RawBvh* reference = ReferenceClip(key, input_index, clip, &reference_storage, &reference_name);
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
    std::error_code dir_ec;
    fs::create_directories(fs::path(cfg_path).parent_path(), dir_ec);
    const std::string text = WriteCfg(entry->cfg);
    entry->hash = ContentHashHex(text);
    entry->status = WriteFileAtomic(cfg_path, text);
  }

  // The first clip in sorted order with this skeleton that reads (`clip` itself when it is
  // that one or none other reads), read into `storage` when it is another.
  const RawBvh* ReferenceClip(const std::string& key, int input_index, const RawBvh& clip, RawBvh* storage,
                              std::string* name) {
    std::call_once(keys_once_, [&]() {
      for (size_t i = 0; i < corpus_.all.size(); ++i) {
        RawBvh header;
        if (ReadBvhHierarchy(corpus_.all[i].path, &header).ok()) key_of_input_[i] = KeyOf(header);
      }
    });
    for (size_t i = 0; i < corpus_.all.size(); ++i) {
      if (key_of_input_[i] != key) continue;
      if (static_cast<int>(i) == input_index) {
        *name = corpus_.all[i].relative;
        return &clip;
      }
      if (ReadBvhFile(corpus_.all[i].path, BvhReadOptions{}, storage).ok() && KeyOf(*storage) == key &&
          CheckFiniteWorldPositions(*storage, corpus_.all[i].path).ok() &&
          ApplySourceUp(options_.source_up, storage).ok()) {
        *name = corpus_.all[i].relative;
        return storage;
      }
    }
    *name = corpus_.all[static_cast<size_t>(input_index)].relative;
    return &clip;
  }

  const BatchOptions& options_;
  const BatchCorpus& corpus_;
  std::map<std::string, const ClipReport*> provenance_;  // solved cfg file -> the earlier entry that used it
  std::once_flag keys_once_;
  std::vector<std::string> key_of_input_;  // per clip of corpus_.all: its skeleton key, "" unreadable
  std::mutex mutex_;
  std::map<std::pair<size_t, std::string>, std::unique_ptr<SolvedCfg>> solved_;
};

// ContentHashHex of files in OUTDIR (a solved cfg as it is now, for --resume), each read once.
class OutdirHashes {
 public:
  explicit OutdirHashes(fs::path out_dir) : out_dir_(std::move(out_dir)) {}
  std::string Of(const std::string& relative) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = hashes_.find(relative);
      if (it != hashes_.end()) return it->second;
    }
    std::string bytes, hash;
    if (ReadFileToString((out_dir_ / relative).string(), &bytes).ok()) hash = ContentHashHex(bytes);
    std::lock_guard<std::mutex> lock(mutex_);
    hashes_[relative] = hash;
    return hash;
  }

 private:
  const fs::path out_dir_;
  std::mutex mutex_;
  std::map<std::string, std::string> hashes_;  // relative path -> ContentHashHex ("" unreadable)
};

// A clip's bytes and its own cfg's (<motion>.cfg or default.cfg; none: empty path), read
// first: their hashes say whether an earlier output still holds.
struct ClipBytes {
  Status read;
  std::string text, hash;  // hash "" when unread
  std::string cfg_path;
  Status cfg_read;
  std::string cfg_text, cfg_hash;
  std::int64_t size = -1, mtime_ns = -1, cfg_mtime_ns = -1;
};

ClipBytes ReadClipBytes(const BatchInput& input, const std::string& clip_cfg) {
  ClipBytes b;
  b.size = SizeOf(input.path);
  b.mtime_ns = MtimeNs(input.path);
  b.cfg_path = clip_cfg;
  b.cfg_mtime_ns = clip_cfg.empty() ? -1 : MtimeNs(clip_cfg);
  b.read = ReadFileToString(input.path, &b.text);
  if (b.read) b.hash = ContentHashHex(b.text);
  b.cfg_read = clip_cfg.empty() ? Status::Ok() : ReadFileToString(clip_cfg, &b.cfg_text);
  if (!clip_cfg.empty() && b.cfg_read) b.cfg_hash = ContentHashHex(b.cfg_text);
  return b;
}

// The run's shared, read-only inputs of a clip's steps, and what the steps share.
struct BatchRun {
  const BatchOptions* options = nullptr;
  const BatchCorpus* corpus = nullptr;
  const PreviousRun* previous = nullptr;
  ClipOptions clip_output;
  SolvedCfgs* solved = nullptr;
  OutdirHashes* outdir_hashes = nullptr;
  ClipPlanCache* clip_plans = nullptr;
  BufferPool* buffers = nullptr;
  DurableJournal* durable = nullptr;
};

// Every target's entry of the clip with its identity (output, hashes, options); with
// --resume an entry an earlier run finished from the same clip, cfg, rig and options is
// taken over as "skipped". Returns whether every target's entry is.
bool IdentifyClip(const BatchRun& run, const BatchInput& input, const ClipBytes& bytes, std::vector<ClipReport>* out) {
  const std::vector<Target>& targets = run.corpus->targets;
  bool all_done = true;
  for (size_t t = 0; t < targets.size(); ++t) {
    ClipReport& c = (*out)[t];
    c.input = input.relative;
    c.input_path = input.path;
    c.target = targets[t].path;
    c.output = BatchOutputRelative(input.relative, targets[t].path, targets[t].extension, targets.size() > 1);
    c.input_size = bytes.size;
    c.input_mtime_ns = bytes.mtime_ns;
    c.cfg_mtime_ns = bytes.cfg_mtime_ns;
    c.input_hash = bytes.hash;
    c.rig_hash = targets[t].hash;
    c.options = targets[t].options;
    auto it = run.previous->clips.find({c.input, c.target});
    if (run.options->resume && it != run.previous->clips.end()) {
      const ClipReport& p = it->second;
      if (EarlierOutputHolds(p, c, bytes.cfg_path, bytes.cfg_hash,
                             [&](const std::string& relative) { return run.outdir_hashes->Of(relative); },
                             run.corpus->out_dir)) {
        c = p;
        c.input_path = input.path;
        c.status = "skipped";
        c.time_s = 0.0;
        continue;
      }
    }
    all_done = false;
  }
  return all_done;
}

// A clip read for retargeting: parsed, keyed (the file as written, as the hierarchy-only
// keys of SolvedCfgs), turned Y-up, with its own cfg parsed.
struct ParsedClip {
  RawBvh clip;
  std::string key;
  Cfg own_cfg;            // when ClipBytes::cfg_path is set
  std::string hierarchy;  // ClipHierarchyBytes
};

Status ParseClip(const BatchRun& run, const BatchInput& input, ClipBytes* bytes, ParsedClip* out) {
  if (!bytes->read) return bytes->read;
  {
    const Status parsed = ParseBvh(bytes->text, input.path, BvhReadOptions{}, &out->clip);
    std::string().swap(bytes->text);  // the text is not needed past here; a long clip holds its size twice
    if (!parsed) return parsed;
  }
  // Before any solve or apply, a clip whose world positions overflow fails alone: ParseBvh
  // already refused it (BvhReadOptions::max_world_extent, 1e150: a bound summed along each
  // chain over the rest pose and every frame's position channels, within which squared
  // lengths stay finite), so a parsed clip needs no CheckFiniteWorldPositions pass over
  // its frames.
  out->key = KeyOf(out->clip);
  if (Status s = ApplySourceUp(run.options->source_up, &out->clip); !s) return s;
  if (!bytes->cfg_path.empty()) {
    if (!bytes->cfg_read) return bytes->cfg_read;
    if (Status s = ParseCfg(bytes->cfg_text, bytes->cfg_path, &out->own_cfg); !s) return s;
  }
  out->hierarchy = ClipHierarchyBytes(out->clip);
  return Status::Ok();
}

// The parsed clip onto target t: the cfg (its own, else the skeleton's solved one),
// checked against both skeletons, the shared plan, then apply, measure and write. Fills
// the entry's status, error, cfg, measure and time (`read_s`: this target's share of the
// clip's read).
void RetargetOntoTarget(const BatchRun& run, size_t t, int index, const ParsedClip& parsed, const ClipBytes& bytes,
                        double read_s, ClipBuffers* buffers, ClipReport* c) {
  const auto target_start = std::chrono::steady_clock::now();
  const Target& target = run.corpus->targets[t];
  c->frames = parsed.clip.num_frames;
  c->skeleton = parsed.key;
  const Cfg* cfg = &parsed.own_cfg;
  if (!bytes.cfg_path.empty()) {
    c->cfg = bytes.cfg_path;
    c->cfg_source = fs::path(bytes.cfg_path).filename() == "default.cfg" ? "default" : "clip";
    c->cfg_hash = bytes.cfg_hash;
  } else {
    SolvedCfg& s = run.solved->Get(t, parsed.key, index, parsed.clip);
    c->cfg = s.file;
    c->cfg_source = "solved";
    c->cfg_hash = s.hash;
    if (!s.status.ok()) {
      c->status = "failed";
      c->error = "solve: " + s.status.message();
      return;
    }
    cfg = &s.cfg;
  }
  c->bones = static_cast<int>(cfg->lines.size());
  const std::string output_path = (run.corpus->out_dir / c->output).string();
  if (const std::string clash = run.corpus->inputs.Clash(output_path); !clash.empty()) {
    c->status = "failed";
    c->error = clash;
    return;
  }
  const std::string cfg_name = c->cfg_source == "solved" ? (run.corpus->out_dir / c->cfg).string() : c->cfg;
  if (Status s = ValidateCfg(*cfg, parsed.clip, target.rig, cfg_name); !s) {
    c->status = "failed";
    c->error = s.message();
    return;
  }
  const ClipPlan* shared_plan = nullptr;  // without sharing, the clip makes its own
  if (run.options->share_clip_plans) {
    const SharedClipPlan& shared = run.clip_plans->Get(t, parsed.hierarchy, *cfg, parsed.clip, target, *run.options);
    if (!shared.status) {
      c->status = "failed";
      c->error = shared.status.message();
      return;
    }
    shared_plan = &shared.plan;
  }
  ClipMeasure measure;
  if (Status s = RetargetClipToFile(parsed.clip, target.rig, &target.floor, *cfg, cfg_name, shared_plan,
                                    target.target_from_source_axes, run.clip_output, output_path, buffers, &measure);
      !s) {
    c->status = "failed";
    c->error = s.message();
    return;
  }
  c->status = "ok";
  c->limb_error_mean_deg = measure.limb_error_mean_deg;
  c->limb_error_max_deg = measure.limb_error_max_deg;
  c->time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - target_start).count() +
              read_s / static_cast<double>(run.corpus->targets.size());
}

// One clip (corpus.all[index]) onto every target: read, identify (--resume may find it
// done), parse, retarget per target, then its entries go to the journal. A clip that does
// not read or parse fails for every target it had left.
void RunClip(const BatchRun& run, int index, std::vector<ClipReport>* out) {
  const BatchInput& input = run.corpus->all[static_cast<size_t>(index)];
  ClipBytes bytes = ReadClipBytes(input, run.corpus->clip_cfg_of[static_cast<size_t>(index)]);
  if (IdentifyClip(run, input, bytes, out)) return;
  const auto clip_start = std::chrono::steady_clock::now();
  ParsedClip parsed;
  if (Status s = ParseClip(run, input, &bytes, &parsed); !s) {
    for (ClipReport& c : *out) {
      if (c.status.empty()) {
        c.status = "failed";
        c.error = s.message();
      }
    }
    return;
  }
  const double read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - clip_start).count();
  BufferPool::Lease lease(run.buffers);
  ClipBuffers& buffers = *lease;
  for (size_t t = 0; t < out->size(); ++t) {
    if ((*out)[t].status.empty()) RetargetOntoTarget(run, t, index, parsed, bytes, read_s, &buffers, &(*out)[t]);
  }
  // A long clip's motion is not kept for the rest of the run.
  if (buffers.motion.local.capacity() * sizeof(Transform) > kKeptMotionBytes) {
    std::vector<Transform>().swap(buffers.motion.local);
  }
  if (buffers.source_frames.local.capacity() * sizeof(Transform) > kKeptMotionBytes) {
    std::vector<Transform>().swap(buffers.source_frames.local);
  }
  run.durable->Add(out);
}

}  // namespace

// Plan the corpus, take OUTDIR, read what an earlier run finished (--resume), run every
// clip of this shard on the pool, make the last outputs durable, write the report.
Status RunBatch(const BatchOptions& options, BatchReport* report) {
  const auto start = std::chrono::steady_clock::now();
  *report = BatchReport();
  report->targets = options.targets;
  report->format = options.format;
  report->shard = options.shard;
  BatchCorpus corpus;
  if (Status s = PlanCorpus(options, &corpus, &report->skipped_files); !s) return s;
  OutdirLock lock;
  if (Status s = TakeOutdir(options, corpus, &lock); !s) return s;

  const std::string boot = BootId();
  PreviousRun previous;
  if (options.resume) {
    if (Status s = ReadPreviousRun(corpus.report_path, corpus.journal_path, boot, &previous); !s) return s;
    if (previous.other_hash > 0) {
      std::fprintf(stderr,
                   "batch: --resume: %d earlier entr%s content hashes of another algorithm (%s, not %s) that "
                   "cannot be compared: redone\n",
                   previous.other_hash, previous.other_hash == 1 ? "y holds" : "ies hold",
                   PrintableForMessage(previous.other_hash_name).c_str(), kContentHash);
    }
  }
  std::FILE* journal = std::fopen(corpus.journal_path.c_str(), options.resume ? "ab" : "wb");
  // A torn last line gets its own line, so what this run appends parses.
  if (journal && !previous.journal_text.empty() && previous.journal_text.back() != '\n') std::fputc('\n', journal);
  DurableJournal durable(journal, options.output_dir, options.durable_group, options.durable_max_wait_s, boot);

  SolvedCfgs solved(options, corpus, previous.clips);
  OutdirHashes outdir_hashes(corpus.out_dir);
  ClipPlanCache clip_plans;
  BufferPool buffer_pool;
  BatchRun run;
  run.options = &options;
  run.corpus = &corpus;
  run.previous = &previous;
  run.clip_output.scale = options.scale;
  run.clip_output.floor = options.floor;
  run.clip_output.feet = options.feet;
  run.clip_output.root_motion = options.root_motion;
  run.clip_output.stride = options.stride;
  run.clip_output.sync_output = !durable.grouped();
  run.solved = &solved;
  run.outdir_hashes = &outdir_hashes;
  run.clip_plans = &clip_plans;
  run.buffers = &buffer_pool;
  run.durable = &durable;

  const std::vector<int>& tasks = corpus.tasks;
  std::vector<std::vector<ClipReport>> results(tasks.size(), std::vector<ClipReport>(corpus.targets.size()));
  auto step = [&](int task) { RunClip(run, tasks[static_cast<size_t>(task)], &results[static_cast<size_t>(task)]); };
  auto on_exception = [&](int task, const std::string& message) {
    for (ClipReport& c : results[static_cast<size_t>(task)]) {
      if (c.status.empty() || c.status == "ok") {
        c.status = "failed";
        c.error = message;
      }
    }
  };
  auto describe = [&](int task) { return corpus.all[static_cast<size_t>(tasks[static_cast<size_t>(task)])].relative; };
  auto status_of = [&](int task) {
    std::string worst = "skipped";
    for (const ClipReport& c : results[static_cast<size_t>(task)]) {
      if (c.status == "failed") return std::string("failed");
      if (c.status == "ok") worst = "ok";
    }
    return worst;
  };
  RunPool(static_cast<int>(tasks.size()), options.driver, step, on_exception, describe, status_of);
  durable.Flush();  // every output durable before the report lists it
  if (journal) std::fclose(journal);
  report->durable_syncs = durable.syncs();
  report->durable_sync_s = durable.sync_seconds();
  report->clip_plans = options.share_clip_plans ? clip_plans.made() : 0;

  return WriteFinalReport(&results, corpus.report_path, corpus.journal_path,
                          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), report);
}

}  // namespace bvhfit::app
