// A source and target solved with retarget's defaults, for tests that need the solved pair
// (cfg, options, loaded inputs) rather than the command's files.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "tools/app/app_solve.h"

namespace bvhfit::testing {

inline app::SolvedPair SolveWithRetargetDefaults(const std::string& source, const std::string& target) {
  app::SolveArgs args;  // retarget's defaults
  args.source = source;
  args.target = target;
  app::SolvedPair solved;
  const Status s = app::LoadAndSolve(args, &solved);
  EXPECT_TRUE(s.ok()) << s.message();
  return solved;
}

}  // namespace bvhfit::testing
