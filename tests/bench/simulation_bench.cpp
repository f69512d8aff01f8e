// Speed of the in-process simulator: WLTC at 0.1 s with the baseline controller.
// Reported per simulated step; compare only figures taken in the same run.
#include <benchmark/benchmark.h>

#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "orchestrator/core/trace_writer.h"
#include "plant/common/units.h"

namespace phevsim {
namespace {

std::string scenario(const char* name) {
  return std::string(PHEVSIM_SOURCE_DIR) + "/orchestrator/data/scenarios/" + name;
}

// The plant and controller loop alone (no observer).
void BM_WltcSteps(benchmark::State& state, const char* file) {
  const LoadedScenario s = load_scenario(scenario(file));
  Simulation sim = make_simulation(s);  // files are read here, outside the timing
  const VehicleState initial = sim.state;
  for (auto _ : state) {
    sim.state = initial;
    run_steps(sim, s.sampled, {});
    benchmark::DoNotOptimize(sim.state.battery.soc_frac);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.sampled.steps));
  state.counters["ns_per_step"] = benchmark::Counter(static_cast<double>(state.iterations() * s.sampled.steps),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_WltcSteps, cdcs_from_90pct, "wltc_cdcs.pbtxt")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WltcSteps, cdcs_charge_sustaining_udds, "udds_charge_sustaining.pbtxt")
    ->Unit(benchmark::kMillisecond);

// With the summary observer, as `phevsim run --no-files` does.
void BM_WltcWithSummary(benchmark::State& state) {
  const LoadedScenario s = load_scenario(scenario("wltc_cdcs.pbtxt"));
  Simulation sim = make_simulation(s);
  const VehicleState initial = sim.state;
  for (auto _ : state) {
    sim.state = initial;
    SummaryBuilder summary("b", "c", "cdcs", 0.1);
    run_steps(sim, s.sampled, {&summary});
    benchmark::DoNotOptimize(summary.finish(sim.params, sim.state));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.sampled.steps));
}
BENCHMARK(BM_WltcWithSummary)->Unit(benchmark::kMillisecond);

// With the summary and the trace, as `phevsim run --in-process` does (files aside): the
// trace's cost per row is ns_per_step here minus BM_WltcWithSummary's.
void BM_WltcWithTrace(benchmark::State& state) {
  const LoadedScenario s = load_scenario(scenario("wltc_cdcs.pbtxt"));
  Simulation sim = make_simulation(s);
  const VehicleState initial = sim.state;
  for (auto _ : state) {
    sim.state = initial;
    SummaryBuilder summary("b", "c", "cdcs", 0.1);
    TraceWriter trace(s.sampled.step_ns, 1, s.sampled.steps);
    run_steps(sim, s.sampled, {&summary, &trace});
    benchmark::DoNotOptimize(summary.finish(sim.params, sim.state));
    benchmark::DoNotOptimize(trace.csv().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(s.sampled.steps));
  state.counters["ns_per_step"] = benchmark::Counter(static_cast<double>(state.iterations() * s.sampled.steps),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_WltcWithTrace)->Unit(benchmark::kMillisecond);

// The steps of one WLTC (from 40 %, 5 degC: engine, cold catalyst), recorded once.
struct RecordedSteps final : StepObserver {
  void on_signals(const ControllerSignals& s) override { signals = s; }
  void on_step(const Measurement& m, const Command& c, const StepRecord& r) override {
    steps.push_back({m, c, r, signals});
  }
  struct Step {
    Measurement m;
    Command c;
    StepRecord r;
    ControllerSignals signals;
  };
  ControllerSignals signals;
  std::vector<Step> steps;
  uint64_t step_ns = 0;
};
constexpr double kRecordedInitialSoc_pct = 40;
constexpr double kRecordedAmbient_C = 5;
constexpr size_t kBytesPerNumberMax = 16;

const RecordedSteps& wltc_steps() {
  static const RecordedSteps recorded = [] {
    LoadedScenario s = load_scenario(scenario("wltc_cdcs.pbtxt"));
    s.spec.set_initial_soc_pct(kRecordedInitialSoc_pct);
    s.spec.set_ambient_temperature_c(kRecordedAmbient_C);
    Simulation sim = make_simulation(s);
    RecordedSteps r;
    r.step_ns = s.sampled.step_ns;
    run_steps(sim, s.sampled, {&r});
    return r;
  }();
  return recorded;
}

// The trace writer before issue 19 (std::to_chars with a precision for every number,
// snprintf for the time's nanoseconds), kept here as the reference of BM_TraceRow: the
// same rows, the same bytes (checked before timing).
class TraceWriterBefore {
 public:
  explicit TraceWriterBefore(uint64_t step_ns, size_t rows) : step_ns_(step_ns) {
    text_.reserve(2 * kBytesPerRow * rows);
    text_ += TraceWriter::header();
    text_.back() = ',';
    text_ += TraceWriter::signal_header();
  }
  void on_step(const Measurement& m, const Command& c, const StepRecord& r, const ControllerSignals& signals) {
    cumulative_fuel_g_ += r.fuel_g;
    const uint64_t k1 = m.step + 1;
    const double dt_s = static_cast<double>(step_ns_) * units::kSecondsPerNanosecond;
    const uint64_t t_ns = k1 * step_ns_;
    append_u(t_ns / units::kWholeNanosecondsPerSecond);
    char fraction[11];
    std::snprintf(fraction, sizeof fraction, ".%09" PRIu64, t_ns % units::kWholeNanosecondsPerSecond);
    text_ += fraction;
    text_ += ',';
    append_u(k1);
    text_ += ',';
    append_g(r.target_speed_mps * units::kKmhPerMps, 6);
    append_g(r.speed_mps * units::kKmhPerMps, 6);
    append_g(r.distance_m, 9);
    append_g(r.grade_frac * units::kPercentPerFraction, 4);
    text_ += mode_name(r.mode);
    text_ += r.engine_on ? ",1," : ",0,";
    for (double v :
         {r.wheel_force_demand_N, r.wheel_force_N, r.friction_brake_N, r.engine_speed_radps * units::kRpmPerRadps,
          r.engine_torque_Nm, r.front_motor_torque_Nm, r.rear_motor_torque_Nm, r.generator_torque_Nm,
          r.battery.terminal_power_W * units::kKilowattsPerWatt, r.battery.current_A, r.battery.terminal_voltage_V}) {
      append_g(v, 6);
    }
    append_g(r.soc_pct, 9);
    append_g(r.battery_temperature_C, 6);
    append_g(r.battery.heat_total_W, 6);
    append_g(r.fuel_g / dt_s, 6);
    append_g(cumulative_fuel_g_, 9);
    for (double v : {r.co2_g / dt_s, r.hc_g / dt_s * units::kMilligramsPerGram,
                     r.co_g / dt_s * units::kMilligramsPerGram, r.nox_g / dt_s * units::kMilligramsPerGram})
      append_g(v, 6);
    append_g(r.catalyst_temperature_C, 6);
    for (double v : {r.tailpipe_hc_g, r.tailpipe_co_g, r.tailpipe_nox_g})
      append_g(v / dt_s * units::kMilligramsPerGram, 6);
    text_ += mode_name(c.mode);
    text_ += ',';
    text_ += mode_override_reason(c.mode, r.mode);
    text_ += ',';
    append_signal(signals.soc_forecast_pct);
    for (double a : signals.mode_activation) append_signal(a);
    for (double v : {signals.equivalence_factor, signals.candidate_cost_g, signals.planned_soc_pct}) append_signal(v);
    text_.back() = '\n';
  }
  const std::string& csv() const { return text_; }

 private:
  static constexpr size_t kBytesPerRow = 360;
  void append_g(double v, int precision) {
    char buffer[40];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, precision);
    text_.append(buffer, static_cast<size_t>(r.ptr - buffer));
    text_ += ',';
  }
  void append_u(uint64_t v) {
    char buffer[24];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
    text_.append(buffer, static_cast<size_t>(r.ptr - buffer));
  }
  void append_signal(double v) {
    if (std::isnan(v)) {
      text_ += ',';
    } else {
      append_g(v, 6);
    }
  }
  uint64_t step_ns_;
  double cumulative_fuel_g_ = 0;
  std::string text_;
};

std::string trace_now(const RecordedSteps& recorded) {
  TraceWriter trace(recorded.step_ns, 1, recorded.steps.size(), true);
  for (const auto& s : recorded.steps) {
    trace.on_signals(s.signals);
    trace.on_step(s.m, s.c, s.r);
  }
  return trace.csv();
}

std::string trace_before(const RecordedSteps& recorded) {
  TraceWriterBefore trace(recorded.step_ns, recorded.steps.size());
  for (const auto& s : recorded.steps) trace.on_step(s.m, s.c, s.r, s.signals);
  return trace.csv();
}

// The trace writer alone, per row, signals columns included: now (TraceWriter) and
// before (TraceWriterBefore), on the same recorded steps.
void BM_TraceRow(benchmark::State& state, bool before) {
  const RecordedSteps& recorded = wltc_steps();
  if (trace_now(recorded) != trace_before(recorded)) {
    state.SkipWithError("the trace writers disagree");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(before ? trace_before(recorded) : trace_now(recorded));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(recorded.steps.size()));
  state.counters["ns_per_row"] = benchmark::Counter(static_cast<double>(state.iterations() * recorded.steps.size()),
                                                    benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_TraceRow, now, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TraceRow, before_issue19, true)->Unit(benchmark::kMillisecond);

// The numbers of the trace's rows (value, precision), for the formatters below.
std::vector<std::pair<double, int>> wltc_numbers() {
  std::vector<std::pair<double, int>> numbers;
  for (const auto& s : wltc_steps().steps) {
    const StepRecord& r = s.r;
    for (double v :
         {r.target_speed_mps * units::kKmhPerMps, r.speed_mps * units::kKmhPerMps, r.wheel_force_N,
          r.engine_speed_radps * units::kRpmPerRadps, r.engine_torque_Nm, r.front_motor_torque_Nm,
          r.battery.terminal_power_W * units::kKilowattsPerWatt, r.battery.current_A, r.battery.terminal_voltage_V,
          r.battery_temperature_C, r.fuel_g, r.co2_g, r.hc_g, r.nox_g, r.catalyst_temperature_C, r.tailpipe_hc_g}) {
      numbers.emplace_back(v, 6);
    }
    numbers.emplace_back(r.distance_m, 9);
    numbers.emplace_back(r.soc_pct, 9);
    numbers.emplace_back(r.grade_frac * units::kPercentPerFraction, 4);
  }
  return numbers;
}

// One number as "%.<p>g" three ways: the trace's formatter now (append_general), the
// one it had before (std::to_chars with a precision), and printf.
enum class Formatter { kAppendGeneral, kToCharsPrecision, kSnprintf };
void BM_TraceNumber(benchmark::State& state, Formatter formatter) {
  const auto numbers = wltc_numbers();
  std::string out;
  out.reserve(numbers.size() * kBytesPerNumberMax);
  for (auto _ : state) {
    out.clear();
    for (const auto& [v, p] : numbers) {
      char buffer[40];
      switch (formatter) {
        case Formatter::kAppendGeneral:
          append_general(out, v, p);
          break;
        case Formatter::kToCharsPrecision: {
          const auto r = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, p);
          out.append(buffer, static_cast<size_t>(r.ptr - buffer));
          out += ',';
          break;
        }
        case Formatter::kSnprintf:
          out.append(buffer, static_cast<size_t>(std::snprintf(buffer, sizeof buffer, "%.*g,", p, v)));
          break;
      }
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(numbers.size()));
  state.counters["ns_per_number"] = benchmark::Counter(static_cast<double>(state.iterations() * numbers.size()),
                                                       benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK_CAPTURE(BM_TraceNumber, append_general, Formatter::kAppendGeneral)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TraceNumber, to_chars_precision_before, Formatter::kToCharsPrecision)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TraceNumber, snprintf, Formatter::kSnprintf)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phevsim

BENCHMARK_MAIN();
