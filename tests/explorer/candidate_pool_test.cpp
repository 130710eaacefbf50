// CandidatePool::build on a small map: F_gap, the frontiers the path graph
// does not reach, approached from the nearest reachable voxel when the pool
// is otherwise empty.
#include <gtest/gtest.h>

#include <vector>

#include "travexplorer/explorer/candidate_pool.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "travexplorer/semantics/instance_map.hpp"
#include "travexplorer/semantics/value_map.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

/// A's outer 0.1 m ring is inflated (a wall round it): known ground, not M_trav.
struct RingInflated final : InflatedSet {
  bool is_inflated(const VoxelIndex& v) const override {
    return v.x < 24 && (v.x < 2 || v.x >= 22 || v.y < 2 || v.y >= 22);
  }
};

/// Two floor slabs 0.4 m apart: the robot's slab A (x, y in [0, 1.2] m) with
/// an inflated ring, so A has no frontier; slab B (x in [1.6, 2.0] m), whose
/// edges are frontiers that the path graph does not reach.
struct GapScene {
  GapScene()
      : trav(TraversabilityConfig{}, map.geometry()),
        frontiers(FrontierConfig{}, map.geometry()),
        search(PathSearchConfig{}, map.geometry()),
        instances(InstanceMapConfig{}, {"bed"}, {"stairs"}),
        value(ValueMapConfig{}, map.geometry()) {
    const GridGeometry& g = map.geometry();
    sim::BoxWorld w;
    w.add(Vec3(0, 0, -0.1), Vec3(1.2, 1.2, 0), "floor");
    w.add(Vec3(1.6, 0, -0.1), Vec3(2.0, 1.2, 0), "floor");
    map.mark_occupied(w.rasterize(g));
    const TraversabilityUpdate& cand = trav.label_static(map, std::vector<Vec3>{Vec3(0.6, 0.6, 0), Vec3(1.8, 0.6, 0)});
    trav.apply_inflation(RingInflated{}, cand, InflationUpdate{});
    frontiers.extract_full(trav);
    search.rebuild(trav);
  }
  const std::vector<Candidate>& build(CandidatePool& pool) {
    return pool.build(PoolInputs{frontiers, instances, trav, map, value, search, Vec3(0.6, 0.6, 0), 0.0, 1, {}});
  }
  VoxelMap map;
  TraversabilityLayer trav;
  FrontierManager frontiers;
  PathSearch search;
  InstanceMap instances;
  ValueMap value;
};

TEST(CandidatePool, AFrontierBeyondAGapInTheGraphIsApproachedFromItsNearestReachableVoxel) {
  GapScene s;
  ASSERT_EQ(s.frontiers.num_active(), 1u) << "B's edges";
  const Vec3 frontier = s.frontiers.clusters()[0].representative_world;
  ASSERT_GT(frontier.x(), 1.55);
  CandidatePool pool(CandidatePoolConfig{}, CandidatePoolMethod{});  // approach_gap_m = 1.5
  const std::vector<Candidate>& c = s.build(pool);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_TRUE(c[0].kind == CandidateKind::GeometricFrontier || c[0].kind == CandidateKind::SemanticFrontier);
  EXPECT_EQ(c[0].source, s.frontiers.clusters()[0].id);
  // The goal is on A, at the edge of its M_trav nearest the frontier.
  const Vec3 goal = s.map.geometry().center_of(c[0].goal);
  EXPECT_NEAR(goal.x(), 1.075, 1e-9);
  EXPECT_GE(s.search.node_of(c[0].goal), 0);
  // Farther than approach_gap_m: nothing to approach, the pool stays empty.
  CandidatePoolConfig near;
  near.approach_gap_m = (frontier - goal).norm() - 0.01;
  CandidatePool near_pool(near, CandidatePoolMethod{});
  EXPECT_TRUE(s.build(near_pool).empty());
  near.approach_gap_m = 0;
  CandidatePool off(near, CandidatePoolMethod{});
  EXPECT_TRUE(s.build(off).empty());
}

TEST(CandidatePool, NearestSettledNodeIsOnlyAmongTheNodesTheSearchReached) {
  GapScene s;
  const GridGeometry& g = s.map.geometry();
  // No search yet: nothing is settled.
  EXPECT_EQ(nearest_settled_node(s.search, Vec3(1.8, 0.6, -0.025), 5.0), -1);
  const int32_t robot = s.search.snap_point(Vec3(0.6, 0.6, 0));
  ASSERT_GE(robot, 0);
  std::vector<int32_t> none;
  std::vector<uint32_t> costs;
  s.search.search(robot, none, costs);
  // B's own voxels are nearer, but not reachable: the answer is on A.
  const int32_t n = nearest_settled_node(s.search, Vec3(1.8, 0.625, -0.025), 5.0);
  ASSERT_GE(n, 0);
  EXPECT_EQ(s.search.voxel_of(n), g.index_of(Vec3(1.075, 0.625, -0.025)));
  EXPECT_EQ(nearest_settled_node(s.search, Vec3(1.8, 0.625, -0.025), 0.7), -1) << "0.725 m away";
}

}  // namespace
}  // namespace travexplorer
