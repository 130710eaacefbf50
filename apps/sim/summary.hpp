#pragma once
/// summary.json / summary.md of a result directory, and the markdown
/// comparison table of several directories (travexplorer-sim compare).

#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "travexplorer/sim/paired_comparison.hpp"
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

/// Two runs of `compare --paired A B` and their paired statistics
/// (sim::paired_comparison of their results.jsonl).
struct PairedRuns {
  std::string name_a, name_b;   ///< directory names
  nlohmann::json run_a, run_b;  ///< run.json (empty object when a directory has none)
  size_t episodes = 0;          ///< common episodes
  sim::PairedComparison comparison;
};

/// Markdown of a paired comparison: a header naming A and B, one row per
/// split (episodes, SR of A and B with their Wilson 95% intervals, b, c,
/// McNemar p, SPL of A and B, SPL A − B with its paired 95% interval, in %
/// and percentage points), and a note on the statistics. "-" where a split
/// has no episodes.
[[nodiscard]] std::string paired_markdown(const PairedRuns& runs);

/// The same as JSON: run_a / run_b (name, method, perception, seed,
/// control), episodes, episodes_hash, and splits {all, single, cross,
/// cross_up, cross_down[, cross_other_floors_only]} each with episodes,
/// successes_a, successes_b, success_rate_a, success_rate_a_ci95 [lower,
/// upper], success_rate_b, success_rate_b_ci95, b, c, mcnemar_p, spl_a,
/// spl_b, spl_difference, spl_difference_ci95 (fractions; null where a split
/// has none).
[[nodiscard]] nlohmann::ordered_json paired_json(const PairedRuns& runs);

/// A summary.json's fields that do not depend on the machine (everything but
/// step_ms and timing): what --resume, merge and --jobs must keep identical.
[[nodiscard]] nlohmann::ordered_json deterministic_part(const nlohmann::ordered_json& summary);

}  // namespace travexplorer::simapp
