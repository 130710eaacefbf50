#pragma once
/// One ObjectNav episode in closed loop: the simulator renders, the Explorer
/// decides, the Agent moves; metrics as Habitat computes them.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/semantics/simulated_perception.hpp"
#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/explorer_bridge.hpp"
#include "travexplorer/sim/objectnav.hpp"
#include "travexplorer/sim/rgbd_camera.hpp"
#include "results.hpp"

namespace travexplorer::simapp {

/// Which episodes get a picture.
enum class PictureMode { None, Failures, All };
[[nodiscard]] const char* to_string(PictureMode mode);

/// Perception presets of the simulated backends.
enum class PerceptionPreset { Perfect, Paper, Harsh };
[[nodiscard]] const char* to_string(PerceptionPreset preset);

/// Settings shared by every episode of a run (read-only in the workers).
struct EpisodeSettings {
  ExplorerConfig explorer;   ///< method and ablations applied
  std::string method_label;  ///< e.g. "travexplorer+no-value-map"
  PerceptionPreset perception = PerceptionPreset::Paper;
  uint64_t seed = 1;           ///< run seed; per-episode seeds are derived from it and the episode id
  sim::MetricsConfig metrics;  ///< max_steps (continuous: control periods) and success distance
  /// Continuous control (explorer.control.mode == Continuous): each step is
  /// one control period of Agent::step_velocity, the episode ends at
  /// max_time_s (T_timeout) or metrics.max_steps periods, whichever is first.
  double max_time_s = 300.0;
  sim::AgentConfig agent;         ///< Habitat defaults
  sim::RgbdCameraConfig camera;   ///< num_threads is forced to 1 (jobs give the parallelism)
  double floor_to_floor_m = 3.0;  ///< storey height for end_floor
  PictureMode pictures = PictureMode::None;
  bool video = false;
  std::filesystem::path out_dir;  ///< pictures/ and videos/ go below it
};

/// One episode to run.
struct EpisodeTask {
  int64_t index = -1;  ///< position in the episode file
  const sim::ObjectNavEpisode* episode = nullptr;
  const std::vector<sim::ObjectGoal>* goals = nullptr;
};

/// Result and timings of one episode.
struct EpisodeOutcome {
  EpisodeRecord record;
  EpisodeTiming timing;
  bool cancelled = false;  ///< stopped by `cancel` before its end: not a result
};

/// Seed of an episode's simulated perception and odometry noise: a hash of
/// the run seed and the episode id, so results do not depend on scheduling.
[[nodiscard]] uint64_t episode_seed(uint64_t run_seed, const std::string& episode_id);

/// Runs one episode to its end (stop, step limit) on a scene shared read-only
/// between workers. Writes the picture / video when the settings ask for it.
/// Returns early with `cancelled` set when `cancel` becomes true.
/// Throws InputError for a bad episode (start pose off the floor), other
/// exceptions for runtime failures.
[[nodiscard]] EpisodeOutcome run_episode(const EpisodeSettings& settings, const sim::LoadedScene& scene,
                                         const EpisodeTask& task, const std::atomic<bool>* cancel = nullptr);

}  // namespace travexplorer::simapp
