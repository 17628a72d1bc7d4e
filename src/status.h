// Errors for bad data (tier 2 of STYLE.md): a status naming file, line, column and what
// was expected. Programmer errors assert instead; the CLI prints the message, exits 2.
#pragma once

#include <string>
#include <utility>

namespace bvhfit {

class Status {
 public:
  Status() = default;  // OK
  static Status Ok() { return Status(); }
  static Status Error(std::string message) { return Status(std::move(message)); }
  // "file:line:column: message" (line/column 1-based; 0 omits them).
  static Status AtLocation(const std::string& file, int line, int column, const std::string& message);

  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  const std::string& message() const { return message_; }

 private:
  explicit Status(std::string message) : failed_(true), message_(std::move(message)) {}
  bool failed_ = false;
  std::string message_;
};

}  // namespace bvhfit
