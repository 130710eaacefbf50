#include "summary.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>

#include "common.hpp"

using ojson = nlohmann::ordered_json;

namespace travexplorer::simapp {
namespace {

constexpr int kDigits = 6;

ojson number_or_null(double sum, size_t n) {
  if (n == 0) return nullptr;
  return round_to(sum / double(n), kDigits);
}

/// Metrics of one split (records in index order). `max_time_s` > 0 adds the
/// continuous-control metrics AT and SPT (paper Sec. VI-A: SPT = SR(1 - t/T_timeout)
/// per episode, averaged).
ojson split_stats(const std::vector<const EpisodeRecord*>& rs, double max_time_s) {
  double success = 0, spl = 0, soft = 0, dtg = 0, steps = 0;
  size_t n_dtg = 0;
  double fp = 0, so = 0, nf = 0, st = 0;
  for (const EpisodeRecord* r : rs) {
    success += r->success ? 1 : 0;
    spl += r->spl;
    soft += r->soft_spl;
    if (r->distance_to_goal_m) {
      dtg += *r->distance_to_goal_m;
      ++n_dtg;
    }
    steps += r->steps;
    fp += r->failure == "false_positive";
    so += r->failure == "step_out";
    nf += r->failure == "no_frontier";
    st += r->failure == "stuck";
  }
  const size_t n = rs.size();
  ojson j;
  j["episodes"] = n;
  j["success_rate"] = number_or_null(success, n);
  j["spl"] = number_or_null(spl, n);
  j["soft_spl"] = number_or_null(soft, n);
  j["distance_to_goal"] = number_or_null(dtg, n_dtg);
  j["mean_steps"] = number_or_null(steps, n);
  if (max_time_s > 0) {
    double success_time = 0, spt = 0;
    for (const EpisodeRecord* r : rs) {
      if (!r->success) continue;
      const double t = r->time_s.value_or(max_time_s);
      success_time += t;
      spt += std::max(0.0, 1.0 - t / max_time_s);
    }
    j["average_time_s"] = number_or_null(success_time, size_t(success));
    j["spt"] = number_or_null(spt, n);
  }
  ojson f;
  f["false_positive"] = number_or_null(fp, n);
  f["step_out"] = number_or_null(so, n);
  f["no_frontier"] = number_or_null(nf, n);
  f["stuck"] = number_or_null(st, n);
  j["failures"] = std::move(f);
  return j;
}

std::string pct(const nlohmann::json& v) {
  if (!v.is_number()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", 100.0 * v.get<double>());
  return buf;
}

std::string fixed(const nlohmann::json& v, int digits) {
  if (!v.is_number()) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v.get<double>());
  return buf;
}

const nlohmann::json& at_path(const nlohmann::json& j, std::initializer_list<const char*> keys) {
  static const nlohmann::json null_value;
  const nlohmann::json* cur = &j;
  for (const char* k : keys) {
    if (!cur->is_object()) return null_value;
    const auto it = cur->find(k);
    if (it == cur->end()) return null_value;
    cur = &*it;
  }
  return *cur;
}

std::string text_or(const nlohmann::json& v, const std::string& fallback) {
  return v.is_string() ? v.get<std::string>() : fallback;
}

}  // namespace

ojson make_summary(std::vector<EpisodeRecord> records, const std::map<std::string, EpisodeTiming>& timings,
                   const RunDescription& run, const std::set<std::string>* start_floor_instance) {
  std::sort(records.begin(), records.end(), [](const EpisodeRecord& a, const EpisodeRecord& b) {
    return a.index != b.index ? a.index < b.index : a.episode_id < b.episode_id;
  });
  std::vector<const EpisodeRecord*> all, single, cross, up, down, other_floors_only, with_start_floor_instance;
  for (const EpisodeRecord& r : records) {
    all.push_back(&r);
    (r.cross_floor ? cross : single).push_back(&r);
    if (r.direction == "up") up.push_back(&r);
    if (r.direction == "down") down.push_back(&r);
    if (r.cross_floor && start_floor_instance)
      (start_floor_instance->count(r.episode_id) ? with_start_floor_instance : other_floors_only).push_back(&r);
  }
  const bool continuous = run.control == "continuous";
  const double t_max = continuous ? run.max_time_s : 0.0;
  ojson s = split_stats(all, t_max);
  const ojson failures = s["failures"];
  s.erase("failures");
  ojson by_floor;
  by_floor["single"] = split_stats(single, t_max);
  by_floor["cross"] = split_stats(cross, t_max);
  by_floor["cross_up"] = split_stats(up, t_max);
  by_floor["cross_down"] = split_stats(down, t_max);
  if (start_floor_instance) {
    by_floor["cross_other_floors_only"] = split_stats(other_floors_only, t_max);
    by_floor["cross_start_floor_instance"] = split_stats(with_start_floor_instance, t_max);
  }
  s["by_floor"] = std::move(by_floor);
  s["failures"] = failures;

  std::vector<double> steps_ms;
  double wall_sum = 0, wall_max = 0, render = 0, perception = 0, explorer = 0;
  std::array<double, kNumExplorerModules> modules{};
  size_t timed = 0, timed_steps = 0;
  for (const EpisodeRecord* r : all) {
    const auto it = timings.find(r->episode_id);
    if (it == timings.end()) continue;
    const EpisodeTiming& t = it->second;
    steps_ms.insert(steps_ms.end(), t.step_ms.begin(), t.step_ms.end());
    wall_sum += t.wall_s;
    wall_max = std::max(wall_max, t.wall_s);
    render += t.render_ms;
    perception += t.perception_ms;
    explorer += t.explorer_ms;
    for (size_t m = 0; m < kNumExplorerModules; ++m) modules[m] += t.module_ms[m];
    timed_steps += t.step_ms.size();
    ++timed;
  }
  double mean_ms = 0, max_ms = 0;
  for (double v : steps_ms) {
    mean_ms += v;
    max_ms = std::max(max_ms, v);
  }
  ojson step_ms;
  step_ms["p50"] = round_to(percentile(steps_ms, 0.50), 3);
  step_ms["p95"] = round_to(percentile(steps_ms, 0.95), 3);
  step_ms["p99"] = round_to(percentile(steps_ms, 0.99), 3);
  step_ms["mean"] = steps_ms.empty() ? 0.0 : round_to(mean_ms / double(steps_ms.size()), 3);
  step_ms["max"] = round_to(max_ms, 3);
  step_ms["steps"] = steps_ms.size();
  s["step_ms"] = std::move(step_ms);

  s["episodes_expected"] = run.episodes_expected;
  s["complete"] = records.size() >= run.episodes_expected;
  s["control"] = run.control;
  ojson r;
  r["method"] = run.method_label;
  r["base_method"] = run.method;
  r["ablations"] = run.ablations;
  r["perception"] = run.perception;
  r["seed"] = run.seed;
  r["max_steps"] = run.max_steps;
  r["success_distance_m"] = run.success_distance_m;
  r["episodes_hash"] = run.episodes_hash;
  r["config_hash"] = run.config_hash;
  r["control"] = run.control;
  if (continuous) r["max_time_s"] = run.max_time_s;
  s["run"] = std::move(r);

  ojson timing;
  timing["episodes_timed"] = timed;
  timing["episode_wall_s_mean"] = timed ? round_to(wall_sum / double(timed), 3) : 0.0;
  timing["episode_wall_s_max"] = round_to(wall_max, 3);
  timing["render_ms_per_step"] = timed_steps ? round_to(render / double(timed_steps), 3) : 0.0;
  timing["perception_ms_per_step"] = timed_steps ? round_to(perception / double(timed_steps), 3) : 0.0;
  timing["explorer_ms_per_step"] = timed_steps ? round_to(explorer / double(timed_steps), 3) : 0.0;
  ojson per_module;  // the explorer's step by module (ExplorerTimings)
  for (size_t m = 0; m < kNumExplorerModules; ++m)
    per_module[kExplorerModuleTimings[m].first] = timed_steps ? round_to(modules[m] / double(timed_steps), 3) : 0.0;
  timing["explorer_module_ms_per_step"] = std::move(per_module);
  s["timing"] = std::move(timing);
  return s;
}

std::string summary_markdown(const ojson& s) {
  std::string md;
  const std::string method = text_or(at_path(s, {"run", "method"}), "?");
  const std::string perception = text_or(at_path(s, {"run", "perception"}), "?");
  const bool continuous = text_or(at_path(s, {"control"}), "discrete") == "continuous";
  md += "# travexplorer-sim: " + method + ", " + perception + " perception";
  md += continuous ? ", continuous control\n\n" : "\n\n";
  if (continuous) {
    md += "| Split | Episodes | SR (%) | SPL (%) | SoftSPL (%) | DTG (m) | Mean periods | AT (s) | SPT (%) |\n";
    md += "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  } else {
    md += "| Split | Episodes | SR (%) | SPL (%) | SoftSPL (%) | DTG (m) | Mean steps |\n";
    md += "|---|---:|---:|---:|---:|---:|---:|\n";
  }
  auto row = [&](const std::string& name, const nlohmann::json& j) {
    md += "| " + name + " | " + std::to_string(j.value("episodes", 0)) + " | " + pct(at_path(j, {"success_rate"})) +
          " | " + pct(at_path(j, {"spl"})) + " | " + pct(at_path(j, {"soft_spl"})) + " | " +
          fixed(at_path(j, {"distance_to_goal"}), 2) + " | " + fixed(at_path(j, {"mean_steps"}), 1) + " |";
    if (continuous) md += " " + fixed(at_path(j, {"average_time_s"}), 1) + " | " + pct(at_path(j, {"spt"})) + " |";
    md += "\n";
  };
  row("all", s);
  row("single-floor", at_path(s, {"by_floor", "single"}));
  row("cross-floor", at_path(s, {"by_floor", "cross"}));
  row("cross-floor up", at_path(s, {"by_floor", "cross_up"}));
  row("cross-floor down", at_path(s, {"by_floor", "cross_down"}));
  if (at_path(s, {"by_floor", "cross_other_floors_only"}).is_object()) {
    row("cross-floor, category only on other floors", at_path(s, {"by_floor", "cross_other_floors_only"}));
    row("cross-floor, category also on the start floor", at_path(s, {"by_floor", "cross_start_floor_instance"}));
  }
  md += "\nFailures (% of all episodes): false positive " + pct(at_path(s, {"failures", "false_positive"})) +
        ", step out " + pct(at_path(s, {"failures", "step_out"})) + ", no frontier " +
        pct(at_path(s, {"failures", "no_frontier"})) + ", stuck " + pct(at_path(s, {"failures", "stuck"})) + ".\n";
  md += "\nExplorer step latency (everything but rendering and perception): p50 " +
        fixed(at_path(s, {"step_ms", "p50"}), 2) + " ms, p95 " + fixed(at_path(s, {"step_ms", "p95"}), 2) +
        " ms, max " + fixed(at_path(s, {"step_ms", "max"}), 1) + " ms over " +
        std::to_string(at_path(s, {"step_ms", "steps"}).is_number() ? at_path(s, {"step_ms", "steps"}).get<size_t>()
                                                                    : 0) +
        " steps. Episode wall time mean " + fixed(at_path(s, {"timing", "episode_wall_s_mean"}), 1) + " s.\n";
  if (continuous)
    md += "\nContinuous control: 0.1 s control periods, T_timeout " + fixed(at_path(s, {"run", "max_time_s"}), 0) +
          " s; AT = mean time of the successes, SPT = mean of success * (1 - t / T_timeout).\n";
  if (!at_path(s, {"complete"}).is_boolean() || !at_path(s, {"complete"}).get<bool>())
    md += "\n**Incomplete**: " + std::to_string(s.value("episodes", 0)) + " of " +
          std::to_string(s.value("episodes_expected", 0)) + " episodes.\n";
  return md;
}

std::string compare_markdown(const std::vector<CompareRow>& rows) {
  // AT and SPT only exist for continuous runs; a discrete-only table keeps its columns.
  bool any_continuous = false;
  for (const CompareRow& r : rows)
    any_continuous |= text_or(at_path(r.summary, {"control"}), "discrete") == "continuous";
  std::string md;
  md +=
      "| Run | Method | Perception | Episodes | SR (%) | SPL (%) | SoftSPL (%) | DTG (m) | SR single (%) | "
      "SR cross (%) | SR up (%) | SR down (%) | SR cross, other floors only (%) | Mean steps | FP (%) | "
      "Step-out (%) | No frontier (%) | Stuck (%) | Step p50 / p95 (ms) |";
  md += any_continuous ? " Control | AT (s) | SPT (%) |\n" : "\n";
  md += "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|";
  md += any_continuous ? "---|---:|---:|\n" : "\n";
  for (const CompareRow& r : rows) {
    const nlohmann::json& s = r.summary;
    md += "| " + r.name + " | " + text_or(at_path(s, {"run", "method"}), "?") + " | " +
          text_or(at_path(s, {"run", "perception"}), "?") + " | " + std::to_string(s.value("episodes", 0)) +
          (s.value("complete", true) ? "" : "*") + " | " + pct(at_path(s, {"success_rate"})) + " | " +
          pct(at_path(s, {"spl"})) + " | " + pct(at_path(s, {"soft_spl"})) + " | " +
          fixed(at_path(s, {"distance_to_goal"}), 2) + " | " + pct(at_path(s, {"by_floor", "single", "success_rate"})) +
          " | " + pct(at_path(s, {"by_floor", "cross", "success_rate"})) + " | " +
          pct(at_path(s, {"by_floor", "cross_up", "success_rate"})) + " | " +
          pct(at_path(s, {"by_floor", "cross_down", "success_rate"})) + " | " +
          pct(at_path(s, {"by_floor", "cross_other_floors_only", "success_rate"})) + " | " +
          fixed(at_path(s, {"mean_steps"}), 1) + " | " + pct(at_path(s, {"failures", "false_positive"})) + " | " +
          pct(at_path(s, {"failures", "step_out"})) + " | " + pct(at_path(s, {"failures", "no_frontier"})) + " | " +
          pct(at_path(s, {"failures", "stuck"})) + " | " + fixed(at_path(s, {"step_ms", "p50"}), 1) + " / " +
          fixed(at_path(s, {"step_ms", "p95"}), 1) + " |";
    if (any_continuous)
      md += " " + text_or(at_path(s, {"control"}), "discrete") + " | " + fixed(at_path(s, {"average_time_s"}), 1) +
            " | " + pct(at_path(s, {"spt"})) + " |";
    md += "\n";
  }
  bool any_incomplete = false;
  for (const CompareRow& r : rows) any_incomplete |= !r.summary.value("complete", true);
  if (any_incomplete) md += "\n\\* incomplete run (fewer episodes than selected).\n";
  return md;
}

namespace {

/// "75.0 [55.1, 88.0]": a rate and its interval in %.
std::string pct_with_interval(const std::optional<double>& value, const std::optional<sim::Interval>& ci) {
  if (!value) return "-";
  char buf[64];
  if (ci)
    std::snprintf(buf, sizeof buf, "%.1f [%.1f, %.1f]", 100.0 * *value, 100.0 * ci->lower, 100.0 * ci->upper);
  else
    std::snprintf(buf, sizeof buf, "%.1f", 100.0 * *value);
  return buf;
}

/// "+3.1 [-5.2, 11.4]": a difference and its interval in percentage points.
std::string points_with_interval(const std::optional<double>& value, const std::optional<sim::Interval>& ci) {
  if (!value) return "-";
  char buf[64];
  if (ci)
    std::snprintf(buf, sizeof buf, "%+.1f [%+.1f, %+.1f]", 100.0 * *value, 100.0 * ci->lower, 100.0 * ci->upper);
  else
    std::snprintf(buf, sizeof buf, "%+.1f", 100.0 * *value);
  return buf;
}

std::string p_value(double p) {
  if (p < 1e-4) return "<0.0001";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", p);
  return buf;
}

std::string split_title(const std::string& name) {
  if (name == "single") return "single-floor";
  if (name == "cross") return "cross-floor";
  if (name == "cross_up") return "cross-floor up";
  if (name == "cross_down") return "cross-floor down";
  if (name == "cross_other_floors_only") return "cross-floor, category only on other floors";
  return name;
}

std::string run_title(const std::string& name, const nlohmann::json& run) {
  std::string t = name + " (" + text_or(at_path(run, {"method_label"}), "?") + ", " +
                  text_or(at_path(run, {"perception"}), "?") + " perception";
  if (text_or(at_path(run, {"control"}), "discrete") != "discrete") t += ", " + text_or(at_path(run, {"control"}), "");
  const nlohmann::json& seed = at_path(run, {"seed"});
  if (seed.is_number()) t += ", seed " + std::to_string(seed.get<uint64_t>());
  return t + ")";
}

ojson optional_number(const std::optional<double>& v) { return v ? ojson(round_to(*v, kDigits)) : ojson(nullptr); }

ojson optional_interval(const std::optional<sim::Interval>& ci) {
  if (!ci) return nullptr;
  return ojson::array({round_to(ci->lower, kDigits), round_to(ci->upper, kDigits)});
}

ojson run_identity(const std::string& name, const nlohmann::json& run) {
  ojson j;
  j["name"] = name;
  j["method"] = run.contains("method_label") ? run["method_label"] : nlohmann::json();
  j["perception"] = run.contains("perception") ? run["perception"] : nlohmann::json();
  j["seed"] = run.contains("seed") ? run["seed"] : nlohmann::json();
  j["control"] = run.contains("control") ? run["control"] : nlohmann::json("discrete");
  return j;
}

}  // namespace

std::string paired_markdown(const PairedRuns& runs) {
  std::string md = "# Paired comparison: A = " + run_title(runs.name_a, runs.run_a) +
                   ", B = " + run_title(runs.name_b, runs.run_b) + "\n\n";
  md += std::to_string(runs.episodes) +
        " episodes in both runs. b: A succeeds and B fails; c: B succeeds and A fails.\n\n";
  md +=
      "| Split | Episodes | SR A (%) [95% CI] | SR B (%) [95% CI] | b | c | McNemar p | SPL A (%) | SPL B (%) | "
      "SPL A − B (points) [95% CI] |\n";
  md += "|---|---:|---|---|---:|---:|---:|---:|---:|---|\n";
  for (const sim::PairedSplit& s : runs.comparison.splits) {
    md += "| " + split_title(s.name) + " | " + std::to_string(s.episodes) + " | " +
          pct_with_interval(s.success_rate_a, s.success_rate_a_ci95) + " | " +
          pct_with_interval(s.success_rate_b, s.success_rate_b_ci95) + " | " + std::to_string(s.b) + " | " +
          std::to_string(s.c) + " | " + (s.episodes ? p_value(s.mcnemar_p) : "-") + " | " +
          pct_with_interval(s.spl_a, std::nullopt) + " | " + pct_with_interval(s.spl_b, std::nullopt) + " | " +
          points_with_interval(s.spl_difference, s.spl_difference_ci95) + " |\n";
  }
  md +=
      "\nSR intervals: Wilson 95%. McNemar p: exact two-sided, 2 P(X <= min(b, c)) for X ~ Binomial(b + c, 1/2) "
      "(1 when b + c = 0). SPL A − B: mean of the per-episode differences with the paired t 95% interval.\n";
  return md;
}

ojson paired_json(const PairedRuns& runs) {
  ojson j;
  j["run_a"] = run_identity(runs.name_a, runs.run_a);
  j["run_b"] = run_identity(runs.name_b, runs.run_b);
  j["episodes"] = runs.episodes;
  j["episodes_hash"] = runs.run_a.contains("episodes_hash") ? runs.run_a["episodes_hash"] : nlohmann::json();
  ojson splits;
  for (const sim::PairedSplit& s : runs.comparison.splits) {
    ojson o;
    o["episodes"] = s.episodes;
    o["successes_a"] = s.successes_a;
    o["successes_b"] = s.successes_b;
    o["success_rate_a"] = optional_number(s.success_rate_a);
    o["success_rate_a_ci95"] = optional_interval(s.success_rate_a_ci95);
    o["success_rate_b"] = optional_number(s.success_rate_b);
    o["success_rate_b_ci95"] = optional_interval(s.success_rate_b_ci95);
    o["b"] = s.b;
    o["c"] = s.c;
    o["mcnemar_p"] = s.mcnemar_p;  // not rounded: small p must stay > 0
    o["spl_a"] = optional_number(s.spl_a);
    o["spl_b"] = optional_number(s.spl_b);
    o["spl_difference"] = optional_number(s.spl_difference);
    o["spl_difference_ci95"] = optional_interval(s.spl_difference_ci95);
    splits[s.name] = std::move(o);
  }
  j["splits"] = std::move(splits);
  return j;
}

ojson deterministic_part(const ojson& summary) {
  ojson out = summary;
  out.erase("step_ms");
  out.erase("timing");
  return out;
}

}  // namespace travexplorer::simapp
