#pragma once
/// The episode runner of travexplorer-sim: resolves the inputs, runs the
/// selected episodes on --jobs worker threads, writes the result directory
/// (results.jsonl in episode order, timings.jsonl, journal.jsonl, run.json,
/// config.yaml, summary.json, summary.md), resumes, merges and compares.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "episode.hpp"
#include "summary.hpp"

namespace travexplorer::simapp {

/// Options of `travexplorer-sim run` (defaults = the bundled benchmark).
struct RunOptions {
  std::string episodes_path;  ///< empty: <data>/benchmark/default/episodes.json.gz
  std::string scenes_dir;     ///< empty: <episodes dir>/scenes if it exists, else the episodes dir
  std::string config_path;    ///< empty: the built-in defaults (ExplorerConfig{})
  std::string method = "travexplorer";
  std::vector<std::string> ablations;    ///< names of explorer_ablations()
  std::string perception = "paper";      ///< perfect | paper | harsh
  int jobs = 0;                          ///< 0: hardware threads
  int shard_index = 0, shard_count = 1;  ///< --shard K/N: episodes with index % N == K
  int max_steps = 500;                   ///< discrete: actions; continuous: control periods
  /// --max-steps given explicitly. In the continuous mode the default step cap
  /// is lifted to the time budget (max_time_s / 0.1 s periods).
  bool max_steps_given = false;
  std::string control = "discrete";  ///< --control discrete | continuous (sets ExplorerConfig.control.mode)
  double max_time_s = 300.0;         ///< --max-time-s: continuous T_timeout of SPT
  uint64_t seed = 1;
  std::string out_dir;  ///< empty: results/<method>-<perception>[-2, -3, ...]
  bool resume = false;
  bool force = false;  ///< start over in a directory that has results
  PictureMode pictures = PictureMode::None;
  bool video = false;
  int64_t limit = -1;  ///< < 0: every selected episode
  /// Keep the config's wall-time budgets (ATSP time limit). Off by default:
  /// the runner lifts them so results depend on the seed only.
  bool realtime = false;
  bool quiet = false;  ///< no progress output (tests)
};

/// What a run did.
struct RunReport {
  std::filesystem::path out_dir;
  size_t episodes_selected = 0;
  size_t episodes_run = 0;     ///< computed in this invocation
  size_t episodes_reused = 0;  ///< finished earlier (results.jsonl or journal)
  bool interrupted = false;    ///< stopped by SIGINT
  nlohmann::ordered_json summary;
};

/// Parses "K/N" (0 <= K < N). Throws InputError naming --shard.
void parse_shard(const std::string& text, int& index, int& count);

/// Runs the benchmark. Progress goes to stdout (a bar on a TTY, lines
/// otherwise), the summary table at the end. Throws InputError / ConfigError
/// for bad input (before anything is written), std::exception for runtime
/// failures (finished episodes stay in results.jsonl).
[[nodiscard]] RunReport run_benchmark(const RunOptions& options);

/// Merges result directories (shards of one run) into `out_dir`: results.jsonl
/// (episode order), timings.jsonl, run.json, summary.json / .md. Throws
/// InputError when the runs differ in anything but the shard, disagree on an
/// episode, or do not cover every shard K of 0..N-1 of one N exactly once (a
/// run without --shard is 0/1); the message names the missing shards.
nlohmann::ordered_json merge_results(const std::vector<std::filesystem::path>& dirs,
                                     const std::filesystem::path& out_dir);

/// The markdown comparison table of result directories (their summary.json).
[[nodiscard]] std::string compare_results(const std::vector<std::filesystem::path>& dirs);

/// `compare --paired A B`: reads both directories' results.jsonl (and
/// run.json when there) and computes sim::paired_comparison over their
/// episodes. Throws InputError naming the files and the episode when the
/// runs do not hold the same episodes with the same definitions, or naming
/// both run.json files when they used different episode files. The
/// other-floors-only split is there when a run's episode file is still
/// present with the bytes the run used.
[[nodiscard]] PairedRuns paired_results(const std::filesystem::path& dir_a, const std::filesystem::path& dir_b);

/// Options of `travexplorer-sim generate`.
struct GenerateOptions {
  std::string out_dir;  ///< writes <out>/episodes.json.gz and <out>/scenes/
  int buildings = 20;
  uint64_t first_building_seed = 1;  ///< building seeds first, first + 1, ...
  int episodes_per_building = 10;
  double cross_floor_fraction = 0.5;
  int floors = 0;               ///< 0: drawn per building (1-3)
  double min_geodesic_m = 1.0;  ///< episodes' geodesic range
  double max_geodesic_m = 40.0;
  uint64_t seed = 1;  ///< episode sampling seed
  std::string prefix = "gen-";
  bool force = false;
};

/// Generates a benchmark set; returns the number of episodes written.
size_t generate_set(const GenerateOptions& options);

}  // namespace travexplorer::simapp
