// What watches a run (the summary, the trace, the services' loggers): observers see
// every step; components never write telemetry themselves (docs/architecture.md, rule 6).
#pragma once

#include "controller/energy_manager.h"
#include "plant/vehicle.h"

namespace phevsim {

// Watches a run. on_step is called once per step k after the plant advanced to k+1.
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  virtual void on_start(const VehicleParams& params, const VehicleState& initial) {}
  virtual void on_step(const Measurement& m, const Command& c, const StepRecord& r) = 0;
  // The manager's signals of step k, just before on_step of the same step.
  virtual void on_signals(const ControllerSignals& signals) {}
};

}  // namespace phevsim
