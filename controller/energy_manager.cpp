#include "controller/energy_manager.h"

#include <algorithm>

#include "controller/cdcs.h"
#include "controller/ev_only.h"
#include "plant/error.h"
#include "scenario.pb.h"
#include "plant/units.h"

namespace phevsim {
namespace {
constexpr double kWPerKw = 1e3;
}  // namespace

Command series_command(const VehicleParams& v, double engine_power_W) {
  const double power_W = std::clamp(engine_power_W, 0.0, v.engine.max_power_W);
  const double speed = v.engine.best_speed_radps_of_power_W(power_W);
  return Command{Mode::kSeries, speed, power_W / speed};
}

Command parallel_command(const VehicleParams& v, double wheel_speed_radps, double engine_power_W) {
  const double speed = wheel_speed_radps * v.engine_to_wheel_ratio;
  const double torque = speed > 0 ? std::max(0.0, engine_power_W) / speed : 0.0;
  return Command{Mode::kParallel, speed, std::min(torque, engine_max_torque_Nm(v.engine, speed))};
}

std::vector<std::string> energy_manager_names() { return {"cdcs", "ev"}; }

std::unique_ptr<EnergyManager> make_energy_manager(const config::ControllerSpec& spec, const VehicleParams& vehicle) {
  if (spec.name() == "cdcs") {
    const auto& c = spec.cdcs();
    CdcsParams p;
    p.sustain_soc_pct = c.sustain_soc_pct();
    p.sustain_band_pct = c.sustain_band_pct();
    p.parallel_min_speed_mps = c.parallel_min_speed_kmh() / units::kKmhPerMps;
    p.ev_max_power_W = c.ev_max_power_kw() * kWPerKw;
    p.charge_power_W = c.charge_power_kw() * kWPerKw;
    p.min_engine_on_s = c.min_engine_on_s();
    return std::make_unique<CdcsManager>(p, vehicle);
  }
  if (spec.name() == "ev") return std::make_unique<EvOnlyManager>();
  std::string valid;
  for (const auto& n : energy_manager_names()) valid += (valid.empty() ? "" : ", ") + n;
  throw Error(ErrorCode::kConfig, "unknown controller '" + spec.name() + "' (valid: " + valid + ")");
}

}  // namespace phevsim
