#pragma once
/// Synthetic worlds made of solid axis-aligned boxes, with known answers:
/// staircases, landings, balconies, ramps, tables, ray cast and rendered
/// analytically (no Embree). Used by the tests (ground truth), the benchmarks
/// (fixed inputs) and the mapping demo. Floors have their top surface at
/// z = 0 (ground) and the world is z up, metres.

#include <string>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"

namespace travexplorer::sim {

struct Box {
  Vec3 min, max;
  std::string label;  ///< "floor", "stairs", "wall", "table", "balcony", "ramp", ...
};

/// A named surface point with the expected traversability of the support
/// voxel directly below it (the voxel containing point - (0,0,1e-3)).
struct Probe {
  Vec3 point;
  std::string what;  ///< e.g. "tread 3", "landing", "balcony underside"
};

struct BoxWorld {
  std::string name;
  std::vector<Box> boxes;
  std::vector<Probe> traversable;      ///< support points that must be traversable
  std::vector<Probe> not_traversable;  ///< points whose voxel must not be traversable
  std::vector<Probe> tread_tops;       ///< centre of every tread's top surface, in order
  Vec3 start{0, 0, 0};                 ///< a standing point on the ground floor
  Vec3 upper{0, 0, 0};                 ///< a standing point on the highest level

  void add(const Vec3& min, const Vec3& max, const std::string& label) { boxes.push_back({min, max, label}); }
  /// True when p is inside some box (closed boxes).
  [[nodiscard]] bool inside(const Vec3& p) const;
  /// Distance along the unit ray to the first box surface, or +inf beyond max_range_m.
  /// `box_id` receives the hit box index (-1 when nothing is hit).
  [[nodiscard]] double raycast(const Vec3& origin, const Vec3& dir_unit, double max_range_m,
                               int* box_id = nullptr) const;
  /// Voxels whose centre lies inside a box.
  [[nodiscard]] std::vector<VoxelIndex> rasterize(const GridGeometry& grid) const;
  /// Z-depth image (metres along the optical axis, NaN where nothing is hit
  /// within max_range_m) from an optical-frame camera.
  [[nodiscard]] std::vector<float> render_depth(const CameraIntrinsics& K, const Pose& T_world_camera,
                                                double max_range_m) const;
  /// Per-pixel index of the hit box (-1 for no hit), same rays as render_depth.
  [[nodiscard]] std::vector<int> render_box_ids(const CameraIntrinsics& K, const Pose& T_world_camera,
                                                double max_range_m) const;
};

inline constexpr double kRiser = 0.17;  ///< m
inline constexpr double kTread = 0.28;  ///< m

/// Ground floor, a straight solid flight of `steps` steps along +x, and an
/// upper floor at steps * riser. Side walls along the flight.
BoxWorld straight_stair(int steps = 10);
/// Two flights of `steps_per_flight` steps joined by a square landing; the
/// second flight turns 90 degrees (+y).
BoxWorld l_stair(int steps_per_flight = 5);
/// A switchback: flight A along +x to a landing, flight B back along -x beside
/// it, made of open treads (no risers) above the ground floor, to an upper
/// floor that overhangs the ground floor.
BoxWorld u_stair(int steps_per_flight = 9);
/// Two floors 3.06 m apart joined by a straight stair; part of the upper floor
/// is a balcony overhanging the lower floor.
BoxWorld two_floor_balcony();
/// A ramp of `slope_deg` from the ground floor to a platform.
BoxWorld ramp(double slope_deg = 15.0, double rise_m = 0.5);
/// A 5 x 5 m room with 2.5 m walls and a table (top at 0.75 m).
BoxWorld room_with_table();
/// Ground floor with a raised platform `drop_m` above it (a cliff edge).
BoxWorld cliff(double drop_m = 0.4);
/// A 12 x 10 m floor with several rooms, doors and furniture (benchmarks).
BoxWorld multi_room();

}  // namespace travexplorer::sim
