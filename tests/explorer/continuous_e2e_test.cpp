// End to end in the continuous mode (Sec. V-D): the explorer drives the
// simulator's agent with 10 Hz velocity commands (B-spline optimiser and
// tracker, path fallback) and pan-tilt pitch commands, in the generated
// two-floor building of explorer_e2e_test, within T_timeout = 300 s. The
// cross-floor episode must climb the stairs and reach the target.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "sim_loop.hpp"

namespace travexplorer::testing {
namespace {

constexpr double kTimeoutS = 300.0;

struct ContinuousResult {
  ExplorerStopReason reason = ExplorerStopReason::None;
  int periods = 0;
  double time_s = 0;
  double distance_to_goal_m = 0;
  double max_z_m = -1e9, min_z_m = 1e9;
  int commands = 0;          ///< steps whose output carried a velocity
  double max_speed_mps = 0;  ///< |v| commanded
  double max_yaw_rate_radps = 0;
  int pitch_commands = 0;
  int blocked = 0;  ///< periods whose translation the agent refused
  sim::EpisodeMetrics metrics;
};

ContinuousResult run_continuous(const sim::Scene& scene, const sim::RayTracer& tracer,
                                const sim::GoalDistanceField& field, const sim::ObjectNavEpisode& ep) {
  const bool trace = std::getenv("TRAVEXPLORER_TRACE") != nullptr;
  EpisodeSetup setup(scene, tracer, ep, SimulatedSegmenterConfig::perfect(1));
  const sim::Agent& agent = setup.robot.agent();
  ExplorerConfig config;
  config.control.mode = ExplorerControlMode::Continuous;
  config.control.continuous.tracker.holonomic = false;  // the agent has no lateral motion
  // Iteration-bounded solvers, as travexplorer-sim runs them without --realtime:
  // the run then does not depend on the machine's load.
  config.behaviour.deterministic = true;
  // The paper's traversability rules (Sec. III-A, Eq. 1) and pursuits by
  // frontier id. With the defaults (support_rays, the union of m = s,
  // pursuits by place) this cross-floor episode measured "no frontier" after
  // 141 s on the start floor; with the paper's rules but pursuits by place it
  // timed out after 300 s, 1.76 m up the stair (docs/explorer.md).
  config.traversability.support_rays = false;
  config.traversability.semantic_keeps_geometric = false;
  config.behaviour.policy.frontier_pursuit_by_place = false;
  Explorer explorer(config, &setup.segmenter, &setup.scorer);
  explorer.reset(ep.object_category);
  const double period = agent.config().control_period_s;
  const int max_periods = int(kTimeoutS / period);
  const double l = ep.geodesic_distance_m > 0 ? ep.geodesic_distance_m : field.distance(ep.start_position);
  ContinuousResult r;
  sim::EpisodeHooks hooks;
  hooks.after_step = [&](const sim::EpisodeStep& s) {
    const ExplorerOutput& out = *s.output;
    const Vec3 p = s.before.position;
    r.max_z_m = std::max(r.max_z_m, p.z());
    r.min_z_m = std::min(r.min_z_m, p.z());
    if (trace && s.index % 10 == 0)
      std::printf("%4d t=%.1f %-12s %-11s pos=(%.2f %.2f %.2f) yaw=%.2f dtg=%.2f v=(%.2f %.2f) path=%zu\n", s.index,
                  s.observation->time_s, to_string(out.action), to_string(out.phase), p.x(), p.y(), p.z(),
                  s.before.yaw_rad, field.distance(p), out.velocity ? out.velocity->v_x_mps : 0.0,
                  out.velocity ? out.velocity->omega_z_radps : 0.0, explorer.path_world().size());
    if (out.action == ExplorerAction::Stop) return;
    EXPECT_TRUE(out.velocity.has_value()) << "continuous mode fills the velocity, period " << s.index;
    if (!out.velocity) return;
    ++r.commands;
    r.max_speed_mps = std::max(r.max_speed_mps, std::hypot(out.velocity->v_x_mps, out.velocity->v_y_mps));
    r.max_yaw_rate_radps = std::max(r.max_yaw_rate_radps, std::abs(out.velocity->omega_z_radps));
    if (out.pitch_command_rad) ++r.pitch_commands;
    if (s.moved.blocked) ++r.blocked;
    if (trace && s.moved.blocked) {
      const double heading = s.before.yaw_rad + 0.5 * out.velocity->omega_z_radps * period;
      const Vec3 d = out.velocity->v_x_mps * period * Vec3(std::cos(heading), std::sin(heading), 0);
      std::printf("  blocked %d at (%.3f %.3f %.3f) heading %.2f v %.2f: %s\n", r.blocked, s.before.position.x(),
                  s.before.position.y(), s.before.position.z(), heading, out.velocity->v_x_mps,
                  refusal_reason(agent, s.before.position, d).c_str());
    }
  };
  const sim::EpisodeRun run = sim::run_episode(setup.robot, explorer, max_periods, hooks);
  r.reason = run.stop_reason;
  r.periods = run.steps;
  r.time_s = r.periods * period;
  r.distance_to_goal_m = field.distance(run.end_position_world);
  r.metrics = sim::evaluate_episode(run.end, r.distance_to_goal_m, l, run.path_length_m, r.periods);
  return r;
}

class ContinuousEndToEnd : public TwoFloorBuildingTest {
 protected:
  static ContinuousResult run(const sim::ObjectNavEpisode& ep) {
    if (std::getenv("TRAVEXPLORER_TRACE") != nullptr) {
      for (const sim::StairInfo& st : building_->stairs) {
        std::printf(
            "stair kind %d open %d risers %d x %.3f m, tread %.2f m, width %.2f m, footprint (%.2f %.2f)-(%.2f %.2f); "
            "path",
            int(st.kind), int(st.open), st.num_risers, st.riser_m, st.tread_m, st.width_m, st.footprint.min().x(),
            st.footprint.min().y(), st.footprint.max().x(), st.footprint.max().y());
        for (const Vec3& q : st.path) std::printf(" (%.2f %.2f %.2f)", q.x(), q.y(), q.z());
        std::printf("\n");
      }
      std::printf("episode %s start (%.2f %.2f %.2f) yaw %.2f\n", ep.episode_id.c_str(), ep.start_position.x(),
                  ep.start_position.y(), ep.start_position.z(), ep.start_yaw_rad);
    }
    return run_continuous(building_->scene, *tracer_, goal_field(ep), ep);
  }
};

// Episode 1 starts on the upper floor next to an open U stair (no side
// walls, a 0.16 m well between the flights) and ends on the ground floor. It
// used to stall on the stair (2026-12-14/15): the pursuit's chord to a carrot
// 0.3 m ahead cut the hairpin round the well and the edge of the slab
// opening, and braking for a look or turn intent coasted straight, so the
// agent refused the moves (no support ahead, or the body against the other
// flight). The controller now keeps the chord on M_trav, stops a move that
// would step off it and brakes along the path (continuous_control.hpp).
// Run with TRAVEXPLORER_TRACE=1 for a trace with the reason of each refusal.
TEST_F(ContinuousEndToEnd, ClimbsTheStairsAndReachesTheTargetOnTheOtherFloor) {
  const sim::ObjectNavEpisode* ep = find_episode(true);
  ASSERT_NE(ep, nullptr);
  const ContinuousResult r = run(*ep);
  EXPECT_EQ(r.reason, ExplorerStopReason::TargetReached)
      << "stop reason " << to_string(r.reason) << " after " << r.time_s << " s";
  EXPECT_TRUE(r.metrics.success) << "distance to goal " << r.distance_to_goal_m << " m";
  EXPECT_LT(r.time_s, kTimeoutS);
  EXPECT_GT(r.max_z_m - r.min_z_m, 2.0) << "changed floors";
  // The commands respect the Go2 limits.
  EXPECT_GT(r.commands, 100);
  EXPECT_LE(r.max_speed_mps, 1.0 + 1e-9);
  EXPECT_LE(r.max_yaw_rate_radps, 1.0 + 1e-9);
  EXPECT_GE(r.pitch_commands, 2) << "the look-around tilts the head down and up";
  const double spt = r.metrics.success ? 1.0 - r.time_s / kTimeoutS : 0.0;
  EXPECT_GT(spt, 0.0);
  std::printf("continuous cross-floor episode %s: %.1f s, SPT %.3f, SPL %.3f\n", ep->episode_id.c_str(), r.time_s, spt,
              r.metrics.spl);
}

}  // namespace
}  // namespace travexplorer::testing
