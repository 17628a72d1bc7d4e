// The `map` subcommand as a function (the CLI only parses options): which source bone
// drives which target node (heuristics/mapping.h), as a table or JSON on stdout.
#pragma once

#include <string>

#include "heuristics/mapping.h"
#include "src/rig.h"
#include "src/skeleton.h"

namespace bvhfit::app {

struct MapArgs {
  std::string source;        // .bvh, .gltf or .glb
  std::string target;        // .bvh, .gltf or .glb
  std::string overrides;     // optional `source_name = target_name` file
  bool json = false;
  RigLoadOptions rig;        // --rest bind|node, for glTF sides
};

// Exit codes: 0 mapped; 1 mapped but a side is not a humanoid (the pairs are printed,
// capped in confidence, and the warning says so); 2 bad input (unreadable file, bad
// override line, override naming a joint that does not exist).
// Warnings go to stderr ("bvhfit: warning: ...") and, with --json, into "warnings".
int RunMap(const MapArgs& args);

// The mapping of every command and of bvhfit::api::Map (map, solve, retarget): MapSkeletons
// with the target rig's hints (its humanoid labels and skin) unless `options` already
// carries target hints. `map` adds its source's hints (a glTF source has labels too).
Status MapOntoRig(const Skeleton& source, const Rig& target, MapOptions options, Mapping* out);

// {"pairs":[{"source":i,"source_name":..,"target":j,"target_name":..,"role":..,
//  "confidence":..,"reason":..,"evidence":{"source":E,"target":E,"geometry":".."}}],
//  "unmapped_source":[{"index":i,"name":..}],
//  "unmapped_target":[{"index":j,"name":..}],"warnings":[..]} (one line). E is one side's
// evidence: {"label": VRM label or "", "name": the name rule or "", "affix_stripped":
// the skeleton-wide affix cut, "skin": "joint"|"not a joint"|"unknown", "zero_length"}.
std::string MappingJson(const Skeleton& source, const Skeleton& target, const Mapping& mapping);
// The human-readable table: pairs, then each side's unmapped nodes.
std::string MappingTable(const Skeleton& source, const Skeleton& target, const Mapping& mapping);

}  // namespace bvhfit::app
