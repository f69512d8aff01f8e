// `phevsim farm FARM.pbtxt`: the command line of a farm run (orchestrator/dds/farm.h).
#pragma once

#include <string>
#include <vector>

#include "orchestrator/dds/farm.h"

namespace phevsim {

// Exit status (plant/common/error.h): 0 all done, 6 when some scenario failed; throws
// Error on a bad command line or farm file (2), input (3), output (4), a farm that could
// not run (5).
int farm_command(const std::vector<std::string>& args);
// Parses the args after `phevsim farm` into `request`; false when --help was printed.
bool parse_farm_args(const std::vector<std::string>& args, FarmRequest* request);

}  // namespace phevsim
