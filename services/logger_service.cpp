// `phevsim logger`: the observer (DESIGN §3 rule 6). For every scenario it hosts it
// feeds each StepDone(k), in step order, to the same SummaryBuilder and TraceWriter
// as the in-process runner, writes trace.csv and summary.json atomically after the
// last step, and publishes the ScenarioSummary the orchestrator waits for.
#include <map>
#include <memory>

#include <spdlog/spdlog.h>

#include "orchestrator/config_loader.h"
#include "orchestrator/run_command.h"
#include "orchestrator/runner.h"
#include "orchestrator/summary.h"
#include "orchestrator/trace_writer.h"
#include "phevsim_ddsPubSubTypes.h"
#include "plant/data_root.h"
#include "services/convert.h"
#include "services/service_common.h"

namespace phevsim::services {
namespace {

struct HostedLog {
  HostedLog(const dds::ScenarioControl& start)
      : scenario(load_scenario(start.scenario_path().to_string())),
        sim(make_simulation(scenario)),
        write_files(start.write_files()),
        trace_on(write_files && scenario.spec.output().write_trace()),
        output_dir(start.output_dir().to_string()),
        summary(scenario.spec.name(), scenario.sampled.name, scenario.spec.controller().name(),
                static_cast<double>(scenario.sampled.step_ns) * 1e-9),
        trace(scenario.sampled.step_ns, scenario.spec.output().trace_every_n_steps(),
              trace_on ? scenario.sampled.steps : 0),
        final_state(sim.state) {
    summary.on_start(sim.params, sim.state);
    trace.on_start(sim.params, sim.state);
  }
  LoadedScenario scenario;
  Simulation sim;  // the parameters and the initial state, as the plant has them
  bool write_files;
  bool trace_on;
  std::string output_dir;
  SummaryBuilder summary;
  TraceWriter trace;
  VehicleState final_state;  // what the summary reads of it: the battery's state of health
  uint64_t next_k = 0;
  bool ready = false;
  bool finished = false;
};

class LoggerService {
 public:
  explicit LoggerService(const ServiceOptions& o)
      : node_(o.domain_id, "logger", o.group),
        control_(node_.reader<dds::ScenarioControlPubSubType>(topic::kScenarioControl, TopicKind::kState)),
        done_(node_.reader<dds::StepDonePubSubType>(topic::kStepDone, TopicKind::kLog)),
        summary_(node_.writer<dds::ScenarioSummaryPubSubType>(topic::kScenarioSummary, TopicKind::kState)),
        status_writer_(node_.writer<dds::ServiceStatusPubSubType>(topic::kServiceStatus, TopicKind::kState)),
        status_(status_writer_, dds::ROLE_LOGGER, "logger") {}

  void serve() {
    while (!stop_requested()) {
      node_.inbox().wait_for(std::chrono::milliseconds(kPollPeriod_ms));
      handle_controls();
      handle_steps();
      announce_ready();
    }
  }

 private:
  void handle_controls() {
    controls_.clear();
    control_.drain(controls_);
    for (const auto& c : controls_) {
      const std::string id = id_of(c);
      if (c.action() == dds::CONTROL_START) {
        if (hosted_.count(id)) continue;
        try {
          hosted_[id] = std::make_unique<HostedLog>(c);
        } catch (const std::exception& e) {
          status_.report(id, 0, dds::STATE_FAILED, std::string("logger cannot load the scenario: ") + e.what());
        }
      } else if (hosted_.erase(id) > 0) {
        status_.report(id, c.k(), dds::STATE_STOPPED, "");
        status_.forget(id);
        forget_instance(summary_, id);
      }
    }
  }

  void handle_steps() {
    steps_.clear();
    done_.drain(steps_);
    for (const auto& s : steps_) {
      const std::string id = id_of(s);
      auto it = hosted_.find(id);
      if (it == hosted_.end()) {
        spdlog::warn("rejected a step of scenario '{}', which this logger does not host", id);
        continue;
      }
      HostedLog& h = *it->second;
      std::string wrong = check_step_done(s);
      if (wrong.empty() && (h.finished || s.k() != h.next_k)) {
        wrong = "wrong step, the logger expects step " + std::to_string(h.next_k);
      }
      if (!wrong.empty()) {
        status_.reject(id, s.k(), "StepDone(" + std::to_string(s.k()) + "): " + wrong);
        continue;
      }
      Measurement m;  // the observers read the step number of it
      m.step = s.k();
      m.time_ns = s.k() * h.scenario.sampled.step_ns;
      const Command c = command_from_dds(s);
      const StepRecord r = record_from_dds(s);
      h.summary.on_step(m, c, r);
      if (h.trace_on) h.trace.on_step(m, c, r);
      h.final_state.battery.soh_capacity_frac = s.soh_capacity_frac();
      h.final_state.battery.resistance_factor = s.resistance_factor();
      ++h.next_k;
      if (h.next_k == h.scenario.sampled.steps) finish(id, h);
    }
  }

  // Ready once a StepDone writer (the plant) is matched.
  void announce_ready() {
    if (done_.matched_with(node_.peer("plant")) < 1) return;
    for (auto& [id, h] : hosted_) {
      if (h->ready) continue;
      h->ready = true;
      status_.report(id, 0, dds::STATE_READY, "");
    }
  }

  void finish(const std::string& id, HostedLog& h) {
    h.finished = true;
    summary_out_ = dds::ScenarioSummary();
    summary_out_.scenario_id(id);
    summary_out_.k(h.next_k);
    try {
      const results::RunSummary result = h.summary.finish(h.sim.params, h.final_state);
      if (h.write_files) {
        make_directories(h.output_dir);
        if (h.trace_on) write_file_atomically(join_path(h.output_dir, "trace.csv"), h.trace.csv());
        write_file_atomically(join_path(h.output_dir, "summary.json"), summary_to_json(result));
        summary_out_.output_dir(h.output_dir);
      }
      std::string bytes;
      result.SerializeToString(&bytes);
      summary_out_.summary_protobuf().assign(bytes.begin(), bytes.end());
      summary_out_.ok(true);
      spdlog::info("{}: {} steps logged{}", id, h.next_k, h.write_files ? ", files in " + h.output_dir : "");
    } catch (const std::exception& e) {
      summary_out_.ok(false);
      summary_out_.detail(std::string(e.what()).substr(0, dds::kDetailMaxLength));
      status_.report(id, h.next_k, dds::STATE_FAILED, std::string("logger: ") + e.what());
    }
    if (!summary_.write(summary_out_)) spdlog::error("{}: cannot publish the summary", id);
  }

  Node node_;
  Reader<dds::ScenarioControl>& control_;
  Reader<dds::StepDone>& done_;
  Writer<dds::ScenarioSummary>& summary_;
  Writer<dds::ServiceStatus>& status_writer_;
  StatusReporter status_;
  std::map<std::string, std::unique_ptr<HostedLog>> hosted_;
  std::vector<dds::ScenarioControl> controls_;
  std::vector<dds::StepDone> steps_;
  dds::ScenarioSummary summary_out_;
};

}  // namespace

int logger_main(const std::vector<std::string>& args) {
  ServiceOptions options;
  if (!parse_service_args(args, "logger", &options)) return 0;
  install_stop_signal_handlers();
  LoggerService service(options);
  service.serve();
  return 0;
}

}  // namespace phevsim::services
