// `phevsim rank CYCLE...`: every energy manager (energy_manager_names() without "ev")
// on each cycle from the same start, charge-sustaining at the start SOC, compared with
// the dynamic-programming optimum (docs/dynamic-programming.md).
//
// Two comparisons at a common final SOC, both plant against plant:
//  - gap_soc_corrected_pct: SOC-corrected fuel (RunSummary.fuel_soc_corrected, net
//    battery energy charged at the vehicle's stated rate) against DP's charge-sustaining
//    run. Cheap, but the stated rate is an assumption: a controller that ends above its
//    start is credited at that rate, whatever the charge really cost.
//  - gap_same_final_soc_pct: against DP re-solved and replayed with the terminal SOC set
//    to that controller's own final SOC (DP "final >= s_c"), both SOC-corrected for the
//    small residual. No rate assumption is needed for the bulk of the SOC difference,
//    which is why this is the primary figure.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "results.pb.h"

namespace phevsim {

struct RankRequest {
  std::vector<std::string> cycles;   // library names or CSV paths
  std::string vehicle_path;          // empty: plant/data/vehicles/outlander_phev_2019.pbtxt
  double initial_soc_pct = 30;
  uint64_t step_ns = 100000000;      // the scenario default, 0.1 s
  bool same_final_soc_dp = true;     // also solve DP at each controller's final SOC
};

struct RankRow {
  std::string cycle;
  std::string controller;
  std::string status = "ok";         // "ok" or the error that stopped the run
  results::RunSummary summary;
  double gap_soc_corrected_pct = 0;  // against DP's charge-sustaining replay
  double dp_same_soc_corrected_L_per_100km = 0;  // DP replayed to this row's final SOC
  double gap_same_final_soc_pct = 0;
  bool has_same_soc = false;
  // The DP row: the quasi-static model's own prediction of the run and the solve time.
  double dp_estimate_fuel_L_per_100km = 0;
  double dp_estimate_final_soc_pct = 0;
  double dp_estimate_gap_pct = 0;    // (replay fuel - estimate) / estimate
  double dp_solve_s = 0;             // wall time of the solve (not in the CSV)
};

// Runs everything; a controller that fails (bad configuration, infeasible) gets a row
// with its status and the ranking goes on. Throws Error for a bad vehicle or cycle.
std::vector<RankRow> rank_controllers(const RankRequest& request);
std::string rank_table(const std::vector<RankRow>& rows);
std::string rank_csv(const std::vector<RankRow>& rows);

// The command line after `phevsim rank`; returns the exit status.
int rank_command(const std::vector<std::string>& args);
const char* rank_usage();

}  // namespace phevsim
