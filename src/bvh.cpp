#include "src/bvh.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <unordered_map>

#include <fast_float/fast_float.h>
#include <fmt/format.h>

#include "src/io.h"

namespace bvhfit {
namespace {

constexpr std::array<const char*, 9> kChannelNames = {
    "Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation", "Xscale", "Yscale", "Zscale",
};

bool IsPosition(BvhChannel c) { return c <= BvhChannel::kZposition; }
bool IsRotation(BvhChannel c) { return c >= BvhChannel::kXrotation && c <= BvhChannel::kZrotation; }
int ChannelAxis(BvhChannel c) { return static_cast<int>(c) % 3; }

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

bool ParseChannelName(std::string_view token, BvhChannel* out) {
  for (size_t i = 0; i < kChannelNames.size(); ++i) {
    if (EqualsIgnoreCase(token, kChannelNames[i])) {
      *out = static_cast<BvhChannel>(i);
      return true;
    }
  }
  return false;
}

inline bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }
inline bool IsSpace(char c) { return IsBlank(c) || c == '\n' || c == '\r'; }

// The common frame value, [-]digits[.digits] without an exponent, of at most 19 digits
// (so at most 18 decimals) whose integer m is at most 2^53: m and 10^decimals are exact
// doubles, so m / 10^decimals is the correctly rounded value, the one fast_float's own fast
// path computes (bit for bit), without its general scan. Returns false for anything else.
inline bool ParsePlainDecimal(const char* p, const char* end, double* value, const char** next) {
  static constexpr double kPowers[] = {1e0, 1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8, 1e9,
                                       1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18};
  const bool negative = p < end && *p == '-';
  const char* d = negative ? p + 1 : p;
  const char* const digits_start = d;
  std::uint64_t m = 0;
  while (d < end && static_cast<unsigned>(*d - '0') < 10) m = 10 * m + static_cast<unsigned>(*d++ - '0');
  const std::ptrdiff_t whole_digits = d - digits_start;
  std::ptrdiff_t decimals = 0;
  if (d < end && *d == '.') {
    const char* const decimals_start = ++d;
    while (d < end && static_cast<unsigned>(*d - '0') < 10) m = 10 * m + static_cast<unsigned>(*d++ - '0');
    decimals = d - decimals_start;
    if (decimals == 0) return false;  // "5.": fast_float decides
  }
  if (whole_digits == 0 || whole_digits + decimals > 19 || m > (std::uint64_t{1} << 53)) return false;
  if (d < end && (*d == 'e' || *d == 'E')) return false;
  const double magnitude = static_cast<double>(m) / kPowers[decimals];
  *value = negative ? -magnitude : magnitude;
  *next = d;
  return true;
}

// Parses one number at [p, end). Accepts what strtod accepts for decimal numbers, plus a
// leading '+' (fast_float, like std::from_chars, refuses it). Rejects NaN and infinities.
// On success *next is just past the number.
inline bool ParseNumberAt(const char* p, const char* end, double* value, const char** next) {
  if (p < end && *p == '+') {
    ++p;
    if (p < end && *p == '-') return false;
  }
  if (ParsePlainDecimal(p, end, value, next)) return true;
  const auto result = fast_float::from_chars(p, end, *value);
  if (result.ec != std::errc() || !std::isfinite(*value)) return false;
  *next = result.ptr;
  return true;
}

// Scans the hierarchy as whitespace-separated tokens ('{' and '}' stand alone) while
// tracking line and column. CRLF, LF and lone CR all end a line.
class Lexer {
 public:
  explicit Lexer(std::string_view text)
      : p_(text.data()), end_(text.data() + text.size()), line_start_(p_) {
    if (text.size() >= 3 && std::memcmp(p_, "\xEF\xBB\xBF", 3) == 0) {
      p_ += 3;  // UTF-8 BOM; columns on line 1 still count from the file's first byte
    }
  }

  struct Token {
    std::string_view text;  // empty at end of input
    int line = 0;
    int column = 0;
  };

  Token Next() {
    SkipSpace();
    Token t{{}, line_, Column()};
    if (p_ == end_) return t;
    const char* start = p_;
    if (*p_ == '{' || *p_ == '}') {
      ++p_;
    } else {
      while (p_ < end_ && !IsSpace(*p_) && *p_ != '{' && *p_ != '}') ++p_;
    }
    t.text = std::string_view(start, static_cast<size_t>(p_ - start));
    return t;
  }

  // The rest of the current line up to a '{' (a joint name may contain spaces), trimmed.
  Token RestOfLineName() {
    while (p_ < end_ && IsBlank(*p_)) ++p_;
    Token t{{}, line_, Column()};
    const char* start = p_;
    while (p_ < end_ && *p_ != '\n' && *p_ != '\r' && *p_ != '{') ++p_;
    const char* stop = p_;
    while (stop > start && IsBlank(stop[-1])) --stop;
    t.text = std::string_view(start, static_cast<size_t>(stop - start));
    return t;
  }

  const char* position() const { return p_; }
  const char* end() const { return end_; }
  int line() const { return line_; }
  const char* line_start() const { return line_start_; }

 private:
  int Column() const { return static_cast<int>(p_ - line_start_) + 1; }
  void SkipSpace() {
    while (p_ < end_) {
      const char c = *p_;
      if (c == '\n' || (c == '\r' && (p_ + 1 == end_ || p_[1] != '\n'))) {
        ++p_;
        ++line_;
        line_start_ = p_;
      } else if (IsSpace(c)) {
        ++p_;
      } else {
        break;
      }
    }
  }

  const char* p_;
  const char* end_;
  const char* line_start_;
  int line_ = 1;
};

// A token as it may appear in a message: quoted, control and non-ASCII bytes escaped (so
// a file cannot put ESC sequences or NULs on the terminal), cut after 40 bytes.
std::string Quoted(std::string_view token) {
  if (token.empty()) return "end of file";
  return "'" + PrintableForMessage(token) + "'";
}

struct OpenBlock {
  int joint;       // enclosing joint index (for an End Site, the joint it ends)
  bool end_site;   // true for an End Site block
  bool saw_offset;
  bool saw_channels;
  int line;        // where it was opened
  bool saw_child = false;  // a JOINT inside it was declared (CHANNELS must come first)
};

// True when `text` is well-formed UTF-8 (no overlongs, surrogates or code points > U+10FFFF).
bool IsValidUtf8(std::string_view text) {
  const auto* p = reinterpret_cast<const unsigned char*>(text.data());
  const auto* const end = p + text.size();
  while (p < end) {
    const unsigned c = *p;
    int extra = 0;
    unsigned min = 0, code = 0;
    if (c < 0x80) { ++p; continue; }
    if ((c & 0xE0) == 0xC0) { extra = 1; min = 0x80; code = c & 0x1F; }
    else if ((c & 0xF0) == 0xE0) { extra = 2; min = 0x800; code = c & 0x0F; }
    else if ((c & 0xF8) == 0xF0) { extra = 3; min = 0x10000; code = c & 0x07; }
    else return false;
    if (end - p <= extra) return false;
    for (int i = 1; i <= extra; ++i) {
      if ((p[i] & 0xC0) != 0x80) return false;
      code = (code << 6) | (p[i] & 0x3F);
    }
    if (code < min || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return false;
    p += extra + 1;
  }
  return true;
}

std::string Magnitude(double v) {
  return std::isfinite(v) ? fmt::format("{:.3g}", v) : std::string("more than 1.8e+308");
}

// Reads frame lines, whole or in chunks that end at a line end. Every line is validated;
// rows are kept when options.max_stored_frames allows (else every frame_stride-th).
class FrameScanner {
 public:
  // `max_static_reach`: the rest pose's largest world-position bound (Parser::CheckHierarchyExtent).
  FrameScanner(const std::string& file, const BvhReadOptions& options, int first_line, std::int64_t remaining_bytes,
               const Lexer::Token& frames_token, double max_static_reach, RawBvh* out)
      : file_(file), options_(options), line_(first_line), remaining_(remaining_bytes),
        frames_token_(frames_token), max_static_reach_(max_static_reach), out_(out) {
    for (const BvhJoint& joint : out_->joints) {
      for (size_t k = 0; k < joint.channels.size(); ++k) {
        if (IsPosition(joint.channels[k])) position_columns_.push_back(joint.first_column + static_cast<int>(k));
      }
    }
  }

  Status Start() {
    const int columns = out_->num_columns;
    const std::int64_t declared = out_->declared_frames;
    // A frame needs at least 2 bytes per value ("0 " or "0\n"), so the bytes left bound the
    // frame count. A count a little over that bound is a truncated file or a miscount (read
    // the complete lines and warn); one far beyond it (Frames: 10^12) is not a frame count.
    const std::int64_t max_frames = columns > 0 ? remaining_ / (2 * static_cast<std::int64_t>(columns)) + 1 : 0;
    if (columns > 0 && declared > 2 * max_frames + 16) {
      return Status::AtLocation(file_, frames_token_.line, frames_token_.column,
                                fmt::format("expected a frame count the file can hold: 'Frames: {}' declared, but "
                                            "the {} bytes after it hold at most {} frames of {} values",
                                            declared, remaining_, max_frames, columns));
    }
    std::int64_t rows = std::min(declared, max_frames);
    if (options_.max_stored_frames > 0) {
      out_->frame_stride = std::max<std::int64_t>(1, rows / options_.max_stored_frames);
      rows = std::min<std::int64_t>(rows, 2 * options_.max_stored_frames + 1);
    }
    out_->values.clear();
    out_->values.reserve(static_cast<size_t>(rows) * static_cast<size_t>(columns));
    return Status::Ok();
  }

  // [p, end) holds whole lines (the last may lack its line end only when at_eof).
  Status Scan(const char* p, const char* end, const char* line_start, bool at_eof) {
    const int columns = out_->num_columns;
    std::vector<double>& values = out_->values;
    while (p < end) {
      int count = 0;
      for (;;) {
        while (p < end && IsBlank(*p)) ++p;
        if (p == end || *p == '\n' || *p == '\r') break;
        const int column = static_cast<int>(p - line_start) + 1;
        if (count == columns) {
          return Status::AtLocation(file_, line_, column,
                                    fmt::format("expected {} values on frame line {}, found more", columns, frames_ + 1));
        }
        double v;
        const char* next = nullptr;
        if (!ParseNumberAt(p, end, &v, &next) || (next < end && !IsSpace(*next))) {
          const char* token_end = p;
          while (token_end < end && !IsSpace(*token_end)) ++token_end;
          return Status::AtLocation(
              file_, line_, column,
              fmt::format("expected a finite number (value {} of frame line {}), found {}", count + 1, frames_ + 1,
                          Quoted(std::string_view(p, static_cast<size_t>(token_end - p)))));
        }
        values.push_back(v);
        ++count;
        p = next;
      }
      if (count != 0) {
        if (count != columns) {
          return Status::AtLocation(
              file_, line_, static_cast<int>(p - line_start) + 1,
              fmt::format("expected {} values on frame line {}, found {}{}", columns, frames_ + 1, count,
                          p == end && at_eof ? " (file truncated?)" : ""));
        }
        if (!position_columns_.empty()) {
          const double* row = values.data() + values.size() - columns;
          double reach = max_static_reach_;
          for (int c : position_columns_) reach += std::abs(row[c]);
          if (!(reach <= options_.max_world_extent)) return RowExtentError(row, frames_, reach);
        }
        if (frames_ % out_->frame_stride != 0) values.resize(values.size() - static_cast<size_t>(columns));
        ++frames_;
        if (options_.max_stored_frames > 0 && out_->num_stored_frames() > 2 * options_.max_stored_frames) Thin();
      }
      if (p < end) {
        if (*p == '\r' && p + 1 < end && p[1] == '\n') ++p;
        ++p;
        ++line_;
        line_start = p;
      }
    }
    return Status::Ok();
  }

  void Finish() {
    out_->num_frames = frames_;
    if (frames_ != out_->declared_frames) {
      out_->warnings.push_back(fmt::format("{}:{}: 'Frames: {}' but {} complete frame lines follow; using {}", file_,
                                           frames_token_.line, out_->declared_frames, frames_, frames_));
    }
  }

 private:
  // Keeps every other stored row: the stride doubles, memory stays bounded whatever the
  // frame count (a 'Frames:' line that says too few cannot grow the sample).
  void Thin() {
    const size_t columns = static_cast<size_t>(out_->num_columns);
    std::vector<double>& values = out_->values;
    const size_t rows = values.size() / columns;
    size_t kept = 0;
    for (size_t r = 0; r < rows; r += 2, ++kept) {
      std::copy_n(values.begin() + static_cast<std::ptrdiff_t>(r * columns), columns,
                  values.begin() + static_cast<std::ptrdiff_t>(kept * columns));
    }
    values.resize(kept * columns);
    out_->frame_stride *= 2;
  }

  // A frame whose position values (with the rest OFFSETs) may put a joint farther from the
  // origin than options_.max_world_extent; names the largest value.
  Status RowExtentError(const double* row, std::int64_t frame, double reach) const {
    int worst = position_columns_.front();
    for (int c : position_columns_) {
      if (!(std::abs(row[c]) <= std::abs(row[worst]))) worst = c;
    }
    std::string what = fmt::format("column {}", worst + 1);
    for (const BvhJoint& joint : out_->joints) {
      const int k = worst - joint.first_column;
      if (k >= 0 && k < static_cast<int>(joint.channels.size())) {
        what = fmt::format("'{}' {}", PrintableForMessage(joint.name), ChannelName(joint.channels[k]));
      }
    }
    return Status::AtLocation(
        file_, line_, 0,
        fmt::format("frame {} (frame line {}): {} = {:g} puts joints up to {} from the origin (position values plus "
                    "OFFSETs); expected at most {:g}, so that world positions, lengths and their squares stay finite",
                    frame, frame + 1, what, row[worst], Magnitude(reach), options_.max_world_extent));
  }

  const std::string& file_;
  const BvhReadOptions& options_;
  int line_;
  std::int64_t remaining_;
  Lexer::Token frames_token_;
  double max_static_reach_;
  std::vector<int> position_columns_;  // columns of every position channel, root included
  RawBvh* out_;
  std::int64_t frames_ = 0;
};

void ResolvePositionMode(const BvhReadOptions& options_, RawBvh* out_) {
  if (options_.position_mode != PositionMode::kAuto) {
    out_->position_mode = options_.position_mode;
    out_->position_mode_detected = false;
    return;
  }
  // Evidence over at most ~1000 evenly spaced frames (enough to tell 0 from OFFSET).
  const std::int64_t n = out_->num_stored_frames();
  const std::int64_t stride = std::max<std::int64_t>(1, n / 1000);
  double sum_replace = 0.0, sum_add = 0.0;
  bool any = false;
  for (const BvhJoint& joint : out_->joints) {
    if (joint.parent == kNoParent) continue;
    for (size_t k = 0; k < joint.channels.size(); ++k) {
      if (!IsPosition(joint.channels[k])) continue;
      const double offset = joint.offset[ChannelAxis(joint.channels[k])];
      for (std::int64_t f = 0; f < n; f += stride) {
        const double v = out_->Row(f)[joint.first_column + static_cast<int>(k)];
        sum_replace += std::abs(v - offset);
        sum_add += std::abs(v);
        any = true;
      }
    }
  }
  out_->position_mode = any && sum_replace < sum_add ? PositionMode::kReplace : PositionMode::kAdd;
  out_->position_mode_detected = any;
}

class Parser {
 public:
  Parser(std::string_view text, const std::string& file_name, const BvhReadOptions& options, RawBvh* out)
      : lex_(text), file_(file_name), options_(options), out_(out) {}

  Status Run() {
    *out_ = RawBvh();
    if (Status s = ParseHierarchy(); !s) return s;
    if (Status s = CheckHierarchyExtent(); !s) return s;
    if (Status s = ParseMotionHeader(); !s) return s;
    if (Status s = ParseFrames(); !s) return s;
    ResolvePositionMode(options_, out_);
    return Status::Ok();
  }

 private:
  Status Error(const Lexer::Token& t, const std::string& what) const {
    return Status::AtLocation(file_, t.line, t.column, what);
  }

  Status ExpectNumber(const char* what, double* value) {
    const Lexer::Token t = lex_.Next();
    if (!ParseBvhNumber(t.text, value)) {
      return Error(t, fmt::format("expected a finite number ({}), found {}", what, Quoted(t.text)));
    }
    return Status::Ok();
  }

  Status ExpectOpenBrace(const char* after) {
    const Lexer::Token t = lex_.Next();
    if (t.text != "{") return Error(t, fmt::format("expected '{{' after {}, found {}", after, Quoted(t.text)));
    return Status::Ok();
  }

  Status OpenJoint(const Lexer::Token& keyword, int parent) {
    const Lexer::Token name = lex_.RestOfLineName();
    if (name.text.empty()) return Error(name, fmt::format("expected a joint name after {}", keyword.text));
    const std::string shown = PrintableForMessage(name.text);
    if (static_cast<int>(stack_.size()) >= options_.max_depth) {
      return Error(keyword, fmt::format("expected at most {} nested joints; the hierarchy is deeper",
                                        options_.max_depth));
    }
    // Names go into JSON, glTF and cfg comments, which need UTF-8; a silently repaired
    // name would no longer match the user's --map file.
    if (!IsValidUtf8(name.text)) {
      return Error(name, fmt::format("expected a UTF-8 joint name, found {}", shown));
    }
    if (out_->num_joints() >= options_.max_joints) {
      return Error(keyword, fmt::format("expected at most {} joints; {} is one more", options_.max_joints, shown));
    }
    if (Status s = ExpectOpenBrace(fmt::format("{} {}", keyword.text, shown).c_str()); !s) return s;
    // Duplicate names still load (cfg lines address bones by index) but name-based mapping
    // and --map files cannot tell them apart, so say so.
    const auto [seen, inserted] = line_of_name_.emplace(std::string(name.text), keyword.line);
    if (!inserted) {
      out_->warnings.push_back(fmt::format("{}:{}: duplicate joint name '{}' (first declared at line {})", file_,
                                           keyword.line, shown, seen->second));
    }
    BvhJoint joint;
    joint.name = std::string(name.text);
    joint.parent = parent;
    joint.line = keyword.line;
    joint.first_column = out_->num_columns;  // columns follow joint order (CHANNELS precede children)
    out_->joints.push_back(std::move(joint));
    stack_.push_back(OpenBlock{out_->num_joints() - 1, false, false, false, keyword.line});
    return Status::Ok();
  }

  Status ParseHierarchy() {
    Lexer::Token t = lex_.Next();
    if (t.text != "HIERARCHY") return Error(t, fmt::format("expected HIERARCHY, found {}", Quoted(t.text)));
    for (;;) {
      t = lex_.Next();
      if (stack_.empty()) {
        if (t.text == "ROOT") {
          if (Status s = OpenJoint(t, kNoParent); !s) return s;
        } else if (t.text == "MOTION" && !out_->joints.empty()) {
          motion_token_ = t;
          return Status::Ok();
        } else if (t.text == "}") {
          return Error(t, "unbalanced '}': expected ROOT or MOTION");
        } else {
          return Error(t, fmt::format("expected {}, found {}", out_->joints.empty() ? "ROOT" : "ROOT or MOTION",
                                      Quoted(t.text)));
        }
        continue;
      }
      OpenBlock& block = stack_.back();
      if (t.text.empty()) {
        const std::string name = PrintableForMessage(out_->joints[block.joint].name);
        const std::string what = block.end_site ? fmt::format("End Site of {}", name) : name;
        return Error(t, fmt::format("unexpected end of file: expected '}}' closing {} opened at line {}", what,
                                    block.line));
      }
      if (t.text == "OFFSET") {
        if (block.saw_offset) return Error(t, "expected one OFFSET per block, found a second");
        block.saw_offset = true;
        Vec3 offset;
        for (int k = 0; k < 3; ++k) {
          if (Status s = ExpectNumber("OFFSET component", &offset[k]); !s) return s;
        }
        BvhJoint& joint = out_->joints[block.joint];
        offsets_.push_back(OffsetAt{block.joint, block.end_site, offset, t.line, t.column});
        if (block.end_site) {
          joint.end_sites.push_back(offset);
        } else {
          joint.offset = offset;
        }
      } else if (t.text == "CHANNELS" && !block.end_site) {
        if (block.saw_channels) return Error(t, "expected one CHANNELS per joint, found a second");
        if (block.saw_child) return Error(t, "expected CHANNELS before the joint's first child JOINT");
        block.saw_channels = true;
        if (Status s = ParseChannels(&out_->joints[block.joint]); !s) return s;
      } else if (t.text == "JOINT" && !block.end_site) {
        block.saw_child = true;
        if (Status s = OpenJoint(t, block.joint); !s) return s;
      } else if (t.text == "End" && !block.end_site) {
        const Lexer::Token site = lex_.Next();
        if (site.text != "Site") return Error(site, fmt::format("expected 'Site' after 'End', found {}", Quoted(site.text)));
        if (static_cast<int>(stack_.size()) >= options_.max_depth) {
          return Error(t, fmt::format("expected at most {} nested joints; the hierarchy is deeper", options_.max_depth));
        }
        if (Status s = ExpectOpenBrace("End Site"); !s) return s;
        stack_.push_back(OpenBlock{block.joint, true, false, false, t.line});
      } else if (t.text == "}") {
        if (!block.saw_offset) {
          return Error(t, fmt::format("expected OFFSET in {} opened at line {}",
                                      block.end_site ? "End Site" : PrintableForMessage(out_->joints[block.joint].name),
                                      block.line));
        }
        stack_.pop_back();
      } else if (t.text == "MOTION") {
        return Error(t, fmt::format("expected '}}' closing {} opened at line {} before MOTION (unbalanced braces)",
                                    PrintableForMessage(out_->joints[block.joint].name), block.line));
      } else {
        return Error(t, fmt::format("expected {}, found {}",
                                    block.end_site ? "OFFSET or '}'" : "OFFSET, CHANNELS, JOINT, End Site or '}'",
                                    Quoted(t.text)));
      }
    }
  }

  Status ParseChannels(BvhJoint* joint) {
    const Lexer::Token count_token = lex_.Next();
    int count = -1;
    const char* b = count_token.text.data();
    const char* e = b + count_token.text.size();
    const auto r = std::from_chars(b, e, count);
    if (r.ec != std::errc() || r.ptr != e || count < 0 || count > 9) {
      return Error(count_token, fmt::format("expected a channel count from 0 to 9, found {}", Quoted(count_token.text)));
    }
    joint->first_column = out_->num_columns;
    unsigned seen = 0;
    for (int k = 0; k < count; ++k) {
      const Lexer::Token name = lex_.Next();
      BvhChannel channel;
      if (!ParseChannelName(name.text, &channel)) {
        return Error(name, fmt::format("expected a channel name (Xposition, Yposition, Zposition, Xrotation, "
                                       "Yrotation, Zrotation, Xscale, Yscale, Zscale), found {}",
                                       Quoted(name.text)));
      }
      const unsigned bit = 1u << static_cast<unsigned>(channel);
      if (seen & bit) return Error(name, fmt::format("expected each channel once per joint, found {} twice", Quoted(name.text)));
      seen |= bit;
      joint->channels.push_back(channel);
    }
    out_->num_columns += count;
    return Status::Ok();
  }

  // "Frames: N" and "Frame Time: t", allowing "Frames :" and any blanks.
  Status ExpectLabel(std::string_view word, std::string_view label_with_colon) {
    const Lexer::Token t = lex_.Next();
    if (t.text == label_with_colon) return Status::Ok();
    if (t.text == word) {
      const Lexer::Token colon = lex_.Next();
      if (colon.text == ":") return Status::Ok();
      return Error(colon, fmt::format("expected ':' after {}, found {}", word, Quoted(colon.text)));
    }
    return Error(t, fmt::format("expected '{}', found {}", label_with_colon, Quoted(t.text)));
  }

  Status ParseMotionHeader() {
    if (Status s = ExpectLabel("Frames", "Frames:"); !s) return s;
    frames_token_ = lex_.Next();
    const char* b = frames_token_.text.data();
    const char* e = b + frames_token_.text.size();
    std::int64_t declared = -1;
    const auto r = std::from_chars(b, e, declared);
    if (frames_token_.text.empty() || r.ec != std::errc() || r.ptr != e || declared < 0) {
      return Error(frames_token_, fmt::format("expected a non-negative frame count after 'Frames:', found {}",
                                              Quoted(frames_token_.text)));
    }
    out_->declared_frames = declared;
    const Lexer::Token frame = lex_.Next();
    if (frame.text != "Frame") return Error(frame, fmt::format("expected 'Frame Time:', found {}", Quoted(frame.text)));
    if (Status s = ExpectLabel("Time", "Time:"); !s) return s;
    const Lexer::Token time = lex_.Next();
    double frame_time = 0.0;
    if (!ParseBvhNumber(time.text, &frame_time) || !(frame_time >= options_.min_frame_time_s) ||
        !(frame_time <= options_.max_frame_time_s)) {
      return Error(time, fmt::format("expected a positive frame time from {:g} to {:g} seconds, found {}",
                                     options_.min_frame_time_s, options_.max_frame_time_s, Quoted(time.text)));
    }
    out_->frame_time_s = frame_time;
    return Status::Ok();
  }

  Status ParseFrames() {
    FrameScanner scanner(file_, options_, lex_.line(), static_cast<std::int64_t>(lex_.end() - lex_.position()),
                         frames_token_, max_static_reach_, out_);
    if (Status s = scanner.Start(); !s) return s;
    if (Status s = scanner.Scan(lex_.position(), lex_.end(), lex_.line_start(), true); !s) return s;
    scanner.Finish();
    return Status::Ok();
  }

 public:
  // For the chunked reader: the header alone (hierarchy, Frames, Frame Time).
  Status RunHeader() {
    *out_ = RawBvh();
    if (Status s = ParseHierarchy(); !s) return s;
    if (Status s = CheckHierarchyExtent(); !s) return s;
    return ParseMotionHeader();
  }

 private:
  // Bounds every world position of the rest pose (OFFSETs and End Sites summed down each
  // chain, |x| + |y| + |z| per step) by options_.max_world_extent, naming the first OFFSET
  // in file order whose bound exceeds it. Keeps the largest bound for the frame check,
  // and which columns hold position channels.
  Status CheckHierarchyExtent() {
    const int n = out_->num_joints();
    std::vector<double> reach(static_cast<size_t>(n), 0.0);
    for (int i = 0; i < n; ++i) {
      const BvhJoint& joint = out_->joints[i];
      reach[i] = (joint.parent == kNoParent ? 0.0 : reach[joint.parent]) + joint.offset.cwiseAbs().sum();
    }
    for (const OffsetAt& o : offsets_) {
      const double r = o.end_site ? reach[o.joint] + o.offset.cwiseAbs().sum() : reach[o.joint];
      max_static_reach_ = std::max(max_static_reach_, r);
      if (!(r <= options_.max_world_extent)) {
        return Status::AtLocation(
            file_, o.line, o.column,
            fmt::format("OFFSETs from the root to {}'{}' add up to {} (sum of |components|); expected at most {:g}, "
                        "so that world positions, lengths and their squares stay finite",
                        o.end_site ? "the End Site of " : "", PrintableForMessage(out_->joints[o.joint].name),
                        Magnitude(r), options_.max_world_extent));
      }
    }
    return Status::Ok();
  }

 public:
  double max_static_reach() const { return max_static_reach_; }
  const Lexer& lexer() const { return lex_; }
  const Lexer::Token& frames_token() const { return frames_token_; }

 private:
  Lexer lex_;
  const std::string& file_;
  const BvhReadOptions& options_;
  RawBvh* out_;
  std::vector<OpenBlock> stack_;
  std::unordered_map<std::string, int> line_of_name_;  // joint name -> line first declared
  Lexer::Token motion_token_;
  Lexer::Token frames_token_;
  struct OffsetAt {  // one OFFSET as read, for CheckHierarchyExtent's message
    int joint;
    bool end_site;
    Vec3 offset;
    int line, column;
  };
  std::vector<OffsetAt> offsets_;
  double max_static_reach_ = 0.0;  // largest rest-pose bound over joints and End Sites
};

// "00" "01" ... "99": the writer's digits two at a time (a division by 100 per pair).
constexpr char kDigitPairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

// The decimal digits of x at `o`; returns the end.
char* WriteUnsigned(std::uint64_t x, char* o) {
  int digits = 1;
  for (std::uint64_t bound = 10; digits < 20 && x >= bound; bound *= 10) ++digits;
  char* const stop = o + digits;
  char* d = stop;
  while (x >= 100) {
    d -= 2;
    std::memcpy(d, kDigitPairs + 2 * (x % 100), 2);
    x /= 100;
  }
  if (x >= 10) {
    std::memcpy(d - 2, kDigitPairs + 2 * x, 2);
  } else {
    d[-1] = static_cast<char>('0' + x);
  }
  return stop;
}

// std::to_chars's fixed text for v with kDecimals digits, trailing zeros trimmed, from an
// integer. |v| * 10^kDecimals rounds to p with an error |e| <= ulp(p) / 2 <= |p| * 2^-53,
// so when the fraction of |p| is further than |p| * 2^-52 from one half, the nearest
// integer to p is the one to_chars rounds the exact value to; exact ties and those within
// the error go to to_chars (returns false), as do |p| >= 2^52 and non-finite values. One
// instance per precision, so that the divisions by powers of ten are by constants.
template <int kDecimals>
bool FormatFixedFastAt(double v, char** out) {
  static constexpr std::uint64_t kIntPowers[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000,
                                                 1000000000};
  constexpr double scale = static_cast<double>(kIntPowers[kDecimals]);
  char* o = *out;
  if (v == 0) {  // 0 and -0 (a third of a retargeted rig's channels): "0"
    *o++ = '0';
    *out = o;
    return true;
  }
  const double a = std::abs(v * scale);
  if (!(a < 0x1p52)) return false;  // NaN, infinities, |p| >= 2^52
  const std::uint64_t whole_scaled = static_cast<std::uint64_t>(a);  // floor, a >= 0
  const double frac = a - static_cast<double>(whole_scaled);         // exact
  if (std::abs(frac - 0.5) <= a * 0x1p-52) return false;
  const std::uint64_t m = whole_scaled + (frac > 0.5 ? 1 : 0);
  if (m == 0) {  // "-0" reads as 0 (a tiny negative value rounded away): write "0"
    *o++ = '0';
    *out = o;
    return true;
  }
  if (v < 0) *o++ = '-';
  o = WriteUnsigned(m / kIntPowers[kDecimals], o);
  std::uint64_t part = m % kIntPowers[kDecimals];
  if (part != 0) {
    *o++ = '.';
    char* d = o + kDecimals;
    for (int i = 0; i + 1 < kDecimals; i += 2) {  // zero-padded, then trimmed
      d -= 2;
      std::memcpy(d, kDigitPairs + 2 * (part % 100), 2);
      part /= 100;
    }
    if (kDecimals % 2 == 1) d[-1] = static_cast<char>('0' + part);
    o += kDecimals;
    while (o[-1] == '0') --o;  // stops at a nonzero digit: part != 0
  }
  *out = o;
  return true;
}

bool FormatFixedFast(double v, int decimals, char** out) {
  switch (decimals) {
    case 1: return FormatFixedFastAt<1>(v, out);
    case 2: return FormatFixedFastAt<2>(v, out);
    case 3: return FormatFixedFastAt<3>(v, out);
    case 4: return FormatFixedFastAt<4>(v, out);
    case 5: return FormatFixedFastAt<5>(v, out);
    case 6: return FormatFixedFastAt<6>(v, out);
    case 7: return FormatFixedFastAt<7>(v, out);
    case 8: return FormatFixedFastAt<8>(v, out);
    case 9: return FormatFixedFastAt<9>(v, out);
    default: return false;
  }
}

}  // namespace

char* FormatBvhNumber(double v, int decimals, char* out) {
  char* stop = out;
  if (FormatFixedFast(v, decimals, &stop)) return stop;
  if (decimals < 0) {
    stop = std::to_chars(out, out + kBvhNumberChars, v).ptr;
  } else {
    stop = std::to_chars(out, out + kBvhNumberChars, v, std::chars_format::fixed, decimals).ptr;
    if (decimals > 0) {
      while (stop[-1] == '0') --stop;
      if (stop[-1] == '.') --stop;
    }
  }
  // "-0" (a tiny negative value rounded away, or -0.0 itself) reads as 0: write "0".
  if (stop - out == 2 && out[0] == '-' && out[1] == '0') {
    out[0] = '0';
    stop = out + 1;
  }
  return stop;
}

namespace {

// Output buffer that flushes to a FILE* or accumulates into a string.
class Writer {
 public:
  Writer(std::FILE* file, std::string* text) : file_(file), text_(text), buffer_(new char[kCapacity]) {}
  ~Writer() { Flush(); }

  void Append(std::string_view s) {
    if (used_ + s.size() > kCapacity) Flush();
    if (s.size() > kCapacity) {
      Put(s.data(), s.size());
      return;
    }
    std::memcpy(buffer_.get() + used_, s.data(), s.size());
    used_ += s.size();
  }
  // Formatted straight into the buffer: a number per channel value is the writer's hot loop.
  void Number(double v, int decimals) {
    if (used_ + kBvhNumberChars > kCapacity) Flush();
    used_ = static_cast<size_t>(FormatBvhNumber(v, decimals, buffer_.get() + used_) - buffer_.get());
  }
  void Flush() {
    if (used_ == 0) return;
    Put(buffer_.get(), used_);
    used_ = 0;
  }
  bool failed() const { return failed_; }

 private:
  static constexpr size_t kCapacity = (1u << 16) + kBvhNumberChars;
  void Put(const char* data, size_t size) {
    if (file_) {
      if (std::fwrite(data, 1, size, file_) != size) failed_ = true;
    } else {
      text_->append(data, size);
    }
  }
  std::FILE* file_;
  std::string* text_;
  std::unique_ptr<char[]> buffer_;
  size_t used_ = 0;
  bool failed_ = false;
};

void WriteIndent(Writer* w, size_t depth) {
  static const std::string tabs(64, '\t');
  while (depth > tabs.size()) {
    w->Append(tabs);
    depth -= tabs.size();
  }
  w->Append(std::string_view(tabs.data(), depth));
}

// `row(f)` gives frame f's bvh.num_columns values.
void WriteBvhTo(const RawBvh& bvh, std::int64_t num_frames, const std::function<const double*(std::int64_t)>& row,
                const BvhWriteOptions& options, Writer* w) {
  const int d = options.decimals;
  w->Append("HIERARCHY\n");
  std::vector<int> open;  // joints whose '{' is written and '}' is not
  auto close_top = [&]() {
    const BvhJoint& joint = bvh.joints[open.back()];
    for (const Vec3& site : joint.end_sites) {
      WriteIndent(w, open.size());
      w->Append("End Site\n");
      WriteIndent(w, open.size());
      w->Append("{\n");
      WriteIndent(w, open.size() + 1);
      w->Append("OFFSET ");
      for (int k = 0; k < 3; ++k) {
        if (k) w->Append(" ");
        w->Number(site[k], d);
      }
      w->Append("\n");
      WriteIndent(w, open.size());
      w->Append("}\n");
    }
    open.pop_back();
    WriteIndent(w, open.size());
    w->Append("}\n");
  };
  for (int i = 0; i < bvh.num_joints(); ++i) {
    const BvhJoint& joint = bvh.joints[i];
    while (!open.empty() && open.back() != joint.parent) close_top();
    WriteIndent(w, open.size());
    w->Append(joint.parent == kNoParent ? "ROOT " : "JOINT ");
    w->Append(joint.name);
    w->Append("\n");
    WriteIndent(w, open.size());
    w->Append("{\n");
    open.push_back(i);
    WriteIndent(w, open.size());
    w->Append("OFFSET ");
    for (int k = 0; k < 3; ++k) {
      if (k) w->Append(" ");
      w->Number(joint.offset[k], d);
    }
    w->Append("\n");
    WriteIndent(w, open.size());
    w->Append("CHANNELS ");
    w->Append(std::to_string(joint.channels.size()));
    for (BvhChannel c : joint.channels) {
      w->Append(" ");
      w->Append(ChannelName(c));
    }
    w->Append("\n");
  }
  while (!open.empty()) close_top();
  w->Append("MOTION\nFrames: ");
  w->Append(std::to_string(num_frames));
  w->Append("\nFrame Time: ");
  w->Number(bvh.frame_time_s, -1);
  w->Append("\n");
  for (std::int64_t f = 0; f < num_frames; ++f) {
    const double* values = row(f);
    bool first = true;
    // Columns in joint order (the order this writer declares CHANNELS in).
    for (const BvhJoint& joint : bvh.joints) {
      for (size_t k = 0; k < joint.channels.size(); ++k) {
        if (!first) w->Append(" ");
        first = false;
        w->Number(values[joint.first_column + static_cast<int>(k)], d);
      }
    }
    w->Append("\n");
  }
}

}  // namespace

const char* ChannelName(BvhChannel channel) { return kChannelNames[static_cast<size_t>(channel)]; }

const char* PositionModeName(PositionMode mode) {
  switch (mode) {
    case PositionMode::kAuto: return "auto";
    case PositionMode::kReplace: return "replace";
    case PositionMode::kAdd: return "add";
  }
  return "?";
}

std::string PrintableForMessage(std::string_view text, size_t max_bytes) {
  std::string out;
  const size_t n = std::min(text.size(), max_bytes);
  for (size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += fmt::format("\\x{:02x}", c);
    }
  }
  if (text.size() > max_bytes) out += "...";
  return out;
}

bool ParseBvhNumber(std::string_view text, double* value) {
  if (text.empty()) return false;
  const char* next = nullptr;
  return ParseNumberAt(text.data(), text.data() + text.size(), value, &next) && next == text.data() + text.size();
}

Status ParseBvh(std::string_view text, const std::string& file_name, const BvhReadOptions& options, RawBvh* out) {
  Parser parser(text, file_name, options, out);
  return parser.Run();
}

namespace {

// Summaries (max_stored_frames > 0) read the file in chunks: memory stays at the header
// plus one chunk plus the sample, whatever the file's size, and every line is still
// validated exactly as a whole read would.
Status ReadBvhChunked(const std::string& path, const BvhReadOptions& options, RawBvh* out) {
  constexpr size_t kChunk = 1 << 20;
  InputStream in;
  if (Status s = in.Open(path); !s) return s;
  std::string text;
  // The header: grow the prefix until it parses with its last token (Frame Time) complete.
  size_t header_end = 0;
  int first_line = 0;
  size_t line_start = 0;
  Lexer::Token frames_token;
  std::string last_error;
  double max_static_reach = 0.0;
  for (size_t want = 64 << 10;; want *= 2) {
    if (Status s = in.ReadMore(want - std::min(want, text.size()), &text); !s) return s;
    Parser parser(text, path, options, out);
    Status header = parser.RunHeader();
    const bool complete = parser.lexer().position() < parser.lexer().end();
    if (header && (complete || in.at_eof())) {
      header_end = static_cast<size_t>(parser.lexer().position() - text.data());
      first_line = parser.lexer().line();
      line_start = static_cast<size_t>(parser.lexer().line_start() - text.data());
      frames_token = parser.frames_token();
      max_static_reach = parser.max_static_reach();
      break;
    }
    // A fault the cut made moves when the prefix grows; one that stays is the file's.
    if (!header && header.message() == last_error) return header;
    if (in.at_eof()) return header;
    last_error = header.message();
  }
  FrameScanner scanner(path, options, first_line, static_cast<std::int64_t>(in.size() - header_end), frames_token,
                       max_static_reach, out);
  if (Status s = scanner.Start(); !s) return s;
  // The frame section, chunk by chunk; a partial last line is carried to the next chunk.
  // The carry starts at the header's last line so columns on it count as in a whole read.
  std::string carry = text.substr(line_start);
  size_t scan_from = header_end - line_start;
  text.clear();
  text.shrink_to_fit();
  for (;;) {
    if (Status s = in.ReadMore(kChunk, &carry); !s) return s;
    const bool eof = in.at_eof();
    const size_t cut = eof ? carry.size() : carry.rfind('\n');
    if (cut == std::string::npos || cut < scan_from) continue;  // no line end yet: read on
    const size_t stop = eof ? cut : cut + 1;
    if (Status s = scanner.Scan(carry.data() + scan_from, carry.data() + stop, carry.data(), eof); !s) return s;
    if (eof) break;
    carry.erase(0, stop);
    scan_from = 0;
  }
  scanner.Finish();
  return Status::Ok();
}

}  // namespace

Status ReadBvhFile(const std::string& path, const BvhReadOptions& options, RawBvh* out) {
  if (options.max_stored_frames > 0) {
    Status s = ReadBvhChunked(path, options, out);
    if (s) ResolvePositionMode(options, out);
    return s;
  }
  FileBytes bytes;
  if (Status s = ReadFileBytes(path, &bytes); !s) return s;
  return ParseBvh(bytes.view(), path, options, out);
}

Status WriteBvh(const RawBvh& bvh, const BvhWriteOptions& options, std::FILE* out) {
  Writer w(out, nullptr);
  WriteBvhTo(bvh, bvh.num_frames, [&](std::int64_t f) { return bvh.Row(f); }, options, &w);
  w.Flush();
  if (w.failed() || std::ferror(out)) return Status::Error("write failed");
  return Status::Ok();
}

Status WriteBvhRows(const RawBvh& header, std::int64_t num_frames, const BvhRowFunction& row,
                    const BvhWriteOptions& options, std::FILE* out) {
  std::vector<double> values(static_cast<size_t>(std::max(0, header.num_columns)));
  Writer w(out, nullptr);
  WriteBvhTo(header, num_frames, [&](std::int64_t f) {
    row(f, values.data());
    return values.data();
  }, options, &w);
  w.Flush();
  if (w.failed() || std::ferror(out)) return Status::Error("write failed");
  return Status::Ok();
}

std::string WriteBvhToString(const RawBvh& bvh, const BvhWriteOptions& options) {
  std::string text;
  {
    Writer w(nullptr, &text);
    WriteBvhTo(bvh, bvh.num_frames, [&](std::int64_t f) { return bvh.Row(f); }, options, &w);
  }
  return text;
}

Skeleton BvhSkeleton(const RawBvh& bvh) {
  Skeleton skeleton;
  for (const BvhJoint& joint : bvh.joints) {
    Transform rest;
    rest.translation = joint.offset;
    const int index = skeleton.Add(joint.name, joint.parent, rest);
    skeleton.end_sites[index] = joint.end_sites;
  }
  return skeleton;
}

Quat BvhJointRotation(const BvhJoint& joint, const double* row) {
  // q * (the channel's axis rotation) with the product's zero terms left out: the same
  // sums as Eigen's quaternion product (its SSE2 and its scalar form) without the terms
  // that are exactly 0, so the result is the same double; the first factor is taken as it
  // is (Identity * r == r). bvh_parse_test checks it against the generic product.
  Quat q = Quat::Identity();
  bool first = true;
  const double* values = row + joint.first_column;
  for (size_t k = 0; k < joint.channels.size(); ++k) {
    const BvhChannel c = joint.channels[k];
    if (!IsRotation(c)) continue;
    const double half = DegToRad(values[k]) * 0.5;
    // sin(+-0) = +-0 and cos(+-0) = 1 exactly: a zero channel (a sixth of real files') skips libm.
    const double s = half == 0.0 ? half : std::sin(half), h = half == 0.0 ? 1.0 : std::cos(half);
    const int axis = ChannelAxis(c);
    if (first) {
      q = Quat(h, axis == 0 ? s : 0.0, axis == 1 ? s : 0.0, axis == 2 ? s : 0.0);
      first = false;
      continue;
    }
    const double x = q.x(), y = q.y(), z = q.z(), w = q.w();
    if (axis == 0) {
      q = Quat(w * h - x * s, w * s + x * h, y * h + z * s, z * h - y * s);
    } else if (axis == 1) {
      q = Quat(w * h - y * s, x * h - z * s, w * s + y * h, z * h + x * s);
    } else {
      q = Quat(w * h - z * s, y * s + x * h, y * h - x * s, w * s + z * h);
    }
  }
  return q.normalized();
}

void BvhFrameLocal(const RawBvh& bvh, std::int64_t frame, std::vector<Transform>* parent_from_joint) {
  const int n = bvh.num_joints();
  parent_from_joint->resize(static_cast<size_t>(n));
  const double* row = bvh.num_frames > 0 ? bvh.Row(frame) : nullptr;
  for (int i = 0; i < n; ++i) {
    const BvhJoint& joint = bvh.joints[i];
    Transform& t = (*parent_from_joint)[i];
    t.translation = joint.offset;
    t.rotation = Quat::Identity();
    if (!row) continue;
    const bool replace = joint.parent == kNoParent || bvh.position_mode == PositionMode::kReplace;
    for (size_t k = 0; k < joint.channels.size(); ++k) {
      const BvhChannel c = joint.channels[k];
      if (!IsPosition(c)) continue;
      const int axis = ChannelAxis(c);
      const double v = row[joint.first_column + static_cast<int>(k)];
      t.translation[axis] = replace ? v : joint.offset[axis] + v;
    }
    t.rotation = BvhJointRotation(joint, row);
  }
}

void BvhFrameWorld(const RawBvh& bvh, std::int64_t frame, std::vector<Transform>* world_from_joint) {
  // In place, without a vector of local transforms per call (the measure and the feet call
  // this per frame): parents come first, so joint i's local is replaced by its world
  // after its parent's world is known.
  BvhFrameLocal(bvh, frame, world_from_joint);
  std::vector<Transform>& t = *world_from_joint;
  for (size_t i = 0; i < t.size(); ++i) {
    const int p = bvh.joints[i].parent;
    if (p != kNoParent) t[i] = t[static_cast<size_t>(p)] * t[i];
  }
}

std::string UpAxisGuess::Name() const {
  std::string s = sign > 0 ? "+" : "-";
  s += static_cast<char>('X' + axis);
  return s;
}

UpAxisGuess GuessBvhUpAxis(const RawBvh& bvh) {
  UpAxisGuess guess;
  std::vector<Transform> world;
  BvhFrameWorld(bvh, 0, &world);  // frame 0, or the zero pose when there are no frames
  auto lower = [](std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  int head = -1;
  Vec3 feet = Vec3::Zero();
  int num_feet = 0;
  for (int i = 0; i < bvh.num_joints(); ++i) {
    const std::string name = lower(bvh.joints[i].name);
    if (head < 0 && name.find("head") != std::string::npos) head = i;
    if (name.find("foot") != std::string::npos || name.find("ankle") != std::string::npos ||
        name.find("toe") != std::string::npos) {
      feet += world[i].translation;
      ++num_feet;
    }
  }
  const char* what = bvh.num_frames > 0 ? "frame 0" : "the zero pose";
  if (head >= 0 && num_feet > 0) {
    const Vec3 up = world[head].translation - feet / num_feet;
    Eigen::Index axis;
    up.cwiseAbs().maxCoeff(&axis);
    guess.axis = static_cast<int>(axis);
    guess.sign = up[axis] >= 0 ? 1 : -1;
    guess.reason = fmt::format("head above feet in {}", what);
    return guess;
  }
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Transform& t : world) {
    lo = lo.cwiseMin(t.translation);
    hi = hi.cwiseMax(t.translation);
  }
  if (world.empty()) {
    guess.reason = "no joints; BVH default";
    return guess;
  }
  Eigen::Index axis;
  (hi - lo).maxCoeff(&axis);
  guess.axis = static_cast<int>(axis);
  guess.sign = 1;
  guess.reason = fmt::format("largest extent in {} (no head/foot names)", what);
  return guess;
}

}  // namespace bvhfit
