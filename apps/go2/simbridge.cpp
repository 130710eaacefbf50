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
#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/explorer_bridge.hpp"
#include "travexplorer/sim/rgbd_camera.hpp"

namespace {

using namespace travexplorer;
using Clock = std::chrono::steady_clock;

geometry_msgs::Transform to_msg(const Pose& T) {
  geometry_msgs::Transform t;
  t.translation.x = T.translation().x();
  t.translation.y = T.translation().y();
  t.translation.z = T.translation().z();
  const Eigen::Quaterniond q(T.linear());
  t.rotation.w = q.w();
  t.rotation.x = q.x();
  t.rotation.y = q.y();
  t.rotation.z = q.z();
  return t;
}

geometry_msgs::TransformStamped stamped(const Pose& T, const std::string& parent, const std::string& child,
                                        const ros::Time& t) {
  geometry_msgs::TransformStamped m;
  m.header.stamp = t;
  m.header.frame_id = parent;
  m.child_frame_id = child;
  m.transform = to_msg(T);
  return m;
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
  ros::init(argc, argv, "travexplorer_go2_simbridge", ros::init_options::NoSigintHandler);
  CLI::App app{"travexplorer-go2-simbridge: SIMULATED Go2 + D435i + pan-tilt + FAST-LIO2 topics"};
  std::string episodes_path = std::string(TRAVEXPLORER_SOURCE_DATA_DIR) + "/benchmark/default/episodes.json.gz";
  std::string scenes_dir, episode_id = "0";
  int width = 640, height = 480;
  double hfov_deg = 79.0, rate_hz = 10.0, odom_rate_hz = 50.0, head_rate_radps = 3.0, cmd_timeout_s = 0.5;
  bool publish_ids = true;
  app.add_option("--episodes", episodes_path, "ObjectNav episode file")->capture_default_str();
  app.add_option("--scenes-dir", scenes_dir, "Scene directory (default: <episodes dir>/scenes)");
  app.add_option("--episode", episode_id, "Episode id")->capture_default_str();
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  app.add_option("--hfov-deg", hfov_deg)->capture_default_str();
  app.add_option("--rate", rate_hz, "Camera and control rate (Hz)")->capture_default_str();
  app.add_option("--odom-rate", odom_rate_hz, "Odometry and TF rate (Hz)")->capture_default_str();
  app.add_option("--head-rate", head_rate_radps, "Pan-tilt speed (rad/s)")->capture_default_str();
  app.add_option("--cmd-timeout", cmd_timeout_s, "A /cmd_vel older than this is treated as zero (s)")
      ->capture_default_str();
  app.add_flag("!--no-instance-ids", publish_ids, "Do not publish /sim/instance_ids");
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
    sim::Agent agent(*scene.tracer, cache.config().agent);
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

    ros::NodeHandle nh;
    ros::Publisher pub_rgb = nh.advertise<sensor_msgs::Image>("camera/color/image_raw", 2);
    ros::Publisher pub_depth = nh.advertise<sensor_msgs::Image>("camera/aligned_depth_to_color/image_raw", 2);
    ros::Publisher pub_info = nh.advertise<sensor_msgs::CameraInfo>("camera/color/camera_info", 2);
    ros::Publisher pub_dinfo = nh.advertise<sensor_msgs::CameraInfo>("camera/aligned_depth_to_color/camera_info", 2);
    ros::Publisher pub_odom = nh.advertise<nav_msgs::Odometry>("/Odometry", 20);
    ros::Publisher pub_joint = nh.advertise<sensor_msgs::JointState>("/pan_tilt/joint_states", 20);
    ros::Publisher pub_ids = nh.advertise<sensor_msgs::Image>("/sim/instance_ids", 2);
    ros::Publisher pub_inst = nh.advertise<std_msgs::String>("/sim/instances", 1, true);
    ros::Publisher pub_gt = nh.advertise<std_msgs::String>("/sim/ground_truth", 10, true);
    tf2_ros::TransformBroadcaster tf;
    tf2_ros::StaticTransformBroadcaster tf_static;
    tf_static.sendTransform(stamped(T_link_optical(), "tilt_link", "camera_color_optical_frame", ros::Time::now()));

    std::mutex mutex;
    geometry_msgs::Twist cmd;
    double cmd_s = -1e9;
    double head_target = 0.0, head_pitch = 0.0;
    std::atomic<bool> pause_odom{false};
    auto now_s = [] { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); };
    ros::Subscriber sub_cmd = nh.subscribe<geometry_msgs::Twist>("/cmd_vel", 10, [&](const geometry_msgs::TwistConstPtr& m) {
      std::lock_guard lock(mutex);
      cmd = *m;
      cmd_s = now_s();
    });
    ros::Subscriber sub_head = nh.subscribe<sensor_msgs::JointState>(
        "/pan_tilt/command", 10, [&](const sensor_msgs::JointStateConstPtr& m) {
          for (size_t i = 0; i < m->name.size() && i < m->position.size(); ++i)
            if (m->name[i] == "tilt_joint" && std::isfinite(m->position[i])) {
              std::lock_guard lock(mutex);
              head_target = std::clamp(m->position[i], -M_PI / 6, M_PI / 3);
            }
        });
    ros::Subscriber sub_pause = nh.subscribe<std_msgs::Bool>(
        "/sim/pause_odometry", 10, [&](const std_msgs::BoolConstPtr& m) { pause_odom.store(m->data); });
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    ros::AsyncSpinner spinner(1);
    spinner.start();

    {
      nlohmann::json j;
      j["simulation"] = true;
      j["instances"] = nlohmann::json::array();
      for (const SimInstance& s : sim::sim_instances(scene.scene))
        j["instances"].push_back({{"id", s.id}, {"category", s.category}, {"room_type", s.room_type}});
      std_msgs::String m;
      m.data = j.dump();
      pub_inst.publish(m);
    }

    // State shared with the odometry thread.
    Pose T_odom_base = Pose::Identity();
    Vec3 v_body = Vec3::Zero();
    double omega = 0.0;
    auto publish_odometry = [&](const ros::Time& t) {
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
      nav_msgs::Odometry o;
      o.header.stamp = t;
      o.header.frame_id = "camera_init";
      o.child_frame_id = "body";
      const geometry_msgs::Transform tr = to_msg(T);
      o.pose.pose.position.x = tr.translation.x;
      o.pose.pose.position.y = tr.translation.y;
      o.pose.pose.position.z = tr.translation.z;
      o.pose.pose.orientation = tr.rotation;
      o.twist.twist.linear.x = v.x();
      o.twist.twist.angular.z = w;
      pub_odom.publish(o);
      Pose T_body_pan = Pose::Identity();
      T_body_pan.translation() = T_base_cam0.translation();
      Pose T_pan_tilt = Pose::Identity();
      T_pan_tilt.linear() = Eigen::AngleAxisd(pitch, Vec3::UnitY()).toRotationMatrix();
      tf.sendTransform({stamped(T, "camera_init", "body", t), stamped(T_body_pan, "body", "pan_link", t),
                        stamped(T_pan_tilt, "pan_link", "tilt_link", t)});
      sensor_msgs::JointState js;
      js.header.stamp = t;
      js.name = {"pan_joint", "tilt_joint"};
      js.position = {0.0, pitch};
      pub_joint.publish(js);
    };
    std::thread odom_thread([&] {
      auto next = Clock::now();
      while (!g_quit.load() && ros::ok()) {
        next += std::chrono::microseconds(int64_t(1e6 / odom_rate_hz));
        if (!pause_odom.load()) publish_odometry(ros::Time::now());
        std::this_thread::sleep_until(next);
      }
    });

    sim::RgbdFrame frame;
    sensor_msgs::Image rgb_msg, depth_msg, ids_msg;
    sensor_msgs::CameraInfo info;
    info.width = uint32_t(K.width);
    info.height = uint32_t(K.height);
    info.distortion_model = "plumb_bob";
    info.D = {0, 0, 0, 0, 0};
    info.K = {K.fx, 0, K.cx - 0.5, 0, K.fy, K.cy - 0.5, 0, 0, 1};
    info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    info.P = {K.fx, 0, K.cx - 0.5, 0, 0, K.fy, K.cy - 0.5, 0, 0, 0, 1, 0};
    const double period = 1.0 / rate_hz;
    auto next = Clock::now();
    int tick = 0;
    while (!g_quit.load() && ros::ok()) {
      next += std::chrono::microseconds(int64_t(1e6 * period));
      double vx = 0, wz = 0;
      {
        std::lock_guard lock(mutex);
        if (now_s() - cmd_s < cmd_timeout_s) {
          vx = std::isfinite(cmd.linear.x) ? cmd.linear.x : 0.0;
          wz = std::isfinite(cmd.angular.z) ? cmd.angular.z : 0.0;
        }
        const double dp = head_target - head_pitch;
        head_pitch += std::clamp(dp, -head_rate_radps * period, head_rate_radps * period);
      }
      agent.step_velocity(vx, wz);
      const Pose T_ob = T_world_start.inverse() * agent.T_world_base();
      double pitch;
      {
        std::lock_guard lock(mutex);
        T_odom_base = T_ob;
        v_body = Vec3(vx, 0, 0);
        omega = wz;
        pitch = head_pitch;
      }
      Pose T_base_tilt = Pose::Identity();
      T_base_tilt.translation() = T_base_cam0.translation();
      T_base_tilt.linear() = Eigen::AngleAxisd(pitch, Vec3::UnitY()).toRotationMatrix();
      const Pose T_world_camera = agent.T_world_base() * T_base_tilt * T_link_optical();
      camera.render(T_world_camera, frame);
      const ros::Time stamp = ros::Time::now();
      if (!pause_odom.load()) publish_odometry(stamp);  // TF exactly at the image stamp

      auto header = [&](sensor_msgs::Image& m, const char* enc, uint32_t bpp) {
        m.header.stamp = stamp;
        m.header.frame_id = "camera_color_optical_frame";
        m.width = uint32_t(frame.width);
        m.height = uint32_t(frame.height);
        m.encoding = enc;
        m.is_bigendian = 0;
        m.step = m.width * bpp;
        m.data.resize(size_t(m.step) * m.height);
      };
      header(rgb_msg, "rgb8", 3);
      std::memcpy(rgb_msg.data.data(), frame.rgb.data(), rgb_msg.data.size());
      header(depth_msg, "16UC1", 2);
      for (size_t i = 0; i < frame.depth_m.size(); ++i) {
        const float d = frame.depth_m[i];
        const uint16_t mm = std::isfinite(d) && d > 0 ? uint16_t(std::min(65535.0f, std::round(d * 1000.0f))) : 0;
        std::memcpy(depth_msg.data.data() + 2 * i, &mm, 2);
      }
      info.header = depth_msg.header;
      pub_info.publish(info);
      pub_dinfo.publish(info);
      pub_rgb.publish(rgb_msg);
      if (publish_ids) {
        header(ids_msg, "32SC1", 4);
        std::memcpy(ids_msg.data.data(), frame.instance.data(), ids_msg.data.size());
        pub_ids.publish(ids_msg);
      }
      pub_depth.publish(depth_msg);

      if (tick++ % 2 == 0) {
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
        j["time_s"] = stamp.toSec();
        std_msgs::String m;
        m.data = j.dump();
        pub_gt.publish(m);
      }
      std::this_thread::sleep_until(next);
    }
    odom_thread.join();
    spinner.stop();
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-go2-simbridge: %s\n", e.what());
    return 2;
  }
}
