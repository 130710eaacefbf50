// TourPlanner (Sec. V-A): the lexicographic activation of Eq. A, the frontier
// preference 0 <= lambda_g < lambda_s, and cached J_geo rows that always equal
// a fresh search after random candidate and map changes.
#include "travexplorer/planning/tour_planner.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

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
  const std::vector<Candidate> pool = {cand(10, K::GeometricFrontier, {5, 0, 0}), cand(11, K::TargetObject, {50, 50, 0}),
                                       cand(12, K::StairLandmark, {2, 2, 0}), cand(13, K::TargetObject, {30, 30, 0})};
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

TEST(TourPlanner, UnreachableCandidatesGetMInfAndAreNotTheNextGoal) {
  PathSearch search(PathSearchConfig{}, GridGeometry(0.05));
  search.rebuild(floor_patch(40, 10, {IndexBox{{20, 0, 0}, {24, 9, 0}}}));  // a wall of holes
  TourPlanner planner;
  using K = CandidateKind;
  const std::vector<Candidate> pool = {cand(1, K::GeometricFrontier, {30, 5, 0}), cand(2, K::GeometricFrontier, {15, 5, 0})};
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
  auto rebuild = [&] {
    const auto vox = floor_patch(80, 80, holes);
    search.rebuild(vox);
    fresh.rebuild(vox);
  };
  rebuild();
  TourPlanner planner, reference;
  std::uniform_int_distribution<int> coord(0, 79), coin(0, 9), kind(0, 3);
  std::vector<Candidate> pool;
  uint64_t next_id = 1;
  for (int i = 0; i < 8; ++i) pool.push_back(cand(next_id++, CandidateKind::GeometricFrontier, {coord(rng), coord(rng), 0}));
  size_t reused = 0;
  for (int step = 0; step < 60; ++step) {
    // Random candidate changes: move, replace, add, remove.
    for (Candidate& c : pool)
      if (coin(rng) == 0) c.goal = {coord(rng), coord(rng), 0};
    if (coin(rng) < 2 && pool.size() < 11) pool.push_back(cand(next_id++, CandidateKind(2 + kind(rng) % 2), {coord(rng), coord(rng), 0}));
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

}  // namespace
}  // namespace travexplorer
