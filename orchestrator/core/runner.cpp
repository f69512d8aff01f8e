#include "orchestrator/core/runner.h"

#include "orchestrator/core/config_loader.h"
#include "plant/common/units.h"

namespace phevsim {

Simulation::Simulation(const LoadedScenario& scenario)
    : params(make_vehicle_params(scenario.vehicle, parent_dir(scenario.vehicle_path), scenario.spec)),
      state(make_vehicle_state(params, scenario.spec)),
      manager(make_energy_manager(scenario.spec.controller(), params)) {
  trip.distance_m = scenario.sampled.distance_m.back();
  trip.duration_s =
      static_cast<double>(scenario.sampled.steps * scenario.sampled.step_ns) * units::kSecondsPerNanosecond;
  trip.route = &scenario.sampled;
  trip.step_ns = scenario.sampled.step_ns;
  trip.initial_soc_pct = scenario.spec.initial_soc_pct();
  trip.initial_soh_pct = scenario.spec.initial_soh_pct();
  trip.payload_kg = scenario.spec.payload_kg();
  trip.ambient_temperature_C = scenario.spec.ambient_temperature_c();
  trip.initial_battery_temperature_C = scenario.spec.has_initial_battery_temperature_c()
                                           ? scenario.spec.initial_battery_temperature_c()
                                           : scenario.spec.ambient_temperature_c();
}

void begin(Simulation& sim, const std::vector<StepObserver*>& observers) {
  sim.manager->reset(sim.trip);
  for (auto* o : observers) o->on_start(sim.params, sim.state);
}

StepRecord step(Simulation& sim, const SampledCycle& cycle, uint64_t k, const std::vector<StepObserver*>& observers,
                Command* applied) {
  const Measurement m = measure(sim.params, sim.state, cycle, k);
  const Command c = sim.manager->update(m);
  const StepRecord r = advance(sim.params, sim.state, cycle, m, c);
  for (auto* o : observers) {
    o->on_signals(sim.manager->signals());
    o->on_step(m, c, r);
  }
  if (applied != nullptr) *applied = c;
  return r;
}

void run_steps(Simulation& sim, const SampledCycle& cycle, const std::vector<StepObserver*>& observers,
               const std::function<void(uint64_t step)>& progress, uint64_t progress_every) {
  begin(sim, observers);
  for (uint64_t k = 0; k < cycle.steps; ++k) {
    step(sim, cycle, k, observers);
    if (progress && progress_every > 0 && (k + 1) % progress_every == 0) progress(k + 1);
  }
}

}  // namespace phevsim
