// travexplorer-sim end to end on a tiny generated two-floor building with
// perfect perception and a short step budget: bad input exits 2 naming the
// file or field, results.jsonl is byte-identical for --jobs 1 and 2, --resume
// after a kill and a merge of two shards reproduce the uninterrupted run, and
// summary.json holds every key issue 7 lists. Success rates are not asserted
// (the explorer is tuned elsewhere).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "travexplorer/sim/benchmark_set.hpp"
#include "common.hpp"
#include "results.hpp"
#include "summary.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;

namespace {

constexpr int kEpisodes = 4;
const char* const kMaxSteps = "24";

const fs::path& work_dir() {
  static const fs::path dir = TRAVEXPLORER_SIM_WORK_DIR;
  return dir;
}

/// The tiny benchmark, generated once per build tree (atomic rename, so
/// concurrent test processes agree on one copy).
const fs::path& dataset_dir() {
  static const fs::path dir = [] {
    const fs::path final_dir = work_dir() / "dataset";
    if (fs::exists(final_dir / "episodes.json.gz")) return final_dir;
    fs::create_directories(work_dir());
    const fs::path tmp = work_dir() / ("dataset.tmp" + std::to_string(::getpid()));
    fs::remove_all(tmp);
    sim::BenchmarkSetConfig config;
    config.building_seeds = {11};
    config.building.num_floors = 2;
    config.episodes_per_building = kEpisodes;
    config.cross_floor_fraction = 0.5;
    const sim::ObjectNavDataset set = sim::generate_benchmark_set(config, (tmp / "scenes").string(), 5);
    sim::write_objectnav_dataset((tmp / "episodes.json.gz").string(), set);
    std::error_code ec;
    fs::rename(tmp, final_dir, ec);
    if (ec) fs::remove_all(tmp);  // another process won the race
    return final_dir;
  }();
  return dir;
}

struct Result {
  int code = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& out_file, const fs::path& err_file) {
  std::vector<char*> argv;
  std::string exe = TRAVEXPLORER_SIM_EXE;
  argv.push_back(exe.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

Result run_sim(const std::vector<std::string>& args) {
  static int counter = 0;
  const fs::path base = work_dir() / ("proc_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::create_directories(work_dir());
  const pid_t pid = spawn(args, base.string() + ".out", base.string() + ".err");
  int status = 0;
  ::waitpid(pid, &status, 0);
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(base.string() + ".out");
  r.err = slurp(base.string() + ".err");
  fs::remove(base.string() + ".out");
  fs::remove(base.string() + ".err");
  return r;
}

/// A fresh output directory for one test.
fs::path fresh(const std::string& name) {
  const fs::path d = work_dir() / "out" / name;
  fs::remove_all(d);
  return d;
}

/// Arguments of a benchmark run on the tiny set.
std::vector<std::string> run_args(const fs::path& out, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a{"run",          "--episodes", (dataset_dir() / "episodes.json.gz").string(),
                             "--perception", "perfect",    "--max-steps",
                             kMaxSteps,      "--seed",     "7",
                             "--out",        out.string(), "--quiet"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

size_t count_lines(const fs::path& p) {
  const std::string s = slurp(p);
  return size_t(std::count(s.begin(), s.end(), '\n'));
}

nlohmann::ordered_json summary_of(const fs::path& dir) {
  return nlohmann::ordered_json::parse(slurp(dir / "summary.json"));
}

void expect_bad_input(const std::vector<std::string>& args, const std::string& needle) {
  const Result r = run_sim(args);
  EXPECT_EQ(r.code, 2) << "stderr: " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "expected \"" << needle << "\" in: " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one message: " << r.err;
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

/// summary.json holds every key issue 7 lists and agrees with results.jsonl.
void check_summary(const fs::path& out) {
  const auto s = summary_of(out);
  const std::vector<std::string> metric_keys{"episodes", "success_rate",     "spl",
                                             "soft_spl", "distance_to_goal", "mean_steps"};
  for (const std::string& k : metric_keys) EXPECT_TRUE(s.contains(k)) << k;
  for (const char* split : {"single", "cross", "cross_up", "cross_down"})
    for (const std::string& k : metric_keys) EXPECT_TRUE(s["by_floor"][split].contains(k)) << split << "." << k;
  for (const char* k : {"false_positive", "step_out", "no_frontier", "stuck"})
    EXPECT_TRUE(s["failures"].contains(k)) << k;
  EXPECT_TRUE(s["step_ms"]["p50"].is_number());
  EXPECT_TRUE(s["step_ms"]["p95"].is_number());
  EXPECT_LE(s["step_ms"]["p50"].get<double>(), s["step_ms"]["p95"].get<double>());

  // Consistency with the lines: counts, splits, and success + failures = 1.
  std::vector<nlohmann::json> lines;
  std::ifstream in(out / "results.jsonl");
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), size_t(kEpisodes));
  EXPECT_EQ(s["episodes"].get<size_t>(), lines.size());
  size_t cross = 0, success = 0, steps = 0;
  for (const auto& j : lines) {
    for (const char* k : {"episode_id", "scene_id", "object_category", "method", "perception", "seed", "success", "spl",
                          "soft_spl", "distance_to_goal", "geodesic_distance", "path_length", "steps", "failure",
                          "cross_floor", "direction", "start_floor", "end_floor"})
      EXPECT_TRUE(j.contains(k)) << k;
    cross += j["cross_floor"].get<bool>();
    success += j["success"].get<bool>();
    steps += j["steps"].get<size_t>();
    EXPECT_LE(j["steps"].get<int>(), std::stoi(kMaxSteps));
    EXPECT_EQ(j["perception"], "perfect");
    EXPECT_EQ(j["direction"] == "none", !j["cross_floor"].get<bool>());
  }
  EXPECT_EQ(s["by_floor"]["cross"]["episodes"].get<size_t>(), cross);
  EXPECT_EQ(s["by_floor"]["single"]["episodes"].get<size_t>(), lines.size() - cross);
  EXPECT_GE(cross, 1u);  // the set has cross-floor episodes
  // The run knows its episode file: the cross-floor split by a start-floor instance adds up.
  EXPECT_EQ(s["by_floor"]["cross_other_floors_only"]["episodes"].get<size_t>() +
                s["by_floor"]["cross_start_floor_instance"]["episodes"].get<size_t>(),
            cross);
  EXPECT_DOUBLE_EQ(s["success_rate"].get<double>(), double(success) / double(lines.size()));
  EXPECT_DOUBLE_EQ(s["mean_steps"].get<double>(), double(steps) / double(lines.size()));
  double total = s["success_rate"].get<double>();
  for (const char* k : {"false_positive", "step_out", "no_frontier", "stuck"}) total += s["failures"][k].get<double>();
  EXPECT_NEAR(total, 1.0, 1e-5);
  // summary.md is the same table.
  EXPECT_NE(slurp(out / "summary.md").find("| all | " + std::to_string(kEpisodes) + " |"), std::string::npos);
  // A discrete run: no continuous-control keys in the lines or the summary.
  EXPECT_EQ(s["control"], "discrete");
  EXPECT_FALSE(s.contains("spt"));
  EXPECT_FALSE(s.contains("average_time_s"));
  for (const auto& j : lines) EXPECT_FALSE(j.contains("time_s"));
}

/// A record of a hand-made result directory.
simapp::EpisodeRecord paired_record(int index, bool success, double spl, int start_floor, int goal_floor) {
  simapp::EpisodeRecord r;
  r.index = index;
  r.episode_id = std::to_string(index);
  r.scene_id = "gen-0003/gen-0003.glb";
  r.object_category = index % 2 ? "bed" : "chair";
  r.method = "m";
  r.perception = "paper";
  r.success = success;
  r.spl = spl;
  r.soft_spl = spl;
  r.distance_to_goal_m = success ? 0.1 : 3.0;
  r.geodesic_distance_m = 4.0 + 0.25 * index;
  r.path_length_m = 8.0;
  r.steps = success ? 200 : 500;
  r.failure = success ? "none" : "step_out";
  r.cross_floor = start_floor != goal_floor;
  r.direction = goal_floor > start_floor ? "up" : goal_floor < start_floor ? "down" : "none";
  r.start_floor = start_floor;
  r.goal_floor = goal_floor;
  r.end_floor = start_floor;
  return r;
}

/// A result directory of `records` (results.jsonl, run.json) without running anything.
void write_result_dir(const fs::path& dir, const std::vector<simapp::EpisodeRecord>& records, const std::string& method,
                      const std::string& episodes_hash, const std::string& episodes_file = "") {
  fs::remove_all(dir);
  std::string lines;
  for (const simapp::EpisodeRecord& r : records) lines += simapp::to_json_line(r) + "\n";
  write_text(dir / "results.jsonl", lines);
  nlohmann::ordered_json run;
  run["tool"] = "travexplorer-sim";
  run["episodes_file"] = episodes_file;
  run["episodes_hash"] = episodes_hash;
  run["method_label"] = method;
  run["perception"] = "paper";
  run["seed"] = 1;
  run["control"] = "discrete";
  write_text(dir / "run.json", run.dump(2) + "\n");
}

/// 14 episodes: A alone succeeds on 0-9, B alone on 10 and 11, both on 12 and 13.
/// 0-5 single-floor, 6-9 and 12 up, 10, 11 and 13 down.
std::vector<simapp::EpisodeRecord> paired_records(bool run_a) {
  std::vector<simapp::EpisodeRecord> rs;
  for (int i = 0; i < 14; ++i) {
    const bool success = i >= 12 || (run_a ? i < 10 : i >= 10);
    const int start = i < 6 ? 0 : (i == 10 || i == 11 || i == 13) ? 1 : 0;
    const int goal = i < 6 ? 0 : 1 - start;
    rs.push_back(paired_record(i, success, success ? (run_a ? 0.5 : 0.4) : 0.0, start, goal));
  }
  return rs;
}

}  // namespace

TEST(SimRunnerCli, BadInputExitsTwoNamingTheFileOrField) {
  const fs::path dir = work_dir() / "bad";
  fs::create_directories(dir);
  const fs::path episodes = dataset_dir() / "episodes.json.gz";

  // Malformed or incomplete episode files.
  write_text(dir / "broken.json", "{\"episodes\": [ {");
  expect_bad_input({"run", "--episodes", (dir / "broken.json").string(), "--out", fresh("bad1").string()},
                   "broken.json");
  write_text(dir / "nofield.json", R"({"episodes": [{"episode_id": "0"}]})");
  expect_bad_input({"run", "--episodes", (dir / "nofield.json").string(), "--out", fresh("bad2").string()},
                   "nofield.json: episodes[0]");
  expect_bad_input({"run", "--episodes", (dir / "missing.json").string(), "--out", fresh("bad3").string()},
                   "missing.json");
  // An episode whose category has no goals in the file.
  {
    const sim::ObjectNavDataset set = sim::read_objectnav_dataset(episodes.string());
    sim::ObjectNavDataset bad = set;
    bad.episodes.resize(1);
    bad.episodes[0].object_category = "unicorn";
    bad.category_to_task_category_id["unicorn"] = 99;
    sim::write_objectnav_dataset((dir / "unicorn.json").string(), bad);
    expect_bad_input({"run", "--episodes", (dir / "unicorn.json").string(), "--scenes-dir",
                      (dataset_dir() / "scenes").string(), "--out", fresh("bad4").string()},
                     "object_category");
  }
  // Configs: malformed YAML, a bad value (named), a missing file.
  write_text(dir / "broken.yaml", "map: [1, 2\n");
  expect_bad_input({"run", "--episodes", episodes.string(), "--config", (dir / "broken.yaml").string(), "--out",
                    fresh("bad5").string()},
                   "broken.yaml");
  write_text(dir / "value.yaml", "map:\n  resolution_m: -0.05\n");
  expect_bad_input({"run", "--episodes", episodes.string(), "--config", (dir / "value.yaml").string(), "--out",
                    fresh("bad6").string()},
                   "resolution_m");
  expect_bad_input({"run", "--episodes", episodes.string(), "--config", (dir / "none.yaml").string(), "--out",
                    fresh("bad7").string()},
                   "none.yaml");
  // Options.
  expect_bad_input({"run", "--episodes", episodes.string(), "--method", "teleport", "--out", fresh("bad8").string()},
                   "--method");
  expect_bad_input({"run", "--episodes", episodes.string(), "--perception", "psychic", "--out", fresh("bad9").string()},
                   "--perception");
  expect_bad_input({"run", "--episodes", episodes.string(), "--shard", "2/2", "--out", fresh("bad10").string()},
                   "--shard");
  expect_bad_input({"run", "--episodes", episodes.string(), "--pictures", "some", "--out", fresh("bad11").string()},
                   "--pictures");
  EXPECT_EQ(run_sim({"run", "--no-such-option"}).code, 2);
  // An output directory that cannot be created (below a regular file).
  write_text(dir / "plainfile", "x");
  expect_bad_input({"run", "--episodes", episodes.string(), "--out", (dir / "plainfile" / "out").string()}, "--out");
  // Nothing was written for any of them.
  for (int i = 1; i <= 11; ++i)
    EXPECT_FALSE(fs::exists(work_dir() / "out" / ("bad" + std::to_string(i)) / "results.jsonl"));
}

TEST(SimRunnerCli, ExistingResultsAreKeptWithoutResumeAndResumeChecksTheParameters) {
  const fs::path out = fresh("keep");
  ASSERT_EQ(run_sim(run_args(out, {"--limit", "1", "--jobs", "1"})).code, 0);
  const std::string before = slurp(out / "results.jsonl");
  ASSERT_EQ(count_lines(out / "results.jsonl"), 1u);
  // Same directory without --resume: refused, file untouched.
  expect_bad_input(run_args(out, {"--limit", "1"}), "--resume");
  // --resume with another seed or method: refused, naming the parameter.
  std::vector<std::string> other_seed = run_args(out, {"--resume"});
  *std::find(other_seed.begin(), other_seed.end(), "7") = "8";
  expect_bad_input(other_seed, "run.json: seed");
  expect_bad_input(run_args(out, {"--resume", "--method", "nearest-frontier"}), "run.json: method");
  EXPECT_EQ(slurp(out / "results.jsonl"), before);
}

TEST(SimRunnerCli, ResultsAreByteIdenticalForOneAndTwoJobsAndTheSummaryIsComplete) {
  const fs::path one = fresh("jobs1"), two = fresh("jobs2");
  const Result r1 = run_sim(run_args(one, {"--jobs", "1"}));
  ASSERT_EQ(r1.code, 0) << r1.err;
  const Result r2 = run_sim(run_args(two, {"--jobs", "2"}));
  ASSERT_EQ(r2.code, 0) << r2.err;
  const std::string a = slurp(one / "results.jsonl"), b = slurp(two / "results.jsonl");
  EXPECT_EQ(count_lines(one / "results.jsonl"), size_t(kEpisodes));
  EXPECT_EQ(a, b);
  EXPECT_EQ(simapp::deterministic_part(summary_of(one)).dump(), simapp::deterministic_part(summary_of(two)).dump());
  EXPECT_EQ(count_lines(one / "timings.jsonl"), size_t(kEpisodes));
  EXPECT_FALSE(fs::exists(one / "journal.jsonl"));  // removed once the run is complete
  check_summary(two);
}

TEST(SimRunnerCli, ResumeAfterAKillGivesTheSameResults) {
  const fs::path ref = fresh("resume_ref"), out = fresh("resume");
  ASSERT_EQ(run_sim(run_args(ref, {"--jobs", "2"})).code, 0);

  // Kill the runner (SIGKILL, no clean-up) once the first result line is on disk.
  fs::create_directories(work_dir());
  const pid_t pid = spawn(run_args(out, {"--jobs", "2"}), work_dir() / "kill.out", work_dir() / "kill.err");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (std::chrono::steady_clock::now() < deadline &&
         (!fs::exists(out / "results.jsonl") || count_lines(out / "results.jsonl") < 1))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const size_t lines_at_kill = count_lines(out / "results.jsonl");
  ASSERT_GE(lines_at_kill, 1u);
  EXPECT_LT(lines_at_kill, size_t(kEpisodes)) << "the kill came after the run finished; the test proves little";
  EXPECT_FALSE(fs::exists(out / "summary.json"));

  const Result resumed = run_sim(run_args(out, {"--jobs", "2", "--resume"}));
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_EQ(slurp(out / "results.jsonl"), slurp(ref / "results.jsonl"));
  EXPECT_EQ(simapp::deterministic_part(summary_of(out)).dump(), simapp::deterministic_part(summary_of(ref)).dump());

  // --limit then --resume (a planned stop) ends the same way too.
  const fs::path staged = fresh("resume_limit");
  ASSERT_EQ(run_sim(run_args(staged, {"--jobs", "2", "--limit", "2"})).code, 0);
  EXPECT_EQ(count_lines(staged / "results.jsonl"), 2u);
  ASSERT_EQ(run_sim(run_args(staged, {"--jobs", "1", "--resume"})).code, 0);
  EXPECT_EQ(slurp(staged / "results.jsonl"), slurp(ref / "results.jsonl"));
  EXPECT_EQ(simapp::deterministic_part(summary_of(staged)).dump(), simapp::deterministic_part(summary_of(ref)).dump());
}

TEST(SimRunnerCli, MergeOfTwoShardsEqualsTheUnshardedRun) {
  const fs::path all = fresh("shard_all"), s0 = fresh("shard_0"), s1 = fresh("shard_1"), merged = fresh("merged");
  ASSERT_EQ(run_sim(run_args(all, {"--jobs", "2"})).code, 0);
  ASSERT_EQ(run_sim(run_args(s0, {"--jobs", "1", "--shard", "0/2"})).code, 0);
  ASSERT_EQ(run_sim(run_args(s1, {"--jobs", "1", "--shard", "1/2"})).code, 0);
  EXPECT_EQ(count_lines(s0 / "results.jsonl") + count_lines(s1 / "results.jsonl"), size_t(kEpisodes));
  const Result m = run_sim({"merge", s1.string(), s0.string(), "--out", merged.string()});
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(slurp(merged / "results.jsonl"), slurp(all / "results.jsonl"));
  EXPECT_EQ(simapp::deterministic_part(summary_of(merged)).dump(), simapp::deterministic_part(summary_of(all)).dump());
  EXPECT_EQ(summary_of(merged)["step_ms"]["steps"], summary_of(all)["step_ms"]["steps"]);

  // An incomplete set of shards does not merge: exit 2 naming the missing shard.
  expect_bad_input({"merge", s0.string(), "--out", fresh("merged_half").string()}, "shard 1/2 missing");
  EXPECT_FALSE(fs::exists(work_dir() / "out" / "merged_half" / "summary.json"));
  expect_bad_input({"merge", s1.string(), s1.string(), "--out", fresh("merged_twice").string()}, "1/2 given twice");
  // Shards of different splits (N = 1 and N = 2) do not merge either.
  expect_bad_input({"merge", all.string(), s1.string(), "--out", fresh("merged_mixed").string()}, "shard: 1/2");
  // Three shards with the middle one missing: named, and only it.
  const fs::path t0 = fresh("shard3_0"), t2 = fresh("shard3_2");
  ASSERT_EQ(run_sim(run_args(t0, {"--jobs", "1", "--shard", "0/3", "--limit", "1"})).code, 0);
  ASSERT_EQ(run_sim(run_args(t2, {"--jobs", "1", "--shard", "2/3", "--limit", "1"})).code, 0);
  {
    const Result r = run_sim({"merge", t2.string(), t0.string(), "--out", fresh("merged3").string()});
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("shard 1/3 missing"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("0/3 missing"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("2/3 missing"), std::string::npos) << r.err;
  }
  // A run without --shard is the complete split 0/1 on its own.
  const Result single = run_sim({"merge", all.string(), "--out", fresh("merged_single").string()});
  ASSERT_EQ(single.code, 0) << single.err;
  EXPECT_EQ(slurp(work_dir() / "out" / "merged_single" / "results.jsonl"), slurp(all / "results.jsonl"));

  // Runs that are not shards of one run do not merge.
  const fs::path other = fresh("shard_other");
  ASSERT_EQ(run_sim(run_args(other, {"--jobs", "1", "--shard", "1/2", "--no-value-map"})).code, 0);
  expect_bad_input({"merge", s0.string(), other.string(), "--out", fresh("merged_bad").string()}, "ablations");

  // compare: one row per directory.
  const Result c = run_sim({"compare", all.string(), other.string()});
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("| shard_all | travexplorer | perfect | 4 |"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("| shard_other | travexplorer+no-value-map | perfect | 2 |"), std::string::npos) << c.out;
}

TEST(SimRunnerCli, PicturesAndVideoAreWritten) {
  const fs::path out = fresh("pictures");
  const Result r = run_sim(run_args(out, {"--jobs", "1", "--limit", "1", "--pictures", "all", "--video"}));
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(out / "results.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const std::string id = nlohmann::json::parse(line)["episode_id"];
  const cv::Mat png = cv::imread((out / "pictures" / (id + ".png")).string());
  ASSERT_FALSE(png.empty());
  EXPECT_GT(png.cols, 300);
  EXPECT_GT(png.rows, 300);
  // Not a blank page: many distinct colours (map layers, trajectory, text).
  cv::Mat small;
  int non_white = 0;
  for (int v = 0; v < png.rows; ++v)
    for (int u = 0; u < png.cols; ++u) non_white += png.at<cv::Vec3b>(v, u) != cv::Vec3b(255, 255, 255);
  EXPECT_GT(non_white, png.rows * png.cols / 50);
  const bool mp4 = fs::exists(out / "videos" / (id + ".mp4")) && fs::file_size(out / "videos" / (id + ".mp4")) > 1000;
  const bool frames = fs::exists(out / "videos" / id / "frame_00000.png");
  EXPECT_TRUE(mp4 || frames);
}

// --control continuous: each step is one 0.1 s control period of velocity
// commands, the budget is --max-time-s; the lines carry time_s, the summary
// control, AT (mean time of the successes) and SPT = mean success (1 - t/T).
TEST(SimRunnerCli, ContinuousControlReportsTimeAverageTimeAndSpt) {
  const double t_max = 12.0;
  const int periods_max = 120;
  const fs::path out = fresh("continuous");
  const Result r = run_sim({"run", "--episodes", (dataset_dir() / "episodes.json.gz").string(), "--perception",
                            "perfect", "--seed", "7", "--control", "continuous", "--max-time-s", "12", "--limit", "2",
                            "--jobs", "2", "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<nlohmann::json> lines;
  {
    std::ifstream in(out / "results.jsonl");
    for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  }
  ASSERT_EQ(lines.size(), 2u);
  double success = 0, spt = 0, success_time = 0;
  for (const auto& j : lines) {
    ASSERT_TRUE(j.contains("time_s")) << j.dump();
    const double t = j["time_s"].get<double>();
    const int steps = j["steps"].get<int>();
    EXPECT_GT(t, 0.0);
    EXPECT_LE(t, t_max + 1e-9);
    EXPECT_LE(steps, periods_max) << "the time budget caps the periods (no --max-steps)";
    EXPECT_NEAR(t, 0.1 * steps, 1e-6) << "one step is one 0.1 s control period";
    if (j["failure"] == "step_out") {
      EXPECT_EQ(steps, periods_max) << "a timeout uses the whole budget";
    }
    EXPECT_GE(j["path_length"].get<double>(), 0.0);
    const bool ok = j["success"].get<bool>();
    success += ok;
    if (ok) {
      success_time += t;
      spt += 1.0 - t / t_max;
    }
  }
  const auto s = summary_of(out);
  EXPECT_EQ(s["control"], "continuous");
  EXPECT_EQ(s["run"]["control"], "continuous");
  EXPECT_DOUBLE_EQ(s["run"]["max_time_s"].get<double>(), t_max);
  ASSERT_TRUE(s.contains("spt"));
  ASSERT_TRUE(s.contains("average_time_s"));
  EXPECT_GE(s["spt"].get<double>(), 0.0);
  EXPECT_LE(s["spt"].get<double>(), s["success_rate"].get<double>() + 1e-9) << "SPT <= SR";
  EXPECT_NEAR(s["spt"].get<double>(), spt / double(lines.size()), 1e-5);
  if (success > 0) {
    EXPECT_NEAR(s["average_time_s"].get<double>(), success_time / success, 1e-5);
  } else {
    EXPECT_TRUE(s["average_time_s"].is_null());
  }
  for (const char* split : {"single", "cross"}) EXPECT_TRUE(s["by_floor"][split].contains("spt")) << split;
  // The issue-7 keys are all still there.
  for (const char* k : {"episodes", "success_rate", "spl", "soft_spl", "distance_to_goal", "mean_steps"})
    EXPECT_TRUE(s.contains(k)) << k;
  EXPECT_TRUE(s["step_ms"]["p50"].is_number());
  const std::string md = slurp(out / "summary.md");
  EXPECT_NE(md.find("SPT (%)"), std::string::npos) << md;
  EXPECT_NE(md.find("AT (s)"), std::string::npos) << md;
  const auto run = nlohmann::json::parse(slurp(out / "run.json"));
  EXPECT_EQ(run["control"], "continuous");
  EXPECT_EQ(run["max_steps"].get<int>(), periods_max);

  // Deterministic for a seed whatever --jobs is, as in the discrete mode.
  const fs::path one = fresh("continuous_jobs1");
  ASSERT_EQ(run_sim({"run", "--episodes", (dataset_dir() / "episodes.json.gz").string(), "--perception", "perfect",
                     "--seed", "7", "--control", "continuous", "--max-time-s", "12", "--limit", "2", "--jobs", "1",
                     "--out", one.string(), "--quiet"})
                .code,
            0);
  EXPECT_EQ(slurp(one / "results.jsonl"), slurp(out / "results.jsonl"));

  // --resume refuses a discrete continuation of a continuous directory.
  expect_bad_input({"run", "--episodes", (dataset_dir() / "episodes.json.gz").string(), "--perception", "perfect",
                    "--seed", "7", "--limit", "2", "--out", out.string(), "--quiet", "--resume"},
                   "run.json: max_steps");

  // An explicit --max-steps still caps the periods.
  const fs::path capped = fresh("continuous_capped");
  ASSERT_EQ(
      run_sim({"run", "--episodes", (dataset_dir() / "episodes.json.gz").string(), "--perception", "perfect",
               "--control", "continuous", "--max-steps", "15", "--limit", "1", "--out", capped.string(), "--quiet"})
          .code,
      0);
  std::ifstream in(capped / "results.jsonl");
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto j = nlohmann::json::parse(line);
  EXPECT_LE(j["steps"].get<int>(), 15);
  EXPECT_LE(j["time_s"].get<double>(), 1.5 + 1e-9);

  // Bad values of the new options exit 2 naming them.
  expect_bad_input({"run", "--episodes", (dataset_dir() / "episodes.json.gz").string(), "--control", "teleport",
                    "--out", fresh("bad_control").string()},
                   "--control");
  expect_bad_input({"run", "--episodes", (dataset_dir() / "episodes.json.gz").string(), "--control", "continuous",
                    "--max-time-s", "0", "--out", fresh("bad_time").string()},
                   "--max-time-s");
}

TEST(SimRunnerCli, PairedCompareOfTwoRunsGivesDiscordantCountsMcNemarAndIntervals) {
  const fs::path a = work_dir() / "paired" / "full", b = work_dir() / "paired" / "nearest";
  write_result_dir(a, paired_records(true), "travexplorer", "00000000000000aa");
  write_result_dir(b, paired_records(false), "nearest-frontier", "00000000000000aa");

  const fs::path md_file = work_dir() / "paired" / "paired.md";
  const Result md = run_sim({"compare", "--paired", a.string(), b.string(), "--out", md_file.string()});
  ASSERT_EQ(md.code, 0) << md.err;
  EXPECT_EQ(slurp(md_file), md.out);
  EXPECT_NE(md.out.find("A = full (travexplorer, paper perception, seed 1), B = nearest (nearest-frontier"),
            std::string::npos)
      << md.out;
  // all: A 12/14, B 4/14; b = 10, c = 2, p = 2 * 79 / 4096.
  EXPECT_NE(md.out.find("| all | 14 | 85.7 [60.1, 96.0] | 28.6 [11.7, 54.6] | 10 | 2 | 0.0386 |"), std::string::npos)
      << md.out;
  EXPECT_NE(md.out.find("| single-floor | 6 | 100.0 [61.0, 100.0] | 0.0 [0.0, 39.0] | 6 | 0 | 0.031"),
            std::string::npos)
      << md.out;
  EXPECT_NE(md.out.find("| cross-floor down | 3 | 33.3"), std::string::npos) << md.out;
  EXPECT_EQ(md.out.find("other floors"), std::string::npos) << "no episode file, no other-floors-only split";

  const Result js = run_sim({"compare", "--paired", a.string(), b.string(), "--format", "json"});
  ASSERT_EQ(js.code, 0) << js.err;
  const auto j = nlohmann::json::parse(js.out);
  EXPECT_EQ(j["run_a"]["name"], "full");
  EXPECT_EQ(j["run_b"]["method"], "nearest-frontier");
  EXPECT_EQ(j["episodes"], 14);
  EXPECT_EQ(j["episodes_hash"], "00000000000000aa");
  const auto& all = j["splits"]["all"];
  EXPECT_EQ(all["b"], 10);
  EXPECT_EQ(all["c"], 2);
  EXPECT_NEAR(all["mcnemar_p"].get<double>(), 158.0 / 4096.0, 1e-12);
  EXPECT_EQ(all["successes_a"], 12);
  EXPECT_EQ(all["successes_b"], 4);
  ASSERT_EQ(all["success_rate_a_ci95"].size(), 2u);
  EXPECT_LT(all["success_rate_a_ci95"][0].get<double>(), 12.0 / 14.0);
  EXPECT_GT(all["success_rate_a_ci95"][1].get<double>(), 12.0 / 14.0);
  // SPL: A 12 * 0.5 / 14, B 4 * 0.4 / 14.
  EXPECT_NEAR(all["spl_difference"].get<double>(), (6.0 - 1.6) / 14.0, 1e-6);
  ASSERT_TRUE(all["spl_difference_ci95"].is_array());
  EXPECT_LT(all["spl_difference_ci95"][0].get<double>(), all["spl_difference"].get<double>());
  for (const char* split : {"single", "cross", "cross_up", "cross_down"}) EXPECT_TRUE(j["splits"].contains(split));
  EXPECT_EQ(j["splits"]["cross_up"]["episodes"], 5);
  EXPECT_FALSE(j["splits"].contains("cross_other_floors_only"));

  // B against A swaps b and c; the p stays.
  const auto swapped =
      nlohmann::json::parse(run_sim({"compare", "--paired", b.string(), a.string(), "--format", "json"}).out);
  EXPECT_EQ(swapped["splits"]["all"]["b"], 2);
  EXPECT_EQ(swapped["splits"]["all"]["c"], 10);
  EXPECT_DOUBLE_EQ(swapped["splits"]["all"]["mcnemar_p"].get<double>(), all["mcnemar_p"].get<double>());

  // A run against itself: no discordant pair, p = 1, SPL difference 0 with a zero-width interval.
  const auto self =
      nlohmann::json::parse(run_sim({"compare", "--paired", a.string(), a.string(), "--format", "json"}).out);
  EXPECT_EQ(self["splits"]["all"]["b"], 0);
  EXPECT_EQ(self["splits"]["all"]["mcnemar_p"].get<double>(), 1.0);
  EXPECT_EQ(self["splits"]["all"]["spl_difference"].get<double>(), 0.0);
}

TEST(SimRunnerCli, PairedCompareSplitsOtherFloorsOnlyWhenTheEpisodeFileIsThere) {
  const fs::path episodes = dataset_dir() / "episodes.json.gz";
  const sim::ObjectNavDataset set = sim::read_objectnav_dataset(episodes.string());
  std::vector<simapp::EpisodeRecord> ra, rb;
  size_t other_floors_only = 0;
  for (size_t i = 0; i < set.episodes.size(); ++i) {
    const sim::ObjectNavEpisode& e = set.episodes[i];
    simapp::EpisodeRecord r = paired_record(int(i), i % 2 == 0, i % 2 == 0 ? 0.5 : 0.0, e.start_floor, e.goal_floor);
    r.episode_id = e.episode_id;
    r.scene_id = e.scene_id;
    r.object_category = e.object_category;
    r.geodesic_distance_m = e.geodesic_distance_m;
    ra.push_back(r);
    r.success = !r.success;
    r.spl = r.success ? 0.4 : 0.0;
    rb.push_back(r);
    other_floors_only += e.cross_floor() && !sim::category_on_start_floor(set, e);
  }
  const std::string hash = simapp::hex64(simapp::fnv1a64(slurp(episodes)));
  const fs::path a = work_dir() / "paired_split" / "a", b = work_dir() / "paired_split" / "b";
  write_result_dir(a, ra, "travexplorer", hash, episodes.string());
  write_result_dir(b, rb, "travexplorer+no-value-map", hash, episodes.string());
  const Result r = run_sim({"compare", "--paired", a.string(), b.string(), "--format", "json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["splits"].contains("cross_other_floors_only")) << r.out;
  EXPECT_EQ(j["splits"]["cross_other_floors_only"]["episodes"].get<size_t>(), other_floors_only);
  EXPECT_EQ(j["splits"]["all"]["episodes"].get<size_t>(), set.episodes.size());
  const Result md = run_sim({"compare", "--paired", a.string(), b.string()});
  EXPECT_NE(md.out.find("| cross-floor, category only on other floors | " + std::to_string(other_floors_only) + " |"),
            std::string::npos)
      << md.out;
}

TEST(SimRunnerCli, PairedCompareRefusesRunsOverDifferentEpisodes) {
  const fs::path dir = work_dir() / "paired_bad";
  const fs::path a = dir / "a", b = dir / "b";
  write_result_dir(a, paired_records(true), "travexplorer", "00000000000000aa");

  // B is missing episode 13 (an interrupted run).
  std::vector<simapp::EpisodeRecord> rb = paired_records(false);
  rb.pop_back();
  write_result_dir(b, rb, "nearest-frontier", "00000000000000aa");
  Result r = run_sim({"compare", "--paired", a.string(), b.string()});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find((a / "results.jsonl").string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find((b / "results.jsonl").string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("episode 13 is in only " + (a / "results.jsonl").string()), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;

  // Same ids, another episode behind id 4.
  rb = paired_records(false);
  rb[4].object_category = "toilet";
  write_result_dir(b, rb, "nearest-frontier", "00000000000000aa");
  expect_bad_input({"compare", "--paired", a.string(), b.string()}, "episode 4 differs: object_category");

  // The same records from different episode files.
  write_result_dir(b, paired_records(false), "nearest-frontier", "00000000000000bb");
  expect_bad_input({"compare", "--paired", a.string(), b.string()}, "run.json: episodes_hash");

  // An empty run, the wrong number of directories, --format without --paired.
  write_result_dir(b, {}, "nearest-frontier", "00000000000000aa");
  expect_bad_input({"compare", "--paired", a.string(), b.string()}, "no episode results");
  expect_bad_input({"compare", "--paired", a.string()}, "exactly two");
  expect_bad_input({"compare", "--paired", a.string(), a.string(), a.string()}, "exactly two");
  expect_bad_input({"compare", "--format", "json", a.string()}, "needs --paired");
  EXPECT_EQ(run_sim({"compare", "--paired", "--format", "yaml", a.string(), a.string()}).code, 2);
}
