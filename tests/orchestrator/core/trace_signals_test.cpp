// The controller's reasoning as data (`output { controller_signals: true }`): the trace
// gains the chosen mode, why the plant delivered another, and each manager's signals.
// Checked on a whole WLTC from 40 % (EV, then the engine on the way) for every
// controller: the chosen mode equals the delivered one unless the plant overrode it,
// and then the reason is named; a manager's own signals are present and in range, the
// others' are empty; the columns before the signals are the trace without signals.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "controller/energy_manager.h"
#include "orchestrator/core/run_output.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using Row = std::map<std::string, std::string>;

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

struct Trace {
  std::string text;
  std::vector<std::string> header;
  std::vector<Row> rows;
};

Trace run_with(const std::string& controller, bool signals, const testing::TempDir& dir) {
  LoadedScenario s = load_scenario(testing::source_path("orchestrator/data/scenarios/wltc_fuzzy_ml.pbtxt"));
  s.spec.mutable_controller()->Clear();
  s.spec.mutable_controller()->set_name(controller);
  s.spec.set_initial_soc_pct(40);
  s.spec.mutable_output()->set_controller_signals(signals);
  const std::string out = dir.file(controller + (signals ? "_signals" : "_plain"));
  run_in_process(s, out);
  Trace t;
  t.text = testing::read_text(out + "/trace.csv");
  std::istringstream in(t.text);
  std::string line;
  std::getline(in, line);
  t.header = split(line);
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    EXPECT_EQ(cells.size(), t.header.size()) << line;
    Row row;
    for (size_t i = 0; i < cells.size() && i < t.header.size(); ++i) row[t.header[i]] = cells[i];
    t.rows.push_back(row);
  }
  return t;
}

// Which signals each manager has (docs/energy-management.md, "Reading a controller").
const std::map<std::string, std::set<std::string>> kSignalsOf = {
    {"cdcs", {}},
    {"ev", {}},
    {"ecms", {"equivalence_factor", "candidate_cost_g"}},
    {"fuzzy_ml",
     {"soc_forecast_pct", "activation_ev", "activation_series", "activation_parallel", "activation_engine",
      "equivalence_factor", "planned_soc_pct"}},
    {"dp", {"planned_soc_pct"}},
};
const std::vector<std::string> kSignalColumns = {"soc_forecast_pct",    "activation_ev",     "activation_series",
                                                 "activation_parallel", "activation_engine", "equivalence_factor",
                                                 "candidate_cost_g",    "planned_soc_pct"};

class Signals : public ::testing::TestWithParam<std::string> {};

TEST_P(Signals, ArePresentConsistentAndOnlyAdded) {
  const std::string name = GetParam();
  ASSERT_EQ(kSignalsOf.count(name), 1u) << "a new controller: say which signals it has";
  const testing::TempDir dir;
  const Trace plain = run_with(name, false, dir);
  const Trace with = run_with(name, true, dir);
  ASSERT_EQ(plain.rows.size(), with.rows.size());
  // The columns before the signals are the plain trace's, value for value.
  for (size_t i = 0; i < plain.header.size(); ++i) ASSERT_EQ(with.header[i], plain.header[i]);
  for (size_t k = 0; k < plain.rows.size(); ++k) {
    for (const std::string& column : plain.header) ASSERT_EQ(with.rows[k].at(column), plain.rows[k].at(column));
  }
  const std::set<std::string>& own = kSignalsOf.at(name);
  size_t overridden = 0, engine_on = 0;
  for (const Row& row : with.rows) {
    const std::string& chosen = row.at("chosen_mode");
    const std::string& reason = row.at("mode_override");
    if (chosen != row.at("mode")) {
      ++overridden;
      EXPECT_FALSE(reason.empty()) << "delivered " << row.at("mode") << " for " << chosen << " with no reason";
    } else {
      EXPECT_TRUE(reason.empty()) << reason;
    }
    if (row.at("engine_on") == "1") ++engine_on;
    for (const std::string& column : kSignalColumns) {
      const std::string& cell = row.at(column);
      if (own.count(column) == 0) {
        EXPECT_TRUE(cell.empty()) << name << " has no " << column << " yet wrote " << cell;
        continue;
      }
      ASSERT_FALSE(cell.empty()) << name << " left " << column << " empty at step " << row.at("step");
      const double v = std::stod(cell);
      EXPECT_TRUE(std::isfinite(v)) << column;
      if (column.rfind("activation_", 0) == 0) {
        EXPECT_GE(v, 0.0);
        EXPECT_LE(v, 1.0);
      }
      if (column == "soc_forecast_pct" || column == "planned_soc_pct") {
        EXPECT_GE(v, 0.0);
        EXPECT_LE(v, 100.0);
      }
      if (column == "equivalence_factor") EXPECT_GE(v, 0.0);
    }
  }
  // Not a trivial run: below 40 % on a WLTC the engine works, except for the EV manager.
  if (name != "ev") EXPECT_GT(engine_on, 0u);
  RecordProperty("overridden_steps", static_cast<int>(overridden));
}

INSTANTIATE_TEST_SUITE_P(EveryController, Signals, ::testing::ValuesIn(energy_manager_names()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

}  // namespace
}  // namespace phevsim
