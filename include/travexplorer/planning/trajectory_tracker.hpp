#pragma once
/// TrajectoryTracker: turns a BSplineTrajectory (or, as the fallback, the
/// searched path) and the robot's planar pose into body-velocity commands
/// (v_x, v_y, omega_z) once per control period (10 Hz), with feed-forward
/// velocity plus proportional position and heading feedback, clamped to the
/// velocity, acceleration and yaw-rate limits (Sec. V-D, continuous control).

#include <functional>
#include <span>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/planning/bspline_optimizer.hpp"
#include "travexplorer/planning/execute_review.hpp"

namespace travexplorer {

/// True when the robot can stand at a support-surface point (e.g. a
/// traversable voxel of the map just below or above it).
using StandingCheck = std::function<bool(const Vec3&)>;

/// True when every point of the straight segment a-b (sampled every
/// `step_m`, z interpolated, `a` excluded) passes `standing`.
[[nodiscard]] bool segment_supported(const Vec3& a, const Vec3& b, const StandingCheck& standing, double step_m = 0.05);

/// Index of the path point nearest `position` (horizontal distance plus half
/// the height difference, so a tread above or below counts as farther).
/// Requires a non-empty path.
[[nodiscard]] size_t nearest_path_point(std::span<const Vec3> path_world, const Vec3& position);

/// Body-frame velocity command: forward, left, yaw rate.
struct BodyVelocityCommand {
  double v_x_mps = 0.0;
  double v_y_mps = 0.0;
  double omega_z_radps = 0.0;
};

/// Tracker settings (limits: the paper's Go2 values).
struct TrajectoryTrackerConfig {
  double period_s = 0.1;            ///< 10 Hz
  double v_max_mps = 1.0;           ///< |(v_x, v_y)| limit
  double a_max_mps2 = 0.25;         ///< |change of (v_x, v_y)| per period / period_s limit
  double yaw_rate_max_radps = 1.0;  ///< |omega_z| limit
  double k_position = 1.0;          ///< 1/s, position error feedback
  double k_yaw = 1.5;               ///< 1/s, heading error feedback
  /// true (Go2): lateral velocity allowed. false (differential-drive agent):
  /// v_y = 0, the forward speed is the world velocity's component along the
  /// heading and zero when the heading error exceeds heading_gate_rad.
  bool holonomic = true;
  double heading_gate_rad = 0.6;
  double path_speed_mps = 0.5;     ///< path following: cruise speed
  double path_lookahead_m = 0.3;   ///< path following: carrot distance (arc length; longer cuts corners into walls)
  double goal_tolerance_m = 0.15;  ///< stop this close to the end of the path or (past its end) the trajectory
  [[nodiscard]] Validation validate() const;
};

/// Stateful tracker (remembers the last command for the acceleration clamp).
/// Not thread-safe.
class TrajectoryTracker {
 public:
  using Config = TrajectoryTrackerConfig;
  /// Throws ConfigError.
  explicit TrajectoryTracker(const Config& config = Config());

  /// Forgets the last command (the robot is at rest).
  void reset();
  /// Command toward trajectory(time_s - trajectory.start_time_s). Past the
  /// end it approaches the end point and brakes within goal_tolerance_m. Throws InputError for a non-finite pose or
  /// time.
  BodyVelocityCommand track(const BSplineTrajectory& trajectory, const PlanarPose& pose, double time_s);
  /// Fallback: pursue the point `path_lookahead_m` ahead on `path_world`
  /// at path_speed_mps, braking with a_max before its end. Zero at the end.
  /// With `standing`, the carrot is the farthest point within the look-ahead
  /// whose straight chord from the robot stays on standing ground (at least
  /// the next path point), so the pursuit does not cut a corner of the path
  /// over a drop or through an inflated obstacle (the open side of a stair,
  /// the well between the flights of a U stair). `speed_mps` < 0: cruise
  /// at path_speed_mps; 0 brakes (a_max) while steering along the path.
  BodyVelocityCommand track_path(std::span<const Vec3> path_world, const PlanarPose& pose,
                                 const StandingCheck* standing = nullptr, double speed_mps = -1.0);
  /// Safety stop: zeroes the translation of the last command (the next
  /// command accelerates from rest), keeps its yaw rate, and returns it.
  BodyVelocityCommand stop_translation();
  /// A zero command through the acceleration clamp (braking).
  BodyVelocityCommand brake();

  [[nodiscard]] const BodyVelocityCommand& last_command() const { return last_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  /// World-frame desired horizontal velocity and heading -> clamped body command.
  BodyVelocityCommand command(const Vec3& v_world, double heading_ref_rad, double omega_ff_radps,
                              const PlanarPose& pose);
  Config config_;
  BodyVelocityCommand last_;
};

}  // namespace travexplorer
