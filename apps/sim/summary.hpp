#pragma once
/// summary.json / summary.md of a result directory, and the markdown
/// comparison table of several directories (travexplorer-sim compare).

#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "results.hpp"

namespace travexplorer::simapp {

/// What summary.json records about the run (not the episodes).
struct RunDescription {
  std::string method_label;  ///< method + "+ablation"...
  std::string method;
  std::vector<std::string> ablations;
  std::string perception;
  uint64_t seed = 0;
  int max_steps = 500;
  double success_distance_m = 0.2;
  std::string episodes_hash;         ///< FNV-1a of the episode file's bytes
  std::string config_hash;           ///< FNV-1a of the effective config (to_yaml)
  size_t episodes_expected = 0;      ///< episodes the run selected (shard, limit)
  std::string control = "discrete";  ///< discrete | continuous (--control)
  double max_time_s = 300.0;         ///< continuous: T_timeout of SPT
};

/// The summary of `records` (any order; sorted by index inside, so the result
/// does not depend on scheduling or merging). Keys: episodes, success_rate,
/// spl, soft_spl, distance_to_goal, mean_steps, by_floor {single, cross,
/// cross_up, cross_down}, failures {false_positive, step_out, no_frontier,
/// stuck} (fractions of all episodes), step_ms {p50, p95, p99, mean, max,
/// steps}, episodes_expected, complete, control, run {...}, timing {...}.
/// Continuous runs add average_time_s (AT: mean time_s of the successes,
/// null when none) and spt (mean of success * (1 - time_s / max_time_s)) to
/// the top level and to each split. Metrics of an empty split are null.
/// Latency keys come from `timings` (by episode id).
/// `start_floor_instance`, when given, holds the ids of the episodes whose
/// category also has an instance on the start floor
/// (sim::category_on_start_floor); by_floor then splits the cross-floor
/// episodes into cross_other_floors_only (the category exists only on other
/// floors: the robot must change floor) and cross_start_floor_instance.
[[nodiscard]] nlohmann::ordered_json make_summary(std::vector<EpisodeRecord> records,
                                                  const std::map<std::string, EpisodeTiming>& timings,
                                                  const RunDescription& run,
                                                  const std::set<std::string>* start_floor_instance = nullptr);

/// summary.md: the split table, failures and latency.
[[nodiscard]] std::string summary_markdown(const nlohmann::ordered_json& summary);

/// One row of `compare`: a directory name and its summary.json.
struct CompareRow {
  std::string name;
  nlohmann::json summary;
};
/// Markdown table: run, method, perception, episodes, SR, SPL, SoftSPL, DTG,
/// single-floor SR, cross-floor SR (all, up, down, other floors only: "-"
/// for a summary without that split), mean steps, the failure
/// categories (% of all episodes), step latency p50/p95. When
/// any row's summary has control "continuous", three columns follow: control,
/// AT (s) and SPT (%) ("-" for a discrete row); otherwise the table is the
/// discrete one, unchanged.
[[nodiscard]] std::string compare_markdown(const std::vector<CompareRow>& rows);

/// A summary.json's fields that do not depend on the machine (everything but
/// step_ms and timing): what --resume, merge and --jobs must keep identical.
[[nodiscard]] nlohmann::ordered_json deterministic_part(const nlohmann::ordered_json& summary);

}  // namespace travexplorer::simapp
