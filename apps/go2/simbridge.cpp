// travexplorer-go2-simbridge [--episodes FILE] [--scenes-dir DIR] --episode ID [options]
// SIMULATION: stands in for the Go2 + D435i + pan-tilt head + FAST-LIO2 by
// publishing exactly the topics the real robot publishes, rendered from a
// generated building (travexplorer::sim):
//   camera/color/image_raw (rgb8), camera/aligned_depth_to_color/image_raw
//   (16UC1 mm), camera/color/camera_info, /Odometry (camera_init -> body),
//   TF camera_init -> body -> pan_link -> tilt_link -> camera_color_optical_frame,
//   /pan_tilt/joint_states;
// and integrates /cmd_vel with sim::Agent::step_velocity at 10 Hz and
// follows /pan_tilt/command. Simulation-only extras (never on a robot):
//   /sim/instance_ids (32SC1 ground-truth instance image, for --perception sim),
//   /sim/instances (latched JSON instance table), /sim/ground_truth (JSON:
//   true position, floor, distance to the goal), /sim/pause_odometry
//   (std_msgs/Bool: true stops publishing odometry and TF, for watchdog tests).
// --lockstep: simulated time instead of real time. The bridge publishes
// /clock, renders one frame (odometry, TF and joints at its stamp) and waits
// for the runner's acknowledgement on /sim/lockstep_ack (JSON: stamp,
// v_x, v_y, omega_z, pitch_down_rad: the command it sent for that frame)
// before it integrates that command for one period and advances the clock,
// so the outcome does not depend on the machine's load (docs/go2.md).
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <optional>
#include <thread>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/explorer_bridge.hpp"
#include "travexplorer/sim/rgbd_camera.hpp"
#include "ros_port.hpp"

namespace {

using namespace travexplorer;
using Clock = std::chrono::steady_clock;

go2::PortPose to_port(const Pose& T) {
  go2::PortPose p;
  p.p = {T.translation().x(), T.translation().y(), T.translation().z()};
  const Eigen::Quaterniond q(T.linear());
  p.q_wxyz = {q.w(), q.x(), q.y(), q.z()};
  return p;
}

/// optical (x right, y down, z forward) in a link frame (x forward, y left, z up).
Pose T_link_optical() {
  Pose T = Pose::Identity();
  Eigen::Matrix3d R;
  R.col(0) = Vec3(0, -1, 0);
  R.col(1) = Vec3(0, 0, -1);
  R.col(2) = Vec3(1, 0, 0);
  T.linear() = R;
  return T;
}

std::atomic<bool> g_quit{false};
void on_signal(int) { g_quit.store(true); }

}  // namespace

int main(int argc, char** argv) {
  go2::ros_init(argc, argv, "travexplorer_go2_simbridge");
  CLI::App app{"travexplorer-go2-simbridge: SIMULATED Go2 + D435i + pan-tilt + FAST-LIO2 topics"};
  std::string episodes_path = std::string(TRAVEXPLORER_SOURCE_DATA_DIR) + "/benchmark/default/episodes.json.gz";
  std::string scenes_dir, episode_id = "0";
  int width = 640, height = 480;
  double hfov_deg = 79.0, rate_hz = 10.0, odom_rate_hz = 50.0, head_rate_radps = 3.0, cmd_timeout_s = 0.5;
  bool publish_ids = true, lockstep = false;
  app.add_option("--episodes", episodes_path, "ObjectNav episode file")->capture_default_str();
  app.add_option("--scenes-dir", scenes_dir, "Scene directory (default: <episodes dir>/scenes)");
  app.add_option("--episode", episode_id, "Episode id")->capture_default_str();
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  app.add_option("--hfov-deg", hfov_deg)->capture_default_str();
  app.add_option("--rate", rate_hz, "Camera and control rate (Hz); step_velocity integrates 1/rate")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 100.0));
  app.add_option("--odom-rate", odom_rate_hz, "Odometry and TF rate (Hz)")->capture_default_str();
  app.add_option("--head-rate", head_rate_radps, "Pan-tilt speed (rad/s)")->capture_default_str();
  app.add_option("--cmd-timeout", cmd_timeout_s, "A /cmd_vel older than this is treated as zero (s)")
      ->capture_default_str();
  app.add_flag("!--no-instance-ids", publish_ids, "Do not publish /sim/instance_ids");
  app.add_flag("--lockstep", lockstep,
               "Simulated time: publish /clock and advance one period per acknowledged frame (/sim/lockstep_ack)");
  CLI11_PARSE(app, argc, argv);
  if (scenes_dir.empty()) scenes_dir = std::filesystem::path(episodes_path).parent_path() / "scenes";

  try {
    const sim::ObjectNavDataset dataset = sim::read_objectnav_dataset(episodes_path);
    const sim::ObjectNavEpisode* ep = nullptr;
    for (const auto& e : dataset.episodes)
      if (e.episode_id == episode_id) ep = &e;
    if (!ep) throw InputError(episodes_path, 0, "episode", "no episode '" + episode_id + "'");
    sim::SceneCache cache(&dataset, sim::scene_cache_config(dataset, scenes_dir));
    const sim::LoadedScene& scene = cache.get(ep->scene_id);
    const sim::GoalDistanceField& field = scene.goal_field(ep->object_category);
    sim::AgentConfig agent_cfg = cache.config().agent;
    agent_cfg.control_period_s = 1.0 / rate_hz;  // step_velocity integrates one bridge period
    sim::Agent agent(*scene.tracer, agent_cfg);
    agent.reset(ep->start_position, ep->start_yaw_rad, 0.0);
    sim::RgbdCameraConfig cam_cfg;
    cam_cfg.width_px = width;
    cam_cfg.height_px = height;
    cam_cfg.hfov_deg = hfov_deg;
    cam_cfg.num_threads = 1;
    sim::RgbdCamera camera(*scene.tracer, cam_cfg);
    const CameraIntrinsics K = camera.intrinsics();
    // The head mount: the agent's camera at zero pitch, in the base frame.
    const Pose T_base_cam0 = agent.T_world_base().inverse() * agent.T_world_camera();
    if (!(T_base_cam0.linear() - T_link_optical().linear()).isZero(1e-6))
      throw InputError("simbridge: the agent camera is not level at pitch 0");
    const Pose T_world_start = agent.T_world_base();
    const double floor_to_floor = 3.0;

    std::mutex mutex;
    double cmd_vx = 0, cmd_wz = 0;
    double cmd_s = -1e9;
    double head_target = 0.0, head_pitch = 0.0;
    std::atomic<bool> pause_odom{false};
    auto now_s = [] { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); };
    go2::BridgeCallbacks cb;
    cb.cmd_vel = [&](double vx, double wz) {
      std::lock_guard lock(mutex);
      cmd_vx = std::isfinite(vx) ? vx : 0.0;
      cmd_wz = std::isfinite(wz) ? wz : 0.0;
      cmd_s = now_s();
    };
    cb.pan_tilt_command = [&](const go2::PortJointState& m) {
      if (lockstep) return;  // the acknowledgement carries the head command
      for (size_t i = 0; i < m.names.size() && i < m.positions.size(); ++i)
        if (m.names[i] == "tilt_joint" && std::isfinite(m.positions[i])) {
          std::lock_guard lock(mutex);
          head_target = std::clamp(m.positions[i], -M_PI / 6, M_PI / 3);
        }
    };
    cb.pause_odometry = [&](bool on) { pause_odom.store(on); };
    // Lock-step acknowledgements (the newest one).
    std::condition_variable ack_cv;
    double ack_stamp = -1e300, ack_vx = 0, ack_wz = 0;
    std::optional<double> ack_pitch;
    cb.lockstep_ack = [&](const std::string& text) {
      try {
        const auto j = nlohmann::json::parse(text);
        std::lock_guard lock(mutex);
        ack_stamp = j.at("stamp").get<double>();
        ack_vx = j.at("v_x").get<double>();
        ack_wz = j.at("omega_z").get<double>();
        ack_pitch.reset();
        if (j.contains("pitch_down_rad") && j.at("pitch_down_rad").is_number())
          ack_pitch = j.at("pitch_down_rad").get<double>();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "travexplorer-go2-simbridge: bad lockstep ack: %s\n", e.what());
        return;
      }
      ack_cv.notify_all();
    };
    std::unique_ptr<go2::BridgePort> port = go2::BridgePort::create(std::move(cb));
    port->publish_static_optical();
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    {
      nlohmann::json j;
      j["simulation"] = true;
      j["instances"] = nlohmann::json::array();
      for (const SimInstance& s : sim::sim_instances(scene.scene))
        j["instances"].push_back({{"id", s.id}, {"category", s.category}, {"room_type", s.room_type}});
      port->publish_instances(j.dump());
    }

    // State shared with the odometry thread.
    Pose T_odom_base = Pose::Identity();
    Vec3 v_body = Vec3::Zero();
    double omega = 0.0;
    const std::array<double, 3> mount{T_base_cam0.translation().x(), T_base_cam0.translation().y(),
                                      T_base_cam0.translation().z()};
    auto publish_odometry = [&](double t) {
      Pose T;
      Vec3 v;
      double w, pitch;
      {
        std::lock_guard lock(mutex);
        T = T_odom_base;
        v = v_body;
        w = omega;
        pitch = head_pitch;
      }
      port->publish_state(t, to_port(T), v.x(), w, mount, pitch);
    };
    std::thread odom_thread([&] {
      auto next = Clock::now();
      while (!lockstep && !g_quit.load() && go2::ros_ok()) {
        next += std::chrono::microseconds(int64_t(1e6 / odom_rate_hz));
        if (!pause_odom.load()) publish_odometry(go2::ros_now_s());
        std::this_thread::sleep_until(next);
      }
    });

    sim::RgbdFrame frame;
    std::vector<uint16_t> depth_mm;
    const double period = 1.0 / rate_hz;
    int tick = 0;
    // Renders the current state and publishes odometry, TF, joints, the images and the ground truth at `stamp`.
    auto publish_all = [&](double stamp, bool ground_truth) {
      double pitch;
      {
        std::lock_guard lock(mutex);
        pitch = head_pitch;
      }
      Pose T_base_tilt = Pose::Identity();
      T_base_tilt.translation() = T_base_cam0.translation();
      T_base_tilt.linear() = Eigen::AngleAxisd(pitch, Vec3::UnitY()).toRotationMatrix();
      const Pose T_world_camera = agent.T_world_base() * T_base_tilt * T_link_optical();
      camera.render(T_world_camera, frame);
      if (lockstep) port->publish_clock(stamp);
      if (!pause_odom.load()) publish_odometry(stamp);  // TF exactly at the image stamp
      depth_mm.resize(frame.depth_m.size());
      for (size_t i = 0; i < frame.depth_m.size(); ++i) {
        const float d = frame.depth_m[i];
        depth_mm[i] = std::isfinite(d) && d > 0 ? uint16_t(std::min(65535.0f, std::round(d * 1000.0f))) : 0;
      }
      go2::BridgeFrame f;
      f.stamp_s = stamp;
      f.width = uint32_t(frame.width);
      f.height = uint32_t(frame.height);
      f.rgb = frame.rgb.data();
      f.depth_mm = depth_mm.data();
      f.instance = publish_ids ? frame.instance.data() : nullptr;
      f.fx_fy_cx_cy = {K.fx, K.fy, K.cx - 0.5, K.cy - 0.5};  // ROS: pixel centres at integers
      port->publish_frame(f);
      if (ground_truth) {
        const Vec3 p = agent.state().position;
        double d = field.distance(p);
        nlohmann::json j;
        j["simulation"] = true;
        j["episode"] = ep->episode_id;
        j["category"] = ep->object_category;
        j["position"] = {p.x(), p.y(), p.z()};
        j["floor"] = int(std::lround(p.z() / floor_to_floor));
        j["start_floor"] = ep->start_floor;
        j["goal_floor"] = ep->goal_floor;
        j["distance_to_goal_m"] = std::isfinite(d) ? nlohmann::json(d) : nlohmann::json();
        j["path_length_m"] = agent.path_length_m();
        j["time_s"] = stamp;
        j["lockstep"] = lockstep;
        port->publish_ground_truth(j.dump());
      }
    };
    // Integrates one period of (vx, wz) and moves the head towards its target.
    auto advance = [&](double vx, double wz) {
      {
        std::lock_guard lock(mutex);
        const double dp = head_target - head_pitch;
        head_pitch += std::clamp(dp, -head_rate_radps * period, head_rate_radps * period);
      }
      agent.step_velocity(vx, wz);
      const Pose T_ob = T_world_start.inverse() * agent.T_world_base();
      std::lock_guard lock(mutex);
      T_odom_base = T_ob;
      v_body = Vec3(vx, 0, 0);
      omega = wz;
    };

    if (lockstep) {
      // Simulated time from 100 s (any positive start; /clock carries it).
      double sim_t = 100.0;
      while (!g_quit.load() && go2::ros_ok()) {
        publish_all(sim_t, true);
        // Wait for the runner's command for this frame; repeat the frame every second meanwhile
        // (the runner may subscribe late or have missed a message).
        auto repeat_at = Clock::now() + std::chrono::seconds(1);
        double vx = 0, wz = 0;
        bool acked = false;
        while (!acked && !g_quit.load() && go2::ros_ok()) {
          std::unique_lock lock(mutex);
          acked =
              ack_cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return std::abs(ack_stamp - sim_t) < 1e-6; });
          if (acked) {
            vx = ack_vx;
            wz = ack_wz;
            if (ack_pitch) head_target = std::clamp(*ack_pitch, -M_PI / 6, M_PI / 3);
          } else if (Clock::now() > repeat_at) {
            lock.unlock();
            publish_all(sim_t, false);
            repeat_at = Clock::now() + std::chrono::seconds(1);
          }
        }
        if (!acked) break;
        advance(std::isfinite(vx) ? vx : 0.0, std::isfinite(wz) ? wz : 0.0);
        sim_t += period;
      }
    }
    auto next = Clock::now();
    while (!lockstep && !g_quit.load() && go2::ros_ok()) {
      next += std::chrono::microseconds(int64_t(1e6 * period));
      double vx = 0, wz = 0;
      {
        std::lock_guard lock(mutex);
        if (now_s() - cmd_s < cmd_timeout_s) {
          vx = cmd_vx;
          wz = cmd_wz;
        }
      }
      advance(vx, wz);
      publish_all(go2::ros_now_s(), tick++ % 2 == 0);
      std::this_thread::sleep_until(next);
    }
    odom_thread.join();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-go2-simbridge: %s\n", e.what());
    return 2;
  }
}
