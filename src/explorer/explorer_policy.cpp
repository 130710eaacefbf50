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

}  // namespace travexplorer
