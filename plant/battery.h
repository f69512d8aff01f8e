// Battery pack: equivalent circuit (paper eqs. 13-19), lumped thermal model
// (eqs. 20-27) and state of health (eqs. 28-29) with an ageing law.
//
// Sign convention: current I > 0 discharges the pack; power > 0 leaves the pack.
// All cells are identical; the pack is Ns in series x Np in parallel.
#pragma once

#include <array>
#include <string>

#include "plant/common/table.h"

namespace phevsim {
namespace config {
class BatterySpec;
}

constexpr int kMaxDiffusionBranches = 4;

// Parameters, fixed for a run. Built once from a BatterySpec.
struct BatteryParams {
  // Cell tables over (soc fraction 0..1, temperature K).
  Table2D cell_ocv_V;
  Table2D cell_r_ohm_ohm;        // ohmic resistance, scaled to cell_capacity_Ah, new cell
  Table2D cell_r_diff_ohm;       // total diffusion resistance (sum over branches), new cell
  Table2D cell_tau_diff_s;       // time constant of the table's single RC branch
  Table1D cell_docv_dT_V_per_K;  // over soc fraction
  int diffusion_branches = 2;
  // Share of the total diffusion resistance and of its time constant per branch.
  std::array<double, kMaxDiffusionBranches> branch_resistance_share{};
  std::array<double, kMaxDiffusionBranches> branch_tau_factor{};
  double charge_transfer_fraction = 0.2;   // R_ct = fraction * R_ohm
  double connection_resistance_ohm = 0.0;  // pack level (R_add)
  int series_cells = 1;
  int parallel_cells = 1;
  double cell_capacity_Ah = 1.0;  // new cell
  double hysteresis_max_V = 0.0;  // cell level
  double hysteresis_charge_fraction = 0.02;
  double faraday_efficiency = 1.0;       // applied to charging current
  double max_discharge_current_A = 0.0;  // pack
  double max_charge_current_A = 0.0;     // pack, positive number
  double min_cell_voltage_V = 2.8;
  double max_cell_voltage_V = 4.2;
  double min_soc_frac = 0.1;
  double max_soc_frac = 0.95;
  double heat_capacity_J_per_K = 1.0;  // pack mass * specific heat
  double cooling_conductance_W_per_K = 0.0;
  double eol_resistance_factor = 2.0;
  double ageing_prefactor = 0.0;
  double ageing_activation_J_per_mol = 31500.0;
  double ageing_exponent = 0.55;
  double resistance_growth_per_capacity_loss = 5.0;
};

// Builds the parameters from a spec; `base_dir` resolves the spec's file names.
// Throws Error(kInput / kConfig) on unreadable tables.
BatteryParams make_battery_params(const config::BatterySpec& spec, const std::string& base_dir);

// Everything that evolves.
struct BatteryState {
  double soc_frac = 0.5;
  double temperature_K = 298.15;
  std::array<double, kMaxDiffusionBranches> diffusion_V{};  // cell level, per branch
  double hysteresis_V = 0.0;                                // cell level, signed
  double cell_throughput_Ah = 0.0;                          // ageing input, this run
  // State of health by capacity, fraction (eq. 28) and the resistance factor R/R_new.
  double soh_capacity_frac = 1.0;
  double resistance_factor = 1.0;
};

// A fresh pack state at an initial SOC, temperature and SOH (percent). The SOH
// sets capacity = SOH * rated (eq. 28) and the resistance so that eq. 29 gives the
// same SOH: R = R_new * (1 + (eol_factor - 1) * (1 - SOH)).
BatteryState make_battery_state(const BatteryParams& p, double soc_pct, double temperature_C, double soh_pct);

// Pack capacity now, A·s (Q' of eq. 13).
double battery_capacity_As(const BatteryParams& p, const BatteryState& s);
double battery_capacity_Ah(const BatteryParams& p, const BatteryState& s);

// Terminal power the pack can deliver (discharge, >= 0) or absorb (charge, >= 0)
// over the next step of dt_s without breaking a current, voltage or SOC limit.
struct BatteryLimits {
  double max_discharge_power_W = 0.0;
  double max_charge_power_W = 0.0;
};
BatteryLimits battery_limits(const BatteryParams& p, const BatteryState& s, double dt_s);

// What one step did, pack level.
struct BatteryStepResult {
  double terminal_power_W = 0.0;  // delivered (>0) or absorbed (<0)
  double current_A = 0.0;
  double terminal_voltage_V = 0.0;
  double ocv_V = 0.0;  // pack open-circuit voltage including hysteresis
  // Chemical (free-energy) power leaving the store: OCV_eq * I on discharge,
  // OCV_eq * I * eta_farad on charge. terminal_power_W = chemical_power_W - electrical losses.
  double chemical_power_W = 0.0;
  // Heat terms, eqs. 20-26, W (entropic may be negative).
  double heat_add_W = 0.0;
  double heat_faraday_W = 0.0;
  double heat_entropic_W = 0.0;
  double heat_hysteresis_W = 0.0;
  double heat_ohm_W = 0.0;
  double heat_ct_W = 0.0;
  double heat_diff_W = 0.0;
  double heat_total_W = 0.0;  // eq. 27
  double heat_to_coolant_W = 0.0;
  bool limited = false;  // the request was cut to the limits
};

// Advances the pack by dt_s drawing `power_request_W` at the terminals (cut to the
// limits if needed). Exact discretisation of the RC branches and of the thermal node.
// No allocation. Precondition: dt_s > 0.
BatteryStepResult battery_step(const BatteryParams& p, BatteryState& s, double power_request_W, double ambient_K,
                               double dt_s);

// State of health in percent: by capacity (eq. 28) and by resistance (eq. 29).
double soh_capacity_pct(const BatteryState& s);
double soh_resistance_pct(const BatteryParams& p, const BatteryState& s);

}  // namespace phevsim
