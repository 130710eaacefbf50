#pragma once
/// CandidatePool: the pool X = O_tar u F u O_stair that the explorer hands to
/// the TourPlanner each step (Sec. V-A), and the memory that decides what may
/// enter it (targets given up, stairs used). The rules, in their order:
///   - O_tar: reliable target instances not given up (a given-up target comes
///     back after failed_target_retry_steps with a fresh goal voxel), best
///     belief gamma * n first, each with a goal voxel;
///   - F: active frontiers snapped to the path graph, ranked by J_geo from the
///     robot (one multi-target search), at most frontier_limit, with the
///     storey rule (off-storey frontiers wait while one on the storey is
///     reachable) or, during a cross-floor transition, only the frontiers off
///     the floor it started from while there are any;
///   - O_stair, only when neither O_tar nor F has a member: reliable stair
///     landmarks, the least used first, except the one being crossed;
///   - F_gap, only when the pool is still empty: active frontiers that the
///     path graph does not reach, each with the reachable voxel nearest to
///     it (within approach_gap_m) as its goal, at most frontier_limit,
///     nearest first: the robot walks to the edge of the gap and looks;
///   - every candidate whose goal is unreachable (J_geo = M_inf) is dropped.
/// Each candidate's `kind` is its role; `source` names the frontier or the
/// instance cluster it stands for, and `id` = candidate_key(kind, source).

#include <cstdint>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/explorer/explorer_policy.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "travexplorer/planning/tour_planner.hpp"
#include "travexplorer/semantics/instance_map.hpp"
#include "travexplorer/semantics/value_map.hpp"

namespace travexplorer {

/// The planner's unique candidate id of `source` in the set `kind`: frontier
/// ids as they are, instance clusters above 2^40 (targets) and 2^41 (stairs).
[[nodiscard]] inline uint64_t candidate_key(CandidateKind kind, uint32_t source) {
  switch (kind) {
    case CandidateKind::TargetObject: return (uint64_t(1) << 40) + source;
    case CandidateKind::StairLandmark: return (uint64_t(2) << 40) + source;
    case CandidateKind::GeometricFrontier:
    case CandidateKind::SemanticFrontier: break;
  }
  return source;
}

/// CandidatePool settings (the explorer's YAML section `explorer`).
struct CandidatePoolConfig {
  /// Most frontiers handed to the tour (nearest first). 10 frontiers plus the
  /// robot stay within Held-Karp's exact range and bound the J_geo rows per step.
  int frontier_limit = 10;
  /// Storey rule (the chain of exploration): frontiers more than this far
  /// above or below the feet are off the robot's storey and wait while one
  /// on it is reachable (0 = no storey rule).
  double floor_first_band_m = 0.6;
  /// During a cross-floor transition only frontiers more than this far above
  /// or below the floor it started from are offered, while there are any.
  double transition_band_m = 0.3;
  /// A target given up as a goal (unreachable goal voxel, alignment failed)
  /// is retried after this many steps, with a fresh goal voxel.
  int failed_target_retry_steps = 100;
  /// Instance goal voxels are recomputed this often (InstanceMap::goal_voxel
  /// scans the footprint's columns: too slow per step); frontier utilities
  /// every goal_refresh_steps / 2 + 1 steps.
  int goal_refresh_steps = 10;
  /// F_gap: a frontier the path graph does not reach is approached when a
  /// reachable voxel lies within this distance (3-D) of it (0 = never).
  double approach_gap_m = 1.5;
  [[nodiscard]] Validation validate() const;
};

/// What the pool needs from the method (ExplorerMethodConfig) and the body.
struct CandidatePoolMethod {
  bool value_map = true;  ///< frontier utility u from the ValueMap (else 0)
  bool stairs = true;     ///< O_stair is offered (semantic traversability on)
  /// frontier2d-value: only goals within max_climb_m of the start floor.
  bool single_floor = false;
  double max_climb_m = 0.2;
};

/// One step's inputs. References must stay valid for the call.
struct PoolInputs {
  const FrontierManager& frontiers;
  const InstanceMap& instances;
  const TraversabilityLayer& trav;
  const VoxelMap& map;
  const ValueMap& value;
  PathSearch& search;
  Vec3 robot_world = Vec3::Zero();
  double start_floor_z_m = 0.0;
  int step = 0;
  TransitionView transition;  ///< ExplorerPolicy::transition_view()
};

/// A frontier as the ranking sees it.
struct RankedFrontier {
  double cost = 0.0;  ///< J_geo(x_r, goal) in mm once ranked (squared distance before)
  double z_m = 0.0;   ///< height of its representative
  uint32_t id = 0;
  size_t index = 0;  ///< caller's index
};

/// The storey rule and the transition filter of F on ranked frontiers, then
/// the frontier_limit nearest (cost, then id). Exposed for tests.
void filter_frontiers(std::vector<RankedFrontier>& frontiers, double robot_z_m, const TransitionView& transition,
                      const CandidatePoolConfig& config);

/// The node that the last search of `search` settled (reachable from its
/// source) nearest to `point_world` (voxel centres, 3-D), if one lies within
/// `max_m`; -1 otherwise (ties: the lowest node id). F_gap's goals.
[[nodiscard]] int32_t nearest_settled_node(const PathSearch& search, const Vec3& point_world, double max_m);

class CandidatePool {
 public:
  using Config = CandidatePoolConfig;
  /// Throws ConfigError on an invalid config.
  CandidatePool(const Config& config, const CandidatePoolMethod& method);

  /// Builds this step's pool. Reuses its buffers.
  const std::vector<Candidate>& build(const PoolInputs& in);
  [[nodiscard]] const std::vector<Candidate>& candidates() const { return pool_; }
  /// The best reliable target of the last build that has a goal voxel (its
  /// goal may still be unreachable and dropped from the pool); null when none.
  [[nodiscard]] const SemanticCluster* best_target() const { return best_target_; }

  // The memory behind the pool.
  /// The target leaves the pool for failed_target_retry_steps (once; a target
  /// already given up keeps its first step).
  void fail_target(int cluster, int step);
  /// True once the target was given up, until its retry comes.
  [[nodiscard]] bool target_ever_failed(int cluster) const;
  /// True while a given-up target waits for its retry at `step`; at the
  /// retry the failure is forgotten and its goal voxel recomputed.
  bool target_blocked(int cluster, int step);
  void add_stair_use(int cluster);
  /// A stair that failed ranks behind one used once: it counts as two uses.
  void fail_stair(int cluster);
  [[nodiscard]] int stair_uses_of(int cluster) const;

  [[nodiscard]] const Config& config() const { return config_; }

 private:
  struct CachedGoal {
    int cluster = 0;
    int step = -1000;
    std::optional<VoxelIndex> goal;
  };
  struct CachedUtility {
    uint32_t frontier = 0;
    int step = -1000;
    VoxelIndex goal;
    double u = 0.0;
  };
  std::optional<VoxelIndex> cached_goal(const PoolInputs& in, const SemanticCluster& c);
  double utility_of(const PoolInputs& in, uint32_t frontier, const VoxelIndex& goal);
  void add_targets(const PoolInputs& in);
  void add_frontiers(const PoolInputs& in);
  void add_stairs(const PoolInputs& in);
  void add_gap_frontiers(const PoolInputs& in);
  /// frontier2d-value: the goal is more than max_climb_m off the start floor.
  [[nodiscard]] bool off_single_floor(const VoxelIndex& goal, const PoolInputs& in) const;
  /// Appends frontier f with this goal (its kind from its source, u from the ValueMap).
  void push_frontier(const PoolInputs& in, const FrontierCluster& f, const VoxelIndex& goal);
  void drop_unreachable(const PoolInputs& in, size_t from);

  Config config_;
  CandidatePoolMethod method_;
  std::vector<Candidate> pool_;
  const SemanticCluster* best_target_ = nullptr;
  int32_t robot_node_ = -1;
  std::vector<std::pair<int, int>> failed_targets_;  // (target cluster, step given up)
  std::vector<std::pair<int, int>> stair_uses_;      // (stair cluster, uses)
  std::vector<CachedGoal> goal_cache_;
  std::vector<CachedUtility> utility_cache_;
  // Scratch.
  std::vector<const SemanticCluster*> targets_;
  std::vector<const FrontierCluster*> frontier_of_;
  std::vector<RankedFrontier> ranked_;
  std::vector<int32_t> nodes_;
  std::vector<uint32_t> costs_;
  std::vector<std::pair<int32_t, bool>> classes_;
  std::vector<std::pair<const SemanticCluster*, VoxelIndex>> stairs_;
  std::vector<VoxelIndex> gap_goals_;  // F_gap goal per frontier_of_ entry
};

}  // namespace travexplorer
