// The behaviour rules of explorer_policy.hpp (docs/explorer.md).

#include "travexplorer/explorer/explorer_policy.hpp"

#include <algorithm>
#include <string>

namespace travexplorer {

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
    case ExplorerPhase::StairTransition: return "stair_transition";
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

Validation ExplorerPolicyConfig::validate() const {
  auto bad = [](const std::string& f, const std::string& m) { return ConfigIssue{"Explorer." + f, m}; };
  auto finite_nonneg = [](double v) { return v >= 0 && std::isfinite(v); };
  if (!(stop_distance_m > 0) || !std::isfinite(stop_distance_m))
    return bad("stop_distance_m", "must be finite and > 0 (got " + std::to_string(stop_distance_m) + ")");
  if (!finite_nonneg(stop_max_rise_m)) return bad("stop_max_rise_m", "must be finite and >= 0");
  if (!finite_nonneg(stop_max_drop_m)) return bad("stop_max_drop_m", "must be finite and >= 0");
  if (max_align_attempts < 0) return bad("max_align_attempts", "must be >= 0");
  if (!finite_nonneg(align_yaw_tolerance_rad)) return bad("align_yaw_tolerance_rad", "must be finite and >= 0");
  if (!finite_nonneg(level_pitch_tolerance_rad)) return bad("level_pitch_tolerance_rad", "must be finite and >= 0");
  if (look_around_turns < 0 || look_around_turns > 100) return bad("look_around_turns", "must be in [0, 100]");
  if (max_renewed_look_arounds < 0) return bad("max_renewed_look_arounds", "must be >= 0");
  if (no_candidate_steps < 1) return bad("no_candidate_steps", "must be >= 1");
  if (max_stuck_steps < 5) return bad("max_stuck_steps", "must be >= 5");
  if (!finite_nonneg(stuck_progress_m)) return bad("stuck_progress_m", "must be finite and >= 0");
  if (!(stuck_spread_m >= stuck_progress_m) || !std::isfinite(stuck_spread_m))
    return bad("stuck_spread_m", "must be finite and >= stuck_progress_m");
  if (frontier_pursuit_base_steps < 0) return bad("frontier_pursuit_base_steps", "must be >= 0 (0: no budget)");
  if (!(frontier_pursuit_steps_per_m >= 0) || frontier_pursuit_steps_per_m > 1000)
    return bad("frontier_pursuit_steps_per_m", "must be in [0, 1000]");
  if (!finite_nonneg(pursuit_place_radius_m)) return bad("pursuit_place_radius_m", "must be finite and >= 0");
  if (!finite_nonneg(pursuit_place_height_m)) return bad("pursuit_place_height_m", "must be finite and >= 0");
  if (replan_period_steps < 1) return bad("replan_period_steps", "must be >= 1");
  if (!finite_nonneg(goal_switch_margin_m)) return bad("goal_switch_margin_m", "must be finite and >= 0");
  if (camera_cooldown_steps < 0) return bad("camera_cooldown_steps", "must be >= 0");
  if (!finite_nonneg(stair_request_distance_m)) return bad("stair_request_distance_m", "must be finite and >= 0");
  if (!(transition_floor_change_m > 0) || !std::isfinite(transition_floor_change_m))
    return bad("transition_floor_change_m", "must be finite and > 0");
  if (transition_max_steps < 1) return bad("transition_max_steps", "must be >= 1");
  return std::nullopt;
}

void LookAround::start(int turn_steps, bool look_down) {
  script_.clear();
  if (look_down) script_.push_back(ExplorerAction::LookUp);  // last
  for (int i = 0; i < turn_steps; ++i) script_.push_back(ExplorerAction::TurnLeft);
  if (look_down) script_.push_back(ExplorerAction::LookDown);  // first
}

void LookAround::start_turns(int turn_steps) {
  for (int i = 0; i < turn_steps; ++i) script_.push_back(ExplorerAction::TurnLeft);
}

ExplorerAction LookAround::next() {
  TRAVEXPLORER_ASSERT(!script_.empty(), "LookAround::next without a script");
  const ExplorerAction a = script_.back();
  script_.pop_back();
  return a;
}

PursuitBudget::Pursuit* PursuitBudget::find(uint64_t id, const Vec3& place) {
  for (Pursuit& p : pursuits_)
    if (p.id == id) return &p;
  if (!config_->frontier_pursuit_by_place) return nullptr;
  for (Pursuit& p : pursuits_)
    if (std::hypot(p.place.x() - place.x(), p.place.y() - place.y()) < config_->pursuit_place_radius_m &&
        std::abs(p.place.z() - place.z()) < config_->pursuit_place_height_m) {
      p.id = id;
      p.place = place;
      return &p;
    }
  return nullptr;
}

bool StairTransition::tick(double z_m) {
  if (!active_) return false;
  ++steps_;
  if (std::abs(z_m - z0_m_) > config_->transition_floor_change_m || steps_ > config_->transition_max_steps) {
    active_ = false;
    return true;
  }
  return false;
}

void ProgressWatchdog::record(const Vec3& position) {
  positions_.push_back(position);
  if (positions_.size() > window_) positions_.erase(positions_.begin());
}

bool ProgressWatchdog::stuck() const {
  if (positions_.size() < window_ || positions_.empty()) return false;
  if ((positions_.front() - positions_.back()).norm() >= config_->stuck_progress_m) return false;
  double spread = 0;
  for (const Vec3& p : positions_) spread = std::max(spread, (p - positions_.front()).norm());
  return spread < config_->stuck_spread_m;
}

ExplorerAction turn_towards(const Vec3& robot_world, double yaw_rad, const Vec3& p) {
  const double want = std::atan2(p.y() - robot_world.y(), p.x() - robot_world.x());
  return wrap_angle(want - yaw_rad) > 0 ? ExplorerAction::TurnLeft : ExplorerAction::TurnRight;
}

ExplorerPolicy::ExplorerPolicy(const Config& config, const PolicyActionSpace& space)
    : config_(config),
      space_(space),
      pursuits_(config_),
      transition_(config_),
      watchdog_(config_, space.watchdog_window) {
  ensure_valid(config_);
  look_.start(space_.look_around_turn_steps, config_.look_around_down);
}

void ExplorerPolicy::begin_step(int step, const Vec3& robot_world, PolicyWorld& world) {
  step_ = step;
  if (!started_) {
    started_ = true;
    start_floor_z_m_ = robot_world.z();
  }
  // Continuous mode: the world reviews only when the controller found the
  // body blocked.
  if (last_action_ == ExplorerAction::MoveForward && goal_ && world.review_goal(goal_->voxel)) drop_goal(world);
}

void ExplorerPolicy::drop_goal(PolicyWorld& world) {
  if (is_frontier(goal_->kind))
    world.frontier_dormant(goal_->source);
  else if (goal_->kind == CandidateKind::TargetObject)
    world.target_failed(int(goal_->source), step_);
  else if (goal_->kind == CandidateKind::StairLandmark)
    world.stair_failed(int(goal_->source));
  goal_.reset();
}

bool ExplorerPolicy::requests_stair_mode(const Vec3& robot_world) const {
  return transition_.active() || (goal_ && goal_->kind == CandidateKind::StairLandmark &&
                                  (goal_->goal_world - robot_world).norm() < config_.stair_request_distance_m);
}

std::optional<size_t> ExplorerPolicy::hold_goal(std::span<const Candidate> pool) {
  std::optional<size_t> held;
  if (config_.replan_period_steps > 1 && goal_ && step_ - last_plan_step_ < config_.replan_period_steps) {
    const bool target_appeared =
        goal_->kind != CandidateKind::TargetObject &&
        std::any_of(pool.begin(), pool.end(), [](const Candidate& c) { return c.kind == CandidateKind::TargetObject; });
    if (!target_appeared)
      for (size_t j = 0; j < pool.size(); ++j)
        if (pool[j].id == goal_->id) held = j;
  }
  if (!held) last_plan_step_ = step_;
  return held;
}

std::optional<size_t> ExplorerPolicy::commit_goal(std::span<const Candidate> pool, const TourPlan& plan,
                                                  std::optional<size_t> next, const PolicyWorld& world) const {
  // Re-solving every step would otherwise flip between near-equal goals and
  // turn the robot back and forth.
  if (!next || !goal_ || pool[*next].id == goal_->id) return next;
  std::optional<size_t> cur_j, new_j;
  for (size_t j = 0; j < plan.order.size(); ++j) {
    if (pool[plan.order[j]].id == goal_->id) cur_j = j;
    if (plan.order[j] == *next) new_j = j;
  }
  if (!cur_j || !new_j) return next;
  const Candidate& current = pool[plan.order[*cur_j]];
  const bool same_set =
      (pool[*next].kind == CandidateKind::TargetObject) == (current.kind == CandidateKind::TargetObject);
  if (plan.robot_cost_mm[*cur_j] >= kInfiniteCostMm || current.kind == CandidateKind::StairLandmark || !same_set)
    return next;
  const int64_t current_mm = int64_t(plan.robot_cost_mm[*cur_j]) + world.front_cost_mm(current);
  const int64_t new_mm = int64_t(plan.robot_cost_mm[*new_j]) + world.front_cost_mm(pool[*next]);
  return keep_current_goal(current_mm, new_mm, config_.goal_switch_margin_m) ? plan.order[*cur_j] : next;
}

PolicyDecision ExplorerPolicy::decide(const PolicyInput& in, PolicyWorld& world) {
  if (phase_ == ExplorerPhase::Done) return done(stop_reason_);
  track(in.goal);
  phase_ = ExplorerPhase::Explore;
  const bool level = in.camera_pitch_down_rad <= config_.level_pitch_tolerance_rad;

  // Progress watchdog (look-around steps do not count).
  if (!look_.active()) watchdog_.record(in.robot_world);

  // The stop test: a reliable target within stop distance on this storey, visible now.
  if (in.reliable_target) {
    phase_ = ExplorerPhase::Approach;
    const StopVerdict v = world.stop_test(align_attempts_);
    if (v.kind == StopDecision::Kind::Stop) return done(ExplorerStopReason::TargetReached);
    if (v.kind == StopDecision::Kind::Align) return act(v.action);
    if (v.kind == StopDecision::Kind::GiveUp) world.target_failed(v.cluster, step_);
  }

  // Scripted look-around, abandoned as soon as a reliable target is the goal.
  if (look_.active()) {
    if (!in.reliable_target || !in.goal || in.goal->kind != CandidateKind::TargetObject) {
      phase_ = ExplorerPhase::LookAround;
      return act(look_.next());
    }
    look_.abandon();
    if (!level) return act(ExplorerAction::LookUp);
  }

  if (watchdog_.stuck()) return done(ExplorerStopReason::Stuck);

  // Cross-floor transition bookkeeping: a new floor (or the step limit) ends it.
  if (transition_.tick(in.robot_world.z())) world.stair_used(transition_.stair());
  if (transition_.active() && phase_ == ExplorerPhase::Explore) phase_ = ExplorerPhase::StairTransition;

  if (!in.goal) return without_candidate(level, world);
  if (const std::optional<ExplorerAction> look = camera_move(in.camera, in.camera_pitch_down_rad, level))
    return act(*look);
  charge_pursuit(*in.goal, world);

  // Execute: follow the path to the goal; at the goal, turn towards it.
  const DiscreteAction a = world.next_action();
  if (a == DiscreteAction::Stop) {
    arrive(*in.goal, in.robot_world.z(), world);
    return act(turn_towards(in.robot_world, in.yaw_rad, in.goal->goal_world));
  }
  const ExplorerAction follow = a == DiscreteAction::MoveForward ? ExplorerAction::MoveForward
                                : a == DiscreteAction::TurnRight ? ExplorerAction::TurnRight
                                                                 : ExplorerAction::TurnLeft;
  return act(follow, true);
}

void ExplorerPolicy::track(const std::optional<PolicyGoal>& goal) {
  if (!goal) {
    goal_.reset();
    return;
  }
  if (!goal_ || goal_->id != goal->id) align_attempts_ = 0;
  goal_ = goal;
  no_candidate_steps_ = 0;
}

PolicyDecision ExplorerPolicy::without_candidate(bool level, PolicyWorld& world) {
  if (++no_candidate_steps_ >= config_.no_candidate_steps) {
    if (transition_.active()) {
      transition_.abort();
      world.stair_failed(transition_.stair());
      no_candidate_steps_ = 0;
    } else if (renewed_look_arounds_ < config_.max_renewed_look_arounds) {
      ++renewed_look_arounds_;
      no_candidate_steps_ = 0;
      look_.start_turns(space_.look_around_turn_steps);
    } else {
      return done(ExplorerStopReason::NoFrontier);
    }
  }
  return act(level ? ExplorerAction::TurnLeft : ExplorerAction::LookUp);
}

std::optional<ExplorerAction> ExplorerPolicy::camera_move(CameraAction camera, double pitch_down_rad, bool level) {
  // In the discrete mode a camera move costs a step; the cooldown keeps
  // active perception from nodding every few steps.
  if (camera_cooldown_ > 0) --camera_cooldown_;
  if (camera_cooldown_ > 0) return std::nullopt;
  const bool down = camera == CameraAction::LookDown &&
                    pitch_down_rad < space_.look_down_pitch_rad - config_.level_pitch_tolerance_rad;
  const bool up = camera == CameraAction::LookUp && !level;
  if (!down && !up) return std::nullopt;
  camera_cooldown_ = config_.camera_cooldown_steps;
  return down ? ExplorerAction::LookDown : ExplorerAction::LookUp;
}

void ExplorerPolicy::charge_pursuit(const PolicyGoal& goal, PolicyWorld& world) {
  // A frontier pursued longer than its budget is given up. It breaks limit
  // cycles, e.g. a mode switch that swaps the best frontier each time the
  // robot turns back towards the other one.
  if (!is_frontier(goal.kind) || !pursuits_.enabled()) return;
  if (pursuits_.charge(goal.id, goal.voxel_centre_world, [&] { return world.path_length_m(); })) {
    world.frontier_dormant(goal.source);
    goal_.reset();
  }
}

void ExplorerPolicy::arrive(const PolicyGoal& goal, double z_m, PolicyWorld& world) {
  // A frontier not cleared by arriving is irreducible; a stair starts the
  // cross-floor transition; a target that fails the stop test is given up.
  switch (goal.kind) {
    case CandidateKind::GeometricFrontier:
    case CandidateKind::SemanticFrontier: world.frontier_dormant(goal.source); break;
    case CandidateKind::StairLandmark:
      if (!transition_.active())
        transition_.start(z_m, int(goal.source));
      else
        world.stair_used(int(goal.source));
      break;
    case CandidateKind::TargetObject: world.target_failed(int(goal.source), step_); break;
  }
  goal_.reset();
}

PolicyDecision ExplorerPolicy::act(ExplorerAction action, bool follow_path) {
  last_action_ = action;
  return {action, phase_, ExplorerStopReason::None, follow_path};
}

PolicyDecision ExplorerPolicy::done(ExplorerStopReason why) {
  phase_ = ExplorerPhase::Done;
  stop_reason_ = why;
  last_action_ = ExplorerAction::Stop;
  return {ExplorerAction::Stop, phase_, why, false};
}

}  // namespace travexplorer
