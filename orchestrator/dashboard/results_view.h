// The results view of `phevsim dashboard`: finished output folders (a run's trace.csv
// and summary.json, a farm's table) found and read for the page, only inside the
// folders the dashboard serves (the --root folder and the RUN_DIRs of its command line).
#pragma once

#include <string>
#include <vector>

namespace phevsim::dashboard {

class ServedFolders {
 public:
  // root: "" or a folder whose whole tree is served; runs: folders served by themselves
  // (with what is below them). Each must exist: throws Error(kConfig) naming it.
  ServedFolders(const std::string& root, const std::vector<std::string>& runs);

  // The canonical path (symbolic links and "." / ".." resolved) of `path` — relative
  // to the root, or absolute — when it is inside a served folder. Throws Error(kInput)
  // when it does not exist or lies outside every served folder ("../..", a link out).
  std::string resolve(const std::string& path) const;

  // JSON: {"root": ..., "folders": [{"path", "kind": "run"|"farm", "label"}...]}: the
  // command line's folders, then the run folders (with summary.json) and farm folders
  // (with a farm table) under the root, at most a few levels and entries deep.
  std::string list_json() const;

 private:
  std::string root_;               // canonical, "" when none
  std::vector<std::string> runs_;  // canonical
};

// JSON of a finished run folder (a canonical path from ServedFolders::resolve):
// {"label", "path", "summary": <summary.json>, "trace": {"time_s": [...], "speed_kmh",
// "target_speed_kmh", "soc_pct", "soc_forecast_pct" (null where not logged), "mode",
// "engine_power_kW", "battery_power_kW", "fuel_cumulative_g"}} with the trace thinned
// to at most a few thousand rows (every n-th row, the last one kept). Throws
// Error(kInput) as compare's read_finished_run does, or for a broken trace.
std::string run_json(const std::string& dir);

// JSON of compare's table of the runs (orchestrator/studies/compare.h): {"labels",
// "text_rows": [{"name", "values"}], "rows": [{"name", "values", "diffs", "percents"}]}.
std::string compare_json(const std::vector<std::string>& dirs);

// JSON of a farm folder: {"path", "table": <the farm table's text>, "runs": [labels of
// its scenario folders with a summary]}.
std::string farm_json(const std::string& dir);

}  // namespace phevsim::dashboard
