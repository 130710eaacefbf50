// ContinuousController: intents become body-velocity and pitch commands; the
// optimised curve is accepted on free ground and followed; a curve off the
// traversable surface or through an obstacle is rejected for the path
// fallback; a body that does not move under a forward command is reported
// blocked once.
#include "travexplorer/explorer/continuous_control.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace travexplorer {
namespace {

struct Free final : DistanceField {
  double distance_m(const Vec3&, Vec3* g) const override {
    if (g != nullptr) g->setZero();
    return 10.0;
  }
};

std::vector<Vec3> straight(double length_m) {
  std::vector<Vec3> p;
  for (int i = 0; i * 0.05 <= length_m + 1e-9; ++i) p.emplace_back(0.05 * i, 0, 0);
  return p;
}

/// The simulator agent's kinematics: no lateral motion (5 cm voxels).
ContinuousControlConfig unicycle() {
  ContinuousControlConfig c;
  c.tracker.holonomic = false;
  return c;
}

void move(PlanarPose& pose, const BodyVelocityCommand& c, double dt) {
  pose.yaw_rad += c.omega_z_radps * dt;
  pose.position += dt * Vec3(std::cos(pose.yaw_rad) * c.v_x_mps - std::sin(pose.yaw_rad) * c.v_y_mps,
                             std::sin(pose.yaw_rad) * c.v_x_mps + std::cos(pose.yaw_rad) * c.v_y_mps, 0);
}

TEST(ContinuousController, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(ContinuousControlConfig{}.validate().has_value());
  ContinuousControlConfig c;
  c.optimizer.v_max_mps = 0;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "ContinuousControl.BSplineOptimizer.v_max_mps");
  EXPECT_THROW(ContinuousController(c, 0.05), ConfigError);
  c = {};
  c.replan_period_s = 0;
  EXPECT_EQ(c.validate()->field, "ContinuousControl.replan_period_s");
  EXPECT_STREQ(to_string(ExplorerControlMode::Continuous), "continuous");
}

TEST(ContinuousController, TurnAndTiltIntents) {
  ContinuousController cc(ContinuousControlConfig{}, 0.05);
  const Free f;
  const PlanarPose pose;
  const auto& l = cc.step(ControlIntent::TurnLeft, {}, f, pose, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(l.velocity.omega_z_radps, 1.0);
  EXPECT_DOUBLE_EQ(l.velocity.v_x_mps, 0.0);
  EXPECT_FALSE(l.pitch_command_rad.has_value());
  EXPECT_DOUBLE_EQ(cc.step(ControlIntent::TurnRight, {}, f, pose, 0.0, 0.1).velocity.omega_z_radps, -1.0);
  const auto& d = cc.step(ControlIntent::LookDown, {}, f, pose, 0.0, 0.2);
  ASSERT_TRUE(d.pitch_command_rad.has_value());
  EXPECT_NEAR(*d.pitch_command_rad, 30.0 * M_PI / 180.0, 1e-12);
  const auto& u = cc.step(ControlIntent::LookUp, {}, f, pose, -20.0 * M_PI / 180.0, 0.3);
  EXPECT_NEAR(*u.pitch_command_rad, -30.0 * M_PI / 180.0, 1e-12) << "clamped to the head's limit";
  EXPECT_THROW((void)cc.step(ControlIntent::Hold, {}, f, PlanarPose{Vec3(NAN, 0, 0), 0.0}, 0.0, 0.4), InputError);
}

TEST(ContinuousController, FollowsAnOptimisedCurveOnFreeGround) {
  const ContinuousControlConfig c = unicycle();
  ContinuousController cc(c, 0.05);
  const Free f;
  const std::vector<Vec3> path = straight(4.0);
  const SupportCheck flat = [](const Vec3& p) { return std::abs(p.z()) < 0.3; };
  PlanarPose pose;
  for (int k = 0; k < 150; ++k) {
    const auto& o = cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 0.1 * k, &flat);
    if (k < 60) {
      EXPECT_TRUE(o.trajectory) << k;  // then Γ's end comes closer than a control spacing
    }
    EXPECT_LE(o.velocity.v_x_mps, c.tracker.v_max_mps + 1e-9);
    move(pose, o.velocity, 0.1);
  }
  EXPECT_GT(cc.stats().accepted, 10);
  EXPECT_EQ(cc.stats().rejected_support + cc.stats().rejected_collision, 0);
  EXPECT_NEAR(pose.position.x(), path.back().x(), c.tracker.goal_tolerance_m + 0.05) << "stops at Γ's end";
  EXPECT_LT(std::abs(pose.position.y()), 0.05);
  EXPECT_LT(std::abs(cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 15.0, &flat).velocity.v_x_mps), 0.05);
}

TEST(ContinuousController, CurvesOffTheSurfaceOrThroughObstaclesFallBackToThePath) {
  const Free f;
  const std::vector<Vec3> path = straight(4.0);
  {
    ContinuousController cc(ContinuousControlConfig{}, 0.05);
    const SupportCheck nowhere = [](const Vec3&) { return false; };
    const auto& o = cc.step(ControlIntent::FollowPath, path, f, PlanarPose{}, 0.0, 0.0, &nowhere);
    EXPECT_FALSE(o.trajectory);
    EXPECT_EQ(cc.stats().rejected_support, 1);
    EXPECT_GE(o.velocity.v_x_mps, 0.0);
  }
  {
    ContinuousController cc(ContinuousControlConfig{}, 0.05);
    std::vector<VoxelIndex> wall;  // a wall across the path at x = 2 m, body height
    for (int j = -10; j <= 10; ++j)
      for (int k = 5; k <= 8; ++k) wall.push_back({40, j, k});
    VoxelMap map(VoxelMapConfig{});
    cc.update_obstacles(map.mark_occupied(wall));
    const auto& o = cc.step(ControlIntent::FollowPath, path, f, PlanarPose{}, 0.0, 0.0);
    EXPECT_FALSE(o.trajectory);
    EXPECT_EQ(cc.stats().rejected_collision, 1);
  }
}

TEST(ContinuousController, ReportsABlockedBodyOnce) {
  const ContinuousControlConfig c = unicycle();
  ContinuousController cc(c, 0.05);
  const Free f;
  const std::vector<Vec3> path = straight(4.0);
  PlanarPose pose;
  int blocked = 0, k = 0;
  for (; k < 40; ++k) {  // accelerate
    move(pose, cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 0.1 * k).velocity, 0.1);
    blocked += cc.take_blocked();
  }
  EXPECT_EQ(blocked, 0) << "moving";
  for (; k < 52; ++k) {  // the body stops moving under forward commands
    (void)cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 0.1 * k);
    blocked += cc.take_blocked();
  }
  EXPECT_EQ(blocked, 1);
  EXPECT_FALSE(cc.take_blocked()) << "taken once";
}

TEST(ContinuousController, StopsTheTranslationBeforeLeavingTheTraversableSurface) {
  // The traversable surface ends at x = 0.6 m (a drop), the path runs on to 4 m.
  const ContinuousControlConfig c = unicycle();
  ContinuousController cc(c, 0.05);
  const Free f;
  const std::vector<Vec3> path = straight(4.0);
  const SupportCheck ledge = [](const Vec3& p) { return p.x() < 0.6 && std::abs(p.y()) < 1.0; };
  PlanarPose pose;
  double max_x = 0;
  for (int k = 0; k < 100; ++k) {
    const auto& o = cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 0.1 * k, &ledge);
    move(pose, o.velocity, 0.1);
    max_x = std::max(max_x, pose.position.x());
    ASSERT_TRUE(ledge(pose.position)) << "period " << k << " at x " << pose.position.x();
  }
  EXPECT_GT(max_x, 0.45) << "went up to the edge";
  EXPECT_GT(cc.stats().safety_stops, 0);
  EXPECT_FALSE(cc.take_blocked()) << "a safety stop is not a blocked body";
  // A robot already off the surface is not held (it may only get back).
  ContinuousController off(c, 0.05);
  const auto& o = off.step(ControlIntent::FollowPath, path, f, PlanarPose{Vec3(1.0, 0, 0), 0.0}, 0.0, 0.0, &ledge);
  EXPECT_GT(o.velocity.v_x_mps, 0.0);
  EXPECT_EQ(off.stats().safety_stops, 0);
}

TEST(ContinuousController, AMoveAlongASupportedPathEdgeOverAGapIsLetThrough) {
  // A riser's edge: the voxel between two treads is not support (x in
  // [0.575, 0.675)), and the path's foothold edge jumps it (0.55 -> 0.70).
  // Both ends of that edge have support, so the safety stop lets the moves
  // along it through; the robot crosses and goes on.
  const ContinuousControlConfig c = unicycle();
  ContinuousController cc(c, 0.05);
  const Free f;
  std::vector<Vec3> path;
  for (const Vec3& p : straight(2.0))
    if (p.x() < 0.575 || p.x() >= 0.675) path.push_back(p);
  const SupportCheck treads = [](const Vec3& p) {
    return std::abs(p.y()) < 0.3 && p.x() > -0.3 && p.x() < 2.2 && (p.x() < 0.575 || p.x() >= 0.675);
  };
  PlanarPose pose;
  for (int k = 0; k < 60; ++k)
    move(pose, cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 0.1 * k, &treads).velocity, 0.1);
  EXPECT_GT(pose.position.x(), 1.2) << "crossed the riser's edge";
  EXPECT_EQ(cc.stats().safety_stops, 0);
  // Off the path's edge (the path bends away before the gap) the same gap
  // stops the translation.
  std::vector<Vec3> bend;
  for (const Vec3& p : straight(0.55)) bend.push_back(p);
  for (int i = 1; i <= 20; ++i) bend.emplace_back(0.55, 0.05 * i, 0.0);
  const SupportCheck strip = [](const Vec3& p) { return p.x() < 0.575 && p.x() > -0.3 && p.y() > -0.3 && p.y() < 1.2; };
  ContinuousController other(c, 0.05);
  PlanarPose q;
  for (int k = 0; k < 60; ++k) {
    move(q, other.step(ControlIntent::FollowPath, bend, f, q, 0.0, 0.1 * k, &strip).velocity, 0.1);
    ASSERT_TRUE(strip(q.position)) << "period " << k << " at " << q.position.transpose();
  }
}

TEST(ContinuousController, HoldAndLookBrakeAlongThePath) {
  // Moving at cruise along +x, the path turns left; a look intent brakes
  // within a_max while steering toward the path instead of coasting straight.
  const ContinuousControlConfig c = unicycle();
  ContinuousController cc(c, 0.05);
  const Free f;
  const std::vector<Vec3> path = straight(4.0);
  PlanarPose pose;
  for (int k = 0; k < 30; ++k)
    move(pose, cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 0.1 * k).velocity, 0.1);
  const double v0 = cc.step(ControlIntent::FollowPath, path, f, pose, 0.0, 3.0).velocity.v_x_mps;
  ASSERT_GT(v0, 0.4);
  std::vector<Vec3> left;  // from the robot's position, a quarter circle of radius 1 m to the left
  for (int i = 0; i <= 30; ++i) {
    const double a = 0.05 * i;
    left.push_back(pose.position + Vec3(std::sin(a), 1.0 - std::cos(a), 0.0));
  }
  pose.yaw_rad = -0.2;  // heading right of the path
  const auto& o = cc.step(ControlIntent::LookDown, left, f, pose, 0.0, 3.1);
  ASSERT_TRUE(o.pitch_command_rad.has_value());
  EXPECT_NEAR(o.velocity.v_x_mps, v0 - c.tracker.a_max_mps2 * c.tracker.period_s, 1e-9);
  EXPECT_GT(o.velocity.omega_z_radps, 0.0) << "steers back toward the path";
  const double v1 = o.velocity.v_x_mps;  // o is the controller's output, rewritten by the next step
  const auto& h = cc.step(ControlIntent::Hold, left, f, pose, 0.0, 3.2);
  EXPECT_NEAR(h.velocity.v_x_mps, v1 - c.tracker.a_max_mps2 * c.tracker.period_s, 1e-9);
  EXPECT_GT(h.velocity.omega_z_radps, 0.0);
  // At rest, Hold does not turn.
  ContinuousController rest(c, 0.05);
  EXPECT_EQ(rest.step(ControlIntent::Hold, left, f, pose, 0.0, 0.0).velocity.omega_z_radps, 0.0);
}

}  // namespace
}  // namespace travexplorer
