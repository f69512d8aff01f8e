// The energy-management interface (docs/architecture.md §4): each step the manager turns the
// plant's Measurement(k) into the Command(k) that the plant applies over k -> k+1.
//
// Lifecycle: construct (parameters, the vehicle's params by reference: they outlive
// the manager) -> reset(trip) once before step 0 -> update() once per step, in step
// order. update() is real-time safe: no allocation, no I/O, no clock.
#pragma once

#include <array>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "plant/vehicle.h"

namespace phevsim {
namespace config {
class ControllerSpec;
}

// The scenario's default step (idl/scenario.proto step_ns), ns.
constexpr uint64_t kDefaultStep_ns = 100000000;

// What is known about the trip before it starts.
struct TripInfo {
  double distance_m = 0;  // declared or navigated trip length
  double duration_s = 0;
  const SampledCycle* route = nullptr;  // the route ahead when navigation is on, else null
  // The scenario's starting point, for managers that plan the whole trip.
  double initial_soc_pct = 0;
  double initial_soh_pct = 100;
  double payload_kg = 0;
  double ambient_temperature_C = 25;
  double initial_battery_temperature_C = 25;
  uint64_t step_ns = kDefaultStep_ns;  // the step every update() is for: the scenario's step_ns
};

// Marks a signal a manager does not have.
constexpr double kNoSignal = std::numeric_limits<double>::quiet_NaN();

// Why the manager did what it did in its last update(): opt-in trace columns
// (`output { controller_signals: true }`) and the phevsim/controller_signals DDS topic
// (docs/dds-interface.md). A signal a manager does not have stays kNoSignal.
struct ControllerSignals {
  double soc_forecast_pct = kNoSignal;  // fuzzy_ml: SOC at the trip's end were the rest EV
  std::array<double, kModeCount> mode_activation{kNoSignal, kNoSignal, kNoSignal, kNoSignal};  // fuzzy_ml, by Mode
  double equivalence_factor = kNoSignal;  // fuzzy_ml, ecms: fuel power per battery power
  double candidate_cost_g = kNoSignal;    // ecms: equivalent fuel of the chosen candidate over the step
  double planned_soc_pct = kNoSignal;     // dp: the optimum's SOC at this step; fuzzy_ml: its plan
};

class EnergyManager {
 public:
  virtual ~EnergyManager() = default;
  virtual const char* name() const = 0;
  virtual void reset(const TripInfo& trip) = 0;
  virtual Command update(const Measurement& m) = 0;
  // The signals of the last update() (the chosen mode is the Command's).
  const ControllerSignals& signals() const { return signals_; }

 protected:
  ControllerSignals signals_;  // set by update(); never allocates
};

// The registry of the controllers a scenario can name (controller.name), each with a
// one-line description (`phevsim controllers` prints them). Its parameter block in
// ControllerSpec, when it has one, carries the same name.
struct EnergyManagerInfo {
  const char* name;
  const char* description;
};
const std::vector<EnergyManagerInfo>& energy_managers();

// The names of energy_managers(), and the factory. Unknown names throw
// Error(kConfig) listing the valid ones.
std::vector<std::string> energy_manager_names();
std::unique_ptr<EnergyManager> make_energy_manager(const config::ControllerSpec& spec, const VehicleParams& vehicle);

// Engine set-points shared by the managers: the best-efficiency point for a brake power
// in series (speed from the engine's operating line), and the torque for a power at the
// clutched speed in parallel.
Command series_command(const VehicleParams& v, double engine_power_W);
Command parallel_command(const VehicleParams& v, double wheel_speed_radps, double engine_power_W);

}  // namespace phevsim
