// Result records, summaries and shards of travexplorer-sim against hand-computed answers.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "travexplorer/core/error.hpp"
#include "common.hpp"
#include "results.hpp"
#include "runner.hpp"
#include "summary.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;
using namespace travexplorer::simapp;

namespace {

EpisodeRecord record(int64_t index, bool success, double spl, double soft, double dtg, int steps,
                     const std::string& failure, int start_floor, int goal_floor) {
  EpisodeRecord r;
  r.index = index;
  r.episode_id = std::to_string(index);
  r.scene_id = "gen-0001/gen-0001.glb";
  r.object_category = "chair";
  r.method = "travexplorer";
  r.perception = "perfect";
  r.seed = 3;
  r.success = success;
  r.spl = spl;
  r.soft_spl = soft;
  r.distance_to_goal_m = dtg;
  r.geodesic_distance_m = 5.0;
  r.path_length_m = 6.0;
  r.steps = steps;
  r.failure = failure;
  r.cross_floor = start_floor != goal_floor;
  r.direction = goal_floor > start_floor ? "up" : goal_floor < start_floor ? "down" : "none";
  r.start_floor = start_floor;
  r.goal_floor = goal_floor;
  r.end_floor = start_floor;
  return r;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("travexplorer_results_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(SimRunnerResults, RecordLineRoundTripsWithFixedKeyOrder) {
  EpisodeRecord r = record(7, true, 0.8123456789, 0.9, 0.05, 120, "none", 0, 1);
  r.stop_reason = "target_reached";
  const std::string line = to_json_line(r);
  EXPECT_EQ(line.find("{\"index\":7,\"episode_id\":\"7\",\"scene_id\""), 0u) << line;
  EXPECT_NE(line.find("\"spl\":0.812346"), std::string::npos) << line;  // 6 decimals
  const EpisodeRecord back = parse_record(line, "x");
  EXPECT_EQ(to_json_line(back), line);
  EXPECT_EQ(back.direction, "up");
  EXPECT_TRUE(back.cross_floor);

  r.distance_to_goal_m.reset();  // off the graph
  const std::string null_line = to_json_line(r);
  EXPECT_NE(null_line.find("\"distance_to_goal\":null"), std::string::npos);
  EXPECT_FALSE(parse_record(null_line, "x").distance_to_goal_m.has_value());
}

TEST(SimRunnerResults, MalformedLinesNameFileLineAndField) {
  const fs::path dir = temp_dir("malformed");
  const EpisodeRecord r = record(0, true, 1, 1, 0, 10, "none", 0, 0);
  std::string good = to_json_line(r);
  std::string bad = good;
  bad.replace(bad.find("\"steps\""), 7, "\"stepz\"");
  { std::ofstream(dir / "results.jsonl") << good << "\n" << bad << "\n"; }
  try {
    (void)read_results(dir / "results.jsonl");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("results.jsonl:2: steps: missing field"), std::string::npos) << e.what();
  }
  std::string unknown = good;
  unknown.replace(unknown.find("\"failure\":\"none\""), 16, "\"failure\":\"oops\"");
  EXPECT_THROW((void)parse_record(unknown, "f"), InputError);
  fs::remove_all(dir);
}

TEST(SimRunnerResults, PartialLastLineIsIgnoredAndCutOff) {
  const fs::path dir = temp_dir("partial");
  const std::string a = to_json_line(record(0, true, 1, 1, 0, 10, "none", 0, 0));
  const std::string b = to_json_line(record(1, false, 0, 0.2, 3, 500, "step_out", 0, 1));
  { std::ofstream(dir / "results.jsonl", std::ios::binary) << a << "\n" << b.substr(0, b.size() / 2); }
  EXPECT_EQ(read_results(dir / "results.jsonl", false).size(), 1u);
  EXPECT_EQ(fs::file_size(dir / "results.jsonl"), a.size() + 1 + b.size() / 2);  // untouched without truncation
  const auto rs = read_results(dir / "results.jsonl", true);
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].episode_id, "0");
  EXPECT_EQ(fs::file_size(dir / "results.jsonl"), a.size() + 1);
  fs::remove_all(dir);
}

TEST(SimRunnerResults, SummaryMatchesHandComputedSplits) {
  // 4 episodes: single success, single false positive, cross-up success, cross-down step out.
  std::vector<EpisodeRecord> rs{
      record(3, false, 0.0, 0.0, 8.0, 500, "step_out", 1, 0),  // given out of order on purpose
      record(0, true, 0.9, 0.95, 0.1, 100, "none", 0, 0),
      record(1, false, 0.0, 0.4, 2.0, 200, "false_positive", 0, 0),
      record(2, true, 0.5, 0.6, 0.15, 300, "none", 0, 1),
  };
  std::map<std::string, EpisodeTiming> timings;
  for (int i = 0; i < 4; ++i) {
    EpisodeTiming t;
    t.index = i;
    t.episode_id = std::to_string(i);
    t.step_ms = {double(i + 1), double(10 * (i + 1))};  // 1 10 2 20 3 30 4 40
    timings[t.episode_id] = t;
  }
  RunDescription run;
  run.method_label = "travexplorer";
  run.episodes_expected = 4;
  const auto s = make_summary(rs, timings, run);
  EXPECT_EQ(s["episodes"], 4);
  EXPECT_DOUBLE_EQ(s["success_rate"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s["spl"].get<double>(), 0.35);
  EXPECT_DOUBLE_EQ(s["soft_spl"].get<double>(), round_to((0.95 + 0.4 + 0.6) / 4, 6));
  EXPECT_DOUBLE_EQ(s["distance_to_goal"].get<double>(), round_to((8.0 + 0.1 + 2.0 + 0.15) / 4, 6));
  EXPECT_DOUBLE_EQ(s["mean_steps"].get<double>(), 275.0);
  EXPECT_EQ(s["by_floor"]["single"]["episodes"], 2);
  EXPECT_DOUBLE_EQ(s["by_floor"]["single"]["success_rate"].get<double>(), 0.5);
  EXPECT_EQ(s["by_floor"]["cross"]["episodes"], 2);
  EXPECT_DOUBLE_EQ(s["by_floor"]["cross"]["spl"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(s["by_floor"]["cross_up"]["success_rate"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(s["by_floor"]["cross_down"]["success_rate"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(s["failures"]["false_positive"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(s["failures"]["step_out"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(s["failures"]["no_frontier"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(s["failures"]["stuck"].get<double>(), 0.0);
  // Nearest-rank percentiles of {1,2,3,4,10,20,30,40}: p50 = 4th = 4, p95 = 8th = 40.
  EXPECT_DOUBLE_EQ(s["step_ms"]["p50"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(s["step_ms"]["p95"].get<double>(), 40.0);
  EXPECT_TRUE(s["complete"].get<bool>());

  // Record order does not matter (merge and resume rely on it).
  std::vector<EpisodeRecord> reversed(rs.rbegin(), rs.rend());
  EXPECT_EQ(deterministic_part(make_summary(reversed, {}, run)).dump(), deterministic_part(s).dump());
  // An empty split has null metrics, not zeros.
  const auto only_single = make_summary({rs[1], rs[2]}, {}, run);
  EXPECT_TRUE(only_single["by_floor"]["cross"]["success_rate"].is_null());
  EXPECT_FALSE(only_single["complete"].get<bool>());

  const std::string md = summary_markdown(s);
  EXPECT_NE(md.find("| all | 4 | 50.0 | 35.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| cross-floor up | 1 | 100.0 |"), std::string::npos) << md;
}

TEST(SimRunnerResults, CrossFloorEpisodesSplitByWhetherTheCategoryIsAlsoOnTheStartFloor) {
  // Cross-floor 1 (success) and 2 (step out) have the category only on other
  // floors; cross-floor 3 (success) also has it on the start floor; 0 is single-floor.
  const std::vector<EpisodeRecord> rs{
      record(0, true, 0.9, 0.9, 0.1, 100, "none", 0, 0),
      record(1, true, 0.5, 0.5, 0.1, 300, "none", 0, 1),
      record(2, false, 0.0, 0.2, 6.0, 500, "step_out", 1, 0),
      record(3, true, 0.7, 0.7, 0.1, 200, "none", 0, 1),
  };
  RunDescription run;
  run.episodes_expected = 4;
  const std::set<std::string> start_floor_instance{"0", "3"};  // "0" is single-floor: not in either split
  const auto s = make_summary(rs, {}, run, &start_floor_instance);
  const auto& only = s["by_floor"]["cross_other_floors_only"];
  EXPECT_EQ(only["episodes"], 2);
  EXPECT_DOUBLE_EQ(only["success_rate"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(only["failures"]["step_out"].get<double>(), 0.5);
  const auto& with = s["by_floor"]["cross_start_floor_instance"];
  EXPECT_EQ(with["episodes"], 1);
  EXPECT_DOUBLE_EQ(with["spl"].get<double>(), 0.7);
  EXPECT_EQ(s["by_floor"]["cross"]["episodes"], 3);  // the Habitat split is unchanged
  const std::string md = summary_markdown(s);
  EXPECT_NE(md.find("| cross-floor, category only on other floors | 2 | 50.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| cross-floor, category also on the start floor | 1 | 100.0 |"), std::string::npos) << md;
  // compare: SR single, cross, up, down, other floors only.
  EXPECT_NE(compare_markdown({{"a", s}}).find("| 100.0 | 66.7 | 100.0 | 0.0 | 50.0 | 275.0 |"), std::string::npos)
      << compare_markdown({{"a", s}});

  // Without the episode facts there is no split, and compare shows "-".
  const auto plain = make_summary(rs, {}, run);
  EXPECT_FALSE(plain["by_floor"].contains("cross_other_floors_only"));
  EXPECT_EQ(summary_markdown(plain).find("other floors"), std::string::npos);
  EXPECT_NE(compare_markdown({{"a", plain}}).find("| 0.0 | - | 275.0 |"), std::string::npos);
}

TEST(SimRunnerResults, CompareTableHasOneRowPerDirectory) {
  RunDescription run;
  run.method_label = "travexplorer";
  run.perception = "paper";
  run.episodes_expected = 2;
  std::vector<CompareRow> rows;
  rows.push_back({"full", make_summary({record(0, true, 0.8, 0.8, 0.1, 50, "none", 0, 0),
                                        record(1, false, 0, 0.1, 4, 500, "step_out", 0, 1)},
                                       {}, run)});
  run.method_label = "frontier2d-value";
  rows.push_back({"vlfm", make_summary({record(0, false, 0, 0, 4, 500, "step_out", 0, 0)}, {}, run)});
  const std::string md = compare_markdown(rows);
  EXPECT_NE(md.find("| full | travexplorer | paper | 2 | 50.0 | 40.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 100.0 | 0.0 |"), std::string::npos) << md;  // SR single, SR cross of "full"
  // SR single, cross, up, down (no down episode), other floors only (no split), mean steps, FP,
  // step-out, no frontier, stuck.
  EXPECT_NE(md.find("| 100.0 | 0.0 | 0.0 | - | - | 275.0 | 0.0 | 50.0 | 0.0 | 0.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| vlfm | frontier2d-value | paper | 1* | 0.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("incomplete"), std::string::npos);
}

TEST(SimRunnerResults, CompareShowsAverageTimeAndSptWhenAnyRunIsContinuous) {
  RunDescription run;
  run.method_label = "travexplorer";
  run.perception = "perfect";
  run.episodes_expected = 2;
  // Discrete: success at 50 steps, a step-out.
  const auto discrete = make_summary(
      {record(0, true, 0.8, 0.8, 0.1, 50, "none", 0, 0), record(1, false, 0, 0.1, 4, 500, "step_out", 0, 1)}, {}, run);
  // Continuous, T_timeout 300 s: successes at 60 s and 150 s: AT 105 s, SPT (0.8 + 0.5) / 2 = 65 %.
  std::vector<EpisodeRecord> rs{record(0, true, 0.5, 0.6, 0.1, 600, "none", 0, 0),
                                record(1, true, 0.4, 0.5, 0.1, 1500, "none", 0, 1)};
  rs[0].time_s = 60.0;
  rs[1].time_s = 150.0;
  RunDescription crun = run;
  crun.control = "continuous";
  crun.max_time_s = 300.0;
  const auto continuous = make_summary(rs, {}, crun);

  const std::string mixed = compare_markdown({{"disc", discrete}, {"cont", continuous}});
  EXPECT_NE(mixed.find("| Step p50 / p95 (ms) | Control | AT (s) | SPT (%) |\n"), std::string::npos) << mixed;
  EXPECT_NE(mixed.find("|---:|---|---:|---:|\n"), std::string::npos) << mixed;
  EXPECT_NE(mixed.find(" | continuous | 105.0 | 65.0 |\n"), std::string::npos) << mixed;
  EXPECT_NE(mixed.find(" | discrete | - | - |\n"), std::string::npos) << mixed;
  EXPECT_NE(mixed.find("| cont | travexplorer | perfect | 2 | 100.0 | 45.0 |"), std::string::npos) << mixed;

  // A discrete-only table has exactly the discrete columns (byte for byte: 19 cells).
  const std::string only = compare_markdown({{"disc", discrete}});
  EXPECT_EQ(only.find("AT (s)"), std::string::npos) << only;
  EXPECT_EQ(only.find("Control"), std::string::npos) << only;
  const std::string header =
      "| Run | Method | Perception | Episodes | SR (%) | SPL (%) | SoftSPL (%) | DTG (m) | SR single (%) | "
      "SR cross (%) | SR up (%) | SR down (%) | SR cross, other floors only (%) | Mean steps | FP (%) | Step-out (%) | "
      "No frontier (%) | Stuck (%) | Step p50 / p95 (ms) |\n"
      "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  EXPECT_EQ(only.substr(0, header.size()), header);
  const std::string row = only.substr(header.size());
  EXPECT_EQ(std::count(row.begin(), row.end(), '|'), 20) << row;
  EXPECT_EQ(row.back(), '\n');
}

TEST(SimRunnerResults, ModuleTimesRoundTripAndAverageOverStepsInTheSummary) {
  EpisodeTiming t;
  t.index = 0;
  t.episode_id = "0";
  t.steps = 4;
  t.step_ms = {1, 2, 3, 4};
  t.module_ms[0] = 2.0;                        // mapping
  t.module_ms[kNumExplorerModules - 1] = 6.5;  // control
  const std::string line = to_json_line(t);
  EXPECT_NE(line.find("\"module_ms\":{\"mapping\":2.0"), std::string::npos) << line;
  const EpisodeTiming back = parse_timing(line, "timings.jsonl:1");
  EXPECT_EQ(back.module_ms, t.module_ms);
  // A line written before module_ms existed reads as zeros.
  const std::string old_line = line.substr(0, line.find(",\"module_ms\"")) + "}";
  EXPECT_EQ(parse_timing(old_line, "old.jsonl:1").module_ms, (std::array<double, kNumExplorerModules>{}));
  RunDescription run;
  run.episodes_expected = 1;
  const auto s = make_summary({record(0, true, 0.9, 0.95, 0.1, 4, "none", 0, 0)}, {{"0", t}}, run);
  EXPECT_DOUBLE_EQ(s["timing"]["explorer_module_ms_per_step"]["mapping"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s["timing"]["explorer_module_ms_per_step"]["control"].get<double>(), 1.625);
  EXPECT_DOUBLE_EQ(s["timing"]["explorer_module_ms_per_step"]["esdf"].get<double>(), 0.0);
}

TEST(SimRunnerResults, ShardParsing) {
  int k = -1, n = -1;
  parse_shard("1/3", k, n);
  EXPECT_EQ(k, 1);
  EXPECT_EQ(n, 3);
  for (const char* bad : {"3/3", "-1/2", "1", "a/b", "1/0", "1/2x", "/2"}) {
    try {
      parse_shard(bad, k, n);
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--shard"), std::string::npos);
    }
  }
}

TEST(SimRunnerResults, PercentileIsNearestRank) {
  std::vector<double> v{5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(percentile(v, 0.5), 3);
  EXPECT_DOUBLE_EQ(percentile(v, 0.95), 5);
  EXPECT_DOUBLE_EQ(percentile(v, 0.0), 1);
  std::vector<double> empty;
  EXPECT_DOUBLE_EQ(percentile(empty, 0.5), 0);
}

TEST(SimRunnerResults, AtomicWriteReplacesWholeFile) {
  const fs::path dir = temp_dir("atomic");
  write_file_atomic(dir / "a.json", "first version, long text");
  write_file_atomic(dir / "a.json", "second");
  EXPECT_EQ(read_file(dir / "a.json"), "second");
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);  // no temporary left behind
  EXPECT_THROW(write_file_atomic(dir / "missing" / "a.json", "x"), InputError);
  fs::remove_all(dir);
}

TEST(SimRunnerResults, ContinuousSummaryHasHandComputedAverageTimeAndSpt) {
  // T_timeout 300 s: successes at 60 s and 150 s, a false positive at 30 s,
  // a timeout at 300 s. AT = (60 + 150) / 2 = 105 s; SPT = (0.8 + 0.5 + 0 + 0) / 4 = 0.325.
  std::vector<EpisodeRecord> rs{record(0, true, 0.5, 0.6, 0.1, 600, "none", 0, 0),
                                record(1, true, 0.4, 0.5, 0.1, 1500, "none", 0, 1),
                                record(2, false, 0.0, 0.2, 3.0, 300, "false_positive", 0, 0),
                                record(3, false, 0.0, 0.1, 6.0, 3000, "step_out", 1, 0)};
  const double times[] = {60.0, 150.0, 30.0, 300.0};
  for (size_t i = 0; i < rs.size(); ++i) rs[i].time_s = times[i];
  RunDescription run;
  run.method_label = "travexplorer";
  run.control = "continuous";
  run.max_time_s = 300.0;
  run.episodes_expected = 4;
  const auto s = make_summary(rs, {}, run);
  EXPECT_EQ(s["control"], "continuous");
  EXPECT_DOUBLE_EQ(s["success_rate"].get<double>(), 0.5);
  EXPECT_NEAR(s["average_time_s"].get<double>(), 105.0, 1e-9);
  EXPECT_NEAR(s["spt"].get<double>(), 0.325, 1e-9);
  // Splits: single = {0, 2}: AT 60, SPT 0.4; cross = {1, 3}: AT 150, SPT 0.25; down = {3}: no success.
  EXPECT_NEAR(s["by_floor"]["single"]["average_time_s"].get<double>(), 60.0, 1e-9);
  EXPECT_NEAR(s["by_floor"]["single"]["spt"].get<double>(), 0.4, 1e-9);
  EXPECT_NEAR(s["by_floor"]["cross"]["average_time_s"].get<double>(), 150.0, 1e-9);
  EXPECT_NEAR(s["by_floor"]["cross"]["spt"].get<double>(), 0.25, 1e-9);
  EXPECT_TRUE(s["by_floor"]["cross_down"]["average_time_s"].is_null()) << "AT of no successes is null";
  EXPECT_DOUBLE_EQ(s["by_floor"]["cross_down"]["spt"].get<double>(), 0.0);
  const std::string md = summary_markdown(s);
  EXPECT_NE(md.find("| all | 4 | 50.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 105.0 | 32.5 |"), std::string::npos) << md;

  // time_s round-trips through a line; a discrete record has no time_s key.
  const EpisodeRecord back = parse_record(to_json_line(rs[1]), "test");
  ASSERT_TRUE(back.time_s.has_value());
  EXPECT_DOUBLE_EQ(*back.time_s, 150.0);
  EpisodeRecord discrete = rs[1];
  discrete.time_s.reset();
  EXPECT_EQ(to_json_line(discrete).find("time_s"), std::string::npos);
  EXPECT_FALSE(parse_record(to_json_line(discrete), "test").time_s.has_value());
  std::string bad = to_json_line(rs[1]);
  bad.replace(bad.find("\"time_s\":150.0"), 14, "\"time_s\":-1.0");
  EXPECT_THROW((void)parse_record(bad, "test"), InputError);

  // A discrete summary keeps the old keys only (plus control).
  RunDescription discrete_run = run;
  discrete_run.control = "discrete";
  const auto d = make_summary(rs, {}, discrete_run);
  EXPECT_EQ(d["control"], "discrete");
  EXPECT_FALSE(d.contains("spt"));
  EXPECT_FALSE(d.contains("average_time_s"));
}
