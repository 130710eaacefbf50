// Traversable frontiers (Sec. III-C): candidates only on support surfaces,
// a frontier on the upper floor after looking up a staircase, incremental
// update == full extraction on random integrations, stable ids and dormancy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/configs.hpp"

namespace travexplorer {
namespace {

using sim::BoxWorld;

/// VoxelMap -> TraversabilityLayer -> IncrementalInflator -> apply_inflation,
/// as apps/demo does; the mask marks floor, stairs and balcony pixels.
struct Pipeline {
  explicit Pipeline(const BoxWorld& w, TraversabilityMode mode, const TraversabilityConfig& config = {})
      : world(w), trav(config, map.geometry()), inflator(InflatorConfig{}, map.geometry()) {
    trav.set_mode(mode);
  }
  const TraversableUpdate& frame(const CameraIntrinsics& K, const Pose& T, const Vec3& support) {
    const std::vector<float> depth = world.render_depth(K, T, 5.0);
    const std::vector<int> ids = world.render_box_ids(K, T, 5.0);
    mask.assign(ids.size(), 0);
    for (size_t i = 0; i < ids.size(); ++i) {
      if (ids[i] < 0) continue;
      const std::string& l = world.boxes[size_t(ids[i])].label;
      mask[i] = l == "floor" || l == "stairs" || l == "balcony";
    }
    const DepthImageView dv{depth.data(), K.width, K.height};
    const OccupancyUpdate& occ = map.integrate_depth(dv, K, T);
    trav.update_geometric(map, map.last_points_world(), support);
    trav.update_semantic(map, dv, ImageView<uint8_t>{mask.data(), K.width, K.height}, K, T);
    trav.update_support(occ);
    const InflationUpdate& inf = inflator.update(map, trav, occ, trav.pending_candidates());
    return trav.apply_inflation(inflator, trav.pending_candidates(), inf);
  }
  BoxWorld world;
  VoxelMap map;
  TraversabilityLayer trav;
  IncrementalInflator inflator;
  std::vector<uint8_t> mask;
};

/// Rasterised world, static labelling from the start, full inflation.
struct StaticScene {
  explicit StaticScene(const BoxWorld& w)
      : world(w), trav(TraversabilityConfig{}, map.geometry()), inflator(InflatorConfig{}, map.geometry()) {
    map.mark_occupied(w.rasterize(map.geometry()));
    const TraversabilityUpdate& cand = trav.label_static(map, std::vector<Vec3>{w.start});
    const InflationUpdate& inf = inflator.inflate_full(map, trav);
    trav.apply_inflation(inflator, cand, inf);
  }
  BoxWorld world;
  VoxelMap map;
  TraversabilityLayer trav;
  IncrementalInflator inflator;
};

using CellSets = std::vector<std::vector<VoxelIndex>>;
CellSets cell_sets(const FrontierManager& f) {
  CellSets out;
  for (const FrontierCluster& c : f.clusters()) out.push_back(c.cells);
  std::sort(out.begin(), out.end());
  return out;
}

/// The label of a box whose top surface passes through voxel v ("" for
/// none): the box overlaps the voxel's cube and its top lies within the
/// voxel's z range or at most one voxel above it (a rasterised top voxel has
/// its centre inside the box; a depth-mapped one may be a slab's side face
/// just below the top). A support voxel may straddle a tread's edge.
std::string label_at(const BoxWorld& w, const GridGeometry& g, const VoxelIndex& v, double below_top_m) {
  const double r = g.resolution_m();
  const Vec3 lo(v.x * r, v.y * r, v.z * r), hi = lo + Vec3(r, r, r);
  for (const auto& b : w.boxes)
    if ((b.min.array() < hi.array()).all() && (b.max.array() > lo.array()).all() &&
        b.max.z() <= hi.z() + below_top_m + 1e-9)
      return b.label;
  return "";
}

/// Every frontier cell is traversable and lies within `below_top_m` below the
/// top surface of a floor/stairs/balcony box, and every cluster's
/// representative is one of its cells. `strict`: also a top voxel (the voxel
/// above is outside every box). Depth-mapped worlds need below_top_m = the
/// max climb and no strict check: M_s (TraversabilityLayer) inserts a riser's
/// highest voxel seen so far as a "top surface" until the tread above it is
/// observed, so M_trav itself holds such voxels up to one riser below a tread.
void expect_on_support(const FrontierManager& f, const BoxWorld& w, const TraversabilityLayer& trav, double below_top_m,
                       bool strict) {
  const GridGeometry& g = f.geometry();
  for (const FrontierCluster& c : f.clusters()) {
    ASSERT_FALSE(c.cells.empty());
    ASSERT_TRUE(std::binary_search(c.cells.begin(), c.cells.end(), c.representative));
    ASSERT_TRUE(trav.is_traversable(c.representative));
    for (const VoxelIndex& v : c.cells) {
      ASSERT_TRUE(trav.is_traversable(v));
      const std::string l = label_at(w, g, v, below_top_m);
      ASSERT_TRUE(l == "floor" || l == "stairs" || l == "balcony")
          << w.name << ": frontier in '" << l << "' at " << g.center_of(v).transpose();
      if (strict) {
        ASSERT_FALSE(w.inside(g.center_of({v.x, v.y, v.z + 1}))) << w.name << ": frontier below a surface";
      }
      ASSERT_TRUE(c.box.contains(v));
    }
  }
}

TEST(FrontierConfig, DefaultsValidAndBadFieldsNamed) {
  const double r = 0.05;
  EXPECT_FALSE(FrontierConfig{}.validate(r).has_value());
  FrontierConfig c;
  c.headroom_layers = 0;
  ASSERT_TRUE(c.validate(r).has_value());
  EXPECT_EQ(c.validate(r)->field, "FrontierManager.headroom_layers");
  c = {};
  c.perception.d_blind_m = -0.5;
  ASSERT_TRUE(c.validate(r).has_value());
  EXPECT_EQ(c.validate(r)->field, "FrontierManager.perception.d_blind_m");
  c = {};
  c.min_cluster_size = 0;
  ASSERT_TRUE(c.validate(r).has_value());
  EXPECT_EQ(c.validate(r)->field, "FrontierManager.min_cluster_size");
  EXPECT_THROW(FrontierManager(c, GridGeometry(r)), ConfigError);
  try {
    FrontierManager m(c, GridGeometry(r));
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "FrontierManager.min_cluster_size");
    EXPECT_NE(std::string(e.what()).find("got 0"), std::string::npos);
  }
}

TEST(FrontierManager, StaticWorldsFrontiersOnlyOnSupportSurfaces) {
  for (const BoxWorld& w :
       {sim::room_with_table(), sim::u_stair(), sim::two_floor_balcony(), sim::straight_stair(), sim::cliff()}) {
    SCOPED_TRACE(w.name);
    StaticScene s(w);
    FrontierManager f(FrontierConfig{}, s.map.geometry());
    f.extract_full(s.trav);
    if (w.name == "room_with_table") {
      // A closed room whose floor is fully known has no frontier: the band
      // inflated along its walls is known ground, not a boundary to unknown.
      EXPECT_EQ(f.clusters().size(), 0u);
      continue;
    }
    ASSERT_GT(f.clusters().size(), 0u);
    expect_on_support(f, w, s.trav, s.map.geometry().resolution_m(), true);
    // Candidates agree with the rule evaluated independently.
    s.trav.for_each_traversable(
        [&](const VoxelIndex& v) { ASSERT_EQ(f.is_candidate(v), f.test_candidate(s.trav, v)); });
  }
}

TEST(FrontierManager, TableTopAndBalconyUndersideCarryNoFrontier) {
  const BoxWorld w = sim::room_with_table();
  StaticScene s(w);
  FrontierManager f(FrontierConfig{}, s.map.geometry());
  f.extract_full(s.trav);
  const int table_k = s.map.geometry().index_of(Vec3(0, 0, 0.75 - 1e-3)).z;
  for (const FrontierCluster& c : f.clusters())
    for (const VoxelIndex& v : c.cells) {
      EXPECT_NE(v.z, table_k);
      EXPECT_EQ(v.z, -1);  // the only support surface is the floor
    }
}

TEST(FrontierManager, SplitClustersRespectTheLimits) {
  StaticScene s(sim::two_floor_balcony());
  FrontierConfig cfg;
  cfg.max_cluster_extent_m = 0.5;
  cfg.max_cluster_size = 30;
  FrontierManager f(cfg, s.map.geometry());
  f.extract_full(s.trav);
  for (const FrontierCluster& c : f.clusters()) {
    EXPECT_LE(c.cells.size(), 30u);
    for (const VoxelIndex& v : c.cells) {
      const Vec3 d = s.map.geometry().center_of(v) - c.centroid_world;
      EXPECT_LE(std::hypot(d.x(), d.y()), 0.5 + 1e-9);
    }
  }
}

/// The paper's exclusive Eq. 1: in m = s the candidates are M_s alone.
/// Nine frames from the foot of a straight stair: three positions walking up
/// to its first step, each looking down, level and up.
void look_up_the_staircase(Pipeline& p, FrontierManager& f) {
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(160, 120, 79.0);
  for (double x : {-1.5, -1.0, -0.6})
    for (double pitch : {0.3, 0.0, -0.2}) {
      const Vec3 support(x, 0, 0);
      f.update(p.trav, p.frame(K, camera_pose(support + Vec3(0, 0, 0.88), 0.0, pitch), support));
    }
}

TEST(FrontierManager, LookingUpAStaircaseGivesAFrontierOnTheUpperFloor) {
  // With the paper's rule every frontier cell is on a seen surface (strict
  // check below). The default union of m = s is checked in the next test.
  const BoxWorld w = sim::straight_stair(4);  // upper floor 0.68 m, below the camera
  Pipeline p(w, TraversabilityMode::Semantic, testing::paper_rule());
  FrontierManager f(FrontierConfig{}, p.map.geometry());
  look_up_the_staircase(p, f);
  const double L = 4 * sim::kTread, H = 4 * sim::kRiser;
  const int upper_k = p.map.geometry().index_of(Vec3(0, 0, H - 1e-3)).z;
  bool upper_frontier = false;
  for (const FrontierCluster& c : f.clusters())
    for (const VoxelIndex& v : c.cells)
      if (v.z == upper_k && p.map.geometry().center_of(v).x() > L) {
        upper_frontier = true;
        EXPECT_EQ(c.source, FrontierSource::Semantic);  // the upper floor is only in M_s
      }
  EXPECT_TRUE(upper_frontier);
  expect_on_support(f, w, p.trav, 0.2, false);
  FrontierManager full(FrontierConfig{}, p.map.geometry());
  full.extract_full(p.trav);
  EXPECT_EQ(cell_sets(f), cell_sets(full));
}

TEST(FrontierManager, SemanticUnionFrontiersNeverLieOverObservedAir) {
  // The default m = s also keeps M_g (semantic_keeps_geometric): frontier
  // cells may then lie on floor that no camera ray has reached yet, as in
  // m = g, but never on a voxel observed free, and the upper floor's frontier
  // is still there and still semantic.
  const BoxWorld w = sim::straight_stair(4);
  Pipeline p(w, TraversabilityMode::Semantic);
  ASSERT_TRUE(p.trav.config().semantic_keeps_geometric);
  FrontierManager f(FrontierConfig{}, p.map.geometry());
  look_up_the_staircase(p, f);
  const double L = 4 * sim::kTread, H = 4 * sim::kRiser;
  const int upper_k = p.map.geometry().index_of(Vec3(0, 0, H - 1e-3)).z;
  bool upper_frontier = false;
  size_t cells = 0, unseen = 0;
  for (const FrontierCluster& c : f.clusters())
    for (const VoxelIndex& v : c.cells) {
      ++cells;
      ASSERT_TRUE(p.trav.is_traversable(v));
      ASSERT_NE(p.map.state(v), VoxelState::Free)
          << "frontier over observed air at " << p.map.geometry().center_of(v).transpose();
      if (p.map.state(v) == VoxelState::Unknown) {
        ++unseen;
        EXPECT_TRUE(p.trav.in_geometric(v));  // only M_g reaches unseen floor
      }
      if (v.z == upper_k && p.map.geometry().center_of(v).x() > L) {
        upper_frontier = true;
        EXPECT_EQ(c.source, FrontierSource::Semantic);
      }
    }
  EXPECT_TRUE(upper_frontier);
  EXPECT_GT(cells, 0u);
  std::printf("union frontiers: %zu cells, %zu on unseen floor\n", cells, unseen);
  FrontierManager full(FrontierConfig{}, p.map.geometry());
  full.extract_full(p.trav);
  EXPECT_EQ(cell_sets(f), cell_sets(full));
}

class IncrementalEqualsFull : public ::testing::TestWithParam<bool> {};

TEST_P(IncrementalEqualsFull, OnRandomIntegrations) {
  const BoxWorld w = sim::two_floor_balcony();
  Pipeline p(w, TraversabilityMode::Semantic);
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(80, 60, 79.0);
  FrontierConfig cfg;
  cfg.aabb_removal = GetParam();
  FrontierManager inc(cfg, p.map.geometry());
  FrontierManager full(FrontierConfig{}, p.map.geometry());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-2.5, 13.0), uy(-2.5, 2.5), yaw(-M_PI, M_PI), pitch(-0.3, 0.9), u01(0, 1);
  const double H = 3.06;
  std::map<std::vector<VoxelIndex>, std::pair<uint32_t, bool>> before;  // cells -> (id, dormant)
  std::set<uint32_t> seen_ids;
  size_t kept = 0, total_changes = 0, steps_with_clusters = 0;
  for (int step = 0; step < 520; ++step) {
    if (step == 200) p.trav.set_mode(TraversabilityMode::Geometric);  // M_trav follows M_g: many losses
    if (step == 300) p.trav.set_mode(TraversabilityMode::Semantic);
    const bool upper = u01(rng) < 0.4;
    const Vec3 support(ux(rng), uy(rng), upper ? H : 0.0);
    const TraversableUpdate& upd = p.frame(K, camera_pose(support + Vec3(0, 0, 0.88), yaw(rng), pitch(rng)), support);
    total_changes += upd.became_traversable.size() + upd.became_untraversable.size();
    inc.update(p.trav, upd);
    full.extract_full(p.trav);
    ASSERT_EQ(cell_sets(inc), cell_sets(full)) << "step " << step;
    steps_with_clusters += !inc.clusters().empty();
    for (const FrontierCluster& c : inc.clusters()) {
      auto it = before.find(c.cells);
      if (it != before.end()) {
        ASSERT_EQ(c.id, it->second.first) << "unchanged cluster changed its id at step " << step;
        ASSERT_EQ(c.dormant, it->second.second) << "dormancy lost at step " << step;
        ++kept;
      } else {
        ASSERT_FALSE(seen_ids.count(c.id)) << "a new cluster reused an id at step " << step;
        ASSERT_FALSE(c.dormant);
      }
    }
    // Make a random cluster dormant; it must stay dormant while unchanged.
    if (!inc.clusters().empty() && step % 7 == 0) {
      ASSERT_TRUE(inc.set_dormant(inc.clusters()[size_t(step) % inc.clusters().size()].id));
    }
    before.clear();
    for (const FrontierCluster& c : inc.clusters()) {
      before[c.cells] = {c.id, c.dormant};
      seen_ids.insert(c.id);
    }
    if (step % 25 == 0)
      p.trav.for_each_traversable([&](const VoxelIndex& v) { ASSERT_EQ(inc.is_candidate(v), full.is_candidate(v)); });
  }
  EXPECT_GT(total_changes, 10000u);
  EXPECT_GT(steps_with_clusters, 400u);
  EXPECT_GT(kept, 1000u);  // most clusters survive most updates with their id
  for (const FrontierCluster& c : inc.clusters())
    for (const VoxelIndex& v : c.cells) ASSERT_TRUE(p.trav.is_traversable(v));
}
INSTANTIATE_TEST_SUITE_P(RemovalRule, IncrementalEqualsFull, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "AabbOfBmt" : "ChangedCells"; });

TEST(FrontierManager, DormantSurvivesAnUnrelatedUpdateAndFindWorks) {
  StaticScene s(sim::cliff());
  FrontierManager f(FrontierConfig{}, s.map.geometry());
  f.extract_full(s.trav);
  ASSERT_GE(f.clusters().size(), 2u);
  const uint32_t id = f.clusters()[0].id;
  const std::vector<VoxelIndex> cells = f.clusters()[0].cells;
  EXPECT_TRUE(f.set_dormant(id));
  EXPECT_FALSE(f.set_dormant(999999));
  EXPECT_EQ(f.num_dormant(), 1u);
  EXPECT_EQ(f.num_active() + 1, f.clusters().size());
  f.extract_full(s.trav);  // same M_trav: same cells, same id, still dormant
  const FrontierCluster* c = f.find(id);
  ASSERT_NE(c, nullptr);
  EXPECT_TRUE(c->dormant);
  EXPECT_EQ(c->cells, cells);
  EXPECT_EQ(f.find(0), nullptr);
}

}  // namespace
}  // namespace travexplorer
