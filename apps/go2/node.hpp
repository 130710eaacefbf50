#pragma once
/// Go2Node: the Explorer on a real robot through ROS 1. Callbacks copy the
/// inputs (RealSense colour + aligned depth, camera_info, FAST-LIO2
/// odometry, pan-tilt joint states, e-stop); a planner thread steps the
/// explorer on synchronised frames whose camera pose comes from TF (so the
/// head's reported angles are honoured); the control loop at 10 Hz applies
/// the watchdogs and the limits and publishes /cmd_vel or Unitree DDS
/// requests. Perception over HTTP runs on its own worker thread, so a slow
/// model server never blocks mapping or control.

#include <atomic>
#include <memory>
#include <string>

#include "config.hpp"

namespace travexplorer::go2 {

/// How a mission ended (also written to the report).
struct MissionResult {
  bool finished = false;        ///< the explorer stopped (any reason) or the mission timed out
  bool target_reached = false;  ///< the explorer's own verdict (a robot has no ground truth)
  std::string stop_reason;      ///< explorer stop reason or "mission_timeout" / "estop" / "shutdown"
  double time_s = 0;            ///< mission wall time
  double path_length_m = 0;     ///< odometry path length
  int steps = 0;                ///< explorer steps
};

/// The runner node. Construct after ros::init; run() blocks until the mission
/// ends or shutdown is requested, then sends a stop.
class Go2Node {
 public:
  using Config = Go2Config;
  /// Call after ros_init (ros_port.hpp). Throws ConfigError / InputError for
  /// a bad config; the DDS client is created here with --output dds.
  explicit Go2Node(const Config& config);
  ~Go2Node();
  Go2Node(const Go2Node&) = delete;
  Go2Node& operator=(const Go2Node&) = delete;

  /// Runs the mission; returns how it ended (the report line is appended to config.report_path).
  MissionResult run();
  /// Async-signal-safe: makes run() send a stop and return.
  static void request_shutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace travexplorer::go2
