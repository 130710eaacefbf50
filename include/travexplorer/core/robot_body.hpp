#pragma once
/// RobotBody: the one declaration of the robot's body. Every component whose
/// parameters describe the body takes them from here: the traversability
/// layer (headroom, the obstacle band's top h_max, step, slope), the
/// inflation kernel N_inf (r_xy and its height), the frontier rule (the
/// neighbour column's +- max climb, the 2-D band), the path search (foothold
/// reach, step), the continuous controller's collision box and the
/// simulator's agent. Component configs default to these values;
/// ExplorerConfig::set_robot writes them and ExplorerConfig::validate refuses
/// a component field that disagrees with the body.
///
/// Defaults: the Habitat ObjectNav agent (a cylinder 0.18 m in radius and
/// 0.88 m tall, camera at 0.88 m, 0.2 m max climb; INTERFACES.md section 1)
/// with the Go2's trunk as the collision box.

#include <string_view>

#include "travexplorer/core/error.hpp"

namespace travexplorer {

/// The body's box for swept-collision checks: a length x width box from
/// bottom_m to top_m above the feet, centred on the base.
struct TrunkBox {
  double length_m = 0.70;  ///< Go2 body length
  double width_m = 0.31;   ///< Go2 body width
  double top_m = 0.40;     ///< top of the box above the feet (Go2 standing height)
  double bottom_m = 0.25;  ///< bottom of the box above the feet (the legs below it step over what they climb)
};

/// The body (the YAML block `robot:`).
struct RobotBody {
  /// Overall height: the free headroom above a support voxel, the top h_max
  /// of the obstacle band, the depth of N_inf below a source.
  double height_m = 0.88;
  /// Horizontal radius: r_xy of N_inf, the disc the static slope is measured over.
  double radius_m = 0.18;
  double max_climb_m = 0.20;        ///< largest step up or down between neighbouring footholds
  double max_slope_deg = 45.0;      ///< steepest walkable support surface
  double foothold_radius_m = 0.12;  ///< horizontal reach of one step of the path search (below radius_m)
  double camera_height_m = 0.88;    ///< camera mount: optical centre above the feet
  TrunkBox trunk;
  /// Names the first bad field under `prefix`, e.g. "robot.max_climb_m: must
  /// be in (0, height_m - 0.1) ...".
  [[nodiscard]] Validation validate(std::string_view prefix = "robot") const;
};

}  // namespace travexplorer
