// `phevsim controllers`: the energy managers a scenario can name (controller.name),
// one line each, from the registry (controller/energy_manager.h).
#pragma once

#include <string>
#include <vector>

namespace phevsim {

// Prints "NAME  description" per controller; returns the exit status. Throws
// Error(kConfig) on any argument but -h / --help.
int controllers_command(const std::vector<std::string>& args);
std::string controllers_usage();

}  // namespace phevsim
