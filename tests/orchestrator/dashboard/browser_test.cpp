// The dashboard in a real browser (docs/user-guide.md, "Dashboard"): Debian's Chromium,
// headless, driven by playwright-core (dashboard_page.cjs) against a real `phevsim
// dashboard`, with a real `phevsim run` and `phevsim farm` publishing, all inside a
// private network namespace (tests/support/netns.h: nothing reaches the machine's
// interfaces, and the page can only load what the dashboard serves). The page lists
// the run, its charts gain points while it steps, the farm's done-count reaches its
// total, the results view overlays two finished runs with their summaries side by
// side, and paths outside the served root are refused. Screenshots are written to
// PHEVSIM_ARTEFACT_DIR (live.png, results.png).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "services/process.h"
#include "support/netns.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {
using phevsim::testing::dds_env;
using phevsim::testing::joined_output;
using phevsim::testing::NetnsLan;
using phevsim::testing::Process;
using phevsim::testing::run_to_end;
using phevsim::testing::source_path;
using phevsim::testing::TempDir;

constexpr auto kListenTimeout = std::chrono::seconds(30);
constexpr auto kPageTimeout = std::chrono::minutes(6);
constexpr auto kRunTimeout = std::chrono::minutes(6);
constexpr auto kFinishedRunTimeout = std::chrono::minutes(2);
// A screenshot of the page with its charts drawn is tens of kilobytes; a blank one a few.
constexpr uintmax_t kMinScreenshotBytes = 30000;
constexpr int kLowSoc_pct = 30;
constexpr const char* kChromium = "/usr/bin/chromium";
constexpr const char* kNode = "/usr/bin/node";

std::string scenario(const TempDir& dir, const std::string& name, const std::string& controller, int repeat,
                     bool signals, int initial_soc_pct = 90) {
  return dir.write(name + ".pbtxt", "name: \"" + name + "\"\nvehicle_file: \"" +
                                        source_path("plant/data/vehicles/outlander_phev_2019.pbtxt") +
                                        "\"\ncycle { library: \"wltc_class3b\" repeat: " + std::to_string(repeat) +
                                        " }\ninitial_soc_pct: " + std::to_string(initial_soc_pct) +
                                        "\ncontroller { name: \"" + controller + "\" }\n" +
                                        (signals ? "output { controller_signals: true }\n" : ""));
}

// The URL the dashboard printed, once it listens ("" if it did not within the timeout).
std::string wait_for_url(Process& p) {
  const auto deadline = std::chrono::steady_clock::now() + kListenTimeout;
  const std::string marker = "dashboard: http://";
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string& err = p.err();
    const size_t at = err.find(marker);
    if (at != std::string::npos && err.find('\n', at) != std::string::npos) {
      return err.substr(at + std::string("dashboard: ").size(), err.find('\n', at) - at - 11);
    }
    if (p.wait(std::chrono::milliseconds(100))) return "";
  }
  return "";
}

TEST(DashboardBrowser, ShowsARunAndAFarmLiveAndFinishedRunsSideBySide) {
  if (const std::string why = NetnsLan::unavailable_reason(); !why.empty()) GTEST_SKIP() << why;
  ASSERT_EQ(::access(kChromium, X_OK), 0) << kChromium << " missing: deploy/install-deps.sh installs chromium";
  ASSERT_EQ(::access(kNode, X_OK), 0) << kNode << " missing: deploy/install-deps.sh installs nodejs";
  ASSERT_TRUE(std::filesystem::exists(PHEVSIM_PLAYWRIGHT))
      << PHEVSIM_PLAYWRIGHT << ": the build's `npm ci` installs it";

  TempDir dir;
  // Two finished runs under the served root, different controllers, from a low SOC so
  // that their engines run and their figures differ (no DDS needed).
  const std::string root = dir.file("results");
  for (const auto& [label, controller] : {std::pair<std::string, std::string>{"a_cdcs", "cdcs"}, {"b_ecms", "ecms"}}) {
    const auto r = run_to_end({PHEVSIM_BINARY, "run", scenario(dir, label, controller, 1, false, kLowSoc_pct),
                               "--in-process", "--quiet", "--out", root + "/runs/" + label},
                              kFinishedRunTimeout);
    ASSERT_EQ(r.status, 0) << r.err;
  }

  NetnsLan lan({"a"});
  auto dashboard =
      lan.run_in("a", joined_output({PHEVSIM_BINARY, "dashboard", "--port", "0", "--root", root}), dds_env());
  const std::string url = wait_for_url(*dashboard);
  ASSERT_FALSE(url.empty()) << dashboard->err();

  // A run long enough to be watched while it steps (the fuzzy manager publishes its
  // SOC forecast), and a small farm.
  auto run = lan.run_in(
      "a",
      {PHEVSIM_BINARY, "run", scenario(dir, "dash_live", "fuzzy_ml", 6, true), "--quiet", "--out", dir.file("live")},
      dds_env());
  const std::string farm_file =
      dir.write("farm.pbtxt", "name: \"dash_farm\"\nbase_file: \"" + scenario(dir, "dash_farm_base", "cdcs", 2, false) +
                                  "\"\nsweep { field: \"initial_soc_pct\" values: [\"90\", "
                                  "\"60\", \"30\"] }\n");
  auto farm = lan.run_in("a", {PHEVSIM_BINARY, "farm", farm_file, "--out", dir.file("farm")}, dds_env());

  std::filesystem::create_directories(PHEVSIM_ARTEFACT_DIR);
  auto page = lan.run_in("a", joined_output({kNode, source_path("tests/orchestrator/dashboard/dashboard_page.cjs")}),
                         {{"PHEVSIM_PLAYWRIGHT", PHEVSIM_PLAYWRIGHT},
                          {"DASHBOARD_URL", url},
                          {"RUN_A", "runs/a_cdcs"},
                          {"RUN_B", "runs/b_ecms"},
                          {"FARM_ID", "dash_farm"},
                          {"SCREENSHOT_DIR", PHEVSIM_ARTEFACT_DIR}});
  ASSERT_TRUE(page->wait(kPageTimeout)) << page->err();
  EXPECT_EQ(page->exit_status(), 0) << page->err();
  std::cout << page->err();

  ASSERT_TRUE(run->wait(kRunTimeout));
  EXPECT_EQ(run->exit_status(), 0) << run->err();
  ASSERT_TRUE(farm->wait(kRunTimeout));
  EXPECT_EQ(farm->exit_status(), 0) << farm->err();
  for (const char* shot : {"live.png", "results.png"}) {
    const std::string path = std::string(PHEVSIM_ARTEFACT_DIR) + "/" + shot;
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    EXPECT_GT(std::filesystem::file_size(path), kMinScreenshotBytes) << path << ": a blank page?";
  }
  EXPECT_TRUE(dashboard->running()) << "the dashboard served the whole test: " << dashboard->err();
}

}  // namespace
}  // namespace phevsim
