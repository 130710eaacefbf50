// TourPlanner (Sec. V-A): the lexicographic activation of Eq. A, the frontier
// preference 0 <= lambda_g < lambda_s, and cached J_geo rows that always equal
// a fresh search after random candidate and map changes; a replan with an
// unchanged pool searches no rows and allocates nothing.
#include "travexplorer/planning/tour_planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <iterator>
#include <memory>
#include <new>
#include <random>
#include <vector>

// Counts heap allocations of this test binary (the steady-state test below).
namespace {
std::atomic<size_t> g_allocations{0};
}  // namespace
#if !defined(__SANITIZE_ADDRESS__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
#endif

namespace travexplorer {
namespace {

/// A flat floor patch [0, nx) x [0, ny) at z = 0 minus `holes`.
std::vector<VoxelIndex> floor_patch(int nx, int ny, const std::vector<IndexBox>& holes = {}) {
  std::vector<VoxelIndex> out;
  for (int x = 0; x < nx; ++x)
    for (int y = 0; y < ny; ++y) {
      bool hole = false;
      for (const IndexBox& h : holes) hole |= h.contains({x, y, 0});
      if (!hole) out.push_back({x, y, 0});
    }
  return out;
}

Candidate cand(uint64_t id, CandidateKind k, VoxelIndex g, double u = 0.5) { return {id, k, g, u}; }

TEST(TourPlanner, DefaultConfigIsValidAndLambdasAreChecked) {
  EXPECT_FALSE(TourPlannerConfig{}.validate().has_value());
  TourPlannerConfig c;
  c.lambda_s_m = c.lambda_g_m;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "TourPlanner.lambda_s_m");
  c = {};
  c.lambda_g_m = -1.0;
  EXPECT_EQ(c.validate()->field, "TourPlanner.lambda_g_m");
  EXPECT_THROW(TourPlanner{c}, ConfigError);
}

TEST(TourPlanner, ActivationIsLexicographic) {
  using K = CandidateKind;
  std::vector<size_t> a;
  const std::vector<Candidate> all = {cand(1, K::GeometricFrontier, {}), cand(2, K::StairLandmark, {}),
                                      cand(3, K::TargetObject, {}), cand(4, K::SemanticFrontier, {}),
                                      cand(5, K::TargetObject, {})};
  EXPECT_EQ(TourPlanner::activate(all, a), ActiveSet::TargetObjects);
  EXPECT_EQ(a, (std::vector<size_t>{2, 4}));
  const std::vector<Candidate> no_target = {cand(1, K::StairLandmark, {}), cand(2, K::SemanticFrontier, {}),
                                            cand(3, K::GeometricFrontier, {})};
  EXPECT_EQ(TourPlanner::activate(no_target, a), ActiveSet::Frontiers);
  EXPECT_EQ(a, (std::vector<size_t>{1, 2})) << "F = F_g u F_s, no stairs";
  const std::vector<Candidate> stairs = {cand(1, K::StairLandmark, {}), cand(2, K::StairLandmark, {})};
  EXPECT_EQ(TourPlanner::activate(stairs, a), ActiveSet::StairLandmarks);
  EXPECT_EQ(a, (std::vector<size_t>{0, 1}));
  EXPECT_EQ(TourPlanner::activate({}, a), ActiveSet::None);
  EXPECT_TRUE(a.empty());
}

TEST(TourPlanner, PlanVisitsOnlyTheActiveSetAndReturnsThePath) {
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(60, 60));
  TourPlanner planner;
  using K = CandidateKind;
  // A far target object beats a near frontier; stairs are ignored.
  const std::vector<Candidate> pool = {cand(10, K::GeometricFrontier, {5, 0, 0}),
                                       cand(11, K::TargetObject, {50, 50, 0}), cand(12, K::StairLandmark, {2, 2, 0}),
                                       cand(13, K::TargetObject, {30, 30, 0})};
  const TourPlan& p = planner.plan(search, {0, 0, 0}, pool);
  EXPECT_EQ(p.active, ActiveSet::TargetObjects);
  ASSERT_EQ(p.order.size(), 2u);
  EXPECT_EQ(p.order[0], 3u) << "the nearer target first";
  EXPECT_EQ(p.order[1], 1u);
  ASSERT_TRUE(p.next.has_value());
  EXPECT_EQ(*p.next, 3u);
  ASSERT_TRUE(p.path.has_value());
  EXPECT_EQ(p.path->voxels.front(), VoxelIndex(0, 0, 0));
  EXPECT_EQ(p.path->voxels.back(), VoxelIndex(30, 30, 0));
  EXPECT_EQ(p.robot_cost_mm[0], 30u * 71u);
  // Without targets, frontiers; without frontiers, stairs.
  const std::vector<Candidate> frontiers = {pool[0], pool[2]};
  EXPECT_EQ(planner.plan(search, {0, 0, 0}, frontiers).order, (std::vector<size_t>{0}));
  const std::vector<Candidate> stairs = {pool[2]};
  const TourPlan& s = planner.plan(search, {0, 0, 0}, stairs);
  EXPECT_EQ(s.active, ActiveSet::StairLandmarks);
  EXPECT_EQ(s.next, std::optional<size_t>(0));
}

TEST(TourPlanner, FrontierCostsFollowTheKindAndTheValue) {
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(201, 3));
  TourPlanner planner;  // lambda_g = 0, lambda_s = 2 m, lambda_value = 1 m
  using K = CandidateKind;
  const VoxelIndex robot{100, 1, 0};
  // Semantic 1 m behind, geometric 2 m ahead. In a complete open tour every
  // node is entered once, so sum J_front is a constant of the tour (see
  // docs/planning.md): the order follows geometry and the cost carries
  // lambda_s + lambda_value (1 - u_s) + lambda_g + lambda_value (1 - u_g).
  const std::vector<Candidate> pool = {cand(1, K::SemanticFrontier, {80, 1, 0}, 0.5),
                                       cand(2, K::GeometricFrontier, {140, 1, 0}, 0.5)};
  const TourPlan& p = planner.plan(search, robot, pool);
  EXPECT_EQ(p.order, (std::vector<size_t>{0, 1}));
  EXPECT_EQ(p.tour_cost_mm, 1000 + 3000 + (2000 + 500) + (0 + 500));
  EXPECT_EQ(p.robot_cost_mm, (std::vector<uint32_t>{1000, 2000}));  // J_geo(x_r, .)
  // J_front ranks: lambda_g < lambda_s for equal utility; higher value, lower cost.
  EXPECT_LT(planner.front_cost_mm(cand(3, K::GeometricFrontier, {}, 0.3)),
            planner.front_cost_mm(cand(3, K::SemanticFrontier, {}, 0.3)));
  EXPECT_EQ(planner.front_cost_mm(cand(3, K::SemanticFrontier, {}, 1.0)), 2000);
  EXPECT_EQ(planner.front_cost_mm(cand(3, K::GeometricFrontier, {}, 0.25)), 750);
  EXPECT_EQ(planner.front_cost_mm(cand(3, K::TargetObject, {}, 0.0)), 0);
  EXPECT_EQ(planner.front_cost_mm(cand(3, K::StairLandmark, {}, 0.0)), 0);
}

TEST(TourPlanner, FrontCostOnEveryArcLeavesTheOrderToGeometry) {
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(201, 3));
  using K = CandidateKind;
  const VoxelIndex robot{100, 1, 0};
  // Geometric 1 m behind with low value, geometric 2 m ahead with high value.
  const std::vector<Candidate> pool = {cand(1, K::GeometricFrontier, {80, 1, 0}, 0.0),
                                       cand(2, K::GeometricFrontier, {140, 1, 0}, 1.0)};
  TourPlanner planner;
  // The paper's matrix: J_front(v_j) is on every arc into v_j, so in a
  // complete open tour it is a constant of the tour and geometry decides.
  const TourPlan& p = planner.plan(search, robot, pool);
  EXPECT_EQ(p.next, std::optional<size_t>(0));
  EXPECT_EQ(p.order, (std::vector<size_t>{0, 1}));
  EXPECT_EQ(p.tour_cost_mm, (1000 + 1000) + (3000 + 0));
}

TEST(TourPlanner, UnreachableCandidatesGetMInfAndAreNotTheNextGoal) {
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(40, 10, {IndexBox{{20, 0, 0}, {24, 9, 0}}}));  // a wall of holes
  TourPlanner planner;
  using K = CandidateKind;
  const std::vector<Candidate> pool = {cand(1, K::GeometricFrontier, {30, 5, 0}),
                                       cand(2, K::GeometricFrontier, {15, 5, 0})};
  const TourPlan& p = planner.plan(search, {0, 5, 0}, pool);
  EXPECT_EQ(p.next, std::optional<size_t>(1));
  EXPECT_EQ(planner.cached_cost(2, 1), std::optional<uint32_t>(kInfiniteCostMm));
  EXPECT_EQ(p.order.back(), 0u);
  const std::vector<Candidate> only_far = {pool[0]};
  EXPECT_FALSE(planner.plan(search, {0, 5, 0}, only_far).next.has_value());
}

TEST(TourPlanner, CachedRowsEqualFreshSearchesAfterRandomChanges) {
  std::mt19937 rng(3);
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  PathSearch fresh(PathSearchConfig{}, GridGeometry(0.05));
  std::vector<IndexBox> holes;
  // Safety penalties by a fixed rule of the voxel, so J_geo is asymmetric
  // (the column-by-symmetry fill must add pen(j) - pen(i)).
  auto phi = [](const VoxelIndex& v) {
    return (v.x * 7 + v.y * 3) % 5 == 0 ? 0.6 : ((v.x + v.y) % 7 == 0 ? 1.0 : 0.0);
  };
  std::vector<VoxelIndex> current;
  // `search` is patched incrementally (as in the explorer), `fresh` rebuilt.
  auto rebuild = [&] {
    auto vox = floor_patch(80, 80, holes);
    std::sort(vox.begin(), vox.end());
    std::vector<VoxelIndex> added, removed;
    std::set_difference(vox.begin(), vox.end(), current.begin(), current.end(), std::back_inserter(added));
    std::set_difference(current.begin(), current.end(), vox.begin(), vox.end(), std::back_inserter(removed));
    if (current.empty()) {
      search.rebuild(vox);
      added = vox;
    } else {
      search.update(added, removed);
    }
    for (const VoxelIndex& v : added) search.set_safety_penalty(search.node_of(v), phi(v));
    fresh.rebuild(vox);
    for (const VoxelIndex& v : vox) fresh.set_safety_penalty(fresh.node_of(v), phi(v));
    current = vox;
  };
  rebuild();
  TourPlanner planner, reference;
  std::uniform_int_distribution<int> coord(0, 79), coin(0, 9), kind(0, 3);
  std::vector<Candidate> pool;
  uint64_t next_id = 1;
  for (int i = 0; i < 8; ++i)
    pool.push_back(cand(next_id++, CandidateKind::GeometricFrontier, {coord(rng), coord(rng), 0}));
  size_t reused = 0;
  for (int step = 0; step < 60; ++step) {
    // Random candidate changes: move, replace, add, remove.
    for (Candidate& c : pool)
      if (coin(rng) == 0) c.goal = {coord(rng), coord(rng), 0};
    if (coin(rng) < 2 && pool.size() < 11)
      pool.push_back(cand(next_id++, CandidateKind(2 + kind(rng) % 2), {coord(rng), coord(rng), 0}));
    if (coin(rng) < 2 && pool.size() > 3) pool.erase(pool.begin() + coin(rng) % pool.size());
    // Random map changes: add or remove a hole (walls that cut the floor too).
    if (coin(rng) < 3) {
      if (!holes.empty() && coin(rng) < 4) {
        holes.erase(holes.begin() + coin(rng) % holes.size());
      } else {
        const int x = coord(rng), y = coord(rng);
        holes.push_back(coin(rng) < 5 ? IndexBox{{x, 0, 0}, {x + 1, 79, 0}} : IndexBox{{x, y, 0}, {x + 6, y + 6, 0}});
      }
      rebuild();
    }
    const VoxelIndex robot{coord(rng), coord(rng), 0};
    const TourPlan plan = planner.plan(search, robot, pool);
    reused += plan.rows_reused;
    // Every cached pair equals a fresh single-pair search on the same map.
    for (const Candidate& a : pool)
      for (const Candidate& b : pool) {
        if (a.id == b.id) continue;
        const auto cached = planner.cached_cost(a.id, b.id);
        const int32_t sa = fresh.snap(a.goal), sb = fresh.snap(b.goal);
        if (sa < 0 || sb < 0) continue;
        ASSERT_TRUE(cached.has_value()) << "step " << step;
        const auto p = fresh.find_path(sa, sb);
        EXPECT_EQ(*cached, p ? p->cost_mm : kInfiniteCostMm) << "step " << step << " " << a.id << "->" << b.id;
      }
    // And the plan equals a planner without a cache (exact ATSP at n <= 12).
    reference.clear_cache();
    const TourPlan ref = reference.plan(fresh, robot, pool);
    EXPECT_EQ(plan.tour_cost_mm, ref.tour_cost_mm) << "step " << step;
  }
  EXPECT_GT(reused, 50u) << "unchanged rows are served from the cache";
}

TEST(TourPlanner, UnchangedPoolComputesNoRows) {
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(120, 60));
  TourPlanner planner;
  using K = CandidateKind;
  std::vector<Candidate> pool;
  for (uint64_t k = 0; k < 7; ++k)
    pool.push_back(cand(100 + k, K::GeometricFrontier, {int(5 + 7 * k), int(5 + 6 * k), 0}));
  pool.push_back(cand(200, K::StairLandmark, {50, 50, 0}));  // inactive: no row
  const TourPlan first = planner.plan(search, {0, 0, 0}, pool);
  // Six searches: the last row is complete from the six columns (symmetry).
  EXPECT_EQ(first.rows_computed, 6u);
  EXPECT_EQ(first.rows_reused, 1u);
  // Same pool, same graph, the robot moved: only the robot row is searched.
  const TourPlan again = planner.plan(search, {3, 2, 0}, pool);
  EXPECT_EQ(again.rows_computed, 0u);
  EXPECT_EQ(again.rows_reused, 7u);
  // The pool in another order: the rows follow the ids, not the positions.
  std::vector<Candidate> shuffled(pool.rbegin(), pool.rend());
  const TourPlan reordered = planner.plan(search, {3, 2, 0}, shuffled);
  EXPECT_EQ(reordered.rows_computed, 0u);
  EXPECT_EQ(reordered.tour_cost_mm, again.tour_cost_mm);
  // One candidate moves, one is added, one leaves: one search per changed
  // candidate (its row; its column follows by symmetry), none for the rest.
  pool[2].goal = {60, 30, 0};
  EXPECT_EQ(planner.plan(search, {3, 2, 0}, pool).rows_computed, 1u);
  pool.push_back(cand(300, K::SemanticFrontier, {90, 10, 0}));
  const TourPlan added = planner.plan(search, {3, 2, 0}, pool);
  EXPECT_EQ(added.rows_computed, 1u);
  EXPECT_EQ(added.rows_reused, 7u);
  pool.erase(pool.begin() + 4);
  EXPECT_EQ(planner.plan(search, {3, 2, 0}, pool).rows_computed, 0u);
  const TourPlan settled = planner.plan(search, {3, 2, 0}, pool);
  EXPECT_EQ(settled.rows_computed, 0u);
  EXPECT_EQ(settled.rows_reused, 7u);
  // A map change far from every candidate pair (a new patch 2 m beyond the
  // floor, unconnected) keeps every row; one between them recomputes some.
  std::vector<VoxelIndex> far;
  for (int x = 0; x < 5; ++x) far.push_back({x, 110, 0});
  ASSERT_TRUE(search.update(far, {}));
  const TourPlan after_far = planner.plan(search, {3, 2, 0}, pool);
  EXPECT_EQ(after_far.rows_computed, 0u);
  EXPECT_EQ(after_far.tour_cost_mm, settled.tour_cost_mm);
  std::vector<VoxelIndex> wall;
  for (int y = 0; y < 60; ++y)
    if (y < 20 || y > 22) wall.push_back({30, y, 0});
  ASSERT_TRUE(search.update({}, wall));
  const TourPlan after_wall = planner.plan(search, {3, 2, 0}, pool);
  EXPECT_GT(after_wall.rows_computed, 0u) << "rows whose pairs cross the cut are searched again";
  // And every cached pair equals a fresh search on the patched graph.
  for (const Candidate& a : pool)
    for (const Candidate& b : pool) {
      if (a.id == b.id || a.kind == K::StairLandmark || b.kind == K::StairLandmark) continue;
      const auto cached = planner.cached_cost(a.id, b.id);
      ASSERT_TRUE(cached.has_value());
      const auto p = search.find_path(search.snap(a.goal), search.snap(b.goal));
      EXPECT_EQ(*cached, p ? p->cost_mm : kInfiniteCostMm) << a.id << "->" << b.id;
    }
}

TEST(TourPlanner, SteadyStateReplanAllocatesNothing) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "AddressSanitizer owns operator new";
#else
  {
    const size_t c0 = g_allocations.load();
    auto probe = std::make_unique<int>(1);
    if (g_allocations.load() == c0) GTEST_SKIP() << "operator new is not this binary's (valgrind?)";
  }
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(80, 80));
  TourPlanner planner;
  using K = CandidateKind;
  // One target object (A = O_tar, n = 1: no ATSP solve, whose work buffers
  // are the solver's) and 40 inactive frontiers whose ids still take slots.
  std::vector<Candidate> pool = {cand(1, K::TargetObject, {70, 70, 0})};
  for (uint64_t k = 0; k < 40; ++k) pool.push_back(cand(10 + k, K::GeometricFrontier, {int(k), int(2 * k % 80), 0}));
  planner.plan(search, {0, 0, 0}, pool);
  planner.plan(search, {1, 0, 0}, pool);
  const size_t before = g_allocations.load();
  const TourPlan& p = planner.plan(search, {2, 1, 0}, pool);
  const size_t allocations = g_allocations.load() - before;
  EXPECT_EQ(allocations, 0u);
  ASSERT_TRUE(p.path.has_value());
  EXPECT_EQ(p.path->voxels.front(), VoxelIndex(2, 1, 0));
  EXPECT_EQ(p.path->voxels.back(), VoxelIndex(70, 70, 0));
  EXPECT_EQ(p.next, std::optional<size_t>(0));
#endif
}

}  // namespace
}  // namespace travexplorer
