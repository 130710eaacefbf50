#pragma once
/// FALLBACK until the explorer's continuous mode fills ExplorerOutput.velocity:
/// executes one discrete ObjectNav action (move 0.25 m, turn 30 deg, tilt
/// 30 deg) as a stream of velocity commands closed on the odometry, so the
/// robot runner works with the discrete explorer. Plain C++, unit-tested.

#include <cstdint>
#include <optional>

#include "travexplorer/core/error.hpp"
#include "travexplorer/explorer/explorer.hpp"
#include "safety.hpp"

namespace travexplorer::go2 {

/// Settings of DiscreteActionExecutor (the action model is Habitat's).
struct DiscreteExecutorConfig {
  double forward_step_m = 0.25;
  double turn_step_deg = 30.0;
  double tilt_step_deg = 30.0;
  double min_pitch_down_deg = -30.0;
  double max_pitch_down_deg = 60.0;
  double position_tolerance_m = 0.01;  ///< a move is done this close to its end
  double yaw_tolerance_deg = 1.0;      ///< a turn is done this close to its end
  double tilt_tolerance_deg = 2.0;     ///< a tilt is done when the head is this close
  double stall_time_s = 1.5;           ///< a move that makes no progress for this long ends (blocked)
  double max_action_time_s = 6.0;      ///< any action ends after this long
  [[nodiscard]] Validation validate() const;
};

/// Planar odometry pose.
struct PlanarState {
  double x_m = 0, y_m = 0, yaw_rad = 0;
};
/// The planar state of a base pose (yaw about +z).
[[nodiscard]] PlanarState planar_state(const Pose& T_world_base);

/// Runs one action at a time. update() returns the desired (unclamped, but
/// already respecting v_max / a_max / yaw-rate so the limiter does not
/// overshoot the end) body velocity.
class DiscreteActionExecutor {
 public:
  using Config = DiscreteExecutorConfig;
  /// Throws ConfigError on an invalid config.
  explicit DiscreteActionExecutor(const Config& config = Config());
  /// Starts `action` from the current state and head pitch.
  void start(ExplorerAction action, const PlanarState& state, double pitch_down_rad, double now_s);
  /// Desired velocity for the next control period of `period_s`.
  VelocityCommand update(const PlanarState& state, double pitch_down_rad, double now_s, double period_s,
                         const VelocityLimitsConfig& limits);
  /// True when no action is running (finished, or never started).
  [[nodiscard]] bool idle() const { return !active_; }
  /// The head pitch the current action wants (look up / down), if any.
  [[nodiscard]] std::optional<double> pitch_target_rad() const { return pitch_target_; }
  [[nodiscard]] ExplorerAction action() const { return action_; }
  /// A safety stop held the robot for `dt_s`: the action's timers shift and
  /// the move ramps up again from rest.
  void pause_for(double dt_s) {
    start_time_s_ += dt_s;
    last_progress_time_s_ += dt_s;
    v_prev_mps_ = 0;
  }
  /// Ends the current action now.
  void abort() { active_ = false; }

 private:
  Config config_;
  ExplorerAction action_ = ExplorerAction::Stop;
  bool active_ = false;
  PlanarState start_;
  double target_yaw_rad_ = 0;
  std::optional<double> pitch_target_;
  double start_time_s_ = 0;
  double best_progress_m_ = 0;
  double last_progress_time_s_ = 0;
  double v_prev_mps_ = 0;
};

}  // namespace travexplorer::go2
