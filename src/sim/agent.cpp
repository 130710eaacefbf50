#include "travexplorer/sim/agent.hpp"

#include "travexplorer/core/camera.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace travexplorer::sim {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kRingRays = 24;          // horizontal rays around the body axis per height
constexpr int kHeights = 6;            // ring heights between max_climb and the body top
constexpr int kClearanceRays = 8;      // vertical rays on a ring (plus one on the axis)
constexpr double kSupportLift = 0.05;  // downward support rays start this far above max_climb

double wrap_angle(double a) {
  a = std::fmod(a + std::numbers::pi, 2 * std::numbers::pi);
  if (a < 0) a += 2 * std::numbers::pi;
  return a - std::numbers::pi;
}
std::string fmt(const Vec3& p) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
  return buf;
}
}  // namespace

const char* to_string(Action action) {
  switch (action) {
    case Action::kStop: return "stop";
    case Action::kMoveForward: return "move_forward";
    case Action::kTurnLeft: return "turn_left";
    case Action::kTurnRight: return "turn_right";
    case Action::kLookUp: return "look_up";
    case Action::kLookDown: return "look_down";
  }
  return "unknown";
}

Validation AgentConfig::validate() const {
  auto bad = [](const char* field, const std::string& what, double v) {
    return ConfigIssue{std::string("AgentConfig.") + field, what + " (got " + std::to_string(v) + ")"};
  };
  if (!(forward_step_m > 0 && forward_step_m <= 1.0)) return bad("forward_step_m", "must be in (0, 1]", forward_step_m);
  if (!(turn_step_deg > 0 && turn_step_deg <= 180)) return bad("turn_step_deg", "must be in (0, 180]", turn_step_deg);
  if (!(tilt_step_deg > 0 && tilt_step_deg <= 90)) return bad("tilt_step_deg", "must be in (0, 90]", tilt_step_deg);
  if (!(min_pitch_down_deg >= -90 && min_pitch_down_deg <= 0))
    return bad("min_pitch_down_deg", "must be in [-90, 0]", min_pitch_down_deg);
  if (!(max_pitch_down_deg >= 0 && max_pitch_down_deg <= 90))
    return bad("max_pitch_down_deg", "must be in [0, 90]", max_pitch_down_deg);
  if (Validation v = body.validate("AgentConfig.body")) return v;
  if (!(control_period_s > 0 && control_period_s <= 1))
    return bad("control_period_s", "must be in (0, 1]", control_period_s);
  if (!(pitch_rate_deg_s > 0 && std::isfinite(pitch_rate_deg_s)))
    return bad("pitch_rate_deg_s", "must be > 0", pitch_rate_deg_s);
  if (!(odometry_noise_xy_m >= 0)) return bad("odometry_noise_xy_m", "must be >= 0", odometry_noise_xy_m);
  if (!(odometry_noise_yaw_rad >= 0)) return bad("odometry_noise_yaw_rad", "must be >= 0", odometry_noise_yaw_rad);
  return std::nullopt;
}

Agent::Agent(const RayTracer& tracer, const Config& config)
    : tracer_(&tracer), config_(config), rng_(config.noise_seed) {
  ensure_valid(config_);
}

std::optional<double> Agent::support_height(double x, double y, double z_from) const {
  const double top = z_from + config_.body.max_climb_m + kSupportLift;
  const auto hit =
      tracer_->cast(Vec3(x, y, top), Vec3(0, 0, -1), 0.0, 2 * config_.body.max_climb_m + kSupportLift + 1e-4);
  if (!hit) return std::nullopt;
  const double h = top - hit->distance_m;
  if (h > z_from + config_.body.max_climb_m + 1e-5) return std::nullopt;
  if (hit->normal.z() < std::cos(config_.body.max_slope_deg * kDeg)) return std::nullopt;
  return h;
}

bool Agent::body_collides(const Vec3& p) const {
  const double z_lo = p.z() + config_.body.max_climb_m + 0.02, z_hi = p.z() + config_.body.height_m - 0.02;
  for (int k = 0; k < kHeights; ++k) {
    const double z = z_lo + (z_hi - z_lo) * k / (kHeights - 1);
    for (int i = 0; i < kRingRays; ++i) {
      const double a = 2 * std::numbers::pi * i / kRingRays;
      if (tracer_->occluded(Vec3(p.x(), p.y(), z), Vec3(std::cos(a), std::sin(a), 0), 0.0, config_.body.radius_m))
        return true;
    }
  }
  const double len = z_hi + 0.02 - z_lo;
  if (tracer_->occluded(Vec3(p.x(), p.y(), z_lo), Vec3::UnitZ(), 0.0, len)) return true;
  for (int i = 0; i < kClearanceRays; ++i) {
    const double a = 2 * std::numbers::pi * (i + 0.5) / kClearanceRays;
    const Vec3 o(p.x() + 0.9 * config_.body.radius_m * std::cos(a), p.y() + 0.9 * config_.body.radius_m * std::sin(a),
                 z_lo);
    if (tracer_->occluded(o, Vec3::UnitZ(), 0.0, len)) return true;
  }
  return false;
}

bool Agent::sweep_blocked(const Vec3& from, const Vec3& to) const {
  Vec3 d(to.x() - from.x(), to.y() - from.y(), 0);
  const double dist = d.norm();
  if (dist < 1e-9) return false;
  d /= dist;
  const Vec3 side(-d.y(), d.x(), 0);
  const double base = std::max(from.z(), to.z());
  const double z_lo = base + config_.body.max_climb_m + 0.02, z_hi = base + config_.body.height_m - 0.02;
  for (int k = 0; k < kHeights; ++k) {
    const double z = z_lo + (z_hi - z_lo) * k / (kHeights - 1);
    for (double s : {-0.95, 0.0, 0.95}) {
      const Vec3 o(from.x() + s * config_.body.radius_m * side.x(), from.y() + s * config_.body.radius_m * side.y(), z);
      if (tracer_->occluded(o, d, 0.0, dist + (s == 0.0 ? config_.body.radius_m : 0.0))) return true;
    }
  }
  return false;
}

std::optional<Vec3> Agent::try_move(const Vec3& from, const Vec3& delta_xy) const {
  // Support is followed through the midpoint so a step never skips a drop.
  const Vec3 mid_xy = from + 0.5 * Vec3(delta_xy.x(), delta_xy.y(), 0);
  const auto z_mid = support_height(mid_xy.x(), mid_xy.y(), from.z());
  if (!z_mid) return std::nullopt;
  const Vec3 to_xy = from + Vec3(delta_xy.x(), delta_xy.y(), 0);
  const auto z_to = support_height(to_xy.x(), to_xy.y(), *z_mid);
  if (!z_to || std::abs(*z_to - from.z()) > config_.body.max_climb_m + 1e-5) return std::nullopt;
  const Vec3 to(to_xy.x(), to_xy.y(), *z_to);
  if (body_collides(to) || sweep_blocked(from, to)) return std::nullopt;
  return to;
}

void Agent::reset(const Vec3& position, double yaw_rad, double pitch_down_rad) {
  if (!position.allFinite() || !std::isfinite(yaw_rad) || !std::isfinite(pitch_down_rad))
    throw InputError("Agent.reset: start pose must be finite (got " + fmt(position) + ")");
  const auto z = support_height(position.x(), position.y(), position.z());
  if (!z) throw InputError("Agent.reset.position: no support surface within max_climb of " + fmt(position));
  const Vec3 p(position.x(), position.y(), *z);
  if (body_collides(p)) throw InputError("Agent.reset.position: start pose inside geometry at " + fmt(p));
  state_.position = p;
  state_.yaw_rad = wrap_angle(yaw_rad);
  state_.pitch_down_rad =
      std::clamp(pitch_down_rad, config_.min_pitch_down_deg * kDeg, config_.max_pitch_down_deg * kDeg);
  T_start_base_odom_ = Pose::Identity();
  pitch_target_rad_.reset();
  path_length_m_ = 0;
  num_steps_ = 0;
  stop_called_ = false;
}

Pose Agent::T_world_base() const {
  Pose T = Pose::Identity();
  T.translation() = state_.position;
  T.linear() = Eigen::AngleAxisd(state_.yaw_rad, Vec3::UnitZ()).toRotationMatrix();
  return T;
}

Pose Agent::T_world_camera() const {
  return camera_pose(state_.position + Vec3(0, 0, config_.body.camera_height_m), state_.yaw_rad, state_.pitch_down_rad);
}

void Agent::apply_odometry(const Pose& before) {
  Pose delta = before.inverse() * T_world_base();
  if (config_.odometry_noise_xy_m > 0 || config_.odometry_noise_yaw_rad > 0) {
    delta.translation().x() += config_.odometry_noise_xy_m * rng_.normal();
    delta.translation().y() += config_.odometry_noise_xy_m * rng_.normal();
    delta.rotate(Eigen::AngleAxisd(config_.odometry_noise_yaw_rad * rng_.normal(), Vec3::UnitZ()));
  }
  T_start_base_odom_ = T_start_base_odom_ * delta;
}

StepOutcome Agent::step(Action action) {
  ++num_steps_;
  StepOutcome out;
  const Pose before = T_world_base();
  switch (action) {
    case Action::kStop: stop_called_ = true; return out;
    case Action::kMoveForward: {
      const Vec3 d = config_.forward_step_m * Vec3(std::cos(state_.yaw_rad), std::sin(state_.yaw_rad), 0);
      if (const auto to = try_move(state_.position, d)) {
        path_length_m_ += (*to - state_.position).norm();
        state_.position = *to;
        out.moved = true;
      } else {
        out.blocked = true;
      }
      break;
    }
    case Action::kTurnLeft:
    case Action::kTurnRight: {
      const double s = action == Action::kTurnLeft ? 1.0 : -1.0;
      state_.yaw_rad = wrap_angle(state_.yaw_rad + s * config_.turn_step_deg * kDeg);
      out.moved = true;
      break;
    }
    case Action::kLookUp:
    case Action::kLookDown: {
      const double s = action == Action::kLookDown ? 1.0 : -1.0;
      const double p = std::clamp(state_.pitch_down_rad + s * config_.tilt_step_deg * kDeg,
                                  config_.min_pitch_down_deg * kDeg, config_.max_pitch_down_deg * kDeg);
      out.moved = std::abs(p - state_.pitch_down_rad) > 1e-12;
      state_.pitch_down_rad = p;
      break;
    }
  }
  if (out.moved && action != Action::kLookUp && action != Action::kLookDown) apply_odometry(before);
  return out;
}

StepOutcome Agent::step_velocity(double v_x_mps, double omega_z_radps) {
  TRAVEXPLORER_ASSERT(std::isfinite(v_x_mps) && std::isfinite(omega_z_radps), "velocity command must be finite");
  ++num_steps_;
  StepOutcome out;
  const Pose before = T_world_base();
  const double dt = config_.control_period_s;
  const double dyaw = omega_z_radps * dt;
  const double heading = state_.yaw_rad + 0.5 * dyaw;
  const double dist = v_x_mps * dt;
  if (std::abs(dist) > 1e-9) {
    const Vec3 d = dist * Vec3(std::cos(heading), std::sin(heading), 0);
    if (const auto to = try_move(state_.position, d)) {
      path_length_m_ += (*to - state_.position).norm();
      state_.position = *to;
      out.moved = true;
    } else {
      out.blocked = true;
    }
  }
  if (std::abs(dyaw) > 0) {
    state_.yaw_rad = wrap_angle(state_.yaw_rad + dyaw);
    out.moved = true;
  }
  if (pitch_target_rad_) {
    const double max_step = config_.pitch_rate_deg_s * kDeg * dt;
    const double d = std::clamp(*pitch_target_rad_ - state_.pitch_down_rad, -max_step, max_step);
    if (d != 0.0) {
      state_.pitch_down_rad += d;
      out.moved = true;
    }
  }
  if (out.moved) apply_odometry(before);
  return out;
}

void Agent::command_pitch(double pitch_down_rad) {
  TRAVEXPLORER_ASSERT(std::isfinite(pitch_down_rad), "pitch command must be finite");
  pitch_target_rad_ = std::clamp(pitch_down_rad, config_.min_pitch_down_deg * kDeg, config_.max_pitch_down_deg * kDeg);
}

}  // namespace travexplorer::sim
