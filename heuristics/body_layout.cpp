// AnalyseSkeleton: the humanoid role of every joint of one skeleton.
//
// Steps (each a function below):
// 1. Names -> kinds (bone_names.cpp), after cutting a prefix/suffix most names share
//    (DetectCommonAffixes: "mixamorig:", "CC_Base_", "_Armature", "_jnt"). Helpers (Nub/End, twist, "__" dummies, CMU
//    HipJoint) are skipped but their children kept; accessories (IK poles/targets,
//    sockets, weapons, pads, staffs) and tails are dropped with their subtrees. The
//    rest is the "clean tree".
// 2. Limbs. Named anchors (the shallowest joint named like a leg/arm part per side)
//    where names exist; otherwise the two largest mirror-like branch pairs of the
//    clean tree (similar joint counts and reach): the shallower pair are the legs,
//    the deeper pair the arms.
// 3. Trunk. Hips = lowest common ancestor of both legs and the upper body; the arm
//    junction ("chest") = lowest common ancestor of both arms and the head. Spine
//    roles go along the path between them, the neck and head above the junction.
// 4. Chains. Inside a limb, names decide, in chain order (OrderedParts: a lower-leg
//    joint can never sit above the upper leg, so "Left leg" above "Left knee" is the
//    thigh; twist/segment duplicates lose to the first joint; control-style names and
//    non-skin nodes lose to plain skinned ones); without names, positions decide: the
//    upper leg starts the longest pair of consecutive segments (thigh + shin), the
//    hand is the first branching joint of the arm, else the end of the longest pair
//    (upper arm + forearm). A lower arm without a hand continues into the palm of
//    the middle finger (RobotExpressive's Palm2).
// 5. Geometry. up = hips -> head (or chest). forward from the toes (foot -> toe),
//    else foot end sites, else the knee bend, else the eyes, each projected
//    perpendicular to up. left = up x forward (right-handed frames; the character's
//    left). Nothing assumes Y-up or Z-up, so Z-up rigs (MakeHuman, CesiumMan bind)
//    and Y-up rigs work alike. The rest pose counts as a standing pose when both
//    legs point the same way (within 45 degrees) and opposite to up (within 50).
//    Then geometry gives sides to unnamed limbs and checks named ones; a coherent
//    pose whose spine is far from opposite the legs (a quadruped) is non-humanoid.
// 6. Labels. Humanoid labels from the file (VRM humanBones) replace every guess and
//    give the reason ("VRM 1.0 label leftUpperLeg"); a contradicted guess warns.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "heuristics/bone_names.h"
#include "heuristics/mapping.h"

namespace bvhfit {
namespace {

constexpr double kNamedConfidence = 0.95;
constexpr double kResolvedConfidence = 0.85;   // ambiguous name resolved by the chain
constexpr double kTopologyConfidence = 0.75;   // no usable name: place in the hierarchy
constexpr double kCoincidentFraction = 0.01;   // of the skeleton's size: "zero length"

enum LimbPart { kPartUpper = 0, kPartLower, kPartEnd, kPartExtra, kPartCount };
// Legs: UpperLeg, LowerLeg, Foot, Toes. Arms: UpperArm, LowerArm, Hand, Shoulder.
const char* const kLegParts[kPartCount] = {"UpperLeg", "LowerLeg", "Foot", "Toes"};
const char* const kArmParts[kPartCount] = {"UpperArm", "LowerArm", "Hand", "Shoulder"};
const char* const kFingerNames[5] = {"Thumb", "Index", "Middle", "Ring", "Little"};
const char* const kThumbSegments[3] = {"Metacarpal", "Proximal", "Distal"};
const char* const kFingerSegments[3] = {"Proximal", "Intermediate", "Distal"};

bool IsLegKind(BoneKind k);
bool IsArmKind(BoneKind k);

// The best assignment of limb parts to chain joints that keeps the parts' order down
// the chain (a lower-leg joint can never sit above the upper leg). options[i] lists
// (part order, score) for chain joint i; returns the part order per joint, -1 for
// none. Of equal totals the one using earlier joints wins (twist/segment duplicates
// below the first joint of a part lose).
std::vector<int> OrderedParts(const std::vector<std::vector<std::pair<int, double>>>& options, int part_count) {
  const int n = static_cast<int>(options.size());
  constexpr double kLater = 1e-6;  // per joint index: prefer earlier joints on ties
  const double kNone = -1e300;
  // best[i][p]: best total using joints [0, i) and parts [0, p).
  std::vector<std::vector<double>> best(n + 1, std::vector<double>(part_count + 1, kNone));
  std::vector<std::vector<int>> from(n + 1, std::vector<int>(part_count + 1, 0));  // 0 skip joint, 1 skip part, 2 take
  for (int p = 0; p <= part_count; ++p) best[0][p] = 0.0;
  for (int i = 1; i <= n; ++i) {
    best[i][0] = 0.0;
    for (int p = 1; p <= part_count; ++p) {
      double b = best[i - 1][p];
      int f = 0;
      if (best[i][p - 1] > b) {
        b = best[i][p - 1];
        f = 1;
      }
      for (const auto& [part, score] : options[i - 1]) {
        if (part != p - 1 || best[i - 1][p - 1] <= kNone) continue;
        const double take = best[i - 1][p - 1] + score - kLater * (i - 1);
        if (take > b + 1e-12) {
          b = take;
          f = 2;
        }
      }
      best[i][p] = b;
      from[i][p] = f;
    }
  }
  std::vector<int> out(n, -1);
  for (int i = n, p = part_count; i > 0 && p > 0;) {
    if (from[i][p] == 2) {
      out[i - 1] = p - 1;
      --i;
      --p;
    } else if (from[i][p] == 1) {
      --p;
    } else {
      --i;
    }
  }
  return out;
}

struct Limb {
  bool is_arm = false;
  int root = -1;              // first clean joint of the branch below its junction
  int anchor = -1;            // named anchor, or the branch root
  int side = -1;              // 0 left, 1 right, -1 unknown
  std::vector<int> chain;     // main path from the junction (exclusive) downwards
  int part[kPartCount] = {-1, -1, -1, -1};
  double part_confidence[kPartCount] = {0, 0, 0, 0};
  std::string part_reason[kPartCount];
};

class Analyser {
 public:
  Analyser(const Skeleton& skeleton, const SkeletonHints& hints) : sk_(skeleton), hints_(hints), n_(skeleton.size()) {}

  SkeletonRoles Run();

 private:
  void BuildCleanTree();
  bool IsClean(int j) const { return j >= 0 && !excluded_[j] && !skip_self_[j]; }
  bool IsAncestor(int a, int j) const;  // a is j or an ancestor of j (clean tree)
  int Lca(const std::vector<int>& joints) const;
  std::vector<int> PathDown(int from_exclusive, int to) const;  // clean joints, top to bottom
  std::vector<int> MainPath(int start) const;                   // start, then largest-reach child, ...
  bool Coincident(int j) const;
  // The joints of `chain` that position may place: not named as anything but `generic`
  // (a leg or arm joint of no particular part), and not coincident with their parents.
  std::vector<int> PositionalCandidates(const std::vector<int>& chain, BoneKind generic) const;
  int NamedAnchor(bool arm, BoneSide side) const;
  bool FindMirrorPairs(int* legs_a, int* legs_b, int* arms_a, int* arms_b) const;
  void AssignLegChain(Limb* limb);
  void AssignArmChain(Limb* limb);
  int BranchSideByNames(int root) const;
  void ComputeGeometry();
  void ResolveSides(Limb* a, Limb* b, const char* what);
  void SetRole(int j, const std::string& role, double confidence, const std::string& reason);
  std::string Name(int j) const { return "'" + sk_.names[j] + "'"; }
  bool NotSkinned(int j) const {
    return j < static_cast<int>(hints_.is_skin_joint.size()) && !hints_.is_skin_joint[j];
  }
  // How much a name candidate is worth against others of the same part: control-style
  // names and nodes that are not skin joints lose against skinned, plain names.
  double CandidateWeight(int j) const {
    return (info_[j].control ? 0.25 : 1.0) * (NotSkinned(j) ? 0.5 : 1.0);
  }
  void AssignPalmAsHand(Limb* limb);
  int NamedHead(const int* arm_anchor) const;
  void ApplyLabels();
  void FillEvidence();

  const Skeleton& sk_;
  const SkeletonHints& hints_;
  const int n_;
  std::vector<BoneNameInfo> info_;
  std::vector<Vec3> pos_;
  std::vector<bool> excluded_, skip_self_;
  std::vector<int> cparent_, depth_;
  std::vector<std::vector<int>> cchildren_;
  std::vector<double> reach_;  // distance to the farthest clean descendant
  std::vector<int> csize_;
  double scale_ = 1.0;

  Limb legs_[2], arms_[2];
  int hips_ = -1, chest_ = -1, head_ = -1;
  SkeletonRoles out_;
};

void Analyser::SetRole(int j, const std::string& role, double confidence, const std::string& reason) {
  if (j < 0) return;
  if (!out_.role[j].empty() && out_.role[j] != role) {
    out_.warnings.push_back(fmt::format("{} has two roles ({} and {}); kept {}", Name(j), out_.role[j], role,
                                        out_.role[j]));
    return;
  }
  out_.role[j] = role;
  out_.confidence[j] = confidence;
  out_.reason[j] = reason;
}

void Analyser::BuildCleanTree() {
  info_.resize(n_);
  excluded_.assign(n_, false);
  skip_self_.assign(n_, false);
  const NameAffixes affixes = DetectCommonAffixes(sk_.names);
  for (int j = 0; j < n_; ++j) info_[j] = AnalyseBoneName(sk_.names[j], affixes);
  // Body parts named below each joint: an accessory/control name above the body (a
  // "root_ctrl" above the hips) is skipped itself, not with its subtree.
  std::vector<int> body_below(n_, 0);
  std::vector<bool> skinned_below(n_, false);
  for (int j = n_ - 1; j >= 0; --j) {
    const BoneKind k = info_[j].kind;
    const bool body = k == BoneKind::kHips || k == BoneKind::kTorso || k == BoneKind::kNeck ||
                      k == BoneKind::kHead || IsLegKind(k) || IsArmKind(k);
    const int p = sk_.parents[j];
    if (p == kNoParent) continue;
    body_below[p] += body_below[j] + (body ? 1 : 0);
    skinned_below[p] = skinned_below[p] || skinned_below[j] || !NotSkinned(j);
  }
  for (int j = 0; j < n_; ++j) {
    const BoneKind k = info_[j].kind;
    const int p = sk_.parents[j];
    if (p != kNoParent && excluded_[p]) excluded_[j] = true;
    if (k == BoneKind::kAccessory || k == BoneKind::kNonHumanoid) {
      if (body_below[j] >= 3) skip_self_[j] = true;
      else excluded_[j] = true;
    }
    if (k == BoneKind::kHelper || k == BoneKind::kContainer) skip_self_[j] = true;
    // Not a skin joint and no skin joint below: a control or scene node, not a body bone.
    if (NotSkinned(j) && !skinned_below[j]) skip_self_[j] = true;
  }
  pos_ = RestWorldPositions(sk_);
  cparent_.assign(n_, -1);
  depth_.assign(n_, 0);
  cchildren_.assign(n_, {});
  for (int j = 0; j < n_; ++j) {
    int p = sk_.parents[j];
    while (p != kNoParent && !IsClean(p)) p = sk_.parents[p];
    cparent_[j] = p;
    if (!IsClean(j)) continue;
    if (p >= 0) {
      cchildren_[p].push_back(j);
      depth_[j] = depth_[p] + 1;
    }
  }
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  bool any = false;
  for (int j = 0; j < n_; ++j) {
    if (!IsClean(j)) continue;
    lo = lo.cwiseMin(pos_[j]);
    hi = hi.cwiseMax(pos_[j]);
    any = true;
  }
  scale_ = any ? std::max((hi - lo).norm(), 1e-9) : 1.0;
  reach_.assign(n_, 0.0);
  csize_.assign(n_, 0);
  for (int j = n_ - 1; j >= 0; --j) {
    if (!IsClean(j)) continue;
    // Zero-length joints without a known name do not count: inserted helpers must not
    // make mirror branches look different.
    if (!(info_[j].kind == BoneKind::kUnknown && Coincident(j))) csize_[j] += 1;
    const int p = cparent_[j];
    if (p >= 0) {
      csize_[p] += csize_[j];
      reach_[p] = std::max(reach_[p], reach_[j] + (pos_[j] - pos_[p]).norm());
    }
  }
}

bool Analyser::IsAncestor(int a, int j) const {
  while (j >= 0) {
    if (j == a) return true;
    j = cparent_[j];
  }
  return false;
}

int Analyser::Lca(const std::vector<int>& joints) const {
  int lca = -1;
  for (int j : joints) {
    if (j < 0) continue;
    if (lca < 0) {
      lca = j;
      continue;
    }
    while (lca >= 0 && !IsAncestor(lca, j)) lca = cparent_[lca];
    if (lca < 0) return -1;
  }
  return lca;
}

std::vector<int> Analyser::PathDown(int from_exclusive, int to) const {
  std::vector<int> path;
  for (int j = to; j >= 0 && j != from_exclusive; j = cparent_[j]) path.push_back(j);
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<int> Analyser::MainPath(int start) const {
  std::vector<int> path;
  for (int j = start; j >= 0;) {
    path.push_back(j);
    int best = -1;
    double best_reach = -1.0;
    for (int c : cchildren_[j]) {
      const double r = reach_[c] + (pos_[c] - pos_[j]).norm();
      if (r > best_reach + 1e-12) {
        best = c;
        best_reach = r;
      }
    }
    j = best;
  }
  return path;
}

bool Analyser::Coincident(int j) const {
  const int p = cparent_[j];
  return p >= 0 && (pos_[j] - pos_[p]).norm() < kCoincidentFraction * scale_;
}

bool IsLegKind(BoneKind k) {
  return k == BoneKind::kUpperLeg || k == BoneKind::kLowerLeg || k == BoneKind::kFoot || k == BoneKind::kToes ||
         k == BoneKind::kLegGeneric;
}
bool IsArmKind(BoneKind k) {
  return k == BoneKind::kShoulder || k == BoneKind::kShoulderAmbiguous || k == BoneKind::kUpperArm ||
         k == BoneKind::kLowerArm || k == BoneKind::kHand || k == BoneKind::kArmGeneric;
}

int Analyser::NamedAnchor(bool arm, BoneSide side) const {
  const std::vector<BoneKind> order =
      arm ? std::vector<BoneKind>{BoneKind::kShoulder, BoneKind::kShoulderAmbiguous, BoneKind::kUpperArm,
                                  BoneKind::kArmGeneric, BoneKind::kLowerArm, BoneKind::kHand}
          : std::vector<BoneKind>{BoneKind::kUpperLeg, BoneKind::kLegGeneric, BoneKind::kLowerLeg,
                                  BoneKind::kFoot, BoneKind::kToes};
  for (BoneKind kind : order) {
    int best = -1;
    for (int j = 0; j < n_; ++j) {
      if (!IsClean(j) || info_[j].kind != kind || info_[j].side != side) continue;
      if (best < 0 || CandidateWeight(j) > CandidateWeight(best) ||
          (CandidateWeight(j) == CandidateWeight(best) && depth_[j] < depth_[best])) {
        best = j;
      }
    }
    if (best >= 0) return best;
  }
  return -1;
}

// The two largest mirror-like pairs of sibling branches; legs = the shallower pair.
bool Analyser::FindMirrorPairs(int* legs_a, int* legs_b, int* arms_a, int* arms_b) const {
  struct Pair {
    int junction, a, b;
    double score;
  };
  std::vector<Pair> pairs;
  for (int j = 0; j < n_; ++j) {
    if (!IsClean(j) || cchildren_[j].size() < 2) continue;
    Pair best{-1, -1, -1, 0.0};
    const std::vector<int>& ch = cchildren_[j];
    for (size_t x = 0; x < ch.size(); ++x) {
      for (size_t y = x + 1; y < ch.size(); ++y) {
        const int a = ch[x], b = ch[y];
        const double wa = reach_[a] + (pos_[a] - pos_[j]).norm();
        const double wb = reach_[b] + (pos_[b] - pos_[j]).norm();
        const int size_tolerance = std::max(1, static_cast<int>(0.25 * std::max(csize_[a], csize_[b])));
        if (std::abs(csize_[a] - csize_[b]) > size_tolerance) continue;
        if (std::min(wa, wb) < 0.7 * std::max(wa, wb)) continue;
        const double score = std::min(wa, wb);
        if (score < 0.08 * scale_) continue;
        if (score > best.score) best = {j, a, b, score};
      }
    }
    if (best.junction >= 0) pairs.push_back(best);
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& l, const Pair& r) { return l.score > r.score; });
  if (pairs.size() < 2) return false;
  const Pair& p1 = pairs[0];
  const Pair* p2 = nullptr;
  for (size_t i = 1; i < pairs.size(); ++i) {
    const Pair& q = pairs[i];
    const bool inside_p1 = IsAncestor(p1.a, q.junction) || IsAncestor(p1.b, q.junction);
    const bool p1_inside = IsAncestor(q.a, p1.junction) || IsAncestor(q.b, p1.junction);
    if (!inside_p1 && !p1_inside) {
      p2 = &q;
      break;
    }
  }
  if (p2 == nullptr) return false;
  const bool p1_legs = depth_[p1.junction] < depth_[p2->junction] ||
                       (depth_[p1.junction] == depth_[p2->junction]);
  const Pair& legs = p1_legs ? p1 : *p2;
  const Pair& arms = p1_legs ? *p2 : p1;
  *legs_a = legs.a;
  *legs_b = legs.b;
  *arms_a = arms.a;
  *arms_b = arms.b;
  return true;
}

int Analyser::BranchSideByNames(int root) const {
  int left = 0, right = 0;
  for (int j = root; j < n_; ++j) {
    if (!IsClean(j) || !IsAncestor(root, j)) continue;
    if (info_[j].side == BoneSide::kLeft) ++left;
    if (info_[j].side == BoneSide::kRight) ++right;
  }
  if (left > right) return 0;
  if (right > left) return 1;
  return -1;
}

std::vector<int> Analyser::PositionalCandidates(const std::vector<int>& chain, BoneKind generic) const {
  std::vector<int> cand;
  for (int j : chain) {
    const BoneKind k = info_[j].kind;
    if ((k == BoneKind::kUnknown || k == generic) && !Coincident(j)) cand.push_back(j);
  }
  return cand;
}

void Analyser::AssignLegChain(Limb* limb) {
  std::vector<int>& c = limb->chain;
  bool named = false;
  for (int j : c) {
    const BoneKind k = info_[j].kind;
    if (k == BoneKind::kUpperLeg || k == BoneKind::kLowerLeg || k == BoneKind::kFoot || k == BoneKind::kToes) {
      named = true;
    }
  }
  if (named) {
    // Part order down the leg = the part index. A bare "leg" is the shin (CMU
    // "LeftLeg") unless a knee below takes the shin: then it names the hip joint.
    std::vector<std::vector<std::pair<int, double>>> options(c.size());
    for (size_t i = 0; i < c.size(); ++i) {
      const int j = c[i];
      const double w = CandidateWeight(j);
      switch (info_[j].kind) {
        case BoneKind::kUpperLeg: options[i] = {{kPartUpper, 2.0 * w}}; break;
        case BoneKind::kLowerLeg:
          if (!info_[j].weak) {
            options[i] = {{kPartLower, 2.0 * w}};
          } else if (cparent_[j] == hips_) {
            // A bare "leg" hanging from the pelvis starts at the hip: the upper leg.
            options[i] = {{kPartUpper, 1.5 * w}, {kPartLower, 1.0 * w}};
          } else {
            options[i] = {{kPartLower, 1.5 * w}, {kPartUpper, 1.0 * w}};
          }
          break;
        case BoneKind::kFoot: options[i] = {{kPartEnd, 2.0 * w}}; break;
        case BoneKind::kToes: options[i] = {{kPartExtra, 2.0 * w}}; break;
        default: break;
      }
    }
    const std::vector<int> parts = OrderedParts(options, kPartCount);
    for (size_t i = 0; i < c.size(); ++i) {
      const int j = c[i], part = parts[i];
      if (part < 0) {
        if (!options[i].empty()) {
          out_.reason[j] = fmt::format("named like {} but a joint above already has that part, or it would break "
                                       "the order of the leg: a segment/twist, no role",
                                       BoneKindName(info_[j].kind));
        }
        continue;
      }
      limb->part[part] = j;
      const bool moved = info_[j].kind == BoneKind::kLowerLeg && part == kPartUpper;
      limb->part_confidence[part] = moved ? kResolvedConfidence : kNamedConfidence;
      limb->part_reason[part] =
          moved ? fmt::format("name {} names the hip joint (it hangs from the pelvis, or a knee sits below it): the "
                              "upper leg",
                              Name(j))
                : fmt::format("name {} ({})", Name(j), info_[j].why);
    }
    return;
  }
  // Positional: the thigh starts the longest pair of consecutive segments.
  const std::vector<int> cand = PositionalCandidates(c, BoneKind::kLegGeneric);
  if (cand.empty()) return;
  auto seg = [&](size_t i) { return i + 1 < cand.size() ? (pos_[cand[i + 1]] - pos_[cand[i]]).norm() : 0.0; };
  size_t best = 0;
  double best_sum = -1.0;
  for (size_t i = 0; i < cand.size(); ++i) {
    const double sum = seg(i) + seg(i + 1);
    if (sum > best_sum + 1e-9 * scale_) {
      best = i;
      best_sum = sum;
    }
  }
  for (int part = 0; part < kPartCount && best + part < cand.size(); ++part) {
    const int j = cand[best + part];
    limb->part[part] = j;
    limb->part_confidence[part] = kTopologyConfidence;
    limb->part_reason[part] = part == 0 ? "topology: leg joint starting the two longest consecutive segments"
                                        : fmt::format("topology: leg chain position {} below the upper leg", part);
  }
}

void Analyser::AssignArmChain(Limb* limb) {
  std::vector<int>& c = limb->chain;
  bool named = false;
  for (int j : c) {
    const BoneKind k = info_[j].kind;
    if (IsArmKind(k) && k != BoneKind::kArmGeneric) named = true;
  }
  if (named) {
    // Order down the arm: shoulder girdle, upper arm, lower arm, hand. "Shoulder" is
    // the clavicle (CMU, Mixamo, Bandai, Quaternius) unless a collar sits above it or
    // no upper arm below it: then the upper arm (Biovision, Second Life, "Left
    // shoulder" above "Left elbow").
    const int order_of_part[kPartCount] = {1, 2, 3, 0};
    const int part_of_order[kPartCount] = {kPartExtra, kPartUpper, kPartLower, kPartEnd};
    std::vector<std::vector<std::pair<int, double>>> options(c.size());
    for (size_t i = 0; i < c.size(); ++i) {
      const int j = c[i];
      const double w = CandidateWeight(j);
      auto o = [&](int part, double score) { return std::pair<int, double>(order_of_part[part], score * w); };
      switch (info_[j].kind) {
        case BoneKind::kShoulder: options[i] = {o(kPartExtra, 2.0)}; break;
        case BoneKind::kShoulderAmbiguous: options[i] = {o(kPartUpper, 1.0), o(kPartExtra, 0.9)}; break;
        case BoneKind::kUpperArm: options[i] = {o(kPartUpper, 2.0)}; break;
        case BoneKind::kLowerArm: options[i] = {o(kPartLower, 2.0)}; break;
        case BoneKind::kHand: options[i] = {o(kPartEnd, 2.0)}; break;
        default: break;
      }
    }
    std::vector<int> orders = OrderedParts(options, kPartCount);
    bool arm_below[kPartCount] = {false, false, false, false};
    for (int order : orders) {
      if (order >= 0) arm_below[part_of_order[order]] = true;
    }
    for (size_t i = 0; i < c.size(); ++i) {
      const int j = c[i];
      if (orders[i] < 0) {
        if (options[i].empty()) continue;
        out_.reason[j] = info_[j].kind == BoneKind::kShoulderAmbiguous
                             ? "'shoulder' between the collar and the upper arm: no role"
                             : fmt::format("named like {} but a joint above already has that part, or it would "
                                           "break the order of the arm: a segment/twist, no role",
                                           BoneKindName(info_[j].kind));
        continue;
      }
      int part = part_of_order[orders[i]];
      std::string why;
      if (info_[j].kind == BoneKind::kShoulderAmbiguous) {
        // Nothing below to make it the upper arm: the clavicle.
        if (part == kPartUpper && !arm_below[kPartLower] && !arm_below[kPartEnd] && !arm_below[kPartExtra]) {
          part = kPartExtra;
        }
        why = part == kPartExtra ? "'shoulder' above the upper arm, or without an arm below: the clavicle"
              : arm_below[kPartExtra] ? "'shoulder' below the collar: the upper arm"
                                      : "'shoulder' directly above the lower arm: the upper arm";
        limb->part_confidence[part] = kResolvedConfidence;
        limb->part_reason[part] = fmt::format("name {} ({})", Name(j), why);
      } else {
        limb->part_confidence[part] = kNamedConfidence;
        limb->part_reason[part] = fmt::format("name {} ({})", Name(j), info_[j].why);
      }
      limb->part[part] = j;
    }
    return;
  }
  // Positional: the hand is the first branching joint or the leaf, then count back.
  const std::vector<int> cand = PositionalCandidates(c, BoneKind::kArmGeneric);
  if (cand.empty()) return;
  size_t hand = cand.size() - 1;
  bool branches = false;
  for (size_t i = 0; i < cand.size(); ++i) {
    if (cchildren_[cand[i]].size() >= 2) {
      hand = i;
      branches = true;
      break;
    }
  }
  // No branching joint (one finger bone, or none): the upper arm starts the longest
  // pair of consecutive segments (upper arm + forearm), the hand ends it.
  if (!branches && cand.size() >= 4) {
    auto seg = [&](size_t i) { return i + 1 < cand.size() ? (pos_[cand[i + 1]] - pos_[cand[i]]).norm() : 0.0; };
    size_t upper = 0;
    double best_sum = -1.0;
    for (size_t i = 0; i + 2 < cand.size(); ++i) {
      const double sum = seg(i) + seg(i + 1);
      if (sum > best_sum + 1e-9 * scale_) {
        upper = i;
        best_sum = sum;
      }
    }
    hand = upper + 2;
  }
  const int order[kPartCount] = {kPartEnd, kPartLower, kPartUpper, kPartExtra};
  for (int k = 0; k < kPartCount && static_cast<int>(hand) - k >= 0; ++k) {
    const int j = cand[hand - k];
    const int part = order[k];
    limb->part[part] = j;
    limb->part_confidence[part] = kTopologyConfidence;
    limb->part_reason[part] = k == 0 ? "topology: first branching joint (or leaf) of the arm chain"
                                     : fmt::format("topology: arm chain position {} above the hand", k);
  }
}

// A lower arm without a hand whose children are palm/metacarpal bones each carrying a
// finger (RobotExpressive's Palm1..3): the palm of the middle finger (else the one
// nearest to it) continues the hand.
// Of several joints named like a head (a "HEAD" control beside the real head) the
// one above where the arms meet wins, then plain skinned names, then the shallowest,
// then the one not in capitals (controls are often all-caps). arm_anchor: the two
// arm anchors, or null when the arms are not known. -1 when nothing is named a head.
int Analyser::NamedHead(const int* arm_anchor) const {
  const int arms_meet = arm_anchor != nullptr ? Lca({arm_anchor[0], arm_anchor[1]}) : -1;
  auto all_caps = [&](int j) {
    const std::string& name = sk_.names[j];
    return std::none_of(name.begin(), name.end(), [](char ch) { return std::islower(static_cast<unsigned char>(ch)); });
  };
  auto better = [&](int a, int b) {  // a is a better head than b
    const bool ua = arms_meet >= 0 && IsAncestor(arms_meet, a), ub = arms_meet >= 0 && IsAncestor(arms_meet, b);
    if (ua != ub) return ua;
    if (CandidateWeight(a) != CandidateWeight(b)) return CandidateWeight(a) > CandidateWeight(b);
    if (depth_[a] != depth_[b]) return depth_[a] < depth_[b];
    return !all_caps(a) && all_caps(b);
  };
  int head = -1;
  for (int j = 0; j < n_; ++j) {
    if (!IsClean(j) || info_[j].kind != BoneKind::kHead) continue;
    if (arm_anchor != nullptr && (IsAncestor(arm_anchor[0], j) || IsAncestor(arm_anchor[1], j))) continue;
    if (head < 0 || better(j, head)) head = j;
  }
  return head;
}

void Analyser::AssignPalmAsHand(Limb* limb) {
  const int lower = limb->part[kPartLower];
  if (limb->part[kPartEnd] >= 0 || lower < 0) return;
  int best = -1, best_distance = 99;
  for (int child : cchildren_[lower]) {
    // An unnamed zero-length joint above the palm (a grouping or offset node) stands
    // for the palm below it.
    int c = child;
    while (info_[c].kind == BoneKind::kUnknown && cchildren_[c].size() == 1 &&
           (Coincident(c) || Coincident(cchildren_[c][0]))) {
      c = cchildren_[c][0];
    }
    if (info_[c].kind == BoneKind::kFinger) continue;  // the thumb beside the palms
    int finger = -1;
    for (int j = c + 1; j < n_ && finger < 0; ++j) {
      if (IsClean(j) && info_[j].kind == BoneKind::kFinger && IsAncestor(c, j)) finger = info_[j].finger;
    }
    if (finger < 0) continue;
    const int distance = std::abs(finger - 2);
    if (distance < best_distance) {
      best = c;
      best_distance = distance;
    }
  }
  if (best < 0) return;
  limb->part[kPartEnd] = best;
  limb->part_confidence[kPartEnd] = kResolvedConfidence;
  limb->part_reason[kPartEnd] =
      fmt::format("{} continues the lower arm toward the {} finger (no hand joint): the hand", Name(best),
                  best_distance == 0 ? "middle" : "nearest");
}

// v with its component along the unit vector `up` removed (not normalised).
Vec3 Horizontal(const Vec3& v, const Vec3& up) {
  Vec3 h = v - v.dot(up) * up;
  return h;
}

void Analyser::ComputeGeometry() {
  out_.geometry_usable = false;
  const int top = head_ >= 0 ? head_ : chest_;
  if (hips_ < 0 || top < 0 || legs_[0].chain.empty() || legs_[1].chain.empty()) return;
  Vec3 up = pos_[top] - pos_[hips_];
  if (up.norm() < 0.05 * scale_) return;
  up.normalize();
  Vec3 leg_dir[2];
  for (int s = 0; s < 2; ++s) {
    const Limb& l = legs_[s];
    const int first = l.part[kPartUpper] >= 0 ? l.part[kPartUpper] : l.chain.front();
    int last = l.part[kPartEnd] >= 0 ? l.part[kPartEnd] : l.chain.back();
    if (last == first) last = l.chain.back();
    leg_dir[s] = pos_[last] - pos_[first];
    if (leg_dir[s].norm() < 0.05 * scale_) return;
  }
  const double legs_apart = RadToDeg(DirectionAngle(leg_dir[0], leg_dir[1]));
  if (legs_apart > 45.0) {
    out_.warnings.push_back(fmt::format(
        "rest pose is not a standing pose (the legs point {:.0f} degrees apart): sides from names only",
        legs_apart));
    return;
  }
  const Vec3 down = (leg_dir[0] + leg_dir[1]).normalized();
  const double spine_to_legs = RadToDeg(DirectionAngle(up, -down));
  if (spine_to_legs > 50.0) {
    out_.is_humanoid = false;
    out_.warnings.push_back(fmt::format(
        "not a humanoid: in the rest pose the hips-to-head direction is {:.0f} degrees from straight up the legs "
        "(a standing humanoid is near 0; a quadruped near 90)",
        spine_to_legs));
    return;
  }
  out_.geometry_usable = true;
  out_.up = up;
  // Forward cues, in order of reliability.
  Vec3 forward = Vec3::Zero();
  std::string cue;
  for (int s = 0; s < 2; ++s) {
    const int foot = legs_[s].part[kPartEnd], toes = legs_[s].part[kPartExtra];
    if (foot >= 0 && toes >= 0) forward += Horizontal(pos_[toes] - pos_[foot], up);
  }
  if (forward.norm() > 0.01 * scale_) cue = "toes";
  if (cue.empty()) {
    forward.setZero();
    const std::vector<Transform> world = RestWorld(sk_);
    for (int s = 0; s < 2; ++s) {
      const int foot = legs_[s].part[kPartEnd];
      if (foot < 0 || sk_.end_sites.size() <= static_cast<size_t>(foot) || sk_.end_sites[foot].empty()) continue;
      forward += Horizontal(world[foot].rotation * sk_.end_sites[foot][0], up);
    }
    if (forward.norm() > 0.01 * scale_) cue = "foot end sites";
  }
  if (cue.empty()) {
    forward.setZero();
    for (int s = 0; s < 2; ++s) {
      const int hip = legs_[s].part[kPartUpper], knee = legs_[s].part[kPartLower], foot = legs_[s].part[kPartEnd];
      if (hip < 0 || knee < 0 || foot < 0) continue;
      const Vec3 axis = (pos_[foot] - pos_[hip]).normalized();
      const Vec3 rel = pos_[knee] - pos_[hip];
      forward += Horizontal(rel - rel.dot(axis) * axis, up);
    }
    if (forward.norm() > 0.01 * scale_) cue = "knee bend";
  }
  if (cue.empty() && head_ >= 0) {
    forward.setZero();
    for (int j = 0; j < n_; ++j) {
      if (IsClean(j) && info_[j].kind == BoneKind::kEye && IsAncestor(head_, j)) {
        forward += Horizontal(pos_[j] - pos_[head_], up);
      }
    }
    if (forward.norm() > 0.01 * scale_) cue = "eyes";
  }
  if (cue.empty()) return;
  out_.facing_known = true;
  out_.forward = forward.normalized();
  out_.left = up.cross(out_.forward).normalized();
}

// Gives a and b their sides: names first, geometry as a check or a fallback.
void Analyser::ResolveSides(Limb* a, Limb* b, const char* what) {
  const int name_a = BranchSideByNames(a->anchor), name_b = BranchSideByNames(b->anchor);
  int geo_a = -1;
  const int junction = cparent_[a->root];
  if (out_.facing_known && junction >= 0) {
    auto lateral = [&](const Limb& l) {
      double sum = 0.0;
      for (int j : l.chain) sum += (pos_[j] - pos_[junction]).dot(out_.left);
      return sum;
    };
    const double la = lateral(*a), lb = lateral(*b);
    if (std::abs(la - lb) > 0.01 * scale_) geo_a = la > lb ? 0 : 1;
  }
  const bool names_ok = name_a >= 0 && name_b >= 0 && name_a != name_b;
  if (names_ok) {
    a->side = name_a;
    b->side = name_b;
    if (geo_a >= 0 && geo_a != name_a) {
      out_.warnings.push_back(fmt::format(
          "the {} named left/right lie on the other side of the character in the rest pose (facing taken from the "
          "feet/eyes); names kept",
          what));
    }
    return;
  }
  if (geo_a >= 0) {
    a->side = geo_a;
    b->side = 1 - geo_a;
    return;
  }
  out_.warnings.push_back(fmt::format("cannot tell the left from the right {} (no side names, no facing cue): "
                                      "left unmapped",
                                      what));
}

SkeletonRoles Analyser::Run() {
  out_.role.assign(n_, "");
  out_.confidence.assign(n_, 0.0);
  out_.reason.assign(n_, "");
  out_.spine_position.assign(n_, -1.0);
  out_.neck_position.assign(n_, -1.0);
  if (n_ == 0) {
    out_.is_humanoid = false;
    out_.warnings.push_back("not a humanoid: the skeleton is empty");
    return out_;
  }
  BuildCleanTree();
  for (int j = 0; j < n_; ++j) {
    const BoneKind k = info_[j].kind;
    if (excluded_[j]) {
      out_.reason[j] = k == BoneKind::kAccessory || k == BoneKind::kNonHumanoid
                           ? fmt::format("skipped: {} ({})", BoneKindName(k), info_[j].why)
                           : "skipped: inside an accessory/IK subtree";
    } else if (skip_self_[j]) {
      out_.reason[j] = fmt::format("skipped: {} ({})", BoneKindName(k), info_[j].why);
    } else if (k == BoneKind::kExtraKnown || k == BoneKind::kPelvisSide) {
      out_.reason[j] = fmt::format("no profile role: {}", BoneKindName(k));
    }
  }

  // Limbs: named anchors, else mirror pairs.
  int leg_anchor[2] = {NamedAnchor(false, BoneSide::kLeft), NamedAnchor(false, BoneSide::kRight)};
  int arm_anchor[2] = {NamedAnchor(true, BoneSide::kLeft), NamedAnchor(true, BoneSide::kRight)};
  auto independent = [&](int a, int b) { return a >= 0 && b >= 0 && !IsAncestor(a, b) && !IsAncestor(b, a); };
  const bool named_legs = independent(leg_anchor[0], leg_anchor[1]);
  const bool named_arms = independent(arm_anchor[0], arm_anchor[1]);
  int pair_legs[2] = {-1, -1}, pair_arms[2] = {-1, -1};
  const bool mirror = FindMirrorPairs(&pair_legs[0], &pair_legs[1], &pair_arms[0], &pair_arms[1]);
  bool topo_legs = false, topo_arms = false;
  if (!named_legs && mirror) {
    leg_anchor[0] = pair_legs[0];
    leg_anchor[1] = pair_legs[1];
    topo_legs = true;
  }
  if (!named_arms && mirror && !(named_legs && (IsAncestor(pair_arms[0], leg_anchor[0]) ||
                                                IsAncestor(pair_arms[1], leg_anchor[1])))) {
    arm_anchor[0] = pair_arms[0];
    arm_anchor[1] = pair_arms[1];
    topo_arms = true;
  }
  const bool have_legs = named_legs || topo_legs;
  const bool have_arms = named_arms || topo_arms;

  // Head: named, else the end of the central branch above the arm junction.
  head_ = NamedHead(have_arms ? arm_anchor : nullptr);
  if (have_arms) {
    chest_ = head_ >= 0 ? Lca({arm_anchor[0], arm_anchor[1], head_}) : Lca({arm_anchor[0], arm_anchor[1]});
    if (chest_ == arm_anchor[0] || chest_ == arm_anchor[1]) chest_ = -1;
  }
  if (have_legs) {
    const int upper = chest_ >= 0 ? chest_ : head_;
    hips_ = upper >= 0 ? Lca({leg_anchor[0], leg_anchor[1], upper}) : Lca({leg_anchor[0], leg_anchor[1]});
    if (hips_ == leg_anchor[0] || hips_ == leg_anchor[1]) hips_ = -1;
  } else {
    for (int j = 0; j < n_; ++j) {
      if (IsClean(j) && info_[j].kind == BoneKind::kHips && (chest_ < 0 || IsAncestor(j, chest_))) {
        hips_ = j;
        break;
      }
    }
  }
  if (chest_ >= 0 && hips_ >= 0 && !IsAncestor(hips_, chest_)) chest_ = -1;
  if (hips_ < 0) {
    out_.is_humanoid = false;
    out_.warnings.push_back("not a humanoid: no joint where two legs and the upper body meet");
  }

  // Neck and head by topology when the head is not named.
  std::vector<int> neck_path;
  if (chest_ >= 0) {
    if (head_ < 0) {
      int central = -1;
      double best = -1.0;
      for (int c : cchildren_[chest_]) {
        if (IsAncestor(c, arm_anchor[0]) || IsAncestor(c, arm_anchor[1])) continue;
        const BoneKind k = info_[c].kind;
        if (k == BoneKind::kExtraKnown || IsArmKind(k) || IsLegKind(k)) continue;
        const double r = reach_[c] + (pos_[c] - pos_[chest_]).norm();
        if (r > best) {
          best = r;
          central = c;
        }
      }
      if (central >= 0) {
        std::vector<int> path;
        for (int j = central; j >= 0;) {
          path.push_back(j);
          if (cchildren_[j].size() != 1) break;
          j = cchildren_[j][0];
        }
        head_ = path.back();
        if (path.size() >= 2) {
          neck_path.assign(path.begin(), path.end() - 1);
        }
        const std::string why = info_[head_].kind == BoneKind::kNeck
                                    ? fmt::format("topology: end of the neck chain (named like a neck; no joint is "
                                                  "named like a head)")
                                    : "topology: end of the central chain above the arm junction";
        if (info_[head_].kind == BoneKind::kNeck) {
          out_.warnings.push_back(fmt::format("{} is named like a neck joint but ends the neck chain: mapped as Head",
                                              Name(head_)));
        }
        SetRole(head_, "Head", kTopologyConfidence, why);
      }
    } else {
      neck_path = PathDown(chest_, head_);
      if (!neck_path.empty()) neck_path.pop_back();
      SetRole(head_, "Head", kNamedConfidence, fmt::format("name {} ({})", Name(head_), info_[head_].why));
    }
  } else if (head_ >= 0) {
    SetRole(head_, "Head", kNamedConfidence, fmt::format("name {} ({})", Name(head_), info_[head_].why));
    // No arm junction: the neck starts at the first joint named like a neck.
    if (hips_ >= 0 && IsAncestor(hips_, head_)) {
      std::vector<int> path = PathDown(hips_, head_);
      path.pop_back();
      for (size_t i = 0; i < path.size(); ++i) {
        if (info_[path[i]].kind == BoneKind::kNeck) {
          neck_path.assign(path.begin() + i, path.end());
          break;
        }
      }
    }
  }
  {
    // Where the neck bone really starts: a zero-length neck joint (CMU's "Neck" at
    // "Spine1") loses to a named neck joint with length ("Neck1").
    int neck = -1;
    for (int j : neck_path) {
      if (info_[j].kind != BoneKind::kNeck) continue;
      if (neck < 0 || (Coincident(neck) && !Coincident(j))) neck = j;
      if (!Coincident(neck)) break;
    }
    // Positions along the chest-to-head path, for pairing by geometry.
    const int from = chest_ >= 0 ? chest_ : (neck_path.empty() ? -1 : cparent_[neck_path.front()]);
    if (from >= 0 && head_ >= 0 && !neck_path.empty()) {
      double total = 0.0;
      std::vector<double> along;
      int prev = from;
      for (int j : neck_path) {
        total += (pos_[j] - pos_[prev]).norm();
        along.push_back(total);
        prev = j;
      }
      total += (pos_[head_] - pos_[prev]).norm();
      for (size_t i = 0; i < neck_path.size(); ++i) {
        out_.neck_position[neck_path[i]] = total > 0 ? along[i] / total : 0.0;
      }
    }
    if (neck >= 0) {
      SetRole(neck, "Neck", kNamedConfidence, fmt::format("name {} ({})", Name(neck), info_[neck].why));
    } else {
      for (int j : neck_path) {
        if (info_[j].kind == BoneKind::kUnknown && !Coincident(j)) {
          SetRole(j, "Neck", kTopologyConfidence, "topology: first joint between the arm junction and the head");
          break;
        }
      }
    }
  }

  // Trunk: hips, spine, chest, root.
  if (hips_ >= 0) {
    const BoneKind k = info_[hips_].kind;
    std::string why = "topology: lowest common ancestor of both legs and the upper body";
    if (k == BoneKind::kHips) {
      SetRole(hips_, "Hips", kNamedConfidence, fmt::format("name {} ({}) and {}", Name(hips_), info_[hips_].why, why));
    } else {
      SetRole(hips_, "Hips", kTopologyConfidence, why);
    }
    for (int j = 0; j < n_; ++j) {
      if (j != hips_ && IsClean(j) && info_[j].kind == BoneKind::kHips) {
        out_.warnings.push_back(fmt::format(
            "{} is named like the hips, but the legs and the spine meet at {}: mapped {} as Hips (topology wins)",
            Name(j), Name(hips_), Name(hips_)));
      }
    }
    if (k == BoneKind::kRoot || k == BoneKind::kTorso) {
      out_.warnings.push_back(fmt::format("{} is named like a {} joint but is where the legs and the spine meet: "
                                          "mapped as Hips",
                                          Name(hips_), BoneKindName(k)));
    }
    int root = -1;
    for (int a = cparent_[hips_]; a >= 0; a = cparent_[a]) {
      if (info_[a].kind == BoneKind::kRoot) root = a;
    }
    if (root >= 0) SetRole(root, "Root", kNamedConfidence, fmt::format("name {} above the hips", Name(root)));
  }
  if (hips_ >= 0 && (chest_ >= 0 || head_ >= 0)) {
    const int top = chest_ >= 0 ? chest_ : head_;
    std::vector<int> path = PathDown(hips_, top);
    if (chest_ < 0 && !path.empty()) path.pop_back();  // the head itself
    if (chest_ < 0 && !neck_path.empty()) path.resize(path.size() - neck_path.size());
    if (chest_ >= 0 && !path.empty()) path.pop_back();  // the junction
    std::vector<int> spine;
    for (int j : path) {
      const BoneKind kind = info_[j].kind;
      if (Coincident(j)) {
        out_.reason[j] = "zero length (coincides with its parent): no spine role";
        continue;
      }
      if (kind == BoneKind::kExtraKnown || IsArmKind(kind) || IsLegKind(kind)) continue;
      spine.push_back(j);
    }
    std::vector<int> chain = spine;
    if (chest_ >= 0) chain.push_back(chest_);
    double total = 0.0;
    std::vector<double> along;
    int prev = hips_;
    for (int j : chain) {
      total += (pos_[j] - pos_[prev]).norm();
      along.push_back(total);
      prev = j;
    }
    for (size_t i = 0; i < chain.size(); ++i) {
      out_.spine_position[chain[i]] = total > 0 ? along[i] / total : 1.0;
    }
    auto spine_reason = [&](int j, const char* what) {
      return info_[j].kind == BoneKind::kTorso
                 ? fmt::format("name {} ({}), {} on the hips-to-chest path", Name(j), info_[j].why, what)
                 : fmt::format("topology: {} on the hips-to-chest path", what);
    };
    auto spine_conf = [&](int j) {
      return info_[j].kind == BoneKind::kTorso ? kNamedConfidence : kTopologyConfidence;
    };
    if (!spine.empty()) SetRole(spine.front(), "Spine", spine_conf(spine.front()), spine_reason(spine.front(), "first joint"));
    if (spine.size() >= 2 && chest_ >= 0) {
      SetRole(spine.back(), "Chest", spine_conf(spine.back()), spine_reason(spine.back(), "last joint below the arm junction"));
    } else if (spine.size() >= 2) {
      SetRole(spine.back(), "Chest", spine_conf(spine.back()), spine_reason(spine.back(), "last joint below the neck"));
    }
    for (size_t i = 1; i + 1 < spine.size(); ++i) {
      if (out_.reason[spine[i]].empty()) out_.reason[spine[i]] = "extra spine joint between Spine and Chest";
    }
    if (chest_ >= 0) {
      const std::string role = spine.size() >= 2 ? "UpperChest" : "Chest";
      SetRole(chest_, role, spine_conf(chest_) == kNamedConfidence ? kNamedConfidence : kTopologyConfidence,
              info_[chest_].kind == BoneKind::kTorso
                  ? fmt::format("name {} ({}) and topology: where both arms and the neck meet", Name(chest_),
                                info_[chest_].why)
                  : "topology: where both arms and the neck meet");
    }
  }

  // Limb chains.
  auto build_limb = [&](Limb* limb, bool arm, int anchor, int junction) {
    limb->is_arm = arm;
    limb->anchor = anchor;
    if (anchor < 0) return;
    std::vector<int> above = junction >= 0 && IsAncestor(junction, anchor) ? PathDown(junction, anchor)
                                                                           : std::vector<int>{anchor};
    limb->root = above.front();
    std::vector<int> below = MainPath(anchor);
    limb->chain = above;
    limb->chain.insert(limb->chain.end(), below.begin() + 1, below.end());
    if (arm) {
      AssignArmChain(limb);
      AssignPalmAsHand(limb);
    } else {
      AssignLegChain(limb);
    }
  };
  if (have_legs) {
    for (int s = 0; s < 2; ++s) build_limb(&legs_[s], false, leg_anchor[s], hips_);
  }
  if (have_arms) {
    for (int s = 0; s < 2; ++s) build_limb(&arms_[s], true, arm_anchor[s], chest_);
  }
  // IK-style rigs keep feet outside the leg (RobotExpressive: Foot.L under the root).
  for (int s = 0; s < 2 && have_legs; ++s) {
    for (int part : {kPartEnd, kPartExtra}) {
      if (legs_[s].part[part] >= 0 || legs_[s].chain.empty()) continue;
      const BoneKind want = part == kPartEnd ? BoneKind::kFoot : BoneKind::kToes;
      const BoneSide side = info_[legs_[s].anchor].side;
      if (side == BoneSide::kNone) continue;
      for (int j = 0; j < n_; ++j) {
        if (!IsClean(j) || info_[j].kind != want || info_[j].side != side) continue;
        if (!out_.role[j].empty()) continue;
        legs_[s].part[part] = j;
        legs_[s].part_confidence[part] = kResolvedConfidence;
        legs_[s].part_reason[part] =
            fmt::format("name {} ({}), outside the leg chain", Name(j), info_[j].why);
        out_.warnings.push_back(fmt::format("{} is named like a {} but is not below the leg (IK-style rig): mapped "
                                            "by name",
                                            Name(j), kLegParts[part]));
        break;
      }
    }
  }

  ComputeGeometry();
  if (have_legs) ResolveSides(&legs_[0], &legs_[1], "legs");
  if (have_arms) ResolveSides(&arms_[0], &arms_[1], "arms");
  for (Limb* limb : {&legs_[0], &legs_[1], &arms_[0], &arms_[1]}) {
    if (limb->side < 0) continue;
    const std::string side = limb->side == 0 ? "Left" : "Right";
    const bool names_side = BranchSideByNames(limb->anchor) == limb->side;
    for (int part = 0; part < kPartCount; ++part) {
      const int j = limb->part[part];
      if (j < 0) continue;
      const char* base = limb->is_arm ? kArmParts[part] : kLegParts[part];
      std::string reason = limb->part_reason[part];
      double conf = limb->part_confidence[part];
      if (!names_side) {
        reason += "; side from rest geometry";
        conf *= 0.95;
      }
      SetRole(j, side + base, conf, reason);
    }
    // Fingers: named finger joints below the lower arm (RobotExpressive has no hand
    // joint), grouped by finger, ordered by depth.
    if (!limb->is_arm) continue;
    // Quaternius Wizard hangs the thumb off the forearm, beside the fist.
    int base = limb->part[kPartLower];
    if (base < 0) base = limb->part[kPartEnd];
    if (base < 0) continue;
    const BoneSide want = limb->side == 0 ? BoneSide::kLeft : BoneSide::kRight;
    std::vector<int> digits[5];
    for (int j = base + 1; j < n_; ++j) {
      if (!IsClean(j) || info_[j].kind != BoneKind::kFinger || !IsAncestor(base, j)) continue;
      if (info_[j].side != BoneSide::kNone && info_[j].side != want) continue;
      digits[info_[j].finger].push_back(j);
    }
    for (int f = 0; f < 5; ++f) {
      std::stable_sort(digits[f].begin(), digits[f].end(), [&](int a, int b) { return depth_[a] < depth_[b]; });
      for (size_t i = 0; i < digits[f].size(); ++i) {
        const int j = digits[f][i];
        if (i >= 3) {
          out_.reason[j] = "finger joint beyond the third segment: no role";
          continue;
        }
        const std::string role = side + kFingerNames[f] + (f == 0 ? kThumbSegments[i] : kFingerSegments[i]);
        SetRole(j, role, kNamedConfidence, fmt::format("name {} (finger), segment {} of the {}", Name(j), i + 1,
                                                       kFingerNames[f]));
      }
    }
  }

  // Eyes and jaw: named, below the head.
  if (head_ >= 0) {
    for (int j = 0; j < n_; ++j) {
      if (!IsClean(j) || !IsAncestor(head_, j) || !out_.role[j].empty()) continue;
      const BoneKind k = info_[j].kind;
      if (k == BoneKind::kJaw && out_.Find("Jaw") < 0) {
        SetRole(j, "Jaw", kNamedConfidence, fmt::format("name {} (jaw)", Name(j)));
      } else if (k == BoneKind::kEye && info_[j].side != BoneSide::kNone) {
        const std::string role = info_[j].side == BoneSide::kLeft ? "LeftEye" : "RightEye";
        if (out_.Find(role) < 0) {
          SetRole(j, role, kNamedConfidence, fmt::format("name {} (eye)", Name(j)));
        }
      }
    }
  }

  // Named joints that got no role: say why.
  for (int j = 0; j < n_; ++j) {
    if (!out_.role[j].empty() || !out_.reason[j].empty()) continue;
    out_.reason[j] = info_[j].kind == BoneKind::kUnknown
                         ? "no role: name not recognised and not at a topological landmark"
                         : fmt::format("no role: named like {} but not where the hierarchy has that part",
                                       BoneKindName(info_[j].kind));
  }
  if (out_.is_humanoid && !have_legs && !have_arms) {
    out_.is_humanoid = false;
    out_.warnings.push_back("not a humanoid: no pair of legs or arms found");
  }
  ApplyLabels();
  FillEvidence();
  return out_;
}

// Labels from the file (VRM humanBones) are ground truth: each takes its role from
// whichever joint guessed it, and the trunk positions follow the labelled joints.
void Analyser::ApplyLabels() {
  if (hints_.humanoid_label.empty()) return;
  int labelled = 0;
  for (int j = 0; j < n_ && j < static_cast<int>(hints_.humanoid_label.size()); ++j) {
    const std::string& label = hints_.humanoid_label[j];
    if (label.empty()) continue;
    const std::string role = RoleOfVrmLabel(label, hints_.label_source);
    if (role.empty()) {
      out_.warnings.push_back(fmt::format("{}: {} label '{}' is not a humanoid bone this profile knows; ignored",
                                          Name(j), hints_.label_source, label));
      continue;
    }
    ++labelled;
    for (int k = 0; k < n_; ++k) {
      if (k == j || out_.role[k] != role) continue;
      out_.warnings.push_back(fmt::format("{} looked like {} but the {} label puts {} on {}: label kept", Name(k), role,
                                          hints_.label_source, role, Name(j)));
      out_.role[k].clear();
      out_.confidence[k] = 0.0;
      out_.reason[k] = fmt::format("no role: the {} label gives {} to {}", hints_.label_source, role, Name(j));
    }
    if (!out_.role[j].empty() && out_.role[j] != role) {
      out_.warnings.push_back(fmt::format("{}: names and topology say {}, its {} label says {}: label kept", Name(j),
                                          out_.role[j], hints_.label_source, label));
    }
    out_.role[j] = role;
    out_.confidence[j] = 1.0;
    out_.reason[j] = fmt::format("{} label {}", hints_.label_source, label);
  }
  if (labelled == 0) return;
  // Spine and neck positions along the labelled trunk.
  auto path_fractions = [&](int from, int to, std::vector<double>* positions) {
    std::vector<int> path;
    int j = sk_.parents[to];
    for (; j != kNoParent && j != from; j = sk_.parents[j]) path.push_back(j);
    if (j != from) return;  // `to` is not below `from`
    std::reverse(path.begin(), path.end());
    path.push_back(to);
    double total = 0.0;
    std::vector<double> along;
    int prev = from;
    for (int j : path) {
      total += (pos_[j] - pos_[prev]).norm();
      along.push_back(total);
      prev = j;
    }
    for (size_t i = 0; i < path.size(); ++i) (*positions)[path[i]] = total > 0 ? along[i] / total : 1.0;
  };
  const int hips = out_.Find("Hips");
  int top = out_.Find("UpperChest");
  if (top < 0) top = out_.Find("Chest");
  const int head = out_.Find("Head");
  if (hips >= 0 && top >= 0) {
    out_.spine_position.assign(n_, -1.0);
    path_fractions(hips, top, &out_.spine_position);
  }
  if (top >= 0 && head >= 0) {
    out_.neck_position.assign(n_, -1.0);
    path_fractions(top, head, &out_.neck_position);
    out_.neck_position[head] = -1.0;
  }
  if (hips >= 0 && out_.Find("LeftUpperLeg") >= 0 && out_.Find("RightUpperLeg") >= 0) out_.is_humanoid = true;
}

void Analyser::FillEvidence() {
  out_.evidence.assign(n_, JointEvidence());
  for (int j = 0; j < n_; ++j) {
    JointEvidence& e = out_.evidence[j];
    if (j < static_cast<int>(hints_.humanoid_label.size())) e.label = hints_.humanoid_label[j];
    if (info_[j].kind != BoneKind::kUnknown) e.name = fmt::format("{} ({})", BoneKindName(info_[j].kind), info_[j].why);
    e.affix_stripped = info_[j].affix_stripped;
    e.skin = hints_.is_skin_joint.empty() ? "unknown" : NotSkinned(j) ? "not a joint" : "joint";
    const int p = sk_.parents[j];
    e.zero_length = p != kNoParent && (pos_[j] - pos_[p]).norm() < kCoincidentFraction * scale_;
  }
}

}  // namespace

int SkeletonRoles::Find(const std::string& role_name) const {
  for (size_t i = 0; i < role.size(); ++i) {
    if (role[i] == role_name) return static_cast<int>(i);
  }
  return -1;
}

SkeletonRoles AnalyseSkeleton(const Skeleton& skeleton, const SkeletonHints& hints) {
  return Analyser(skeleton, hints).Run();
}

std::vector<std::string> AssignRoles(const Skeleton& skeleton, const SkeletonHints& hints) {
  return AnalyseSkeleton(skeleton, hints).role;
}

}  // namespace bvhfit
