#include "discrete_executor.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace travexplorer::go2 {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double wrap_angle(double a) {
  while (a > std::numbers::pi) a -= 2 * std::numbers::pi;
  while (a < -std::numbers::pi) a += 2 * std::numbers::pi;
  return a;
}

}  // namespace

Validation DiscreteExecutorConfig::validate() const {
  auto bad = [](const char* field, double x) {
    return ConfigIssue{std::string("DiscreteExecutor.") + field, "must be > 0 (got " + std::to_string(x) + ")"};
  };
  if (!(forward_step_m > 0)) return bad("forward_step_m", forward_step_m);
  if (!(turn_step_deg > 0)) return bad("turn_step_deg", turn_step_deg);
  if (!(tilt_step_deg > 0)) return bad("tilt_step_deg", tilt_step_deg);
  if (!(position_tolerance_m > 0)) return bad("position_tolerance_m", position_tolerance_m);
  if (!(yaw_tolerance_deg > 0)) return bad("yaw_tolerance_deg", yaw_tolerance_deg);
  if (!(tilt_tolerance_deg > 0)) return bad("tilt_tolerance_deg", tilt_tolerance_deg);
  if (!(stall_time_s > 0)) return bad("stall_time_s", stall_time_s);
  if (!(max_action_time_s > 0)) return bad("max_action_time_s", max_action_time_s);
  if (!(min_pitch_down_deg < max_pitch_down_deg))
    return ConfigIssue{"DiscreteExecutor.min_pitch_down_deg", "must be < max_pitch_down_deg"};
  return std::nullopt;
}

PlanarState planar_state(const Pose& T_world_base) {
  const Eigen::Matrix3d R = T_world_base.linear();
  return {T_world_base.translation().x(), T_world_base.translation().y(), std::atan2(R(1, 0), R(0, 0))};
}

DiscreteActionExecutor::DiscreteActionExecutor(const Config& config) : config_(config) { ensure_valid(config_); }

void DiscreteActionExecutor::start(ExplorerAction action, const PlanarState& state, double pitch_down_rad,
                                   double now_s) {
  action_ = action;
  start_ = state;
  start_time_s_ = now_s;
  last_progress_time_s_ = now_s;
  best_progress_m_ = 0;
  v_prev_mps_ = 0;
  pitch_target_.reset();
  active_ = true;
  switch (action) {
    case ExplorerAction::Stop: active_ = false; break;
    case ExplorerAction::MoveForward: break;
    case ExplorerAction::TurnLeft: target_yaw_rad_ = wrap_angle(state.yaw_rad + config_.turn_step_deg * kDeg); break;
    case ExplorerAction::TurnRight: target_yaw_rad_ = wrap_angle(state.yaw_rad - config_.turn_step_deg * kDeg); break;
    case ExplorerAction::LookUp:
    case ExplorerAction::LookDown: {
      const double step = (action == ExplorerAction::LookDown ? 1.0 : -1.0) * config_.tilt_step_deg * kDeg;
      pitch_target_ =
          std::clamp(pitch_down_rad + step, config_.min_pitch_down_deg * kDeg, config_.max_pitch_down_deg * kDeg);
      break;
    }
  }
}

VelocityCommand DiscreteActionExecutor::update(const PlanarState& state, double pitch_down_rad, double now_s,
                                               double period_s, const VelocityLimitsConfig& limits) {
  VelocityCommand cmd;
  if (!active_) return cmd;
  if (now_s - start_time_s_ > config_.max_action_time_s) {
    active_ = false;
    return cmd;
  }
  switch (action_) {
    case ExplorerAction::MoveForward: {
      const double progress =
          std::cos(start_.yaw_rad) * (state.x_m - start_.x_m) + std::sin(start_.yaw_rad) * (state.y_m - start_.y_m);
      if (progress > best_progress_m_ + 0.005) {
        best_progress_m_ = progress;
        last_progress_time_s_ = now_s;
      }
      const double remaining = config_.forward_step_m - progress;
      if (remaining <= config_.position_tolerance_m || now_s - last_progress_time_s_ > config_.stall_time_s) {
        active_ = false;
        v_prev_mps_ = 0;
        return cmd;
      }
      // Trapezoid: accelerate at a_max, never faster than what still stops
      // within `remaining` at a_max, and never more than `remaining` per period.
      const double v_stop = std::sqrt(2.0 * limits.a_max_mps2 * remaining);
      double v = std::min({limits.v_max_mps, v_stop, remaining / period_s, v_prev_mps_ + limits.a_max_mps2 * period_s});
      v = std::max(v, std::min(0.05, remaining / period_s));  // creep: never stall at zero short of the end
      v_prev_mps_ = v;
      cmd.v_x_mps = v;
      return cmd;
    }
    case ExplorerAction::TurnLeft:
    case ExplorerAction::TurnRight: {
      const double err = wrap_angle(target_yaw_rad_ - state.yaw_rad);
      if (std::abs(err) <= config_.yaw_tolerance_deg * kDeg) {
        active_ = false;
        return cmd;
      }
      cmd.omega_z_radps = std::clamp(err / period_s, -limits.yaw_rate_max_radps, limits.yaw_rate_max_radps);
      return cmd;
    }
    case ExplorerAction::LookUp:
    case ExplorerAction::LookDown:
      if (!pitch_target_ || std::abs(*pitch_target_ - pitch_down_rad) <= config_.tilt_tolerance_deg * kDeg)
        active_ = false;
      return cmd;
    case ExplorerAction::Stop: active_ = false; return cmd;
  }
  return cmd;
}

}  // namespace travexplorer::go2
