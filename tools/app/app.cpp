#include "tools/app/app.h"

#include <cstdio>

namespace bvhfit::app {

int ReportError(const Status& status) {
  std::fprintf(stderr, "bvhfit: %s\n", status.message().c_str());
  return kExitBadInput;
}

}  // namespace bvhfit::app
