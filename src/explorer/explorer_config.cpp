// ExplorerConfig <-> YAML: one table binds every field to its YAML path
// ("section.key"), so reading, writing and error messages share one list.

#include <yaml-cpp/yaml.h>

#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <variant>

#include "travexplorer/core/internal/validation_text.hpp"
#include "travexplorer/explorer/explorer.hpp"

namespace travexplorer {

namespace {

using FieldRef = std::variant<double*, int*, bool*, std::string*, std::vector<std::string>*, uint64_t*, FrontierMode*,
                              ExplorerControlMode*>;

struct Field {
  std::string path;  // "section.key"
  FieldRef ref;
};

using Add = std::function<void(const std::string&, FieldRef)>;

/// The body and the map's components.
void bind_body_and_map(ExplorerConfig& c, const Add& add) {
  // robot (RobotBody): the body, declared once; the components derive from it
  auto& rb = c.robot;
  add("robot.height_m", &rb.height_m);
  add("robot.radius_m", &rb.radius_m);
  add("robot.max_climb_m", &rb.max_climb_m);
  add("robot.max_slope_deg", &rb.max_slope_deg);
  add("robot.foothold_radius_m", &rb.foothold_radius_m);
  add("robot.camera_height_m", &rb.camera_height_m);
  add("robot.trunk.length_m", &rb.trunk.length_m);
  add("robot.trunk.width_m", &rb.trunk.width_m);
  add("robot.trunk.top_m", &rb.trunk.top_m);
  add("robot.trunk.bottom_m", &rb.trunk.bottom_m);
  // map (VoxelMap)
  add("map.resolution_m", &c.map.resolution_m);
  add("map.p_hit", &c.map.p_hit);
  add("map.p_miss", &c.map.p_miss);
  add("map.p_min", &c.map.p_min);
  add("map.p_max", &c.map.p_max);
  add("map.p_occupied", &c.map.p_occupied);
  add("map.max_range_m", &c.map.max_range_m);
  add("map.min_range_m", &c.map.min_range_m);
  // traversability
  auto& t = c.traversability;
  add("traversability.h_min_m", &t.h_min_m);
  add("traversability.penetrating", &t.penetrating);
  add("traversability.max_ray_length_m", &t.max_ray_length_m);
  add("traversability.support_rays", &t.support_rays);
  add("traversability.n_enter", &t.n_enter);
  add("traversability.n_exit", &t.n_exit);
  add("traversability.stair_far_m", &t.stair_far_m);
  add("traversability.semantic_keeps_geometric", &t.semantic_keeps_geometric);
  // inflation
  add("inflation.min_height_m", &c.inflation.min_height_m);
  // esdf
  add("esdf.max_distance_m", &c.esdf.max_distance_m);
  // frontier
  auto& fr = c.frontier;
  add("frontier.headroom_layers", &fr.headroom_layers);
  add("frontier.min_cluster_size", &fr.min_cluster_size);
  add("frontier.max_cluster_size", &fr.max_cluster_size);
  add("frontier.max_cluster_extent_m", &fr.max_cluster_extent_m);
  add("frontier.aabb_removal", &fr.aabb_removal);
  add("frontier.band_min_m", &fr.band_min_m);
  auto& ap = fr.perception;
  add("active_perception.d_blind_m", &ap.d_blind_m);
  add("active_perception.n_down", &ap.n_down);
  add("active_perception.vg_depth_m", &ap.vg_depth_m);
  add("active_perception.vg_forward_m", &ap.vg_forward_m);
  add("active_perception.look_down_pitch_rad", &ap.look_down_pitch_rad);
  add("active_perception.default_pitch_rad", &ap.default_pitch_rad);
  add("active_perception.descend_rate_m", &ap.descend_rate_m);
}

/// Semantics and planning.
void bind_semantics_and_planning(ExplorerConfig& c, const Add& add) {
  // instances
  auto& im = c.instances;
  add("instances.delta_asso_m", &im.delta_asso_m);
  add("instances.downsample_voxel_m", &im.downsample_voxel_m);
  add("instances.min_detection_confidence", &im.min_detection_confidence);
  add("instances.min_detection_points", &im.min_detection_points);
  add("instances.reliable_confidence", &im.reliable_confidence);
  add("instances.min_observations", &im.min_observations);
  add("instances.max_depth_m", &im.max_depth_m);
  add("instances.pixel_stride", &im.pixel_stride);
  add("instances.min_visible_points", &im.min_visible_points);
  add("instances.visibility_margin_m", &im.visibility_margin_m);
  add("instances.goal_search_radius_m", &im.goal_search_radius_m);
  add("instances.goal_max_drop_m", &im.goal_max_drop_m);
  add("instances.goal_max_rise_m", &im.goal_max_rise_m);
  add("instances.stairs_goal_max_rise_m", &im.stairs_goal_max_rise_m);
  add("instances.goal_eye_height_m", &im.goal_eye_height_m);
  add("instances.stairs_label", &im.stairs_label);
  // value map
  add("value_map.max_range_m", &c.value_map.max_range_m);
  add("value_map.depth_tolerance_m", &c.value_map.depth_tolerance_m);
  add("value_map.neighbourhood_radius_m", &c.value_map.neighbourhood_radius_m);
  // path search
  add("path.lambda_esdf_m", &c.path.lambda_esdf_m);
  add("path.d_safe_m", &c.path.d_safe_m);
  add("path.snap_radius_m", &c.path.snap_radius_m);
  // tour
  add("tour.lambda_g_m", &c.tour.lambda_g_m);
  add("tour.lambda_s_m", &c.tour.lambda_s_m);
  add("tour.lambda_value_m", &c.tour.lambda_value_m);
  add("tour.atsp.time_limit_s", &c.tour.atsp.time_limit_s);
  add("tour.atsp.seed", &c.tour.atsp.seed);
  add("tour.atsp.runs", &c.tour.atsp.runs);
  add("tour.atsp.candidates", &c.tour.atsp.candidates);
  add("tour.atsp.max_trials", &c.tour.atsp.max_trials);
  add("tour.atsp.exact_max_n", &c.tour.atsp.exact_max_n);
  // execute-review
  auto& ex = c.execute;
  add("execute.lookahead_m", &ex.lookahead_m);
  add("execute.forward_step_m", &ex.forward_step_m);
  add("execute.turn_step_deg", &ex.turn_step_deg);
  add("execute.turn_threshold_deg", &ex.turn_threshold_deg);
  add("execute.stuck_distance_m", &ex.stuck_distance_m);
  add("execute.goal_reached_m", &ex.goal_reached_m);
  add("execute.front_distance_m", &ex.front_distance_m);
  add("execute.front_min_height_m", &ex.front_min_height_m);
  add("execute.front_max_height_m", &ex.front_max_height_m);
  add("execute.max_failures", &ex.max_failures);
  add("execute.same_goal_radius_m", &ex.same_goal_radius_m);
}

/// The explorer's own keys, the method switches and the control mode.
void bind_explorer(ExplorerConfig& c, const Add& add) {
  // behaviour
  auto& b = c.behaviour;
  add("explorer.traversable_categories", &b.traversable_categories);
  add("explorer.landmark_queries", &b.landmark_queries);
  add("explorer.value_prompt", &b.value_prompt);
  add("explorer.stairs_detected_pixels", &b.stairs_detected_pixels);
  add("explorer.footprint_m", &b.footprint_m);
  add("explorer.start_footprint_m", &b.start_footprint_m);
  add("explorer.deterministic", &b.deterministic);
  auto& pool = b.pool;
  add("explorer.frontier_limit", &pool.frontier_limit);
  add("explorer.floor_first_band_m", &pool.floor_first_band_m);
  add("explorer.transition_band_m", &pool.transition_band_m);
  add("explorer.failed_target_retry_steps", &pool.failed_target_retry_steps);
  add("explorer.goal_refresh_steps", &pool.goal_refresh_steps);
  add("explorer.approach_gap_m", &pool.approach_gap_m);
  auto& pol = b.policy;
  add("explorer.stop_distance_m", &pol.stop_distance_m);
  add("explorer.stop_max_rise_m", &pol.stop_max_rise_m);
  add("explorer.stop_max_drop_m", &pol.stop_max_drop_m);
  add("explorer.max_align_attempts", &pol.max_align_attempts);
  add("explorer.align_yaw_tolerance_rad", &pol.align_yaw_tolerance_rad);
  add("explorer.level_pitch_tolerance_rad", &pol.level_pitch_tolerance_rad);
  add("explorer.look_around_turns", &pol.look_around_turns);
  add("explorer.look_around_down", &pol.look_around_down);
  add("explorer.max_renewed_look_arounds", &pol.max_renewed_look_arounds);
  add("explorer.no_candidate_steps", &pol.no_candidate_steps);
  add("explorer.max_stuck_steps", &pol.max_stuck_steps);
  add("explorer.stuck_progress_m", &pol.stuck_progress_m);
  add("explorer.stuck_spread_m", &pol.stuck_spread_m);
  add("explorer.frontier_pursuit_base_steps", &pol.frontier_pursuit_base_steps);
  add("explorer.frontier_pursuit_steps_per_m", &pol.frontier_pursuit_steps_per_m);
  add("explorer.frontier_pursuit_by_place", &pol.frontier_pursuit_by_place);
  add("explorer.pursuit_place_radius_m", &pol.pursuit_place_radius_m);
  add("explorer.pursuit_place_height_m", &pol.pursuit_place_height_m);
  add("explorer.replan_period_steps", &pol.replan_period_steps);
  add("explorer.goal_switch_margin_m", &pol.goal_switch_margin_m);
  add("explorer.camera_cooldown_steps", &pol.camera_cooldown_steps);
  add("explorer.stair_request_distance_m", &pol.stair_request_distance_m);
  add("explorer.transition_floor_change_m", &pol.transition_floor_change_m);
  add("explorer.transition_max_steps", &pol.transition_max_steps);
  // method switches
  auto& m = c.method;
  add("method.name", &m.name);
  add("method.frontier_mode", &m.frontier_mode);
  add("method.single_floor", &m.single_floor);
  add("method.semantic_traversability", &m.semantic_traversability);
  add("method.semantic_only", &m.semantic_only);
  add("method.active_perception", &m.active_perception);
  add("method.value_map", &m.value_map);
  add("method.instance_fusion", &m.instance_fusion);
  add("method.tour", &m.tour);
  // control (Sec. V-D): discrete actions or continuous velocity commands
  auto& ctl = c.control;
  add("control.mode", &ctl.mode);
  add("control.v_max_mps", &ctl.continuous.optimizer.v_max_mps);
  add("control.a_max_mps2", &ctl.continuous.optimizer.a_max_mps2);
  add("control.yaw_rate_max_radps", &ctl.continuous.optimizer.yaw_rate_max_radps);
  add("control.tracker_v_max_mps", &ctl.continuous.tracker.v_max_mps);
  add("control.tracker_a_max_mps2", &ctl.continuous.tracker.a_max_mps2);
  add("control.tracker_yaw_rate_max_radps", &ctl.continuous.tracker.yaw_rate_max_radps);
  add("control.holonomic", &ctl.continuous.tracker.holonomic);
  add("control.check_body", &ctl.continuous.check_body);
}

/// Every YAML key and the field it binds, in the order to_yaml writes them.
std::vector<Field> bind(ExplorerConfig& c) {
  std::vector<Field> f;
  const Add add = [&](const std::string& path, FieldRef r) { f.push_back({path, r}); };
  bind_body_and_map(c, add);
  bind_semantics_and_planning(c, add);
  bind_explorer(c, add);
  return f;
}

/// The component fields derived from `body`, as (names, body value, field):
/// one table for set_robot, validate and the YAML's refusal of the keys.
/// `Config` is ExplorerConfig or const ExplorerConfig.
template <class Config>
auto body_fields(Config& c, const RobotBody& body) {
  using Ref = std::conditional_t<std::is_const_v<Config>, const double*, double*>;
  struct F {
    BodyDerivedField name;
    const double* value;
    Ref field;
  };
  auto& t = c.traversability;
  auto& box = c.control.continuous.body;
  return std::array{
      F{{"traversability.h_max_m", "robot.height_m"}, &body.height_m, &t.h_max_m},
      F{{"traversability.robot_height_m", "robot.height_m"}, &body.height_m, &t.robot_height_m},
      F{{"traversability.max_climb_m", "robot.max_climb_m"}, &body.max_climb_m, &t.max_climb_m},
      F{{"traversability.max_slope_deg", "robot.max_slope_deg"}, &body.max_slope_deg, &t.max_slope_deg},
      F{{"traversability.footprint_radius_m", "robot.radius_m"}, &body.radius_m, &t.footprint_radius_m},
      F{{"inflation.radius_xy_m", "robot.radius_m"}, &body.radius_m, &c.inflation.radius_xy_m},
      F{{"inflation.max_height_m", "robot.height_m"}, &body.height_m, &c.inflation.max_height_m},
      F{{"frontier.column_half_height_m", "robot.max_climb_m"}, &body.max_climb_m, &c.frontier.column_half_height_m},
      F{{"frontier.band_max_m", "robot.height_m"}, &body.height_m, &c.frontier.band_max_m},
      F{{"path.foothold_radius_m", "robot.foothold_radius_m"}, &body.foothold_radius_m, &c.path.foothold_radius_m},
      F{{"path.max_climb_m", "robot.max_climb_m"}, &body.max_climb_m, &c.path.max_climb_m},
      F{{"control.body.length_m", "robot.trunk.length_m"}, &body.trunk.length_m, &box.length_m},
      F{{"control.body.width_m", "robot.trunk.width_m"}, &body.trunk.width_m, &box.width_m},
      F{{"control.body.height_m", "robot.trunk.top_m"}, &body.trunk.top_m, &box.height_m},
      F{{"control.body.bottom_clearance_m", "robot.trunk.bottom_m"}, &body.trunk.bottom_m, &box.bottom_clearance_m},
  };
}

const std::vector<BodyDerivedField>& body_field_names() {
  static const std::vector<BodyDerivedField> names = [] {
    const ExplorerConfig c;
    std::vector<BodyDerivedField> out;
    for (const auto& f : body_fields(c, c.robot)) out.push_back(f.name);
    return out;
  }();
  return names;
}

[[noreturn]] void fail(const std::string& source, const YAML::Node& node, const std::string& field,
                       const std::string& message) {
  const int line = node.IsDefined() ? node.Mark().line + 1 : 0;
  throw InputError(source, line, field, message);
}

/// Keys that older configs may still hold, with what became of them. They are
/// refused (never ignored), so a config never silently means something else.
struct RetiredKey {
  std::string_view path;
  std::string_view message;
};
constexpr RetiredKey kRetiredKeys[] = {
    {"traversability.skip_known_air", "was removed (measured worse, docs/benchmarks.md); delete the key"},
    {"tour.front_cost_on_robot_row_only", "was removed (measured worse, docs/benchmarks.md); delete the key"},
    {"explorer.floor_first_strict",
     "was removed: the storey rule is always strict (the soft rule measured no better, docs/benchmarks.md); delete the "
     "key"},
    {"explorer.off_floor_penalty_m", "was removed with the soft storey rule (docs/benchmarks.md); delete the key"},
    {"explorer.stairs_as_frontiers", "was removed with the soft storey rule (docs/benchmarks.md); delete the key"},
    {"explorer.stairs_near_m",
     "was removed (a 2 m gate measured worse, docs/benchmarks.md): stairs count as detected with "
     "stairs_detected_pixels of stair mask while a stair cluster is mapped; delete the key"},
    {"method.semantics", "was removed: it was the same switch as method.value_map; use method.value_map: false"},
};

/// Refuses a retired key with its message; returns for any other path.
void refuse_retired(const std::string& source, const YAML::Node& key, const std::string& path) {
  for (const RetiredKey& r : kRetiredKeys)
    if (r.path == path) fail(source, key, path, std::string(r.message));
}

/// Refuses a key that the body now sets, saying where it moved.
void refuse_derived(const std::string& source, const YAML::Node& key, const std::string& path) {
  for (const BodyDerivedField& d : body_field_names())
    if (d.path == path)
      fail(source, key, path,
           "is derived from the robot's body since the body is declared once: set " + std::string(d.body_path) +
               " in the robot: block instead");
}

void read_field(const std::string& source, const std::string& path, const YAML::Node& node, FieldRef ref) {
  std::visit(
      [&](auto* p) {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, std::vector<std::string>>) {
          if (!node.IsSequence()) fail(source, node, path, "expected a list of strings");
          std::vector<std::string> out;
          for (const YAML::Node& e : node) {
            if (!e.IsScalar()) fail(source, e, path, "expected a list of strings");
            out.push_back(e.as<std::string>());
          }
          *p = std::move(out);
        } else {
          if (!node.IsScalar()) fail(source, node, path, "expected a single value");
          const std::string& text = node.Scalar();
          if constexpr (std::is_same_v<T, std::string>) {
            *p = text;
          } else if constexpr (std::is_same_v<T, FrontierMode>) {
            if (text == "traversable")
              *p = FrontierMode::Traversable;
            else if (text == "projected2d")
              *p = FrontierMode::Projected2D;
            else if (text == "unconstrained3d")
              *p = FrontierMode::Unconstrained3D;
            else
              fail(source, node, path, "expected traversable, projected2d or unconstrained3d (got '" + text + "')");
          } else if constexpr (std::is_same_v<T, ExplorerControlMode>) {
            if (text == "discrete")
              *p = ExplorerControlMode::Discrete;
            else if (text == "continuous")
              *p = ExplorerControlMode::Continuous;
            else
              fail(source, node, path, "expected discrete or continuous (got '" + text + "')");
          } else if constexpr (std::is_same_v<T, bool>) {
            if (text == "true" || text == "True" || text == "yes")
              *p = true;
            else if (text == "false" || text == "False" || text == "no")
              *p = false;
            else
              fail(source, node, path, "expected true or false (got '" + text + "')");
          } else if constexpr (std::is_same_v<T, double>) {
            double v = 0;
            for (const char* special :
                 {".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "-.inf", "-.Inf", "-.INF", "+.inf"})
              if (text == special) fail(source, node, path, "expected a finite number (got '" + text + "')");
            try {
              size_t used = 0;
              v = std::stod(text, &used);
              if (used != text.size()) throw std::invalid_argument("trailing");
            } catch (const std::exception&) {
              fail(source, node, path, "expected a number (got '" + text + "')");
            }
            if (!std::isfinite(v)) fail(source, node, path, "expected a finite number (got '" + text + "')");
            *p = v;
          } else {  // int or uint64_t
            long long v = 0;
            try {
              size_t used = 0;
              v = std::stoll(text, &used);
              if (used != text.size()) throw std::invalid_argument("trailing");
            } catch (const std::exception&) {
              fail(source, node, path, "expected an integer (got '" + text + "')");
            }
            if constexpr (std::is_same_v<T, int>) {
              if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
                fail(source, node, path, "integer out of range (got '" + text + "')");
            } else {
              if (v < 0) fail(source, node, path, "expected a non-negative integer (got '" + text + "')");
            }
            *p = T(v);
          }
        }
      },
      ref);
}

}  // namespace

ExplorerConfig parse_explorer_config(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(source_name, e.mark.line + 1, "", "malformed YAML: " + e.msg);
  }
  ExplorerConfig config;
  if (root.IsNull()) return config;
  if (!root.IsMap()) fail(source_name, root, "", "expected a mapping of sections at the top level");
  std::vector<Field> fields = bind(config);
  // The method first: apply_method resets the switches, explicit keys then override.
  if (const YAML::Node mn = root["method"]; mn && mn.IsMap() && mn["name"]) {
    if (!mn["name"].IsScalar()) fail(source_name, mn["name"], "method.name", "expected a method name");
    try {
      apply_method(config, mn["name"].Scalar());
    } catch (const ConfigError& e) {
      fail(source_name, mn["name"], "method.name", e.what());
    }
  }
  // A key that is not a scalar ("? [a, b]") has no name: reject it rather
  // than let yaml-cpp's conversion exception escape.
  auto key_of = [&](const YAML::Node& key, const std::string& where) {
    if (!key.IsScalar()) fail(source_name, key, where, "expected a plain key");
    return key.Scalar();
  };
  for (const auto& section : root) {
    const std::string sname = key_of(section.first, "");
    if (!section.second.IsMap()) fail(source_name, section.second, sname, "expected a mapping of keys");
    for (const auto& kv : section.second) {
      const std::string key = key_of(kv.first, sname);
      std::string path = sname;
      path.append(".").append(key);
      // tour.atsp and robot.trunk are nested mappings.
      const bool nested =
          std::any_of(fields.begin(), fields.end(), [&](const Field& f) { return f.path.rfind(path + ".", 0) == 0; });
      if (kv.second.IsMap() && nested) {
        for (const auto& a : kv.second) {
          const std::string apath = path + "." + key_of(a.first, path);
          auto it = std::find_if(fields.begin(), fields.end(), [&](const Field& f) { return f.path == apath; });
          if (it == fields.end()) fail(source_name, a.first, apath, "unknown key");
          read_field(source_name, apath, a.second, it->ref);
        }
        continue;
      }
      auto it = std::find_if(fields.begin(), fields.end(), [&](const Field& f) { return f.path == path; });
      if (it == fields.end()) {
        refuse_retired(source_name, kv.first, path);
        refuse_derived(source_name, kv.first, path);
        fail(source_name, kv.first, path, nested ? "expected a mapping of keys" : "unknown key");
      }
      read_field(source_name, path, kv.second, it->ref);
    }
  }
  // The components' body fields follow the robot: block.
  config.set_robot(config.robot);
  if (Validation v = config.validate()) throw InputError(source_name, 0, v->field, v->message);
  return config;
}

ExplorerConfig load_explorer_config(const std::string& path) {
  std::error_code ec;
  // An ifstream opens a directory and reads nothing: that would be an empty
  // config (all defaults) instead of an error.
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path, 0, "", "is a directory, expected a YAML config file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_explorer_config(ss.str(), path);
}

std::span<const BodyDerivedField> body_derived_fields() { return body_field_names(); }

void ExplorerConfig::set_robot(const RobotBody& body) {
  robot = body;
  for (const auto& f : body_fields(*this, robot)) *f.field = *f.value;
}

Validation ExplorerConfig::validate() const {
  using internal::format_number;
  if (auto v = robot.validate()) return v;
  for (const auto& f : body_fields(*this, robot))
    if (*f.field != *f.value)
      return ConfigIssue{std::string(f.name.path),
                         "is " + format_number(*f.field) + " but the body's " + std::string(f.name.body_path) + " is " +
                             format_number(*f.value) + ": the body is declared once; set it with set_robot"};
  if (auto v = map.validate()) return v;
  const double r = map.resolution_m;
  if (auto v = traversability.validate(r)) return v;
  if (auto v = inflation.validate(r)) return v;
  if (auto v = esdf.validate(r)) return v;
  if (auto v = frontier.validate(r)) return v;
  if (auto v = instances.validate()) return v;
  if (auto v = value_map.validate()) return v;
  if (auto v = path.validate(r)) return v;
  if (auto v = tour.validate()) return v;
  if (auto v = execute.validate()) return v;
  if (auto v = behaviour.validate()) return v;
  if (auto v = control.validate()) return v;
  // Between components.
  if (!(inflation.min_height_m > robot.max_climb_m))
    return ConfigIssue{"inflation.min_height_m",
                       "must exceed robot.max_climb_m (" + format_number(robot.max_climb_m) +
                           "), or the edge of a climbable step inflates the tread below it (got " +
                           format_number(inflation.min_height_m) + ")"};
  if (!(execute.front_min_height_m >= inflation.min_height_m && execute.front_max_height_m <= robot.height_m))
    return ConfigIssue{"execute.front_min_height_m",
                       "the v_front band [" + format_number(execute.front_min_height_m) + ", " +
                           format_number(execute.front_max_height_m) + "] m must lie inside the inflation band [" +
                           format_number(inflation.min_height_m) + ", " + format_number(robot.height_m) +
                           "] m (inflation.min_height_m, robot.height_m), so a marked obstacle inflates the path"};
  return std::nullopt;
}

std::string to_yaml(const ExplorerConfig& config_in) {
  ExplorerConfig config = config_in;
  std::vector<Field> fields = bind(config);
  std::ostringstream out;
  out.precision(17);
  std::string section, group;  // "tour" and "atsp" for tour.atsp.seed
  for (const Field& f : fields) {
    const size_t dot = f.path.find('.');
    const std::string sec = f.path.substr(0, dot);
    std::string key = f.path.substr(dot + 1);
    if (sec != section) {
      out << sec << ":\n";
      section = sec;
      group.clear();
    }
    std::string indent = "  ";
    if (const size_t inner = key.find('.'); inner != std::string::npos) {
      if (key.substr(0, inner) != group) out << "  " << key.substr(0, inner) << ":\n";
      group = key.substr(0, inner);
      key = key.substr(inner + 1);
      indent = "    ";
    }
    out << indent << key << ": ";
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, std::vector<std::string>>) {
            out << "[";
            for (size_t i = 0; i < p->size(); ++i) out << (i ? ", " : "") << '"' << (*p)[i] << '"';
            out << "]";
          } else if constexpr (std::is_same_v<T, std::string>) {
            out << '"' << *p << '"';
          } else if constexpr (std::is_same_v<T, FrontierMode>) {
            out << to_string(*p);  // the YAML spelling
          } else if constexpr (std::is_same_v<T, ExplorerControlMode>) {
            out << to_string(*p);
          } else if constexpr (std::is_same_v<T, bool>) {
            out << (*p ? "true" : "false");
          } else if constexpr (std::is_same_v<T, double>) {
            char buf[64];
            const auto r = std::to_chars(buf, buf + sizeof buf, *p);  // shortest round-trip form
            out << std::string_view(buf, size_t(r.ptr - buf));
          } else {
            out << *p;
          }
        },
        f.ref);
    out << "\n";
  }
  return out.str();
}

}  // namespace travexplorer
