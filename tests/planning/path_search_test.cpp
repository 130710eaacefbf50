// PathSearch (Sec. V-B) on box worlds with known answers: stairs are climbed
// over their treads and landings, never through walls or undersides; small
// gaps are bridged, cliffs are not; multi-target rows equal single-pair
// searches; the bucket queue equals a heap Dijkstra on random graphs.
#include "travexplorer/planning/path_search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

using sim::BoxWorld;

/// The static pipeline of the CLI: rasterise, label, inflate, ESDF, graph.
struct Pipeline {
  VoxelMap map;
  TraversabilityLayer trav;
  IncrementalInflator inflator;
  Esdf esdf;
  PathSearch search;
  explicit Pipeline(const BoxWorld& w, const std::vector<Vec3>& seeds, const PathSearchConfig& pc = {})
      : trav(TraversabilityConfig{}, map.geometry()),
        inflator(InflatorConfig{}, map.geometry()),
        esdf(EsdfConfig{}, map.geometry()),
        search(pc, map.geometry()) {
    map.mark_occupied(w.rasterize(map.geometry()));
    trav.label_static(map, seeds);
    const InflationUpdate& inf = inflator.inflate_full(map, trav);
    trav.apply_inflation(inflator, trav.pending_candidates(), inf);
    IndexBox domain;
    map.for_each_occupied([&](const VoxelIndex& v) { domain.extend(v); });
    esdf.compute_full(inflator, domain.expanded(20, 20, 20));
    search.rebuild(trav, &esdf);
  }
};

double top_z(const GridGeometry& g, const VoxelIndex& v) { return (v.z + 1) * g.resolution_m(); }

/// Checks the geometry of a path: consecutive voxels are graph edges, every
/// voxel is traversable with free headroom, and no step passes through an
/// occupied voxel at body height (no walls, no undersides).
void check_path_geometry(const Pipeline& p, const VoxelPath& path) {
  const GridGeometry& g = p.map.geometry();
  ASSERT_GE(path.voxels.size(), 2u);
  uint32_t sum = 0;
  for (size_t i = 0; i < path.voxels.size(); ++i) {
    const VoxelIndex& v = path.voxels[i];
    ASSERT_TRUE(p.trav.is_traversable(v)) << "path voxel " << i << " not traversable";
    for (int h = 1; h <= 17; ++h) ASSERT_FALSE(p.map.is_occupied({v.x, v.y, v.z + h})) << "no headroom at " << i;
    if (i == 0) continue;
    const int32_t a = p.search.node_of(path.voxels[i - 1]), b = p.search.node_of(v);
    bool edge = false;
    for (uint32_t e = p.search.edge_begin(a); e < p.search.edge_end(a); ++e)
      if (int32_t(p.search.edge_target(e)) == b) {
        edge = true;
        sum += p.search.edge_cost_mm(e);
      }
    ASSERT_TRUE(edge) << "step " << i << " is not an edge";
    // Body-height samples along the step: never inside an occupied voxel.
    const Vec3 c0 = g.center_of(path.voxels[i - 1]), c1 = g.center_of(v);
    for (double t : {0.0, 0.25, 0.5, 0.75, 1.0})
      for (double h : {0.3, 0.5, 0.7}) {
        const Vec3 q = c0 + t * (c1 - c0) + Vec3(0, 0, 0.5 * g.resolution_m() + h);
        ASSERT_FALSE(p.map.is_occupied(g.index_of(q))) << "step " << i << " passes through an obstacle";
      }
  }
  EXPECT_EQ(sum, path.cost_mm) << "path cost = sum of J_step";
}

void check_stair_world(const BoxWorld& w) {
  SCOPED_TRACE(w.name);
  Pipeline p(w, {w.start});
  const GridGeometry& g = p.map.geometry();
  ASSERT_GT(p.search.num_nodes(), 1000u);
  const int32_t s = p.search.snap_point(w.start), t = p.search.snap_point(w.upper);
  ASSERT_GE(s, 0);
  ASSERT_GE(t, 0);
  const auto path = p.search.find_path(s, t);
  ASSERT_TRUE(path.has_value()) << "upper floor reachable from the ground floor";
  check_path_geometry(p, *path);
  // Monotone-ish: never more than one riser below the highest point so far.
  double highest = -1e9;
  for (const VoxelIndex& v : path->voxels) {
    highest = std::max(highest, top_z(g, v));
    EXPECT_GE(top_z(g, v), highest - 0.2) << "the path goes down on the way up";
  }
  // Over every tread and every landing: some path voxel stands on the box of
  // that tread (centre inside its footprint, top at its height). kTol: the
  // shortest path may cut a landing's corner (the L-stair has no walls), one
  // foothold step from its edge.
  constexpr double kTol = 0.1;
  std::vector<sim::Probe> probes = w.tread_tops;
  for (const sim::Probe& pr : w.traversable)
    if (pr.what == "landing") probes.push_back(pr);
  ASSERT_FALSE(probes.empty());
  for (const sim::Probe& pr : probes) {
    const sim::Box* box = nullptr;
    for (const sim::Box& b : w.boxes)
      if (b.label == "stairs" && std::abs(b.max.z() - pr.point.z()) < 1e-9 && pr.point.x() >= b.min.x() &&
          pr.point.x() <= b.max.x() && pr.point.y() >= b.min.y() && pr.point.y() <= b.max.y())
        box = &b;
    ASSERT_NE(box, nullptr) << pr.what;
    bool on = false;
    for (const VoxelIndex& v : path->voxels) {
      const Vec3 c = g.center_of(v);
      on |= c.x() >= box->min.x() - kTol && c.x() <= box->max.x() + kTol && c.y() >= box->min.y() - kTol &&
            c.y() <= box->max.y() + kTol && std::abs(top_z(g, v) - box->max.z()) <= 0.101;
    }
    std::string near;
    for (const VoxelIndex& v : path->voxels) {
      const Vec3 c = g.center_of(v);
      if (std::abs(top_z(g, v) - box->max.z()) <= 0.3)
        near += " (" + std::to_string(c.x()) + "," + std::to_string(c.y()) + "," + std::to_string(top_z(g, v)) + ")";
    }
    EXPECT_TRUE(on) << "path misses " << pr.what << "; path near its height:" << near;
  }
  // Cost is at least the Euclidean length between the end voxels (ceil rounding).
  const double euclid_mm = 1000.0 * (g.center_of(path->voxels.front()) - g.center_of(path->voxels.back())).norm();
  EXPECT_GE(double(path->cost_mm), euclid_mm);
}

TEST(PathSearch, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(PathSearchConfig{}.validate(0.05).has_value());
  PathSearchConfig c;
  c.foothold_radius_m = 0.01;
  ASSERT_TRUE(c.validate(0.05).has_value());
  EXPECT_EQ(c.validate(0.05)->field, "PathSearch.foothold_radius_m");
  c = {};
  c.d_safe_m = 0.0;
  EXPECT_EQ(c.validate(0.05)->field, "PathSearch.d_safe_m");
  EXPECT_THROW(PathSearch(c, GridGeometry(0.05)), ConfigError);
}

TEST(PathSearch, StraightStairGoesOverTheTreads) { check_stair_world(sim::straight_stair()); }
TEST(PathSearch, LStairGoesOverTheLanding) { check_stair_world(sim::l_stair()); }
TEST(PathSearch, UStairGoesOverBothFlights) { check_stair_world(sim::u_stair()); }
TEST(PathSearch, TwoFloorBalconyReachesTheUpperFloor) { check_stair_world(sim::two_floor_balcony()); }

TEST(PathSearch, BalconyUndersideIsNeverUsed) {
  const BoxWorld w = sim::two_floor_balcony();
  Pipeline p(w, {w.start});
  // From the ground under the balcony to the balcony top: must go via the stair.
  const int32_t s = p.search.snap_point({5.04 - 1.2, 1.0, 0.0});
  const int32_t t = p.search.snap_point({5.04 - 1.2, 1.0, 3.06});
  ASSERT_GE(s, 0);
  ASSERT_GE(t, 0);
  const auto path = p.search.find_path(s, t);
  ASSERT_TRUE(path.has_value());
  check_path_geometry(p, *path);
  // It visits the stair (x in [0, 5.04], y in [-3, -2]).
  bool on_stair = false;
  for (const VoxelIndex& v : path->voxels) {
    const Vec3 c = p.map.geometry().center_of(v);
    on_stair |= c.y() < -2.0 && c.x() > 0.5 && c.x() < 4.5;
  }
  EXPECT_TRUE(on_stair);
}

/// Traversable voxels of the straight stair with whole x-columns removed
/// across the flight (a FOV gap on tread 5).
std::vector<VoxelIndex> with_gap(const Pipeline& p, int32_t x0, int32_t width) {
  std::vector<VoxelIndex> out;
  p.trav.for_each_traversable([&](const VoxelIndex& v) {
    if (v.x < x0 || v.x >= x0 + width) out.push_back(v);
  });
  return out;
}

TEST(PathSearch, OneMissingTreadVoxelIsBridgedAWideGapIsNot) {
  const BoxWorld w = sim::straight_stair();
  Pipeline p(w, {w.start});
  const GridGeometry& g = p.map.geometry();
  const int32_t x_gap = g.index_of(Vec3(w.tread_tops[4].point)).x;  // middle of tread 5
  const VoxelIndex sv = p.search.voxel_of(p.search.snap_point(w.start));
  const VoxelIndex tv = p.search.voxel_of(p.search.snap_point(w.upper));
  {
    PathSearch s(PathSearchConfig{}, g);
    s.rebuild(with_gap(p, x_gap, 1), &p.esdf);
    ASSERT_LT(s.num_nodes(), p.search.num_nodes());
    const auto path = s.find_path(s.node_of(sv), s.node_of(tv));
    ASSERT_TRUE(path.has_value()) << "a one-voxel gap is stepped over";
    bool crosses = false;
    for (size_t i = 1; i < path->voxels.size(); ++i)
      crosses |= path->voxels[i - 1].x < x_gap && path->voxels[i].x > x_gap;
    EXPECT_TRUE(crosses);
  }
  {
    PathSearch s(PathSearchConfig{}, g);
    s.rebuild(with_gap(p, x_gap - 1, 3), &p.esdf);
    const int32_t targets[1] = {s.node_of(tv)};
    uint32_t cost = 0;
    s.search(s.node_of(sv), targets, std::span<uint32_t>(&cost, 1));
    EXPECT_EQ(cost, kInfiniteCostMm) << "a three-voxel gap is not bridged";
    EXPECT_FALSE(s.find_path(s.node_of(sv), s.node_of(tv)).has_value());
  }
}

TEST(PathSearch, CliffOf04mIsNotBridgedA02mStepIs) {
  {
    const BoxWorld w = sim::cliff(0.4);
    Pipeline p(w, {w.start, w.upper});
    const int32_t s = p.search.snap_point(w.start), t = p.search.snap_point(w.upper);
    ASSERT_GE(s, 0);
    ASSERT_GE(t, 0) << "both levels are labelled";
    const int32_t targets[1] = {t};
    uint32_t cost = 0;
    p.search.search(s, targets, std::span<uint32_t>(&cost, 1));
    EXPECT_EQ(cost, kInfiniteCostMm);
    EXPECT_FALSE(p.search.path(t).has_value());
  }
  {
    const BoxWorld w = sim::cliff(0.2);
    Pipeline p(w, {w.start, w.upper});
    const auto path = p.search.find_path(p.search.snap_point(w.start), p.search.snap_point(w.upper));
    ASSERT_TRUE(path.has_value()) << "a 0.2 m step is within the max climb";
    check_path_geometry(p, *path);
  }
}

TEST(PathSearch, MultiTargetRowsEqualSinglePairSearches) {
  const BoxWorld w = sim::two_floor_balcony();
  Pipeline p(w, {w.start});
  std::mt19937 rng(7);
  std::uniform_int_distribution<int32_t> pick(0, int32_t(p.search.num_nodes()) - 1);
  std::vector<int32_t> targets;
  for (int i = 0; i < 10; ++i) targets.push_back(pick(rng));
  targets.push_back(-1);  // no node: M_inf
  std::vector<uint32_t> row(targets.size()), heap_row(targets.size());
  for (int32_t src : {targets[0], targets[3], targets[7]}) {
    p.search.search(src, targets, row);
    p.search.search_heap(src, targets, heap_row);
    EXPECT_EQ(row, heap_row);
    EXPECT_EQ(row.back(), kInfiniteCostMm);
    for (size_t i = 0; i + 1 < targets.size(); ++i) {
      const auto single = p.search.find_path(src, targets[i]);
      ASSERT_TRUE(single.has_value());
      EXPECT_EQ(single->cost_mm, row[i]);
      if (targets[i] == src) {
        EXPECT_EQ(row[i], 0u);
      }
    }
  }
}

TEST(PathSearch, UnreachablePairsGiveMInf) {
  // Two separate floor patches 1 m apart.
  std::vector<VoxelIndex> vox;
  for (int x = 0; x < 10; ++x)
    for (int y = 0; y < 10; ++y) {
      vox.push_back({x, y, 0});
      vox.push_back({x + 30, y, 0});
    }
  PathSearch s(PathSearchConfig{}, GridGeometry(0.05));
  s.rebuild(vox);
  const int32_t a = s.node_of({0, 0, 0}), b = s.node_of({30, 0, 0}), c = s.node_of({9, 9, 0});
  const int32_t targets[3] = {b, c, a};
  uint32_t costs[3];
  s.search(a, targets, costs);
  EXPECT_EQ(costs[0], kInfiniteCostMm);
  EXPECT_EQ(costs[2], 0u);
  // 9 diagonal steps of ceil(50 sqrt 2) = 71 mm.
  EXPECT_EQ(costs[1], 9u * 71u);
  EXPECT_EQ(s.node_of({5, 5, 5}), -1);
  EXPECT_EQ(s.snap({5, 5, 3}), s.node_of({5, 5, 0}));
  EXPECT_EQ(s.snap({20, 5, 0}), -1) << "0.5 m away is beyond the snap radius";
}

TEST(PathSearch, BucketQueueEqualsHeapDijkstraOnRandomGraphs) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 20; ++trial) {
    // A random terrain: heights in steps of 0-6 voxels, holes, stacked levels.
    std::vector<VoxelIndex> vox, lower;
    std::uniform_int_distribution<int> hole(0, 9), dz(-1, 1), level(0, 4);
    const double fx = 3.0 + trial % 5, fy = 4.0 + trial % 3;
    for (int x = 0; x < 40; ++x)
      for (int y = 0; y < 40; ++y) {
        const int h = int(std::lround(6.0 * std::sin(x / fx) + 6.0 * std::cos(y / fy))) + dz(rng);
        if (hole(rng) < 2) continue;
        vox.push_back({x, y, h});
        lower.push_back({x, y, h});
        if (level(rng) == 0) vox.push_back({x, y, h + 20});
      }
    PathSearch s(PathSearchConfig{}, GridGeometry(0.05));
    s.rebuild(vox);
    std::uniform_real_distribution<double> phi(0.0, 1.0);
    for (size_t n = 0; n < s.num_nodes(); ++n)
      if (hole(rng) < 3) s.set_safety_penalty(int32_t(n), phi(rng));
    std::uniform_int_distribution<int32_t> pick(0, int32_t(s.num_nodes()) - 1);
    const int32_t src = s.node_of(lower[size_t(pick(rng)) % lower.size()]);  // on the connected level
    s.search(src, {}, {});
    std::vector<uint32_t> a(s.num_nodes()), b(s.num_nodes());
    for (size_t n = 0; n < a.size(); ++n) a[n] = s.settled_cost(int32_t(n));
    s.search_heap(src, {}, {});
    for (size_t n = 0; n < b.size(); ++n) b[n] = s.settled_cost(int32_t(n));
    ASSERT_EQ(a, b) << "trial " << trial;
    EXPECT_GT(std::count_if(a.begin(), a.end(), [](uint32_t c) { return c < kInfiniteCostMm; }), 100);
  }
}

/// Stops after the k-th target is settled (at a complete cost level).
class StopAfter final : public SearchStop {
 public:
  explicit StopAfter(size_t k) : k_(k) {}
  void settled(int32_t node, uint32_t cost_mm) override {
    EXPECT_GE(cost_mm, last_cost_) << "targets are reported in order of cost";
    last_cost_ = cost_mm;
    reported.push_back(node);
  }
  [[nodiscard]] bool done() const override { return reported.size() >= k_; }
  std::vector<int32_t> reported;

 private:
  size_t k_;
  uint32_t last_cost_ = 0;
};

TEST(PathSearch, StopRuleGivesExactCostsForEveryTargetUpToTheLastCostLevel) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<VoxelIndex> vox;
    std::uniform_int_distribution<int> hole(0, 9), dz(-1, 1);
    for (int x = 0; x < 40; ++x)
      for (int y = 0; y < 40; ++y)
        if (hole(rng) >= 2) vox.push_back({x, y, int(std::lround(4.0 * std::sin(x / 5.0))) + dz(rng)});
    PathSearch s(PathSearchConfig{}, GridGeometry(0.05));
    s.rebuild(vox);
    std::uniform_int_distribution<int32_t> pick(0, int32_t(s.num_nodes()) - 1);
    std::vector<int32_t> targets(40);
    for (int32_t& t : targets) t = pick(rng);
    targets.push_back(-1);  // not a node: never reported, M_inf
    const int32_t src = pick(rng);
    std::vector<uint32_t> full(targets.size()), part(targets.size());
    s.search(src, targets, full);
    const uint32_t settled_full = s.last_stats().settled;
    StopAfter stop(5);
    s.clear_search();  // from scratch: a resumed tree would settle nothing new
    s.search(src, targets, part, &stop);
    ASSERT_GE(stop.reported.size(), 5u) << "trial " << trial;
    EXPECT_LT(s.last_stats().settled, settled_full) << "trial " << trial << ": the search stopped early";
    const uint32_t last = s.settled_cost(stop.reported.back());
    for (size_t i = 0; i < targets.size(); ++i) {
      if (full[i] <= last) {
        EXPECT_EQ(part[i], full[i]) << "trial " << trial << ": a target up to the last cost level is exact";
      } else {
        EXPECT_EQ(part[i], kInfiniteCostMm) << "trial " << trial << ": a target beyond it is not reported";
      }
    }
    // The parents are those of the full search: the paths are the same.
    std::vector<std::optional<VoxelPath>> paths;
    for (int32_t node : stop.reported) paths.push_back(s.path(node));
    s.search(src, targets, full);
    for (size_t k = 0; k < paths.size(); ++k) {
      const std::optional<VoxelPath> b = s.path(stop.reported[k]);
      ASSERT_TRUE(paths[k] && b);
      EXPECT_EQ(paths[k]->voxels, b->voxels) << "trial " << trial;
    }
  }
}

/// Records every report of a stop rule and stops after the k-th.
class RecordingStop final : public SearchStop {
 public:
  explicit RecordingStop(size_t k) : k_(k) {}
  void settled(int32_t node, uint32_t cost_mm) override { reports.emplace_back(node, cost_mm); }
  [[nodiscard]] bool done() const override {
    ++asked;
    return reports.size() >= k_;
  }
  std::vector<std::pair<int32_t, uint32_t>> reports;
  mutable size_t asked = 0;

 private:
  size_t k_;
};

TEST(PathSearch, ResumedSearchesEqualSearchesFromScratch) {
  // Searches from one source with no graph change grow one tree; each must
  // give what a search from scratch gives: costs, the stop rule's reports
  // and the level-end questions it is asked, and the paths.
  std::mt19937 rng(11);
  std::vector<VoxelIndex> vox;
  std::uniform_int_distribution<int> hole(0, 9), dz(-1, 1);
  for (int x = 0; x < 50; ++x)
    for (int y = 0; y < 50; ++y)
      if (hole(rng) >= 2) vox.push_back({x, y, int(std::lround(4.0 * std::sin(x / 6.0))) + dz(rng)});
  PathSearch grown(PathSearchConfig{}, GridGeometry(0.05)), scratch(PathSearchConfig{}, GridGeometry(0.05));
  grown.rebuild(vox);
  scratch.rebuild(vox);
  std::uniform_int_distribution<int32_t> pick(0, int32_t(grown.num_nodes()) - 1);
  std::uniform_int_distribution<int> count(1, 30), kind(0, 3), k(1, 8);
  size_t resumed = 0, stopped = 0;
  for (int source_round = 0; source_round < 6; ++source_round) {
    const int32_t src = pick(rng);
    for (int call = 0; call < 12; ++call) {
      SCOPED_TRACE("round " + std::to_string(source_round) + " call " + std::to_string(call));
      std::vector<int32_t> targets(size_t(count(rng)));
      for (int32_t& t : targets) t = pick(rng);
      if (kind(rng) == 0) targets.push_back(targets.front());  // a duplicate target
      if (kind(rng) == 0) targets.push_back(-1);               // not a node
      const int how = kind(rng);                               // 0: all nodes, 1: stop rule, else plain
      if (how == 0) targets.clear();
      std::vector<uint32_t> a(targets.size()), b(targets.size());
      const size_t limit = size_t(k(rng));
      RecordingStop stop_a(limit), stop_b(limit);
      grown.search(src, targets, a, how == 1 ? &stop_a : nullptr);
      resumed += grown.last_stats().resumed ? 1 : 0;
      scratch.clear_search();
      scratch.search(src, targets, b, how == 1 ? &stop_b : nullptr);
      ASSERT_FALSE(scratch.last_stats().resumed);
      ASSERT_EQ(a, b);
      EXPECT_EQ(grown.last_stats().targets_found, scratch.last_stats().targets_found);
      EXPECT_EQ(stop_a.reports, stop_b.reports);
      EXPECT_EQ(stop_a.asked, stop_b.asked);
      if (how == 1 && std::count(b.begin(), b.end(), kInfiniteCostMm) > 0) ++stopped;
      for (size_t i = 0; i < targets.size(); ++i) {
        if (b[i] >= kInfiniteCostMm) continue;
        const std::optional<VoxelPath> pa = grown.path(targets[i]), pb = scratch.path(targets[i]);
        ASSERT_TRUE(pa && pb);
        EXPECT_EQ(pa->voxels, pb->voxels);
        EXPECT_EQ(pa->cost_mm, pb->cost_mm);
      }
    }
  }
  EXPECT_EQ(resumed, 6u * 11u) << "every call after the first of a source resumes its tree";
  EXPECT_GT(stopped, 3u) << "the stop rule cut some searches short";

  // A graph change ends the tree: the next search starts again.
  const int32_t src = pick(rng);
  std::vector<int32_t> targets{pick(rng)};
  std::vector<uint32_t> cost(1);
  grown.search(src, targets, cost);
  grown.search(src, targets, cost);
  EXPECT_TRUE(grown.last_stats().resumed);
  grown.set_safety_penalty(src, 0.5);
  grown.search(src, targets, cost);
  EXPECT_FALSE(grown.last_stats().resumed);
  // So does a search from another source, and the heap baseline.
  grown.search(targets[0] == src ? pick(rng) : targets[0], targets, cost);
  EXPECT_FALSE(grown.last_stats().resumed);
  grown.search_heap(src, targets, cost);
  grown.search(src, targets, cost);
  EXPECT_FALSE(grown.last_stats().resumed);
}

/// The graph and every search of `inc` (after updates) equal those of
/// `fresh` (rebuilt from the same set): nodes, edge lists in order (target
/// voxel, J_step), penalties, snapping, all-node costs and recovered paths.
void expect_same_as_rebuild(PathSearch& inc, PathSearch& fresh, std::mt19937& rng, const std::string& where) {
  SCOPED_TRACE(where);
  ASSERT_EQ(inc.num_nodes(), fresh.num_nodes());
  ASSERT_EQ(inc.num_edges(), fresh.num_edges());
  std::vector<int32_t> live;
  for (size_t n = 0; n < inc.node_id_bound(); ++n) {
    if (!inc.is_node(int32_t(n))) continue;
    const int32_t a = int32_t(n);
    live.push_back(a);
    const VoxelIndex& v = inc.voxel_of(a);
    ASSERT_EQ(inc.node_of(v), a);
    const int32_t b = fresh.node_of(v);
    ASSERT_GE(b, 0) << "a node the rebuild does not have";
    ASSERT_EQ(inc.penalty_mm(a), fresh.penalty_mm(b));
    ASSERT_EQ(inc.edge_end(a) - inc.edge_begin(a), fresh.edge_end(b) - fresh.edge_begin(b));
    for (uint32_t i = inc.edge_begin(a), j = fresh.edge_begin(b); i < inc.edge_end(a); ++i, ++j) {
      ASSERT_TRUE(inc.is_node(int32_t(inc.edge_target(i))));
      ASSERT_EQ(inc.voxel_of(int32_t(inc.edge_target(i))), fresh.voxel_of(int32_t(fresh.edge_target(j))));
      ASSERT_EQ(inc.edge_cost_mm(i), fresh.edge_cost_mm(j));
    }
  }
  ASSERT_EQ(live.size(), inc.num_nodes());
  if (live.empty()) return;
  std::uniform_int_distribution<size_t> pick(0, live.size() - 1);
  for (int q = 0; q < 20; ++q) {
    const VoxelIndex v = inc.voxel_of(live[pick(rng)]) + VoxelIndex(q % 5 - 2, q % 3 - 1, q % 7 - 3);
    const int32_t a = inc.snap(v), b = fresh.snap(v);
    ASSERT_EQ(a < 0, b < 0);
    if (a >= 0) {
      ASSERT_EQ(inc.voxel_of(a), fresh.voxel_of(b));
    }
  }
  for (int k = 0; k < 2; ++k) {
    const int32_t src = live[pick(rng)];
    const int32_t fsrc = fresh.node_of(inc.voxel_of(src));
    inc.search(src, {}, {});
    fresh.search(fsrc, {}, {});
    for (int32_t a : live) {
      ASSERT_EQ(inc.settled_cost(a), fresh.settled_cost(fresh.node_of(inc.voxel_of(a))));
    }
    for (int t = 0; t < 5; ++t) {
      const int32_t a = live[pick(rng)];
      const auto pa = inc.path(a);
      const auto pb = fresh.path(fresh.node_of(inc.voxel_of(a)));
      ASSERT_EQ(pa.has_value(), pb.has_value());
      if (pa) {
        EXPECT_EQ(pa->voxels, pb->voxels) << "the same path, not only the same cost";
        EXPECT_EQ(pa->cost_mm, pb->cost_mm);
      }
    }
    std::vector<uint32_t> heap_costs(live.size()), bucket_costs(live.size());
    inc.search(src, live, bucket_costs);
    inc.search_heap(src, live, heap_costs);
    ASSERT_EQ(bucket_costs, heap_costs);
  }
}

TEST(PathSearch, IncrementalUpdatesEqualAFreshRebuildAfterEveryStep) {
  std::mt19937 rng(11);
  // Universe: a random terrain with stacked levels and columns holding
  // several voxels within the climb (explicit sets allow it).
  std::vector<VoxelIndex> universe;
  std::uniform_int_distribution<int> dz(-1, 1), coin(0, 9);
  for (int x = 0; x < 36; ++x)
    for (int y = 0; y < 36; ++y) {
      const int h = int(std::lround(5.0 * std::sin(x / 4.0) + 5.0 * std::cos(y / 5.0))) + dz(rng);
      universe.push_back({x, y, h});
      if (coin(rng) < 2) universe.push_back({x, y, h + 20});
      if (coin(rng) == 0) universe.push_back({x, y, h + 2});
    }
  std::vector<char> in(universe.size(), 0);
  std::vector<VoxelIndex> initial;
  for (size_t i = 0; i < universe.size(); ++i)
    if (coin(rng) < 7) {
      in[i] = 1;
      initial.push_back(universe[i]);
    }
  const GridGeometry g(0.05);
  PathSearch inc(PathSearchConfig{}, g), fresh(PathSearchConfig{}, g);
  inc.rebuild(initial);
  std::uniform_int_distribution<size_t> any(0, universe.size() - 1);
  std::uniform_int_distribution<int> radius(1, 6);
  size_t total_changed = 0;
  for (int step = 0; step < 60; ++step) {
    std::vector<VoxelIndex> added, removed;
    const int mode = step % 3;
    if (mode == 0) {
      // A frame-like change: one blob disappears, another appears.
      const VoxelIndex c1 = universe[any(rng)], c2 = universe[any(rng)];
      const int r1 = radius(rng), r2 = radius(rng);
      for (size_t i = 0; i < universe.size(); ++i) {
        const VoxelIndex& v = universe[i];
        if (std::abs(v.x - c1.x) <= r1 && std::abs(v.y - c1.y) <= r1 && in[i] && coin(rng) < 8) removed.push_back(v);
        if (std::abs(v.x - c2.x) <= r2 && std::abs(v.y - c2.y) <= r2 && !in[i] && coin(rng) < 8) added.push_back(v);
      }
    } else {
      // Scattered toggles, with duplicates and no-ops (voxels already in the
      // requested state, voxels listed in both lists).
      for (int k = 0; k < 40; ++k) {
        const size_t i = any(rng);
        (in[i] ? removed : added).push_back(universe[i]);
        if (coin(rng) == 0) added.push_back(universe[any(rng)]);
        if (coin(rng) == 0) removed.push_back(universe[any(rng)]);
        if (coin(rng) == 0) removed.push_back(universe[i]);
      }
    }
    // Reference semantics: removals first, then additions.
    for (const VoxelIndex& v : removed)
      for (size_t i = 0; i < universe.size(); ++i)
        if (universe[i] == v) in[i] = 0;
    for (const VoxelIndex& v : added)
      for (size_t i = 0; i < universe.size(); ++i)
        if (universe[i] == v) in[i] = 1;
    std::vector<VoxelIndex> current;
    for (size_t i = 0; i < universe.size(); ++i)
      if (in[i]) current.push_back(universe[i]);
    const uint64_t before = inc.version();
    const bool changed = inc.update(added, removed);
    fresh.rebuild(current);
    total_changed += added.size() + removed.size();
    EXPECT_EQ(changed, inc.version() != before);
    for (const VoxelIndex& v : removed) {
      bool now_in = false;
      for (const VoxelIndex& a : added) now_in |= a == v;
      if (!now_in) {
        EXPECT_EQ(inc.node_of(v), -1);
      }
    }
    expect_same_as_rebuild(inc, fresh, rng, "step " + std::to_string(step));
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_GT(total_changed, 2000u);
  EXPECT_GT(inc.node_id_bound(), inc.num_nodes()) << "freed ids exist (ids are not dense after updates)";
  // A rebuild makes ids dense again.
  std::vector<VoxelIndex> current;
  for (size_t i = 0; i < universe.size(); ++i)
    if (in[i]) current.push_back(universe[i]);
  inc.rebuild(current);
  EXPECT_EQ(inc.node_id_bound(), inc.num_nodes());
  expect_same_as_rebuild(inc, fresh, rng, "after rebuild");
}

TEST(PathSearch, TraversableUpdatesOfTheRealPipelineEqualARebuild) {
  // The explorer's flow on a stair world: obstacles appear and vanish,
  // incremental inflation and M_trav produce TraversableUpdates, the graph is
  // patched with them (Phi of new nodes from the ESDF).
  const BoxWorld w = sim::straight_stair();
  Pipeline p(w, {w.start});
  const GridGeometry& g = p.map.geometry();
  PathSearch fresh(PathSearchConfig{}, g);
  std::mt19937 rng(5);
  std::vector<VoxelIndex> nodes;
  p.trav.for_each_traversable([&](const VoxelIndex& v) { nodes.push_back(v); });
  ASSERT_GT(nodes.size(), 1000u);
  std::uniform_int_distribution<size_t> pick(0, nodes.size() - 1);
  std::vector<std::vector<VoxelIndex>> posts;
  size_t changes = 0;
  for (int step = 0; step < 12; ++step) {
    const OccupancyUpdate* occ = nullptr;
    if (step % 3 == 2 && !posts.empty()) {
      occ = &p.map.mark_free(posts.front());  // an obstacle goes away
      posts.erase(posts.begin());
    } else {
      // A post 0.3-0.6 m above a random traversable voxel (inside the inflation band).
      const VoxelIndex base = nodes[pick(rng)];
      std::vector<VoxelIndex> post;
      for (int dx = 0; dx < 2; ++dx)
        for (int h = 6; h <= 12; ++h) post.push_back(base + VoxelIndex(dx, 0, h));
      occ = &p.map.mark_occupied(post);
      posts.push_back(post);
    }
    const InflationUpdate& inf = p.inflator.update(p.map, p.trav, *occ, p.trav.pending_candidates());
    const TraversableUpdate& tu = p.trav.apply_inflation(p.inflator, p.trav.pending_candidates(), inf);
    changes += tu.became_traversable.size() + tu.became_untraversable.size();
    p.search.update(p.trav, tu, &p.esdf);
    fresh.rebuild(p.trav, &p.esdf);
    expect_same_as_rebuild(p.search, fresh, rng, "step " + std::to_string(step));
    if (::testing::Test::HasFatalFailure()) return;
  }
  EXPECT_GT(changes, 100u) << "the posts really changed M_trav";
}

TEST(PathSearch, ChangesAreLoggedAndUpdatesRebuild) {
  std::vector<VoxelIndex> vox;
  for (int x = 0; x < 10; ++x) vox.push_back({x, 0, 0});
  PathSearch s(PathSearchConfig{}, GridGeometry(0.05));
  s.rebuild(vox);
  const uint64_t v1 = s.version();
  EXPECT_TRUE(s.changed_since(v1)->empty());
  s.rebuild(vox);
  EXPECT_EQ(s.version(), v1) << "an identical rebuild changes nothing";
  vox.push_back({10, 0, 1});
  s.rebuild(vox);
  const auto box = s.changed_since(v1);
  ASSERT_TRUE(box.has_value());
  // The added node, grown by (1, 1, climb = 4): both ends of every edge it changed.
  EXPECT_EQ(box->min, VoxelIndex(9, -1, -3));
  EXPECT_EQ(box->max, VoxelIndex(11, 1, 5));
  // update(): a change set whose voxels already have the right status is a no-op.
  {
    VoxelMap map;
    TraversabilityLayer trav(TraversabilityConfig{}, map.geometry());
    TraversableUpdate none;
    none.became_untraversable.push_back({50, 50, 50});
    const uint64_t before = s.version();
    EXPECT_FALSE(s.update(trav, none));
    EXPECT_EQ(s.version(), before);
  }
  s.set_safety_penalty(s.node_of({3, 0, 0}), 1.0);
  EXPECT_EQ(s.changed_since(v1)->min, VoxelIndex(3, -1, -3)) << "a re-costed node is not grown";
  EXPECT_EQ(s.changed_since(s.version() - 1)->min, VoxelIndex(3, 0, 0));
  EXPECT_EQ(s.changed_since(s.version() - 1)->max, VoxelIndex(3, 0, 0));
  EXPECT_EQ(s.penalty_mm(s.node_of({3, 0, 0})), 50u);
}

}  // namespace
}  // namespace travexplorer
