#pragma once
/// A camera walk through a box world along waypoints, shared by the map
/// tests and benchmarks that replay an exploration route.

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "travexplorer/core/camera.hpp"

namespace travexplorer::testing {

/// One frame of a route: the support point under the robot and the camera pose.
struct RoutePose {
  Vec3 support;
  Pose T_world_camera;
};

/// Each leg between consecutive waypoints is walked in steps of about
/// 0.25 m; the camera is 0.88 m above the support, yawed along the leg plus
/// a sway of 0.6 sin(0.7 k) rad at frame k, level.
inline std::vector<RoutePose> route_poses(std::span<const Vec3> waypoints) {
  std::vector<RoutePose> out;
  int k = 0;
  for (size_t leg = 0; leg + 1 < waypoints.size(); ++leg) {
    const Vec3 a = waypoints[leg], b = waypoints[leg + 1];
    const int steps = std::max(1, int(std::lround((b - a).norm() / 0.25)));
    const double heading = std::atan2(b.y() - a.y(), b.x() - a.x());
    for (int s = 0; s < steps; ++s, ++k) {
      const Vec3 support = a + (b - a) * (double(s) / steps);
      out.push_back({support, camera_pose(support + Vec3(0, 0, 0.88), heading + 0.6 * std::sin(0.7 * k), 0.0)});
    }
  }
  return out;
}

}  // namespace travexplorer::testing
