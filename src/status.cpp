#include "src/status.h"

#include <fmt/format.h>

namespace bvhfit {

Status Status::AtLocation(const std::string& file, int line, int column, const std::string& message) {
  if (line <= 0) return Error(fmt::format("{}: {}", file, message));
  if (column <= 0) return Error(fmt::format("{}:{}: {}", file, line, message));
  return Error(fmt::format("{}:{}:{}: {}", file, line, column, message));
}

}  // namespace bvhfit
