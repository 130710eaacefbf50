#include "travexplorer/explorer/continuous_control.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string>

#include "travexplorer/core/internal/validation_text.hpp"

namespace travexplorer {

const char* to_string(ControlIntent intent) {
  switch (intent) {
    case ControlIntent::Hold: return "hold";
    case ControlIntent::FollowPath: return "follow_path";
    case ControlIntent::TurnLeft: return "turn_left";
    case ControlIntent::TurnRight: return "turn_right";
    case ControlIntent::LookUp: return "look_up";
    case ControlIntent::LookDown: return "look_down";
  }
  return "?";
}

namespace {
/// Horizontal distance from q to the segment [a, b].
double segment_distance_xy(const Vec3& q, const Vec3& a, const Vec3& b) {
  const double ux = b.x() - a.x(), uy = b.y() - a.y();
  const double uu = ux * ux + uy * uy;
  double t = uu > 0.0 ? ((q.x() - a.x()) * ux + (q.y() - a.y()) * uy) / uu : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(q.x() - (a.x() + t * ux), q.y() - (a.y() + t * uy));
}

/// True when `end` lies within `tolerance_m` (horizontally) of one of the two
/// path edges at the path point nearest `position` whose ends both have
/// support: a foothold move of the graph, which may pass over a voxel that is
/// not support itself (a riser's edge between two treads).
bool on_supported_path_edge(std::span<const Vec3> path, const Vec3& position, const Vec3& end, double tolerance_m,
                            const SupportCheck& support) {
  if (path.size() < 2) return false;
  const size_t nearest = nearest_path_point(path, position);
  const size_t lo = nearest > 0 ? nearest - 1 : 0, hi = std::min(nearest + 1, path.size() - 1);
  for (size_t i = lo; i < hi; ++i)
    if (segment_distance_xy(end, path[i], path[i + 1]) <= tolerance_m && support(path[i]) && support(path[i + 1]))
      return true;
  return false;
}

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kGuardMarginM = 0.05;  // safety stop: look this far past the period's move
using internal::format_number;
ConfigIssue prefixed(const ConfigIssue& issue) { return {"ContinuousControl." + issue.field, issue.message}; }
}  // namespace

const char* to_string(ExplorerControlMode mode) {
  switch (mode) {
    case ExplorerControlMode::Discrete: return "discrete";
    case ExplorerControlMode::Continuous: return "continuous";
  }
  return "?";
}

Validation ContinuousControlConfig::validate() const {
  if (auto e = optimizer.validate()) return prefixed(*e);
  if (auto e = body.validate()) return prefixed(*e);
  if (auto e = tracker.validate()) return prefixed(*e);
  auto bad = [](const char* field, const std::string& msg) {
    return ConfigIssue{std::string("ContinuousControl.") + field, msg};
  };
  if (!(replan_period_s > 0.0) || !std::isfinite(replan_period_s))
    return bad("replan_period_s", "must be > 0 (got " + format_number(replan_period_s) + ")");
  if (!(replan_deviation_m > 0.0) || !std::isfinite(replan_deviation_m))
    return bad("replan_deviation_m", "must be > 0 (got " + format_number(replan_deviation_m) + ")");
  if (!(tilt_step_deg > 0.0) || !(tilt_step_deg <= 90.0))
    return bad("tilt_step_deg", "must be in (0, 90] (got " + format_number(tilt_step_deg) + ")");
  if (!(min_pitch_down_deg < max_pitch_down_deg) || !std::isfinite(min_pitch_down_deg) ||
      !std::isfinite(max_pitch_down_deg))
    return bad("min_pitch_down_deg", "must be < max_pitch_down_deg (got " + format_number(min_pitch_down_deg) +
                                         " >= " + format_number(max_pitch_down_deg) + ")");
  return std::nullopt;
}

ContinuousController::ContinuousController(const Config& config, double resolution_m)
    : config_(config),
      optimizer_((ensure_valid(config), config.optimizer)),
      body_(config.body, resolution_m),
      resolution_m_(resolution_m),
      tracker_(config.tracker) {}

void ContinuousController::reset() {
  tracker_.reset();
  trajectory_ = BSplineTrajectory{};
  output_ = ContinuousControlOutput{};
  stats_ = ContinuousControlStats{};
  last_plan_time_s_.reset();
  recent_positions_.clear();
  blocked_ = false;
}

void ContinuousController::replan(std::span<const Vec3> path_world, const DistanceField& field, const PlanarPose& pose,
                                  double time_s, const SupportCheck* support) {
  last_plan_time_s_ = time_s;
  last_path_end_ = path_world.back();
  MotionState start;
  start.position = pose.position;
  const BodyVelocityCommand& v = tracker_.last_command();
  const double c = std::cos(pose.yaw_rad), s = std::sin(pose.yaw_rad);
  start.velocity = Vec3(c * v.v_x_mps - s * v.v_y_mps, s * v.v_x_mps + c * v.v_y_mps, 0.0);
  const auto t0 = std::chrono::steady_clock::now();
  const BSplineResult& r = optimizer_.optimize(path_world, start, field);
  ++stats_.optimisations;
  trajectory_ = BSplineTrajectory{};
  if (r.status != BSplineStatus::Ok) {
    if (r.status == BSplineStatus::Infeasible) ++stats_.rejected_infeasible;
  } else if (config_.check_body && body_.first_collision_s(r.trajectory, pose.yaw_rad).has_value()) {
    ++stats_.rejected_collision;
  } else if (support != nullptr && [&] {
               const double T = r.trajectory.duration_s();
               const int n = std::max(2, int(std::ceil(T / 0.1)));
               for (int k = 0; k <= n; ++k)
                 if (!(*support)(r.trajectory.position(T * k / n))) return true;
               return false;
             }()) {
    ++stats_.rejected_support;
  } else {
    trajectory_ = r.trajectory;
    trajectory_.start_time_s = time_s;
    ++stats_.accepted;
    // The curve as a dense polyline (one point per 0.05 m of control polygon).
    double polygon = 0;
    for (size_t i = 0; i + 1 < trajectory_.control_points.size(); ++i)
      polygon += (trajectory_.control_points[i + 1] - trajectory_.control_points[i]).norm();
    const int n = std::max(2, int(std::ceil(polygon / 0.05)));
    curve_.clear();
    for (int k = 0; k <= n; ++k) curve_.push_back(trajectory_.position(trajectory_.duration_s() * k / n));
  }
  stats_.last_optimize_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  stats_.max_optimize_ms = std::max(stats_.max_optimize_ms, stats_.last_optimize_ms);
}

BodyVelocityCommand ContinuousController::brake(std::span<const Vec3> path_world, const PlanarPose& pose,
                                                const SupportCheck* support) {
  const BodyVelocityCommand& last = tracker_.last_command();
  if (path_world.size() < 2 || std::hypot(last.v_x_mps, last.v_y_mps) < 1e-3) return tracker_.brake();
  return guard(tracker_.track_path(path_world, pose, support, 0.0), pose, support, path_world);
}

BodyVelocityCommand ContinuousController::guard(const BodyVelocityCommand& v, const PlanarPose& pose,
                                                const SupportCheck* support, std::span<const Vec3> path_world) {
  if (support == nullptr || (v.v_x_mps == 0.0 && v.v_y_mps == 0.0)) return v;
  // Where this period's move ends (the agent integrates the heading at the
  // middle of the period), one voxel-ish margin further.
  const double dt = config_.tracker.period_s;
  const double heading = pose.yaw_rad + 0.5 * v.omega_z_radps * dt;
  const double c = std::cos(heading), s = std::sin(heading);
  Vec3 d(c * v.v_x_mps - s * v.v_y_mps, s * v.v_x_mps + c * v.v_y_mps, 0.0);
  d *= dt;
  const double len = d.norm();
  if (len < 1e-9) return v;
  const Vec3 end = pose.position + d * ((len + kGuardMarginM) / len);
  if (!(*support)(pose.position) || (*support)(end)) return v;
  // A move along a supported edge of the path is a foothold move of the
  // graph (from a tread over the riser's edge voxel onto the next tread), not
  // a step off the surface.
  if (on_supported_path_edge(path_world, pose.position, end, resolution_m_, *support)) return v;
  ++stats_.safety_stops;
  (void)tracker_.stop_translation();
  return BodyVelocityCommand{0.0, 0.0, v.omega_z_radps};
}

const ContinuousControlOutput& ContinuousController::step(ControlIntent intent, std::span<const Vec3> path_world,
                                                          const DistanceField& field, const PlanarPose& pose,
                                                          double pitch_down_rad, double time_s,
                                                          const SupportCheck* support) {
  if (!pose.position.allFinite() || !std::isfinite(pose.yaw_rad))
    throw InputError("ContinuousController.step: pose: not finite");
  if (!std::isfinite(time_s)) throw InputError("ContinuousController.step: time_s: not finite");
  ContinuousControlOutput& o = output_;
  // Blocked detection over the forward periods (see take_blocked()).
  if (tracker_.last_command().v_x_mps >= 0.15) {
    recent_positions_.push_back(pose.position);
    if (recent_positions_.size() > 10) {
      recent_positions_.erase(recent_positions_.begin());
      if ((recent_positions_.back() - recent_positions_.front()).norm() < 0.05) {
        blocked_ = true;
        recent_positions_.clear();
      }
    }
  } else {
    recent_positions_.clear();
  }
  o = ContinuousControlOutput{};
  const double w_max = config_.tracker.yaw_rate_max_radps;
  switch (intent) {
    case ControlIntent::Hold:
      trajectory_ = BSplineTrajectory{};
      o.velocity = brake(path_world, pose, support);
      return o;
    case ControlIntent::TurnLeft:
    case ControlIntent::TurnRight: {
      // Turn in place at the yaw-rate limit for one period, braking first.
      trajectory_ = BSplineTrajectory{};
      o.velocity = tracker_.brake();
      o.velocity.omega_z_radps = intent == ControlIntent::TurnLeft ? w_max : -w_max;
      o.velocity = guard(o.velocity, pose, support);
      return o;
    }
    case ControlIntent::LookUp:
    case ControlIntent::LookDown: {
      const double step = (intent == ControlIntent::LookDown ? 1.0 : -1.0) * config_.tilt_step_deg * kDeg;
      o.pitch_command_rad =
          std::clamp(pitch_down_rad + step, config_.min_pitch_down_deg * kDeg, config_.max_pitch_down_deg * kDeg);
      o.velocity = brake(path_world, pose, support);
      return o;
    }
    case ControlIntent::FollowPath: break;
  }
  if (path_world.size() < 2) {
    trajectory_ = BSplineTrajectory{};
    o.velocity =
        path_world.empty() ? tracker_.brake() : guard(tracker_.track_path(path_world, pose), pose, support, path_world);
    return o;
  }
  bool due = !last_plan_time_s_ || time_s - *last_plan_time_s_ >= config_.replan_period_s - 1e-9 ||
             (path_world.back() - last_path_end_).norm() > 1e-6;
  if (!due && !trajectory_.empty()) {
    const double t = std::clamp(time_s - trajectory_.start_time_s, 0.0, trajectory_.duration_s());
    Vec3 e = trajectory_.position(t) - pose.position;
    e.z() = 0;
    due = e.norm() > config_.replan_deviation_m;
  }
  if (due) replan(path_world, field, pose, time_s, support);
  if (!trajectory_.empty()) {
    o.velocity =
        config_.track_time ? tracker_.track(trajectory_, pose, time_s) : tracker_.track_path(curve_, pose, support);
    o.trajectory = true;
  } else {
    o.velocity = tracker_.track_path(path_world, pose, support);
  }
  o.velocity = guard(o.velocity, pose, support, path_world);
  return o;
}

}  // namespace travexplorer
