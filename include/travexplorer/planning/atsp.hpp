#pragma once
/// Asymmetric TSP solver for the open-tour goal ordering of the chain of
/// exploration (paper Sec. V-A, Eq. C_G): a hand-written LKH-style heuristic.
///
/// Method: the ATSP on n cities is solved as a symmetric TSP on 2n nodes
/// (Jonker-Volgenant: city i has an in-node i and an out-node i+n joined by a
/// fixed edge; the arc i->j becomes the edge (i+n, j)). A Held-Karp subgradient
/// ascent over minimum 1-trees of that graph (Prim on the n contracted city
/// pairs) gives a lower bound and node penalties pi; alpha-nearness under pi
/// picks the candidate edges. Iterated Lin-Kernighan (sequential 3-opt basic
/// moves chained to variable depth, don't-look bits) alternates with an order
/// search for the moves the 2n-node LK cannot express, path reversals
/// (asymmetric 2-opt and reversed Or-opt, priced in O(1) from prefix sums of
/// the forward and backward arc costs), until neither improves; double-bridge
/// kicks with restarts after 2n kicks without improvement drive the search.
/// Instances with n <= exact_max_n are solved exactly by Held-Karp DP.
///
/// Costs are int64 (path lengths from the planner are scaled to integers, see
/// CostMatrix::from_real). The diagonal is ignored everywhere.

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"

namespace travexplorer {

/// Dense n x n asymmetric integer cost matrix, row-major: (i, j) is the cost of
/// the arc i -> j. The diagonal is never read by the solvers.
class CostMatrix {
 public:
  /// Empty matrix (n = 0).
  CostMatrix() = default;
  /// n x n matrix filled with `fill`.
  explicit CostMatrix(int n, int64_t fill = 0);

  /// Number of nodes n.
  [[nodiscard]] int size() const { return n_; }
  /// Cost of the arc i -> j.
  [[nodiscard]] int64_t operator()(int i, int j) const { return data_[size_t(i) * n_ + j]; }
  /// Mutable cost of the arc i -> j.
  int64_t& operator()(int i, int j) { return data_[size_t(i) * n_ + j]; }
  /// Row i (n entries).
  [[nodiscard]] const int64_t* row(int i) const { return data_.data() + size_t(i) * n_; }
  /// Row-major storage (n*n entries).
  [[nodiscard]] std::span<const int64_t> data() const { return data_; }

  /// Scales real costs (row-major n x n, e.g. metres) to integers:
  /// round(c * units_per_cost); non-finite or larger values saturate at
  /// `saturate` (the paper's M_inf for unreachable pairs).
  static CostMatrix from_real(std::span<const double> costs, int n, double units_per_cost = 1000.0,
                              int64_t saturate = int64_t(1) << 36);

 private:
  int n_ = 0;
  std::vector<int64_t> data_;
};

/// Length of the closed tour visiting `tour` in order and returning to tour[0].
[[nodiscard]] int64_t tour_length(const CostMatrix& costs, std::span<const int> tour);

/// Length of the open path tour[0] -> ... -> tour.back() (no return arc).
[[nodiscard]] int64_t path_length(const CostMatrix& costs, std::span<const int> tour);

/// The open-tour matrix C_G of Sec. V-A for a robot node r and candidates A:
/// node 0 is the robot, node k+1 is candidate k; c_{r,A}(k) = robot_row[k],
/// c_{A,r} = 0 (Eq. C_G: no cost for returning), C_{A,A} = candidates.
[[nodiscard]] CostMatrix make_open_tour_matrix(std::span<const int64_t> robot_row, const CostMatrix& candidates);

/// The tour rotated so that it starts at `start` (same cyclic order); with the
/// open-tour matrix and start = 0 this is the visiting order from the robot.
[[nodiscard]] std::vector<int> rotate_to_start(std::span<const int> tour, int start);

/// Settings of AtspSolver; defaults follow LKH where the paper is silent.
struct AtspConfig {
  int exact_max_n = 12;  ///< n <= this: exact Held-Karp DP (0 disables)
  int candidates = 6;    ///< alpha-nearest candidate edges per node (LKH: 5)
  int max_trials = 0;    ///< kicks per run; 0 = auto (max(100, 10 n))
  int runs = 1;          ///< independent restarts from new initial tours
  /// Wall-time budget of the whole solve, checked between kicks (a kick
  /// starts only while one of the mean kick duration still fits); the ascent
  /// gets at most 40% of it. Time-limited runs are not reproducible; +inf:
  /// no wall clock, the iteration limits alone bound the solve.
  double time_limit_s = 1.0;
  uint64_t seed = 1;              ///< RNG seed (xoshiro256**); same seed, same tour
  int ascent_max_iterations = 0;  ///< Held-Karp ascent iterations; 0 = auto (4 * 2n)
  int max_depth = 30;             ///< max chained 3-opt basic moves per LK step
  /// Stop as soon as a tour of this length or shorter is found (e.g. a known
  /// optimum); the solver also stops when the tour meets the lower bound.
  int64_t target_length = std::numeric_limits<int64_t>::min();

  /// Names the bad field, e.g. "AtspSolver.candidates: must be >= 2 (got 1)".
  [[nodiscard]] Validation validate() const;
};

/// Outcome of AtspSolver::solve.
struct AtspResult {
  std::vector<int> tour;               ///< closed tour, 0-based nodes, starts at node 0
  int64_t length = 0;                  ///< closed-tour length (includes the return arc)
  std::optional<int64_t> lower_bound;  ///< Held-Karp bound when computed (exact: = length)
  bool proven_optimal = false;         ///< length == lower bound (or exact DP)
  bool exact = false;                  ///< solved by Held-Karp DP
  double time_s = 0.0;                 ///< wall time of solve()
  double ascent_time_s = 0.0;          ///< part of time_s spent in the subgradient ascent
  int trials = 0;                      ///< kicks performed over all runs
  int runs = 0;                        ///< runs started
};

namespace internal {
struct AtspWorkspace;

/// Test hook: only the order search of AtspSolver (asymmetric 2-opt with path
/// reversal, reversed Or-opt), with every arc a candidate, run from the closed
/// tour `order` to a local optimum of those moves; returns the tracked length.
int64_t atsp_order_search(const CostMatrix& costs, std::vector<int>& order);

/// Test hook: the minimum 1-tree bound L(pi) = w(T) - 2 sum(pi) of the 2n-node
/// transformation that AtspSolver's ascent computes (node penalties pi, 2n
/// entries: in-nodes 0..n-1, out-nodes n..2n-1; special node 0).
double atsp_one_tree_bound(const CostMatrix& costs, std::span<const double> pi);
}  // namespace internal

/// LKH-style ATSP heuristic. Not thread-safe; keep one per thread. Buffers are
/// reused across solve() calls, so repeated solves of similar size do not
/// allocate in the local search.
class AtspSolver {
 public:
  using Config = AtspConfig;
  /// Throws ConfigError on an invalid config.
  explicit AtspSolver(Config config = {});
  ~AtspSolver();
  AtspSolver(AtspSolver&&) noexcept;
  AtspSolver& operator=(AtspSolver&&) noexcept;

  /// Best closed tour found for `costs` (n >= 1). Throws InputError when a cost
  /// is outside +-2^40 (the headroom the gain arithmetic needs).
  [[nodiscard]] AtspResult solve(const CostMatrix& costs);

  [[nodiscard]] const Config& config() const { return config_; }

 private:
  Config config_;
  std::unique_ptr<internal::AtspWorkspace> ws_;
};

/// Exact ATSP by Held-Karp dynamic programming, O(2^n n^2) time, O(2^n n)
/// memory; asserts n <= 16. The test oracle and the fast path for tiny n.
[[nodiscard]] AtspResult held_karp(const CostMatrix& costs);

}  // namespace travexplorer
