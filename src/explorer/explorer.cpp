// The closed loop of Fig. 2: see explorer.hpp for the contract and
// docs/explorer.md for the state machine and the choices the paper leaves open.

#include "travexplorer/explorer/explorer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

namespace travexplorer {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

constexpr uint64_t kTargetIdBase = uint64_t(1) << 40;
constexpr uint64_t kStairIdBase = uint64_t(2) << 40;

// A stair landmark offered among the frontiers (soft storey rule) keeps its
// stair id: its role is a stair's, whatever kind the planner saw.
CandidateKind role_of(const Candidate& c) {
  return c.id >= kStairIdBase && c.id < kStairIdBase + (uint64_t(1) << 40) ? CandidateKind::StairLandmark : c.kind;
}

double yaw_of(const Pose& T) {
  const Eigen::Matrix3d R = T.linear();
  return std::atan2(R(1, 0), R(0, 0));
}

std::string format_prompt(const std::string& pattern, const std::string& target) {
  std::string out = pattern;
  const size_t at = out.find("{}");
  if (at != std::string::npos) out.replace(at, 2, target);
  return out;
}

}  // namespace

const char* to_string(ExplorerAction action) {
  switch (action) {
    case ExplorerAction::Stop: return "stop";
    case ExplorerAction::MoveForward: return "move_forward";
    case ExplorerAction::TurnLeft: return "turn_left";
    case ExplorerAction::TurnRight: return "turn_right";
    case ExplorerAction::LookUp: return "look_up";
    case ExplorerAction::LookDown: return "look_down";
  }
  return "?";
}

const char* to_string(ExplorerPhase phase) {
  switch (phase) {
    case ExplorerPhase::LookAround: return "look_around";
    case ExplorerPhase::Explore: return "explore";
    case ExplorerPhase::Approach: return "approach";
    case ExplorerPhase::Done: return "done";
  }
  return "?";
}

const char* to_string(ExplorerStopReason reason) {
  switch (reason) {
    case ExplorerStopReason::None: return "none";
    case ExplorerStopReason::TargetReached: return "target_reached";
    case ExplorerStopReason::NoFrontier: return "no_frontier";
    case ExplorerStopReason::Stuck: return "stuck";
  }
  return "?";
}

Validation ExplorerBehaviourConfig::validate() const {
  auto bad = [](const std::string& f, const std::string& m) { return ConfigIssue{"Explorer." + f, m}; };
  if (traversable_categories.empty()) return bad("traversable_categories", "must not be empty");
  if (!(stop_distance_m > 0) || !std::isfinite(stop_distance_m))
    return bad("stop_distance_m", "must be finite and > 0 (got " + std::to_string(stop_distance_m) + ")");
  if (!(stop_max_rise_m >= 0) || !std::isfinite(stop_max_rise_m))
    return bad("stop_max_rise_m", "must be finite and >= 0");
  if (!(stop_max_drop_m >= 0) || !std::isfinite(stop_max_drop_m))
    return bad("stop_max_drop_m", "must be finite and >= 0");
  if (stairs_detected_pixels < 1) return bad("stairs_detected_pixels", "must be >= 1");
  if (!(floor_first_band_m >= 0) || !std::isfinite(floor_first_band_m))
    return bad("floor_first_band_m", "must be finite and >= 0");
  if (failed_target_retry_steps < 1) return bad("failed_target_retry_steps", "must be >= 1");
  if (frontier_pursuit_base_steps < 0) return bad("frontier_pursuit_base_steps", "must be >= 0 (0: no budget)");
  if (!(frontier_pursuit_steps_per_m >= 0) || frontier_pursuit_steps_per_m > 1000)
    return bad("frontier_pursuit_steps_per_m", "must be in [0, 1000]");
  if (look_around_turns < 0 || look_around_turns > 100) return bad("look_around_turns", "must be in [0, 100]");
  if (max_renewed_look_arounds < 0) return bad("max_renewed_look_arounds", "must be >= 0");
  if (no_candidate_steps < 1) return bad("no_candidate_steps", "must be >= 1");
  if (max_stuck_steps < 5) return bad("max_stuck_steps", "must be >= 5");
  if (frontier_limit < 1) return bad("frontier_limit", "must be >= 1");
  if (goal_refresh_steps < 1) return bad("goal_refresh_steps", "must be >= 1");
  if (replan_period_steps < 1) return bad("replan_period_steps", "must be >= 1");
  if (camera_cooldown_steps < 0) return bad("camera_cooldown_steps", "must be >= 0");
  if (!(goal_switch_margin_m >= 0) || !std::isfinite(goal_switch_margin_m))
    return bad("goal_switch_margin_m", "must be finite and >= 0");
  if (!(footprint_m >= 0) || footprint_m > 1.0) return bad("footprint_m", "must be in [0, 1]");
  if (!(start_footprint_m >= 0) || start_footprint_m > 2.0) return bad("start_footprint_m", "must be in [0, 2]");
  if (value_prompt.empty()) return bad("value_prompt", "must not be empty");
  return std::nullopt;
}

Validation ExplorerConfig::validate() const {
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
  return std::nullopt;
}

namespace {
constexpr std::string_view kMethods[] = {"travexplorer", "frontier2d-value", "nearest-frontier", "frontier3d"};
constexpr std::string_view kAblations[] = {"no-penetration", "semantic-only", "no-active-perception", "no-value-map",
                                           "no-instance-fusion"};
}  // namespace

std::span<const std::string_view> explorer_methods() { return kMethods; }
std::span<const std::string_view> explorer_ablations() { return kAblations; }

void apply_method(ExplorerConfig& config, std::string_view method) {
  if (std::find(std::begin(kMethods), std::end(kMethods), method) == std::end(kMethods)) {
    std::string known;
    for (auto k : kMethods) known += (known.empty() ? "" : ", ") + std::string(k);
    throw ConfigError(ConfigIssue{"method", "unknown method '" + std::string(method) + "' (known: " + known + ")"});
  }
  ExplorerMethodConfig& m = config.method;
  m = ExplorerMethodConfig{};
  m.name = std::string(method);
  if (method == "travexplorer") return;
  if (method == "frontier2d-value") {
    // VLFM / ApexNav style: a 2-D map of the start floor (frontiers of the
    // projected map, M_g only: stairs are obstacles of the height band).
    m.frontier_mode = FrontierMode::Projected2D;
    m.single_floor = true;
    m.semantic_traversability = false;
    m.active_perception = false;
    return;
  }
  if (method == "nearest-frontier") {
    // CoW style: the nearest frontier, no value map, no tour; the detector
    // still decides when to stop.
    m.value_map = false;
    m.tour = false;
    return;
  }
  if (method == "frontier3d") {
    // FUEL style: unconstrained 3-D frontiers (free voxels next to unknown).
    m.frontier_mode = FrontierMode::Unconstrained3D;
    return;
  }
  std::string known;
  for (auto k : kMethods) known += (known.empty() ? "" : ", ") + std::string(k);
  throw ConfigError(ConfigIssue{"method", "unknown method '" + std::string(method) + "' (known: " + known + ")"});
}

void apply_ablation(ExplorerConfig& config, std::string_view ablation) {
  ExplorerMethodConfig& m = config.method;
  if (ablation == "no-penetration") {
    config.traversability.penetrating = false;
  } else if (ablation == "semantic-only") {
    m.semantic_only = true;
  } else if (ablation == "no-active-perception") {
    m.active_perception = false;
  } else if (ablation == "no-value-map") {
    m.value_map = false;
  } else if (ablation == "no-instance-fusion") {
    m.instance_fusion = false;
  } else {
    std::string known;
    for (auto k : kAblations) known += (known.empty() ? "" : ", ") + std::string(k);
    throw ConfigError(
        ConfigIssue{"ablation", "unknown ablation '" + std::string(ablation) + "' (known: " + known + ")"});
  }
  m.name += "+" + std::string(ablation);
}

// ---------------------------------------------------------------------------

struct Explorer::Impl {
  Impl(const ExplorerConfig& c, const std::string& target)
      : mapper(mapper_config(c)),
        map(mapper.map()),
        trav(mapper.traversability()),
        esdf(mapper.esdf()),
        frontiers(frontier_config(c), map.geometry()),
        perception(c.frontier.perception),
        instances(instance_config(c), std::vector<std::string>{target}, c.behaviour.landmark_queries),
        value(c.value_map, map.geometry()),
        search(c.path, map.geometry()),
        tour(c.tour),
        exec(c.execute) {
    if (c.control.mode == ExplorerControlMode::Continuous)
      control = std::make_unique<ContinuousController>(c.control.continuous, map.geometry().resolution_m());
  }
  std::unique_ptr<ContinuousController> control;  ///< continuous mode only

  static TraversableMapperConfig mapper_config(const ExplorerConfig& c) {
    return TraversableMapperConfig{c.map, c.traversability, c.inflation, c.esdf};
  }
  static FrontierConfig frontier_config(const ExplorerConfig& c) {
    FrontierConfig f = c.frontier;
    f.mode = c.method.frontier_mode;
    return f;
  }
  static InstanceMapConfig instance_config(const ExplorerConfig& c) {
    InstanceMapConfig i = c.instances;
    if (!c.method.instance_fusion) {
      // Single-frame detections: one detection above the detection threshold
      // makes an instance reliable (no accumulation of evidence, Eqs. 4-6).
      i.min_observations = 1;
      i.reliable_confidence = 0.0;
    }
    return i;
  }

  TraversableMapper mapper;
  VoxelMap& map;  // the mapper's layers, by their short names
  const TraversabilityLayer& trav;
  const Esdf& esdf;
  FrontierManager frontiers;
  ActivePerception perception;
  InstanceMap instances;
  ValueMap value;
  PathSearch search;
  TourPlanner tour;
  ExecuteReview exec;
  bool graph_built = false;

  std::vector<Candidate> pool;
  TourPlan empty_plan;
  const TourPlan* plan = nullptr;

  // Perception scratch.
  Mask traversable_mask;
  SegmentationResult segmentation;
  ScoreResult score;

  // Look-around script (actions still to emit).
  std::vector<ExplorerAction> script;
  int renewed_look_arounds = 0;
  int no_candidate_steps = 0;

  // Current goal.
  std::optional<uint64_t> goal_id;
  VoxelIndex goal_voxel;
  CandidateKind goal_kind = CandidateKind::GeometricFrontier;
  ExplorerAction last_action = ExplorerAction::Stop;

  // Cross-floor transition (Sec. V-A: O_stair starts it).
  bool transition = false;
  double transition_z0 = 0.0;
  int transition_steps = 0;
  int transition_stair = -1;
  std::vector<std::pair<int, int>> stair_uses;  // (cluster id, uses)
  // Steps spent pursuing each frontier (accumulated across goal switches) and
  // the budget set when it was first pursued; over budget it goes dormant.
  // A pursuit is also matched by place (goal within 1 m on the same storey):
  // a mode switch removes clusters and re-creates them with new ids.
  struct Pursuit {
    uint64_t id;
    Vec3 place;
    int steps;
    int budget;
  };
  std::vector<Pursuit> pursuits;
  /// The pursuit of `id` (or of a frontier pursued at `place`); a new one gets
  /// budget(), evaluated only then.
  template <class Budget>
  Pursuit& pursuit_of(uint64_t id, const Vec3& place, bool by_place, const Budget& budget) {
    for (Pursuit& p : pursuits)
      if (p.id == id) return p;
    for (Pursuit& p : pursuits)
      if (by_place && std::hypot(p.place.x() - place.x(), p.place.y() - place.y()) < 1.0 &&
          std::abs(p.place.z() - place.z()) < 0.6) {
        p.id = id;
        p.place = place;
        return p;
      }
    pursuits.push_back({id, place, 0, budget()});
    return pursuits.back();
  }
  std::vector<std::pair<int, int>> failed_targets;  // (target cluster id, step given up)
  bool target_failed(int cluster, int step, int retry) {
    for (size_t i = 0; i < failed_targets.size(); ++i)
      if (failed_targets[i].first == cluster) {
        if (step - failed_targets[i].second < retry) return true;
        failed_targets.erase(failed_targets.begin() + long(i));
        for (CachedGoal& g : goal_cache)
          if (g.cluster == cluster) g.step = std::numeric_limits<int>::min() / 2;  // fresh goal voxel
        return false;
      }
    return false;
  }
  bool target_ever_failed(int cluster) const {
    return std::any_of(failed_targets.begin(), failed_targets.end(), [&](const auto& f) { return f.first == cluster; });
  }
  void fail_target(int cluster, int step) {
    if (!target_ever_failed(cluster)) failed_targets.emplace_back(cluster, step);
  }

  // Stop handling.
  int align_attempts = 0;
  int last_plan_step = -1000;
  std::vector<int32_t> frontier_nodes;                     // scratch: frontier goal nodes
  std::vector<uint32_t> frontier_costs;                    // scratch: J_geo(x_r, .) of those
  std::vector<std::pair<int32_t, bool>> frontier_classes;  // scratch: (node, preferred) for the ranking's stop
  int camera_cooldown = 0;                                 // steps until active perception may move the camera again

  // Goal voxels of reliable instances, refreshed every goal_refresh_steps
  // (InstanceMap::goal_voxel scans the footprint's columns: too slow per step).
  struct CachedGoal {
    int cluster = 0;
    int step = -1000;
    std::optional<VoxelIndex> goal;
  };
  std::vector<CachedGoal> goal_cache;
  // Semantic utility per frontier id, refreshed every few steps (ValueMap::utility is O(radius^3)).
  struct CachedUtility {
    uint32_t frontier = 0;
    int step = -1000;
    VoxelIndex goal;
    double u = 0.0;
  };
  std::vector<CachedUtility> utility_cache;
  double utility_of(uint32_t frontier, const VoxelIndex& goal, int step, int refresh) {
    for (CachedUtility& e : utility_cache)
      if (e.frontier == frontier) {
        if (step - e.step >= refresh || !(e.goal == goal)) {
          e.u = std::clamp(value.utility(goal, trav), 0.0, 1.0);
          e.step = step;
          e.goal = goal;
        }
        return e.u;
      }
    if (utility_cache.size() > 256) utility_cache.erase(utility_cache.begin(), utility_cache.begin() + 128);
    utility_cache.push_back({frontier, step, goal, std::clamp(value.utility(goal, trav), 0.0, 1.0)});
    return utility_cache.back().u;
  }
  std::optional<VoxelIndex> cached_goal(const SemanticCluster& c, int step, int refresh) {
    for (CachedGoal& g : goal_cache)
      if (g.cluster == c.id) {
        if (step - g.step >= refresh || (g.goal && !trav.is_traversable(*g.goal))) {
          g.goal = instances.goal_voxel(c, trav, &map);
          g.step = step;
        }
        return g.goal;
      }
    goal_cache.push_back({c.id, step, instances.goal_voxel(c, trav, &map)});
    return goal_cache.back().goal;
  }

  // Progress watchdog.
  std::vector<Vec3> recent_positions;

  double start_floor_z = 0.0;
  bool started = false;

  int stair_uses_of(int cluster) const {
    for (const auto& [id, n] : stair_uses)
      if (id == cluster) return n;
    return 0;
  }
  /// A stair that failed (dormant goal, transition without candidates) ranks
  /// behind one that was used successfully: it counts as two uses.
  void fail_stair(int cluster) {
    add_stair_use(cluster);
    add_stair_use(cluster);
  }
  void add_stair_use(int cluster) {
    for (auto& [id, n] : stair_uses)
      if (id == cluster) {
        ++n;
        return;
      }
    stair_uses.emplace_back(cluster, 1);
  }
};

namespace {
/// Turn steps of a full look-around: look_around_turns discrete turns, or in
/// the continuous mode as many control periods at the yaw-rate limit as
/// cover the same angle.
int look_around_turn_steps(const ExplorerConfig& c) {
  const int turns = c.behaviour.look_around_turns;
  if (c.control.mode != ExplorerControlMode::Continuous) return turns;
  const auto& t = c.control.continuous.tracker;
  const double angle_rad = turns * c.execute.turn_step_deg * M_PI / 180.0;
  return int(std::ceil(angle_rad / (t.yaw_rate_max_radps * t.period_s) - 1e-9));
}
}  // namespace

Explorer::Explorer(const Config& config, const Segmenter* segmenter, const ImageTextScorer* scorer)
    : config_(config), segmenter_(segmenter), scorer_(scorer) {
  ensure_valid(config_);
  reset("object");
}

Explorer::~Explorer() = default;

void Explorer::reset(const std::string& target_category) {
  target_ = normalize_label(target_category);
  if (target_.empty()) throw InputError("", 0, "target_category", "must not be empty");
  impl_ = std::make_unique<Impl>(config_, target_);
  impl_->plan = &impl_->empty_plan;
  prompt_ = format_prompt(config_.behaviour.value_prompt, target_);
  queries_.clear();
  auto add = [&](const std::string& q) {
    const std::string n = normalize_label(q);
    if (std::find(queries_.begin(), queries_.end(), n) == queries_.end()) queries_.push_back(n);
  };
  add(target_);
  for (const auto& q : config_.behaviour.landmark_queries) add(q);
  for (const auto& q : config_.behaviour.traversable_categories) add(q);
  output_ = ExplorerOutput{};
  timings_ = ExplorerTimings{};
  steps_ = 0;
  path_world_.clear();
  goal_kind_ = GoalKind::None;
  goal_world_.reset();
  trajectory_.clear();
  if (config_.method.semantic_only) impl_->mapper.set_mode(TraversabilityMode::Semantic);
  // The look-around: look down, a full turn, look up.
  auto& script = impl_->script;
  if (config_.behaviour.look_around_down) script.push_back(ExplorerAction::LookDown);
  for (int i = 0; i < look_around_turn_steps(config_); ++i) script.push_back(ExplorerAction::TurnLeft);
  if (config_.behaviour.look_around_down) script.push_back(ExplorerAction::LookUp);
  std::reverse(script.begin(), script.end());  // popped from the back
}

const TraversableMapper& Explorer::mapper() const { return impl_->mapper; }
const VoxelMap& Explorer::map() const { return impl_->map; }
const TraversabilityLayer& Explorer::traversability() const { return impl_->trav; }
const IncrementalInflator& Explorer::inflator() const { return impl_->mapper.inflator(); }
const Esdf& Explorer::esdf() const { return impl_->esdf; }
const FrontierManager& Explorer::frontiers() const { return impl_->frontiers; }
const InstanceMap& Explorer::instances() const { return impl_->instances; }
const ValueMap& Explorer::value_map() const { return impl_->value; }
const PathSearch& Explorer::path_search() const { return impl_->search; }
const TourPlan& Explorer::tour() const { return *impl_->plan; }
std::span<const Candidate> Explorer::candidate_pool() const { return impl_->pool; }

const ExplorerOutput& Explorer::step(const ExplorerObservation& observation) {
  ExplorerPerception p;
  const auto t0 = Clock::now();
  Impl& s = *impl_;
  if (segmenter_ != nullptr) {
    PerceptionFrame frame;
    frame.rgb = observation.rgb;
    frame.depth = observation.depth;
    frame.instance_ids = observation.instance_ids;
    frame.frame_id = observation.frame_id;
    s.segmentation = segmenter_->segment(frame, queries_);
    p.segmentation = &s.segmentation;
    if (scorer_ != nullptr && config_.method.value_map) {
      s.score = scorer_->score(frame, prompt_);
      p.score = &s.score;
    }
  }
  const double perception_ms = ms_since(t0);
  const ExplorerOutput& out = step(observation, p);
  timings_.perception_ms = perception_ms;
  return out;
}

namespace {

/// Horizontal distance from p to the nearest point of the cluster and the
/// cluster's vertical extent.
struct ClusterGeometry {
  double horizontal_m = std::numeric_limits<double>::infinity();
  double z_min = std::numeric_limits<double>::infinity();
  double z_max = -std::numeric_limits<double>::infinity();
};

ClusterGeometry cluster_geometry(const SemanticCluster& c, const Vec3& p) {
  ClusterGeometry g;
  for (const Vec3f& q : c.points_world) {
    const double dx = q.x() - p.x(), dy = q.y() - p.y();
    g.horizontal_m = std::min(g.horizontal_m, std::sqrt(dx * dx + dy * dy));
    g.z_min = std::min(g.z_min, double(q.z()));
    g.z_max = std::max(g.z_max, double(q.z()));
  }
  return g;
}

/// Early stop of the frontier ranking search. The ranking keeps the
/// `limit` nearest reachable frontiers of the preferred class (on the
/// robot's storey, or off the floor a transition started from) when any is
/// reachable, else the `limit` nearest of the others. Targets settle in
/// order of J_geo, so the search may stop once `limit` preferred ones are
/// settled, or every preferred one is, or (with none preferred) `limit` of
/// the others: the kept set is the one the full search gives.
class NearestFrontiersStop final : public SearchStop {
 public:
  /// by_node: (goal node, preferred) per frontier, sorted by node.
  NearestFrontiersStop(std::span<const std::pair<int32_t, bool>> by_node, size_t limit)
      : by_node_(by_node), limit_(limit) {
    for (const auto& e : by_node_) preferred_total_ += e.second ? 1 : 0;
  }
  void settled(int32_t node, uint32_t /*cost_mm*/) override {
    auto it = std::lower_bound(by_node_.begin(), by_node_.end(), std::pair<int32_t, bool>(node, false));
    for (; it != by_node_.end() && it->first == node; ++it) ++(it->second ? preferred_found_ : others_found_);
  }
  [[nodiscard]] bool done() const override {
    if (preferred_found_ >= limit_) return true;
    if (preferred_total_ > 0) return preferred_found_ == preferred_total_;
    return others_found_ >= limit_;
  }

 private:
  std::span<const std::pair<int32_t, bool>> by_node_;
  size_t limit_;
  size_t preferred_total_ = 0, preferred_found_ = 0, others_found_ = 0;
};

}  // namespace

const ExplorerOutput& Explorer::step(const ExplorerObservation& obs, const ExplorerPerception& perception) {
  const auto t_start = Clock::now();
  Impl& s = *impl_;
  const ExplorerConfig& c = config_;
  const ExplorerBehaviourConfig& b = c.behaviour;
  timings_ = ExplorerTimings{};
  ++steps_;

  if (output_.phase == ExplorerPhase::Done) return output_;
  if (auto v = obs.K.validate()) throw InputError("", 0, "observation.K", v->what());
  if (obs.depth.width != obs.K.width || obs.depth.height != obs.K.height || obs.depth.data == nullptr)
    throw InputError(
        "", 0, "observation.depth",
        "must be " + std::to_string(obs.K.width) + "x" + std::to_string(obs.K.height) + " like the intrinsics");
  if (!obs.instance_ids.empty() && (obs.instance_ids.width != obs.K.width || obs.instance_ids.height != obs.K.height))
    throw InputError("", 0, "observation.instance_ids", "must have the depth image's size");
  if (!is_valid_pose(obs.T_world_camera))
    throw InputError("", 0, "observation.T_world_camera", "not a finite rigid transform");
  if (!is_valid_pose(obs.T_world_base))
    throw InputError("", 0, "observation.T_world_base", "not a finite rigid transform");

  const Vec3 x_r = obs.T_world_base.translation();
  const double yaw = yaw_of(obs.T_world_base);
  const PlanarPose pose{x_r, yaw};
  trajectory_.push_back({x_r, yaw});
  if (!s.started) {
    s.started = true;
    s.start_floor_z = x_r.z();
  }

  // --- 1. Review of the last forward action (Sec. V-C).
  auto t = Clock::now();
  // The path graph and the frontiers consume every map update.
  auto consume = [&](const MapUpdate& u) {
    const MapperTimings& mt = s.mapper.timings();
    timings_.inflation_ms += mt.inflation_ms;
    timings_.esdf_ms += mt.esdf_ms;
    auto t_fr = Clock::now();
    if (c.method.frontier_mode == FrontierMode::Traversable) s.frontiers.update(s.trav, *u.traversable);
    timings_.frontier_ms += ms_since(t_fr);
    auto t_graph = Clock::now();
    if (!s.graph_built) {
      s.search.rebuild(s.trav, &s.esdf);
      s.graph_built = true;
    } else {
      s.search.update(s.trav, *u.traversable, &s.esdf);
      s.search.update_costs(s.esdf, *u.esdf);
    }
    timings_.graph_ms += ms_since(t_graph);
  };
  // Continuous mode: only when the controller finds the body blocked (x_hat
  // of the last next_action is then 0.25 m ahead of the unmoved odometry).
  if (s.last_action == ExplorerAction::MoveForward && s.goal_id && (!s.control || s.control->take_blocked())) {
    const ReviewResult& r = s.exec.review(pose, s.map, s.goal_voxel);
    if (r.stuck && r.occupancy != nullptr) consume(s.mapper.propagate(*r.occupancy));
    if (r.dormant_goal) {
      if (s.goal_kind == CandidateKind::GeometricFrontier || s.goal_kind == CandidateKind::SemanticFrontier)
        s.frontiers.set_dormant(uint32_t(*s.goal_id));
      else if (s.goal_kind == CandidateKind::TargetObject)
        s.fail_target(int(*s.goal_id - kTargetIdBase), steps_);
      else if (s.goal_kind == CandidateKind::StairLandmark)
        s.fail_stair(int(*s.goal_id - kStairIdBase));
      s.goal_id.reset();
    }
  }
  timings_.control_ms += ms_since(t);

  // --- 2. Traversability sources and the mode (Sec. III-A).
  t = Clock::now();
  const SegmentationResult* seg = perception.segmentation;
  if (seg != nullptr && !seg->ok) seg = nullptr;
  int stair_pixels = 0;
  bool have_mask = false;
  if (seg != nullptr && (c.method.semantic_traversability || c.method.semantic_only)) {
    Mask& m = s.traversable_mask;
    if (m.width != obs.K.width || m.height != obs.K.height) m = Mask(obs.K.width, obs.K.height);
    std::fill(m.data.begin(), m.data.end(), uint8_t(0));
    const std::string& stairs_label = c.instances.stairs_label;
    for (const QueryMasks& q : seg->per_query) {
      const bool is_trav = std::find(b.traversable_categories.begin(), b.traversable_categories.end(), q.query) !=
                           b.traversable_categories.end();
      if (!is_trav) continue;
      for (const SegmentMask& sm : q.masks) {
        if (sm.mask.width != m.width || sm.mask.height != m.height) continue;
        if (sm.confidence < c.instances.min_detection_confidence) continue;
        // Every second pixel in u and v: at 5 cm voxels and 640 px over 79 deg
        // the kept pixels are still ~1 cm apart at 4 m, so no voxel is lost,
        // and update_semantic back-projects a quarter of the pixels.
        int count = 0;
        for (int v = 0; v < m.height; ++v) {
          const uint8_t* src = sm.mask.data.data() + size_t(v) * m.width;
          uint8_t* dst = m.data.data() + size_t(v) * m.width;
          for (int u = 0; u < m.width; ++u)
            if (src[u]) {
              ++count;
              if (((u | v) & 1) == 0) dst[u] = 1;
            }
        }
        if (q.query == stairs_label) stair_pixels += count;
        have_mask = true;
      }
    }
  }
  MapperFrame frame;
  frame.depth = obs.depth;
  frame.K = obs.K;
  frame.T_world_camera = obs.T_world_camera;
  frame.feet_world = x_r;
  // Proprioception: the robot stands on its footprint. At the start the disc
  // is larger (episodes start on a floor), closing the camera's blind zone
  // (0.49 m ahead at a 30 deg look-down) that M_s would otherwise leave
  // between the robot and the first segmented floor.
  frame.footprint_radius_m = steps_ == 1 ? b.start_footprint_m : b.footprint_m;
  frame.geometric = !c.method.semantic_only;
  if (have_mask) frame.traversable_mask = s.traversable_mask.view();
  if (c.method.semantic_traversability && !c.method.semantic_only) {
    double d_stairs = std::numeric_limits<double>::infinity();
    for (const SemanticCluster& cl : s.instances.clusters()) {
      if (!s.instances.is_landmark(cl.query)) continue;
      for (const Vec3f& q : cl.points_world) d_stairs = std::min(d_stairs, (q.cast<double>() - x_r).norm());
    }
    // The planner asks for m = s while it heads for a stair landmark or
    // crosses floors (Sec. V-A: O_stair starts the transition).
    const bool request = s.transition || (s.goal_id && s.goal_kind == CandidateKind::StairLandmark && goal_world_ &&
                                          (*goal_world_ - x_r).norm() < 2.5);
    // Stairs are detected when the mask is large enough and the instance map
    // holds a stair cluster (d_stairs finite).
    const bool stairs_detected = stair_pixels >= b.stairs_detected_pixels && std::isfinite(d_stairs);
    frame.mode = ModeInput{stairs_detected, d_stairs, request};
  }
  timings_.traversability_ms = ms_since(t);

  // --- 3. The map pipeline (occupancy, M_g/M_s and the mode, inflation,
  // M_trav, ESDF), then the frontiers and the path graph.
  const MapUpdate& map_update = s.mapper.integrate(frame);
  if (s.control) s.control->update_obstacles(*map_update.occupancy);
  timings_.mapping_ms = s.mapper.timings().mapping_ms;
  timings_.traversability_ms += s.mapper.timings().traversability_ms;
  consume(map_update);
  t = Clock::now();
  if (c.method.frontier_mode != FrontierMode::Traversable) s.frontiers.extract_baseline(s.map, x_r);
  timings_.frontier_ms += ms_since(t);

  // --- 5. Semantics: InstanceMap (Eqs. 4-6) and ValueMap (Eq. 7).
  t = Clock::now();
  if (seg != nullptr) s.instances.integrate(*seg, obs.depth, obs.K, obs.T_world_camera, s.map);
  if (c.method.value_map && perception.score != nullptr && perception.score->ok)
    s.value.update(std::clamp(perception.score->score, 0.0, 1.0), obs.depth, obs.K, obs.T_world_camera, s.trav);
  timings_.semantics_ms = ms_since(t);

  // --- 6. Active perception (Sec. III-D).
  t = Clock::now();
  CameraAction camera = CameraAction::None;
  if (c.method.active_perception && c.method.frontier_mode == FrontierMode::Traversable) {
    PerceptionInput in;
    in.robot_world = x_r;
    in.robot_support_z_m = x_r.z();
    in.yaw_rad = yaw;
    in.pitch_down_rad = obs.camera_pitch_down_rad;
    in.points_world = s.map.last_points_world();
    camera = s.perception.decide(s.frontiers, in).action;
  }
  timings_.frontier_ms += ms_since(t);

  // --- 7. Candidate pool and the tour (Sec. V-A).
  t = Clock::now();
  const double res = c.map.resolution_m;
  const GridGeometry& grid = s.map.geometry();
  std::vector<Candidate>& pool = s.pool;
  pool.clear();
  // Candidates whose goal J_geo(x_r, .) is M_inf are dropped from the pool
  // (one multi-target search): the lexicographic activation of Eq. A would
  // otherwise activate an unreachable target set and leave the robot idle
  // while reachable frontiers exist.
  const int32_t robot_node_now = s.search.snap_point(x_r);
  auto drop_unreachable = [&](size_t from) {
    if (from >= pool.size()) return;
    s.frontier_nodes.clear();
    for (size_t i = from; i < pool.size(); ++i) {
      int32_t n = s.search.node_of(pool[i].goal);
      if (n < 0) n = s.search.snap(pool[i].goal);
      s.frontier_nodes.push_back(n);
    }
    s.frontier_costs.assign(s.frontier_nodes.size(), kInfiniteCostMm);
    if (robot_node_now >= 0) s.search.search(robot_node_now, s.frontier_nodes, s.frontier_costs);
    size_t kept = from;
    for (size_t i = from; i < pool.size(); ++i)
      if (s.frontier_costs[i - from] < kInfiniteCostMm) pool[kept++] = pool[i];
    pool.resize(kept);
    s.frontier_nodes.clear();
  };
  // O_tar: reliable target instances with a goal voxel, best belief first.
  const SemanticCluster* best_target = nullptr;
  {
    std::vector<const SemanticCluster*> targets;
    for (const SemanticCluster& cl : s.instances.clusters()) {
      if (s.instances.is_landmark(cl.query) || !s.instances.is_reliable(cl)) continue;
      if (s.target_failed(cl.id, steps_, b.failed_target_retry_steps)) continue;
      targets.push_back(&cl);
    }
    std::sort(targets.begin(), targets.end(),
              [](const SemanticCluster* a, const SemanticCluster* b2) { return a->gamma * a->n > b2->gamma * b2->n; });
    for (const SemanticCluster* cl : targets) {
      const std::optional<VoxelIndex> goal = s.cached_goal(*cl, steps_, b.goal_refresh_steps);
      if (!goal) continue;
      if (c.method.single_floor && std::abs((goal->z + 1) * res - s.start_floor_z) > c.traversability.max_climb_m)
        continue;
      pool.push_back({kTargetIdBase + uint64_t(cl->id), CandidateKind::TargetObject, *goal, 0.0});
      if (best_target == nullptr) best_target = cl;
    }
    drop_unreachable(0);
  }
  // F: active reachable frontiers, nearest (J_geo) first, at most frontier_limit.
  {
    struct Near {
      double d2;
      const FrontierCluster* f;
    };
    std::vector<Near> near;
    for (const FrontierCluster& f : s.frontiers.clusters()) {
      if (f.dormant) continue;
      Vec3 rep = f.representative_world;
      int32_t node = s.search.node_of(f.representative);
      VoxelIndex goal = f.representative;
      if (node < 0) {
        node = s.search.snap(f.representative);
        if (node < 0) continue;
        goal = s.search.voxel_of(node);
      }
      rep = grid.center_of(goal);
      if (c.method.single_floor && std::abs((goal.z + 1) * res - s.start_floor_z) > c.traversability.max_climb_m)
        continue;
      near.push_back({(rep - x_r).squaredNorm(), &f});
      s.frontier_nodes.push_back(node);
    }
    const bool strict_storey = !s.transition && b.floor_first_band_m > 0;
    auto off_storey = [&](const FrontierCluster& f) {
      return std::abs(f.representative_world.z() - x_r.z()) > b.floor_first_band_m;
    };
    // During a cross-floor transition: the frontiers off the floor it started from.
    auto off_transition_floor = [&](const FrontierCluster& f) {
      return std::abs(f.representative_world.z() - s.transition_z0) > 0.3;
    };
    // Rank by J_geo from the robot (one multi-target search), so frontiers
    // that are near but unreachable (the floor below a stairwell, the other
    // side of a wall) do not crowd out reachable ones; unreachable ones drop out.
    if (robot_node_now >= 0 && !near.empty()) {
      s.frontier_costs.assign(s.frontier_nodes.size(), kInfiniteCostMm);
      s.frontier_classes.clear();
      for (size_t i = 0; i < near.size(); ++i) {
        const FrontierCluster& f = *near[i].f;
        const bool preferred = strict_storey ? !off_storey(f) : !s.transition || off_transition_floor(f);
        s.frontier_classes.emplace_back(s.frontier_nodes[i], preferred);
      }
      std::sort(s.frontier_classes.begin(), s.frontier_classes.end());
      NearestFrontiersStop stop(s.frontier_classes, size_t(std::max(b.frontier_limit, 0)));
      s.search.search(robot_node_now, s.frontier_nodes, s.frontier_costs, &stop);
      size_t kept = 0;
      for (size_t i = 0; i < near.size(); ++i)
        if (s.frontier_costs[i] < kInfiniteCostMm) near[kept++] = {double(s.frontier_costs[i]), near[i].f};
      near.resize(kept);
    }
    s.frontier_nodes.clear();
    if (strict_storey) {
      // Chain of exploration (Sec. V-A): the current storey is explored
      // before another one. While frontiers within floor_first_band_m of the
      // robot's support height are reachable, the ones beyond (up or down a
      // staircase) wait; when none are left they lead to the next floor.
      const double z = x_r.z();
      auto off_floor = [&](const Near& n) {
        return std::abs(n.f->representative_world.z() - z) > b.floor_first_band_m;
      };
      if (!std::all_of(near.begin(), near.end(), off_floor))
        near.erase(std::remove_if(near.begin(), near.end(), off_floor), near.end());
    }
    if (s.transition) {
      // During a cross-floor transition only frontiers off the floor the
      // transition started from count, while there are any.
      const bool any_off_floor =
          std::any_of(near.begin(), near.end(), [&](const Near& n) { return off_transition_floor(*n.f); });
      if (any_off_floor)
        near.erase(std::remove_if(near.begin(), near.end(), [&](const Near& n) { return !off_transition_floor(*n.f); }),
                   near.end());
    }
    std::sort(near.begin(), near.end(), [](const Near& a, const Near& b2) {
      if (a.d2 != b2.d2) return a.d2 < b2.d2;
      return a.f->id < b2.f->id;
    });
    if (near.size() > size_t(b.frontier_limit)) near.resize(size_t(b.frontier_limit));
    for (const Near& n : near) {
      VoxelIndex goal = n.f->representative;
      if (s.search.node_of(goal) < 0) goal = s.search.voxel_of(s.search.snap(goal));
      double u = 0.0;
      if (c.method.value_map) u = s.utility_of(n.f->id, goal, steps_, b.goal_refresh_steps / 2 + 1);
      pool.push_back(
          {n.f->id,
           n.f->source == FrontierSource::Semantic ? CandidateKind::SemanticFrontier : CandidateKind::GeometricFrontier,
           goal, u});
    }
  }
  // O_stair: reliable stair landmarks, least used first (Sec. V-A: only when
  // neither O_tar nor F is non-empty, so their goals are computed only then).
  const bool need_stairs = std::none_of(pool.begin(), pool.end(),
                                        [](const Candidate& cd) { return cd.kind != CandidateKind::StairLandmark; });
  if (need_stairs && !c.method.single_floor && (c.method.semantic_traversability || c.method.semantic_only)) {
    int min_uses = std::numeric_limits<int>::max();
    std::vector<std::pair<const SemanticCluster*, VoxelIndex>> stairs;
    for (const SemanticCluster& cl : s.instances.clusters()) {
      if (!s.instances.is_landmark(cl.query) || !s.instances.is_reliable(cl)) continue;
      if (s.transition && cl.id == s.transition_stair) continue;
      const std::optional<VoxelIndex> goal = s.cached_goal(cl, steps_, b.goal_refresh_steps);
      if (!goal) continue;
      stairs.emplace_back(&cl, *goal);
      min_uses = std::min(min_uses, s.stair_uses_of(cl.id));
    }
    const size_t first_stair = pool.size();
    for (const auto& [cl, goal] : stairs)
      if (s.stair_uses_of(cl->id) <= min_uses)
        pool.push_back({kStairIdBase + uint64_t(cl->id), CandidateKind::StairLandmark, goal, 0.0});
    drop_unreachable(first_stair);
  }

  const VoxelIndex robot_voxel = grid.index_of(Vec3(x_r - Vec3(0, 0, 1e-3)));
  // The tour is re-solved every replan_period_steps; in between the robot
  // holds its goal (if it is still in the pool and no target appeared) and
  // only the path to it is searched again.
  std::optional<size_t> held;
  if (b.replan_period_steps > 1 && s.goal_id && steps_ - s.last_plan_step < b.replan_period_steps) {
    const bool target_appeared =
        s.goal_kind != CandidateKind::TargetObject && std::any_of(pool.begin(), pool.end(), [](const Candidate& cd) {
          return cd.kind == CandidateKind::TargetObject;
        });
    if (!target_appeared)
      for (size_t j = 0; j < pool.size(); ++j)
        if (pool[j].id == *s.goal_id) held = j;
  }
  if (!held) {
    s.plan = &s.tour.plan(s.search, robot_voxel, pool);
    s.last_plan_step = steps_;
  }
  const TourPlan& plan = *s.plan;
  std::optional<size_t> next = held ? held : plan.next;
  if (!held && !c.method.tour && !plan.order.empty()) {
    // Greedy: the reachable candidate with the least J_geo(x_r, v) + J_front(v).
    int64_t best = std::numeric_limits<int64_t>::max();
    next.reset();
    for (size_t j = 0; j < plan.order.size(); ++j) {
      if (plan.robot_cost_mm[j] >= kInfiniteCostMm) continue;
      const int64_t cost = int64_t(plan.robot_cost_mm[j]) + s.tour.front_cost_mm(pool[plan.order[j]]);
      if (cost < best) best = cost, next = plan.order[j];
    }
  }
  // Commitment: keep the current goal while it stays in the pool, reachable
  // and in the same activated set, unless the new choice is better by
  // goal_switch_margin_m (re-solving every step would otherwise flip between
  // near-equal goals and turn the robot back and forth).
  if (!held && next && s.goal_id && pool[*next].id != *s.goal_id) {
    std::optional<size_t> cur_j, new_j;
    for (size_t j = 0; j < plan.order.size(); ++j) {
      if (pool[plan.order[j]].id == *s.goal_id) cur_j = j;
      if (plan.order[j] == *next) new_j = j;
    }
    if (cur_j && new_j && plan.robot_cost_mm[*cur_j] < kInfiniteCostMm &&
        pool[plan.order[*cur_j]].kind != CandidateKind::StairLandmark &&
        (pool[*next].kind == CandidateKind::TargetObject) ==
            (pool[plan.order[*cur_j]].kind == CandidateKind::TargetObject)) {
      const int64_t cur_cost = int64_t(plan.robot_cost_mm[*cur_j]) + s.tour.front_cost_mm(pool[plan.order[*cur_j]]);
      const int64_t new_cost = int64_t(plan.robot_cost_mm[*new_j]) + s.tour.front_cost_mm(pool[*next]);
      if (new_cost > cur_cost - int64_t(1000.0 * b.goal_switch_margin_m)) next = plan.order[*cur_j];
    }
  }
  std::optional<VoxelPath> path;
  if (next) {
    if (!held && next == plan.next && plan.path) {
      path = plan.path;
    } else {
      const int32_t src = s.search.snap(robot_voxel);
      const int32_t dst = s.search.node_of(pool[*next].goal) >= 0 ? s.search.node_of(pool[*next].goal)
                                                                  : s.search.snap(pool[*next].goal);
      path = s.search.find_path(src, dst);
      if (!path) next.reset();
    }
  }
  // Track the goal.
  if (next) {
    const Candidate& g = pool[*next];
    if (!s.goal_id || *s.goal_id != g.id) s.align_attempts = 0;
    s.goal_id = g.id;
    s.goal_voxel = g.goal;
    s.goal_kind = role_of(g);
    goal_world_ = grid.center_of(g.goal) + Vec3(0, 0, 0.5 * res);
    switch (role_of(g)) {
      case CandidateKind::TargetObject: goal_kind_ = GoalKind::Target; break;
      case CandidateKind::StairLandmark: goal_kind_ = GoalKind::Stair; break;
      case CandidateKind::GeometricFrontier: goal_kind_ = GoalKind::Frontier; break;
      case CandidateKind::SemanticFrontier: goal_kind_ = GoalKind::SemanticFrontier; break;
    }
    path_world_.clear();
    for (const VoxelIndex& v : path->voxels) path_world_.push_back(grid.center_of(v) + Vec3(0, 0, 0.5 * res));
    s.no_candidate_steps = 0;
  } else {
    s.goal_id.reset();
    goal_kind_ = GoalKind::None;
    goal_world_.reset();
    path_world_.clear();
  }
  timings_.planning_ms = ms_since(t);

  // --- 8. Decide the action.
  t = Clock::now();
  ExplorerOutput o;
  o.phase = ExplorerPhase::Explore;
  bool follow_path = false;  // continuous mode: the action follows path_world_
  auto finish = [&](ExplorerAction a) {
    o.action = a;
    s.last_action = a;
    if (s.control) {
      const ControlIntent intent = follow_path                      ? ControlIntent::FollowPath
                                   : a == ExplorerAction::TurnLeft  ? ControlIntent::TurnLeft
                                   : a == ExplorerAction::TurnRight ? ControlIntent::TurnRight
                                   : a == ExplorerAction::LookUp    ? ControlIntent::LookUp
                                   : a == ExplorerAction::LookDown  ? ControlIntent::LookDown
                                                                    : ControlIntent::Hold;
      // Support: a traversable voxel within 0.3 m below or above the curve point.
      const SupportCheck support = [&](const Vec3& p) {
        const GridGeometry& g = s.map.geometry();
        const VoxelIndex v = g.index_of(Vec3(p.x(), p.y(), p.z() - 0.5 * g.resolution_m()));
        const int32_t span = g.voxels_for(0.3);
        for (int32_t dz = -span; dz <= span; ++dz)
          if (s.trav.is_traversable({v.x, v.y, v.z + dz})) return true;
        return false;
      };
      const ContinuousControlOutput& cc = s.control->step(intent, path_world_, EsdfDistanceField(s.esdf), pose,
                                                          obs.camera_pitch_down_rad, obs.time_s, &support);
      o.velocity = VelocityCommand{cc.velocity.v_x_mps, cc.velocity.v_y_mps, cc.velocity.omega_z_radps};
      o.pitch_command_rad = cc.pitch_command_rad;
    }
    output_ = o;
    timings_.control_ms += ms_since(t);
    timings_.total_ms = ms_since(t_start);
    return std::cref(output_);
  };
  auto turn_towards = [&](const Vec3& p) {
    const double want = std::atan2(p.y() - x_r.y(), p.x() - x_r.x());
    return wrap_angle(want - yaw) > 0 ? ExplorerAction::TurnLeft : ExplorerAction::TurnRight;
  };

  // Progress watchdog (look-around steps do not count).
  if (s.script.empty()) s.recent_positions.push_back(x_r);
  // Continuous mode: the same distance budget in control periods (a period
  // moves cruise * period, a discrete step forward_step_m).
  const size_t window =
      s.control
          ? size_t(std::ceil(b.max_stuck_steps * c.execute.forward_step_m /
                             (c.control.continuous.tracker.path_speed_mps * c.control.continuous.tracker.period_s)))
          : size_t(b.max_stuck_steps);
  if (s.recent_positions.size() > window) s.recent_positions.erase(s.recent_positions.begin());

  // The stop test: a reliable target within stop distance on this storey, visible now.
  if (best_target != nullptr) {
    o.phase = ExplorerPhase::Approach;
    for (const SemanticCluster& target_cluster : s.instances.clusters()) {
      const SemanticCluster* cl = &target_cluster;
      if (s.instances.is_landmark(cl->query) || !s.instances.is_reliable(*cl)) continue;
      const ClusterGeometry g = cluster_geometry(*cl, x_r);
      const bool same_storey = g.z_max > x_r.z() - b.stop_max_rise_m && g.z_min < x_r.z() + b.stop_max_drop_m;
      if (g.horizontal_m > b.stop_distance_m || !same_storey) continue;
      const int visible = s.instances.visible_support(*cl, obs.K, obs.T_world_camera, s.map);
      if (visible >= c.instances.min_visible_points) {
        o.phase = ExplorerPhase::Done;
        o.stop_reason = ExplorerStopReason::TargetReached;
        return finish(ExplorerAction::Stop);
      }
      // A target given up as a goal still stops the robot when it comes into
      // view within reach, but is not aligned to again.
      if (s.target_ever_failed(cl->id)) continue;
      // Within reach but not in view: face it (and level the camera).
      if (++s.align_attempts > 16) {
        s.fail_target(cl->id, steps_);
        break;
      }
      const Vec3 centre = cl->centroid_world;
      const double d_yaw = wrap_angle(std::atan2(centre.y() - x_r.y(), centre.x() - x_r.x()) - yaw);
      if (std::abs(d_yaw) > 0.3) return finish(turn_towards(centre));
      if (obs.camera_pitch_down_rad > 0.1) return finish(ExplorerAction::LookUp);
      if (obs.camera_pitch_down_rad < -0.1) return finish(ExplorerAction::LookDown);
      return finish(ExplorerAction::TurnLeft);
    }
  }

  // Scripted look-around (abandoned as soon as a reliable target is the goal).
  if (!s.script.empty()) {
    if (best_target != nullptr && next && pool[*next].kind == CandidateKind::TargetObject) {
      s.script.clear();
      if (obs.camera_pitch_down_rad > 0.1) return finish(ExplorerAction::LookUp);
    } else {
      o.phase = ExplorerPhase::LookAround;
      const ExplorerAction a = s.script.back();
      s.script.pop_back();
      return finish(a);
    }
  }

  // Stuck watchdog (outside the look-around).
  if (s.recent_positions.size() >= window && (s.recent_positions.front() - s.recent_positions.back()).norm() < 0.25 &&
      [&] {
        double spread = 0;
        for (const Vec3& p : s.recent_positions) spread = std::max(spread, (p - s.recent_positions.front()).norm());
        return spread < 0.5;
      }()) {
    o.phase = ExplorerPhase::Done;
    o.stop_reason = ExplorerStopReason::Stuck;
    return finish(ExplorerAction::Stop);
  }

  // Cross-floor transition bookkeeping.
  if (s.transition) {
    ++s.transition_steps;
    if (std::abs(x_r.z() - s.transition_z0) > 2.0 || s.transition_steps > 250) {
      s.transition = false;
      s.add_stair_use(s.transition_stair);
    }
  }

  if (!next) {
    if (++s.no_candidate_steps >= b.no_candidate_steps) {
      if (s.transition) {
        s.transition = false;
        s.fail_stair(s.transition_stair);
        s.no_candidate_steps = 0;
      } else if (s.renewed_look_arounds < b.max_renewed_look_arounds) {
        ++s.renewed_look_arounds;
        s.no_candidate_steps = 0;
        for (int i = 0; i < look_around_turn_steps(c); ++i) s.script.push_back(ExplorerAction::TurnLeft);
      } else {
        o.phase = ExplorerPhase::Done;
        o.stop_reason = ExplorerStopReason::NoFrontier;
        return finish(ExplorerAction::Stop);
      }
    }
    if (obs.camera_pitch_down_rad > 0.1) return finish(ExplorerAction::LookUp);
    return finish(ExplorerAction::TurnLeft);
  }

  // Camera decisions of active perception cost one step each in the discrete mode.
  // A cooldown keeps it from nodding every few steps.
  if (s.camera_cooldown > 0) --s.camera_cooldown;
  if (s.camera_cooldown == 0 && camera == CameraAction::LookDown &&
      obs.camera_pitch_down_rad < c.frontier.perception.look_down_pitch_rad - 0.1) {
    s.camera_cooldown = b.camera_cooldown_steps;
    return finish(ExplorerAction::LookDown);
  }
  if (s.camera_cooldown == 0 && camera == CameraAction::LookUp && obs.camera_pitch_down_rad > 0.1) {
    s.camera_cooldown = b.camera_cooldown_steps;
    return finish(ExplorerAction::LookUp);
  }

  // Pursuit budget: a frontier pursued for longer than 40 steps plus 8 per
  // metre of its first path is given up (dormant). It breaks limit cycles,
  // e.g. a mode switch that swaps the best frontier each time the robot
  // turns back towards the other one.
  if (is_frontier(role_of(pool[*next])) && b.frontier_pursuit_base_steps > 0) {
    auto& p = s.pursuit_of(pool[*next].id, grid.center_of(pool[*next].goal), b.frontier_pursuit_by_place, [&] {
      double length_m = 0;
      for (size_t i = 1; i < path_world_.size(); ++i) length_m += (path_world_[i] - path_world_[i - 1]).norm();
      return b.frontier_pursuit_base_steps + int(b.frontier_pursuit_steps_per_m * length_m);
    });
    if (++p.steps > p.budget) {
      s.frontiers.set_dormant(uint32_t(pool[*next].id));
      s.goal_id.reset();
    }
  }
  // Execute: follow the path to the goal.
  const DiscreteAction a = s.exec.next_action(pose, path_world_);
  if (a == DiscreteAction::Stop) {
    // At the goal: frontiers not cleared by arriving are irreducible; a stair
    // goal starts the cross-floor transition; a target goal that does not
    // satisfy the stop test is given up.
    const Candidate& g = pool[*next];
    switch (role_of(g)) {
      case CandidateKind::GeometricFrontier:
      case CandidateKind::SemanticFrontier: s.frontiers.set_dormant(uint32_t(g.id)); break;
      case CandidateKind::StairLandmark:
        if (!s.transition) {
          s.transition = true;
          s.transition_z0 = x_r.z();
          s.transition_steps = 0;
          s.transition_stair = int(g.id - kStairIdBase);
        } else {
          s.add_stair_use(int(g.id - kStairIdBase));
        }
        break;
      case CandidateKind::TargetObject: s.fail_target(int(g.id - kTargetIdBase), steps_); break;
    }
    s.goal_id.reset();
    return finish(goal_world_ ? turn_towards(*goal_world_) : ExplorerAction::TurnLeft);
  }
  follow_path = true;
  switch (a) {
    case DiscreteAction::MoveForward: return finish(ExplorerAction::MoveForward);
    case DiscreteAction::TurnLeft: return finish(ExplorerAction::TurnLeft);
    case DiscreteAction::TurnRight: return finish(ExplorerAction::TurnRight);
    case DiscreteAction::Stop: break;
  }
  return finish(ExplorerAction::TurnLeft);
}

}  // namespace travexplorer
