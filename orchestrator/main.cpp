// phevsim: the command line.
#include <iostream>
#include <string>
#include <vector>

#include "orchestrator/cycle_command.h"
#include "orchestrator/run_command.h"
#include "plant/error.h"

namespace {

const char* kUsage =
    "usage: phevsim COMMAND [args]\n"
    "\n"
    "Simulation of a series-parallel plug-in hybrid (Mitsubishi Outlander PHEV class)\n"
    "and its energy management.\n"
    "\n"
    "commands:\n"
    "  run SCENARIO.pbtxt      run one scenario; writes trace.csv and summary.json\n"
    "  cycle list              the drive cycles shipped with phevsim\n"
    "  cycle stats CYCLE...    distance, times, speeds and stops of cycles (paper Table 2)\n"
    "  help                    this text\n"
    "\n"
    "`phevsim COMMAND --help` describes each command. Run-time data (cycles, maps,\n"
    "vehicles) is read from $PHEVSIM_DATA_DIR, else from the source tree.\n";

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "help" || args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string command = args[0];
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  try {
    if (command == "run") return phevsim::run_command(rest);
    if (command == "cycle") return phevsim::run_cycle_command(rest);
    std::cerr << "phevsim: unknown command '" << command << "'\n" << kUsage;
    return 2;
  } catch (const phevsim::Error& e) {
    std::cerr << "phevsim: error: " << e.what() << "\n";
    return e.exit_status();
  } catch (const std::exception& e) {
    std::cerr << "phevsim: internal error: " << e.what() << "\n";
    return 70;
  }
}
