// The one exception type of phevsim and the exit statuses of the `phevsim` program
// (docs/architecture.md rule 5).
#pragma once

#include <array>
#include <initializer_list>
#include <stdexcept>
#include <string>

namespace phevsim {

// Every exit status of `phevsim`, each one meaning. `phevsim --help` prints this table
// and docs/user-guide.md carries the same one (tests/orchestrator/cli/exit_codes_test.cpp
// compares them and produces each status with a real command).
enum class ExitStatus : int {
  kOk = 0,
  kConfig = 2,           // the command line or a configuration file is wrong
  kInput = 3,            // an input data file is wrong
  kIo = 4,               // an output file could not be written
  kRunFailed = 5,        // a run failed: the cycle not followed, a service lost, could not run
  kScenariosFailed = 6,  // a farm ran, but some of its scenarios failed (see its table)
  kNothingSeen = 7,      // `monitor --once`: no running scenario or farm seen in time
  kInternal = 70,        // an internal error of phevsim (a bug: please report it)
};

struct ExitStatusRow {
  ExitStatus status;
  const char* meaning;
};

// The table, in the order printed; each meaning fits one line of `phevsim --help`.
inline constexpr std::array<ExitStatusRow, 8> kExitStatusTable = {{
    {ExitStatus::kOk, "done"},
    {ExitStatus::kConfig,
     "bad configuration: the command line, a scenario, vehicle or farm file, a locked output folder"},
    {ExitStatus::kInput, "bad input data: a cycle (unknown name or broken file), map, table, dataset, model"},
    {ExitStatus::kIo, "an output file or folder could not be written"},
    {ExitStatus::kRunFailed, "the run failed: cycle not followed (files written), service lost, could not run"},
    {ExitStatus::kScenariosFailed, "some scenarios of a farm failed (each marked in the farm table)"},
    {ExitStatus::kNothingSeen, "monitor --once saw no running scenario or farm within --duration"},
    {ExitStatus::kInternal, "internal error (a bug of phevsim: please report it)"},
}};

inline constexpr int exit_code(ExitStatus s) { return static_cast<int>(s); }

// What kind of failure; the command line exits with the status of the same name.
enum class ErrorCode {
  kConfig = exit_code(ExitStatus::kConfig),      // the command line or a configuration file is wrong
  kInput = exit_code(ExitStatus::kInput),        // an input data file (cycle, map, table) is wrong
  kIo = exit_code(ExitStatus::kIo),              // a file could not be written
  kRuntime = exit_code(ExitStatus::kRunFailed),  // a simulation could not go on
};

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }
  int exit_status() const { return static_cast<int>(code_); }

 private:
  ErrorCode code_;
};

// The exit-status table as printed by `phevsim --help` and in docs/user-guide.md:
// one line per status, "  N  meaning" (the docs hold the same lines in a code block).
std::string exit_status_table_text();
// The lines of the table for the statuses one command can end with (its --help), after
// "exit status:".
std::string exit_status_lines(std::initializer_list<ExitStatus> statuses);

}  // namespace phevsim
