// The in-process runner: the lock-step loop of one scenario with plant and energy
// manager in one process. Observers watch each step; components never write
// telemetry themselves (docs/architecture.md rule 6).
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "controller/energy_manager.h"
#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/step_observer.h"
#include "plant/vehicle.h"
#include "results.pb.h"

namespace phevsim {

// Everything a run needs, built from a loaded scenario. The energy manager holds a
// reference to `params` and the trip points into the scenario's sampled cycle, so a
// Simulation is neither copied nor moved (make_simulation returns it by guaranteed
// elision) and the scenario must outlive it.
struct Simulation {
  explicit Simulation(const LoadedScenario& scenario);
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  VehicleParams params;
  VehicleState state;
  std::unique_ptr<EnergyManager> manager;
  TripInfo trip;
};
inline Simulation make_simulation(const LoadedScenario& scenario) { return Simulation(scenario); }

// The two halves of a run, for hosts that interleave many simulations (a farm
// worker's lanes): begin() resets the manager for the trip and shows the initial
// state to the observers; step() runs step k (measure, the manager's command,
// advance to k+1) and shows it to them; `applied` (may be null) receives the command.
// run_steps is begin() then step() for every k.
void begin(Simulation& sim, const std::vector<StepObserver*>& observers);
StepRecord step(Simulation& sim, const SampledCycle& cycle, uint64_t k, const std::vector<StepObserver*>& observers,
                Command* applied = nullptr);

// Steps k = 0 .. steps-1. `progress` (may be empty) is called every `progress_every` steps.
void run_steps(Simulation& sim, const SampledCycle& cycle, const std::vector<StepObserver*>& observers,
               const std::function<void(uint64_t step)>& progress = {}, uint64_t progress_every = 0);

}  // namespace phevsim
