// End to end: the explorer finds targets in a generated two-floor building
// with perfect (SIMULATED) perception, on the start floor and across floors.

#include <gtest/gtest.h>

#include <algorithm>

#include "sim_loop.hpp"

namespace travexplorer::testing {
namespace {

class ExplorerEndToEnd : public TwoFloorBuildingTest {
 protected:
  static LoopResult run(const sim::ObjectNavEpisode& ep) {
    return run_episode(building_->scene, *tracer_, goal_field(ep), ep, config_from_env(),
                       SimulatedSegmenterConfig::perfect(1), 500);
  }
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
// episode of the bundled default benchmark (or of the set directory named by
// TRAVEXPLORER_SET) with a per-step trace and perfect perception. Skipped
// unless TRAVEXPLORER_EPISODE is set.
#include "travexplorer/sim/benchmark_set.hpp"
namespace travexplorer::testing {
namespace {
TEST(ExplorerBundled, TraceOneEpisode) {
  const char* id = std::getenv("TRAVEXPLORER_EPISODE");
  if (id == nullptr) GTEST_SKIP() << "set TRAVEXPLORER_EPISODE to run";
  const char* set = std::getenv("TRAVEXPLORER_SET");  // a set directory; default: the bundled one
  const std::string dir =
      set != nullptr ? std::string(set) : std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/benchmark/default";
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
