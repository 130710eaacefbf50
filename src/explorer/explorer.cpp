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

const char* to_string(GoalKind kind) {
  switch (kind) {
    case GoalKind::None: return "none";
    case GoalKind::Target: return "target";
    case GoalKind::Stair: return "stair";
    case GoalKind::Frontier: return "frontier";
    case GoalKind::SemanticFrontier: return "semantic_frontier";
  }
  return "?";
}

Validation ExplorerBehaviourConfig::validate() const {
  auto bad = [](const std::string& f, const std::string& m) { return ConfigIssue{"Explorer." + f, m}; };
  if (traversable_categories.empty()) return bad("traversable_categories", "must not be empty");
  if (stairs_detected_pixels < 1) return bad("stairs_detected_pixels", "must be >= 1");
  if (!(footprint_m >= 0) || footprint_m > 1.0) return bad("footprint_m", "must be in [0, 1]");
  if (!(start_footprint_m >= 0) || start_footprint_m > 2.0) return bad("start_footprint_m", "must be in [0, 2]");
  if (value_prompt.empty()) return bad("value_prompt", "must not be empty");
  if (auto v = pool.validate()) return v;
  return policy.validate();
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

namespace {

/// Turn steps of a full look-around: look_around_turns discrete turns, or in
/// the continuous mode as many control periods at the yaw-rate limit as
/// cover the same angle.
int look_around_turn_steps(const ExplorerConfig& c) {
  const int turns = c.behaviour.policy.look_around_turns;
  if (c.control.mode != ExplorerControlMode::Continuous) return turns;
  const auto& t = c.control.continuous.tracker;
  const double angle_rad = turns * c.execute.turn_step_deg * M_PI / 180.0;
  return int(std::ceil(angle_rad / (t.yaw_rate_max_radps * t.period_s) - 1e-9));
}

/// The progress watchdog's window: max_stuck_steps, or in the continuous mode
/// the same distance in control periods (a period moves cruise x period, a
/// discrete step forward_step_m).
size_t watchdog_window(const ExplorerConfig& c) {
  const int steps = c.behaviour.policy.max_stuck_steps;
  if (c.control.mode != ExplorerControlMode::Continuous) return size_t(steps);
  const auto& t = c.control.continuous.tracker;
  return size_t(std::ceil(steps * c.execute.forward_step_m / (t.path_speed_mps * t.period_s)));
}

/// The tour planner's config; deterministic: the ATSP without a wall clock.
TourPlannerConfig tour_config(const ExplorerConfig& c) {
  TourPlannerConfig t = c.tour;
  if (c.behaviour.deterministic) t.atsp.time_limit_s = std::numeric_limits<double>::infinity();
  return t;
}

CandidatePoolMethod pool_method(const ExplorerConfig& c) {
  CandidatePoolMethod m;
  m.value_map = c.method.value_map;
  m.stairs = !c.method.single_floor && (c.method.semantic_traversability || c.method.semantic_only);
  m.single_floor = c.method.single_floor;
  m.max_climb_m = c.traversability.max_climb_m;
  return m;
}

InstanceMapConfig instance_config(const ExplorerConfig& c) {
  InstanceMapConfig i = c.instances;
  if (!c.method.instance_fusion) {
    // Single-frame detections: one detection above the detection threshold
    // makes an instance reliable (no accumulation of evidence, Eqs. 4-6).
    i.min_observations = 1;
    i.reliable_confidence = 0.0;
  }
  return i;
}

FrontierConfig frontier_config(const ExplorerConfig& c) {
  FrontierConfig f = c.frontier;
  f.mode = c.method.frontier_mode;
  return f;
}

/// Horizontal distance from p to the nearest point of the cluster and the
/// cluster's vertical extent.
StopTarget stop_target_of(const SemanticCluster& c, const Vec3& p, bool given_up) {
  StopTarget t;
  t.horizontal_m = std::numeric_limits<double>::infinity();
  t.z_min_m = std::numeric_limits<double>::infinity();
  t.z_max_m = -std::numeric_limits<double>::infinity();
  for (const Vec3f& q : c.points_world) {
    const double dx = q.x() - p.x(), dy = q.y() - p.y();
    t.horizontal_m = std::min(t.horizontal_m, std::sqrt(dx * dx + dy * dy));
    t.z_min_m = std::min(t.z_min_m, double(q.z()));
    t.z_max_m = std::max(t.z_max_m, double(q.z()));
  }
  t.centre_world = c.centroid_world;
  t.given_up = given_up;
  return t;
}

GoalKind goal_kind_of(CandidateKind k) {
  switch (k) {
    case CandidateKind::TargetObject: return GoalKind::Target;
    case CandidateKind::StairLandmark: return GoalKind::Stair;
    case CandidateKind::GeometricFrontier: return GoalKind::Frontier;
    case CandidateKind::SemanticFrontier: return GoalKind::SemanticFrontier;
  }
  return GoalKind::None;
}

/// The robot's pose this step.
struct StepPose {
  Vec3 x_r = Vec3::Zero();
  double yaw = 0.0;
  PlanarPose planar;
};

}  // namespace

/// The explorer's parts and its state between steps. The step is composed in
/// Explorer::step from the member functions below, in the order of Fig. 2.
struct Explorer::Impl {
  Impl(const ExplorerConfig& c, const std::string& target)
      : mapper(TraversableMapperConfig{c.map, c.traversability, c.inflation, c.esdf}),
        frontiers(frontier_config(c), mapper.geometry()),
        perception(c.frontier.perception),
        instances(instance_config(c), std::vector<std::string>{target}, c.behaviour.landmark_queries),
        value(c.value_map, mapper.geometry()),
        search(c.path, mapper.geometry()),
        tour(tour_config(c)),
        exec(c.execute),
        pool(c.behaviour.pool, pool_method(c)),
        pursuits(c.behaviour.policy),
        transition(c.behaviour.policy),
        watchdog(c.behaviour.policy, watchdog_window(c)) {
    if (c.control.mode == ExplorerControlMode::Continuous) {
      ContinuousControlConfig cc = c.control.continuous;
      if (c.behaviour.deterministic) cc.optimizer.time_budget_s = std::numeric_limits<double>::infinity();
      control = std::make_unique<ContinuousController>(cc, mapper.geometry().resolution_m());
    }
  }

  void review(Explorer& e, const StepPose& p);
  void update_maps(Explorer& e, const ExplorerObservation& obs, const ExplorerPerception& perception,
                   const StepPose& p);
  [[nodiscard]] CameraAction decide_camera(Explorer& e, const ExplorerObservation& obs, const StepPose& p);
  [[nodiscard]] std::optional<size_t> choose_goal(Explorer& e, const StepPose& p);
  const ExplorerOutput& decide(Explorer& e, const ExplorerObservation& obs, const StepPose& p,
                               std::optional<size_t> next, CameraAction camera);
  const ExplorerOutput& finish(Explorer& e, const ExplorerObservation& obs, const StepPose& p, ExplorerOutput o,
                               ExplorerAction a, bool follow_path);
  /// The stop test over the reliable targets (fills stop_targets / stop_clusters).
  StopDecision test_stop(Explorer& e, const ExplorerObservation& obs, const StepPose& p);
  /// The traversable-category masks OR-ed into traversable_mask (every second
  /// pixel); returns the stair pixels, or -1 when there is no mask.
  int traversable_mask_of(const ExplorerConfig& c, const SegmentationResult& seg, const CameraIntrinsics& K);
  /// The path graph and the frontiers consume every map update.
  void consume(Explorer& e, const MapUpdate& u);

  TraversableMapper mapper;
  FrontierManager frontiers;
  ActivePerception perception;
  InstanceMap instances;
  ValueMap value;
  PathSearch search;
  TourPlanner tour;
  ExecuteReview exec;
  CandidatePool pool;
  std::unique_ptr<ContinuousController> control;  ///< continuous mode only
  bool graph_built = false;

  TourPlan empty_plan;
  const TourPlan* plan = nullptr;

  // Perception scratch.
  Mask traversable_mask;
  SegmentationResult segmentation;
  ScoreResult score;

  // The policy's state (explorer_policy.hpp).
  LookAround look;
  PursuitBudget pursuits;
  StairTransition transition;
  ProgressWatchdog watchdog;
  int renewed_look_arounds = 0;
  int no_candidate_steps = 0;
  int align_attempts = 0;
  int last_plan_step = -1000;
  int camera_cooldown = 0;  ///< steps until active perception may move the camera again
  double start_floor_z = 0.0;
  bool started = false;
  std::vector<StopTarget> stop_targets;
  std::vector<const SemanticCluster*> stop_clusters;
  Clock::time_point decide_start;  ///< start of decide() (control timing)

  // Current goal.
  std::optional<uint64_t> goal_id;
  VoxelIndex goal_voxel;
  CandidateKind goal_kind = CandidateKind::GeometricFrontier;
  uint32_t goal_source = 0;
  ExplorerAction last_action = ExplorerAction::Stop;
};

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
  impl_->look.start(look_around_turn_steps(config_), config_.behaviour.policy.look_around_down);
}

const TraversableMapper& Explorer::mapper() const { return impl_->mapper; }
const VoxelMap& Explorer::map() const { return impl_->mapper.map(); }
const TraversabilityLayer& Explorer::traversability() const { return impl_->mapper.traversability(); }
const IncrementalInflator& Explorer::inflator() const { return impl_->mapper.inflator(); }
const Esdf& Explorer::esdf() const { return impl_->mapper.esdf(); }
const FrontierManager& Explorer::frontiers() const { return impl_->frontiers; }
const InstanceMap& Explorer::instances() const { return impl_->instances; }
const ValueMap& Explorer::value_map() const { return impl_->value; }
const PathSearch& Explorer::path_search() const { return impl_->search; }
const TourPlan& Explorer::tour() const { return *impl_->plan; }
std::span<const Candidate> Explorer::candidate_pool() const { return impl_->pool.candidates(); }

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

void validate_observation(const ExplorerObservation& obs) {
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
}

}  // namespace

const ExplorerOutput& Explorer::step(const ExplorerObservation& obs, const ExplorerPerception& perception) {
  t_step_ = Clock::now();
  Impl& s = *impl_;
  timings_ = ExplorerTimings{};
  ++steps_;
  if (output_.phase == ExplorerPhase::Done) return output_;
  validate_observation(obs);

  StepPose p;
  p.x_r = obs.T_world_base.translation();
  p.yaw = yaw_of(obs.T_world_base);
  p.planar = PlanarPose{p.x_r, p.yaw};
  trajectory_.push_back({p.x_r, p.yaw});
  if (!s.started) {
    s.started = true;
    s.start_floor_z = p.x_r.z();
  }
  s.review(*this, p);                                          // 1. review of the last forward action (Sec. V-C)
  s.update_maps(*this, obs, perception, p);                    // 2-5. maps, frontiers, path graph, semantics
  const CameraAction camera = s.decide_camera(*this, obs, p);  // 6. active perception (Sec. III-D)
  const std::optional<size_t> next = s.choose_goal(*this, p);  // 7. pool and tour (Sec. V-A)
  return s.decide(*this, obs, p, next, camera);                // 8. the action
}

void Explorer::Impl::consume(Explorer& e, const MapUpdate& u) {
  const ExplorerConfig& c = e.config_;
  const MapperTimings& mt = mapper.timings();
  e.timings_.inflation_ms += mt.inflation_ms;
  e.timings_.esdf_ms += mt.esdf_ms;
  auto t = Clock::now();
  if (c.method.frontier_mode == FrontierMode::Traversable) frontiers.update(mapper.traversability(), *u.traversable);
  e.timings_.frontier_ms += ms_since(t);
  t = Clock::now();
  if (!graph_built) {
    search.rebuild(mapper.traversability(), &mapper.esdf());
    graph_built = true;
  } else {
    search.update(mapper.traversability(), *u.traversable, &mapper.esdf());
    search.update_costs(mapper.esdf(), *u.esdf);
  }
  e.timings_.graph_ms += ms_since(t);
}

void Explorer::Impl::review(Explorer& e, const StepPose& p) {
  const auto t = Clock::now();
  // Continuous mode: only when the controller finds the body blocked (x_hat
  // of the last next_action is then 0.25 m ahead of the unmoved odometry).
  if (last_action == ExplorerAction::MoveForward && goal_id && (!control || control->take_blocked())) {
    const ReviewResult& r = exec.review(p.planar, mapper.map(), goal_voxel);
    if (r.stuck && r.occupancy != nullptr) consume(e, mapper.propagate(*r.occupancy));
    if (r.dormant_goal) {
      if (is_frontier(goal_kind))
        frontiers.set_dormant(goal_source);
      else if (goal_kind == CandidateKind::TargetObject)
        pool.fail_target(int(goal_source), e.steps_);
      else if (goal_kind == CandidateKind::StairLandmark)
        pool.fail_stair(int(goal_source));
      goal_id.reset();
    }
  }
  e.timings_.control_ms += ms_since(t);
}

int Explorer::Impl::traversable_mask_of(const ExplorerConfig& c, const SegmentationResult& seg,
                                        const CameraIntrinsics& K) {
  const ExplorerBehaviourConfig& b = c.behaviour;
  Mask& m = traversable_mask;
  if (m.width != K.width || m.height != K.height) m = Mask(K.width, K.height);
  std::fill(m.data.begin(), m.data.end(), uint8_t(0));
  int stair_pixels = 0;
  bool have_mask = false;
  for (const QueryMasks& q : seg.per_query) {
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
      if (q.query == c.instances.stairs_label) stair_pixels += count;
      have_mask = true;
    }
  }
  return have_mask ? stair_pixels : -1;
}

void Explorer::Impl::update_maps(Explorer& e, const ExplorerObservation& obs, const ExplorerPerception& perception,
                                 const StepPose& p) {
  const ExplorerConfig& c = e.config_;
  const ExplorerBehaviourConfig& b = c.behaviour;
  // Traversability sources and the mode (Sec. III-A).
  auto t = Clock::now();
  const SegmentationResult* seg = perception.segmentation;
  if (seg != nullptr && !seg->ok) seg = nullptr;
  const int stair_pixels = seg != nullptr && (c.method.semantic_traversability || c.method.semantic_only)
                               ? traversable_mask_of(c, *seg, obs.K)
                               : -1;
  MapperFrame frame;
  frame.depth = obs.depth;
  frame.K = obs.K;
  frame.T_world_camera = obs.T_world_camera;
  frame.feet_world = p.x_r;
  // Proprioception: the robot stands on its footprint. At the start the disc
  // is larger (episodes start on a floor), closing the camera's blind zone
  // (0.49 m ahead at a 30 deg look-down) that M_s would otherwise leave
  // between the robot and the first segmented floor.
  frame.footprint_radius_m = e.steps_ == 1 ? b.start_footprint_m : b.footprint_m;
  frame.geometric = !c.method.semantic_only;
  if (stair_pixels >= 0) frame.traversable_mask = traversable_mask.view();
  if (c.method.semantic_traversability && !c.method.semantic_only) {
    double d_stairs = std::numeric_limits<double>::infinity();
    for (const SemanticCluster& cl : instances.clusters()) {
      if (!instances.is_landmark(cl.query)) continue;
      for (const Vec3f& q : cl.points_world) d_stairs = std::min(d_stairs, (q.cast<double>() - p.x_r).norm());
    }
    // The planner asks for m = s while it heads for a stair landmark or
    // crosses floors (Sec. V-A: O_stair starts the transition).
    const bool request =
        transition.active() || (goal_id && goal_kind == CandidateKind::StairLandmark && e.goal_world_ &&
                                (*e.goal_world_ - p.x_r).norm() < b.policy.stair_request_distance_m);
    // Stairs are detected when the mask is large enough and the instance map
    // holds a stair cluster (d_stairs finite).
    const bool stairs_detected = stair_pixels >= b.stairs_detected_pixels && std::isfinite(d_stairs);
    frame.mode = ModeInput{stairs_detected, d_stairs, request};
  }
  e.timings_.traversability_ms = ms_since(t);

  // The map pipeline (occupancy, M_g/M_s and the mode, inflation, M_trav,
  // ESDF), then the frontiers and the path graph.
  const MapUpdate& map_update = mapper.integrate(frame);
  if (control) control->update_obstacles(*map_update.occupancy);
  e.timings_.mapping_ms = mapper.timings().mapping_ms;
  e.timings_.traversability_ms += mapper.timings().traversability_ms;
  consume(e, map_update);
  t = Clock::now();
  if (c.method.frontier_mode != FrontierMode::Traversable) frontiers.extract_baseline(mapper.map(), p.x_r);
  e.timings_.frontier_ms += ms_since(t);

  // Semantics: InstanceMap (Eqs. 4-6) and ValueMap (Eq. 7).
  t = Clock::now();
  if (seg != nullptr) instances.integrate(*seg, obs.depth, obs.K, obs.T_world_camera, mapper.map());
  if (c.method.value_map && perception.score != nullptr && perception.score->ok)
    value.update(std::clamp(perception.score->score, 0.0, 1.0), obs.depth, obs.K, obs.T_world_camera,
                 mapper.traversability());
  e.timings_.semantics_ms = ms_since(t);
}

CameraAction Explorer::Impl::decide_camera(Explorer& e, const ExplorerObservation& obs, const StepPose& p) {
  const ExplorerConfig& c = e.config_;
  const auto t = Clock::now();
  CameraAction camera = CameraAction::None;
  if (c.method.active_perception && c.method.frontier_mode == FrontierMode::Traversable) {
    PerceptionInput in;
    in.robot_world = p.x_r;
    in.robot_support_z_m = p.x_r.z();
    in.yaw_rad = p.yaw;
    in.pitch_down_rad = obs.camera_pitch_down_rad;
    in.points_world = mapper.map().last_points_world();
    camera = perception.decide(frontiers, in).action;
  }
  e.timings_.frontier_ms += ms_since(t);
  return camera;
}

std::optional<size_t> Explorer::Impl::choose_goal(Explorer& e, const StepPose& p) {
  const ExplorerConfig& c = e.config_;
  const ExplorerPolicyConfig& pc = c.behaviour.policy;
  const auto t = Clock::now();
  const GridGeometry& grid = mapper.geometry();
  const double res = grid.resolution_m();
  const std::vector<Candidate>& candidates = pool.build(
      PoolInputs{frontiers, instances, mapper.traversability(), mapper.map(), value, search, p.x_r, start_floor_z,
                 e.steps_, TransitionView{transition.active(), transition.z0_m(), transition.stair()}});

  const VoxelIndex robot_voxel = grid.index_of(Vec3(p.x_r - Vec3(0, 0, 1e-3)));
  // The tour is re-solved every replan_period_steps; in between the robot
  // holds its goal (if it is still in the pool and no target appeared) and
  // only the path to it is searched again.
  std::optional<size_t> held;
  if (pc.replan_period_steps > 1 && goal_id && e.steps_ - last_plan_step < pc.replan_period_steps) {
    const bool target_appeared = goal_kind != CandidateKind::TargetObject &&
                                 std::any_of(candidates.begin(), candidates.end(), [](const Candidate& cd) {
                                   return cd.kind == CandidateKind::TargetObject;
                                 });
    if (!target_appeared)
      for (size_t j = 0; j < candidates.size(); ++j)
        if (candidates[j].id == *goal_id) held = j;
  }
  if (!held) {
    plan = &tour.plan(search, robot_voxel, candidates);
    last_plan_step = e.steps_;
  }
  const TourPlan& tp = *plan;
  std::optional<size_t> next = held ? held : tp.next;
  if (!held && !c.method.tour && !tp.order.empty()) {
    // Greedy: the reachable candidate with the least J_geo(x_r, v) + J_front(v).
    int64_t best = std::numeric_limits<int64_t>::max();
    next.reset();
    for (size_t j = 0; j < tp.order.size(); ++j) {
      if (tp.robot_cost_mm[j] >= kInfiniteCostMm) continue;
      const int64_t cost = int64_t(tp.robot_cost_mm[j]) + tour.front_cost_mm(candidates[tp.order[j]]);
      if (cost < best) best = cost, next = tp.order[j];
    }
  }
  // Commitment: keep the current goal while it stays in the pool, reachable
  // and in the same activated set, unless the new choice is better by
  // goal_switch_margin_m (re-solving every step would otherwise flip between
  // near-equal goals and turn the robot back and forth).
  if (!held && next && goal_id && candidates[*next].id != *goal_id) {
    std::optional<size_t> cur_j, new_j;
    for (size_t j = 0; j < tp.order.size(); ++j) {
      if (candidates[tp.order[j]].id == *goal_id) cur_j = j;
      if (tp.order[j] == *next) new_j = j;
    }
    if (cur_j && new_j && tp.robot_cost_mm[*cur_j] < kInfiniteCostMm &&
        candidates[tp.order[*cur_j]].kind != CandidateKind::StairLandmark &&
        (candidates[*next].kind == CandidateKind::TargetObject) ==
            (candidates[tp.order[*cur_j]].kind == CandidateKind::TargetObject)) {
      const int64_t cur_cost = int64_t(tp.robot_cost_mm[*cur_j]) + tour.front_cost_mm(candidates[tp.order[*cur_j]]);
      const int64_t new_cost = int64_t(tp.robot_cost_mm[*new_j]) + tour.front_cost_mm(candidates[*next]);
      if (keep_current_goal(cur_cost, new_cost, pc.goal_switch_margin_m)) next = tp.order[*cur_j];
    }
  }
  // The tour's own path when its next goal is taken, else a search (the
  // tour's path is read in place, not copied).
  std::optional<VoxelPath> searched;
  const VoxelPath* path = nullptr;
  if (next) {
    if (!held && next == tp.next && tp.path) {
      path = &*tp.path;
    } else {
      const int32_t src = search.snap(robot_voxel);
      const VoxelIndex& goal = candidates[*next].goal;
      const int32_t dst = search.node_of(goal) >= 0 ? search.node_of(goal) : search.snap(goal);
      searched = search.find_path(src, dst);
      if (searched)
        path = &*searched;
      else
        next.reset();
    }
  }
  // Track the goal.
  if (next) {
    const Candidate& g = candidates[*next];
    if (!goal_id || *goal_id != g.id) align_attempts = 0;
    goal_id = g.id;
    goal_voxel = g.goal;
    goal_kind = g.kind;
    goal_source = g.source;
    e.goal_world_ = grid.center_of(g.goal) + Vec3(0, 0, 0.5 * res);
    e.goal_kind_ = goal_kind_of(g.kind);
    e.path_world_.clear();
    for (const VoxelIndex& v : path->voxels) e.path_world_.push_back(grid.center_of(v) + Vec3(0, 0, 0.5 * res));
    no_candidate_steps = 0;
  } else {
    goal_id.reset();
    e.goal_kind_ = GoalKind::None;
    e.goal_world_.reset();
    e.path_world_.clear();
  }
  e.timings_.planning_ms = ms_since(t);
  return next;
}

const ExplorerOutput& Explorer::Impl::finish(Explorer& e, const ExplorerObservation& obs, const StepPose& p,
                                             ExplorerOutput o, ExplorerAction a, bool follow_path) {
  o.action = a;
  last_action = a;
  if (control) {
    const ControlIntent intent = follow_path                      ? ControlIntent::FollowPath
                                 : a == ExplorerAction::TurnLeft  ? ControlIntent::TurnLeft
                                 : a == ExplorerAction::TurnRight ? ControlIntent::TurnRight
                                 : a == ExplorerAction::LookUp    ? ControlIntent::LookUp
                                 : a == ExplorerAction::LookDown  ? ControlIntent::LookDown
                                                                  : ControlIntent::Hold;
    // Support: a traversable voxel within support_search_m below or above the curve point.
    const TraversabilityLayer& trav = mapper.traversability();
    const double search_m = e.config_.control.continuous.support_search_m;
    const SupportCheck support = [&](const Vec3& q) {
      const GridGeometry& g = mapper.geometry();
      const VoxelIndex v = g.index_of(Vec3(q.x(), q.y(), q.z() - 0.5 * g.resolution_m()));
      const int32_t span = g.voxels_for(search_m);
      for (int32_t dz = -span; dz <= span; ++dz)
        if (trav.is_traversable({v.x, v.y, v.z + dz})) return true;
      return false;
    };
    const ContinuousControlOutput& cc = control->step(intent, e.path_world_, EsdfDistanceField(mapper.esdf()), p.planar,
                                                      obs.camera_pitch_down_rad, obs.time_s, &support);
    o.velocity = VelocityCommand{cc.velocity.v_x_mps, cc.velocity.v_y_mps, cc.velocity.omega_z_radps};
    o.pitch_command_rad = cc.pitch_command_rad;
  }
  e.output_ = o;
  e.timings_.control_ms += ms_since(decide_start);
  e.timings_.total_ms = ms_since(e.t_step_);
  return e.output_;
}

StopDecision Explorer::Impl::test_stop(Explorer& e, const ExplorerObservation& obs, const StepPose& p) {
  stop_targets.clear();
  stop_clusters.clear();
  for (const SemanticCluster& cl : instances.clusters()) {
    if (instances.is_landmark(cl.query) || !instances.is_reliable(cl)) continue;
    stop_targets.push_back(stop_target_of(cl, p.x_r, pool.target_ever_failed(cl.id)));
    stop_clusters.push_back(&cl);
  }
  return stop_test(stop_targets, p.x_r, p.yaw, obs.camera_pitch_down_rad, e.config_.instances.min_visible_points,
                   align_attempts, e.config_.behaviour.policy, [&](size_t i) {
                     return instances.visible_support(*stop_clusters[i], obs.K, obs.T_world_camera, mapper.map());
                   });
}

const ExplorerOutput& Explorer::Impl::decide(Explorer& e, const ExplorerObservation& obs, const StepPose& p,
                                             std::optional<size_t> next, CameraAction camera) {
  const ExplorerConfig& c = e.config_;
  const ExplorerPolicyConfig& pc = c.behaviour.policy;
  decide_start = Clock::now();
  const std::vector<Candidate>& candidates = pool.candidates();
  ExplorerOutput o;
  o.phase = ExplorerPhase::Explore;
  auto done = [&](ExplorerStopReason why) {
    o.phase = ExplorerPhase::Done;
    o.stop_reason = why;
    return std::cref(finish(e, obs, p, o, ExplorerAction::Stop, false));
  };
  const double pitch = obs.camera_pitch_down_rad;
  const bool level = pitch <= pc.level_pitch_tolerance_rad;

  // Progress watchdog (look-around steps do not count).
  if (!look.active()) watchdog.record(p.x_r);

  // The stop test: a reliable target within stop distance on this storey, visible now.
  if (pool.best_target() != nullptr) {
    o.phase = ExplorerPhase::Approach;
    const StopDecision d = test_stop(e, obs, p);
    if (d.kind == StopDecision::Kind::Stop) return done(ExplorerStopReason::TargetReached);
    if (d.kind == StopDecision::Kind::Align) return finish(e, obs, p, o, d.action, false);
    if (d.kind == StopDecision::Kind::GiveUp) pool.fail_target(stop_clusters[d.target]->id, e.steps_);
  }

  // Scripted look-around (abandoned as soon as a reliable target is the goal).
  if (look.active()) {
    if (pool.best_target() != nullptr && next && candidates[*next].kind == CandidateKind::TargetObject) {
      look.abandon();
      if (!level) return finish(e, obs, p, o, ExplorerAction::LookUp, false);
    } else {
      o.phase = ExplorerPhase::LookAround;
      return finish(e, obs, p, o, look.next(), false);
    }
  }

  // Stuck watchdog (outside the look-around).
  if (watchdog.stuck()) return done(ExplorerStopReason::Stuck);

  // Cross-floor transition bookkeeping: a new floor (or the step limit) ends it.
  if (transition.tick(p.x_r.z())) pool.add_stair_use(transition.stair());
  if (transition.active() && o.phase == ExplorerPhase::Explore) o.phase = ExplorerPhase::StairTransition;

  if (!next) {
    if (++no_candidate_steps >= pc.no_candidate_steps) {
      if (transition.active()) {
        transition.abort();
        pool.fail_stair(transition.stair());
        no_candidate_steps = 0;
      } else if (renewed_look_arounds < pc.max_renewed_look_arounds) {
        ++renewed_look_arounds;
        no_candidate_steps = 0;
        look.start_turns(look_around_turn_steps(c));
      } else {
        return done(ExplorerStopReason::NoFrontier);
      }
    }
    return finish(e, obs, p, o, level ? ExplorerAction::TurnLeft : ExplorerAction::LookUp, false);
  }

  // Camera decisions of active perception cost one step each in the discrete
  // mode. A cooldown keeps it from nodding every few steps.
  if (camera_cooldown > 0) --camera_cooldown;
  if (camera_cooldown == 0 && camera == CameraAction::LookDown &&
      pitch < c.frontier.perception.look_down_pitch_rad - pc.level_pitch_tolerance_rad) {
    camera_cooldown = pc.camera_cooldown_steps;
    return finish(e, obs, p, o, ExplorerAction::LookDown, false);
  }
  if (camera_cooldown == 0 && camera == CameraAction::LookUp && !level) {
    camera_cooldown = pc.camera_cooldown_steps;
    return finish(e, obs, p, o, ExplorerAction::LookUp, false);
  }

  // Pursuit budget: a frontier pursued for longer than its budget is given
  // up (dormant). It breaks limit cycles, e.g. a mode switch that swaps the
  // best frontier each time the robot turns back towards the other one.
  const Candidate& g = candidates[*next];
  if (is_frontier(g.kind) && pursuits.enabled()) {
    const bool over = pursuits.charge(g.id, mapper.geometry().center_of(g.goal), [&] {
      double length_m = 0;
      for (size_t i = 1; i < e.path_world_.size(); ++i) length_m += (e.path_world_[i] - e.path_world_[i - 1]).norm();
      return length_m;
    });
    if (over) {
      frontiers.set_dormant(g.source);
      goal_id.reset();
    }
  }
  // Execute: follow the path to the goal.
  const DiscreteAction a = exec.next_action(p.planar, e.path_world_);
  if (a == DiscreteAction::Stop) {
    // At the goal: frontiers not cleared by arriving are irreducible; a stair
    // goal starts the cross-floor transition; a target goal that does not
    // satisfy the stop test is given up.
    switch (g.kind) {
      case CandidateKind::GeometricFrontier:
      case CandidateKind::SemanticFrontier: frontiers.set_dormant(g.source); break;
      case CandidateKind::StairLandmark:
        if (!transition.active())
          transition.start(p.x_r.z(), int(g.source));
        else
          pool.add_stair_use(int(g.source));
        break;
      case CandidateKind::TargetObject: pool.fail_target(int(g.source), e.steps_); break;
    }
    goal_id.reset();
    const ExplorerAction turn = e.goal_world_ ? turn_towards(p.x_r, p.yaw, *e.goal_world_) : ExplorerAction::TurnLeft;
    return finish(e, obs, p, o, turn, false);
  }
  switch (a) {
    case DiscreteAction::MoveForward: return finish(e, obs, p, o, ExplorerAction::MoveForward, true);
    case DiscreteAction::TurnLeft: return finish(e, obs, p, o, ExplorerAction::TurnLeft, true);
    case DiscreteAction::TurnRight: return finish(e, obs, p, o, ExplorerAction::TurnRight, true);
    case DiscreteAction::Stop: break;
  }
  return finish(e, obs, p, o, ExplorerAction::TurnLeft, true);
}

}  // namespace travexplorer
