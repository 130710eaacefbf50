#pragma once
/// Esdf: capped Euclidean distance from every voxel to the nearest inflated
/// voxel (O_inf of Sec. III-B), d_obs of the path cost of Sec. V-B
/// (Phi = max(0, (d_safe - d_obs) / d_safe)), and for the local trajectory
/// optimizer (trilinear interpolation with gradient).

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/incremental_inflator.hpp"

namespace travexplorer {

/// ESDF settings.
struct EsdfConfig {
  double max_distance_m = 1.0;  ///< distances are capped here (and unknown space reads as the cap)
  /// Names the bad field; the cap must be in [resolution, 255 resolution]
  /// (squared voxel distances are stored as uint16).
  [[nodiscard]] Validation validate(double resolution_m) const;
};

/// What one ESDF update changed. Buffers reused across calls.
struct EsdfUpdate {
  std::vector<VoxelIndex> changed;  ///< voxels whose capped distance changed
  IndexBox updated;                 ///< AABB of `changed`
  IndexBox recomputed;              ///< AABB of the voxels examined (update: the regions within the cap of a change)
  void clear() {
    changed.clear();
    updated = IndexBox{};
    recomputed = IndexBox{};
  }
};

/// Counters of the last Esdf::update (tests and benchmarks).
struct EsdfUpdateStats {
  size_t added = 0;              ///< net new obstacle voxels (listed, inflated now, distance 0 was not stored)
  size_t removed = 0;            ///< net removed obstacle voxels (listed, not inflated now, distance 0 was stored)
  size_t regions = 0;            ///< clusters of changes processed
  size_t tiles = 0;              ///< tiles of those regions
  size_t examined_voxels = 0;    ///< voxels within the cap of a change whose distance was re-derived
  size_t raised_voxels = 0;      ///< voxels whose nearest obstacle may have been removed (d_old == d_removed < cap)
  size_t recomputed_voxels = 0;  ///< voxels recomputed from all obstacles: the AABBs of the raised voxels per tile
  bool box_fallback = false;     ///< the change was too large: update_box_recompute was used
};

/// Phi of Sec. V-B: max(0, (d_safe - d_obs) / d_safe); 1 on an obstacle, 0
/// beyond the safety distance. d_safe_m must be > 0.
[[nodiscard]] inline double safety_penalty(double d_obs_m, double d_safe_m) {
  TRAVEXPLORER_ASSERT(d_safe_m > 0.0, "safety distance must be positive");
  return std::max(0.0, (d_safe_m - d_obs_m) / d_safe_m);
}

/// Distance field to O_inf, exact (Euclidean between voxel centres) up to the
/// cap. Storage: the squared voxel distance, min(d^2, D) as uint16 per voxel
/// (2 bytes), with D = ceil((max_distance / r)^2) standing for "at the cap";
/// blocks are allocated only where some distance is below the cap.
/// update() is incremental and exact (docs/algorithms.md, ESDF): with
/// A = net new and R = net removed obstacle voxels, only voxels within the cap
/// of A or R can change. Around each cluster of changes it computes the
/// capped squared EDTs of A and of R alone (sparse separable
/// Felzenszwalb-Huttenlocher passes over the few rows and layers holding
/// them); a voxel whose stored distance is realised by R (d_old == d_R < cap)
/// lost its nearest obstacle and is recomputed from all obstacles (dense
/// separable EDT over the bounding box of such voxels); every other voxel
/// takes min(d_old, d_A). update_box_recompute() is the former method (the
/// change box padded by the cap, recomputed densely), kept as the baseline.
/// Large boxes are processed in tiles (bounded scratch memory). Not
/// thread-safe for updates; queries are const.
class Esdf {
 public:
  using Config = EsdfConfig;

  /// Throws ConfigError when config.validate(resolution) fails.
  Esdf(const Config& config, const GridGeometry& geometry);
  Esdf(Esdf&&) noexcept = default;
  Esdf& operator=(Esdf&&) noexcept = default;
  Esdf(const Esdf&) = delete;
  Esdf& operator=(const Esdf&) = delete;

  /// Brings the field up to date with `inflation` (the update just returned by
  /// `inflator`), incrementally: cost O(V) in the volume within the cap of the
  /// net changes (plus a dense pass over voxels whose nearest obstacle was
  /// removed); independent of the map size; allocation-free in steady state.
  /// Exact (equal to compute_full) provided the field was exact before, i.e.
  /// every inflator update since the last compute_full went through update()
  /// or update_box_recompute(), and compute_full's domain covered the cap
  /// around every later change. Very large changes (> 65536 listed voxels)
  /// fall back to update_box_recompute.
  const EsdfUpdate& update(const IncrementalInflator& inflator, const InflationUpdate& inflation);
  /// Reference for update(): the same method with d_A and d_R materialised
  /// over the whole tile before the merge. Same field, same EsdfUpdate (the
  /// `changed` order included); last_stats().examined_voxels counts its
  /// coarser z ranges.
  /// Kept as the baseline of update() (benchmarks, tests).
  const EsdfUpdate& update_reference(const IncrementalInflator& inflator, const InflationUpdate& inflation);
  /// Baseline: recomputes the change box padded by the cap densely from the
  /// obstacles of that box padded again by the cap. Cost O(V) in the volume
  /// of the change box padded twice by the cap.
  const EsdfUpdate& update_box_recompute(const IncrementalInflator& inflator, const InflationUpdate& inflation);
  /// Reference: forgets every stored distance and recomputes every voxel of
  /// `domain` from scratch; voxels outside read as the cap afterwards.
  void compute_full(const IncrementalInflator& inflator, const IndexBox& domain);
  /// Forgets every stored distance and computes, at each of `voxels`, the
  /// distance compute_full would give wherever it is below `reach_m`
  /// (clamped to [resolution, max_distance_m]); at or beyond the reach, and
  /// at every voxel not listed, the field reads as the cap. Reads O_inf only
  /// within the reach of the voxels, so the inflator need be exact only
  /// there. Cost: per 96^3 tile, the box of its listed voxels padded by the
  /// reach.
  void compute_at(const IncrementalInflator& inflator, std::span<const VoxelIndex> voxels, double reach_m);

  /// Distance (m) from v's centre to the nearest inflated voxel centre,
  /// capped at max_distance_m (also where nothing is stored).
  [[nodiscard]] double distance_m(const VoxelIndex& v) const { return distance_table_[squared_distance_voxels(v)]; }
  /// Trilinear interpolation of the voxel-centre distances at p (m); if
  /// `gradient` is given it receives d distance / d p (1/m * m = unitless).
  /// p must be finite.
  [[nodiscard]] double distance_m(const Vec3& p, Vec3* gradient = nullptr) const;
  /// min(d^2, cap_squared_voxels()) with d in voxels.
  [[nodiscard]] uint16_t squared_distance_voxels(const VoxelIndex& v) const { return field_.get(v); }
  /// D: the stored value that means "at or beyond the cap".
  [[nodiscard]] uint16_t cap_squared_voxels() const { return cap_sq_; }
  /// The cap in voxels, rounded up: the padding of the update boxes.
  [[nodiscard]] int32_t cap_voxels() const { return cap_vox_; }

  [[nodiscard]] const EsdfUpdate& last_update() const { return update_; }
  /// Counters of the last update() (zero after update_box_recompute / compute_full, box_fallback aside).
  [[nodiscard]] const EsdfUpdateStats& last_stats() const { return stats_; }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  /// Bytes held by the field (2 per allocated voxel + tables).
  [[nodiscard]] size_t memory_bytes() const { return field_.memory_bytes(); }
  [[nodiscard]] size_t num_allocated_voxels() const { return field_.num_voxels(); }

 private:
  struct Region {
    IndexBox changes;  ///< AABB of the changes of this cluster
  };
  /// Passes 1-2 of a sparse EDT on a tile: per tile column c, the capped
  /// squared distance in the xy plane to the sources of each layer holding
  /// some (values[c * nl + l], nl = z.size()); z[l] is layer l's z relative
  /// to the tile's reach.
  struct SparseLayers {
    std::vector<uint16_t> values;
    std::vector<int32_t> z;
  };
  const EsdfUpdate& update_impl(const IncrementalInflator& inflator, const InflationUpdate& inflation, bool reference);
  void recompute(const IncrementalInflator& inflator, const IndexBox& inner, bool record);
  /// Empties the field, the change set and the counters before a full or
  /// voxel-listed computation (checks the inflator's resolution).
  void start_over(const IncrementalInflator& inflator);
  /// Exact squared EDT of all of O_inf on `inner` (<= 96 voxels per axis),
  /// capped at cap_sq (cap_sq_ or less; reach = ceil(sqrt(cap_sq)) voxels),
  /// into out[(yi * ix + xi) * iz + zi].
  void compute_box(const IncrementalInflator& inflator, const IndexBox& inner, uint16_t* out, int32_t reach,
                   int32_t cap_sq);
  /// Writes values laid out as compute_box's over `inner` into the field.
  void write_box(const IndexBox& inner, const uint16_t* values, bool record);
  /// Capped squared EDT of the voxels `sources` (all within the cap of
  /// `tile`) on `tile`, same layout; sorts `sources`. Per tile column,
  /// ranges[2c], ranges[2c + 1] receive the z range (tile-relative) outside
  /// which every value is the cap (and out is not written); lo > hi if none.
  void sparse_edt(std::vector<uint64_t>& sources, const IndexBox& tile, uint16_t* out, int32_t* ranges);
  /// Passes 1-2 of the sparse EDT of `sources` (packed as for sparse_edt;
  /// sorted here) on `tile` into `out`.
  void sparse_layers(std::vector<uint64_t>& sources, const IndexBox& tile, SparseLayers& out);
  /// Pass 3 for tile column c: col[zi] for zi in [lo, hi] (tile-relative),
  /// the smallest range outside which every value is the cap. False (col
  /// untouched) if the whole column is at the cap.
  bool sparse_column(const SparseLayers& layers, size_t c, int32_t iz, uint16_t* col, int32_t& lo, int32_t& hi);
  /// Field block (bx, by, bz) of the current tile (see tile_blocks_).
  uint16_t* tile_block(int32_t bx, int32_t by, int32_t bz, bool allocate);
  void cluster_changes();
  void update_tile(const IncrementalInflator& inflator, const IndexBox& tile);
  void update_tile_reference(const IncrementalInflator& inflator, const IndexBox& tile);

  Config config_;
  GridGeometry geometry_;
  uint16_t cap_sq_ = 0;
  int32_t cap_vox_ = 0;
  std::vector<double> distance_table_;  ///< squared voxel distance -> capped metres
  BlockGrid<uint16_t> field_;
  internal::BlockPointerCache<uint16_t> field_cache_;
  internal::BlockPointerCache<const uint16_t> obstacle_cache_;
  EsdfUpdate update_;
  EsdfUpdateStats stats_;
  // Scratch of one dense tile, reused.
  std::vector<uint8_t> row_obstacle_;
  std::vector<int32_t> row_left_;
  std::vector<uint16_t> pass_x_;   ///< after the x pass: inner x, outer y, outer z
  std::vector<uint16_t> pass_y_;   ///< after the y pass: inner x, inner y, outer z
  std::vector<int32_t> env_v_;     ///< lower envelope: parabola apexes
  std::vector<double> env_z_;      ///< lower envelope: breakpoints
  std::vector<int32_t> env_f_;     ///< 1-D input of the envelope
  std::vector<int32_t> env_p_;     ///< 1-D input positions (sparse envelope)
  std::vector<uint16_t> box_out_;  ///< compute_box result
  // Scratch of the incremental update, reused.
  std::vector<VoxelIndex> added_, removed_;  ///< net changes of this update
  std::vector<uint64_t> cell_keys_;          ///< clustering: coarse cells holding changes
  std::vector<Region> regions_;
  std::vector<uint64_t> tile_added_, tile_removed_;   ///< packed tile-relative sources
  std::vector<uint16_t> dist_added_, dist_removed_;   ///< per tile voxel
  std::vector<int32_t> range_added_, range_removed_;  ///< per tile column: z range below the cap
  std::vector<uint16_t> rows_;                        ///< sparse pass 1: one x row per source row
  std::vector<int32_t> row_y_;
  std::vector<uint16_t> layers_;  ///< sparse pass 2: per (y, x) column, one value per layer
  std::vector<int32_t> layer_z_, layer_first_row_;
  SparseLayers layers_added_, layers_removed_;  ///< update_tile: passes 1-2 of d_A and d_R
  std::vector<uint8_t> isqrt_;                  ///< isqrt_[k] = floor(sqrt(k)), k < D
  std::vector<uint16_t> column_;                ///< one tile column of d_A or d_R
  /// Field blocks of the current tile, (bx - bx0, by - by0, bz - bz0)
  /// row-major; kUnknownBlock until first looked up.
  std::vector<uint16_t*> tile_blocks_;
  VoxelIndex tile_block0_;
  int32_t tile_nbx_ = 0, tile_nby_ = 0;
};

}  // namespace travexplorer
