#include "heuristics/mapping.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "src/io.h"

namespace bvhfit {
namespace {

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Position along the spine path of the roles "Spine" and (non-top) "Chest"; the top
// of the torso (UpperChest, else Chest) pairs with the other top directly.
struct Torso {
  int top = -1;
  std::vector<int> middles;  // ordered by spine position
};

Torso TorsoOf(const SkeletonRoles& roles) {
  Torso t;
  t.top = roles.Find("UpperChest");
  if (t.top < 0) t.top = roles.Find("Chest");
  for (const char* r : {"Spine", "Chest"}) {
    const int j = roles.Find(r);
    if (j >= 0 && j != t.top) t.middles.push_back(j);
  }
  std::sort(t.middles.begin(), t.middles.end(),
            [&](int a, int b) { return roles.spine_position[a] < roles.spine_position[b]; });
  return t;
}

// Unpaired joints strictly between joint `child` and its nearest paired ancestor,
// top-down, and that ancestor (-1 when there is none).
std::vector<int> UnpairedAbove(const Skeleton& skeleton, const std::vector<bool>& used, int child, int* ancestor) {
  std::vector<int> path;
  int a = skeleton.parents[child];
  while (a != kNoParent && !used[a]) {
    path.push_back(a);
    a = skeleton.parents[a];
  }
  *ancestor = a;
  std::reverse(path.begin(), path.end());
  return path;
}

// The path's joints grouped by position: a run of joints at one point (a zero-length
// helper above CMU's zero-length LHipJoint) is one cluster, whose place between the
// ancestor (0) and the child (1) is by rest length along the path, or by index when
// the path has no length.
struct PathCluster {
  double fraction;
  std::vector<int> joints;  // top-down
};
std::vector<PathCluster> PathClusters(const std::vector<Vec3>& world_position, int ancestor,
                                      const std::vector<int>& path, int child) {
  std::vector<double> step;  // length from the previous joint on the path
  double length = 0.0;
  int previous = ancestor;
  for (int j : path) {
    step.push_back((world_position[j] - world_position[previous]).norm());
    length += step.back();
    previous = j;
  }
  length += (world_position[child] - world_position[previous]).norm();
  std::vector<PathCluster> clusters;
  double along = 0.0;
  for (size_t i = 0; i < path.size(); ++i) {
    along += step[i];
    const bool same_point = i > 0 && step[i] <= 1e-6 * length;  // all one point when length is 0
    if (same_point) {
      clusters.back().joints.push_back(path[i]);
      continue;
    }
    const double fraction = length > 0.0 ? along / length : 0.0;
    clusters.push_back({fraction, {path[i]}});
  }
  return clusters;
}

}  // namespace

Status ParseMapOverrides(const std::string& text, const std::string& file_name, std::vector<MapOverride>* out) {
  out->clear();
  std::set<std::string> sources, targets;
  int line_number = 0;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    ++line_number;
    start = end + 1;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    if (Trim(line).empty()) {
      if (end == text.size()) break;
      continue;
    }
    const size_t eq = line.find('=');
    if (eq == std::string::npos) {
      return Status::AtLocation(file_name, line_number, 1,
                                "expected 'source_name = target_name' (no '=' on this line)");
    }
    MapOverride o;
    o.source_name = Trim(line.substr(0, eq));
    o.target_name = Trim(line.substr(eq + 1));
    o.line_number = line_number;
    o.file_name = file_name;
    if (o.source_name.empty()) {
      return Status::AtLocation(file_name, line_number, 1, "expected a source joint name before '='");
    }
    if (o.target_name.empty()) {
      return Status::AtLocation(file_name, line_number, static_cast<int>(eq) + 2,
                                "expected a target node name after '='");
    }
    if (o.target_name.find('=') != std::string::npos) {
      return Status::AtLocation(file_name, line_number, static_cast<int>(eq) + 2,
                                "expected one '=' per line ('source_name = target_name')");
    }
    if (!sources.insert(o.source_name).second) {
      return Status::AtLocation(file_name, line_number, 1,
                                fmt::format("source joint '{}' is overridden twice", o.source_name));
    }
    if (!targets.insert(o.target_name).second) {
      return Status::AtLocation(file_name, line_number, static_cast<int>(eq) + 2,
                                fmt::format("target node '{}' is overridden twice", o.target_name));
    }
    out->push_back(o);
    if (end == text.size()) break;
  }
  return Status::Ok();
}

Status ReadMapOverrides(const std::string& path, std::vector<MapOverride>* out) {
  std::string text;
  Status st = ReadFileToString(path, &text);
  if (!st) return st;
  return ParseMapOverrides(text, path, out);
}

namespace {

// What the stages of MapSkeletons share: both sides' roles, which joints are taken,
// and the pairs so far (in the order they were made).
struct Pairing {
  const Skeleton& source;
  const Skeleton& target;
  SkeletonRoles src, tgt;
  std::vector<bool> used_s, used_t;
  std::vector<BonePair> pairs;

  Pairing(const Skeleton& s, const Skeleton& t, const MapOptions& options)
      : source(s),
        target(t),
        src(AnalyseSkeleton(s, options.source_hints)),
        tgt(AnalyseSkeleton(t, options.target_hints)),
        used_s(s.size(), false),
        used_t(t.size(), false) {}

  void Take(BonePair p) {
    used_s[p.source] = used_t[p.target] = true;
    p.source_evidence = src.evidence[p.source];
    p.target_evidence = tgt.evidence[p.target];
    pairs.push_back(std::move(p));
  }

  // A pair chosen by role; `how` is " (positions ...)" when geometry chose it.
  void Add(int s, int t, const std::string& role, const std::string& how) {
    if (s < 0 || t < 0 || used_s[s] || used_t[t]) return;
    BonePair p;
    p.source = s;
    p.target = t;
    p.role = role;
    // A role-less joint chosen by geometry over the role holder of its side (the neck)
    // counts as a chain joint.
    const double cs = src.role[s].empty() ? kChainConfidence : src.confidence[s];
    const double ct = tgt.role[t].empty() ? kChainConfidence : tgt.confidence[t];
    p.confidence = std::min(cs, ct);
    p.reason = fmt::format("source: {}; target: {}{}", src.reason[s], tgt.reason[t], how);
    if (how.size() > 2 && how.compare(0, 2, " (") == 0) p.geometry = how.substr(2, how.size() - 3);
    Take(std::move(p));
  }
};

Status PairOverrides(const std::vector<MapOverride>& overrides, Pairing* m) {
  for (const MapOverride& o : overrides) {
    const std::string file = o.file_name.empty() ? "overrides" : o.file_name;
    const int s = m->source.Find(o.source_name);
    const int t = m->target.Find(o.target_name);
    if (s < 0) {
      return Status::AtLocation(file, o.line_number, 0,
                                fmt::format("unknown source joint '{}' (the source skeleton has no joint of that name)",
                                            o.source_name));
    }
    if (t < 0) {
      return Status::AtLocation(file, o.line_number, 0,
                                fmt::format("unknown target node '{}' (the target skeleton has no node of that name)",
                                            o.target_name));
    }
    if (m->used_s[s] || m->used_t[t]) {
      return Status::AtLocation(file, o.line_number, 0,
                                fmt::format("'{}' or '{}' is already used by an earlier override", o.source_name,
                                            o.target_name));
    }
    BonePair p;
    p.source = s;
    p.target = t;
    p.role = !m->tgt.role[t].empty() ? m->tgt.role[t] : m->src.role[s];
    p.confidence = 1.0;
    p.reason = fmt::format("override ({}:{})", file, o.line_number);
    m->Take(std::move(p));
  }
  return Status::Ok();
}

// The torso: tops pair with each other (where the arms attach), the joints in
// between by their relative position along the hips-to-chest path.
void PairTorso(Pairing* m) {
  const SkeletonRoles &src = m->src, &tgt = m->tgt;
  const Torso ts = TorsoOf(src), tt = TorsoOf(tgt);
  if (ts.top >= 0 && tt.top >= 0) m->Add(ts.top, tt.top, tgt.role[tt.top], "");
  struct Candidate {
    double distance;
    int s, t;
  };
  std::vector<Candidate> c;
  for (int s : ts.middles) {
    for (int t : tt.middles) {
      const double d = std::abs(src.spine_position[s] - tgt.spine_position[t]);
      if (d <= 0.45) c.push_back({d, s, t});
    }
  }
  std::sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  std::vector<std::pair<int, int>> chosen;
  for (const Candidate& k : c) {
    if (m->used_s[k.s] || m->used_t[k.t]) continue;
    bool crosses = false;  // keep the order along the spine on both sides
    for (const auto& [s, t] : chosen) {
      if ((src.spine_position[s] < src.spine_position[k.s]) != (tgt.spine_position[t] < tgt.spine_position[k.t])) {
        crosses = true;
      }
    }
    if (crosses) continue;
    chosen.push_back({k.s, k.t});
    m->Add(k.s, k.t, tgt.role[k.t],
           fmt::format(" (spine positions {:.2f} and {:.2f} along hips-to-chest)", src.spine_position[k.s],
                       tgt.spine_position[k.t]));
  }
}

// Joints that may stand for the neck: those between the arm junction and the head,
// a labelled neck alone, zero-length joints only when a side has no other.
std::vector<int> NeckCandidates(const SkeletonRoles& r) {
  std::vector<int> all, with_length;
  for (size_t j = 0; j < r.neck_position.size(); ++j) {
    if (r.neck_position[j] < 0) continue;
    all.push_back(static_cast<int>(j));
    if (!r.evidence[j].zero_length) with_length.push_back(static_cast<int>(j));
  }
  for (int j : all) {
    if (r.role[j] == "Neck" && !r.evidence[j].label.empty()) return std::vector<int>{j};
  }
  return with_length.empty() ? all : with_length;
}

// The neck: the two candidates that sit at the most similar place along the
// chest-to-head path (CMU's zero-length "Neck" loses to "Neck1" halfway up).
void PairNeck(Pairing* m) {
  const SkeletonRoles &src = m->src, &tgt = m->tgt;
  const int sn = src.Find("Neck"), tn = tgt.Find("Neck");
  int best_s = sn, best_t = tn;
  if (sn >= 0 && tn >= 0) {
    double best = 1e300;
    for (int s : NeckCandidates(src)) {
      for (int t : NeckCandidates(tgt)) {
        const double d = std::abs(src.neck_position[s] - tgt.neck_position[t]);
        if (d < best - 1e-9) {
          best = d;
          best_s = s;
          best_t = t;
        }
      }
    }
    // The names' proposal stands unless geometry clearly prefers another pair.
    const double named = std::abs(src.neck_position[sn] - tgt.neck_position[tn]);
    if (src.neck_position[sn] >= 0 && tgt.neck_position[tn] >= 0 && !src.evidence[sn].zero_length &&
        !tgt.evidence[tn].zero_length && named <= best + 0.1) {
      best_s = sn;
      best_t = tn;
    }
  }
  if (best_s < 0 || best_t < 0) return;
  const std::string how = src.neck_position[best_s] < 0 || tgt.neck_position[best_t] < 0
                              ? std::string()
                              : fmt::format(" (neck positions {:.2f} and {:.2f} along chest-to-head)",
                                            src.neck_position[best_s], tgt.neck_position[best_t]);
  m->Add(best_s, best_t, "Neck", how);
}

std::vector<int> ChildCounts(const Skeleton& sk) {
  std::vector<int> n(sk.size(), 0);
  for (int j = 0; j < sk.size(); ++j) {
    if (sk.parents[j] != kNoParent) ++n[sk.parents[j]];
  }
  return n;
}

// Indices into the two paths that pair when their lengths differ: clusters of the same
// size at about the same place pair member by member; where the sizes differ nothing
// in the cluster pairs, as which joint of a run at one point stands for which cannot
// be told (and any choice moves the same pivot).
std::vector<std::pair<int, int>> PairPathsByPosition(const std::vector<PathCluster>& sc,
                                                     const std::vector<PathCluster>& tc, const std::vector<int>& sp,
                                                     const std::vector<int>& tp) {
  struct Candidate {
    double distance;
    int i, k;
  };
  std::vector<Candidate> c;
  for (size_t i = 0; i < sc.size(); ++i) {
    for (size_t k = 0; k < tc.size(); ++k) {
      const double d = std::abs(sc[i].fraction - tc[k].fraction);
      if (d <= 0.2 && sc[i].joints.size() == tc[k].joints.size()) {
        c.push_back({d, static_cast<int>(i), static_cast<int>(k)});
      }
    }
  }
  std::stable_sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  std::vector<std::pair<int, int>> clusters;
  std::vector<bool> si(sc.size(), false), tk(tc.size(), false);
  for (const Candidate& k : c) {
    if (si[k.i] || tk[k.k]) continue;
    bool crosses = false;  // keep the order along the path on both sides
    for (const auto& [i, j] : clusters) crosses |= (i < k.i) != (j < k.k);
    if (crosses) continue;
    si[k.i] = tk[k.k] = true;
    clusters.push_back({k.i, k.k});
  }
  auto index_in = [](const std::vector<int>& path, int joint) {
    return static_cast<int>(std::find(path.begin(), path.end(), joint) - path.begin());
  };
  std::vector<std::pair<int, int>> chosen;
  for (const auto& [i, k] : clusters) {
    for (size_t n = 0; n < sc[i].joints.size(); ++n) {
      chosen.push_back({index_in(sp, sc[i].joints[n]), index_in(tp, tc[k].joints[n])});
    }
  }
  return chosen;
}

// Unpaired joints between two paired joints (CMU's LowerBack, LHipJoint and Neck1,
// MakeHuman's pelvis.L, a spine joint the other side has no role for): both sides'
// joints on the path between the same two pairs pair up in order when the counts
// agree, else by where they sit along the path.
// They carry rotation in the source: left unpaired, the source's rotation there is
// folded into the child, which keeps the child's orientation but not the position
// of everything below the helper (the limb swings about the wrong pivot).
void PairChainJoints(Pairing* m) {
  std::map<int, int> target_of;  // source -> target, the pairs so far
  for (const BonePair& p : m->pairs) target_of[p.source] = p.target;
  const std::vector<Vec3> spos = RestWorldPositions(m->source), tpos = RestWorldPositions(m->target);
  const std::vector<BonePair> ends = m->pairs;
  const std::vector<int> source_children = ChildCounts(m->source), target_children = ChildCounts(m->target);
  // Only plain chains: a joint with several children (MakeHuman's wrist above five
  // metacarpals) is shared by several paths and pairing it along one is a guess.
  auto branches = [](const std::vector<int>& children, const std::vector<int>& path) {
    return std::any_of(path.begin(), path.end(), [&](int j) { return children[j] != 1; });
  };
  for (const BonePair& end : ends) {
    int sa = -1, ta = -1;
    const std::vector<int> sp = UnpairedAbove(m->source, m->used_s, end.source, &sa);
    const std::vector<int> tp = UnpairedAbove(m->target, m->used_t, end.target, &ta);
    if (sp.empty() || tp.empty() || sa < 0 || ta < 0) continue;
    if (branches(source_children, sp) || branches(target_children, tp)) continue;
    auto it = target_of.find(sa);
    if (it == target_of.end() || it->second != ta) continue;
    const std::string between = fmt::format("between {} and {}", m->target.names[ta], m->target.names[end.target]);
    std::vector<std::pair<int, int>> chosen;  // indices into sp, tp
    std::string how;
    if (sp.size() == tp.size()) {
      for (size_t i = 0; i < sp.size(); ++i) chosen.push_back({static_cast<int>(i), static_cast<int>(i)});
      how = fmt::format("of {} {} on both sides", sp.size(), between);
    } else {
      chosen = PairPathsByPosition(PathClusters(spos, sa, sp, end.source), PathClusters(tpos, ta, tp, end.target),
                                   sp, tp);
      how = fmt::format("of {} (source) and {} (target) {}, paired by position along the path", sp.size(), tp.size(),
                        between);
    }
    const double cap = sp.size() == tp.size() ? kChainConfidence : kChainConfidence - 0.1;
    for (const auto& [i, k] : chosen) {
      BonePair p;
      p.source = sp[i];
      p.target = tp[k];
      p.confidence = std::min(cap, end.confidence);
      p.reason = fmt::format("topology: joint {} {}", i + 1, how);
      target_of[p.source] = p.target;
      m->Take(std::move(p));
    }
  }
}

// Warnings, the non-humanoid confidence cap, and what stays unmapped.
void FinishMapping(Pairing* m, Mapping* out) {
  out->source_is_humanoid = m->src.is_humanoid;
  out->target_is_humanoid = m->tgt.is_humanoid;
  for (const std::string& w : m->src.warnings) out->warnings.push_back("source: " + w);
  for (const std::string& w : m->tgt.warnings) out->warnings.push_back("target: " + w);
  if (!m->src.is_humanoid || !m->tgt.is_humanoid) {
    const char* which = !m->src.is_humanoid && !m->tgt.is_humanoid ? "source and target are"
                        : !m->src.is_humanoid                      ? "source is"
                                                                   : "target is";
    out->warnings.push_back(fmt::format("the {} not humanoid: pairs are name/topology guesses with confidence at "
                                        "most {:.1f}; check them or give --map overrides",
                                        which, kNonHumanoidConfidence));
    for (BonePair& p : m->pairs) {
      if (p.reason.rfind("override", 0) == 0) continue;
      p.confidence = std::min(p.confidence, kNonHumanoidConfidence);
      p.reason += " [non-humanoid]";
    }
  }
  std::sort(m->pairs.begin(), m->pairs.end(),
            [](const BonePair& a, const BonePair& b) { return a.target < b.target; });
  out->pairs = std::move(m->pairs);
  for (int s = 0; s < m->source.size(); ++s) {
    if (!m->used_s[s]) out->unmapped_source.push_back(s);
  }
  for (int t = 0; t < m->target.size(); ++t) {
    if (!m->used_t[t]) out->unmapped_target.push_back(t);
  }
}

}  // namespace

Status MapSkeletons(const Skeleton& source, const Skeleton& target, const MapOptions& options, Mapping* out) {
  *out = Mapping();
  Pairing m(source, target, options);
  Status st = PairOverrides(options.overrides, &m);
  if (!st) return st;
  PairTorso(&m);
  PairNeck(&m);
  for (const HumanoidRole& r : HumanoidProfile()) {
    if (r.name == "Spine" || r.name == "Chest" || r.name == "UpperChest" || r.name == "Neck") continue;
    m.Add(m.src.Find(r.name), m.tgt.Find(r.name), r.name, "");
  }
  PairChainJoints(&m);
  FinishMapping(&m, out);
  return Status::Ok();
}

}  // namespace bvhfit
