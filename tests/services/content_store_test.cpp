// Self-contained assignments (services/content_store.h): a scenario shipped by content
// names no path of the farm's host, travels as bytes only, and runs on the other side
// exactly as the original.
#include "services/content_store.h"

#include <gmock/gmock.h>
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/run_output.h"
#include "plant/common/error.h"
#include "support/temp_dir.h"

namespace phevsim {
namespace {

using services::ContentRef;
using services::ContentStore;
using ::testing::HasSubstr;
using testing::read_text;
using testing::source_path;
using testing::TempDir;

TEST(ContentStore, Sha256IsTheStandardDigest) {
  // FIPS 180-2, appendix B.1 and the empty message.
  EXPECT_EQ(services::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(services::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(ContentStore, ReferencesAreCheckedWhenParsed) {
  const std::string hash(64, 'a');
  ContentRef ref;
  EXPECT_FALSE(services::parse_content_ref("/abs/path.csv", &ref));
  ASSERT_TRUE(services::parse_content_ref("content:" + hash + "/udds.csv", &ref));
  EXPECT_EQ(ref.sha256, hash);
  EXPECT_EQ(ref.name, "udds.csv");
  for (const std::string& bad :
       {"content:" + hash, "content:" + hash + "/", "content:" + hash + "/a/b.csv", "content:" + hash + "/..",
        "content:" + std::string(64, 'A') + "/x.csv", std::string("content:abc/x.csv")}) {
    try {
      services::parse_content_ref(bad, &ref);
      ADD_FAILURE() << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInput) << bad;
      EXPECT_THAT(e.what(), HasSubstr("lower-case hex")) << bad;
    }
  }
}

TEST(ContentStore, BytesThatDoNotHashToTheirNameAreRefused) {
  TempDir dir;
  ContentStore store(dir.file("store"));
  const std::string sha = services::sha256_hex("the real bytes");
  try {
    store.put_verified(sha, "other bytes");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
  }
  EXPECT_FALSE(store.has(sha));
  store.put_verified(sha, "the real bytes");
  EXPECT_TRUE(store.has(sha));
  EXPECT_EQ(read_text(store.path_of({sha, "named.txt"})), "the real bytes");
}

// A scenario that uses every kind of file: a vehicle file with an override, a cycle
// file, fuzzy_ml's rules and forecaster by default.
class Shipped : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_.write("my_trip.csv", read_text(source_path("plant/data/cycles/udds.csv")));
    scenario_ = dir_.write("s.pbtxt", "name: \"shipped\"\nvehicle_file: \"" +
                                          source_path("plant/data/vehicles/outlander_phev_2019.pbtxt") +
                                          "\"\nvehicle_override { chassis { mass_kg: 2100 } }\n"
                                          "cycle { file: \"my_trip.csv\" }\ninitial_soc_pct: 60\n"
                                          "controller { name: \"fuzzy_ml\" }\n");
  }
  // Moves every file `shipped` names from `from` to `to` as bytes, as the DDS transfer
  // does (the vehicle first: it names the rest).
  static void transfer(const config::ScenarioSpec& shipped, const ContentStore& from, ContentStore& to) {
    for (int round = 0; round < 2; ++round) {
      for (const std::string& sha : services::missing_content(shipped, to)) to.put_verified(sha, from.read(sha));
    }
  }
  TempDir dir_;
  std::string scenario_;
};

TEST_F(Shipped, NamesNoPathOfTheFarmHost) {
  const LoadedScenario original = load_scenario(scenario_);
  ContentStore farm(dir_.file("farm"));
  const config::ScenarioSpec shipped = services::bundle_scenario(original.spec, farm);
  std::string text;
  google::protobuf::TextFormat::PrintToString(shipped, &text);
  EXPECT_EQ(text.find(PHEVSIM_SOURCE_DIR), std::string::npos) << text;
  EXPECT_EQ(text.find(dir_.path()), std::string::npos) << text;
  EXPECT_FALSE(shipped.has_vehicle_override()) << "merged into the shipped vehicle";
  ContentRef ref;
  EXPECT_TRUE(services::parse_content_ref(shipped.cycle().file(), &ref));
  EXPECT_EQ(ref.name, "my_trip.csv");
  EXPECT_TRUE(services::parse_content_ref(shipped.controller().fuzzy_ml().rules_file(), &ref));
  EXPECT_TRUE(services::parse_content_ref(shipped.controller().fuzzy_ml().model_file(), &ref));
  ASSERT_TRUE(services::parse_content_ref(shipped.vehicle_file(), &ref));
  const std::string vehicle = farm.read(ref.sha256);
  EXPECT_EQ(vehicle.find('/' + std::string("plant/data/maps")), std::string::npos) << vehicle;
  EXPECT_THAT(vehicle, HasSubstr("mass_kg: 2100"));
}

TEST_F(Shipped, AWorkerThatGotOnlyTheBytesRunsItByteIdentically) {
  const LoadedScenario original = load_scenario(scenario_);
  ContentStore farm(dir_.file("farm"));
  const config::ScenarioSpec shipped = services::bundle_scenario(original.spec, farm);
  ContentStore worker(dir_.file("worker"));
  EXPECT_EQ(services::missing_content(shipped, worker).size(), 4u) << "vehicle, cycle, rules, forecaster";
  transfer(shipped, farm, worker);
  EXPECT_TRUE(services::missing_content(shipped, worker).empty());
  const config::ScenarioSpec local = services::received_scenario(shipped, worker, "shipped");
  EXPECT_THAT(local.vehicle_file(), HasSubstr(dir_.file("worker")));
  EXPECT_THAT(local.cycle().file(), HasSubstr(dir_.file("worker")));
  run_in_process(original, dir_.file("alone"));
  run_in_process(load_scenario_spec(local, "shipped"), dir_.file("shipped"));
  for (const char* f : {"trace.csv", "summary.json"}) {
    const std::string alone = read_text(dir_.file(std::string("alone/") + f));
    ASSERT_FALSE(alone.empty()) << f;
    EXPECT_TRUE(alone == read_text(dir_.file(std::string("shipped/") + f))) << f << " differs";
  }
}

TEST_F(Shipped, AMissingFileIsAnInputErrorNamingIt) {
  const LoadedScenario original = load_scenario(scenario_);
  ContentStore farm(dir_.file("farm"));
  const config::ScenarioSpec shipped = services::bundle_scenario(original.spec, farm);
  ContentStore worker(dir_.file("worker"));
  ContentRef vehicle;
  ASSERT_TRUE(services::parse_content_ref(shipped.vehicle_file(), &vehicle));
  worker.put_verified(vehicle.sha256, farm.read(vehicle.sha256));  // the vehicle, not its maps
  try {
    services::localize_scenario(shipped, worker);
    ADD_FAILURE() << "localized without the maps";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInput);
    EXPECT_THAT(e.what(), HasSubstr("not in the cache"));
  }
}

}  // namespace
}  // namespace phevsim
