#include "results.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

#include "travexplorer/core/error.hpp"
#include "common.hpp"

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

namespace travexplorer::simapp {
namespace {

constexpr int kDigits = 6;

template <typename T>
T get_field(const nlohmann::json& j, const char* key, const std::string& source) {
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(source + ": " + key + ": missing field");
  try {
    return it->get<T>();
  } catch (const nlohmann::json::exception&) {
    throw InputError(source + ": " + key + ": wrong type (got " + it->dump() + ")");
  }
}

nlohmann::json parse_object(const std::string& line, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(source + ": malformed JSON (" + std::string(e.what()) + ")");
  }
  if (!j.is_object()) throw InputError(source + ": expected a JSON object");
  return j;
}

/// Complete lines of a file (each without its newline) and whether the last
/// line was cut off; the byte offset after the last newline.
struct Lines {
  std::vector<std::string> lines;
  size_t complete_bytes = 0;
  bool partial = false;
};

Lines split_lines(const std::string& bytes) {
  Lines out;
  size_t start = 0;
  while (start < bytes.size()) {
    const size_t nl = bytes.find('\n', start);
    if (nl == std::string::npos) {
      out.partial = true;
      break;
    }
    out.lines.push_back(bytes.substr(start, nl - start));
    start = nl + 1;
    out.complete_bytes = start;
  }
  return out;
}

}  // namespace

bool is_known_failure(const std::string& f) {
  return f == "none" || f == "false_positive" || f == "step_out" || f == "no_frontier" || f == "stuck";
}

std::string to_json_line(const EpisodeRecord& r) {
  ojson j;
  j["index"] = r.index;
  j["episode_id"] = r.episode_id;
  j["scene_id"] = r.scene_id;
  j["object_category"] = r.object_category;
  j["method"] = r.method;
  j["perception"] = r.perception;
  j["seed"] = r.seed;
  j["success"] = r.success;
  j["spl"] = round_to(r.spl, kDigits);
  j["soft_spl"] = round_to(r.soft_spl, kDigits);
  if (r.distance_to_goal_m && std::isfinite(*r.distance_to_goal_m))
    j["distance_to_goal"] = round_to(*r.distance_to_goal_m, kDigits);
  else
    j["distance_to_goal"] = nullptr;
  j["geodesic_distance"] = round_to(r.geodesic_distance_m, kDigits);
  j["path_length"] = round_to(r.path_length_m, kDigits);
  j["steps"] = r.steps;
  if (r.time_s) j["time_s"] = round_to(*r.time_s, kDigits);
  j["failure"] = r.failure;
  j["stop_reason"] = r.stop_reason;
  j["cross_floor"] = r.cross_floor;
  j["direction"] = r.direction;
  j["start_floor"] = r.start_floor;
  j["goal_floor"] = r.goal_floor;
  j["end_floor"] = r.end_floor;
  return j.dump();
}

EpisodeRecord parse_record(const std::string& line, const std::string& source) {
  const nlohmann::json j = parse_object(line, source);
  EpisodeRecord r;
  r.index = get_field<int64_t>(j, "index", source);
  r.episode_id = get_field<std::string>(j, "episode_id", source);
  r.scene_id = get_field<std::string>(j, "scene_id", source);
  r.object_category = get_field<std::string>(j, "object_category", source);
  r.method = get_field<std::string>(j, "method", source);
  r.perception = get_field<std::string>(j, "perception", source);
  r.seed = get_field<uint64_t>(j, "seed", source);
  r.success = get_field<bool>(j, "success", source);
  r.spl = get_field<double>(j, "spl", source);
  r.soft_spl = get_field<double>(j, "soft_spl", source);
  const auto dtg = j.find("distance_to_goal");
  if (dtg == j.end()) throw InputError(source + ": distance_to_goal: missing field");
  if (!dtg->is_null()) r.distance_to_goal_m = get_field<double>(j, "distance_to_goal", source);
  r.geodesic_distance_m = get_field<double>(j, "geodesic_distance", source);
  r.path_length_m = get_field<double>(j, "path_length", source);
  r.steps = get_field<int>(j, "steps", source);
  if (j.contains("time_s")) {
    r.time_s = get_field<double>(j, "time_s", source);
    if (!std::isfinite(*r.time_s) || *r.time_s < 0)
      throw InputError(source + ": time_s: must be a finite time >= 0 (got " + j["time_s"].dump() + ")");
  }
  r.failure = get_field<std::string>(j, "failure", source);
  if (!is_known_failure(r.failure)) throw InputError(source + ": failure: unknown category \"" + r.failure + "\"");
  r.stop_reason = get_field<std::string>(j, "stop_reason", source);
  r.cross_floor = get_field<bool>(j, "cross_floor", source);
  r.direction = get_field<std::string>(j, "direction", source);
  if (r.direction != "up" && r.direction != "down" && r.direction != "none")
    throw InputError(source + ": direction: expected up, down or none (got \"" + r.direction + "\")");
  r.start_floor = get_field<int>(j, "start_floor", source);
  r.goal_floor = get_field<int>(j, "goal_floor", source);
  r.end_floor = get_field<int>(j, "end_floor", source);
  if (r.episode_id.empty()) throw InputError(source + ": episode_id: empty");
  return r;
}

std::string to_json_line(const EpisodeTiming& t) {
  ojson j;
  j["index"] = t.index;
  j["episode_id"] = t.episode_id;
  j["steps"] = t.steps;
  j["wall_s"] = round_to(t.wall_s, 4);
  j["render_ms"] = round_to(t.render_ms, 3);
  j["explorer_ms"] = round_to(t.explorer_ms, 3);
  j["perception_ms"] = round_to(t.perception_ms, 3);
  j["step_p50_ms"] = round_to(t.step_p50_ms, 3);
  j["step_p95_ms"] = round_to(t.step_p95_ms, 3);
  ojson steps = ojson::array();
  for (double ms : t.step_ms) steps.push_back(round_to(ms, 3));
  j["step_ms"] = std::move(steps);
  ojson modules;
  for (size_t m = 0; m < kNumExplorerModules; ++m)
    modules[kExplorerModuleTimings[m].first] = round_to(t.module_ms[m], 3);
  j["module_ms"] = std::move(modules);
  return j.dump();
}

EpisodeTiming parse_timing(const std::string& line, const std::string& source) {
  const nlohmann::json j = parse_object(line, source);
  EpisodeTiming t;
  t.index = get_field<int64_t>(j, "index", source);
  t.episode_id = get_field<std::string>(j, "episode_id", source);
  t.steps = get_field<int>(j, "steps", source);
  t.wall_s = get_field<double>(j, "wall_s", source);
  t.render_ms = get_field<double>(j, "render_ms", source);
  t.explorer_ms = get_field<double>(j, "explorer_ms", source);
  t.perception_ms = get_field<double>(j, "perception_ms", source);
  t.step_p50_ms = get_field<double>(j, "step_p50_ms", source);
  t.step_p95_ms = get_field<double>(j, "step_p95_ms", source);
  t.step_ms = get_field<std::vector<double>>(j, "step_ms", source);
  if (j.contains("module_ms")) {
    const nlohmann::json& modules = j.at("module_ms");
    if (!modules.is_object()) throw InputError(source + ": module_ms: expected an object");
    for (size_t m = 0; m < kNumExplorerModules; ++m)
      if (modules.contains(kExplorerModuleTimings[m].first))
        t.module_ms[m] = get_field<double>(modules, kExplorerModuleTimings[m].first, source);
  }
  return t;
}

std::vector<EpisodeRecord> read_results(const fs::path& path, bool truncate_partial) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return {};
  const Lines lines = split_lines(read_file(path));
  std::vector<EpisodeRecord> out;
  out.reserve(lines.lines.size());
  for (size_t i = 0; i < lines.lines.size(); ++i) {
    if (lines.lines[i].empty()) continue;
    out.push_back(parse_record(lines.lines[i], path.string() + ":" + std::to_string(i + 1)));
  }
  if (lines.partial && truncate_partial) {
    fs::resize_file(path, lines.complete_bytes, ec);
    if (ec) throw InputError(path.string() + ": cannot cut off the incomplete last line (" + ec.message() + ")");
  }
  return out;
}

void cut_partial_line(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return;
  const Lines lines = split_lines(read_file(path));
  if (!lines.partial) return;
  fs::resize_file(path, lines.complete_bytes, ec);
  if (ec) throw InputError(path.string() + ": cannot cut off the incomplete last line (" + ec.message() + ")");
}

std::map<std::string, EpisodeTiming> read_timings(const fs::path& path) {
  std::map<std::string, EpisodeTiming> out;
  std::error_code ec;
  if (!fs::exists(path, ec)) return out;
  const Lines lines = split_lines(read_file(path));
  for (const auto& line : lines.lines) {
    try {
      EpisodeTiming t = parse_timing(line, path.string());
      std::string id = t.episode_id;
      out[id] = std::move(t);
    } catch (const InputError&) {
      // a line cut by a crash; the episode's timing is simply unknown
    }
  }
  return out;
}

std::map<std::string, std::string> read_journal(const fs::path& path) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (!fs::exists(path, ec)) return out;
  const Lines lines = split_lines(read_file(path));
  for (const std::string& line : lines.lines) {
    try {
      const EpisodeRecord r = parse_record(line, path.string());
      out[r.episode_id] = line;
    } catch (const InputError&) {}
  }
  return out;
}

}  // namespace travexplorer::simapp
