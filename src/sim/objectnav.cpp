#include "travexplorer/sim/objectnav.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>
#include <type_traits>
#include <nlohmann/json.hpp>

#include "travexplorer/sim/rng.hpp"

namespace travexplorer::sim {

using nlohmann::json;

const std::vector<std::string>& hm3d_categories() {
  static const std::vector<std::string> kCategories = {"chair", "bed", "plant", "toilet", "tv_monitor", "sofa"};
  return kCategories;
}

namespace {

/// Sample points of an instance: its box centre and the centres of the six
/// faces pulled 10% inwards (so they lie on or inside the object).
std::vector<Vec3> sample_points(const Box3& b) {
  const Vec3 c = b.center(), h = 0.45 * b.sizes();
  std::vector<Vec3> pts{c};
  for (int axis = 0; axis < 3; ++axis)
    for (double s : {-1.0, 1.0}) {
      Vec3 p = c;
      p[axis] += s * h[axis];
      pts.push_back(p);
    }
  return pts;
}

double horizontal_distance_to_box(const Vec3& p, const Box3& b) {
  const double dx = std::max({0.0, b.min().x() - p.x(), p.x() - b.max().x()});
  const double dy = std::max({0.0, b.min().y() - p.y(), p.y() - b.max().y()});
  return std::hypot(dx, dy);
}

}  // namespace

std::vector<ViewPoint> compute_view_points(const NavGraph& graph, const Agent& agent, int instance_id,
                                           double max_distance_m) {
  const Scene& scene = agent.tracer().scene();
  const Instance& inst = scene.instance(instance_id);
  const Box3& b = inst.bounds;
  const std::vector<Vec3> samples = sample_points(b);
  const double cam_h = agent.config().body.camera_height_m;
  std::vector<ViewPoint> out;
  for (size_t n = 0; n < graph.num_nodes(); ++n) {
    const Vec3& p = graph.position(int(n));
    if (p.z() > b.max().z() + 0.2 || p.z() < b.min().z() - 1.5) continue;  // other storeys
    if (horizontal_distance_to_box(p, b) > max_distance_m) continue;
    const Vec3 cam = p + Vec3(0, 0, cam_h);
    int seen = 0;
    for (const Vec3& s : samples) {
      const Vec3 d = s - cam;
      const double len = d.norm();
      if (len < 1e-6) continue;
      const auto hit = agent.tracer().cast(cam, d / len, 0.0, len + 1e-3);
      if (hit && hit->instance_id == instance_id) ++seen;
    }
    if (seen == 0) continue;
    ViewPoint vp;
    vp.position = p;
    vp.node = int(n);
    vp.yaw_rad = std::atan2(b.center().y() - p.y(), b.center().x() - p.x());
    vp.iou = double(seen) / double(samples.size());
    out.push_back(vp);
  }
  return out;
}

GoalDistanceField::GoalDistanceField(const NavGraph& graph, const std::vector<ObjectGoal>& goals) : graph_(&graph) {
  std::vector<int> sources, source_goal;
  for (const ObjectGoal& g : goals)
    for (const ViewPoint& vp : g.view_points) {
      int node = vp.node;
      if (node < 0 || size_t(node) >= graph.num_nodes()) {
        const auto nn = graph.nearest_node(vp.position);
        if (!nn) continue;
        node = *nn;
      }
      sources.push_back(node);
      source_goal.push_back(g.object_id);
    }
  std::vector<int> nearest;
  dist_ = graph.distances_from(sources, &nearest);
  owner_.assign(nearest.size(), -1);
  for (size_t n = 0; n < nearest.size(); ++n)
    if (nearest[n] >= 0) owner_[n] = source_goal[nearest[n]];
}

double GoalDistanceField::distance(const Vec3& p) const {
  const auto n = graph_->nearest_node(p);
  if (!n || !std::isfinite(dist_[*n])) return NavGraph::kUnreachable;
  return dist_[*n] + (p - graph_->position(*n)).norm();
}

int GoalDistanceField::closest_goal(const Vec3& p) const {
  const auto n = graph_->nearest_node(p);
  return n ? owner_[*n] : -1;
}

ShortestPathFollower::ShortestPathFollower(const GoalDistanceField& field, double stop_distance_m, double lookahead_m)
    : field_(&field), stop_distance_m_(stop_distance_m), lookahead_m_(lookahead_m) {}

Action ShortestPathFollower::next_action(const Agent& agent) const {
  const Vec3& p = agent.state().position;
  const double d = field_->distance(p);
  if (!std::isfinite(d) || d < stop_distance_m_) return Action::kStop;
  // One-step lookahead over the 12 headings reachable by turning: take the
  // feasible forward move that lowers the geodesic distance most, preferring
  // fewer turns on ties; turn towards it one action at a time.
  const double step = agent.config().turn_step_deg * std::numbers::pi / 180.0;
  const int n_headings = int(std::lround(2 * std::numbers::pi / step));
  int best_turns = 0;
  double best_d = d - 1e-3;
  bool found = false;
  for (int k = 0; k <= n_headings / 2; ++k) {
    for (int sign : {1, -1}) {
      if (k == 0 && sign < 0) continue;
      const int turns = sign * k;
      const double yaw = agent.state().yaw_rad + turns * step;
      const auto to = agent.try_move(p, agent.config().forward_step_m * Vec3(std::cos(yaw), std::sin(yaw), 0));
      if (!to) continue;
      const double dn = field_->distance(*to);
      if (dn < best_d - 1e-6) {
        best_d = dn;
        best_turns = turns;
        found = true;
      }
    }
  }
  if (!found) {
    // No move improves: head for a waypoint down the field (rare, at tight spots).
    const NavGraph& g = field_->graph();
    const auto n = g.nearest_node(p);
    if (!n) return Action::kStop;
    int cur = *n;
    for (int k = 0; k < 64; ++k) {
      int next = -1;
      double nd = field_->node_distance(cur);
      for (const auto& [m, len] : g.neighbours(cur))
        if (field_->node_distance(m) < nd - 1e-9) {
          nd = field_->node_distance(m);
          next = m;
        }
      if (next < 0) break;
      cur = next;
      if ((g.position(cur) - p).head<2>().norm() >= lookahead_m_) break;
    }
    const Vec3 to = g.position(cur) - p;
    const double turn = std::remainder(std::atan2(to.y(), to.x()) - agent.state().yaw_rad, 2 * std::numbers::pi);
    if (turn > 0.5 * step) return Action::kTurnLeft;
    if (turn < -0.5 * step) return Action::kTurnRight;
    return Action::kMoveForward;
  }
  if (best_turns > 0) return Action::kTurnLeft;
  if (best_turns < 0) return Action::kTurnRight;
  return Action::kMoveForward;
}

std::string goals_key(const std::string& scene_id, const std::string& category) {
  const size_t slash = scene_id.find_last_of('/');
  return (slash == std::string::npos ? scene_id : scene_id.substr(slash + 1)) + "_" + category;
}

bool category_on_start_floor(const ObjectNavDataset& dataset, const ObjectNavEpisode& episode) {
  const auto it = dataset.goals_by_category.find(goals_key(episode.scene_id, episode.object_category));
  if (it == dataset.goals_by_category.end()) return false;
  return std::any_of(it->second.begin(), it->second.end(),
                     [&](const ObjectGoal& g) { return g.floor == episode.start_floor; });
}

Validation EpisodeGeneratorConfig::validate() const {
  if (num_episodes < 0) return ConfigIssue{"EpisodeGeneratorConfig.num_episodes", "must be >= 0"};
  if (!(min_geodesic_m >= 0 && max_geodesic_m > min_geodesic_m))
    return ConfigIssue{"EpisodeGeneratorConfig.max_geodesic_m", "must be > min_geodesic_m >= 0"};
  if (!(cross_floor_fraction >= 0 && cross_floor_fraction <= 1))
    return ConfigIssue{"EpisodeGeneratorConfig.cross_floor_fraction",
                       "must be in [0, 1] (got " + std::to_string(cross_floor_fraction) + ")"};
  if (!(view_point_distance_m > 0)) return ConfigIssue{"EpisodeGeneratorConfig.view_point_distance_m", "must be > 0"};
  if (categories.empty()) return ConfigIssue{"EpisodeGeneratorConfig.categories", "must not be empty"};
  if (max_attempts < 1) return ConfigIssue{"EpisodeGeneratorConfig.max_attempts", "must be >= 1"};
  return std::nullopt;
}

int main_component(const NavGraph& graph) {
  std::map<int, int> sizes;
  for (int c : graph.components()) ++sizes[c];
  int component = -1, best = 0;
  for (const auto& [c, n] : sizes)
    if (n > best) {
      best = n;
      component = c;
    }
  return component;
}

std::vector<int> start_candidates(const NavGraph& graph, const Agent& agent, int component) {
  const Scene& scene = agent.tracer().scene();
  std::vector<int> starts;
  for (size_t n = 0; n < graph.num_nodes(); ++n) {
    if (graph.components()[n] != component) continue;
    const Vec3& p = graph.position(int(n));
    const auto hit = agent.tracer().cast(p + Vec3(0, 0, 0.05), Vec3(0, 0, -1), 0.0, 0.1);
    if (!hit) continue;
    const std::string& c = scene.instance(hit->instance_id).category;
    if (c == "floor" || c == "rug") starts.push_back(int(n));
  }
  return starts;
}

ObjectNavDataset generate_episodes(const Building& building, const std::string& scene_id, const NavGraph& graph,
                                   const Agent& agent, const EpisodeGeneratorConfig& config, uint64_t seed) {
  ensure_valid(config);
  const Scene& scene = building.scene;
  ObjectNavDataset ds;
  for (size_t i = 0; i < config.categories.size(); ++i) {
    ds.category_to_task_category_id[config.categories[i]] = int(i);
    ds.category_to_scene_annotation_category_id[config.categories[i]] = int(i);
  }
  const int component = main_component(graph);
  // Goals and distance fields per category.
  std::vector<std::string> cats;
  std::vector<GoalDistanceField> fields;
  for (const std::string& cat : config.categories) {
    std::vector<ObjectGoal> goals;
    for (int id : scene.instances_of(cat)) {
      ObjectGoal g;
      const Instance& inst = scene.instance(id);
      g.object_id = id;
      g.object_category = cat;
      g.position = inst.bounds.center();
      g.floor = inst.floor;
      g.room_id = inst.room_id;
      g.room_name = inst.room_id >= 0 ? scene.room(inst.room_id).type : "";
      g.view_points = compute_view_points(graph, agent, id, config.view_point_distance_m);
      std::erase_if(g.view_points, [&](const ViewPoint& vp) { return graph.components()[vp.node] != component; });
      if (!g.view_points.empty()) goals.push_back(std::move(g));
    }
    if (goals.empty()) continue;
    fields.emplace_back(graph, goals);
    cats.push_back(cat);
    ds.goals_by_category[goals_key(scene_id, cat)] = std::move(goals);
  }
  const std::vector<int> starts = start_candidates(graph, agent, component);
  if (cats.empty() || starts.empty()) return ds;
  Rng rng(seed);
  const bool has_stairs = !building.stairs.empty();
  const int want_cross = has_stairs ? int(std::lround(config.cross_floor_fraction * config.num_episodes)) : 0;
  int n_cross = 0, n_single = 0;
  for (int attempt = 0; attempt < config.max_attempts && int(ds.episodes.size()) < config.num_episodes; ++attempt) {
    const int node = starts[rng.uniform_int(0, int(starts.size()) - 1)];
    const int ci = rng.uniform_int(0, int(cats.size()) - 1);
    const Vec3& p = graph.position(node);
    const double d = fields[ci].distance(p);
    if (!std::isfinite(d) || d < config.min_geodesic_m || d > config.max_geodesic_m) continue;
    const int goal_id = fields[ci].closest_goal(p);
    if (goal_id < 0) continue;
    const Instance& goal = scene.instance(goal_id);
    const int start_floor = building.floor_of(p.z());
    const bool cross = goal.floor != start_floor;
    if (cross && n_cross >= want_cross) continue;
    if (!cross && n_single >= config.num_episodes - want_cross && n_cross < want_cross) continue;
    ObjectNavEpisode e;
    e.episode_id = std::to_string(ds.episodes.size());
    e.scene_id = scene_id;
    e.start_position = p;
    e.start_yaw_rad = rng.uniform(-std::numbers::pi, std::numbers::pi);
    e.object_category = cats[ci];
    e.geodesic_distance_m = d;
    e.euclidean_distance_m = (goal.bounds.center() - p).norm();
    e.closest_goal_object_id = goal_id;
    e.start_floor = start_floor;
    e.goal_floor = goal.floor;
    e.building_seed = building.seed;
    (cross ? n_cross : n_single)++;
    ds.episodes.push_back(std::move(e));
  }
  return ds;
}

// ---- coordinate conversion ---------------------------------------------------

std::array<double, 3> to_habitat_position(const Vec3& p) { return {p.x(), p.z(), -p.y()}; }
Vec3 from_habitat_position(const std::array<double, 3>& h) { return {h[0], -h[2], h[1]}; }

// Our heading yaw (0 = +x) is Habitat's rotation theta = yaw - 90 deg about +y,
// because Habitat's agent looks along -z and our +x maps to Habitat +x.
std::array<double, 4> to_habitat_rotation(double yaw_rad) {
  const double theta = yaw_rad - std::numbers::pi / 2;
  return {0.0, std::sin(theta / 2), 0.0, std::cos(theta / 2)};
}
double from_habitat_rotation(const std::array<double, 4>& q) {
  const double theta = 2.0 * std::atan2(q[1], q[3]);
  return std::remainder(theta + std::numbers::pi / 2, 2 * std::numbers::pi);
}

// ---- file IO -----------------------------------------------------------------

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

json position_json(const Vec3& p) {
  const auto h = to_habitat_position(p);
  return json::array({h[0], h[1], h[2]});
}
json rotation_json(double yaw) {
  const auto q = to_habitat_rotation(yaw);
  return json::array({q[0], q[1], q[2], q[3]});
}

json to_json(const ObjectNavDataset& ds) {
  json root;
  root["category_to_task_category_id"] = ds.category_to_task_category_id;
  root["category_to_scene_annotation_category_id"] = ds.category_to_scene_annotation_category_id;
  json gbc = json::object();
  for (const auto& [key, goals] : ds.goals_by_category) {
    json arr = json::array();
    for (const ObjectGoal& g : goals) {
      json jg;
      jg["position"] = position_json(g.position);
      jg["radius"] = nullptr;
      jg["object_id"] = g.object_id;
      jg["object_name"] = g.object_category + "_" + std::to_string(g.object_id);
      jg["object_name_id"] = g.object_id;
      jg["object_category"] = g.object_category;
      jg["room_id"] = g.room_id >= 0 ? json(std::to_string(g.room_id)) : json(nullptr);
      jg["room_name"] = g.room_name.empty() ? json(nullptr) : json(g.room_name);
      jg["floor"] = g.floor;
      json vps = json::array();
      for (const ViewPoint& vp : g.view_points)
        vps.push_back(
            {{"agent_state", {{"position", position_json(vp.position)}, {"rotation", rotation_json(vp.yaw_rad)}}},
             {"iou", vp.iou}});
      jg["view_points"] = std::move(vps);
      arr.push_back(std::move(jg));
    }
    gbc[key] = std::move(arr);
  }
  root["goals_by_category"] = std::move(gbc);
  json eps = json::array();
  for (const ObjectNavEpisode& e : ds.episodes) {
    json je;
    je["episode_id"] = e.episode_id;
    je["scene_id"] = e.scene_id;
    je["scene_dataset_config"] = "default";
    je["additional_obj_config_paths"] = json::array();
    je["start_position"] = position_json(e.start_position);
    je["start_rotation"] = rotation_json(e.start_yaw_rad);
    je["info"] = {{"geodesic_distance", e.geodesic_distance_m},
                  {"euclidean_distance", e.euclidean_distance_m},
                  {"closest_goal_object_id", e.closest_goal_object_id},
                  {"start_floor", e.start_floor},
                  {"goal_floor", e.goal_floor},
                  {"cross_floor", e.cross_floor()},
                  {"building_seed", e.building_seed}};
    je["goals"] = json::array();
    je["start_room"] = nullptr;
    je["shortest_paths"] = nullptr;
    je["object_category"] = e.object_category;
    eps.push_back(std::move(je));
  }
  root["episodes"] = std::move(eps);
  if (!ds.generator_json.empty()) root["travexplorer_generator"] = json::parse(ds.generator_json);
  return root;
}

/// True when `v` is an integer JSON number within T's range (nlohmann
/// converts with a plain cast, so a float or an out-of-range integer would be
/// undefined behaviour or a silently wrapped value).
template <typename T>
bool integer_fits(const json& v) {
  if (v.is_number_unsigned()) return v.get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max());
  if (!v.is_number_integer()) return false;
  const int64_t x = v.get<int64_t>();
  if (x < 0) return std::is_signed_v<T> && x >= int64_t(std::numeric_limits<T>::min());
  return uint64_t(x) <= uint64_t(std::numeric_limits<T>::max());
}

/// Reads field `name` of `j` as T; throws InputError naming file and field path.
/// Integers must be integer numbers in T's range, doubles finite.
template <typename T>
T field(const json& j, const std::string& name, const std::string& file, const std::string& where) {
  if (!j.is_object() || !j.contains(name)) throw InputError(file, 0, where + "." + name, "missing field");
  const json& v = j.at(name);
  auto bad = [&](const std::string& what) {
    return InputError(file, 0, where + "." + name, what + " (got " + v.dump() + ")");
  };
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (!integer_fits<T>(v))
      throw bad("expected an integer in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                std::to_string(std::numeric_limits<T>::max()) + "]");
  } else if constexpr (std::is_same_v<T, std::map<std::string, int>>) {
    if (v.is_object())
      for (const auto& [key, x] : v.items())
        if (!integer_fits<int>(x)) throw bad("expected an integer id for '" + key + "'");
  }
  T out;
  try {
    out = v.get<T>();
  } catch (const json::exception& ex) {
    throw InputError(file, 0, where + "." + name, std::string("wrong type: ") + ex.what());
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(out)) throw bad("expected a finite number");
  } else if constexpr (std::is_same_v<T, std::array<double, 3>> || std::is_same_v<T, std::array<double, 4>>) {
    for (double x : out)
      if (!std::isfinite(x)) throw bad("expected finite numbers");
  }
  return out;
}

std::string read_file(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");  // reads plain files transparently too
  if (!f) throw InputError(path, 0, "", "cannot open file");
  std::string data;
  char buf[1 << 16];
  int n = 0;
  while ((n = gzread(f, buf, sizeof(buf))) > 0) data.append(buf, size_t(n));
  int err = 0;
  const char* msg = gzerror(f, &err);
  const std::string message = msg ? msg : "";
  gzclose(f);
  if (n < 0 || (err != Z_OK && err != Z_STREAM_END)) throw InputError(path, 0, "", "read error: " + message);
  return data;
}

}  // namespace

void write_objectnav_dataset(const std::string& path, const ObjectNavDataset& dataset) {
  std::string text;
  try {
    text = to_json(dataset).dump();
  } catch (const json::exception& ex) {
    throw InputError(path, 0, "travexplorer_generator", std::string("generator_json is not valid JSON: ") + ex.what());
  }
  const std::string tmp = path + ".tmp";
  if (ends_with(path, ".gz")) {
    gzFile f = gzopen(tmp.c_str(), "wb");
    if (!f) throw InputError(path, 0, "", "cannot open for writing");
    const bool ok = gzwrite(f, text.data(), unsigned(text.size())) == int(text.size());
    if (gzclose(f) != Z_OK || !ok) {
      std::remove(tmp.c_str());
      throw InputError(path, 0, "", "write failed");
    }
  } else {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError(path, 0, "", "cannot open for writing");
    out << text;
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError(path, 0, "", "write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, "", "cannot rename temporary file: " + ec.message());
  }
}

ObjectNavDataset read_objectnav_dataset(const std::string& path) {
  const std::string text = read_file(path);
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& ex) {  // parse_error, and out_of_range for a number overflow (1e999)
    throw InputError(path, 0, "", std::string("malformed JSON: ") + ex.what());
  }
  if (!root.is_object()) throw InputError(path, 0, "", "top level must be an object");
  ObjectNavDataset ds;
  if (root.contains("category_to_task_category_id"))
    ds.category_to_task_category_id = field<std::map<std::string, int>>(root, "category_to_task_category_id", path, "");
  for (const char* alt : {"category_to_scene_annotation_category_id", "category_to_mp3d_category_id"})
    if (root.contains(alt))
      ds.category_to_scene_annotation_category_id = field<std::map<std::string, int>>(root, alt, path, "");
  auto read_pos = [&](const json& j, const std::string& name, const std::string& where) {
    return from_habitat_position(field<std::array<double, 3>>(j, name, path, where));
  };
  auto read_rot = [&](const json& j, const std::string& name, const std::string& where) {
    return from_habitat_rotation(field<std::array<double, 4>>(j, name, path, where));
  };
  if (root.contains("goals_by_category")) {
    const json& gbc = root["goals_by_category"];
    if (!gbc.is_object()) throw InputError(path, 0, "goals_by_category", "must be an object");
    for (const auto& [key, arr] : gbc.items()) {
      if (!arr.is_array()) throw InputError(path, 0, "goals_by_category." + key, "must be an array");
      std::vector<ObjectGoal> goals;
      for (size_t i = 0; i < arr.size(); ++i) {
        const json& jg = arr[i];
        const std::string where = "goals_by_category." + key + "[" + std::to_string(i) + "]";
        ObjectGoal g;
        g.position = read_pos(jg, "position", where);
        const json& oid = jg.contains("object_id") ? jg["object_id"] : json();
        if (oid.is_number_integer())
          g.object_id = oid.get<int>();
        else if (oid.is_string()) {
          try {
            g.object_id = std::stoi(oid.get<std::string>());
          } catch (const std::exception&) {
            throw InputError(path, 0, where + ".object_id", "not an integer id");
          }
        } else
          throw InputError(path, 0, where + ".object_id", "missing field");
        g.object_category = field<std::string>(jg, "object_category", path, where);
        if (jg.contains("floor") && jg["floor"].is_number_integer()) g.floor = jg["floor"].get<int>();
        if (jg.contains("room_id") && jg["room_id"].is_string())
          g.room_id = std::atoi(jg["room_id"].get<std::string>().c_str());
        if (jg.contains("room_name") && jg["room_name"].is_string()) g.room_name = jg["room_name"].get<std::string>();
        if (jg.contains("view_points")) {
          const json& vps = jg["view_points"];
          if (!vps.is_array()) throw InputError(path, 0, where + ".view_points", "must be an array");
          for (size_t k = 0; k < vps.size(); ++k) {
            const std::string w = where + ".view_points[" + std::to_string(k) + "]";
            const json& st = vps[k].contains("agent_state") ? vps[k]["agent_state"] : json();
            if (!st.is_object()) throw InputError(path, 0, w + ".agent_state", "missing field");
            ViewPoint vp;
            vp.position = read_pos(st, "position", w + ".agent_state");
            if (st.contains("rotation")) vp.yaw_rad = read_rot(st, "rotation", w + ".agent_state");
            if (vps[k].contains("iou") && vps[k]["iou"].is_number()) vp.iou = vps[k]["iou"].get<double>();
            g.view_points.push_back(vp);
          }
        }
        goals.push_back(std::move(g));
      }
      ds.goals_by_category[key] = std::move(goals);
    }
  }
  if (root.contains("travexplorer_generator")) {
    if (!root["travexplorer_generator"].is_object())
      throw InputError(path, 0, "travexplorer_generator", "must be an object");
    ds.generator_json = root["travexplorer_generator"].dump();
  }
  if (!root.contains("episodes")) throw InputError(path, 0, "episodes", "missing field");
  const json& eps = root["episodes"];
  if (!eps.is_array()) throw InputError(path, 0, "episodes", "must be an array");
  for (size_t i = 0; i < eps.size(); ++i) {
    const json& je = eps[i];
    const std::string where = "episodes[" + std::to_string(i) + "]";
    ObjectNavEpisode e;
    const json& id = je.contains("episode_id") ? je["episode_id"] : json();
    if (id.is_string())
      e.episode_id = id.get<std::string>();
    else if (id.is_number_integer())
      e.episode_id = std::to_string(id.get<long long>());
    else
      throw InputError(path, 0, where + ".episode_id", "missing field");
    e.scene_id = field<std::string>(je, "scene_id", path, where);
    e.start_position = read_pos(je, "start_position", where);
    e.start_yaw_rad = read_rot(je, "start_rotation", where);
    e.object_category = field<std::string>(je, "object_category", path, where);
    if (je.contains("info") && je["info"].is_object()) {
      const json& info = je["info"];
      if (info.contains("geodesic_distance"))
        e.geodesic_distance_m = field<double>(info, "geodesic_distance", path, where + ".info");
      if (info.contains("euclidean_distance"))
        e.euclidean_distance_m = field<double>(info, "euclidean_distance", path, where + ".info");
      if (info.contains("closest_goal_object_id") && info["closest_goal_object_id"].is_number_integer())
        e.closest_goal_object_id = info["closest_goal_object_id"].get<int>();
      if (info.contains("start_floor")) e.start_floor = field<int>(info, "start_floor", path, where + ".info");
      if (info.contains("goal_floor")) e.goal_floor = field<int>(info, "goal_floor", path, where + ".info");
      if (info.contains("building_seed"))
        e.building_seed = field<uint64_t>(info, "building_seed", path, where + ".info");
    }
    if (!ds.goals_by_category.empty() && !ds.goals_by_category.count(goals_key(e.scene_id, e.object_category)))
      throw InputError(path, 0, where + ".object_category",
                       "unknown category '" + e.object_category + "' (no goals_by_category entry " +
                           goals_key(e.scene_id, e.object_category) + ")");
    ds.episodes.push_back(std::move(e));
  }
  return ds;
}

// ---- metrics -----------------------------------------------------------------

const char* to_string(EpisodeEnd end) {
  switch (end) {
    case EpisodeEnd::kStopCalled: return "stop_called";
    case EpisodeEnd::kStepLimit: return "step_limit";
    case EpisodeEnd::kNoFrontier: return "no_frontier";
    case EpisodeEnd::kStuck: return "stuck";
  }
  return "?";
}
const char* to_string(FailureCategory f) {
  switch (f) {
    case FailureCategory::kNone: return "success";
    case FailureCategory::kFalsePositive: return "false_positive";
    case FailureCategory::kStepOut: return "step_out";
    case FailureCategory::kNoFrontier: return "no_frontier";
    case FailureCategory::kStuck: return "stuck";
  }
  return "unknown";
}

Validation MetricsConfig::validate() const {
  if (!(success_distance_m > 0))
    return ConfigIssue{"MetricsConfig.success_distance_m",
                       "must be > 0 (got " + std::to_string(success_distance_m) + ")"};
  if (max_steps < 1) return ConfigIssue{"MetricsConfig.max_steps", "must be >= 1"};
  return std::nullopt;
}

double spl(bool success, double l, double p) {
  if (!success) return 0.0;
  const double denom = std::max(l, p);
  return denom > 0 ? l / denom : 1.0;
}

double soft_spl(double d, double l, double p) {
  if (!(l > 0)) return 0.0;
  const double denom = std::max(l, p);
  return std::max(0.0, 1.0 - d / l) * l / denom;
}

double spt(bool success, double t_s, double timeout_s) {
  TRAVEXPLORER_ASSERT(timeout_s > 0, "timeout must be > 0");
  return success ? std::max(0.0, 1.0 - t_s / timeout_s) : 0.0;
}

EpisodeMetrics evaluate_episode(EpisodeEnd end, double distance_to_goal_m, double geodesic_distance_m,
                                double path_length_m, int steps, const MetricsConfig& config) {
  ensure_valid(config);
  EpisodeMetrics m;
  m.distance_to_goal_m = distance_to_goal_m;
  m.geodesic_distance_m = geodesic_distance_m;
  m.path_length_m = path_length_m;
  m.steps = steps;
  m.success = end == EpisodeEnd::kStopCalled && distance_to_goal_m < config.success_distance_m;
  m.spl = spl(m.success, geodesic_distance_m, path_length_m);
  m.soft_spl = soft_spl(distance_to_goal_m, geodesic_distance_m, path_length_m);
  if (!m.success) {
    switch (end) {
      case EpisodeEnd::kStopCalled: m.failure = FailureCategory::kFalsePositive; break;
      case EpisodeEnd::kStepLimit: m.failure = FailureCategory::kStepOut; break;
      case EpisodeEnd::kNoFrontier: m.failure = FailureCategory::kNoFrontier; break;
      case EpisodeEnd::kStuck: m.failure = FailureCategory::kStuck; break;
    }
  }
  return m;
}

}  // namespace travexplorer::sim
