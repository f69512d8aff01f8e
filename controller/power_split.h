// The power split inside a mode (DESIGN §4): once a manager has chosen the operating
// mode, the engine set-points that realise it, and the quasi-static evaluation of a
// command with the plant's own models (engine map, machine loss maps, the motors'
// torque sharing of plant/vehicle.cpp), so that a manager can respect every limit of
// the Measurement before the plant has to cut anything.
//
// Sign convention: battery power at the terminals, > 0 discharge, auxiliaries included.
// Everything here is allocation-free after construction.
#pragma once

#include "plant/table.h"
#include "plant/vehicle.h"

namespace phevsim {

// What a command would do over the step, by the plant's quasi-static models at the
// step's planned speeds (Measurement::wheel_speed_radps).
struct SplitEvaluation {
  Mode mode = Mode::kEv;  // as the plant resolves it (parallel -> series off the clutch range)
  double engine_speed_radps = 0;
  double engine_torque_Nm = 0;  // after the plant's clamps (WOT, generator limit)
  double fuel_gps = 0;          // 0 with the engine off; start fuel not included
  double battery_power_W = 0;   // terminal, auxiliaries included, > 0 discharge
  double shortfall_N = 0;       // positive wheel demand the motors cannot give (>= 0)
  bool within_battery_limits = false;
  // Meets a traction demand and stays within the battery's limits (braking shortfall
  // goes to the friction brakes and does not count, nor does regeneration beyond the
  // charge limit with the engine giving no torque: the plant cuts it).
  bool feasible = false;
};

class PowerSplit {
 public:
  // `vehicle` outlives the split. Precomputes the efficient-torque line (allocates).
  explicit PowerSplit(const VehicleParams& vehicle);

  // Engine speed when clutched at this step's planned wheel speed, rad/s.
  double clutched_speed_radps(const Measurement& m) const;
  // The plant closes the clutch only with the clutched speed in idle..max.
  bool clutch_possible(const Measurement& m) const;
  // Efficient engine torque at a speed: the least torque whose BSFC is within
  // kBsfcTolerance of the speed's best (the map's BSFC falls towards WOT), <= WOT. N·m.
  double efficient_torque_Nm(double engine_speed_radps) const;

  Command ev() const { return Command{Mode::kEv, 0, 0}; }
  // Series: the engine-generator on the best-efficiency line making the motors'
  // electrical power plus auxiliaries minus `battery_target_W` (> 0: the battery gives
  // that much; < 0: it is charged). The electrical output is bounded so that the
  // battery stays within the Measurement's limits; the engine power by its maximum
  // and WOT at the chosen speed, and by the generator's limit.
  Command series(const Measurement& m, double battery_target_W) const;
  // Parallel: the engine at its efficient torque at the clutched speed, lowered so
  // that the battery charges at most `max_charge_W` (further capped by the
  // Measurement's limit; 0 = no charging, the engine then follows the demand), raised
  // up to WOT when the motors alone would exceed the discharge limit. Off the clutch
  // range (below idle / above max speed) it returns series(m, -max_charge_W), which is
  // what the plant would deliver.
  Command parallel(const Measurement& m, double max_charge_W) const;
  // Engine only: the plant sets the engine torque from the demand; the speed set-point
  // (best-efficiency line for the demand) is used when the plant falls back to series.
  Command engine_only(const Measurement& m) const;

  // The plant's quasi-static view of a command (no battery-limit cuts: they are
  // reported through within_battery_limits instead).
  SplitEvaluation evaluate(const Measurement& m, const Command& c) const;
  // Terminal power of the two traction motors sharing a wheel force like the plant
  // does (in proportion to each motor's torque capability), at a wheel speed; the
  // part of a positive force beyond their capability goes to *shortfall_N. W, > 0 drawn.
  double motors_electrical_power_W(double wheel_speed_radps, double motor_force_N, double* shortfall_N) const;

  const VehicleParams& vehicle() const { return vehicle_; }

 private:
  double battery_power_parallel_W(const Measurement& m, double engine_speed_radps, double engine_torque_Nm) const;
  double generator_output_for_torque_W(double engine_speed_radps, double engine_torque_Nm) const;

  const VehicleParams& vehicle_;
  Table1D efficient_torque_Nm_;  // over engine speed rad/s
};

}  // namespace phevsim
