#include "travexplorer/sim/nav_graph.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <queue>
#include <string>

namespace travexplorer::sim {

Validation NavGraphConfig::validate() const {
  if (!(resolution_m >= 0.02 && resolution_m <= 0.5))
    return ConfigIssue{"NavGraphConfig.resolution_m",
                       "must be in [0.02, 0.5] (got " + std::to_string(resolution_m) + ")"};
  if (!(slope_window_m >= 0 && slope_window_m <= 2.0))
    return ConfigIssue{"NavGraphConfig.slope_window_m",
                       "must be in [0, 2] (got " + std::to_string(slope_window_m) + ")"};
  if (max_levels < 1 || max_levels > 1024)
    return ConfigIssue{"NavGraphConfig.max_levels", "must be in [1, 1024] (got " + std::to_string(max_levels) + ")"};
  return std::nullopt;
}

NavGraph::NavGraph(const Agent& agent, const Config& config) : config_(config) {
  ensure_valid(config_);
  const double res = config_.resolution_m;
  max_climb_m_ = agent.config().body.max_climb_m;
  const Box3 bounds = agent.tracer().scene().bounds();
  if (bounds.isEmpty()) {
    column_start_ = {0};
    edge_start_ = {0};
    return;
  }
  i0_ = int(std::floor(bounds.min().x() / res));
  j0_ = int(std::floor(bounds.min().y() / res));
  ni_ = int(std::floor(bounds.max().x() / res)) - i0_ + 1;
  nj_ = int(std::floor(bounds.max().y() / res)) - j0_ + 1;
  const double cos_slope = std::cos(agent.config().body.max_slope_deg * std::numbers::pi / 180.0);
  const double z_top = bounds.max().z() + 1.0;
  const RayTracer& tracer = agent.tracer();
  column_start_.assign(size_t(ni_) * nj_ + 1, 0);
  for (int j = j0_; j < j0_ + nj_; ++j) {
    for (int i = i0_; i < i0_ + ni_; ++i) {
      const double x = (i + 0.5) * res, y = (j + 0.5) * res;
      double z = z_top;
      std::vector<double> levels;
      for (int k = 0; k < config_.max_levels; ++k) {
        const auto hit = tracer.cast(Vec3(x, y, z), Vec3(0, 0, -1), 0.0, z - bounds.min().z() + 1.0);
        if (!hit) break;
        const double h = hit->point.z();
        if (hit->normal.z() >= cos_slope) levels.push_back(h);
        z = h - 1e-3;
      }
      std::sort(levels.begin(), levels.end());
      for (double h : levels) {
        const auto s = agent.support_height(x, y, h);
        if (!s || std::abs(*s - h) > 1e-4) continue;  // covered by a surface just above
        const Vec3 p(x, y, h);
        if (agent.body_collides(p)) continue;
        positions_.push_back(p);
      }
      column_start_[column_index(i, j) + 1] = int(positions_.size());
    }
  }
  // Edges to the 8 neighbours within max_climb; the support under the midpoint
  // must be continuous too (no gap between the two columns).
  std::vector<std::vector<std::pair<int, float>>> adj(positions_.size());
  // Neighbour of each node in each of the 8 directions (e and e + 4 = -e), -1 if none.
  std::vector<std::array<int, 8>> nb(positions_.size());
  for (auto& a : nb) a.fill(-1);
  const int di[4] = {1, 0, 1, 1}, dj[4] = {0, 1, 1, -1};
  for (int j = j0_; j < j0_ + nj_; ++j) {
    for (int i = i0_; i < i0_ + ni_; ++i) {
      const int c = column_index(i, j);
      for (int e = 0; e < 4; ++e) {
        const int in = i + di[e], jn = j + dj[e];
        if (in < i0_ || in >= i0_ + ni_ || jn < j0_ || jn >= j0_ + nj_) continue;
        const int cn = column_index(in, jn);
        for (int a = column_start_[c]; a < column_start_[c + 1]; ++a) {
          for (int b = column_start_[cn]; b < column_start_[cn + 1]; ++b) {
            const Vec3& pa = positions_[a];
            const Vec3& pb = positions_[b];
            if (std::abs(pa.z() - pb.z()) > max_climb_m_ + 1e-5) continue;
            const Vec3 mid = 0.5 * (pa + pb);
            const auto s = agent.support_height(mid.x(), mid.y(), pa.z());
            if (!s || std::abs(*s - pb.z()) > max_climb_m_ + 1e-5) continue;
            if (e >= 2) {  // diagonal: both orthogonal corners must carry the body too
              bool ok = true;
              for (const Vec3& corner : {Vec3(pb.x(), pa.y(), 0), Vec3(pa.x(), pb.y(), 0)}) {
                const auto sc = agent.support_height(corner.x(), corner.y(), pa.z());
                ok = ok && sc && std::abs(*sc - pb.z()) <= max_climb_m_ + 1e-5 &&
                     !agent.body_collides(Vec3(corner.x(), corner.y(), *sc));
              }
              if (!ok) continue;
            }
            // Several levels may connect; keep the nearest in height per direction.
            if (nb[a][e] < 0 || std::abs(positions_[nb[a][e]].z() - pa.z()) > std::abs(pb.z() - pa.z())) nb[a][e] = b;
            if (nb[b][e + 4] < 0 || std::abs(positions_[nb[b][e + 4]].z() - pb.z()) > std::abs(pa.z() - pb.z()))
              nb[b][e + 4] = a;
          }
        }
      }
    }
  }
  // Edge length: horizontal length times sqrt(1 + slope^2), the slope being
  // the height change over a window of +-slope_window_m along the edge's
  // direction. A flight of stairs thus costs its sloped length (as on a
  // navmesh) instead of one sqrt(res^2 + riser^2) jump per riser.
  const int k_win = int(std::lround(config_.slope_window_m / res));
  for (size_t a = 0; a < positions_.size(); ++a) {
    for (int e = 0; e < 4; ++e) {
      const int b = nb[a][e];
      if (b < 0) continue;
      int back = int(a), fwd = b, steps = 1;
      for (int k = 0; k < k_win; ++k) {
        if (nb[back][e + 4] >= 0) {
          back = nb[back][e + 4];
          ++steps;
        }
        if (nb[fwd][e] >= 0) {
          fwd = nb[fwd][e];
          ++steps;
        }
      }
      const double dxy = (positions_[b] - positions_[a]).head<2>().norm();
      const double slope = (positions_[fwd].z() - positions_[back].z()) / (steps * dxy);
      const float len = float(dxy * std::sqrt(1.0 + slope * slope));
      adj[a].emplace_back(b, len);
      adj[b].emplace_back(int(a), len);
    }
  }
  edge_start_.assign(positions_.size() + 1, 0);
  for (size_t n = 0; n < adj.size(); ++n) edge_start_[n + 1] = edge_start_[n] + int(adj[n].size());
  edge_to_.reserve(edge_start_.back());
  edge_len_.reserve(edge_start_.back());
  for (const auto& list : adj)
    for (const auto& [to, len] : list) {
      edge_to_.push_back(to);
      edge_len_.push_back(len);
    }
  // Connected components by BFS.
  component_.assign(positions_.size(), -1);
  int label = 0;
  std::vector<int> stack;
  for (size_t s = 0; s < positions_.size(); ++s) {
    if (component_[s] >= 0) continue;
    component_[s] = label;
    stack.push_back(int(s));
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      for (int e = edge_start_[n]; e < edge_start_[n + 1]; ++e)
        if (component_[edge_to_[e]] < 0) {
          component_[edge_to_[e]] = label;
          stack.push_back(edge_to_[e]);
        }
    }
    ++label;
  }
}

std::vector<std::pair<int, double>> NavGraph::neighbours(int n) const {
  TRAVEXPLORER_ASSERT(n >= 0 && size_t(n) < positions_.size(), "node out of range");
  std::vector<std::pair<int, double>> out;
  for (int e = edge_start_[n]; e < edge_start_[n + 1]; ++e) out.emplace_back(edge_to_[e], edge_len_[e]);
  return out;
}

std::optional<int> NavGraph::nearest_node(const Vec3& p, double max_distance_m) const {
  if (positions_.empty()) return std::nullopt;
  const double res = config_.resolution_m;
  const int ci = int(std::floor(p.x() / res)), cj = int(std::floor(p.y() / res));
  const int rad = int(std::ceil(max_distance_m / res));
  std::optional<int> best;
  double best_d = max_distance_m;
  for (int j = cj - rad; j <= cj + rad; ++j) {
    for (int i = ci - rad; i <= ci + rad; ++i) {
      if (i < i0_ || i >= i0_ + ni_ || j < j0_ || j >= j0_ + nj_) continue;
      const int c = column_index(i, j);
      for (int n = column_start_[c]; n < column_start_[c + 1]; ++n) {
        if (std::abs(positions_[n].z() - p.z()) > max_climb_m_ + 1e-5) continue;
        const double d = (positions_[n] - p).norm();
        if (d <= best_d) {
          best_d = d;
          best = n;
        }
      }
    }
  }
  return best;
}

std::vector<double> NavGraph::distances_from(const std::vector<int>& sources, std::vector<int>* nearest_source) const {
  std::vector<double> dist(positions_.size(), kUnreachable);
  std::vector<int> owner;
  if (nearest_source) owner.assign(positions_.size(), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (size_t k = 0; k < sources.size(); ++k) {
    const int s = sources[k];
    TRAVEXPLORER_ASSERT(s >= 0 && size_t(s) < positions_.size(), "source out of range");
    dist[s] = 0;
    if (nearest_source) owner[s] = int(k);
    queue.emplace(0.0, s);
  }
  while (!queue.empty()) {
    const auto [d, n] = queue.top();
    queue.pop();
    if (d > dist[n]) continue;
    for (int e = edge_start_[n]; e < edge_start_[n + 1]; ++e) {
      const double nd = d + edge_len_[e];
      if (nd < dist[edge_to_[e]]) {
        dist[edge_to_[e]] = nd;
        if (nearest_source) owner[edge_to_[e]] = owner[n];
        queue.emplace(nd, edge_to_[e]);
      }
    }
  }
  if (nearest_source) *nearest_source = std::move(owner);
  return dist;
}

double NavGraph::geodesic_distance(const Vec3& a, const Vec3& b) const {
  const auto na = nearest_node(a), nb = nearest_node(b);
  if (!na || !nb) return kUnreachable;
  const std::vector<double> d = distances_from({*nb});
  if (!std::isfinite(d[*na])) return kUnreachable;
  return d[*na] + (a - positions_[*na]).norm() + (b - positions_[*nb]).norm();
}

}  // namespace travexplorer::sim
