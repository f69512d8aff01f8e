// Speed of the dynamic-programming optimum: WLTC at 1 s DP steps over the 0.1 s plant
// route, at a 0.1 % SOC grid (the reference) and at DpSpec's default 0.02 %. The model build (plan_powertrain
// for every control in every plant step) and the backward recursion are timed apart and together. Compare only figures
// taken in the same run (docs/architecture.md §6).
#include <benchmark/benchmark.h>
#include <google/protobuf/text_format.h>

#include <string>

#include "controller/dp_optimizer.h"
#include "orchestrator/core/config_loader.h"
#include "plant/common/data_root.h"
#include "scenario.pb.h"
#include "vehicle.pb.h"

namespace phevsim {
namespace {

struct WltcCar {
  VehicleParams params;
  SampledCycle route;
  BatteryState battery;
};

const WltcCar& wltc_car() {
  static const WltcCar car = [] {
    WltcCar c;
    config::ScenarioSpec scenario;
    config::VehicleSpec vehicle;
    const std::string path = std::string(PHEVSIM_SOURCE_DIR) + "/plant/data/vehicles/outlander_phev_2019.pbtxt";
    load_config_file(path, &vehicle);
    c.params = make_vehicle_params(vehicle, parent_dir(path), scenario);
    c.route = sample_cycle(library_cycle("wltc_class3b"), scenario.step_ns());
    c.battery = make_battery_state(c.params.battery, 30, scenario.ambient_temperature_c(), 100);
    return c;
  }();
  return car;
}

// Model build + solve, charge-sustaining from 30 %: what reset() of controller "dp" costs.
// Argument: SOC resolution in thousandths of a percent.
void BM_DpWltcSolve(benchmark::State& state) {
  const WltcCar& car = wltc_car();
  DpOptions o;
  o.soc_resolution_pct = static_cast<double>(state.range(0)) / 1000.0;
  for (auto _ : state) {
    const DpTrip trip = solve_trip_dp(car.params, car.route, o, car.battery, 30);
    benchmark::DoNotOptimize(trip.solution.value.data());
  }
}
BENCHMARK(BM_DpWltcSolve)->Arg(100)->Arg(20)->Unit(benchmark::kMillisecond)->Iterations(3);

// The model build alone (the SOC-independent precomputation).
void BM_DpWltcModel(benchmark::State& state) {
  const WltcCar& car = wltc_car();
  DpOptions o;
  for (auto _ : state) {
    VehicleDpModel model(car.params, car.route, o, car.battery);
    benchmark::DoNotOptimize(model.steps());
  }
}
BENCHMARK(BM_DpWltcModel)->Unit(benchmark::kMillisecond)->Iterations(3);

// The backward recursion alone, at 0.1 % and at a 0.05 % grid.
void BM_DpWltcRecursion(benchmark::State& state) {
  const WltcCar& car = wltc_car();
  DpOptions o;
  o.soc_resolution_pct = static_cast<double>(state.range(0)) / 1000.0;
  const VehicleDpModel model(car.params, car.route, o, car.battery);
  for (auto _ : state) {
    const DpSolution s = solve_dp(model, model.soc_grid(), 30);
    benchmark::DoNotOptimize(s.value.data());
  }
  state.counters["grid_points"] = static_cast<double>(model.soc_grid().points());
}
BENCHMARK(BM_DpWltcRecursion)->Arg(100)->Arg(50)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace phevsim
