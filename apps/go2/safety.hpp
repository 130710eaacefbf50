#pragma once
/// Safety logic of travexplorer-go2 in plain C++ (no ROS, no DDS), so it is
/// unit-tested on its own: the velocity / acceleration / yaw-rate limiter
/// every command passes through, and the monitor that decides whether the
/// robot may move at all (data watchdogs, latched e-stop, mission timeout).

#include <cstdint>
#include <string>

#include "travexplorer/core/error.hpp"
#include "travexplorer/explorer/explorer.hpp"

namespace travexplorer::go2 {

/// Limits applied to every motion command (INTERFACES.md section 5).
struct VelocityLimitsConfig {
  double v_max_mps = 1.0;           ///< planar speed |(v_x, v_y)|
  double a_max_mps2 = 0.25;         ///< planar acceleration between two commands
  double yaw_rate_max_radps = 1.0;  ///< |omega_z|
  [[nodiscard]] Validation validate() const;
};

/// Clamps commands to the limits. A stop (reset()) is immediate: the limiter
/// never ramps down a safety stop, it only ramps up again from zero.
class VelocityLimiter {
 public:
  using Config = VelocityLimitsConfig;
  /// Throws ConfigError on an invalid config.
  explicit VelocityLimiter(const Config& config = Config());
  /// The command closest to `desired` within the limits, `dt_s` after the
  /// previous one (dt_s <= 0 or non-finite values give a zero command).
  VelocityCommand limit(const VelocityCommand& desired, double dt_s);
  /// Forgets the previous command (the robot was stopped).
  void reset() { last_ = VelocityCommand{}; }
  [[nodiscard]] const VelocityCommand& last() const { return last_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  Config config_;
  VelocityCommand last_;
};

/// True when every component of `command` is within `limits` (plus `slack`).
[[nodiscard]] bool within_limits(const VelocityCommand& command, const VelocityLimitsConfig& limits,
                                 double slack = 1e-9);

/// Watchdog and mission settings (issue 9's safety section).
struct SafetyConfig {
  double odometry_timeout_s = 0.2;   ///< odometry older than this stops the robot
  double depth_timeout_s = 0.5;      ///< depth images older than this stop the robot
  double tf_timeout_s = 0.5;         ///< the camera transform older than this (or missing) stops the robot
  double mission_timeout_s = 300.0;  ///< a trial fails after 300 s (the paper)
  [[nodiscard]] Validation validate() const;
};

/// Why the robot must not move (None: it may).
enum class StopCause : uint8_t {
  None = 0,
  NotStarted,  ///< no odometry / depth / TF seen yet
  OdometryStale,
  DepthStale,
  TfMissing,
  EStop,           ///< latched until restart
  MissionTimeout,  ///< latched
  Shutdown,        ///< SIGINT / SIGTERM
};
[[nodiscard]] const char* to_string(StopCause cause);
/// True for the causes that clear by themselves when fresh data returns.
[[nodiscard]] bool is_transient(StopCause cause);

/// Decides, from arrival times of the inputs (seconds on one monotonic
/// clock), whether motion is allowed. Watchdog causes clear as soon as fresh
/// data returns; e-stop, mission timeout and shutdown latch. Not thread-safe.
class SafetyMonitor {
 public:
  using Config = SafetyConfig;
  /// Throws ConfigError on an invalid config.
  explicit SafetyMonitor(const Config& config = Config());
  /// Starts the mission clock.
  void start_mission(double now_s) { mission_start_s_ = now_s; }
  void odometry_received(double now_s) { last_odometry_s_ = now_s; }
  void depth_received(double now_s) { last_depth_s_ = now_s; }
  /// The camera transform was found; its data arrived at `now_s`.
  void tf_received(double now_s) { last_tf_s_ = now_s; }
  void trigger_estop() { estop_ = true; }
  void trigger_shutdown() { shutdown_ = true; }
  /// The most important reason to stop at `now_s`, or None.
  [[nodiscard]] StopCause evaluate(double now_s) const;
  /// Seconds since start_mission (0 before).
  [[nodiscard]] double mission_elapsed_s(double now_s) const;
  [[nodiscard]] bool estopped() const { return estop_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  Config config_;
  double mission_start_s_ = -1.0;
  double last_odometry_s_ = -1.0;
  double last_depth_s_ = -1.0;
  double last_tf_s_ = -1.0;
  bool estop_ = false;
  bool shutdown_ = false;
};

}  // namespace travexplorer::go2
