#include "travexplorer/sim/agent.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "travexplorer/sim/building_generator.hpp"

namespace travexplorer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

/// A 20 x 20 m floor with its top at z = 0, plus the given boxes.
Scene flat_world(const std::vector<std::pair<std::string, Box3>>& boxes) {
  Scene s;
  s.add_box(s.add_instance("floor", -1, 0), Box3(Vec3(-10, -10, -0.2), Vec3(10, 10, 0)));
  for (const auto& [cat, b] : boxes) s.add_box(s.add_instance(cat, -1, 0), b);
  return s;
}

double wrap(double a) { return std::remainder(a, 2 * kPi); }

/// Turns with 30-degree actions until the heading is `target_yaw` (a multiple of 30 deg away).
void turn_to(Agent& agent, double target_yaw) {
  const int steps = int(std::lround(wrap(target_yaw - agent.state().yaw_rad) / (30 * kDeg)));
  for (int i = 0; i < std::abs(steps); ++i)
    ASSERT_TRUE(agent.step(steps > 0 ? Action::kTurnLeft : Action::kTurnRight).moved);
  ASSERT_NEAR(wrap(agent.state().yaw_rad - target_yaw), 0.0, 1e-6);
}

/// Drives the agent along an axis-aligned waypoint path with move_forward and
/// turn actions computed from the known geometry; every move must succeed.
void drive(Agent& agent, const std::vector<Vec3>& path, const std::string& what) {
  const Vec3 d0 = path[1] - path[0];
  agent.reset(path[0], std::atan2(d0.y(), d0.x()));
  for (size_t i = 1; i < path.size(); ++i) {
    const Vec3 seg = path[i] - path[i - 1];
    const double yaw = std::atan2(seg.y(), seg.x());
    turn_to(agent, yaw);
    const Vec3 dir(std::cos(yaw), std::sin(yaw), 0);
    const double remaining = (path[i] - agent.state().position).dot(dir);
    const int steps = int(std::lround(remaining / agent.config().forward_step_m));
    for (int k = 0; k < steps; ++k) {
      const double z_before = agent.state().position.z();
      const StepOutcome out = agent.step(Action::kMoveForward);
      ASSERT_TRUE(out.moved && !out.blocked) << what << ": blocked at segment " << i << " step " << k << " at ("
                                             << agent.state().position.transpose() << ")";
      ASSERT_LE(std::abs(agent.state().position.z() - z_before), 0.2 + 1e-6);
    }
  }
}

TEST(Agent, DefaultsMatchHabitatAndValidate) {
  const AgentConfig cfg;
  EXPECT_FALSE(cfg.validate().has_value());
  EXPECT_DOUBLE_EQ(cfg.forward_step_m, 0.25);
  EXPECT_DOUBLE_EQ(cfg.turn_step_deg, 30);
  EXPECT_DOUBLE_EQ(cfg.body.radius_m, 0.18);
  EXPECT_DOUBLE_EQ(cfg.body.height_m, 0.88);
  EXPECT_DOUBLE_EQ(cfg.body.camera_height_m, 0.88);
  EXPECT_DOUBLE_EQ(cfg.body.max_climb_m, 0.2);
  AgentConfig bad;
  bad.body.radius_m = -1;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "AgentConfig.body.radius_m");
}

TEST(Agent, CannotPassThroughAWallAndDoesNotSlide) {
  const Scene s = flat_world({{"wall", Box3(Vec3(2.0, -5, 0), Vec3(2.1, 5, 2.5))}});
  const RayTracer tracer(s);
  Agent agent(tracer);
  agent.reset(Vec3(0, 0, 0), 0.0);
  int blocked = 0;
  for (int i = 0; i < 20; ++i) {
    const Vec3 before = agent.state().position;
    const StepOutcome out = agent.step(Action::kMoveForward);
    if (out.blocked) {
      ++blocked;
      EXPECT_EQ(agent.state().position, before) << "a blocked move must not move at all";
    }
    ASSERT_LE(agent.state().position.x() + 0.18, 2.0 + 1e-9);
  }
  EXPECT_NEAR(agent.state().position.x(), 1.75, 1e-9);  // 7 steps, the 8th would touch the wall
  EXPECT_GE(blocked, 12);
  // A diagonal approach is blocked as well instead of sliding along the wall.
  agent.reset(Vec3(0, 0, 0), 30 * kDeg);
  for (int i = 0; i < 20; ++i) {
    const Vec3 before = agent.state().position;
    if (agent.step(Action::kMoveForward).blocked) {
      EXPECT_EQ(agent.state().position, before);
    }
  }
  EXPECT_LE(agent.state().position.x() + 0.18, 2.0 + 1e-9);
  EXPECT_NEAR(agent.state().position.y(), agent.state().position.x() * std::tan(30 * kDeg), 1e-9);
  EXPECT_EQ(agent.num_steps(), 20);
}

TEST(Agent, ClimbsAStepOfMaxClimbButNotAThirtyCentimetreStep) {
  for (double h : {0.1, 0.15, 0.19}) {
    const Scene s = flat_world({{"step", Box3(Vec3(1.0, -2, 0), Vec3(3, 2, h))}});
    const RayTracer tracer(s);
    Agent agent(tracer);
    agent.reset(Vec3(0, 0, 0), 0.0);
    for (int i = 0; i < 8; ++i) agent.step(Action::kMoveForward);
    EXPECT_NEAR(agent.state().position.z(), h, 1e-5) << "step " << h;
    EXPECT_NEAR(agent.state().position.x(), 2.0, 1e-9);
  }
  for (double h : {0.21, 0.25, 0.3, 0.5}) {
    const Scene s = flat_world({{"step", Box3(Vec3(1.0, -2, 0), Vec3(3, 2, h))}});
    const RayTracer tracer(s);
    Agent agent(tracer);
    agent.reset(Vec3(0, 0, 0), 0.0);
    for (int i = 0; i < 8; ++i) agent.step(Action::kMoveForward);
    EXPECT_NEAR(agent.state().position.z(), 0.0, 1e-6) << "step " << h;
    EXPECT_LT(agent.state().position.x(), 1.0) << "step " << h;
  }
}

TEST(Agent, DoesNotWalkOffADropOrUnderALowTable) {
  // A platform 0.5 m high with the agent on it: the edge is a drop.
  const Scene s = flat_world({{"platform", Box3(Vec3(-2, -2, 0), Vec3(1.0, 2, 0.5))},
                              {"table", Box3(Vec3(-1.5, 1.0, 1.2), Vec3(-0.5, 2.0, 1.25))}});
  const RayTracer tracer(s);
  Agent agent(tracer);
  agent.reset(Vec3(0, 0, 0.5), 0.0);
  EXPECT_NEAR(agent.state().position.z(), 0.5, 1e-6);
  for (int i = 0; i < 10; ++i) agent.step(Action::kMoveForward);
  EXPECT_NEAR(agent.state().position.z(), 0.5, 1e-6);
  EXPECT_LE(agent.state().position.x(), 1.0);
  // The table top is 0.70 m above the platform: lower than the 0.88 m body.
  agent.reset(Vec3(-1.0, 0.0, 0.5), kPi / 2);
  for (int i = 0; i < 8; ++i) agent.step(Action::kMoveForward);
  EXPECT_LE(agent.state().position.y() + 0.18 * 0.9, 1.0 + 1e-6);
}

TEST(Agent, ResetRejectsAPoseInsideAWallOrInTheAir) {
  const Scene s = flat_world({{"wall", Box3(Vec3(2.0, -5, 0), Vec3(2.3, 5, 2.5))}});
  const RayTracer tracer(s);
  Agent agent(tracer);
  EXPECT_THROW(agent.reset(Vec3(2.1, 0, 0), 0.0), InputError);
  EXPECT_THROW(agent.reset(Vec3(0, 0, 1.5), 0.0), InputError);
  EXPECT_THROW(agent.reset(Vec3(50, 0, 0), 0.0), InputError);
  EXPECT_NO_THROW(agent.reset(Vec3(0, 0, 0.1), 0.0));
}

TEST(Agent, TurnsAndLooksInThirtyDegreeStepsWithClampedPitch) {
  const Scene s = flat_world({});
  const RayTracer tracer(s);
  Agent agent(tracer);
  agent.reset(Vec3(0, 0, 0), 0.0);
  for (int i = 0; i < 3; ++i) agent.step(Action::kTurnLeft);
  EXPECT_NEAR(agent.state().yaw_rad, kPi / 2, 1e-9);
  for (int i = 0; i < 12; ++i) agent.step(Action::kTurnRight);
  EXPECT_NEAR(agent.state().yaw_rad, kPi / 2, 1e-9);
  for (int i = 0; i < 5; ++i) agent.step(Action::kLookDown);
  EXPECT_NEAR(agent.state().pitch_down_rad, 60 * kDeg, 1e-9);
  for (int i = 0; i < 5; ++i) agent.step(Action::kLookUp);
  EXPECT_NEAR(agent.state().pitch_down_rad, -30 * kDeg, 1e-9);
  EXPECT_EQ(agent.state().position, Vec3(0, 0, 0));
  // The camera sits 0.88 m above the feet and looks along the heading, tilted up.
  const Pose T = agent.T_world_camera();
  EXPECT_NEAR(T.translation().z(), 0.88, 1e-12);
  const Vec3 optical_axis = T.linear().col(2);
  EXPECT_NEAR(optical_axis.y(), std::cos(30 * kDeg), 1e-9);
  EXPECT_NEAR(optical_axis.z(), std::sin(30 * kDeg), 1e-9);
  agent.step(Action::kStop);
  EXPECT_TRUE(agent.stop_called());
}

TEST(Agent, OdometryIsExactWithoutNoiseAndDriftsDeterministicallyWithIt) {
  const Scene s = flat_world({});
  const RayTracer tracer(s);
  const Action actions[] = {Action::kMoveForward, Action::kTurnLeft,  Action::kMoveForward,
                            Action::kMoveForward, Action::kTurnRight, Action::kMoveForward};
  Agent exact(tracer);
  exact.reset(Vec3(1, 2, 0), 0.3);
  const Pose start = exact.T_world_base();
  for (Action a : actions) exact.step(a);
  EXPECT_TRUE(exact.T_start_base_odometry().isApprox(start.inverse() * exact.T_world_base(), 1e-9));
  EXPECT_NEAR(exact.path_length_m(), 1.0, 1e-9);
  AgentConfig noisy_cfg;
  noisy_cfg.odometry_noise_xy_m = 0.02;
  noisy_cfg.odometry_noise_yaw_rad = 0.01;
  Agent a(tracer, noisy_cfg), b(tracer, noisy_cfg);
  a.reset(Vec3(1, 2, 0), 0.3);
  b.reset(Vec3(1, 2, 0), 0.3);
  for (Action act : actions) {
    a.step(act);
    b.step(act);
  }
  EXPECT_TRUE(a.T_world_base().isApprox(exact.T_world_base(), 1e-12)) << "noise must not move the body";
  EXPECT_FALSE(a.T_start_base_odometry().isApprox(exact.T_start_base_odometry(), 1e-6));
  EXPECT_TRUE(a.T_start_base_odometry().isApprox(b.T_start_base_odometry(), 1e-12));
}

TEST(Agent, ContinuousModeIntegratesVelocityAtTenHertzWithTheSameRules) {
  const Scene s = flat_world({{"wall", Box3(Vec3(2.0, -5, 0), Vec3(2.1, 5, 2.5))}});
  const RayTracer tracer(s);
  Agent agent(tracer);
  agent.reset(Vec3(0, 0, 0), 0.0);
  for (int i = 0; i < 10; ++i) agent.step_velocity(0.5, 0.0);  // 1 s at 0.5 m/s
  EXPECT_NEAR(agent.state().position.x(), 0.5, 1e-9);
  for (int i = 0; i < 50; ++i) agent.step_velocity(1.0, 0.0);
  EXPECT_LE(agent.state().position.x() + 0.18, 2.0 + 1e-9);
  EXPECT_GT(agent.state().position.x(), 1.6);
  agent.reset(Vec3(0, 0, 0), 0.0);
  for (int i = 0; i < 10; ++i) agent.step_velocity(0.0, kPi / 2);
  EXPECT_NEAR(agent.state().yaw_rad, kPi / 2, 1e-9);
  EXPECT_EQ(agent.state().position, Vec3(0, 0, 0));
}

struct StairCase {
  StairKind kind;
  bool open;
};

class AgentOnStairs : public ::testing::TestWithParam<StairCase> {
 protected:
  /// Calls drive_one(agent, stair, building, what) for each stair of the
  /// parameter's kind and openness in three generated 3-floor buildings and
  /// checks that all six (floor 0-1 and 1-2 of each) were driven.
  template <typename F>
  void for_each_stair(F&& drive_one) {
    int driven = 0;
    for (uint64_t seed : {1ull, 2ull, 3ull}) {
      BuildingConfig cfg;
      cfg.num_floors = 3;
      cfg.stair_kinds = {GetParam().kind, GetParam().kind};
      cfg.open_stair = GetParam().open ? 0 : -2;
      cfg.all_stairs_open = GetParam().open;
      const Building b = generate_building(cfg, seed);
      const RayTracer tracer(b.scene);
      for (const StairInfo& st : b.stairs) {
        if (st.open != GetParam().open) continue;
        const std::string what = std::string(to_string(st.kind)) + (st.open ? " open" : " closed") + " seed " +
                                 std::to_string(seed) + " from floor " + std::to_string(st.lower_floor);
        Agent agent(tracer);
        drive_one(agent, st, b, what);
        ++driven;
      }
    }
    EXPECT_EQ(driven, 6);  // 3 buildings x 2 stairs (floor 0-1 and 1-2)
  }
};

TEST_P(AgentOnStairs, ClimbsAndDescendsEveryGeneratedStair) {
  for_each_stair([](Agent& agent, const StairInfo& st, const Building& b, const std::string& what) {
    drive(agent, st.path, what + " up");
    EXPECT_NEAR(agent.state().position.z(), b.floor_z(st.lower_floor + 1), 1e-4) << what;
    EXPECT_EQ(b.floor_of(agent.state().position.z()), st.lower_floor + 1);
    EXPECT_LT((agent.state().position - st.path.back()).head<2>().norm(), 0.2) << what;
    const std::vector<Vec3> down(st.path.rbegin(), st.path.rend());
    drive(agent, down, what + " down");
    EXPECT_NEAR(agent.state().position.z(), b.floor_z(st.lower_floor), 1e-4) << what;
    EXPECT_LT((agent.state().position - st.path.front()).head<2>().norm(), 0.2) << what;
  });
}

/// drive() with 10 Hz velocity commands: turn in place in one period, then
/// 0.5 m/s (5 cm per period, a shorter last period); every move must succeed.
void drive_velocity(Agent& agent, const std::vector<Vec3>& path, const std::string& what) {
  const Vec3 d0 = path[1] - path[0];
  agent.reset(path[0], std::atan2(d0.y(), d0.x()));
  const double dt = agent.config().control_period_s;
  for (size_t i = 1; i < path.size(); ++i) {
    const Vec3 seg = path[i] - path[i - 1];
    const double yaw = std::atan2(seg.y(), seg.x());
    (void)agent.step_velocity(0.0, wrap(yaw - agent.state().yaw_rad) / dt);
    ASSERT_NEAR(wrap(agent.state().yaw_rad - yaw), 0.0, 1e-9);
    const Vec3 dir(std::cos(yaw), std::sin(yaw), 0);
    for (int k = 0;; ++k) {
      const double remaining = (path[i] - agent.state().position).dot(dir);
      if (remaining < 1e-6) break;
      const double z_before = agent.state().position.z();
      const StepOutcome out = agent.step_velocity(std::min(0.5, remaining / dt), 0.0);
      ASSERT_TRUE(out.moved && !out.blocked) << what << ": refused at segment " << i << " period " << k << " at ("
                                             << agent.state().position.transpose() << ")";
      ASSERT_LE(std::abs(agent.state().position.z() - z_before), 0.2 + 1e-6);
    }
  }
}

TEST_P(AgentOnStairs, ClimbsAndDescendsEveryGeneratedStairWithVelocityCommands) {
  for_each_stair([](Agent& agent, const StairInfo& st, const Building& b, const std::string& what) {
    drive_velocity(agent, st.path, what + " up");
    EXPECT_NEAR(agent.state().position.z(), b.floor_z(st.lower_floor + 1), 1e-4) << what;
    const std::vector<Vec3> down(st.path.rbegin(), st.path.rend());
    drive_velocity(agent, down, what + " down");
    EXPECT_NEAR(agent.state().position.z(), b.floor_z(st.lower_floor), 1e-4) << what;
  });
}

TEST(Agent, RefusesTheStepIntoTheWellOfAnOpenUStairButNotAlongTheFlight) {
  // The continuous e2e building's case: on the last tread of flight 1, at its
  // inner edge, a 5 cm move across the edge (into the well between the
  // flights) has no support and one toward the landing corner puts the body
  // against the underside of flight 2; along the flight the same move is fine.
  BuildingConfig cfg;
  cfg.num_floors = 2;
  const Building b = generate_building(cfg, 11);  // as tests/explorer/continuous_e2e_test.cpp
  ASSERT_EQ(b.stairs.size(), 1u);
  const StairInfo& st = b.stairs[0];
  ASSERT_EQ(st.kind, StairKind::kUShaped);
  ASSERT_TRUE(st.open);
  const RayTracer tracer(b.scene);
  Agent agent(tracer);
  // Flight 1 runs +x at y in [ys, ys + w] (path[0].y is its centre line); its
  // last tread ends at the landing, path[1].x - w / 2.
  const double y_edge = st.path[0].y() + 0.5 * st.width_m;
  const double x_landing = st.path[1].x() - 0.5 * st.width_m;
  const double z_tread = st.path[1].z() - st.riser_m;
  const Vec3 edge(x_landing - 0.5 * st.tread_m, y_edge - 0.03, z_tread);
  agent.reset(edge, 0.0);
  ASSERT_NEAR(agent.state().position.z(), z_tread, 1e-4);
  EXPECT_TRUE(agent.try_move(agent.state().position, Vec3(0.05, 0, 0)).has_value()) << "along the flight";
  EXPECT_TRUE(agent.try_move(agent.state().position, Vec3(-0.05, 0, 0)).has_value()) << "back down the flight";
  EXPECT_FALSE(agent.try_move(agent.state().position, Vec3(0, 0.05, 0)).has_value()) << "into the well";
  EXPECT_FALSE(agent.support_height(edge.x(), edge.y() + 0.05, z_tread).has_value()) << "no support in the well";
  // 0.3 m inside the edge the body clears flight 2; 3 cm inside it does not
  // once it turns toward the corner.
  const Vec3 corner_move = 0.05 * Vec3(std::cos(0.5), std::sin(0.5), 0);
  EXPECT_FALSE(agent.try_move(agent.state().position, corner_move).has_value()) << "toward the landing corner";
  agent.reset(Vec3(edge.x(), y_edge - 0.3, z_tread), 0.0);
  EXPECT_TRUE(agent.try_move(agent.state().position, corner_move).has_value()) << "the same move 0.3 m from the edge";
}

INSTANTIATE_TEST_SUITE_P(Kinds, AgentOnStairs,
                         ::testing::Values(StairCase{StairKind::kStraight, false},
                                           StairCase{StairKind::kStraight, true}, StairCase{StairKind::kLShaped, false},
                                           StairCase{StairKind::kLShaped, true}, StairCase{StairKind::kUShaped, false},
                                           StairCase{StairKind::kUShaped, true}),
                         [](const auto& info) {
                           return std::string(to_string(info.param.kind)) + (info.param.open ? "_open" : "_closed");
                         });

TEST(Agent, NeverFallsThroughAStairOpening) {
  for (StairKind kind : {StairKind::kStraight, StairKind::kLShaped, StairKind::kUShaped}) {
    for (bool open : {true, false}) {
      BuildingConfig cfg;
      cfg.num_floors = 2;
      cfg.stair_kinds = {kind};
      cfg.open_stair = open ? 0 : -2;
      const Building b = generate_building(cfg, 5);
      const StairInfo& st = b.stairs[0];
      ASSERT_EQ(st.open, open);
      const RayTracer tracer(b.scene);
      Agent agent(tracer);
      const Rect2& hole = st.slab_openings[0];
      const double z_up = b.floor_z(1);
      // Walk towards the opening's middle from the corridor side on the upper floor.
      const Vec3 start(hole.center().x(), hole.max().y() + 0.6, z_up);
      agent.reset(start, -kPi / 2);
      for (int i = 0; i < 16; ++i) {
        agent.step(Action::kMoveForward);
        ASSERT_NEAR(agent.state().position.z(), z_up, 1e-4) << to_string(kind) << (open ? " open" : " closed");
      }
      EXPECT_GE(agent.state().position.y(), hole.max().y() - 0.125) << "the centre stays on the slab";
      // Open stairs: also from the narrow strip between the south wall and the opening.
      if (open && kind == StairKind::kStraight) {
        agent.reset(Vec3(hole.center().x(), 0.5 * (0.15 + hole.min().y()), z_up), kPi / 2);
        for (int i = 0; i < 8; ++i) agent.step(Action::kMoveForward);
        EXPECT_NEAR(agent.state().position.z(), z_up, 1e-4);
        EXPECT_LE(agent.state().position.y(), hole.min().y() + 0.125);
      }
    }
  }
}

}  // namespace
}  // namespace travexplorer::sim
