#pragma once
/// ExecuteReview: the execute-review loop of Sec. V-C in the discrete action
/// space (Habitat: move_forward 0.25 m, turn_left / turn_right 30 deg). It
/// turns a 3-D path into actions toward a look-ahead waypoint, keeps the
/// predicted pose x_hat from the action model, and after a forward action
/// flags the robot as stuck when ||x_odom - x_hat|| > delta_stuck (Eq. stuck):
/// it marks v_front occupied in the VoxelMap and reports it so the caller
/// updates inflation, M_trav and the path graph and replans. Repeated failures
/// near the same goal report that goal for the dormant set. Pure logic: no
/// simulator, no clock.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// Discrete actions (Habitat ObjectNav).
enum class DiscreteAction : uint8_t { Stop = 0, MoveForward = 1, TurnLeft = 2, TurnRight = 3 };
/// Name of an action as Habitat spells it ("move_forward", ...).
[[nodiscard]] const char* to_string(DiscreteAction action);

/// ExecuteReview settings (action model from INTERFACES.md; the rest ours).
struct ExecuteReviewConfig {
  double lookahead_m = 0.5;          ///< waypoint: first path point this far (arc length) past the nearest one
  double forward_step_m = 0.25;      ///< move_forward
  double turn_step_deg = 30.0;       ///< turn_left / turn_right
  double turn_threshold_deg = 15.0;  ///< turn when |delta yaw| > this
  double stuck_distance_m = 0.10;    ///< delta_stuck (horizontal)
  double goal_reached_m = 0.20;      ///< Stop when the path end is this close (horizontal)
  double front_distance_m = 0.25;    ///< v_front: this far ahead of the robot centre
  double front_min_height_m = 0.30;  ///< v_front column above the support surface: from ...
  double front_max_height_m = 0.60;  ///< ... to (inside the inflation band 0.25-0.88 m)
  int max_failures = 3;              ///< failures near one goal before it goes dormant
  double same_goal_radius_m = 0.5;   ///< goals closer than this count as the same
  /// Names the bad field, e.g. "ExecuteReview.forward_step_m: must be > 0 (got 0)".
  [[nodiscard]] Validation validate() const;
};

/// Planar robot pose: position of the feet on the support surface (m) and yaw (rad).
struct PlanarPose {
  Vec3 position = Vec3::Zero();
  double yaw_rad = 0.0;
};

/// Outcome of review().
struct ReviewResult {
  bool stuck = false;                      ///< the last forward action failed
  std::vector<VoxelIndex> blocked;         ///< v_front voxels marked occupied (when stuck)
  std::optional<VoxelIndex> dormant_goal;  ///< goal to move to the dormant set
  double error_m = 0.0;                    ///< ||x_odom - x_hat|| (horizontal)
  /// The map's change set of marking v_front (valid until the map changes
  /// again); feed it to IncrementalInflator::update. nullptr when not stuck.
  const OccupancyUpdate* occupancy = nullptr;
};

/// Discrete execute-review loop. Not thread-safe.
class ExecuteReview {
 public:
  using Config = ExecuteReviewConfig;
  /// Throws ConfigError on an invalid config.
  explicit ExecuteReview(const Config& config = Config{});

  /// The look-ahead waypoint on `path_world` (support-voxel centres or
  /// standing points, source first) for a robot at `position`.
  [[nodiscard]] Vec3 waypoint(const Vec3& position, std::span<const Vec3> path_world) const;
  /// Chooses the next action toward the waypoint and records the predicted
  /// pose x_hat of the action model. Stop when the path end is within
  /// goal_reached_m or the path is empty.
  DiscreteAction next_action(const PlanarPose& pose, std::span<const Vec3> path_world);
  /// After the action: compares odometry with x_hat. When a forward action
  /// fell short by more than delta_stuck, marks v_front (a column
  /// front_min..front_max above the support surface, front_distance ahead of
  /// `odom`) occupied in `map` and counts a failure for `goal`; after
  /// max_failures near the same goal it reports that goal as dormant and
  /// resets the count. The caller integrates result.occupancy into inflation
  /// and M_trav and replans.
  const ReviewResult& review(const PlanarPose& odom, VoxelMap& map, const VoxelIndex& goal);

  /// x_hat after the last next_action().
  [[nodiscard]] const PlanarPose& predicted() const { return predicted_; }
  [[nodiscard]] DiscreteAction last_action() const { return last_action_; }
  [[nodiscard]] int failures() const { return failures_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  Config config_;
  PlanarPose predicted_;
  DiscreteAction last_action_ = DiscreteAction::Stop;
  std::optional<VoxelIndex> failure_goal_;
  int failures_ = 0;
  ReviewResult result_;
};

/// Angle wrapped to (-pi, pi].
[[nodiscard]] double wrap_angle(double a_rad);

}  // namespace travexplorer
