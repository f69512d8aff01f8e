// The hosting of scenarios that the plant, controller and logger services share
// (docs/dds-interface.md): ScenarioControl START loads a scenario, STOP frees it, and
// each scenario is reported READY, STOPPED or FAILED through the StatusReporter. The
// service keeps only what it does per step; like every DDS input, the controls are
// drained by the service's own thread (docs/architecture.md rule 2).
#pragma once

#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "phevsim_dds.h"
#include "services/convert.h"
#include "services/node.h"
#include "services/service_common.h"

namespace phevsim::services {

// Logs a sample of a scenario the service does not host ("rejected a tick of scenario
// 'x', which this plant does not host").
void warn_not_hosted(const char* role_name, const char* sample_name, const std::string& scenario_id);
// The FAILED detail of a START that could not be hosted.
std::string load_failure(const char* role_name, const std::exception& e);

// Hosted: the service's state of one scenario, with a `bool ready` member (false until
// the service announced READY for it).
template <typename Hosted>
class ScenarioHost {
 public:
  // Builds the state of a START; throws (any std::exception) when the scenario cannot be
  // hosted: the scenario is then reported FAILED and not hosted.
  using Load = std::function<std::unique_ptr<Hosted>(const dds::ScenarioControl& start)>;
  // Frees what the service keeps of a stopped scenario besides its state (the
  // instances of its writers).
  using Release = std::function<void(const std::string& scenario_id)>;

  ScenarioHost(Reader<dds::ScenarioControl>& control, StatusReporter& status, const char* role_name, Load load,
               Release release)
      : control_(control),
        status_(status),
        role_name_(role_name),
        load_(std::move(load)),
        release_(std::move(release)) {}

  // Applies every control received since the last call, in arrival order. A repeated
  // START (the topic is transient local) changes nothing; a STOP of a scenario not
  // hosted is ignored.
  void handle_controls() {
    controls_.clear();
    control_.drain(controls_);
    for (const auto& c : controls_) {
      const std::string id = id_of(c);
      if (c.action() == dds::CONTROL_START) {
        if (hosted_.count(id)) continue;
        try {
          hosted_[id] = load_(c);
        } catch (const std::exception& e) {
          status_.report(id, 0, dds::STATE_FAILED, load_failure(role_name_, e));
        }
      } else if (hosted_.erase(id) > 0) {
        status_.report(id, c.k(), dds::STATE_STOPPED, "");
        status_.forget(id);
        release_(id);
      }
    }
  }

  // The state of a hosted scenario; nullptr (and a warning naming `sample_name`) when
  // this service does not host it.
  Hosted* find(const std::string& scenario_id, const char* sample_name) {
    auto it = hosted_.find(scenario_id);
    if (it == hosted_.end()) {
      warn_not_hosted(role_name_, sample_name, scenario_id);
      return nullptr;
    }
    return it->second.get();
  }
  bool hosts(const std::string& scenario_id) const { return hosted_.count(scenario_id) > 0; }

  // Reports READY for every hosted scenario not yet announced. The service calls it
  // once the peers it serves are matched.
  void announce_ready() {
    for (auto& [id, h] : hosted_) {
      if (h->ready) continue;
      h->ready = true;
      status_.report(id, 0, dds::STATE_READY, "");
    }
  }

 private:
  Reader<dds::ScenarioControl>& control_;
  StatusReporter& status_;
  const char* role_name_;
  Load load_;
  Release release_;
  std::map<std::string, std::unique_ptr<Hosted>> hosted_;
  std::vector<dds::ScenarioControl> controls_;
};

}  // namespace phevsim::services
