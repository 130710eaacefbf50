#include "safety.hpp"

#include <algorithm>
#include <cmath>

namespace travexplorer::go2 {

Validation VelocityLimitsConfig::validate() const {
  Validation v;
  auto positive = [&](const char* field, double x) {
    if (!v && (!(x > 0) || !std::isfinite(x)))
      v = ConfigIssue{std::string("VelocityLimits.") + field, "must be > 0 and finite (got " + std::to_string(x) + ")"};
  };
  positive("v_max_mps", v_max_mps);
  positive("a_max_mps2", a_max_mps2);
  positive("yaw_rate_max_radps", yaw_rate_max_radps);
  return v;
}

VelocityLimiter::VelocityLimiter(const Config& config) : config_(config) { ensure_valid(config_); }

VelocityCommand VelocityLimiter::limit(const VelocityCommand& desired, double dt_s) {
  const bool finite = std::isfinite(desired.v_x_mps) && std::isfinite(desired.v_y_mps) &&
                      std::isfinite(desired.omega_z_radps) && std::isfinite(dt_s);
  if (!finite || dt_s <= 0) {
    last_ = VelocityCommand{};
    return last_;
  }
  // Speed first (planar norm), then acceleration as a planar vector change.
  double vx = desired.v_x_mps, vy = desired.v_y_mps;
  const double speed = std::hypot(vx, vy);
  if (speed > config_.v_max_mps) {
    vx *= config_.v_max_mps / speed;
    vy *= config_.v_max_mps / speed;
  }
  double dvx = vx - last_.v_x_mps, dvy = vy - last_.v_y_mps;
  const double dv = std::hypot(dvx, dvy);
  const double dv_max = config_.a_max_mps2 * dt_s;
  if (dv > dv_max) {
    dvx *= dv_max / dv;
    dvy *= dv_max / dv;
  }
  VelocityCommand out;
  out.v_x_mps = last_.v_x_mps + dvx;
  out.v_y_mps = last_.v_y_mps + dvy;
  out.omega_z_radps = std::clamp(desired.omega_z_radps, -config_.yaw_rate_max_radps, config_.yaw_rate_max_radps);
  last_ = out;
  return out;
}

bool within_limits(const VelocityCommand& c, const VelocityLimitsConfig& limits, double slack) {
  return std::isfinite(c.v_x_mps) && std::isfinite(c.v_y_mps) && std::isfinite(c.omega_z_radps) &&
         std::hypot(c.v_x_mps, c.v_y_mps) <= limits.v_max_mps + slack &&
         std::abs(c.omega_z_radps) <= limits.yaw_rate_max_radps + slack;
}

Validation SafetyConfig::validate() const {
  Validation v;
  auto positive = [&](const char* field, double x) {
    if (!v && (!(x > 0) || !std::isfinite(x)))
      v = ConfigIssue{std::string("Safety.") + field, "must be > 0 and finite (got " + std::to_string(x) + ")"};
  };
  positive("odometry_timeout_s", odometry_timeout_s);
  positive("depth_timeout_s", depth_timeout_s);
  positive("tf_timeout_s", tf_timeout_s);
  positive("mission_timeout_s", mission_timeout_s);
  return v;
}

const char* to_string(StopCause cause) {
  switch (cause) {
    case StopCause::None: return "none";
    case StopCause::NotStarted: return "not_started";
    case StopCause::OdometryStale: return "odometry_stale";
    case StopCause::DepthStale: return "depth_stale";
    case StopCause::TfMissing: return "tf_missing";
    case StopCause::EStop: return "estop";
    case StopCause::MissionTimeout: return "mission_timeout";
    case StopCause::Shutdown: return "shutdown";
  }
  return "none";
}

bool is_transient(StopCause cause) {
  return cause == StopCause::NotStarted || cause == StopCause::OdometryStale || cause == StopCause::DepthStale ||
         cause == StopCause::TfMissing;
}

SafetyMonitor::SafetyMonitor(const Config& config) : config_(config) { ensure_valid(config_); }

double SafetyMonitor::mission_elapsed_s(double now_s) const {
  return mission_start_s_ < 0 ? 0.0 : std::max(0.0, now_s - mission_start_s_);
}

StopCause SafetyMonitor::evaluate(double now_s) const {
  if (shutdown_) return StopCause::Shutdown;
  if (estop_) return StopCause::EStop;
  if (mission_start_s_ >= 0 && now_s - mission_start_s_ > config_.mission_timeout_s) return StopCause::MissionTimeout;
  if (last_odometry_s_ < 0 || last_depth_s_ < 0 || last_tf_s_ < 0) return StopCause::NotStarted;
  if (now_s - last_odometry_s_ > config_.odometry_timeout_s) return StopCause::OdometryStale;
  if (now_s - last_depth_s_ > config_.depth_timeout_s) return StopCause::DepthStale;
  if (now_s - last_tf_s_ > config_.tf_timeout_s) return StopCause::TfMissing;
  return StopCause::None;
}

}  // namespace travexplorer::go2
