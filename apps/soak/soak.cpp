/// travexplorer-soak: a long closed-loop run of the Explorer in the largest
/// bundled building with simulated `paper` perception. It steps N times
/// (default 5,000) without stopping: when the explorer stops (target reached,
/// no frontier left, stuck) it is reset with the next target of a schedule and
/// the robot keeps walking from where it is. The first target is a category
/// the building does not contain, so the first task explores the whole
/// building (the map saturates) before it ends.
///
/// Every window of steps (default 250) it records the resident set size, the
/// high-water mark, and the explorer's per-step latency (wall clock and the
/// thread's CPU time, p50 / p95 / max), then checks:
///   - memory is bounded: after saturation (the first task ends, or its map
///     reaches 98% of its largest size; half the run when neither happens
///     in the first 60%) the high-water mark
///     grows by at most --max-rss-growth (fraction) + --rss-slack-mb, and the
///     windows' mean RSS shows no upward trend beyond the same bound;
///   - latency does not drift upward: in the saturated part, the second
///     half's CPU p50 / p95 are at most --max-latency-growth above the
///     first half's (plus 1 ms).
/// Exit code 0 when both hold, 1 when one fails, 2 for bad input. The
/// figures go to stdout (a markdown table) and, with --out, to a JSON file.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "travexplorer/core/error.hpp"
#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/semantics/simulated_perception.hpp"
#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/episode_rig.hpp"
#include "travexplorer/sim/explorer_bridge.hpp"
#include "travexplorer/sim/objectnav.hpp"
#include "travexplorer/sim/ray_tracer.hpp"

namespace fs = std::filesystem;

namespace travexplorer::soak {
namespace {

using Clock = std::chrono::steady_clock;

/// Settings of one soak run.
struct SoakOptions {
  std::string data_dir;  ///< holds benchmark/<set>/episodes.json.gz
  std::string scene_id;  ///< empty: the largest bundled building
  int steps = 5000;
  int window_steps = 250;
  uint64_t seed = 1;
  double max_rss_growth = 0.05;      ///< fraction of the high-water mark at saturation
  double rss_slack_mb = 16.0;        ///< absolute allowance on top (allocator noise)
  double max_latency_growth = 0.25;  ///< fraction, second saturated half vs first
  double saturation_growth = 0.02;   ///< the map is saturated within this fraction of its largest size
  std::string out_path;
};

/// Memory of this process from /proc/self/status, MB.
struct Memory {
  double rss_mb = 0;
  double hwm_mb = 0;
};

Memory read_memory() {
  Memory m;
  std::ifstream in("/proc/self/status");
  std::string key;
  double kb = 0;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    s >> key >> kb;
    if (key == "VmRSS:") m.rss_mb = kb / 1024.0;
    if (key == "VmHWM:") m.hwm_mb = kb / 1024.0;
  }
  return m;
}

/// Nearest-rank percentile (the runner's definition); 0 for an empty set.
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t rank = size_t(std::ceil(q * double(v.size())));
  return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
}

/// One window of steps.
struct Window {
  int first_step = 0, last_step = 0;
  int tasks_started = 0;                                     ///< targets given so far (1 = the first)
  double rss_mb = 0, hwm_mb = 0;                             ///< at the window's end
  double rss_mean_mb = 0;                                    ///< mean over the window's samples
  double wall_p50_ms = 0, wall_p95_ms = 0, wall_max_ms = 0;  ///< ExplorerTimings::total_ms
  double cpu_p50_ms = 0, cpu_p95_ms = 0;                     ///< thread CPU time of Explorer::step
  double loop_ms_mean = 0;                                   ///< render + perception + explorer + agent, wall clock
  size_t known_voxels = 0;                                   ///< VoxelMap::num_known at the window's end
  size_t map_bytes = 0;                                      ///< VoxelMap::memory_bytes at the window's end
  size_t traversable_voxels = 0;                             ///< |M_trav| at the window's end (explored walkable area)
  size_t frontier_clusters = 0;                              ///< frontier clusters at the window's end
};

/// One target given to the explorer and how it ended.
struct Task {
  std::string category;
  int first_step = 0;
  int steps = 0;
  std::string end = "running";  ///< target_reached | no_frontier | stuck | running
  double peak_rss_mb = 0;
  size_t known_voxels = 0;
};

/// Least-squares slope of y over x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  if (n < 2) return 0.0;
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= double(n), my /= double(n);
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < n; ++i) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  return sxx > 0 ? sxy / sxx : 0.0;
}

/// A bundled scene and its episodes.
struct Candidate {
  fs::path episodes_path;
  std::string scene_id;
  double volume_m3 = 0;
  sim::Box3 bounds;
};

/// The bundled building with the largest bounding volume over every set in
/// <data>/benchmark (or `scene_id` when given, searched in the same sets).
Candidate pick_building(const fs::path& data_dir, const std::string& scene_id) {
  const fs::path root = data_dir / "benchmark";
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw InputError(root.string() + ": --data: no benchmark directory");
  std::vector<fs::path> sets;
  for (const auto& entry : fs::directory_iterator(root))
    if (fs::exists(entry.path() / "episodes.json.gz")) sets.push_back(entry.path());
  std::sort(sets.begin(), sets.end());
  Candidate best;
  std::set<std::string> seen;
  for (const fs::path& set : sets) {
    const sim::ObjectNavDataset dataset = sim::read_objectnav_dataset((set / "episodes.json.gz").string());
    for (const sim::ObjectNavEpisode& ep : dataset.episodes) {
      if (!seen.insert(ep.scene_id).second) continue;
      if (!scene_id.empty() && ep.scene_id != scene_id) continue;
      const sim::Scene scene = sim::load_episode_scene(ep.scene_id, (set / "scenes").string());
      const sim::Box3 b = scene.bounds();
      const Vec3 size = b.max() - b.min();
      const double volume = size.x() * size.y() * size.z();
      std::printf("  %-24s %-14s %6.1f x %5.1f x %4.1f m  %7.0f m^3\n", ep.scene_id.c_str(),
                  set.filename().string().c_str(), size.x(), size.y(), size.z(), volume);
      if (volume > best.volume_m3) best = Candidate{set / "episodes.json.gz", ep.scene_id, volume, b};
    }
  }
  if (best.scene_id.empty())
    throw InputError(root.string() +
                     ": --scene: " + (scene_id.empty() ? std::string("no scenes") : scene_id + " not found"));
  return best;
}

int run(const SoakOptions& opt) {
  std::printf("travexplorer-soak: bundled buildings (bounding box):\n");
  const Candidate building = pick_building(opt.data_dir, opt.scene_id);
  const fs::path scenes_dir = building.episodes_path.parent_path() / "scenes";
  std::printf("building: %s (%s), %.0f m^3\n", building.scene_id.c_str(), building.episodes_path.string().c_str(),
              building.volume_m3);

  const sim::ObjectNavDataset dataset = sim::read_objectnav_dataset(building.episodes_path.string());
  const sim::SceneCacheConfig cache_config = sim::scene_cache_config(dataset, scenes_dir.string());
  const sim::Scene scene = sim::load_episode_scene(building.scene_id, scenes_dir.string(), cache_config.import);
  const sim::RayTracer tracer(scene);

  // Start: the building's first episode. Targets: an absent category first
  // (explores everything), then the building's own categories, cycled.
  const sim::ObjectNavEpisode* start = nullptr;
  std::vector<std::string> present;
  for (const sim::ObjectNavEpisode& ep : dataset.episodes) {
    if (ep.scene_id != building.scene_id) continue;
    if (!start) start = &ep;
    if (std::find(present.begin(), present.end(), ep.object_category) == present.end())
      present.push_back(ep.object_category);
  }
  std::set<std::string> in_scene;
  for (const sim::Instance& inst : scene.instances()) in_scene.insert(normalize_label(inst.category));
  std::string absent = "piano";
  for (const char* c : {"piano", "bathtub", "fireplace", "treadmill", "grand piano"})
    if (!in_scene.count(normalize_label(c))) {
      absent = c;
      break;
    }
  std::vector<std::string> schedule;
  for (const std::string& c : present) schedule.push_back(absent), schedule.push_back(c);

  const std::vector<SimInstance> instances = sim::sim_instances(scene);
  const SimulatedSegmenter segmenter(SimulatedSegmenterConfig::paper(opt.seed), instances);
  SimulatedScorerConfig scorer_config;
  scorer_config.seed = opt.seed + 1;
  const SimulatedImageTextScorer scorer(scorer_config, instances);
  sim::AgentConfig agent_config = cache_config.agent;
  agent_config.noise_seed = opt.seed + 2;
  sim::RgbdCameraConfig camera_config;
  camera_config.num_threads = 1;
  camera_config.colour = false;  // the simulated perception reads depth and instance ids only
  sim::EpisodeRig rig(tracer, agent_config, camera_config);
  rig.reset(start->start_position, start->start_yaw_rad);
  ExplorerConfig config;
  config.behaviour.deterministic = true;  // as the runner: iterations bound the solvers, not the clock
  config.set_robot(agent_config.body);    // the explorer's body is the simulated robot's
  Explorer explorer(config, &segmenter, &scorer);

  std::vector<Task> tasks;
  auto start_task = [&](int step) {
    Task t;
    t.category = schedule[tasks.size() % schedule.size()];
    t.first_step = step;
    explorer.reset(t.category);
    tasks.push_back(t);
  };
  start_task(0);
  std::printf("start (%.2f %.2f %.2f); targets: %s first (absent), then cycled:", start->start_position.x(),
              start->start_position.y(), start->start_position.z(), absent.c_str());
  for (const std::string& c : schedule) std::printf(" %s", c.c_str());
  std::printf("\n%d steps, windows of %d\n\n", opt.steps, opt.window_steps);

  std::vector<Window> windows;
  std::vector<double> wall_ms, cpu_ms, rss_samples;
  wall_ms.reserve(size_t(opt.window_steps));
  cpu_ms.reserve(size_t(opt.window_steps));
  double loop_ms_sum = 0;
  // Saturation: the first task ends (it explored what it could), or its map
  // reaches (1 - --saturation-growth) of its largest size (decided after the
  // run: a storey can plateau before the robot finds the stairs).
  int saturation_step = -1;
  std::string saturation_reason;
  size_t first_task_windows = 0;
  const auto t_run = Clock::now();

  std::printf(
      "| steps | tasks | RSS MB | peak RSS MB | map MB | known voxels | p50 ms | p95 ms | max ms | CPU p50 ms | CPU "
      "p95 ms | loop ms |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int step = 0; step < opt.steps; ++step) {
    const auto t_loop = Clock::now();
    // The rig steps the agent on every decision; a stop only records itself,
    // so the robot stays where it is and gets the next target.
    const sim::EpisodeStep& s = rig.step(explorer, step);
    cpu_ms.push_back(s.decide_cpu_ms);
    wall_ms.push_back(explorer.timings().total_ms);
    Task& task = tasks.back();
    ++task.steps;
    if (s.output->action == ExplorerAction::Stop) {
      task.end = to_string(s.output->stop_reason);
      task.known_voxels = explorer.map().num_known();
      task.peak_rss_mb = read_memory().hwm_mb;
      if (saturation_step < 0)
        saturation_step = step + 1, saturation_reason = std::string("the first task ended (") + task.end + ")";
      start_task(step + 1);
    }
    loop_ms_sum += std::chrono::duration<double, std::milli>(Clock::now() - t_loop).count();
    if ((step + 1) % 25 == 0) rss_samples.push_back(read_memory().rss_mb);

    if ((step + 1) % opt.window_steps == 0 || step + 1 == opt.steps) {
      const Memory mem = read_memory();
      Window w;
      w.first_step = windows.empty() ? 0 : windows.back().last_step;
      w.last_step = step + 1;
      w.tasks_started = int(tasks.size());
      w.rss_mb = mem.rss_mb;
      w.hwm_mb = mem.hwm_mb;
      w.rss_mean_mb = rss_samples.empty() ? mem.rss_mb : 0.0;
      for (double r : rss_samples) w.rss_mean_mb += r / double(rss_samples.size());
      w.wall_p50_ms = percentile(wall_ms, 0.50);
      w.wall_p95_ms = percentile(wall_ms, 0.95);
      w.wall_max_ms = *std::max_element(wall_ms.begin(), wall_ms.end());
      w.cpu_p50_ms = percentile(cpu_ms, 0.50);
      w.cpu_p95_ms = percentile(cpu_ms, 0.95);
      w.loop_ms_mean = loop_ms_sum / double(wall_ms.size());
      w.known_voxels = explorer.map().num_known();
      w.map_bytes = explorer.map().memory_bytes();
      explorer.traversability().for_each_traversable([&](const VoxelIndex&) { ++w.traversable_voxels; });
      w.frontier_clusters = explorer.frontiers().clusters().size();
      first_task_windows += tasks.size() == 1 ? 1 : 0;
      std::printf("| %d-%d | %d | %.1f | %.1f | %.1f | %zu | %.1f | %.1f | %.0f | %.1f | %.1f | %.1f |\n", w.first_step,
                  w.last_step, w.tasks_started, w.rss_mb, w.hwm_mb, double(w.map_bytes) / 1048576.0, w.known_voxels,
                  w.wall_p50_ms, w.wall_p95_ms, w.wall_max_ms, w.cpu_p50_ms, w.cpu_p95_ms, w.loop_ms_mean);
      std::fflush(stdout);
      windows.push_back(w);
      wall_ms.clear();
      cpu_ms.clear();
      rss_samples.clear();
      loop_ms_sum = 0;
    }
  }
  const double run_s = std::chrono::duration<double>(Clock::now() - t_run).count();
  tasks.back().known_voxels = explorer.map().num_known();
  tasks.back().peak_rss_mb = read_memory().hwm_mb;

  std::printf("\n| task | target | steps %d.. | end | known voxels | peak RSS MB |\n|---:|---|---:|---|---:|---:|\n",
              0);
  for (size_t i = 0; i < tasks.size(); ++i)
    std::printf("| %zu | %s | %d (from %d) | %s | %zu | %.1f |\n", i, tasks[i].category.c_str(), tasks[i].steps,
                tasks[i].first_step, tasks[i].end.c_str(), tasks[i].known_voxels, tasks[i].peak_rss_mb);

  // ---- Checks on the saturated part. ----
  if (first_task_windows > 0) {
    size_t max_known = 0;
    for (size_t i = 0; i < first_task_windows; ++i) max_known = std::max(max_known, windows[i].known_voxels);
    for (size_t i = 0; i < first_task_windows; ++i)
      if (double(windows[i].known_voxels) >= (1.0 - opt.saturation_growth) * double(max_known)) {
        if (saturation_step < 0 || windows[i].last_step < saturation_step) {
          saturation_step = windows[i].last_step;
          char buf[160];
          std::snprintf(buf, sizeof buf, "the map reached %.0f%% of its largest size, %zu known voxels",
                        100.0 * (1.0 - opt.saturation_growth), max_known);
          saturation_reason = buf;
        }
        break;
      }
  }
  const bool saturated = saturation_step >= 0 && saturation_step <= opt.steps * 3 / 5;
  const int sat = saturated ? saturation_step : opt.steps / 2;
  if (!saturated) saturation_reason = "none in the first 60% of the run; half the run is used";
  size_t first_sat = 0;  // first window that starts at or after saturation
  while (first_sat < windows.size() && windows[first_sat].first_step < sat) ++first_sat;
  bool ok = true;
  std::vector<std::string> findings;
  auto check = [&](bool pass, const std::string& what) {
    findings.push_back(std::string(pass ? "PASS " : "FAIL ") + what);
    ok = ok && pass;
  };
  nlohmann::ordered_json checks;
  if (first_sat + 2 > windows.size()) {
    check(false, "too few windows after saturation (step " + std::to_string(sat) + ") to judge; run longer");
  } else {
    const double hwm_sat = first_sat > 0 ? windows[first_sat - 1].hwm_mb : windows.front().hwm_mb;
    const double hwm_end = windows.back().hwm_mb;
    const double allowed = hwm_sat * opt.max_rss_growth + opt.rss_slack_mb;
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "memory bounded: peak RSS %.1f MB at saturation (step %d: %s), %.1f MB at the end "
                  "(+%.1f MB, allowed +%.1f MB)",
                  hwm_sat, sat, saturation_reason.c_str(), hwm_end, hwm_end - hwm_sat, allowed);
    check(hwm_end - hwm_sat <= allowed, buf);
    std::vector<double> x, y;
    for (size_t i = first_sat; i < windows.size(); ++i)
      x.push_back(windows[i].last_step), y.push_back(windows[i].rss_mean_mb);
    const double trend_mb = slope(x, y) * double(x.back() - x.front());
    std::snprintf(buf, sizeof buf,
                  "no RSS trend: window-mean RSS trend over the saturated part %+.1f MB (allowed +%.1f MB)", trend_mb,
                  allowed);
    check(trend_mb <= allowed, buf);

    // Latency drift: split the saturated steps' windows in two halves.
    const size_t n_sat = windows.size() - first_sat;
    const size_t mid = first_sat + n_sat / 2;
    auto mean_of = [&](size_t a, size_t b, double Window::*field) {
      double s = 0;
      for (size_t i = a; i < b; ++i) s += windows[i].*field;
      return s / double(b - a);
    };
    const double p50_a = mean_of(first_sat, mid, &Window::cpu_p50_ms),
                 p50_b = mean_of(mid, windows.size(), &Window::cpu_p50_ms);
    const double p95_a = mean_of(first_sat, mid, &Window::cpu_p95_ms),
                 p95_b = mean_of(mid, windows.size(), &Window::cpu_p95_ms);
    const double w50_a = mean_of(first_sat, mid, &Window::wall_p50_ms),
                 w50_b = mean_of(mid, windows.size(), &Window::wall_p50_ms);
    const double w95_a = mean_of(first_sat, mid, &Window::wall_p95_ms),
                 w95_b = mean_of(mid, windows.size(), &Window::wall_p95_ms);
    std::snprintf(buf, sizeof buf, "no latency drift (CPU p50): %.2f ms -> %.2f ms (allowed %.2f ms)", p50_a, p50_b,
                  p50_a * (1 + opt.max_latency_growth) + 1.0);
    check(p50_b <= p50_a * (1 + opt.max_latency_growth) + 1.0, buf);
    std::snprintf(buf, sizeof buf, "no latency drift (CPU p95): %.2f ms -> %.2f ms (allowed %.2f ms)", p95_a, p95_b,
                  p95_a * (1 + opt.max_latency_growth) + 1.0);
    check(p95_b <= p95_a * (1 + opt.max_latency_growth) + 1.0, buf);
    checks["saturation_step"] = sat;
    checks["saturation_reason"] = saturation_reason;
    checks["hwm_at_saturation_mb"] = hwm_sat;
    checks["hwm_end_mb"] = hwm_end;
    checks["rss_allowed_growth_mb"] = allowed;
    checks["rss_trend_mb"] = trend_mb;
    checks["cpu_p50_ms_first_half"] = p50_a, checks["cpu_p50_ms_second_half"] = p50_b;
    checks["cpu_p95_ms_first_half"] = p95_a, checks["cpu_p95_ms_second_half"] = p95_b;
    checks["wall_p50_ms_first_half"] = w50_a, checks["wall_p50_ms_second_half"] = w50_b;
    checks["wall_p95_ms_first_half"] = w95_a, checks["wall_p95_ms_second_half"] = w95_b;
  }
  std::printf("\n");
  for (const std::string& f : findings) std::printf("%s\n", f.c_str());
  std::printf("%d steps in %.1f s (%.1f ms per step, rendering and perception included); %zu tasks\n", opt.steps, run_s,
              1e3 * run_s / opt.steps, tasks.size());

  if (!opt.out_path.empty()) {
    nlohmann::ordered_json j;
    j["building"] = building.scene_id;
    j["episodes"] = building.episodes_path.string();
    j["steps"] = opt.steps;
    j["window_steps"] = opt.window_steps;
    j["resolution_m"] = explorer.map().geometry().resolution_m();
    j["seed"] = opt.seed;
    j["run_s"] = run_s;
    j["ok"] = ok;
    j["checks"] = checks;
    j["findings"] = findings;
    for (const Window& w : windows)
      j["windows"].push_back({{"first_step", w.first_step},
                              {"last_step", w.last_step},
                              {"tasks", w.tasks_started},
                              {"rss_mb", w.rss_mb},
                              {"hwm_mb", w.hwm_mb},
                              {"rss_mean_mb", w.rss_mean_mb},
                              {"map_bytes", w.map_bytes},
                              {"known_voxels", w.known_voxels},
                              {"traversable_voxels", w.traversable_voxels},
                              {"frontier_clusters", w.frontier_clusters},
                              {"wall_p50_ms", w.wall_p50_ms},
                              {"wall_p95_ms", w.wall_p95_ms},
                              {"wall_max_ms", w.wall_max_ms},
                              {"cpu_p50_ms", w.cpu_p50_ms},
                              {"cpu_p95_ms", w.cpu_p95_ms},
                              {"loop_ms_mean", w.loop_ms_mean}});
    for (const Task& t : tasks)
      j["tasks"].push_back({{"category", t.category},
                            {"first_step", t.first_step},
                            {"steps", t.steps},
                            {"end", t.end},
                            {"known_voxels", t.known_voxels},
                            {"peak_rss_mb", t.peak_rss_mb}});
    std::ofstream f(opt.out_path);
    if (!f) throw InputError(opt.out_path + ": --out: cannot write");
    f << j.dump(2) << "\n";
  }
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace travexplorer::soak

int main(int argc, char** argv) {
  travexplorer::soak::SoakOptions opt;
  opt.data_dir = TRAVEXPLORER_SOURCE_DATA_DIR;
  if (const char* env = std::getenv("TRAVEXPLORER_DATA_DIR")) opt.data_dir = env;
  CLI::App app{"travexplorer-soak: a long closed-loop run; memory and latency over time"};
  app.add_option("--data", opt.data_dir, "data directory holding benchmark/<set>/")->capture_default_str();
  app.add_option("--scene", opt.scene_id, "scene id (default: the largest bundled building)");
  app.add_option("--steps", opt.steps, "steps to run")->capture_default_str()->check(CLI::Range(1, 10000000));
  app.add_option("--window", opt.window_steps, "steps per report window")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  app.add_option("--seed", opt.seed, "perception and odometry noise seed")->capture_default_str();
  app.add_option("--max-rss-growth", opt.max_rss_growth, "allowed peak-RSS growth after saturation (fraction)")
      ->capture_default_str();
  app.add_option("--rss-slack-mb", opt.rss_slack_mb, "absolute RSS allowance, MB")->capture_default_str();
  app.add_option("--max-latency-growth", opt.max_latency_growth, "allowed latency growth (fraction)")
      ->capture_default_str();
  app.add_option("--saturation-growth", opt.saturation_growth,
                 "saturated: the map within this fraction of its largest size")
      ->capture_default_str();
  app.add_option("--out", opt.out_path, "JSON file with every window and task");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    return travexplorer::soak::run(opt);
  } catch (const travexplorer::InputError& e) {
    std::fprintf(stderr, "travexplorer-soak: %s\n", e.what());
    return 2;
  } catch (const travexplorer::ConfigError& e) {
    std::fprintf(stderr, "travexplorer-soak: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-soak: %s\n", e.what());
    return 1;
  }
}
