#include "travexplorer/sim/building_generator.hpp"

#include <algorithm>
#include <cmath>

#include "travexplorer/sim/rng.hpp"

namespace travexplorer::sim {

const char* to_string(StairKind kind) {
  switch (kind) {
    case StairKind::kStraight: return "straight";
    case StairKind::kLShaped: return "l_shaped";
    case StairKind::kUShaped: return "u_shaped";
  }
  return "unknown";
}

Validation BuildingConfig::validate() const {
  if (num_floors < 0 || num_floors > 3)
    return ConfigIssue{"BuildingConfig.num_floors",
                       "must be 0 (draw) or 1..3 (got " + std::to_string(num_floors) + ")"};
  if (!(floor_to_floor_m >= 2.6 && floor_to_floor_m <= 3.6))
    return ConfigIssue{"BuildingConfig.floor_to_floor_m",
                       "must be in [2.6, 3.6] (got " + std::to_string(floor_to_floor_m) + ")"};
  if (!(slab_thickness_m >= 0.1 && slab_thickness_m <= 0.4))
    return ConfigIssue{"BuildingConfig.slab_thickness_m",
                       "must be in [0.1, 0.4] (got " + std::to_string(slab_thickness_m) + ")"};
  if (num_floors > 0 && !stair_kinds.empty() && int(stair_kinds.size()) != num_floors - 1)
    return ConfigIssue{"BuildingConfig.stair_kinds",
                       "must be empty or have num_floors - 1 entries (got " + std::to_string(stair_kinds.size()) + ")"};
  if (num_floors == 0 && !stair_kinds.empty()) return ConfigIssue{"BuildingConfig.stair_kinds", "needs num_floors > 0"};
  if (open_stair < -2 || (num_floors > 0 && open_stair >= std::max(1, num_floors - 1)))
    return ConfigIssue{"BuildingConfig.open_stair",
                       "must be -2 (none), -1 (draw) or a stair index (got " + std::to_string(open_stair) + ")"};
  return std::nullopt;
}

int Building::floor_of(double z_m) const {
  const int f = int(std::lround(z_m / floor_to_floor_m));
  return std::clamp(f, 0, num_floors - 1);
}

namespace {

using Vec2 = Eigen::Vector2d;

constexpr double kExtWall = 0.15;  // exterior wall thickness
constexpr double kIntWall = 0.12;  // interior wall thickness
constexpr double kDoorHeight = 2.1;
constexpr double kParapet = 1.0;        // height of stair walls above the upper floor
constexpr double kStairWall = 0.1;      // stair side wall / parapet thickness
constexpr double kHallDepth = 4.6;      // inner depth of the corridor strip holding the stairs
constexpr double kStairMaxDepth = 2.8;  // stair footprint extent in y
constexpr double kOpenOffset = 0.4;     // open stairs keep this gap to the south wall
constexpr double kMargin = 1.0;         // free space before and after a stair in x

Box3 box(double x0, double y0, double z0, double x1, double y1, double z1) {
  return Box3(Vec3(std::min(x0, x1), std::min(y0, y1), std::min(z0, z1)),
              Vec3(std::max(x0, x1), std::max(y0, y1), std::max(z0, z1)));
}
Box3 box(const Rect2& r, double z0, double z1) {
  return box(r.min().x(), r.min().y(), z0, r.max().x(), r.max().y(), z1);
}
Rect2 rect(double x0, double y0, double x1, double y1) {
  return Rect2(Vec2(std::min(x0, x1), std::min(y0, y1)), Vec2(std::max(x0, x1), std::max(y0, y1)));
}
bool overlaps(const Rect2& a, const Rect2& b) {
  return a.min().x() < b.max().x() && b.min().x() < a.max().x() && a.min().y() < b.max().y() &&
         b.min().y() < a.max().y();
}
Rect2 grown(const Rect2& r, double d) { return Rect2(r.min() - Vec2(d, d), r.max() + Vec2(d, d)); }

/// `cell` minus the union of `holes`, as disjoint rectangles (grid split).
std::vector<Rect2> subtract(const Rect2& cell, const std::vector<Rect2>& holes) {
  std::vector<double> xs{cell.min().x(), cell.max().x()}, ys{cell.min().y(), cell.max().y()};
  bool any = false;
  for (const Rect2& h : holes) {
    if (!overlaps(cell, h)) continue;
    any = true;
    for (double x : {h.min().x(), h.max().x()})
      if (x > cell.min().x() && x < cell.max().x()) xs.push_back(x);
    for (double y : {h.min().y(), h.max().y()})
      if (y > cell.min().y() && y < cell.max().y()) ys.push_back(y);
  }
  if (!any) return {cell};
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
  std::sort(ys.begin(), ys.end());
  ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
  std::vector<Rect2> out;
  for (size_t j = 0; j + 1 < ys.size(); ++j) {
    double run_start = 0;
    bool in_run = false;
    for (size_t i = 0; i + 1 < xs.size(); ++i) {
      const Vec2 c(0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1]));
      bool hole = false;
      for (const Rect2& h : holes) hole = hole || h.contains(c);
      if (!hole && !in_run) {
        run_start = xs[i];
        in_run = true;
      }
      if (hole && in_run) {
        out.push_back(rect(run_start, ys[j], xs[i], ys[j + 1]));
        in_run = false;
      }
    }
    if (in_run) out.push_back(rect(run_start, ys[j], xs.back(), ys[j + 1]));
  }
  return out;
}

/// Which side of a room an object stands against: its back faces that wall.
enum Side { kSouth = 0, kNorth = 1, kWest = 2, kEast = 3, kFree = 4 };

/// Sub-rectangle of `r` at depth [d0, d1] measured from the back (wall) side.
Rect2 band(const Rect2& r, int side, double d0, double d1) {
  const double x0 = r.min().x(), y0 = r.min().y(), x1 = r.max().x(), y1 = r.max().y();
  switch (side) {
    case kSouth: return rect(x0, y0 + d0, x1, std::min(y1, y0 + d1));
    case kNorth: return rect(x0, std::max(y0, y1 - d1), x1, y1 - d0);
    case kWest: return rect(x0 + d0, y0, std::min(x1, x0 + d1), y1);
    case kEast: return rect(std::max(x0, x1 - d1), y0, x1 - d0, y1);
    default: return rect(x0, y0 + d0, x1, std::min(y1, y0 + d1));
  }
}

/// Shrinks `r` along the wall direction to `width` centred.
Rect2 centred_along(const Rect2& r, int side, double width) {
  const Vec2 c = r.center();
  if (side == kWest || side == kEast) return rect(r.min().x(), c.y() - width / 2, r.max().x(), c.y() + width / 2);
  return rect(c.x() - width / 2, r.min().y(), c.x() + width / 2, r.max().y());
}

class Generator {
 public:
  Generator(const BuildingConfig& config, uint64_t seed) : cfg_(config), rng_(seed) {
    b_.seed = seed;
    b_.floor_to_floor_m = cfg_.floor_to_floor_m;
    b_.slab_thickness_m = cfg_.slab_thickness_m;
  }

  Building run() {
    const int floors = cfg_.num_floors > 0 ? cfg_.num_floors : rng_.uniform_int(1, 3);
    b_.num_floors = floors;
    H_ = cfg_.floor_to_floor_m;
    slab_ = cfg_.slab_thickness_m;
    W_ = std::round(rng_.uniform(16.0, 18.0) * 10) / 10;
    yh_ = kExtWall + kHallDepth + kIntWall / 2;  // centre line of the corridor wall
    D_ = yh_ + std::round(rng_.uniform(4.0, 5.0) * 10) / 10;
    b_.footprint = rect(0, 0, W_, D_);

    plan_rooms(floors);
    plan_stairs(floors);
    treads_.resize(b_.stairs.size());
    walls_.resize(b_.stairs.size());
    for (size_t s = 0; s < b_.stairs.size(); ++s) layout_stair(int(s));
    for (int f = 0; f < floors; ++f) build_floor(f);
    for (size_t s = 0; s < b_.stairs.size(); ++s) build_stair(int(s));
    for (int f = 0; f < floors; ++f) furnish_floor(f);
    return std::move(b_);
  }

 private:
  struct FloorPlan {
    std::vector<double> xs;          // room cell boundaries along x (0 .. W)
    std::vector<int> room_ids;       // room cells (north row) then the hall last
    std::vector<std::string> types;  // per north-row room
    int hall_room = -1;
    std::vector<std::pair<double, double>> hall_doors;       // x intervals on the corridor wall
    std::vector<std::pair<double, double>> partition_doors;  // y interval per partition (or empty)
    std::vector<bool> partition_has_door;
  };

  double z_of(int f) const { return f * H_; }

  void plan_rooms(int floors) {
    plans_.resize(floors);
    for (int f = 0; f < floors; ++f) {
      FloorPlan& p = plans_[f];
      const int k = rng_.uniform_int(3, 4);
      std::vector<std::string> required, optional;
      if (floors == 1) {
        required = {"living_room", "bedroom", "bathroom"};
        optional = {"kitchen", "office"};
      } else if (f == 0) {
        required = {"living_room", "bathroom", "kitchen"};
        optional = {"office", "living_room"};
      } else {
        required = {"bedroom", "bathroom"};
        optional = {"bedroom", "office", "living_room"};
      }
      std::vector<std::string> types = required;
      while (int(types.size()) < k) types.push_back(optional[rng_.uniform_int(0, int(optional.size()) - 1)]);
      types.resize(k);
      for (int i = k - 1; i > 0; --i) std::swap(types[i], types[rng_.uniform_int(0, i)]);
      p.types = types;
      // Cell boundaries: equal split with jitter, every room >= 3.5 m wide.
      p.xs.push_back(0);
      for (int i = 1; i < k; ++i) p.xs.push_back(W_ * i / k + rng_.uniform(-0.4, 0.4));
      p.xs.push_back(W_);
      for (int i = 0; i < k; ++i) {
        const double x0 = p.xs[i] + (i == 0 ? kExtWall : kIntWall / 2);
        const double x1 = p.xs[i + 1] - (i == k - 1 ? kExtWall : kIntWall / 2);
        p.room_ids.push_back(b_.scene.add_room(types[i], f, rect(x0, yh_ + kIntWall / 2, x1, D_ - kExtWall), z_of(f)));
        const double dw = rng_.uniform(0.95, 1.15);
        const double dx = rng_.uniform(x0 + 0.3, x1 - 0.3 - dw);
        p.hall_doors.emplace_back(dx, dx + dw);
      }
      p.hall_room =
          b_.scene.add_room("corridor", f, rect(kExtWall, kExtWall, W_ - kExtWall, yh_ - kIntWall / 2), z_of(f));
      for (int i = 1; i < k; ++i) {
        const bool door = rng_.bernoulli(0.6);
        const double dw = rng_.uniform(0.95, 1.1);
        const double dy = rng_.uniform(yh_ + 0.4, D_ - kExtWall - 0.4 - dw);
        p.partition_has_door.push_back(door);
        p.partition_doors.emplace_back(dy, dy + dw);
      }
    }
  }

  void plan_stairs(int floors) {
    const int n_stairs = floors - 1;
    if (n_stairs <= 0) return;
    const int drawn = rng_.uniform_int(0, n_stairs - 1);
    const int open_index = cfg_.open_stair == -1 ? drawn : cfg_.open_stair;
    for (int s = 0; s < n_stairs; ++s) {
      StairInfo st;
      st.kind = !cfg_.stair_kinds.empty() ? cfg_.stair_kinds[s] : StairKind(rng_.uniform_int(0, 2));
      st.open = cfg_.all_stairs_open || s == open_index;
      st.lower_floor = s;
      const int n_min = int(std::ceil(H_ / 0.19 - 1e-9)), n_max = int(std::floor(H_ / 0.15 + 1e-9));
      st.num_risers = rng_.uniform_int(n_min, n_max);
      st.riser_m = H_ / st.num_risers;
      st.tread_m = std::round(rng_.uniform(0.25, 0.30) * 100) / 100;
      st.width_m = std::round(rng_.uniform(0.9, 1.3) * 100) / 100;
      b_.stairs.push_back(st);
    }
  }

  // Slot of stair s along x: stairs alternate between the west and east half.
  Rect2 slot(int s) const {
    const double mid = W_ / 2;
    return (s % 2 == 0) ? rect(kExtWall, 0, mid, 0) : rect(mid, 0, W_ - kExtWall, 0);
  }

  /// Openings in the slab whose top is floor f (made by the stair below).
  std::vector<Rect2> openings_of_floor(int f) const {
    std::vector<Rect2> out;
    for (const StairInfo& s : b_.stairs)
      if (s.lower_floor + 1 == f) out.insert(out.end(), s.slab_openings.begin(), s.slab_openings.end());
    return out;
  }

  void build_floor(int f) {
    Scene& sc = b_.scene;
    const FloorPlan& p = plans_[f];
    const double z = z_of(f);
    const int k = int(p.types.size());
    // Cells tile the footprint: the hall strip and the north row.
    std::vector<std::pair<Rect2, int>> cells;
    cells.emplace_back(rect(0, 0, W_, yh_), p.hall_room);
    for (int i = 0; i < k; ++i) cells.emplace_back(rect(p.xs[i], yh_, p.xs[i + 1], D_), p.room_ids[i]);
    const std::vector<Rect2> holes = openings_of_floor(f);
    for (const auto& [cell, room] : cells) {
      const int floor_inst = sc.add_instance("floor", room, f);
      const double floor_bottom = (f == 0) ? z - slab_ : z - 0.05;
      for (const Rect2& r : subtract(cell, holes)) sc.add_box(floor_inst, box(r, floor_bottom, z));
    }
    // Ceiling: underside of the next slab (or the roof), split by this floor's rooms.
    const std::vector<Rect2> holes_above = openings_of_floor(f + 1);
    const double ceil_z = z + H_ - slab_;
    const double ceil_top = (f + 1 < b_.num_floors) ? z + H_ - 0.05 : z + H_;
    for (const auto& [cell, room] : cells) {
      const int inst = sc.add_instance("ceiling", room, f);
      for (const Rect2& r : subtract(cell, holes_above)) sc.add_box(inst, box(r, ceil_z, ceil_top));
    }
    // Exterior walls, overlapping the slabs and each other at the corners.
    const double wz0 = z - slab_, wz1 = z + H_ - slab_ + 0.01;
    const int ext = sc.add_instance("wall", -1, f);
    sc.add_box(ext, box(0, 0, wz0, W_, kExtWall, wz1));
    sc.add_box(ext, box(0, D_ - kExtWall, wz0, W_, D_, wz1));
    sc.add_box(ext, box(0, 0, wz0, kExtWall, D_, wz1));
    sc.add_box(ext, box(W_ - kExtWall, 0, wz0, W_, D_, wz1));
    // Corridor wall with one door per room.
    const double iz0 = z - 0.01, iz1 = z + H_ - slab_ + 0.01;
    const int hall_wall = sc.add_instance("wall", p.hall_room, f);
    std::vector<std::pair<double, double>> doors = p.hall_doors;
    add_wall_x(hall_wall, kExtWall, W_ - kExtWall, yh_, iz0, iz1, doors, z);
    for (int i = 1; i < k; ++i) {
      const int w = sc.add_instance("wall", p.room_ids[i], f);
      std::vector<std::pair<double, double>> d;
      if (p.partition_has_door[i - 1]) d.push_back(p.partition_doors[i - 1]);
      add_wall_y(w, yh_, D_ - kExtWall, p.xs[i], iz0, iz1, d, z);
    }
  }

  /// Wall along x (constant y = yc) from xa to xb with door gaps.
  void add_wall_x(int inst, double xa, double xb, double yc, double z0, double z1,
                  std::vector<std::pair<double, double>> doors, double floor_z) {
    std::sort(doors.begin(), doors.end());
    double x = xa;
    const double y0 = yc - kIntWall / 2, y1 = yc + kIntWall / 2;
    for (const auto& [d0, d1] : doors) {
      if (d0 > x) b_.scene.add_box(inst, box(x, y0, z0, d0, y1, z1));
      b_.scene.add_box(inst, box(d0, y0, floor_z + kDoorHeight, d1, y1, z1));
      x = d1;
    }
    if (xb > x) b_.scene.add_box(inst, box(x, y0, z0, xb, y1, z1));
  }
  /// Wall along y (constant x = xc) from ya to yb with door gaps.
  void add_wall_y(int inst, double ya, double yb, double xc, double z0, double z1,
                  std::vector<std::pair<double, double>> doors, double floor_z) {
    std::sort(doors.begin(), doors.end());
    double y = ya;
    const double x0 = xc - kIntWall / 2, x1 = xc + kIntWall / 2;
    for (const auto& [d0, d1] : doors) {
      if (d0 > y) b_.scene.add_box(inst, box(x0, y, z0, x1, d0, z1));
      b_.scene.add_box(inst, box(x0, d0, floor_z + kDoorHeight, x1, d1, z1));
      y = d1;
    }
    if (yb > y) b_.scene.add_box(inst, box(x0, y, z0, x1, yb, z1));
  }

  // ---- stairs -------------------------------------------------------------

  struct Tread {
    Rect2 r;
    double top;
  };
  std::vector<std::vector<Tread>> treads_;  // per stair
  std::vector<std::vector<Box3>> walls_;    // per stair: side walls / parapets

  /// Computes the geometry of stair s (treads, landings, walls, openings, path).
  void layout_stair(int idx) {
    StairInfo& s = b_.stairs[idx];
    auto& treads = treads_[idx];
    auto& walls = walls_[idx];
    const double z0 = z_of(s.lower_floor);
    const double r = s.riser_m, w = s.width_m;
    const int n = s.num_risers;
    const double ys = kExtWall + (s.open ? kOpenOffset : 0.0);
    const Rect2 sl = slot(s.lower_floor);
    const double slot_x0 = sl.min().x() + kMargin, slot_x1 = sl.max().x() - kMargin;
    const double wz_low = z0 - 0.01, wz_ceiling = z0 + H_ - slab_, wz_top = z0 + H_ + kParapet;
    const double ztop = z0 + H_;
    auto length_fits = [&](double len) { return len <= slot_x1 - slot_x0; };

    if (s.kind == StairKind::kStraight) {
      while (!length_fits((n - 1) * s.tread_m) && s.tread_m > 0.25) s.tread_m -= 0.01;
      const double t = s.tread_m;
      const double len = (n - 1) * t;
      const double x0 = slot_x0 + rng_.uniform(0, std::max(0.0, slot_x1 - slot_x0 - len));
      const double x_end = x0 + len;
      for (int i = 1; i <= n - 1; ++i) treads.push_back({rect(x0 + (i - 1) * t, ys, x0 + i * t, ys + w), z0 + i * r});
      s.risers_first_flight = n;
      s.slab_openings = {rect(x0, ys, x_end, ys + w)};
      s.footprint = rect(x0, ys, x_end, ys + w);
      s.path = {Vec3(x0 - 0.6, ys + w / 2, z0), Vec3(x_end + 0.6, ys + w / 2, ztop)};
      if (!s.open) {
        walls.push_back(box(x0 - kStairWall, ys + w, wz_low, x_end, ys + w + kStairWall, wz_top));
        walls.push_back(box(x0 - kStairWall, ys, wz_ceiling, x0, ys + w, wz_top));
      }
    } else if (s.kind == StairKind::kLShaped) {
      // Flight 1 runs towards -y onto a landing by the south wall, flight 2 runs +x.
      int n1 = rng_.uniform_int(3, 6);
      while (n1 > 2 && (n1 - 1) * s.tread_m + w > kStairMaxDepth) --n1;
      const int n2 = n - n1;
      while (!length_fits(w + (n2 - 1) * s.tread_m) && s.tread_m > 0.25) s.tread_m -= 0.01;
      const double t = s.tread_m;
      const double len = w + (n2 - 1) * t;
      const double xl = slot_x0 + rng_.uniform(0, std::max(0.0, slot_x1 - slot_x0 - len));
      const double y1 = ys + w + (n1 - 1) * t;  // start edge of flight 1
      for (int i = 1; i <= n1 - 1; ++i) treads.push_back({rect(xl, y1 - i * t, xl + w, y1 - (i - 1) * t), z0 + i * r});
      treads.push_back({rect(xl, ys, xl + w, ys + w), z0 + n1 * r});  // landing
      const double x_end = xl + w + (n2 - 1) * t;
      for (int j = 1; j <= n2 - 1; ++j)
        treads.push_back({rect(xl + w + (j - 1) * t, ys, xl + w + j * t, ys + w), z0 + (n1 + j) * r});
      s.risers_first_flight = n1;
      s.slab_openings = {rect(xl + w, ys, x_end, ys + w)};
      s.footprint = rect(xl, ys, x_end, y1);
      s.path = {Vec3(xl + w / 2, y1 + 0.6, z0), Vec3(xl + w / 2, ys + w / 2, z0 + n1 * r),
                Vec3(x_end + 0.6, ys + w / 2, ztop)};
      if (!s.open) {
        walls.push_back(box(xl - kStairWall, ys, wz_low, xl, y1, wz_ceiling));
        walls.push_back(box(xl + w, ys + w, wz_low, xl + w + kStairWall, y1, wz_ceiling));
        walls.push_back(box(xl + w, ys + w, wz_low, x_end, ys + w + kStairWall, wz_top));
        walls.push_back(box(xl + w - kStairWall, ys, wz_ceiling, xl + w, ys + w, wz_top));
      }
    } else {
      // U: flight 1 runs +x, a landing spans both flights, flight 2 runs back -x
      // beside (and above the height of) flight 1.
      const double gap = std::round(rng_.uniform(0.1, 0.2) * 100) / 100;
      const int n1 = n / 2, n2 = n - n1;
      while (!length_fits((n2 - 1) * s.tread_m + w) && s.tread_m > 0.25) s.tread_m -= 0.01;
      const double t = s.tread_m;
      const double len = (n2 - 1) * t + w;  // flight 2 is the longer one
      const double x_arr0 = slot_x0 + rng_.uniform(0, std::max(0.0, slot_x1 - slot_x0 - len));
      const double x_land = x_arr0 + (n2 - 1) * t;
      const double xs = x_land - (n1 - 1) * t;
      const double y2 = ys + w + gap;  // south edge of flight 2
      for (int i = 1; i <= n1 - 1; ++i) treads.push_back({rect(xs + (i - 1) * t, ys, xs + i * t, ys + w), z0 + i * r});
      treads.push_back({rect(x_land, ys, x_land + w, y2 + w), z0 + n1 * r});  // landing
      for (int j = 1; j <= n2 - 1; ++j)
        treads.push_back({rect(x_land - j * t, y2, x_land - (j - 1) * t, y2 + w), z0 + (n1 + j) * r});
      const double x_arr = x_land - (n2 - 1) * t;
      s.risers_first_flight = n1;
      s.slab_openings = {rect(x_arr, ys + w, x_land, y2 + w)};
      s.footprint = rect(std::min(xs, x_arr), ys, x_land + w, y2 + w);
      s.path = {Vec3(xs - 0.6, ys + w / 2, z0), Vec3(x_land + w / 2, ys + w / 2, z0 + n1 * r),
                Vec3(x_land + w / 2, y2 + w / 2, z0 + n1 * r), Vec3(x_arr - 0.6, y2 + w / 2, ztop)};
      if (!s.open) {
        walls.push_back(box(x_arr - kStairWall, y2 + w, wz_low, x_land + w + kStairWall, y2 + w + kStairWall, wz_top));
        walls.push_back(box(xs, ys + w, wz_low, x_land, y2, wz_top));  // divider in the well
        walls.push_back(box(x_land + w, ys, wz_low, x_land + w + kStairWall, y2 + w, wz_ceiling));
        walls.push_back(box(x_land, ys + w, wz_ceiling, x_land + kStairWall, y2 + w, wz_top));
        walls.push_back(box(x_arr - kStairWall, ys + w, wz_low, x_arr, y2 + w, wz_ceiling));
        if (x_arr < xs) walls.push_back(box(x_arr, ys + w, wz_low, xs, ys + w + gap, wz_top));
      }
    }
  }

  void build_stair(int idx) {
    StairInfo& s = b_.stairs[idx];
    const int hall = plans_[s.lower_floor].hall_room;
    s.instance_id = b_.scene.add_instance("stairs", hall, s.lower_floor);
    const double z0 = z_of(s.lower_floor);
    for (const Tread& tr : treads_[idx]) {
      const double bottom = std::max(z0 - 0.05, tr.top - s.riser_m - 0.1);
      b_.scene.add_box(s.instance_id, box(tr.r, bottom, tr.top));
    }
    if (!walls_[idx].empty()) {
      const int wall = b_.scene.add_instance("wall", hall, s.lower_floor);
      for (const Box3& bx : walls_[idx]) b_.scene.add_box(wall, bx);
    }
  }

  // ---- furniture ----------------------------------------------------------

  struct Placer {
    Rect2 inner;
    std::vector<Rect2> taken;                       // footprints and keep-out zones
    std::vector<std::pair<int, Rect2>> wall_spans;  // (side, span along the wall) blocked for wall objects
  };

  /// Door keep-out zones of room `room_index` (north row) on floor f.
  void door_keepouts(int f, int i, Placer& pl) const {
    const FloorPlan& p = plans_[f];
    const auto& [d0, d1] = p.hall_doors[i];
    pl.taken.push_back(rect(d0 - 0.3, yh_, d1 + 0.3, yh_ + 1.1));
    const int k = int(p.types.size());
    if (i > 0 && p.partition_has_door[i - 1]) {
      const auto& [e0, e1] = p.partition_doors[i - 1];
      pl.taken.push_back(rect(p.xs[i], e0 - 0.3, p.xs[i] + 1.1, e1 + 0.3));
    }
    if (i + 1 < k && p.partition_has_door[i]) {
      const auto& [e0, e1] = p.partition_doors[i];
      pl.taken.push_back(rect(p.xs[i + 1] - 1.1, e0 - 0.3, p.xs[i + 1], e1 + 0.3));
    }
  }

  bool free(const Placer& pl, const Rect2& r) const {
    if (!pl.inner.contains(r)) return false;
    for (const Rect2& t : pl.taken)
      if (overlaps(grown(t, 0.05), r)) return false;
    return true;
  }

  /// Footprint of size (along-wall width, depth) against a random wall; returns side.
  bool place_wall(Placer& pl, double width, double depth, Rect2& out, int& side) {
    for (int attempt = 0; attempt < 60; ++attempt) {
      side = rng_.uniform_int(0, 3);
      const Rect2& in = pl.inner;
      const bool along_x = side == kSouth || side == kNorth;
      const double span0 = along_x ? in.min().x() : in.min().y();
      const double span1 = (along_x ? in.max().x() : in.max().y()) - width;
      if (span1 <= span0) continue;
      const double a = rng_.uniform(span0, span1);
      switch (side) {
        case kSouth: out = rect(a, in.min().y(), a + width, in.min().y() + depth); break;
        case kNorth: out = rect(a, in.max().y() - depth, a + width, in.max().y()); break;
        case kWest: out = rect(in.min().x(), a, in.min().x() + depth, a + width); break;
        default: out = rect(in.max().x() - depth, a, in.max().x(), a + width); break;
      }
      if (free(pl, out)) {
        pl.taken.push_back(out);
        return true;
      }
    }
    return false;
  }

  /// Free-standing footprint (random 0/90 deg rotation), kept `margin` from walls.
  bool place_free(Placer& pl, double sx, double sy, double margin, Rect2& out) {
    for (int attempt = 0; attempt < 60; ++attempt) {
      if (rng_.bernoulli(0.5)) std::swap(sx, sy);
      const Rect2& in = pl.inner;
      const double x0 = in.min().x() + margin, x1 = in.max().x() - margin - sx;
      const double y0 = in.min().y() + margin, y1 = in.max().y() - margin - sy;
      if (x1 <= x0 || y1 <= y0) continue;
      const double x = rng_.uniform(x0, x1), y = rng_.uniform(y0, y1);
      out = rect(x, y, x + sx, y + sy);
      if (free(pl, out)) {
        pl.taken.push_back(out);
        return true;
      }
    }
    return false;
  }

  int inst(const std::string& cat, int room, int f) { return b_.scene.add_instance(cat, room, f); }

  void add_bed(int room, int f, double z, const Rect2& r, int side) {
    const int id = inst("bed", room, f);
    b_.scene.add_box(id, box(r, z, z + 0.5));
    b_.scene.add_box(id, box(band(r, side, 0, 0.08), z, z + 1.0));
  }
  void add_sofa(int room, int f, double z, const Rect2& r, int side) {
    const int id = inst("sofa", room, f);
    b_.scene.add_box(id, box(r, z, z + 0.42));
    b_.scene.add_box(id, box(band(r, side, 0, 0.2), z, z + 0.85));
    const bool along_x = side == kSouth || side == kNorth;
    const Rect2 arm0 = along_x ? rect(r.min().x(), r.min().y(), r.min().x() + 0.15, r.max().y())
                               : rect(r.min().x(), r.min().y(), r.max().x(), r.min().y() + 0.15);
    const Rect2 arm1 = along_x ? rect(r.max().x() - 0.15, r.min().y(), r.max().x(), r.max().y())
                               : rect(r.min().x(), r.max().y() - 0.15, r.max().x(), r.max().y());
    b_.scene.add_box(id, box(arm0, z, z + 0.6));
    b_.scene.add_box(id, box(arm1, z, z + 0.6));
  }
  void add_toilet(int room, int f, double z, const Rect2& r, int side) {
    const int id = inst("toilet", room, f);
    b_.scene.add_box(id, box(band(r, side, 0, 0.2), z, z + 0.8));
    b_.scene.add_box(id, box(centred_along(band(r, side, 0.2, 0.65), side, 0.36), z, z + 0.42));
  }
  void add_table(int room, int f, double z, const Rect2& r, double height) {
    const int id = inst("table", room, f);
    b_.scene.add_box(id, box(r, z + height - 0.04, z + height));
    const double l = 0.05;
    for (int c = 0; c < 4; ++c) {
      const double x = (c & 1) ? r.max().x() - l : r.min().x();
      const double y = (c & 2) ? r.max().y() - l : r.min().y();
      b_.scene.add_box(id, box(x, y, z, x + l, y + l, z + height - 0.04));
    }
  }
  /// A chair whose back is on `back_side` of its footprint.
  void add_chair(int room, int f, double z, const Rect2& r, int back_side) {
    const int id = inst("chair", room, f);
    b_.scene.add_box(id, box(r, z + 0.42, z + 0.46));
    const double l = 0.04;
    for (int c = 0; c < 4; ++c) {
      const double x = (c & 1) ? r.max().x() - l : r.min().x();
      const double y = (c & 2) ? r.max().y() - l : r.min().y();
      b_.scene.add_box(id, box(x, y, z, x + l, y + l, z + 0.42));
    }
    b_.scene.add_box(id, box(band(r, back_side, 0, 0.05), z + 0.46, z + 0.9));
  }
  void add_plant(int room, int f, double z, const Rect2& r) {
    const int id = inst("plant", room, f);
    const Vec2 c = r.center();
    b_.scene.add_box(id, box(c.x() - 0.15, c.y() - 0.15, z, c.x() + 0.15, c.y() + 0.15, z + 0.35));
    b_.scene.add_box(id, box(r, z + 0.35, z + rng_.uniform(0.8, 1.2)));
  }
  void add_block(const std::string& cat, int room, int f, double z, const Rect2& r, double height) {
    b_.scene.add_box(inst(cat, room, f), box(r, z, z + height));
  }
  void add_tv(int room, int f, double z, const Rect2& r, int side) {
    add_block("cabinet", room, f, z, r, 0.5);
    const int id = inst("tv_monitor", room, f);
    const Rect2 screen = centred_along(band(r, side, 0.05, 0.12), side,
                                       0.9 * ((side == kSouth || side == kNorth) ? r.sizes().x() : r.sizes().y()));
    b_.scene.add_box(id, box(screen, z + 0.5, z + 1.1));
  }
  /// A thin object on a wall (picture, towel) at height [z0, z1] above the floor.
  void add_on_wall(const std::string& cat, Placer& pl, int room, int f, double z, double width, double z0, double z1) {
    Rect2 r;
    int side = 0;
    if (!place_wall(pl, width, 0.03, r, side)) return;
    pl.taken.pop_back();  // does not block the floor
    b_.scene.add_box(inst(cat, room, f), box(r, z + z0, z + z1));
  }
  /// Table with 2-4 chairs around it, each chair's back away from the table.
  void add_dining(Placer& pl, int room, int f, double z, double tx, double ty) {
    Rect2 group;
    if (!place_free(pl, tx + 1.1, ty + 1.1, 0.35, group)) return;
    const Rect2 table = grown(group, -0.55);
    add_table(room, f, z, table, 0.75);
    const int chairs = rng_.uniform_int(2, 4);
    const double cs = 0.45;
    const Vec2 c = table.center();
    const Rect2 around[4] = {
        rect(c.x() - cs / 2, table.min().y() - cs - 0.02, c.x() + cs / 2,
             table.min().y() - 0.02),  // south of table, back south
        rect(c.x() - cs / 2, table.max().y() + 0.02, c.x() + cs / 2, table.max().y() + cs + 0.02),  // north, back north
        rect(table.min().x() - cs - 0.02, c.y() - cs / 2, table.min().x() - 0.02, c.y() + cs / 2),  // west, back west
        rect(table.max().x() + 0.02, c.y() - cs / 2, table.max().x() + cs + 0.02, c.y() + cs / 2),  // east, back east
    };
    for (int i = 0; i < chairs; ++i) add_chair(room, f, z, around[i], i);
  }

  void furnish_floor(int f) {
    const FloorPlan& p = plans_[f];
    const double z = z_of(f);
    for (int i = 0; i < int(p.types.size()); ++i) {
      const int room = p.room_ids[i];
      const std::string& type = p.types[i];
      Placer pl;
      pl.inner = b_.scene.room(room).bounds_xy;
      door_keepouts(f, i, pl);
      Rect2 r;
      int side = 0;
      if ((type == "living_room" || type == "bedroom") && rng_.bernoulli(0.8)) {
        const Rect2 in = pl.inner;
        const Vec2 c = in.center();
        const double rx = std::min(2.2, in.sizes().x() - 1.2) / 2, ry = std::min(1.6, in.sizes().y() - 1.2) / 2;
        b_.scene.add_box(inst("rug", room, f), box(c.x() - rx, c.y() - ry, z, c.x() + rx, c.y() + ry, z + 0.01));
      }
      if (type == "bedroom") {
        const double bw = rng_.uniform(1.4, 1.8);
        if (place_wall(pl, bw, 2.0, r, side)) add_bed(room, f, z, r, side);
        if (place_wall(pl, rng_.uniform(0.8, 1.2), 0.5, r, side))
          add_block("cabinet", room, f, z, r, rng_.uniform(0.8, 1.9));
        if (rng_.bernoulli(0.7) && place_wall(pl, 0.5, 0.5, r, side)) add_plant(room, f, z, r);
        if (rng_.bernoulli(0.4) && place_wall(pl, 1.0, 0.4, r, side)) add_tv(room, f, z, r, side);
        add_on_wall("picture", pl, room, f, z, rng_.uniform(0.5, 0.9), 1.3, 1.8);
      } else if (type == "bathroom") {
        if (place_wall(pl, 0.45, 0.7, r, side)) add_toilet(room, f, z, r, side);
        if (place_wall(pl, 0.6, 0.45, r, side)) add_block("sink", room, f, z, r, 0.85);
        if (rng_.bernoulli(0.5) && place_wall(pl, 0.6, 0.4, r, side)) add_block("cabinet", room, f, z, r, 0.9);
        if (rng_.bernoulli(0.3) && place_wall(pl, 0.4, 0.4, r, side)) add_plant(room, f, z, r);
        add_on_wall("towel", pl, room, f, z, 0.5, 0.9, 1.5);
      } else if (type == "kitchen") {
        if (place_wall(pl, rng_.uniform(1.8, 2.4), 0.6, r, side)) add_block("counter", room, f, z, r, 0.9);
        if (place_wall(pl, 0.6, 0.6, r, side)) add_block("sink", room, f, z, r, 0.9);
        if (place_wall(pl, 0.8, 0.5, r, side)) add_block("cabinet", room, f, z, r, 1.9);
        add_dining(pl, room, f, z, rng_.uniform(1.0, 1.4), 0.8);
        if (rng_.bernoulli(0.6) && place_free(pl, 0.35, 0.35, 0.3, r)) add_block("stool", room, f, z, r, 0.65);
        if (rng_.bernoulli(0.5) && place_wall(pl, 0.5, 0.5, r, side)) add_plant(room, f, z, r);
      } else if (type == "living_room") {
        if (place_wall(pl, rng_.uniform(1.8, 2.2), 0.9, r, side)) add_sofa(room, f, z, r, side);
        if (place_wall(pl, 1.2, 0.45, r, side)) add_tv(room, f, z, r, side);
        if (rng_.bernoulli(0.7) && place_free(pl, 1.0, 0.6, 0.6, r)) add_table(room, f, z, r, 0.45);
        if (place_wall(pl, 0.5, 0.5, r, side)) add_plant(room, f, z, r);
        if (rng_.bernoulli(0.5)) add_dining(pl, room, f, z, 1.2, 0.8);
        add_on_wall("picture", pl, room, f, z, rng_.uniform(0.6, 1.0), 1.3, 1.9);
      } else if (type == "office") {
        add_dining(pl, room, f, z, rng_.uniform(1.2, 1.6), 0.7);
        if (place_wall(pl, rng_.uniform(0.8, 1.2), 0.45, r, side))
          add_block("cabinet", room, f, z, r, rng_.uniform(0.9, 1.9));
        if (rng_.bernoulli(0.6) && place_wall(pl, 0.5, 0.5, r, side)) add_plant(room, f, z, r);
        if (rng_.bernoulli(0.4) && place_wall(pl, 1.0, 0.4, r, side)) add_tv(room, f, z, r, side);
        add_on_wall("picture", pl, room, f, z, rng_.uniform(0.5, 0.8), 1.3, 1.8);
      }
    }
  }

  const BuildingConfig& cfg_;
  Rng rng_;
  Building b_;
  std::vector<FloorPlan> plans_;
  double H_ = 3.0, slab_ = 0.2, W_ = 17, D_ = 10, yh_ = 4.8;
};

}  // namespace

Building generate_building(const BuildingConfig& config, uint64_t seed) {
  ensure_valid(config);
  return Generator(config, seed).run();
}

}  // namespace travexplorer::sim
