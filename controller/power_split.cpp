#include "controller/power_split.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace phevsim {
namespace {

// Efficient-torque line: grid sizes of the scan done once at construction.
constexpr int kEfficientLineSpeeds = 48;
constexpr int kEfficientLineTorques = 200;
// Torques whose BSFC is within this fraction of the speed's best count as efficient:
// the map's BSFC keeps falling to WOT by a few per cent only, and the least such
// torque leaves the motors room to assist.
constexpr double kBsfcTolerance = 0.02;
// Generator and its gear, only to start the fixed-point iteration of the series
// set-point; the generator's map then sets the torque.
constexpr double kNominalGeneratorPathEfficiency = 0.9;
constexpr int kSeriesIterations = 3;
// Regula falsi (Illinois) iterations on the parallel torque; the battery power is
// piecewise linear in torque, so a few steps are close to exact.
constexpr int kParallelSolveIterations = 10;
// A traction shortfall below this is not a missing capability (about 0.02 m/s² on a
// 2.2 t car for one step: the driver's PI absorbs it), N.
constexpr double kShortfallTolerance_N = 50.0;
// Engine speed floor when the torque of a power is derived, rad/s (avoids 0/0).
constexpr double kMinSpeedForTorque_radps = 1.0;

double wheel_force_N(const VehicleParams& p, double torque_Nm, double ratio) {
  const double eff = torque_Nm >= 0 ? p.gear_efficiency : 1.0 / p.gear_efficiency;
  return torque_Nm * ratio * eff / p.wheel_radius_m;
}
double torque_for_wheel_force_Nm(const VehicleParams& p, double force_N, double ratio) {
  const double eff = force_N >= 0 ? p.gear_efficiency : 1.0 / p.gear_efficiency;
  return force_N * p.wheel_radius_m / (ratio * eff);
}

// Largest x in [lo, hi] with f(x) >= target, f non-increasing, f(lo) >= target > f(hi).
template <typename F>
double solve_non_increasing(F f, double lo, double hi, double target) {
  double f_lo = f(lo) - target, f_hi = f(hi) - target;
  int side = 0;
  for (int i = 0; i < kParallelSolveIterations; ++i) {
    const double denom = f_lo - f_hi;
    double x = denom > 0 ? lo + (hi - lo) * f_lo / denom : 0.5 * (lo + hi);
    if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
    const double fx = f(x) - target;
    if (fx >= 0) {
      lo = x;
      f_lo = fx;
      if (side == 1) f_hi *= 0.5;
      side = 1;
    } else {
      hi = x;
      f_hi = fx;
      if (side == -1) f_lo *= 0.5;
      side = -1;
    }
  }
  return lo;
}

}  // namespace

PowerSplit::PowerSplit(const VehicleParams& v) : vehicle_(v) {
  const EngineParams& e = v.engine;
  std::vector<double> speeds, torques;
  for (int i = 0; i < kEfficientLineSpeeds; ++i) {
    const double w = e.idle_speed_radps + (e.max_speed_radps - e.idle_speed_radps) * i / (kEfficientLineSpeeds - 1);
    const double wot = engine_max_torque_Nm(e, w);
    double best_bsfc = 0, best_t = wot;
    std::vector<double> bsfc(kEfficientLineTorques + 1, 0.0);
    for (int j = 1; j <= kEfficientLineTorques; ++j) {
      const double t = wot * j / kEfficientLineTorques;
      bsfc[j] = engine_flows(e, w, t).fuel_gps / (t * w);
      if (best_bsfc == 0 || bsfc[j] < best_bsfc) best_bsfc = bsfc[j];
    }
    for (int j = 1; j <= kEfficientLineTorques; ++j) {
      if (bsfc[j] <= best_bsfc * (1.0 + kBsfcTolerance)) {
        best_t = wot * j / kEfficientLineTorques;
        break;
      }
    }
    speeds.push_back(w);
    torques.push_back(best_t);
  }
  efficient_torque_Nm_ = Table1D(speeds, torques, "engine efficient-torque line");
}

double PowerSplit::clutched_speed_radps(const Measurement& m) const {
  return m.wheel_speed_radps * vehicle_.engine_to_wheel_ratio;
}

bool PowerSplit::clutch_possible(const Measurement& m) const {
  const double w = clutched_speed_radps(m);
  return w >= vehicle_.engine.idle_speed_radps && w <= vehicle_.engine.max_speed_radps;
}

double PowerSplit::efficient_torque_Nm(double engine_speed_radps) const {
  return std::min(efficient_torque_Nm_(engine_speed_radps), engine_max_torque_Nm(vehicle_.engine, engine_speed_radps));
}

double PowerSplit::motors_electrical_power_W(double wheel_speed_radps, double force_N, double* shortfall_N) const {
  const VehicleParams& p = vehicle_;
  const double w_front = wheel_speed_radps * p.front_motor_ratio;
  const double w_rear = wheel_speed_radps * p.rear_motor_ratio;
  double front_Nm = 0, rear_Nm = 0, shortfall = 0;
  if (force_N >= 0) {
    const double front_max = machine_max_torque_Nm(p.front_motor, w_front);
    const double rear_max = machine_max_torque_Nm(p.rear_motor, w_rear);
    const double capacity_N =
        wheel_force_N(p, front_max, p.front_motor_ratio) + wheel_force_N(p, rear_max, p.rear_motor_ratio);
    const double share = capacity_N > 0 ? std::min(1.0, force_N / capacity_N) : 0.0;
    front_Nm = share * front_max;
    rear_Nm = share * rear_max;
    shortfall = std::max(0.0, force_N - std::max(0.0, capacity_N));
  } else {
    const double front_min = machine_min_torque_Nm(p.front_motor, w_front);
    const double rear_min = machine_min_torque_Nm(p.rear_motor, w_rear);
    const double capacity_N =
        wheel_force_N(p, front_min, p.front_motor_ratio) + wheel_force_N(p, rear_min, p.rear_motor_ratio);
    const double share = capacity_N < 0 ? std::min(1.0, force_N / capacity_N) : 0.0;
    front_Nm = share * front_min;
    rear_Nm = share * rear_min;
  }
  if (shortfall_N) *shortfall_N = shortfall;
  return machine_electrical_power_W(p.front_motor, w_front, front_Nm) +
         machine_electrical_power_W(p.rear_motor, w_rear, rear_Nm);
}

double PowerSplit::battery_power_parallel_W(const Measurement& m, double engine_speed_radps,
                                            double engine_torque_Nm) const {
  const double engine_force_N = wheel_force_N(vehicle_, engine_torque_Nm, vehicle_.engine_to_wheel_ratio);
  return motors_electrical_power_W(m.wheel_speed_radps, m.wheel_force_demand_N - engine_force_N, nullptr) +
         vehicle_.auxiliary_load_W;
}

double PowerSplit::generator_output_for_torque_W(double engine_speed_radps, double engine_torque_Nm) const {
  const VehicleParams& p = vehicle_;
  const double gen_torque_Nm = -engine_torque_Nm * p.gear_efficiency / p.engine_to_generator_ratio;
  if (gen_torque_Nm == 0) return 0.0;
  return -machine_electrical_power_W(p.generator, engine_speed_radps * p.engine_to_generator_ratio, gen_torque_Nm);
}

Command PowerSplit::series(const Measurement& m, double battery_target_W) const {
  const VehicleParams& p = vehicle_;
  const EngineParams& e = p.engine;
  const double motors_W =
      motors_electrical_power_W(m.wheel_speed_radps, m.wheel_force_demand_N, nullptr) + p.auxiliary_load_W;
  // Generator output that keeps the battery within its limits.
  const double least_out_W = std::max(0.0, motors_W - m.max_discharge_power_W);
  const double most_out_W = std::max(0.0, motors_W + m.max_charge_power_W);
  const double out_W = std::clamp(motors_W - battery_target_W, least_out_W, most_out_W);

  double engine_W = out_W / kNominalGeneratorPathEfficiency;
  double speed = e.idle_speed_radps, torque = 0;
  for (int i = 0; i < kSeriesIterations; ++i) {
    engine_W = std::clamp(engine_W, 0.0, e.max_power_W);
    speed = std::clamp(e.best_speed_radps_of_power_W(engine_W), e.idle_speed_radps, e.max_speed_radps);
    const double gen_speed = speed * p.engine_to_generator_ratio;
    const double gen_torque = machine_torque_for_power_Nm(p.generator, gen_speed, -out_W);
    torque = -gen_torque * p.engine_to_generator_ratio / p.gear_efficiency;
    engine_W = torque * speed;
  }
  const double gen_limit_Nm = -machine_min_torque_Nm(p.generator, speed * p.engine_to_generator_ratio) *
                              p.engine_to_generator_ratio / p.gear_efficiency;
  torque = std::clamp(torque, 0.0, std::min(engine_max_torque_Nm(e, speed), gen_limit_Nm));
  return Command{Mode::kSeries, speed, torque};
}

Command PowerSplit::parallel(const Measurement& m, double max_charge_W) const {
  if (!clutch_possible(m)) return series(m, -std::max(0.0, max_charge_W));
  const double speed = clutched_speed_radps(m);
  const double wot = engine_max_torque_Nm(vehicle_.engine, speed);
  const double charge_cap_W = std::clamp(max_charge_W, 0.0, m.max_charge_power_W);
  auto battery_W = [&](double t) { return battery_power_parallel_W(m, speed, t); };

  double torque = efficient_torque_Nm(speed);
  if (battery_W(torque) < -charge_cap_W) {
    torque = battery_W(0.0) < -charge_cap_W ? 0.0 : solve_non_increasing(battery_W, 0.0, torque, -charge_cap_W);
  }
  if (battery_W(torque) > m.max_discharge_power_W) {
    // Least torque that keeps the motors within the discharge limit (WOT if none does).
    if (battery_W(wot) > m.max_discharge_power_W) {
      torque = wot;
    } else {
      // -battery_W is non-decreasing: largest x with -P >= -limit from the WOT side.
      auto neg = [&](double t) { return -battery_W(wot - t); };
      torque = wot - solve_non_increasing(neg, 0.0, wot - torque, -m.max_discharge_power_W);
    }
  }
  return Command{Mode::kParallel, speed, std::clamp(torque, 0.0, wot)};
}

Command PowerSplit::engine_only(const Measurement& m) const {
  const EngineParams& e = vehicle_.engine;
  const double power_W = std::clamp(m.wheel_power_demand_W / vehicle_.gear_efficiency, 0.0, e.max_power_W);
  return Command{Mode::kEngine, e.best_speed_radps_of_power_W(power_W), 0};
}

SplitEvaluation PowerSplit::evaluate(const Measurement& m, const Command& c) const {
  const VehicleParams& p = vehicle_;
  const EngineParams& e = p.engine;
  SplitEvaluation r;
  r.mode = c.mode;
  if ((c.mode == Mode::kParallel || c.mode == Mode::kEngine) && !clutch_possible(m)) r.mode = Mode::kSeries;
  const double demand_N = m.wheel_force_demand_N;
  double motors_W = 0;
  switch (r.mode) {
    case Mode::kEv:
      motors_W = motors_electrical_power_W(m.wheel_speed_radps, demand_N, &r.shortfall_N);
      break;
    case Mode::kSeries: {
      const double speed = std::clamp(c.engine_speed_radps, e.idle_speed_radps, e.max_speed_radps);
      const double gen_limit_Nm = -machine_min_torque_Nm(p.generator, speed * p.engine_to_generator_ratio) *
                                  p.engine_to_generator_ratio / p.gear_efficiency;
      const double asked = c.mode == Mode::kEngine
                               ? std::max(0.0, m.wheel_power_demand_W) / std::max(speed, kMinSpeedForTorque_radps)
                               : c.engine_torque_Nm;
      r.engine_speed_radps = speed;
      r.engine_torque_Nm = std::clamp(asked, 0.0, std::min(engine_max_torque_Nm(e, speed), gen_limit_Nm));
      motors_W = motors_electrical_power_W(m.wheel_speed_radps, demand_N, &r.shortfall_N) -
                 generator_output_for_torque_W(speed, r.engine_torque_Nm);
      break;
    }
    case Mode::kParallel: {
      r.engine_speed_radps = clutched_speed_radps(m);
      r.engine_torque_Nm = std::clamp(c.engine_torque_Nm, 0.0, engine_max_torque_Nm(e, r.engine_speed_radps));
      const double engine_force_N = wheel_force_N(p, r.engine_torque_Nm, p.engine_to_wheel_ratio);
      motors_W = motors_electrical_power_W(m.wheel_speed_radps, demand_N - engine_force_N, &r.shortfall_N);
      break;
    }
    case Mode::kEngine: {
      r.engine_speed_radps = clutched_speed_radps(m);
      const double wot = engine_max_torque_Nm(e, r.engine_speed_radps);
      r.engine_torque_Nm =
          std::clamp(torque_for_wheel_force_Nm(p, std::max(0.0, demand_N), p.engine_to_wheel_ratio), 0.0, wot);
      motors_W = motors_electrical_power_W(m.wheel_speed_radps, 0.0, nullptr);
      r.shortfall_N = std::max(0.0, demand_N - wheel_force_N(p, r.engine_torque_Nm, p.engine_to_wheel_ratio));
      break;
    }
  }
  r.battery_power_W = motors_W + p.auxiliary_load_W;
  if (r.mode != Mode::kEv) {
    r.fuel_gps = engine_flows(e, std::max(r.engine_speed_radps, e.idle_speed_radps), r.engine_torque_Nm).fuel_gps;
  }
  r.within_battery_limits = r.battery_power_W <= m.max_discharge_power_W && r.battery_power_W >= -m.max_charge_power_W;
  // Regeneration beyond the charge limit is not a reason to refuse a command: the plant
  // lowers the motors' braking torque and the friction brakes take the rest.
  const bool regen_cut = demand_N < 0 && r.engine_torque_Nm == 0 && r.battery_power_W < -m.max_charge_power_W;
  r.feasible = (r.within_battery_limits || regen_cut) && r.battery_power_W <= m.max_discharge_power_W &&
               r.shortfall_N <= kShortfallTolerance_N;
  return r;
}

}  // namespace phevsim
