// The one exception type of phevsim (docs/architecture.md rule 5).
#pragma once

#include <stdexcept>
#include <string>

namespace phevsim {

// What kind of failure; the command line maps it to an exit status.
enum class ErrorCode {
  kConfig = 2,   // a configuration file is wrong (syntax, field, range, missing file)
  kInput = 2,    // an input data file (cycle, map, table) is wrong
  kIo = 3,       // a file could not be written
  kRuntime = 4,  // a simulation could not go on
};

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }
  int exit_status() const { return static_cast<int>(code_); }

 private:
  ErrorCode code_;
};

}  // namespace phevsim
