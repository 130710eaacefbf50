#pragma once
/// Per-episode records of travexplorer-sim and their files:
///  - results.jsonl: one EpisodeRecord per line, no timings, so the file is
///    byte-identical for a seed whatever --jobs is;
///  - timings.jsonl: one EpisodeTiming per line (wall clock, per-step latency);
///  - journal.jsonl: every finished record as it finishes (any order), so a
///    finished episode is never recomputed after a crash.

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "travexplorer/explorer/explorer.hpp"

namespace travexplorer::simapp {

/// Outcome of one episode: everything results.jsonl holds (deterministic).
struct EpisodeRecord {
  int64_t index = -1;  ///< position of the episode in the episode file
  std::string episode_id;
  std::string scene_id;
  std::string object_category;
  std::string method;      ///< method label, e.g. "travexplorer+no-penetration"
  std::string perception;  ///< perfect | paper | harsh
  uint64_t seed = 0;       ///< run seed (--seed)
  bool success = false;
  double spl = 0;
  double soft_spl = 0;
  std::optional<double> distance_to_goal_m;  ///< null when the agent ended off the navigability graph
  double geodesic_distance_m = 0;
  double path_length_m = 0;
  int steps = 0;  ///< discrete: actions; continuous: control periods
  /// Continuous control only: episode time (control periods x 0.1 s) until the
  /// stop or the timeout. Absent in discrete runs (their lines stay unchanged).
  std::optional<double> time_s;
  std::string failure = "none";      ///< none | false_positive | step_out | no_frontier | stuck
  std::string stop_reason = "none";  ///< the explorer's: none | target_reached | no_frontier | stuck
  bool cross_floor = false;
  std::string direction = "none";  ///< up | down | none
  int start_floor = 0;
  int goal_floor = 0;
  int end_floor = 0;
};

/// Wall-clock figures of one episode (timings.jsonl; not deterministic).
struct EpisodeTiming {
  int64_t index = -1;
  std::string episode_id;
  int steps = 0;
  double wall_s = 0;                        ///< whole episode including rendering and pictures
  double render_ms = 0;                     ///< sum over steps of RgbdCamera::render
  double explorer_ms = 0;                   ///< sum of ExplorerTimings::total_ms
  double perception_ms = 0;                 ///< sum of ExplorerTimings::perception_ms
  double step_p50_ms = 0, step_p95_ms = 0;  ///< of ExplorerTimings::total_ms
  std::vector<double> step_ms;              ///< ExplorerTimings::total_ms per explorer step
  /// Sums over the steps of each module's time (kExplorerModuleTimings order);
  /// absent (all zero) in timings.jsonl files written before it existed.
  std::array<double, kNumExplorerModules> module_ms{};
};

/// One JSON line (no newline) with a fixed key order.
[[nodiscard]] std::string to_json_line(const EpisodeRecord& record);
[[nodiscard]] std::string to_json_line(const EpisodeTiming& timing);
/// Parses a line; throws InputError "<source>: <field>: ..." on a malformed one.
[[nodiscard]] EpisodeRecord parse_record(const std::string& line, const std::string& source);
[[nodiscard]] EpisodeTiming parse_timing(const std::string& line, const std::string& source);

/// Records of a results.jsonl file in file order. A last line without its
/// newline (a crash while writing) is ignored, and with `truncate_partial` cut
/// off the file. A malformed complete line throws InputError "<file>:<line>: ...".
/// A missing file gives no records.
[[nodiscard]] std::vector<EpisodeRecord> read_results(const std::filesystem::path& path, bool truncate_partial = false);
/// Timings by episode id (the last line of an id wins); malformed lines are skipped.
[[nodiscard]] std::map<std::string, EpisodeTiming> read_timings(const std::filesystem::path& path);
/// Journal lines by episode id (malformed or partial lines skipped).
[[nodiscard]] std::map<std::string, std::string> read_journal(const std::filesystem::path& path);

/// Cuts a last line without its newline (a crash while appending) off the file, so
/// appended lines start on a line of their own. No-op for a missing file.
void cut_partial_line(const std::filesystem::path& path);

/// Name of a failure category as results.jsonl spells it.
[[nodiscard]] bool is_known_failure(const std::string& failure);

}  // namespace travexplorer::simapp
