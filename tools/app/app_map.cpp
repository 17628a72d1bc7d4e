#include "tools/app/app_map.h"

#include <cmath>
#include <cstdio>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "tools/app/app.h"

namespace bvhfit::app {

using OrderedJson = nlohmann::ordered_json;

std::string MappingJson(const Skeleton& source, const Skeleton& target, const Mapping& mapping) {
  OrderedJson pairs = OrderedJson::array();
  for (const BonePair& p : mapping.pairs) {
    OrderedJson o;
    o["source"] = p.source;
    o["source_name"] = source.names[p.source];
    o["target"] = p.target;
    o["target_name"] = target.names[p.target];
    o["role"] = p.role;
    o["confidence"] = std::round(p.confidence * 1000.0) / 1000.0;
    o["reason"] = p.reason;
    // What decided the pair, per side; added keys only, the ones above keep their meaning.
    auto side = [](const JointEvidence& e) {
      OrderedJson j;
      j["label"] = e.label;
      j["name"] = e.name;
      j["affix_stripped"] = e.affix_stripped;
      j["skin"] = e.skin;
      j["zero_length"] = e.zero_length;
      return j;
    };
    OrderedJson evidence;
    evidence["source"] = side(p.source_evidence);
    evidence["target"] = side(p.target_evidence);
    evidence["geometry"] = p.geometry;
    o["evidence"] = std::move(evidence);
    pairs.push_back(std::move(o));
  }
  auto unmapped = [](const Skeleton& sk, const std::vector<int>& joints) {
    OrderedJson a = OrderedJson::array();
    for (int j : joints) {
      OrderedJson o;
      o["index"] = j;
      o["name"] = sk.names[j];
      a.push_back(std::move(o));
    }
    return a;
  };
  OrderedJson root;
  root["pairs"] = std::move(pairs);
  root["unmapped_source"] = unmapped(source, mapping.unmapped_source);
  root["unmapped_target"] = unmapped(target, mapping.unmapped_target);
  root["warnings"] = mapping.warnings;
  // Names come from files: replace invalid UTF-8 rather than throw.
  return root.dump(-1, ' ', false, OrderedJson::error_handler_t::replace) + "\n";
}

std::string MappingTable(const Skeleton& source, const Skeleton& target, const Mapping& mapping) {
  std::string out = fmt::format("{:>4} {:<24} {:>4} {:<24} {:<24} {:>5}  {}\n", "src", "source name", "tgt",
                                "target name", "role", "conf", "reason");
  for (const BonePair& p : mapping.pairs) {
    out += fmt::format("{:>4} {:<24} {:>4} {:<24} {:<24} {:>5.2f}  {}\n", p.source, source.names[p.source], p.target,
                       target.names[p.target], p.role.empty() ? "(chain)" : p.role, p.confidence, p.reason);
  }
  auto list = [](const char* title, const Skeleton& sk, const std::vector<int>& joints) {
    std::string s = fmt::format("\nunmapped {} ({}):\n", title, joints.size());
    for (int j : joints) s += fmt::format("{:>4} {}\n", j, sk.names[j]);
    return s;
  };
  out += list("source", source, mapping.unmapped_source);
  out += list("target", target, mapping.unmapped_target);
  return out;
}

Status MapOntoRig(const Skeleton& source, const Rig& target, MapOptions options, Mapping* out) {
  if (options.target_hints.humanoid_label.empty() && options.target_hints.is_skin_joint.empty()) {
    options.target_hints = HintsFromRig(target);
  }
  return MapSkeletons(source, target.skeleton, options, out);
}

int RunMap(const MapArgs& args) {
  Rig source, target;
  if (Status s = LoadRig(args.source, args.rig, &source); !s) return ReportError(s);
  if (Status s = LoadRig(args.target, args.rig, &target); !s) return ReportError(s);
  MapOptions options;
  options.source_hints = HintsFromRig(source);
  if (!args.overrides.empty()) {
    if (Status s = ReadMapOverrides(args.overrides, &options.overrides); !s) return ReportError(s);
  }
  Mapping mapping;
  if (Status s = MapOntoRig(source.skeleton, target, options, &mapping); !s) return ReportError(s);
  for (const std::string& w : mapping.warnings) std::fprintf(stderr, "bvhfit: warning: %s\n", w.c_str());
  const std::string text = args.json ? MappingJson(source.skeleton, target.skeleton, mapping)
                                     : MappingTable(source.skeleton, target.skeleton, mapping);
  std::fwrite(text.data(), 1, text.size(), stdout);
  std::fflush(stdout);
  return mapping.source_is_humanoid && mapping.target_is_humanoid ? kExitOk : kExitCheckFailed;
}

}  // namespace bvhfit::app
