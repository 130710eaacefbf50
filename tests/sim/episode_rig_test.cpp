#include "travexplorer/sim/episode_rig.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "travexplorer/sim/explorer_bridge.hpp"

namespace travexplorer::sim {
namespace {

/// A 20 x 20 m floor with its top at z = 0 and a wall 3 m ahead of the origin along +x.
Scene walled_floor() {
  Scene s;
  s.add_box(s.add_instance("floor", -1, 0), Box3(Vec3(-10, -10, -0.2), Vec3(10, 10, 0)));
  s.add_box(s.add_instance("wall", -1, 0), Box3(Vec3(3, -10, 0), Vec3(3.2, 10, 2.5)));
  return s;
}

RgbdCameraConfig small_camera() {
  RgbdCameraConfig c;
  c.width_px = 64;
  c.height_px = 48;
  c.num_threads = 1;
  return c;
}

class EpisodeRigTest : public ::testing::Test {
 protected:
  EpisodeRigTest() : scene_(walled_floor()), tracer_(scene_) {}
  Scene scene_;
  RayTracer tracer_;
};

TEST_F(EpisodeRigTest, ObservationIsTheOdometryPoseOfTheAgent) {
  EpisodeRig rig(tracer_, AgentConfig{}, small_camera());
  rig.reset(Vec3(1, 2, 0), 0.5);
  ASSERT_TRUE(rig.agent().step(Action::kMoveForward).moved);
  ASSERT_TRUE(rig.agent().step(Action::kLookDown).moved);
  const ExplorerObservation& obs = rig.observe(7);
  // Without odometry noise the odometry pose is the true pose.
  EXPECT_TRUE(obs.T_world_base.isApprox(rig.agent().T_world_base(), 1e-12));
  EXPECT_TRUE(obs.T_world_camera.isApprox(rig.agent().T_world_camera(), 1e-12));
  EXPECT_DOUBLE_EQ(obs.camera_pitch_down_rad, rig.agent().state().pitch_down_rad);
  EXPECT_EQ(obs.frame_id, 7u);
  EXPECT_DOUBLE_EQ(obs.time_s, 7 * rig.agent().config().control_period_s);
  EXPECT_EQ(obs.rgb, nullptr);
  EXPECT_EQ(obs.depth.width, 64);
  EXPECT_EQ(obs.depth.height, 48);
  EXPECT_EQ(obs.depth.data, rig.frame().depth_m.data());
  EXPECT_EQ(obs.K.width, rig.camera().intrinsics().width);
}

TEST_F(EpisodeRigTest, ObservationWithNoisyOdometryIsStartTimesOdometry) {
  AgentConfig noisy;
  noisy.odometry_noise_xy_m = 0.05;
  noisy.odometry_noise_yaw_rad = 0.05;
  EpisodeRig rig(tracer_, noisy, small_camera());
  rig.reset(Vec3(0, 0, 0), 1.0);
  const Pose T_world_start = rig.agent().T_world_base();
  EXPECT_TRUE(rig.T_world_start().isApprox(T_world_start, 1e-12));
  for (int i = 0; i < 4; ++i) rig.agent().step(i % 2 ? Action::kTurnLeft : Action::kMoveForward);
  const ExplorerObservation& obs = rig.observe(0);
  const Pose expected_base = T_world_start * rig.agent().T_start_base_odometry();
  EXPECT_TRUE(obs.T_world_base.isApprox(expected_base, 1e-12));
  EXPECT_FALSE(obs.T_world_base.isApprox(rig.agent().T_world_base(), 1e-6)) << "the noise shows";
  // The camera keeps its true mount on the odometry base.
  const Pose T_base_camera = rig.agent().T_world_base().inverse() * rig.agent().T_world_camera();
  EXPECT_TRUE(obs.T_world_camera.isApprox(expected_base * T_base_camera, 1e-12));
}

TEST_F(EpisodeRigTest, AppliesDiscreteActionsAsTheAgentDoes) {
  EpisodeRig rig(tracer_, AgentConfig{}, small_camera());
  Agent reference(tracer_);
  rig.reset(Vec3(0, 0, 0), 0.0);
  reference.reset(Vec3(0, 0, 0), 0.0);
  ExplorerOutput out;
  for (ExplorerAction a : {ExplorerAction::MoveForward, ExplorerAction::TurnLeft, ExplorerAction::MoveForward,
                           ExplorerAction::LookDown, ExplorerAction::Stop}) {
    out.action = a;
    const StepOutcome got = rig.apply(out, ExplorerControlMode::Discrete);
    const StepOutcome want = reference.step(to_sim_action(a));
    EXPECT_EQ(got.moved, want.moved);
    EXPECT_EQ(got.blocked, want.blocked);
  }
  EXPECT_TRUE(rig.agent().state().position.isApprox(reference.state().position, 1e-12));
  EXPECT_EQ(rig.agent().num_steps(), 5);
  EXPECT_TRUE(rig.agent().stop_called());
}

TEST_F(EpisodeRigTest, AppliesVelocityAndPitchInTheContinuousMode) {
  EpisodeRig rig(tracer_, AgentConfig{}, small_camera());
  rig.reset(Vec3(0, 0, 0), 0.0);
  ExplorerOutput out;
  out.action = ExplorerAction::MoveForward;
  out.velocity = VelocityCommand{0.5, 0.0, 0.0};
  out.pitch_command_rad = 0.5;
  for (int k = 0; k < 10; ++k) EXPECT_TRUE(rig.apply(out, ExplorerControlMode::Continuous).moved);
  EXPECT_NEAR(rig.agent().state().position.x(), 0.5, 1e-9);    // 1 s at 0.5 m/s
  EXPECT_NEAR(rig.agent().state().pitch_down_rad, 0.5, 1e-9);  // 60 deg/s reaches 0.5 rad within 1 s
  // No velocity: the agent stands (but time passes).
  out.velocity.reset();
  out.pitch_command_rad.reset();
  EXPECT_FALSE(rig.apply(out, ExplorerControlMode::Continuous).moved);
  EXPECT_EQ(rig.agent().num_steps(), 11);
  // A stop applies nothing.
  out.action = ExplorerAction::Stop;
  out.velocity = VelocityCommand{1.0, 0.0, 0.0};
  rig.apply(out, ExplorerControlMode::Continuous);
  EXPECT_EQ(rig.agent().num_steps(), 11);
  EXPECT_NEAR(rig.agent().state().position.x(), 0.5, 1e-9);
  // Into the wall: refused.
  out.action = ExplorerAction::MoveForward;
  for (int k = 0; k < 80; ++k) rig.apply(out, ExplorerControlMode::Continuous);
  EXPECT_LT(rig.agent().state().position.x(), 3.0 - rig.agent().config().body.radius_m + 1e-9);
  EXPECT_TRUE(rig.apply(out, ExplorerControlMode::Continuous).blocked);
}

TEST(EpisodeEnd, OfTheExplorersStopReason) {
  EXPECT_EQ(episode_end(ExplorerStopReason::TargetReached), EpisodeEnd::kStopCalled);
  EXPECT_EQ(episode_end(ExplorerStopReason::NoFrontier), EpisodeEnd::kNoFrontier);
  EXPECT_EQ(episode_end(ExplorerStopReason::Stuck), EpisodeEnd::kStuck);
  EXPECT_EQ(episode_end(ExplorerStopReason::None), EpisodeEnd::kStopCalled);
}

TEST_F(EpisodeRigTest, RunEpisodeStepsCallsTheHooksAndCancels) {
  EpisodeRig rig(tracer_, AgentConfig{}, small_camera());
  rig.reset(Vec3(0, 0, 0), 0.0);
  const ExplorerConfig config;
  Explorer explorer(config, nullptr, nullptr);
  explorer.reset("chair");
  std::vector<int> before, after;
  EpisodeHooks hooks;
  hooks.before_step = [&](int index) {
    before.push_back(index);
    return true;
  };
  hooks.after_step = [&](const EpisodeStep& s) {
    after.push_back(s.index);
    EXPECT_EQ(s.observation->frame_id, uint64_t(s.index));
    EXPECT_NE(s.output, nullptr);
    EXPECT_GE(s.render_ms, 0.0);
    EXPECT_GE(s.decide_cpu_ms, 0.0);
  };
  const EpisodeRun run = run_episode(rig, explorer, 3, hooks);
  EXPECT_FALSE(run.cancelled);
  EXPECT_EQ(run.end, EpisodeEnd::kStepLimit);  // the look-around alone takes longer than 3 steps
  EXPECT_EQ(run.stop_reason, ExplorerStopReason::None);
  EXPECT_EQ(run.steps, 3);
  EXPECT_EQ(before, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(after, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(rig.agent().num_steps(), 3);
  EXPECT_TRUE(run.end_position_world.isApprox(rig.agent().state().position, 0.0));
  EXPECT_DOUBLE_EQ(run.path_length_m, rig.agent().path_length_m());

  rig.reset(Vec3(0, 0, 0), 0.0);
  explorer.reset("chair");
  hooks.before_step = [](int index) { return index < 2; };
  const EpisodeRun cancelled = run_episode(rig, explorer, 10, hooks);
  EXPECT_TRUE(cancelled.cancelled);
  EXPECT_EQ(cancelled.steps, 2);
}

}  // namespace
}  // namespace travexplorer::sim

namespace travexplorer::sim {
namespace {

TEST(BodyMismatch, TheExplorersBodyMustBeTheSimulatedAgents) {
  const AgentConfig agent;
  const ExplorerConfig defaults;
  EXPECT_FALSE(body_mismatch(defaults.robot, agent.body).has_value());
  RobotBody other = agent.body;
  other.foothold_radius_m = 0.1;  // not simulated: the agent has no footholds
  other.trunk.top_m = 0.5;
  EXPECT_FALSE(body_mismatch(other, agent.body).has_value());
  other.camera_height_m = 1.0;
  ASSERT_TRUE(body_mismatch(other, agent.body).has_value());
  EXPECT_EQ(body_mismatch(other, agent.body)->field, "robot.camera_height_m");
  other = agent.body;
  other.max_climb_m = 0.15;
  EXPECT_EQ(body_mismatch(other, agent.body)->field, "robot.max_climb_m");
}

}  // namespace
}  // namespace travexplorer::sim
