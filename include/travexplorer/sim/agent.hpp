#pragma once
/// Habitat-style embodied agent: a cylinder that walks on support surfaces
/// found with downward rays, climbs steps up to max_climb, never slides and
/// never falls. Discrete ObjectNav actions plus a continuous velocity mode.

#include <cstdint>
#include <optional>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/sim/ray_tracer.hpp"
#include "travexplorer/sim/rng.hpp"

namespace travexplorer::sim {

/// ObjectNav discrete actions (INTERFACES.md section 1).
enum class Action { kStop, kMoveForward, kTurnLeft, kTurnRight, kLookUp, kLookDown };

/// Name of an action as Habitat spells it ("move_forward", ...).
[[nodiscard]] const char* to_string(Action action);

/// Settings of Agent. Defaults are Habitat ObjectNav's (HM3D challenge).
struct AgentConfig {
  double forward_step_m = 0.25;
  double turn_step_deg = 30.0;
  double tilt_step_deg = 30.0;
  double min_pitch_down_deg = -30.0;  ///< most upward pitch (look_up once from level)
  double max_pitch_down_deg = 60.0;   ///< most downward pitch (look_down twice from level)
  /// The simulated robot: a cylinder of body.radius_m and body.height_m,
  /// camera at body.camera_height_m, steps up to body.max_climb_m, slopes up
  /// to body.max_slope_deg (the trunk box and the foothold reach are unused).
  RobotBody body;
  double control_period_s = 0.1;        ///< continuous mode: 10 Hz
  double pitch_rate_deg_s = 60.0;       ///< continuous mode: camera tilt rate toward command_pitch's target
  double odometry_noise_xy_m = 0.0;     ///< std dev per step of the odometry translation error
  double odometry_noise_yaw_rad = 0.0;  ///< std dev per step of the odometry heading error
  uint64_t noise_seed = 1;
  [[nodiscard]] Validation validate() const;
};

/// Ground-truth state: feet position on the support surface, heading, camera pitch.
struct AgentState {
  Vec3 position = Vec3::Zero();  ///< centre of the body's base, on the support surface
  double yaw_rad = 0;            ///< heading about +z, 0 looks along +x
  double pitch_down_rad = 0;     ///< camera tilt, positive looks down
};

/// What one step did.
struct StepOutcome {
  bool moved = false;    ///< position or orientation changed
  bool blocked = false;  ///< a translation was refused (collision, step too high, drop, slope)
};

/// Embodied agent over a RayTracer. Not thread-safe.
class Agent {
 public:
  using Config = AgentConfig;
  explicit Agent(const RayTracer& tracer, const Config& config = Config());

  /// Places the agent at `position` (z within max_climb of a support surface),
  /// resets counters and odometry. Throws InputError when no support is found
  /// there or the body intersects geometry ("start pose inside a wall").
  void reset(const Vec3& position, double yaw_rad, double pitch_down_rad = 0.0);
  /// Applies one discrete action; stop only records that it was called.
  StepOutcome step(Action action);
  /// Continuous mode: integrates body velocity (forward v_x, yaw rate omega_z)
  /// over one control period with the same collision and support rules.
  StepOutcome step_velocity(double v_x_mps, double omega_z_radps);
  /// Continuous mode: the pan-tilt head's target pitch (positive looks down,
  /// clamped to the pitch limits); each step_velocity tilts toward it at
  /// pitch_rate_deg_s. reset() clears it.
  void command_pitch(double pitch_down_rad);

  [[nodiscard]] const AgentState& state() const { return state_; }
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const RayTracer& tracer() const { return *tracer_; }
  /// Ground-truth pose of the base frame (origin at the feet, x forward, z up).
  [[nodiscard]] Pose T_world_base() const;
  /// Odometry pose relative to the reset pose (the paper's T_t); noisy when configured.
  [[nodiscard]] const Pose& T_start_base_odometry() const { return T_start_base_odom_; }
  /// Ground-truth camera pose, optical frame.
  [[nodiscard]] Pose T_world_camera() const;
  /// Sum of the 3-D displacements of all steps since reset (SPL's p).
  [[nodiscard]] double path_length_m() const { return path_length_m_; }
  [[nodiscard]] int num_steps() const { return num_steps_; }
  [[nodiscard]] bool stop_called() const { return stop_called_; }

  /// Height of the highest support surface under (x, y) reachable from height
  /// `z_from` by a step of at most max_climb up or down, no steeper than
  /// max_slope; nullopt when there is none (a drop, a wall top, a tall step).
  [[nodiscard]] std::optional<double> support_height(double x, double y, double z_from) const;
  /// True when the body standing at `position` intersects geometry above max_climb.
  [[nodiscard]] bool body_collides(const Vec3& position) const;
  /// Where a translation by `delta_xy` (z ignored) from `from` ends, or nullopt if blocked.
  [[nodiscard]] std::optional<Vec3> try_move(const Vec3& from, const Vec3& delta_xy) const;

 private:
  void apply_odometry(const Pose& before);
  [[nodiscard]] bool sweep_blocked(const Vec3& from, const Vec3& to) const;

  const RayTracer* tracer_;
  Config config_;
  AgentState state_;
  Pose T_start_base_odom_ = Pose::Identity();
  Rng rng_;
  double path_length_m_ = 0;
  int num_steps_ = 0;
  bool stop_called_ = false;
  std::optional<double> pitch_target_rad_;
};

}  // namespace travexplorer::sim
