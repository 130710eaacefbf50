#pragma once
/// The ROS 1 side of travexplorer-go2 and its sim bridge behind plain C++17
/// types. ROS 1's generated message headers do not compile as C++20
/// (std::allocator<void>::rebind is gone), while the travexplorer headers
/// need C++20, so every ROS call lives in ros_port.cpp (built as C++17) and
/// the node logic only sees these structs. This header includes neither ROS
/// nor travexplorer.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "topics.hpp"

namespace travexplorer::go2 {

/// A received sensor_msgs/Image (data valid during the callback only).
struct PortImage {
  double stamp_s = 0;
  std::string encoding;
  uint32_t width = 0, height = 0, step = 0;
  bool big_endian = false;
  const uint8_t* data = nullptr;
  size_t size = 0;
};
/// A sensor_msgs/CameraInfo (K row-major, ROS pixel convention).
struct PortCameraInfo {
  double stamp_s = 0;
  uint32_t width = 0, height = 0;
  std::array<double, 9> K{};
};
/// A pose (odometry, transforms): position and quaternion (w, x, y, z).
struct PortPose {
  double stamp_s = 0;
  std::array<double, 3> p{};
  std::array<double, 4> q_wxyz{1, 0, 0, 0};
};
/// A sensor_msgs/JointState.
struct PortJointState {
  double stamp_s = 0;
  std::vector<std::string> names;
  std::vector<double> positions;
};
/// Result of a TF lookup.
struct PortTransform {
  bool ok = false;
  PortPose pose;
  std::string error;
};
/// One visualization_msgs/Marker (types and actions as the message's constants).
struct PortMarker {
  std::string ns;
  int id = 0;
  int type = 0;    ///< 6 CUBE_LIST, 8 POINTS, 4 LINE_STRIP, 9 TEXT_VIEW_FACING
  int action = 0;  ///< 0 ADD, 2 DELETE, 3 DELETEALL
  std::array<double, 3> scale{0.05, 0.05, 0.05};
  std::array<float, 4> rgba{1, 1, 1, 1};
  std::array<double, 3> position{};
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<float, 4>> colors;
  std::string text;
};
inline constexpr int kMarkerLineStrip = 4, kMarkerCubeList = 6, kMarkerPoints = 8, kMarkerText = 9;
inline constexpr int kMarkerAdd = 0, kMarkerDelete = 2, kMarkerDeleteAll = 3;

/// ros::init without ROS's SIGINT handler (the apps install their own).
void ros_init(int& argc, char** argv, const std::string& node_name);
/// ros::ok().
[[nodiscard]] bool ros_ok();
/// ROS time now (seconds; wall time unless /use_sim_time).
[[nodiscard]] double ros_now_s();
void ros_log_info(const std::string& text);
void ros_log_warn(const std::string& text);
void ros_log_error(const std::string& text);

/// Topics of the runner node.
struct RunnerTopics {
  TopicsConfig names;
  bool sim_inputs = false;  ///< subscribe to the SIMULATION topics
  bool lockstep = false;    ///< SIMULATION: advertise the lock-step acknowledgement
  bool cmd_vel_out = true;  ///< advertise /cmd_vel
};
/// Callbacks of the runner node (called on ROS spinner threads).
struct RunnerCallbacks {
  std::function<void(const PortImage&)> color, depth, instance_ids;
  std::function<void(const PortCameraInfo&)> camera_info;
  std::function<void(const PortPose&)> odometry;
  std::function<void(const PortJointState&)> joints;
  std::function<void(bool)> estop;
  std::function<void(const std::string&)> sim_instances;
};

/// The runner's ROS connections (subscriptions, publishers, TF buffer, spinner).
class RunnerPort {
 public:
  /// Subscribes and advertises; starts a 2-thread spinner.
  static std::unique_ptr<RunnerPort> create(const RunnerTopics& topics, RunnerCallbacks callbacks);
  virtual ~RunnerPort() = default;
  virtual void publish_cmd_vel(double v_x, double v_y, double omega_z) = 0;
  virtual void publish_pan_tilt(const std::string& pan_joint, const std::string& tilt_joint, double pan_rad,
                                double tilt_rad, double rate_radps) = 0;
  virtual void publish_status(const std::string& json) = 0;
  virtual void publish_markers(const std::string& frame, double stamp_s, const std::vector<PortMarker>& markers) = 0;
  /// SIMULATION (lock-step): the JSON acknowledgement of one bridge frame.
  virtual void publish_lockstep_ack(const std::string& json) = 0;
  /// TF target <- source at `stamp_s` (0: the latest), waiting up to `timeout_s`.
  [[nodiscard]] virtual PortTransform lookup(const std::string& target, const std::string& source, double stamp_s,
                                             double timeout_s) = 0;
};

/// Topics the sim bridge serves (fixed names, INTERFACES.md section 3).
struct BridgeCallbacks {
  std::function<void(double v_x, double omega_z)> cmd_vel;
  std::function<void(const PortJointState&)> pan_tilt_command;
  std::function<void(bool)> pause_odometry;
  std::function<void(const std::string&)> lockstep_ack;  ///< /sim/lockstep_ack (JSON)
};
/// One rendered frame to publish (all images share `stamp_s`).
struct BridgeFrame {
  double stamp_s = 0;
  uint32_t width = 0, height = 0;
  const uint8_t* rgb = nullptr;         ///< 3 bytes per pixel
  const uint16_t* depth_mm = nullptr;   ///< 16UC1
  const int32_t* instance = nullptr;    ///< 32SC1, may be null
  std::array<double, 4> fx_fy_cx_cy{};  ///< ROS pixel convention
};

/// The sim bridge's ROS connections.
class BridgePort {
 public:
  static std::unique_ptr<BridgePort> create(BridgeCallbacks callbacks);
  virtual ~BridgePort() = default;
  virtual void publish_frame(const BridgeFrame& frame) = 0;
  /// /Odometry (camera_init -> body) and TF camera_init -> body -> pan_link -> tilt_link, joint states.
  virtual void publish_state(double stamp_s, const PortPose& T_odom_body, double v_x, double omega_z,
                             const std::array<double, 3>& body_to_pan, double tilt_rad) = 0;
  /// The static tilt_link -> camera_color_optical_frame rotation.
  virtual void publish_static_optical() = 0;
  virtual void publish_instances(const std::string& json) = 0;
  virtual void publish_ground_truth(const std::string& json) = 0;
  /// /clock (rosgraph_msgs/Clock) for nodes with /use_sim_time.
  virtual void publish_clock(double t_s) = 0;
};

}  // namespace travexplorer::go2
