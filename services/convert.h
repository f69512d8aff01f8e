// Conversions between the plant's step contract (plant/vehicle.h) and the DDS topic
// types (idl/phevsim_dds.idl), and validation on receipt. Doubles travel bit for bit
// (CDR), so a converted Measurement / Command / StepRecord equals the original.
#pragma once

#include <cstdint>
#include <string>

#include "controller/energy_manager.h"
#include "phevsim_dds.h"
#include "plant/vehicle.h"
#include "results.pb.h"
#include "scenario.pb.h"

namespace phevsim::services {

// Fills every field but scenario_id.
void to_dds(const Measurement& m, dds::VehicleMeasurement& out);
Measurement from_dds(const dds::VehicleMeasurement& in);
void to_dds(const Command& c, uint64_t k, dds::ControlCommand& out);
Command from_dds(const dds::ControlCommand& in);
void to_dds(uint64_t k, uint64_t time_ns, const Command& c, const StepRecord& r, const BatteryState& battery,
            dds::StepDone& out);
StepRecord record_from_dds(const dds::StepDone& in);
Command command_from_dds(const dds::StepDone& in);
// Aftertreatment sample k (every field but scenario_id): the catalyst temperature at k
// and the tailpipe of the step k-1 -> k, `last` (none for k = 0).
void to_dds(uint64_t k, double catalyst_temperature_C, const StepRecord* last, dds::Aftertreatment& out);
// What sample k adds to Measurement(k) (the catalyst temperature), and what sample k+1
// adds to StepRecord(k) (the tailpipe masses and the catalyst temperature at k+1).
void add_aftertreatment(const dds::Aftertreatment& in, Measurement& m);
void add_aftertreatment(const dds::Aftertreatment& in, StepRecord& r);
void to_dds(const ControllerSignals& s, uint64_t k, dds::ControllerSignals& out);
ControllerSignals from_dds(const dds::ControllerSignals& in);

// Validation on receipt: "" when the sample may be used, else what is wrong. Step
// numbers are checked by the receiver, which knows the step it expects.
// A measurement: every number finite, SOC in 0..100 %, a known mode.
std::string check_measurement(const dds::VehicleMeasurement& m);
// A command: a known mode, finite set-points, engine speed in 0 .. kSetPointRangeFactor x
// the engine's maximum speed and |torque| <= kSetPointRangeFactor x its peak torque
// (beyond that no sane controller asked for it; the plant limits everything inside).
constexpr double kSetPointRangeFactor = 2.0;
std::string check_command(const dds::ControlCommand& c, const EngineParams& engine);
// Signals: each a number or NaN (not available), activations in 0..1.
std::string check_signals(const dds::ControllerSignals& s);
// A step result: known modes and every number finite.
std::string check_step_done(const dds::StepDone& s);
// An aftertreatment sample: finite, a temperature above 0 K, no negative mass.
std::string check_aftertreatment(const dds::Aftertreatment& a);

// The scenario of a farm assignment as shipped (files by content reference): parsed,
// not yet validated — received_scenario (services/content_store.h) validates it once
// its files are here. Throws Error(kInput).
config::ScenarioSpec scenario_of(const dds::LaneAssignment& a);

// A scenario's acknowledgement (the logger's, or a --log-lanes worker's): `result` when
// its files are written (in `output_dir`, "" when none), else null and `detail` says why.
void to_dds(const std::string& id, uint64_t k, const results::RunSummary* result, const std::string& detail,
            const std::string& output_dir, dds::ScenarioSummary& out);

// A scenario's state for watchers once `steps_done` of its `steps` are done; `r` is
// the last step's record (at `time_ns`).
void to_dds(const std::string& id, const std::string& group, uint64_t seq, uint64_t steps_done, uint64_t steps,
            uint64_t time_ns, const StepRecord& r, double fuel_cumulative_g, double soc_forecast_pct,
            dds::MonitorSample& out);

// The scenario id of a sample as a std::string.
template <typename Sample>
std::string id_of(const Sample& s) {
  return s.scenario_id().to_string();
}

}  // namespace phevsim::services
