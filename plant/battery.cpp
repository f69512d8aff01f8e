// Battery pack model: see plant/battery.h and docs/model-battery.md (equation map).
#include "plant/battery.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "plant/common/csv.h"
#include "plant/common/data_root.h"
#include "plant/common/error.h"
#include "plant/common/units.h"
#include "vehicle.pb.h"

namespace phevsim {
namespace {

constexpr double kGasConstant_J_per_molK = 8.314;  // value used by Wang et al. 2011, eq. 5
// Branch time constants span tau1 / kTauSpread .. tau1 * kTauSpread (geometric).
constexpr double kTauSpread = 3.0;
// Below this dt/tau the series of -expm1(-x)/x is used (relative error < 1e-16).
constexpr double kSmallRatio = 1e-8;
// Wang's Ah-throughput A = cycles x DOD x capacity counts each cycle once; our throughput
// counts charge and discharge, so half of it enters the ageing law.
constexpr double kAgeingThroughputPerAbsoluteAh = 0.5;
// Wang et al. 2011 fitted the law on A123 ANR26650 cells of 2.2 Ah: their Ah-throughput is that
// cell's. Our cell's throughput is carried over at the same number of equivalent full cycles.
constexpr double kWangReferenceCellCapacity_Ah = 2.2;
// Below this throughput ratio the ageing increment uses its 2nd-order series (relative error < ratio^2 / 4).
constexpr double kAgeingSeriesRatio = 1e-4;

// phi(x) = (1 - exp(-x)) / x: the mean over a step of a unit exponential decay, x = dt/tau >= 0.
inline double mean_decay(double x, double* decay) {
  const double em = std::expm1(-x);  // exp(-x) - 1
  *decay = 1.0 + em;
  if (x < kSmallRatio) return 1.0 - 0.5 * x;
  return -em / x;
}

// Everything the step and the limits need, evaluated at the start of a step. The pack
// terminal voltage averaged over the step is V(I) = e_avg_V - r_avg_ohm * I (affine in I).
struct OperatingPoint {
  double ocv_eq_V = 0.0;     // pack equilibrium OCV (no hysteresis)
  double hyst_pack_V = 0.0;  // Ns * h, signed (delta U_hyst of eq. 17, our sign)
  double r_add_ohm = 0.0;
  double r_ohm_pack_ohm = 0.0;
  double r_ct_pack_ohm = 0.0;
  double branch_r_cell_ohm[kMaxDiffusionBranches] = {};
  double branch_decay[kMaxDiffusionBranches] = {};  // exp(-dt/tau)
  double branch_mean[kMaxDiffusionBranches] = {};   // (1-exp(-dt/tau)) tau/dt
  double e_avg_V = 0.0;
  double r_avg_ohm = 0.0;
  double capacity_As = 0.0;
  double max_discharge_current_A = 0.0;  // >= 0
  double max_charge_current_A = 0.0;     // >= 0, magnitude
  double max_discharge_power_W = 0.0;
  double max_charge_power_W = 0.0;
};

// Largest current magnitude allowed by an affine voltage bound: headroom_V >= r_ohm * I.
inline double voltage_bound_A(double headroom_V, double r_ohm) {
  if (headroom_V <= 0.0) return 0.0;
  if (r_ohm <= 0.0) return std::numeric_limits<double>::infinity();
  return headroom_V / r_ohm;
}

OperatingPoint evaluate(const BatteryParams& p, const BatteryState& s, double dt_s) {
  OperatingPoint op;
  const double ns = p.series_cells;
  const double series_over_parallel = ns / p.parallel_cells;
  const double soc = s.soc_frac;
  const double temp_K = s.temperature_K;

  op.ocv_eq_V = ns * p.cell_ocv_V(soc, temp_K);
  op.hyst_pack_V = ns * s.hysteresis_V;
  const double r_ohm_cell_ohm = p.cell_r_ohm_ohm(soc, temp_K) * s.resistance_factor;
  const double r_diff_cell_ohm = p.cell_r_diff_ohm(soc, temp_K) * s.resistance_factor;
  const double tau_s = p.cell_tau_diff_s(soc, temp_K);
  op.r_add_ohm = p.connection_resistance_ohm;                                             // eq. 14: dU_add = -I R_add
  op.r_ohm_pack_ohm = series_over_parallel * r_ohm_cell_ohm;                              // eq. 15
  op.r_ct_pack_ohm = series_over_parallel * p.charge_transfer_fraction * r_ohm_cell_ohm;  // eq. 16
  const double r_series_ohm = op.r_add_ohm + op.r_ohm_pack_ohm + op.r_ct_pack_ohm;

  // Coefficients of the pack voltage: just after the current step (start), averaged over the
  // step, and at the end of the step (eq. 18 branches, exact for constant current).
  double v_start_sum_V = 0.0, v_mean_sum_V = 0.0, v_end_sum_V = 0.0;
  double r_mean_sum_ohm = 0.0, r_end_sum_ohm = 0.0;
  for (int i = 0; i < p.diffusion_branches; ++i) {
    const double r_i = p.branch_resistance_share[i] * r_diff_cell_ohm;
    const double tau_i = p.branch_tau_factor[i] * tau_s;
    double decay;
    const double mean = mean_decay(dt_s / tau_i, &decay);
    op.branch_r_cell_ohm[i] = r_i;
    op.branch_decay[i] = decay;
    op.branch_mean[i] = mean;
    v_start_sum_V += s.diffusion_V[i];
    v_mean_sum_V += s.diffusion_V[i] * mean;
    v_end_sum_V += s.diffusion_V[i] * decay;
    r_mean_sum_ohm += r_i * (1.0 - mean);
    r_end_sum_ohm += r_i * (1.0 - decay);
  }
  const double e_open_V = op.ocv_eq_V + op.hyst_pack_V;
  op.e_avg_V = e_open_V - ns * v_mean_sum_V;
  op.r_avg_ohm = r_series_ohm + series_over_parallel * r_mean_sum_ohm;
  const double e_start_V = e_open_V - ns * v_start_sum_V;
  const double e_end_V = e_open_V - ns * v_end_sum_V;
  const double r_end_ohm = r_series_ohm + series_over_parallel * r_end_sum_ohm;

  op.capacity_As = battery_capacity_As(p, s);
  const double v_min_pack_V = ns * p.min_cell_voltage_V;
  const double v_max_pack_V = ns * p.max_cell_voltage_V;

  // Discharge (I > 0): under constant current the voltage is monotone in time, so the start
  // and end values bound it over the step.
  double i_dis_A = p.max_discharge_current_A;
  i_dis_A = std::min(i_dis_A, voltage_bound_A(e_start_V - v_min_pack_V, r_series_ohm));
  i_dis_A = std::min(i_dis_A, voltage_bound_A(e_end_V - v_min_pack_V, r_end_ohm));
  i_dis_A = std::min(i_dis_A, (soc - p.min_soc_frac) * op.capacity_As / dt_s);
  if (op.r_avg_ohm > 0.0) i_dis_A = std::min(i_dis_A, op.e_avg_V / (2.0 * op.r_avg_ohm));  // peak of P(I)
  op.max_discharge_current_A = std::max(0.0, i_dis_A);

  // Charge (I < 0), as magnitudes.
  double i_chg_A = p.max_charge_current_A;
  i_chg_A = std::min(i_chg_A, voltage_bound_A(v_max_pack_V - e_start_V, r_series_ohm));
  i_chg_A = std::min(i_chg_A, voltage_bound_A(v_max_pack_V - e_end_V, r_end_ohm));
  i_chg_A = std::min(i_chg_A, (p.max_soc_frac - soc) * op.capacity_As / (p.faraday_efficiency * dt_s));
  op.max_charge_current_A = std::max(0.0, i_chg_A);

  const double i_d = op.max_discharge_current_A;
  const double i_c = op.max_charge_current_A;
  op.max_discharge_power_W = std::max(0.0, i_d * (op.e_avg_V - op.r_avg_ohm * i_d));
  op.max_charge_power_W = std::max(0.0, i_c * (op.e_avg_V + op.r_avg_ohm * i_c));
  return op;
}

// Resistance share and time-constant factor of each of n branches: tau factors geometric over
// [1/kTauSpread, kTauSpread]; shares proportional to 1/sqrt(factor), which makes both
// sum(share) = 1 (total resistance = r1) and sum(share * factor) = 1 (resistance-weighted mean
// time constant = tau1) because the factors are log-symmetric about 1.
void spread_branches(int n, BatteryParams* p) {
  double norm = 0.0;
  for (int i = 0; i < n; ++i) {
    const double exponent = (n == 1) ? 0.0 : (2.0 * i / (n - 1) - 1.0);
    p->branch_tau_factor[i] = std::pow(kTauSpread, exponent);
    p->branch_resistance_share[i] = 1.0 / std::sqrt(p->branch_tau_factor[i]);
    norm += p->branch_resistance_share[i];
  }
  for (int i = 0; i < n; ++i) p->branch_resistance_share[i] /= norm;
  for (int i = n; i < kMaxDiffusionBranches; ++i) {
    p->branch_tau_factor[i] = 1.0;
    p->branch_resistance_share[i] = 0.0;
  }
}

struct CellGrid {
  std::vector<double> soc, temperature_K;
  std::vector<double> ocv_V, r_ohm_ohm, r_diff_ohm, tau_s;  // row-major [soc][temperature]
};

CellGrid read_cell_grid(const std::string& path, double cell_capacity_Ah, double charge_transfer_fraction,
                        double resistance_scale) {
  const CsvGrid grid = read_grid(path, "soc", "temperature_K", {"ocv_V", "r0_ohm", "r1_ohm", "tau1_s", "capacity_Ah"});
  const CsvTable& t = grid.table;
  const int c_t = t.column("temperature_K"), c_ocv = t.column("ocv_V");
  const int c_r0 = t.column("r0_ohm"), c_r1 = t.column("r1_ohm"), c_tau = t.column("tau1_s");
  const int c_cap = t.column("capacity_Ah");

  CellGrid g;
  g.soc = grid.row_axis;
  g.temperature_K = grid.column_axis;
  if (g.soc.front() < 0.0 || g.soc.back() > 1.0) {
    throw Error(ErrorCode::kInput, path + ": column 'soc' is a fraction, allowed 0..1 (found " +
                                       std::to_string(g.soc.front()) + ".." + std::to_string(g.soc.back()) + ")");
  }
  for (size_t k = 0; k < t.rows.size(); ++k) {
    const auto& r = t.rows[k];
    const std::string where = path + ":" + std::to_string(t.line_numbers[k]) + ": ";
    if (!(r[c_t] > 0.0)) throw Error(ErrorCode::kInput, where + "temperature_K must be > 0 (absolute)");
    if (!(r[c_ocv] > 0.0)) throw Error(ErrorCode::kInput, where + "ocv_V must be > 0");
    if (!(r[c_r0] > 0.0)) throw Error(ErrorCode::kInput, where + "r0_ohm must be > 0");
    if (!(r[c_r1] >= 0.0)) throw Error(ErrorCode::kInput, where + "r1_ohm must be >= 0");
    if (!(r[c_tau] > 0.0)) throw Error(ErrorCode::kInput, where + "tau1_s must be > 0");
    if (!(r[c_cap] > 0.0)) throw Error(ErrorCode::kInput, where + "capacity_Ah must be > 0");
  }
  const size_t n = grid.row_of.size();
  g.ocv_V.assign(n, 0.0);
  g.r_ohm_ohm.assign(n, 0.0);
  g.r_diff_ohm.assign(n, 0.0);
  g.tau_s.assign(n, 0.0);
  for (size_t idx = 0; idx < n; ++idx) {
    const auto& r = t.rows[grid.row_of[idx]];
    // R scales as 1/capacity for a cell of the same chemistry and design, times the
    // spec's design factor (a power cell against the table's energy cell).
    const double scale = r[c_cap] / cell_capacity_Ah * resistance_scale;
    g.ocv_V[idx] = r[c_ocv];
    g.r_ohm_ohm[idx] = r[c_r0] * scale / (1.0 + charge_transfer_fraction);
    g.r_diff_ohm[idx] = r[c_r1] * scale;
    g.tau_s[idx] = r[c_tau];
  }
  return g;
}

}  // namespace

BatteryParams make_battery_params(const config::BatterySpec& spec, const std::string& base_dir) {
  BatteryParams p;
  const std::string where = "battery spec: ";
  if (spec.diffusion_branches() < 1 || spec.diffusion_branches() > static_cast<uint32_t>(kMaxDiffusionBranches)) {
    throw Error(ErrorCode::kConfig, where + "diffusion_branches = " + std::to_string(spec.diffusion_branches()) +
                                        ", allowed 1.." + std::to_string(kMaxDiffusionBranches));
  }
  if (!(spec.cell_capacity_ah() > 0.0)) {
    throw Error(ErrorCode::kConfig, where + "cell_capacity_Ah must be > 0");
  }
  if (spec.series_cells() < 1 || spec.parallel_cells() < 1) {
    throw Error(ErrorCode::kConfig, where + "series_cells and parallel_cells must be >= 1");
  }
  if (!(spec.min_soc_pct() < spec.max_soc_pct())) {
    throw Error(ErrorCode::kConfig, where + "min_soc_pct (" + std::to_string(spec.min_soc_pct()) +
                                        ") must be below max_soc_pct (" + std::to_string(spec.max_soc_pct()) + ")");
  }
  if (!(spec.min_cell_voltage_v() < spec.max_cell_voltage_v())) {
    throw Error(ErrorCode::kConfig, where + "min_cell_voltage_V must be below max_cell_voltage_V");
  }
  if (!(spec.faraday_efficiency() > 0.0 && spec.faraday_efficiency() <= 1.0)) {
    throw Error(ErrorCode::kConfig, where + "faraday_efficiency must be in (0, 1]");
  }
  if (!(spec.pack_mass_kg() * spec.specific_heat_j_per_kgk() > 0.0)) {
    throw Error(ErrorCode::kConfig, where + "pack_mass_kg * specific_heat_J_per_kgK must be > 0");
  }
  if (!(spec.eol_resistance_factor() > 1.0)) {
    throw Error(ErrorCode::kConfig, where + "eol_resistance_factor must be > 1");
  }

  const std::string cell_path = join_path(base_dir, spec.cell_table_file());
  CellGrid g =
      read_cell_grid(cell_path, spec.cell_capacity_ah(), spec.charge_transfer_fraction(), spec.resistance_scale());
  p.cell_ocv_V = Table2D(g.soc, g.temperature_K, std::move(g.ocv_V), cell_path.c_str());
  p.cell_r_ohm_ohm = Table2D(g.soc, g.temperature_K, std::move(g.r_ohm_ohm), cell_path.c_str());
  p.cell_r_diff_ohm = Table2D(g.soc, g.temperature_K, std::move(g.r_diff_ohm), cell_path.c_str());
  p.cell_tau_diff_s = Table2D(g.soc, g.temperature_K, std::move(g.tau_s), cell_path.c_str());

  const std::string entropic_path = join_path(base_dir, spec.entropic_file());
  const CsvTable e = read_csv(entropic_path, {"soc", "dOCVdT_V_per_K"});
  const std::vector<double> e_soc = e.values("soc");
  for (size_t k = 0; k < e_soc.size(); ++k) {
    if (e_soc[k] < 0.0 || e_soc[k] > 1.0) {
      throw Error(ErrorCode::kInput, entropic_path + ":" + std::to_string(e.line_numbers[k]) +
                                         ": column 'soc' is a fraction, allowed 0..1");
    }
  }
  const std::string entropic_what = entropic_path + " (soc must be strictly increasing)";
  p.cell_docv_dT_V_per_K = Table1D(e_soc, e.values("dOCVdT_V_per_K"), entropic_what.c_str());

  p.diffusion_branches = static_cast<int>(spec.diffusion_branches());
  spread_branches(p.diffusion_branches, &p);
  p.charge_transfer_fraction = spec.charge_transfer_fraction();
  p.connection_resistance_ohm = spec.connection_resistance_ohm();
  p.series_cells = static_cast<int>(spec.series_cells());
  p.parallel_cells = static_cast<int>(spec.parallel_cells());
  p.cell_capacity_Ah = spec.cell_capacity_ah();
  p.hysteresis_max_V = spec.hysteresis_max_v();
  p.hysteresis_charge_fraction = spec.hysteresis_charge_fraction();
  p.faraday_efficiency = spec.faraday_efficiency();
  p.max_discharge_current_A = spec.max_discharge_current_a();
  p.max_charge_current_A = spec.max_charge_current_a();
  p.min_cell_voltage_V = spec.min_cell_voltage_v();
  p.max_cell_voltage_V = spec.max_cell_voltage_v();
  p.min_soc_frac = spec.min_soc_pct() / units::kPercentPerFraction;
  p.max_soc_frac = spec.max_soc_pct() / units::kPercentPerFraction;
  p.heat_capacity_J_per_K = spec.pack_mass_kg() * spec.specific_heat_j_per_kgk();
  p.cooling_conductance_W_per_K = spec.cooling_conductance_w_per_k();
  p.eol_resistance_factor = spec.eol_resistance_factor();
  p.ageing_prefactor = spec.ageing_prefactor();
  p.ageing_activation_J_per_mol = spec.ageing_activation_j_per_mol();
  p.ageing_exponent = spec.ageing_exponent();
  p.resistance_growth_per_capacity_loss = spec.resistance_growth_per_capacity_loss();
  return p;
}

BatteryState make_battery_state(const BatteryParams& p, double soc_pct, double temperature_C, double soh_pct) {
  if (!(soc_pct >= 0.0 && soc_pct <= units::kPercentPerFraction)) {
    throw Error(ErrorCode::kConfig, "initial SOC " + std::to_string(soc_pct) + " %: allowed 0..100");
  }
  if (!(soh_pct > 0.0 && soh_pct <= units::kPercentPerFraction)) {
    throw Error(ErrorCode::kConfig, "initial SOH " + std::to_string(soh_pct) + " %: allowed (0, 100]");
  }
  if (!(temperature_C > -units::kKelvinOffset)) {
    throw Error(ErrorCode::kConfig,
                "initial battery temperature " + std::to_string(temperature_C) + " degC is below absolute zero");
  }
  BatteryState s;
  s.soc_frac = soc_pct / units::kPercentPerFraction;
  s.temperature_K = temperature_C + units::kKelvinOffset;
  const double soh_frac = soh_pct / units::kPercentPerFraction;
  s.soh_capacity_frac = soh_frac;                                                  // eq. 28
  s.resistance_factor = 1.0 + (p.eol_resistance_factor - 1.0) * (1.0 - soh_frac);  // eq. 29 inverted
  return s;
}

double battery_capacity_As(const BatteryParams& p, const BatteryState& s) {
  return p.parallel_cells * p.cell_capacity_Ah * units::kSecondsPerHour * s.soh_capacity_frac;
}

double battery_capacity_Ah(const BatteryParams& p, const BatteryState& s) {
  return p.parallel_cells * p.cell_capacity_Ah * s.soh_capacity_frac;
}

BatteryLimits battery_limits(const BatteryParams& p, const BatteryState& s, double dt_s) {
  const OperatingPoint op = evaluate(p, s, dt_s);
  BatteryLimits lim;
  lim.max_discharge_power_W = op.max_discharge_power_W;
  lim.max_charge_power_W = op.max_charge_power_W;
  return lim;
}

BatteryStepResult battery_step(const BatteryParams& p, BatteryState& s, double power_request_W, double ambient_K,
                               double dt_s) {
  const OperatingPoint op = evaluate(p, s, dt_s);
  BatteryStepResult out;

  // Current from P = I * (E - R I): the root that tends to P/E as R -> 0 (the physical one).
  double current_A;
  if (power_request_W > op.max_discharge_power_W) {
    current_A = op.max_discharge_current_A;
    out.limited = true;
  } else if (power_request_W < -op.max_charge_power_W) {
    current_A = -op.max_charge_current_A;
    out.limited = true;
  } else {
    const double disc = op.e_avg_V * op.e_avg_V - 4.0 * op.r_avg_ohm * power_request_W;
    const double denom = op.e_avg_V + std::sqrt(std::max(0.0, disc));
    current_A = (denom > 0.0) ? 2.0 * power_request_W / denom : 0.0;
    // Only rounding can put it outside; a request equal to a limit is not "limited".
    current_A = std::min(op.max_discharge_current_A, std::max(-op.max_charge_current_A, current_A));
  }

  const double ns = p.series_cells;
  const double cell_current_A = current_A / p.parallel_cells;
  const bool charging = current_A < 0.0;
  const double eta = charging ? p.faraday_efficiency : 1.0;  // applied to charging current only

  // Diffusion branches (eq. 18): step-mean voltage and exact end value for constant current.
  double v_mean_sum_V = 0.0;
  for (int i = 0; i < p.diffusion_branches; ++i) {
    const double v0 = s.diffusion_V[i];
    const double v_inf = op.branch_r_cell_ohm[i] * cell_current_A;
    v_mean_sum_V += v_inf + (v0 - v_inf) * op.branch_mean[i];
    s.diffusion_V[i] = v_inf + (v0 - v_inf) * op.branch_decay[i];
  }
  const double delta_u_diff_V = -ns * v_mean_sum_V;  // eq. 18, pack, step mean

  const double voltage_V = op.e_avg_V - op.r_avg_ohm * current_A;  // eq. 19: OCV_eq + sum of delta U
  out.current_A = current_A;
  out.terminal_voltage_V = voltage_V;
  out.terminal_power_W = voltage_V * current_A;
  out.ocv_V = op.ocv_eq_V + op.hyst_pack_V;
  out.chemical_power_W = op.ocv_eq_V * current_A * eta;

  // Heat terms, eqs. 20-26 (I > 0 discharging; delta U are drops, negative on discharge).
  out.heat_add_W = current_A * current_A * op.r_add_ohm;               // eq. 20, -I * dU_add
  out.heat_faraday_W = -current_A * op.ocv_eq_V * (1.0 - eta);         // eq. 21, >= 0 on charge, 0 on discharge
  const double docv_dT = ns * p.cell_docv_dT_V_per_K(s.soc_frac);      // pack, V/K
  out.heat_entropic_W = -current_A * docv_dT * s.temperature_K * eta;  // eq. 22, T in K
  out.heat_hysteresis_W = -current_A * op.hyst_pack_V;                 // eq. 23
  out.heat_ohm_W = current_A * current_A * op.r_ohm_pack_ohm;          // eq. 24
  out.heat_ct_W = current_A * current_A * op.r_ct_pack_ohm;            // eq. 25
  out.heat_diff_W = -current_A * delta_u_diff_V;                       // eq. 26 (includes branch storage)
  out.heat_total_W = out.heat_add_W + out.heat_faraday_W + out.heat_entropic_W + out.heat_hysteresis_W +
                     out.heat_ohm_W + out.heat_ct_W + out.heat_diff_W;  // eq. 27

  // SOC, eq. 13 (stored charge on charge is eta * I).
  const double soc_before = s.soc_frac;
  double soc_after = soc_before - current_A * eta * dt_s / op.capacity_As;
  // A current cut at the SOC window lands on its edge; only rounding can cross it.
  if (current_A > 0.0 && soc_before >= p.min_soc_frac && soc_after < p.min_soc_frac) soc_after = p.min_soc_frac;
  if (current_A < 0.0 && soc_before <= p.max_soc_frac && soc_after > p.max_soc_frac) soc_after = p.max_soc_frac;
  s.soc_frac = soc_after;

  // Hysteresis, eq. 17: first-order approach to -sign(I) * h_max with charge throughput.
  const double abs_charge_As = std::fabs(current_A) * dt_s;
  if (current_A != 0.0) {
    const double target_V = charging ? p.hysteresis_max_V : -p.hysteresis_max_V;
    const double k = abs_charge_As / (p.hysteresis_charge_fraction * op.capacity_As);
    s.hysteresis_V = target_V + (s.hysteresis_V - target_V) * std::exp(-k);
  }

  // Lumped thermal node: C dT/dt = Q - G (T - T_amb), exact for Q constant over the step.
  const double c = p.heat_capacity_J_per_K;
  const double g = p.cooling_conductance_W_per_K;
  const double temperature_before_K = s.temperature_K;
  const double x = g * dt_s / c;
  double unused_decay;
  const double rate_K_per_s = (out.heat_total_W - g * (temperature_before_K - ambient_K)) / c;
  const double phi = mean_decay(x, &unused_decay);
  s.temperature_K = temperature_before_K + rate_K_per_s * dt_s * phi;
  // Step mean of G (T - T_amb) = Q - C dT/dt; written so that G = 0 gives exactly 0.
  out.heat_to_coolant_W = out.heat_total_W * (1.0 - phi) + g * (temperature_before_K - ambient_K) * phi;

  // Ageing, Wang 2011: Q_loss% = k Ah^z, k = B exp(-Ea / (R T)). Written in the loss already
  // present (so an initial SOH < 100 % continues on the same curve) and integrated exactly
  // over the step at the step's start temperature.
  const double cell_ah = std::fabs(cell_current_A) * dt_s / units::kSecondsPerHour;
  s.cell_throughput_Ah += cell_ah;
  if (p.ageing_prefactor > 0.0 && cell_ah > 0.0) {
    const double z = p.ageing_exponent;
    const double log_k =
        std::log(p.ageing_prefactor) - p.ageing_activation_J_per_mol / (kGasConstant_J_per_molK * temperature_before_K);
    const double d_ah = kAgeingThroughputPerAbsoluteAh * cell_ah * kWangReferenceCellCapacity_Ah / p.cell_capacity_Ah;
    const double loss_pct = std::max(0.0, units::kPercentPerFraction * (1.0 - s.soh_capacity_frac));
    double d_loss_pct;
    if (loss_pct > 0.0) {
      // Throughput that the law needs to reach today's loss, then the exact increment
      // loss ((1 + r)^z - 1), r = d_ah / ah_equivalent (second-order series when r is small).
      const double ah_equivalent = std::exp((std::log(loss_pct) - log_k) / z);
      const double r = d_ah / ah_equivalent;
      d_loss_pct = (r < kAgeingSeriesRatio) ? loss_pct * z * r * (1.0 + 0.5 * (z - 1.0) * r)
                                            : loss_pct * std::expm1(z * std::log1p(r));
    } else {
      d_loss_pct = std::exp(log_k + z * std::log(d_ah));  // k d_ah^z from a new cell
    }
    const double d_loss_frac = d_loss_pct / units::kPercentPerFraction;
    s.soh_capacity_frac -= d_loss_frac;
    s.resistance_factor += p.resistance_growth_per_capacity_loss * d_loss_frac;
  }
  return out;
}

double soh_capacity_pct(const BatteryState& s) { return units::kPercentPerFraction * s.soh_capacity_frac; }

double soh_resistance_pct(const BatteryParams& p, const BatteryState& s) {
  // Eq. 29 with R_cur = rf R_new, R_EOL = eol R_new: R_new cancels.
  return units::kPercentPerFraction * (p.eol_resistance_factor - s.resistance_factor) / (p.eol_resistance_factor - 1.0);
}

}  // namespace phevsim
