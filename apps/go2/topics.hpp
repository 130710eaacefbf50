#pragma once
/// The runner's ROS topic names in plain C++17 (no ROS, no travexplorer), so
/// that Go2Config (read from YAML) and the ROS port (C++17) share one struct;
/// the sim bridge publishes the robot's topics under the default names.

#include <string>

namespace travexplorer::go2 {

/// ROS topics (relative names resolve in the node's namespace).
struct TopicsConfig {
  std::string color = "camera/color/image_raw";                   ///< sensor_msgs/Image rgb8
  std::string depth = "camera/aligned_depth_to_color/image_raw";  ///< sensor_msgs/Image 16UC1 mm or 32FC1 m
  std::string camera_info = "camera/color/camera_info";           ///< sensor_msgs/CameraInfo
  std::string odometry = "/Odometry";                             ///< nav_msgs/Odometry (FAST-LIO2)
  std::string cmd_vel = "/cmd_vel";                               ///< geometry_msgs/Twist out
  std::string pan_tilt_command = "/pan_tilt/command";             ///< sensor_msgs/JointState out (pan, tilt)
  std::string pan_tilt_state = "/pan_tilt/joint_states";          ///< sensor_msgs/JointState in
  std::string estop = "/travexplorer/estop";                      ///< std_msgs/Bool in (true latches a stop)
  std::string status = "/travexplorer/status";                    ///< std_msgs/String out (JSON)
  std::string markers = "/travexplorer/markers";                  ///< visualization_msgs/MarkerArray out
  std::string sim_instance_ids = "/sim/instance_ids";             ///< SIMULATION: sensor_msgs/Image 32SC1
  std::string sim_instances = "/sim/instances";                   ///< SIMULATION: std_msgs/String JSON (latched)
  std::string sim_lockstep_ack = "/sim/lockstep_ack";             ///< SIMULATION: std_msgs/String JSON out (lockstep)
};

}  // namespace travexplorer::go2
