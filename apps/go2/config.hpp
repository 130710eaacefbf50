#pragma once
/// travexplorer-go2 settings: topic names, frames, the camera mount, limits,
/// watchdogs, perception and output, with defaults; data/configs/go2.yaml
/// maps onto Go2Config field by field (parsing happens here, in the app).

#include <string>

#include "travexplorer/core/error.hpp"
#include "travexplorer/semantics/model_server_clients.hpp"
#include "discrete_executor.hpp"
#include "safety.hpp"
#include "topics.hpp"

namespace travexplorer::go2 {

/// TF frames and the head's joint names.
struct FramesConfig {
  std::string odom = "camera_init";                   ///< FAST-LIO2's world frame = the explorer's world
  std::string body = "body";                          ///< FAST-LIO2's body frame (odometry child)
  std::string camera = "camera_color_optical_frame";  ///< the RealSense colour optical frame
  std::string pan_joint = "pan_joint";
  std::string tilt_joint = "tilt_joint";  ///< positive looks down
  /// The feet (the explorer's base) lie this far below the body frame origin, along body -z.
  double body_height_m = 0.0;
  [[nodiscard]] Validation validate() const;
};

/// Where the robot's images are semantically segmented.
enum class PerceptionSource : uint8_t {
  Http = 0,  ///< the model servers (INTERFACES.md section 2), on a worker thread
  Sim = 1,   ///< SIMULATION ONLY: ground-truth instance ids from the sim bridge
  None = 2,  ///< no semantics (exploration only)
};
/// Where motion commands go.
enum class OutputMode : uint8_t { CmdVel = 0, Dds = 1 };

/// Everything travexplorer-go2 reads.
struct Go2Config {
  TopicsConfig topics;
  FramesConfig frames;
  VelocityLimitsConfig limits;
  SafetyConfig safety;
  DiscreteExecutorConfig executor;  ///< FALLBACK discrete-action execution
  ModelServerConfig model_servers;
  std::string target = "chair";  ///< object category to find
  std::string explorer_config;   ///< explorer YAML (empty: built-in defaults)
  PerceptionSource perception = PerceptionSource::Http;
  OutputMode output = OutputMode::CmdVel;
  bool dry_run = false;                           ///< publish everything but motion
  double control_rate_hz = 10.0;                  ///< command / watchdog rate
  double sync_tolerance_s = 0.05;                 ///< colour and depth stamps must agree this well
  double depth_scale_m = 0.001;                   ///< 16UC1 unit (D435: 1 mm)
  double pitch_rate_radps = 1.0;                  ///< pan-tilt speed written into the command's velocity field
  int dds_domain = 0;                             ///< the Go2's domain
  std::string dds_interface;                      ///< network interface for DDS (empty: Cyclone's default)
  std::string report_path = "go2_results.jsonl";  ///< final report line appended here
  double marker_period_s = 1.0;                   ///< RViz markers this often
  /// SIMULATION ONLY: step in lock-step with `travexplorer-go2-simbridge
  /// --lockstep`: one explorer/control tick per bridge frame, every clock
  /// (watchdogs, executor, mission timeout) on the frame stamps, and the
  /// command acknowledged on /sim/lockstep_ack before the bridge advances, so
  /// the machine's load cannot change the run. Never on a robot.
  bool lockstep = false;
  [[nodiscard]] Validation validate() const;
};

[[nodiscard]] const char* to_string(PerceptionSource source);
[[nodiscard]] const char* to_string(OutputMode mode);
/// Parses "http" | "sim" | "none"; throws InputError otherwise.
[[nodiscard]] PerceptionSource parse_perception_source(const std::string& text);
/// Parses "cmd_vel" | "dds"; throws InputError otherwise.
[[nodiscard]] OutputMode parse_output_mode(const std::string& text);

/// Reads a go2 YAML file over the defaults; unknown keys, wrong types and
/// invalid values throw InputError naming the file, the line and the field.
[[nodiscard]] Go2Config load_go2_config(const std::string& path);
/// The same from text.
[[nodiscard]] Go2Config parse_go2_config(const std::string& yaml_text, const std::string& source_name);

}  // namespace travexplorer::go2
