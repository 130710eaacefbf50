// Safety logic of travexplorer-go2 without ROS: limits, watchdogs, latches,
// the discrete fallback executor, input validation and the config file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>

#include "config.hpp"
#include "discrete_executor.hpp"
#include "image_input.hpp"
#include "safety.hpp"

namespace travexplorer::go2 {
namespace {

TEST(VelocityLimiter, DefaultsAreThePapersAndValid) {
  const VelocityLimitsConfig c;
  EXPECT_FALSE(c.validate());
  EXPECT_DOUBLE_EQ(c.v_max_mps, 1.0);
  EXPECT_DOUBLE_EQ(c.a_max_mps2, 0.25);
  EXPECT_DOUBLE_EQ(c.yaw_rate_max_radps, 1.0);
  VelocityLimitsConfig bad;
  bad.a_max_mps2 = 0;
  ASSERT_TRUE(bad.validate());
  EXPECT_EQ(bad.validate()->field, "VelocityLimits.a_max_mps2");
  EXPECT_THROW(VelocityLimiter{bad}, ConfigError);
}

TEST(VelocityLimiter, ClampsSpeedAccelerationAndYaw) {
  VelocityLimiter lim;
  const VelocityCommand want{5.0, 0.0, -3.0};
  // From rest, one 0.1 s period allows 0.025 m/s.
  VelocityCommand c = lim.limit(want, 0.1);
  EXPECT_NEAR(c.v_x_mps, 0.025, 1e-12);
  EXPECT_NEAR(c.omega_z_radps, -1.0, 1e-12);
  // Ramps at a_max and saturates at v_max after 4 s.
  double prev = c.v_x_mps;
  for (int i = 0; i < 60; ++i) {
    c = lim.limit(want, 0.1);
    EXPECT_LE(c.v_x_mps - prev, 0.025 + 1e-12);
    EXPECT_TRUE(within_limits(c, lim.config()));
    prev = c.v_x_mps;
  }
  EXPECT_NEAR(c.v_x_mps, 1.0, 1e-12);
  // A diagonal command keeps its direction and the planar norm limit.
  VelocityLimiter lim2;
  for (int i = 0; i < 100; ++i) c = lim2.limit({3.0, 3.0, 0.0}, 0.1);
  EXPECT_NEAR(std::hypot(c.v_x_mps, c.v_y_mps), 1.0, 1e-9);
  EXPECT_NEAR(c.v_x_mps, c.v_y_mps, 1e-12);
  // Deceleration is rate-limited too (a commanded slow-down), but reset() is immediate.
  c = lim2.limit({0, 0, 0}, 0.1);
  EXPECT_NEAR(std::hypot(c.v_x_mps, c.v_y_mps), 0.975, 1e-9);
  lim2.reset();
  EXPECT_EQ(lim2.last().v_x_mps, 0.0);
  // Non-finite input or time gives zero.
  c = lim.limit({std::numeric_limits<double>::quiet_NaN(), 0, 0}, 0.1);
  EXPECT_EQ(c.v_x_mps, 0.0);
  EXPECT_EQ(c.omega_z_radps, 0.0);
  c = lim.limit({1, 0, 0}, 0.0);
  EXPECT_EQ(c.v_x_mps, 0.0);
}

TEST(SafetyMonitor, WatchdogsStopAndResume) {
  SafetyMonitor m;
  EXPECT_EQ(m.evaluate(0.0), StopCause::NotStarted);
  m.start_mission(0.0);
  m.odometry_received(1.0);
  m.depth_received(1.0);
  EXPECT_EQ(m.evaluate(1.0), StopCause::NotStarted);  // no TF yet
  m.tf_received(1.0);
  EXPECT_EQ(m.evaluate(1.1), StopCause::None);
  EXPECT_EQ(m.evaluate(1.19), StopCause::None);
  EXPECT_EQ(m.evaluate(1.21), StopCause::OdometryStale);  // > 0.2 s
  m.odometry_received(1.3);
  EXPECT_EQ(m.evaluate(1.35), StopCause::None);  // resumes on fresh data
  m.odometry_received(1.55);
  EXPECT_EQ(m.evaluate(1.6), StopCause::DepthStale);  // depth > 0.5 s
  m.depth_received(1.6);
  m.tf_received(1.0);
  EXPECT_EQ(m.evaluate(1.65), StopCause::TfMissing);
  m.tf_received(1.65);
  EXPECT_EQ(m.evaluate(1.65), StopCause::None);
  EXPECT_TRUE(is_transient(StopCause::OdometryStale));
  EXPECT_FALSE(is_transient(StopCause::EStop));
}

TEST(SafetyMonitor, EStopTimeoutAndShutdownLatch) {
  SafetyMonitor m;
  m.start_mission(0.0);
  auto feed = [&](double t) {
    m.odometry_received(t);
    m.depth_received(t);
    m.tf_received(t);
  };
  feed(10.0);
  EXPECT_EQ(m.evaluate(10.0), StopCause::None);
  feed(300.0);
  EXPECT_EQ(m.evaluate(300.0), StopCause::None);
  feed(300.05);
  EXPECT_EQ(m.evaluate(300.1), StopCause::MissionTimeout);
  feed(301.0);
  EXPECT_EQ(m.evaluate(301.0), StopCause::MissionTimeout);  // latched
  SafetyMonitor e;
  e.start_mission(0.0);
  e.odometry_received(1.0);
  e.depth_received(1.0);
  e.tf_received(1.0);
  e.trigger_estop();
  for (double t = 1.0; t < 2.0; t += 0.05) {
    e.odometry_received(t);
    e.depth_received(t);
    e.tf_received(t);
    EXPECT_EQ(e.evaluate(t), StopCause::EStop);
  }
  e.trigger_shutdown();
  EXPECT_EQ(e.evaluate(2.0), StopCause::Shutdown);
}

// Integrates the executor's commands through the limiter like the robot would.
struct Body {
  PlanarState s;
  double pitch = 0;
  void step(const VelocityCommand& c, double dt) {
    s.x_m += c.v_x_mps * std::cos(s.yaw_rad) * dt;
    s.y_m += c.v_x_mps * std::sin(s.yaw_rad) * dt;
    s.yaw_rad += c.omega_z_radps * dt;
  }
};

TEST(DiscreteActionExecutor, MoveForwardEndsAtTheStepWithinLimits) {
  DiscreteActionExecutor ex;
  VelocityLimiter lim;
  Body b;
  b.s.yaw_rad = 0.5;
  double t = 0;
  ex.start(ExplorerAction::MoveForward, b.s, 0.0, t);
  int periods = 0;
  while (!ex.idle() && periods < 200) {
    const VelocityCommand c = lim.limit(ex.update(b.s, b.pitch, t, 0.1, lim.config()), 0.1);
    EXPECT_TRUE(within_limits(c, lim.config()));
    b.step(c, 0.1);
    t += 0.1;
    ++periods;
  }
  EXPECT_TRUE(ex.idle());
  const double moved = std::hypot(b.s.x_m, b.s.y_m);
  EXPECT_NEAR(moved, 0.25, 0.03);
  EXPECT_NEAR(std::atan2(b.s.y_m, b.s.x_m), 0.5, 1e-9);
  EXPECT_LT(periods, 60);  // 0.25 m at 0.25 m/s^2 takes ~2-3 s
}

TEST(DiscreteActionExecutor, TurnsAndTilts) {
  DiscreteActionExecutor ex;
  VelocityLimiter lim;
  Body b;
  double t = 0;
  ex.start(ExplorerAction::TurnRight, b.s, 0.0, t);
  for (int i = 0; i < 100 && !ex.idle(); ++i, t += 0.1) {
    const VelocityCommand c = lim.limit(ex.update(b.s, 0, t, 0.1, lim.config()), 0.1);
    EXPECT_LE(std::abs(c.omega_z_radps), 1.0 + 1e-12);
    EXPECT_EQ(c.v_x_mps, 0.0);
    b.step(c, 0.1);
  }
  EXPECT_TRUE(ex.idle());
  EXPECT_NEAR(b.s.yaw_rad, -std::numbers::pi / 6, 1.5 * std::numbers::pi / 180);
  ex.start(ExplorerAction::LookDown, b.s, 0.0, t);
  ASSERT_TRUE(ex.pitch_target_rad());
  EXPECT_NEAR(*ex.pitch_target_rad(), std::numbers::pi / 6, 1e-12);
  (void)ex.update(b.s, 0.0, t, 0.1, lim.config());
  EXPECT_FALSE(ex.idle());  // the head has not moved yet
  (void)ex.update(b.s, std::numbers::pi / 6, t + 0.1, 0.1, lim.config());
  EXPECT_TRUE(ex.idle());
  ex.start(ExplorerAction::LookUp, b.s, -std::numbers::pi / 6, t);
  EXPECT_NEAR(*ex.pitch_target_rad(), -std::numbers::pi / 6, 1e-12);  // clamped at -30 deg
}

TEST(DiscreteActionExecutor, BlockedMoveEndsAfterStall) {
  DiscreteActionExecutor ex;
  VelocityLimiter lim;
  const PlanarState wall{};
  double t = 0;
  ex.start(ExplorerAction::MoveForward, wall, 0.0, t);
  int n = 0;
  for (; n < 200 && !ex.idle(); ++n, t += 0.1) (void)ex.update(wall, 0, t, 0.1, lim.config());
  EXPECT_TRUE(ex.idle());
  EXPECT_NEAR(n * 0.1, 1.6, 0.25);  // stall_time_s = 1.5
}

std::vector<uint8_t> depth16(int w, int h, uint16_t mm, int pad = 0) {
  std::vector<uint8_t> d(size_t(2 * w + pad) * h, 0);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) std::memcpy(d.data() + v * (2 * w + pad) + 2 * u, &mm, 2);
  return d;
}

TEST(ImageInput, DecodesDepthAndRgb) {
  const auto d = depth16(4, 3, 1500, 4);
  std::vector<float> m;
  ASSERT_FALSE(decode_depth({"16UC1", 4, 3, 12, false, d}, 0.001, m));
  ASSERT_EQ(m.size(), 12u);
  for (float x : m) EXPECT_NEAR(x, 1.5f, 1e-6);
  const auto zero = depth16(2, 2, 0);
  ASSERT_FALSE(decode_depth({"16UC1", 2, 2, 4, false, zero}, 0.001, m));
  for (float x : m) EXPECT_TRUE(std::isnan(x));
  std::vector<float> f{2.0f, -1.0f, std::numeric_limits<float>::infinity(), 0.5f};
  const std::span<const uint8_t> fb(reinterpret_cast<const uint8_t*>(f.data()), 16);
  ASSERT_FALSE(decode_depth({"32FC1", 2, 2, 8, false, fb}, 0.001, m));
  EXPECT_FLOAT_EQ(m[0], 2.0f);
  EXPECT_TRUE(std::isnan(m[1]));
  EXPECT_TRUE(std::isnan(m[2]));
  EXPECT_FLOAT_EQ(m[3], 0.5f);
  const std::vector<uint8_t> bgr{1, 2, 3, 4, 5, 6};
  RgbImage rgb;
  ASSERT_FALSE(decode_rgb({"bgr8", 2, 1, 6, false, bgr}, rgb));
  EXPECT_EQ(rgb.data, (std::vector<uint8_t>{3, 2, 1, 6, 5, 4}));
  ASSERT_FALSE(decode_rgb({"rgb8", 2, 1, 6, false, bgr}, rgb));
  EXPECT_EQ(rgb.data, bgr);
}

TEST(ImageInput, RejectsMalformedImages) {
  const auto d = depth16(4, 3, 1000);
  std::vector<float> m;
  auto e = decode_depth({"rgb8", 4, 3, 8, false, d}, 0.001, m);
  ASSERT_TRUE(e);
  EXPECT_NE(e->find("unsupported encoding 'rgb8'"), std::string::npos);
  e = decode_depth({"16UC1", 5, 3, 10, false, d}, 0.001, m);  // data too short for the size
  ASSERT_TRUE(e);
  EXPECT_NE(e->find("data size"), std::string::npos);
  e = decode_depth({"16UC1", 4, 3, 6, false, d}, 0.001, m);  // step < width * 2
  ASSERT_TRUE(e);
  EXPECT_TRUE(decode_depth({"16UC1", 0, 0, 0, false, {}}, 0.001, m));
  EXPECT_TRUE(decode_depth({"16UC1", 4, 3, 8, true, d}, 0.001, m));
  RgbImage rgb;
  EXPECT_TRUE(decode_rgb({"mono8", 4, 3, 4, false, std::span(d).first(12)}, rgb));
  EXPECT_TRUE(decode_rgb({"rgb8", 4, 3, 12, false, std::span(d).first(20)}, rgb));
  std::vector<int32_t> ids;
  EXPECT_TRUE(decode_instance_ids({"16UC1", 4, 3, 8, false, d}, ids));
}

TEST(ImageInput, ChecksPosesAndLogsOnce) {
  EXPECT_FALSE(check_pose(Vec3(1, 2, 3), Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(check_pose(Vec3(std::nan(""), 0, 0), Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(check_pose(Vec3::Zero(), Eigen::Quaterniond(std::nan(""), 0, 0, 0)));
  EXPECT_TRUE(check_pose(Vec3::Zero(), Eigen::Quaterniond(2, 0, 0, 0)));
  LogOnce log;
  EXPECT_TRUE(log.first("depth: bad"));
  EXPECT_FALSE(log.first("depth: bad"));
  EXPECT_TRUE(log.first("color: bad"));
  EXPECT_EQ(log.count(), 2u);
}

TEST(Go2Config, DefaultsValidAndBundledFileParses) {
  EXPECT_FALSE(Go2Config{}.validate());
  const Go2Config c = load_go2_config(std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/configs/go2.yaml");
  EXPECT_EQ(c.topics.odometry, "/Odometry");
  EXPECT_EQ(c.frames.odom, "camera_init");
  EXPECT_EQ(c.frames.camera, "camera_color_optical_frame");
  EXPECT_DOUBLE_EQ(c.limits.v_max_mps, 1.0);
  EXPECT_DOUBLE_EQ(c.safety.odometry_timeout_s, 0.2);
  EXPECT_DOUBLE_EQ(c.safety.mission_timeout_s, 300.0);
  EXPECT_EQ(c.output, OutputMode::CmdVel);
  EXPECT_FALSE(c.lockstep);  // SIMULATION only, never the default
  EXPECT_EQ(c.topics.sim_lockstep_ack, "/sim/lockstep_ack");
  EXPECT_TRUE(parse_go2_config("lockstep: true\n", "x.yaml").lockstep);
}

TEST(Go2Config, BadFilesNameTheField) {
  try {
    (void)parse_go2_config("limits:\n  v_max_mps: -1\n", "x.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("VelocityLimits.v_max_mps"), std::string::npos) << e.what();
  }
  try {
    (void)parse_go2_config("topics:\n  colour: a\n", "x.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml:2: topics.colour: unknown key"), std::string::npos) << e.what();
  }
  try {
    (void)parse_go2_config("safety:\n  depth_timeout_s: abc\n", "x.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("safety.depth_timeout_s: wrong type"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)parse_go2_config("output: serial\n", "x.yaml"), InputError);
}

}  // namespace
}  // namespace travexplorer::go2
