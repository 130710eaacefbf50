#include "travexplorer/sim/box_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace travexplorer::sim {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kSlab = 0.2;   // floor slab thickness, m
constexpr double kWallH = 2.5;  // wall height, m

// Slab-method ray/box intersection: entry distance or +inf.
double ray_box(const Vec3& o, const Vec3& inv_d, const Box& b) {
  double t0 = 0.0, t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    double ta = (b.min[a] - o[a]) * inv_d[a];
    double tb = (b.max[a] - o[a]) * inv_d[a];
    if (std::isnan(ta) || std::isnan(tb)) {  // ray parallel and on the slab plane
      if (o[a] < b.min[a] || o[a] > b.max[a]) return kInf;
      continue;
    }
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  return t0;
}
}  // namespace

bool BoxWorld::inside(const Vec3& p) const {
  for (const Box& b : boxes)
    if ((p.array() >= b.min.array()).all() && (p.array() <= b.max.array()).all()) return true;
  return false;
}

double BoxWorld::raycast(const Vec3& origin, const Vec3& dir_unit, double max_range_m, int* box_id) const {
  const Vec3 inv_d = dir_unit.cwiseInverse();
  double best = kInf;
  int best_id = -1;
  for (size_t i = 0; i < boxes.size(); ++i) {
    const double t = ray_box(origin, inv_d, boxes[i]);
    if (t < best) {
      best = t;
      best_id = int(i);
    }
  }
  if (best > max_range_m) {
    best = kInf;
    best_id = -1;
  }
  if (box_id) *box_id = best_id;
  return best;
}

std::vector<VoxelIndex> BoxWorld::rasterize(const GridGeometry& grid) const {
  std::vector<VoxelIndex> out;
  const double r = grid.resolution_m();
  for (const Box& b : boxes) {
    const VoxelIndex lo = grid.index_of(b.min), hi = grid.index_of(b.max);
    for (int z = lo.z; z <= hi.z; ++z)
      for (int y = lo.y; y <= hi.y; ++y)
        for (int x = lo.x; x <= hi.x; ++x) {
          const Vec3 c((x + 0.5) * r, (y + 0.5) * r, (z + 0.5) * r);
          if ((c.array() >= b.min.array()).all() && (c.array() <= b.max.array()).all()) out.push_back({x, y, z});
        }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<float> BoxWorld::render_depth(const CameraIntrinsics& K, const Pose& T_world_camera,
                                          double max_range_m) const {
  std::vector<float> depth(size_t(K.width) * K.height, std::numeric_limits<float>::quiet_NaN());
  const Eigen::Matrix3d R = T_world_camera.linear();
  const Vec3 o = T_world_camera.translation();
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Vec3 ray_c = K.ray(u, v);  // z = 1
      const double norm = ray_c.norm();
      const Vec3 d = R * (ray_c / norm);
      const double t = raycast(o, d, max_range_m * norm);
      const double z = t / norm;  // z-depth
      if (std::isfinite(t) && z <= max_range_m) depth[size_t(v) * K.width + u] = float(z);
    }
  return depth;
}

std::vector<int> BoxWorld::render_box_ids(const CameraIntrinsics& K, const Pose& T_world_camera,
                                          double max_range_m) const {
  std::vector<int> ids(size_t(K.width) * K.height, -1);
  const Eigen::Matrix3d R = T_world_camera.linear();
  const Vec3 o = T_world_camera.translation();
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Vec3 ray_c = K.ray(u, v);
      const double norm = ray_c.norm();
      int id = -1;
      const double t = raycast(o, R * (ray_c / norm), max_range_m * norm, &id);
      if (std::isfinite(t) && t / norm <= max_range_m) ids[size_t(v) * K.width + u] = id;
    }
  return ids;
}

namespace {
// Solid steps along +x starting at x0 from base height z0 (each step a block
// from the slab bottom up to its tread), centred at y_mid.
void solid_flight(BoxWorld& w, double x0, double z0, int steps, double y_min, double y_max, int dir, int tread_offset) {
  for (int i = 1; i <= steps; ++i) {
    const double xa = x0 + dir * (i - 1) * kTread, xb = x0 + dir * i * kTread;
    const double top = z0 + i * kRiser;
    w.add({std::min(xa, xb), y_min, z0 - kSlab}, {std::max(xa, xb), y_max, top}, "stairs");
    w.tread_tops.push_back(
        {{0.5 * (xa + xb), 0.5 * (y_min + y_max), top}, "tread " + std::to_string(tread_offset + i)});
  }
}
}  // namespace

BoxWorld straight_stair(int steps) {
  BoxWorld w;
  w.name = "straight_stair";
  const double H = steps * kRiser, L = steps * kTread;
  w.add({-3, -1.5, -kSlab}, {0, 1.5, 0}, "floor");
  solid_flight(w, 0.0, 0.0, steps, -0.5, 0.5, +1, 0);
  w.add({L, -1.5, H - kSlab}, {L + 3, 1.5, H}, "floor");
  w.add({0, -0.6, -kSlab}, {L, -0.5, H + kWallH}, "wall");
  w.add({0, 0.5, -kSlab}, {L, 0.6, H + kWallH}, "wall");
  w.start = {-1.5, 0, 0};
  w.upper = {L + 1.5, 0, H};
  w.traversable.push_back({w.start, "ground floor"});
  w.traversable.push_back({w.upper, "upper floor"});
  for (const Probe& t : w.tread_tops) w.traversable.push_back(t);
  w.not_traversable.push_back({{0.5 * kTread, 0.0, 0.5 * kRiser}, "inside the first step"});
  return w;
}

BoxWorld l_stair(int n) {
  BoxWorld w;
  w.name = "l_stair";
  const double H1 = n * kRiser, L1 = n * kTread;
  w.add({-3, -1.5, -kSlab}, {0, 1.5, 0}, "floor");
  solid_flight(w, 0.0, 0.0, n, -0.5, 0.5, +1, 0);
  // Landing 1.0 x 1.0 at the top of flight 1; flight 2 leaves it along +y.
  w.add({L1, -0.5, -kSlab}, {L1 + 1.0, 0.5, H1}, "stairs");
  w.traversable.push_back({{L1 + 0.5, 0.0, H1}, "landing"});
  for (int i = 1; i <= n; ++i) {
    const double ya = 0.5 + (i - 1) * kTread, yb = 0.5 + i * kTread, top = H1 + i * kRiser;
    w.add({L1, ya, -kSlab}, {L1 + 1.0, yb, top}, "stairs");
    w.tread_tops.push_back({{L1 + 0.5, 0.5 * (ya + yb), top}, "tread " + std::to_string(n + i)});
  }
  const double H = 2 * H1, Y2 = 0.5 + n * kTread;
  w.add({L1 - 1.0, Y2, H - kSlab}, {L1 + 2.0, Y2 + 3.0, H}, "floor");
  w.start = {-1.5, 0, 0};
  w.upper = {L1 + 0.5, Y2 + 1.5, H};
  w.traversable.push_back({w.start, "ground floor"});
  w.traversable.push_back({w.upper, "upper floor"});
  for (const Probe& t : w.tread_tops) w.traversable.push_back(t);
  return w;
}

BoxWorld u_stair(int n) {
  BoxWorld w;
  w.name = "u_stair";
  const double W = 1.1, gap = 0.1, H1 = n * kRiser, L = n * kTread, H = 2 * H1;
  const double yA0 = -W - 0.5 * gap, yA1 = -0.5 * gap;  // flight A (solid)
  const double yB0 = 0.5 * gap, yB1 = W + 0.5 * gap;    // flight B (open treads)
  w.add({-4, -3, -kSlab}, {L + 1.2, 3, 0}, "floor");    // ground floor runs under flight B
  solid_flight(w, 0.0, 0.0, n, yA0, yA1, +1, 0);
  w.add({L, yA0, H1 - 0.1}, {L + 1.2, yB1, H1}, "stairs");  // landing slab
  w.traversable.push_back({{L + 0.6, 0.0, H1}, "landing"});
  for (int i = 1; i <= n; ++i) {  // open treads, 5 cm thick, going back along -x
    const double xa = L - (i - 1) * kTread, xb = L - i * kTread, top = H1 + i * kRiser;
    w.add({xb, yB0, top - 0.05}, {xa, yB1, top}, "stairs");
    w.tread_tops.push_back({{0.5 * (xa + xb), 0.5 * (yB0 + yB1), top}, "tread " + std::to_string(n + i)});
    w.not_traversable.push_back(
        {{0.5 * (xa + xb), 0.5 * (yB0 + yB1), top - 0.05 - 0.03}, "below tread " + std::to_string(n + i)});
  }
  // Upper floor from the top of flight B back over the ground floor.
  w.add({-4, yB0, H - kSlab}, {0.0, 3, H}, "floor");
  w.start = {-2.0, -1.5, 0};
  w.upper = {-2.0, 1.5, H};
  w.traversable.push_back({w.start, "ground floor"});
  w.traversable.push_back({w.upper, "upper floor"});
  w.traversable.push_back({{-2.0, 1.5, 0.0}, "ground floor under the upper floor"});
  w.traversable.push_back({{0.5 * L, 0.5 * (yB0 + yB1), 0.0}, "ground floor under flight B"});
  w.not_traversable.push_back({{-2.0, 1.5, H - kSlab - 0.03}, "underside of the upper floor"});
  for (const Probe& t : w.tread_tops) w.traversable.push_back(t);
  return w;
}

BoxWorld two_floor_balcony() {
  BoxWorld w;
  w.name = "two_floor_balcony";
  const int n = 18;
  const double H = n * kRiser, L = n * kTread;  // 3.06 m, 5.04 m
  w.add({-3, -3, -kSlab}, {L + 6, 3, 0}, "floor");
  solid_flight(w, 0.0, 0.0, n, -3.0, -2.0, +1, 0);
  // Upper floor beyond the flight, with a balcony overhanging the lower floor.
  w.add({L, -3, H - kSlab}, {L + 3, 3, H}, "floor");
  w.add({L - 2.5, -1.9, H - kSlab}, {L, 3, H}, "balcony");
  w.start = {-1.5, 1.0, 0};
  w.upper = {L + 1.5, 0, H};
  w.traversable.push_back({w.start, "ground floor"});
  w.traversable.push_back({{L - 1.2, 1.0, 0.0}, "ground floor under the balcony"});
  w.traversable.push_back({{L - 1.2, 1.0, H}, "balcony top"});
  w.traversable.push_back({w.upper, "upper floor"});
  w.not_traversable.push_back({{L - 1.2, 1.0, H - kSlab - 0.03}, "balcony underside"});
  for (const Probe& t : w.tread_tops) w.traversable.push_back(t);
  return w;
}

BoxWorld ramp(double slope_deg, double rise_m) {
  BoxWorld w;
  w.name = "ramp";
  const double step = 0.05, t = std::tan(slope_deg * M_PI / 180.0);
  const double L = rise_m / t;
  w.add({-3, -1.5, -kSlab}, {0, 1.5, 0}, "floor");
  const int n = int(std::ceil(L / step));
  for (int i = 0; i < n; ++i) {
    const double xa = i * step, xb = (i + 1) * step, top = std::min(rise_m, xb * t);
    w.add({xa, -1.0, -kSlab}, {xb, 1.0, top}, "ramp");
  }
  w.add({n * step, -1.5, rise_m - kSlab}, {n * step + 2.5, 1.5, rise_m}, "floor");
  w.start = {-1.5, 0, 0};
  w.upper = {n * step + 1.2, 0, rise_m};
  w.traversable.push_back({w.start, "ground floor"});
  w.traversable.push_back({{0.5 * L, 0, 0.5 * rise_m}, "middle of the ramp"});
  w.traversable.push_back({w.upper, "platform"});
  return w;
}

BoxWorld room_with_table() {
  BoxWorld w;
  w.name = "room_with_table";
  w.add({-2.5, -2.5, -kSlab}, {2.5, 2.5, 0}, "floor");
  w.add({-2.6, -2.6, -kSlab}, {-2.5, 2.6, kWallH}, "wall");
  w.add({2.5, -2.6, -kSlab}, {2.6, 2.6, kWallH}, "wall");
  w.add({-2.5, -2.6, -kSlab}, {2.5, -2.5, kWallH}, "wall");
  w.add({-2.5, 2.5, -kSlab}, {2.5, 2.6, kWallH}, "wall");
  const double tx0 = 0.4, tx1 = 1.6, ty0 = -0.4, ty1 = 0.4, top = 0.75;
  w.add({tx0, ty0, top - 0.04}, {tx1, ty1, top}, "table");
  for (double x : {tx0, tx1 - 0.05})
    for (double y : {ty0, ty1 - 0.05}) w.add({x, y, 0}, {x + 0.05, y + 0.05, top - 0.04}, "table");
  w.start = {-1.0, 0, 0};
  w.upper = w.start;
  w.traversable.push_back({w.start, "floor"});
  w.not_traversable.push_back({{1.0, 0.0, top}, "table top"});
  w.not_traversable.push_back({{1.0, 0.0, 0.0}, "floor under the table"});
  w.not_traversable.push_back({{2.4, 0.0, 0.0}, "floor next to the wall"});
  return w;
}

BoxWorld cliff(double drop_m) {
  BoxWorld w;
  w.name = "cliff";
  w.add({-3, -1.5, -kSlab}, {0, 1.5, 0}, "floor");
  w.add({0, -1.5, -kSlab}, {3, 1.5, drop_m}, "floor");
  w.start = {-1.5, 0, 0};
  w.upper = {1.5, 0, drop_m};
  w.traversable.push_back({w.start, "lower floor"});
  return w;
}

BoxWorld multi_room() {
  BoxWorld w;
  w.name = "multi_room";
  const double X = 12, Y = 10, t = 0.1;
  w.add({0, 0, -kSlab}, {X, Y, 0}, "floor");
  // Outer walls.
  w.add({-t, -t, -kSlab}, {0, Y + t, kWallH}, "wall");
  w.add({X, -t, -kSlab}, {X + t, Y + t, kWallH}, "wall");
  w.add({0, -t, -kSlab}, {X, 0, kWallH}, "wall");
  w.add({0, Y, -kSlab}, {X, Y + t, kWallH}, "wall");
  // Inner walls with 1 m doors: x = 4 and x = 8 split the floor, y = 5 splits the ends.
  for (double x : {4.0, 8.0}) {
    w.add({x, 0, -kSlab}, {x + t, 2.0, kWallH}, "wall");
    w.add({x, 3.0, -kSlab}, {x + t, 7.0, kWallH}, "wall");
    w.add({x, 8.0, -kSlab}, {x + t, Y, kWallH}, "wall");
  }
  w.add({0, 5, -kSlab}, {1.5, 5 + t, kWallH}, "wall");
  w.add({2.5, 5, -kSlab}, {4, 5 + t, kWallH}, "wall");
  w.add({8.1, 5, -kSlab}, {9.5, 5 + t, kWallH}, "wall");
  w.add({10.5, 5, -kSlab}, {X, 5 + t, kWallH}, "wall");
  // Furniture.
  w.add({1.0, 1.0, 0}, {2.0, 3.0, 0.5}, "bed");
  w.add({5.0, 4.0, 0.7}, {6.5, 5.0, 0.75}, "table");
  w.add({5.5, 6.0, 0}, {6.0, 6.5, 0.45}, "chair");
  w.add({9.0, 1.0, 0}, {11.5, 2.0, 0.9}, "sofa");
  w.add({10.0, 7.0, 0}, {11.8, 7.5, 1.8}, "cabinet");
  w.add({2.0, 8.0, 0}, {2.5, 8.5, 1.0}, "plant");
  w.start = {6.0, 2.0, 0};
  w.upper = w.start;
  return w;
}

}  // namespace travexplorer::sim
