// CostMatrix helpers and the exact Held-Karp dynamic program.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "travexplorer/planning/atsp.hpp"

namespace travexplorer {

CostMatrix::CostMatrix(int n, int64_t fill) : n_(n), data_(size_t(n) * size_t(n), fill) {
  TRAVEXPLORER_ASSERT(n >= 0, "CostMatrix size must be >= 0");
}

CostMatrix CostMatrix::from_real(std::span<const double> costs, int n, double units_per_cost, int64_t saturate) {
  TRAVEXPLORER_ASSERT(n >= 0 && costs.size() == size_t(n) * size_t(n), "from_real needs n*n costs");
  TRAVEXPLORER_ASSERT(units_per_cost > 0.0, "units_per_cost must be > 0");
  CostMatrix m(n);
  for (size_t k = 0; k < costs.size(); ++k) {
    const double v = costs[k] * units_per_cost;
    if (!std::isfinite(v) || v >= double(saturate)) {
      m.data_[k] = saturate;
    } else if (v <= -double(saturate)) {
      m.data_[k] = -saturate;
    } else {
      m.data_[k] = int64_t(std::llround(v));
    }
  }
  return m;
}

int64_t tour_length(const CostMatrix& costs, std::span<const int> tour) {
  if (tour.size() < 2) return 0;
  int64_t sum = 0;
  for (size_t k = 0; k + 1 < tour.size(); ++k) sum += costs(tour[k], tour[k + 1]);
  return sum + costs(tour.back(), tour.front());
}

int64_t path_length(const CostMatrix& costs, std::span<const int> tour) {
  int64_t sum = 0;
  for (size_t k = 0; k + 1 < tour.size(); ++k) sum += costs(tour[k], tour[k + 1]);
  return sum;
}

CostMatrix make_open_tour_matrix(std::span<const int64_t> robot_row, const CostMatrix& candidates) {
  const int m = candidates.size();
  TRAVEXPLORER_ASSERT(robot_row.size() == size_t(m), "robot_row needs one cost per candidate");
  CostMatrix out(m + 1, 0);
  for (int k = 0; k < m; ++k) out(0, k + 1) = robot_row[k];  // c_{r,A}
  for (int i = 0; i < m; ++i) {
    out(i + 1, 0) = 0;  // c_{A,r} = 0: the open tour
    for (int j = 0; j < m; ++j) out(i + 1, j + 1) = i == j ? 0 : candidates(i, j);
  }
  return out;
}

std::vector<int> rotate_to_start(std::span<const int> tour, int start) {
  std::vector<int> out(tour.begin(), tour.end());
  auto it = std::find(out.begin(), out.end(), start);
  TRAVEXPLORER_ASSERT(it != out.end(), "start node is not on the tour");
  std::rotate(out.begin(), it, out.end());
  return out;
}

AtspResult held_karp(const CostMatrix& costs) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = costs.size();
  TRAVEXPLORER_ASSERT(n >= 1 && n <= 16, "held_karp needs 1 <= n <= 16");
  AtspResult result;
  result.exact = true;
  result.proven_optimal = true;
  if (n == 1) {
    result.tour = {0};
  } else {
    // dp[mask * m + j]: cheapest path from node 0 through the nodes of `mask`
    // (bit b = node b+1), ending at node j+1 (which is in mask).
    const int m = n - 1;
    const size_t full = size_t(1) << m;
    constexpr int64_t kInf = std::numeric_limits<int64_t>::max() / 4;
    std::vector<int64_t> dp(full * m, kInf);
    for (int j = 0; j < m; ++j) dp[(size_t(1) << j) * m + j] = costs(0, j + 1);
    for (size_t mask = 1; mask < full; ++mask) {
      for (int j = 0; j < m; ++j) {
        if (!(mask >> j & 1)) continue;
        const int64_t base = dp[mask * m + j];
        if (base >= kInf) continue;
        const int64_t* row = costs.row(j + 1);
        for (int k = 0; k < m; ++k) {
          if (mask >> k & 1) continue;
          const size_t next = (mask | (size_t(1) << k)) * m + k;
          const int64_t v = base + row[k + 1];
          if (v < dp[next]) dp[next] = v;
        }
      }
    }
    int64_t best = kInf;
    int last = 0;
    for (int j = 0; j < m; ++j) {
      const int64_t v = dp[(full - 1) * m + j] + costs(j + 1, 0);
      if (v < best) best = v, last = j;
    }
    // Backtrack: the predecessor k of j in mask satisfies dp[mask-j][k] + c(k,j) == dp[mask][j].
    std::vector<int> rev;
    size_t mask = full - 1;
    int j = last;
    while (true) {
      rev.push_back(j + 1);
      const size_t prev_mask = mask & ~(size_t(1) << j);
      if (prev_mask == 0) break;
      int found = -1;
      for (int k = 0; k < m; ++k) {
        if (!(prev_mask >> k & 1)) continue;
        if (dp[prev_mask * m + k] + costs(k + 1, j + 1) == dp[mask * m + j]) {
          found = k;
          break;
        }
      }
      TRAVEXPLORER_ASSERT(found >= 0, "held_karp backtrack failed");
      mask = prev_mask;
      j = found;
    }
    result.tour.push_back(0);
    result.tour.insert(result.tour.end(), rev.rbegin(), rev.rend());
  }
  result.length = tour_length(costs, result.tour);
  result.lower_bound = result.length;
  result.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace travexplorer
