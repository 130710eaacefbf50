#pragma once
/// VoxelMap: occupancy log-odds per voxel over sparse block storage, fed by
/// depth images and point clouds (paper Sec. III-A, "standard log-odds
/// updates"; defaults from ApexNav).

#include <cstdint>
#include <span>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"

namespace travexplorer {

enum class VoxelState : uint8_t { Unknown = 0, Free = 1, Occupied = 2 };

/// What one integration changed. Buffers are reused across calls (no
/// allocation in steady state); valid until the next call that modifies the map.
struct OccupancyUpdate {
  std::vector<VoxelIndex> became_occupied;    ///< Unknown/Free -> Occupied
  std::vector<VoxelIndex> became_unoccupied;  ///< Occupied -> Free (O^{t-1} \ O^t, Eq. 2)
  std::vector<VoxelIndex> became_free;        ///< Unknown -> Free
  IndexBox updated;                           ///< AABB of every voxel whose log-odds changed
  void clear() {
    became_occupied.clear();
    became_unoccupied.clear();
    became_free.clear();
    updated = IndexBox{};
  }
  [[nodiscard]] bool empty() const {
    return became_occupied.empty() && became_unoccupied.empty() && became_free.empty();
  }
};

/// VoxelMap settings (defaults from ApexNav).
struct VoxelMapConfig {
  double resolution_m = 0.05;
  double p_hit = 0.90;       ///< ApexNav
  double p_miss = 0.48;      ///< ApexNav
  double p_min = 0.10;       ///< clamping, ApexNav
  double p_max = 0.98;       ///< clamping, ApexNav
  double p_occupied = 0.80;  ///< occupied at p >= this, ApexNav
  double max_range_m = 5.0;  ///< depth beyond this is clipped to a free-space ray
  double min_range_m = 0.0;
  [[nodiscard]] Validation validate() const;
};

class VoxelMap {
 public:
  using Config = VoxelMapConfig;


  explicit VoxelMap(const Config& config = Config{});
  VoxelMap(VoxelMap&&) noexcept = default;
  VoxelMap& operator=(VoxelMap&&) noexcept = default;
  VoxelMap(const VoxelMap&) = delete;
  VoxelMap& operator=(const VoxelMap&) = delete;
  [[nodiscard]] VoxelMap clone() const;

  /// Integrates a z-depth image (metres; NaN/inf/<=0 pixels skipped) seen from
  /// T_world_camera (optical frame). Throws InputError for a non-finite pose or
  /// a size mismatch with the intrinsics. Returns the change set.
  const OccupancyUpdate& integrate_depth(DepthImageView depth, const CameraIntrinsics& K,
                                         const Pose& T_world_camera);
  /// Integrates world points observed from `origin_world` (free along each ray,
  /// hit at the endpoint). Non-finite points are skipped.
  const OccupancyUpdate& integrate_points(std::span<const Vec3f> points_world,
                                          const Vec3& origin_world);
  /// Sets voxels to the clamped maximum (occupied) and reports the changes,
  /// e.g. v_front of the execute-review loop (Sec. V-C) or a static map.
  const OccupancyUpdate& mark_occupied(std::span<const VoxelIndex> voxels);
  /// Sets voxels to the clamped minimum (observed free).
  const OccupancyUpdate& mark_free(std::span<const VoxelIndex> voxels);

  [[nodiscard]] VoxelState state(const VoxelIndex& v) const;
  [[nodiscard]] bool is_occupied(const VoxelIndex& v) const { return state(v) == VoxelState::Occupied; }
  [[nodiscard]] bool is_known(const VoxelIndex& v) const { return state(v) != VoxelState::Unknown; }
  /// Log-odds of v (0 where unknown).
  [[nodiscard]] float log_odds(const VoxelIndex& v) const;

  /// World points (metres) of the last integrate_depth / integrate_points
  /// call's valid hits within max range: the point cloud P^t of Sec. III-A that
  /// the traversability layer's geometric source uses.
  [[nodiscard]] std::span<const Vec3f> last_points_world() const { return last_points_; }

  /// Calls f(VoxelIndex) for every occupied voxel.
  template <typename F>
  void for_each_occupied(F&& f) const;
  [[nodiscard]] size_t num_occupied() const;

  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  /// Bytes held by the occupancy layer.
  [[nodiscard]] size_t memory_bytes() const;
  [[nodiscard]] size_t num_allocated_voxels() const { return cells_.num_voxels(); }

  /// Storage: log-odds quantised to int16 (kScale per unit), kUnknown = never observed.
  using Cell = int16_t;
  static constexpr Cell kUnknown = INT16_MIN;
  static constexpr float kScale = 1000.0f;
  [[nodiscard]] const BlockGrid<Cell>& cells() const { return cells_; }

 private:
  Config config_;
  GridGeometry geometry_;
  BlockGrid<Cell> cells_{kUnknown};
  Cell l_hit_ = 0, l_miss_ = 0, l_min_ = 0, l_max_ = 0, l_occ_ = 0;
  OccupancyUpdate update_;
  std::vector<Vec3f> last_points_;
  // Scratch for de-duplicating the voxels touched by one integration.
  std::vector<uint64_t> scratch_keys_;
  std::vector<VoxelIndex> scratch_hits_;
  std::vector<VoxelIndex> scratch_misses_;
};

template <typename F>
void VoxelMap::for_each_occupied(F&& f) const {
  cells_.for_each([&](const VoxelIndex& v, Cell c) {
    if (c != kUnknown && c >= l_occ_) f(v);
  });
}

}  // namespace travexplorer
