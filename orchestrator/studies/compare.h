// Finished runs side by side (`phevsim compare`, `phevsim plot`): the summaries of run
// folders (trace.csv + summary.json, as `phevsim run` and farms write them) read back,
// and a table of every figure with each run's difference from the first.
#pragma once

#include <string>
#include <vector>

#include "results.pb.h"

namespace phevsim {

struct FinishedRun {
  std::string dir;    // the run folder as given
  std::string label;  // its folder's name, made unique among the runs compared
  results::RunSummary summary;
};

// Reads `dir`/summary.json. Throws Error(kInput) naming the file when the folder or its
// summary is missing or is not a phevsim summary (unknown fields are refused too: a
// summary of another program is not compared silently).
FinishedRun read_finished_run(const std::string& dir);

// The table of compare_table, as data (the dashboard draws it as HTML).
struct CompareTable {
  std::vector<std::string> labels;  // one per run: folder names, numbered where two are alike
  struct TextRow {
    std::string name;                 // "scenario", "cycle", "controller"
    std::vector<std::string> values;  // one per run
  };
  struct Row {
    std::string name;            // the summary field ("fuel_l", "energy.fuel_MJ", ...)
    std::vector<double> values;  // one per run
    std::vector<double> diffs;   // values[i] - values[0] (0 for the first run)
    // diffs[i] in % of |values[0]|; NaN where values[0] is 0 or a value is not finite
    std::vector<double> percents;
  };
  std::vector<TextRow> text_rows;
  std::vector<Row> rows;
};
CompareTable compare_rows(const std::vector<FinishedRun>& runs);

// Every figure of the summaries (the top-level numbers of RunSummary in schema order,
// then its energy balance and sizing), one row each: the first run's value, then each
// other run's value with its difference from the first (absolute, and in % of the
// first where that is not 0). Text columns (scenario, cycle, controller) head the
// table. Needs at least one run.
std::string compare_table(const std::vector<FinishedRun>& runs);

}  // namespace phevsim
