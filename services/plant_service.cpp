// `phevsim plant`: the vehicle of every scenario it hosts (docs/dds-interface.md).
//
// Per scenario: START loads the scenario (make_simulation's params and state). The
// orchestrator grants steps (TimeGrant: every k < k_end); inside the grant the plant
// publishes Aftertreatment(k) and Measurement(k), and with a valid Command(k) in hand
// advances k -> k+1 and at once publishes Measurement(k+1), so plant and controller
// exchange one round trip per step with nobody else on the path. The steps go to the
// logger and the orchestrator in StepBatch / AftertreatmentBatch (one per
// steps_per_batch steps, at the grant's end and after the last step), and one by one
// as StepDone only while a reader of step_done is matched (a watcher of every step).
#include <spdlog/spdlog.h>

#include <memory>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "phevsim_ddsPubSubTypes.h"
#include "plant/common/error.h"
#include "services/convert.h"
#include "services/scenario_host.h"
#include "services/service_common.h"

namespace phevsim::services {
namespace {

// The attempt of every StepBatch of a `phevsim run` scenario (farms count attempts).
constexpr uint32_t kRunAttempt = 1;

struct HostedPlant {
  explicit HostedPlant(const std::string& path) : scenario(load_scenario(path)), sim(make_simulation(scenario)) {}
  LoadedScenario scenario;  // sim refers to it: never moved (held by unique_ptr)
  Simulation sim;
  uint64_t next_k = 0;  // the step to integrate next
  uint64_t k_end = 0;   // granted: steps < k_end may be integrated
  uint32_t batch_steps = 1;
  bool ready = false;
  bool measured = false;  // Measurement(next_k) published
  bool have_command = false;
  Measurement measurement;
  Command command;
  StepRecord last;  // of the step k-1 -> k, for Aftertreatment(k)
  // Steps integrated and not yet published, from batch.k_first() on.
  dds::StepBatch batch;
  dds::AftertreatmentBatch aftertreatment_batch;
};

class PlantService {
 public:
  explicit PlantService(const ServiceOptions& o)
      : node_(o.domain_id, "plant", o.group),
        control_(node_.reader<dds::ScenarioControlPubSubType>(topic::kScenarioControl, TopicKind::kState)),
        grant_(node_.reader<dds::TimeGrantPubSubType>(topic::kTimeGrant, TopicKind::kStep)),
        command_(node_.reader<dds::ControlCommandPubSubType>(topic::kControlCommand, TopicKind::kStep)),
        measurement_(node_.writer<dds::VehicleMeasurementPubSubType>(topic::kVehicleMeasurement, TopicKind::kStep)),
        done_(node_.writer<dds::StepDonePubSubType>(topic::kStepDone, TopicKind::kLog)),
        aftertreatment_(node_.writer<dds::AftertreatmentPubSubType>(topic::kAftertreatment, TopicKind::kLog)),
        batch_(node_.writer<dds::StepBatchPubSubType>(topic::kStepBatch, TopicKind::kBatch)),
        aftertreatment_batch_(
            node_.writer<dds::AftertreatmentBatchPubSubType>(topic::kAftertreatmentBatch, TopicKind::kBatch)),
        status_writer_(node_.writer<dds::ServiceStatusPubSubType>(topic::kServiceStatus, TopicKind::kState)),
        status_(status_writer_, dds::ROLE_PLANT, "plant"),
        host_(control_, status_, "plant", load, [this](const std::string& id) { release(id); }) {}

  void serve() {
    while (!stop_requested()) {
      node_.inbox().wait_for(std::chrono::milliseconds(kPollPeriod_ms));
      host_.handle_controls();
      handle_grants();
      handle_commands();
      announce_ready();
    }
  }

 private:
  static std::unique_ptr<HostedPlant> load(const dds::ScenarioControl& c) {
    auto h = std::make_unique<HostedPlant>(c.scenario_path().to_string());
    if (h->scenario.sampled.steps != c.steps() || h->scenario.sampled.step_ns != c.step_ns()) {
      throw Error(ErrorCode::kConfig,
                  c.scenario_path().to_string() + ": steps / step_ns differ from the orchestrator's (another file?)");
    }
    spdlog::info("hosting {} ({} steps)", id_of(c), c.steps());
    return h;
  }

  void release(const std::string& id) {
    forget_instance(measurement_, id);
    forget_instance(done_, id);
    forget_instance(aftertreatment_, id);
    forget_instance(batch_, id);
    forget_instance(aftertreatment_batch_, id);
    spdlog::info("stopped {}", id);
  }

  void handle_grants() {
    grants_.clear();
    grant_.drain(grants_);
    for (const auto& g : grants_) {
      const std::string id = id_of(g);
      HostedPlant* found = host_.find(id, "time grant");
      if (found == nullptr) continue;
      HostedPlant& h = *found;
      const uint64_t steps = h.scenario.sampled.steps;
      std::string wrong;
      if (!h.ready) {
        wrong = "the plant has not announced READY";
      } else if (g.k_end() > steps) {
        wrong = "k_end beyond the scenario's " + std::to_string(steps) + " steps";
      } else if (g.steps_per_batch() < 1 || g.steps_per_batch() > dds::kStepsPerBatchMax) {
        wrong = "steps_per_batch = " + std::to_string(g.steps_per_batch()) + " is not in 1.." +
                std::to_string(dds::kStepsPerBatchMax);
      }
      if (!wrong.empty()) {
        status_.reject(id, g.k_end(), "TimeGrant(" + std::to_string(g.k_end()) + "): " + wrong);
        continue;
      }
      if (g.k_end() <= h.k_end) continue;  // grants only grow
      h.k_end = g.k_end();
      h.batch_steps = g.steps_per_batch();
      if (!h.measured && h.next_k < h.k_end) publish_measurement(id, h);
    }
  }

  void handle_commands() {
    commands_.clear();
    command_.drain(commands_);
    for (const auto& c : commands_) {
      const std::string id = id_of(c);
      HostedPlant* found = host_.find(id, "command");
      if (found == nullptr) continue;
      HostedPlant& h = *found;
      // What the sample says first, then whether it is the one awaited.
      std::string wrong = check_command(c, h.sim.params.engine);
      if (wrong.empty() && c.k() != h.next_k) {
        wrong = "wrong step, the plant waits for the command of step " + std::to_string(h.next_k);
      } else if (wrong.empty() && (!h.measured || h.have_command)) {  // measured: granted
        wrong = "unexpected: the plant has " + std::string(h.have_command ? "the command of this step already"
                                                                          : "not published this step's measurement");
      }
      if (!wrong.empty()) {
        status_.reject(id, c.k(), "ControlCommand(" + std::to_string(c.k()) + "): " + wrong);
        continue;
      }
      h.command = from_dds(c);
      h.have_command = true;
      try_step(id, h);
    }
  }

  void announce_ready() {
    // Matched with the very services (a monitor's reader must not stand in for them).
    const std::string controller = node_.peer("controller"), logger = node_.peer("logger");
    if (measurement_.matched_with(controller) < 1 || aftertreatment_.matched_with(controller) < 1 ||
        batch_.matched_with(node_.peer("orchestrator")) < 1 || batch_.matched_with(logger) < 1 ||
        aftertreatment_batch_.matched_with(logger) < 1) {
      return;
    }
    host_.announce_ready();
  }

  void publish_measurement(const std::string& id, HostedPlant& h) {
    h.measurement = measure(h.sim.params, h.sim.state, h.scenario.sampled, h.next_k);
    publish_aftertreatment(id, h, h.measurement.catalyst_temperature_C);
    to_dds(h.measurement, measurement_out_);
    measurement_out_.scenario_id(id);
    if (!measurement_.write(measurement_out_)) {
      status_.report(id, h.next_k, dds::STATE_FAILED, "plant cannot publish Measurement");
    }
    h.measured = true;
  }

  // Aftertreatment(next_k): the catalyst at next_k and the tailpipe of the step before.
  void publish_aftertreatment(const std::string& id, HostedPlant& h, double catalyst_temperature_C) {
    to_dds(h.next_k, catalyst_temperature_C, h.next_k > 0 ? &h.last : nullptr, aftertreatment_out_);
    aftertreatment_out_.scenario_id(id);
    if (!aftertreatment_.write(aftertreatment_out_)) {
      status_.report(id, h.next_k, dds::STATE_FAILED, "plant cannot publish Aftertreatment");
    }
  }

  void try_step(const std::string& id, HostedPlant& h) {
    if (!h.have_command) return;
    const uint64_t k = h.next_k;
    const uint64_t steps = h.scenario.sampled.steps;
    const uint64_t step_ns = h.scenario.sampled.step_ns;
    if (h.batch.steps().empty()) {
      h.batch.k_first(k);
      h.aftertreatment_batch.k_first(k);
    }
    h.last = advance(h.sim.params, h.sim.state, h.scenario.sampled, h.measurement, h.command);
    const StepRecord& r = h.last;
    ++h.next_k;
    h.have_command = h.measured = false;
    // The next measurement first: it starts the controller's work for k+1.
    if (h.next_k < h.k_end) publish_measurement(id, h);
    h.batch.steps().emplace_back();
    to_dds(k, (k + 1) * step_ns, h.command, r, h.sim.state.battery, h.batch.steps().back());
    h.aftertreatment_batch.samples().emplace_back();
    to_dds(h.next_k, r.catalyst_temperature_C, &r, h.aftertreatment_batch.samples().back());
    if (done_.matched() > 0) {  // a watcher of every step
      done_out_ = h.batch.steps().back();
      done_out_.scenario_id(id);
      if (!done_.write(done_out_)) status_.report(id, k, dds::STATE_FAILED, "plant cannot publish StepDone");
    }
    if (h.batch.steps().size() >= h.batch_steps || h.next_k == h.k_end || h.next_k == steps) publish_batch(id, h);
  }

  // The steps integrated since the last batch, then the batch is empty again.
  void publish_batch(const std::string& id, HostedPlant& h) {
    h.batch.scenario_id(id);
    h.batch.attempt(kRunAttempt);
    h.aftertreatment_batch.scenario_id(id);
    h.aftertreatment_batch.attempt(kRunAttempt);
    // The aftertreatment first: the logger joins the two, and the orchestrator counts
    // steps on the step batch.
    if (!aftertreatment_batch_.write(h.aftertreatment_batch) || !batch_.write(h.batch)) {
      status_.report(id, h.batch.k_first(), dds::STATE_FAILED, "plant cannot publish a step batch");
    }
    h.batch.steps().clear();
    h.aftertreatment_batch.samples().clear();
  }

  Node node_;
  Reader<dds::ScenarioControl>& control_;
  Reader<dds::TimeGrant>& grant_;
  Reader<dds::ControlCommand>& command_;
  Writer<dds::VehicleMeasurement>& measurement_;
  Writer<dds::StepDone>& done_;
  Writer<dds::Aftertreatment>& aftertreatment_;
  Writer<dds::StepBatch>& batch_;
  Writer<dds::AftertreatmentBatch>& aftertreatment_batch_;
  Writer<dds::ServiceStatus>& status_writer_;
  StatusReporter status_;
  ScenarioHost<HostedPlant> host_;
  std::vector<dds::TimeGrant> grants_;
  std::vector<dds::ControlCommand> commands_;
  dds::VehicleMeasurement measurement_out_;
  dds::StepDone done_out_;
  dds::Aftertreatment aftertreatment_out_;
};

}  // namespace

int plant_main(const std::vector<std::string>& args) {
  ServiceOptions options;
  if (!parse_service_args(args, "plant", &options)) return 0;
  install_stop_signal_handlers();
  PlantService service(options);
  service.serve();
  return 0;
}

}  // namespace phevsim::services
