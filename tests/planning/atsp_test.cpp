// AtspSolver and Held-Karp against ground truth: brute force, the exact DP on
// random instances, and the proven optima of the bundled TSPLIB files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "travexplorer/planning/atsp.hpp"
#include "travexplorer/planning/tsplib.hpp"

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
    EXPECT_EQ(m(k + 1, 0), 0);                      // c_{A,r} = 0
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
  for (size_t k = 2; k < order.size(); ++k)
    EXPECT_LT(xs[size_t(order[k - 1] - 1)], xs[size_t(order[k] - 1)]);
}

TEST(CostMatrix, FromRealRoundsAndSaturates) {
  const std::vector<double> costs{0.0, 1.2344, std::numeric_limits<double>::infinity(), 3.0};
  const CostMatrix m = CostMatrix::from_real(costs, 2, 1000.0, 1 << 20);
  EXPECT_EQ(m(0, 1), 1234);
  EXPECT_EQ(m(1, 0), 1 << 20);
  EXPECT_EQ(m(1, 1), 3000);
}

struct TsplibCase {
  const char* name;
  int64_t optimum;
};

TEST(AtspSolver, ReachesTsplibOptimaWithinOneSecond) {
  const std::filesystem::path dir = std::filesystem::path(TRAVEXPLORER_SHARED_DIR) / "data/tsplib";
  if (!std::filesystem::is_directory(dir)) GTEST_SKIP() << "no TSPLIB data at " << dir;
  for (const TsplibCase& c : {TsplibCase{"br17", 39}, TsplibCase{"ftv33", 1286},
                              TsplibCase{"ftv70", 1950}, TsplibCase{"kro124p", 36230}}) {
    const TsplibProblem p = read_tsplib((dir / (std::string(c.name) + ".atsp")).string());
    AtspConfig config;
    config.time_limit_s = 1.0;
    config.max_trials = 1000000;   // the time limit binds
    config.target_length = c.optimum;  // stop once reached, like LKH's OPTIMUM
    AtspSolver solver(config);
    const AtspResult r = solver.solve(p.costs);
    EXPECT_EQ(r.length, c.optimum) << c.name << " after " << r.time_s << " s";
    EXPECT_EQ(r.length, tour_length(p.costs, r.tour));
    EXPECT_LE(r.time_s, 1.05) << c.name;
    ASSERT_TRUE(r.lower_bound.has_value());
    EXPECT_LE(*r.lower_bound, c.optimum) << c.name;
  }
}

}  // namespace
}  // namespace travexplorer
