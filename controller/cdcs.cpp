#include "controller/cdcs.h"

#include <algorithm>

#include "plant/common/units.h"

namespace phevsim {
namespace {
// Nominal efficiencies used only to size the engine power from the wheel demand;
// the plant applies the real maps.
constexpr double kNominalMotorEfficiency = 0.88;
constexpr double kNominalGeneratorEfficiency = 0.90;
}  // namespace

CdcsManager::CdcsManager(const CdcsParams& params, const VehicleParams& vehicle) : params_(params), vehicle_(vehicle) {}

void CdcsManager::reset(const TripInfo&) {
  sustaining_ = false;
  engine_on_ = false;
  engine_switch_ns_ = 0;
}

Command CdcsManager::update(const Measurement& m) {
  if (m.soc_pct <= params_.sustain_soc_pct) sustaining_ = true;
  const double low = params_.sustain_soc_pct - 0.5 * params_.sustain_band_pct;
  const double high = params_.sustain_soc_pct + 0.5 * params_.sustain_band_pct;
  const double ev_capability_W = std::min(params_.ev_max_power_W, m.max_discharge_power_W - m.auxiliary_load_W);
  const bool over_ev_power = m.wheel_power_demand_W > ev_capability_W * kNominalMotorEfficiency;

  bool want_on = engine_on_;
  if (sustaining_) {
    if (m.soc_pct < low) want_on = true;
    if (m.soc_pct > high) want_on = false;
  } else {
    want_on = false;
  }
  if (over_ev_power) want_on = true;
  const double held_s = static_cast<double>(m.time_ns - engine_switch_ns_) / units::kNanosecondsPerSecond;
  if (want_on != engine_on_ && (held_s >= params_.min_engine_on_s || over_ev_power)) {
    engine_on_ = want_on;
    engine_switch_ns_ = m.time_ns;
  }
  if (!engine_on_) return Command{Mode::kEv, 0, 0};

  // Engine on: cover the demand (in charge-depleting only what exceeds the EV power)
  // plus, while sustaining below the upper threshold, the charging power.
  const double demand_W = std::max(0.0, m.wheel_power_demand_W);
  const double charge_W = sustaining_ && m.soc_pct < high ? params_.charge_power_W : 0.0;
  const bool parallel = m.speed_mps >= params_.parallel_min_speed_mps;
  if (parallel) {
    const double engine_W = sustaining_ ? demand_W / vehicle_.gear_efficiency + charge_W
                                        : std::max(0.0, demand_W - ev_capability_W) / vehicle_.gear_efficiency;
    return parallel_command(vehicle_, m.wheel_speed_radps, engine_W);
  }
  const double electrical_W = demand_W / kNominalMotorEfficiency + m.auxiliary_load_W;
  const double engine_W = sustaining_ ? (electrical_W + charge_W) / kNominalGeneratorEfficiency
                                      : std::max(0.0, electrical_W - ev_capability_W) / kNominalGeneratorEfficiency;
  return series_command(vehicle_, engine_W);
}

}  // namespace phevsim
