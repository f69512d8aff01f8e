// phevsim: the command line.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "orchestrator/cli/controllers_command.h"
#include "orchestrator/cli/cycle_command.h"
#include "orchestrator/cli/farm_command.h"
#include "orchestrator/cli/predictor_command.h"
#include "orchestrator/cli/procedure_command.h"
#include "orchestrator/cli/results_command.h"
#include "orchestrator/cli/run_command.h"
#include "orchestrator/cli/security_command.h"
#include "orchestrator/cli/vehicle_command.h"
#include "orchestrator/dashboard/dashboard.h"
#include "orchestrator/studies/rank.h"
#include "orchestrator/studies/reproduce.h"
#include "plant/common/error.h"
#include "services/service_common.h"

namespace {

std::string usage() {
  return "usage: phevsim COMMAND [args]\n"
         "\n"
         "Simulation of a series-parallel plug-in hybrid (Mitsubishi Outlander PHEV class)\n"
         "and its energy management.\n"
         "\n"
         "commands:\n"
         "  run SCENARIO.pbtxt      run one scenario; writes trace.csv and summary.json\n"
         "  plant                   DDS service: the vehicle of every scenario it is given\n"
         "  controller              DDS service: the energy manager of every scenario\n"
         "  logger                  DDS service: writes trace.csv and summary.json of every scenario\n"
         "  farm FARM.pbtxt         run a sweep of scenarios on workers; one table of results\n"
         "  worker                  DDS service: hosts many farm scenarios at once\n"
         "  monitor                 live view of every run and farm on the DDS domain (read-only)\n"
         "  dashboard               the live view and finished results in a browser (HTTP, WebSocket)\n"
         "  security init DIR       DDS Security: a CA, identities, governance and permissions\n"
         "  controllers             the energy managers a scenario can name, one line each\n"
         "  cycle list              the drive cycles shipped with phevsim\n"
         "  cycle stats CYCLE...    distance, times, speeds and stops of cycles (paper Table 2)\n"
         "  cycle import FILE       a recorded drive (CSV, GPX) made a library cycle\n"
         "  vehicle show FILE       a vehicle as simulated, every value and where it came from\n"
         "  predictor dataset|train the EV-mode SOC forecaster: training data, training\n"
         "  rank CYCLE...           every controller against the dynamic-programming optimum\n"
         "  reproduce               the paper's section 5 as a farm, and the report docs/reproduction.md\n"
         "  procedure wltp|epa VEH  the official PHEV test procedures: weighted fuel, ranges, label\n"
         "  compare RUN_DIR...      finished runs' figures side by side, with differences\n"
         "  plot RUN_DIR... --out F finished runs overlaid: speed, SOC, powers, fuel, emissions\n"
         "  help                    this text\n"
         "\n"
         "`phevsim COMMAND --help` describes each command. Run-time data (cycles, maps,\n"
         "vehicles) is read from $PHEVSIM_DATA_DIR, else from the source tree. Paths in a\n"
         "scenario, vehicle or farm file are relative to that file (a farm's output_directory\n"
         "excepted); paths on the command line to the working directory.\n"
         "\n"
         "exit status (every command):\n" +
         phevsim::exit_status_table_text();
}

// Leaves without static destructors: Fast DDS' teardown waits 1-2 s for its own
// threads after every participant is already deleted (measured), which would be
// paid by every DDS run and service stop. Output is flushed first.
[[noreturn]] void leave(int status) {
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
  spdlog::shutdown();
  std::_Exit(status);
}

int dispatch(const std::string& command, const std::vector<std::string>& rest) {
  if (command == "run") return phevsim::run_command(rest);
  if (command == "controllers") return phevsim::controllers_command(rest);
  if (command == "cycle") return phevsim::run_cycle_command(rest);
  if (command == "vehicle") return phevsim::run_vehicle_command(rest);
  if (command == "plant") return phevsim::services::plant_main(rest);
  if (command == "controller") return phevsim::services::controller_main(rest);
  if (command == "logger") return phevsim::services::logger_main(rest);
  if (command == "monitor") return phevsim::services::monitor_main(rest);
  if (command == "dashboard") return phevsim::dashboard::dashboard_command(rest);
  if (command == "worker") return phevsim::services::worker_main(rest);
  if (command == "farm") return phevsim::farm_command(rest);
  if (command == "security") return phevsim::security_command(rest);
  if (command == "rank") return phevsim::rank_command(rest);
  if (command == "reproduce") return phevsim::reproduce_command(rest);
  if (command == "predictor") return phevsim::run_predictor_command(rest);
  if (command == "procedure") return phevsim::procedure_command(rest);
  if (command == "compare") return phevsim::compare_command(rest);
  if (command == "plot") return phevsim::plot_command(rest);
  std::cerr << "phevsim: error: unknown command '" << command << "'; see 'phevsim --help'\n";
  return phevsim::exit_code(phevsim::ExitStatus::kConfig);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "help" || args[0] == "--help" || args[0] == "-h") {
    std::cout << usage();
    return phevsim::exit_code(args.empty() ? phevsim::ExitStatus::kConfig : phevsim::ExitStatus::kOk);
  }
  const std::string command = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  try {
    // The test hook of tests/orchestrator/cli/exit_codes_test.cpp: an exception that is
    // not an Error, as a bug would throw, to check its exit status.
    if (std::getenv("PHEVSIM_TEST_INTERNAL_ERROR") != nullptr) {
      throw std::logic_error("PHEVSIM_TEST_INTERNAL_ERROR is set");
    }
    leave(dispatch(command, rest));
  } catch (const phevsim::Error& e) {
    std::cerr << "phevsim: error: " << e.what() << "\n";
    leave(e.exit_status());
  } catch (const std::exception& e) {
    std::cerr << "phevsim: internal error: " << e.what() << "\n";
    leave(phevsim::exit_code(phevsim::ExitStatus::kInternal));
  }
}
