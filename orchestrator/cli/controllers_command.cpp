#include "orchestrator/cli/controllers_command.h"

#include <algorithm>
#include <cstring>
#include <iostream>

#include "controller/energy_manager.h"
#include "orchestrator/core/command_line.h"
#include "plant/common/error.h"

namespace phevsim {

std::string controllers_usage() {
  return "usage: phevsim controllers\n"
         "\n"
         "Lists the energy managers a scenario can name in controller.name, one line each.\n"
         "A controller's parameters go in the block of the same name, e.g.\n"
         "  controller { name: \"ecms\" ecms { soc_feedback_gain: 2 } }\n"
         "(every field, its unit and range: idl/controllers.proto). A block of a controller\n"
         "that is not the one named is rejected.\n"
         "\n" +
         exit_status_lines({ExitStatus::kOk, ExitStatus::kConfig});
}

int controllers_command(const std::vector<std::string>& args) {
  CLI::App app;
  if (!parse_command_line(app, args, "controllers", controllers_usage())) return exit_code(ExitStatus::kOk);
  size_t width = 0;
  for (const EnergyManagerInfo& m : energy_managers()) width = std::max(width, std::strlen(m.name));
  for (const EnergyManagerInfo& m : energy_managers()) {
    std::cout << m.name << std::string(width - std::strlen(m.name) + 2, ' ') << m.description << '\n';
  }
  return exit_code(ExitStatus::kOk);
}

}  // namespace phevsim
