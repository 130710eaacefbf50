#pragma once
/// VoxelMap: occupancy log-odds per voxel over sparse block storage, fed by
/// depth images and point clouds (paper Sec. III-A, "standard log-odds
/// updates"; defaults from ApexNav).

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"

namespace travexplorer {

/// Occupancy class of a voxel.
enum class VoxelState : uint8_t { Unknown = 0, Free = 1, Occupied = 2 };
/// Name of a voxel state ("unknown", "free", "occupied").
[[nodiscard]] const char* to_string(VoxelState state);

/// What one integration changed. Buffers are reused across calls (no
/// allocation in steady state); valid until the next call that modifies the map.
struct OccupancyUpdate {
  std::vector<VoxelIndex> became_occupied;    ///< Unknown/Free -> Occupied
  std::vector<VoxelIndex> became_unoccupied;  ///< Occupied -> Free (O^{t-1} \ O^t, Eq. 2)
  std::vector<VoxelIndex> became_free;        ///< Unknown -> Free
  IndexBox updated;                           ///< AABB of every voxel whose log-odds changed
  void clear() {
    became_occupied.clear();
    became_unoccupied.clear();
    became_free.clear();
    updated = IndexBox{};
  }
  [[nodiscard]] bool empty() const {
    return became_occupied.empty() && became_unoccupied.empty() && became_free.empty();
  }
};

/// Counters of the last integrate_depth / integrate_points call (for tests
/// and benchmarks; filling them costs nothing measurable).
struct IntegrationStats {
  size_t valid_points = 0;       ///< finite points / valid pixels considered
  size_t hit_points = 0;         ///< points within [min_range_m, max_range_m]
  size_t clipped_points = 0;     ///< points beyond max_range_m (free ray only)
  size_t unique_hit_voxels = 0;  ///< distinct endpoint voxels
  size_t rays_cast = 0;          ///< integrate_points: free rays traversed (one per unique end voxel)
  size_t ray_steps = 0;          ///< integrate_points: voxels visited by those rays
  size_t blocks_tested = 0;      ///< integrate_depth: 8^3 blocks of the frustum box examined per 4^3 octant
  size_t voxels_tested = 0;      ///< integrate_depth: voxel centres projected into the image one by one
  size_t blocks_free = 0;        ///< integrate_depth: blocks found all free from their corners
};

/// VoxelMap settings (defaults from ApexNav).
struct VoxelMapConfig {
  double resolution_m = 0.05;
  double p_hit = 0.90;       ///< ApexNav
  double p_miss = 0.48;      ///< ApexNav
  double p_min = 0.10;       ///< clamping, ApexNav
  double p_max = 0.98;       ///< clamping, ApexNav
  double p_occupied = 0.80;  ///< occupied at p >= this, ApexNav
  /// Euclidean sensor range: a point farther than this from the origin only
  /// carves free space up to this distance (no hit). At most 1024 voxels.
  double max_range_m = 5.0;
  double min_range_m = 0.0;  ///< points closer than this are ignored entirely
  [[nodiscard]] Validation validate() const;
};

/// The free-space rule of VoxelMap::integrate_depth, per voxel centre: a
/// centre c is observed free when min_range <= |c - o| <= max_range, it lies
/// in front of the camera (z > 0), it projects into pixel
/// (floor(fx x/z + cx), floor(fy y/z + cy)) inside the image, that pixel has a
/// valid depth d (finite, > 0) and c's z-depth is < d. Pixels beyond max range
/// thus carve up to max range; invalid pixels carve nothing. Hits are separate
/// (endpoint voxels) and win over this rule. Inline: evaluated per voxel.
class DepthFreeSpaceRule {
 public:
  DepthFreeSpaceRule(const CameraIntrinsics& K, const Pose& T_world_camera, double min_range_m, double max_range_m)
      : Rt_(T_world_camera.linear().transpose()),
        o_(T_world_camera.translation()),
        fx_(K.fx),
        fy_(K.fy),
        cx_(K.cx),
        cy_(K.cy),
        width_(K.width),
        height_(K.height),
        min2_(min_range_m * min_range_m),
        max2_(max_range_m * max_range_m) {}

  /// Pixel (u, v) and z-depth of c_world when min_range <= |c - o| <= max_range,
  /// z > 0 and the pixel is inside the image; false otherwise.
  [[nodiscard]] bool project(const Vec3& c_world, int& u, int& v, double& z_depth) const {
    const double dx = c_world.x() - o_.x(), dy = c_world.y() - o_.y(), dz = c_world.z() - o_.z();
    return project_offset(dx, dy * dy + dz * dz, Rt_(0, 1) * dy + Rt_(0, 2) * dz, Rt_(1, 1) * dy + Rt_(1, 2) * dz,
                          Rt_(2, 1) * dy + Rt_(2, 2) * dz, u, v, z_depth);
  }
  /// project() of the offset (dx, dy, dz) = c - o given dx and the parts that
  /// do not depend on it (yz2 = dy^2 + dz^2, a_i = R_i1 dy + R_i2 dz), so a
  /// caller walking voxels along x hoists them; same arithmetic as project().
  [[nodiscard]] bool project_offset(double dx, double yz2, double a0, double a1, double a2, int& u, int& v,
                                    double& z_depth) const {
    const double r2 = dx * dx + yz2;
    if (r2 > max2_ || r2 < min2_) return false;
    const double z = Rt_(2, 0) * dx + a2;
    if (!(z > 1e-9)) return false;
    const double inv_z = 1.0 / z;
    const double uf = fx_ * ((Rt_(0, 0) * dx + a0) * inv_z) + cx_;
    const double vf = fy_ * ((Rt_(1, 0) * dx + a1) * inv_z) + cy_;
    if (!(uf >= 0.0 && uf < double(width_) && vf >= 0.0 && vf < double(height_))) return false;
    u = int(uf);
    v = int(vf);
    z_depth = z;
    return true;
  }
  /// The rule: project() succeeds, the pixel's depth d is finite and > 0, and z < d.
  [[nodiscard]] bool is_free(const Vec3& c_world, DepthImageView depth) const {
    int u = 0, v = 0;
    double z = 0.0;
    return project(c_world, u, v, z) && free_before(depth(u, v), z);
  }
  /// The depth test of the rule: d valid (finite, > 0) and z < d.
  [[nodiscard]] static bool free_before(float d, double z) {
    return d > 0.0f && d < std::numeric_limits<float>::infinity() && z < double(d);
  }
  [[nodiscard]] const Eigen::Matrix3d& R_camera_world() const { return Rt_; }
  [[nodiscard]] const Vec3& origin() const { return o_; }

 private:
  Eigen::Matrix3d Rt_;
  Vec3 o_;
  double fx_, fy_, cx_, cy_;
  int width_, height_;
  double min2_, max2_;
};

/// World point at z-depth `depth_m` along pixel ray `ray_camera` (z = 1, e.g.
/// CameraIntrinsics::ray), in double precision: the exact arithmetic of
/// integrate_depth, o + (R_x r_x + (R_y r_y + R_z r_z)) * depth, so callers
/// can reproduce its points and hit voxels bit for bit.
[[nodiscard]] inline Vec3 depth_ray_point_world(const Pose& T_world_camera, const Vec3& ray_camera, double depth_m) {
  const auto R = T_world_camera.linear();
  const Vec3 dir = R.col(0) * ray_camera.x() + (R.col(1) * ray_camera.y() + R.col(2) * ray_camera.z());
  return T_world_camera.translation() + dir * depth_m;
}
/// The point cloud P^t of integrate_depth: depth_ray_point_world as floats.
[[nodiscard]] inline Vec3f depth_point_world(const Pose& T_world_camera, const Vec3& ray_camera, float depth_m) {
  return depth_ray_point_world(T_world_camera, ray_camera, double(depth_m)).cast<float>();
}

/// Occupancy map of Sec. III-A. Within one integration every voxel gets at
/// most one update: every distinct endpoint voxel one hit, every observed-free
/// voxel one miss, and a voxel that is both only the hit. integrate_depth
/// finds free voxels by projecting the voxels of the view frustum into the
/// image (DepthFreeSpaceRule), integrate_points by one 3-D ray per distinct
/// endpoint voxel. Not thread-safe; move-only (clone() copies).
class VoxelMap {
 public:
  using Config = VoxelMapConfig;

  explicit VoxelMap(const Config& config = Config{});
  VoxelMap(VoxelMap&&) noexcept = default;
  VoxelMap& operator=(VoxelMap&&) noexcept = default;
  VoxelMap(const VoxelMap&) = delete;
  VoxelMap& operator=(const VoxelMap&) = delete;
  /// A copy of the voxels and config (not the scratch buffers).
  [[nodiscard]] VoxelMap clone() const;

  /// Integrates a z-depth image (metres; NaN/inf/<=0 pixels change nothing)
  /// seen from T_world_camera (optical frame). Hits: for each valid pixel
  /// whose point is within max_range_m (Euclidean), the voxel containing
  /// depth_ray_point_world(T, ray, depth + 1e-4): the point pushed 1e-4 m of
  /// z-depth (1e-4..1.5e-4 m) along its ray, so a surface on a voxel boundary
  /// lands in the solid behind it (a floor with top z = 0 in voxel k = -1).
  /// Free: every voxel of the frustum that DepthFreeSpaceRule accepts (pixels
  /// beyond max range carve up to max range, no hit). Throws InputError,
  /// leaving the map unchanged, for a non-finite or non-rigid pose, invalid
  /// intrinsics or a size mismatch. Returns the change set.
  /// O(pixels + frustum voxels within max range); no allocation in steady state.
  const OccupancyUpdate& integrate_depth(DepthImageView depth, const CameraIntrinsics& K, const Pose& T_world_camera);
  /// Integrates world points observed from `origin_world`: a hit at each
  /// point within max range (the voxel of the point pushed 1e-4 m along its ray),
  /// and misses on the voxels of one 3-D DDA segment per distinct endpoint
  /// voxel, from the origin to its first point pulled 1e-4 m back (so the ray
  /// never enters the solid behind the surface), or to max range (end voxel
  /// included). Far from the origin, where points are sparser than voxels, its
  /// free space can have gaps between rays. Non-finite points are skipped.
  /// Throws InputError for a non-finite origin or one beyond +-2^20 voxels.
  const OccupancyUpdate& integrate_points(std::span<const Vec3f> points_world, const Vec3& origin_world);
  /// Sets voxels to the clamped maximum (occupied) and reports the changes,
  /// e.g. v_front of the execute-review loop (Sec. V-C) or a static map.
  const OccupancyUpdate& mark_occupied(std::span<const VoxelIndex> voxels);
  /// Sets voxels to the clamped minimum (observed free).
  const OccupancyUpdate& mark_free(std::span<const VoxelIndex> voxels);
  /// Sets every voxel of `box` to `log_odds` clamped to [logit(p_min),
  /// logit(p_max)] (e.g. loading a file) and reports the changes.
  const OccupancyUpdate& set_log_odds(const IndexBox& box, float log_odds);
  /// Forgets every voxel (all Unknown); keeps the scratch buffers.
  void clear();

  [[nodiscard]] VoxelState state(const VoxelIndex& v) const;
  [[nodiscard]] bool is_occupied(const VoxelIndex& v) const { return state(v) == VoxelState::Occupied; }
  [[nodiscard]] bool is_known(const VoxelIndex& v) const { return state(v) != VoxelState::Unknown; }
  /// Log-odds of v (0 where unknown), as stored (quantised to 1/kScale).
  [[nodiscard]] float log_odds(const VoxelIndex& v) const;

  /// World points (metres) of the last integrate_depth / integrate_points
  /// call's valid hits within max range: the point cloud P^t of Sec. III-A that
  /// the traversability layer's geometric source uses. Reused buffer.
  [[nodiscard]] std::span<const Vec3f> last_points_world() const { return last_points_; }
  /// Counters of the last integrate_depth / integrate_points call.
  [[nodiscard]] const IntegrationStats& last_stats() const { return stats_; }

  /// Calls f(VoxelIndex) for every occupied voxel.
  template <typename F>
  void for_each_occupied(F&& f) const;
  /// Calls f(VoxelIndex, float log_odds) for every known (observed) voxel.
  template <typename F>
  void for_each_known(F&& f) const;
  [[nodiscard]] size_t num_occupied() const;
  [[nodiscard]] size_t num_known() const;

  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const Config& config() const { return config_; }
  /// Every heap byte the map holds by capacity: occupancy blocks (with the
  /// allocator's per-block chunk overhead), block table, change-set, point and
  /// scratch buffers.
  [[nodiscard]] size_t memory_bytes() const;
  /// Bytes of the occupancy layer alone (blocks incl. allocator overhead, block
  /// table, block pointers): what grows with the mapped volume.
  [[nodiscard]] size_t occupancy_bytes() const;
  /// occupancy_bytes() / num_allocated_voxels() (0 for an empty map); about
  /// 2.1 bytes per allocated voxel.
  [[nodiscard]] double bytes_per_allocated_voxel() const;
  [[nodiscard]] size_t num_allocated_voxels() const { return cells_.num_voxels(); }

  /// Storage: log-odds quantised to int16 (kScale per unit), kUnknown = never observed.
  using Cell = int16_t;
  static constexpr Cell kUnknown = INT16_MIN;
  static constexpr float kScale = 1000.0f;
  [[nodiscard]] const BlockGrid<Cell>& cells() const { return cells_; }
  /// Quantised log-odds thresholds: hit/miss increments, clamps, occupancy.
  [[nodiscard]] Cell cell_hit() const { return l_hit_; }
  [[nodiscard]] Cell cell_miss() const { return l_miss_; }
  [[nodiscard]] Cell cell_min() const { return l_min_; }
  [[nodiscard]] Cell cell_max() const { return l_max_; }
  [[nodiscard]] Cell cell_occupied() const { return l_occ_; }
  /// The state of a stored cell value (what state() returns for its voxel).
  [[nodiscard]] VoxelState state_of(Cell c) const {
    if (c == kUnknown) return VoxelState::Unknown;
    return c >= l_occ_ ? VoxelState::Occupied : VoxelState::Free;
  }

 private:
  // One ray of integrate_points: where its free part ends (included), and
  // its hit voxel or, at max range, the voxel of its end (for de-duplication).
  struct Ray {
    Vec3f end;
    VoxelIndex voxel;
    uint32_t hit;
  };
  // Per-integration scratch bits for one 8^3 block: endpoint hits, voxels
  // crossed by free rays, and the end voxels of clipped rays (de-duplication).
  struct ScratchBlock {
    uint64_t hit[8];
    uint64_t miss[8];
    uint64_t clip[8];
    VoxelIndex block;
  };

  void begin_integration();
  void add_point(const Vec3f& p_world, const Vec3& origin_world);
  void prepare_scratch(IndexBox box);
  void dedup_ray_ends();
  uint32_t scratch_slot(const VoxelIndex& block);
  void cast_free_ray(const Vec3& origin_world, const Ray& ray);
  bool collect_hits(DepthImageView depth, const CameraIntrinsics& K, const Pose& T_world_camera,
                    const IndexBox& frustum);
  void carve_frustum(const DepthFreeSpaceRule& rule, const CameraIntrinsics& K, DepthImageView depth,
                     const IndexBox& frustum);
  // The image rectangle, z-depth and squared range bounds of the centres of
  // an n^3 cube of voxels, from its 8 corner centres (in_front: all of them
  // more than 1e-6 m in front of the camera; the bounds are unset otherwise).
  struct BoxProjection {
    bool in_front = false;
    double zmin, zmax, umin, umax, vmin, vmax, r2max;
  };
  BoxProjection project_box(const Eigen::Matrix3d& R_camera_world, const Vec3& origin_world, const CameraIntrinsics& K,
                            const VoxelIndex& lo, int n) const;
  bool behind_all_surfaces(const BoxProjection& p, const CameraIntrinsics& K) const;
  bool box_all_free(const BoxProjection& p, const CameraIntrinsics& K, const Vec3& origin_world, const VoxelIndex& lo,
                    int n) const;
  bool box_none_free(const BoxProjection& p, const CameraIntrinsics& K) const;
  void apply_scratch();

  Config config_;
  GridGeometry geometry_;
  BlockGrid<Cell> cells_{kUnknown};
  Cell l_hit_ = 0, l_miss_ = 0, l_min_ = 0, l_max_ = 0, l_occ_ = 0;
  OccupancyUpdate update_;
  IntegrationStats stats_;
  std::vector<Vec3f> last_points_;
  // Scratch reused by every integration (grown, never shrunk).
  std::vector<Ray> rays_;
  std::vector<uint32_t> representatives_;  // rays_ indices that get a free ray
  std::vector<double> column_terms_;       // per image column u: c0 x_u (3 values) and x_u^2
  std::vector<VoxelIndex> hit_runs_;       // one row's hit voxels, consecutive repeats dropped
  std::vector<float> tile_max_depth_;      // largest valid depth per 8x8-pixel tile (-1: none)
  std::vector<float> tile_min_depth_;      // smallest depth per tile, 0 when one pixel is invalid
  int tiles_x_ = 0, tiles_y_ = 0;
  std::vector<uint32_t> scratch_dir_;  // dense block directory over this call's AABB
  std::vector<ScratchBlock> scratch_blocks_;
  size_t scratch_used_ = 0;
  VoxelIndex dir_min_;  // directory origin (block index) and extent
  int32_t dir_nx_ = 0, dir_ny_ = 0, dir_nz_ = 0;
  IndexBox ray_box_;  // voxel AABB of the origin and all ray ends
};

template <typename F>
void VoxelMap::for_each_occupied(F&& f) const {
  cells_.for_each([&](const VoxelIndex& v, Cell c) {
    if (c != kUnknown && c >= l_occ_) f(v);
  });
}

template <typename F>
void VoxelMap::for_each_known(F&& f) const {
  cells_.for_each([&](const VoxelIndex& v, Cell c) {
    if (c != kUnknown) f(v, float(c) / kScale);
  });
}

}  // namespace travexplorer
