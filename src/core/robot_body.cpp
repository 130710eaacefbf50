#include "travexplorer/core/robot_body.hpp"

#include <cmath>
#include <string>

#include "travexplorer/core/internal/validation_text.hpp"

namespace travexplorer {

Validation RobotBody::validate(std::string_view prefix) const {
  auto bad = [&](const std::string& field, const std::string& what, double v) {
    return ConfigIssue{std::string(prefix) + "." + field, what + " (got " + internal::format_number(v) + ")"};
  };
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(height_m) && height_m > 0.1 && height_m <= 3.0))
    return bad("height_m", "must be in (0.1, 3] m", height_m);
  if (!(finite(radius_m) && radius_m > 0.01 && radius_m < 2.0))
    return bad("radius_m", "must be in (0.01, 2) m", radius_m);
  if (!(finite(max_climb_m) && max_climb_m > 0 && max_climb_m + 0.1 < height_m))
    return bad("max_climb_m", "must be in (0, height_m - 0.1)", max_climb_m);
  if (!(finite(max_slope_deg) && max_slope_deg > 0 && max_slope_deg < 90))
    return bad("max_slope_deg", "must be in (0, 90) deg", max_slope_deg);
  // A step never jumps over a wall: an obstacle between two footholds lies
  // within radius_m of one of them and inflates it.
  if (!(finite(foothold_radius_m) && foothold_radius_m > 0 && foothold_radius_m < radius_m))
    return bad("foothold_radius_m", "must be in (0, radius_m), so a step cannot jump over an obstacle",
               foothold_radius_m);
  if (!(finite(camera_height_m) && camera_height_m > 0 && camera_height_m <= height_m + 0.5))
    return bad("camera_height_m", "must be in (0, height_m + 0.5] m", camera_height_m);
  if (!(finite(trunk.length_m) && trunk.length_m > 0)) return bad("trunk.length_m", "must be > 0", trunk.length_m);
  if (!(finite(trunk.width_m) && trunk.width_m > 0)) return bad("trunk.width_m", "must be > 0", trunk.width_m);
  if (!(finite(trunk.top_m) && trunk.top_m > 0 && trunk.top_m <= height_m))
    return bad("trunk.top_m", "must be in (0, height_m]", trunk.top_m);
  if (!(finite(trunk.bottom_m) && trunk.bottom_m >= 0 && trunk.bottom_m < trunk.top_m))
    return bad("trunk.bottom_m", "must be in [0, trunk.top_m)", trunk.bottom_m);
  return std::nullopt;
}

}  // namespace travexplorer
