#pragma once
/// Paired comparison of two benchmark runs over the same episodes: per split
/// (all, single-floor, cross-floor, up, down, other floors only) the SR of each
/// run with its Wilson 95% interval, the discordant counts b and c with
/// McNemar's exact p, and the mean SPL difference with its paired 95%
/// interval. The statistics work on plain counts and values; no file I/O.

#include <cstddef>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace travexplorer::sim {

/// Normal quantile z_{0.975}: the two-sided 95% level of wilson_interval().
inline constexpr double kZ95 = 1.959963984540054;

/// A closed interval [lower, upper].
struct Interval {
  double lower = 0;
  double upper = 0;
};

/// Wilson score interval of the proportion successes / n at the normal
/// quantile z: (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), clamped to
/// [0, 1]. None when n == 0 (no proportion to bound). Requires successes <= n.
[[nodiscard]] std::optional<Interval> wilson_interval(size_t successes, size_t n, double z = kZ95);

/// McNemar's exact two-sided p of b discordant pairs one way and c the other:
/// 2 P(X <= min(b, c)) for X ~ Binomial(b + c, 1/2), capped at 1; 1 when
/// b + c == 0. Summed in log space, so large b + c does not underflow early.
[[nodiscard]] double mcnemar_exact_p(size_t b, size_t c);

/// Two-sided critical value t of Student's t with `dof` degrees of freedom:
/// P(|T| <= t) = confidence (0 < confidence < 1, dof >= 1). From the closed
/// form of P(|T| <= t) for integer dof (Abramowitz & Stegun 26.7.3-4) by
/// bisection; O(dof) per evaluation.
[[nodiscard]] double student_t_critical(double confidence, size_t dof);

/// One run's outcome of one episode, with the episode's definition as the
/// result file records it (what two runs must agree on to be paired).
struct EpisodeOutcome {
  std::string episode_id;
  std::string scene_id;
  std::string object_category;
  double geodesic_distance_m = 0;
  bool cross_floor = false;
  std::string direction = "none";  ///< up | down | none
  int start_floor = 0;
  int goal_floor = 0;
  bool success = false;
  double spl = 0;
};

/// One episode of both runs.
struct PairedEpisode {
  std::string episode_id;
  bool success_a = false, success_b = false;
  double spl_a = 0, spl_b = 0;
  bool cross_floor = false;
  std::string direction = "none";  ///< up | down | none
  /// Cross-floor episodes: true when the category has no instance on the
  /// start floor (the robot must change floor). None when not known.
  std::optional<bool> other_floors_only;
};

/// Pairs two runs' outcomes by episode id (in the order of `a`). Throws
/// InputError naming `source_a`, `source_b` and the first episode that only
/// one run has (or that one run has twice), or whose definition (scene,
/// category, geodesic, floors, direction) differs. `start_floor_instance`,
/// when given, holds the ids of the episodes whose category also has an
/// instance on the start floor (sim::category_on_start_floor); the cross-floor
/// episodes not in it are other-floors-only.
[[nodiscard]] std::vector<PairedEpisode> pair_episodes(const std::vector<EpisodeOutcome>& a,
                                                       const std::string& source_a,
                                                       const std::vector<EpisodeOutcome>& b,
                                                       const std::string& source_b,
                                                       const std::set<std::string>* start_floor_instance = nullptr);

/// Paired statistics of one split. Rates and SPL are fractions in [0, 1];
/// the fields that need episodes are none for an empty split.
struct PairedSplit {
  std::string name;  ///< all | single | cross | cross_up | cross_down | cross_other_floors_only
  size_t episodes = 0;
  size_t successes_a = 0, successes_b = 0;
  std::optional<double> success_rate_a, success_rate_b;
  std::optional<Interval> success_rate_a_ci95, success_rate_b_ci95;  ///< Wilson
  size_t b = 0;                                                      ///< discordant: A succeeds, B fails
  size_t c = 0;                                                      ///< discordant: B succeeds, A fails
  double mcnemar_p = 1.0;                                            ///< exact two-sided
  std::optional<double> spl_a, spl_b;
  std::optional<double> spl_difference;         ///< mean over episodes of spl_a - spl_b
  std::optional<Interval> spl_difference_ci95;  ///< mean ± t_{0.975, n-1} s / sqrt(n); none for n < 2
};

/// The splits of a paired comparison, in the order all, single, cross,
/// cross_up, cross_down, and cross_other_floors_only when there are
/// cross-floor episodes and every one knows whether it is one.
struct PairedComparison {
  std::vector<PairedSplit> splits;
  /// The split of that name, or nullptr.
  [[nodiscard]] const PairedSplit* split(const std::string& name) const;
};

/// Statistics of the episodes of one split (any order).
[[nodiscard]] PairedSplit paired_split(const std::string& name, const std::vector<const PairedEpisode*>& episodes);

/// Every split of `episodes`.
[[nodiscard]] PairedComparison paired_comparison(const std::vector<PairedEpisode>& episodes);

}  // namespace travexplorer::sim
