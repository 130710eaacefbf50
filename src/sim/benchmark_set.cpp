#include "travexplorer/sim/benchmark_set.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <set>
#include <nlohmann/json.hpp>

#include "travexplorer/sim/rng.hpp"

namespace travexplorer::sim {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string lower_extension(const fs::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

/// Episode seed of one building: independent streams per (set seed, building seed).
uint64_t episode_seed(uint64_t set_seed, uint64_t building_seed) {
  Rng rng(set_seed ^ (building_seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull));
  return rng.next_u64();
}

json building_config_json(const BuildingConfig& b) {
  json kinds = json::array();
  for (StairKind k : b.stair_kinds) kinds.push_back(to_string(k));
  return {{"num_floors", b.num_floors},
          {"floor_to_floor_m", b.floor_to_floor_m},
          {"slab_thickness_m", b.slab_thickness_m},
          {"stair_kinds", kinds},
          {"open_stair", b.open_stair},
          {"all_stairs_open", b.all_stairs_open}};
}

/// The reloaded scene must label every instance as the generator did, so the
/// goals' object ids (generator instance ids) are the loaded scene's ids.
void check_same_labels(const Scene& generated, const Scene& loaded, const std::string& path) {
  if (loaded.instances().size() != generated.instances().size())
    throw InputError(path, 0, "",
                     "reloaded scene has " + std::to_string(loaded.instances().size()) +
                         " instances, the generator made " + std::to_string(generated.instances().size()));
  for (size_t i = 0; i < generated.instances().size(); ++i)
    if (loaded.instances()[i].category != generated.instances()[i].category)
      throw InputError(path, 0, "instance " + std::to_string(i),
                       "reloaded as '" + loaded.instances()[i].category + "', generated as '" +
                           generated.instances()[i].category + "'");
  if (loaded.triangles().size() != generated.triangles().size())
    throw InputError(path, 0, "", "reloaded scene has a different triangle count");
}

}  // namespace

Validation BenchmarkSetConfig::validate() const {
  if (building_seeds.empty()) return ConfigIssue{"BenchmarkSetConfig.building_seeds", "must not be empty"};
  if (std::set<uint64_t>(building_seeds.begin(), building_seeds.end()).size() != building_seeds.size())
    return ConfigIssue{"BenchmarkSetConfig.building_seeds", "must be distinct"};
  if (auto v = building.validate()) return v;
  if (episodes_per_building < 1)
    return ConfigIssue{"BenchmarkSetConfig.episodes_per_building",
                       "must be >= 1 (got " + std::to_string(episodes_per_building) + ")"};
  if (!(cross_floor_fraction >= 0 && cross_floor_fraction <= 1))
    return ConfigIssue{"BenchmarkSetConfig.cross_floor_fraction",
                       "must be in [0, 1] (got " + std::to_string(cross_floor_fraction) + ")"};
  if (cross_floor_fraction > 0 && episodes_per_building < 2)
    return ConfigIssue{"BenchmarkSetConfig.episodes_per_building",
                       "must be >= 2 when cross_floor_fraction > 0 (one up and one down episode)"};
  if (!(min_geodesic_m >= 0 && max_geodesic_m > min_geodesic_m))
    return ConfigIssue{"BenchmarkSetConfig.max_geodesic_m", "must be > min_geodesic_m >= 0"};
  if (categories.empty()) return ConfigIssue{"BenchmarkSetConfig.categories", "must not be empty"};
  if (!(view_point_distance_m > 0)) return ConfigIssue{"BenchmarkSetConfig.view_point_distance_m", "must be > 0"};
  if (scene_prefix.empty() || scene_prefix.find_first_of("/\\") != std::string::npos)
    return ConfigIssue{"BenchmarkSetConfig.scene_prefix", "must be a non-empty file name part without '/'"};
  if (auto v = agent.validate()) return v;
  if (auto v = nav_graph.validate()) return v;
  return std::nullopt;
}

std::string benchmark_scene_name(const std::string& prefix, uint64_t seed) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%04llu", static_cast<unsigned long long>(seed));
  return prefix + buf;
}

ObjectNavDataset generate_benchmark_set(const BenchmarkSetConfig& config, const std::string& scenes_dir,
                                        uint64_t seed) {
  ensure_valid(config);
  std::error_code ec;
  fs::create_directories(scenes_dir, ec);
  if (ec) throw InputError(scenes_dir, 0, "", "cannot create the scenes directory: " + ec.message());

  ObjectNavDataset out;
  json buildings = json::array();
  bool any_multi_floor = false;
  int total_up = 0, total_down = 0;
  for (const uint64_t building_seed : config.building_seeds) {
    const Building building = generate_building(config.building, building_seed);
    const std::string name = benchmark_scene_name(config.scene_prefix, building_seed);
    const fs::path dir = fs::path(scenes_dir) / name;
    fs::create_directories(dir, ec);
    if (ec) throw InputError(dir.string(), 0, "", "cannot create the scene directory: " + ec.message());
    export_hm3d_scene(building.scene, dir.string(), name);
    std::string scene_id = name;
    scene_id.append("/").append(name).append(".glb");

    // Ground truth on the scene as a runner loads it.
    MeshImportConfig import_cfg;
    import_cfg.floor_to_floor_m = config.building.floor_to_floor_m;
    const Scene loaded = load_episode_scene(scene_id, scenes_dir, import_cfg);
    check_same_labels(building.scene, loaded, resolve_scene_path(scene_id, scenes_dir));
    const RayTracer tracer(loaded);
    const Agent agent(tracer, config.agent);
    const NavGraph graph(agent, config.nav_graph);

    const int n = config.episodes_per_building;
    const bool multi_floor = building.num_floors > 1;
    int n_cross = multi_floor ? int(std::lround(config.cross_floor_fraction * n)) : 0;
    if (multi_floor && config.cross_floor_fraction > 0) n_cross = std::clamp(n_cross, 2, n);
    const int want_up = (n_cross + 1) / 2, want_down = n_cross - want_up, want_single = n - n_cross;

    // Goals (view points) exactly as generate_episodes defines them.
    EpisodeGeneratorConfig ecfg;
    ecfg.num_episodes = 0;
    ecfg.min_geodesic_m = config.min_geodesic_m;
    ecfg.max_geodesic_m = config.max_geodesic_m;
    ecfg.view_point_distance_m = config.view_point_distance_m;
    ecfg.categories = config.categories;
    ObjectNavDataset pool = generate_episodes(building, scene_id, graph, agent, ecfg, 0);

    // Candidates per class: category index and start node.
    std::vector<std::string> cats;
    std::vector<GoalDistanceField> fields;
    for (const std::string& cat : config.categories) {
      const auto it = pool.goals_by_category.find(goals_key(scene_id, cat));
      if (it == pool.goals_by_category.end()) continue;
      cats.push_back(cat);
      fields.emplace_back(graph, it->second);
    }
    const std::vector<int> starts = start_candidates(graph, agent, main_component(graph));
    enum Class { kUp = 0, kDown = 1, kSingle = 2 };
    // candidates[class][category] = start nodes
    std::vector<std::vector<std::vector<int>>> candidates(3, std::vector<std::vector<int>>(cats.size()));
    for (size_t c = 0; c < cats.size(); ++c)
      for (const int node : starts) {
        const double d = fields[c].node_distance(node);
        if (!std::isfinite(d) || d < config.min_geodesic_m || d > config.max_geodesic_m) continue;
        const int goal_id = fields[c].closest_goal(graph.position(node));
        if (goal_id < 0) continue;
        const int start_floor = building.floor_of(graph.position(node).z());
        const int goal_floor = building.scene.instance(goal_id).floor;
        candidates[goal_floor > start_floor ? kUp : goal_floor < start_floor ? kDown : kSingle][c].push_back(node);
      }
    auto class_size = [&](int k) {
      size_t total = 0;
      for (const auto& v : candidates[size_t(k)]) total += v.size();
      return total;
    };
    if (n_cross > 0 && config.both_directions_per_building && (class_size(kUp) == 0 || class_size(kDown) == 0))
      throw InputError(dir.string(), 0, "",
                       "building seed " + std::to_string(building_seed) + " has " + std::to_string(class_size(kUp)) +
                           " up and " + std::to_string(class_size(kDown)) +
                           " down cross-floor start candidates within the geodesic range; both are needed");
    // Quotas; a class short of candidates passes its share to the others.
    int want[3] = {want_up, want_down, want_single};
    for (int k : {kUp, kDown, kSingle}) {
      const int have = int(std::min<size_t>(class_size(k), size_t(n)));
      if (want[k] > have) {
        int extra = want[k] - have;
        want[k] = have;
        for (int other : {kUp, kDown, kSingle})
          if (other != k && extra > 0) {
            const int room = int(std::min<size_t>(class_size(other), size_t(n))) - want[other];
            const int add = std::max(0, std::min(room, extra));
            want[other] += add;
            extra -= add;
          }
      }
    }
    if (want[kUp] + want[kDown] + want[kSingle] < n)
      throw InputError(dir.string(), 0, "",
                       "building seed " + std::to_string(building_seed) + " has fewer than " + std::to_string(n) +
                           " start candidates within [" + std::to_string(config.min_geodesic_m) + ", " +
                           std::to_string(config.max_geodesic_m) + "] m");
    // Draw: the classes interleaved in a random order, no start node twice.
    Rng rng(episode_seed(seed, building_seed));
    std::vector<int> order;
    for (int k : {kUp, kDown, kSingle}) order.insert(order.end(), size_t(want[k]), k);
    for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[size_t(rng.below(int(i)))]);
    int cross_up = 0, cross_down = 0, count = 0;
    double sum_geodesic = 0;
    std::set<int> used_nodes;
    for (const int k : order) {
      int c = -1, node = -1;
      while (node < 0) {
        std::vector<int> cat_choices;
        for (size_t ci = 0; ci < cats.size(); ++ci)
          if (!candidates[size_t(k)][ci].empty()) cat_choices.push_back(int(ci));
        if (cat_choices.empty()) break;  // every candidate of the class already used
        c = cat_choices[size_t(rng.below(int(cat_choices.size())))];
        std::vector<int>& nodes = candidates[size_t(k)][size_t(c)];
        const size_t pick = size_t(rng.below(int(nodes.size())));
        const int candidate = nodes[pick];
        nodes[pick] = nodes.back();
        nodes.pop_back();
        if (used_nodes.insert(candidate).second) node = candidate;
      }
      if (node < 0) continue;
      const Vec3& p = graph.position(node);
      const int goal_id = fields[size_t(c)].closest_goal(p);
      const Instance& goal = building.scene.instance(goal_id);
      ObjectNavEpisode e;
      e.episode_id = std::to_string(out.episodes.size());
      e.scene_id = scene_id;
      e.start_position = p;
      e.start_yaw_rad = rng.uniform(-std::numbers::pi, std::numbers::pi);
      e.object_category = cats[size_t(c)];
      e.geodesic_distance_m = fields[size_t(c)].node_distance(node);
      e.euclidean_distance_m = (goal.bounds.center() - p).norm();
      e.closest_goal_object_id = goal_id;
      e.start_floor = building.floor_of(p.z());
      e.goal_floor = goal.floor;
      e.building_seed = building_seed;
      if (k == kUp) ++cross_up;
      if (k == kDown) ++cross_down;
      sum_geodesic += e.geodesic_distance_m;
      ++count;
      out.episodes.push_back(std::move(e));
    }
    any_multi_floor |= multi_floor;
    total_up += cross_up;
    total_down += cross_down;
    if (count < n)
      throw InputError(dir.string(), 0, "",
                       "building seed " + std::to_string(building_seed) + " gave only " + std::to_string(count) +
                           " distinct start poses");
    for (auto& [key, goals] : pool.goals_by_category) out.goals_by_category[key] = std::move(goals);
    if (out.category_to_task_category_id.empty()) {
      out.category_to_task_category_id = pool.category_to_task_category_id;
      out.category_to_scene_annotation_category_id = pool.category_to_scene_annotation_category_id;
    }
    json stairs = json::array();
    for (const StairInfo& s : building.stairs)
      stairs.push_back({{"kind", to_string(s.kind)}, {"open", s.open}, {"lower_floor", s.lower_floor}});
    buildings.push_back({{"seed", building_seed},
                         {"scene_id", scene_id},
                         {"num_floors", building.num_floors},
                         {"stairs", stairs},
                         {"scene_hash", hex64(building.scene.hash())},
                         {"num_triangles", building.scene.triangles().size()},
                         {"nav_graph_nodes", graph.num_nodes()},
                         {"episode_seed", episode_seed(seed, building_seed)},
                         {"episodes", count},
                         {"cross_floor_up", cross_up},
                         {"cross_floor_down", cross_down},
                         {"mean_geodesic_m", count ? sum_geodesic / count : 0.0}});
  }

  if (any_multi_floor && config.cross_floor_fraction > 0 && (total_up == 0 || total_down == 0)) {
    std::string seeds;
    for (const uint64_t b : config.building_seeds) seeds += (seeds.empty() ? "" : ",") + std::to_string(b);
    throw InputError(
        scenes_dir, 0, "BenchmarkSetConfig.building_seeds",
        "buildings " + seeds + " give " + std::to_string(total_up) + " up and " + std::to_string(total_down) +
            " down cross-floor episodes; both directions are needed (other seeds or a longer max_geodesic_m)");
  }
  const json generator = {{"tool", "travexplorer::sim::generate_benchmark_set"},
                          {"seed", seed},
                          {"building_seeds", config.building_seeds},
                          {"building", building_config_json(config.building)},
                          {"episodes_per_building", config.episodes_per_building},
                          {"cross_floor_fraction", config.cross_floor_fraction},
                          {"both_directions_per_building", config.both_directions_per_building},
                          {"min_geodesic_m", config.min_geodesic_m},
                          {"max_geodesic_m", config.max_geodesic_m},
                          {"categories", config.categories},
                          {"view_point_distance_m", config.view_point_distance_m},
                          {"scene_prefix", config.scene_prefix},
                          {"agent",
                           {{"radius_m", config.agent.body.radius_m},
                            {"height_m", config.agent.body.height_m},
                            {"max_climb_m", config.agent.body.max_climb_m},
                            {"max_slope_deg", config.agent.body.max_slope_deg}}},
                          {"nav_graph",
                           {{"resolution_m", config.nav_graph.resolution_m},
                            {"max_levels", config.nav_graph.max_levels},
                            {"slope_window_m", config.nav_graph.slope_window_m}}},
                          {"buildings", buildings}};
  out.generator_json = generator.dump();
  return out;
}

std::string resolve_scene_path(const std::string& scene_id, const std::string& scenes_dir) {
  std::string id = scene_id;
  const std::string habitat_prefix = "data/scene_datasets/";
  if (id.rfind(habitat_prefix, 0) == 0) id = id.substr(habitat_prefix.size());
  const fs::path p(id);
  if (p.is_absolute() || scenes_dir.empty()) return p.lexically_normal().string();
  return (fs::path(scenes_dir) / p).lexically_normal().string();
}

Scene load_episode_scene(const std::string& scene_id, const std::string& scenes_dir, const MeshImportConfig& config) {
  if (scene_id.empty()) throw InputError("", 0, "scene_id", "empty scene id");
  const fs::path path = resolve_scene_path(scene_id, scenes_dir);
  if (!fs::is_regular_file(path))
    throw InputError(path.string(), 0, "",
                     "scene file not found (scene_id '" + scene_id + "' under scenes_dir '" + scenes_dir + "')");
  if (lower_extension(path) == ".glb") {
    const fs::path semantic = path.parent_path() / (path.stem().string() + ".semantic.glb");
    if (fs::is_regular_file(semantic)) return load_hm3d_scene(path.string(), config);
  }
  return import_scene(path.string(), config);
}

const std::vector<ObjectGoal>& episode_goals(const ObjectNavDataset& dataset, const ObjectNavEpisode& episode) {
  const std::string key = goals_key(episode.scene_id, episode.object_category);
  const auto it = dataset.goals_by_category.find(key);
  if (it == dataset.goals_by_category.end() || it->second.empty())
    throw InputError("", 0, "episode " + episode.episode_id + " (" + episode.scene_id + ")",
                     "no goals_by_category entry '" + key + "'");
  return it->second;
}

Validation SceneCacheConfig::validate() const {
  if (auto v = import.validate()) return v;
  if (auto v = agent.validate()) return v;
  if (auto v = nav_graph.validate()) return v;
  return std::nullopt;
}

SceneCacheConfig scene_cache_config(const ObjectNavDataset& dataset, const std::string& scenes_dir) {
  SceneCacheConfig cfg;
  cfg.scenes_dir = scenes_dir;
  if (dataset.generator_json.empty()) return cfg;
  const std::string where = "travexplorer_generator";
  // Typed reads: a wrong type, a non-finite number or a non-integer level
  // count is an InputError naming the key (nlohmann's value() would cast a
  // float to int, undefined behaviour for a huge value).
  auto number = [&](const json& obj, const std::string& key, double fallback) {
    if (!obj.is_object() || !obj.contains(key)) return fallback;
    const json& v = obj.at(key);
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw InputError("", 0, where + "." + key, "expected a finite number (got " + v.dump() + ")");
    return v.get<double>();
  };
  try {
    const json gen = json::parse(dataset.generator_json);
    if (gen.contains("nav_graph")) {
      const json& ng = gen.at("nav_graph");
      cfg.nav_graph.resolution_m = number(ng, "resolution_m", cfg.nav_graph.resolution_m);
      const double levels = number(ng, "max_levels", cfg.nav_graph.max_levels);
      if (levels != std::floor(levels) || std::abs(levels) > 1e6)
        throw InputError("", 0, where + ".max_levels", "expected an integer (got " + ng.at("max_levels").dump() + ")");
      cfg.nav_graph.max_levels = int(levels);
      cfg.nav_graph.slope_window_m = number(ng, "slope_window_m", cfg.nav_graph.slope_window_m);
    }
    if (gen.contains("agent")) {
      const json& ag = gen.at("agent");
      cfg.agent.body.radius_m = number(ag, "radius_m", cfg.agent.body.radius_m);
      cfg.agent.body.height_m = number(ag, "height_m", cfg.agent.body.height_m);
      cfg.agent.body.max_climb_m = number(ag, "max_climb_m", cfg.agent.body.max_climb_m);
      cfg.agent.body.max_slope_deg = number(ag, "max_slope_deg", cfg.agent.body.max_slope_deg);
    }
    if (gen.contains("building")) cfg.import.floor_to_floor_m = number(gen.at("building"), "floor_to_floor_m", 3.0);
  } catch (const json::exception& ex) {
    throw InputError("", 0, where, std::string("malformed generator record: ") + ex.what());
  }
  if (const auto issue = cfg.validate()) throw InputError("", 0, where + " (" + issue->field + ")", issue->message);
  return cfg;
}

const GoalDistanceField& LoadedScene::goal_field(const std::string& category) const {
  const auto it = goal_fields.find(category);
  if (it == goal_fields.end())
    throw InputError(path, 0, "object_category", "no goals of category '" + category + "' in scene " + scene_id);
  return it->second;
}

SceneCache::SceneCache(const ObjectNavDataset* dataset, const Config& config) : dataset_(dataset), config_(config) {
  ensure_valid(config_);
}

const LoadedScene& SceneCache::get(const std::string& scene_id) {
  Slot* slot = nullptr;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    auto& s = slots_[scene_id];
    if (!s) s = std::make_unique<Slot>();
    slot = s.get();
  }
  std::call_once(slot->once, [&] {
    auto ls = std::make_unique<LoadedScene>();
    ls->scene_id = scene_id;
    ls->path = resolve_scene_path(scene_id, config_.scenes_dir);
    ls->scene = load_episode_scene(scene_id, config_.scenes_dir, config_.import);
    ls->tracer = std::make_unique<RayTracer>(ls->scene);
    {
      const Agent agent(*ls->tracer, config_.agent);
      ls->graph = std::make_unique<NavGraph>(agent, config_.nav_graph);
    }
    if (dataset_) {
      const std::string prefix = goals_key(scene_id, "");
      for (const auto& [key, goals] : dataset_->goals_by_category) {
        if (key.size() <= prefix.size() || key.compare(0, prefix.size(), prefix) != 0) continue;
        // Snap view points by position: node indices of another graph mean nothing here.
        std::vector<ObjectGoal> snapped = goals;
        for (ObjectGoal& g : snapped)
          for (ViewPoint& vp : g.view_points) vp.node = -1;
        ls->goal_fields.emplace(key.substr(prefix.size()), GoalDistanceField(*ls->graph, snapped));
      }
    }
    slot->scene = std::move(ls);
    const std::lock_guard<std::mutex> lock(mutex_);
    ++num_loaded_;
  });
  return *slot->scene;
}

size_t SceneCache::size() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return num_loaded_;
}

}  // namespace travexplorer::sim
