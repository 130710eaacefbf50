// travexplorer-sim: cross-floor ObjectNav benchmarks in the simulator.
//   travexplorer-sim [run] [options]     run episodes (no arguments: the bundled default benchmark)
//   travexplorer-sim generate --out DIR  buildings + an episode set from seeds
//   travexplorer-sim merge DIR... --out DIR   shards into one result directory
//   travexplorer-sim compare DIR...      markdown table of several result directories
//   travexplorer-sim compare --paired A B [--format json]   paired statistics of two runs
// Exit codes: 0 done, 1 runtime failure, 2 bad input (file, field, option),
// 130 interrupted (finished episodes are kept; continue with --resume).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "common.hpp"
#include "runner.hpp"
#include "summary.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;
using namespace travexplorer::simapp;

namespace {

void add_run_options(CLI::App& app, RunOptions& o, std::string& shard, std::string& pictures,
                     std::vector<std::string>& ablations) {
  app.add_option("--episodes", o.episodes_path,
                 "Habitat ObjectNav episode file (.json or .json.gz); default: the bundled benchmark");
  app.add_option("--scenes-dir", o.scenes_dir, "Directory scene ids are relative to; default: <episodes dir>/scenes");
  app.add_option("--config", o.config_path,
                 "Explorer YAML config (data/configs/travexplorer.yaml layout); default: built-in defaults");
  app.add_option("--method", o.method, "travexplorer | frontier2d-value | nearest-frontier | frontier3d");
  app.add_flag_callback(
      "--no-penetration", [&] { ablations.push_back("no-penetration"); }, "Ablation: non-penetrating raycasting");
  app.add_flag_callback(
      "--semantic-only", [&] { ablations.push_back("semantic-only"); }, "Ablation: no 2-D raycast traversability");
  app.add_flag_callback(
      "--no-active-perception", [&] { ablations.push_back("no-active-perception"); }, "Ablation: no camera decisions");
  app.add_flag_callback(
      "--no-value-map", [&] { ablations.push_back("no-value-map"); }, "Ablation: no value-map utility");
  app.add_flag_callback(
      "--no-instance-fusion", [&] { ablations.push_back("no-instance-fusion"); }, "Ablation: single-frame detections");
  app.add_option("--perception", o.perception, "Simulated perception: perfect | paper | harsh")->capture_default_str();
  app.add_option("--jobs,-j", o.jobs, "Worker threads (default: hardware threads)");
  app.add_option("--shard", shard, "Run episodes with index % N == K (K/N, 0 <= K < N)");
  app.add_option("--max-steps", o.max_steps,
                 "Step budget per episode (continuous: control periods; default there: the time budget)")
      ->capture_default_str()
      ->each([&o](const std::string&) { o.max_steps_given = true; });
  app.add_option("--control", o.control, "discrete (Habitat actions) | continuous (10 Hz velocity commands, Sec. V-D)")
      ->capture_default_str();
  app.add_option("--max-time-s", o.max_time_s, "Continuous control: time budget T_timeout per episode (s)")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "Run seed (perception noise per episode derives from it)")->capture_default_str();
  app.add_option("--out,-o", o.out_dir, "Result directory (default: results/<method>-<perception>)");
  app.add_flag("--resume", o.resume, "Continue the run in --out, skipping finished episodes");
  app.add_flag("--force", o.force, "Start over in an --out that holds results");
  app.add_option("--pictures", pictures, "Episode pictures: none | failures | all")->capture_default_str();
  app.add_flag("--video", o.video, "MP4 of the first-person view with the map (PNG frames without a codec)");
  app.add_option("--limit", o.limit, "Run at most N of the selected episodes");
  app.add_flag("--realtime", o.realtime, "Keep the config's wall-time budgets (results then depend on machine load)");
  app.add_flag("--quiet,-q", o.quiet, "No progress output");
}

PictureMode parse_pictures(const std::string& s) {
  if (s == "none") return PictureMode::None;
  if (s == "failures") return PictureMode::Failures;
  if (s == "all") return PictureMode::All;
  throw InputError("--pictures: expected none, failures or all (got \"" + s + "\")");
}

int run_command(RunOptions o, const std::string& shard, const std::string& pictures,
                const std::vector<std::string>& ablations) {
  if (!shard.empty()) parse_shard(shard, o.shard_index, o.shard_count);
  o.pictures = parse_pictures(pictures);
  o.ablations = ablations;
  const RunReport report = run_benchmark(o);
  if (!o.quiet) {
    std::printf("\n%s\nResults in %s\n", summary_markdown(report.summary).c_str(), report.out_dir.string().c_str());
  }
  if (report.interrupted) {
    std::fprintf(stderr, "travexplorer-sim: interrupted; %zu episodes finished are kept, continue with --resume\n",
                 report.episodes_run + report.episodes_reused);
    return 130;
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"travexplorer-sim: cross-floor ObjectNav benchmarks in the simulator"};
  app.require_subcommand(0, 1);

  RunOptions top, run;
  std::string top_shard, run_shard, top_pictures = "none", run_pictures = "none";
  std::vector<std::string> top_ablations, run_ablations;
  add_run_options(app, top, top_shard, top_pictures, top_ablations);
  CLI::App* run_cmd = app.add_subcommand("run", "Run episodes (the default command)");
  add_run_options(*run_cmd, run, run_shard, run_pictures, run_ablations);

  GenerateOptions gen;
  CLI::App* gen_cmd = app.add_subcommand("generate", "Generate buildings and an episode set from seeds");
  gen_cmd->add_option("--out,-o", gen.out_dir, "Output directory (episodes.json.gz, scenes/)")->required();
  gen_cmd->add_option("--buildings", gen.buildings, "Number of buildings")->capture_default_str();
  gen_cmd->add_option("--first-building-seed", gen.first_building_seed, "Seed of the first building")
      ->capture_default_str();
  gen_cmd->add_option("--episodes-per-building", gen.episodes_per_building, "Episodes per building")
      ->capture_default_str();
  gen_cmd->add_option("--cross-floor-fraction", gen.cross_floor_fraction, "Share of cross-floor episodes")
      ->capture_default_str();
  gen_cmd->add_option("--floors", gen.floors, "Floors per building (0: drawn, 1-3)")->capture_default_str();
  gen_cmd->add_option("--min-geodesic", gen.min_geodesic_m, "Shortest episode geodesic (m)")->capture_default_str();
  gen_cmd->add_option("--max-geodesic", gen.max_geodesic_m, "Longest episode geodesic (m)")->capture_default_str();
  gen_cmd->add_option("--seed", gen.seed, "Episode sampling seed")->capture_default_str();
  gen_cmd->add_option("--prefix", gen.prefix, "Scene name prefix")->capture_default_str();
  gen_cmd->add_flag("--force", gen.force, "Overwrite an existing set");

  std::vector<std::string> merge_dirs;
  std::string merge_out;
  CLI::App* merge_cmd = app.add_subcommand("merge", "Merge shards of one run into one result directory");
  merge_cmd->add_option("dirs", merge_dirs, "Result directories")->required();
  merge_cmd->add_option("--out,-o", merge_out, "Merged result directory")->required();

  std::vector<std::string> compare_dirs;
  std::string compare_out;
  bool compare_paired = false;
  std::string compare_format = "markdown";
  CLI::App* compare_cmd = app.add_subcommand(
      "compare", "Markdown table of several result directories, or (--paired A B) paired statistics of two runs");
  compare_cmd->footer(
      "--paired A B: per split (all, single-floor, cross-floor, up, down, other floors only) the common episodes, "
      "SR of A and B with Wilson 95% intervals, discordant b (A succeeds, B fails) and c (B succeeds, A fails), "
      "McNemar's exact two-sided p, and SPL A - B with its paired 95% interval. Exit 2 when the runs' episodes "
      "differ. See docs/benchmarks.md, \"Paired comparison\".");
  compare_cmd->add_option("dirs", compare_dirs, "Result directories (with --paired: exactly two, A B)")->required();
  compare_cmd->add_option("--out,-o", compare_out, "Also write the output to this file");
  compare_cmd->add_flag("--paired", compare_paired,
                        "Paired comparison of two runs; refused (exit 2) when their episodes differ");
  compare_cmd->add_option("--format", compare_format, "Output of --paired: markdown or json")
      ->check(CLI::IsMember({"markdown", "json"}))
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);            // --help
    std::fprintf(stderr, "travexplorer-sim: %s\n", e.what());  // one line, exit 2
    return kExitBadInput;
  }

  try {
    if (*run_cmd) return run_command(run, run_shard, run_pictures, run_ablations);
    if (*gen_cmd) {
      const size_t n = generate_set(gen);
      std::printf("wrote %zu episodes over %d buildings to %s\n", n, gen.buildings,
                  (fs::path(gen.out_dir) / "episodes.json.gz").string().c_str());
      return kExitOk;
    }
    if (*merge_cmd) {
      std::vector<fs::path> dirs(merge_dirs.begin(), merge_dirs.end());
      const auto summary = merge_results(dirs, merge_out);
      std::printf("%s\nMerged into %s\n", summary_markdown(summary).c_str(), merge_out.c_str());
      return kExitOk;
    }
    if (*compare_cmd && compare_paired) {
      if (compare_dirs.size() != 2)
        throw InputError("compare --paired: needs exactly two result directories A B (got " +
                         std::to_string(compare_dirs.size()) + ")");
      const PairedRuns runs = paired_results(compare_dirs[0], compare_dirs[1]);
      const std::string text = compare_format == "json" ? paired_json(runs).dump(2) + "\n" : paired_markdown(runs);
      if (!compare_out.empty()) write_file_atomic(compare_out, text);
      std::printf("%s", text.c_str());
      return kExitOk;
    }
    if (*compare_cmd) {
      if (compare_format != "markdown") throw InputError("compare --format " + compare_format + ": needs --paired");
      std::vector<fs::path> dirs(compare_dirs.begin(), compare_dirs.end());
      const std::string table = compare_results(dirs);
      if (!compare_out.empty()) write_file_atomic(compare_out, table);
      std::printf("%s", table.c_str());
      return kExitOk;
    }
    return run_command(top, top_shard, top_pictures, top_ablations);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "travexplorer-sim: %s\n", e.what());
    return kExitBadInput;
  } catch (const InputError& e) {
    std::fprintf(stderr, "travexplorer-sim: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-sim: runtime failure: %s\n", e.what());
    return kExitRuntime;
  }
}
