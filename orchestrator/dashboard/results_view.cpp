#include "orchestrator/dashboard/results_view.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "orchestrator/core/json_output.h"
#include "orchestrator/dashboard/json_text.h"
#include "orchestrator/studies/compare.h"
#include "plant/common/csv.h"
#include "plant/common/error.h"
#include "plant/common/units.h"

namespace phevsim::dashboard {
namespace fs = std::filesystem;
namespace {

// Rows of a trace sent to the page: a WLTC at 0.1 s has 18,000; a chart a few hundred
// pixels wide shows no more than this.
constexpr size_t kMaxTraceRows = 4000;
// How deep under the root the listing looks, and how many folders it lists at most.
constexpr int kListDepth = 3;
constexpr size_t kMaxListed = 400;
// A farm table larger than this is not sent whole (a farm of ~10,000 scenarios).
constexpr std::uintmax_t kMaxFarmTableBytes = 8u << 20;
// The head of every farm table (docs/farms.md, "What it writes").
constexpr const char* kFarmTableHead = "index,label,group,status";

std::string canonical_or_throw(const std::string& path, ErrorCode code, const std::string& what) {
  std::error_code ec;
  const fs::path p = fs::canonical(path, ec);
  if (ec) throw Error(code, "dashboard: " + what + " " + path + ": " + ec.message());
  return p.string();
}

bool inside(const std::string& path, const std::string& folder) {
  if (folder.empty()) return false;
  if (path == folder) return true;
  const std::string prefix = folder == "/" ? folder : folder + "/";
  return path.compare(0, prefix.size(), prefix) == 0;
}

// The farm table of `dir`: a .csv in it that starts with the farm table's head.
std::string farm_table_of(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec) || e.path().extension() != ".csv") continue;
    std::ifstream in(e.path());
    std::string head;
    std::getline(in, head);
    if (head.rfind(kFarmTableHead, 0) == 0) return e.path().string();
  }
  return {};
}

bool is_run(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "summary.json", ec);
}

std::string array_of(const std::vector<double>& v) {
  std::string out = "[";
  for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + json_number(v[i]);
  return out + "]";
}

std::string strings_of(const std::vector<std::string>& v) {
  std::string out = "[";
  for (size_t i = 0; i < v.size(); ++i) out += (i ? "," : "") + json_quote(v[i]);
  return out + "]";
}

}  // namespace

ServedFolders::ServedFolders(const std::string& root, const std::vector<std::string>& runs) {
  if (!root.empty()) root_ = canonical_or_throw(root, ErrorCode::kConfig, "--root");
  for (const std::string& r : runs) runs_.push_back(canonical_or_throw(r, ErrorCode::kConfig, "run folder"));
}

std::string ServedFolders::resolve(const std::string& path) const {
  if (path.empty()) throw Error(ErrorCode::kInput, "dashboard: no folder named");
  const bool absolute = path[0] == '/';
  if (!absolute && root_.empty()) {
    throw Error(ErrorCode::kInput, "dashboard: " + path + ": a relative path needs --root (none is served)");
  }
  const std::string full = absolute ? path : root_ + "/" + path;
  const std::string canonical = canonical_or_throw(full, ErrorCode::kInput, "no folder");
  if (inside(canonical, root_)) return canonical;
  for (const std::string& r : runs_) {
    if (inside(canonical, r)) return canonical;
  }
  throw Error(ErrorCode::kInput, "dashboard: " + path + ": outside the served folders");
}

std::string ServedFolders::list_json() const {
  std::string folders;
  size_t listed = 0;
  auto add = [&](const fs::path& dir, const std::string& shown) {
    const bool farm = !farm_table_of(dir).empty();
    if (!farm && !is_run(dir)) return;
    if (listed++ >= kMaxListed) return;
    folders += std::string(folders.empty() ? "" : ",") + "{\"path\":" + json_quote(shown) +
               ",\"kind\":" + (farm ? "\"farm\"" : "\"run\"") + ",\"label\":" + json_quote(dir.filename().string()) +
               "}";
  };
  for (const std::string& r : runs_) add(r, r);
  if (!root_.empty()) {
    std::vector<std::pair<std::string, fs::path>> found;
    std::error_code ec;
    fs::recursive_directory_iterator it(root_, fs::directory_options::skip_permission_denied, ec), end;
    for (; !ec && it != end; it.increment(ec)) {
      if (it.depth() >= kListDepth) it.disable_recursion_pending();
      if (!it->is_directory(ec) || it->is_symlink(ec)) continue;
      found.emplace_back(fs::relative(it->path(), root_, ec).string(), it->path());
      if (found.size() > kMaxListed * kListDepth) break;
    }
    std::sort(found.begin(), found.end());
    for (const auto& [rel, p] : found) add(p, rel);
  }
  return "{\"root\":" + json_quote(root_) + ",\"folders\":[" + folders + "]}";
}

std::string run_json(const std::string& dir) {
  const FinishedRun run = read_finished_run(dir);
  const std::string trace_path = dir + "/trace.csv";
  std::string trace = "null";
  std::error_code ec;
  if (fs::is_regular_file(trace_path, ec)) {
    const std::vector<std::string> columns = {
        "time_s",           "speed_kmh",        "target_speed_kmh", "soc_pct",          "mode",
        "engine_speed_rpm", "engine_torque_Nm", "battery_power_kW", "fuel_cumulative_g"};
    const CsvTable t = read_csv(trace_path, columns, BadCell::kMissing);
    const bool forecast = t.has_column("soc_forecast_pct");
    const size_t every = std::max<size_t>(1, (t.rows.size() + kMaxTraceRows - 1) / kMaxTraceRows);
    std::vector<size_t> picked;
    for (size_t i = 0; i < t.rows.size(); i += every) picked.push_back(i);
    if (!t.rows.empty() && picked.back() != t.rows.size() - 1) picked.push_back(t.rows.size() - 1);
    auto column = [&](const std::string& name) {
      std::vector<double> v;
      const int c = t.column(name);
      for (size_t i : picked) v.push_back(t.rows[i][static_cast<size_t>(c)]);
      return v;
    };
    std::vector<double> engine_kW;
    const int rpm = t.column("engine_speed_rpm"), torque = t.column("engine_torque_Nm");
    for (size_t i : picked) {
      engine_kW.push_back(t.rows[i][static_cast<size_t>(rpm)] * units::kRadpsPerRpm *
                          t.rows[i][static_cast<size_t>(torque)] / units::kWattsPerKw);
    }
    trace = "{\"time_s\":" + array_of(column("time_s")) + ",\"speed_kmh\":" + array_of(column("speed_kmh")) +
            ",\"target_speed_kmh\":" + array_of(column("target_speed_kmh")) +
            ",\"soc_pct\":" + array_of(column("soc_pct")) +
            ",\"soc_forecast_pct\":" + (forecast ? array_of(column("soc_forecast_pct")) : "null") +
            ",\"mode\":" + array_of(column("mode")) + ",\"engine_power_kW\":" + array_of(engine_kW) +
            ",\"battery_power_kW\":" + array_of(column("battery_power_kW")) +
            ",\"fuel_cumulative_g\":" + array_of(column("fuel_cumulative_g")) +
            ",\"rows\":" + std::to_string(t.rows.size()) + "}";
  }
  return "{\"label\":" + json_quote(run.label) + ",\"path\":" + json_quote(dir) +
         ",\"summary\":" + message_to_json(run.summary) + ",\"trace\":" + trace + "}";
}

std::string compare_json(const std::vector<std::string>& dirs) {
  std::vector<FinishedRun> runs;
  for (const std::string& d : dirs) runs.push_back(read_finished_run(d));
  const CompareTable t = compare_rows(runs);
  std::string text_rows, rows;
  for (const auto& r : t.text_rows) {
    text_rows += std::string(text_rows.empty() ? "" : ",") + "{\"name\":" + json_quote(r.name) +
                 ",\"values\":" + strings_of(r.values) + "}";
  }
  for (const auto& r : t.rows) {
    rows += std::string(rows.empty() ? "" : ",") + "{\"name\":" + json_quote(r.name) +
            ",\"values\":" + array_of(r.values) + ",\"diffs\":" + array_of(r.diffs) +
            ",\"percents\":" + array_of(r.percents) + "}";
  }
  return "{\"labels\":" + strings_of(t.labels) + ",\"text_rows\":[" + text_rows + "],\"rows\":[" + rows + "]}";
}

std::string farm_json(const std::string& dir) {
  const std::string table = farm_table_of(dir);
  if (table.empty()) throw Error(ErrorCode::kInput, "dashboard: " + dir + ": no farm table in it");
  std::error_code ec;
  if (fs::file_size(table, ec) > kMaxFarmTableBytes) {
    throw Error(ErrorCode::kInput, "dashboard: " + table + ": larger than " + std::to_string(kMaxFarmTableBytes) +
                                       " bytes: open its scenario folders instead");
  }
  std::ifstream in(table, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> runs;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory(ec) && is_run(e.path())) runs.push_back(e.path().filename().string());
  }
  std::sort(runs.begin(), runs.end());
  return "{\"path\":" + json_quote(dir) + ",\"table_file\":" + json_quote(fs::path(table).filename().string()) +
         ",\"table\":" + json_quote(text) + ",\"runs\":" + strings_of(runs) + "}";
}

}  // namespace phevsim::dashboard
