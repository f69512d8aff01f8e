// Physical properties of the battery pack model (plant/battery.h); references are the
// published cell table, the Wang 2011 ageing law and closed-form circuit/thermal solutions.
#include "plant/battery.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "plant/common/csv.h"
#include "plant/common/error.h"
#include "plant/common/units.h"
#include "vehicle.pb.h"

namespace phevsim {
namespace {

constexpr double kGasConstant_J_per_molK = 8.314;  // as in Wang et al. 2011
constexpr int kSeries = 80;
constexpr int kParallel = 1;
constexpr double kCellCapacity_Ah = 46.0;
constexpr double kPackMass_kg = 130.0;
constexpr double kSpecificHeat_J_per_kgK = 1000.0;

const char* const kCellTable = "battery_cell_nmc_pouch_ecm_1rc_lut.csv";
const char* const kEntropicTable = "battery_cell_nmc811_LGM50_ocv_entropic.csv";

std::string cells_dir() { return std::string(PHEVSIM_SOURCE_DIR) + "/plant/data/cells"; }

config::BatterySpec test_spec() {
  config::BatterySpec spec;
  spec.set_cell_table_file(kCellTable);
  spec.set_entropic_file(kEntropicTable);
  spec.set_series_cells(kSeries);
  spec.set_parallel_cells(kParallel);
  spec.set_cell_capacity_ah(kCellCapacity_Ah);
  spec.set_max_discharge_current_a(400.0);
  spec.set_max_charge_current_a(200.0);
  spec.set_pack_mass_kg(kPackMass_kg);
  spec.set_specific_heat_j_per_kgk(kSpecificHeat_J_per_kgK);
  spec.set_ageing_prefactor(0.0);  // ageing off unless a test is about it
  return spec;
}

BatteryParams params_of(const config::BatterySpec& spec) { return make_battery_params(spec, cells_dir()); }

double kelvin_to_celsius(double t_K) { return t_K - units::kKelvinOffset; }

// One row of the published cell table, read independently of the model.
struct CellRow {
  double r0_ohm, r1_ohm, tau1_s, capacity_Ah;
};
CellRow cell_row(double soc, double temperature_K) {
  const CsvTable t =
      read_csv(cells_dir() + "/" + kCellTable, {"soc", "temperature_K", "r0_ohm", "r1_ohm", "tau1_s", "capacity_Ah"});
  for (const auto& r : t.rows) {
    if (r[t.column("soc")] == soc && r[t.column("temperature_K")] == temperature_K) {
      return {r[t.column("r0_ohm")], r[t.column("r1_ohm")], r[t.column("tau1_s")], r[t.column("capacity_Ah")]};
    }
  }
  ADD_FAILURE() << "no row soc=" << soc << " T=" << temperature_K;
  return {};
}

// Drives the pack at a constant current through the public power interface: the power that
// gives `current_A` is found by a secant iteration on a copy of the state.
BatteryStepResult step_at_current(const BatteryParams& p, BatteryState& s, double current_A, double ambient_K,
                                  double dt_s) {
  double p0 = 0.0;
  BatteryState trial = s;
  BatteryStepResult r0 = battery_step(p, trial, p0, ambient_K, dt_s);
  double p1 = current_A * r0.terminal_voltage_V;
  BatteryStepResult r1;
  for (int iter = 0; iter < 60; ++iter) {
    trial = s;
    r1 = battery_step(p, trial, p1, ambient_K, dt_s);
    const double err1 = r1.current_A - current_A;
    if (std::fabs(err1) <= 1e-15 * std::fabs(current_A)) break;
    const double err0 = r0.current_A - current_A;
    if (r1.current_A == r0.current_A) break;
    const double p2 = p1 - err1 * (p1 - p0) / (err1 - err0);
    p0 = p1;
    r0 = r1;
    p1 = p2;
  }
  EXPECT_NEAR(r1.current_A, current_A, 1e-12 * std::fabs(current_A));
  s = trial;
  return r1;
}

double losses_W(const BatteryStepResult& r) {
  return r.heat_add_W + r.heat_faraday_W + r.heat_hysteresis_W + r.heat_ohm_W + r.heat_ct_W + r.heat_diff_W;
}

// (1) SOC integrates the current over the capacity; charging stores eta * charge.
TEST(Battery, SocChangeOnDischargeEqualsChargeOverCapacity) {
  const BatteryParams p = params_of(test_spec());
  BatteryState s = make_battery_state(p, 80.0, 25.0, 100.0);
  const double soc0 = s.soc_frac;
  double charge_As = 0.0;
  const double dt_s = 0.5;
  for (int k = 0; k < 2000; ++k) {
    const BatteryStepResult r = battery_step(p, s, 20e3, 298.15, dt_s);
    ASSERT_FALSE(r.limited);
    ASSERT_GT(r.current_A, 0.0);
    charge_As += r.current_A * dt_s;
  }
  const double capacity_As = kParallel * kCellCapacity_Ah * units::kSecondsPerHour;
  EXPECT_NEAR(soc0 - s.soc_frac, charge_As / capacity_As, 1e-9 * (soc0 - s.soc_frac));
}

TEST(Battery, SocChangeOnChargeIncludesFaradayEfficiency) {
  config::BatterySpec spec = test_spec();
  spec.set_faraday_efficiency(0.97);
  const BatteryParams p = params_of(spec);
  BatteryState s = make_battery_state(p, 30.0, 25.0, 100.0);
  const double soc0 = s.soc_frac;
  double charge_As = 0.0;
  const double dt_s = 0.5;
  for (int k = 0; k < 2000; ++k) {
    const BatteryStepResult r = battery_step(p, s, -15e3, 298.15, dt_s);
    ASSERT_FALSE(r.limited);
    ASSERT_LT(r.current_A, 0.0);
    charge_As += -r.current_A * dt_s;
  }
  const double capacity_As = kParallel * kCellCapacity_Ah * units::kSecondsPerHour;
  EXPECT_NEAR(s.soc_frac - soc0, 0.97 * charge_As / capacity_As, 1e-9 * (s.soc_frac - soc0));
}

// (2) The instantaneous drop of a current step is I (R_add + R_ohm + R_ct): the table's r0,
// scaled from the table cell's capacity to ours, plus the connection resistance.
TEST(Battery, CurrentStepGivesInstantaneousDropOfSeriesResistance) {
  const config::BatterySpec spec = test_spec();
  const BatteryParams p = params_of(spec);
  const CellRow row = cell_row(0.5, 293.0);
  const double r_expected_ohm =
      spec.connection_resistance_ohm() + kSeries / double(kParallel) * row.r0_ohm * row.capacity_Ah / kCellCapacity_Ah;
  for (double power_W : {10e3, 30e3, -20e3}) {
    BatteryState s = make_battery_state(p, 50.0, kelvin_to_celsius(293.0), 100.0);
    const BatteryStepResult r = battery_step(p, s, power_W, 293.0, 1e-3);
    const double r_measured_ohm = (r.ocv_V - r.terminal_voltage_V) / r.current_A;
    EXPECT_NEAR(r_measured_ohm, r_expected_ohm, 0.01 * r_expected_ohm) << "P = " << power_W;
  }
}

// The branches keep the table's total diffusion resistance and its time constant as the
// resistance-weighted mean, spanning tau1/3 .. 3 tau1.
TEST(Battery, DiffusionBranchesKeepTotalResistanceAndMeanTimeConstant) {
  for (int n = 1; n <= kMaxDiffusionBranches; ++n) {
    config::BatterySpec spec = test_spec();
    spec.set_diffusion_branches(n);
    const BatteryParams p = params_of(spec);
    double share = 0.0, weighted_tau = 0.0, lo = 1e9, hi = 0.0;
    for (int i = 0; i < n; ++i) {
      share += p.branch_resistance_share[i];
      weighted_tau += p.branch_resistance_share[i] * p.branch_tau_factor[i];
      lo = std::min(lo, p.branch_tau_factor[i]);
      hi = std::max(hi, p.branch_tau_factor[i]);
    }
    EXPECT_NEAR(share, 1.0, 1e-12) << n;
    EXPECT_NEAR(weighted_tau, 1.0, 1e-12) << n;
    if (n > 1) {
      EXPECT_NEAR(lo, 1.0 / 3.0, 1e-12);
      EXPECT_NEAR(hi, 3.0, 1e-12);
    }
    // The table's r1 scaled to our cell (pack new, 50 % SOC, 293 K).
    const CellRow row = cell_row(0.5, 293.0);
    EXPECT_NEAR(p.cell_r_diff_ohm(0.5, 293.0), row.r1_ohm * row.capacity_Ah / kCellCapacity_Ah, 1e-15);
    EXPECT_NEAR(p.cell_tau_diff_s(0.5, 293.0), row.tau1_s, 1e-12);
  }
}

// (3) Under constant current each branch follows R I (1 - exp(-t/tau)), whatever the step.
TEST(Battery, DiffusionBranchFollowsAnalyticCurveIndependentOfStep) {
  config::BatterySpec spec = test_spec();
  spec.set_diffusion_branches(3);
  BatteryParams p = params_of(spec);
  // Hold the diffusion parameters constant so that the analytic curve applies exactly.
  const double r_diff_ohm = p.cell_r_diff_ohm(0.5, 298.15);
  const double tau_s = p.cell_tau_diff_s(0.5, 298.15);
  p.cell_r_diff_ohm = Table2D({0.0, 1.0}, {200.0, 400.0}, {r_diff_ohm, r_diff_ohm, r_diff_ohm, r_diff_ohm});
  p.cell_tau_diff_s = Table2D({0.0, 1.0}, {200.0, 400.0}, {tau_s, tau_s, tau_s, tau_s});
  const double current_A = 120.0;
  const double duration_s = 10.0;

  BatteryState fine = make_battery_state(p, 60.0, 25.0, 100.0);
  BatteryState coarse = fine;
  for (int k = 0; k < 1000; ++k) step_at_current(p, fine, current_A, 298.15, 0.01);
  for (int k = 0; k < 10; ++k) step_at_current(p, coarse, current_A, 298.15, 1.0);
  const double cell_current_A = current_A / kParallel;
  for (int i = 0; i < 3; ++i) {
    const double r_i = p.branch_resistance_share[i] * r_diff_ohm;
    const double tau_i = p.branch_tau_factor[i] * tau_s;
    const double analytic_V = r_i * cell_current_A * (1.0 - std::exp(-duration_s / tau_i));
    EXPECT_NEAR(fine.diffusion_V[i], analytic_V, 1e-9 * analytic_V) << "branch " << i;
    EXPECT_NEAR(coarse.diffusion_V[i], analytic_V, 1e-9 * analytic_V) << "branch " << i;
    EXPECT_NEAR(fine.diffusion_V[i], coarse.diffusion_V[i], 1e-9 * analytic_V) << "branch " << i;
  }
}

// (4) Terminal energy = chemical energy - electrical losses, each step and over a long
// random profile (charge, discharge, rest, over-requests).
TEST(Battery, EnergyBookkeepingClosesEachStepAndOverRandomProfile) {
  config::BatterySpec spec = test_spec();
  spec.set_diffusion_branches(4);
  spec.set_faraday_efficiency(0.98);
  spec.set_hysteresis_max_v(0.02);
  spec.set_ageing_prefactor(31630.0);
  const BatteryParams p = params_of(spec);
  BatteryState s = make_battery_state(p, 60.0, 25.0, 90.0);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double dts_s[] = {0.001, 0.1, 1.0, 5.0};
  double sum_chemical_J = 0.0, sum_terminal_J = 0.0, sum_losses_J = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double dt_s = dts_s[rng() % 4];
    const BatteryLimits lim = battery_limits(p, s, dt_s);
    const double u = unit(rng);
    const double limit_W = u > 0 ? lim.max_discharge_power_W : lim.max_charge_power_W;
    const double request_W = (k % 50 == 0) ? 0.0 : 1.2 * u * limit_W;
    const BatteryStepResult r = battery_step(p, s, request_W, 300.0, dt_s);
    const double scale_W = std::fabs(r.chemical_power_W) + std::fabs(r.terminal_power_W) + 1.0;
    ASSERT_NEAR(r.chemical_power_W - r.terminal_power_W, losses_W(r), 1e-12 * scale_W) << "step " << k;
    ASSERT_GE(r.heat_add_W, 0.0);
    ASSERT_GE(r.heat_ohm_W, 0.0);
    ASSERT_GE(r.heat_ct_W, 0.0);
    ASSERT_GE(r.heat_faraday_W, 0.0);
    sum_chemical_J += r.chemical_power_W * dt_s;
    sum_terminal_J += r.terminal_power_W * dt_s;
    sum_losses_J += losses_W(r) * dt_s;
  }
  EXPECT_GT(sum_losses_J, 0.0);
  EXPECT_NEAR(sum_chemical_J - sum_terminal_J, sum_losses_J, 1e-9 * sum_losses_J);
}

// Reversible heat, eq. 22, from the published entropic coefficient (T in kelvin).
TEST(Battery, EntropicHeatFollowsPublishedCoefficient) {
  config::BatterySpec spec = test_spec();
  spec.set_faraday_efficiency(0.98);
  const BatteryParams p = params_of(spec);
  const CsvTable e = read_csv(cells_dir() + "/" + kEntropicTable, {"soc", "dOCVdT_V_per_K"});
  double docv_dT = NAN;
  for (const auto& row : e.rows) {
    if (std::fabs(row[e.column("soc")] - 0.5) < 1e-12) docv_dT = row[e.column("dOCVdT_V_per_K")];
  }
  ASSERT_TRUE(std::isfinite(docv_dT));
  for (double power_W : {25e3, -25e3}) {
    BatteryState s = make_battery_state(p, 50.0, 25.0, 100.0);
    const BatteryStepResult r = battery_step(p, s, power_W, 298.15, 1e-3);
    const double eta = r.current_A < 0 ? 0.98 : 1.0;
    const double expected_W = -r.current_A * kSeries * docv_dT * 298.15 * eta;
    EXPECT_NEAR(r.heat_entropic_W, expected_W, 1e-9 * std::fabs(expected_W)) << power_W;
  }
}

// (5) Adiabatic: temperature rise = integral of the heat / heat capacity.
TEST(Battery, AdiabaticTemperatureRiseEqualsHeatOverCapacity) {
  config::BatterySpec spec = test_spec();
  spec.set_cooling_conductance_w_per_k(0.0);
  const BatteryParams p = params_of(spec);
  BatteryState s = make_battery_state(p, 90.0, 20.0, 100.0);
  const double t0_K = s.temperature_K;
  double heat_J = 0.0;
  const double dt_s = 1.0;
  for (int k = 0; k < 1200; ++k) {
    const double request_W = (k / 60) % 2 == 0 ? 50e3 : -20e3;
    const BatteryStepResult r = battery_step(p, s, request_W, 250.0, dt_s);
    EXPECT_EQ(r.heat_to_coolant_W, 0.0);
    heat_J += r.heat_total_W * dt_s;
  }
  const double capacity_J_per_K = kPackMass_kg * kSpecificHeat_J_per_kgK;
  ASSERT_GT(heat_J, 0.0);
  EXPECT_NEAR(s.temperature_K - t0_K, heat_J / capacity_J_per_K, 1e-9 * heat_J / capacity_J_per_K);
}

// With cooling and no current the pack relaxes exponentially to ambient, for any step.
TEST(Battery, RestingPackRelaxesExponentiallyToAmbient) {
  const config::BatterySpec spec = test_spec();
  const BatteryParams p = params_of(spec);
  const double ambient_K = 300.0;
  const double time_constant_s = kPackMass_kg * kSpecificHeat_J_per_kgK / spec.cooling_conductance_w_per_k();
  for (double dt_s : {0.1, 10.0, 600.0}) {
    BatteryState s = make_battery_state(p, 50.0, kelvin_to_celsius(320.0), 100.0);
    const int steps = static_cast<int>(std::lround(units::kSecondsPerHour / dt_s));
    for (int k = 0; k < steps; ++k) battery_step(p, s, 0.0, ambient_K, dt_s);
    const double expected_K = ambient_K + 20.0 * std::exp(-units::kSecondsPerHour / time_constant_s);
    EXPECT_NEAR(s.temperature_K, expected_K, 1e-9 * 20.0) << "dt " << dt_s;
  }
}

// Under a steady load the temperature settles at T_amb + Q / G.
TEST(Battery, SteadyLoadSettlesAtAmbientPlusHeatOverConductance) {
  config::BatterySpec spec = test_spec();
  spec.set_pack_mass_kg(2.0);  // C = 2000 J/K, C/G = 2 s: fast node, slowly varying load
  spec.set_cooling_conductance_w_per_k(1000.0);
  const BatteryParams p = params_of(spec);
  BatteryState s = make_battery_state(p, 80.0, 25.0, 100.0);
  const double ambient_K = 298.15;
  BatteryStepResult r;
  for (int k = 0; k < 1000; ++k) r = battery_step(p, s, 30e3, ambient_K, 0.1);
  ASSERT_FALSE(r.limited);
  const double rise_K = r.heat_total_W / 1000.0;
  ASSERT_GT(rise_K, 1.0);
  EXPECT_NEAR(s.temperature_K - ambient_K, rise_K, 0.005 * rise_K);
  EXPECT_NEAR(r.heat_to_coolant_W, r.heat_total_W, 0.005 * r.heat_total_W);
}

// (6) SOH 80 %: 80 % capacity (eq. 28), resistance so that eq. 29 also reads 80 %.
TEST(Battery, Soh80GivesEightyPercentCapacityAndBothSohAgree) {
  const config::BatterySpec spec = test_spec();
  const BatteryParams p = params_of(spec);
  BatteryState s = make_battery_state(p, 70.0, kelvin_to_celsius(293.0), 80.0);
  EXPECT_NEAR(battery_capacity_Ah(p, s), 0.8 * kParallel * kCellCapacity_Ah, 1e-12);
  EXPECT_NEAR(battery_capacity_As(p, s), 0.8 * kParallel * kCellCapacity_Ah * units::kSecondsPerHour, 1e-8);
  EXPECT_NEAR(soh_capacity_pct(s), 80.0, 1e-12);
  EXPECT_NEAR(soh_resistance_pct(p, s), 80.0, 1e-12);

  // The charge a discharge takes per unit SOC is 80 % of the rated cell's.
  BatteryState d = s;
  double charge_As = 0.0;
  for (int k = 0; k < 600; ++k) charge_As += battery_step(p, d, 20e3, 293.0, 1.0).current_A * 1.0;
  EXPECT_NEAR(charge_As / (s.soc_frac - d.soc_frac), 0.8 * kCellCapacity_Ah * units::kSecondsPerHour,
              1e-9 * kCellCapacity_Ah * units::kSecondsPerHour);

  // Eq. 29 read back from a measured resistance: R_cur between R_new and R_EOL = 2 R_new.
  BatteryState fresh = make_battery_state(p, 50.0, kelvin_to_celsius(293.0), 100.0);
  BatteryState aged = make_battery_state(p, 50.0, kelvin_to_celsius(293.0), 80.0);
  const BatteryStepResult rf = battery_step(p, fresh, 10e3, 293.0, 1e-3);
  const BatteryStepResult ra = battery_step(p, aged, 10e3, 293.0, 1e-3);
  const double r_add = spec.connection_resistance_ohm();
  const double r_new = (rf.ocv_V - rf.terminal_voltage_V) / rf.current_A - r_add;
  const double r_cur = (ra.ocv_V - ra.terminal_voltage_V) / ra.current_A - r_add;
  const double r_eol = spec.eol_resistance_factor() * r_new;
  EXPECT_NEAR(100.0 * (r_eol - r_cur) / (r_eol - r_new), 80.0, 0.5);
}

// Ageing: capacity loss of a cycle follows Wang 2011, Q_loss% = B exp(-Ea/(R T)) A^z, with A
// the Ah of the cycle (cycles x DOD x capacity of the 2.2 Ah cell of the law); resistance
// rises with the loss.
TEST(Battery, CycleCapacityLossFollowsWangLaw) {
  config::BatterySpec spec = test_spec();
  spec.set_ageing_prefactor(31630.0);
  spec.set_ageing_activation_j_per_mol(31500.0);
  spec.set_ageing_exponent(0.55);
  spec.set_cooling_conductance_w_per_k(5000.0);  // keeps the cell at ambient within ~0.05 K
  const BatteryParams p = params_of(spec);
  const double t_K = 298.15;
  BatteryState s = make_battery_state(p, 70.0, kelvin_to_celsius(t_K), 100.0);
  double abs_Ah = 0.0;
  for (int k = 0; k < 3600; ++k) {
    const double request_W = k < 1800 ? 6e3 : -6e3;
    abs_Ah += std::fabs(battery_step(p, s, request_W, t_K, 1.0).current_A) / units::kSecondsPerHour / kParallel;
  }
  // Wang's A is the Ah of their 2.2 Ah A123 cell: the same equivalent full cycles on ours.
  const double cycle_Ah = 0.5 * abs_Ah * 2.2 / kCellCapacity_Ah;
  const double expected_loss_pct =
      31630.0 * std::exp(-31500.0 / (kGasConstant_J_per_molK * t_K)) * std::pow(cycle_Ah, 0.55);
  const double loss_pct = 100.0 - soh_capacity_pct(s);
  EXPECT_NEAR(loss_pct, expected_loss_pct, 0.01 * expected_loss_pct);
  EXPECT_NEAR(s.resistance_factor - 1.0, spec.resistance_growth_per_capacity_loss() * loss_pct / 100.0,
              1e-9 * (s.resistance_factor - 1.0));
  // Eq. 29 falls by growth / (eol - 1) times the capacity loss.
  EXPECT_NEAR(100.0 - soh_resistance_pct(p, s),
              spec.resistance_growth_per_capacity_loss() / (spec.eol_resistance_factor() - 1.0) * loss_pct,
              1e-9 * loss_pct);
}

// An initial SOH below 100 % continues on the same ageing curve: a pack made at the loss the
// law gives after A1 and then cycled by A2 ends at the law's loss after A1 + A2.
TEST(Battery, AgeingFromInitialSohContinuesOnTheWangCurve) {
  config::BatterySpec spec = test_spec();
  spec.set_ageing_prefactor(31630.0);
  spec.set_cooling_conductance_w_per_k(5000.0);
  const BatteryParams p = params_of(spec);
  const double t_K = 298.15;
  const double k_pct = 31630.0 * std::exp(-spec.ageing_activation_j_per_mol() / (kGasConstant_J_per_molK * t_K));
  const double z = spec.ageing_exponent();
  const double a1_Ah = 800.0;  // Wang-cell Ah already behind the pack
  BatteryState s = make_battery_state(p, 70.0, kelvin_to_celsius(t_K), 100.0 - k_pct * std::pow(a1_Ah, z));
  double abs_Ah = 0.0;
  for (int k = 0; k < 7200; ++k) {
    const double request_W = (k / 900) % 2 == 0 ? 4e3 : -4e3;  // ~14 A: heats the pack < 0.02 K
    abs_Ah += std::fabs(battery_step(p, s, request_W, t_K, 1.0).current_A) / units::kSecondsPerHour / kParallel;
  }
  const double a2_Ah = 0.5 * abs_Ah * 2.2 / kCellCapacity_Ah;
  const double loss_pct = 100.0 - soh_capacity_pct(s);
  const double expected_added_pct = k_pct * (std::pow(a1_Ah + a2_Ah, z) - std::pow(a1_Ah, z));
  EXPECT_NEAR(loss_pct - k_pct * std::pow(a1_Ah, z), expected_added_pct, 0.01 * expected_added_pct);
}

// (7) Limits: a request above them gives exactly the limit and `limited`; equal is not cut.
TEST(Battery, RequestsAreCutExactlyAtTheLimits) {
  const BatteryParams p = params_of(test_spec());
  for (double soc_pct : {15.0, 50.0, 93.0}) {
    for (double dt_s : {0.001, 1.0}) {
      const BatteryState s0 = make_battery_state(p, soc_pct, 25.0, 100.0);
      const BatteryLimits lim = battery_limits(p, s0, dt_s);
      ASSERT_GT(lim.max_discharge_power_W, 0.0);
      ASSERT_GT(lim.max_charge_power_W, 0.0);
      BatteryState s = s0;
      BatteryStepResult r = battery_step(p, s, 2.0 * lim.max_discharge_power_W, 298.15, dt_s);
      EXPECT_TRUE(r.limited);
      EXPECT_NEAR(r.terminal_power_W, lim.max_discharge_power_W, 1e-12 * lim.max_discharge_power_W);
      s = s0;
      r = battery_step(p, s, lim.max_discharge_power_W, 298.15, dt_s);
      EXPECT_FALSE(r.limited);
      EXPECT_NEAR(r.terminal_power_W, lim.max_discharge_power_W, 1e-9 * lim.max_discharge_power_W);
      s = s0;
      r = battery_step(p, s, -2.0 * lim.max_charge_power_W, 298.15, dt_s);
      EXPECT_TRUE(r.limited);
      EXPECT_NEAR(r.terminal_power_W, -lim.max_charge_power_W, 1e-12 * lim.max_charge_power_W);
      s = s0;
      r = battery_step(p, s, -lim.max_charge_power_W, 298.15, dt_s);
      EXPECT_FALSE(r.limited);
      EXPECT_NEAR(r.terminal_power_W, -lim.max_charge_power_W, 1e-9 * lim.max_charge_power_W);
      // The current limits of the spec are never exceeded.
      EXPECT_LE(battery_step(p, s = s0, 1e9, 298.15, dt_s).current_A, 400.0);
      EXPECT_GE(battery_step(p, s = s0, -1e9, 298.15, dt_s).current_A, -200.0);
    }
  }
}

TEST(Battery, SocAndCellVoltageStayInsideTheirWindowsUnderOverRequests) {
  const config::BatterySpec spec = test_spec();
  const BatteryParams p = params_of(spec);
  const double min_soc = spec.min_soc_pct() / 100.0, max_soc = spec.max_soc_pct() / 100.0;
  const double v_min = spec.min_cell_voltage_v(), v_max = spec.max_cell_voltage_v();
  const double tol_V = 1e-9;
  for (double dt_s : {0.01, 1.0, 10.0}) {
    BatteryState s = make_battery_state(p, 40.0, 25.0, 100.0);
    bool reached_voltage_limit = false;
    const int steps = static_cast<int>(4.0 * units::kSecondsPerHour / dt_s);
    for (int k = 0; k < steps; ++k) {
      const BatteryStepResult r = battery_step(p, s, 1e6, 298.15, dt_s);
      ASSERT_TRUE(r.limited);
      ASSERT_GE(s.soc_frac, min_soc) << "dt " << dt_s << " step " << k;
      ASSERT_GE(r.terminal_voltage_V / kSeries, v_min - tol_V) << "dt " << dt_s << " step " << k;
      // The step-mean voltage sits above the end-of-step one that is held at the limit.
      if (r.terminal_voltage_V / kSeries < v_min + 0.05) reached_voltage_limit = true;
    }
    EXPECT_TRUE(reached_voltage_limit);
    EXPECT_NEAR(s.soc_frac, min_soc, 1e-6) << "dt " << dt_s;

    double last_soc = s.soc_frac;
    for (int k = 0; k < steps; ++k) {
      const BatteryStepResult r = battery_step(p, s, -1e6, 298.15, dt_s);
      ASSERT_TRUE(r.limited);
      ASSERT_LE(s.soc_frac, max_soc) << "dt " << dt_s << " step " << k;
      ASSERT_GE(s.soc_frac, last_soc);
      ASSERT_LE(r.terminal_voltage_V / kSeries, v_max + tol_V) << "dt " << dt_s << " step " << k;
      last_soc = s.soc_frac;
    }
    EXPECT_GT(s.soc_frac, 0.9) << "dt " << dt_s;
  }
}

// (8) Bad files are reported with the file.
TEST(Battery, MissingCellTableIsAnInputErrorNamingTheFile) {
  config::BatterySpec spec = test_spec();
  spec.set_cell_table_file("no_such_cell_table.csv");
  try {
    params_of(spec);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(std::string(e.what()).find("no_such_cell_table.csv"), std::string::npos) << e.what();
  }
  spec = test_spec();
  spec.set_entropic_file("no_such_entropic.csv");
  try {
    params_of(spec);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_entropic.csv"), std::string::npos) << e.what();
  }
}

TEST(Battery, IncompleteGridNamesTheFileAndTheMissingPoint) {
  // Copy of the cell table without the row soc=0.5, T=293 K.
  std::ifstream in(cells_dir() + "/" + kCellTable);
  const std::string path = testing::TempDir() + "/battery_test_incomplete_grid.csv";
  std::ofstream out(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("0.5,293,", 0) == 0) continue;
    out << line << "\n";
  }
  out.close();
  config::BatterySpec spec = test_spec();
  spec.set_cell_table_file(path);  // absolute: base_dir is not prepended
  try {
    params_of(spec);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find("soc=0.5"), std::string::npos) << what;
    EXPECT_NE(what.find("temperature_K=293"), std::string::npos) << what;
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace phevsim
