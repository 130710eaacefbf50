#pragma once
/// BodyCollisionChecker: the robot body as an oriented box (Go2 size by
/// default) checked with FCL against the occupied voxels of the VoxelMap,
/// held as an OctoMap octree (fcl::OcTree) that is updated incrementally from
/// the map's change sets. Poses are sampled along a trajectory with the yaw
/// along the horizontal velocity and the pitch along the slope (Sec. V-D:
/// "a colliding trajectory is rejected and the planner falls back to the path").

#include <memory>
#include <optional>
#include <span>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/bspline_optimizer.hpp"

namespace travexplorer {

/// Body box and sampling. The box spans [bottom_clearance_m, height_m] above
/// the feet (the legs below it step over treads up to the inflator's
/// min_height 0.25 m), length along the heading, width across it.
struct BodyCollisionConfig {
  double length_m = RobotBody{}.trunk.length_m;
  double width_m = RobotBody{}.trunk.width_m;
  double height_m = RobotBody{}.trunk.top_m;               ///< top of the box above the feet
  double bottom_clearance_m = RobotBody{}.trunk.bottom_m;  ///< bottom of the box above the feet
  double sample_spacing_m = 0.05;                          ///< poses along the trajectory at most this far apart
  bool pitch_with_slope = true;                            ///< pitch the box along the trajectory's climb angle
  [[nodiscard]] Validation validate() const;
};

/// FCL box-versus-octree checker. Not thread-safe for updates; checks are const.
class BodyCollisionChecker {
 public:
  using Config = BodyCollisionConfig;
  /// Voxels of `resolution_m` (the VoxelMap's). Throws ConfigError.
  BodyCollisionChecker(const Config& config, double resolution_m);
  ~BodyCollisionChecker();
  BodyCollisionChecker(BodyCollisionChecker&&) noexcept;
  BodyCollisionChecker& operator=(BodyCollisionChecker&&) noexcept;

  /// Replaces the obstacle set by every occupied voxel of `map`. O(occupied).
  void rebuild(const VoxelMap& map);
  /// Applies a change set of the map (became_occupied / became_unoccupied). O(changes).
  void update(const OccupancyUpdate& update);
  /// Adds voxels as occupied (tests, static maps).
  void add_occupied(std::span<const VoxelIndex> voxels);

  /// True when the body standing with its feet at `feet_world`, heading
  /// `yaw_rad` and nose-up pitch `pitch_rad` intersects an occupied voxel.
  [[nodiscard]] bool collides(const Vec3& feet_world, double yaw_rad, double pitch_rad = 0.0) const;
  /// Local time (s) of the first colliding pose along `trajectory`, or none.
  /// The yaw follows the horizontal velocity (`initial_yaw_rad` while it is
  /// below 0.05 m/s).
  [[nodiscard]] std::optional<double> first_collision_s(const BSplineTrajectory& trajectory,
                                                        double initial_yaw_rad) const;
  /// Index of the first colliding point of a polyline walked with the yaw
  /// along each segment, or none.
  [[nodiscard]] std::optional<size_t> first_collision(std::span<const Vec3> path_world) const;

  [[nodiscard]] size_t num_occupied() const;
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  struct Impl;
  Config config_;
  double resolution_m_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace travexplorer
