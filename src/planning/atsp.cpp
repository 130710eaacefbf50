// LKH-style ATSP heuristic on the 2n-node symmetric transformation.
//
// Node numbering of the symmetric graph (N = 2n nodes): city i is the in-node
// i, its twin i+n the out-node. The arc i -> j of the ATSP becomes the edge
// (i+n, j) with cost c(i, j); the edge (i, i+n) is fixed (always in the tour,
// never removed); in-in and out-out edges are forbidden (cost larger than any
// tour). A tour of the symmetric graph that keeps every fixed edge and no
// forbidden edge reads i, i+n, j, j+n, ... = the ATSP tour i -> j -> ...
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "travexplorer/planning/atsp.hpp"

#include "travexplorer/core/rng.hpp"

namespace travexplorer {

Validation AtspConfig::validate() const {
  auto issue = [](const char* field, const std::string& msg) {
    return Validation(ConfigIssue{std::string("AtspSolver.") + field, msg});
  };
  if (exact_max_n < 0 || exact_max_n > 16)
    return issue("exact_max_n", "must be in [0, 16] (got " + std::to_string(exact_max_n) + ")");
  if (candidates < 2 || candidates > 64)
    return issue("candidates", "must be in [2, 64] (got " + std::to_string(candidates) + ")");
  if (max_trials < 0) return issue("max_trials", "must be >= 0 (got " + std::to_string(max_trials) + ")");
  if (runs < 1) return issue("runs", "must be >= 1 (got " + std::to_string(runs) + ")");
  if (!(time_limit_s > 0.0))
    return issue("time_limit_s", "must be > 0, or +inf for no wall clock (got " + std::to_string(time_limit_s) + ")");
  if (ascent_max_iterations < 0)
    return issue("ascent_max_iterations", "must be >= 0 (got " + std::to_string(ascent_max_iterations) + ")");
  if (max_depth < 1) return issue("max_depth", "must be >= 1 (got " + std::to_string(max_depth) + ")");
  return std::nullopt;
}

namespace internal {

constexpr int kDenseSymmetricMax = 1024;  // 2n above this (8 MB table): costs computed on the fly

namespace {
using Clock = std::chrono::steady_clock;

constexpr double kFixedWeight = -1e18;  // forces twin edges into every 1-tree
}  // namespace

struct AtspWorkspace {
  int n = 0;   // cities
  int nn = 0;  // symmetric nodes = 2n
  int k = 5;   // candidates per node
  int64_t forbidden = 0;
  std::vector<int64_t> c;       // shifted costs, row-major n x n
  std::vector<double> dc, dct;  // c as doubles, and transposed (1-tree scans)
  std::vector<int64_t> sym;     // dense 2n x 2n edge costs (small instances only)

  // Ascent / 1-tree.
  std::vector<double> pi, best_pi, last_v, beta, parent_w;
  std::vector<int> parent, degree, prim_order, mark;
  std::vector<int> rem_city, par_city;  // contracted Prim: remaining pairs, their parents
  std::vector<double> key_city;
  int special_second = -1;  // the special node's cheapest non-fixed neighbour

  // Candidates: cand[u * k + r], -1 padded.
  std::vector<int> cand;

  // Symmetric tour.
  std::vector<int> tour, pos;
  int64_t length = 0;

  // Active queue (don't-look bits) of symmetric nodes for LK, and of cities
  // for the order search.
  std::vector<int> queue, cqueue;
  std::vector<char> in_queue, c_in_queue;
  int q_head = 0, q_size = 0, cq_head = 0, cq_size = 0;
  std::vector<int64_t> fw, bw;  // prefix sums of forward / backward arc costs (2n)

  // Chain bookkeeping of one LK step.
  std::vector<std::array<int, 4>> moves;
  std::vector<std::array<int, 2>> added, removed;
  std::vector<uint32_t> chain_stamp;  // == chain_id: node is an end of a chain edge
  uint32_t chain_id = 0;

  // ATSP orders.
  std::vector<int> order, cur_order, best_order, run_best_order, tmp_order, order_pos;
  std::vector<char> visited;

  Rng rng;

  /// Sizes every buffer for `costs` (reusing capacity) and stores the arc
  /// costs shifted by -min_cost (all >= 0 for the gain arithmetic).
  void setup(const CostMatrix& costs, int64_t min_cost, int candidates, int max_depth) {
    n = costs.size();
    nn = 2 * n;
    k = candidates;
    const size_t N = size_t(nn);
    c.resize(size_t(n) * n);
    dc.resize(size_t(n) * n);
    dct.resize(size_t(n) * n);
    int64_t row_max_sum = 0;
    for (int i = 0; i < n; ++i) {
      int64_t row_max = 0;
      for (int j = 0; j < n; ++j) {
        const int64_t v = i == j ? 0 : costs(i, j) - min_cost;
        c[size_t(i) * n + j] = v;
        dc[size_t(i) * n + j] = double(v);
        dct[size_t(j) * n + i] = double(v);
        row_max = std::max(row_max, v);
      }
      row_max_sum += row_max;
    }
    forbidden = 2 * (row_max_sum + 1);
    sym.clear();
    if (nn <= kDenseSymmetricMax) {  // a flat lookup for the LK hot loop
      sym.resize(N * N);
      for (int i = 0; i < n; ++i) {  // row of in-node i: arcs j -> i; of out-node i+n: arcs i -> j
        int64_t* in_row = sym.data() + size_t(i) * N;
        int64_t* out_row = sym.data() + size_t(i + n) * N;
        std::fill(in_row, in_row + n, forbidden);
        std::fill(out_row + n, out_row + N, forbidden);
        for (int j = 0; j < n; ++j) {
          in_row[n + j] = c[size_t(j) * n + i];
          out_row[j] = c[size_t(i) * n + j];
        }
        in_row[n + i] = out_row[i] = 0;  // the fixed twin edge
      }
    }
    for (auto* v : {&pi, &best_pi, &last_v, &beta, &parent_w}) v->assign(N, 0.0);
    for (auto* v : {&parent, &degree, &mark, &tour, &pos, &queue}) v->assign(N, 0);
    in_queue.assign(N, 0);
    q_head = q_size = 0;
    c_in_queue.assign(size_t(n), 0);
    cqueue.assign(size_t(n), 0);
    cq_head = cq_size = 0;
    fw.assign(N, 0);
    bw.assign(N, 0);
    chain_stamp.assign(N, 0u);
    chain_id = 0;
    for (auto* v : {&order, &cur_order, &best_order, &run_best_order, &tmp_order, &order_pos}) v->assign(size_t(n), 0);
    visited.assign(size_t(n), 0);
    for (auto* v : {&rem_city, &par_city}) v->reserve(size_t(n));
    key_city.reserve(size_t(n));
    prim_order.reserve(N);
    moves.reserve(size_t(4) * max_depth + 8);
    added.reserve(size_t(2) * max_depth + 4);
    removed.reserve(size_t(2) * max_depth + 4);
  }

  // ---- costs ----
  /// Cost of the symmetric edge (u, v): fixed twin edges 0, forbidden
  /// in-in/out-out edges `forbidden`, else the ATSP arc.
  [[nodiscard]] int64_t C(int u, int v) const {
    if (!sym.empty()) return sym[size_t(u) * nn + v];
    return C_direct(u, v);
  }
  [[nodiscard]] int64_t C_direct(int u, int v) const {
    if (u >= n) {
      if (v >= n) return forbidden;
      const int i = u - n;
      return v == i ? 0 : c[size_t(i) * n + v];
    }
    if (v < n) return forbidden;
    const int i = v - n;
    return u == i ? 0 : c[size_t(i) * n + u];
  }
  [[nodiscard]] bool fixed(int u, int v) const { return u - v == n || v - u == n; }

  // ---- tour primitives (array representation) ----
  [[nodiscard]] int succ(int a) const {
    int p = pos[a] + 1;
    if (p == nn) p = 0;
    return tour[p];
  }
  [[nodiscard]] int pred(int a) const {
    int p = pos[a] - 1;
    if (p < 0) p = nn - 1;
    return tour[p];
  }
  /// b on the forward path a..c (inclusive).
  [[nodiscard]] bool between(int a, int b, int c_) const {
    const int pa = pos[a], pb = pos[b], pc = pos[c_];
    if (pa <= pc) return pa <= pb && pb <= pc;
    return pb >= pa || pb <= pc;
  }
  /// Reverses the forward path a..b, or its complement when that is shorter
  /// (the same undirected tour).
  void reverse_fw(int a, int b) {
    int i = pos[a], j = pos[b];
    int len = j - i;
    if (len < 0) len += nn;
    len += 1;
    if (2 * len > nn) {
      const int ni = j + 1 == nn ? 0 : j + 1;
      const int nj = i == 0 ? nn - 1 : i - 1;
      i = ni;
      j = nj;
      len = nn - len;
    }
    for (int s = 0; s < len / 2; ++s) {
      const int u = tour[i], v = tour[j];
      tour[i] = v;
      pos[v] = i;
      tour[j] = u;
      pos[u] = j;
      if (++i == nn) i = 0;
      if (--j < 0) j = nn - 1;
    }
  }
  /// Edges (a,b), (c,d) with b following a and d following c in one
  /// orientation become (a,c), (b,d).
  void make_2opt(int a, int b, int c_, int d) {
    if (succ(a) == b) {
      reverse_fw(b, c_);
    } else {
      reverse_fw(c_, b);
    }
    moves.push_back({a, b, c_, d});
  }
  void undo_moves() {
    for (size_t m = moves.size(); m-- > 0;) {
      const auto& mv = moves[m];
      const int a = mv[0], b = mv[1], c_ = mv[2];
      if (succ(a) == c_) {
        reverse_fw(c_, b);
      } else {
        reverse_fw(b, c_);
      }
    }
    moves.clear();
  }

  /// Starts a new LK chain: empties the added/removed edge lists.
  void begin_chain() {
    added.clear();
    removed.clear();
    if (++chain_id == 0) {  // wrapped: reset the stamps
      std::fill(chain_stamp.begin(), chain_stamp.end(), 0u);
      chain_id = 1;
    }
  }
  void push_edge(std::vector<std::array<int, 2>>& list, int u, int v) {
    list.push_back({u, v});
    chain_stamp[u] = chain_stamp[v] = chain_id;
  }
  /// Edge (u, v) is in `list`; O(1) unless both ends were touched by the chain.
  [[nodiscard]] bool has_edge(const std::vector<std::array<int, 2>>& list, int u, int v) const {
    if (chain_stamp[u] != chain_id || chain_stamp[v] != chain_id) return false;
    for (const auto& e : list)
      if ((e[0] == u && e[1] == v) || (e[0] == v && e[1] == u)) return true;
    return false;
  }

  // ---- active queue ----
  void activate(int u) {
    if (in_queue[u]) return;
    in_queue[u] = 1;
    int p = q_head + q_size;
    if (p >= nn) p -= nn;
    queue[p] = u;
    ++q_size;
  }
  int pop_active() {
    const int u = queue[q_head];
    if (++q_head == nn) q_head = 0;
    --q_size;
    in_queue[u] = 0;
    return u;
  }

  void push_city(int x) {
    if (c_in_queue[size_t(x)]) return;
    c_in_queue[size_t(x)] = 1;
    int p = cq_head + cq_size;
    if (p >= n) p -= n;
    cqueue[size_t(p)] = x;
    ++cq_size;
  }
  int pop_city() {
    const int x = cqueue[size_t(cq_head)];
    if (++cq_head == n) cq_head = 0;
    --cq_size;
    c_in_queue[size_t(x)] = 0;
    return x;
  }
  void clear_city_queue() {
    cq_head = cq_size = 0;
    std::fill(c_in_queue.begin(), c_in_queue.end(), 0);
  }
  void clear_queue() {
    q_head = q_size = 0;
    std::fill(in_queue.begin(), in_queue.end(), 0);
  }

  // ---- conversions ----
  void order_to_tour(const std::vector<int>& ord) {
    for (int i = 0; i < n; ++i) {
      tour[2 * i] = ord[i];
      tour[2 * i + 1] = ord[i] + n;
    }
    for (int p = 0; p < nn; ++p) pos[tour[p]] = p;
  }
  void tour_to_order(std::vector<int>& ord) const {
    // Walk from city 0 towards its twin: every city is followed by its twin.
    const bool forward = succ(0) == n;
    int p = pos[0];
    for (int i = 0; i < n; ++i) {
      ord[i] = tour[p];
      p += forward ? 2 : -2;
      if (p >= nn) p -= nn;
      if (p < 0) p += nn;
    }
  }
  [[nodiscard]] int64_t order_length(const std::vector<int>& ord) const {
    int64_t sum = 0;
    for (int i = 0; i + 1 < n; ++i) sum += c[size_t(ord[i]) * n + ord[i + 1]];
    return sum + c[size_t(ord[n - 1]) * n + ord[0]];
  }

  // ---- Held-Karp ascent over 1-trees (special node 0) ----
  /// Transformed weight of an allowed, non-fixed edge.
  [[nodiscard]] double w(int u, int v) const { return double(C(u, v)) + pi[u] + pi[v]; }

  /// Minimum 1-tree under pi; fills parent/parent_w/prim_order/degree;
  /// returns the bound L(pi) = w(T) - 2 sum(pi).
  ///
  /// The fixed twin edges (weight -inf) are in every minimum 1-tree, so Prim
  /// runs on the contracted graph: one super-node per city pair (i, i+n) for
  /// i >= 1, plus the root n (the special node's twin). Two pairs A, B are
  /// joined by the cheaper of the arcs A -> B (edge (A+n, B)) and B -> A (edge
  /// (B+n, A)): n^2/2 relaxations instead of the (2n)^2/2 of Prim on the
  /// symmetric graph, in one fused relax-and-argmin scan per step.
  double one_tree() {
    std::fill(degree.begin(), degree.end(), 0);
    const double* pin = pi.data();       // pi of the in-nodes (cities)
    const double* pout = pi.data() + n;  // pi of the out-nodes (twins)
    rem_city.clear();
    key_city.clear();
    par_city.clear();  // 2 * A + dir: dir 0 = arc A -> B, dir 1 = arc B -> A
    const double* row0 = dc.data();
    double best = std::numeric_limits<double>::infinity();
    int best_r = -1;
    for (int b = 1; b < n; ++b) {  // the root's edges are the arcs 0 -> b
      const double wv = row0[b] + pout[0] + pin[b];
      rem_city.push_back(b);
      key_city.push_back(wv);
      par_city.push_back(0);
      if (wv < best) best = wv, best_r = b - 1;
    }
    parent[n] = -1;
    parent_w[n] = 0.0;
    prim_order.clear();
    prim_order.push_back(n);
    double total = 0.0;
    while (best_r >= 0) {
      const int b = rem_city[size_t(best_r)];
      const int p = par_city[size_t(best_r)];
      const int a = p >> 1;
      const double wb = best;
      const size_t last = rem_city.size() - 1;
      rem_city[size_t(best_r)] = rem_city[last];
      key_city[size_t(best_r)] = key_city[last];
      par_city[size_t(best_r)] = par_city[last];
      rem_city.pop_back();
      key_city.pop_back();
      par_city.pop_back();
      // dir 0: edge (a+n, b), then the fixed edge (b, b+n); dir 1: edge (b+n, a).
      const int u = (p & 1) ? b + n : b;
      const int pu = (p & 1) ? a : a + n;
      const int twin = (p & 1) ? b : b + n;
      parent[u] = pu;
      parent_w[u] = wb;
      parent[twin] = u;
      parent_w[twin] = kFixedWeight;
      prim_order.push_back(u);
      prim_order.push_back(twin);
      ++degree[u];
      ++degree[pu];
      ++degree[b];
      ++degree[b + n];
      total += wb + pin[b] + pout[b];
      // Relax from pair b and find the next minimum in the same scan.
      const double* row = dc.data() + size_t(b) * n;   // arcs b -> x
      const double* col = dct.data() + size_t(b) * n;  // arcs x -> b
      const double pob = pout[b], pib = pin[b];
      best = std::numeric_limits<double>::infinity();
      best_r = -1;
      const int m = int(rem_city.size());
      int* rem = rem_city.data();
      double* key = key_city.data();
      int* par = par_city.data();
      for (int r = 0; r < m; ++r) {
        const int x = rem[r];
        const double w1 = row[x] + pob + pin[x];
        const double w2 = col[x] + pout[x] + pib;
        const double wv = w2 < w1 ? w2 : w1;
        if (wv < key[r]) key[r] = wv, par[r] = 2 * b + (w2 < w1 ? 1 : 0);
        if (key[r] < best) best = key[r], best_r = r;
      }
    }
    // The special node 0: its fixed edge to n plus its cheapest other edge.
    total += pi[0] + pi[n];
    ++degree[0];
    ++degree[n];
    best = std::numeric_limits<double>::infinity();
    special_second = -1;
    for (int i = 1; i < n; ++i) {
      const double wv = dc[size_t(i) * n] + pout[i] + pin[0];
      if (wv < best) best = wv, special_second = i + n;
    }
    total += best;
    ++degree[0];
    ++degree[special_second];
    double sum_pi = 0.0;
    for (int v = 0; v < nn; ++v) sum_pi += pi[v];
    return total - 2.0 * sum_pi;
  }

  /// Subgradient ascent (Held-Karp / LKH schedule); returns the best bound.
  double ascent(int max_iterations, Clock::time_point deadline) {
    std::fill(pi.begin(), pi.end(), 0.0);
    std::fill(last_v.begin(), last_v.end(), 0.0);
    double best_l = one_tree();
    best_pi = pi;
    bool tour_found = std::all_of(degree.begin(), degree.end(), [](int d) { return d == 2; });
    if (tour_found || max_iterations <= 0) return best_l;
    const double step0 = std::max(1e-3, 0.01 * std::abs(best_l) / nn);
    double step = step0;
    int period = std::max(nn / 4, 8);
    bool initial_phase = true;
    int iterations = 0;
    while (period > 0 && step > 0.01 * step0 && iterations < max_iterations) {
      bool improved_at_end = false;
      for (int p = 0; p < period && iterations < max_iterations; ++p, ++iterations) {
        for (int v = 0; v < nn; ++v) {
          const double g = degree[v] - 2;
          pi[v] += step * (0.7 * g + 0.3 * last_v[v]);
          last_v[v] = g;
        }
        const double l = one_tree();
        if (l > best_l + 1e-9) {
          best_l = l;
          best_pi = pi;
          if (initial_phase) step *= 2.0;
          improved_at_end = p == period - 1;
        } else if (initial_phase && p > 0) {
          initial_phase = false;
        }
        if (std::all_of(degree.begin(), degree.end(), [](int d) { return d == 2; })) return best_l;
        if ((iterations & 7) == 7 && Clock::now() > deadline) return best_l;
      }
      initial_phase = false;
      step *= 0.5;
      period = improved_at_end ? period * 2 : period / 2;
    }
    return best_l;
  }

  /// Alpha-nearness candidates from the 1-tree under best_pi.
  void build_candidates() {
    pi = best_pi;
    one_tree();
    cand.assign(size_t(nn) * k, -1);
    std::array<double, 64> alpha_buf{}, w_buf{};  // k <= 64 (validated)
    std::fill(mark.begin(), mark.end(), -1);
    const double special_w = w(special_second, 0);
    int cnt = 0;  // entries in the current node's list
    auto insert = [&](int a, int b, double alpha, double wv) {
      if (cnt == k &&
          (alpha > alpha_buf[size_t(k - 1)] || (alpha == alpha_buf[size_t(k - 1)] && wv >= w_buf[size_t(k - 1)])))
        return;  // the common case: not among the k best
      int* list = cand.data() + size_t(a) * k;
      int at = cnt;
      while (at > 0 && (alpha_buf[at - 1] > alpha || (alpha_buf[at - 1] == alpha && w_buf[at - 1] > wv))) --at;
      if (at >= k) return;
      const int last = std::min(cnt, k - 1);
      for (int s = last; s > at; --s) {
        list[s] = list[s - 1];
        alpha_buf[s] = alpha_buf[s - 1];
        w_buf[s] = w_buf[s - 1];
      }
      list[at] = b;
      alpha_buf[at] = alpha;
      w_buf[at] = wv;
      if (cnt < k) ++cnt;
    };
    for (int a = 0; a < nn; ++a) {
      cnt = 0;
      if (a == 0) {
        for (int i = 1; i < n; ++i) {
          const double wv = w(i + n, 0);
          insert(0, i + n, wv - special_w, wv);
        }
        continue;
      }
      // beta[b] = largest tree-edge weight on the tree path a..b.
      int b = a;
      beta[b] = -std::numeric_limits<double>::infinity();
      while (parent[b] >= 0) {
        const int p = parent[b];
        beta[p] = std::max(beta[b], parent_w[b]);
        mark[b] = a;
        b = p;
      }
      mark[b] = a;
      for (const int v : prim_order) {
        if (v == a) continue;
        if (mark[v] != a) beta[v] = std::max(beta[parent[v]], parent_w[v]);
        if ((a < n) == (v < n) || fixed(a, v)) continue;  // forbidden or fixed
        const double wv = w(a, v);
        insert(a, v, wv - beta[v], wv);
      }
      if (a >= n && a != n) {  // edge to the special node 0
        const double wv = w(a, 0);
        insert(a, 0, wv - special_w, wv);
      }
    }
  }
};

}  // namespace internal

namespace {
using internal::AtspWorkspace;
using Clock = std::chrono::steady_clock;

/// One sequential 3-opt basic move from (t1, t2) with accumulated gain g0
/// (LKH's Best3OptMove in spirit). Returns 1 when an improving move was applied
/// (gain in `gain`), 2 when the best non-improving move was applied for the
/// chain to continue (t2 and g0 updated), 0 when no move qualifies.
int best_3opt_move(AtspWorkspace& ws, int t1, int& t2, int64_t& g0, int64_t& gain) {
  const bool rev = ws.succ(t1) != t2;
  auto SUC = [&](int x) { return rev ? ws.pred(x) : ws.succ(x); };
  auto PRED = [&](int x) { return rev ? ws.succ(x) : ws.pred(x); };
  auto BTW = [&](int a, int b, int c) { return rev ? ws.between(c, b, a) : ws.between(a, b, c); };

  int64_t best_g4 = std::numeric_limits<int64_t>::min();
  int b3 = -1, b4 = -1, b5 = -1, b6 = -1, bcase = 0;
  const int* cand2 = ws.cand.data() + size_t(t2) * ws.k;
  for (int r3 = 0; r3 < ws.k; ++r3) {
    const int t3 = cand2[r3];
    if (t3 < 0) break;
    if (t3 == ws.succ(t2) || t3 == ws.pred(t2)) continue;
    const int64_t g1 = g0 - ws.C(t2, t3);
    if (g1 <= 0) continue;
    if (ws.has_edge(ws.removed, t2, t3)) continue;
    for (int x4 = 1; x4 <= 2; ++x4) {
      const int t4 = x4 == 1 ? PRED(t3) : SUC(t3);
      if (t4 == t1 || ws.fixed(t3, t4) || ws.has_edge(ws.added, t3, t4)) continue;
      const int64_t g2 = g1 + ws.C(t3, t4);
      if (x4 == 1) {
        const int64_t g = g2 - ws.C(t4, t1);
        if (g > 0) {
          ws.make_2opt(t1, t2, t4, t3);
          gain = g;
          return 1;
        }
      }
      const int* cand4 = ws.cand.data() + size_t(t4) * ws.k;
      for (int r5 = 0; r5 < ws.k; ++r5) {
        const int t5 = cand4[r5];
        if (t5 < 0) break;
        if (t5 == t1 || t5 == ws.succ(t4) || t5 == ws.pred(t4)) continue;
        const int64_t g3 = g2 - ws.C(t4, t5);
        if (g3 <= 0) continue;
        if (ws.has_edge(ws.removed, t4, t5)) continue;
        if (x4 == 1) {
          // After the 2-opt t1 t4 ... t2 t3 ...: t6 is t5's predecessor there.
          const int t6 = BTW(t2, t5, t4) ? SUC(t5) : PRED(t5);
          if (t6 == t1 || ws.fixed(t5, t6) || ws.has_edge(ws.added, t5, t6)) continue;
          const int64_t g4 = g3 + ws.C(t5, t6);
          const int64_t g = g4 - ws.C(t6, t1);
          if (g > 0) {
            ws.make_2opt(t1, t2, t4, t3);
            ws.make_2opt(t1, t4, t6, t5);
            gain = g;
            return 1;
          }
          if (g4 > best_g4) best_g4 = g4, b3 = t3, b4 = t4, b5 = t5, b6 = t6, bcase = 1;
        } else {
          if (!BTW(t2, t5, t3)) continue;
          for (int x6 = 1; x6 <= 2; ++x6) {
            if (x6 == 1 && t5 == t3) continue;
            if (x6 == 2 && t5 == t2) continue;
            const int t6 = x6 == 1 ? SUC(t5) : PRED(t5);
            if (ws.fixed(t5, t6) || ws.has_edge(ws.added, t5, t6)) continue;
            const int64_t g4 = g3 + ws.C(t5, t6);
            const int64_t g = g4 - ws.C(t6, t1);
            const int mcase = x6 == 1 ? 2 : 3;
            if (g > 0) {
              b3 = t3, b4 = t4, b5 = t5, b6 = t6, bcase = mcase;
              best_g4 = g4;
              gain = g;
              goto apply;
            }
            if (g4 > best_g4) best_g4 = g4, b3 = t3, b4 = t4, b5 = t5, b6 = t6, bcase = mcase;
          }
        }
      }
    }
  }
  if (bcase == 0) return 0;
  gain = 0;
apply:
  switch (bcase) {
    case 1:
      ws.make_2opt(t1, t2, b4, b3);
      ws.make_2opt(t1, b4, b6, b5);
      break;
    case 2:  // t1 -> t6..t3 -> t2..t5 -> t4: segment swap, no reversal
      ws.make_2opt(t1, t2, b5, b6);
      ws.make_2opt(t1, b5, b3, b4);
      ws.make_2opt(t1, b3, b6, t2);
      break;
    default:  // t1 -> t6..t2 -> t3..t5 -> t4 (both pieces reversed)
      ws.make_2opt(t1, t2, b6, b5);
      ws.make_2opt(t2, b5, b3, b4);
      break;
  }
  if (gain > 0) return 1;
  ws.push_edge(ws.removed, b3, b4);
  ws.push_edge(ws.removed, b5, b6);
  ws.push_edge(ws.added, t2, b3);
  ws.push_edge(ws.added, b4, b5);
  t2 = b6;
  g0 = best_g4;
  return 2;
}

/// One Lin-Kernighan step from t1: chains basic moves while the partial gain
/// stays positive; keeps the chain only if it closes with a gain.
bool improve_from(AtspWorkspace& ws, int t1, int max_depth) {
  const int nb[2] = {ws.succ(t1), ws.pred(t1)};
  for (int t2 : nb) {
    if (ws.fixed(t1, t2)) continue;
    ws.moves.clear();
    ws.begin_chain();
    ws.push_edge(ws.removed, t1, t2);
    int64_t g0 = ws.C(t1, t2);
    for (int depth = 0; depth < max_depth; ++depth) {
      int64_t gain = 0;
      const int r = best_3opt_move(ws, t1, t2, g0, gain);
      if (r == 1) {
        ws.length -= gain;
        for (const auto& mv : ws.moves)
          for (int x : mv) ws.activate(x), ws.push_city(x >= ws.n ? x - ws.n : x);
        ws.moves.clear();
        return true;
      }
      if (r == 0) break;
    }
    ws.undo_moves();
  }
  return false;
}

void lin_kernighan(AtspWorkspace& ws, int max_depth) {
  while (ws.q_size > 0) {
    const int t1 = ws.pop_active();
    if (improve_from(ws, t1, max_depth)) ws.activate(t1);
  }
}

/// Local search on the ATSP order with the moves the 2n-node LK cannot make
/// cheaply: moves that reverse a path. For asymmetric costs a reversal changes
/// every arc inside the path, so the deltas use prefix sums of the forward and
/// the backward arc costs along the order (O(1) per move, O(n) per applied
/// move):
///  - 2-opt: a->b..c->d becomes a->c..b->d (b..c reversed);
///  - reversed Or-opt: a path of 2..kOrOptMaxLen cities moves, reversed,
///    between x and y (the unreversed move is a 3-opt segment swap, which LK
///    makes).
/// Both are examined from the alpha-nearest candidate arcs of the cities in
/// the city queue (don't-look bits); applied moves queue their end cities
/// again and activate their nodes for the next LK pass. Returns true when the
/// order improved (`length` updated).
constexpr int kOrOptMaxLen = 3;

class OrderSearch {
 public:
  OrderSearch(AtspWorkspace& ws, std::vector<int>& ord) : ws_(ws), ord_(ord), n_(ws.n) {}

  bool run(int64_t& length) {
    if (n_ < 5) {
      ws_.clear_city_queue();
      return false;
    }
    refresh();
    bool improved = false;
    while (ws_.cq_size > 0) {
      const int u = ws_.pop_city();
      if (two_opt(u) || or_opt(u)) {
        improved = true;
        ws_.push_city(u);
      }
    }
    length = fw_total();
    return improved;
  }

 private:
  [[nodiscard]] int64_t cost(int a, int b) const { return ws_.c[size_t(a) * n_ + b]; }
  [[nodiscard]] int at(int p) const { return ord_[p >= n_ ? p - n_ : p]; }
  [[nodiscard]] int64_t fw_total() const { return ws_.fw[size_t(n_)]; }
  /// Forward cost of the path at positions i..j (i <= j < i + n, i < n).
  [[nodiscard]] int64_t fwd(int i, int j) const { return ws_.fw[size_t(j)] - ws_.fw[size_t(i)]; }
  /// Cost of the same path walked backwards (ord[j] -> ... -> ord[i]).
  [[nodiscard]] int64_t bwd(int i, int j) const { return ws_.bw[size_t(j)] - ws_.bw[size_t(i)]; }

  void refresh() {
    auto& pos = ws_.order_pos;
    for (int i = 0; i < n_; ++i) pos[size_t(ord_[size_t(i)])] = i;
    ws_.fw[0] = ws_.bw[0] = 0;
    for (int p = 0; p + 1 < 2 * n_; ++p) {
      const int a = at(p), b = at(p + 1 >= 2 * n_ ? 0 : p + 1);
      ws_.fw[size_t(p) + 1] = ws_.fw[size_t(p)] + cost(a, b);
      ws_.bw[size_t(p) + 1] = ws_.bw[size_t(p)] + cost(b, a);
    }
  }
  void touched(int x) {
    ws_.push_city(x);
    ws_.activate(x);
    ws_.activate(x + n_);
  }

  /// 2-opt moves that add an arc from u's candidates: u -> c (u = a) and
  /// b -> u (u = d).
  bool two_opt(int u) {
    const auto& pos = ws_.order_pos;
    const int k = ws_.k;
    {  // a = u: new arc a -> c, c an out-candidate of a
      const int pa = pos[size_t(u)];
      const int i = pa + 1 == n_ ? 0 : pa + 1;
      const int b = ord_[size_t(i)];
      const int64_t ab = cost(u, b);
      const int* cl = ws_.cand.data() + size_t(u + n_) * k;
      for (int r = 0; r < k && cl[r] >= 0; ++r) {
        const int c = cl[r];
        if (c == b) continue;
        int j = pos[size_t(c)];
        if (j < i) j += n_;
        const int d = at(j + 1);
        const int64_t delta = cost(u, c) + cost(b, d) - ab - cost(c, d) + bwd(i, j) - fwd(i, j);
        if (delta < 0) return apply_reversal(i, j);
      }
    }
    {  // d = u: new arc b -> d, b an in-candidate of d
      const int pd = pos[size_t(u)];
      const int pc = pd == 0 ? n_ - 1 : pd - 1;
      const int c = ord_[size_t(pc)];
      const int64_t cd = cost(c, u);
      const int* cl = ws_.cand.data() + size_t(u) * k;  // twins b+n: arcs b -> d
      for (int r = 0; r < k && cl[r] >= 0; ++r) {
        const int b = cl[r] - n_;
        if (b == c) continue;
        const int i = pos[size_t(b)];
        const int a = at(i == 0 ? n_ - 1 : i - 1);
        if (a == u) continue;
        int j = pc;
        if (j < i) j += n_;
        const int64_t delta = cost(a, c) + cost(b, u) - cost(a, b) - cd + bwd(i, j) - fwd(i, j);
        if (delta < 0) return apply_reversal(i, j);
      }
    }
    return false;
  }

  /// Reverses the path at positions i..j (j < i + n) in place.
  bool apply_reversal(int i, int j) {
    const int a = at(i == 0 ? n_ - 1 : i - 1), b = at(i), c = at(j), d = at(j + 1);
    for (int lo = i, hi = j; lo < hi; ++lo, --hi) {
      const int pl = lo >= n_ ? lo - n_ : lo, ph = hi >= n_ ? hi - n_ : hi;
      std::swap(ord_[size_t(pl)], ord_[size_t(ph)]);
    }
    refresh();
    touched(a), touched(b), touched(c), touched(d);
    return true;
  }

  /// Reversed Or-opt moves of the paths of 2..kOrOptMaxLen cities that start
  /// or end at u.
  bool or_opt(int u) {
    const int pu = ws_.order_pos[size_t(u)];
    for (int len = 2; len <= kOrOptMaxLen && len + 3 <= n_; ++len) {
      for (int end = 0; end < 2; ++end) {
        int ps = end ? pu - len + 1 : pu;
        if (ps < 0) ps += n_;
        if (try_segment(ps, len)) return true;
      }
    }
    return false;
  }

  /// Moves the path at positions ps..ps+len-1, reversed, between x and y =
  /// succ(x) where x -> e or s -> y is a candidate arc.
  bool try_segment(int ps, int len) {
    const auto& pos = ws_.order_pos;
    const int k = ws_.k;
    const int pe = ps + len - 1;
    const int s = at(ps), e = at(pe), p = at(ps == 0 ? n_ - 1 : ps - 1), q = at(pe + 1);
    // No pruning on remove_gain: the reversed path may be cheaper inside.
    const int64_t remove_gain = cost(p, s) + cost(e, q) - cost(p, q);
    const int64_t flip = bwd(ps, pe) - fwd(ps, pe);  // extra cost of walking it reversed
    auto in_segment = [&](int v) {
      int d = pos[size_t(v)] - ps;
      if (d < 0) d += n_;
      return d < len;
    };
    int best_x = -1;
    int64_t best_add = remove_gain;
    auto consider = [&](int x) {
      if (x == p || in_segment(x)) return;  // x == p: an in-place reversal (2-opt)
      const int y = at(pos[size_t(x)] + 1);
      const int64_t add = cost(x, e) + cost(s, y) - cost(x, y) + flip;
      if (add < best_add) best_add = add, best_x = x;
    };
    const int* in_e = ws_.cand.data() + size_t(e) * k;        // twins x+n: arcs x -> e
    const int* out_s = ws_.cand.data() + size_t(s + n_) * k;  // cities y: arcs s -> y
    for (int r = 0; r < k; ++r) {
      if (in_e[r] >= 0) consider(in_e[r] - n_);
      if (out_s[r] >= 0 && !in_segment(out_s[r])) {
        const int py = pos[size_t(out_s[r])];
        consider(at(py == 0 ? n_ - 1 : py - 1));
      }
    }
    if (best_x < 0) return false;
    // New cyclic order: q .. x, the path reversed, y .. p.
    auto& tmp = ws_.tmp_order;
    int w = 0;
    for (int pv = pe + 1;; ++pv) {
      const int v = at(pv >= 2 * n_ ? pv - 2 * n_ : pv);
      tmp[size_t(w++)] = v;
      if (v == best_x) break;
    }
    for (int l = 0; l < len; ++l) tmp[size_t(w++)] = at(pe - l);
    const int y = at(pos[size_t(best_x)] + 1);
    for (int pv = pos[size_t(y)]; w < n_; ++pv) tmp[size_t(w++)] = at(pv >= n_ ? pv - n_ : pv);
    std::copy(tmp.begin(), tmp.begin() + n_, ord_.begin());
    refresh();
    touched(p), touched(s), touched(e), touched(q), touched(best_x), touched(y);
    return true;
  }

  AtspWorkspace& ws_;
  std::vector<int>& ord_;
  const int n_;
};

bool order_search(AtspWorkspace& ws, std::vector<int>& ord, int64_t& length) {
  return OrderSearch(ws, ord).run(length);
}

/// Greedy initial tour from a random city along alpha-nearest candidate arcs.
void initial_order(AtspWorkspace& ws, std::vector<int>& ord) {
  const int n = ws.n;
  std::fill(ws.visited.begin(), ws.visited.end(), 0);
  int u = ws.rng.below(n);
  for (int step = 0; step < n; ++step) {
    ord[step] = u;
    ws.visited[u] = 1;
    if (step + 1 == n) break;
    int next = -1;
    const int* cu = ws.cand.data() + size_t(u + n) * ws.k;
    for (int r = 0; r < ws.k && cu[r] >= 0; ++r)
      if (!ws.visited[cu[r]]) {
        next = cu[r];
        break;
      }
    if (next < 0) {
      int64_t best = std::numeric_limits<int64_t>::max();
      for (int j = 0; j < n; ++j)
        if (!ws.visited[j] && ws.c[size_t(u) * n + j] < best) best = ws.c[size_t(u) * n + j], next = j;
    }
    u = next;
  }
}

/// Double-bridge kick (A B C D -> B A D C, no reversal: valid for the ATSP)
/// on three short consecutive segments starting at a random position.
void double_bridge(AtspWorkspace& ws, std::vector<int>& ord) {
  const int n = ws.n;
  const int max_len = std::max(1, std::min(30, (n - 1) / 3));
  const int l1 = 1 + ws.rng.below(max_len), l2 = 1 + ws.rng.below(max_len), l3 = 1 + ws.rng.below(max_len);
  const int start = ws.rng.below(n);
  auto& tmp = ws.tmp_order;
  auto at = [&](int p) { return ord[p % n]; };
  // Rotated: A = [0,l1), B = [l1,l1+l2), C = [l1+l2, l1+l2+l3), D = rest.
  int w = 0;
  for (int i = l1; i < l1 + l2; ++i) tmp[w++] = at(start + i);
  for (int i = 0; i < l1; ++i) tmp[w++] = at(start + i);
  for (int i = l1 + l2 + l3; i < n; ++i) tmp[w++] = at(start + i);
  for (int i = l1 + l2; i < l1 + l2 + l3; ++i) tmp[w++] = at(start + i);
  const int marks[8] = {
      at(start),           at(start + l1 - 1),           at(start + l1),           at(start + l1 + l2 - 1),
      at(start + l1 + l2), at(start + l1 + l2 + l3 - 1), at(start + l1 + l2 + l3), at(start + n - 1)};
  std::copy(tmp.begin(), tmp.begin() + n, ord.begin());
  for (int r = 0; r < 8; ++r) {  // heads of new arcs: in-nodes; tails: out-nodes
    const int m = marks[r];
    ws.activate(r % 2 == 0 ? m : m + n);
    ws.push_city(m);
  }
}

}  // namespace

namespace internal {

int64_t atsp_order_search(const CostMatrix& costs, std::vector<int>& order) {
  const int n = costs.size();
  TRAVEXPLORER_ASSERT(n >= 2 && int(order.size()) == n, "atsp_order_search needs a tour of n >= 2");
  AtspWorkspace ws;
  ws.setup(costs, 0, n - 1, 1);
  ws.cand.assign(size_t(ws.nn) * ws.k, -1);
  for (int x = 0; x < n; ++x) {  // every arc is a candidate
    int r_in = 0, r_out = 0;
    for (int y = 0; y < n; ++y) {
      if (y == x) continue;
      ws.cand[size_t(x) * ws.k + r_in++] = y + n;   // arcs y -> x
      ws.cand[size_t(x + n) * ws.k + r_out++] = y;  // arcs x -> y
    }
  }
  std::copy(order.begin(), order.end(), ws.order.begin());
  int64_t length = ws.order_length(ws.order);
  for (int x = 0; x < n; ++x) ws.push_city(x);
  order_search(ws, ws.order, length);
  std::copy(ws.order.begin(), ws.order.end(), order.begin());
  return length;
}

double atsp_one_tree_bound(const CostMatrix& costs, std::span<const double> pi) {
  const int n = costs.size();
  TRAVEXPLORER_ASSERT(n >= 3 && int(pi.size()) == 2 * n, "atsp_one_tree_bound needs n >= 3, 2n penalties");
  AtspWorkspace ws;
  ws.setup(costs, 0, 2, 1);
  std::copy(pi.begin(), pi.end(), ws.pi.begin());
  return ws.one_tree();
}

}  // namespace internal

AtspSolver::AtspSolver(Config config) : config_(config), ws_(std::make_unique<internal::AtspWorkspace>()) {
  ensure_valid(config_);
}
AtspSolver::~AtspSolver() = default;
AtspSolver::AtspSolver(AtspSolver&&) noexcept = default;
AtspSolver& AtspSolver::operator=(AtspSolver&&) noexcept = default;

namespace {
/// t + seconds; no deadline (the clock's maximum) for an infinite budget.
Clock::time_point deadline_after(Clock::time_point t, double seconds) {
  if (!std::isfinite(seconds)) return Clock::time_point::max();
  return t + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}
}  // namespace

AtspResult AtspSolver::solve(const CostMatrix& costs) {
  const auto t_start = Clock::now();
  const auto deadline = deadline_after(t_start, config_.time_limit_s);
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t_start).count(); };
  const int n = costs.size();
  TRAVEXPLORER_ASSERT(n >= 1, "AtspSolver::solve needs n >= 1");
  constexpr int64_t kLimit = int64_t(1) << 40;
  int64_t min_cost = std::numeric_limits<int64_t>::max();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const int64_t v = costs(i, j);
      if (v > kLimit || v < -kLimit)
        throw InputError("", 0, "AtspSolver",
                         "cost (" + std::to_string(i) + ", " + std::to_string(j) + ") = " + std::to_string(v) +
                             " is outside +-2^40");
      min_cost = std::min(min_cost, v);
    }

  AtspResult result;
  if (n <= 2) {
    result.tour = n == 1 ? std::vector<int>{0} : std::vector<int>{0, 1};
    result.length = tour_length(costs, result.tour);
    result.lower_bound = result.length;
    result.proven_optimal = result.exact = true;
    result.time_s = elapsed();
    return result;
  }
  if (n <= config_.exact_max_n) {
    result = held_karp(costs);
    result.time_s = elapsed();
    return result;
  }
  if (n == 3) {  // two tours only
    const std::vector<int> a{0, 1, 2}, b{0, 2, 1};
    const int64_t la = tour_length(costs, a), lb = tour_length(costs, b);
    result.tour = la <= lb ? a : b;
    result.length = std::min(la, lb);
    result.lower_bound = result.length;
    result.proven_optimal = result.exact = true;
    result.time_s = elapsed();
    return result;
  }

  auto& ws = *ws_;
  ws.setup(costs, min_cost, std::min(config_.candidates, n - 1), config_.max_depth);
  // Held-Karp ascent: at most 40% of the budget (better candidates and an
  // earlier proof of optimality pay for it on 50-node instances).
  const auto t_ascent = Clock::now();
  const auto ascent_deadline = deadline_after(t_ascent, 0.4 * config_.time_limit_s);
  const int ascent_iters = config_.ascent_max_iterations > 0 ? config_.ascent_max_iterations : 4 * ws.nn;
  const double bound_shifted = ws.ascent(ascent_iters, ascent_deadline);
  ws.build_candidates();
  result.ascent_time_s = std::chrono::duration<double>(Clock::now() - t_ascent).count();
  const int64_t bound =
      int64_t(std::ceil(bound_shifted - 1e-6 - 1e-9 * std::abs(bound_shifted))) + int64_t(n) * min_cost;
  result.lower_bound = bound;
  const int64_t shift_total = int64_t(n) * min_cost;
  const int64_t stop_at = std::max(bound, config_.target_length);

  const int max_trials = config_.max_trials > 0 ? config_.max_trials : std::max(100, 10 * n);
  int64_t best_len = std::numeric_limits<int64_t>::max();
  // LK on the symmetric tour alternating with the order search (reversal
  // moves) until neither improves.
  auto local_search = [&](std::vector<int>& ord) {
    for (int round = 0; round < 8; ++round) {
      lin_kernighan(ws, config_.max_depth);
      ws.tour_to_order(ord);
      int64_t len = ws.length;
      if (!order_search(ws, ord, len)) break;
      ws.length = len;
      ws.order_to_tour(ord);
    }
    ws.clear_queue();
    ws.clear_city_queue();
  };
  auto activate_all = [&] {
    for (int u = 0; u < ws.nn; ++u) ws.activate(u);
    for (int x = 0; x < n; ++x) ws.push_city(x);
  };
  bool done = false;
  for (int run = 0; run < config_.runs && !done; ++run) {
    ws.rng.reseed(config_.seed * 0x9E3779B97F4A7C15ull + uint64_t(run));
    ++result.runs;
    initial_order(ws, ws.cur_order);
    ws.order_to_tour(ws.cur_order);
    ws.length = ws.order_length(ws.cur_order);
    activate_all();
    local_search(ws.cur_order);
    int64_t cur_len = ws.length;
    if (cur_len < best_len) best_len = cur_len, ws.best_order = ws.cur_order;
    if (best_len + shift_total <= stop_at) break;
    // Each run gets an equal share of the remaining time.
    const double run_budget = std::max(0.0, config_.time_limit_s - elapsed()) / double(config_.runs - run);
    const auto run_deadline = deadline_after(Clock::now(), run_budget);
    // Kicks from the current tour; after `stall` kicks without a strict
    // improvement the walk restarts from a random tour (tiny instances have
    // too few distinct kicks to leave a deep local optimum otherwise).
    const int stall = std::max(10, 2 * n);
    int since_improvement = 0;
    // A kick starts only if one of the mean duration so far still fits, so
    // the budget is kept rather than overrun by the last kick.
    const auto kicks_start = Clock::now();
    const auto stop_at_time = std::min(run_deadline, deadline);
    for (int trial = 0; trial < max_trials; ++trial) {
      const auto now = Clock::now();
      if (trial > 0 && now + (now - kicks_start) / trial > stop_at_time) break;
      if (now > stop_at_time) break;
      ++result.trials;
      const bool restart = since_improvement >= stall;
      if (restart) {
        for (int i = 0; i < n; ++i) ws.order[i] = i;
        for (int i = n - 1; i > 0; --i) std::swap(ws.order[i], ws.order[ws.rng.below(i + 1)]);
        activate_all();
        since_improvement = 0;
      } else {
        ws.order = ws.cur_order;
        double_bridge(ws, ws.order);
      }
      ws.order_to_tour(ws.order);
      ws.length = ws.order_length(ws.order);
      local_search(ws.order);
      ++since_improvement;
      if (restart || ws.length <= cur_len) {
        if (ws.length < cur_len) since_improvement = 0;
        cur_len = ws.length;
        ws.cur_order.swap(ws.order);
        if (cur_len < best_len) {
          best_len = cur_len;
          ws.best_order = ws.cur_order;
          if (best_len + shift_total <= stop_at) {
            done = true;
            break;
          }
        }
      }
    }
  }
  {  // final polish of the best tour by the order search
    for (int x = 0; x < n; ++x) ws.push_city(x);
    int64_t len = best_len;
    if (order_search(ws, ws.best_order, len)) best_len = len;
    ws.clear_queue();
    ws.clear_city_queue();
  }
  result.tour = rotate_to_start(ws.best_order, 0);
  result.length = tour_length(costs, result.tour);
  TRAVEXPLORER_ASSERT(result.length == best_len + shift_total, "ATSP tour length bookkeeping");
  result.proven_optimal = result.length <= bound;
  result.time_s = elapsed();
  return result;
}

}  // namespace travexplorer
