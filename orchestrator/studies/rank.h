// `phevsim rank [CYCLE...]`: every energy manager (energy_manager_names() without "ev")
// on each trip (a cycle repeated N times) from the same start, each told to end at the
// same final SOC, compared with the dynamic-programming optimum
// (docs/dynamic-programming.md). The conditions (vehicle, ambient, auxiliary load,
// payload, SOH, step, every controller's parameters) come from a base scenario when
// one is given.
//
// The final SOC target: --final-soc (cdcs sustain_soc_pct, ecms and fuzzy_ml
// final_soc_target_pct, dp final_soc_pct), else the start SOC (charge-sustaining).
// Two comparisons at a common final SOC, both plant against plant:
//  - gap_soc_corrected_pct: SOC-corrected fuel (RunSummary.fuel_soc_corrected, net
//    battery energy charged at the vehicle's stated rate) against DP's run to the target.
//    Cheap, but the stated rate is an assumption.
//  - gap_same_final_soc_pct: against DP re-solved and replayed with the terminal SOC set
//    to that controller's own final SOC (DP "final >= s_c"), both SOC-corrected for the
//    small residual. This is the primary figure.
// A controller whose final SOC is more than kRankSocTolerance_pct from the target is
// marked (RankRow::on_target). A DP replay that misses its own terminal SOC (below it,
// or above both it and the model's own prediction, by more than kDpLandingTolerance_pct)
// throws Error(kRuntime): the yardstick is broken, no row is made of it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "results.pb.h"

namespace phevsim {

// A controller's final SOC further than this from the target is marked, percent points.
constexpr double kRankSocTolerance_pct = 1.0;
// DP's replay lands on its terminal SOC to within this, percent points (issue 11).
constexpr double kDpLandingTolerance_pct = 0.3;

struct RankRequest {
  std::vector<std::string> cycles;  // library names or CSV paths; empty: the base scenario's cycle
  std::string scenario_path;        // base scenario; empty: defaults (25 degC, no extra load)
  std::string vehicle_path;         // overrides the scenario's; default plant/data/vehicles/outlander_phev_2019.pbtxt
  bool has_initial_soc = false;     // else the scenario's initial_soc_pct (30 without a scenario)
  double initial_soc_pct = 30;
  std::vector<uint32_t> repeats = {1};  // trip lengths: each cycle repeated this many times
  bool has_final_soc = false;           // else the start SOC (charge-sustaining)
  double final_soc_pct = 0;
  uint64_t step_ns = 100000000;   // without a scenario, 0.1 s
  bool same_final_soc_dp = true;  // also solve DP at each controller's final SOC
};

// The command line after `phevsim rank` as a request (all parsing is here). Throws
// Error(kConfig) for a bad option or value. *help is set for -h / --help, *out_csv to
// the --out file (empty without).
RankRequest parse_rank_args(const std::vector<std::string>& args, std::string* out_csv, bool* help);

struct RankRow {
  std::string cycle;  // the trip: cycle name, "_xN" when repeated
  std::string controller;
  double target_soc_pct = 0;  // the final SOC every controller was given
  bool on_target = true;      // final SOC within kRankSocTolerance_pct of the target
  std::string status = "ok";  // "ok" or the error that stopped the run
  results::RunSummary summary;
  double gap_soc_corrected_pct = 0;              // against DP's replay to the target
  double dp_same_soc_corrected_L_per_100km = 0;  // DP replayed to this row's final SOC
  double gap_same_final_soc_pct = 0;
  bool has_same_soc = false;
  // The DP row: the quasi-static model's own prediction of the run and the solve time.
  double dp_estimate_fuel_L_per_100km = 0;
  double dp_estimate_final_soc_pct = 0;
  double dp_estimate_gap_pct = 0;  // (replay fuel - estimate) / estimate
  double dp_solve_s = 0;           // wall time of the solve (not in the CSV)
};

// Runs everything; a controller that fails (bad configuration) gets a row with its
// status and the ranking goes on. Throws Error for a bad scenario, vehicle or cycle, and
// Error(kRuntime) when DP is infeasible at the target or misses its terminal SOC.
std::vector<RankRow> rank_controllers(const RankRequest& request);
std::string rank_table(const std::vector<RankRow>& rows);
std::string rank_csv(const std::vector<RankRow>& rows);

// The command line after `phevsim rank`; returns the exit status.
int rank_command(const std::vector<std::string>& args);
std::string rank_usage();

}  // namespace phevsim
