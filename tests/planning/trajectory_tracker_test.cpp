// TrajectoryTracker: 10 Hz body-velocity commands that stay within the
// velocity, acceleration and yaw-rate limits, drive a simulated body (lateral
// motion allowed, or a differential-drive one without it) along a B-spline to
// its end, and follow the path as the fallback.
#include "travexplorer/planning/trajectory_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace travexplorer {
namespace {

/// Integrates a body command over one period (exact for constant commands to first order).
void integrate(PlanarPose& pose, const BodyVelocityCommand& c, double dt) {
  const double yaw_mid = pose.yaw_rad + 0.5 * c.omega_z_radps * dt;
  pose.position.x() += (std::cos(yaw_mid) * c.v_x_mps - std::sin(yaw_mid) * c.v_y_mps) * dt;
  pose.position.y() += (std::sin(yaw_mid) * c.v_x_mps + std::cos(yaw_mid) * c.v_y_mps) * dt;
  pose.yaw_rad += c.omega_z_radps * dt;
}

/// A straight path along +x, 2 m, every 5 cm.
std::vector<Vec3> straight_path() {
  std::vector<Vec3> p;
  for (int i = 0; i <= 40; ++i) p.emplace_back(0.05 * i, 0, 0);
  return p;
}

/// A smooth S-curve optimised from a path (within the look-ahead: it ends at
/// rest) with the default limits.
BSplineTrajectory s_curve() {
  std::vector<Vec3> path;
  for (int i = 0; i <= 48; ++i) {
    const double x = 0.05 * i;
    path.emplace_back(x, 0.5 * std::sin(x * 1.2), 0.0);
  }
  BSplineOptimizer opt;
  MotionState s;
  s.position = path[0];
  BSplineTrajectory t = opt.optimize(path, s,
                                     [] {
                                       struct Free final : DistanceField {
                                         double distance_m(const Vec3&, Vec3* g) const override {
                                           if (g) g->setZero();
                                           return 10;
                                         }
                                       };
                                       static Free f;
                                       return std::cref(f);
                                     }()
                                         .get())
                            .trajectory;
  return t;
}

void check_limits(const std::vector<BodyVelocityCommand>& cmds, const TrajectoryTrackerConfig& c) {
  BodyVelocityCommand prev;
  for (size_t i = 0; i < cmds.size(); ++i) {
    const auto& k = cmds[i];
    EXPECT_LE(std::hypot(k.v_x_mps, k.v_y_mps), c.v_max_mps + 1e-9) << i;
    EXPECT_LE(std::hypot(k.v_x_mps - prev.v_x_mps, k.v_y_mps - prev.v_y_mps) / c.period_s, c.a_max_mps2 + 1e-9) << i;
    EXPECT_LE(std::abs(k.omega_z_radps), c.yaw_rate_max_radps + 1e-9) << i;
    prev = k;
  }
}

TEST(TrajectoryTracker, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(TrajectoryTrackerConfig{}.validate().has_value());
  TrajectoryTrackerConfig c;
  c.a_max_mps2 = 0;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "TrajectoryTracker.a_max_mps2");
  EXPECT_THROW(TrajectoryTracker{c}, ConfigError);
  c = {};
  c.k_yaw = -1;
  EXPECT_EQ(c.validate()->field, "TrajectoryTracker.k_yaw");
}

TEST(TrajectoryTracker, FollowsTheTrajectoryToItsEndWithinTheLimits) {
  BSplineTrajectory traj = s_curve();
  ASSERT_FALSE(traj.empty());
  traj.start_time_s = 5.0;
  for (bool holonomic : {true, false}) {
    TrajectoryTrackerConfig c;
    c.holonomic = holonomic;
    TrajectoryTracker tracker(c);
    PlanarPose pose;
    pose.position = traj.position(0) + Vec3(0.0, 0.05, 0);  // a small initial offset
    pose.yaw_rad = std::atan2(traj.velocity(0.5).y(), traj.velocity(0.5).x());
    std::vector<BodyVelocityCommand> cmds;
    double max_error = 0;
    const int steps = int((traj.duration_s() + 4.0) / c.period_s);
    for (int k = 0; k < steps; ++k) {
      const double t = 5.0 + k * c.period_s;
      const BodyVelocityCommand cmd = tracker.track(traj, pose, t);
      if (!holonomic) {
        EXPECT_EQ(cmd.v_y_mps, 0.0);
      }
      cmds.push_back(cmd);
      integrate(pose, cmd, c.period_s);
      if (k > 20 && t < 5.0 + traj.duration_s())
        max_error = std::max(max_error, (traj.position(t + c.period_s - 5.0) - pose.position).head<2>().norm());
    }
    check_limits(cmds, c);
    const Vec3 end = traj.position(traj.duration_s());
    EXPECT_LT((end - pose.position).head<2>().norm(), 0.1) << "holonomic " << holonomic;
    EXPECT_LT(max_error, 0.25) << "holonomic " << holonomic;
    EXPECT_LT(std::hypot(cmds.back().v_x_mps, cmds.back().v_y_mps), 0.05) << "at rest at the end";
  }
}

TEST(TrajectoryTracker, PathFallbackReachesTheEndAndStops) {
  std::vector<Vec3> path;
  for (int i = 0; i <= 40; ++i) path.emplace_back(0.05 * i, 0, 0);
  for (int i = 1; i <= 30; ++i) path.emplace_back(2.0, 0.05 * i, 0);
  TrajectoryTrackerConfig c;
  c.holonomic = false;
  TrajectoryTracker tracker(c);
  PlanarPose pose;
  std::vector<BodyVelocityCommand> cmds;
  for (int k = 0; k < 400; ++k) {
    const BodyVelocityCommand cmd = tracker.track_path(path, pose);
    cmds.push_back(cmd);
    integrate(pose, cmd, c.period_s);
  }
  check_limits(cmds, c);
  EXPECT_LT((path.back() - pose.position).head<2>().norm(), c.goal_tolerance_m + 0.05);
  EXPECT_EQ(cmds.back().v_x_mps, 0.0);
}

TEST(TrajectoryTracker, PathPursuitKeepsItsChordOnStandingGround) {
  // An L-shaped strip 10 cm wide: along y = 0 to the corner (0.3, 0), then up
  // x = 0.3. The carrot 0.3 m ahead is round the corner; the straight chord to
  // it crosses the void inside the corner (an open stair side), the chord to
  // the corner does not.
  std::vector<Vec3> path;
  for (int i = 0; i <= 6; ++i) path.emplace_back(0.05 * i, 0, 0);
  for (int i = 1; i <= 8; ++i) path.emplace_back(0.3, 0.05 * i, 0);
  // Depth of a point in the void inside the corner (0 on the strip).
  auto void_depth = [](const Vec3& p) {
    if (p.x() >= 0.25 || p.y() <= 0.05) return 0.0;
    return std::min(0.25 - p.x(), p.y() - 0.05);
  };
  const StandingCheck strip = [&](const Vec3& p) { return void_depth(p) == 0.0 && p.y() >= -0.05 && p.x() <= 0.35; };
  const PlanarPose pose{Vec3(0.15, 0, 0), 0.0};
  EXPECT_TRUE(segment_supported(pose.position, Vec3(0.3, 0, 0), strip));
  EXPECT_FALSE(segment_supported(pose.position, Vec3(0.3, 0.15, 0), strip));
  TrajectoryTrackerConfig c;
  c.holonomic = true;  // the command's direction is the carrot's
  TrajectoryTracker cut(c), kept(c);
  const BodyVelocityCommand a = cut.track_path(path, pose);
  EXPECT_NEAR(a.v_y_mps / a.v_x_mps, 1.0, 1e-9) << "without the check: toward (0.3, 0.15), across the void";
  const BodyVelocityCommand b = kept.track_path(path, pose, &strip);
  EXPECT_GT(b.v_x_mps, 0.01);
  // (0.3, 0.1): its chord's samples every 5 cm, (0.2, 0.033), (0.25, 0.067), stay on the strip.
  EXPECT_NEAR(b.v_y_mps / b.v_x_mps, 2.0 / 3.0, 1e-9) << "toward the farthest point whose chord is on the strip";
  // Driven from x = 0 (slowly: at a_max the velocity turns in 0.4 s per
  // 0.1 m/s), the body cuts the corner by less than 1 cm with the check and
  // by more than 2 cm without.
  c.path_speed_mps = 0.1;
  auto drive = [&](const StandingCheck* standing) {
    TrajectoryTracker t(c);
    PlanarPose p;
    double depth = 0;
    for (int k = 0; k < 80; ++k) {
      integrate(p, t.track_path(path, p, standing), c.period_s);
      depth = std::max(depth, void_depth(p.position));
    }
    EXPECT_GT(p.position.y(), 0.2) << "round the corner";
    return depth;
  };
  EXPECT_LT(drive(&strip), 0.01);
  EXPECT_GT(drive(nullptr), 0.02);
  // Speed 0 brakes but still steers toward the carrot.
  TrajectoryTracker moving(c);
  for (int k = 0; k < 10; ++k) (void)moving.track_path(straight_path(), PlanarPose{});
  const double v0 = moving.last_command().v_x_mps;
  const BodyVelocityCommand br = moving.track_path(path, PlanarPose{Vec3(0.05, 0, 0), -0.3}, &strip, 0.0);
  EXPECT_LT(std::hypot(br.v_x_mps, br.v_y_mps), v0);
  EXPECT_GT(br.omega_z_radps, 0.0) << "turns back toward the path";
  EXPECT_NEAR(moving.stop_translation().v_x_mps, 0.0, 0.0);
  EXPECT_NEAR(moving.last_command().v_x_mps, 0.0, 0.0);
}

TEST(TrajectoryTracker, BadPoseIsNamedAndEmptyInputsBrake) {
  TrajectoryTracker tracker;
  PlanarPose bad;
  bad.yaw_rad = std::nan("");
  EXPECT_THROW((void)tracker.track(s_curve(), bad, 0.0), InputError);
  EXPECT_THROW((void)tracker.track_path(std::vector<Vec3>{Vec3::Zero(), Vec3::UnitX()}, bad), InputError);
  EXPECT_THROW((void)tracker.track(s_curve(), PlanarPose{}, std::nan("")), InputError);
  const BodyVelocityCommand c = tracker.track(BSplineTrajectory{}, PlanarPose{}, 0.0);
  EXPECT_EQ(c.v_x_mps, 0.0);
  EXPECT_EQ(c.omega_z_radps, 0.0);
}

}  // namespace
}  // namespace travexplorer
