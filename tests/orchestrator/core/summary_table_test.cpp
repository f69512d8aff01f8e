// The printed summary table: one value per label, counts as integers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "orchestrator/core/summary.h"

namespace phevsim {
namespace {
using ::testing::HasSubstr;

results::RunSummary a_summary() {
  results::RunSummary s;
  s.set_scenario("t");
  s.set_distance_km(23.25);
  s.set_time_ev_s(1200.5);
  s.set_time_series_s(401.25);
  s.set_time_parallel_s(120);
  s.set_time_engine_s(78.25);
  s.set_engine_starts(2);
  s.set_steps(18000);
  s.set_speed_error_max_kmh(3.5);
  return s;
}

std::vector<std::string> body_lines(const std::string& table) {
  std::vector<std::string> lines;
  std::istringstream in(table);
  std::string line;
  std::getline(in, line);  // the title line
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// The words after the label of the line labelled `label`.
std::vector<std::string> values_of(const std::string& table, const std::string& label) {
  for (const std::string& line : body_lines(table)) {
    if (line.rfind("  " + label + "  ", 0) != 0) continue;
    std::istringstream rest(line.substr(label.size() + 2));
    std::vector<std::string> words;
    for (std::string w; rest >> w;) words.push_back(w);
    return words;
  }
  return {};
}

bool is_number(const std::string& token) { return std::regex_match(token, std::regex(R"(-?[0-9]+(\.[0-9]+)?)")); }

TEST(SummaryTable, EveryLineIsOneLabelWithOneValue) {
  // "  label  value  unit": the label ends at the first run of two spaces.
  for (const std::string& line : body_lines(summary_table(a_summary()))) {
    ASSERT_EQ(line.rfind("  ", 0), 0u) << "'" << line << "'";
    const size_t label_end = line.find("  ", 2);
    ASSERT_NE(label_end, std::string::npos) << "'" << line << "'";
    const std::string label = line.substr(2, label_end - 2);
    EXPECT_FALSE(label.empty() || label[0] == ' ') << "a value without a label: '" << line << "'";
    std::istringstream rest(line.substr(label_end));
    std::vector<std::string> tokens;
    for (std::string t; rest >> t;) tokens.push_back(t);
    ASSERT_FALSE(tokens.empty()) << "a label without a value: '" << line << "'";
    EXPECT_TRUE(is_number(tokens[0])) << "'" << line << "'";
    EXPECT_EQ(std::count_if(tokens.begin(), tokens.end(), is_number), 1) << "'" << line << "'";
  }
}

TEST(SummaryTable, EachModeTimeHasItsOwnLabelAndCountsAreIntegers) {
  const std::string table = summary_table(a_summary());
  EXPECT_THAT(table, ::testing::ContainsRegex(R"(time EV\s+1200\.500  s)"));
  EXPECT_THAT(table, ::testing::ContainsRegex(R"(time series\s+401\.250  s)"));
  EXPECT_THAT(table, ::testing::ContainsRegex(R"(time parallel\s+120\.000  s)"));
  EXPECT_THAT(table, ::testing::ContainsRegex(R"(time engine only\s+78\.250  s)"));
  EXPECT_EQ(values_of(table, "engine starts"), std::vector<std::string>{"2"});
  EXPECT_EQ(values_of(table, "steps"), std::vector<std::string>{"18000"});
  EXPECT_THAT(table, ::testing::Not(HasSubstr("2.000")));
}

TEST(SummaryTable, ACycleNotFollowedIsAFailureNamingTheWorstDeviation) {
  results::RunSummary s = a_summary();
  EXPECT_THAT(summary_table(s), ::testing::Not(HasSubstr("FAILED")));
  s.set_cycle_not_followed(true);
  EXPECT_THAT(summary_table(s), HasSubstr("FAILED: the vehicle could not follow the cycle"));
  EXPECT_THAT(cycle_not_followed_reason(s), HasSubstr("worst 3.5 km/h"));
}

}  // namespace
}  // namespace phevsim
