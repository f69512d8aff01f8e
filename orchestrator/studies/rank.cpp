#include "orchestrator/studies/rank.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "controller/dp_manager.h"
#include "controller/energy_manager.h"
#include "orchestrator/core/config_loader.h"
#include "plant/common/files.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "plant/common/data_root.h"
#include "plant/common/error.h"

namespace phevsim {
namespace {

constexpr const char* kDefaultVehicle = "plant/data/vehicles/outlander_phev_2019.pbtxt";
constexpr const char* kDpName = "dp";
constexpr double kPercent = 100.0;
constexpr double kGramsPerKg = 1000.0;
constexpr double kMetresPer100Km = 1e5;

std::string format(const char* pattern, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, pattern, value);
  return buffer;
}

bool is_path(const std::string& name) {
  const std::string extension = ".csv";
  return name.find('/') != std::string::npos ||
         (name.size() > extension.size() && name.compare(name.size() - extension.size(), extension.size(), extension) == 0);
}

// The scenario of one rank run: the cycle, the vehicle, the start, defaults elsewhere.
LoadedScenario make_scenario(const std::string& cycle_arg, const std::string& vehicle_path, const RankRequest& r) {
  LoadedScenario s;
  s.path = "rank";
  s.spec.set_name("rank_" + cycle_arg);
  s.spec.set_vehicle_file(vehicle_path);
  if (is_path(cycle_arg)) s.spec.mutable_cycle()->set_file(cycle_arg);
  else s.spec.mutable_cycle()->set_library(cycle_arg);
  s.spec.set_initial_soc_pct(r.initial_soc_pct);
  s.spec.set_step_ns(r.step_ns);
  s.spec.mutable_controller()->set_name(kDpName);
  s.vehicle_path = vehicle_path;
  load_config_file(vehicle_path, &s.vehicle);
  s.cycle = is_path(cycle_arg) ? load_cycle_csv(cycle_arg) : library_cycle(cycle_arg);
  s.sampled = sample_cycle(s.cycle, r.step_ns);
  if (s.sampled.steps == 0) throw Error(ErrorCode::kInput, "rank: cycle '" + cycle_arg + "' is shorter than one step");
  return s;
}

// Each controller told to end where it started (charge-sustaining at the start SOC).
config::ControllerSpec charge_sustaining_spec(const std::string& name, double soc_pct) {
  config::ControllerSpec c;
  c.set_name(name);
  if (name == "cdcs") c.mutable_cdcs()->set_sustain_soc_pct(soc_pct);
  if (name == "ecms") c.mutable_ecms()->set_final_soc_target_pct(soc_pct);
  if (name == "fuzzy_ml") c.mutable_fuzzy_ml()->set_final_soc_target_pct(soc_pct);
  if (name == kDpName) c.mutable_dp()->set_depletion_pct(0);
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
  const std::string vehicle =
      request.vehicle_path.empty() ? join_path(data_root(), kDefaultVehicle) : request.vehicle_path;
  std::vector<std::string> names;
  for (const auto& n : energy_manager_names()) {
    if (n != "ev" && n != kDpName) names.push_back(n);
  }
  std::vector<RankRow> all;
  for (const auto& cycle_arg : request.cycles) {
    LoadedScenario scenario = make_scenario(cycle_arg, vehicle, request);
    const VehicleParams params = make_vehicle_params(scenario.vehicle, parent_dir(scenario.vehicle_path), scenario.spec);
    const double battery_min_pct = params.battery.min_soc_frac * kPercent;
    const double battery_max_pct = params.battery.max_soc_frac * kPercent;
    std::vector<RankRow> rows;

    // The optimum, charge-sustaining.
    RankRow dp_row;
    dp_row.cycle = scenario.sampled.name;
    dp_row.controller = kDpName;
    try {
      const RunOutcome o = run_one(scenario, charge_sustaining_spec(kDpName, request.initial_soc_pct));
      dp_row.summary = o.summary;
      dp_row.dp_solve_s = o.solve_s;
      dp_row.dp_estimate_fuel_L_per_100km = fuel_L_per_100km(o.estimate, params, o.summary.distance_km() * 1e3);
      dp_row.dp_estimate_final_soc_pct = o.estimate.final_soc_pct;
      dp_row.dp_estimate_gap_pct = gap_pct(o.summary.fuel_l_per_100km(), dp_row.dp_estimate_fuel_L_per_100km);
      dp_row.has_same_soc = true;
      dp_row.dp_same_soc_corrected_L_per_100km = o.summary.fuel_soc_corrected_l_per_100km();
    } catch (const Error& e) {
      dp_row.status = e.what();
    }
    const bool dp_ok = dp_row.status == "ok";

    for (const auto& name : names) {
      RankRow row;
      row.cycle = scenario.sampled.name;
      row.controller = name;
      try {
        row.summary = run_one(scenario, charge_sustaining_spec(name, request.initial_soc_pct)).summary;
      } catch (const Error& e) {
        row.status = e.what();
        rows.push_back(row);
        continue;
      }
      if (dp_ok) {
        row.gap_soc_corrected_pct =
            gap_pct(row.summary.fuel_soc_corrected_l_per_100km(), dp_row.summary.fuel_soc_corrected_l_per_100km());
      }
      if (request.same_final_soc_dp) {
        config::ControllerSpec same = charge_sustaining_spec(kDpName, request.initial_soc_pct);
        same.mutable_dp()->set_final_soc_pct(std::clamp(row.summary.final_soc_pct(), battery_min_pct, battery_max_pct));
        try {
          const RunOutcome o = run_one(scenario, same);
          row.dp_same_soc_corrected_L_per_100km = o.summary.fuel_soc_corrected_l_per_100km();
          row.gap_same_final_soc_pct =
              gap_pct(row.summary.fuel_soc_corrected_l_per_100km(), row.dp_same_soc_corrected_L_per_100km);
          row.has_same_soc = true;
        } catch (const Error&) {
          row.has_same_soc = false;  // e.g. a final SOC DP cannot reach: shown as "-"
        }
      }
      rows.push_back(row);
    }
    all.push_back(dp_row);
    all.insert(all.end(), rows.begin(), rows.end());
  }
  return all;
}

std::string rank_table(const std::vector<RankRow>& rows) {
  std::vector<std::vector<std::string>> cells = {
      {"cycle", "controller", "fuel L/100km", "electricity kWh/100km", "total gas-eq L/100km",
       "SOC-corr. fuel L/100km", "final SOC %", "gap SOC-corr. %", "DP same SOC L/100km", "gap same SOC %",
       "followed"}};
  std::ostringstream notes;
  for (const auto& r : rows) {
    if (r.status != "ok") {
      cells.push_back({r.cycle, r.controller, "failed", "", "", "", "", "", "", "", ""});
      notes << "  " << r.cycle << " / " << r.controller << ": " << r.status << "\n";
      continue;
    }
    const auto& s = r.summary;
    const bool dp = r.controller == kDpName;
    cells.push_back({r.cycle, r.controller, format("%.3f", s.fuel_l_per_100km()),
                     format("%.2f", s.electricity_kwh_per_100km()),
                     format("%.3f", s.total_gasoline_equivalent_l_per_100km()),
                     format("%.3f", s.fuel_soc_corrected_l_per_100km()), format("%.2f", s.final_soc_pct()),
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
  os << "gap SOC-corr.: SOC-corrected fuel against DP's charge-sustaining run; gap same SOC: against DP\n"
        "replayed to the controller's own final SOC (both SOC-corrected for the residual).\n";
  os << notes.str();
  return os.str();
}

std::string rank_csv(const std::vector<RankRow>& rows) {
  std::ostringstream os;
  os << "cycle,controller,status,fuel_L_per_100km,electricity_kWh_per_100km,"
        "total_gasoline_equivalent_L_per_100km,fuel_soc_corrected_L_per_100km,final_soc_pct,"
        "gap_soc_corrected_pct,dp_same_soc_fuel_soc_corrected_L_per_100km,gap_same_final_soc_pct,"
        "dp_estimate_fuel_L_per_100km,dp_estimate_final_soc_pct,cycle_followed\n";
  auto num = [](double v) { return std::isfinite(v) ? format("%.6g", v) : std::string(); };
  for (const auto& r : rows) {
    const auto& s = r.summary;
    const bool ok = r.status == "ok";
    const bool dp = r.controller == kDpName;
    std::string status = ok ? "ok" : "failed";
    os << r.cycle << ',' << r.controller << ',' << status << ',';
    if (!ok) {
      os << ",,,,,,,,,,\n";
      continue;
    }
    os << num(s.fuel_l_per_100km()) << ',' << num(s.electricity_kwh_per_100km()) << ','
       << num(s.total_gasoline_equivalent_l_per_100km()) << ',' << num(s.fuel_soc_corrected_l_per_100km()) << ','
       << num(s.final_soc_pct()) << ',' << num(dp ? 0.0 : r.gap_soc_corrected_pct) << ','
       << (r.has_same_soc ? num(r.dp_same_soc_corrected_L_per_100km) : "") << ','
       << (r.has_same_soc ? num(dp ? 0.0 : r.gap_same_final_soc_pct) : "") << ','
       << (dp ? num(r.dp_estimate_fuel_L_per_100km) : "") << ',' << (dp ? num(r.dp_estimate_final_soc_pct) : "")
       << ',' << (s.cycle_not_followed() ? "false" : "true") << '\n';
  }
  return os.str();
}

const char* rank_usage() {
  return "usage: phevsim rank CYCLE... [--vehicle FILE] [--soc PCT] [--out FILE.csv]\n"
         "\n"
         "Runs every energy manager (cdcs, ecms, fuzzy_ml, ... but not ev) on each cycle from\n"
         "the same start, each told to end at its start SOC (charge-sustaining), and ranks them\n"
         "against the dynamic-programming optimum over the known cycle (controller dp).\n"
         "Prints a table and, with --out, writes it as CSV: fuel, electricity, gasoline-\n"
         "equivalent total (8.9 kWh/L), SOC-corrected fuel, final SOC, and each controller's gap\n"
         "to DP in percent: against DP's charge-sustaining run on SOC-corrected fuel, and\n"
         "against DP re-solved to the controller's own final SOC (the primary figure).\n"
         "\n"
         "  CYCLE            a library name ('phevsim cycle list') or a CSV file\n"
         "  --vehicle FILE   vehicle file (default: plant/data/vehicles/outlander_phev_2019.pbtxt)\n"
         "  --soc PCT        initial SOC, percent (default 30)\n"
         "  --out FILE.csv   also write the table as CSV\n"
         "  --no-same-soc    skip the DP re-solve at each controller's final SOC (faster)\n"
         "  -h, --help       this text\n"
         "\n"
         "A controller that fails is reported in its row and the ranking goes on.\n";
}

int rank_command(const std::vector<std::string>& args) {
  RankRequest request;
  std::string out;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* what) {
      if (i + 1 >= args.size()) throw Error(ErrorCode::kConfig, std::string("rank: ") + a + " needs " + what);
      return args[++i];
    };
    if (a == "-h" || a == "--help") {
      std::cout << rank_usage();
      return 0;
    } else if (a == "--vehicle") {
      request.vehicle_path = value("a vehicle file");
    } else if (a == "--soc") {
      const std::string v = value("a percentage");
      char* end = nullptr;
      request.initial_soc_pct = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(request.initial_soc_pct >= 0 && request.initial_soc_pct <= kPercent)) {
        throw Error(ErrorCode::kConfig, "rank: --soc " + v + ": a percentage 0..100 is expected");
      }
    } else if (a == "--out") {
      out = value("a CSV file");
    } else if (a == "--no-same-soc") {
      request.same_final_soc_dp = false;
    } else if (!a.empty() && a[0] == '-') {
      throw Error(ErrorCode::kConfig, "rank: unknown option '" + a + "'\n" + rank_usage());
    } else {
      request.cycles.push_back(a);
    }
  }
  if (request.cycles.empty()) throw Error(ErrorCode::kConfig, std::string("rank: no cycle given\n") + rank_usage());
  const std::vector<RankRow> rows = rank_controllers(request);
  std::cout << rank_table(rows);
  if (!out.empty()) write_file_atomically(out, rank_csv(rows));
  return 0;
}

}  // namespace phevsim
