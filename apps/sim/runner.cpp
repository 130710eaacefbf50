#include "runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/explorer_bridge.hpp"
#include "travexplorer/sim/ray_tracer.hpp"
#include "common.hpp"
#include "results.hpp"
#include "summary.hpp"

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace travexplorer::simapp {
namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kResults = "results.jsonl";
constexpr const char* kTimings = "timings.jsonl";
constexpr const char* kJournal = "journal.jsonl";
constexpr const char* kRunJson = "run.json";

/// run.json keys that must agree for --resume and merge (merge ignores "shard").
const std::vector<std::string>& identity_keys() {
  static const std::vector<std::string> keys{"method",        "ablations",          "perception", "seed",
                                             "max_steps",     "success_distance_m", "realtime",   "shard",
                                             "episodes_hash", "config_hash",        "control",    "max_time_s"};
  return keys;
}

/// A run.json identity value; directories written before --control existed
/// were discrete runs without a time budget.
nlohmann::json identity_value(const nlohmann::json& run, const std::string& key) {
  if (run.contains(key)) return run[key];
  if (key == "control") return "discrete";
  return nlohmann::json();
}

std::atomic<int> g_interrupts{0};
extern "C" void on_sigint(int) { g_interrupts.fetch_add(1); }

PerceptionPreset parse_perception(const std::string& name) {
  if (name == "perfect") return PerceptionPreset::Perfect;
  if (name == "paper") return PerceptionPreset::Paper;
  if (name == "harsh") return PerceptionPreset::Harsh;
  throw InputError("--perception: unknown preset \"" + name + "\" (known: perfect, paper, harsh)");
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

template <typename Range>
std::vector<std::string> to_strings(const Range& r) {
  std::vector<std::string> out;
  for (const auto& s : r) out.emplace_back(s);
  return out;
}

/// One line appended and flushed; throws on a write error (disk full).
void append_line(std::FILE* f, const std::string& line, const fs::path& path) {
  std::string bytes = line;
  bytes.push_back('\n');
  if (std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size() || std::fflush(f) != 0)
    throw std::runtime_error(path.string() + ": write failed");
}

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

File open_append(const fs::path& path) {
  File f(std::fopen(path.string().c_str(), "ab"));
  if (!f) throw InputError(path.string() + ": cannot open for appending");
  return f;
}

/// Running totals and the progress display.
class Progress {
 public:
  Progress(size_t total, bool quiet) : total_(total), quiet_(quiet), tty_(::isatty(::fileno(stdout)) != 0) {}
  void add_prior(const EpisodeRecord& r) {
    ++done_;
    success_ += r.success;
    spl_ += r.spl;
  }
  void add(const EpisodeRecord& r, double wall_s) {
    add_prior(r);
    ++finished_now_;
    if (quiet_) return;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double eta = finished_now_ ? elapsed / double(finished_now_) * double(total_ - std::min(total_, done_)) : 0;
    const double sr = done_ ? 100.0 * success_ / double(done_) : 0;
    const double spl = done_ ? 100.0 * spl_ / double(done_) : 0;
    if (tty_) {
      const int width = 28;
      const int filled = total_ ? int(double(width) * double(done_) / double(total_)) : width;
      std::string bar(size_t(std::min(filled, width)), '=');
      if (filled < width) bar += '>' + std::string(size_t(width - filled - 1), ' ');
      std::printf("\r[%s] %zu/%zu  SR %5.1f%%  SPL %5.1f%%  ETA %-8s", bar.c_str(), done_, total_, sr, spl,
                  format_duration(eta).c_str());
      if (done_ >= total_) std::printf("\n");
    } else {
      std::printf("[%zu/%zu] episode %s %s %s: %s%s spl=%.3f steps=%d (%.1f s) | SR %.1f%% SPL %.1f%% ETA %s\n", done_,
                  total_, r.episode_id.c_str(), r.scene_id.c_str(), r.object_category.c_str(),
                  r.success ? "success" : "failure", r.success ? "" : (" (" + r.failure + ")").c_str(), r.spl, r.steps,
                  wall_s, sr, spl, format_duration(eta).c_str());
    }
    std::fflush(stdout);
  }
  void finish_line() {
    if (!quiet_ && tty_ && done_ < total_) std::printf("\n");
  }

 private:
  size_t total_;
  bool quiet_, tty_;
  size_t done_ = 0, finished_now_ = 0;
  double success_ = 0, spl_ = 0;
  Clock::time_point start_ = Clock::now();
};

/// Writes results.jsonl in episode order: finished episodes wait in a buffer
/// until every earlier pending episode is written, so the file is always a
/// prefix of the final one. journal.jsonl and timings.jsonl get every
/// episode as soon as it finishes.
class ResultSink {
 public:
  ResultSink(const fs::path& dir, std::vector<int64_t> order, Progress& progress)
      : dir_(dir),
        results_(open_append(dir / kResults)),
        timings_(open_append(dir / kTimings)),
        journal_(open_append(dir / kJournal)),
        order_(std::move(order)),
        progress_(progress) {}

  /// An episode finished earlier whose line is reused (journal).
  void preload(int64_t index, const std::string& line, const EpisodeRecord& record) {
    std::lock_guard lock(mutex_);
    buffered_[index] = line;
    progress_.add_prior(record);
    drain();
  }

  void finished(const EpisodeOutcome& o) {
    std::lock_guard lock(mutex_);
    const std::string line = to_json_line(o.record);
    append_line(timings_.get(), to_json_line(o.timing), dir_ / kTimings);
    append_line(journal_.get(), line, dir_ / kJournal);
    buffered_[o.record.index] = line;
    drain();
    progress_.add(o.record, o.timing.wall_s);
  }

  [[nodiscard]] size_t written() const { return next_; }

 private:
  void drain() {
    while (next_ < order_.size()) {
      const auto it = buffered_.find(order_[next_]);
      if (it == buffered_.end()) break;
      append_line(results_.get(), it->second, dir_ / kResults);
      buffered_.erase(it);
      ++next_;
    }
  }

  fs::path dir_;
  File results_, timings_, journal_;
  std::vector<int64_t> order_;
  size_t next_ = 0;
  std::map<int64_t, std::string> buffered_;
  Progress& progress_;
  std::mutex mutex_;
};

fs::path default_out_dir(const std::string& label, const std::string& perception) {
  const fs::path base = fs::path("results") / (label + "-" + perception);
  std::error_code ec;
  for (int i = 1;; ++i) {
    fs::path p = i == 1 ? base : fs::path(base.string() + "-" + std::to_string(i));
    if (!fs::exists(p / kResults, ec) && !fs::exists(p / kRunJson, ec)) return p;
  }
}

nlohmann::json read_json_file(const fs::path& path) {
  const std::string text = read_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path.string() + ": malformed JSON (" + std::string(e.what()) + ")");
  }
}

RunDescription description_from_run_json(const nlohmann::json& run, size_t expected) {
  RunDescription d;
  d.method_label = run.value("method_label", "");
  d.method = run.value("method", "");
  d.ablations = run.value("ablations", std::vector<std::string>{});
  d.perception = run.value("perception", "");
  d.seed = run.value("seed", uint64_t(0));
  d.max_steps = run.value("max_steps", 500);
  d.success_distance_m = run.value("success_distance_m", 0.2);
  d.episodes_hash = run.value("episodes_hash", "");
  d.config_hash = run.value("config_hash", "");
  d.episodes_expected = expected;
  d.control = run.value("control", "discrete");
  d.max_time_s = run.value("max_time_s", 300.0);
  return d;
}

/// Loads the scenes of the selected episodes on up to `jobs` threads (the
/// cache keeps them for the episodes). Rethrows the first failure in episode
/// order, so the message does not depend on thread timing.
void preload_scenes(sim::SceneCache& cache, const sim::ObjectNavDataset& dataset, const std::vector<int64_t>& selected,
                    int jobs) {
  std::vector<std::string> scene_ids;
  std::set<std::string> seen;
  for (int64_t i : selected) {
    const std::string& id = dataset.episodes[size_t(i)].scene_id;
    if (seen.insert(id).second) scene_ids.push_back(id);
  }
  std::vector<std::exception_ptr> errors(scene_ids.size());
  std::atomic<size_t> next{0};
  auto load = [&] {
    for (size_t s = next.fetch_add(1); s < scene_ids.size(); s = next.fetch_add(1)) {
      try {
        (void)cache.get(scene_ids[s]);
      } catch (...) {
        errors[s] = std::current_exception();
      }
    }
  };
  const size_t n_threads = std::min(scene_ids.size(), size_t(std::max(1, jobs)));
  std::vector<std::thread> threads;
  threads.reserve(n_threads);
  for (size_t t = 1; t < n_threads; ++t) threads.emplace_back(load);
  load();
  for (std::thread& th : threads) th.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

/// Ids of the episodes whose category also has an instance on the start floor.
std::set<std::string> start_floor_instance_ids(const sim::ObjectNavDataset& dataset) {
  std::set<std::string> ids;
  for (const sim::ObjectNavEpisode& ep : dataset.episodes)
    if (sim::category_on_start_floor(dataset, ep)) ids.insert(ep.episode_id);
  return ids;
}

/// The same, from the episode file a run.json names, when that file is still
/// there with the bytes the run used; otherwise none (the summary then has no
/// cross_other_floors_only split).
std::optional<std::set<std::string>> start_floor_instance_ids(const nlohmann::json& run) {
  const std::string path = run.value("episodes_file", "");
  std::error_code ec;
  if (path.empty() || !fs::is_regular_file(path, ec)) return std::nullopt;
  try {
    if (hex64(fnv1a64(read_file(path))) != run.value("episodes_hash", "")) return std::nullopt;
    return start_floor_instance_ids(sim::read_objectnav_dataset(path));
  } catch (const InputError&) {
    return std::nullopt;
  }
}

void write_summary_files(const fs::path& dir, const ojson& summary) {
  write_file_atomic(dir / "summary.json", summary.dump(2) + "\n");
  write_file_atomic(dir / "summary.md", summary_markdown(summary));
}

}  // namespace

void parse_shard(const std::string& text, int& index, int& count) {
  const size_t slash = text.find('/');
  bool ok = slash != std::string::npos && slash > 0 && slash + 1 < text.size();
  long k = 0, n = 0;
  if (ok) {
    try {
      size_t a = 0, b = 0;
      k = std::stol(text.substr(0, slash), &a);
      n = std::stol(text.substr(slash + 1), &b);
      ok = a == slash && b == text.size() - slash - 1;
    } catch (...) {
      ok = false;
    }
  }
  if (!ok || n < 1 || k < 0 || k >= n) throw InputError("--shard: expected K/N with 0 <= K < N (got \"" + text + "\")");
  index = int(k);
  count = int(n);
}

/// The episode file and the scenes directory of a run, checked.
struct InputPaths {
  fs::path episodes;
  fs::path scenes_dir;
};
InputPaths input_paths(const RunOptions& opt) {
  fs::path episodes_path = opt.episodes_path;
  if (episodes_path.empty()) {
    const fs::path data = find_data_dir();
    if (data.empty()) {
      std::string tried;
      for (const fs::path& p : data_dir_candidates()) tried += "\n  " + p.string();
      throw InputError("the bundled benchmark (benchmark/default/episodes.json.gz) was not found; tried:" + tried +
                       "\nset TRAVEXPLORER_DATA_DIR or pass --episodes FILE");
    }
    episodes_path = data / "benchmark" / "default" / "episodes.json.gz";
  }
  std::error_code ec;
  if (!fs::is_regular_file(episodes_path, ec)) throw InputError(episodes_path.string() + ": episode file not found");
  fs::path scenes_dir = opt.scenes_dir;
  if (scenes_dir.empty()) {
    const fs::path beside = episodes_path.parent_path() / "scenes";
    scenes_dir = fs::is_directory(beside, ec) ? beside : episodes_path.parent_path();
    if (scenes_dir.empty()) scenes_dir = ".";
  } else if (!fs::is_directory(scenes_dir, ec)) {
    throw InputError(scenes_dir.string() + ": --scenes-dir: not a directory");
  }
  return {episodes_path, scenes_dir};
}

/// Where the explorer config came from, for messages.
std::string config_source(const RunOptions& opt) {
  return opt.config_path.empty() ? std::string("explorer config") : opt.config_path;
}

/// The explorer config of a run: the file or the defaults, the method and
/// its ablations, the runner's settings; with the run's label and step cap.
struct RunMethod {
  ExplorerConfig config;
  std::vector<std::string> ablations;  ///< canonical order, no duplicates
  std::string label;                   ///< method+ablation+...
  int max_steps = 0;
};
RunMethod run_method(const RunOptions& opt, bool continuous) {
  RunMethod m;
  const auto methods = to_strings(explorer_methods());
  if (std::find(methods.begin(), methods.end(), opt.method) == methods.end())
    throw InputError("--method: unknown method \"" + opt.method + "\" (known: " + join(methods, ", ") + ")");
  const auto known_ablations = to_strings(explorer_ablations());
  for (const std::string& a : opt.ablations)
    if (std::find(known_ablations.begin(), known_ablations.end(), a) == known_ablations.end())
      throw InputError("--" + a + ": unknown ablation (known: " + join(known_ablations, ", ") + ")");
  for (const std::string& a : known_ablations)
    if (std::find(opt.ablations.begin(), opt.ablations.end(), a) != opt.ablations.end()) m.ablations.push_back(a);

  ExplorerConfig& config = m.config;
  if (!opt.config_path.empty()) config = load_explorer_config(opt.config_path);
  apply_method(config, opt.method);
  for (const std::string& a : m.ablations) apply_ablation(config, a);
  // Iterations, not the clock, bound the solvers (ATSP, L-BFGS) unless --realtime.
  if (!opt.realtime) config.behaviour.deterministic = true;
  config.control.mode = continuous ? ExplorerControlMode::Continuous : ExplorerControlMode::Discrete;
  // The simulator's agent moves forward and turns (Agent::step_velocity has no v_y).
  if (continuous) config.control.continuous.tracker.holonomic = false;
  // The step cap: discrete --max-steps; continuous the time budget unless --max-steps is given.
  const sim::AgentConfig default_agent;
  m.max_steps = continuous && !opt.max_steps_given
                    ? int(std::floor(opt.max_time_s / default_agent.control_period_s + 1e-6))
                    : opt.max_steps;
  if (Validation issue = config.validate()) throw InputError(config_source(opt) + ": " + issue->what());
  m.label = opt.method;
  for (const std::string& a : m.ablations) m.label += "+" + a;
  return m;
}

/// Refuses an --out that holds another run's results (or, with --resume, a
/// run with other parameters), clears it with --force, and writes run.json
/// and config.yaml.
void prepare_output_dir(const RunOptions& opt, const fs::path& out, const ojson& run, const std::string& config_yaml) {
  std::error_code ec;
  const bool has_results = fs::exists(out / kResults, ec) || fs::exists(out / kJournal, ec);
  if (has_results && !opt.resume && !opt.force)
    throw InputError((out / kResults).string() +
                     ": the output directory already holds results; pass --resume to continue that run, "
                     "--force to start over, or another --out");
  if (opt.resume && fs::exists(out / kRunJson, ec)) {
    const nlohmann::json before = read_json_file(out / kRunJson);
    for (const std::string& key : identity_keys()) {
      const nlohmann::json was = identity_value(before, key);
      const nlohmann::json now = identity_value(nlohmann::json::parse(run.dump()), key);
      if (was != now)
        throw InputError((out / kRunJson).string() + ": " + key + ": the run in this directory used " + was.dump() +
                         ", this one " + now.dump() + "; --resume needs the same parameters (or use another --out)");
    }
  } else if (opt.resume && has_results) {
    throw InputError((out / kRunJson).string() + ": missing; cannot check that --resume continues the same run");
  }
  if (opt.force && !opt.resume) {
    for (const char* name : {kResults, kTimings, kJournal, "summary.json", "summary.md"}) fs::remove(out / name, ec);
  }
  write_file_atomic(out / kRunJson, run.dump(2) + "\n");
  write_file_atomic(out / "config.yaml", config_yaml);
}

/// With --resume: the finished episodes in --out (partial last lines cut
/// off), each checked against the episode file.
struct PriorResults {
  std::vector<EpisodeRecord> records;
  std::set<int64_t> done;  ///< their indices
};
PriorResults prior_results(const RunOptions& opt, const fs::path& out, const sim::ObjectNavDataset& dataset,
                           const fs::path& episodes_path) {
  PriorResults p;
  if (!opt.resume) return p;
  std::map<std::string, int64_t> index_of_id;
  for (size_t i = 0; i < dataset.episodes.size(); ++i) index_of_id[dataset.episodes[i].episode_id] = int64_t(i);
  p.records = read_results(out / kResults, /*truncate_partial=*/true);
  cut_partial_line(out / kTimings);
  cut_partial_line(out / kJournal);
  for (const EpisodeRecord& r : p.records) {
    const auto it = index_of_id.find(r.episode_id);
    if (it == index_of_id.end() || it->second != r.index)
      throw InputError((out / kResults).string() + ": episode " + r.episode_id + " is not episode " +
                       std::to_string(r.index) + " of " + episodes_path.string());
    p.done.insert(r.index);
  }
  return p;
}

/// Every selected-or-not episode's id, category, goals and scene file, checked
/// before anything is written (InputError naming the file and episode field).
void check_episodes(const sim::ObjectNavDataset& dataset, const fs::path& episodes_path, const fs::path& scenes_dir) {
  std::error_code ec;
  std::set<std::string> ids, scenes_checked;
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    const sim::ObjectNavEpisode& ep = dataset.episodes[i];
    const std::string where = episodes_path.string() + ": episodes[" + std::to_string(i) + "]";
    if (ep.episode_id.empty()) throw InputError(where + ".episode_id: empty");
    if (!ids.insert(ep.episode_id).second)
      throw InputError(where + ".episode_id: duplicate id \"" + ep.episode_id + "\"");
    if (ep.object_category.empty()) throw InputError(where + ".object_category: empty");
    try {
      const auto& goals = sim::episode_goals(dataset, ep);
      if (goals.empty()) throw InputError("no goals for category \"" + ep.object_category + "\" in " + ep.scene_id);
    } catch (const InputError& e) {
      throw InputError(where + ".object_category: " + e.what());
    }
    if (scenes_checked.insert(ep.scene_id).second) {
      const fs::path scene = sim::resolve_scene_path(ep.scene_id, scenes_dir.string());
      if (!fs::is_regular_file(scene, ec))
        throw InputError(where + ".scene_id: scene file " + scene.string() + " not found (scenes dir " +
                         scenes_dir.string() + ")");
    }
  }
}

/// run.json's record of a run: inputs with their hashes, method, perception
/// and selection.
ojson run_record(const RunOptions& opt, const InputPaths& paths, const std::string& episodes_bytes,
                 const std::string& config_yaml, const RunMethod& method, size_t episodes_total,
                 size_t episodes_selected) {
  ojson run;
  run["tool"] = "travexplorer-sim";
  run["episodes_file"] = fs::absolute(paths.episodes).lexically_normal().string();
  run["episodes_hash"] = hex64(fnv1a64(episodes_bytes));
  run["scenes_dir"] = fs::absolute(paths.scenes_dir).lexically_normal().string();
  run["config_file"] = opt.config_path.empty() ? "" : fs::absolute(opt.config_path).lexically_normal().string();
  run["config_hash"] = hex64(fnv1a64(config_yaml));
  run["method"] = opt.method;
  run["ablations"] = method.ablations;
  run["method_label"] = method.label;
  run["perception"] = opt.perception;
  run["seed"] = opt.seed;
  run["max_steps"] = method.max_steps;
  run["success_distance_m"] = sim::MetricsConfig{}.success_distance_m;
  run["realtime"] = opt.realtime;
  run["shard"] = std::to_string(opt.shard_index) + "/" + std::to_string(opt.shard_count);
  run["episodes_total"] = episodes_total;
  run["episodes_selected"] = episodes_selected;
  run["limit"] = opt.limit;
  run["control"] = opt.control;
  if (opt.control == "continuous") run["max_time_s"] = opt.max_time_s;
  return run;
}

/// What the episode workers did: episodes finished, and the first error.
struct WorkerResult {
  size_t ran = 0;
  std::exception_ptr first_error;
};

/// Runs `tasks` on `jobs` threads, each episode's outcome into `sink`. Ctrl-C
/// once lets the running episodes finish; twice abandons them.
WorkerResult run_workers(const std::vector<EpisodeTask>& tasks, const EpisodeSettings& settings, sim::SceneCache& cache,
                         ResultSink& sink, int jobs) {
  std::atomic<size_t> next{0};
  std::atomic<bool> stop_picking{false}, cancel{false};
  std::atomic<size_t> ran{0};
  std::mutex error_mutex;
  std::exception_ptr first_error;
  g_interrupts.store(0);
  auto* previous_handler = std::signal(SIGINT, on_sigint);

  auto worker = [&] {
    while (!stop_picking.load()) {
      const size_t t = next.fetch_add(1);
      if (t >= tasks.size()) break;
      try {
        const sim::LoadedScene& scene = cache.get(tasks[t].episode->scene_id);
        const EpisodeOutcome o = run_episode(settings, scene, tasks[t], &cancel);
        if (o.cancelled) break;
        sink.finished(o);
        ran.fetch_add(1);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!first_error) first_error = std::current_exception();
        stop_picking.store(true);
      }
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(size_t(jobs));
  for (int i = 0; i < jobs; ++i) threads.emplace_back(worker);
  // Ctrl-C once: finish the running episodes; twice: abandon them.
  std::atomic<bool> all_done{false};
  std::thread watcher([&] {
    while (!all_done.load()) {
      const int n = g_interrupts.load();
      if (n >= 1) stop_picking.store(true);
      if (n >= 2) cancel.store(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  for (std::thread& th : threads) th.join();
  all_done.store(true);
  watcher.join();
  std::signal(SIGINT, previous_handler);
  return {ran.load(), first_error};
}

/// The pending episodes to run: those the journal of an interrupted run
/// (--resume) holds finished go to `sink` and count in `reused`.
std::vector<EpisodeTask> tasks_to_run(const RunOptions& opt, const fs::path& out, const sim::ObjectNavDataset& dataset,
                                      const std::vector<int64_t>& pending, ResultSink& sink, size_t& reused) {
  std::vector<EpisodeTask> tasks;
  const std::map<std::string, std::string> journal =
      opt.resume ? read_journal(out / kJournal) : std::map<std::string, std::string>{};
  for (int64_t i : pending) {
    const sim::ObjectNavEpisode& ep = dataset.episodes[size_t(i)];
    const auto it = journal.find(ep.episode_id);
    if (it != journal.end()) {
      const EpisodeRecord r = parse_record(it->second, (out / kJournal).string());
      if (r.index == i) {
        sink.preload(i, it->second, r);
        ++reused;
        continue;
      }
    }
    tasks.push_back({i, &ep, &sim::episode_goals(dataset, ep)});
  }
  return tasks;
}

/// What every episode of the run shares.
EpisodeSettings episode_settings(const RunOptions& opt, const RunMethod& method, PerceptionPreset perception,
                                 const fs::path& out, const sim::SceneCacheConfig& cache_config) {
  EpisodeSettings settings;
  settings.explorer = method.config;
  settings.method_label = method.label;
  settings.perception = perception;
  settings.seed = opt.seed;
  settings.metrics.max_steps = method.max_steps;
  settings.max_time_s = opt.max_time_s;
  settings.pictures = opt.pictures;
  settings.video = opt.video;
  settings.out_dir = out;
  settings.agent = cache_config.agent;  // the body the episodes were generated for
  settings.floor_to_floor_m = cache_config.import.floor_to_floor_m;
  return settings;
}

RunReport run_benchmark(const RunOptions& opt) {
  // ---- Inputs (all checked before anything is written). ----
  const InputPaths paths = input_paths(opt);
  const fs::path& episodes_path = paths.episodes;
  const fs::path& scenes_dir = paths.scenes_dir;
  std::error_code ec;
  if (opt.jobs < 0) throw InputError("--jobs: must be >= 1 (got " + std::to_string(opt.jobs) + ")");
  if (opt.max_steps < 1) throw InputError("--max-steps: must be >= 1 (got " + std::to_string(opt.max_steps) + ")");
  if (opt.control != "discrete" && opt.control != "continuous")
    throw InputError("--control: expected discrete or continuous (got \"" + opt.control + "\")");
  const bool continuous = opt.control == "continuous";
  if (!(opt.max_time_s > 0) || !std::isfinite(opt.max_time_s))
    throw InputError("--max-time-s: must be a time > 0 (got " + std::to_string(opt.max_time_s) + ")");
  const PerceptionPreset perception = parse_perception(opt.perception);
  const RunMethod method = run_method(opt, continuous);
  const ExplorerConfig& config = method.config;
  const std::string& label = method.label;
  const std::string config_yaml = to_yaml(config);

  const std::string episodes_bytes = read_file(episodes_path);
  const sim::ObjectNavDataset dataset = sim::read_objectnav_dataset(episodes_path.string());
  if (dataset.episodes.empty()) throw InputError(episodes_path.string() + ": episodes: no episodes");
  check_episodes(dataset, episodes_path, scenes_dir);

  // Ground-truth settings recorded by the generator (NavGraph resolution, agent body).
  const sim::SceneCacheConfig cache_config = [&] {
    try {
      return sim::scene_cache_config(dataset, scenes_dir.string());
    } catch (const InputError& e) {  // the record names the key, not the file it came from
      throw InputError(episodes_path.string() + ": " + e.what());
    }
  }();

  // The explorer's body is the simulated robot's.
  if (Validation issue = sim::body_mismatch(config.robot, cache_config.agent.body))
    throw InputError(config_source(opt) + ": " + issue->what() + " (" + episodes_path.string() + ")");

  // Episode selection: shard, then limit.
  std::vector<int64_t> selected;
  for (size_t i = 0; i < dataset.episodes.size(); ++i)
    if (int(i % size_t(opt.shard_count)) == opt.shard_index) selected.push_back(int64_t(i));
  if (opt.limit >= 0 && size_t(opt.limit) < selected.size()) selected.resize(size_t(opt.limit));

  // ---- Scenes: every selected one is loaded before --out is touched, so a
  // corrupt mesh or semantic table is an InputError with nothing written. ----
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  sim::SceneCache cache(&dataset, cache_config);
  preload_scenes(cache, dataset, selected, opt.jobs > 0 ? opt.jobs : hw);

  // ---- Output directory. ----
  const fs::path out = opt.out_dir.empty() ? default_out_dir(continuous ? label + "-continuous" : label, opt.perception)
                                           : fs::path(opt.out_dir);
  fs::create_directories(out, ec);
  if (!fs::is_directory(out, ec)) throw InputError(out.string() + ": --out: cannot create the output directory");
  if (::access(out.c_str(), W_OK) != 0) throw InputError(out.string() + ": --out: directory is not writable");

  const ojson run =
      run_record(opt, paths, episodes_bytes, config_yaml, method, dataset.episodes.size(), selected.size());

  prepare_output_dir(opt, out, run, config_yaml);

  // ---- Resume: what is already finished. ----
  const PriorResults prior_run = prior_results(opt, out, dataset, episodes_path);
  const std::vector<EpisodeRecord>& prior = prior_run.records;
  const std::set<int64_t>& done = prior_run.done;
  std::vector<int64_t> pending;
  for (int64_t i : selected)
    if (!done.count(i)) pending.push_back(i);

  Progress progress(selected.size(), opt.quiet);
  for (const EpisodeRecord& r : prior)
    if (std::binary_search(selected.begin(), selected.end(), r.index)) progress.add_prior(r);
  ResultSink sink(out, pending, progress);

  RunReport report;
  report.out_dir = out;
  report.episodes_selected = selected.size();
  report.episodes_reused = selected.size() - pending.size();

  const std::vector<EpisodeTask> tasks = tasks_to_run(opt, out, dataset, pending, sink, report.episodes_reused);

  // ---- Episodes on worker threads. ----
  const EpisodeSettings settings = episode_settings(opt, method, perception, out, cache_config);

  const int jobs = std::max(1, std::min(opt.jobs > 0 ? opt.jobs : hw, int(std::max<size_t>(1, tasks.size()))));
  if (!sim::cpu_renders_reference_bytes())
    std::fprintf(stderr,
                 "travexplorer-sim: note: this CPU lacks AVX2/FMA; its images and results are reproducible here "
                 "but may differ from those of AVX2 machines (docs/simulator.md, \"Same bytes on every machine\")\n");
  if (!opt.quiet) {
    std::printf(
        "travexplorer-sim: %s, %s perception: %zu episodes selected, %zu to run, %zu finished earlier; "
        "%d jobs; results in %s\n",
        label.c_str(), opt.perception.c_str(), selected.size(), tasks.size(), report.episodes_reused, jobs,
        out.string().c_str());
    std::fflush(stdout);
  }
  const WorkerResult workers = run_workers(tasks, settings, cache, sink, jobs);
  progress.finish_line();
  report.episodes_run = workers.ran;
  report.interrupted = g_interrupts.load() > 0;

  // ---- Summary from the files (the same whether resumed, merged or not). ----
  const std::vector<EpisodeRecord> records = read_results(out / kResults);
  const auto timings = read_timings(out / kTimings);
  const std::set<std::string> alternatives = start_floor_instance_ids(dataset);
  report.summary = make_summary(records, timings, description_from_run_json(run, selected.size()), &alternatives);
  write_summary_files(out, report.summary);
  if (workers.first_error) std::rethrow_exception(workers.first_error);
  if (report.summary.value("complete", false) && sink.written() == pending.size()) fs::remove(out / kJournal, ec);
  return report;
}

ojson merge_results(const std::vector<fs::path>& dirs, const fs::path& out_dir) {
  if (dirs.empty()) throw InputError("merge: no result directories given");
  nlohmann::json first_run;
  std::map<int64_t, std::pair<std::string, EpisodeRecord>> by_index;  // line, record
  std::map<std::string, EpisodeTiming> timings;
  size_t expected = 0;
  std::set<std::string> shards;
  std::set<int> shard_indices;
  int merge_count = 1;
  for (const fs::path& dir : dirs) {
    const nlohmann::json run = read_json_file(dir / kRunJson);
    if (first_run.is_null()) {
      first_run = run;
    } else {
      for (const std::string& key : identity_keys()) {
        if (key == "shard") continue;
        if (identity_value(run, key) != identity_value(first_run, key))
          throw InputError((dir / kRunJson).string() + ": " + key + ": differs from " +
                           (dirs.front() / kRunJson).string() + " (" + identity_value(run, key).dump() + " vs " +
                           identity_value(first_run, key).dump() + "); only shards of one run merge");
      }
    }
    const std::string shard = run.value("shard", "0/1");
    int shard_index = 0, shard_count = 1;
    try {
      parse_shard(shard, shard_index, shard_count);
    } catch (const InputError&) {
      throw InputError((dir / kRunJson).string() + ": shard: expected K/N with 0 <= K < N (got \"" + shard + "\")");
    }
    if (shards.empty()) {
      merge_count = shard_count;
    } else if (shard_count != merge_count) {
      throw InputError((dir / kRunJson).string() + ": shard: " + shard + " is a shard of " +
                       std::to_string(shard_count) + ", " + (dirs.front() / kRunJson).string() + " one of " +
                       std::to_string(merge_count) + "; only the shards of one --shard K/N split merge");
    }
    if (!shards.insert(shard).second)
      throw InputError((dir / kRunJson).string() + ": shard: " + shard + " given twice");
    shard_indices.insert(shard_index);
    expected += run.value("episodes_selected", size_t(0));
    for (const EpisodeRecord& r : read_results(dir / kResults)) {
      const std::string line = to_json_line(r);
      const auto [it, inserted] = by_index.emplace(r.index, std::make_pair(line, r));
      if (!inserted && it->second.first != line)
        throw InputError((dir / kResults).string() + ": episode " + r.episode_id + " disagrees with another directory");
    }
    for (auto& [id, t] : read_timings(dir / kTimings)) timings[id] = t;
  }
  // Every shard of the split, exactly once (duplicates were refused above).
  if (int(shard_indices.size()) != merge_count) {
    std::string missing;
    int n_missing = 0;
    for (int k = 0; k < merge_count; ++k)
      if (!shard_indices.count(k)) {
        missing += (n_missing++ ? ", " : "") + std::to_string(k) + "/" + std::to_string(merge_count);
      }
    throw InputError("merge: incomplete: shard" + std::string(n_missing > 1 ? "s " : " ") + missing + " missing (" +
                     std::to_string(shard_indices.size()) + " of " + std::to_string(merge_count) +
                     " shards given); merge needs every shard K/" + std::to_string(merge_count) + ", K = 0.." +
                     std::to_string(merge_count - 1));
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir, ec))
    throw InputError(out_dir.string() + ": --out: cannot create the output directory");
  std::string results, timing_lines;
  std::vector<EpisodeRecord> records;
  for (const auto& [index, entry] : by_index) {
    results += entry.first + "\n";
    records.push_back(entry.second);
    if (const auto it = timings.find(entry.second.episode_id); it != timings.end())
      timing_lines += to_json_line(it->second) + "\n";
  }
  ojson run = first_run;
  run["shard"] = "0/1";
  run["merged_from"] = nlohmann::json::array();
  for (const fs::path& d : dirs) run["merged_from"].push_back(fs::absolute(d).lexically_normal().string());
  run["episodes_selected"] = expected;
  write_file_atomic(out_dir / kRunJson, run.dump(2) + "\n");
  write_file_atomic(out_dir / kResults, results);
  write_file_atomic(out_dir / kTimings, timing_lines);
  const std::optional<std::set<std::string>> alternatives = start_floor_instance_ids(first_run);
  ojson summary = make_summary(records, timings, description_from_run_json(first_run, expected),
                               alternatives ? &*alternatives : nullptr);
  write_summary_files(out_dir, summary);
  return summary;
}

namespace {

/// The name `compare` shows for a directory: its last component.
std::string directory_name(const fs::path& dir) {
  const fs::path normal = dir.lexically_normal();
  std::string name = normal.filename().string();
  if (name.empty() || name == ".") name = normal.parent_path().filename().string();
  return name;
}

std::vector<sim::EpisodeOutcome> outcomes_of(const fs::path& results) {
  std::vector<sim::EpisodeOutcome> out;
  for (const EpisodeRecord& r : read_results(results)) {
    sim::EpisodeOutcome o;
    o.episode_id = r.episode_id;
    o.scene_id = r.scene_id;
    o.object_category = r.object_category;
    o.geodesic_distance_m = r.geodesic_distance_m;
    o.cross_floor = r.cross_floor;
    o.direction = r.direction;
    o.start_floor = r.start_floor;
    o.goal_floor = r.goal_floor;
    o.success = r.success;
    o.spl = r.spl;
    out.push_back(std::move(o));
  }
  if (out.empty()) throw InputError(results.string() + ": no episode results (missing or empty)");
  return out;
}

}  // namespace

std::string compare_results(const std::vector<fs::path>& dirs) {
  if (dirs.empty()) throw InputError("compare: no result directories given");
  std::vector<CompareRow> rows;
  for (const fs::path& dir : dirs) {
    CompareRow row;
    row.name = directory_name(dir);
    row.summary = read_json_file(dir / "summary.json");
    if (!row.summary.is_object() || !row.summary.contains("success_rate"))
      throw InputError((dir / "summary.json").string() + ": success_rate: missing field");
    rows.push_back(std::move(row));
  }
  return compare_markdown(rows);
}

PairedRuns paired_results(const fs::path& dir_a, const fs::path& dir_b) {
  PairedRuns runs;
  runs.name_a = directory_name(dir_a);
  runs.name_b = directory_name(dir_b);
  std::error_code ec;
  runs.run_a = fs::exists(dir_a / kRunJson, ec) ? read_json_file(dir_a / kRunJson) : nlohmann::json::object();
  runs.run_b = fs::exists(dir_b / kRunJson, ec) ? read_json_file(dir_b / kRunJson) : nlohmann::json::object();
  const std::string results_a = (dir_a / kResults).string(), results_b = (dir_b / kResults).string();
  const std::vector<sim::EpisodeOutcome> a = outcomes_of(results_a);
  const std::vector<sim::EpisodeOutcome> b = outcomes_of(results_b);
  std::optional<std::set<std::string>> alternatives = start_floor_instance_ids(runs.run_a);
  if (!alternatives) alternatives = start_floor_instance_ids(runs.run_b);
  const std::vector<sim::PairedEpisode> paired =
      sim::pair_episodes(a, results_a, b, results_b, alternatives ? &*alternatives : nullptr);
  // Same ids and records, but not necessarily the same starts: the episode files must be the same too.
  const nlohmann::json hash_a = identity_value(runs.run_a, "episodes_hash");
  const nlohmann::json hash_b = identity_value(runs.run_b, "episodes_hash");
  if (!hash_a.is_null() && !hash_b.is_null() && hash_a != hash_b)
    throw InputError((dir_a / kRunJson).string() + " and " + (dir_b / kRunJson).string() +
                     ": episodes_hash: the runs used different episode files (" + hash_a.dump() + " vs " +
                     hash_b.dump() + "); a paired comparison needs the same episodes in both runs");
  runs.episodes = paired.size();
  runs.comparison = sim::paired_comparison(paired);
  return runs;
}

size_t generate_set(const GenerateOptions& o) {
  if (o.out_dir.empty()) throw InputError("generate: --out: required");
  if (o.buildings < 1) throw InputError("--buildings: must be >= 1 (got " + std::to_string(o.buildings) + ")");
  const fs::path out = o.out_dir;
  std::error_code ec;
  if (fs::exists(out / "episodes.json.gz", ec) && !o.force)
    throw InputError((out / "episodes.json.gz").string() + ": exists; pass --force to regenerate");
  sim::BenchmarkSetConfig config;
  for (int i = 0; i < o.buildings; ++i) config.building_seeds.push_back(o.first_building_seed + uint64_t(i));
  config.episodes_per_building = o.episodes_per_building;
  config.cross_floor_fraction = o.cross_floor_fraction;
  config.building.num_floors = o.floors;
  config.scene_prefix = o.prefix;
  config.min_geodesic_m = o.min_geodesic_m;
  config.max_geodesic_m = o.max_geodesic_m;
  if (Validation issue = config.validate()) throw ConfigError(*issue);
  fs::create_directories(out / "scenes", ec);
  if (!fs::is_directory(out / "scenes", ec)) throw InputError(out.string() + ": --out: cannot create the directory");
  const sim::ObjectNavDataset dataset = sim::generate_benchmark_set(config, (out / "scenes").string(), o.seed);
  sim::write_objectnav_dataset((out / "episodes.json.gz").string(), dataset);
  return dataset.episodes.size();
}

}  // namespace travexplorer::simapp
