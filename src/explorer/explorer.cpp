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

/// What the policy's rules count in: discrete actions, or control periods.
PolicyActionSpace action_space(const ExplorerConfig& c) {
  return {look_around_turn_steps(c), watchdog_window(c), c.frontier.perception.look_down_pitch_rad};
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
  m.max_climb_m = c.robot.max_climb_m;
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

/// The method without a tour (nearest-frontier): the reachable candidate of
/// the plan with the least J_geo(x_r, v) + J_front(v).
std::optional<size_t> nearest_candidate(const TourPlan& tp, std::span<const Candidate> candidates,
                                        const TourPlanner& tour) {
  int64_t best = std::numeric_limits<int64_t>::max();
  std::optional<size_t> next;
  for (size_t j = 0; j < tp.order.size(); ++j) {
    if (tp.robot_cost_mm[j] >= kInfiniteCostMm) continue;
    const int64_t cost = int64_t(tp.robot_cost_mm[j]) + tour.front_cost_mm(candidates[tp.order[j]]);
    if (cost < best) best = cost, next = tp.order[j];
  }
  return next;
}

/// The robot's pose this step.
struct StepPose {
  Vec3 x_r = Vec3::Zero();
  double yaw = 0.0;
  PlanarPose planar;
};

}  // namespace

/// The explorer's parts; the behaviour's state between steps is the
/// policy's. The step is composed in Explorer::step from the member functions
/// below and the policy's calls, in the order of Fig. 2.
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
        policy(c.behaviour.policy, action_space(c)) {
    if (c.control.mode == ExplorerControlMode::Continuous) {
      ContinuousControlConfig cc = c.control.continuous;
      if (c.behaviour.deterministic) cc.optimizer.time_budget_s = std::numeric_limits<double>::infinity();
      control = std::make_unique<ContinuousController>(cc, mapper.geometry().resolution_m());
    }
  }

  struct World;
  void update_maps(Explorer& e, const ExplorerObservation& obs, const ExplorerPerception& perception,
                   const StepPose& p);
  [[nodiscard]] CameraAction decide_camera(Explorer& e, const ExplorerObservation& obs, const StepPose& p);
  [[nodiscard]] std::optional<PolicyGoal> choose_goal(Explorer& e, const StepPose& p, const PolicyWorld& world);
  const ExplorerOutput& decide(Explorer& e, const ExplorerObservation& obs, const StepPose& p,
                               const std::optional<PolicyGoal>& goal, CameraAction camera, PolicyWorld& world);
  const ExplorerOutput& finish(Explorer& e, const ExplorerObservation& obs, const StepPose& p, const PolicyDecision& d);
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
  ExplorerPolicy policy;                          ///< the state machine: goal, phase and rules
  std::unique_ptr<ContinuousController> control;  ///< continuous mode only
  bool graph_built = false;

  TourPlan empty_plan;
  const TourPlan* plan = nullptr;

  // Perception scratch.
  Mask traversable_mask;
  SegmentationResult segmentation;
  ScoreResult score;

  std::vector<VoxelIndex> refused;  ///< continuous mode: support voxels the body could not get onto

  // Stop-test scratch.
  std::vector<StopTarget> stop_targets;
  std::vector<const SemanticCluster*> stop_clusters;
  Clock::time_point decide_start;  ///< start of decide() (control timing)
};

/// The policy's view of the maps in one step: PolicyWorld over the
/// explorer's parts, the observation and the pose.
struct Explorer::Impl::World final : PolicyWorld {
  World(Impl& impl, Explorer& explorer, const ExplorerObservation& obs, const StepPose& pose)
      : impl(impl), explorer(explorer), obs(obs), pose(pose) {}

  bool review_goal(const VoxelIndex& goal_voxel) override {
    // Continuous mode: only when the controller finds the body blocked (x_hat
    // of the last next_action is then 0.25 m ahead of the unmoved odometry).
    if (impl.control && !impl.control->take_blocked()) return false;
    const auto t = Clock::now();
    const ReviewResult& r = impl.exec.review(pose.planar, impl.mapper.map(), goal_voxel);
    if (impl.control && r.stuck) {
      // Continuous mode: the body moves 0.05 m per period, so the refused
      // move ended in the first column ahead; its support voxels are not
      // support for this body (v_front, 0.25 m ahead, stands for a collision).
      impl.mapper.traversability().candidates_ahead(pose.x_r, pose.yaw, impl.refused);
      impl.mapper.refuse_support(impl.refused);
    }
    if (r.stuck && r.occupancy != nullptr) impl.consume(explorer, impl.mapper.propagate(*r.occupancy));
    explorer.timings_.control_ms += ms_since(t);
    return r.dormant_goal.has_value();
  }
  [[nodiscard]] int64_t front_cost_mm(const Candidate& candidate) const override {
    return impl.tour.front_cost_mm(candidate);
  }
  StopVerdict stop_test(int& align_attempts) override {
    impl.stop_targets.clear();
    impl.stop_clusters.clear();
    const InstanceMap& instances = impl.instances;
    for (const SemanticCluster& cl : instances.clusters()) {
      if (instances.is_landmark(cl.query) || !instances.is_reliable(cl)) continue;
      impl.stop_targets.push_back(stop_target_of(cl, pose.x_r, impl.pool.target_ever_failed(cl.id)));
      impl.stop_clusters.push_back(&cl);
    }
    const ExplorerConfig& c = explorer.config_;
    const StopDecision d = travexplorer::stop_test(
        impl.stop_targets, pose.x_r, pose.yaw, obs.camera_pitch_down_rad, c.instances.min_visible_points,
        align_attempts, c.behaviour.policy, [&](size_t i) {
          return instances.visible_support(*impl.stop_clusters[i], obs.K, obs.T_world_camera, impl.mapper.map());
        });
    return {d.kind, d.action, d.kind == StopDecision::Kind::GiveUp ? impl.stop_clusters[d.target]->id : -1};
  }
  DiscreteAction next_action() override { return impl.exec.next_action(pose.planar, explorer.path_world_); }
  [[nodiscard]] double path_length_m() const override {
    const std::vector<Vec3>& path = explorer.path_world_;
    double length_m = 0;
    for (size_t i = 1; i < path.size(); ++i) length_m += (path[i] - path[i - 1]).norm();
    return length_m;
  }
  void frontier_dormant(uint32_t frontier) override { impl.frontiers.set_dormant(frontier); }
  void target_failed(int cluster, int step) override { impl.pool.fail_target(cluster, step); }
  void stair_failed(int cluster) override { impl.pool.fail_stair(cluster); }
  void stair_used(int cluster) override { impl.pool.add_stair_use(cluster); }

  Impl& impl;
  Explorer& explorer;
  const ExplorerObservation& obs;
  const StepPose& pose;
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
  if (s.policy.phase() == ExplorerPhase::Done) return output_;
  validate_observation(obs);

  StepPose p;
  p.x_r = obs.T_world_base.translation();
  p.yaw = yaw_of(obs.T_world_base);
  p.planar = PlanarPose{p.x_r, p.yaw};
  trajectory_.push_back({p.x_r, p.yaw});
  Impl::World world(s, *this, obs, p);
  s.policy.begin_step(steps_, p.x_r, world);                   // 1. review of the last forward action (Sec. V-C)
  s.update_maps(*this, obs, perception, p);                    // 2-5. maps, frontiers, path graph, semantics
  const CameraAction camera = s.decide_camera(*this, obs, p);  // 6. active perception (Sec. III-D)
  const std::optional<PolicyGoal> goal = s.choose_goal(*this, p, world);  // 7. pool and tour (Sec. V-A)
  return s.decide(*this, obs, p, goal, camera, world);                    // 8. the action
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
    const bool request = policy.requests_stair_mode(p.x_r);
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

std::optional<PolicyGoal> Explorer::Impl::choose_goal(Explorer& e, const StepPose& p, const PolicyWorld& world) {
  const auto t = Clock::now();
  const GridGeometry& grid = mapper.geometry();
  const std::vector<Candidate>& candidates =
      pool.build(PoolInputs{frontiers, instances, mapper.traversability(), mapper.map(), value, search, p.x_r,
                            policy.start_floor_z_m(), e.steps_, policy.transition_view()});

  const VoxelIndex robot_voxel = grid.index_of(Vec3(p.x_r - Vec3(0, 0, 1e-3)));
  // The tour is re-solved every replan_period_steps; in between the robot
  // holds its goal and only the path to it is searched again.
  const std::optional<size_t> held = policy.hold_goal(candidates);
  if (!held) plan = &tour.plan(search, robot_voxel, candidates);
  const TourPlan& tp = *plan;
  std::optional<size_t> next = held ? held : tp.next;
  if (!held && !e.config_.method.tour && !tp.order.empty()) next = nearest_candidate(tp, candidates, tour);
  if (!held) next = policy.commit_goal(candidates, tp, next, world);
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
  // The goal and its path as the policy and the caller see them.
  std::optional<PolicyGoal> goal;
  const Vec3 half_voxel(0, 0, 0.5 * grid.resolution_m());
  e.path_world_.clear();
  if (next) {
    const Candidate& g = candidates[*next];
    goal = PolicyGoal{g.id, g.kind, g.source, g.goal, grid.center_of(g.goal), grid.center_of(g.goal) + half_voxel};
    e.goal_world_ = goal->goal_world;
    e.goal_kind_ = goal_kind_of(g.kind);
    for (const VoxelIndex& v : path->voxels) e.path_world_.push_back(grid.center_of(v) + half_voxel);
  } else {
    e.goal_kind_ = GoalKind::None;
    e.goal_world_.reset();
  }
  e.timings_.planning_ms = ms_since(t);
  return goal;
}

const ExplorerOutput& Explorer::Impl::decide(Explorer& e, const ExplorerObservation& obs, const StepPose& p,
                                             const std::optional<PolicyGoal>& goal, CameraAction camera,
                                             PolicyWorld& world) {
  decide_start = Clock::now();
  PolicyInput in;
  in.robot_world = p.x_r;
  in.yaw_rad = p.yaw;
  in.camera_pitch_down_rad = obs.camera_pitch_down_rad;
  in.reliable_target = pool.best_target() != nullptr;
  in.goal = goal;
  in.camera = camera;
  return finish(e, obs, p, policy.decide(in, world));
}

const ExplorerOutput& Explorer::Impl::finish(Explorer& e, const ExplorerObservation& obs, const StepPose& p,
                                             const PolicyDecision& d) {
  ExplorerOutput o;
  o.action = d.action;
  o.phase = d.phase;
  o.stop_reason = d.stop_reason;
  const ExplorerAction a = d.action;
  if (control) {
    const ControlIntent intent = d.follow_path                    ? ControlIntent::FollowPath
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

}  // namespace travexplorer
