#include "travexplorer/planning/execute_review.hpp"

#include <cmath>
#include <string>

namespace travexplorer {
namespace {
constexpr double kDeg = M_PI / 180.0;
double horizontal(const Vec3& a, const Vec3& b) { return std::hypot(a.x() - b.x(), a.y() - b.y()); }
}  // namespace

double wrap_angle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

const char* to_string(DiscreteAction action) {
  switch (action) {
    case DiscreteAction::Stop: return "stop";
    case DiscreteAction::MoveForward: return "move_forward";
    case DiscreteAction::TurnLeft: return "turn_left";
    case DiscreteAction::TurnRight: return "turn_right";
  }
  return "?";
}
Validation ExecuteReviewConfig::validate() const {
  auto bad = [](const char* field, double v, const char* what) {
    return Validation{
        ConfigIssue{std::string("ExecuteReview.") + field, std::string(what) + " (got " + std::to_string(v) + ")"}};
  };
  if (!(lookahead_m > 0.0)) return bad("lookahead_m", lookahead_m, "must be > 0");
  if (!(forward_step_m > 0.0)) return bad("forward_step_m", forward_step_m, "must be > 0");
  if (!(turn_step_deg > 0.0 && turn_step_deg <= 180.0))
    return bad("turn_step_deg", turn_step_deg, "must be in (0, 180]");
  if (!(turn_threshold_deg >= 0.0 && turn_threshold_deg < 180.0))
    return bad("turn_threshold_deg", turn_threshold_deg, "must be in [0, 180)");
  if (!(stuck_distance_m > 0.0 && stuck_distance_m < forward_step_m))
    return bad("stuck_distance_m", stuck_distance_m, "must be in (0, forward_step_m)");
  if (!(goal_reached_m >= 0.0)) return bad("goal_reached_m", goal_reached_m, "must be >= 0");
  if (!(front_distance_m > 0.0)) return bad("front_distance_m", front_distance_m, "must be > 0");
  if (!(front_min_height_m > 0.0)) return bad("front_min_height_m", front_min_height_m, "must be > 0");
  if (!(front_max_height_m >= front_min_height_m))
    return bad("front_max_height_m", front_max_height_m, "must be >= front_min_height_m");
  if (max_failures < 1) return bad("max_failures", max_failures, "must be >= 1");
  if (!(same_goal_radius_m >= 0.0)) return bad("same_goal_radius_m", same_goal_radius_m, "must be >= 0");
  return std::nullopt;
}

ExecuteReview::ExecuteReview(const Config& config) : config_(config) { ensure_valid(config_); }

Vec3 ExecuteReview::waypoint(const Vec3& position, std::span<const Vec3> path) const {
  TRAVEXPLORER_ASSERT(!path.empty(), "waypoint of an empty path");
  size_t nearest = 0;
  double best = INFINITY;
  for (size_t i = 0; i < path.size(); ++i) {
    const double d = (path[i] - position).norm();
    if (d < best) {
      best = d;
      nearest = i;
    }
  }
  double run = 0.0;
  for (size_t i = nearest + 1; i < path.size(); ++i) {
    run += (path[i] - path[i - 1]).norm();
    if (run >= config_.lookahead_m) return path[i];
  }
  return path.back();
}

DiscreteAction ExecuteReview::next_action(const PlanarPose& pose, std::span<const Vec3> path) {
  predicted_ = pose;
  last_action_ = DiscreteAction::Stop;
  if (path.empty() || horizontal(pose.position, path.back()) <= config_.goal_reached_m) return last_action_;
  const Vec3 w = waypoint(pose.position, path);
  const double dx = w.x() - pose.position.x(), dy = w.y() - pose.position.y();
  const double dyaw = (std::hypot(dx, dy) < 1e-9) ? 0.0 : wrap_angle(std::atan2(dy, dx) - pose.yaw_rad);
  if (std::abs(dyaw) > config_.turn_threshold_deg * kDeg) {
    last_action_ = dyaw > 0.0 ? DiscreteAction::TurnLeft : DiscreteAction::TurnRight;
    predicted_.yaw_rad = wrap_angle(pose.yaw_rad + (dyaw > 0.0 ? 1.0 : -1.0) * config_.turn_step_deg * kDeg);
  } else {
    last_action_ = DiscreteAction::MoveForward;
    predicted_.position += config_.forward_step_m * Vec3(std::cos(pose.yaw_rad), std::sin(pose.yaw_rad), 0.0);
  }
  return last_action_;
}

const ReviewResult& ExecuteReview::review(const PlanarPose& odom, VoxelMap& map, const VoxelIndex& goal) {
  result_ = ReviewResult{};
  result_.error_m = horizontal(odom.position, predicted_.position);
  if (last_action_ != DiscreteAction::MoveForward || result_.error_m <= config_.stuck_distance_m) return result_;
  result_.stuck = true;
  // v_front: the column ahead of the robot inside the body band.
  const GridGeometry& g = map.geometry();
  const Vec3 ahead =
      odom.position + config_.front_distance_m * Vec3(std::cos(odom.yaw_rad), std::sin(odom.yaw_rad), 0.0);
  const VoxelIndex lo = g.index_of(Vec3(ahead + Vec3(0, 0, config_.front_min_height_m)));
  const VoxelIndex hi = g.index_of(Vec3(ahead + Vec3(0, 0, config_.front_max_height_m)));
  for (int32_t z = lo.z; z <= hi.z; ++z) result_.blocked.push_back({lo.x, lo.y, z});
  result_.occupancy = &map.mark_occupied(result_.blocked);
  // Repeated failures near the same goal.
  const double r = g.resolution_m();
  if (failure_goal_ && std::sqrt(double((*failure_goal_ - goal).squared_norm())) * r <= config_.same_goal_radius_m) {
    ++failures_;
  } else {
    failure_goal_ = goal;
    failures_ = 1;
  }
  if (failures_ >= config_.max_failures) {
    result_.dormant_goal = *failure_goal_;
    failure_goal_.reset();
    failures_ = 0;
  }
  last_action_ = DiscreteAction::Stop;  // reviewed once
  return result_;
}

}  // namespace travexplorer
