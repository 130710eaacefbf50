// The baseline frontier representations on the same stair world as the
// traversable frontiers: the 2-D projection misses the upstairs transition,
// the unconstrained 3-D frontiers float in the air.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "travexplorer/frontier/baseline_frontiers.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/configs.hpp"
#include "support/reference_frontiers.hpp"

namespace travexplorer {
namespace {

/// The paper's exclusive Eq. 1 (M_s alone in m = s): the traversable
/// frontiers are then on seen surfaces only, which these comparisons use.
struct StairScene {
  explicit StairScene(const TraversabilityConfig& config = testing::paper_rule())
      : trav(config, map.geometry()), inflator(InflatorConfig{}, map.geometry()) {
    trav.set_mode(TraversabilityMode::Semantic);
    const CameraIntrinsics K = CameraIntrinsics::from_hfov(160, 120, 79.0);
    for (double x : {-1.5, -1.0, -0.6})
      for (double pitch : {0.3, 0.0, -0.2}) {
        const Vec3 support(x, 0, 0);
        const Pose T = camera_pose(support + Vec3(0, 0, 0.88), 0.0, pitch);
        const std::vector<float> depth = world.render_depth(K, T, 5.0);
        const std::vector<int> ids = world.render_box_ids(K, T, 5.0);
        std::vector<uint8_t> mask(ids.size(), 0);
        for (size_t i = 0; i < ids.size(); ++i) mask[i] = ids[i] >= 0 && world.boxes[size_t(ids[i])].label != "wall";
        const DepthImageView dv{depth.data(), K.width, K.height};
        const OccupancyUpdate& occ = map.integrate_depth(dv, K, T);
        trav.update_geometric(map, map.last_points_world(), support);
        trav.update_semantic(map, dv, ImageView<uint8_t>{mask.data(), K.width, K.height}, K, T);
        trav.update_support(occ);
        const InflationUpdate& inf = inflator.update(map, trav, occ, trav.pending_candidates());
        trav.apply_inflation(inflator, trav.pending_candidates(), inf);
      }
  }
  sim::BoxWorld world = sim::straight_stair(4);  // upper floor at 0.68 m
  VoxelMap map;
  TraversabilityLayer trav;
  IncrementalInflator inflator;
  double L = 4 * sim::kTread, H = 4 * sim::kRiser;
};

TEST(BaselineFrontiers, ProjectedTwoDMissesTheUpstairsTransition) {
  StairScene s;
  const GridGeometry& g = s.map.geometry();
  FrontierConfig cfg;
  cfg.mode = FrontierMode::Projected2D;
  FrontierManager f2(cfg, g);
  f2.extract_baseline(s.map, Vec3(-1.0, 0, 0));
  FrontierManager ft(FrontierConfig{}, g);
  ft.extract_full(s.trav);

  ASSERT_GT(f2.clusters().size(), 0u);
  const int upper_k = g.index_of(Vec3(0, 0, s.H - 1e-3)).z;
  // 2-D: every frontier lies on the ground floor's layer, none on the flight
  // above its first tread (steps 2.. are obstacles in the band) or upstairs.
  for (const FrontierCluster& c : f2.clusters())
    for (const VoxelIndex& v : c.cells) {
      EXPECT_EQ(v.z, -1);
      const Vec3 p = g.center_of(v);
      const bool over_flight_or_upper = p.x() > sim::kTread && std::abs(p.y()) < 0.5;
      EXPECT_FALSE(over_flight_or_upper) << "2-D frontier at " << p.transpose();
    }
  // Traversable frontiers reach the upper floor on the same map.
  bool upper = false;
  for (const FrontierCluster& c : ft.clusters())
    for (const VoxelIndex& v : c.cells) upper |= v.z == upper_k && g.center_of(v).x() > s.L;
  EXPECT_TRUE(upper);
}

TEST(BaselineFrontiers, UnconstrainedThreeDFloatsInTheAir) {
  StairScene s;
  const GridGeometry& g = s.map.geometry();
  FrontierConfig cfg;
  cfg.mode = FrontierMode::Unconstrained3D;
  FrontierManager f3(cfg, g);
  f3.extract_baseline(s.map, Vec3(-1.0, 0, 0));
  ASSERT_GT(f3.clusters().size(), 0u);
  // A cell floats when no occupied voxel lies within 0.5 m below it.
  auto floating = [&](const VoxelIndex& v) {
    for (int d = 1; d <= 10; ++d)
      if (s.map.is_occupied({v.x, v.y, v.z - d})) return false;
    return true;
  };
  size_t floating_cells = 0, floating_reps = 0, cells = 0;
  for (const FrontierCluster& c : f3.clusters()) {
    for (const VoxelIndex& v : c.cells) {
      ++cells;
      floating_cells += floating(v);
      EXPECT_FALSE(s.trav.is_traversable(v));  // free voxels are never support voxels
    }
    floating_reps += floating(c.representative);
  }
  EXPECT_GT(floating_cells, cells / 2);  // most 3-D frontier cells hang in the air
  EXPECT_GT(floating_reps, 0u);          // and so do cluster goals
  // The traversable frontiers never do: each cell is an occupied support voxel.
  FrontierManager ft(FrontierConfig{}, g);
  ft.extract_full(s.trav);
  for (const FrontierCluster& c : ft.clusters())
    for (const VoxelIndex& v : c.cells) EXPECT_TRUE(s.map.is_occupied(v));
}

TEST(BaselineFrontiers, CellRulesOnAHandMadeMap) {
  VoxelMap map;
  // A 10 x 10 free slab at z = 0..2 above an occupied floor at z = -1.
  std::vector<VoxelIndex> free, occ;
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) {
      occ.push_back({x, y, -1});
      for (int z = 0; z < 20; ++z) free.push_back({x, y, z});
    }
  map.mark_occupied(occ);
  map.mark_free(free);
  std::vector<VoxelIndex> cells;
  unconstrained_3d_frontier_cells(map, cells);
  for (const VoxelIndex& v : cells)
    EXPECT_TRUE(v.x == 0 || v.x == 9 || v.y == 0 || v.y == 9 || v.z == 19) << v.x << " " << v.y << " " << v.z;
  EXPECT_EQ(cells.size(), size_t(10 * 10 + (36 * 19)));  // top layer + side walls below it
  projected_2d_frontier_cells(map, 0.0, 0.1, 0.88, cells);
  EXPECT_EQ(cells.size(), 36u);  // the ring of the 10 x 10 free square
  for (const VoxelIndex& v : cells) EXPECT_EQ(v.z, -1);
}

TEST(BaselineFrontiers, UnconstrainedCellsMatchTheVoxelDefinitionOnARandomMap) {
  // Scattered free and occupied voxels over blocks with negative and positive
  // indices, so that many free voxels sit on block faces next to missing or
  // partly known blocks. The block-wise scan must give exactly the voxels of
  // the definition (free with an unknown 6-neighbour), in for_each_known order.
  VoxelMap map;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> coord(-20, 19), kind(0, 3);
  std::vector<VoxelIndex> free, occ;
  for (int i = 0; i < 30000; ++i) {
    const VoxelIndex v{coord(rng), coord(rng), coord(rng)};
    const int k = kind(rng);
    if (k == 0) occ.push_back(v);
    if (k == 1 || k == 2) free.push_back(v);
  }
  map.mark_free(free);
  map.mark_occupied(occ);
  std::vector<VoxelIndex> expected;
  testing::unconstrained_3d_frontier_cells_per_voxel(map, expected);
  std::vector<VoxelIndex> cells;
  unconstrained_3d_frontier_cells(map, cells);
  ASSERT_GT(expected.size(), 1000u);
  ASSERT_EQ(cells.size(), expected.size());
  for (size_t i = 0; i < cells.size(); ++i) ASSERT_EQ(cells[i], expected[i]) << i;
}

}  // namespace
}  // namespace travexplorer
