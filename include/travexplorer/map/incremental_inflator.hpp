#pragma once
/// IncrementalInflator: the inflated obstacle set O_inf of Sec. III-B.
/// Only occupied voxels that are not traversable candidates (O \ M_m) are
/// inflation sources; the kernel is anisotropic: a disc of radius r_xy in the
/// xy-plane and a downward-only range along z (the robot is referenced at the
/// centre of its bottom support plane).

#include <array>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <type_traits>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// Shape of N_inf (Sec. III-B). Defaults: the robot's body (RobotBody).
struct InflatorConfig {
  double radius_xy_m = RobotBody{}.radius_m;  ///< r_xy: the robot's radius
  /// Sources closer than this above a voxel do not inflate it: they are
  /// climbable, so it must exceed the max climb (ExplorerConfig checks it).
  double min_height_m = 0.25;
  double max_height_m =
      RobotBody{}.height_m;  ///< downward range: sources up to the robot's height above a voxel inflate it
  /// Names the bad field; also refuses kernels the compact storage cannot hold
  /// (more than 127 z layers or 32767 disc cells at this resolution).
  [[nodiscard]] Validation validate(double resolution_m) const;
};

/// N_inf in voxels at one resolution: offsets (dx, dy, -dz) with
/// dx^2 + dy^2 <= (r_xy / r)^2 and dz in [dz_min, dz_max] =
/// [ceil(min_height / r), floor(max_height / r)] (to within 1e-6 voxel).
struct InflationKernel {
  int32_t radius = 0;               ///< disc radius, voxels (floor(r_xy / r))
  int32_t dz_min = 0;               ///< nearest layer below a source
  int32_t dz_max = 0;               ///< farthest layer below a source
  std::vector<int32_t> half_width;  ///< per row dy in [-radius, radius]: |dx| <= half_width[dy + radius]
  /// The kernel of `config` at `resolution_m` (the config must be valid).
  [[nodiscard]] static InflationKernel from(const InflatorConfig& config, double resolution_m);
  /// Number of disc cells.
  [[nodiscard]] int32_t disc_size() const;
  [[nodiscard]] int32_t num_layers() const { return dz_max - dz_min + 1; }
  /// True when source + (dx, dy, -dz) is in N_inf(source).
  [[nodiscard]] bool contains(int32_t dx, int32_t dy, int32_t dz) const {
    if (dz < dz_min || dz > dz_max || dy < -radius || dy > radius) return false;
    const int32_t row = dy + radius;  // >= 0 after the range check
    const int32_t w = half_width[size_t(row)];
    return dx >= -w && dx <= w;
  }
};

namespace internal {
/// Direct-mapped cache in front of BlockGrid's hash table: block index ->
/// data pointer, 2^kBits entries per axis indexed by the low kBits bits of
/// each block coordinate, so the blocks of any (8 * 2^kBits)-voxel cube never
/// collide (64 voxels at the default kBits = 3). Valid while
/// the grid's blocks live (BlockGrid never frees a single block); reset()
/// after grid.clear() or when another owner may have allocated blocks that
/// were cached as missing.
template <typename T, int kBits = 3>
class BlockPointerCache {
 public:
  BlockPointerCache() { reset(); }
  void reset() { keys_.fill(kEmpty); }
  /// Data of block (bx, by, bz), allocating it when `allocate`; nullptr if
  /// absent and not allocated.
  template <typename Grid>
  T* get(Grid& grid, int32_t bx, int32_t by, int32_t bz, bool allocate) {
    constexpr int32_t kAxisMask = (1 << kBits) - 1;
    const size_t slot =
        size_t(bx & kAxisMask) | (size_t(by & kAxisMask) << kBits) | (size_t(bz & kAxisMask) << (2 * kBits));
    const uint64_t key = pack_index({bx, by, bz});
    if (keys_[slot] == key && (data_[slot] != nullptr || !allocate)) return data_[slot];
    T* data = nullptr;
    if constexpr (!std::is_const_v<Grid>) {
      if (allocate) data = grid.allocate_block({bx, by, bz}).data.data();
    }
    if (data == nullptr)
      if (auto* b = grid.find_block({bx, by, bz})) data = b->data.data();
    keys_[slot] = key;
    data_[slot] = data;
    return data;
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t(0);  // pack_index never sets bit 63
  static constexpr size_t kEntries = size_t(1) << (3 * kBits);
  std::array<uint64_t, kEntries> keys_;
  std::array<T*, kEntries> data_{};
};
}  // namespace internal

/// Maintains O_inf incrementally (Eqs. 2-3) and exactly: after every update,
/// v is inflated iff some source s (occupied and not a candidate) has v in
/// N_inf(s) -- bit for bit what inflate_full() computes from scratch.
///
/// Storage (3 bytes per allocated voxel): a per-voxel byte holding the source
/// bit (bit 7) and the column count (bits 0-6) = number of sources at
/// (x, y, z + dz), dz in [dz_min, dz_max]; and a uint16 coverage count =
/// number of disc cells d with a nonzero column count at v - d (bit 15 is
/// scratch of inflate_full). The kernel is thus decomposed into a 1-D window
/// along z and a disc in xy; v is in O_inf iff its coverage count is nonzero.
/// A source flip costs <= L column updates (L = kernel layers) plus one disc
/// per column count that flips 0 <-> nonzero: O(n |N_inf|) worst case,
/// independent of the map size. Not thread-safe; move-only, copy with clone().
class IncrementalInflator final : public InflatedSet {
 public:
  using Config = InflatorConfig;

  /// Throws ConfigError when config.validate(resolution) fails.
  IncrementalInflator(const Config& config, const GridGeometry& geometry);
  IncrementalInflator(IncrementalInflator&&) noexcept = default;
  IncrementalInflator& operator=(IncrementalInflator&&) noexcept = default;
  IncrementalInflator(const IncrementalInflator&) = delete;
  IncrementalInflator& operator=(const IncrementalInflator&) = delete;
  [[nodiscard]] IncrementalInflator clone() const;

  /// Incremental update (Eqs. 2-3): re-evaluates the source status of every
  /// voxel named by the occupancy and candidate change sets and updates O_inf
  /// around the ones that changed. Cost O(n) in changed voxels. The returned
  /// update is valid until the next call; allocation-free in steady state.
  const InflationUpdate& update(const VoxelMap& map, const TraversabilityLayer& trav, const OccupancyUpdate& occupancy,
                                const TraversabilityUpdate& candidates);
  /// The same for any source definition: `maybe_changed` lists voxels whose
  /// source status may have changed (duplicates and flip-backs allowed);
  /// `is_source(v)` gives the current status. Every voxel whose status may
  /// have changed since the last update must be listed.
  template <typename IsSource>
  const InflationUpdate& update(std::initializer_list<std::span<const VoxelIndex>> maybe_changed, IsSource&& is_source);

  /// Reference implementation: recomputes O_inf from scratch over the whole map.
  const InflationUpdate& inflate_full(const VoxelMap& map, const TraversabilityLayer& trav);
  /// Reference from an explicit source list (duplicates allowed). The returned
  /// update lists exactly the voxels whose state differs from before the call.
  const InflationUpdate& inflate_full(std::span<const VoxelIndex> sources);

  /// inflate_full(map, trav) where it is read near the candidates M_m: O_inf
  /// is forgotten, then recomputed from the sources whose kernel reaches the
  /// blocks within `reach_voxels` (Chebyshev) of a candidate. Afterwards
  /// is_inflated() and coverage() equal inflate_full's on every voxel within
  /// `reach_voxels` of a candidate; elsewhere O_inf is a subset of
  /// inflate_full's. Work follows the volume near the candidates, not the
  /// map. The update lists the voxels inflated now.
  const InflationUpdate& inflate_near(const VoxelMap& map, const TraversabilityLayer& trav, int32_t reach_voxels);

  /// Frees the capacity of the change lists and scratch buffers, e.g. after
  /// the first inflate_full of a pre-built map listed every inflated voxel.
  void shrink_buffers();

  /// v in O_inf.
  [[nodiscard]] bool is_inflated(const VoxelIndex& v) const override { return counts_.get(v) != 0; }
  /// v is a current inflation source (as of the last update).
  [[nodiscard]] bool is_source(const VoxelIndex& v) const { return (columns_.get(v) & kSourceBit) != 0; }
  /// Number of disc cells whose column holds a source within the z window above v.
  [[nodiscard]] uint16_t coverage(const VoxelIndex& v) const { return counts_.get(v); }
  /// Coverage counts (nonzero = inflated); for fast block-wise scans (ESDF).
  [[nodiscard]] const BlockGrid<uint16_t>& counts() const { return counts_; }
  [[nodiscard]] const InflationKernel& kernel() const { return kernel_; }
  [[nodiscard]] const InflationUpdate& last_update() const { return update_; }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  /// Bytes held by the coverage and column layers (3 per allocated voxel + tables).
  [[nodiscard]] size_t memory_bytes() const;
  [[nodiscard]] size_t num_allocated_voxels() const { return counts_.num_voxels(); }

  static constexpr uint8_t kSourceBit = 0x80;
  static constexpr uint8_t kColumnMask = 0x7F;

 private:
  const InflationUpdate& apply_pending();
  /// inflate_full(sources) with column counts and discs only in the blocks
  /// (bx, by, bz) that wanted(bx, by, bz) accepts.
  template <typename Wanted>
  const InflationUpdate& inflate_sources(std::span<const VoxelIndex> sources, Wanted&& wanted);
  void add_source(const VoxelIndex& s);
  void remove_source(const VoxelIndex& s);
  void disc_add(int32_t x, int32_t y, int32_t z);
  void disc_remove(int32_t x, int32_t y, int32_t z);
  template <bool kAdd>
  void disc(int32_t x, int32_t y, int32_t z);

  Config config_;
  GridGeometry geometry_;
  InflationKernel kernel_;
  BlockGrid<uint16_t> counts_{0};  ///< per voxel: coverage count (see class comment)
  BlockGrid<uint8_t> columns_{0};  ///< per voxel: source bit | column count
  internal::BlockPointerCache<uint16_t> counts_cache_;
  internal::BlockPointerCache<uint8_t> columns_cache_;
  InflationUpdate update_;
  // Disc plans (see build_disc_plans), one per centre position in its block.
  struct DiscBlock {
    int32_t dbx, dby;  ///< block offset from the centre's block
  };
  struct DiscOp {
    uint16_t block;  ///< index into the plan's blocks
    uint8_t row;     ///< (y & 7) << 3 inside the block
    uint8_t mask;    ///< lanes lo..hi: lo * 8 + hi
  };
  struct DiscPlan {
    uint32_t first_block = 0, num_blocks = 0, first_op = 0, num_ops = 0;
  };
  void build_disc_plans();
  std::vector<DiscPlan> disc_plans_;
  std::vector<DiscBlock> disc_plan_blocks_;
  std::vector<DiscOp> disc_ops_;
  std::vector<uint16_t*> disc_blocks_;                           ///< block pointers of the disc being applied
  std::vector<VoxelIndex> pending_on_;                           ///< listed voxels that are sources now
  std::vector<VoxelIndex> pending_off_;                          ///< listed voxels that are not
  std::vector<VoxelIndex> sources_scratch_;                      ///< inflate_full(map, trav)
  std::vector<const BlockGrid<uint8_t>::Block*> block_scratch_;  ///< inflate_full pass 2
};

template <typename IsSource>
const InflationUpdate& IncrementalInflator::update(std::initializer_list<std::span<const VoxelIndex>> maybe_changed,
                                                   IsSource&& is_source) {
  pending_on_.clear();
  pending_off_.clear();
  for (std::span<const VoxelIndex> list : maybe_changed)
    for (const VoxelIndex& v : list) (is_source(v) ? pending_on_ : pending_off_).push_back(v);
  return apply_pending();
}

}  // namespace travexplorer
