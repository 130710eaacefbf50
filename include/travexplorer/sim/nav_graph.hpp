#pragma once
/// Ground-truth navigability graph over support surfaces: a 2-D grid of
/// columns, every column holding the support levels found with downward rays
/// where the agent's body fits; edges join 8-neighbour nodes whose heights
/// differ by at most max_climb. Geodesic distances span floors (stairs).

#include <limits>
#include <optional>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/agent.hpp"

namespace travexplorer::sim {

/// Settings of NavGraph.
struct NavGraphConfig {
  double resolution_m = 0.1;  ///< grid spacing; column (i, j) samples ((i+0.5)r, (j+0.5)r)
  int max_levels = 32;        ///< surfaces examined per column, top to bottom
  /// Half-width of the window over which an edge's slope is measured; edge
  /// length = horizontal length * sqrt(1 + slope^2). 0 measures each edge alone.
  double slope_window_m = 0.4;
  [[nodiscard]] Validation validate() const;
};

/// Navigable support points and their connectivity under the agent's rules
/// (Agent::support_height, Agent::body_collides). Immutable after construction.
class NavGraph {
 public:
  using Config = NavGraphConfig;
  static constexpr double kUnreachable = std::numeric_limits<double>::infinity();

  /// Samples the whole scene of `agent`'s ray tracer. Cost grows with the
  /// footprint area / resolution^2 times the number of levels.
  explicit NavGraph(const Agent& agent, const Config& config = Config());

  [[nodiscard]] size_t num_nodes() const { return positions_.size(); }
  /// Support point of node n (z = height of the walking surface).
  [[nodiscard]] const Vec3& position(int n) const { return positions_[n]; }
  [[nodiscard]] const std::vector<Vec3>& positions() const { return positions_; }
  /// Neighbours of node n with edge lengths (slope-corrected, see NavGraphConfig).
  [[nodiscard]] std::vector<std::pair<int, double>> neighbours(int n) const;
  /// Nearest node within `max_distance_m` (3-D) whose height is within max_climb of p.z.
  [[nodiscard]] std::optional<int> nearest_node(const Vec3& p, double max_distance_m = 0.3) const;
  /// Multi-source Dijkstra: geodesic distance of every node to the nearest source
  /// (kUnreachable where none is reachable).
  /// When `nearest_source` is given it receives, per node, the index into
  /// `sources` of the nearest source (-1 where unreachable).
  [[nodiscard]] std::vector<double> distances_from(const std::vector<int>& sources,
                                                   std::vector<int>* nearest_source = nullptr) const;
  /// Geodesic distance between two points (each snapped to its nearest node,
  /// the snapping offsets added); kUnreachable when either is off the graph.
  [[nodiscard]] double geodesic_distance(const Vec3& a, const Vec3& b) const;
  /// Component label of every node (connected components of the graph).
  [[nodiscard]] const std::vector<int>& components() const { return component_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  [[nodiscard]] int column_index(int i, int j) const { return (j - j0_) * ni_ + (i - i0_); }
  Config config_;
  double max_climb_m_ = 0.2;
  int i0_ = 0, j0_ = 0, ni_ = 0, nj_ = 0;
  std::vector<Vec3> positions_;
  std::vector<int> column_start_;  // CSR: nodes of column c are [column_start_[c], column_start_[c+1])
  std::vector<int> edge_start_;    // CSR adjacency
  std::vector<int> edge_to_;
  std::vector<float> edge_len_;
  std::vector<int> component_;
};

}  // namespace travexplorer::sim
