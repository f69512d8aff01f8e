#include "services/scenario_host.h"

#include <spdlog/spdlog.h>

namespace phevsim::services {

void warn_not_hosted(const char* role_name, const char* sample_name, const std::string& scenario_id) {
  spdlog::warn("rejected a {} of scenario '{}', which this {} does not host", sample_name, scenario_id, role_name);
}

std::string load_failure(const char* role_name, const std::exception& e) {
  return std::string(role_name) + " cannot load the scenario: " + e.what();
}

}  // namespace phevsim::services
