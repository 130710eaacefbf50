#include "travexplorer/map/traversability_layer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace travexplorer {

namespace {

ConfigIssue bad(const char* field, const std::string& message) {
  return {std::string("TraversabilityLayer.") + field, message};
}
std::string got(double v) { return "(got " + std::to_string(v) + ")"; }

/// 2-D support-plane cell (x, y) folded into a 3-D index, so that one 8^3
/// block of the column grid holds an 8 x 64 patch of cells instead of 8 x 8.
VoxelIndex column_key(int32_t x, int32_t y) { return {x, y >> 3, y & 7}; }

/// Cached block access for spatially coherent loops: one hash lookup per
/// block change instead of one per voxel. get() never allocates; at()
/// allocates the block on first use.
template <typename T>
class BlockCursor {
 public:
  explicit BlockCursor(BlockGrid<T>& grid) : grid_(grid) {}
  T get(const VoxelIndex& v) {
    load(v, false);
    return block_ ? block_->data[BlockGrid<T>::offset_of(v)] : grid_.empty_value();
  }
  T& at(const VoxelIndex& v) {
    load(v, true);
    return block_->data[BlockGrid<T>::offset_of(v)];
  }

 private:
  void load(const VoxelIndex& v, bool allocate) {
    const VoxelIndex b = BlockGrid<T>::block_of(v);
    if (!valid_ || !(b == index_)) {
      block_ = grid_.find_block(b);
      index_ = b;
      valid_ = true;
    }
    if (block_ == nullptr && allocate) block_ = &grid_.allocate_block(b);
  }

  BlockGrid<T>& grid_;
  typename BlockGrid<T>::Block* block_ = nullptr;
  VoxelIndex index_;
  bool valid_ = false;
};

// Bits of the label_static scratch byte.
constexpr uint8_t kSupport = 1 << 0;     ///< occupied with robot_height_m headroom
constexpr uint8_t kFootKnown = 1 << 1;   ///< footprint test evaluated
constexpr uint8_t kFootOk = 1 << 2;      ///< footprint test passed
constexpr uint8_t kVisitSeed = 1 << 3;   ///< reached by the flood (seeds / component search)
constexpr uint8_t kVisitFinal = 1 << 4;  ///< reached by the flood from the largest component
constexpr int32_t kNoLevel = std::numeric_limits<int32_t>::min();

/// Footprint disc radius in voxels and its squared bound.
int32_t footprint_cells(double radius_m, double resolution_m) {
  return int32_t(std::floor(radius_m / resolution_m + 1e-9));
}

}  // namespace

const char* to_string(TraversabilityMode mode) {
  switch (mode) {
    case TraversabilityMode::Geometric: return "geometric";
    case TraversabilityMode::Semantic: return "semantic";
    case TraversabilityMode::Static: return "static";
  }
  return "?";
}
Validation TraversabilityConfig::validate(double resolution_m) const {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return bad("resolution_m", "must be finite and > 0 " + got(resolution_m));
  if (!(h_min_m >= 0.0) || !std::isfinite(h_min_m)) return bad("h_min_m", "must be finite and >= 0 " + got(h_min_m));
  if (!(h_max_m > h_min_m) || !std::isfinite(h_max_m))
    return bad("h_max_m", "must be finite and > h_min_m = " + std::to_string(h_min_m) + " " + got(h_max_m));
  if (!(max_ray_length_m >= resolution_m) || !std::isfinite(max_ray_length_m))
    return bad("max_ray_length_m", "must be finite and >= resolution " + got(max_ray_length_m));
  if (!(robot_height_m >= resolution_m) || !std::isfinite(robot_height_m))
    return bad("robot_height_m", "must be finite and >= resolution " + got(robot_height_m));
  if (!(max_climb_m > 0.0) || !(max_climb_m < robot_height_m))
    return bad("max_climb_m", "must be in (0, robot_height_m) " + got(max_climb_m));
  if (!(max_slope_deg > 0.0 && max_slope_deg < 90.0))
    return bad("max_slope_deg", "must be in (0, 90) " + got(max_slope_deg));
  if (!(footprint_radius_m >= resolution_m) || !(footprint_radius_m <= 64 * resolution_m))
    return bad("footprint_radius_m", "must be in [resolution, 64 resolution] " + got(footprint_radius_m));
  if (n_enter < 1) return bad("n_enter", "must be >= 1 " + got(n_enter));
  if (n_exit < 1) return bad("n_exit", "must be >= 1 " + got(n_exit));
  if (!(stair_far_m >= 0.0) || !std::isfinite(stair_far_m))
    return bad("stair_far_m", "must be finite and >= 0 " + got(stair_far_m));
  return std::nullopt;
}

TraversabilityLayer::TraversabilityLayer(const Config& config, const GridGeometry& geometry)
    : config_(config), geometry_(geometry) {
  if (Validation issue = config_.validate(geometry_.resolution_m())) throw ConfigError(*issue);
  endpoints_.reserve(4096);
}

size_t TraversabilityLayer::memory_bytes() const {
  return flags_.memory_bytes() + columns_.memory_bytes() + static_scratch_.memory_bytes() +
         endpoints_.capacity() * sizeof(VoxelIndex);
}

uint8_t TraversabilityLayer::mode_bit() const {
  switch (mode_) {
    case TraversabilityMode::Geometric: return kGeometric;
    case TraversabilityMode::Semantic: return config_.semantic_keeps_geometric ? kSemantic | kGeometric : kSemantic;
    case TraversabilityMode::Static: return kStatic;
  }
  return kGeometric;
}

void TraversabilityLayer::set_candidate(const VoxelIndex& v, uint8_t& flags, bool candidate) {
  if (bool(flags & kCandidate) == candidate) return;
  if (candidate) {
    flags |= kCandidate;
    candidate_update_.became_candidate.push_back(v);
  } else {
    flags &= uint8_t(~kCandidate);
    candidate_update_.lost_candidate.push_back(v);
  }
  candidate_update_.updated.extend(v);
}

bool TraversabilityLayer::wants_candidate(uint8_t flags) const {
  if (flags & kRefused) return false;
  const uint8_t bits = mode_bit();
  if (flags & bits & uint8_t(~kGeometric)) return true;  // M_s or the static set
  if (!(flags & bits & kGeometric)) return false;
  // The union of m = s admits an M_g cell only over a support voxel that is
  // not observed free: a ray cast at a tread or landing height marks cells
  // over the stairwell and beside the flight, and in m = s those are air.
  return mode_ != TraversabilityMode::Semantic || !(flags & kAir);
}

void TraversabilityLayer::add_to_source(const VoxelIndex& v, uint8_t& flags, uint8_t bit) {
  if (flags & bit) return;
  flags |= bit;
  if (bit & mode_bit()) set_candidate(v, flags, wants_candidate(flags));
}

const TraversabilityUpdate& TraversabilityLayer::refuse_support(std::span<const VoxelIndex> voxels) {
  for (const VoxelIndex& v : voxels) {
    uint8_t& f = flags_.at(v);
    f |= kRefused;
    set_candidate(v, f, false);
  }
  return candidate_update_;
}

void TraversabilityLayer::candidates_ahead(const Vec3& feet_world, double heading_rad,
                                           std::vector<VoxelIndex>& out) const {
  out.clear();
  const Vec3 feet = feet_world - Vec3(0, 0, 1e-3);
  const VoxelIndex own = geometry_.index_of(feet);
  const Vec3 dir(std::cos(heading_rad), std::sin(heading_rad), 0.0);
  const int32_t climb = climb_voxels();
  for (int k = 1; k <= 10; ++k) {
    const VoxelIndex c = geometry_.index_of(Vec3(feet + (0.01 * k) * dir));
    if (c.x == own.x && c.y == own.y) continue;
    for (int32_t dz = -climb; dz <= climb; ++dz)
      if (is_candidate({c.x, c.y, c.z + dz})) out.push_back({c.x, c.y, c.z + dz});
    return;
  }
}

void TraversabilityLayer::update_support(const OccupancyUpdate& occupancy) {
  if (!config_.semantic_keeps_geometric) return;
  auto note = [&](const VoxelIndex& v, bool air) {
    uint8_t* f = flags_.find(v);
    if (f == nullptr || *f == 0 || bool(*f & kAir) == air) return;
    *f = air ? uint8_t(*f | kAir) : uint8_t(*f & ~kAir);
    if (*f & kGeometric) set_candidate(v, *f, wants_candidate(*f));
  };
  for (const VoxelIndex& v : occupancy.became_free) note(v, true);
  for (const VoxelIndex& v : occupancy.became_unoccupied) note(v, true);
  for (const VoxelIndex& v : occupancy.became_occupied) note(v, false);
}

const TraversabilityUpdate& TraversabilityLayer::mark_footprint(const Vec3& robot_support_world, double radius_m) {
  if (!robot_support_world.allFinite() || !(radius_m >= 0) || !std::isfinite(radius_m))
    throw InputError("TraversabilityLayer::mark_footprint: robot position and radius must be finite");
  const VoxelIndex c = geometry_.index_of(Vec3(robot_support_world - Vec3(0, 0, 1e-3)));
  const double r = geometry_.resolution_m();
  const int32_t n = int32_t(std::floor(radius_m / r));
  const double cx = robot_support_world.x(), cy = robot_support_world.y();
  for (int32_t dy = -n - 1; dy <= n + 1; ++dy)
    for (int32_t dx = -n - 1; dx <= n + 1; ++dx) {
      const VoxelIndex v{c.x + dx, c.y + dy, c.z};
      const Vec3 p = geometry_.center_of(v);
      if ((p.x() - cx) * (p.x() - cx) + (p.y() - cy) * (p.y() - cy) > radius_m * radius_m && (dx != 0 || dy != 0))
        continue;
      uint8_t& f = flags_.at(v);
      add_to_source(v, f, kGeometric);
      add_to_source(v, f, kSemantic);
    }
  return candidate_update_;
}

void TraversabilityLayer::switch_mode(TraversabilityMode mode) {
  if (mode == mode_) return;
  mode_ = mode;
  // Only voxels whose old and new source bits differ change; the test below
  // is exact for every voxel, so the whole grid is scanned once per switch.
  flags_.for_each([&](const VoxelIndex& v, uint8_t& f) {
    if (f) set_candidate(v, f, wants_candidate(f));
  });
}

const TraversabilityUpdate& TraversabilityLayer::set_mode(TraversabilityMode mode) {
  switch_mode(mode);
  stair_frames_ = 0;
  far_frames_ = 0;
  return candidate_update_;
}

const TraversabilityUpdate& TraversabilityLayer::update_mode(bool stairs_detected, double distance_to_stairs_m,
                                                             bool planner_requests_stairs) {
  if (mode_ == TraversabilityMode::Static) return candidate_update_;
  stair_frames_ = stairs_detected ? std::min(stair_frames_ + 1, config_.n_enter) : 0;
  if (mode_ == TraversabilityMode::Geometric) {
    if (planner_requests_stairs || stair_frames_ >= config_.n_enter) {
      switch_mode(TraversabilityMode::Semantic);
      far_frames_ = 0;
    }
  } else {
    const bool far = !planner_requests_stairs && distance_to_stairs_m > config_.stair_far_m;
    far_frames_ = far ? std::min(far_frames_ + 1, config_.n_exit) : 0;
    if (far_frames_ >= config_.n_exit) {
      switch_mode(TraversabilityMode::Geometric);
      far_frames_ = 0;
      stair_frames_ = 0;
    }
  }
  return candidate_update_;
}

const TraversabilityUpdate& TraversabilityLayer::update_geometric(const VoxelMap& map,
                                                                  std::span<const Vec3f> points_world,
                                                                  const Vec3& robot_support_world) {
  if (!robot_support_world.allFinite())
    throw InputError("TraversabilityLayer::update_geometric: robot_support_world must be finite");
  TRAVEXPLORER_ASSERT(map.geometry().resolution_m() == geometry_.resolution_m(),
                      "map and traversability layer resolutions differ");
  if (++frame_ == 0) {  // stamp wrap-around: forget every stamp once per 2^32 frames
    columns_.clear();
    frame_ = 1;
  }
  const double r = geometry_.resolution_m();
  const double inv = 1.0 / r;
  const VoxelIndex robot = geometry_.index_of(Vec3(robot_support_world - Vec3(0, 0, 1e-3)));
  const int32_t k_r = robot.z;
  const double z_r = (k_r + 1) * r;  // top of the robot's support voxel
  // Voxels above the support plane whose centre height (m + 0.5) r is in the band.
  const int32_t band_lo = k_r + 1 + int32_t(std::floor(config_.h_min_m * inv - 0.5)) + 1;
  const int32_t band_hi = k_r + 1 + int32_t(std::ceil(config_.h_max_m * inv - 0.5)) - 1;

  BlockCursor<ColumnStamp> columns(columns_);
  BlockCursor<uint8_t> flags(flags_);

  // Pass 1: band points -> distinct endpoint cells (blocked by definition).
  endpoints_.clear();
  for (const Vec3f& p : points_world) {
    const double dz = double(p.z()) - z_r;
    if (!(dz > config_.h_min_m && dz < config_.h_max_m)) continue;  // also drops NaN
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
    // A hit lies on the obstacle's surface; like VoxelMap (which pushes it
    // 1e-4 m along the view ray) take the cell just behind it, seen from the robot.
    double px = double(p.x()), py = double(p.y());
    const double hx = px - robot_support_world.x(), hy = py - robot_support_world.y();
    const double hl2 = hx * hx + hy * hy;
    if (hl2 > 1e-18) {
      const double push = 1e-4 / std::sqrt(hl2);
      px += push * hx;
      py += push * hy;
    }
    const int32_t x = int32_t(std::floor(px * inv));
    const int32_t y = int32_t(std::floor(py * inv));
    if (x == robot.x && y == robot.y) continue;
    ColumnStamp& s = columns.at(column_key(x, y));
    if (s.cast_frame == frame_) continue;
    s.cast_frame = frame_;
    s.column_frame = frame_;
    s.blocked = 1;
    endpoints_.push_back({x, y, k_r});
  }
  obstacle_endpoints_ = endpoints_.size();
  // Pass 1b (support_rays): seen support-plane cells not yet in M_g. Their
  // columns are not blocked by this frame's points; the map decides in pass 2.
  if (config_.support_rays) {
    for (const Vec3f& p : points_world) {
      const double dz = double(p.z()) - z_r;
      if (!(std::abs(dz) <= r)) continue;  // also drops NaN
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      const int32_t x = int32_t(std::floor(double(p.x()) * inv));
      const int32_t y = int32_t(std::floor(double(p.y()) * inv));
      if (x == robot.x && y == robot.y) continue;
      if (flags.get({x, y, k_r}) & kGeometric) continue;
      ColumnStamp& s = columns.at(column_key(x, y));
      if (s.cast_frame == frame_) continue;
      s.cast_frame = frame_;
      endpoints_.push_back({x, y, k_r});
    }
  }

  const VoxelIndex robot_cell{robot.x, robot.y, k_r};
  add_to_source(robot_cell, flags.at(robot_cell), kGeometric);  // the robot stands on it: never air

  // Column test straight on the map's blocks: one lookup per 8 voxels of the band.
  using MapGrid = BlockGrid<VoxelMap::Cell>;
  const VoxelMap::Cell occupied = map.cell_occupied();
  auto band_occupied = [&](int32_t x, int32_t y) {
    for (int32_t k0 = band_lo; k0 <= band_hi;) {
      const int32_t k1 = std::min(band_hi, k0 | MapGrid::kMask);
      if (const MapGrid::Block* b = map.cells().find_block(MapGrid::block_of({x, y, k0}))) {
        for (int32_t k = k0; k <= k1; ++k) {
          const VoxelMap::Cell c = b->data[MapGrid::offset_of({x, y, k})];
          if (c != VoxelMap::kUnknown && c >= occupied) return true;
        }
      }
      k0 = k1 + 1;
    }
    return false;
  };
  auto blocked = [&](int32_t x, int32_t y) {
    ColumnStamp& s = columns.at(column_key(x, y));
    if (s.column_frame != frame_) {
      s.column_frame = frame_;
      s.blocked = band_occupied(x, y) ? 1 : 0;
    }
    return s.blocked != 0;
  };

  auto mark = [&](const VoxelIndex& v) {
    uint8_t& f = flags.at(v);
    if (f & kGeometric) return;
    const bool air = map.state(v) == VoxelState::Free;
    if (config_.semantic_keeps_geometric && air) f |= kAir;
    add_to_source(v, f, kGeometric);
  };

  // Pass 2: a 2-D DDA from the robot towards each endpoint cell centre.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double x0 = robot_support_world.x(), y0 = robot_support_world.y();
  for (size_t n = 0; n < endpoints_.size(); ++n) {
    const VoxelIndex& e = endpoints_[n];
    const bool support_point = n >= obstacle_endpoints_;
    double dx = (e.x + 0.5) * r - x0, dy = (e.y + 0.5) * r - y0;
    const double len = std::sqrt(dx * dx + dy * dy);
    if (len < 1e-12) continue;
    dx /= len;
    dy /= len;
    const double t_end = std::min(len, config_.max_ray_length_m);
    int32_t ix = robot.x, iy = robot.y;
    const int32_t sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
    double t_x = dx != 0 ? ((ix + (sx > 0 ? 1 : 0)) * r - x0) / dx : kInf;
    double t_y = dy != 0 ? ((iy + (sy > 0 ? 1 : 0)) * r - y0) / dy : kInf;
    const double dt_x = dx != 0 ? r / std::abs(dx) : kInf;
    const double dt_y = dy != 0 ? r / std::abs(dy) : kInf;
    for (int32_t guard = std::abs(e.x - ix) + std::abs(e.y - iy) + 2; guard > 0; --guard) {
      double t;
      if (t_x < t_y) {
        t = t_x;
        t_x += dt_x;
        ix += sx;
      } else {
        t = t_y;
        t_y += dt_y;
        iy += sy;
      }
      if (t > t_end) break;
      if (ix == e.x && iy == e.y) {
        // A seen support cell within reach is itself on the plane.
        if (support_point && len <= config_.max_ray_length_m && !blocked(ix, iy)) mark({ix, iy, k_r});
        break;
      }
      if (blocked(ix, iy)) {
        if (config_.penetrating) continue;
        break;
      }
      mark({ix, iy, k_r});
    }
  }
  return candidate_update_;
}

const TraversabilityUpdate& TraversabilityLayer::update_semantic(const VoxelMap& map, DepthImageView depth,
                                                                 ImageView<uint8_t> traversable_mask,
                                                                 const CameraIntrinsics& K,
                                                                 const Pose& T_world_camera) {
  ensure_valid_pose(T_world_camera, "TraversabilityLayer::update_semantic");
  if (Validation issue = K.validate()) throw InputError("TraversabilityLayer::update_semantic: " + issue->what());
  auto size_error = [&](const char* what, int w, int h) {
    return InputError(std::string("TraversabilityLayer::update_semantic: ") + what + " is " + std::to_string(w) + "x" +
                      std::to_string(h) + ", intrinsics expect " + std::to_string(K.width) + "x" +
                      std::to_string(K.height));
  };
  if (depth.data == nullptr || depth.width != K.width || depth.height != K.height)
    throw size_error("depth image", depth.width, depth.height);
  if (traversable_mask.data == nullptr || traversable_mask.width != K.width || traversable_mask.height != K.height)
    throw size_error("traversable_mask", traversable_mask.width, traversable_mask.height);
  TRAVEXPLORER_ASSERT(map.geometry().resolution_m() == geometry_.resolution_m(),
                      "map and traversability layer resolutions differ");

  const Vec3 origin = T_world_camera.translation();
  const double max_range = map.config().max_range_m, min_range = map.config().min_range_m;
  BlockCursor<uint8_t> flags(flags_);
  // Neighbouring pixels mostly hit the same voxel; its test is decided by its
  // first pixel (added, or refused by a map that does not change here).
  VoxelIndex last{std::numeric_limits<int32_t>::min(), 0, 0};
  for (int v = 0; v < depth.height; ++v)
    for (int u = 0; u < depth.width; ++u) {
      if (traversable_mask(u, v) == 0) continue;
      const float z = depth(u, v);
      if (!std::isfinite(z) || z <= 0.0f) continue;
      // The hit voxel exactly as VoxelMap::integrate_depth finds it: the
      // point pushed 1e-4 m along the ray, rounded to float.
      const Vec3 p = depth_point_world(T_world_camera, K.ray(u, v), z).cast<double>();
      const Vec3 d = p - origin;
      const double len = d.norm();
      if (!(len > 1e-9) || len > max_range || len < min_range) continue;
      const VoxelIndex vox = geometry_.index_of(Vec3f((p + d / len * 1e-4).cast<float>()));
      if (vox == last) continue;
      last = vox;
      if (flags.get(vox) & kSemantic) continue;
      if (!map.is_occupied(vox) || map.is_occupied({vox.x, vox.y, vox.z + 1})) continue;
      add_to_source(vox, flags.at(vox), kSemantic);
    }
  return candidate_update_;
}

// A flat disc needs no terrace flood: from the centre every 4-neighbour
// step tries the same level first and finds it, so the terrace is the whole
// disc (a digital disc is 4-connected) at h = 0, the fitted plane is level
// and the test passes. Checked one block row segment at a time.
bool TraversabilityLayer::footprint_flat(const VoxelIndex& v) const {
  const int32_t n = int32_t(foot_half_width_.size() / 2);
  const int32_t bz = v.z >> 3;
  const int zoff = (v.z & 7) << 6;
  for (int32_t dy = -n; dy <= n; ++dy) {
    const int32_t y = v.y + dy, w = foot_half_width_[size_t(dy + n)];
    const int yoff = (y & 7) << 3;
    for (int32_t x0 = v.x - w, x_hi = v.x + w; x0 <= x_hi;) {
      const int32_t x1 = std::min(x_hi, x0 | 7);
      const BlockGrid<uint8_t>::Block* b = static_scratch_.find_block({x0 >> 3, y >> 3, bz});
      if (b == nullptr) return false;
      for (int32_t x = x0; x <= x1; ++x)
        if (!(b->data[size_t((x & 7) | yoff | zoff)] & kSupport)) return false;
      x0 = x1 + 1;
    }
  }
  return true;
}

bool TraversabilityLayer::footprint_ok(const VoxelIndex& v) {
  uint8_t& state = static_scratch_.at(v);
  if (state & kFootKnown) return state & kFootOk;
  if (footprint_flat(v)) {
    state |= uint8_t(kFootKnown | kFootOk);
    return true;
  }
  const double r = geometry_.resolution_m();
  const int32_t n = footprint_cells(config_.footprint_radius_m, r);
  const double rr = std::pow(config_.footprint_radius_m / r, 2) + 1e-6;
  const int32_t side = 2 * n + 1;
  const double tan_max = std::tan(config_.max_slope_deg * std::numbers::pi / 180.0);
  // Largest height change between 4-neighbours that still counts as one
  // continuous surface (a slope), in voxels; anything larger is a step.
  const int32_t smooth = int32_t(std::ceil(tan_max - 1e-9)) + 1;
  auto inside = [&](int32_t dx, int32_t dy) { return double(dx) * dx + double(dy) * dy <= rr; };
  auto support = [&](int32_t x, int32_t y, int32_t k) { return (static_scratch_.get({x, y, k}) & kSupport) != 0; };

  local_k_.assign(size_t(side) * side, kNoLevel);
  local_stack_.clear();
  int32_t disc = 0;
  for (int32_t dy = -n; dy <= n; ++dy)
    for (int32_t dx = -n; dx <= n; ++dx) disc += inside(dx, dy) ? 1 : 0;

  // Terrace: cells of the disc reachable by 4-neighbour steps of <= smooth voxels.
  double sx = 0, sy = 0, sh = 0, sxx = 0, syy = 0, sxy = 0, sxh = 0, syh = 0;
  int32_t count = 0;
  auto add = [&](int32_t dx, int32_t dy, int32_t k) {
    local_k_[size_t(dy + n) * side + size_t(dx + n)] = k;
    local_stack_.push_back((dy + n) * side + (dx + n));
    const double x = dx * r, y = dy * r, h = (k - v.z) * r;
    sx += x;
    sy += y;
    sh += h;
    sxx += x * x;
    syy += y * y;
    sxy += x * y;
    sxh += x * h;
    syh += y * h;
    ++count;
  };
  add(0, 0, v.z);
  while (!local_stack_.empty()) {
    const int32_t c = local_stack_.back();
    local_stack_.pop_back();
    const int32_t cx = c % side - n, cy = c / side - n;
    const int32_t k = local_k_[size_t(c)];
    constexpr int32_t kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
    for (int i = 0; i < 4; ++i) {
      const int32_t nx = cx + kDx[i], ny = cy + kDy[i];
      if (!inside(nx, ny) || local_k_[size_t(ny + n) * side + size_t(nx + n)] != kNoLevel) continue;
      for (int32_t d = 0; d <= smooth; ++d) {
        if (support(v.x + nx, v.y + ny, k + d)) {
          add(nx, ny, k + d);
          break;
        }
        if (d > 0 && support(v.x + nx, v.y + ny, k - d)) {
          add(nx, ny, k - d);
          break;
        }
      }
    }
  }

  bool ok = 3 * count >= disc;
  if (ok) {
    // Least-squares plane h = a x + b y + c over the terrace.
    const double m = count;
    const double cxx = sxx - sx * sx / m, cyy = syy - sy * sy / m, cxy = sxy - sx * sy / m;
    const double cxh = sxh - sx * sh / m, cyh = syh - sy * sh / m;
    const double det = cxx * cyy - cxy * cxy;
    const double eps = 1e-12;
    double a = 0, b = 0;
    if (det > eps * std::max(1.0, cxx * cyy)) {
      a = (cyy * cxh - cxy * cyh) / det;
      b = (cxx * cyh - cxy * cxh) / det;
    } else if (cxx > eps) {
      a = cxh / cxx;
    } else if (cyy > eps) {
      b = cyh / cyy;
    }
    ok = a * a + b * b <= tan_max * tan_max * (1 + 1e-9);
  }
  state |= uint8_t(kFootKnown | (ok ? kFootOk : 0));
  return ok;
}

const TraversabilityUpdate& TraversabilityLayer::label_static(const VoxelMap& map, std::span<const Vec3> seeds_world) {
  TRAVEXPLORER_ASSERT(map.geometry().resolution_m() == geometry_.resolution_m(),
                      "map and traversability layer resolutions differ");
  const double r = geometry_.resolution_m();
  const int32_t headroom = geometry_.voxels_for(config_.robot_height_m);
  const int32_t climb = climb_voxels();

  // Footprint disc rows |dx| <= w(dy), as footprint_ok's inside() test.
  {
    const int32_t n = footprint_cells(config_.footprint_radius_m, r);
    const double rr = std::pow(config_.footprint_radius_m / r, 2) + 1e-6;
    foot_half_width_.assign(2 * size_t(n) + 1, 0);
    for (int32_t dy = -n; dy <= n; ++dy) {
      int32_t w = -1;  // -1: no cell of this row is inside
      while (w + 1 <= n && double(w + 1) * (w + 1) + double(dy) * dy <= rr) ++w;
      foot_half_width_[size_t(dy + n)] = w;
    }
  }
  // Support voxels: occupied, with `headroom` non-occupied voxels above.
  static_scratch_.clear();
  map.for_each_occupied([&](const VoxelIndex& v) {
    for (int32_t i = 1; i <= headroom; ++i)
      if (map.is_occupied({v.x, v.y, v.z + i})) return;
    static_scratch_.at(v) |= kSupport;
  });
  auto is_support = [&](const VoxelIndex& v) { return (static_scratch_.get(v) & kSupport) != 0; };
  // The support voxel of column (x, y) nearest to level k, within `window`.
  auto support_near = [&](int32_t x, int32_t y, int32_t k, int32_t window) {
    for (int32_t d = 0; d <= window; ++d) {
      if (is_support({x, y, k + d})) return k + d;
      if (d > 0 && is_support({x, y, k - d})) return k - d;
    }
    return kNoLevel;
  };
  // Breadth-first flood over queue_[begin..]: 8-neighbour columns within the climb limit.
  auto flood = [&](uint8_t visit) {
    for (size_t i = 0; i < queue_.size(); ++i) {
      const VoxelIndex c = queue_[i];
      for (int32_t dy = -1; dy <= 1; ++dy)
        for (int32_t dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const int32_t k = support_near(c.x + dx, c.y + dy, c.z, climb);
          if (k == kNoLevel) continue;
          const VoxelIndex w{c.x + dx, c.y + dy, k};
          uint8_t& s = static_scratch_.at(w);
          if ((s & visit) || !footprint_ok(w)) continue;
          s |= visit;
          queue_.push_back(w);
        }
    }
  };
  auto try_start = [&](const VoxelIndex& v, uint8_t visit) {
    uint8_t& s = static_scratch_.at(v);
    if ((s & visit) || !footprint_ok(v)) return false;
    s |= visit;
    queue_.push_back(v);
    return true;
  };

  queue_.clear();
  if (!seeds_world.empty()) {
    for (const Vec3& p : seeds_world) {
      if (!p.allFinite()) continue;
      const VoxelIndex top = geometry_.index_of(Vec3(p - Vec3(0, 0, 1e-3)));
      for (int32_t d = 0; d <= climb + 1; ++d) {
        const VoxelIndex v{top.x, top.y, top.z - d};
        if (!is_support(v)) continue;
        try_start(v, kVisitSeed);
        break;
      }
    }
    if (queue_.empty()) {
      const Vec3& p = seeds_world.front();
      throw InputError(
          "TraversabilityLayer::label_static: no seed has a walkable support voxel within "
          "max_climb_m below it (first seed (" +
          std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " + std::to_string(p.z()) + "))");
    }
    flood(kVisitSeed);
  } else {
    std::vector<VoxelIndex> supports;
    static_scratch_.for_each([&](const VoxelIndex& v, uint8_t s) {
      if (s & kSupport) supports.push_back(v);
    });
    size_t best_size = 0;
    VoxelIndex best;
    for (const VoxelIndex& v : supports) {
      queue_.clear();
      if (!try_start(v, kVisitSeed)) continue;
      flood(kVisitSeed);
      if (queue_.size() > best_size) {
        best_size = queue_.size();
        best = v;
      }
    }
    queue_.clear();
    if (best_size > 0) {
      try_start(best, kVisitFinal);
      flood(kVisitFinal);
    }
  }

  // Replace the static set, then make the candidates follow it.
  flags_.for_each([](const VoxelIndex&, uint8_t& f) { f &= uint8_t(~kStatic); });
  BlockCursor<uint8_t> flags(flags_);
  for (const VoxelIndex& v : queue_) flags.at(v) |= kStatic;
  mode_ = TraversabilityMode::Static;
  flags_.for_each([&](const VoxelIndex& v, uint8_t& f) {
    if (f) set_candidate(v, f, wants_candidate(f));
  });
  stair_frames_ = 0;
  far_frames_ = 0;
  return candidate_update_;
}

const TraversableUpdate& TraversabilityLayer::apply_inflation(const InflatedSet& inflated,
                                                              const TraversabilityUpdate& candidates,
                                                              const InflationUpdate& inflation) {
  traversable_update_.clear();
  auto visit = [&](const VoxelIndex& v) {
    uint8_t* f = flags_.find(v);
    if (f == nullptr) return;  // no flags: neither candidate nor traversable
    const bool want = (*f & kCandidate) && !inflated.is_inflated(v);
    if (want == bool(*f & kTraversable)) return;
    if (want) {
      *f |= kTraversable;
      traversable_update_.became_traversable.push_back(v);
    } else {
      *f &= uint8_t(~kTraversable);
      traversable_update_.became_untraversable.push_back(v);
    }
    traversable_update_.updated.extend(v);
  };
  auto visit_all = [&](const std::vector<VoxelIndex>& list) {
    for (const VoxelIndex& v : list) visit(v);
  };
  visit_all(candidates.became_candidate);
  visit_all(candidates.lost_candidate);
  if (&candidates != &candidate_update_) {
    visit_all(candidate_update_.became_candidate);
    visit_all(candidate_update_.lost_candidate);
  }
  visit_all(inflation.became_inflated);
  visit_all(inflation.became_uninflated);
  // M_m changes, for consumers whose rule reads M_m (the frontier test of a
  // neighbour column): "maybe changed", duplicates possible.
  auto copy = [&](const std::vector<VoxelIndex>& list) {
    for (const VoxelIndex& v : list) {
      traversable_update_.candidate_changed.push_back(v);
      traversable_update_.updated.extend(v);
    }
  };
  copy(candidates.became_candidate);
  copy(candidates.lost_candidate);
  if (&candidates != &candidate_update_) {
    copy(candidate_update_.became_candidate);
    copy(candidate_update_.lost_candidate);
  }
  candidate_update_.clear();
  return traversable_update_;
}

}  // namespace travexplorer
