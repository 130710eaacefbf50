// End to end: the explorer finds targets in a generated two-floor building
// with perfect (SIMULATED) perception, on the start floor and across floors.

#include <gtest/gtest.h>

#include <algorithm>

#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/nav_graph.hpp"
#include "sim_loop.hpp"

namespace travexplorer::testing {
namespace {

class ExplorerEndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::BuildingConfig cfg;
    cfg.num_floors = 2;
    building_ = new sim::Building(sim::generate_building(cfg, 11));
    tracer_ = new sim::RayTracer(building_->scene);
    agent_ = new sim::Agent(*tracer_);
    sim::NavGraphConfig gc;
    gc.resolution_m = 0.1;
    graph_ = new sim::NavGraph(*agent_, gc);
    sim::EpisodeGeneratorConfig ec;
    ec.num_episodes = 12;
    ec.cross_floor_fraction = 0.5;
    ec.max_geodesic_m = 18.0;
    dataset_ = new sim::ObjectNavDataset(sim::generate_episodes(*building_, "gen-11.glb", *graph_, *agent_, ec, 3));
  }
  static void TearDownTestSuite() {
    delete dataset_;
    delete graph_;
    delete agent_;
    delete tracer_;
    delete building_;
  }

  static LoopResult run(const sim::ObjectNavEpisode& ep) {
    const auto& goals = dataset_->goals_by_category.at(sim::goals_key(ep.scene_id, ep.object_category));
    const sim::GoalDistanceField field(*graph_, goals);
    return run_episode(building_->scene, *tracer_, field, ep, config_from_env(), SimulatedSegmenterConfig::perfect(1),
                       500);
  }
  static const sim::ObjectNavEpisode* find_episode(bool cross) {
    for (const auto& ep : dataset_->episodes)
      if (ep.cross_floor() == cross) return &ep;
    return nullptr;
  }

  static inline sim::Building* building_ = nullptr;
  static inline sim::RayTracer* tracer_ = nullptr;
  static inline sim::Agent* agent_ = nullptr;
  static inline sim::NavGraph* graph_ = nullptr;
  static inline sim::ObjectNavDataset* dataset_ = nullptr;
};

TEST_F(ExplorerEndToEnd, FindsTargetOnStartFloor) {
  const sim::ObjectNavEpisode* ep = find_episode(false);
  ASSERT_NE(ep, nullptr);
  const LoopResult r = run(*ep);
  EXPECT_TRUE(r.stop_called) << "stop reason " << to_string(r.reason) << " after " << r.steps << " steps";
  EXPECT_TRUE(r.metrics.success) << "distance to goal " << r.distance_to_goal_m << " m";
  EXPECT_LE(r.steps, 500);
}

TEST_F(ExplorerEndToEnd, FindsTargetOnOtherFloor) {
  const sim::ObjectNavEpisode* ep = find_episode(true);
  ASSERT_NE(ep, nullptr);
  const LoopResult r = run(*ep);
  EXPECT_TRUE(r.stop_called) << "stop reason " << to_string(r.reason) << " after " << r.steps << " steps";
  EXPECT_TRUE(r.metrics.success) << "distance to goal " << r.distance_to_goal_m << " m";
  EXPECT_LE(r.steps, 500);
}

}  // namespace
}  // namespace travexplorer::testing

// Debugging aid: TRAVEXPLORER_EPISODE=<id> TRAVEXPLORER_TRACE=1 runs one
// episode of the bundled default benchmark with a per-step trace. Skipped
// unless the variable is set.
#include "travexplorer/sim/benchmark_set.hpp"
namespace travexplorer::testing {
namespace {
TEST(ExplorerBundled, TraceOneEpisode) {
  const char* id = std::getenv("TRAVEXPLORER_EPISODE");
  if (id == nullptr) GTEST_SKIP() << "set TRAVEXPLORER_EPISODE to run";
  const std::string dir = std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/benchmark/default";
  const sim::ObjectNavDataset ds = sim::read_objectnav_dataset(dir + "/episodes.json.gz");
  sim::SceneCache cache(&ds, sim::scene_cache_config(ds, dir + "/scenes"));
  for (const auto& ep : ds.episodes) {
    if (ep.episode_id != id) continue;
    const sim::LoadedScene& sc = cache.get(ep.scene_id);
    const LoopResult r = run_episode(sc.scene, *sc.tracer, sc.goal_field(ep.object_category), ep, config_from_env(),
                                     SimulatedSegmenterConfig::perfect(1), 500);
    std::printf("result: %s steps %d dtg %.2f success %d\n", to_string(r.reason), r.steps, r.distance_to_goal_m,
                int(r.metrics.success));
    SUCCEED();
    return;
  }
  FAIL() << "no episode " << id;
}
}  // namespace
}  // namespace travexplorer::testing
