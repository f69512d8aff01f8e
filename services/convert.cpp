#include "services/convert.h"

#include <algorithm>
#include <cmath>

#include "orchestrator/core/config_loader.h"
#include "plant/common/error.h"
#include "plant/common/units.h"

namespace phevsim::services {
namespace {

// A field added to the step contract must travel too: extend idl/phevsim_dds.idl and
// the lists below, then these sizes.
// The catalyst temperature of a Measurement and the four aftertreatment doubles of a
// StepRecord travel in Aftertreatment (the types above are a public contract, unchanged).
static_assert(sizeof(Measurement) == 2 * sizeof(uint64_t) + 13 * sizeof(double) + sizeof(double),
              "Measurement changed: carry the new field in VehicleMeasurement or Aftertreatment");
static_assert(sizeof(BatteryStepResult) == 14 * sizeof(double) + sizeof(double),
              "BatteryStepResult changed: carry the new field in StepDone");
static_assert(sizeof(StepRecord) == sizeof(double) + 38 * sizeof(double) + sizeof(BatteryStepResult),
              "StepRecord changed: carry the new field in StepDone");

// clang-format reflows this list differently on each pass: it is kept as written.
// clang-format off
#define PHEVSIM_MEASUREMENT_DOUBLES(X) \
  X(speed_mps) \
  X(target_speed_mps) \
  X(grade_frac) \
  X(distance_m) \
  X(wheel_force_demand_N) \
  X(wheel_power_demand_W) \
  X(wheel_speed_radps) \
  X(soc_pct) \
  X(battery_temperature_C) \
  X(max_discharge_power_W) \
  X(max_charge_power_W) \
  X(auxiliary_load_W)
// clang-format on

// clang-format off
#define PHEVSIM_RECORD_DOUBLES(X) \
  X(speed_mps) \
  X(target_speed_mps) \
  X(acceleration_mps2) \
  X(distance_m) \
  X(grade_frac) \
  X(wheel_force_demand_N) \
  X(wheel_force_N) \
  X(road_load_N) \
  X(friction_brake_N) \
  X(engine_speed_radps) \
  X(engine_torque_Nm) \
  X(front_motor_torque_Nm) \
  X(rear_motor_torque_Nm) \
  X(generator_torque_Nm) \
  X(fuel_g) \
  X(hc_g) \
  X(co_g) \
  X(nox_g) \
  X(co2_g) \
  X(soc_pct) \
  X(battery_temperature_C) \
  X(fuel_energy_J) \
  X(battery_chemical_J) \
  X(engine_work_J) \
  X(engine_loss_J) \
  X(generator_loss_J) \
  X(motor_loss_J) \
  X(gear_loss_J) \
  X(battery_loss_J) \
  X(auxiliary_J) \
  X(brake_loss_J) \
  X(road_load_J) \
  X(kinetic_change_J) \
  X(unserved_battery_J)
// clang-format on

// clang-format off
#define PHEVSIM_BATTERY_DOUBLES(X) \
  X(terminal_power_W) \
  X(current_A) \
  X(terminal_voltage_V) \
  X(ocv_V) \
  X(chemical_power_W) \
  X(heat_add_W) \
  X(heat_faraday_W) \
  X(heat_entropic_W) \
  X(heat_hysteresis_W) \
  X(heat_ohm_W) \
  X(heat_ct_W) \
  X(heat_diff_W) \
  X(heat_total_W) \
  X(heat_to_coolant_W)
// clang-format on

bool valid_mode(uint8_t mode) { return mode < kModeCount; }

std::string not_finite(const char* field, double value) {
  return std::string("field ") + field + " = " + std::to_string(value) + " is not a finite number";
}

double peak_torque_Nm(const EngineParams& engine) {
  const auto& y = engine.max_torque_Nm.y();
  return y.empty() ? 0.0 : *std::max_element(y.begin(), y.end());
}

}  // namespace

void to_dds(const ControllerSignals& s, uint64_t k, dds::ControllerSignals& out) {
  out.k(k);
  out.soc_forecast_pct(s.soc_forecast_pct);
  out.activation_ev(s.mode_activation[static_cast<int>(Mode::kEv)]);
  out.activation_series(s.mode_activation[static_cast<int>(Mode::kSeries)]);
  out.activation_parallel(s.mode_activation[static_cast<int>(Mode::kParallel)]);
  out.activation_engine(s.mode_activation[static_cast<int>(Mode::kEngine)]);
  out.equivalence_factor(s.equivalence_factor);
  out.candidate_cost_g(s.candidate_cost_g);
  out.planned_soc_pct(s.planned_soc_pct);
}

ControllerSignals from_dds(const dds::ControllerSignals& in) {
  ControllerSignals s;
  s.soc_forecast_pct = in.soc_forecast_pct();
  s.mode_activation[static_cast<int>(Mode::kEv)] = in.activation_ev();
  s.mode_activation[static_cast<int>(Mode::kSeries)] = in.activation_series();
  s.mode_activation[static_cast<int>(Mode::kParallel)] = in.activation_parallel();
  s.mode_activation[static_cast<int>(Mode::kEngine)] = in.activation_engine();
  s.equivalence_factor = in.equivalence_factor();
  s.candidate_cost_g = in.candidate_cost_g();
  s.planned_soc_pct = in.planned_soc_pct();
  return s;
}

std::string check_signals(const dds::ControllerSignals& s) {
  for (double a : {s.activation_ev(), s.activation_series(), s.activation_parallel(), s.activation_engine()}) {
    if (!std::isnan(a) && !(a >= 0.0 && a <= 1.0)) return "an activation " + std::to_string(a) + " outside 0..1";
  }
  for (double v : {s.soc_forecast_pct(), s.equivalence_factor(), s.candidate_cost_g(), s.planned_soc_pct()}) {
    if (std::isinf(v)) return "a signal is infinite";
  }
  return "";
}

void to_dds(const Measurement& m, dds::VehicleMeasurement& out) {
  out.k(m.step);
  out.time_ns(m.time_ns);
#define X(f) out.f(m.f);
  PHEVSIM_MEASUREMENT_DOUBLES(X)
#undef X
  out.engine_on(m.engine_on);
  out.mode(static_cast<uint8_t>(m.mode));
}

Measurement from_dds(const dds::VehicleMeasurement& in) {
  Measurement m;
  m.step = in.k();
  m.time_ns = in.time_ns();
#define X(f) m.f = in.f();
  PHEVSIM_MEASUREMENT_DOUBLES(X)
#undef X
  m.engine_on = in.engine_on();
  m.mode = static_cast<Mode>(in.mode());
  return m;
}

void to_dds(const Command& c, uint64_t k, dds::ControlCommand& out) {
  out.k(k);
  out.mode(static_cast<uint8_t>(c.mode));
  out.engine_speed_radps(c.engine_speed_radps);
  out.engine_torque_Nm(c.engine_torque_Nm);
}

Command from_dds(const dds::ControlCommand& in) {
  return Command{static_cast<Mode>(in.mode()), in.engine_speed_radps(), in.engine_torque_Nm()};
}

void to_dds(uint64_t k, uint64_t time_ns, const Command& c, const StepRecord& r, const BatteryState& battery,
            dds::StepDone& out) {
  out.k(k);
  out.time_ns(time_ns);
  out.command_mode(static_cast<uint8_t>(c.mode));
  out.command_engine_speed_radps(c.engine_speed_radps);
  out.command_engine_torque_Nm(c.engine_torque_Nm);
  out.mode(static_cast<uint8_t>(r.mode));
  out.engine_on(r.engine_on);
  out.engine_started(r.engine_started);
#define X(f) out.f(r.f);
  PHEVSIM_RECORD_DOUBLES(X)
#undef X
#define X(f) out.battery_##f(r.battery.f);
  PHEVSIM_BATTERY_DOUBLES(X)
#undef X
  out.battery_limited(r.battery.limited);
  out.soh_capacity_frac(battery.soh_capacity_frac);
  out.resistance_factor(battery.resistance_factor);
}

StepRecord record_from_dds(const dds::StepDone& in) {
  StepRecord r;
  r.mode = static_cast<Mode>(in.mode());
  r.engine_on = in.engine_on();
  r.engine_started = in.engine_started();
#define X(f) r.f = in.f();
  PHEVSIM_RECORD_DOUBLES(X)
#undef X
#define X(f) r.battery.f = in.battery_##f();
  PHEVSIM_BATTERY_DOUBLES(X)
#undef X
  r.battery.limited = in.battery_limited();
  return r;
}

void to_dds(uint64_t k, double catalyst_temperature_C, const StepRecord* last, dds::Aftertreatment& out) {
  out.k(k);
  out.catalyst_temperature_C(catalyst_temperature_C);
  out.tailpipe_hc_g(last != nullptr ? last->tailpipe_hc_g : 0.0);
  out.tailpipe_co_g(last != nullptr ? last->tailpipe_co_g : 0.0);
  out.tailpipe_nox_g(last != nullptr ? last->tailpipe_nox_g : 0.0);
}

void add_aftertreatment(const dds::Aftertreatment& in, Measurement& m) {
  m.catalyst_temperature_C = in.catalyst_temperature_C();
}

void add_aftertreatment(const dds::Aftertreatment& in, StepRecord& r) {
  r.catalyst_temperature_C = in.catalyst_temperature_C();
  r.tailpipe_hc_g = in.tailpipe_hc_g();
  r.tailpipe_co_g = in.tailpipe_co_g();
  r.tailpipe_nox_g = in.tailpipe_nox_g();
}

std::string check_aftertreatment(const dds::Aftertreatment& a) {
  for (auto [name, v] : {std::pair{"catalyst_temperature_C", a.catalyst_temperature_C()},
                         {"tailpipe_hc_g", a.tailpipe_hc_g()},
                         {"tailpipe_co_g", a.tailpipe_co_g()},
                         {"tailpipe_nox_g", a.tailpipe_nox_g()}}) {
    if (!std::isfinite(v)) return not_finite(name, v);
  }
  if (a.catalyst_temperature_C() < -units::kKelvinOffset) return "field catalyst_temperature_C is below 0 K";
  if (a.tailpipe_hc_g() < 0 || a.tailpipe_co_g() < 0 || a.tailpipe_nox_g() < 0) return "a tailpipe mass is negative";
  return "";
}

Command command_from_dds(const dds::StepDone& in) {
  return Command{static_cast<Mode>(in.command_mode()), in.command_engine_speed_radps(), in.command_engine_torque_Nm()};
}

std::string check_measurement(const dds::VehicleMeasurement& m) {
#define X(f) \
  if (!std::isfinite(m.f())) return not_finite(#f, m.f());
  PHEVSIM_MEASUREMENT_DOUBLES(X)
#undef X
  if (m.soc_pct() < 0.0 || m.soc_pct() > 100.0) {
    return "field soc_pct = " + std::to_string(m.soc_pct()) + " is outside 0..100 %";
  }
  if (!valid_mode(m.mode())) return "field mode = " + std::to_string(m.mode()) + " is not a mode (0..3)";
  return "";
}

std::string check_command(const dds::ControlCommand& c, const EngineParams& engine) {
  if (!valid_mode(c.mode())) return "field mode = " + std::to_string(c.mode()) + " is not a mode (0..3)";
  if (!std::isfinite(c.engine_speed_radps())) return not_finite("engine_speed_radps", c.engine_speed_radps());
  if (!std::isfinite(c.engine_torque_Nm())) return not_finite("engine_torque_Nm", c.engine_torque_Nm());
  const double max_speed_radps = kSetPointRangeFactor * engine.max_speed_radps;
  if (c.engine_speed_radps() < 0.0 || c.engine_speed_radps() > max_speed_radps) {
    return "field engine_speed_radps = " + std::to_string(c.engine_speed_radps()) + " is outside 0.." +
           std::to_string(max_speed_radps);
  }
  const double max_torque_Nm = kSetPointRangeFactor * peak_torque_Nm(engine);
  if (std::fabs(c.engine_torque_Nm()) > max_torque_Nm) {
    return "field engine_torque_Nm = " + std::to_string(c.engine_torque_Nm()) + " is outside -" +
           std::to_string(max_torque_Nm) + ".." + std::to_string(max_torque_Nm);
  }
  return "";
}

std::string check_step_done(const dds::StepDone& s) {
  if (!valid_mode(s.mode()) || !valid_mode(s.command_mode())) return "a mode field is not a mode (0..3)";
#define X(f) \
  if (!std::isfinite(s.f())) return not_finite(#f, s.f());
  PHEVSIM_RECORD_DOUBLES(X)
#undef X
#define X(f) \
  if (!std::isfinite(s.battery_##f())) return not_finite("battery_" #f, s.battery_##f());
  PHEVSIM_BATTERY_DOUBLES(X)
#undef X
  if (!std::isfinite(s.soh_capacity_frac()) || !std::isfinite(s.resistance_factor())) {
    return "a state-of-health field is not a finite number";
  }
  return "";
}

void to_dds(const std::string& id, uint64_t k, const results::RunSummary* result, const std::string& detail,
            const std::string& output_dir, dds::ScenarioSummary& out) {
  out = dds::ScenarioSummary();
  out.scenario_id(id);
  out.k(k);
  out.ok(result != nullptr);
  out.output_dir(output_dir);
  out.detail(detail.substr(0, dds::kDetailMaxLength));
  if (result != nullptr) {
    std::string bytes;
    result->SerializeToString(&bytes);
    out.summary_protobuf().assign(bytes.begin(), bytes.end());
  }
}

void to_dds(const std::string& id, const std::string& group, uint64_t seq, uint64_t steps_done, uint64_t steps,
            uint64_t time_ns, const StepRecord& r, double fuel_cumulative_g, double soc_forecast_pct,
            dds::MonitorSample& out) {
  out.scenario_id(id);
  out.group(group);
  out.seq(seq);
  out.k(steps_done);
  out.steps(steps);
  out.time_ns(time_ns);
  out.speed_mps(r.speed_mps);
  out.target_speed_mps(r.target_speed_mps);
  out.soc_pct(r.soc_pct);
  out.mode(static_cast<uint8_t>(r.mode));
  out.engine_on(r.engine_on);
  out.fuel_cumulative_g(fuel_cumulative_g);
  out.engine_power_W(r.engine_speed_radps * r.engine_torque_Nm);
  out.battery_power_W(r.battery.terminal_power_W);
  out.soc_forecast_pct(soc_forecast_pct);
}

config::ScenarioSpec scenario_of(const dds::LaneAssignment& a) {
  config::ScenarioSpec spec;
  const auto& bytes = a.scenario_protobuf();
  if (!spec.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    throw Error(ErrorCode::kInput, "the assignment of scenario " + id_of(a) + " holds no valid ScenarioSpec");
  }
  return spec;
}

}  // namespace phevsim::services
