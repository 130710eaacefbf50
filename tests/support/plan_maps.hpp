#pragma once
/// Synthetic stand-ins for the pre-built maps `travexplorer-plan` runs on
/// (docs/benchmarks.md): an office scan and a long corridor, made only of the
/// surfaces a depth camera sees (one-voxel shells: floor, wall faces, desk
/// plates, box faces, stair treads and risers), no solids and no free space.
/// Deterministic: the same resolution gives the same voxels. Shared by the
/// plan benchmark (which also writes them as .bt files) and the tests.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer::testing {

/// A map with one planning query on it: START and GOAL standing points.
struct PlanMap {
  VoxelMap map;
  Vec3 start;
  Vec3 goal;
};

/// Collects surface voxels of axis-aligned boxes given in metres.
class SurfaceBuilder {
 public:
  explicit SurfaceBuilder(double resolution_m) : r_(resolution_m) {}

  /// Faces of the box [x0, x1] x [y0, y1] x [z0, z1] (m) selected by `faces`.
  enum Face : uint8_t { kXMin = 1, kXMax = 2, kYMin = 4, kYMax = 8, kZMin = 16, kZMax = 32, kSides = 15 };
  void box(double x0, double y0, double z0, double x1, double y1, double z1, uint8_t faces) {
    const int32_t i0 = lo(x0), i1 = hi(x0, x1), j0 = lo(y0), j1 = hi(y0, y1), k0 = lo(z0), k1 = hi(z0, z1);
    for (int32_t k = k0; k <= k1; ++k)
      for (int32_t j = j0; j <= j1; ++j)
        for (int32_t i = i0; i <= i1; ++i) {
          const bool on = ((faces & kXMin) && i == i0) || ((faces & kXMax) && i == i1) ||
                          ((faces & kYMin) && j == j0) || ((faces & kYMax) && j == j1) ||
                          ((faces & kZMin) && k == k0) || ((faces & kZMax) && k == k1);
          if (on) voxels_.push_back({i, j, k});
        }
  }
  /// The floor slab's top layer over [x0, x1] x [y0, y1] at height z (m):
  /// the voxels just below z.
  void floor(double x0, double y0, double x1, double y1, double z) {
    const int32_t k = lo(z) - 1;
    for (int32_t j = lo(y0); j <= hi(y0, y1); ++j)
      for (int32_t i = lo(x0); i <= hi(x0, x1); ++i) voxels_.push_back({i, j, k});
  }
  /// A wall of thickness t along x (y in [y, y + t]) or along y, from z = 0
  /// to `height`, both faces seen, with door gaps [a, b] along the wall
  /// (lintel above `door_height`).
  void wall_x(double x0, double x1, double y, double t, double height, std::vector<std::pair<double, double>> doors,
              double door_height) {
    wall(x0, x1, y, t, height, doors, door_height, true);
  }
  void wall_y(double y0, double y1, double x, double t, double height, std::vector<std::pair<double, double>> doors,
              double door_height) {
    wall(y0, y1, x, t, height, doors, door_height, false);
  }
  /// A desk: a plate of `thickness` at `height` and four legs.
  void desk(double x0, double y0, double x1, double y1, double height) {
    const double t = std::max(0.03, 1.5 * r_), leg = std::max(0.05, 2.0 * r_);
    box(x0, y0, height - t, x1, y1, height, kSides | kZMin | kZMax);
    for (const double x : {x0 + 0.02, x1 - 0.02 - leg})
      for (const double y : {y0 + 0.02, y1 - 0.02 - leg}) box(x, y, 0.0, x + leg, y + leg, height - t, kSides);
  }
  /// A box standing on the floor (the bottom face is not seen).
  void crate(double x0, double y0, double x1, double y1, double height) {
    box(x0, y0, 0.0, x1, y1, height, kSides | kZMax);
  }
  /// Steps up along +x from z = 0 to a platform: `steps` treads of `rise`
  /// and `run`, then the platform [xp, x1] x [y0, y1] at steps * rise.
  void stair_to_platform(double x_start, double y0, double y1, int steps, double rise, double run, double x1) {
    for (int s = 1; s <= steps; ++s) {
      const double xa = x_start + (s - 1) * run;
      const double xb = s == steps ? x1 : xa + run;
      box(xa, y0, 0.0, xb, y1, s * rise, kXMin | kYMin | kYMax | kZMax);
    }
    box(x1, y0, 0.0, x1, y1, steps * rise, kXMax);
  }

  /// The map at this resolution with every collected voxel occupied.
  [[nodiscard]] VoxelMap build() {
    std::sort(voxels_.begin(), voxels_.end(),
              [](const VoxelIndex& a, const VoxelIndex& b) { return pack_index(a) < pack_index(b); });
    voxels_.erase(std::unique(voxels_.begin(), voxels_.end()), voxels_.end());
    VoxelMapConfig config;
    config.resolution_m = r_;
    VoxelMap map(config);
    map.mark_occupied(voxels_);
    return map;
  }

 private:
  [[nodiscard]] int32_t lo(double a) const { return int32_t(std::floor(a / r_ + 1e-6)); }
  /// Last voxel of [a, b]: the one below b, or a's voxel when the range is thinner than a voxel.
  [[nodiscard]] int32_t hi(double a, double b) const { return std::max(lo(a), int32_t(std::ceil(b / r_ - 1e-6)) - 1); }
  void wall(double a0, double a1, double c, double t, double height, std::vector<std::pair<double, double>>& doors,
            double door_height, bool along_x) {
    std::sort(doors.begin(), doors.end());
    double a = a0;
    auto piece = [&](double b0, double b1, double z0, double z1) {
      if (b1 <= b0) return;
      if (along_x)
        box(b0, c, z0, b1, c + t, z1, kYMin | kYMax | kZMax | kXMin | kXMax);
      else
        box(c, b0, z0, c + t, b1, z1, kXMin | kXMax | kZMax | kYMin | kYMax);
    };
    for (const auto& [d0, d1] : doors) {
      piece(a, d0, 0.0, height);
      piece(d0, d1, door_height, height);
      a = d1;
    }
    piece(a, a1, 0.0, height);
  }

  double r_;
  std::vector<VoxelIndex> voxels_;
};

/// Office floor, 18 m x 11 m, walls 2.5 m: a corridor along x (y in
/// [4.7, 6.3]) between two rows of three 6 m rooms with doors onto it, two
/// desks and a box in most rooms, and in the north-east room three 0.15 m
/// steps up to a 0.45 m platform with a box on it. START in the south-west
/// room, GOAL on the platform. At 0.02 m: about 1.6 M occupied voxels.
inline PlanMap office_map(double resolution_m = 0.02) {
  SurfaceBuilder b(resolution_m);
  const double W = 18.0, H = 11.0, h = 2.5, t = 0.1, door = 2.0, cy0 = 4.7, cy1 = 6.3, rw = W / 3;
  b.floor(0.0, 0.0, W, H, 0.0);
  b.box(0.0, 0.0, 0.0, W, H, h, SurfaceBuilder::kSides);  // outer walls, inner faces
  b.wall_x(t, W - t, cy0 - t, t, h, {{2.5, 3.5}, {8.0, 9.0}, {14.0, 15.0}}, door);
  b.wall_x(t, W - t, cy1, t, h, {{4.0, 5.0}, {10.0, 11.0}, {15.5, 16.5}}, door);
  for (const double x : {rw, 2 * rw}) {
    b.wall_y(t, cy0 - t, x, t, h, {}, door);
    b.wall_y(cy1 + t, H - t, x, t, h, {}, door);
  }
  for (int room = 0; room < 6; ++room) {
    const double x0 = rw * (room % 3) + 0.5, y0 = room < 3 ? 0.5 : cy1 + 0.6;
    if (room == 5) {  // the stair room: one desk, the platform along the east wall
      b.desk(x0 + 0.2, y0 + 2.6, x0 + 1.8, y0 + 3.4, 0.75);
      b.stair_to_platform(x0 + 1.8, y0 + 0.2, y0 + 2.2, 3, 0.15, 0.3, x0 + 2.7);
      b.box(x0 + 2.7, y0 + 0.2, 0.0, W - t, y0 + 2.2, 0.45,
            SurfaceBuilder::kYMin | SurfaceBuilder::kYMax | SurfaceBuilder::kZMax);
      b.crate(x0 + 4.0, y0 + 1.4, x0 + 4.6, y0 + 2.0, 0.9);
      continue;
    }
    const double s = 0.3 * room;
    b.desk(x0 + 0.3 + s, y0 + 0.4, x0 + 1.9 + s, y0 + 1.2, 0.75);
    b.desk(x0 + 2.8, y0 + 2.2 - 0.5 * s, x0 + 4.4, y0 + 3.0 - 0.5 * s, 0.75);
    b.crate(x0 + 4.4 - s, y0 + 0.3, x0 + 5.0 - s, y0 + 0.9, 0.6);
  }
  return PlanMap{b.build(), Vec3(1.5, 2.5, 0.0), Vec3(16.5, 7.5, 0.45)};  // written as the CLI reads them
}

/// Corridor 39 m x 2.2 m, walls 2.7 m with a ceiling, eight 4 m x 4 m
/// rooms off it (doors 1 m) holding a few boxes, boxes along the corridor
/// walls. START near the west end, GOAL about 30 m east. At 0.08 m: about
/// 0.1 M occupied voxels.
inline PlanMap corridor_map(double resolution_m = 0.08) {
  SurfaceBuilder b(resolution_m);
  const double L = 39.0, w = 2.2, h = 2.7, t = 0.12, door = 2.0, room = 4.0;
  const double y0 = room + t, y1 = y0 + w;  // corridor between y0 and y1
  b.floor(0.0, y0, L, y1, 0.0);
  b.box(0.0, y0, h, L, y1, h, SurfaceBuilder::kZMax);  // ceiling
  b.box(0.0, y0, 0.0, L, y1, h, SurfaceBuilder::kXMin | SurfaceBuilder::kXMax);
  std::vector<std::pair<double, double>> south_doors, north_doors;
  for (int i = 0; i < 4; ++i) {
    const double rx = 2.0 + 9.0 * i;  // room i spans [rx, rx + room]
    south_doors.push_back({rx + 1.5, rx + 2.5});
    north_doors.push_back({rx + 1.0, rx + 2.0});
    for (const bool south : {true, false}) {
      const double ry = south ? 0.0 : y1 + t;
      // The floor reaches under the corridor wall; the corridor wall is the room's fourth wall.
      b.floor(rx, south ? 0.0 : y1, rx + room, south ? y0 : y1 + t + room, 0.0);
      b.box(rx, ry, 0.0, rx + room, ry + room, h,
            SurfaceBuilder::kXMin | SurfaceBuilder::kXMax | (south ? SurfaceBuilder::kYMin : SurfaceBuilder::kYMax));
      b.crate(rx + 0.4, ry + 0.5, rx + 1.2, ry + 1.1, 0.7);
      b.desk(rx + 2.2, ry + 2.6, rx + 3.6, ry + 3.4, 0.75);
    }
  }
  b.wall_x(0.0, L, y0 - t, t, h, south_doors, door);
  b.wall_x(0.0, L, y1, t, h, north_doors, door);
  for (int i = 0; i < 6; ++i) b.crate(5.5 + 5.5 * i, y0 + 0.05, 6.1 + 5.5 * i, y0 + 0.45, 0.8);
  return PlanMap{b.build(), Vec3(1.0, 5.22, 0.0), Vec3(31.2, 5.52, 0.0)};  // y0 + 1.1, y0 + 1.4
}

}  // namespace travexplorer::testing
