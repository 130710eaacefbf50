// travexplorer-go2 through ROS 1: each test process starts its own roscore
// on a free loopback port (ROS_MASTER_URI set before ros::init), runs the
// simulator bridge and the runner as child processes, observes the topics
// and kills everything at the end.
//  - ClosedLoop: a target on the other floor of a two-floor generated
//    building is found and the robot stops near it (ground truth from the
//    bridge), every /cmd_vel within the limits, bounded wall time. Bridge
//    and runner run in lock-step on simulated time (/clock, /use_sim_time),
//    so the outcome does not depend on the machine's load.
//  - Watchdog: odometry stops mid-run -> zero /cmd_vel within 0.3 s, no
//    motion while it is missing, motion resumes after it returns.
//  - MalformedInputs: wrong encodings, mismatched sizes, NaN odometry ->
//    each logged once, dropped, no crash, no motion.
//  - DdsThroughTheNode: the runner with --output dds against the bridge; a
//    Unitree-side DDS peer on loopback checks every Move / StopMove request,
//    forwards the Moves to the bridge as the robot would execute them,
//    publishes rt/sportmodestate (which the status must show), and e-stops.
//  - Rosbag: `rosbag record` of a bridge run, `rosbag play --clock` into
//    the runner with --dry-run: frames consumed, markers, no motion.
#include <arpa/inet.h>
#include <dds/dds.h>
#include <fcntl.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <netinet/in.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Log.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <signal.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <unistd.h>
#include <visualization_msgs/MarkerArray.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>
#include <nlohmann/json.hpp>

#include "unitree_api.h"
#include "unitree_go.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

// The closed-loop episode: a set of generated two-floor buildings made by
// travexplorer-simdata on first use (deterministic), all episodes
// cross-floor; episode 4 (gen-0019, target one floor down) is one the
// explorer solves in about 100 steps with perfect perception, so the run fits
// CI's wall time (docs/go2.md).
constexpr const char* kTestEpisode = "4";
const std::vector<std::string> kSimdataArgs{"--seed",
                                            "3",
                                            "--buildings",
                                            "8,19,3",
                                            "--floors",
                                            "2",
                                            "--episodes-per-building",
                                            "4",
                                            "--cross-floor-fraction",
                                            "1.0",
                                            "--min-geodesic",
                                            "3",
                                            "--max-geodesic",
                                            "12",
                                            "--force"};

int free_port() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  close(s);
  return port;
}

/// A child process in its own process group (so roscore's children die with it).
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::string& log_path) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        dup2(fd, 1);
        dup2(fd, 2);
      }
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execvp(args[0], args.data());
      _exit(127);
    }
    setpgid(pid_, pid_);
  }
  ~Child() { stop(); }
  /// Exit status when it has exited (waits up to `timeout_s`).
  std::optional<int> wait_exit(double timeout_s) {
    if (exited_) return status_;
    const double t0 = now_s();
    while (now_s() - t0 < timeout_s) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        exited_ = true;
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return status_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return std::nullopt;
  }
  bool running() { return !wait_exit(0.0).has_value(); }
  void stop() {
    if (pid_ <= 0 || exited_) return;
    kill(-pid_, SIGINT);
    if (!wait_exit(3.0)) {
      kill(-pid_, SIGKILL);
      wait_exit(5.0);
    }
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

fs::path g_dir;
std::unique_ptr<Child> g_roscore;

/// One roscore for this test process.
class RosEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    g_dir = fs::temp_directory_path() / ("travexplorer_go2_test_" + std::to_string(getpid()));
    fs::create_directories(g_dir);
    const int port = free_port();
    const std::string uri = "http://127.0.0.1:" + std::to_string(port);
    setenv("ROS_MASTER_URI", uri.c_str(), 1);
    setenv("ROS_IP", "127.0.0.1", 1);
    unsetenv("ROS_HOSTNAME");
    setenv("ROS_HOME", g_dir.c_str(), 1);
    setenv("ROS_LOG_DIR", (g_dir / "log").c_str(), 1);
    setenv("ROSCONSOLE_STDOUT_LINE_BUFFERED", "1", 1);
    g_roscore = std::make_unique<Child>(std::vector<std::string>{"roscore", "-p", std::to_string(port)},
                                        (g_dir / "roscore.log").string());
    int argc = 1;
    char name[] = "travexplorer_go2_test";
    char* argv[] = {name, nullptr};
    ros::init(argc, argv, "travexplorer_go2_test", ros::init_options::NoSigintHandler);
    const double t0 = now_s();
    while (!ros::master::check()) {
      ASSERT_LT(now_s() - t0, 30.0) << "roscore did not start";
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    // rosout must be up so the malformed-input test sees the node's log.
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  }
  void TearDown() override {
    ros::shutdown();
    g_roscore.reset();
    std::error_code ec;
    if (!std::getenv("GO2_TEST_KEEP")) fs::remove_all(g_dir, ec);
  }
};

std::string write_config(const std::string& name, const std::string& extra) {
  const fs::path p = g_dir / name;
  std::ofstream(p) << extra;
  return p.string();
}

/// Everything a test observes.
struct Observer {
  struct Cmd {
    double t, vx, vy, wz;
  };
  std::mutex mutex;
  std::vector<Cmd> cmds;
  std::optional<nlohmann::json> ground_truth, status;
  double last_odom_s = -1;
  std::map<std::string, int> node_log;  // warnings from travexplorer_go2 -> count
  int marker_arrays = 0, markers = 0;   // /travexplorer/markers messages and markers in them
  ros::NodeHandle nh;
  ros::Subscriber s_cmd, s_gt, s_status, s_odom, s_log, s_markers;
  ros::AsyncSpinner spinner{2};
  Observer() {
    s_cmd = nh.subscribe<geometry_msgs::Twist>("/cmd_vel", 100, [this](const geometry_msgs::TwistConstPtr& m) {
      std::lock_guard lock(mutex);
      cmds.push_back({now_s(), m->linear.x, m->linear.y, m->angular.z});
    });
    s_gt = nh.subscribe<std_msgs::String>("/sim/ground_truth", 10, [this](const std_msgs::StringConstPtr& m) {
      std::lock_guard lock(mutex);
      ground_truth = nlohmann::json::parse(m->data);
    });
    s_status = nh.subscribe<std_msgs::String>("/travexplorer/status", 10, [this](const std_msgs::StringConstPtr& m) {
      std::lock_guard lock(mutex);
      status = nlohmann::json::parse(m->data);
    });
    s_odom = nh.subscribe<nav_msgs::Odometry>("/Odometry", 100, [this](const nav_msgs::OdometryConstPtr&) {
      std::lock_guard lock(mutex);
      last_odom_s = now_s();
    });
    s_log = nh.subscribe<rosgraph_msgs::Log>("/rosout", 1000, [this](const rosgraph_msgs::LogConstPtr& m) {
      if (m->name.find("travexplorer_go2") == std::string::npos || m->name.find("test") != std::string::npos) return;
      std::lock_guard lock(mutex);
      ++node_log[m->msg];
    });
    s_markers = nh.subscribe<visualization_msgs::MarkerArray>("/travexplorer/markers", 10,
                                                              [this](const visualization_msgs::MarkerArrayConstPtr& m) {
                                                                std::lock_guard lock(mutex);
                                                                ++marker_arrays;
                                                                markers += int(m->markers.size());
                                                              });
    spinner.start();
  }
  ~Observer() { spinner.stop(); }
  std::optional<nlohmann::json> last_status() {
    std::lock_guard lock(mutex);
    return status;
  }
  std::optional<nlohmann::json> gt() {
    std::lock_guard lock(mutex);
    return ground_truth;
  }
};

bool moving(const Observer::Cmd& c) { return std::abs(c.vx) > 1e-6 || std::abs(c.vy) > 1e-6 || std::abs(c.wz) > 1e-6; }

/// The generated test set (made once per build tree).
std::string test_episodes() {
  const fs::path dir = GO2_TEST_SET_DIR;
  const fs::path file = dir / "episodes.json.gz";
  if (!fs::exists(file)) {
    std::vector<std::string> args{GO2_SIMDATA_EXE, "--out", dir.string()};
    args.insert(args.end(), kSimdataArgs.begin(), kSimdataArgs.end());
    Child gen(args, (g_dir / "simdata.log").string());
    const auto code = gen.wait_exit(300.0);
    if (!code || *code != 0) return "";
  }
  return file.string();
}

std::vector<std::string> bridge_args(const std::string& episode) {
  const std::string episodes = test_episodes();
  return {GO2_BRIDGE_EXE, "--episodes", episodes, "--episode", episode, "--width", "320", "--height", "240"};
}

// The tests' runner settings: the bridge's 320x240 camera at 10 Hz, higher
// limits than the robot's defaults (0.25 m/s^2, 1 rad/s), so one episode
// fits CI's wall-time budget.
constexpr const char* kFastLimits =
    "limits: {v_max_mps: 1.0, a_max_mps2: 4.0, yaw_rate_max_radps: 3.0}\n"
    "safety: {mission_timeout_s: 150.0}\n";

std::string wait_category(Observer& obs, double timeout_s) {
  const double t0 = now_s();
  while (now_s() - t0 < timeout_s) {
    if (auto g = obs.gt()) return g->at("category").get<std::string>();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return "";
}

/// Sets /use_sim_time for the children started while it lives (this test
/// process keeps the wall clock: it read the parameter at ros::init).
class SimTime {
 public:
  SimTime() { ros::param::set("/use_sim_time", true); }
  ~SimTime() { ros::param::del("/use_sim_time"); }
  SimTime(const SimTime&) = delete;
  SimTime& operator=(const SimTime&) = delete;
};

TEST(Go2Ros, ClosedLoopFindsTargetOnTheOtherFloor) {
  Observer obs;
  const SimTime sim_time;
  std::vector<std::string> bargs = bridge_args(kTestEpisode);
  bargs.push_back("--lockstep");
  Child bridge(bargs, (g_dir / "bridge.log").string());
  const std::string category = wait_category(obs, 60.0);
  ASSERT_FALSE(category.empty()) << "bridge did not start; see " << (g_dir / "bridge.log");
  const auto gt0 = *obs.gt();
  ASSERT_NE(gt0.at("start_floor").get<int>(), gt0.at("goal_floor").get<int>()) << "episode must be cross-floor";
  ASSERT_TRUE(gt0.at("lockstep").get<bool>());
  const std::string report = (g_dir / "report.jsonl").string();
  const std::string cfg = write_config("closed_loop.yaml", kFastLimits);
  const double t0 = now_s();
  Child node(
      {GO2_NODE_EXE, "--config", cfg, "--perception", "sim", "--target", category, "--report", report, "--lockstep"},
      (g_dir / "node.log").string());
  const std::optional<int> code = node.wait_exit(170.0);
  const double wall_s = now_s() - t0;
  std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the last ground truth
  const auto gt = *obs.gt();
  const auto status = obs.last_status();
  // Where the robot was and why the runner stopped, for any failure below.
  const std::string where = "ground truth " + gt.dump() + "; status " + (status ? status->dump() : "none") + "; see " +
                            (g_dir / "node.log").string();
  ASSERT_TRUE(code) << "runner did not finish in 170 s; " << where;
  EXPECT_EQ(*code, 0) << "the explorer did not report the target reached; " << where;
  EXPECT_EQ(gt.at("floor").get<int>(), gt.at("goal_floor").get<int>()) << where;
  ASSERT_FALSE(gt.at("distance_to_goal_m").is_null()) << where;
  EXPECT_LE(gt.at("distance_to_goal_m").get<double>(), 0.5) << where;  // stopped near the target
  EXPECT_LT(wall_s, 180.0);
  {
    std::lock_guard lock(obs.mutex);
    ASSERT_GT(obs.cmds.size(), 50u);
    double prev_v = 0;
    for (const auto& c : obs.cmds) {
      EXPECT_LE(std::hypot(c.vx, c.vy), 1.0 + 1e-9);
      EXPECT_LE(std::abs(c.wz), 3.0 + 1e-9);
      EXPECT_LE(std::abs(c.vx) - std::abs(prev_v), 4.0 * 0.1 + 1e-6);  // a_max over one period
      prev_v = c.vx;
    }
    EXPECT_FALSE(moving(obs.cmds.back())) << "the last command must be a stop";
  }
  std::ifstream in(report);
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << "no report written";
  const auto r = nlohmann::json::parse(line);
  EXPECT_TRUE(r.at("success").get<bool>());
  EXPECT_EQ(r.at("stop_reason").get<std::string>(), "target_reached");
  EXPECT_TRUE(r.at("lockstep").get<bool>());
  EXPECT_GT(r.at("path_length_m").get<double>(), 2.0);
  RecordProperty("wall_s", std::to_string(wall_s));
  std::printf("closed loop: %.1f s wall, %.1f s simulated, %d steps, path %.2f m, DTG %.2f m\n", wall_s,
              r.at("time_s").get<double>(), r.at("steps").get<int>(), r.at("path_length_m").get<double>(),
              gt.at("distance_to_goal_m").get<double>());
}

TEST(Go2Ros, WatchdogStopsOnMissingOdometryAndResumes) {
  Observer obs;
  ros::Publisher pause = obs.nh.advertise<std_msgs::Bool>("/sim/pause_odometry", 10, true);
  Child bridge(bridge_args(kTestEpisode), (g_dir / "bridge.log").string());
  const std::string category = wait_category(obs, 60.0);
  ASSERT_FALSE(category.empty());
  const std::string cfg = write_config("watchdog.yaml", kFastLimits);
  Child node({GO2_NODE_EXE, "--config", cfg, "--perception", "sim", "--target", category, "--report", ""},
             (g_dir / "node.log").string());
  // Wait for real motion (after the look-around has started turning).
  auto wait_motion = [&](double after_s, double timeout_s) {
    const double t0 = now_s();
    while (now_s() - t0 < timeout_s) {
      {
        std::lock_guard lock(obs.mutex);
        for (auto it = obs.cmds.rbegin(); it != obs.cmds.rend() && it->t > after_s; ++it)
          if (moving(*it)) return it->t;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1.0;
  };
  ASSERT_GT(wait_motion(0, 60.0), 0) << "no motion; see " << (g_dir / "node.log");
  std_msgs::Bool b;
  b.data = true;
  pause.publish(b);
  const double t_pause = now_s();
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  double last_odom;
  {
    std::lock_guard lock(obs.mutex);
    last_odom = obs.last_odom_s;
  }
  ASSERT_GT(last_odom, 0);
  ASSERT_LT(last_odom, t_pause + 0.5) << "odometry did not stop";
  {
    std::lock_guard lock(obs.mutex);
    std::optional<double> first_zero;
    for (const auto& c : obs.cmds) {
      if (c.t <= last_odom) continue;
      if (!first_zero && !moving(c)) first_zero = c.t;
      if (c.t > last_odom + 0.3) {
        EXPECT_FALSE(moving(c)) << "motion " << c.t - last_odom << " s after odometry stopped";
      }
    }
    ASSERT_TRUE(first_zero) << "no zero command after odometry stopped";
    EXPECT_LE(*first_zero - last_odom, 0.3);
    std::printf("watchdog: zero /cmd_vel %.3f s after the last odometry\n", *first_zero - last_odom);
    ASSERT_TRUE(obs.status);
  }
  b.data = false;
  pause.publish(b);
  const double t_resume = now_s();
  const double t_motion = wait_motion(t_resume, 30.0);
  EXPECT_GT(t_motion, 0) << "motion did not resume after odometry returned";
  EXPECT_TRUE(node.running()) << "the runner must keep running";
}

sensor_msgs::Image image(const std::string& enc, uint32_t w, uint32_t h, uint32_t bpp, size_t bytes) {
  sensor_msgs::Image m;
  m.header.stamp = ros::Time::now();
  m.header.frame_id = "camera_color_optical_frame";
  m.encoding = enc;
  m.width = w;
  m.height = h;
  m.step = w * bpp;
  m.data.assign(bytes, 10);
  return m;
}

TEST(Go2Ros, MalformedInputsAreLoggedOnceDroppedAndNeverMove) {
  Observer obs;
  ros::NodeHandle& nh = obs.nh;
  ros::Publisher p_depth = nh.advertise<sensor_msgs::Image>("camera/aligned_depth_to_color/image_raw", 10);
  ros::Publisher p_color = nh.advertise<sensor_msgs::Image>("camera/color/image_raw", 10);
  ros::Publisher p_info = nh.advertise<sensor_msgs::CameraInfo>("camera/color/camera_info", 10);
  ros::Publisher p_odom = nh.advertise<nav_msgs::Odometry>("/Odometry", 10);
  tf2_ros::StaticTransformBroadcaster tf;
  geometry_msgs::TransformStamped t;
  t.header.stamp = ros::Time::now();
  t.header.frame_id = "camera_init";
  t.child_frame_id = "body";
  t.transform.rotation.w = 1;
  geometry_msgs::TransformStamped c = t;
  c.header.frame_id = "body";
  c.child_frame_id = "camera_color_optical_frame";
  c.transform.rotation.x = -0.5;
  c.transform.rotation.y = 0.5;
  c.transform.rotation.z = -0.5;
  c.transform.rotation.w = 0.5;
  tf.sendTransform({t, c});
  const std::string cfg = write_config("malformed.yaml", "perception: none\n");
  Child node({GO2_NODE_EXE, "--config", cfg, "--report", ""}, (g_dir / "node.log").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // node up and subscribed
  sensor_msgs::CameraInfo info;
  info.width = 64;
  info.height = 48;
  info.K = {50, 0, 32, 0, 50, 24, 0, 0, 1};
  for (int i = 0; i < 30; ++i) {
    info.header.stamp = ros::Time::now();
    p_info.publish(info);
    p_depth.publish(image("rgb8", 64, 48, 3, 64 * 48 * 3));        // wrong encoding
    p_depth.publish(image("16UC1", 64, 48, 2, 64 * 48 * 2 - 10));  // data shorter than step * height
    p_depth.publish(image("16UC1", 32, 24, 2, 32 * 24 * 2));       // size != camera_info
    p_color.publish(image("mono8", 64, 48, 1, 64 * 48));           // wrong encoding
    nav_msgs::Odometry o;
    o.header.stamp = ros::Time::now();
    o.header.frame_id = "camera_init";
    o.child_frame_id = "body";
    o.pose.pose.position.x = std::nan("");
    o.pose.pose.orientation.w = 1;
    p_odom.publish(o);  // NaN odometry
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_TRUE(node.running()) << "the runner crashed; see " << (g_dir / "node.log");
  std::lock_guard lock(obs.mutex);
  for (const auto& cmd : obs.cmds) EXPECT_FALSE(moving(cmd)) << "motion on bad data";
  auto count = [&](const std::string& needle) {
    int n = 0, distinct = 0;
    for (const auto& [msg, k] : obs.node_log)
      if (msg.find(needle) != std::string::npos) {
        n += k;
        ++distinct;
      }
    return std::pair{n, distinct};
  };
  const std::vector<std::string> expected{"depth: unsupported encoding 'rgb8'", "depth: data size",
                                          "depth: size 32x24 != camera_info 64x48",
                                          "color: unsupported encoding 'mono8'", "odometry: non-finite position"};
  for (const auto& e : expected) {
    const auto [n, distinct] = count(e);
    EXPECT_EQ(n, 1) << "'" << e << "' must be logged exactly once (30 bad messages sent)";
  }
  ASSERT_TRUE(obs.status);
  EXPECT_NE(obs.status->at("stop_cause").get<std::string>(), "none");
  EXPECT_EQ(obs.status->at("steps").get<int>(), 0);
}

// ---------- DDS through the full node ----------

/// Loopback only, unicast discovery: no DDS traffic leaves the machine (the
/// children inherit it).
void use_dds_loopback() {
  setenv("CYCLONEDDS_URI",
         "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>",
         1);
}

/// The Unitree side: reads rt/api/sport/request, writes rt/sportmodestate.
class SportPeer {
 public:
  struct Request {
    double t;
    int64_t id, api_id;
    bool noreply;
    std::string parameter;
  };
  explicit SportPeer(int domain) {
    pp_ = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
    if (pp_ <= 0) return;
    const dds_entity_t req =
        dds_create_topic(pp_, &unitree_api_msg_dds__Request__desc, "rt/api/sport/request", nullptr, nullptr);
    const dds_entity_t st =
        dds_create_topic(pp_, &unitree_go_msg_dds__SportModeState__desc, "rt/sportmodestate", nullptr, nullptr);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
    reader_ = dds_create_reader(pp_, req, qos, nullptr);
    dds_delete_qos(qos);
    writer_ = dds_create_writer(pp_, st, nullptr, nullptr);
  }
  ~SportPeer() {
    if (pp_ > 0) dds_delete(pp_);
  }
  SportPeer(const SportPeer&) = delete;
  SportPeer& operator=(const SportPeer&) = delete;
  [[nodiscard]] bool ok() const { return pp_ > 0 && reader_ > 0 && writer_ > 0; }
  /// Appends every pending request to `out`; returns how many.
  int take(std::vector<Request>& out) {
    int total = 0;
    while (true) {
      void* samples[16] = {};
      dds_sample_info_t infos[16];
      const int n = dds_take(reader_, samples, infos, 16, 16);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* r = static_cast<const unitree_api_msg_dds__Request_*>(samples[i]);
        out.push_back({now_s(), r->header.identity.id, r->header.identity.api_id, r->header.policy.noreply,
                       r->parameter ? r->parameter : ""});
        ++total;
      }
      dds_return_loan(reader_, samples, n);
    }
    return total;
  }
  void write_state(uint32_t sequence) {
    unitree_go_msg_dds__SportModeState_ s{};
    s.stamp.nanosec = sequence;
    s.mode = 1;
    s.position[0] = 1.25f;
    s.position[1] = -0.5f;
    s.position[2] = 0.3f;
    s.yaw_speed = 0.125f;
    dds_write(writer_, &s);
  }

 private:
  dds_entity_t pp_ = 0, reader_ = 0, writer_ = 0;
};

TEST(Go2Ros, DdsThroughTheNodeMoveStopMoveAndSportState) {
  use_dds_loopback();
  const int domain = 101 + int(getpid() % 120);  // unique to this run (test_go2_dds uses its own)
  SportPeer peer(domain);
  ASSERT_TRUE(peer.ok()) << "DDS peer could not be created";
  Observer obs;
  ros::Publisher cmd_vel = obs.nh.advertise<geometry_msgs::Twist>("/cmd_vel", 10);
  ros::Publisher estop = obs.nh.advertise<std_msgs::Bool>("/travexplorer/estop", 10, true);
  Child bridge(bridge_args(kTestEpisode), (g_dir / "bridge.log").string());
  const std::string category = wait_category(obs, 60.0);
  ASSERT_FALSE(category.empty()) << "bridge did not start";
  // The robot's default limits (v 1.0 m/s, a 0.25 m/s^2, yaw 1.0 rad/s).
  const std::string cfg = write_config("dds.yaml", "perception: sim\noutput: dds\n");
  Child node(
      {GO2_NODE_EXE, "--config", cfg, "--target", category, "--report", "", "--dds-domain", std::to_string(domain)},
      (g_dir / "node.log").string());
  std::vector<SportPeer::Request> reqs;
  size_t forwarded = 0;
  uint32_t sequence = 0;
  bool saw_state = false;
  std::optional<double> t_estop;
  auto nonzero_moves = [&] {
    int n = 0;
    for (const auto& r : reqs)
      if (r.api_id == 1008 && r.parameter.find_first_of("123456789") != std::string::npos) ++n;
    return n;
  };
  const double t0 = now_s();
  while (now_s() - t0 < 90.0) {
    peer.take(reqs);
    // The robot executes each Move: forward it to the bridge as the body velocity.
    for (; forwarded < reqs.size(); ++forwarded) {
      const auto& r = reqs[forwarded];
      geometry_msgs::Twist tw;
      if (r.api_id == 1008) {
        const auto j = nlohmann::json::parse(r.parameter, nullptr, false);
        if (j.is_object() && j.contains("x") && j.contains("z")) {
          tw.linear.x = j.at("x").get<double>();
          tw.angular.z = j.at("z").get<double>();
        }
      }
      cmd_vel.publish(tw);
    }
    peer.write_state(++sequence);
    if (!saw_state) {
      if (auto st = obs.last_status(); st && st->contains("sport_state")) {
        const auto& s = st->at("sport_state");
        saw_state = s.at("mode").get<int>() == 1 && std::abs(s.at("position")[0].get<double>() - 1.25) < 1e-5 &&
                    std::abs(s.at("position")[1].get<double>() + 0.5) < 1e-5 && s.at("samples").get<int>() > 0;
      }
    }
    if (!t_estop && saw_state && nonzero_moves() >= 10) {
      std_msgs::Bool b;
      b.data = true;
      estop.publish(b);
      t_estop = now_s();
    }
    if (t_estop && now_s() > *t_estop + 2.0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  node.stop();  // SIGINT: the runner sends StopMove before exit
  const std::optional<int> code = node.wait_exit(5.0);
  const double t_drain = now_s();
  while (now_s() - t_drain < 1.0) {
    peer.take(reqs);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(saw_state) << "the status never showed the peer's rt/sportmodestate; see " << (g_dir / "node.log");
  ASSERT_TRUE(t_estop) << "fewer than 10 non-zero Move requests (" << nonzero_moves() << ")";
  ASSERT_TRUE(code);
  EXPECT_EQ(*code, 3) << "SIGINT must end the runner with exit code 3";
  ASSERT_GT(reqs.size(), 20u);
  const double period = 0.1, v_max = 1.0, a_max = 0.25, yaw_max = 1.0;
  double prev_x = 0, prev_y = 0;
  std::optional<double> t_first_stop_after_estop;
  int moves_after_estop_stop = 0;
  for (size_t i = 0; i < reqs.size(); ++i) {
    const auto& r = reqs[i];
    EXPECT_TRUE(r.noreply) << "request " << r.id;
    if (i > 0) {
      EXPECT_EQ(r.id, reqs[i - 1].id + 1) << "ids count up by one";
    }
    if (r.api_id == 1003) {
      EXPECT_EQ(r.parameter, "{}");
      prev_x = prev_y = 0;  // the limiter ramps up from rest after a stop
      if (t_estop && r.t >= *t_estop && !t_first_stop_after_estop) t_first_stop_after_estop = r.t;
      continue;
    }
    ASSERT_EQ(r.api_id, 1008) << "only Move and StopMove are sent";
    if (t_first_stop_after_estop) ++moves_after_estop_stop;
    const auto j = nlohmann::json::parse(r.parameter);
    ASSERT_EQ(j.size(), 3u) << r.parameter;
    const double x = j.at("x").get<double>(), y = j.at("y").get<double>(), z = j.at("z").get<double>();
    EXPECT_LE(std::hypot(x, y), v_max + 1e-4) << r.parameter;
    EXPECT_LE(std::abs(z), yaw_max + 1e-4) << r.parameter;
    EXPECT_LE(std::hypot(x - prev_x, y - prev_y), a_max * period + 2e-4) << r.parameter;  // a_max over 0.1 s
    prev_x = x;
    prev_y = y;
  }
  ASSERT_TRUE(t_first_stop_after_estop) << "no StopMove after the e-stop";
  EXPECT_LE(*t_first_stop_after_estop - *t_estop, 0.3) << "StopMove must follow the e-stop at once";
  EXPECT_EQ(moves_after_estop_stop, 0) << "Move requests after the e-stop";
  EXPECT_EQ(reqs.back().api_id, 1003) << "the last request must be StopMove";
  const auto st = obs.last_status();
  ASSERT_TRUE(st);
  EXPECT_EQ(st->at("output").get<std::string>(), "dds");
  const std::string cause = st->at("stop_cause").get<std::string>();
  EXPECT_TRUE(cause == "estop" || cause == "shutdown") << st->dump();
  std::printf("dds: %zu requests (%d non-zero Moves), StopMove %.3f s after the e-stop\n", reqs.size(), nonzero_moves(),
              *t_first_stop_after_estop - *t_estop);
}

// ---------- rosbag record / replay ----------

TEST(Go2Ros, RosbagRecordAndReplayIntoDryRun) {
  Observer obs;
  const fs::path bag = g_dir / "go2_run.bag";
  {
    std::vector<std::string> bargs = bridge_args(kTestEpisode);
    Child bridge(bargs, (g_dir / "bridge.log").string());
    ASSERT_FALSE(wait_category(obs, 60.0).empty()) << "bridge did not start";
    // What the runner reads (docs/go2.md), plus the simulation topics --perception sim needs.
    Child record({"rosbag", "record", "-O", bag.string(), "--duration=6", "/camera/aligned_depth_to_color/image_raw",
                  "/camera/color/camera_info", "/Odometry", "/tf", "/tf_static", "/pan_tilt/joint_states",
                  "/sim/instance_ids", "/sim/instances"},
                 (g_dir / "record.log").string());
    const auto rc = record.wait_exit(60.0);
    ASSERT_TRUE(rc) << "rosbag record did not finish; see " << (g_dir / "record.log");
    ASSERT_EQ(*rc, 0) << "see " << (g_dir / "record.log");
  }
  ASSERT_TRUE(fs::exists(bag)) << "no bag written; see " << (g_dir / "record.log");
  std::string category;
  {
    const auto gt = obs.gt();
    ASSERT_TRUE(gt);
    category = gt->at("category").get<std::string>();
  }
  {
    std::lock_guard lock(obs.mutex);
    obs.cmds.clear();
    obs.status.reset();
  }
  const SimTime sim_time;  // the runner follows the bag's /clock
  const std::string report = (g_dir / "replay.jsonl").string();
  const std::string cfg = write_config("replay.yaml", "perception: sim\n");
  Child node({GO2_NODE_EXE, "--config", cfg, "--target", category, "--dry-run", "--report", report},
             (g_dir / "node.log").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // the runner is up and subscribed
  ASSERT_TRUE(node.running()) << "see " << (g_dir / "node.log");
  Child play({"rosbag", "play", "--clock", "-d", "1", bag.string()}, (g_dir / "play.log").string());
  const auto prc = play.wait_exit(60.0);
  ASSERT_TRUE(prc) << "rosbag play did not finish; see " << (g_dir / "play.log");
  EXPECT_EQ(*prc, 0) << "see " << (g_dir / "play.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_TRUE(node.running()) << "the runner must keep running after the bag ends";
  node.stop();
  const auto code = node.wait_exit(5.0);
  ASSERT_TRUE(code);
  EXPECT_EQ(*code, 3);
  const auto st = obs.last_status();
  ASSERT_TRUE(st) << "no status; see " << (g_dir / "node.log");
  EXPECT_TRUE(st->at("dry_run").get<bool>());
  const int steps = st->at("steps").get<int>();
  // 6 s of 10 Hz frames: the runner steps on the replayed frames (more than
  // one step proves it follows the bag's clock, not the wall clock).
  EXPECT_GE(steps, 10) << st->dump();
  std::lock_guard lock(obs.mutex);
  EXPECT_GT(obs.marker_arrays, 0) << "no markers published";
  EXPECT_GT(obs.markers, 0);
  for (const auto& c : obs.cmds) EXPECT_FALSE(moving(c)) << "a motion command in a dry run";
  EXPECT_TRUE(obs.cmds.empty()) << "--dry-run publishes no /cmd_vel at all";
  std::ifstream in(report);
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << "no report";
  const auto r = nlohmann::json::parse(line);
  EXPECT_TRUE(r.at("dry_run").get<bool>());
  EXPECT_EQ(r.at("steps").get<int>(), steps);
  std::printf("rosbag replay: %d steps, %d marker arrays, %zu /cmd_vel\n", steps, obs.marker_arrays, obs.cmds.size());
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new RosEnvironment);
  return RUN_ALL_TESTS();
}
