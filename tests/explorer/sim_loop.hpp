#pragma once
// A minimal episode loop for the explorer tests: the simulator renders, the
// explorer acts, the agent moves. (The full runner is apps/sim.)

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/semantics/simulated_perception.hpp"
#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/explorer_bridge.hpp"
#include "travexplorer/sim/nav_graph.hpp"
#include "travexplorer/sim/objectnav.hpp"
#include "travexplorer/sim/rgbd_camera.hpp"

namespace travexplorer::testing {

struct LoopResult {
  ExplorerStopReason reason = ExplorerStopReason::None;
  bool stop_called = false;
  int steps = 0;
  double distance_to_goal_m = 0;
  double max_step_ms = 0;
  std::vector<double> step_ms;
  sim::EpisodeMetrics metrics;
};

/// The defaults, or (debugging aid) the YAML file named by
/// TRAVEXPLORER_E2E_CONFIG, loaded like `travexplorer-sim run --config`.
inline ExplorerConfig config_from_env() {
  const char* path = std::getenv("TRAVEXPLORER_E2E_CONFIG");
  return path == nullptr ? ExplorerConfig{} : load_explorer_config(path);
}

/// The generated two-floor building (seed 11) and its 12 episodes (half
/// cross-floor) that the end-to-end suites share.
class TwoFloorBuildingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::BuildingConfig cfg;
    cfg.num_floors = 2;
    building_ = new sim::Building(sim::generate_building(cfg, 11));
    tracer_ = new sim::RayTracer(building_->scene);
    agent_ = new sim::Agent(*tracer_);
    sim::NavGraphConfig gc;
    gc.resolution_m = 0.1;
    graph_ = new sim::NavGraph(*agent_, gc);
    sim::EpisodeGeneratorConfig ec;
    ec.num_episodes = 12;
    ec.cross_floor_fraction = 0.5;
    ec.max_geodesic_m = 18.0;
    dataset_ = new sim::ObjectNavDataset(sim::generate_episodes(*building_, "gen-11.glb", *graph_, *agent_, ec, 3));
  }
  static void TearDownTestSuite() {
    delete dataset_;
    delete graph_;
    delete agent_;
    delete tracer_;
    delete building_;
  }
  /// The first episode that is (or is not) cross-floor.
  static const sim::ObjectNavEpisode* find_episode(bool cross) {
    for (const auto& ep : dataset_->episodes)
      if (ep.cross_floor() == cross) return &ep;
    return nullptr;
  }
  static sim::GoalDistanceField goal_field(const sim::ObjectNavEpisode& ep) {
    return sim::GoalDistanceField(*graph_,
                                  dataset_->goals_by_category.at(sim::goals_key(ep.scene_id, ep.object_category)));
  }

  static inline sim::Building* building_ = nullptr;
  static inline sim::RayTracer* tracer_ = nullptr;
  static inline sim::Agent* agent_ = nullptr;
  static inline sim::NavGraph* graph_ = nullptr;
  static inline sim::ObjectNavDataset* dataset_ = nullptr;
};

/// What one episode of a test loop needs beside the explorer: simulated
/// perception, the agent at the episode's start and its camera.
struct EpisodeRig {
  EpisodeRig(const sim::Scene& scene, const sim::RayTracer& tracer, const sim::ObjectNavEpisode& ep,
             const SimulatedSegmenterConfig& seg_config)
      : instances(sim::sim_instances(scene)),
        segmenter(seg_config, instances),
        scorer(scorer_config(seg_config), instances),
        agent(tracer),
        camera(tracer, camera_config()) {
    agent.reset(ep.start_position, ep.start_yaw_rad);
    T_world_start = agent.T_world_base();
  }
  /// Renders the agent's view into an observation (odometry pose, as the runner gives it).
  ExplorerObservation observe(uint64_t frame_id) {
    camera.render(agent.T_world_camera(), frame);
    ExplorerObservation obs;
    obs.depth = frame.depth_view();
    obs.instance_ids = frame.instance_view();
    obs.K = camera.intrinsics();
    obs.T_world_base = T_world_start * agent.T_start_base_odometry();
    obs.T_world_camera = obs.T_world_base * (agent.T_world_base().inverse() * agent.T_world_camera());
    obs.camera_pitch_down_rad = agent.state().pitch_down_rad;
    obs.frame_id = frame_id;
    return obs;
  }

  std::vector<SimInstance> instances;
  SimulatedSegmenter segmenter;
  SimulatedImageTextScorer scorer;
  sim::Agent agent;
  sim::RgbdCamera camera;
  sim::RgbdFrame frame;
  Pose T_world_start;

 private:
  static SimulatedScorerConfig scorer_config(const SimulatedSegmenterConfig& seg_config) {
    SimulatedScorerConfig sc;
    sc.seed = seg_config.seed;
    return sc;
  }
  static sim::RgbdCameraConfig camera_config() {
    sim::RgbdCameraConfig cc;
    cc.num_threads = 1;
    return cc;
  }
};

/// Which of the agent's rules refused a translation by d from `from`
/// (Agent::try_move: support at the midpoint, support at the end, climb,
/// body, sweep), with the support heights found. For traces.
inline std::string refusal_reason(const sim::Agent& agent, const Vec3& from, const Vec3& d) {
  const Vec3 mid = from + 0.5 * d, to = from + d;
  const auto z_mid = agent.support_height(mid.x(), mid.y(), from.z());
  const auto z_to = z_mid ? agent.support_height(to.x(), to.y(), *z_mid) : std::nullopt;
  const char* why = !z_mid                                             ? "no support at the midpoint"
                    : !z_to                                            ? "no support at the end"
                    : std::abs(*z_to - from.z()) > 0.2                 ? "climb"
                    : agent.body_collides(Vec3(to.x(), to.y(), *z_to)) ? "body collides"
                                                                       : "sweep";
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s (support mid %.3f end %.3f)", why, z_mid ? *z_mid : -99.0, z_to ? *z_to : -99.0);
  return buf;
}

/// How the explorer's stop ends the episode.
inline sim::EpisodeEnd episode_end(ExplorerStopReason reason) {
  return reason == ExplorerStopReason::TargetReached ? sim::EpisodeEnd::kStopCalled
         : reason == ExplorerStopReason::NoFrontier  ? sim::EpisodeEnd::kNoFrontier
                                                     : sim::EpisodeEnd::kStuck;
}

/// Runs one episode; TRAVEXPLORER_TRACE=1 prints a line per step.
inline LoopResult run_episode(const sim::Scene& scene, const sim::RayTracer& tracer,
                              const sim::GoalDistanceField& field, const sim::ObjectNavEpisode& ep,
                              const ExplorerConfig& config, const SimulatedSegmenterConfig& seg_config, int max_steps) {
  const bool trace = std::getenv("TRAVEXPLORER_TRACE") != nullptr;
  EpisodeRig rig(scene, tracer, ep, seg_config);
  sim::Agent& agent = rig.agent;
  Explorer explorer(config, &rig.segmenter, &rig.scorer);
  explorer.reset(ep.object_category);
  const double l = ep.geodesic_distance_m > 0 ? ep.geodesic_distance_m : field.distance(ep.start_position);
  LoopResult r;
  sim::EpisodeEnd end = sim::EpisodeEnd::kStepLimit;
  if (trace) {
    std::printf("episode %s target %s start (%.2f %.2f %.2f) floor %d -> %d geodesic %.2f\n", ep.episode_id.c_str(),
                ep.object_category.c_str(), ep.start_position.x(), ep.start_position.y(), ep.start_position.z(),
                ep.start_floor, ep.goal_floor, ep.geodesic_distance_m);
    for (const sim::Instance& i : scene.instances())
      if (normalize_label(i.category) == normalize_label(ep.object_category))
        std::printf("  instance %d at (%.2f %.2f %.2f)\n", i.id, i.bounds.center().x(), i.bounds.center().y(),
                    i.bounds.center().z());
  }
  for (int step = 0; step < max_steps; ++step) {
    const ExplorerOutput& out = explorer.step(rig.observe(uint64_t(step)));
    r.step_ms.push_back(explorer.timings().total_ms);
    r.max_step_ms = std::max(r.max_step_ms, explorer.timings().total_ms);
    if (trace) {
      const auto& tm = explorer.timings();
      const Vec3 p = agent.state().position;
      int off_storey = 0;
      double off_z = 0;
      for (const FrontierCluster& f : explorer.frontiers().clusters())
        if (std::abs(f.representative_world.z() - p.z()) > 0.6) {
          if (!f.dormant) ++off_storey, off_z = f.representative_world.z();
          std::printf("    off-storey frontier %u cells %zu dormant %d at (%.2f %.2f %.2f)\n", f.id, f.cells.size(),
                      int(f.dormant), f.representative_world.x(), f.representative_world.y(),
                      f.representative_world.z());
        }
      for (const Candidate& cd : explorer.candidate_pool())
        if (cd.kind == CandidateKind::StairLandmark)
          std::printf("    stair candidate %u goal (%d %d %d)\n", cd.source, cd.goal.x, cd.goal.y, cd.goal.z);
      const Vec3 gw = explorer.goal_world().value_or(Vec3::Zero());
      std::printf("    goal_at=(%.2f %.2f %.2f) off_storey_frontiers=%d (z %.2f)\n", gw.x(), gw.y(), gw.z(), off_storey,
                  off_z);
      std::printf(
          "%3d %-12s %-11s goal=%d pool=%zu pos=(%.2f %.2f %.2f) dtg=%.2f mode=%d rows=%zu/%zu "
          "inst=%zu rn=%d front=%zu/%zu ms tot=%.1f map=%.1f tr=%.1f inf=%.1f esdf=%.1f fr=%.1f sem=%.1f graph=%.1f "
          "plan=%.1f perc=%.1f\n",
          step, to_string(out.action), to_string(out.phase), int(explorer.goal_kind()),
          explorer.candidate_pool().size(), p.x(), p.y(), p.z(), field.distance(p),
          int(explorer.traversability().mode()), explorer.tour().rows_computed, explorer.tour().rows_reused,
          explorer.instances().clusters().size(),
          explorer.path_search().snap_point(explorer.trajectory().back().position), explorer.frontiers().num_active(),
          explorer.frontiers().num_dormant(), tm.total_ms, tm.mapping_ms, tm.traversability_ms, tm.inflation_ms,
          tm.esdf_ms, tm.frontier_ms, tm.semantics_ms, tm.graph_ms, tm.planning_ms, tm.perception_ms);
    }
    if (out.action == ExplorerAction::Stop) {
      r.reason = out.stop_reason;
      r.stop_called = out.stop_reason == ExplorerStopReason::TargetReached;
      end = episode_end(out.stop_reason);
      agent.step(sim::Action::kStop);
      break;
    }
    const sim::AgentState before = agent.state();
    const sim::StepOutcome moved = agent.step(sim::to_sim_action(out.action));
    if (trace && moved.blocked) {
      const Vec3 d = agent.config().forward_step_m * Vec3(std::cos(before.yaw_rad), std::sin(before.yaw_rad), 0);
      std::printf("  refused %s at (%.3f %.3f %.3f) yaw %.2f: %s\n", to_string(out.action), before.position.x(),
                  before.position.y(), before.position.z(), before.yaw_rad,
                  refusal_reason(agent, before.position, d).c_str());
    }
  }
  r.steps = agent.num_steps();
  r.distance_to_goal_m = field.distance(agent.state().position);
  r.metrics = sim::evaluate_episode(end, r.distance_to_goal_m, l, agent.path_length_m(), r.steps);
  return r;
}

}  // namespace travexplorer::testing
