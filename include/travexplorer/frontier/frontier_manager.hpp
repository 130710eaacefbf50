#pragma once
/// FrontierManager: traversable frontiers on robot-reachable support surfaces
/// (paper Sec. III-C), clustered by 26-connectivity, updated incrementally
/// around the changed region B_m^t of M_trav, with stable cluster ids, the
/// geometric/semantic source of each cluster and active/dormant sets. The
/// baseline modes of the paper's comparison (2-D projected and unconstrained
/// 3-D frontiers) go through the same clustering (baseline_frontiers.hpp).

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/traversability_layer.hpp"

namespace travexplorer {

class VoxelMap;

/// Which frontier representation the manager extracts.
enum class FrontierMode : uint8_t {
  Traversable = 0,      ///< Sec. III-C: boundary of M_trav (TravExplorer)
  Projected2D = 1,      ///< baseline: known-free cell next to unknown on a single-floor 2-D grid (VLFM/ApexNav)
  Unconstrained3D = 2,  ///< baseline: free voxel with an unknown 6-neighbour (FUEL)
};
/// The mode as the explorer's YAML spells it ("traversable", "projected2d", "unconstrained3d").
[[nodiscard]] const char* to_string(FrontierMode mode);

/// Which traversability source a cluster came from (F_g / F_s; the tour
/// planner weighs them with lambda_g < lambda_s).
enum class FrontierSource : uint8_t { Geometric = 0, Semantic = 1 };
/// Name of a frontier source ("geometric", "semantic").
[[nodiscard]] const char* to_string(FrontierSource source);

/// Settings of FOV-aware active perception (Sec. III-D).
struct ActivePerceptionConfig {
  double d_blind_m = 1.0;   ///< blind-spot frontier: ||p_i - x_r|| < d_blind
  int n_down = 100;         ///< N_down: points below Pi_vg that trigger a downward look (scale with the image size)
  double vg_depth_m = 0.3;  ///< Pi_vg lies this far below the robot's support surface
  /// Only points within this horizontal distance ahead count. A level camera
  /// 0.88 m up sees a descending flight only past the edge's shadow, about
  /// 2.7 m ahead when standing 2 m from the edge.
  double vg_forward_m = 4.0;
  double look_down_pitch_rad = 0.5;  ///< pitch commanded by LookDown (about 29 deg)
  double default_pitch_rad = 0.0;    ///< pitch restored by LookUp
  double descend_rate_m = 0.03;      ///< support-height drop between calls that counts as descending
  /// Names the bad field, e.g. "ActivePerception.d_blind_m: must be finite and >= 0 (got -1)".
  [[nodiscard]] Validation validate() const;
};

/// FrontierManager settings. Lengths in metres, counts in cells.
struct FrontierConfig {
  FrontierMode mode = FrontierMode::Traversable;
  /// K_h: no traversable voxel may lie within this many layers above a candidate.
  int headroom_layers = 4;
  /// Vertical extent of a neighbour's column, +- this around v (the max
  /// climb): a 4-neighbour column is traversable when it has a traversable
  /// voxel within +- ceil(column_half_height_m / r) layers of v.
  double column_half_height_m = RobotBody{}.max_climb_m;
  int min_cluster_size = 8;           ///< components with fewer cells are dropped
  int max_cluster_size = 400;         ///< clusters with more cells are split (principal axis)
  double max_cluster_extent_m = 1.0;  ///< ... and clusters with a cell farther than this (xy) from the centroid
  /// Incremental removal. false (default): remove only the clusters holding
  /// a voxel whose candidacy changed, plus those region growing reaches.
  /// true: also every cluster whose AABB intersects B_m^t expanded by the
  /// rule's reach, as the paper describes (same result, more regrowth).
  bool aabb_removal = false;
  /// Projected2D: the height band above the robot's floor that forms the 2-D map.
  double band_min_m = 0.10;
  double band_max_m = RobotBody{}.height_m;
  ActivePerceptionConfig perception;  ///< d_blind, N_down, Pi_vg (Sec. III-D)
  /// Names the bad field, e.g. "FrontierManager.headroom_layers: must be >= 1 (got 0)".
  [[nodiscard]] Validation validate(double resolution_m) const;
};

/// F_i = <C_i, p_i, B_i> plus bookkeeping.
struct FrontierCluster {
  uint32_t id = 0;                     ///< stable while the cell set is unchanged; fresh ids for new clusters
  std::vector<VoxelIndex> cells;       ///< C_i, sorted (VoxelIndex::operator<)
  Vec3 centroid_world{0, 0, 0};        ///< p_i of the paper: mean of the cell centres
  VoxelIndex representative;           ///< the cell of C_i nearest p_i: a reachable goal on M_trav
  Vec3 representative_world{0, 0, 0};  ///< its voxel centre
  IndexBox box;                        ///< B_i
  FrontierSource source = FrontierSource::Geometric;
  bool dormant = false;  ///< in F_dor (else F_act)
  uint64_t hash = 0;     ///< of the sorted cell set (matching across updates)
};

/// Work counters of the last update/extraction (for tests and benchmarks).
struct FrontierStats {
  size_t evaluated = 0;    ///< candidate tests run
  size_t removed = 0;      ///< clusters removed (AABB hit or absorbed)
  size_t grown_cells = 0;  ///< cells visited by region growing
  size_t kept_ids = 0;     ///< rebuilt clusters that matched a removed one (id kept)
  size_t new_ids = 0;      ///< clusters with a fresh id
};

/// Traversable frontier extraction and incremental update (Sec. III-C).
/// A voxel v is a candidate when (1) v in M_trav, (2) no traversable voxel in
/// v + (0,0,1..K_h) and (3) some 4-neighbour column (x +- 1 or y +- 1, layers
/// z +- ceil(column_half_height / r)) holds no voxel of M_m (traversable or
/// removed by inflation: an inflated voxel is known ground, so the inflation
/// band along a wall is not a frontier). Candidates
/// form components under 26-connectivity; components below min_cluster_size
/// are dropped, larger ones split along the principal axis until every part
/// has at most max_cluster_size cells and no cell farther than
/// max_cluster_extent_m (xy) from its centroid. The cluster set is a function
/// of M_trav alone: update() gives the same cell sets as extract_full().
/// Not thread-safe; move-only.
class FrontierManager {
 public:
  using Config = FrontierConfig;

  /// Throws ConfigError when config.validate(geometry.resolution_m()) fails.
  FrontierManager(const Config& config, const GridGeometry& geometry);
  FrontierManager(FrontierManager&&) noexcept;
  FrontierManager& operator=(FrontierManager&&) noexcept;
  ~FrontierManager();
  FrontierManager(const FrontierManager&) = delete;
  FrontierManager& operator=(const FrontierManager&) = delete;

  /// Incremental update from the M_trav change set of apply_inflation():
  /// re-tests the candidates whose rule reads a changed voxel (the voxel, the
  /// K_h below it, the +-column voxels of its 4-neighbour columns), removes
  /// the clusters holding a lost candidate (with aabb_removal also those
  /// whose AABB intersects B_m^t expanded by (1, 1, max(K_h, column))) and
  /// re-grows from the new candidates and the neighbours of lost ones by
  /// 26-connected region growing; growth runs beyond any box as far as a
  /// component does, absorbing (removing) every cluster it reaches, so only
  /// whole components are rebuilt. Visited flags are reset after growing.
  /// Rebuilt clusters with the cell set of a removed one keep its id and
  /// dormant flag. Cost O(changed voxels + cells of the touched components).
  /// Traversable mode only.
  void update(const TraversabilityLayer& trav, const TraversableUpdate& changes);
  /// Reference: forgets every candidate and re-extracts from all of M_trav.
  /// Clusters whose cell set existed before keep their id and dormant flag.
  void extract_full(const TraversabilityLayer& trav);
  /// Baseline modes (Projected2D / Unconstrained3D): full extraction from the
  /// occupancy map; `robot_support_world` is a point on the robot's floor
  /// (Projected2D uses its height). No incremental variant.
  void extract_baseline(const VoxelMap& map, const Vec3& robot_support_world);

  /// Live clusters (F_act and F_dor), in no particular order. Pointers and
  /// indices are invalidated by the next update.
  [[nodiscard]] std::span<const FrontierCluster> clusters() const { return clusters_; }
  /// The cluster with this id, or nullptr.
  [[nodiscard]] const FrontierCluster* find(uint32_t id) const;
  /// Moves a cluster to F_dor (e.g. an irreducible blind-spot frontier or
  /// after failed attempts); it stays dormant while its cell set is unchanged.
  /// False when no live cluster has this id.
  bool set_dormant(uint32_t id, bool dormant = true);
  [[nodiscard]] size_t num_active() const;
  [[nodiscard]] size_t num_dormant() const;
  /// True when v is a frontier candidate (Traversable mode; baseline: a frontier cell).
  [[nodiscard]] bool is_candidate(const VoxelIndex& v) const { return cells_.get(v) & kCandidateBit; }
  /// The candidate test on the current M_trav (independent of the stored state).
  [[nodiscard]] bool test_candidate(const TraversabilityLayer& trav, const VoxelIndex& v) const;
  [[nodiscard]] const FrontierStats& last_stats() const { return stats_; }
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  /// Layers of the neighbour column (+-) derived from column_half_height_m.
  [[nodiscard]] int column_layers() const { return column_layers_; }

  /// Per-cell word: cluster id (low 28 bits; 0 = none) and flags.
  static constexpr uint32_t kCandidateBit = 1u << 31;
  static constexpr uint32_t kVisitedBit = 1u << 30;
  static constexpr uint32_t kDirtyBit = 1u << 29;
  static constexpr uint32_t kIdMask = (1u << 28) - 1;

 private:
  struct Removed {
    uint32_t id;
    bool dormant;
    uint64_t hash;
    std::vector<VoxelIndex> cells;
  };
  void remove_cluster(size_t index);
  void grow_from_seeds(const TraversabilityLayer* trav);
  void build_component(std::vector<VoxelIndex>& cells, const TraversabilityLayer* trav);
  void split_and_add(std::span<VoxelIndex> cells, const TraversabilityLayer* trav);
  void add_cluster(std::span<const VoxelIndex> cells, const TraversabilityLayer* trav);
  void reset_state();

  Config config_;
  GridGeometry geometry_;
  int column_layers_ = 4;
  BlockGrid<uint32_t> cells_{0};
  std::vector<FrontierCluster> clusters_;
  std::vector<uint32_t> index_of_id_;  ///< id -> index into clusters_ (UINT32_MAX: dead)
  uint32_t next_id_ = 1;
  FrontierStats stats_;
  // Scratch reused across updates.
  std::vector<VoxelIndex> dirty_, seeds_, queue_, component_, grown_;
  std::vector<Removed> removed_;
  std::vector<std::vector<VoxelIndex>> spare_cells_;
  struct BlockCache;
  std::unique_ptr<BlockCache> cache_;  ///< region growing's block-pointer cache
};

}  // namespace travexplorer
