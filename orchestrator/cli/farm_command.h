// `phevsim farm FARM.pbtxt`: the command line of a farm run (orchestrator/dds/farm.h).
#pragma once

#include <string>
#include <vector>

namespace phevsim {

// Exit status: 0 all done, 3 when some scenario failed; 2 bad input.
int farm_command(const std::vector<std::string>& args);

}  // namespace phevsim
