#include "travexplorer/planning/trajectory_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <string>

#include "travexplorer/core/internal/validation_text.hpp"

namespace travexplorer {

namespace {
using internal::format_number;
Validation positive(const char* field, double v) { return internal::require_positive("TrajectoryTracker", field, v); }
double wrap(double a) {
  a = std::fmod(a + std::numbers::pi, 2 * std::numbers::pi);
  if (a < 0) a += 2 * std::numbers::pi;
  return a - std::numbers::pi;
}
}  // namespace

Validation TrajectoryTrackerConfig::validate() const {
  for (auto [name, v] :
       {std::pair{"period_s", period_s}, std::pair{"v_max_mps", v_max_mps}, std::pair{"a_max_mps2", a_max_mps2},
        std::pair{"yaw_rate_max_radps", yaw_rate_max_radps}, std::pair{"heading_gate_rad", heading_gate_rad},
        std::pair{"path_speed_mps", path_speed_mps}, std::pair{"path_lookahead_m", path_lookahead_m},
        std::pair{"goal_tolerance_m", goal_tolerance_m}}) {
    if (auto e = positive(name, v)) return e;
  }
  for (auto [name, v] : {std::pair{"k_position", k_position}, std::pair{"k_yaw", k_yaw}}) {
    if (!(v >= 0.0) || !std::isfinite(v))
      return ConfigIssue{std::string("TrajectoryTracker.") + name, "must be >= 0 (got " + format_number(v) + ")"};
  }
  return std::nullopt;
}

TrajectoryTracker::TrajectoryTracker(const Config& config) : config_(config) { ensure_valid(config_); }

void TrajectoryTracker::reset() { last_ = BodyVelocityCommand{}; }

BodyVelocityCommand TrajectoryTracker::command(const Vec3& v_world, double heading_ref_rad, double omega_ff_radps,
                                               const PlanarPose& pose) {
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  double vx = c * v_world.x() + s * v_world.y();
  double vy = -s * v_world.x() + c * v_world.y();
  const double heading_error = wrap(heading_ref_rad - pose.yaw_rad);
  if (!config_.holonomic) {
    vx = std::abs(heading_error) > config_.heading_gate_rad ? 0.0 : std::max(0.0, vx);
    vy = 0.0;
    // Pure-pursuit arc to the heading reference at the carrot distance:
    // curvature 2 sin(err) / L; at the yaw-rate limit the speed must not exceed
    // omega_max / curvature, or the body swings wide (into a wall at a corner).
    const double kappa = 2.0 * std::abs(std::sin(heading_error)) / config_.path_lookahead_m;
    if (kappa > 1e-9) vx = std::min(vx, config_.yaw_rate_max_radps / kappa);
  }
  // Velocity limit.
  const double speed = std::hypot(vx, vy);
  if (speed > config_.v_max_mps) {
    vx *= config_.v_max_mps / speed;
    vy *= config_.v_max_mps / speed;
  }
  // Acceleration limit on the change of the body velocity per period.
  const double max_dv = config_.a_max_mps2 * config_.period_s;
  double dvx = vx - last_.v_x_mps, dvy = vy - last_.v_y_mps;
  const double dv = std::hypot(dvx, dvy);
  if (dv > max_dv) {
    dvx *= max_dv / dv;
    dvy *= max_dv / dv;
  }
  BodyVelocityCommand out;
  out.v_x_mps = last_.v_x_mps + dvx;
  out.v_y_mps = last_.v_y_mps + dvy;
  out.omega_z_radps = std::clamp(omega_ff_radps + config_.k_yaw * heading_error, -config_.yaw_rate_max_radps,
                                 config_.yaw_rate_max_radps);
  last_ = out;
  return out;
}

BodyVelocityCommand TrajectoryTracker::track(const BSplineTrajectory& trajectory, const PlanarPose& pose,
                                             double time_s) {
  if (!pose.position.allFinite() || !std::isfinite(pose.yaw_rad))
    throw InputError("TrajectoryTracker.track: pose: not finite");
  if (!std::isfinite(time_s)) throw InputError("TrajectoryTracker.track: time_s: not finite");
  if (trajectory.empty()) return brake();
  const double T = trajectory.duration_s();
  const double t = std::clamp(time_s - trajectory.start_time_s, 0.0, T);
  const Vec3 p_ref = trajectory.position(t);
  Vec3 v_ref = time_s - trajectory.start_time_s >= T ? Vec3::Zero() : trajectory.velocity(t);
  const Vec3 a_ref = trajectory.acceleration(t);
  Vec3 error = p_ref - pose.position;
  error.z() = 0;
  v_ref.z() = 0;
  if (time_s - trajectory.start_time_s >= T) {
    // Past the end: brake within the tolerance, otherwise approach the end
    // point with a speed the acceleration limit can stop from.
    const double e = error.norm();
    if (e <= config_.goal_tolerance_m) return brake();
    const double speed = std::min({config_.k_position * e, std::sqrt(2.0 * config_.a_max_mps2 * e), config_.v_max_mps});
    const Vec3 v_end = error / e * speed;
    return command(v_end, std::atan2(v_end.y(), v_end.x()), 0.0, pose);
  }
  const Vec3 v_world = v_ref + config_.k_position * error;
  const double vh2 = v_ref.squaredNorm();
  double heading = pose.yaw_rad, omega_ff = 0.0;
  if (v_world.norm() > 0.05) heading = std::atan2(v_world.y(), v_world.x());
  if (!config_.holonomic) {
    // A body without lateral motion heads for a preview point: the first
    // trajectory point path_lookahead_m away (pure pursuit on the trajectory),
    // so a slow reference at the start does not leave the heading undefined.
    const double step = std::max(0.05, 0.25 * trajectory.knot_span_s);
    for (double tp = t; tp <= T + 1e-9; tp += step) {
      Vec3 d = trajectory.position(std::min(tp, T)) - pose.position;
      d.z() = 0;
      if (d.norm() >= config_.path_lookahead_m || tp + step > T) {
        if (d.norm() > 0.05) heading = std::atan2(d.y(), d.x());
        break;
      }
    }
  }
  if (vh2 > 0.05 * 0.05) omega_ff = (v_ref.x() * a_ref.y() - v_ref.y() * a_ref.x()) / vh2;
  return command(v_world, heading, omega_ff, pose);
}

size_t nearest_path_point(std::span<const Vec3> path_world, const Vec3& position) {
  size_t nearest = 0;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < path_world.size(); ++i) {
    const Vec3& q = path_world[i];
    const double d = std::hypot(q.x() - position.x(), q.y() - position.y()) + 0.5 * std::abs(q.z() - position.z());
    if (d < best) {
      best = d;
      nearest = i;
    }
  }
  return nearest;
}

bool segment_supported(const Vec3& a, const Vec3& b, const StandingCheck& standing, double step_m) {
  const double len = std::hypot(b.x() - a.x(), b.y() - a.y());
  const int n = std::max(1, int(std::ceil(len / step_m)));
  for (int k = 1; k <= n; ++k)
    if (!standing(a + (b - a) * (double(k) / n))) return false;
  return true;
}

BodyVelocityCommand TrajectoryTracker::track_path(std::span<const Vec3> path_world, const PlanarPose& pose,
                                                  const StandingCheck* standing, double speed_mps) {
  if (!pose.position.allFinite() || !std::isfinite(pose.yaw_rad))
    throw InputError("TrajectoryTracker.track_path: pose: not finite");
  if (path_world.empty()) return brake();
  auto hdist = [](const Vec3& a, const Vec3& b) { return std::hypot(a.x() - b.x(), a.y() - b.y()); };
  const size_t nearest = nearest_path_point(path_world, pose.position);
  double to_end = 0;
  for (size_t i = nearest; i + 1 < path_world.size(); ++i) to_end += hdist(path_world[i], path_world[i + 1]);
  to_end += hdist(path_world[nearest], pose.position);
  if (hdist(path_world.back(), pose.position) <= config_.goal_tolerance_m) return brake();
  size_t carrot = nearest;
  double arc = 0;
  while (carrot + 1 < path_world.size() && arc < config_.path_lookahead_m) {
    // The chord to a point past the next one must stay on standing ground.
    if (standing != nullptr && carrot > nearest && !segment_supported(pose.position, path_world[carrot + 1], *standing))
      break;
    arc += hdist(path_world[carrot], path_world[carrot + 1]);
    ++carrot;
  }
  Vec3 dir = path_world[carrot] - pose.position;
  dir.z() = 0;
  if (dir.norm() < 1e-6) return brake();
  dir.normalize();
  const double cruise = speed_mps < 0 ? config_.path_speed_mps : std::min(speed_mps, config_.path_speed_mps);
  const double speed = std::min(cruise, std::sqrt(2.0 * config_.a_max_mps2 * to_end));
  return command(speed * dir, std::atan2(dir.y(), dir.x()), 0.0, pose);
}

BodyVelocityCommand TrajectoryTracker::stop_translation() {
  last_.v_x_mps = 0.0;
  last_.v_y_mps = 0.0;
  return last_;
}

BodyVelocityCommand TrajectoryTracker::brake() {
  // Toward zero velocity within the acceleration limit; no turning.
  const double max_dv = config_.a_max_mps2 * config_.period_s;
  const double v = std::hypot(last_.v_x_mps, last_.v_y_mps);
  BodyVelocityCommand out;
  if (v > max_dv) {
    out.v_x_mps = last_.v_x_mps * (1.0 - max_dv / v);
    out.v_y_mps = last_.v_y_mps * (1.0 - max_dv / v);
  }
  out.omega_z_radps = 0.0;
  last_ = out;
  return out;
}

}  // namespace travexplorer
