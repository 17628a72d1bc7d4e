#include "heuristics/bone_names.h"

#include <algorithm>
#include <cctype>
#include <initializer_list>
#include <map>
#include <set>

namespace bvhfit {
namespace {

bool IsLower(char c) { return std::islower(static_cast<unsigned char>(c)) != 0; }
bool IsUpper(char c) { return std::isupper(static_cast<unsigned char>(c)) != 0; }
bool IsDigit(char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }
bool IsAlpha(char c) { return std::isalpha(static_cast<unsigned char>(c)) != 0; }

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

bool IsAllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), IsDigit);
}

bool Has(const std::vector<std::string>& tokens, std::initializer_list<const char*> words) {
  for (const std::string& t : tokens) {
    for (const char* w : words) {
      if (t == w) return true;
    }
  }
  return false;
}

bool WordIs(const std::string& word, std::initializer_list<const char*> words) {
  for (const char* w : words) {
    if (word == w) return true;
  }
  return false;
}

// Tool and namespace prefixes that carry no anatomy. Returns the rest of the name;
// `kind_hint` is set for prefixes that themselves mean "helper" or "accessory".
std::string StripPrefixes(std::string name, BoneKind* kind_hint, std::string* why) {
  // Namespaces: "mixamorig:Hips", "Character|Hips".
  const size_t colon = name.find_last_of(":|");
  if (colon != std::string::npos && colon + 1 < name.size()) name = name.substr(colon + 1);
  struct Prefix {
    const char* text;
    BoneKind hint;
  };
  static const Prefix kPrefixes[] = {
      {"mixamorig", BoneKind::kUnknown}, {"bip001", BoneKind::kUnknown}, {"bip01", BoneKind::kUnknown},
      {"bip02", BoneKind::kUnknown},     {"character1_", BoneKind::kUnknown},
      {"cc_base_", BoneKind::kUnknown},  {"valvebiped.", BoneKind::kUnknown},
      {"def-", BoneKind::kUnknown},      {"org-", BoneKind::kUnknown},
      {"mch-", BoneKind::kHelper},       {"j_bip_", BoneKind::kUnknown},
      {"j_sec_", BoneKind::kAccessory},  {"j_adj_", BoneKind::kHelper},
      {"c_", BoneKind::kUnknown},        {"b_", BoneKind::kUnknown},
  };
  bool stripped = true;
  while (stripped) {
    stripped = false;
    const std::string lower = Lower(name);
    for (const Prefix& p : kPrefixes) {
      const std::string text = p.text;
      if (!StartsWith(lower, text)) continue;
      // "c_" and "b_" only as a whole prefix; "bip01" alone stays (3ds Max's root).
      std::string rest = name.substr(text.size());
      while (!rest.empty() && (rest[0] == ' ' || rest[0] == '_' || rest[0] == '.' || rest[0] == '-')) {
        rest.erase(0, 1);
      }
      if (rest.empty()) continue;
      if (p.hint != BoneKind::kUnknown) {
        *kind_hint = p.hint;
        *why = std::string("prefix '") + text + "'";
      }
      name = rest;
      stripped = true;
      break;
    }
  }
  return name;
}

// Words a one-letter side may be glued to ("lhip", "rhand", "lknee").
bool IsGluedBodyWord(const std::string& w) {
  static const char* const kWords[] = {
      "hip", "thigh", "upleg", "leg", "knee", "shin", "calf", "ankle", "foot", "toe", "toes", "ball",
      "shoulder", "collar", "clavicle", "arm", "uparm", "upperarm", "forearm", "lowerarm", "elbow", "wrist",
      "hand", "eye", "thumb", "index", "middle", "pinky", "buttock", "shldr", "palm", "fist", "finger"};
  for (const char* k : kWords) {
    if (w == k) return true;
  }
  return false;
}

// Positions where a name may be cut: after a separator, at a camelCase or letter/digit
// change. Returns cut positions in (0, size).
std::vector<size_t> TokenBoundaries(const std::string& name) {
  std::vector<size_t> cuts;
  auto sep = [](char c) { return !IsAlpha(c) && !IsDigit(c); };
  for (size_t i = 1; i < name.size(); ++i) {
    const char a = name[i - 1], b = name[i];
    if ((sep(a) && !sep(b)) || (!sep(a) && sep(b)) || (IsLower(a) && IsUpper(b)) ||
        (!sep(a) && !sep(b) && IsDigit(a) != IsDigit(b))) {
      cuts.push_back(i);
    }
  }
  return cuts;
}

// An affix may be cut when it names no body part and no side.
bool AffixCarriesNothing(const std::string& affix) {
  int alnum = 0, alpha = 0;
  for (char c : affix) {
    alnum += IsAlpha(c) || IsDigit(c) ? 1 : 0;
    alpha += IsAlpha(c) ? 1 : 0;
  }
  if (alnum < 2 || alpha < 1) return false;
  const BoneNameInfo info = AnalyseBoneName(affix);
  if (info.side != BoneSide::kNone) return false;
  return info.kind == BoneKind::kUnknown || info.kind == BoneKind::kContainer || info.kind == BoneKind::kRoot;
}

}  // namespace

NameAffixes DetectCommonAffixes(const std::vector<std::string>& names) {
  NameAffixes out;
  if (names.size() < 3) return out;
  std::map<std::string, int> prefixes, suffixes;
  for (const std::string& name : names) {
    std::set<std::string> p, q;
    for (size_t cut : TokenBoundaries(name)) {
      p.insert(name.substr(0, cut));
      q.insert(name.substr(cut));
    }
    for (const std::string& a : p) ++prefixes[a];
    for (const std::string& a : q) ++suffixes[a];
  }
  auto pick = [&](const std::map<std::string, int>& counts) {
    std::string best;
    for (const auto& [affix, count] : counts) {
      if (2 * count <= static_cast<int>(names.size()) || count < 3) continue;
      if (affix.size() <= best.size() || !AffixCarriesNothing(affix)) continue;
      best = affix;
    }
    return best;
  };
  out.prefix = pick(prefixes);
  out.suffix = pick(suffixes);
  return out;
}

const char* BoneKindName(BoneKind kind) {
  switch (kind) {
    case BoneKind::kUnknown: return "unknown";
    case BoneKind::kContainer: return "container";
    case BoneKind::kRoot: return "root";
    case BoneKind::kHips: return "hips";
    case BoneKind::kTorso: return "torso";
    case BoneKind::kNeck: return "neck";
    case BoneKind::kHead: return "head";
    case BoneKind::kEye: return "eye";
    case BoneKind::kJaw: return "jaw";
    case BoneKind::kShoulder: return "shoulder";
    case BoneKind::kShoulderAmbiguous: return "shoulder (ambiguous)";
    case BoneKind::kUpperArm: return "upper arm";
    case BoneKind::kLowerArm: return "lower arm";
    case BoneKind::kHand: return "hand";
    case BoneKind::kArmGeneric: return "arm joint";
    case BoneKind::kFinger: return "finger";
    case BoneKind::kUpperLeg: return "upper leg";
    case BoneKind::kLowerLeg: return "lower leg";
    case BoneKind::kFoot: return "foot";
    case BoneKind::kToes: return "toes";
    case BoneKind::kLegGeneric: return "leg joint";
    case BoneKind::kPelvisSide: return "pelvis side";
    case BoneKind::kExtraKnown: return "extra";
    case BoneKind::kHelper: return "helper";
    case BoneKind::kAccessory: return "accessory";
    case BoneKind::kNonHumanoid: return "non-humanoid";
  }
  return "?";
}

std::vector<std::string> TokenizeBoneName(const std::string& name) {
  std::vector<std::string> tokens;
  std::string current;
  auto flush = [&]() {
    if (!current.empty()) tokens.push_back(Lower(current));
    current.clear();
  };
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    if (!IsAlpha(c) && !IsDigit(c)) {
      flush();
      continue;
    }
    if (!current.empty()) {
      const char prev = current.back();
      const bool next_lower = i + 1 < name.size() && IsLower(name[i + 1]);
      // camelCase: "upLeg" -> up|Leg; acronym end: "LHip" -> L|Hip; digits apart.
      if ((IsLower(prev) && IsUpper(c)) || (IsUpper(prev) && IsUpper(c) && next_lower) ||
          (IsDigit(prev) != IsDigit(c))) {
        flush();
      }
    }
    current.push_back(c);
  }
  flush();
  return tokens;
}

BoneNameInfo AnalyseBoneName(const std::string& name) {
  BoneNameInfo info;
  info.raw = name;
  BoneKind hint = BoneKind::kUnknown;
  std::string why;
  if (StartsWith(name, "__")) {
    hint = BoneKind::kHelper;  // MHX dummies: "__Clavicle_L" sits above the real "Clavicle_L"
    why = "MHX-style '__' dummy";
  }
  const std::string rest = StripPrefixes(name, &hint, &why);
  std::vector<std::string> raw_tokens = TokenizeBoneName(rest);
  // Second Life's "m" prefix (mPelvis, mHipLeft).
  if (raw_tokens.size() > 1 && raw_tokens[0] == "m") raw_tokens.erase(raw_tokens.begin());

  // Side tokens, and "left"/"right" glued to a lower-case word ("lefthand").
  for (std::string t : raw_tokens) {
    BoneSide side = BoneSide::kNone;
    if (t == "l" || t == "left" || t == "lf") {
      side = BoneSide::kLeft;
      t.clear();
    } else if (t == "r" || t == "right" || t == "rt") {
      side = BoneSide::kRight;
      t.clear();
    } else if (t.size() >= 4 && (t[0] == 'l' || t[0] == 'r') && IsGluedBodyWord(t.substr(1))) {
      side = t[0] == 'l' ? BoneSide::kLeft : BoneSide::kRight;  // "lhip", "rhand"
      t = t.substr(1);
    } else if (t.size() > 4 && StartsWith(t, "left")) {
      side = BoneSide::kLeft;
      t = t.substr(4);
    } else if (t.size() > 5 && StartsWith(t, "right")) {
      side = BoneSide::kRight;
      t = t.substr(5);
    }
    if (side != BoneSide::kNone && info.side == BoneSide::kNone) info.side = side;
    if (t.empty() || t == "c" || t == "center") continue;  // VRM "C" = centre
    if (t == "bend") continue;  // Daz Genesis "lThighBend" is the thigh itself
    info.tokens.push_back(t);
  }
  std::vector<std::string> digit_strings;
  for (const std::string& t : info.tokens) {
    if (IsAllDigits(t)) {
      info.numbers.push_back(std::stoi(t.substr(0, 6)));
      digit_strings.push_back(t);
    } else {
      info.word += t;
    }
  }
  const std::vector<std::string>& T = info.tokens;
  const std::string& W = info.word;
  const bool sided = info.side != BoneSide::kNone;

  auto set = [&](BoneKind kind, const std::string& rule) {
    info.kind = kind;
    info.why = rule;
  };

  if ((W.empty() || W == "bip") && StartsWith(Lower(name), "bip0")) {
    set(BoneKind::kRoot, "3ds Max biped root 'Bip01'");
  } else if (W.size() >= 8 && W.compare(W.size() - 8, 8, "armature") == 0) {
    set(BoneKind::kContainer, "armature node");
  } else if (WordIs(W, {"zup", "yup", "scene", "rootnode"})) {
    set(BoneKind::kContainer, "scene-graph node");
  } else if (hint == BoneKind::kAccessory ||
             Has(T, {"socket", "weapon", "prop", "props", "staff", "sword", "shield", "pad", "ik", "pole",
                     "target", "attach", "attachment", "holster", "camera", "gun", "ctrl", "control", "hair",
                     "skirt", "cape", "cloth", "bag", "pouch", "backpack", "hat"}) ||
             W.find("pole") != std::string::npos || W.find("socket") != std::string::npos) {
    set(BoneKind::kAccessory, hint == BoneKind::kAccessory ? why : "accessory/IK name");
  } else if (hint == BoneKind::kHelper) {
    set(BoneKind::kHelper, why);
  } else if (Has(T, {"nub", "end", "endsite", "site", "twist", "roll", "dummy", "helper", "null", "tip", "adj"}) ||
             W == "hipjoint" || W == "hipsjoint") {
    set(BoneKind::kHelper, W == "hipjoint" ? "zero-length hip helper (CMU 'LHipJoint')" : "helper name");
  } else if (Has(T, {"tail", "wing", "wings", "tentacle", "antenna"})) {
    set(BoneKind::kNonHumanoid, "non-humanoid part");
  } else if (Has(T, {"metacarpal", "metatarsal", "metatarsals", "carpal", "breast", "tongue", "teeth", "tooth",
                     "eyebrow", "brow", "lid", "eyelid", "lip", "cheek", "nose", "ear", "oris", "levator",
                     "risorius", "temporalis", "oculi", "orbicularis", "special", "face",
                     "fingerbase", "skull"}) || W == "fingerbase" ||
             (W == "palm" && !info.numbers.empty()) ||
             ((W == "toe" || W == "toes") && info.numbers.size() >= 2)) {
    set(BoneKind::kExtraKnown, "known non-profile bone");
  } else if (W == "fingers" && info.numbers.empty()) {
    // CMU's "LFingers": one bone for all four fingers, which moves as the middle one.
    set(BoneKind::kFinger, "one bone for all fingers (the middle finger)");
    info.finger = 2;
  } else if (Has(T, {"thumb", "index", "pointer", "middle", "mid", "ring", "pinky", "pinkie", "little"}) ||
             (Has(T, {"finger"}) && !info.numbers.empty())) {
    set(BoneKind::kFinger, "finger name");
    if (Has(T, {"thumb"})) info.finger = 0;
    else if (Has(T, {"index", "pointer"})) info.finger = 1;
    else if (Has(T, {"middle", "mid"})) info.finger = 2;
    else if (Has(T, {"ring"})) info.finger = 3;
    else if (Has(T, {"pinky", "pinkie", "little"})) info.finger = 4;
    else if (info.numbers.size() >= 2) {
      info.finger = info.numbers[0] - 1;  // MakeHuman "finger2-1": 1-based finger, then segment
    } else {
      info.finger = digit_strings[0][0] - '0';  // 3ds Max "Finger0", "Finger01": 0-based finger
    }
    if (info.finger < 0 || info.finger > 4) set(BoneKind::kExtraKnown, "finger number out of range");
  } else if (Has(T, {"eye"})) {
    set(BoneKind::kEye, "eye");
  } else if (Has(T, {"jaw"})) {
    set(BoneKind::kJaw, "jaw");
  } else if (Has(T, {"head"})) {
    set(BoneKind::kHead, "head");
  } else if (Has(T, {"neck"}) || StartsWith(W, "neck")) {
    set(BoneKind::kNeck, "neck");
  } else if (Has(T, {"collar", "clavicle", "clav", "collarbone"}) || WordIs(W, {"collar", "clavicle"})) {
    set(BoneKind::kShoulder, "collar/clavicle");
  } else if (Has(T, {"shoulder"}) || W == "shoulder") {
    set(BoneKind::kShoulderAmbiguous, "'shoulder' (clavicle or upper arm by chain)");
  } else if (Has(T, {"arm", "uparm", "upperarm", "lowarm", "lowerarm", "loarm", "forearm", "shldr", "humerus",
                     "bicep", "elbow", "radius", "ulna"}) ||
             WordIs(W, {"upperarm", "uparm", "lowerarm", "lowarm", "loarm", "forearm"})) {
    const bool upper = Has(T, {"up", "upper", "uparm", "upperarm", "shldr", "humerus", "bicep"}) ||
                       WordIs(W, {"upperarm", "uparm"});
    const bool lower = Has(T, {"lo", "low", "lower", "fore", "forearm", "lowarm", "lowerarm", "loarm", "elbow",
                               "radius", "ulna"}) ||
                       WordIs(W, {"lowerarm", "lowarm", "loarm", "forearm"});
    if (lower && !upper) set(BoneKind::kLowerArm, "lower arm/forearm/elbow");
    else if (Has(T, {"joint"}) && !upper) set(BoneKind::kArmGeneric, "numbered arm joint");
    else set(BoneKind::kUpperArm, "upper arm/arm/shldr");
  } else if (Has(T, {"hand", "wrist", "palm", "fist", "manus"})) {
    set(BoneKind::kHand, "hand/wrist/palm");
  } else if (Has(T, {"buttock", "glute", "gluteus"}) || (Has(T, {"pelvis"}) && sided)) {
    set(BoneKind::kPelvisSide, "pelvis side/buttock");
  } else if (Has(T, {"thigh", "upleg", "upperleg", "femur"}) || WordIs(W, {"upleg", "upperleg", "thigh"}) ||
             (Has(T, {"hip"}) && sided)) {
    set(BoneKind::kUpperLeg, Has(T, {"hip"}) ? "sided 'hip' (Biovision/SL thigh)" : "thigh/upper leg");
  } else if (Has(T, {"leg", "lowleg", "lowerleg", "loleg", "shin", "calf", "knee", "shank", "tibia", "crus"}) ||
             WordIs(W, {"lowerleg", "lowleg", "loleg"})) {
    const bool upper = Has(T, {"up", "upper"});
    if (upper) set(BoneKind::kUpperLeg, "upper leg");
    else if (Has(T, {"joint"}) && !Has(T, {"lo", "low", "lower"})) set(BoneKind::kLegGeneric, "numbered leg joint");
    else set(BoneKind::kLowerLeg, "leg/shin/calf/knee");
  } else if (Has(T, {"foot", "ankle"})) {
    set(BoneKind::kFoot, "foot/ankle");
  } else if (Has(T, {"toe", "toes", "toebase", "ball"}) || W == "toebase") {
    set(BoneKind::kToes, "toe/ball");
  } else if (Has(T, {"root", "reference", "master", "cog"}) || W == "jointroot" || W == "rootjoint") {
    set(BoneKind::kRoot, "root name");
  } else if ((Has(T, {"hips", "hip", "pelvis"}) && !sided) || W == "hips") {
    set(BoneKind::kHips, "hips/pelvis");
  } else if (Has(T, {"spine", "chest", "upperchest", "abdomen", "ab", "abs", "torso", "back", "lowerback",
                     "waist", "belly", "stomach", "thorax", "ribcage", "body", "lowerspine", "upperspine"}) ||
             StartsWith(W, "spine") || StartsWith(W, "abdomen") || StartsWith(W, "chest")) {
    set(BoneKind::kTorso, "spine/chest/abdomen/torso");
  }
  info.weak = info.kind == BoneKind::kLowerLeg && W == "leg";
  info.control = Has(T, {"ik", "ctrl", "ctl", "control", "controller", "pole", "target", "master", "handle",
                         "locator", "driver", "mch"}) ||
                 W.find("ctrl") != std::string::npos || W.find("pole") != std::string::npos ||
                 StartsWith(Lower(name), "mch-");
  return info;
}

BoneNameInfo AnalyseBoneName(const std::string& name, const NameAffixes& affixes) {
  std::string rest = name;
  std::string cut;
  if (!affixes.prefix.empty() && rest.size() > affixes.prefix.size() && StartsWith(rest, affixes.prefix)) {
    // Known tool prefixes with their own meaning (MCH-, J_Sec_) keep theirs when they
    // already cut as much.
    BoneKind hint = BoneKind::kUnknown;
    std::string why;
    if (StripPrefixes(rest, &hint, &why).size() > rest.size() - affixes.prefix.size()) {
      rest = rest.substr(affixes.prefix.size());
      cut = affixes.prefix;
    }
  }
  if (!affixes.suffix.empty() && rest.size() > affixes.suffix.size() &&
      rest.compare(rest.size() - affixes.suffix.size(), affixes.suffix.size(), affixes.suffix) == 0) {
    rest = rest.substr(0, rest.size() - affixes.suffix.size());
    cut += cut.empty() ? affixes.suffix : " and " + affixes.suffix;
  }
  BoneNameInfo info = AnalyseBoneName(rest);
  info.raw = name;
  info.affix_stripped = cut;
  return info;
}

}  // namespace bvhfit
