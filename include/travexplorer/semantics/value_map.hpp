#pragma once
/// Spatial value map of Sec. IV-B: V = (s, r) on traversable support voxels,
/// fed with one image-text score per frame (Eq. 7).

#include <cstdint>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"

namespace travexplorer {

class TraversabilityLayer;

/// ValueMap settings.
struct ValueMapConfig {
  double max_range_m = 5.0;             ///< voxels farther from the camera are not updated
  double depth_tolerance_m = 0.10;      ///< visible when projected depth <= measured + this
  double neighbourhood_radius_m = 0.5;  ///< semantic utility: max s within this radius
  /// Names the first bad field, e.g. "ValueMap.max_range_m: must be > 0 (got 0)".
  [[nodiscard]] Validation validate() const;
};

/// (s, r) of one voxel: value and reliability, both in [0, 1]; r = 0 = never observed.
struct ValueCell {
  float s = 0.0f;
  float r = 0.0f;
};

/// What one update() changed.
struct ValueMapFrameStats {
  size_t voxels_tested = 0;   ///< traversable voxels in range examined
  size_t voxels_updated = 0;  ///< visible ones that received Eq. 7
};

/// The value map. Not thread-safe; const queries may run concurrently.
class ValueMap {
 public:
  using Config = ValueMapConfig;

  /// Throws ConfigError for an invalid config.
  ValueMap(const Config& config, const GridGeometry& geometry);

  /// Eq. 7 with omega = cos^2(pi theta / theta_FOV) on every visible
  /// traversable voxel: a voxel of `trav` whose top-face centre is within
  /// max_range_m, in front of the camera, projects into the image, and whose
  /// z-depth is <= the measured depth at its pixel + depth_tolerance_m
  /// (pixels without a valid depth hide the voxel). theta is the horizontal
  /// (xy-plane) angle between the camera heading and the ray to the voxel,
  /// theta_FOV = K.hfov_rad(). Throws InputError for a score outside [0, 1],
  /// a depth size mismatch, bad intrinsics or a bad pose. Steady state
  /// allocates nothing (new value blocks only where new traversable voxels are seen).
  const ValueMapFrameStats& update(double score, DepthImageView depth, const CameraIntrinsics& K,
                                   const Pose& T_world_camera, const TraversabilityLayer& trav);

  /// (s, r) of v; r = 0 where never updated.
  [[nodiscard]] ValueCell value(const VoxelIndex& v) const { return cells_.get(v); }
  /// Semantic utility of a candidate voxel: max s over observed (r > 0)
  /// traversable voxels within neighbourhood_radius_m (Euclidean, voxel
  /// centres); 0 when none. O(radius^3).
  [[nodiscard]] double utility(const VoxelIndex& candidate, const TraversabilityLayer& trav) const;
  /// The Eq. 7 fusion of one observation into (s, r).
  [[nodiscard]] static ValueCell fuse(ValueCell prev, double omega, double score);

  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const ValueMapFrameStats& last_stats() const { return stats_; }
  [[nodiscard]] const BlockGrid<ValueCell>& cells() const { return cells_; }

 private:
  Config config_;
  GridGeometry geometry_;
  BlockGrid<ValueCell> cells_{ValueCell{}};
  ValueMapFrameStats stats_;
};

}  // namespace travexplorer
