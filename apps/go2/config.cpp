#include "config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

namespace travexplorer::go2 {
namespace {

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  /// Calls handlers for each key of `node`; unknown keys throw.
  void map(const YAML::Node& node, const std::string& prefix,
           const std::map<std::string, std::function<void(const YAML::Node&, const std::string&)>>& handlers) {
    if (!node.IsMap()) fail(node, prefix, "expected a map");
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      std::string field = prefix;
      if (!field.empty()) field += '.';
      field += key;
      const auto it = handlers.find(key);
      if (it == handlers.end()) fail(kv.first, field, "unknown key");
      it->second(kv.second, field);
    }
  }
  template <typename T>
  void get(const YAML::Node& node, const std::string& field, T& out) {
    try {
      out = node.as<T>();
    } catch (const YAML::Exception&) {
      fail(node, field, "wrong type");
    }
  }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& field, const std::string& message) const {
    const int line = node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
    throw InputError(source_, line, field, message);
  }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

using Handlers = std::map<std::string, std::function<void(const YAML::Node&, const std::string&)>>;

template <typename T>
auto field(Reader& r, T& out) {
  return [&r, &out](const YAML::Node& n, const std::string& f) { r.get(n, f, out); };
}

void read_endpoint(Reader& r, const YAML::Node& n, const std::string& prefix, ModelServerEndpoint& ep) {
  r.map(n, prefix,
        {{"host", field(r, ep.host)},
         {"port", field(r, ep.port)},
         {"connect_timeout_s", field(r, ep.connect_timeout_s)},
         {"read_timeout_s", field(r, ep.read_timeout_s)},
         {"retries", field(r, ep.retries)}});
}

}  // namespace

Validation FramesConfig::validate() const {
  if (odom.empty()) return ConfigIssue{"frames.odom", "must not be empty"};
  if (body.empty()) return ConfigIssue{"frames.body", "must not be empty"};
  if (camera.empty()) return ConfigIssue{"frames.camera", "must not be empty"};
  if (!std::isfinite(body_height_m)) return ConfigIssue{"frames.body_height_m", "must be finite"};
  return std::nullopt;
}

Validation Go2Config::validate() const {
  if (auto v = frames.validate()) return v;
  if (auto v = limits.validate()) return v;
  if (auto v = safety.validate()) return v;
  if (auto v = executor.validate()) return v;
  if (auto v = model_servers.validate()) return v;
  if (target.empty()) return ConfigIssue{"target", "must not be empty"};
  if (!(control_rate_hz > 0 && control_rate_hz <= 1000))
    return ConfigIssue{"control_rate_hz", "must be in (0, 1000] (got " + std::to_string(control_rate_hz) + ")"};
  if (!(sync_tolerance_s > 0)) return ConfigIssue{"sync_tolerance_s", "must be > 0"};
  if (!(depth_scale_m > 0)) return ConfigIssue{"depth_scale_m", "must be > 0"};
  if (!(pitch_rate_radps > 0)) return ConfigIssue{"pitch_rate_radps", "must be > 0"};
  if (dds_domain < 0 || dds_domain > 232) return ConfigIssue{"dds_domain", "must be in [0, 232]"};
  if (!(marker_period_s > 0)) return ConfigIssue{"marker_period_s", "must be > 0"};
  return std::nullopt;
}

const char* to_string(PerceptionSource source) {
  switch (source) {
    case PerceptionSource::Http: return "http";
    case PerceptionSource::Sim: return "sim";
    case PerceptionSource::None: return "none";
  }
  return "http";
}

const char* to_string(OutputMode mode) { return mode == OutputMode::Dds ? "dds" : "cmd_vel"; }

PerceptionSource parse_perception_source(const std::string& text) {
  if (text == "http") return PerceptionSource::Http;
  if (text == "sim") return PerceptionSource::Sim;
  if (text == "none") return PerceptionSource::None;
  throw InputError("perception: unknown source '" + text + "' (want http | sim | none)");
}

OutputMode parse_output_mode(const std::string& text) {
  if (text == "cmd_vel") return OutputMode::CmdVel;
  if (text == "dds") return OutputMode::Dds;
  throw InputError("output: unknown mode '" + text + "' (want cmd_vel | dds)");
}

Go2Config parse_go2_config(const std::string& yaml_text, const std::string& source_name) {
  Go2Config c;
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(source_name, e.mark.line + 1, "", e.msg);
  }
  if (root.IsNull()) return c;
  Reader r(source_name);
  std::string perception = to_string(c.perception), output = to_string(c.output);
  TopicsConfig& t = c.topics;
  FramesConfig& f = c.frames;
  ModelServerConfig& ms = c.model_servers;
  std::string detector = to_string(ms.detector);
  Handlers root_handlers{
      {"target", field(r, c.target)},
      {"explorer_config", field(r, c.explorer_config)},
      {"perception", field(r, perception)},
      {"output", field(r, output)},
      {"dry_run", field(r, c.dry_run)},
      {"control_rate_hz", field(r, c.control_rate_hz)},
      {"sync_tolerance_s", field(r, c.sync_tolerance_s)},
      {"depth_scale_m", field(r, c.depth_scale_m)},
      {"pitch_rate_radps", field(r, c.pitch_rate_radps)},
      {"dds_domain", field(r, c.dds_domain)},
      {"dds_interface", field(r, c.dds_interface)},
      {"report_path", field(r, c.report_path)},
      {"marker_period_s", field(r, c.marker_period_s)},
      {"lockstep", field(r, c.lockstep)},
      {"topics",
       [&](const YAML::Node& n, const std::string& p) {
         r.map(n, p,
               {{"color", field(r, t.color)},
                {"depth", field(r, t.depth)},
                {"camera_info", field(r, t.camera_info)},
                {"odometry", field(r, t.odometry)},
                {"cmd_vel", field(r, t.cmd_vel)},
                {"pan_tilt_command", field(r, t.pan_tilt_command)},
                {"pan_tilt_state", field(r, t.pan_tilt_state)},
                {"estop", field(r, t.estop)},
                {"status", field(r, t.status)},
                {"markers", field(r, t.markers)},
                {"sim_instance_ids", field(r, t.sim_instance_ids)},
                {"sim_instances", field(r, t.sim_instances)},
                {"sim_lockstep_ack", field(r, t.sim_lockstep_ack)}});
       }},
      {"frames",
       [&](const YAML::Node& n, const std::string& p) {
         r.map(n, p,
               {{"odom", field(r, f.odom)},
                {"body", field(r, f.body)},
                {"camera", field(r, f.camera)},
                {"pan_joint", field(r, f.pan_joint)},
                {"tilt_joint", field(r, f.tilt_joint)},
                {"body_height_m", field(r, f.body_height_m)}});
       }},
      {"limits",
       [&](const YAML::Node& n, const std::string& p) {
         r.map(n, p,
               {{"v_max_mps", field(r, c.limits.v_max_mps)},
                {"a_max_mps2", field(r, c.limits.a_max_mps2)},
                {"yaw_rate_max_radps", field(r, c.limits.yaw_rate_max_radps)}});
       }},
      {"safety",
       [&](const YAML::Node& n, const std::string& p) {
         r.map(n, p,
               {{"odometry_timeout_s", field(r, c.safety.odometry_timeout_s)},
                {"depth_timeout_s", field(r, c.safety.depth_timeout_s)},
                {"tf_timeout_s", field(r, c.safety.tf_timeout_s)},
                {"mission_timeout_s", field(r, c.safety.mission_timeout_s)}});
       }},
      {"executor",
       [&](const YAML::Node& n, const std::string& p) {
         DiscreteExecutorConfig& e = c.executor;
         r.map(n, p,
               {{"forward_step_m", field(r, e.forward_step_m)},
                {"turn_step_deg", field(r, e.turn_step_deg)},
                {"tilt_step_deg", field(r, e.tilt_step_deg)},
                {"min_pitch_down_deg", field(r, e.min_pitch_down_deg)},
                {"max_pitch_down_deg", field(r, e.max_pitch_down_deg)},
                {"position_tolerance_m", field(r, e.position_tolerance_m)},
                {"yaw_tolerance_deg", field(r, e.yaw_tolerance_deg)},
                {"tilt_tolerance_deg", field(r, e.tilt_tolerance_deg)},
                {"stall_time_s", field(r, e.stall_time_s)},
                {"max_action_time_s", field(r, e.max_action_time_s)}});
       }},
      {"model_servers",
       [&](const YAML::Node& n, const std::string& p) {
         r.map(
             n, p,
             {{"gdino", [&](const YAML::Node& m, const std::string& q) { read_endpoint(r, m, q, ms.gdino); }},
              {"blip2itm", [&](const YAML::Node& m, const std::string& q) { read_endpoint(r, m, q, ms.blip2itm); }},
              {"mobile_sam", [&](const YAML::Node& m, const std::string& q) { read_endpoint(r, m, q, ms.mobile_sam); }},
              {"yolov7", [&](const YAML::Node& m, const std::string& q) { read_endpoint(r, m, q, ms.yolov7); }},
              {"detector", field(r, detector)},
              {"box_threshold", field(r, ms.box_threshold)},
              {"text_threshold", field(r, ms.text_threshold)},
              {"jpeg_quality", field(r, ms.jpeg_quality)}});
       }},
  };
  r.map(root, "", root_handlers);
  try {
    c.perception = parse_perception_source(perception);
    c.output = parse_output_mode(output);
  } catch (const InputError& e) {
    throw InputError(source_name + ": " + e.what());
  }
  if (detector == "gdino")
    ms.detector = BoxDetector::GroundingDino;
  else if (detector == "yolov7")
    ms.detector = BoxDetector::Yolov7;
  else
    throw InputError(source_name, 0, "model_servers.detector", "want gdino or yolov7 (got '" + detector + "')");
  if (Validation v = c.validate()) throw InputError(source_name, 0, v->field, v->message);
  return c;
}

Go2Config load_go2_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_go2_config(ss.str(), path);
}

}  // namespace travexplorer::go2
