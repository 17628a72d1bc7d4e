#include "cfg/cfg.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <system_error>

#include <fast_float/fast_float.h>
#include <fmt/format.h>

#include "src/io.h"

namespace bvhfit {
namespace {

Mat3 ElementaryX(double radians) { return Eigen::AngleAxisd(radians, Vec3::UnitX()).toRotationMatrix(); }
Mat3 ElementaryY(double radians) { return Eigen::AngleAxisd(radians, Vec3::UnitY()).toRotationMatrix(); }
Mat3 ElementaryZ(double radians) { return Eigen::AngleAxisd(radians, Vec3::UnitZ()).toRotationMatrix(); }

// Reads one cfg line left to right; every failure names the 1-based column it stopped at.
class LineCursor {
 public:
  LineCursor(std::string_view line, const std::string& file, int line_number)
      : line_(line), file_(file), line_number_(line_number) {}

  void SkipSpace() {
    while (pos_ < line_.size() && (line_[pos_] == ' ' || line_[pos_] == '\t')) ++pos_;
  }
  bool AtEnd() {
    SkipSpace();
    return pos_ >= line_.size();
  }
  // True when the rest of the line is a trailing comment ("#..." or "//..."), which
  // Torque's sscanf would have ignored too.
  bool AtTrailingComment() {
    SkipSpace();
    const std::string_view rest = line_.substr(pos_);
    return rest.substr(0, 1) == "#" || rest.substr(0, 2) == "//";
  }

  Status Expect(char c, const char* what) {
    SkipSpace();
    if (pos_ < line_.size() && line_[pos_] == c) {
      ++pos_;
      return Status::Ok();
    }
    return Error(fmt::format("expected '{}' {}", c, what));
  }

  Status Int(const char* what, int* out) {
    SkipSpace();
    const size_t start = pos_;
    size_t p = pos_;
    if (p < line_.size() && (line_[p] == '+' || line_[p] == '-')) ++p;
    const size_t digits = p;
    while (p < line_.size() && line_[p] >= '0' && line_[p] <= '9') ++p;
    if (p == digits) return Error(fmt::format("expected an integer ({})", what));
    long long value = 0;
    const char* first = line_.data() + start + (line_[start] == '+' ? 1 : 0);
    const std::string number(first, line_.data() + p);
    errno = 0;
    value = std::strtoll(number.c_str(), nullptr, 10);
    if (errno == ERANGE || value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
      return Error(fmt::format("expected an integer ({}) that fits in 32 bits", what));
    }
    pos_ = p;
    *out = static_cast<int>(value);
    return Status::Ok();
  }

  Status Number(const char* what, double* out) {
    SkipSpace();
    size_t p = pos_;
    if (p < line_.size() && line_[p] == '+') ++p;  // sscanf's %f takes '+', from_chars does not
    double value = 0.0;
    const auto result = fast_float::from_chars(line_.data() + p, line_.data() + line_.size(), value);
    if (result.ec != std::errc() || !std::isfinite(value)) {
      return Error(fmt::format("expected a number in degrees ({})", what));
    }
    pos_ = static_cast<size_t>(result.ptr - line_.data());
    *out = value;
    return Status::Ok();
  }

  Status Triple(const char* what, EulerDeg* out) {
    const std::string open = fmt::format("to open {}", what);
    if (Status s = Expect('(', open.c_str()); !s) return s;
    if (Status s = Number(what, &out->x); !s) return s;
    if (Status s = Expect(',', "after x"); !s) return s;
    if (Status s = Number(what, &out->y); !s) return s;
    if (Status s = Expect(',', "after y"); !s) return s;
    if (Status s = Number(what, &out->z); !s) return s;
    const std::string close = fmt::format("to close {}", what);
    return Expect(')', close.c_str());
  }

  Status Error(const std::string& message) const {
    return Status::AtLocation(file_, line_number_, static_cast<int>(pos_) + 1, message);
  }

 private:
  std::string_view line_;
  const std::string& file_;
  int line_number_;
  size_t pos_ = 0;
};

Status ParseLine(std::string_view line, const std::string& file, int line_number, CfgLine* out) {
  LineCursor cur(line, file, line_number);
  out->line_number = line_number;
  if (Status s = cur.Int("source bone index", &out->source); !s) return s;
  if (Status s = cur.Expect(';', "after the source bone index"); !s) return s;
  if (Status s = cur.Int("target node index", &out->target); !s) return s;
  if (Status s = cur.Expect(';', "after the target node index"); !s) return s;
  EulerDeg* triples[4] = {&out->pose_a, &out->pose_b, &out->fix_a, &out->fix_b};
  const char* names[4] = {"bvhPose a", "bvhPose b", "axesFix c", "axesFix d"};
  for (int i = 0; i < 4; ++i) {
    if (Status s = cur.Triple(names[i], triples[i]); !s) return s;
    if (i < 3) {
      if (Status s = cur.Expect(';', "between Euler triples"); !s) return s;
    } else if (!cur.AtEnd() && !cur.AtTrailingComment()) {
      if (Status s = cur.Expect(';', "or the end of the line after the last triple"); !s) return s;
    }
  }
  if (!cur.AtEnd() && !cur.AtTrailingComment()) return cur.Error("expected the end of the line");
  return Status::Ok();
}

std::string FormatAngle(double degrees) {
  std::string s = fmt::format("{:.{}f}", degrees, kCfgDecimals);
  // "-0.0000" reads as a sign error to a human; it is the same angle.
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

std::string FormatTriple(const EulerDeg& e) {
  return fmt::format("({},{},{})", FormatAngle(e.x), FormatAngle(e.y), FormatAngle(e.z));
}

std::string Flatten(std::string s, bool for_field) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
    if (for_field && c == ';') c = '_';
  }
  return s;
}

}  // namespace

Mat3 TorqueEulerMatrix(const EulerDeg& euler) {
  return ElementaryY(-DegToRad(euler.y)) * ElementaryX(-DegToRad(euler.x)) * ElementaryZ(-DegToRad(euler.z));
}

EulerDeg TorqueToEuler(const Mat3& m) {
  // Torque compares cos(x) with exactly 0 in floats; in doubles asin(+-1) gives cos(x)
  // of about 6e-17, so a small threshold stands in for "== 0".
  const double x = std::asin(std::clamp(m(1, 2), -1.0, 1.0));
  double y, z;
  if (std::abs(std::cos(x)) > 1e-12) {
    y = std::atan2(-m(0, 2), m(2, 2));
    z = std::atan2(-m(1, 0), m(1, 1));
  } else {
    y = 0.0;
    z = std::atan2(m(0, 1), m(0, 0));
  }
  return EulerDeg{RadToDeg(x), RadToDeg(y), RadToDeg(z)};
}

Status ParseCfg(std::string_view text, const std::string& file_name, Cfg* out) {
  out->comment.clear();
  out->lines.clear();
  size_t start = 0;
  int line_number = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (line_number == 1) {
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      out->comment = std::string(line);
      continue;
    }
    CfgLine parsed;
    bool is_bone_line = false;
    if (Status s = ParseCfgBodyLine(line, file_name, line_number, &parsed, &is_bone_line); !s) return s;
    if (is_bone_line) out->lines.push_back(parsed);
  }
  return Status::Ok();
}

Status ParseCfgBodyLine(std::string_view line, const std::string& file_name, int line_number, CfgLine* out,
                        bool* is_bone_line) {
  *is_bone_line = false;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  const size_t first = line.find_first_not_of(" \t");
  if (first == std::string_view::npos || line[first] == '#') return Status::Ok();
  if (Status s = ParseLine(line, file_name, line_number, out); !s) return s;
  *is_bone_line = true;
  return Status::Ok();
}

Status ReadCfgFile(const std::string& path, Cfg* out) {
  std::string text;
  if (Status s = ReadFileToString(path, &text); !s) return s;
  return ParseCfg(text, path, out);
}

std::string WriteCfg(const Cfg& cfg) {
  std::string out = cfg.comment.empty() ? std::string("#") : Flatten(cfg.comment, false);
  out += '\n';
  for (const CfgLine& line : cfg.lines) {
    out += fmt::format("{};{};{};{};{};{};\n", line.source, line.target, FormatTriple(line.pose_a),
                       FormatTriple(line.pose_b), FormatTriple(line.fix_a), FormatTriple(line.fix_b));
  }
  return out;
}

std::string MakeCfgComment(const CfgProvenance& p) {
  const Mat3& c = p.target_from_source_axes;
  const char* label = "custom";
  if (c.isApprox(Mat3::Identity(), 1e-9)) label = "y-up, identity";
  if (c.isApprox(TorqueZUpFromYUp(), 1e-9)) label = "z-up, Torque";
  std::string matrix = "[";
  for (int r = 0; r < 3; ++r) {
    matrix += fmt::format("{}[{:.9g},{:.9g},{:.9g}]", r ? "," : "", c(r, 0) + 0.0, c(r, 1) + 0.0, c(r, 2) + 0.0);
  }
  matrix += "]";
  return fmt::format("# {} cfg; source={}; target={}; C={} ({}); scale={:.9g}", Flatten(p.tool, true),
                     Flatten(p.source, true), Flatten(p.target, true), matrix, label, p.scale);
}

bool ParseCfgComment(const std::string& comment, CfgProvenance* out) {
  const size_t tag = comment.find(" cfg; source=");
  const size_t c_at = comment.find("; C=[[");
  const size_t scale_at = comment.find("; scale=");
  if (comment.rfind("# ", 0) != 0 || tag == std::string::npos || c_at == std::string::npos ||
      scale_at == std::string::npos) {
    return false;
  }
  CfgProvenance parsed;
  parsed.tool = comment.substr(2, tag - 2);
  const size_t target_at = comment.find("; target=", tag);
  if (target_at == std::string::npos || target_at > c_at) return false;
  const size_t source_begin = tag + std::string(" cfg; source=").size();
  parsed.source = comment.substr(source_begin, target_at - source_begin);
  const size_t target_begin = target_at + std::string("; target=").size();
  parsed.target = comment.substr(target_begin, c_at - target_begin);
  const char* p = comment.c_str() + c_at + std::string("; C=").size();
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) {
      while (*p == '[' || *p == ',' || *p == ']') ++p;
      char* end = nullptr;
      const double v = std::strtod(p, &end);
      if (end == p) return false;
      parsed.target_from_source_axes(r, col) = v;
      p = end;
    }
  }
  const char* s = comment.c_str() + scale_at + std::string("; scale=").size();
  char* end = nullptr;
  parsed.scale = std::strtod(s, &end);
  if (end == s || !std::isfinite(parsed.scale)) return false;
  *out = parsed;
  return true;
}

std::string FindCfgForMotion(const std::string& motion_path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path beside(motion_path);
  beside.replace_extension(".cfg");
  if (fs::is_regular_file(beside, ec)) return beside.string();
  const fs::path folder = fs::path(motion_path).parent_path();
  const fs::path fallback = folder / "default.cfg";
  if (fs::is_regular_file(fallback, ec)) return fallback.string();
  return "";
}

}  // namespace bvhfit
