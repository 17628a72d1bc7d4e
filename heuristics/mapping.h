// Which source bone drives which target node: name heuristics plus topology.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "src/skeleton.h"
#include "src/status.h"

namespace bvhfit {

struct BonePair {
  int source = -1;           // source joint index
  int target = -1;           // target node index
  std::string role;          // canonical humanoid role, e.g. "LeftUpperLeg"
  double confidence = 0.0;   // 0..1
  std::string reason;        // "name pattern ...", "topology ...", "override"
};

struct Mapping {
  std::vector<BonePair> pairs;      // sorted by target index
  std::vector<int> unmapped_source;
  std::vector<int> unmapped_target;
  std::vector<std::string> warnings; // conflicts between names and topology, non-humanoids
  bool source_is_humanoid = true;
  bool target_is_humanoid = true;
};

// `source_name = target_name` per line, '#' comments. Errors name the line.
struct MapOverride {
  std::string source_name;
  std::string target_name;
  int line_number = 0;
};
Status ReadMapOverrides(const std::string& path, std::vector<MapOverride>* out);
Status ParseMapOverrides(const std::string& text, const std::string& file_name, std::vector<MapOverride>* out);

struct MapOptions {
  std::vector<MapOverride> overrides;  // win over every guess
};

Status MapSkeletons(const Skeleton& source, const Skeleton& target, const MapOptions& options,
                    Mapping* out);

}  // namespace bvhfit
