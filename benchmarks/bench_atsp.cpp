// ATSP solver benchmarks. Frozen settings: do not change the instances, seeds
// or budgets below, so figures stay comparable between runs.
//
//   BM_AtspFrontier50/0 50-node frontier-like open tours (robot + 49 candidates
//                       on a multi-room floor plan, path-length costs with
//                       detours, J_front penalties, column 0 zeroed) solved in a
//                       2 ms wall budget; counter gap_pct = mean gap to the best
//                       of 20 long runs (0.2 s each), gap_max_pct the worst one.
//   BM_AtspFrontier50/1 the same with a fixed work budget (load-independent).
//   BM_AtspTsplib/<name> time to the proven optimum (target = optimum, 1 s cap)
//                       on each instance of tests/data/tsplib/optima.csv;
//                       counter optimal = 1 when reached.
//   BM_HeldKarp12       the exact DP on a 12-node asymmetric instance, next to
//   BM_AtspLk12         the heuristic on the same instance (exact path off).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "travexplorer/planning/atsp.hpp"
#include "travexplorer/planning/tsplib.hpp"
#include "support/tsplib_data.hpp"

namespace {
using namespace travexplorer;

/// A multi-room floor plan (0.2 m cells, 16 m x 12 m, 4 x 3 rooms with one
/// door per shared wall and random furniture), 50 random free cells (the
/// robot first), 8-connected shortest-path lengths between them (the J_geo of
/// Sec. V-B) plus J_front(v_j) (lambda_g = 0.5 m for geometric, lambda_s = 3 m
/// for semantic frontiers), column 0 zeroed (Eq. C_G), in millimetres.
CostMatrix frontier_instance(uint64_t seed, int nodes = 50) {
  constexpr int kW = 80, kH = 60, kRoomsX = 4, kRoomsY = 3;
  constexpr double kCell = 0.2;
  std::mt19937_64 gen(seed);
  std::vector<char> blocked(size_t(kW) * kH, 0);
  auto at = [&](int x, int y) -> char& { return blocked[size_t(y) * kW + x]; };
  for (int x = 0; x < kW; ++x) at(x, 0) = at(x, kH - 1) = 1;
  for (int y = 0; y < kH; ++y) at(0, y) = at(kW - 1, y) = 1;
  const int rw = kW / kRoomsX, rh = kH / kRoomsY;
  for (int rx = 1; rx < kRoomsX; ++rx)
    for (int y = 0; y < kH; ++y) at(rx * rw, y) = 1;
  for (int ry = 1; ry < kRoomsY; ++ry)
    for (int x = 0; x < kW; ++x) at(x, ry * rh) = 1;
  std::uniform_int_distribution<int> door_off(2, 12);
  for (int rx = 1; rx < kRoomsX; ++rx)  // a door in every vertical wall piece
    for (int ry = 0; ry < kRoomsY; ++ry) {
      const int y0 = ry * rh + door_off(gen);
      for (int y = y0; y < y0 + 4; ++y) at(rx * rw, y) = 0;
    }
  for (int ry = 1; ry < kRoomsY; ++ry)
    for (int rx = 0; rx < kRoomsX; ++rx) {
      if (gen() % 4 == 0) continue;  // some rooms connect only sideways
      const int x0 = rx * rw + door_off(gen);
      for (int x = x0; x < x0 + 4; ++x) at(x, ry * rh) = 0;
    }
  std::uniform_int_distribution<int> fx(2, kW - 8), fy(2, kH - 8), fs(2, 6);
  for (int k = 0; k < 25; ++k) {  // furniture
    const int x0 = fx(gen), y0 = fy(gen), sx = fs(gen), sy = fs(gen);
    for (int y = y0; y < y0 + sy; ++y)
      for (int x = x0; x < x0 + sx; ++x) at(x, y) = 1;
  }
  // Nodes in the largest connected free region (flood fill from the centre room).
  std::vector<int> comp(blocked.size(), -1);
  std::vector<int> cells;
  for (int start = 0; start < int(blocked.size()); ++start) {
    if (blocked[size_t(start)] || comp[size_t(start)] >= 0) continue;
    std::vector<int> stack{start}, members;
    comp[size_t(start)] = start;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      members.push_back(c);
      const int x = c % kW, y = c / kW;
      const int nb[4] = {c - 1, c + 1, c - kW, c + kW};
      for (int k = 0; k < 4; ++k) {
        const int d = nb[k];
        if ((k == 0 && x == 0) || (k == 1 && x == kW - 1) || d < 0 || d >= int(blocked.size())) continue;
        (void)y;
        if (!blocked[size_t(d)] && comp[size_t(d)] < 0) comp[size_t(d)] = start, stack.push_back(d);
      }
    }
    if (members.size() > cells.size()) cells = members;
  }
  std::shuffle(cells.begin(), cells.end(), gen);
  cells.resize(size_t(nodes));
  // Dijkstra from every node (8-connected, no corner cutting).
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> geo(size_t(nodes) * nodes, inf), dist(blocked.size());
  for (int s = 0; s < nodes; ++s) {
    std::fill(dist.begin(), dist.end(), inf);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
    dist[size_t(cells[size_t(s)])] = 0.0;
    pq.push({0.0, cells[size_t(s)]});
    while (!pq.empty()) {
      const auto [d, c] = pq.top();
      pq.pop();
      if (d > dist[size_t(c)]) continue;
      const int x = c % kW, y = c / kW;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy) continue;
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= kW || ny >= kH || at(nx, ny)) continue;
          if (dx && dy && (at(x + dx, y) || at(x, y + dy))) continue;
          const double nd = d + kCell * (dx && dy ? std::sqrt(2.0) : 1.0);
          const int ncell = ny * kW + nx;
          if (nd < dist[size_t(ncell)]) dist[size_t(ncell)] = nd, pq.push({nd, ncell});
        }
    }
    for (int t = 0; t < nodes; ++t) geo[size_t(s) * nodes + t] = dist[size_t(cells[size_t(t)])];
  }
  std::vector<double> front(size_t(nodes), 0.0);
  for (int j = 1; j < nodes; ++j) front[size_t(j)] = gen() % 3 == 0 ? 3.0 : 0.5;
  std::vector<double> costs(size_t(nodes) * nodes, 0.0);
  for (int i = 0; i < nodes; ++i)
    for (int j = 0; j < nodes; ++j)
      costs[size_t(i) * nodes + j] = (i == j || j == 0) ? 0.0 : geo[size_t(i) * nodes + j] + front[size_t(j)];
  return CostMatrix::from_real(costs, nodes, 1000.0);
}

struct FrontierCase {
  CostMatrix costs;
  int64_t reference = 0;  // best of 20 long runs
};

const std::vector<FrontierCase>& frontier_cases() {
  static const std::vector<FrontierCase> cases = [] {
    std::vector<FrontierCase> out;
    for (uint64_t seed = 1; seed <= 4; ++seed) {
      FrontierCase c{frontier_instance(seed), std::numeric_limits<int64_t>::max()};
      for (uint64_t run = 1; run <= 20; ++run) {
        AtspConfig cfg;
        cfg.seed = run;
        cfg.time_limit_s = 0.2;
        cfg.max_trials = 1000000;
        AtspSolver solver(cfg);
        c.reference = std::min(c.reference, solver.solve(c.costs).length);
      }
      out.push_back(std::move(c));
    }
    return out;
  }();
  return cases;
}

/// range(0) == 0: the 2 ms wall-time budget (default ascent and trials);
/// range(0) == 1: a fixed, load-independent budget (100 ascent iterations,
/// 30 kicks) whose CPU time is about 2 ms on this machine.
void BM_AtspFrontier50(benchmark::State& state) {
  const auto& cases = frontier_cases();
  AtspConfig cfg;
  cfg.seed = 7;
  if (state.range(0) == 0) {
    cfg.time_limit_s = 0.002;
    cfg.max_trials = 1000000;
  } else {
    cfg.time_limit_s = 10.0;
    cfg.ascent_max_iterations = 100;
    cfg.max_trials = 30;
  }
  double gap_sum = 0.0, gap_max = 0.0, time_max = 0.0;
  int64_t solves = 0;
  size_t k = 0;
  for (auto _ : state) {
    const FrontierCase& c = cases[k % cases.size()];
    cfg.seed = 7 + k++ / cases.size();  // every instance with several seeds
    AtspSolver solver(cfg);
    const AtspResult r = solver.solve(c.costs);
    benchmark::DoNotOptimize(r.length);
    const double gap = 100.0 * double(r.length - c.reference) / double(c.reference);
    gap_sum += gap;
    gap_max = std::max(gap_max, gap);
    time_max = std::max(time_max, r.time_s);
    ++solves;
  }
  state.counters["gap_pct"] = gap_sum / double(solves);
  state.counters["gap_max_pct"] = gap_max;
  state.counters["time_max_ms"] = 1e3 * time_max;
}
BENCHMARK(BM_AtspFrontier50)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_AtspTsplib(benchmark::State& state, const std::string& name, int64_t optimum) {
  const std::filesystem::path file = testing::tsplib_dir() / (name + ".atsp");
  if (!std::filesystem::exists(file)) {
    state.SkipWithError(("missing " + file.string()).c_str());
    return;
  }
  const TsplibProblem p = read_tsplib(file.string());
  AtspConfig cfg;
  cfg.time_limit_s = 1.0;
  cfg.max_trials = 1000000;
  cfg.target_length = optimum;
  int64_t reached = 0, solves = 0;
  uint64_t seed = 1;
  for (auto _ : state) {
    cfg.seed = seed++;
    AtspSolver solver(cfg);
    const AtspResult r = solver.solve(p.costs);
    benchmark::DoNotOptimize(r.length);
    reached += r.length == optimum;
    ++solves;
  }
  state.counters["optimal"] = double(reached) / double(solves);
}

CostMatrix random_asymmetric(int n, uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::uniform_int_distribution<int64_t> cost(1, 1000);
  CostMatrix m(n, 0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (i != j) m(i, j) = cost(gen);
  return m;
}

void BM_HeldKarp12(benchmark::State& state) {
  const CostMatrix m = random_asymmetric(12, 12);
  for (auto _ : state) benchmark::DoNotOptimize(held_karp(m).length);
}
BENCHMARK(BM_HeldKarp12)->Unit(benchmark::kMicrosecond);

void BM_AtspLk12(benchmark::State& state) {
  const CostMatrix m = random_asymmetric(12, 12);
  const int64_t optimum = held_karp(m).length;
  AtspConfig cfg;
  cfg.exact_max_n = 0;
  AtspSolver solver(cfg);
  int64_t reached = 0, solves = 0;
  for (auto _ : state) {
    const AtspResult r = solver.solve(m);
    reached += r.length == optimum;
    ++solves;
  }
  state.counters["optimal"] = double(reached) / double(solves);
}
BENCHMARK(BM_AtspLk12)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  for (const travexplorer::testing::TsplibOptimum& instance : travexplorer::testing::tsplib_optima())
    benchmark::RegisterBenchmark(("BM_AtspTsplib/" + instance.name).c_str(), BM_AtspTsplib, instance.name,
                                 instance.optimal_tour_length)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(10);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
