// Regressions of the episode-file reader on hostile numbers (issue 10):
// nlohmann converts floats to integers with a plain cast (undefined behaviour
// for 1e300, a wrapped value for -3.5 -> uint64), and a huge exponent
// is nlohmann's out_of_range. Each must be an InputError naming the file (and
// the field where the value parsed).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/objectnav.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;
using namespace travexplorer::sim;

namespace {

/// A one-episode Habitat file with `info` and `categories` spliced in.
std::string episode_file(const std::string& name, const std::string& info, const std::string& position = "[1, 0, 2]",
                         const std::string& categories = "{\"chair\": 0}") {
  const fs::path dir = fs::temp_directory_path() / ("travexplorer_objectnav_regression_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << "{\"category_to_task_category_id\": " << categories
                   << ", \"episodes\": [{\"episode_id\": \"0\", \"scene_id\": \"a/a.glb\", \"object_category\": "
                      "\"chair\", \"start_position\": "
                   << position << ", \"start_rotation\": [0, 0, 0, 1], \"info\": {" << info << "}}]}";
  return p.string();
}

std::string input_error(const std::string& path) {
  try {
    (void)read_objectnav_dataset(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ObjectNavRegression, FloatsAndOutOfRangeIntegersAreRejectedNamingTheField) {
  struct Case {
    std::string info, field;
  };
  for (const Case& c : {Case{"\"start_floor\": 1e300", "episodes[0].info.start_floor"},
                        Case{"\"start_floor\": 2.5", "episodes[0].info.start_floor"},
                        Case{"\"goal_floor\": 4294967296", "episodes[0].info.goal_floor"},
                        Case{"\"building_seed\": -3.5", "episodes[0].info.building_seed"},
                        Case{"\"building_seed\": -1", "episodes[0].info.building_seed"}}) {
    SCOPED_TRACE(c.info);
    const std::string msg = input_error(episode_file("bad.json", c.info));
    EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.field), std::string::npos) << msg;
  }
  // A number that overflows a double is nlohmann's out_of_range (not a
  // parse_error): found by tests/fuzz/fuzz_episodes, it escaped as an uncaught
  // exception. It is a malformed file naming the token.
  for (const std::string& where : {std::string("pos"), std::string("info")}) {
    const std::string msg = where == "pos"
                                ? input_error(episode_file("pos.json", "", "[1e999, 0, 2]"))
                                : input_error(episode_file("info.json", "\"geodesic_distance\": 0.8E571428"));
    EXPECT_NE(msg.find(where + ".json"), std::string::npos) << msg;
    EXPECT_NE(msg.find("malformed JSON"), std::string::npos) << msg;
    EXPECT_NE(msg.find("number overflow"), std::string::npos) << msg;
  }
  const std::string cat = input_error(episode_file("cat.json", "", "[1, 0, 2]", "{\"chair\": 1e300}"));
  EXPECT_NE(cat.find("category_to_task_category_id"), std::string::npos) << cat;
}

TEST(ObjectNavRegression, InRangeValuesStillRead) {
  const ObjectNavDataset d = read_objectnav_dataset(
      episode_file("ok.json", "\"start_floor\": 1, \"goal_floor\": 0, \"building_seed\": 18446744073709551615"));
  ASSERT_EQ(d.episodes.size(), 1u);
  EXPECT_EQ(d.episodes[0].start_floor, 1);
  EXPECT_EQ(d.episodes[0].building_seed, 18446744073709551615ull);
  EXPECT_TRUE(d.episodes[0].cross_floor());
}

TEST(ObjectNavRegression, GeneratorRecordRejectsNonFiniteAndNonIntegerValuesNamingTheKey) {
  ObjectNavDataset d;
  for (const auto& [record, key] : std::vector<std::pair<std::string, std::string>>{
           {R"({"nav_graph": {"max_levels": 1e300}})", "max_levels"},
           {R"({"nav_graph": {"max_levels": 2.5}})", "max_levels"},
           {R"({"agent": {"radius_m": "wide"}})", "radius_m"},
           {R"({"building": {"floor_to_floor_m": null}})", "floor_to_floor_m"}}) {
    SCOPED_TRACE(record);
    d.generator_json = record;
    try {
      (void)scene_cache_config(d, ".");
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("travexplorer_generator." + key), std::string::npos) << e.what();
    }
  }
  d.generator_json = R"({"nav_graph": {"max_levels": 3}, "agent": {"radius_m": 0.2}})";
  const SceneCacheConfig c = scene_cache_config(d, ".");
  EXPECT_EQ(c.nav_graph.max_levels, 3);
  EXPECT_DOUBLE_EQ(c.agent.body.radius_m, 0.2);
}

}  // namespace
