#pragma once
// The explorer tests' episodes: the two-floor building, simulated perception
// and sim::run_episode with a per-step trace. (The full runner is apps/sim.)

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/semantics/simulated_perception.hpp"
#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/episode_rig.hpp"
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
/// perception (the scorer seeded like the segmenter) and the rig at the
/// episode's start (Habitat's agent, a one-thread camera).
struct EpisodeSetup {
  EpisodeSetup(const sim::Scene& scene, const sim::RayTracer& tracer, const sim::ObjectNavEpisode& ep,
               const SimulatedSegmenterConfig& seg_config)
      : instances(sim::sim_instances(scene)),
        segmenter(seg_config, instances),
        scorer(scorer_config(seg_config), instances),
        robot(tracer, sim::AgentConfig{}, camera_config()) {
    robot.reset(ep.start_position, ep.start_yaw_rad);
  }

  std::vector<SimInstance> instances;
  SimulatedSegmenter segmenter;
  SimulatedImageTextScorer scorer;
  sim::EpisodeRig robot;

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

/// Runs one episode; TRAVEXPLORER_TRACE=1 prints a line per step.
inline LoopResult run_episode(const sim::Scene& scene, const sim::RayTracer& tracer,
                              const sim::GoalDistanceField& field, const sim::ObjectNavEpisode& ep,
                              const ExplorerConfig& config, const SimulatedSegmenterConfig& seg_config, int max_steps) {
  const bool trace = std::getenv("TRAVEXPLORER_TRACE") != nullptr;
  EpisodeSetup setup(scene, tracer, ep, seg_config);
  const sim::Agent& agent = setup.robot.agent();
  Explorer explorer(config, &setup.segmenter, &setup.scorer);
  explorer.reset(ep.object_category);
  const double l = ep.geodesic_distance_m > 0 ? ep.geodesic_distance_m : field.distance(ep.start_position);
  LoopResult r;
  if (trace) {
    std::printf("episode %s target %s start (%.2f %.2f %.2f) floor %d -> %d geodesic %.2f\n", ep.episode_id.c_str(),
                ep.object_category.c_str(), ep.start_position.x(), ep.start_position.y(), ep.start_position.z(),
                ep.start_floor, ep.goal_floor, ep.geodesic_distance_m);
    for (const sim::Instance& i : scene.instances())
      if (normalize_label(i.category) == normalize_label(ep.object_category))
        std::printf("  instance %d at (%.2f %.2f %.2f)\n", i.id, i.bounds.center().x(), i.bounds.center().y(),
                    i.bounds.center().z());
  }
  sim::EpisodeHooks hooks;
  hooks.after_step = [&](const sim::EpisodeStep& s) {
    const ExplorerOutput& out = *s.output;
    r.step_ms.push_back(explorer.timings().total_ms);
    r.max_step_ms = std::max(r.max_step_ms, explorer.timings().total_ms);
    if (!trace) return;
    const auto& tm = explorer.timings();
    const Vec3 p = s.before.position;
    int off_storey = 0;
    double off_z = 0;
    for (const FrontierCluster& f : explorer.frontiers().clusters())
      if (std::abs(f.representative_world.z() - p.z()) > 0.6) {
        if (!f.dormant) ++off_storey, off_z = f.representative_world.z();
        std::printf("    off-storey frontier %u cells %zu dormant %d at (%.2f %.2f %.2f)\n", f.id, f.cells.size(),
                    int(f.dormant), f.representative_world.x(), f.representative_world.y(), f.representative_world.z());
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
        s.index, to_string(out.action), to_string(out.phase), int(explorer.goal_kind()),
        explorer.candidate_pool().size(), p.x(), p.y(), p.z(), field.distance(p), int(explorer.traversability().mode()),
        explorer.tour().rows_computed, explorer.tour().rows_reused, explorer.instances().clusters().size(),
        explorer.path_search().snap_point(explorer.trajectory().back().position), explorer.frontiers().num_active(),
        explorer.frontiers().num_dormant(), tm.total_ms, tm.mapping_ms, tm.traversability_ms, tm.inflation_ms,
        tm.esdf_ms, tm.frontier_ms, tm.semantics_ms, tm.graph_ms, tm.planning_ms, tm.perception_ms);
    if (s.moved.blocked) {
      const sim::AgentState& before = s.before;
      const Vec3 d = agent.config().forward_step_m * Vec3(std::cos(before.yaw_rad), std::sin(before.yaw_rad), 0);
      std::printf("  refused %s at (%.3f %.3f %.3f) yaw %.2f: %s\n", to_string(out.action), before.position.x(),
                  before.position.y(), before.position.z(), before.yaw_rad,
                  refusal_reason(agent, before.position, d).c_str());
    }
  };
  const sim::EpisodeRun run = sim::run_episode(setup.robot, explorer, max_steps, hooks);
  r.reason = run.stop_reason;
  r.stop_called = run.stop_reason == ExplorerStopReason::TargetReached;
  r.steps = run.steps;
  r.distance_to_goal_m = field.distance(run.end_position_world);
  r.metrics = sim::evaluate_episode(run.end, r.distance_to_goal_m, l, run.path_length_m, r.steps);
  return r;
}

}  // namespace travexplorer::testing
