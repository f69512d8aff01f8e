// The stock PHEV strategy, the paper's "base control system": charge-depleting
// (EV, the engine helping only above the EV power) until the SOC reaches the sustain
// level, then charge-sustaining (engine on/off thermostat with hysteresis around it);
// with the engine on: series below the clutch speed, parallel above.
#pragma once

#include "controller/energy_manager.h"

namespace phevsim {

struct CdcsParams {
  double sustain_soc_pct = 25;
  double sustain_band_pct = 4;
  double parallel_min_speed_mps = 65 / 3.6;
  double ev_max_power_W = 60e3;
  double charge_power_W = 5e3;
  double min_engine_on_s = 5;
};

class CdcsManager final : public EnergyManager {
 public:
  CdcsManager(const CdcsParams& params, const VehicleParams& vehicle);
  const char* name() const override { return "cdcs"; }
  void reset(const TripInfo& trip) override;
  Command update(const Measurement& m) override;

 private:
  CdcsParams params_;
  const VehicleParams& vehicle_;
  bool sustaining_ = false;
  bool engine_on_ = false;
  uint64_t engine_switch_ns_ = 0;
};

}  // namespace phevsim
