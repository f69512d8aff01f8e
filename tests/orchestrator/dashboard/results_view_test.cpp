// The results view serves only what it was given (orchestrator/dashboard/results_view.h):
// folders under --root and the RUN_DIRs of the command line; "..", absolute paths and
// symbolic links that lead out are refused. And what it sends of a run is the run's:
// the trace thinned to a bounded number of rows that keeps its first and last, the
// summary table is compare's.
#include "orchestrator/dashboard/results_view.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>

#include "orchestrator/dashboard/http_server.h"
#include "orchestrator/studies/compare.h"
#include "plant/common/csv.h"
#include "plant/common/error.h"
#include "services/process.h"
#include "support/temp_dir.h"

namespace phevsim::dashboard {
namespace {
using phevsim::testing::run_to_end;
using phevsim::testing::source_path;
using phevsim::testing::TempDir;

constexpr auto kRunTimeout = std::chrono::minutes(2);
constexpr size_t kMaxRowsSent = 4000;  // results_view.cpp: what a chart shows

// A finished run folder made by `phevsim run --in-process`.
std::string finished_run(const TempDir& dir, const std::string& out, const std::string& controller) {
  const std::string scenario =
      dir.write(controller + ".pbtxt", "name: \"rv_" + controller + "\"\nvehicle_file: \"" +
                                           source_path("plant/data/vehicles/outlander_phev_2019.pbtxt") +
                                           "\"\ncycle { library: \"wltc_class3b\" }\ninitial_soc_pct: 90\n"
                                           "controller { name: \"" +
                                           controller + "\" }\n");
  const auto r = run_to_end({PHEVSIM_BINARY, "run", scenario, "--in-process", "--quiet", "--out", out}, kRunTimeout);
  EXPECT_EQ(r.status, 0) << r.err;
  return out;
}

bool refused_as_outside(const ServedFolders& served, const std::string& path) {
  try {
    served.resolve(path);
  } catch (const Error& e) {
    return e.code() == ErrorCode::kInput &&
           std::string(e.what()).find("outside the served folders") != std::string::npos;
  }
  return false;
}

TEST(ResultsView, ServesOnlyTheRootAndTheGivenFolders) {
  TempDir dir;
  std::filesystem::create_directories(dir.file("root/runs/a"));
  std::filesystem::create_directories(dir.file("elsewhere/secret"));
  std::filesystem::create_directories(dir.file("given"));
  std::filesystem::create_directories(dir.file("rootx"));
  std::filesystem::create_symlink(dir.file("elsewhere"), dir.file("root/link_out"));
  const ServedFolders served(dir.file("root"), {dir.file("given")});
  const std::string root = std::filesystem::canonical(dir.file("root")).string();

  EXPECT_EQ(served.resolve("runs/a"), root + "/runs/a");
  EXPECT_EQ(served.resolve("runs/a/../a/."), root + "/runs/a");
  EXPECT_EQ(served.resolve(root + "/runs/a"), root + "/runs/a") << "an absolute path inside the root";
  EXPECT_EQ(served.resolve(dir.file("given")), std::filesystem::canonical(dir.file("given")).string());
  EXPECT_TRUE(refused_as_outside(served, "../elsewhere/secret"));
  EXPECT_TRUE(refused_as_outside(served, "runs/../../elsewhere"));
  EXPECT_TRUE(refused_as_outside(served, "link_out/secret")) << "a symbolic link out of the root";
  EXPECT_TRUE(refused_as_outside(served, "/etc"));
  EXPECT_TRUE(refused_as_outside(served, dir.file("root") + "/../elsewhere"));
  EXPECT_TRUE(refused_as_outside(served, dir.file("rootx"))) << "a sibling whose name starts with the root's";
  EXPECT_THROW(served.resolve("runs/missing"), Error);
  EXPECT_THROW(ServedFolders(dir.file("no_such_root"), {}), Error);

  const ServedFolders no_root("", {dir.file("given")});
  EXPECT_THROW(no_root.resolve("runs/a"), Error) << "a relative path needs a root";
}

TEST(ResultsView, ARunIsItsTraceThinnedAndCompareTable) {
  TempDir dir;
  const std::string a = finished_run(dir, dir.file("root/a"), "cdcs");
  const std::string b = finished_run(dir, dir.file("root/b"), "ecms");
  const ServedFolders served(dir.file("root"), {});

  const std::string list = served.list_json();
  EXPECT_NE(list.find("\"path\":\"a\",\"kind\":\"run\""), std::string::npos) << list;
  EXPECT_NE(list.find("\"path\":\"b\",\"kind\":\"run\""), std::string::npos) << list;

  const CsvTable trace = read_csv(a + "/trace.csv", {"time_s"});
  ASSERT_GT(trace.rows.size(), kMaxRowsSent) << "a WLTC at 0.1 s has more rows than a chart shows";
  const std::string json = run_json(served.resolve("a"));
  const std::smatch times = [&] {
    std::smatch m;
    std::regex_search(json, m, std::regex("\"time_s\":\\[([^\\]]*)\\]"));
    return m;
  }();
  ASSERT_FALSE(times.empty()) << json.substr(0, 400);
  const std::string values = times[1];
  const size_t sent = static_cast<size_t>(std::count(values.begin(), values.end(), ',')) + 1;
  EXPECT_LE(sent, kMaxRowsSent + 1) << "thinned to what a chart shows (the last row added)";
  EXPECT_GT(sent, kMaxRowsSent / 2);
  EXPECT_DOUBLE_EQ(std::stod(values.substr(0, values.find(','))), trace.rows.front()[0]);
  EXPECT_DOUBLE_EQ(std::stod(values.substr(values.rfind(',') + 1)), trace.rows.back()[0]) << "the end is kept";

  const CompareTable table = compare_rows({read_finished_run(a), read_finished_run(b)});
  const std::string compared = compare_json({a, b});
  EXPECT_NE(compared.find("\"labels\":[\"a\",\"b\"]"), std::string::npos) << compared.substr(0, 200);
  for (const auto& row : table.rows) {
    EXPECT_NE(compared.find("{\"name\":\"" + row.name + "\""), std::string::npos) << row.name;
  }
}

TEST(HttpServer, QueryValuesAreDecodedInOrder) {
  const auto v = query_values("/api/compare?path=runs%2Fa&x=1&path=b+c&path=%2e%2e", "path");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0], "runs/a");
  EXPECT_EQ(v[1], "b c");
  EXPECT_EQ(v[2], "..");
  EXPECT_EQ(path_of("/api/run?path=x"), "/api/run");
  EXPECT_TRUE(query_values("/api/run", "path").empty());
}

}  // namespace
}  // namespace phevsim::dashboard
