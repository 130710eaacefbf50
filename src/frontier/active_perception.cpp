#include "travexplorer/frontier/active_perception.hpp"

#include <cmath>

namespace travexplorer {

const char* to_string(CameraAction action) {
  switch (action) {
    case CameraAction::None: return "none";
    case CameraAction::LookDown: return "look_down";
    case CameraAction::LookUp: return "look_up";
  }
  return "?";
}
const char* to_string(PerceptionReason reason) {
  switch (reason) {
    case PerceptionReason::None: return "none";
    case PerceptionReason::BlindSpot: return "blind_spot";
    case PerceptionReason::VirtualGround: return "virtual_ground";
    case PerceptionReason::Descending: return "descending";
  }
  return "?";
}
ActivePerception::ActivePerception(const Config& config) : config_(config) { ensure_valid(config_); }

void ActivePerception::reset() {
  awaiting_.clear();
  has_last_support_ = false;
}

bool ActivePerception::pitched_down(double pitch_rad) const {
  // At least halfway between the default and the look-down pitch.
  return pitch_rad >= 0.5 * (config_.default_pitch_rad + config_.look_down_pitch_rad);
}

int ActivePerception::count_below_virtual_ground(const PerceptionInput& in) const {
  const double plane_z = in.robot_support_z_m - config_.vg_depth_m;
  const double cy = std::cos(in.yaw_rad), sy = std::sin(in.yaw_rad);
  const double r2 = config_.vg_forward_m * config_.vg_forward_m;
  int n = 0;
  for (const Vec3f& p : in.points_world) {
    if (!(double(p.z()) < plane_z)) continue;
    const double dx = double(p.x()) - in.robot_world.x(), dy = double(p.y()) - in.robot_world.y();
    if (dx * cy + dy * sy > 0.0 && dx * dx + dy * dy <= r2) ++n;
  }
  return n;
}

PerceptionDecision ActivePerception::decide(FrontierManager& frontiers, const PerceptionInput& in) {
  PerceptionDecision out;
  const bool down = pitched_down(in.pitch_down_rad);
  // The look-down frame has been integrated: clusters it did not change are irreducible.
  if (!awaiting_.empty() && down) {
    for (uint32_t id : awaiting_) {
      const FrontierCluster* c = frontiers.find(id);
      if (c != nullptr && !c->dormant) {
        frontiers.set_dormant(id);
        out.made_dormant.push_back(id);
      }
    }
    awaiting_.clear();
  }
  const bool descending = has_last_support_ && in.robot_support_z_m < last_support_z_m_ - config_.descend_rate_m;
  has_last_support_ = true;
  last_support_z_m_ = in.robot_support_z_m;

  out.points_below = count_below_virtual_ground(in);
  for (const FrontierCluster& c : frontiers.clusters())
    if (!c.dormant && (c.representative_world - in.robot_world).norm() < config_.d_blind_m)
      out.blind_clusters.push_back(c.id);

  if (!out.blind_clusters.empty()) {
    out.reason = PerceptionReason::BlindSpot;
    awaiting_ = out.blind_clusters;
  } else if (out.points_below > config_.n_down) {
    out.reason = PerceptionReason::VirtualGround;
  } else if (descending) {
    out.reason = PerceptionReason::Descending;
  }
  if (out.reason != PerceptionReason::None) {
    out.action = down ? CameraAction::None : CameraAction::LookDown;
    // A blind spot seen while already pitched down is judged at the next call.
  } else if (std::abs(in.pitch_down_rad - config_.default_pitch_rad) > 1e-6) {
    out.action = CameraAction::LookUp;
  }
  return out;
}

}  // namespace travexplorer
