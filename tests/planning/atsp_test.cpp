// AtspSolver and Held-Karp against ground truth: brute force, the exact DP on
// random instances, and the proven optima of the bundled TSPLIB files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "travexplorer/planning/atsp.hpp"
#include "travexplorer/planning/tsplib.hpp"
#include "support/tsplib_data.hpp"

namespace travexplorer {
namespace {

/// Deterministic instance generator (std::mt19937_64 with a fixed seed).
enum class Kind { kSymmetric, kAsymmetric, kOpen };

CostMatrix random_instance(int n, Kind kind, uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::uniform_int_distribution<int64_t> cost(1, 1000);
  std::uniform_real_distribution<double> coord(0.0, 100.0);
  CostMatrix m(n, 0);
  if (kind == Kind::kSymmetric) {
    std::vector<double> x(static_cast<size_t>(n)), y(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) x[size_t(i)] = coord(gen), y[size_t(i)] = coord(gen);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (i != j) m(i, j) = std::llround(10.0 * std::hypot(x[size_t(i)] - x[size_t(j)], y[size_t(i)] - y[size_t(j)]));
    return m;
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (i != j) m(i, j) = cost(gen);
  if (kind == Kind::kOpen) {
    std::vector<int64_t> robot_row(static_cast<size_t>(n - 1));
    CostMatrix cand(n - 1, 0);
    for (int i = 0; i < n - 1; ++i) {
      robot_row[size_t(i)] = m(0, i + 1);
      for (int j = 0; j < n - 1; ++j) cand(i, j) = m(i + 1, j + 1);
    }
    return make_open_tour_matrix(robot_row, cand);
  }
  return m;
}

int64_t brute_force(const CostMatrix& m) {
  const int n = m.size();
  std::vector<int> perm(static_cast<size_t>(n));
  std::iota(perm.begin(), perm.end(), 0);
  int64_t best = std::numeric_limits<int64_t>::max();
  do {
    best = std::min(best, tour_length(m, perm));
  } while (std::next_permutation(perm.begin() + 1, perm.end()));
  return best;
}

bool is_permutation_of_n(const std::vector<int>& tour, int n) {
  if (int(tour.size()) != n) return false;
  std::vector<char> seen(size_t(n), 0);
  for (int v : tour) {
    if (v < 0 || v >= n || seen[size_t(v)]) return false;
    seen[size_t(v)] = 1;
  }
  return true;
}

TEST(AtspConfig, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(AtspConfig{}.validate().has_value());
  AtspConfig bad;
  bad.candidates = 1;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "AtspSolver.candidates");
  bad = AtspConfig{};
  bad.time_limit_s = 0.0;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "AtspSolver.time_limit_s");
  EXPECT_THROW(AtspSolver{bad}, ConfigError);
}

TEST(HeldKarp, MatchesBruteForceOnTinyInstances) {
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 1 + trial % 8;
    const Kind kind = Kind(trial % 3);
    const CostMatrix m = random_instance(std::max(n, 2), kind, 1000 + trial);
    const AtspResult r = held_karp(m);
    ASSERT_TRUE(is_permutation_of_n(r.tour, m.size()));
    EXPECT_EQ(r.tour.front(), 0);
    EXPECT_EQ(r.length, tour_length(m, r.tour));
    EXPECT_EQ(r.length, brute_force(m)) << "n=" << m.size() << " trial " << trial;
    EXPECT_TRUE(r.exact && r.proven_optimal);
  }
}

TEST(AtspSolver, HeuristicMatchesHeldKarpOnRandomInstances) {
  AtspConfig config;
  config.exact_max_n = 0;  // force the LK path
  config.time_limit_s = 5.0;
  AtspSolver solver(config);
  int checked = 0;
  for (int trial = 0; trial < 240; ++trial) {
    const int n = 3 + trial % 10;  // 3..12
    const Kind kind = Kind((trial / 10) % 3);
    const CostMatrix m = random_instance(n, kind, 5000 + trial);
    const AtspResult exact = held_karp(m);
    const AtspResult r = solver.solve(m);
    ASSERT_TRUE(is_permutation_of_n(r.tour, n));
    EXPECT_FALSE(r.exact && n > 3);
    EXPECT_EQ(r.length, tour_length(m, r.tour));
    EXPECT_EQ(r.length, exact.length) << "n=" << n << " kind " << int(kind) << " trial " << trial;
    ASSERT_TRUE(r.lower_bound.has_value());
    EXPECT_LE(*r.lower_bound, exact.length);  // a valid bound
    ++checked;
  }
  EXPECT_EQ(checked, 240);
}

TEST(AtspSolver, ExactFastPathForTinyInstances) {
  AtspSolver solver;  // exact_max_n = 12
  const CostMatrix m = random_instance(12, Kind::kAsymmetric, 77);
  const AtspResult r = solver.solve(m);
  EXPECT_TRUE(r.exact);
  EXPECT_TRUE(r.proven_optimal);
  EXPECT_EQ(r.length, held_karp(m).length);
  EXPECT_EQ(*r.lower_bound, r.length);
}

TEST(AtspSolver, TrivialSizes) {
  AtspSolver solver;
  CostMatrix one(1, 5);
  EXPECT_EQ(solver.solve(one).tour, std::vector<int>{0});
  EXPECT_EQ(solver.solve(one).length, 0);
  CostMatrix two(2, 0);
  two(0, 1) = 3;
  two(1, 0) = 4;
  const AtspResult r = solver.solve(two);
  EXPECT_EQ(r.length, 7);
  EXPECT_EQ(r.tour, (std::vector<int>{0, 1}));
}

TEST(AtspSolver, NegativeCostsAndIgnoredDiagonal) {
  AtspConfig config;
  config.exact_max_n = 0;
  AtspSolver solver(config);
  for (int trial = 0; trial < 20; ++trial) {
    CostMatrix m = random_instance(9, Kind::kAsymmetric, 9000 + trial);
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j) m(i, j) = i == j ? int64_t(1) << 50 : m(i, j) - 500;
    const AtspResult r = solver.solve(m);
    EXPECT_EQ(r.length, held_karp(m).length) << "trial " << trial;
  }
}

TEST(AtspSolver, RejectsCostsOutsideTheGainHeadroom) {
  CostMatrix m = random_instance(20, Kind::kAsymmetric, 3);
  m(3, 4) = int64_t(1) << 45;
  AtspSolver solver;
  EXPECT_THROW((void)solver.solve(m), InputError);
}

TEST(AtspSolver, DeterministicForASeed) {
  AtspConfig config;
  config.time_limit_s = 30.0;  // never the binding limit
  config.max_trials = 200;
  config.seed = 42;
  const CostMatrix m = random_instance(60, Kind::kAsymmetric, 11);
  AtspSolver a(config), b(config);
  const AtspResult ra = a.solve(m);
  const AtspResult rb = b.solve(m);
  const AtspResult ra2 = a.solve(m);  // reused workspace
  EXPECT_EQ(ra.tour, rb.tour);
  EXPECT_EQ(ra.tour, ra2.tour);
  EXPECT_EQ(ra.trials, rb.trials);
  EXPECT_EQ(*ra.lower_bound, *rb.lower_bound);
  EXPECT_EQ(ra.length, tour_length(m, ra.tour));
}

TEST(AtspSolver, NoWallClockGivesTheToursOfANeverBindingLimit) {
  // +inf: the iteration limits alone bound the solve (the explorer's
  // deterministic mode); the tours equal those of a limit that never binds.
  AtspConfig timed;
  timed.time_limit_s = 30.0;
  timed.max_trials = 200;
  timed.runs = 2;
  AtspConfig unbounded = timed;
  unbounded.time_limit_s = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(unbounded.validate().has_value());
  unbounded.time_limit_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(unbounded.validate().has_value()) << "NaN is not a budget";
  unbounded.time_limit_s = std::numeric_limits<double>::infinity();
  for (uint64_t seed : {3u, 11u}) {
    const CostMatrix m = random_instance(60, Kind::kAsymmetric, seed);
    const AtspResult a = AtspSolver(timed).solve(m);
    const AtspResult b = AtspSolver(unbounded).solve(m);
    EXPECT_EQ(a.tour, b.tour) << seed;
    EXPECT_EQ(a.trials, b.trials) << seed;
    EXPECT_EQ(a.length, b.length) << seed;
  }
}

TEST(AtspSolver, LargerInstancesGiveValidToursAboveTheBound) {
  AtspConfig config;
  config.time_limit_s = 2.0;
  config.max_trials = 100;
  AtspSolver solver(config);
  for (int n : {13, 40, 150}) {
    for (Kind kind : {Kind::kSymmetric, Kind::kAsymmetric, Kind::kOpen}) {
      const CostMatrix m = random_instance(n, kind, 100 + n);
      const AtspResult r = solver.solve(m);
      ASSERT_TRUE(is_permutation_of_n(r.tour, n));
      EXPECT_EQ(r.tour.front(), 0);
      EXPECT_EQ(r.length, tour_length(m, r.tour));
      ASSERT_TRUE(r.lower_bound.has_value());
      EXPECT_LE(*r.lower_bound, r.length);
      EXPECT_GT(*r.lower_bound, 0);
    }
  }
}

TEST(AtspOpenTour, MatrixLayoutAndVisitingOrder) {
  CostMatrix cand(3, 0);
  int64_t v = 1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (i != j) cand(i, j) = 10 * v++;
  const std::vector<int64_t> robot_row{5, 6, 7};
  const CostMatrix m = make_open_tour_matrix(robot_row, cand);
  ASSERT_EQ(m.size(), 4);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(m(0, k + 1), robot_row[size_t(k)]);  // c_{r,A}
    EXPECT_EQ(m(k + 1, 0), 0);                     // c_{A,r} = 0
    for (int j = 0; j < 3; ++j)
      if (j != k) {
        EXPECT_EQ(m(k + 1, j + 1), cand(k, j));
      }
  }
  EXPECT_EQ(rotate_to_start(std::vector<int>{2, 3, 0, 1}, 0), (std::vector<int>{0, 1, 2, 3}));
}

TEST(AtspOpenTour, ClosedLengthEqualsOpenPathFromTheRobot) {
  // Points on a line; the robot at the left end: the optimal open path visits
  // them left to right, although the closed tour would prefer another order.
  const int m_count = 20;
  CostMatrix cand(m_count, 0);
  std::vector<int64_t> robot_row(static_cast<size_t>(m_count));
  std::vector<int> xs(static_cast<size_t>(m_count));
  std::mt19937_64 gen(5);
  for (int k = 0; k < m_count; ++k) xs[size_t(k)] = 10 * (k + 1);
  std::shuffle(xs.begin(), xs.end(), gen);
  for (int i = 0; i < m_count; ++i) {
    robot_row[size_t(i)] = xs[size_t(i)];
    for (int j = 0; j < m_count; ++j) cand(i, j) = std::abs(xs[size_t(i)] - xs[size_t(j)]);
  }
  const CostMatrix m = make_open_tour_matrix(robot_row, cand);
  AtspSolver solver;
  const AtspResult r = solver.solve(m);
  const std::vector<int> order = rotate_to_start(r.tour, 0);
  EXPECT_EQ(r.length, path_length(m, order));
  EXPECT_EQ(r.length, 10 * m_count);  // straight sweep to the far end
  for (size_t k = 2; k < order.size(); ++k) EXPECT_LT(xs[size_t(order[k - 1] - 1)], xs[size_t(order[k] - 1)]);
}

TEST(CostMatrix, FromRealRoundsAndSaturates) {
  const std::vector<double> costs{0.0, 1.2344, std::numeric_limits<double>::infinity(), 3.0};
  const CostMatrix m = CostMatrix::from_real(costs, 2, 1000.0, 1 << 20);
  EXPECT_EQ(m(0, 1), 1234);
  EXPECT_EQ(m(1, 0), 1 << 20);
  EXPECT_EQ(m(1, 1), 3000);
}

/// Closed tour with the cyclic positions i..i+len-1 reversed.
std::vector<int> with_reversal(const std::vector<int>& t, int i, int len) {
  std::vector<int> out = t;
  const int n = int(t.size());
  for (int a = 0, b = len - 1; a < b; ++a, --b) std::swap(out[size_t((i + a) % n)], out[size_t((i + b) % n)]);
  return out;
}

TEST(AtspOrderSearch, ReachesALocalOptimumOfTheReversalMoves) {
  // With every arc a candidate, the result must admit no improving 2-opt
  // (path reversal) and no improving reversed Or-opt move, checked by
  // rebuilding every neighbour and measuring it: wrong asymmetric deltas
  // would stop the search early or accept a worse tour.
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 5 + trial % 26;
    const Kind kind = Kind(trial % 3);
    const CostMatrix m = random_instance(n, kind, 7000 + trial);
    std::vector<int> order(static_cast<size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937_64(trial));
    const int64_t before = tour_length(m, order);
    const int64_t after = internal::atsp_order_search(m, order);
    ASSERT_TRUE(is_permutation_of_n(order, n));
    ASSERT_EQ(after, tour_length(m, order)) << "trial " << trial;
    EXPECT_LE(after, before);
    for (int i = 0; i < n; ++i)
      for (int len = 2; len < n; ++len)
        ASSERT_GE(tour_length(m, with_reversal(order, i, len)), after)
            << "improving reversal at " << i << " len " << len << ", trial " << trial;
    for (int ps = 0; ps < n; ++ps)
      for (int len = 2; len <= 3 && len + 3 <= n; ++len) {
        std::vector<int> seg, rest;
        for (int l = 0; l < len; ++l) seg.push_back(order[size_t((ps + l) % n)]);
        for (int l = len; l < n; ++l) rest.push_back(order[size_t((ps + l) % n)]);
        std::reverse(seg.begin(), seg.end());
        for (size_t j = 0; j + 1 < rest.size(); ++j) {  // after rest[j]; rest.back() is in place
          std::vector<int> t(rest.begin(), rest.begin() + std::ptrdiff_t(j) + 1);
          t.insert(t.end(), seg.begin(), seg.end());
          t.insert(t.end(), rest.begin() + std::ptrdiff_t(j) + 1, rest.end());
          ASSERT_GE(tour_length(m, t), after) << "improving reversed Or-opt, trial " << trial;
        }
      }
  }
}

TEST(AtspOrderSearch, RepairsAReversedPathOfASymmetricInstance) {
  // Points on a circle visited in order except for one reversed arc of 8
  // points: one 2-opt move restores the optimal tour (the LK on the 2n-node
  // transformation cannot express a reversal).
  const int n = 24;
  CostMatrix m(n, 0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double a = 2.0 * M_PI * i / n, b = 2.0 * M_PI * j / n;
      m(i, j) = std::llround(1000.0 * std::hypot(std::cos(a) - std::cos(b), std::sin(a) - std::sin(b)));
    }
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  const int64_t optimum = tour_length(m, order);
  order = with_reversal(order, 5, 8);
  ASSERT_GT(tour_length(m, order), optimum);
  EXPECT_EQ(internal::atsp_order_search(m, order), optimum);
}

TEST(AtspOneTree, ContractedPrimEqualsPrimOnTheSymmetricGraph) {
  // Reference: plain Prim over the 2n nodes 1..2n-1 (fixed twin edges forced,
  // in-in and out-out edges absent), plus node 0's fixed edge and its
  // cheapest other edge.
  std::mt19937_64 gen(99);
  std::uniform_real_distribution<double> pen(-50.0, 50.0);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 3 + trial % 18;
    const CostMatrix m = random_instance(n, Kind(trial % 3), 8000 + trial);
    const int nn = 2 * n;
    std::vector<double> pi(static_cast<size_t>(nn));
    for (double& p : pi) p = trial < 5 ? 0.0 : pen(gen);
    const double inf = std::numeric_limits<double>::infinity();
    auto weight = [&](int u, int v) {  // transformed weight; -inf for the fixed edges
      if (std::abs(u - v) == n) return -inf;
      if ((u < n) == (v < n)) return inf;
      const int from = u >= n ? u - n : v - n, to = u >= n ? v : u;
      return double(m(from, to)) + pi[size_t(u)] + pi[size_t(v)];
    };
    std::vector<double> key(static_cast<size_t>(nn), inf);
    std::vector<int> par(static_cast<size_t>(nn), -1);
    std::vector<char> in_tree(static_cast<size_t>(nn), 0);
    in_tree[0] = 1;
    key[size_t(n)] = 0.0;
    double total = 0.0;
    for (int step = 1; step < nn; ++step) {
      int u = -1;
      for (int v = 1; v < nn; ++v)
        if (!in_tree[size_t(v)] && (u < 0 || key[size_t(v)] < key[size_t(u)])) u = v;
      in_tree[size_t(u)] = 1;
      if (par[size_t(u)] >= 0)
        total += std::abs(u - par[size_t(u)]) == n ? pi[size_t(u)] + pi[size_t(par[size_t(u)])] : key[size_t(u)];
      for (int v = 1; v < nn; ++v)
        if (!in_tree[size_t(v)] && weight(u, v) < key[size_t(v)]) key[size_t(v)] = weight(u, v), par[size_t(v)] = u;
    }
    double second = inf;
    for (int j = 1; j < n; ++j) second = std::min(second, weight(j + n, 0));
    total += pi[0] + pi[size_t(n)] + second;
    for (double p : pi) total -= 2.0 * p;
    EXPECT_NEAR(internal::atsp_one_tree_bound(m, pi), total, 1e-6 * (1.0 + std::abs(total)))
        << "n=" << n << " trial " << trial;
  }
}

TEST(AtspSolver, ReachesTsplibOptimaWithinOneSecond) {
  const std::vector<testing::TsplibOptimum> cases = testing::tsplib_optima();
  ASSERT_EQ(cases.size(), 4u);  // br17, ftv33, ftv70, kro124p
  for (const testing::TsplibOptimum& c : cases) {
    const std::filesystem::path file = testing::tsplib_dir() / (c.name + ".atsp");
    ASSERT_TRUE(std::filesystem::is_regular_file(file)) << "missing " << file;
    const TsplibProblem p = read_tsplib(file.string());
    ASSERT_EQ(p.costs.size(), c.dimension) << c.name;
    AtspConfig config;
    config.time_limit_s = 1.0;
    config.max_trials = 1000000;                   // the time limit binds
    config.target_length = c.optimal_tour_length;  // stop once reached, like LKH's OPTIMUM
    AtspSolver solver(config);
    const AtspResult r = solver.solve(p.costs);
    EXPECT_EQ(r.length, c.optimal_tour_length) << c.name << " after " << r.time_s << " s";
    EXPECT_EQ(r.length, tour_length(p.costs, r.tour));
    EXPECT_LE(r.time_s, 1.05) << c.name;
    ASSERT_TRUE(r.lower_bound.has_value());
    EXPECT_LE(*r.lower_bound, c.optimal_tour_length) << c.name;
  }
}

}  // namespace
}  // namespace travexplorer
