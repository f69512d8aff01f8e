#include "orchestrator/studies/rank.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "controller/dp_manager.h"
#include "controller/energy_manager.h"
#include "orchestrator/core/command_line.h"
#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "plant/common/data_root.h"
#include "plant/common/error.h"
#include "plant/common/files.h"

namespace phevsim {
namespace {

// What a controller needs of the vehicle file.
struct VehicleSpecRef {
  bool has_forecaster = false;
  std::string forecaster;  // absolute
};

constexpr const char* kDefaultVehicle = "plant/data/vehicles/outlander_phev_2019.pbtxt";
constexpr const char* kDpName = "dp";
constexpr double kPercent = 100.0;
constexpr double kGramsPerKg = 1000.0;
constexpr double kMetresPer100Km = 1e5;
// As CycleSpec.repeat's (max).
constexpr long kMaxRepeat = 100;

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, value);
  return buffer;
}

bool is_path(const std::string& name) {
  const std::string extension = ".csv";
  return name.find('/') != std::string::npos ||
         (name.size() > extension.size() &&
          name.compare(name.size() - extension.size(), extension.size(), extension) == 0);
}

// The base of every run: the scenario file's (files absolute), else the defaults.
config::ScenarioSpec base_spec(const RankRequest& r, std::string* base_cycle_name) {
  config::ScenarioSpec spec;
  if (!r.scenario_path.empty()) {
    load_config_file(r.scenario_path, &spec);
    *base_cycle_name =
        spec.cycle().source_case() == config::CycleSpec::kLibrary ? spec.cycle().library() : spec.cycle().file();
  } else {
    spec.set_vehicle_file(join_path(data_root(), kDefaultVehicle));
    spec.set_step_ns(r.step_ns);
    spec.set_initial_soc_pct(r.initial_soc_pct);
  }
  if (!r.vehicle_path.empty()) spec.set_vehicle_file(r.vehicle_path);
  if (r.has_initial_soc) spec.set_initial_soc_pct(r.initial_soc_pct);
  spec.set_charge_sustaining_test(false);  // the targets are set here, per controller
  spec.mutable_output()->set_write_trace(false);
  return spec;
}

// The scenario of one trip: the base with this cycle (the base scenario's own when
// `cycle_arg` is empty) repeated `repeat` times.
LoadedScenario make_scenario(config::ScenarioSpec spec, const std::string& cycle_arg, uint32_t repeat) {
  if (!cycle_arg.empty()) {
    spec.mutable_cycle()->Clear();
    if (is_path(cycle_arg))
      spec.mutable_cycle()->set_file(cycle_arg);
    else
      spec.mutable_cycle()->set_library(cycle_arg);
  }
  spec.mutable_cycle()->set_repeat(repeat);
  spec.set_name("rank");
  spec.mutable_controller()->set_name(kDpName);
  LoadedScenario s = load_scenario_spec(spec, "rank");
  s.sampled.name = s.cycle.name;
  return s;
}

// A controller of the base scenario's parameters, told to end at `target_pct`
// (charge-sustaining when that is the start SOC).
config::ControllerSpec targeted_spec(const config::ControllerSpec& base, const VehicleSpecRef& vehicle,
                                     const std::string& name, double target_pct) {
  config::ControllerSpec c = base;
  c.set_name(name);
  if (name == "cdcs") c.mutable_cdcs()->set_sustain_soc_pct(target_pct);
  if (name == "ecms") c.mutable_ecms()->set_final_soc_target_pct(target_pct);
  if (name == "fuzzy_ml") {
    c.mutable_fuzzy_ml()->set_final_soc_target_pct(target_pct);
    if (!c.fuzzy_ml().has_model_file() && vehicle.has_forecaster)
      c.mutable_fuzzy_ml()->set_model_file(vehicle.forecaster);
  }
  if (name == kDpName) {
    c.mutable_dp()->clear_depletion_pct();
    c.mutable_dp()->set_final_soc_pct(target_pct);
  }
  return c;
}

struct RunOutcome {
  results::RunSummary summary;
  DpEstimate estimate;
  double solve_s = 0;
};

RunOutcome run_one(LoadedScenario& scenario, const config::ControllerSpec& controller) {
  *scenario.spec.mutable_controller() = controller;
  Simulation sim = make_simulation(scenario);
  RunOutcome out;
  auto* dp = dynamic_cast<DpManager*>(sim.manager.get());
  if (dp) dp->set_initial_battery(sim.state.battery);
  const double dt_s = static_cast<double>(scenario.sampled.step_ns) * 1e-9;
  SummaryBuilder summary(scenario.spec.name(), scenario.sampled.name, controller.name(), dt_s);
  const auto t0 = std::chrono::steady_clock::now();
  if (dp) {
    // reset() solves (timed here); run_steps' own reset() keeps that solution, since
    // the route and the start are the same.
    dp->reset(sim.trip);
    out.solve_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  run_steps(sim, scenario.sampled, {&summary});
  out.summary = summary.finish(sim.params, sim.state);
  if (dp) out.estimate = dp->estimate();
  return out;
}

double fuel_L_per_100km(const DpEstimate& e, const VehicleParams& p, double distance_m) {
  return e.fuel_g / (p.engine.fuel_density_kg_per_L * kGramsPerKg) * kMetresPer100Km / distance_m;
}

double gap_pct(double value, double reference) { return (value / reference - 1.0) * kPercent; }

}  // namespace

std::vector<RankRow> rank_controllers(const RankRequest& request) {
  std::string base_cycle;
  const config::ScenarioSpec base = base_spec(request, &base_cycle);
  std::vector<std::string> cycles = request.cycles;
  if (cycles.empty()) {
    if (base_cycle.empty()) throw Error(ErrorCode::kConfig, "rank: no cycle given and no base scenario with one");
    cycles.push_back("");  // the base scenario's own cycle
  }
  std::vector<std::string> names;
  for (const auto& n : energy_manager_names()) {
    if (n != "ev" && n != kDpName) names.push_back(n);
  }
  std::vector<RankRow> all;
  for (const auto& cycle_arg : cycles) {
    for (const uint32_t repeat : request.repeats) {
      LoadedScenario scenario = make_scenario(base, cycle_arg, repeat);
      const VehicleParams params =
          make_vehicle_params(scenario.vehicle, parent_dir(scenario.vehicle_path), scenario.spec);
      VehicleSpecRef vehicle;
      vehicle.has_forecaster = scenario.vehicle.has_soc_forecaster_file();
      vehicle.forecaster = scenario.vehicle.soc_forecaster_file();
      const config::ControllerSpec& base_controller = base.controller();
      const double start_pct = scenario.spec.initial_soc_pct();
      const double target_pct = request.has_final_soc ? request.final_soc_pct : start_pct;
      const double battery_min_pct = params.battery.min_soc_frac * kPercent;
      const double battery_max_pct = params.battery.max_soc_frac * kPercent;
      const std::string trip = scenario.sampled.name;

      // DP to `dp_target_pct`; *missed gets the message when the replay misses its
      // terminal SOC (below it, or above both it and the model's own prediction).
      auto run_dp = [&](double dp_target_pct, std::string* missed) {
        const RunOutcome o = run_one(scenario, targeted_spec(base_controller, vehicle, kDpName, dp_target_pct));
        const double final_pct = o.summary.final_soc_pct();
        const double predicted_pct = std::max(dp_target_pct, o.estimate.final_soc_pct);
        if (final_pct < dp_target_pct - kDpLandingTolerance_pct ||
            final_pct > predicted_pct + kDpLandingTolerance_pct) {
          char line[512];
          std::snprintf(line, sizeof line,
                        "rank: %s: dp missed its terminal SOC: told to end at >= %.2f %%, its model predicted "
                        "%.2f %%, the plant ended at %.2f %% (tolerance %.1f points): the optimum is not valid "
                        "under these conditions",
                        trip.c_str(), dp_target_pct, o.estimate.final_soc_pct, final_pct, kDpLandingTolerance_pct);
          *missed = line;
        }
        return o;
      };

      std::vector<RankRow> rows;
      RankRow dp_row;
      dp_row.cycle = trip;
      dp_row.controller = kDpName;
      dp_row.target_soc_pct = target_pct;
      {
        std::string missed;
        RunOutcome o;
        try {
          o = run_dp(target_pct, &missed);
        } catch (const Error& e) {
          throw Error(e.code(), "rank: " + trip + ": " + e.what());
        }
        if (!missed.empty()) throw Error(ErrorCode::kRuntime, missed);
        dp_row.summary = o.summary;
        dp_row.dp_solve_s = o.solve_s;
        dp_row.dp_estimate_fuel_L_per_100km = fuel_L_per_100km(o.estimate, params, o.summary.distance_km() * 1e3);
        dp_row.dp_estimate_final_soc_pct = o.estimate.final_soc_pct;
        dp_row.dp_estimate_gap_pct = gap_pct(o.summary.fuel_l_per_100km(), dp_row.dp_estimate_fuel_L_per_100km);
        dp_row.has_same_soc = true;
        dp_row.dp_same_soc_corrected_L_per_100km = o.summary.fuel_soc_corrected_l_per_100km();
      }
      for (const auto& name : names) {
        RankRow row;
        row.cycle = trip;
        row.controller = name;
        row.target_soc_pct = target_pct;
        try {
          row.summary = run_one(scenario, targeted_spec(base_controller, vehicle, name, target_pct)).summary;
        } catch (const Error& e) {
          row.status = e.what();
          rows.push_back(row);
          continue;
        }
        row.on_target = std::fabs(row.summary.final_soc_pct() - target_pct) <= kRankSocTolerance_pct;
        row.gap_soc_corrected_pct =
            gap_pct(row.summary.fuel_soc_corrected_l_per_100km(), dp_row.summary.fuel_soc_corrected_l_per_100km());
        if (request.same_final_soc_dp) {
          const double own_pct = std::clamp(row.summary.final_soc_pct(), battery_min_pct, battery_max_pct);
          RunOutcome o;
          std::string missed;
          bool solved = true;
          try {
            o = run_dp(own_pct, &missed);
          } catch (const Error&) {
            solved = false;  // a final SOC no policy reaches from the start: not comparable ("-")
          }
          // A replay that misses a reachable one is the yardstick failing.
          if (!missed.empty()) throw Error(ErrorCode::kRuntime, missed);
          if (solved) {
            row.dp_same_soc_corrected_L_per_100km = o.summary.fuel_soc_corrected_l_per_100km();
            row.gap_same_final_soc_pct =
                gap_pct(row.summary.fuel_soc_corrected_l_per_100km(), row.dp_same_soc_corrected_L_per_100km);
            row.has_same_soc = true;
          }
        }
        rows.push_back(row);
      }
      all.push_back(dp_row);
      all.insert(all.end(), rows.begin(), rows.end());
    }
  }
  return all;
}

std::string rank_table(const std::vector<RankRow>& rows) {
  std::vector<std::vector<std::string>> cells = {
      {"cycle", "controller", "fuel L/100km", "electricity kWh/100km", "total gas-eq L/100km", "SOC-corr. fuel L/100km",
       "target SOC %", "final SOC %", "gap SOC-corr. %", "DP same SOC L/100km", "gap same SOC %", "followed"}};
  bool any_off_target = false;
  std::ostringstream notes;
  for (const auto& r : rows) {
    if (r.status != "ok") {
      cells.push_back({r.cycle, r.controller, "failed", "", "", "", "", "", "", "", "", ""});
      notes << "  " << r.cycle << " / " << r.controller << ": " << r.status << "\n";
      continue;
    }
    const auto& s = r.summary;
    const bool dp = r.controller == kDpName;
    cells.push_back(
        {r.cycle, r.controller, format("%.3f", s.fuel_l_per_100km()), format("%.2f", s.electricity_kwh_per_100km()),
         format("%.3f", s.total_gasoline_equivalent_l_per_100km()), format("%.3f", s.fuel_soc_corrected_l_per_100km()),
         format("%.1f", r.target_soc_pct), format("%.2f", s.final_soc_pct()) + (r.on_target ? "  " : " *"),
         dp ? "0" : format("%+.1f", r.gap_soc_corrected_pct),
         r.has_same_soc ? format("%.3f", r.dp_same_soc_corrected_L_per_100km) : "-",
         dp ? "0" : (r.has_same_soc ? format("%+.1f", r.gap_same_final_soc_pct) : "-"),
         s.cycle_not_followed() ? "no" : "yes"});
    if (dp) {
      char line[256];
      std::snprintf(line, sizeof line,
                    "  %s / dp: quasi-static estimate %.3f L/100km to %.2f %% SOC, replay %.3f L/100km to %.2f %% "
                    "(%+.2f %%); solve %.2f s\n",
                    r.cycle.c_str(), r.dp_estimate_fuel_L_per_100km, r.dp_estimate_final_soc_pct, s.fuel_l_per_100km(),
                    s.final_soc_pct(), r.dp_estimate_gap_pct, r.dp_solve_s);
      notes << line;
    }
  }
  for (const auto& r : rows) any_off_target |= r.status == "ok" && !r.on_target;
  std::vector<size_t> widths;
  for (const auto& row : cells) {
    widths.resize(std::max(widths.size(), row.size()), 0);
    for (size_t j = 0; j < row.size(); ++j) widths[j] = std::max(widths[j], row[j].size());
  }
  std::ostringstream os;
  for (const auto& row : cells) {
    for (size_t j = 0; j < row.size(); ++j) {
      const std::string pad(widths[j] - row[j].size(), ' ');
      if (j > 0) os << "  ";
      os << (j < 2 ? row[j] + pad : pad + row[j]);
    }
    os << "\n";
  }
  os << "gap SOC-corr.: SOC-corrected fuel against DP's run to the target; gap same SOC: against DP\n"
        "re-solved and replayed to the controller's own final SOC (both SOC-corrected for the residual).\n";
  if (any_off_target)
    os << "* final SOC more than " << format("%.0f", kRankSocTolerance_pct) << " point from the target.\n";
  os << notes.str();
  return os.str();
}

std::string rank_csv(const std::vector<RankRow>& rows) {
  std::ostringstream os;
  os << "cycle,controller,status,fuel_L_per_100km,electricity_kWh_per_100km,"
        "total_gasoline_equivalent_L_per_100km,fuel_soc_corrected_L_per_100km,final_soc_pct,"
        "gap_soc_corrected_pct,dp_same_soc_fuel_soc_corrected_L_per_100km,gap_same_final_soc_pct,"
        "dp_estimate_fuel_L_per_100km,dp_estimate_final_soc_pct,cycle_followed,target_soc_pct,final_soc_on_target\n";
  auto num = [](double v) { return std::isfinite(v) ? format("%.6g", v) : std::string(); };
  for (const auto& r : rows) {
    const auto& s = r.summary;
    const bool ok = r.status == "ok";
    const bool dp = r.controller == kDpName;
    std::string status = ok ? "ok" : "failed";
    os << r.cycle << ',' << r.controller << ',' << status << ',';
    if (!ok) {
      os << ",,,,,,,,,,," << num(r.target_soc_pct) << ",\n";
      continue;
    }
    os << num(s.fuel_l_per_100km()) << ',' << num(s.electricity_kwh_per_100km()) << ','
       << num(s.total_gasoline_equivalent_l_per_100km()) << ',' << num(s.fuel_soc_corrected_l_per_100km()) << ','
       << num(s.final_soc_pct()) << ',' << num(dp ? 0.0 : r.gap_soc_corrected_pct) << ','
       << (r.has_same_soc ? num(r.dp_same_soc_corrected_L_per_100km) : "") << ','
       << (r.has_same_soc ? num(dp ? 0.0 : r.gap_same_final_soc_pct) : "") << ','
       << (dp ? num(r.dp_estimate_fuel_L_per_100km) : "") << ',' << (dp ? num(r.dp_estimate_final_soc_pct) : "") << ','
       << (s.cycle_not_followed() ? "false" : "true") << ',' << num(r.target_soc_pct) << ','
       << (r.on_target ? "true" : "false") << '\n';
  }
  return os.str();
}

std::string rank_usage() {
  return "usage: phevsim rank [CYCLE...] [--scenario FILE] [--vehicle FILE] [--soc PCT] [--repeat N[,N...]]\n"
         "                    [--final-soc PCT] [--no-same-soc] [--out FILE.csv]\n"
         "\n"
         "Runs every energy manager but ev (cdcs, ecms, fuzzy_ml) on each trip - each CYCLE\n"
         "repeated N times, for every N of --repeat - from the same start SOC, every one told to\n"
         "end at the same final SOC, and ranks them against the dynamic-programming optimum over\n"
         "the known trip (controller dp). The target is given to cdcs as sustain_soc_pct, to ecms\n"
         "and fuzzy_ml as final_soc_target_pct, to dp as final_soc_pct (final >= target).\n"
         "Prints a table and, with --out, writes it as CSV: fuel, electricity, gasoline-\n"
         "equivalent total (8.9 kWh/L), SOC-corrected fuel, target and final SOC, and each\n"
         "controller's gap to DP in percent: against DP's run to the target on SOC-corrected fuel,\n"
         "and against DP re-solved and replayed to the controller's own final SOC (the primary\n"
         "figure; '-' when no policy reaches that SOC from the start). A controller whose final\n"
         "SOC is more than 1 point from the target is marked '*' (CSV: final_soc_on_target).\n"
         "\n"
         "  CYCLE             a library name ('phevsim cycle list') or a CSV file; none: the\n"
         "                    base scenario's cycle (its own repeat is replaced by --repeat)\n"
         "  --scenario FILE   base scenario: vehicle, ambient, battery temperature, auxiliary\n"
         "                    load, payload, wind, SOH, step and every controller's parameters\n"
         "                    come from it (its controller name, output and\n"
         "                    charge_sustaining_test are not used)\n"
         "  --vehicle FILE    vehicle file (default: the scenario's, else\n"
         "                    plant/data/vehicles/outlander_phev_2019.pbtxt)\n"
         "  --soc PCT         initial SOC, percent (default: the scenario's, else 30)\n"
         "  --repeat N[,N..]  trip lengths: repeat each cycle N times, one trip per N (default 1)\n"
         "  --final-soc PCT   final SOC target of every controller, percent (default: the\n"
         "                    initial SOC, charge-sustaining)\n"
         "  --no-same-soc     skip the DP re-solve at each controller's final SOC (faster)\n"
         "  --out FILE.csv    also write the table as CSV\n"
         "  -h, --help        this text\n"
         "\n"
         "A controller that fails is reported in its row and the ranking goes on. DP that cannot\n"
         "reach the target, or whose replay misses its terminal SOC by more than 0.3 points\n"
         "(below it, or above both it and its model's prediction), stops the ranking with an\n"
         "error (a failed run): the optimum would not be a valid yardstick.\n"
         "\n" +
         exit_status_lines(
             {ExitStatus::kOk, ExitStatus::kConfig, ExitStatus::kInput, ExitStatus::kIo, ExitStatus::kRunFailed});
}

namespace {

double parse_percent(const std::string& option, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !(x >= 0 && x <= kPercent)) {
    throw Error(ErrorCode::kConfig, "rank: " + option + " " + v + ": a percentage 0..100 is expected");
  }
  return x;
}

std::vector<uint32_t> parse_repeats(const std::string& v) {
  std::vector<uint32_t> out;
  std::stringstream in(v);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const long n = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || n < 1 || n > kMaxRepeat) {
      throw Error(ErrorCode::kConfig, "rank: --repeat " + v + ": whole numbers 1.." + std::to_string(kMaxRepeat) +
                                          ", comma-separated, are expected");
    }
    out.push_back(static_cast<uint32_t>(n));
  }
  if (out.empty()) throw Error(ErrorCode::kConfig, "rank: --repeat needs at least one count");
  return out;
}

}  // namespace

RankRequest parse_rank_args(const std::vector<std::string>& args, std::string* out_csv, bool* help) {
  RankRequest request;
  out_csv->clear();
  CLI::App app;
  std::string soc, final_soc, repeats;
  app.add_option("cycles", request.cycles);
  app.add_option("--scenario", request.scenario_path);
  app.add_option("--vehicle", request.vehicle_path);
  app.add_option("--soc", soc);
  app.add_option("--final-soc", final_soc);
  app.add_option("--repeat", repeats);
  app.add_option("--out", *out_csv);
  bool no_same_soc = false;
  app.add_flag("--no-same-soc", no_same_soc);
  *help = !parse_command_line(app, args, "rank", rank_usage());
  if (*help) return request;
  if (!soc.empty()) {
    request.initial_soc_pct = parse_percent("--soc", soc);
    request.has_initial_soc = true;
  }
  if (!final_soc.empty()) {
    request.final_soc_pct = parse_percent("--final-soc", final_soc);
    request.has_final_soc = true;
  }
  if (!repeats.empty()) request.repeats = parse_repeats(repeats);
  request.same_final_soc_dp = !no_same_soc;
  if (request.cycles.empty() && request.scenario_path.empty()) {
    throw Error(ErrorCode::kConfig, std::string("rank: no cycle given (and no --scenario)\n") + rank_usage());
  }
  return request;
}

int rank_command(const std::vector<std::string>& args) {
  std::string out;
  bool help = false;
  const RankRequest request = parse_rank_args(args, &out, &help);
  if (help) {
    std::cout << rank_usage();
    return 0;
  }
  const std::vector<RankRow> rows = rank_controllers(request);
  std::cout << rank_table(rows);
  if (!out.empty()) write_file_atomically(out, rank_csv(rows));
  return 0;
}

}  // namespace phevsim
