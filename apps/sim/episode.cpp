#include "episode.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "travexplorer/semantics/simulated_perception.hpp"
#include "travexplorer/sim/episode_rig.hpp"
#include "common.hpp"
#include "pictures.hpp"

namespace fs = std::filesystem;

namespace travexplorer::simapp {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

const char* failure_name(sim::FailureCategory f) {
  return f == sim::FailureCategory::kNone ? "none" : sim::to_string(f);
}

/// DistanceToGoal at `p`; when p is just off the graph (the agent overhangs an
/// edge) the nearest node within 1 m plus the snapping offset. nullopt when none.
std::optional<double> distance_to_goal(const sim::GoalDistanceField& field, const Vec3& p) {
  const double d = field.distance(p);
  if (std::isfinite(d)) return d;
  if (const auto n = field.graph().nearest_node(p, 1.0)) {
    const double dn = field.node_distance(*n);
    if (std::isfinite(dn)) return dn + (field.graph().position(*n) - p).norm();
  }
  return std::nullopt;
}

SimulatedSegmenterConfig segmenter_config(PerceptionPreset preset, uint64_t seed) {
  switch (preset) {
    case PerceptionPreset::Perfect: return SimulatedSegmenterConfig::perfect(seed);
    case PerceptionPreset::Paper: return SimulatedSegmenterConfig::paper(seed);
    case PerceptionPreset::Harsh: return SimulatedSegmenterConfig::harsh(seed);
  }
  return SimulatedSegmenterConfig::paper(seed);
}

SimulatedScorerConfig scorer_config(PerceptionPreset preset, uint64_t seed) {
  SimulatedScorerConfig c;
  c.seed = seed;
  if (preset == PerceptionPreset::Perfect) c.noise_sigma = 0.0;
  if (preset == PerceptionPreset::Harsh) c.noise_sigma *= 2.0;
  return c;
}

int floor_of(double z_m, double floor_to_floor_m) { return int(std::lround(z_m / floor_to_floor_m)); }

/// The results.jsonl line of a finished episode.
EpisodeRecord make_record(const EpisodeSettings& settings, const EpisodeTask& task, const sim::EpisodeRun& run,
                          const sim::EpisodeMetrics& m, std::optional<double> d_end, double l_m) {
  const sim::ObjectNavEpisode& ep = *task.episode;
  EpisodeRecord r;
  r.index = task.index;
  r.episode_id = ep.episode_id;
  r.scene_id = ep.scene_id;
  r.object_category = ep.object_category;
  r.method = settings.method_label;
  r.perception = to_string(settings.perception);
  r.seed = settings.seed;
  r.success = m.success;
  r.spl = m.spl;
  r.soft_spl = std::isfinite(m.soft_spl) ? m.soft_spl : 0.0;
  r.distance_to_goal_m = d_end;
  r.geodesic_distance_m = l_m;
  r.path_length_m = m.path_length_m;
  r.steps = m.steps;
  if (settings.explorer.control.mode == ExplorerControlMode::Continuous)
    r.time_s = run.steps * settings.agent.control_period_s;  // t of SPT: until the stop decision or the timeout
  r.failure = failure_name(m.failure);
  r.stop_reason = to_string(run.stop_reason);
  r.cross_floor = ep.cross_floor();
  r.direction = ep.goal_floor > ep.start_floor ? "up" : ep.goal_floor < ep.start_floor ? "down" : "none";
  r.start_floor = ep.start_floor;
  r.goal_floor = ep.goal_floor;
  r.end_floor = floor_of(run.end_position_world.z(), settings.floor_to_floor_m);
  return r;
}

}  // namespace

const char* to_string(PictureMode mode) {
  switch (mode) {
    case PictureMode::None: return "none";
    case PictureMode::Failures: return "failures";
    case PictureMode::All: return "all";
  }
  return "none";
}

const char* to_string(PerceptionPreset preset) {
  switch (preset) {
    case PerceptionPreset::Perfect: return "perfect";
    case PerceptionPreset::Paper: return "paper";
    case PerceptionPreset::Harsh: return "harsh";
  }
  return "paper";
}

uint64_t episode_seed(uint64_t run_seed, const std::string& episode_id) {
  return mix_seed(run_seed, fnv1a64(episode_id));
}

EpisodeOutcome run_episode(const EpisodeSettings& settings, const sim::LoadedScene& scene, const EpisodeTask& task,
                           const std::atomic<bool>* cancel) {
  const auto t_episode = Clock::now();
  const sim::ObjectNavEpisode& ep = *task.episode;
  const uint64_t seed = episode_seed(settings.seed, ep.episode_id);

  // Perception backends on this scene's instances, seeded per episode.
  const std::vector<SimInstance> instances = sim::sim_instances(scene.scene);
  const SimulatedSegmenter segmenter(segmenter_config(settings.perception, mix_seed(seed, 1)), instances);
  const SimulatedImageTextScorer scorer(scorer_config(settings.perception, mix_seed(seed, 2)), instances);

  sim::AgentConfig agent_config = settings.agent;
  agent_config.noise_seed = mix_seed(seed, 3);
  sim::RgbdCameraConfig camera_config = settings.camera;
  camera_config.num_threads = 1;
  camera_config.colour = settings.video;  // the simulated perception reads depth and instance ids only
  sim::EpisodeRig rig(*scene.tracer, agent_config, camera_config);
  try {
    rig.reset(ep.start_position, ep.start_yaw_rad);
  } catch (const InputError& e) {
    throw InputError("episode " + ep.episode_id + " (" + ep.scene_id + "): start_position: " + e.what());
  }
  const sim::Agent& agent = rig.agent();

  Explorer explorer(settings.explorer, &segmenter, &scorer);
  explorer.reset(ep.object_category);

  const sim::GoalDistanceField& field = scene.goal_field(ep.object_category);
  const Vec3 start = agent.state().position;
  double l_m = distance_to_goal(field, start).value_or(ep.geodesic_distance_m);
  if (!std::isfinite(l_m)) l_m = ep.geodesic_distance_m;

  const bool want_video = settings.video;
  PictureContext picture;
  picture.goals = task.goals;
  picture.start_world = start;
  picture.floor_to_floor_m = settings.floor_to_floor_m;
  picture.title = "episode " + ep.episode_id + "  " + ep.scene_id + "  target: " + ep.object_category;
  picture.true_trajectory.push_back(start);
  std::optional<VideoRecorder> video;
  if (want_video) {
    std::error_code ec;
    fs::create_directories(settings.out_dir / "videos", ec);
    video.emplace(settings.out_dir / "videos" / (ep.episode_id + ".mp4"), 1.0 / agent_config.control_period_s);
  }

  EpisodeOutcome outcome;
  EpisodeTiming& timing = outcome.timing;
  timing.step_ms.reserve(size_t(std::min(settings.metrics.max_steps, 4096)));
  const bool continuous = settings.explorer.control.mode == ExplorerControlMode::Continuous;
  const double period_s = agent_config.control_period_s;
  int max_steps = settings.metrics.max_steps;
  // T_timeout in control periods (a tolerance so 300 s / 0.1 s is 3000, not 2999).
  if (continuous) max_steps = std::min(max_steps, int(std::floor(settings.max_time_s / period_s + 1e-6)));

  sim::EpisodeHooks hooks;
  if (cancel) hooks.before_step = [cancel](int) { return !cancel->load(std::memory_order_relaxed); };
  hooks.after_step = [&](const sim::EpisodeStep& s) {
    const ExplorerTimings& t = explorer.timings();
    timing.render_ms += s.render_ms;
    timing.step_ms.push_back(t.total_ms);
    timing.explorer_ms += t.total_ms;
    timing.perception_ms += t.perception_ms;
    for (size_t m = 0; m < kNumExplorerModules; ++m) timing.module_ms[m] += t.*kExplorerModuleTimings[m].second;
    if (video) {
      const ExplorerOutput& out = *s.output;
      const cv::Mat panel = render_floor_panel(explorer, picture, s.before.position.z());
      const std::string status =
          "step " + std::to_string(s.index) + "  " + to_string(out.action) + "  " + to_string(out.phase);
      const sim::RgbdFrame& frame = rig.frame();
      video->add(compose_video_frame(frame.rgb.data(), frame.width, frame.height, panel, status));
    }
    picture.true_trajectory.push_back(agent.state().position);
  };
  const sim::EpisodeRun run = sim::run_episode(rig, explorer, max_steps, hooks);
  if (run.cancelled) {
    outcome.cancelled = true;
    return outcome;
  }

  const Vec3 end_position = run.end_position_world;
  const std::optional<double> d_end = distance_to_goal(field, end_position);
  // Off the graph at the end counts as far away for the metrics (never a success).
  const double d_metric = d_end.value_or(std::numeric_limits<double>::infinity());
  const sim::EpisodeMetrics m =
      sim::evaluate_episode(run.end, d_metric, l_m, run.path_length_m, run.steps, settings.metrics);

  outcome.record = make_record(settings, task, run, m, d_end, l_m);
  const EpisodeRecord& r = outcome.record;

  if (video) video->close();
  const bool want_picture =
      settings.pictures == PictureMode::All || (settings.pictures == PictureMode::Failures && !r.success);
  if (want_picture) {
    picture.end_world = end_position;
    char buf[200];
    std::snprintf(buf, sizeof buf, "%s  %s  %s  %s  steps %d  SPL %.3f  DTG %s m  path %.2f m  l %.2f m",
                  r.method.c_str(), r.perception.c_str(), r.success ? "SUCCESS" : "FAILURE", r.failure.c_str(), r.steps,
                  r.spl, d_end ? std::to_string(round_to(*d_end, 2)).substr(0, 5).c_str() : "inf", r.path_length_m,
                  l_m);
    picture.subtitle = buf;
    std::error_code ec;
    fs::create_directories(settings.out_dir / "pictures", ec);
    write_png(settings.out_dir / "pictures" / (ep.episode_id + ".png"), render_episode_picture(explorer, picture));
  }

  timing.index = task.index;
  timing.episode_id = ep.episode_id;
  timing.steps = r.steps;
  std::vector<double> sorted = timing.step_ms;
  timing.step_p50_ms = percentile(sorted, 0.50);
  timing.step_p95_ms = percentile(sorted, 0.95);
  timing.wall_s = ms_since(t_episode) / 1000.0;
  return outcome;
}

}  // namespace travexplorer::simapp
