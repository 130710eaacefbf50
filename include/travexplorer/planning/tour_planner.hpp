#pragma once
/// TourPlanner: the chain of exploration of Sec. V-A. From a candidate pool
/// X = {x_r} u O u F it activates one subset A lexicographically (Eq. A:
/// O_tar if non-empty, else F if non-empty, else O_stair), builds the open-tour
/// matrix C_G (c_rr = 0, c_Ar = 0, C_AA(i, j) = J_geo(v_i, v_j) + J_front(v_j),
/// c_rA(j) = J_geo(x_r, v_j) + J_front(v_j)), solves it with AtspSolver and
/// returns the visiting order, the next goal and the 3-D path to it.
///
/// Candidates are a plain struct so the explorer can fill the pool from the
/// frontier manager and the instance map. Rows of J_geo are cached per
/// candidate id (see docs/planning.md for the invalidation rule).

#include <cstdint>
#include <optional>
#include <span>
#include <unordered_map>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/planning/atsp.hpp"
#include "travexplorer/planning/path_search.hpp"

namespace travexplorer {

/// Which set of the pool a candidate belongs to (Sec. V-A).
enum class CandidateKind : uint8_t {
  TargetObject = 0,       ///< O_tar: a reliable target-object instance
  StairLandmark = 1,      ///< O_stair: a stair-entry landmark
  GeometricFrontier = 2,  ///< F_g
  SemanticFrontier = 3,   ///< F_s
};

/// One navigation candidate of the pool.
struct Candidate {
  uint64_t id = 0;         ///< stable across replans (frontier / instance id); unique in a pool
  CandidateKind kind = CandidateKind::GeometricFrontier;
  VoxelIndex goal;         ///< goal voxel on M_trav (snapped to the nearest traversable voxel)
  double utility = 0.0;    ///< semantic utility u in [0, 1] (ValueMap); used for frontiers
};

/// The subset A activated by Eq. A.
enum class ActiveSet : uint8_t { None = 0, TargetObjects = 1, Frontiers = 2, StairLandmarks = 3 };

/// TourPlanner settings. The paper fixes only 0 <= lambda_g < lambda_s.
struct TourPlannerConfig {
  double lambda_g_m = 0.0;      ///< J_front of a geometric frontier (metres of path)
  double lambda_s_m = 2.0;      ///< J_front of a semantic frontier
  /// Value guidance: J_front(v) = lambda_kind + lambda_value (1 - u(v)) for frontiers.
  double lambda_value_m = 1.0;
  AtspConfig atsp = [] {
    AtspConfig c;
    c.time_limit_s = 0.05;
    return c;
  }();
  /// Names the bad field, e.g. "TourPlanner.lambda_s_m: must be > lambda_g_m ...".
  [[nodiscard]] Validation validate() const;
};

/// Output of one replan.
struct TourPlan {
  ActiveSet active = ActiveSet::None;
  std::vector<size_t> order;           ///< pool indices of A in visiting order
  std::optional<size_t> next;          ///< pool index of the next goal (reachable), if any
  std::optional<VoxelPath> path;       ///< 3-D path from the robot to the next goal
  std::vector<uint32_t> robot_cost_mm; ///< J_geo(x_r, v) per entry of `order`
  int64_t tour_cost_mm = 0;            ///< cost of the open tour (C_G units, mm)
  size_t rows_computed = 0;            ///< candidate rows searched this replan
  size_t rows_reused = 0;              ///< candidate rows served from the cache
};

/// Chain-of-exploration planner. Not thread-safe. Keeps the ATSP solver and
/// the J_geo cache between replans.
class TourPlanner {
 public:
  using Config = TourPlannerConfig;
  /// Throws ConfigError on an invalid config.
  explicit TourPlanner(const Config& config = Config{});

  /// Lexicographic activation (Eq. A): fills `active` with the pool indices of
  /// A and returns which set it is.
  static ActiveSet activate(std::span<const Candidate> pool, std::vector<size_t>& active);
  /// J_front(v) in mm: lambda_kind + lambda_value (1 - u) for frontiers, 0 otherwise.
  [[nodiscard]] int64_t front_cost_mm(const Candidate& c) const;

  /// One replan from the robot's support voxel (snapped to M_trav). Asserts
  /// unique ids and utilities in [0, 1]. Without a reachable robot voxel every
  /// J_geo(x_r, .) is M_inf and `next` is empty.
  const TourPlan& plan(PathSearch& search, const VoxelIndex& robot_voxel, std::span<const Candidate> pool);

  /// J_geo(from, to) in mm from the cache as last validated, if present.
  [[nodiscard]] std::optional<uint32_t> cached_cost(uint64_t from_id, uint64_t to_id) const;
  /// Forgets every cached row.
  void clear_cache() { rows_.clear(); }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  struct Entry {
    VoxelIndex target;  // snapped target voxel the cost belongs to
    uint32_t cost_mm;
  };
  struct Row {
    VoxelIndex source;      // snapped source voxel
    bool source_ok = false; // source snapped to a node
    uint64_t version = 0;   // PathSearch::version() the entries are valid for
    std::unordered_map<uint64_t, Entry> to;
  };
  void validate_row(const PathSearch& search, Row& row) const;

  Config config_;
  AtspSolver solver_;
  std::unordered_map<uint64_t, Row> rows_;
  TourPlan plan_;
  std::vector<size_t> active_;
  std::vector<int32_t> nodes_;
  std::vector<uint32_t> costs_;
};

}  // namespace travexplorer
