#include "travexplorer/sim/paired_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "travexplorer/core/error.hpp"

namespace travexplorer::sim {
namespace {

/// P(|T| <= t) for Student's t with integer dof (Abramowitz & Stegun
/// 26.7.3-4), with theta = atan(t / sqrt(dof)):
///   odd dof:  (2/pi) (theta + sin(theta) sum_k a_k cos^(2k+1)(theta)), a_0 = 1, a_k = a_{k-1} 2k / (2k+1),
///             k < (dof - 1) / 2 (no sum for dof = 1);
///   even dof: sin(theta) sum_k e_k cos^(2k)(theta), e_0 = 1, e_k = e_{k-1} (2k-1) / (2k), k < dof / 2.
double t_central_probability(double t, size_t dof) {
  const double theta = std::atan(t / std::sqrt(double(dof)));
  const double s = std::sin(theta), c = std::cos(theta), c2 = c * c;
  if (dof % 2 == 1) {
    double sum = 0, term = c;  // a_k cos^(2k+1)
    for (size_t k = 0; 2 * k + 3 <= dof; ++k) {
      sum += term;
      term *= c2 * double(2 * k + 2) / double(2 * k + 3);
    }
    return 2.0 / std::numbers::pi * (theta + s * sum);
  }
  double sum = 0, term = 1;  // e_k cos^(2k)
  for (size_t k = 0; 2 * k + 2 <= dof; ++k) {
    sum += term;
    term *= c2 * double(2 * k + 1) / double(2 * k + 2);
  }
  return s * sum;
}

std::string definition_mismatch(const EpisodeOutcome& x, const EpisodeOutcome& y) {
  auto quoted = [](const std::string& s) { return "\"" + s + "\""; };
  if (x.scene_id != y.scene_id) return "scene_id " + quoted(x.scene_id) + " vs " + quoted(y.scene_id);
  if (x.object_category != y.object_category)
    return "object_category " + quoted(x.object_category) + " vs " + quoted(y.object_category);
  if (x.geodesic_distance_m != y.geodesic_distance_m)
    return "geodesic_distance " + std::to_string(x.geodesic_distance_m) + " vs " +
           std::to_string(y.geodesic_distance_m);
  if (x.start_floor != y.start_floor)
    return "start_floor " + std::to_string(x.start_floor) + " vs " + std::to_string(y.start_floor);
  if (x.goal_floor != y.goal_floor)
    return "goal_floor " + std::to_string(x.goal_floor) + " vs " + std::to_string(y.goal_floor);
  if (x.cross_floor != y.cross_floor)
    return std::string("cross_floor ") + (x.cross_floor ? "true" : "false") + " vs " +
           (y.cross_floor ? "true" : "false");
  if (x.direction != y.direction) return "direction " + quoted(x.direction) + " vs " + quoted(y.direction);
  return {};
}

std::map<std::string, const EpisodeOutcome*> index_by_id(const std::vector<EpisodeOutcome>& outcomes,
                                                         const std::string& source) {
  std::map<std::string, const EpisodeOutcome*> by_id;
  for (const EpisodeOutcome& o : outcomes)
    if (!by_id.emplace(o.episode_id, &o).second)
      throw InputError(source + ": episode " + o.episode_id + " appears twice");
  return by_id;
}

}  // namespace

std::optional<Interval> wilson_interval(size_t successes, size_t n, double z) {
  TRAVEXPLORER_ASSERT(successes <= n, "more successes than trials");
  if (n == 0) return std::nullopt;
  const double nd = double(n), p = double(successes) / nd, z2 = z * z;
  const double denominator = 1.0 + z2 / nd;
  const double centre = (p + z2 / (2.0 * nd)) / denominator;
  const double half = z / denominator * std::sqrt(p * (1.0 - p) / nd + z2 / (4.0 * nd * nd));
  // The bounds are exactly 0 and 1 at p = 0 and p = 1 in exact arithmetic.
  Interval ci;
  ci.lower = successes == 0 ? 0.0 : std::clamp(centre - half, 0.0, 1.0);
  ci.upper = successes == n ? 1.0 : std::clamp(centre + half, 0.0, 1.0);
  return ci;
}

double mcnemar_exact_p(size_t b, size_t c) {
  const size_t n = b + c;
  if (n == 0) return 1.0;
  const size_t k_max = std::min(b, c);
  // log of C(n, k) 2^-n, term by term: C(n, k+1) = C(n, k) (n - k) / (k + 1).
  double log_term = -double(n) * std::numbers::ln2;
  double tail = 0;
  for (size_t k = 0; k <= k_max; ++k) {
    tail += std::exp(log_term);
    log_term += std::log(double(n - k)) - std::log(double(k + 1));
  }
  return std::min(1.0, 2.0 * tail);
}

double student_t_critical(double confidence, size_t dof) {
  TRAVEXPLORER_ASSERT(confidence > 0 && confidence < 1, "confidence must be in (0, 1)");
  TRAVEXPLORER_ASSERT(dof >= 1, "Student's t needs dof >= 1");
  double lo = 0, hi = 1;
  while (t_central_probability(hi, dof) < confidence) hi *= 2;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (t_central_probability(mid, dof) < confidence ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<PairedEpisode> pair_episodes(const std::vector<EpisodeOutcome>& a, const std::string& source_a,
                                         const std::vector<EpisodeOutcome>& b, const std::string& source_b,
                                         const std::set<std::string>* start_floor_instance) {
  const std::map<std::string, const EpisodeOutcome*> a_by_id = index_by_id(a, source_a);
  const std::map<std::string, const EpisodeOutcome*> b_by_id = index_by_id(b, source_b);
  // "<a> and <b>: episode <id> <what>; ..." for an episode the runs do not share.
  auto not_paired = [&](const std::string& episode_id, const std::string& what, const std::string& detail) {
    std::string message = source_a;
    message.append(" and ").append(source_b).append(": episode ").append(episode_id).append(what).append(detail);
    message.append("; a paired comparison needs the same episodes in both runs");
    return InputError(message);
  };
  std::vector<PairedEpisode> paired;
  paired.reserve(a.size());
  for (const EpisodeOutcome& x : a) {
    const auto it = b_by_id.find(x.episode_id);
    if (it == b_by_id.end()) throw not_paired(x.episode_id, " is in only ", source_a);
    const EpisodeOutcome& y = *it->second;
    if (const std::string diff = definition_mismatch(x, y); !diff.empty())
      throw not_paired(x.episode_id, " differs: ", diff);
    PairedEpisode p;
    p.episode_id = x.episode_id;
    p.success_a = x.success;
    p.success_b = y.success;
    p.spl_a = x.spl;
    p.spl_b = y.spl;
    p.cross_floor = x.cross_floor;
    p.direction = x.direction;
    if (x.cross_floor && start_floor_instance) p.other_floors_only = !start_floor_instance->count(x.episode_id);
    paired.push_back(std::move(p));
  }
  for (const EpisodeOutcome& y : b)
    if (!a_by_id.count(y.episode_id)) throw not_paired(y.episode_id, " is in only ", source_b);
  return paired;
}

const PairedSplit* PairedComparison::split(const std::string& name) const {
  for (const PairedSplit& s : splits)
    if (s.name == name) return &s;
  return nullptr;
}

PairedSplit paired_split(const std::string& name, const std::vector<const PairedEpisode*>& episodes) {
  PairedSplit s;
  s.name = name;
  s.episodes = episodes.size();
  double spl_a = 0, spl_b = 0, d_sum = 0;
  for (const PairedEpisode* e : episodes) {
    s.successes_a += e->success_a;
    s.successes_b += e->success_b;
    s.b += e->success_a && !e->success_b;
    s.c += e->success_b && !e->success_a;
    spl_a += e->spl_a;
    spl_b += e->spl_b;
    d_sum += e->spl_a - e->spl_b;
  }
  s.mcnemar_p = mcnemar_exact_p(s.b, s.c);
  s.success_rate_a_ci95 = wilson_interval(s.successes_a, s.episodes);
  s.success_rate_b_ci95 = wilson_interval(s.successes_b, s.episodes);
  if (s.episodes == 0) return s;
  const double n = double(s.episodes);
  s.success_rate_a = double(s.successes_a) / n;
  s.success_rate_b = double(s.successes_b) / n;
  s.spl_a = spl_a / n;
  s.spl_b = spl_b / n;
  const double mean = d_sum / n;
  s.spl_difference = mean;
  if (s.episodes < 2) return s;
  double ss = 0;  // sum of squared deviations of d_i = spl_a - spl_b
  for (const PairedEpisode* e : episodes) {
    const double dev = (e->spl_a - e->spl_b) - mean;
    ss += dev * dev;
  }
  const double standard_error = std::sqrt(ss / (n - 1.0) / n);
  const double half = student_t_critical(0.95, s.episodes - 1) * standard_error;
  s.spl_difference_ci95 = Interval{mean - half, mean + half};
  return s;
}

PairedComparison paired_comparison(const std::vector<PairedEpisode>& episodes) {
  std::vector<const PairedEpisode*> all, single, cross, up, down, other_floors_only;
  bool split_known = true;  // every cross-floor episode knows whether it is other-floors-only
  for (const PairedEpisode& e : episodes) {
    all.push_back(&e);
    (e.cross_floor ? cross : single).push_back(&e);
    if (e.direction == "up") up.push_back(&e);
    if (e.direction == "down") down.push_back(&e);
    if (e.cross_floor) {
      split_known &= e.other_floors_only.has_value();
      if (e.other_floors_only.value_or(false)) other_floors_only.push_back(&e);
    }
  }
  PairedComparison out;
  out.splits.push_back(paired_split("all", all));
  out.splits.push_back(paired_split("single", single));
  out.splits.push_back(paired_split("cross", cross));
  out.splits.push_back(paired_split("cross_up", up));
  out.splits.push_back(paired_split("cross_down", down));
  if (split_known && !cross.empty()) out.splits.push_back(paired_split("cross_other_floors_only", other_floors_only));
  return out;
}

}  // namespace travexplorer::sim
