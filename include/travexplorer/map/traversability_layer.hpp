#pragma once
/// TraversabilityLayer: the two traversability sources of Eq. (1) — the
/// geometric set M_g from 2-D ray casting on the support plane and the semantic
/// set M_s from segmentation — plus the mode m in {g, s} with hysteresis, a
/// static mode for pre-built maps, and the final M_trav = M_m \ O_inf.
///
/// Traversable voxels are *support* voxels: the occupied voxel that contains a
/// walkable surface (the floor's top layer, a tread's top layer). A robot
/// standing on support voxel v has its feet at the top face of v.

#include <cstdint>
#include <span>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

class IncrementalInflator;
struct InflationUpdate;

enum class TraversabilityMode : uint8_t {
  Geometric = 0,  ///< m = g: M_g from 2-D ray casting (regular exploration)
  Semantic = 1,   ///< m = s: M_s from segmentation (stairs, ramps)
  Static = 2,     ///< pre-built map: support voxels labelled from geometry alone
};

/// Changes of the candidate set M_m (the source selected by the mode, before
/// inflation is removed). Buffers reused across calls.
struct TraversabilityUpdate {
  std::vector<VoxelIndex> became_candidate;
  std::vector<VoxelIndex> lost_candidate;
  IndexBox updated;
  void clear() {
    became_candidate.clear();
    lost_candidate.clear();
    updated = IndexBox{};
  }
};

/// Changes of the final traversable set M_trav (Eq. 1). Consumed by the
/// frontier manager, the ESDF and the planner.
struct TraversableUpdate {
  std::vector<VoxelIndex> became_traversable;
  std::vector<VoxelIndex> became_untraversable;
  IndexBox updated;  ///< B_m^t of Sec. III-C
  void clear() {
    became_traversable.clear();
    became_untraversable.clear();
    updated = IndexBox{};
  }
};

struct TraversabilityConfig {
  // Geometric source M_g (Sec. III-A).
  double h_min_m = 0.25;         ///< obstacle band above the support plane: h_min < p_z - z_r
  double h_max_m = 0.88;         ///< ... < h_max (the robot's height)
  bool penetrating = true;       ///< rays skip occupied cells (paper); false: stop at the first
  double max_ray_length_m = 5.0; ///< 2-D rays longer than this are clipped at the robot end
  // Robot body, shared with the static labelling.
  double robot_height_m = 0.88;  ///< free headroom required above a support voxel
  double max_climb_m = 0.20;     ///< largest step between neighbouring support voxels
  double max_slope_deg = 45.0;   ///< steepest support surface, over the robot footprint
  double footprint_radius_m = 0.18;
  // Mode hysteresis.
  int n_enter = 3;               ///< consecutive stair frames to switch to m = s
  int n_exit = 10;               ///< consecutive frames far from stairs to switch back to g
  double stair_far_m = 1.5;      ///< "far from the stair region"
  [[nodiscard]] Validation validate(double resolution_m) const;
};

class TraversabilityLayer {
 public:
  using Config = TraversabilityConfig;

  TraversabilityLayer(const Config& config, const GridGeometry& geometry);
  TraversabilityLayer(TraversabilityLayer&&) noexcept = default;
  TraversabilityLayer& operator=(TraversabilityLayer&&) noexcept = default;
  TraversabilityLayer(const TraversabilityLayer&) = delete;
  TraversabilityLayer& operator=(const TraversabilityLayer&) = delete;

  /// M_g: projects the points with h_min < p_z - z_r < h_max onto the support
  /// plane z = z_r (the top of the robot's support voxel under
  /// `robot_support_world`, a point on the surface below the robot) and casts
  /// a 2-D ray from each to the robot, marking the support-plane voxels it
  /// crosses; cells whose column holds an occupied voxel in the band are
  /// skipped (penetrating) or end the ray (non-penetrating).
  const TraversabilityUpdate& update_geometric(const VoxelMap& map,
                                               std::span<const Vec3f> points_world,
                                               const Vec3& robot_support_world);
  /// M_s: back-projects pixels with mask != 0 (traversable categories: floor,
  /// stairs, rug, ...) through the depth image and inserts their voxels.
  /// Throws InputError when mask, depth and intrinsics sizes differ.
  const TraversabilityUpdate& update_semantic(const VoxelMap& map, DepthImageView depth,
                                              ImageView<uint8_t> traversable_mask,
                                              const CameraIntrinsics& K, const Pose& T_world_camera);
  /// Mode hysteresis of Sec. III-A. Call once per frame. Switches to m = s
  /// after n_enter consecutive frames with `stairs_detected`, or at once when
  /// `planner_requests_stairs`; back to g after n_exit consecutive frames with
  /// `distance_to_stairs_m` > stair_far_m and no request. A switch changes the
  /// candidate set; the returned update lists those changes.
  const TraversabilityUpdate& update_mode(bool stairs_detected, double distance_to_stairs_m,
                                          bool planner_requests_stairs);
  /// Static mode for pre-built maps (a .bt or a point cloud): a support voxel
  /// is occupied, has robot_height_m of non-occupied headroom, and is connected
  /// to a seed (or, without seeds, lies in the largest component) through
  /// neighbours within max_climb_m, on a surface no steeper than max_slope_deg
  /// over the footprint. Sets the mode to Static. The simulator's ground truth
  /// uses the same code.
  const TraversabilityUpdate& label_static(const VoxelMap& map, std::span<const Vec3> seeds_world = {});

  /// Removes inflated voxels (M_trav = M_m \ O_inf) for the voxels named by the
  /// candidate and inflation updates, and reports the changes of M_trav.
  const TraversableUpdate& apply_inflation(const IncrementalInflator& inflator,
                                           const TraversabilityUpdate& candidates,
                                           const InflationUpdate& inflation);

  [[nodiscard]] TraversabilityMode mode() const { return mode_; }
  [[nodiscard]] bool in_geometric(const VoxelIndex& v) const { return flags_.get(v) & kGeometric; }
  [[nodiscard]] bool in_semantic(const VoxelIndex& v) const { return flags_.get(v) & kSemantic; }
  [[nodiscard]] bool in_static(const VoxelIndex& v) const { return flags_.get(v) & kStatic; }
  /// v in M_m for the current mode m (before inflation).
  [[nodiscard]] bool is_candidate(const VoxelIndex& v) const { return flags_.get(v) & kCandidate; }
  /// v in M_trav (Eq. 1): candidate and not inflated.
  [[nodiscard]] bool is_traversable(const VoxelIndex& v) const { return flags_.get(v) & kTraversable; }

  /// Calls f(VoxelIndex) for every voxel of M_trav.
  template <typename F>
  void for_each_traversable(F&& f) const {
    flags_.for_each([&](const VoxelIndex& v, uint8_t b) {
      if (b & kTraversable) f(v);
    });
  }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] size_t memory_bytes() const { return flags_.memory_bytes(); }

  // Bits of the per-voxel flag byte.
  static constexpr uint8_t kGeometric = 1 << 0;   ///< in M_g
  static constexpr uint8_t kSemantic = 1 << 1;    ///< in M_s
  static constexpr uint8_t kStatic = 1 << 2;      ///< in the static set
  static constexpr uint8_t kCandidate = 1 << 3;   ///< in M_m
  static constexpr uint8_t kTraversable = 1 << 4; ///< in M_trav
  [[nodiscard]] const BlockGrid<uint8_t>& flags() const { return flags_; }

 private:
  Config config_;
  GridGeometry geometry_;
  TraversabilityMode mode_ = TraversabilityMode::Geometric;
  BlockGrid<uint8_t> flags_{0};
  int stair_frames_ = 0;
  int far_frames_ = 0;
  TraversabilityUpdate candidate_update_;
  TraversableUpdate traversable_update_;
};

}  // namespace travexplorer
