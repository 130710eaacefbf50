#include "travexplorer/sim/benchmark_set.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <sstream>
#include <thread>
#include <nlohmann/json.hpp>

namespace travexplorer::sim {
namespace {

namespace fs = std::filesystem;

const std::string kDefaultSet = std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/benchmark/default";
const std::string kSet100 = std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/benchmark/objectnav-100";

fs::path temp_dir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("travexplorer_benchmark_set_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << p;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no InputError";
}

struct Counts {
  int up = 0, down = 0, single = 0;
};
Counts count_classes(const ObjectNavDataset& ds) {
  Counts c;
  for (const ObjectNavEpisode& e : ds.episodes) {
    if (e.goal_floor > e.start_floor)
      ++c.up;
    else if (e.goal_floor < e.start_floor)
      ++c.down;
    else
      ++c.single;
  }
  return c;
}

/// A small, fast set: one two-floor building, coarse ground truth.
BenchmarkSetConfig small_config() {
  BenchmarkSetConfig cfg;
  cfg.building_seeds = {6};
  cfg.building.num_floors = 2;
  cfg.episodes_per_building = 6;
  cfg.cross_floor_fraction = 0.5;
  cfg.max_geodesic_m = 20.0;
  cfg.nav_graph.resolution_m = 0.2;
  return cfg;
}

TEST(BenchmarkSetConfig, DefaultsNeedSeedsAndBadFieldsAreNamed) {
  BenchmarkSetConfig cfg;
  ASSERT_TRUE(cfg.validate().has_value());
  EXPECT_EQ(cfg.validate()->field, "BenchmarkSetConfig.building_seeds");
  cfg.building_seeds = {1, 2};
  EXPECT_FALSE(cfg.validate().has_value());
  cfg.building_seeds = {3, 3};
  EXPECT_EQ(cfg.validate()->field, "BenchmarkSetConfig.building_seeds");
  cfg.building_seeds = {3};
  cfg.cross_floor_fraction = 1.5;
  EXPECT_EQ(cfg.validate()->field, "BenchmarkSetConfig.cross_floor_fraction");
  cfg.cross_floor_fraction = 0.5;
  cfg.episodes_per_building = 1;  // cannot hold an up and a down episode
  EXPECT_EQ(cfg.validate()->field, "BenchmarkSetConfig.episodes_per_building");
  cfg.episodes_per_building = 4;
  cfg.scene_prefix = "a/b";
  EXPECT_EQ(cfg.validate()->field, "BenchmarkSetConfig.scene_prefix");
  EXPECT_THROW((void)generate_benchmark_set(BenchmarkSetConfig(), temp_dir("bad").string(), 1), ConfigError);
  EXPECT_TRUE(SceneCacheConfig().validate() == std::nullopt);
}

TEST(BenchmarkSet, SceneNamesAndPathsFollowHabitat) {
  EXPECT_EQ(benchmark_scene_name("gen-", 7), "gen-0007");
  EXPECT_EQ(benchmark_scene_name("gen-", 123456), "gen-123456");
  EXPECT_EQ(resolve_scene_path("gen-0007/gen-0007.glb", "/d/scenes"), "/d/scenes/gen-0007/gen-0007.glb");
  EXPECT_EQ(resolve_scene_path("data/scene_datasets/hm3d/a/a.glb", "/s"), "/s/hm3d/a/a.glb");
  EXPECT_EQ(resolve_scene_path("/abs/x.obj", "/s"), "/abs/x.obj");
}

TEST(BenchmarkSet, GenerationIsDeterministicAndMeetsTheClassQuotas) {
  const BenchmarkSetConfig cfg = small_config();
  const fs::path a = temp_dir("det_a"), b = temp_dir("det_b");
  const ObjectNavDataset da = generate_benchmark_set(cfg, (a / "scenes").string(), 42);
  const ObjectNavDataset db = generate_benchmark_set(cfg, (b / "scenes").string(), 42);
  write_objectnav_dataset((a / "episodes.json.gz").string(), da);
  write_objectnav_dataset((b / "episodes.json.gz").string(), db);
  EXPECT_EQ(file_bytes(a / "episodes.json.gz"), file_bytes(b / "episodes.json.gz"));
  for (const char* f : {"gen-0006.glb", "gen-0006.semantic.glb", "gen-0006.semantic.txt"})
    EXPECT_EQ(file_bytes(a / "scenes/gen-0006" / f), file_bytes(b / "scenes/gen-0006" / f)) << f;
  const Scene sa = load_episode_scene("gen-0006/gen-0006.glb", (a / "scenes").string());
  const Scene sb = load_episode_scene("gen-0006/gen-0006.glb", (b / "scenes").string());
  EXPECT_EQ(sa.hash(), sb.hash());
  // The scene on disk is the generated one (same labels), its hash is recorded.
  const Building building = generate_building(cfg.building, 6);
  ASSERT_EQ(sa.instances().size(), building.scene.instances().size());
  for (size_t i = 0; i < sa.instances().size(); ++i)
    EXPECT_EQ(sa.instances()[i].category, building.scene.instances()[i].category);
  const auto gen = nlohmann::json::parse(da.generator_json);
  EXPECT_EQ(gen["seed"].get<uint64_t>(), 42u);
  EXPECT_EQ(gen["building_seeds"], nlohmann::json::array({6}));
  EXPECT_EQ(gen["nav_graph"]["resolution_m"].get<double>(), 0.2);
  EXPECT_EQ(scene_cache_config(da, "s").nav_graph.resolution_m, 0.2);
  EXPECT_EQ(scene_cache_config(da, "s").scenes_dir, "s");
  EXPECT_EQ(scene_cache_config(ObjectNavDataset(), "s").nav_graph.resolution_m, NavGraphConfig().resolution_m);
  ASSERT_EQ(gen["buildings"].size(), 1u);
  char hash_hex[24];
  std::snprintf(hash_hex, sizeof(hash_hex), "%016llx", static_cast<unsigned long long>(building.scene.hash()));
  EXPECT_EQ(gen["buildings"][0]["scene_hash"].get<std::string>(), hash_hex);

  // Quotas: 6 episodes, round(0.5 * 6) = 3 cross-floor, split 2 up / 1 down.
  ASSERT_EQ(da.episodes.size(), 6u);
  const Counts c = count_classes(da);
  EXPECT_EQ(c.up, 2);
  EXPECT_EQ(c.down, 1);
  EXPECT_EQ(c.single, 3);
  std::set<std::string> ids;
  for (const ObjectNavEpisode& e : da.episodes) {
    EXPECT_EQ(e.scene_id, "gen-0006/gen-0006.glb");
    EXPECT_EQ(e.building_seed, 6u);
    EXPECT_GE(e.geodesic_distance_m, cfg.min_geodesic_m);
    EXPECT_LE(e.geodesic_distance_m, cfg.max_geodesic_m);
    EXPECT_NO_THROW((void)episode_goals(da, e));
    ids.insert(e.episode_id);
  }
  EXPECT_EQ(ids.size(), 6u);

  // The file keeps the generator record; another seed gives other episodes.
  const ObjectNavDataset back = read_objectnav_dataset((a / "episodes.json.gz").string());
  EXPECT_EQ(nlohmann::json::parse(back.generator_json), gen);
  const ObjectNavDataset other = generate_benchmark_set(cfg, (b / "scenes").string(), 43);
  bool differs = false;
  for (size_t i = 0; i < other.episodes.size(); ++i)
    differs |= (other.episodes[i].start_position - da.episodes[i].start_position).norm() > 1e-6;
  EXPECT_TRUE(differs);
  fs::remove_all(a);
  fs::remove_all(b);
}

// Building 1 (two floors) has every category upstairs, so no episode can go
// down: the set is refused, naming the seeds (or the building, when each
// building must have both directions).
TEST(BenchmarkSet, ASetWithoutBothDirectionsIsRefused) {
  BenchmarkSetConfig cfg = small_config();
  cfg.building_seeds = {1};
  cfg.building.num_floors = 0;  // seed 1 draws two floors
  const fs::path dir = temp_dir("dirs");
  const std::string set_level = error_of([&] { (void)generate_benchmark_set(cfg, dir.string(), 1); });
  EXPECT_NE(set_level.find("buildings 1 give"), std::string::npos) << set_level;
  EXPECT_NE(set_level.find(" 0 down"), std::string::npos) << set_level;
  cfg.both_directions_per_building = true;
  const std::string per_building = error_of([&] { (void)generate_benchmark_set(cfg, dir.string(), 1); });
  EXPECT_NE(per_building.find("building seed 1 has"), std::string::npos) << per_building;
  fs::remove_all(dir);
}

TEST(BenchmarkSet, BundledSetsHaveTheAdvertisedCountsAndClasses) {
  const ObjectNavDataset def = read_objectnav_dataset(kDefaultSet + "/episodes.json.gz");
  EXPECT_GE(def.episodes.size(), 20u);
  EXPECT_LE(def.episodes.size(), 24u);
  const Counts cd = count_classes(def);
  EXPECT_GE(cd.up, 1);
  EXPECT_GE(cd.down, 1);
  EXPECT_GE(2 * (cd.up + cd.down), int(def.episodes.size()));  // half cross-floor
  int short_ones = 0;
  for (const ObjectNavEpisode& e : def.episodes) short_ones += e.geodesic_distance_m <= 15.0;
  EXPECT_GE(2 * short_ones, int(def.episodes.size()));

  const ObjectNavDataset big = read_objectnav_dataset(kSet100 + "/episodes.json.gz");
  EXPECT_GE(big.episodes.size(), 90u);
  EXPECT_LE(big.episodes.size(), 110u);
  const Counts cb = count_classes(big);
  EXPECT_GE(cb.up, 1);
  EXPECT_GE(cb.down, 1);
  EXPECT_GE(10 * (cb.up + cb.down), 4 * int(big.episodes.size()));  // >= 40 %
  for (const ObjectNavDataset* ds : {&def, &big}) {
    const auto gen = nlohmann::json::parse(ds->generator_json);
    std::set<uint64_t> seeds;
    for (const auto& s : gen["building_seeds"]) seeds.insert(s.get<uint64_t>());
    const std::string dir = ds == &def ? kDefaultSet : kSet100;
    for (const ObjectNavEpisode& e : ds->episodes) {
      EXPECT_TRUE(seeds.count(e.building_seed)) << e.episode_id;
      EXPECT_EQ(e.scene_id, benchmark_scene_name("gen-", e.building_seed) + "/" +
                                benchmark_scene_name("gen-", e.building_seed) + ".glb");
      EXPECT_TRUE(fs::is_regular_file(resolve_scene_path(e.scene_id, dir + "/scenes"))) << e.scene_id;
      EXPECT_NO_THROW((void)episode_goals(*ds, e));
    }
  }
}

// The bundled default scenes load with the generator's labels, and on their
// ground truth (rebuilt here, through the cache from two threads) every
// start is on the graph and its stored geodesic and closest goal come back.
TEST(BenchmarkSet, BundledDefaultScenesReproduceTheStoredGroundTruth) {
  const ObjectNavDataset ds = read_objectnav_dataset(kDefaultSet + "/episodes.json.gz");
  const SceneCacheConfig cc = scene_cache_config(ds, kDefaultSet + "/scenes");
  EXPECT_EQ(cc.nav_graph.resolution_m, 0.1);  // recorded by the generator
  SceneCache cache(&ds, cc);
  std::vector<std::string> scene_ids;
  for (const ObjectNavEpisode& e : ds.episodes)
    if (std::find(scene_ids.begin(), scene_ids.end(), e.scene_id) == scene_ids.end()) scene_ids.push_back(e.scene_id);
  ASSERT_GE(scene_ids.size(), 2u);
  std::vector<const LoadedScene*> first(scene_ids.size()), second(scene_ids.size());
  {
    // One thread per scene loads it while another asks for all of them.
    std::vector<std::thread> loaders;
    for (size_t i = 0; i < scene_ids.size(); ++i) loaders.emplace_back([&, i] { first[i] = &cache.get(scene_ids[i]); });
    for (size_t i = scene_ids.size(); i-- > 0;) second[i] = &cache.get(scene_ids[i]);
    for (std::thread& t : loaders) t.join();
  }
  EXPECT_EQ(first, second);  // one object per scene
  EXPECT_EQ(cache.size(), scene_ids.size());

  for (const ObjectNavEpisode& e : ds.episodes) {
    const LoadedScene& ls = cache.get(e.scene_id);
    // Generator labels: stairs exist, the goal objects have the category.
    EXPECT_FALSE(ls.scene.instances_of("stairs").empty());
    for (const ObjectGoal& g : episode_goals(ds, e)) {
      ASSERT_LT(size_t(g.object_id), ls.scene.instances().size());
      EXPECT_EQ(ls.scene.instance(g.object_id).category, e.object_category);
      EXPECT_EQ(ls.scene.instance(g.object_id).floor, g.floor);
      EXPECT_LT((ls.scene.instance(g.object_id).bounds.center() - g.position).norm(), 1e-4);
    }
    const auto node = ls.graph->nearest_node(e.start_position, 0.3);
    ASSERT_TRUE(node.has_value()) << "episode " << e.episode_id;
    EXPECT_LT((ls.graph->position(*node) - e.start_position).norm(), 0.01) << "episode " << e.episode_id;
    const GoalDistanceField& field = ls.goal_field(e.object_category);
    const double d = field.distance(e.start_position);
    ASSERT_TRUE(std::isfinite(d)) << "episode " << e.episode_id;
    EXPECT_NEAR(d, e.geodesic_distance_m, 0.02 + 0.002 * e.geodesic_distance_m) << "episode " << e.episode_id;
    EXPECT_EQ(field.closest_goal(e.start_position), e.closest_goal_object_id) << "episode " << e.episode_id;
    EXPECT_EQ(ls.scene.instance(e.closest_goal_object_id).floor, e.goal_floor);
    // The agent can stand there.
    Agent agent(*ls.tracer);
    EXPECT_NO_THROW(agent.reset(e.start_position, e.start_yaw_rad)) << "episode " << e.episode_id;
  }
  EXPECT_THROW((void)cache.get(scene_ids[0]).goal_field("fireplace"), InputError);
}

TEST(BenchmarkSet, MissingOrBrokenScenesNameTheFile) {
  const fs::path dir = temp_dir("missing");
  const std::string missing = error_of([&] { (void)load_episode_scene("nope/nope.glb", dir.string()); });
  EXPECT_NE(missing.find((dir / "nope/nope.glb").string()), std::string::npos) << missing;
  EXPECT_NE(missing.find("not found"), std::string::npos) << missing;

  // HM3D layout without its table: the error names the table.
  Scene s;
  const int chair = s.add_instance("chair", -1, 0);
  s.add_box(chair, Box3(Vec3(0, 0, 0), Vec3(0.5, 0.5, 0.9)));
  fs::create_directories(dir / "x");
  export_hm3d_scene(s, (dir / "x").string(), "x");
  EXPECT_EQ(load_episode_scene("x/x.glb", dir.string()).instances_of("chair").size(), 1u);
  fs::remove(dir / "x/x.semantic.txt");
  const std::string no_table = error_of([&] { (void)load_episode_scene("x/x.glb", dir.string()); });
  EXPECT_NE(no_table.find("x.semantic.txt"), std::string::npos) << no_table;

  // A plain OBJ is imported by name; a cache rethrows a failed load each time.
  export_scene(s, (dir / "plain.obj").string());
  const Scene obj = load_episode_scene("plain.obj", dir.string());
  ASSERT_EQ(obj.instances().size(), 1u);
  EXPECT_EQ(obj.instances()[0].category, "chair");
  SceneCacheConfig cc;
  cc.scenes_dir = dir.string();
  SceneCache cache(nullptr, cc);
  EXPECT_THROW((void)cache.get("gone.glb"), InputError);
  EXPECT_THROW((void)cache.get("gone.glb"), InputError);
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_TRUE(cache.get("plain.obj").goal_fields.empty());
  EXPECT_EQ(cache.size(), 1u);

  ObjectNavDataset ds;
  ObjectNavEpisode e;
  e.episode_id = "3";
  e.scene_id = "a/b.glb";
  e.object_category = "bed";
  const std::string no_goals = error_of([&] { (void)episode_goals(ds, e); });
  EXPECT_NE(no_goals.find("b.glb_bed"), std::string::npos) << no_goals;
  EXPECT_NE(no_goals.find("episode 3"), std::string::npos) << no_goals;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace travexplorer::sim
