// libFuzzer target: ParseCfg on arbitrary bytes; on success, write -> parse must round trip.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "cfg/cfg.h"

// tests/badinput_regressions_test.cpp includes this file with BVHFIT_FUZZ_ENTRY renamed to
// replay every kept crash input through exactly these checks.
#ifndef BVHFIT_FUZZ_ENTRY
#define BVHFIT_FUZZ_ENTRY LLVMFuzzerTestOneInput
#endif

extern "C" int BVHFIT_FUZZ_ENTRY(const std::uint8_t* data, std::size_t size) {
  using namespace bvhfit;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Cfg cfg;
  const Status status = ParseCfg(text, "fuzz.cfg", &cfg);
  if (!status.ok()) {
    if (status.message().empty()) std::abort();
    return 0;
  }
  const std::string written = WriteCfg(cfg);
  Cfg again;
  const Status reread = ParseCfg(written, "rewritten.cfg", &again);
  if (!reread.ok()) {
    std::fprintf(stderr, "re-read failed: %s\n", reread.message().c_str());
    std::abort();
  }
  if (again.lines.size() != cfg.lines.size()) std::abort();
  for (std::size_t i = 0; i < cfg.lines.size(); ++i) {
    if (again.lines[i].source != cfg.lines[i].source || again.lines[i].target != cfg.lines[i].target) std::abort();
  }
  return 0;
}
