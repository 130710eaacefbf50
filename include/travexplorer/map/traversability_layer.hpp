#pragma once
/// TraversabilityLayer: the two traversability sources of Eq. (1) — the
/// geometric set M_g from 2-D ray casting on the support plane and the semantic
/// set M_s from segmentation — plus the mode m in {g, s} with hysteresis, a
/// static mode for pre-built maps, and the final M_trav = M_m \ O_inf.
///
/// Traversable voxels are *support* voxels: the occupied voxel that contains a
/// walkable surface (the floor's top layer, a tread's top layer). A robot
/// standing on support voxel v has its feet at the top face of v.

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// Changes of O_inf. Lists may name a voxel that flipped twice within one
/// update; consumers re-check is_inflated(). Buffers reused across calls.
struct InflationUpdate {
  std::vector<VoxelIndex> became_inflated;
  std::vector<VoxelIndex> became_uninflated;
  IndexBox updated;  ///< AABB of the listed voxels
  void clear() {
    became_inflated.clear();
    became_uninflated.clear();
    updated = IndexBox{};
  }
  [[nodiscard]] bool empty() const { return became_inflated.empty() && became_uninflated.empty(); }
};

/// O_inf as TraversabilityLayer::apply_inflation reads it. IncrementalInflator
/// implements it; the layer depends on this interface only, so the inflator
/// (which reads the layer's candidates M_m) and the layer do not depend on
/// each other.
class InflatedSet {
 public:
  [[nodiscard]] virtual bool is_inflated(const VoxelIndex& v) const = 0;

 protected:
  InflatedSet() = default;
  InflatedSet(const InflatedSet&) = default;
  InflatedSet& operator=(const InflatedSet&) = default;
  ~InflatedSet() = default;
};

enum class TraversabilityMode : uint8_t {
  Geometric = 0,  ///< m = g: M_g from 2-D ray casting (regular exploration)
  Semantic = 1,   ///< m = s: M_s from segmentation (stairs, ramps)
  Static = 2,     ///< pre-built map: support voxels labelled from geometry alone
};
/// Name of a traversability mode ("geometric", "semantic", "static").
[[nodiscard]] const char* to_string(TraversabilityMode mode);

/// Changes of the candidate set M_m (the source selected by the mode, before
/// inflation is removed). The layer ACCUMULATES its candidate changes across
/// update_geometric / update_semantic / update_mode / set_mode / label_static
/// calls until apply_inflation() consumes and clears them, so a consumer that
/// runs once per cycle sees every change. Entries mean "maybe changed": a
/// voxel that flipped twice is listed in both lists; consumers re-check
/// is_candidate(). Buffers are reused across calls (capacity is kept).
struct TraversabilityUpdate {
  std::vector<VoxelIndex> became_candidate;
  std::vector<VoxelIndex> lost_candidate;
  IndexBox updated;  ///< AABB of every listed voxel
  void clear() {
    became_candidate.clear();
    lost_candidate.clear();
    updated = IndexBox{};
  }
  [[nodiscard]] bool empty() const { return became_candidate.empty() && lost_candidate.empty(); }
};

/// Changes of the final traversable set M_trav (Eq. 1). Consumed by the
/// frontier manager, the ESDF and the planner. Rewritten by every
/// apply_inflation() call; each voxel is listed at most once per call.
struct TraversableUpdate {
  std::vector<VoxelIndex> became_traversable;
  std::vector<VoxelIndex> became_untraversable;
  /// Voxels whose M_m membership may have changed (an inflated voxel joins
  /// M_m without joining M_trav); the frontier rule reads M_m in neighbour columns.
  std::vector<VoxelIndex> candidate_changed;
  IndexBox updated;  ///< B_m^t of Sec. III-C
  void clear() {
    became_traversable.clear();
    became_untraversable.clear();
    candidate_changed.clear();
    updated = IndexBox{};
  }
};

/// TraversabilityLayer settings (paper defaults; robot body from INTERFACES.md).
struct TraversabilityConfig {
  // Geometric source M_g (Sec. III-A).
  double h_min_m = 0.25;                  ///< obstacle band above the support plane: h_min < p_z - z_r
  double h_max_m = RobotBody{}.height_m;  ///< ... < h_max (the robot's height)
  bool penetrating = true;                ///< rays skip occupied cells (paper); false: stop at the first
  double max_ray_length_m = 5.0;          ///< 2-D rays longer than this are clipped at the robot end
  /// Our extension (docs/algorithms.md): also cast a 2-D ray to every point
  /// on the support plane (|p_z - z_r| <= resolution), i.e. seen floor, and
  /// mark that point's cell too. The paper casts only to obstacle points, so
  /// a view with no obstacle in the band within range (a door onto a
  /// stairwell, an open hall) adds nothing to M_g. false: the paper's rule.
  /// On by default (docs/benchmarks.md has the measurements).
  bool support_rays = true;
  // Robot body, shared with the static labelling.
  double robot_height_m = RobotBody{}.height_m;      ///< free headroom required above a support voxel
  double max_climb_m = RobotBody{}.max_climb_m;      ///< largest step between neighbouring support voxels
  double max_slope_deg = RobotBody{}.max_slope_deg;  ///< steepest support surface, over the robot footprint
  double footprint_radius_m = RobotBody{}.radius_m;  ///< disc over which the static slope is measured
  // Mode hysteresis.
  int n_enter = 3;           ///< consecutive stair frames to switch to m = s
  int n_exit = 10;           ///< consecutive frames far from stairs to switch back to g
  double stair_far_m = 1.5;  ///< "far from the stair region"
  /// Our reading of Eq. 1 (docs/algorithms.md): in m = s the candidates are
  /// M_s united with the voxels of M_g that are not observed free, so
  /// switching to s adds the stairs to the floor instead of replacing it (the
  /// frontiers then stay put across a switch), while M_g cells that a ray at
  /// a tread height marked over the stairwell stay out. false: M_s alone.
  bool semantic_keeps_geometric = true;
  /// Names the first bad field, e.g. "TraversabilityLayer.h_max_m: must be > h_min_m ...".
  [[nodiscard]] Validation validate(double resolution_m) const;
};

/// The traversability layer M_g, M_s, M_static and M_trav (Sec. III-A, Eq. 1)
/// as one flag byte per voxel. Not thread-safe; const queries may run
/// concurrently with each other.
class TraversabilityLayer {
 public:
  using Config = TraversabilityConfig;

  /// Throws ConfigError when `config.validate(geometry.resolution_m())` fails.
  TraversabilityLayer(const Config& config, const GridGeometry& geometry);
  TraversabilityLayer(TraversabilityLayer&&) noexcept = default;
  TraversabilityLayer& operator=(TraversabilityLayer&&) noexcept = default;
  TraversabilityLayer(const TraversabilityLayer&) = delete;
  TraversabilityLayer& operator=(const TraversabilityLayer&) = delete;

  /// M_g: projects the points with h_min < p_z - z_r < h_max onto the support
  /// plane z = z_r (the top of the robot's support voxel under
  /// `robot_support_world`, a point on the surface below the robot, i.e. the
  /// voxel containing robot_support_world - (0, 0, 1e-3)) and casts a 2-D ray
  /// (2-D DDA) from the robot to each projected point, marking the
  /// support-plane voxels it crosses, clipped to max_ray_length_m from the
  /// robot. The robot's own cell is always marked; an obstacle point's own
  /// cell never. With support_rays, points on the support plane
  /// (|p_z - z_r| <= resolution) also get a ray, and their own cell is marked
  /// when not blocked; cells already in M_g cast no support ray.
  /// A cell is blocked when its column holds a map-occupied voxel, or a point
  /// of this frame, whose centre is in the band (h_min, h_max) above z_r;
  /// blocked cells are skipped (penetrating) or end the ray (non-penetrating,
  /// walking outwards from the robot). Points are de-duplicated per frame by
  /// their 2-D cell; steady state allocates nothing. M_g only grows.
  /// Returns the accumulated candidate changes (see TraversabilityUpdate).
  /// Throws InputError for a non-finite robot position.
  const TraversabilityUpdate& update_geometric(const VoxelMap& map, std::span<const Vec3f> points_world,
                                               const Vec3& robot_support_world);
  /// M_s: back-projects pixels with mask != 0 (traversable categories: floor,
  /// stairs, rug, ...) and valid depth within the map's range (the VoxelMap
  /// convention: the voxel containing the hit pushed 1e-4 m along the ray) and
  /// inserts the voxel when it is a top surface of the map: occupied, with no
  /// occupied voxel directly above (integrate the same frame into `map`
  /// first). Riser faces therefore add only their top voxel. M_s only grows.
  /// Throws InputError when mask, depth and intrinsics sizes differ, the
  /// intrinsics are invalid or the pose is not a finite rigid transform.
  const TraversabilityUpdate& update_semantic(const VoxelMap& map, DepthImageView depth,
                                              ImageView<uint8_t> traversable_mask, const CameraIntrinsics& K,
                                              const Pose& T_world_camera);
  /// Proprioceptive evidence: the support voxels of the disc of `radius_m`
  /// around the robot's feet (at the layer of its support voxel, the voxel
  /// containing robot_support_world - (0, 0, 1e-3)) join M_g and M_s, since
  /// the robot stands there. The camera never sees the floor right under the
  /// robot, so without this M_s would not contain the robot's own voxel.
  /// Returns the accumulated candidate changes.
  const TraversabilityUpdate& mark_footprint(const Vec3& robot_support_world, double radius_m);
  /// Negative proprioceptive evidence: the robot was commanded onto these
  /// support voxels and its body did not get there (a voxel that holds only a
  /// sliver of the surface, or the edge face of a drop, looks like support in
  /// the map). They leave M_m and no later frame, footprint or mode brings
  /// them back. Returns the accumulated candidate changes.
  const TraversabilityUpdate& refuse_support(std::span<const VoxelIndex> voxels);
  [[nodiscard]] bool is_refused(const VoxelIndex& v) const { return flags_.get(v) & kRefused; }
  /// The candidates of the first column ahead of the feet's own along
  /// `heading_rad` (sampled every 0.01 m up to 0.1 m), within max_climb_m of
  /// the feet's support layer: where a blocked body's next move ended. Clears
  /// `out` first.
  void candidates_ahead(const Vec3& feet_world, double heading_rad, std::vector<VoxelIndex>& out) const;
  /// With semantic_keeps_geometric: follows the map's occupancy changes, so
  /// the union of m = s drops an M_g voxel once it is observed free (air)
  /// and takes it back when it is observed occupied. Call with every
  /// OccupancyUpdate of `map` before apply_inflation. Does nothing otherwise.
  void update_support(const OccupancyUpdate& occupancy);
  /// Mode hysteresis of Sec. III-A. Call once per frame. Switches to m = s
  /// after n_enter consecutive frames with `stairs_detected`, or at once when
  /// `planner_requests_stairs`; back to g after n_exit consecutive frames with
  /// `distance_to_stairs_m` > stair_far_m and no request (NaN counts as near).
  /// Leaving s resets the stair streak, so re-entering needs n_enter new
  /// frames. In Static mode this does nothing (use set_mode to leave it). A
  /// switch changes the candidate set; the returned update lists those changes.
  const TraversabilityUpdate& update_mode(bool stairs_detected, double distance_to_stairs_m,
                                          bool planner_requests_stairs);
  /// Selects the mode directly (e.g. Static after loading a map, or back to
  /// Geometric) and resets the hysteresis counters. O(allocated voxels) when
  /// the mode changes; lists the candidate changes.
  const TraversabilityUpdate& set_mode(TraversabilityMode mode);
  /// Static mode for pre-built maps (a .bt or a point cloud): a support voxel
  /// is occupied, has robot_height_m of non-occupied headroom, and is connected
  /// to a seed (or, without seeds, lies in the largest component) through
  /// horizontal 8-neighbours whose support voxel is within max_climb_m, on a
  /// surface no steeper than max_slope_deg over the footprint. Slope: inside
  /// the footprint disc the cells reachable from the voxel by 4-neighbour
  /// steps of at most ceil(tan(max_slope)) + 1 voxels form its terrace; the
  /// terrace must cover >= 1/3 of the disc and its least-squares plane must be
  /// no steeper than max_slope_deg. Larger steps (stair risers) end the
  /// terrace and are judged by the climb limit alone, so stairs pass while a
  /// steep smooth ramp fails. A seed is a point on (or up to max_climb_m
  /// above) a surface; seeds without a support voxel below are ignored, and
  /// InputError is thrown when no seed has one. Replaces the previous static
  /// set, sets the mode to Static and lists the candidate changes. The
  /// simulator's ground truth uses the same code.
  const TraversabilityUpdate& label_static(const VoxelMap& map, std::span<const Vec3> seeds_world = {});

  /// Removes inflated voxels (M_trav = M_m \ O_inf, Eq. 1): for every voxel
  /// named by `candidates`, by the layer's accumulated candidate changes and
  /// by the inflation update, sets traversable = candidate && !inflated, and
  /// reports the changes of M_trav. Then clears the accumulated candidate
  /// changes (also when `candidates` is that same object).
  const TraversableUpdate& apply_inflation(const InflatedSet& inflated, const TraversabilityUpdate& candidates,
                                           const InflationUpdate& inflation);

  /// The candidate changes accumulated since the last apply_inflation().
  [[nodiscard]] const TraversabilityUpdate& pending_candidates() const { return candidate_update_; }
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
  /// Calls f(VoxelIndex, uint8_t flags) for every voxel with any flag set.
  template <typename F>
  void for_each_flagged(F&& f) const {
    flags_.for_each([&](const VoxelIndex& v, uint8_t b) {
      if (b) f(v, b);
    });
  }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  /// Bytes held by the flags and the per-frame scratch grids.
  [[nodiscard]] size_t memory_bytes() const;

  // Bits of the per-voxel flag byte.
  static constexpr uint8_t kGeometric = 1 << 0;    ///< in M_g
  static constexpr uint8_t kSemantic = 1 << 1;     ///< in M_s
  static constexpr uint8_t kStatic = 1 << 2;       ///< in the static set
  static constexpr uint8_t kCandidate = 1 << 3;    ///< in M_m
  static constexpr uint8_t kTraversable = 1 << 4;  ///< in M_trav
  /// The voxel is observed free (kept only with semantic_keeps_geometric).
  static constexpr uint8_t kAir = 1 << 5;
  /// The robot could not stand here (refuse_support): never in M_m again.
  static constexpr uint8_t kRefused = 1 << 6;
  [[nodiscard]] const BlockGrid<uint8_t>& flags() const { return flags_; }

 private:
  /// Per-frame state of one 2-D support-plane cell (update_geometric scratch).
  struct ColumnStamp {
    uint32_t cast_frame = 0;    ///< frame in which a ray to this cell was cast
    uint32_t column_frame = 0;  ///< frame in which `blocked` was evaluated
    uint8_t blocked = 0;
  };

  [[nodiscard]] uint8_t mode_bit() const;  ///< the source bits M_m selects (one or two)
  /// max_climb_m in whole voxels (the largest step between support layers).
  [[nodiscard]] int32_t climb_voxels() const {
    return int32_t(std::floor(config_.max_climb_m / geometry_.resolution_m() + 1e-6));
  }
  void add_to_source(const VoxelIndex& v, uint8_t& flags, uint8_t bit);
  /// v in M_m for the current mode, from its flag byte.
  [[nodiscard]] bool wants_candidate(uint8_t flags) const;
  void set_candidate(const VoxelIndex& v, uint8_t& flags, bool candidate);
  void switch_mode(TraversabilityMode mode);
  [[nodiscard]] bool footprint_ok(const VoxelIndex& v);
  /// Every cell of the footprint disc around v has a support voxel at v's
  /// level (footprint_ok then holds: the terrace is the whole disc, level).
  [[nodiscard]] bool footprint_flat(const VoxelIndex& v) const;

  Config config_;
  GridGeometry geometry_;
  TraversabilityMode mode_ = TraversabilityMode::Geometric;
  BlockGrid<uint8_t> flags_{0};
  int stair_frames_ = 0;
  int far_frames_ = 0;
  TraversabilityUpdate candidate_update_;
  TraversableUpdate traversable_update_;
  // update_geometric scratch: 2-D cells folded into 3-D blocks, frame counter, endpoints.
  BlockGrid<ColumnStamp> columns_{ColumnStamp{}};
  uint32_t frame_ = 0;
  std::vector<VoxelIndex> endpoints_;
  size_t obstacle_endpoints_ = 0;  ///< endpoints_[0, n) are obstacle points, the rest support points
  // label_static scratch (batch operation).
  BlockGrid<uint8_t> static_scratch_{0};
  std::vector<VoxelIndex> queue_;
  std::vector<int32_t> local_k_;
  std::vector<int32_t> local_stack_;
  std::vector<int32_t> foot_half_width_;  ///< per disc row dy + n: |dx| <= half width
};

}  // namespace travexplorer
