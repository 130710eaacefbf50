#pragma once
/// IncrementalInflator: the inflated obstacle set O_inf of Sec. III-B.
/// Only occupied voxels that are not traversable candidates (O \ M_m) are
/// inflation sources; the kernel is anisotropic: a disc of radius r_xy in the
/// xy-plane and a downward-only range along z (the robot is referenced at the
/// centre of its bottom support plane).

#include <cstdint>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// Changes of O_inf. Lists may name a voxel that flipped twice within one
/// update; consumers re-check is_inflated(). Buffers reused across calls.
struct InflationUpdate {
  std::vector<VoxelIndex> became_inflated;
  std::vector<VoxelIndex> became_uninflated;
  IndexBox updated;
  void clear() {
    became_inflated.clear();
    became_uninflated.clear();
    updated = IndexBox{};
  }
};

struct InflatorConfig {
  double radius_xy_m = 0.18;    ///< r_xy: the agent radius (Habitat/INTERFACES.md)
  double min_height_m = 0.25;   ///< sources closer than this above a voxel do not inflate it (climbable: > max climb 0.2 m)
  double max_height_m = 0.88;   ///< downward range: sources up to the robot's height above a voxel inflate it
  [[nodiscard]] Validation validate(double resolution_m) const;
};

class IncrementalInflator {
 public:
  using Config = InflatorConfig;

  IncrementalInflator(const Config& config, const GridGeometry& geometry);

  /// Incremental update (Eqs. 2-3): re-evaluates the source status of every
  /// voxel named by the occupancy and candidate change sets and updates O_inf
  /// around the ones that changed. Cost O(n) in changed voxels.
  const InflationUpdate& update(const VoxelMap& map, const TraversabilityLayer& trav,
                                const OccupancyUpdate& occupancy, const TraversabilityUpdate& candidates);
  /// Reference implementation: recomputes O_inf from scratch over the whole map.
  const InflationUpdate& inflate_full(const VoxelMap& map, const TraversabilityLayer& trav);

  /// v in O_inf.
  [[nodiscard]] bool is_inflated(const VoxelIndex& v) const { return counts_.get(v) != 0; }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] size_t memory_bytes() const;

 private:
  Config config_;
  GridGeometry geometry_;
  BlockGrid<uint16_t> counts_{0};  ///< per voxel: number of sources whose kernel covers it
  // The implementation may add members below (kernel offsets, source bits, buffers).
  std::vector<VoxelIndex> kernel_;  ///< offsets of N_inf relative to a source
  BlockGrid<uint8_t> is_source_{0};
  InflationUpdate update_;
};

}  // namespace travexplorer
