// libFuzzer target: ParseMapOverrides (`source = target` lines, '#' comments).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "heuristics/mapping.h"

// tests/badinput_regressions_test.cpp includes this file with BVHFIT_FUZZ_ENTRY renamed to
// replay every kept crash input through exactly these checks.
#ifndef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY LLVMFuzzerTestOneInput
#endif

extern "C" int BVHFIT_FUZZ_ENTRY(const std::uint8_t* data, std::size_t size) {
  using namespace bvhfit;
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<MapOverride> overrides;
  const Status status = ParseMapOverrides(text, "fuzz.map", &overrides);
  if (!status.ok()) {
    if (status.message().empty()) std::abort();
    return 0;
  }
  int previous_line = 0;
  for (const MapOverride& o : overrides) {
    // Every accepted override names both sides and a line that exists, in file order.
    if (o.source_name.empty() || o.target_name.empty()) std::abort();
    if (o.line_number <= previous_line) std::abort();
    previous_line = o.line_number;
  }
  return 0;
}
