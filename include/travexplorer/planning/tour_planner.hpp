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
/// candidate id (see docs/planning.md for the invalidation rule) in flat
/// storage: each id owns a slot of an open-addressing table, row r of a
/// slot-by-slot entry matrix holds J_geo(slot r -> every slot), and every
/// buffer is reused, so a replan allocates nothing in TourPlanner once the
/// pool size has been seen (the ATSP solver's own work buffers aside). A
/// searched row also fills its column (J_geo(j, i) = J_geo(i, j) + pen(j) -
/// pen(i)), so a replan searches one row per new or moved candidate.

#include <cstdint>
#include <optional>
#include <span>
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
/// Name of a candidate kind ("target_object", ...).
[[nodiscard]] const char* to_string(CandidateKind kind);

/// True for F_g and F_s.
[[nodiscard]] inline bool is_frontier(CandidateKind k) {
  return k == CandidateKind::GeometricFrontier || k == CandidateKind::SemanticFrontier;
}

/// One navigation candidate of the pool.
struct Candidate {
  uint64_t id = 0;  ///< stable across replans (frontier / instance id); unique in a pool
  CandidateKind kind = CandidateKind::GeometricFrontier;
  VoxelIndex goal;       ///< goal voxel on M_trav (snapped to the nearest traversable voxel)
  double utility = 0.0;  ///< semantic utility u in [0, 1] (ValueMap); used for frontiers
  uint32_t source = 0;   ///< what it stands for in its set: a frontier id or an instance cluster id
};

/// The subset A activated by Eq. A.
enum class ActiveSet : uint8_t { None = 0, TargetObjects = 1, Frontiers = 2, StairLandmarks = 3 };
/// Name of an active set ("none", "target_objects", ...).
[[nodiscard]] const char* to_string(ActiveSet set);

/// TourPlanner settings. The paper fixes only 0 <= lambda_g < lambda_s.
struct TourPlannerConfig {
  double lambda_g_m = 0.0;  ///< J_front of a geometric frontier (metres of path)
  double lambda_s_m = 2.0;  ///< J_front of a semantic frontier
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
  std::vector<size_t> order;            ///< pool indices of A in visiting order
  std::optional<size_t> next;           ///< pool index of the next goal (reachable), if any
  std::optional<VoxelPath> path;        ///< 3-D path from the robot to the next goal
  std::vector<uint32_t> robot_cost_mm;  ///< J_geo(x_r, v) per entry of `order`
  int64_t tour_cost_mm = 0;             ///< cost of the open tour (C_G units, mm)
  size_t rows_computed = 0;             ///< candidate rows searched this replan (robot row not counted)
  size_t rows_reused = 0;               ///< candidate rows served from the cache (or M_inf: unsnapped source)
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
  void clear_cache();
  /// Number of candidate ids holding a slot (pool members of recent replans).
  [[nodiscard]] size_t cached_ids() const { return used_slots_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  struct Entry {
    VoxelIndex target;  // snapped target voxel the cost belongs to
    uint32_t cost_mm = 0;
    bool valid = false;
  };
  struct Slot {
    uint64_t id = 0;
    bool used = false;
    bool has_row = false;    // the row below describes this source
    bool source_ok = false;  // source snapped to a node
    VoxelIndex source;       // snapped source voxel
    uint64_t version = 0;    // PathSearch::version() the entries are valid for
    uint32_t seen = 0;       // plan stamp of the last replan whose pool held the id
  };
  /// Gives every pool candidate a slot (ids must be unique), dropping stale ones.
  void assign_slots(std::span<const Candidate> pool);
  /// J_geo and the paths from the robot to the active candidates (c_{r,A}).
  void search_robot_row(PathSearch& search, const VoxelIndex& robot_voxel, std::span<const Candidate> pool);
  /// Validates the cached rows C_AA and searches the missing entries.
  void search_rows(PathSearch& search);
  /// One row's missing entries (and their columns, by symmetry).
  void search_row(PathSearch& search, size_t i);
  /// C_G from the cached rows and the robot row (Eq. C_G).
  void fill_matrix(CostMatrix& G, std::span<const Candidate> pool) const;
  /// The reused C_G of m x m.
  CostMatrix& matrix_of_size(int m);
  void validate_row(const PathSearch& search, uint32_t slot);
  [[nodiscard]] int64_t find_slot(uint64_t id) const;
  uint32_t insert_slot(uint64_t id);
  void erase_slot(uint32_t slot);
  void grow(size_t capacity);
  Entry& entry(uint32_t from, uint32_t to) { return entries_[size_t(from) * capacity_ + to]; }

  static constexpr int kMaxCachedMatrix = 64;
  Config config_;
  AtspSolver solver_;
  // id -> slot: linear probing, backward-shift deletion; -1 is empty.
  std::vector<uint64_t> table_keys_;
  std::vector<int32_t> table_slots_;
  std::vector<Slot> slots_;     // capacity_ slots
  std::vector<Entry> entries_;  // capacity_ x capacity_, row = source slot
  std::vector<uint32_t> free_slots_;
  size_t capacity_ = 0;
  size_t used_slots_ = 0;
  uint32_t plan_stamp_ = 0;
  TourPlan plan_;
  std::vector<size_t> active_;
  std::vector<uint32_t> pool_slots_;    // slot of every pool candidate
  std::vector<uint32_t> active_slots_;  // slot of every active candidate
  std::vector<int32_t> nodes_;
  std::vector<uint32_t> costs_;
  std::vector<size_t> missing_;     // a row's entries to search (candidate indices)
  std::vector<int32_t> row_nodes_;  // their goal nodes
  std::vector<uint8_t> row_state_;
  std::vector<VoxelIndex> targets_;  // snapped target voxel per active candidate
  std::vector<int64_t> robot_row_;
  std::vector<uint32_t> robot_geo_;
  std::vector<VoxelPath> robot_paths_;  // robot_paths_[j]: the robot row's path to candidate j
  std::vector<int> order_;
  std::vector<CostMatrix> g_by_size_;  // C_G of each size up to kMaxCachedMatrix
  CostMatrix g_large_;                 // C_G above that size
};

}  // namespace travexplorer
