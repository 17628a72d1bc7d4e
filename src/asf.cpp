#include "src/asf.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <set>

#include <fast_float/fast_float.h>
#include <fmt/format.h>

#include "src/io.h"

namespace bvhfit {
namespace {

struct Token {
  std::string_view text;
  int column = 0;  // 1-based
};

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}
std::string Upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// Splits one line into tokens. The Acclaim spec treats commas and parentheses as white
// space and '#' as the start of a comment.
std::vector<Token> Tokenize(std::string_view line) {
  std::vector<Token> tokens;
  std::size_t i = 0;
  auto is_space = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == ',' || c == '(' || c == ')' || c == '\f' || c == '\v';
  };
  while (i < line.size()) {
    if (line[i] == '#') break;
    if (is_space(line[i])) {
      ++i;
      continue;
    }
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i]) && line[i] != '#') ++i;
    tokens.push_back(Token{line.substr(start, i - start), static_cast<int>(start) + 1});
  }
  return tokens;
}

// Iterates lines with 1-based numbers; handles LF and CRLF.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    *line = text_.substr(pos_, stop - pos_);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++number_;
    return true;
  }
  int number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  int number_ = 0;
};

bool ParseDouble(std::string_view s, bool allow_inf, double* v) {
  if (allow_inf) {
    const std::string l = Lower(s);
    if (l == "inf" || l == "+inf") {
      *v = std::numeric_limits<double>::infinity();
      return true;
    }
    if (l == "-inf") {
      *v = -std::numeric_limits<double>::infinity();
      return true;
    }
  }
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (first != last && *first == '+') ++first;
  double value = 0.0;
  const auto result = fast_float::from_chars(first, last, value);
  if (result.ec != std::errc() || result.ptr != last || !std::isfinite(value)) return false;
  *v = value;
  return true;
}

bool ParseInt(std::string_view s, std::int64_t* v) {
  if (s.empty() || s.size() > 18) return false;
  std::int64_t value = 0;
  std::size_t i = 0;
  bool negative = false;
  if (s[0] == '-' || s[0] == '+') {
    negative = s[0] == '-';
    i = 1;
    if (s.size() == 1) return false;
  }
  for (; i < s.size(); ++i) {
    if (!std::isdigit(static_cast<unsigned char>(s[i]))) return false;
    value = value * 10 + (s[i] - '0');
  }
  *v = negative ? -value : value;
  return true;
}

bool ParseDof(std::string_view s, AsfDof* dof) {
  static const std::map<std::string, AsfDof> kDofs = {
      {"tx", AsfDof::kTx}, {"ty", AsfDof::kTy}, {"tz", AsfDof::kTz}, {"rx", AsfDof::kRx},
      {"ry", AsfDof::kRy}, {"rz", AsfDof::kRz}, {"l", AsfDof::kL},
  };
  const auto it = kDofs.find(Lower(s));
  if (it == kDofs.end()) return false;
  *dof = it->second;
  return true;
}

bool IsRotationDof(AsfDof d) { return d == AsfDof::kRx || d == AsfDof::kRy || d == AsfDof::kRz; }
bool IsTranslationDof(AsfDof d) { return d == AsfDof::kTx || d == AsfDof::kTy || d == AsfDof::kTz; }
int DofAxis(AsfDof d) { return static_cast<int>(d) % 3; }

bool IsAxisOrder(const std::string& upper) {
  if (upper.size() != 3) return false;
  std::string sorted = upper;
  std::sort(sorted.begin(), sorted.end());
  return sorted == "XYZ";
}

Quat AxisRotation(int axis, double radians) {
  return axis == 0 ? RotX(radians) : axis == 1 ? RotY(radians) : RotZ(radians);
}

// ASF bone fields as read, before the hierarchy orders them and angle units apply.
struct RawBone {
  AsfBone bone;
  bool has_name = false, has_direction = false, has_length = false;
  int name_line = 0;
  Vec3 axis_raw = Vec3::Zero();                  // file angle units
  std::vector<std::array<double, 2>> limits_raw; // file units
  int limits_line = 0;
};

struct HierarchyLine {
  std::string parent;
  std::vector<Token> children;  // text views into the ASF text
  std::vector<std::string> child_names;
  int line = 0;
  int column = 0;
};

Status Located(const std::string& file, int line, int column, const std::string& what) {
  return Status::AtLocation(file, line, column, what);
}

}  // namespace

const char* AsfDofName(AsfDof dof) {
  switch (dof) {
    case AsfDof::kTx: return "tx";
    case AsfDof::kTy: return "ty";
    case AsfDof::kTz: return "tz";
    case AsfDof::kRx: return "rx";
    case AsfDof::kRy: return "ry";
    case AsfDof::kRz: return "rz";
    case AsfDof::kL: return "l";
  }
  return "?";
}

int AsfSkeleton::Find(const std::string& bone_name) const {
  const std::string l = Lower(bone_name);
  for (std::size_t i = 0; i < bones.size(); ++i)
    if (Lower(bones[i].name) == l) return static_cast<int>(i);
  return -1;
}

Mat3 AsfAxisRotation(const Vec3& angles_rad, const std::string& order) {
  // Fixed axes, first letter first: the later rotations multiply on the left.
  Quat r = Quat::Identity();
  for (char c : order) {
    const int axis = std::toupper(static_cast<unsigned char>(c)) - 'X';
    if (axis < 0 || axis > 2) continue;
    r = AxisRotation(axis, angles_rad[axis]) * r;
  }
  return r.toRotationMatrix();
}

Status ParseAsf(std::string_view text, const std::string& file_name, AsfSkeleton* out) {
  *out = AsfSkeleton{};
  out->file_name = file_name;
  enum class Section { kNone, kUnits, kDocumentation, kRoot, kBonedata, kHierarchy };
  Section section = Section::kNone;
  bool in_bone = false, in_tree = false, tree_done = false;
  bool saw_root = false, saw_bonedata = false, saw_hierarchy = false;
  std::vector<RawBone> raw;
  std::vector<HierarchyLine> tree;
  Vec3 root_orientation_raw = Vec3::Zero();
  bool continuing_limits = false;
  int bone_begin_line = 0;

  LineReader lines(text);
  std::string_view line;
  auto err = [&](int column, const std::string& what) {
    return Located(file_name, lines.number(), column, what);
  };
  auto read_numbers = [&](const std::vector<Token>& t, std::size_t first, std::size_t count, bool allow_inf,
                          double* values) -> Status {
    if (t.size() < first + count) {
      const int col = t.empty() ? 1 : t.back().column + static_cast<int>(t.back().text.size());
      return err(col, fmt::format("expected {} numbers after '{}'", count, t[0].text));
    }
    if (t.size() > first + count) {
      return err(t[first + count].column, fmt::format("expected end of line after {} numbers, found '{}'", count,
                                                      t[first + count].text));
    }
    for (std::size_t i = 0; i < count; ++i) {
      if (!ParseDouble(t[first + i].text, allow_inf, &values[i])) {
        return err(t[first + i].column, fmt::format("expected a number, found '{}'", t[first + i].text));
      }
    }
    return Status::Ok();
  };

  while (lines.Next(&line)) {
    const std::vector<Token> t = Tokenize(line);
    if (t.empty()) continue;
    const std::string key = Lower(t[0].text);
    if (key[0] == ':') {
      if (in_bone) return err(t[0].column, fmt::format("expected 'end' of the bone begun on line {}", bone_begin_line));
      if (in_tree) return err(t[0].column, "expected 'end' of :hierarchy");
      continuing_limits = false;
      if (key == ":version") {
        out->version = t.size() > 1 ? std::string(t[1].text) : "";
        section = Section::kNone;
      } else if (key == ":name") {
        out->name = t.size() > 1 ? std::string(t[1].text) : "";
        section = Section::kNone;
      } else if (key == ":units") {
        section = Section::kUnits;
      } else if (key == ":documentation") {
        section = Section::kDocumentation;
      } else if (key == ":root") {
        section = Section::kRoot;
        saw_root = true;
      } else if (key == ":bonedata") {
        section = Section::kBonedata;
        saw_bonedata = true;
      } else if (key == ":hierarchy") {
        if (saw_hierarchy) return err(t[0].column, "expected one :hierarchy section, found a second");
        section = Section::kHierarchy;
        saw_hierarchy = true;
      } else {
        return err(t[0].column, fmt::format("expected a section keyword (:version, :name, :units, :documentation, "
                                            ":root, :bonedata, :hierarchy), found '{}'",
                                            t[0].text));
      }
      if (section != Section::kNone && section != Section::kDocumentation && t.size() > 1) {
        return err(t[1].column, fmt::format("expected end of line after {}, found '{}'", t[0].text, t[1].text));
      }
      continue;
    }

    switch (section) {
      case Section::kNone:
        return err(t[0].column, fmt::format("expected a section keyword such as :root, found '{}'", t[0].text));
      case Section::kDocumentation: {
        // Free text up to the next keyword; keep it with its original spacing.
        std::string_view doc = line;
        while (!doc.empty() && (doc.front() == ' ' || doc.front() == '\t')) doc.remove_prefix(1);
        if (!out->documentation.empty()) out->documentation += '\n';
        out->documentation += std::string(doc);
        break;
      }
      case Section::kUnits: {
        if (t.size() != 2) return err(t[0].column, "expected 'mass|length|angle VALUE'");
        if (key == "mass" || key == "length") {
          double v = 0;
          if (!ParseDouble(t[1].text, false, &v) || !(v > 0)) {
            return err(t[1].column, fmt::format("expected a positive number, found '{}'", t[1].text));
          }
          (key == "mass" ? out->mass_unit : out->length_unit) = v;
        } else if (key == "angle") {
          const std::string v = Lower(t[1].text);
          if (v != "deg" && v != "rad") return err(t[1].column, fmt::format("expected deg or rad, found '{}'", t[1].text));
          out->angles_in_degrees = v == "deg";
        } else {
          return err(t[0].column, fmt::format("expected mass, length or angle, found '{}'", t[0].text));
        }
        break;
      }
      case Section::kRoot: {
        if (key == "order") {
          out->root_order.clear();
          std::set<AsfDof> seen;
          for (std::size_t i = 1; i < t.size(); ++i) {
            AsfDof d;
            if (!ParseDof(t[i].text, &d) || d == AsfDof::kL) {
              return err(t[i].column, fmt::format("expected TX, TY, TZ, RX, RY or RZ, found '{}'", t[i].text));
            }
            if (!seen.insert(d).second) return err(t[i].column, fmt::format("'{}' is listed twice", t[i].text));
            out->root_order.push_back(d);
          }
        } else if (key == "axis") {
          if (t.size() != 2 || !IsAxisOrder(Upper(t[1].text))) {
            return err(t.size() > 1 ? t[1].column : t[0].column, "expected an axis order such as XYZ");
          }
          out->root_axis = Upper(t[1].text);
        } else if (key == "position" || key == "orientation") {
          double v[3];
          Status s = read_numbers(t, 1, 3, false, v);
          if (!s.ok()) return s;
          (key == "position" ? out->root_position : root_orientation_raw) = Vec3(v[0], v[1], v[2]);
        } else {
          return err(t[0].column, fmt::format("expected order, axis, position or orientation, found '{}'", t[0].text));
        }
        break;
      }
      case Section::kBonedata: {
        if (!in_bone) {
          if (key != "begin" || t.size() != 1) return err(t[0].column, fmt::format("expected 'begin', found '{}'", t[0].text));
          in_bone = true;
          bone_begin_line = lines.number();
          raw.emplace_back();
          raw.back().bone.line = lines.number();
          continuing_limits = false;
          break;
        }
        RawBone& b = raw.back();
        double first_number = 0;
        if (continuing_limits && ParseDouble(t[0].text, true, &first_number)) {
          double v[2];
          Status s = read_numbers(t, 0, 2, true, v);
          if (!s.ok()) return s;
          b.limits_raw.push_back({v[0], v[1]});
          break;
        }
        continuing_limits = false;
        if (key == "end") {
          if (t.size() != 1) return err(t[1].column, "expected end of line after 'end'");
          in_bone = false;
          if (!b.has_name) return err(t[0].column, fmt::format("expected a 'name' in the bone begun on line {}", b.bone.line));
          if (!b.has_direction) {
            return err(t[0].column, fmt::format("expected a 'direction' for bone '{}'", b.bone.name));
          }
          if (!b.has_length) return err(t[0].column, fmt::format("expected a 'length' for bone '{}'", b.bone.name));
          if (!b.limits_raw.empty() && b.limits_raw.size() != b.bone.dofs.size()) {
            return Located(file_name, b.limits_line, 1,
                           fmt::format("expected {} limits (one per dof) for bone '{}', found {}", b.bone.dofs.size(),
                                       b.bone.name, b.limits_raw.size()));
          }
        } else if (key == "id") {
          std::int64_t id = 0;
          if (t.size() != 2 || !ParseInt(t[1].text, &id)) return err(t[0].column, "expected 'id INTEGER'");
          b.bone.id = static_cast<int>(id);
        } else if (key == "name") {
          if (t.size() != 2) return err(t[0].column, "expected 'name NAME' (one word)");
          const std::string n(t[1].text);
          if (Lower(n) == "root") return err(t[1].column, "expected a bone name other than 'root'");
          for (const RawBone& other : raw) {
            if (&other != &b && other.has_name && Lower(other.bone.name) == Lower(n)) {
              return err(t[1].column, fmt::format("bone name '{}' was already used on line {}", n, other.name_line));
            }
          }
          b.bone.name = n;
          b.has_name = true;
          b.name_line = lines.number();
        } else if (key == "direction") {
          double v[3];
          Status s = read_numbers(t, 1, 3, false, v);
          if (!s.ok()) return s;
          b.bone.direction = Vec3(v[0], v[1], v[2]);
          b.has_direction = true;
        } else if (key == "length") {
          double v[1];
          Status s = read_numbers(t, 1, 1, false, v);
          if (!s.ok()) return s;
          if (v[0] < 0) return err(t[1].column, "expected a length >= 0");
          b.bone.length = v[0];
          b.has_length = true;
        } else if (key == "axis") {
          if (t.size() != 5) return err(t[0].column, "expected 'axis A1 A2 A3 ORDER' (e.g. axis 0 0 -20 XYZ)");
          double v[3];
          for (int i = 0; i < 3; ++i) {
            if (!ParseDouble(t[1 + i].text, false, &v[i])) {
              return err(t[1 + i].column, fmt::format("expected a number, found '{}'", t[1 + i].text));
            }
          }
          const std::string order = Upper(t[4].text);
          if (!IsAxisOrder(order)) return err(t[4].column, fmt::format("expected an axis order such as XYZ, found '{}'", t[4].text));
          b.axis_raw = Vec3(v[0], v[1], v[2]);
          b.bone.axis_order = order;
        } else if (key == "dof") {
          b.bone.dofs.clear();
          std::set<AsfDof> seen;
          for (std::size_t i = 1; i < t.size(); ++i) {
            AsfDof d;
            if (!ParseDof(t[i].text, &d)) {
              return err(t[i].column, fmt::format("expected tx, ty, tz, rx, ry, rz or l, found '{}'", t[i].text));
            }
            if (d == AsfDof::kL) {
              return err(t[i].column, "dof 'l' (bone stretch) is not supported: it has no BVH equivalent");
            }
            if (!seen.insert(d).second) return err(t[i].column, fmt::format("dof '{}' is listed twice", t[i].text));
            b.bone.dofs.push_back(d);
          }
        } else if (key == "limits") {
          b.limits_raw.clear();
          b.limits_line = lines.number();
          std::vector<Token> rest(t.begin() + 1, t.end());
          if (!rest.empty()) {
            std::vector<Token> pair = {t[0]};
            pair.insert(pair.end(), rest.begin(), rest.end());
            double v[2];
            Status s = read_numbers(pair, 1, 2, true, v);
            if (!s.ok()) return s;
            b.limits_raw.push_back({v[0], v[1]});
          }
          continuing_limits = true;
        } else if (key == "bodymass" || key == "cofmass") {
          // Dynamics data with no bearing on motion; checked for shape only.
          double v[1];
          Status s = read_numbers(t, 1, 1, false, v);
          if (!s.ok()) return s;
        } else {
          return err(t[0].column, fmt::format("expected a bone field (id, name, direction, length, axis, dof, limits, "
                                              "end), found '{}'",
                                              t[0].text));
        }
        break;
      }
      case Section::kHierarchy: {
        if (!in_tree) {
          if (tree_done) return err(t[0].column, fmt::format("expected a section keyword after :hierarchy's end, found '{}'", t[0].text));
          if (key != "begin" || t.size() != 1) return err(t[0].column, fmt::format("expected 'begin', found '{}'", t[0].text));
          in_tree = true;
          break;
        }
        if (key == "end" && t.size() == 1) {
          in_tree = false;
          tree_done = true;
          break;
        }
        if (t.size() < 2) return err(t[0].column, fmt::format("expected 'PARENT CHILD...', found only '{}'", t[0].text));
        HierarchyLine h;
        h.parent = std::string(t[0].text);
        h.line = lines.number();
        h.column = t[0].column;
        h.children.assign(t.begin() + 1, t.end());
        for (const Token& c : h.children) h.child_names.emplace_back(c.text);
        tree.push_back(std::move(h));
        break;
      }
    }
  }
  const int end_line = lines.number();
  if (in_bone) return Located(file_name, end_line, 1, fmt::format("expected 'end' of the bone begun on line {}", bone_begin_line));
  if (in_tree) return Located(file_name, end_line, 1, "expected 'end' of :hierarchy");
  if (!saw_root) return Located(file_name, end_line, 1, "expected a :root section");
  if (!saw_bonedata) return Located(file_name, end_line, 1, "expected a :bonedata section");
  if (!saw_hierarchy) return Located(file_name, end_line, 1, "expected a :hierarchy section");

  const double angle_to_rad = out->angles_in_degrees ? kPi / 180.0 : 1.0;
  out->root_orientation_rad = root_orientation_raw * angle_to_rad;
  for (RawBone& b : raw) {
    const double n = b.bone.direction.norm();
    if (n < 1e-12) {
      if (b.bone.length > 0) {
        return Located(file_name, b.bone.line, 1,
                       fmt::format("bone '{}' has length {} but a zero direction", b.bone.name, b.bone.length));
      }
    } else {
      b.bone.direction /= n;
    }
    b.bone.axis_rad = b.axis_raw * angle_to_rad;
    b.bone.limits.clear();
    for (std::size_t i = 0; i < b.limits_raw.size(); ++i) {
      const double k = IsRotationDof(b.bone.dofs[i]) ? angle_to_rad : 1.0;
      b.bone.limits.push_back({b.limits_raw[i][0] * k, b.limits_raw[i][1] * k});
    }
  }

  // Order the bones depth-first from the root along :hierarchy (children in listed order).
  std::map<std::string, int> by_name;  // lower-case name -> raw index
  for (std::size_t i = 0; i < raw.size(); ++i) by_name[Lower(raw[i].bone.name)] = static_cast<int>(i);
  std::map<std::string, const HierarchyLine*> children_of;  // lower-case parent -> its line
  std::vector<int> parent_of(raw.size(), -2);               // -2: not placed, -1: root's child
  for (const HierarchyLine& h : tree) {
    const std::string p = Lower(h.parent);
    if (p != "root" && by_name.find(p) == by_name.end()) {
      return Located(file_name, h.line, h.column, fmt::format("expected a bone name or 'root', found '{}'", h.parent));
    }
    if (children_of.count(p)) {
      return Located(file_name, h.line, h.column,
                     fmt::format("'{}' already has its children on line {}", h.parent, children_of[p]->line));
    }
    children_of[p] = &h;
    for (const Token& c : h.children) {
      const auto it = by_name.find(Lower(c.text));
      if (it == by_name.end()) {
        return Located(file_name, h.line, c.column, fmt::format("expected a bone from :bonedata, found '{}'", c.text));
      }
      if (parent_of[it->second] != -2) {
        return Located(file_name, h.line, c.column, fmt::format("bone '{}' has a second parent", c.text));
      }
      parent_of[it->second] = p == "root" ? -1 : by_name[p];
    }
  }
  // Iterative depth-first walk (children pushed in reverse so they come out in order).
  std::vector<int> new_index(raw.size(), -1);
  std::vector<std::pair<int, int>> stack;  // (raw index, new parent index); raw index -1 = root
  stack.push_back({-1, kNoParent});
  std::set<std::string> expanded;
  while (!stack.empty()) {
    const auto [r, parent] = stack.back();
    stack.pop_back();
    std::string key = "root";
    int here = kNoParent;
    if (r >= 0) {
      here = static_cast<int>(out->bones.size());
      new_index[r] = here;
      AsfBone bone = raw[r].bone;
      bone.parent = parent;
      out->bones.push_back(std::move(bone));
      key = Lower(raw[r].bone.name);
    }
    if (!expanded.insert(key).second) continue;
    const auto it = children_of.find(key);
    if (it == children_of.end()) continue;
    const std::vector<std::string>& kids = it->second->child_names;
    for (auto k = kids.rbegin(); k != kids.rend(); ++k) {
      const int child = by_name[Lower(*k)];
      if (new_index[child] >= 0) continue;  // a cycle back to a placed bone
      stack.push_back({child, here});
    }
  }
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (new_index[i] < 0) {
      return Located(file_name, raw[i].bone.line, 1,
                     fmt::format("bone '{}' is not reachable from root in :hierarchy", raw[i].bone.name));
    }
  }
  return Status::Ok();
}

Status ReadAsfFile(const std::string& path, AsfSkeleton* out) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseAsf(text, path, out);
}

Status ParseAmc(std::string_view text, const std::string& file_name, const AsfSkeleton& skeleton, AmcMotion* out) {
  *out = AmcMotion{};
  out->file_name = file_name;
  const int num_segments = static_cast<int>(skeleton.bones.size()) + 1;  // 0 = root
  std::vector<int> first_column(num_segments, 0);
  std::vector<const std::vector<AsfDof>*> dofs(num_segments);
  dofs[0] = &skeleton.root_order;
  int columns = static_cast<int>(skeleton.root_order.size());
  for (std::size_t i = 0; i < skeleton.bones.size(); ++i) {
    first_column[i + 1] = columns;
    out->bone_first_column.push_back(columns);
    dofs[i + 1] = &skeleton.bones[i].dofs;
    columns += static_cast<int>(skeleton.bones[i].dofs.size());
  }
  out->num_columns = columns;
  std::map<std::string, int> segment_of;
  segment_of["root"] = 0;
  for (std::size_t i = 0; i < skeleton.bones.size(); ++i) segment_of[Lower(skeleton.bones[i].name)] = static_cast<int>(i) + 1;

  bool fully_specified = false;
  bool degrees = skeleton.angles_in_degrees;
  bool in_frames = false;
  std::int64_t frame_number = 0;
  int frame_line = 0;
  std::vector<int> seen_line(num_segments, 0);
  std::vector<double> row(columns, 0.0);

  LineReader lines(text);
  std::string_view line;
  auto finish_frame = [&]() -> Status {
    for (int s = 0; s < num_segments; ++s) {
      if (seen_line[s] || dofs[s]->empty()) continue;
      if (fully_specified) {
        return Located(file_name, frame_line, 1,
                       fmt::format("frame {} (:FULLY-SPECIFIED) has no line for '{}'", frame_number,
                                   s == 0 ? std::string("root") : skeleton.bones[s - 1].name));
      }
      // Otherwise the segment keeps its previous values (zero in the first frame).
    }
    out->values.insert(out->values.end(), row.begin(), row.end());
    ++out->num_frames;
    return Status::Ok();
  };

  while (lines.Next(&line)) {
    const std::vector<Token> t = Tokenize(line);
    if (t.empty()) continue;
    if (t[0].text[0] == ':') {
      if (in_frames) return Located(file_name, lines.number(), t[0].column, "expected a bone line or a frame number");
      const std::string k = Upper(t[0].text);
      if (k == ":FULLY-SPECIFIED") fully_specified = true;
      else if (k == ":DEGREES") degrees = true;
      else if (k == ":RADIANS") degrees = false;
      // Other header keywords carry nothing we use.
      continue;
    }
    std::int64_t number = 0;
    if (t.size() == 1 && ParseInt(t[0].text, &number)) {
      if (in_frames) {
        Status s = finish_frame();
        if (!s.ok()) return s;
        if (number != frame_number + 1) {
          return Located(file_name, lines.number(), t[0].column,
                         fmt::format("expected frame number {}, found {}", frame_number + 1, number));
        }
      } else {
        out->first_frame_number = number;
      }
      in_frames = true;
      frame_number = number;
      frame_line = lines.number();
      std::fill(seen_line.begin(), seen_line.end(), 0);
      continue;
    }
    if (!in_frames) {
      return Located(file_name, lines.number(), t[0].column,
                     fmt::format("expected a frame number before bone data, found '{}'", t[0].text));
    }
    const auto it = segment_of.find(Lower(t[0].text));
    if (it == segment_of.end()) {
      return Located(file_name, lines.number(), t[0].column,
                     fmt::format("expected a bone of {} or 'root', found '{}'", skeleton.file_name, t[0].text));
    }
    const int s = it->second;
    if (seen_line[s]) {
      return Located(file_name, lines.number(), t[0].column,
                     fmt::format("'{}' appears twice in frame {} (first on line {})", t[0].text, frame_number, seen_line[s]));
    }
    seen_line[s] = lines.number();
    const std::vector<AsfDof>& d = *dofs[s];
    if (t.size() != d.size() + 1) {
      // Too many: point at the first extra value; too few: just past the last one.
      const int col = t.size() > d.size() + 1 ? t[d.size() + 1].column
                                              : t.back().column + static_cast<int>(t.back().text.size());
      return Located(file_name, lines.number(), col,
                     fmt::format("expected {} values for '{}' (its dofs), found {}", d.size(), t[0].text, t.size() - 1));
    }
    for (std::size_t i = 0; i < d.size(); ++i) {
      double v = 0;
      if (!ParseDouble(t[i + 1].text, false, &v)) {
        return Located(file_name, lines.number(), t[i + 1].column,
                       fmt::format("expected a number, found '{}'", t[i + 1].text));
      }
      if (IsRotationDof(d[i]) && degrees) v = DegToRad(v);
      row[first_column[s] + i] = v;
    }
  }
  if (in_frames) {
    Status s = finish_frame();
    if (!s.ok()) return s;
  }
  if (out->num_frames == 0) return Located(file_name, lines.number(), 1, "expected at least one frame");
  return Status::Ok();
}

Status ReadAmcFile(const std::string& path, const AsfSkeleton& skeleton, AmcMotion* out) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseAmc(text, path, skeleton, out);
}

double CmuMetresPerAsfUnit(const AsfSkeleton& skeleton) { return 0.0254 / skeleton.length_unit; }

namespace {

// R = Rz(z) * Ry(y) * Rx(x): the two Euler solutions (degrees, as (z, y, x)).
std::array<Vec3, 2> EulerZyxDegCandidates(const Mat3& r) {
  const double sy = std::clamp(-r(2, 0), -1.0, 1.0);
  const double y = std::asin(sy);
  double z, x;
  if (std::abs(sy) > 1.0 - 1e-12) {
    // Gimbal lock: only z - x (sy = 1) or z + x (sy = -1) is defined; put it all in x.
    z = 0.0;
    x = sy > 0 ? std::atan2(r(0, 1), r(1, 1)) : std::atan2(-r(0, 1), r(1, 1));
  } else {
    z = std::atan2(r(1, 0), r(0, 0));
    x = std::atan2(r(2, 1), r(2, 2));
  }
  const Vec3 a(RadToDeg(z), RadToDeg(y), RadToDeg(x));
  const Vec3 b(a[0] + 180.0, 180.0 - a[1], a[2] + 180.0);
  return {a, b};
}

// Adds whole turns to each angle to bring it nearest `previous`.
Vec3 Unwrap(Vec3 angles, const Vec3& previous) {
  for (int k = 0; k < 3; ++k) angles[k] += 360.0 * std::round((previous[k] - angles[k]) / 360.0);
  return angles;
}

}  // namespace

Status AsfAmcToBvh(const AsfSkeleton& skeleton, const AmcMotion& motion, const AsfToBvhOptions& options,
                   RawBvh* out) {
  if (!(options.length_scale > 0) || !std::isfinite(options.length_scale)) {
    return Status::Error(fmt::format("length scale must be positive, got {}", options.length_scale));
  }
  if (!(options.frame_time_s > 0) || !std::isfinite(options.frame_time_s)) {
    return Status::Error(fmt::format("frame time must be positive, got {}", options.frame_time_s));
  }
  const int num_bones = static_cast<int>(skeleton.bones.size());
  if (static_cast<int>(motion.bone_first_column.size()) != num_bones) {
    return Status::Error(fmt::format("{}: motion was read for another skeleton ({} bones, {} has {})", motion.file_name,
                                     motion.bone_first_column.size(), skeleton.file_name, num_bones));
  }
  const double scale = options.length_scale * (options.cmu_metres ? CmuMetresPerAsfUnit(skeleton) : 1.0);
  *out = RawBvh{};
  out->frame_time_s = options.frame_time_s;
  out->position_mode = PositionMode::kAdd;  // bone translation dofs are deltas C * t
  out->position_mode_detected = false;

  auto has_translation = [](const std::vector<AsfDof>& d) {
    return std::any_of(d.begin(), d.end(), IsTranslationDof);
  };
  const std::vector<BvhChannel> kRot = {BvhChannel::kZrotation, BvhChannel::kYrotation, BvhChannel::kXrotation};
  const std::vector<BvhChannel> kPos = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
  std::vector<int> num_children(num_bones + 1, 0);
  for (const AsfBone& b : skeleton.bones) ++num_children[b.parent == kNoParent ? 0 : b.parent + 1];

  int column = 0;
  auto add_joint = [&](const std::string& name, int parent, const Vec3& offset, bool translates, int line) {
    BvhJoint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    if (translates) j.channels = kPos;
    j.channels.insert(j.channels.end(), kRot.begin(), kRot.end());
    j.first_column = column;
    j.line = line;
    column += static_cast<int>(j.channels.size());
    out->joints.push_back(std::move(j));
  };
  add_joint("root", kNoParent, skeleton.root_position * scale, has_translation(skeleton.root_order), 0);
  for (int i = 0; i < num_bones; ++i) {
    const AsfBone& b = skeleton.bones[i];
    const Vec3 offset = b.parent == kNoParent
                            ? Vec3::Zero()
                            : Vec3(skeleton.bones[b.parent].direction * skeleton.bones[b.parent].length * scale);
    add_joint(b.name, b.parent == kNoParent ? 0 : b.parent + 1, offset, has_translation(b.dofs), b.line);
    if (num_children[i + 1] == 0) out->joints.back().end_sites.push_back(b.direction * b.length * scale);
  }
  out->num_columns = column;
  out->num_frames = motion.num_frames;
  out->declared_frames = motion.num_frames;
  out->values.assign(static_cast<std::size_t>(motion.num_frames * column), 0.0);

  const Mat3 root_orientation = AsfAxisRotation(skeleton.root_orientation_rad, skeleton.root_axis);
  std::vector<Mat3> axis(num_bones);
  for (int i = 0; i < num_bones; ++i) axis[i] = AsfAxisRotation(skeleton.bones[i].axis_rad, skeleton.bones[i].axis_order);

  // Rotation about fixed axes in dof order, and the translation, from one segment's values.
  auto segment_motion = [](const std::vector<AsfDof>& dofs, const double* values, Mat3* rotation, Vec3* translation) {
    Quat r = Quat::Identity();
    *translation = Vec3::Zero();
    for (std::size_t k = 0; k < dofs.size(); ++k) {
      if (IsRotationDof(dofs[k])) r = AxisRotation(DofAxis(dofs[k]), values[k]) * r;
      else if (IsTranslationDof(dofs[k])) (*translation)[DofAxis(dofs[k])] = values[k];
    }
    *rotation = r.toRotationMatrix();
  };

  std::vector<Vec3> previous(num_bones + 1, Vec3::Zero());
  for (std::int64_t f = 0; f < motion.num_frames; ++f) {
    const double* in = motion.Row(f);
    double* row = out->Row(f);
    for (int s = 0; s <= num_bones; ++s) {
      const BvhJoint& joint = out->joints[s];
      Mat3 m;
      Vec3 t;
      Mat3 local;
      Vec3 position = Vec3::Zero();
      if (s == 0) {
        segment_motion(skeleton.root_order, in, &m, &t);
        local = root_orientation * m;
        position = (skeleton.root_position + root_orientation * t) * scale;
      } else {
        const AsfBone& b = skeleton.bones[s - 1];
        segment_motion(b.dofs, in + motion.bone_first_column[s - 1], &m, &t);
        local = axis[s - 1] * m * axis[s - 1].transpose();
        position = axis[s - 1] * t * scale;
      }
      int c = joint.first_column;
      if (joint.channels.size() == 6) {
        for (int k = 0; k < 3; ++k) row[c++] = position[k];
      }
      const std::array<Vec3, 2> candidates = EulerZyxDegCandidates(local);
      Vec3 best = candidates[0];
      if (f > 0) {
        const Vec3 a = Unwrap(candidates[0], previous[s]);
        const Vec3 b = Unwrap(candidates[1], previous[s]);
        best = (a - previous[s]).cwiseAbs().sum() <= (b - previous[s]).cwiseAbs().sum() ? a : b;
      }
      previous[s] = best;
      for (int k = 0; k < 3; ++k) row[c++] = best[k];
    }
  }
  return Status::Ok();
}

Status ReadAsfAmc(const std::string& asf_path, const std::string& amc_path, const AsfToBvhOptions& options,
                  RawBvh* out) {
  AsfSkeleton skeleton;
  Status s = ReadAsfFile(asf_path, &skeleton);
  if (!s.ok()) return s;
  AmcMotion motion;
  s = ReadAmcFile(amc_path, skeleton, &motion);
  if (!s.ok()) return s;
  return AsfAmcToBvh(skeleton, motion, options, out);
}

namespace {

std::string Extension(const std::string& path) {
  return Lower(std::filesystem::path(path).extension().string());
}

// The skeleton beside an .amc: <stem>.asf, else CMU's <subject>.asf for <subject>_<trial>.amc.
std::string FindAsfBeside(const std::string& amc_path) {
  namespace fs = std::filesystem;
  const fs::path p(amc_path);
  std::vector<fs::path> candidates;
  const std::string stem = p.stem().string();
  candidates.push_back(p.parent_path() / (stem + ".asf"));
  candidates.push_back(p.parent_path() / (stem + ".ASF"));
  const std::size_t underscore = stem.find('_');
  if (underscore != std::string::npos && underscore > 0) {
    candidates.push_back(p.parent_path() / (stem.substr(0, underscore) + ".asf"));
    candidates.push_back(p.parent_path() / (stem.substr(0, underscore) + ".ASF"));
  }
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c.string();
  }
  return "";
}

}  // namespace

bool IsAsfAmcPath(const std::string& path) {
  const std::string e = Extension(path);
  return e == ".amc" || e == ".asf";
}

Status ReadMotionSource(const std::vector<std::string>& paths, const std::string& asf_override, RawBvh* out) {
  return ReadMotionSource(paths, asf_override, MotionSourceOptions{}, out);
}

Status ReadMotionSource(const std::vector<std::string>& paths, const std::string& asf_override,
                        const MotionSourceOptions& options, RawBvh* out) {
  if (paths.empty() || paths.size() > 2) {
    return Status::Error(fmt::format("expected a motion source (FILE.bvh, or SKELETON.asf + MOTION.amc), got {} paths",
                                     paths.size()));
  }
  std::string asf = asf_override, amc;
  for (const std::string& p : paths) {
    const std::string e = Extension(p);
    if (e == ".amc") {
      if (!amc.empty()) return Status::Error(fmt::format("{}: a second .amc motion (first: {})", p, amc));
      amc = p;
    } else if (e == ".asf") {
      if (!asf.empty() && !asf_override.empty()) {
        return Status::Error(fmt::format("{}: skeleton given twice (--asf {})", p, asf_override));
      }
      if (!asf.empty()) return Status::Error(fmt::format("{}: a second .asf skeleton (first: {})", p, asf));
      asf = p;
    } else if (paths.size() == 1 && asf_override.empty()) {
      return ReadBvhFile(p, options.bvh, out);  // .bvh and anything else: the BVH reader's errors
    } else {
      return Status::Error(fmt::format("{}: expected an .asf or .amc file beside {}", p,
                                       paths.size() == 2 ? "another" : "--asf"));
    }
  }
  if (amc.empty()) {
    return Status::Error(fmt::format("{}: an .asf skeleton needs its .amc motion", asf));
  }
  if (asf.empty()) {
    asf = FindAsfBeside(amc);
    if (asf.empty()) {
      return Status::Error(fmt::format("{}: no skeleton found (give --asf SKELETON.asf, or put <stem>.asf beside it)", amc));
    }
  }
  return ReadAsfAmc(asf, amc, options.asf, out);
}

}  // namespace bvhfit
