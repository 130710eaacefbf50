#pragma once
/// The baseline VoxelMap::integrate_depth that the library's fast version is
/// checked and benchmarked against: per-voxel projection of every block of the
/// frustum that is not behind all surfaces, one scratch-directory lookup per
/// distinct hit voxel, and a full assign() (AABB extension included) per
/// marked voxel. It writes its own BlockGrid, change set and point cloud, with
/// the thresholds of a VoxelMap, so both can be compared block by block.

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer::testing {

/// Depth integration of VoxelMap as a separate, slower implementation with
/// the same contract (same map contents, change lists and their order, point
/// cloud and hit statistics). Not thread-safe.
class ReferenceDepthIntegrator {
 public:
  using Cell = VoxelMap::Cell;
  using Grid = BlockGrid<Cell>;

  /// Thresholds, resolution and ranges of `like` (its voxels are not copied).
  explicit ReferenceDepthIntegrator(const VoxelMap& like)
      : config_(like.config()),
        geometry_(like.geometry()),
        l_hit_(like.cell_hit()),
        l_miss_(like.cell_miss()),
        l_min_(like.cell_min()),
        l_max_(like.cell_max()),
        l_occ_(like.cell_occupied()) {}

  [[nodiscard]] const Grid& cells() const { return cells_; }
  [[nodiscard]] const std::vector<Vec3f>& last_points_world() const { return last_points_; }
  [[nodiscard]] const IntegrationStats& last_stats() const { return stats_; }
  void clear() {
    cells_.clear();
    update_.clear();
  }

  /// VoxelMap::integrate_depth's contract, without its input validation.
  const OccupancyUpdate& integrate_depth(DepthImageView depth, const CameraIntrinsics& K, const Pose& T_world_camera) {
    const Vec3 o = T_world_camera.translation();
    update_.clear();
    stats_ = IntegrationStats{};
    last_points_.clear();
    const double R = config_.max_range_m;
    IndexBox frustum;
    frustum.extend(geometry_.index_of(o));
    for (double cu : {0.0, double(K.width)})
      for (double cv : {0.0, double(K.height)}) {
        const Vec3 corner_camera((cu - K.cx) / K.fx * R, (cv - K.cy) / K.fy * R, R);
        frustum.extend(geometry_.index_of(Vec3(T_world_camera * corner_camera)));
      }
    const VoxelIndex lo = geometry_.index_of(Vec3(o - Vec3::Constant(R)));
    const VoxelIndex hi = geometry_.index_of(Vec3(o + Vec3::Constant(R)));
    frustum.min = {std::max(frustum.min.x, lo.x), std::max(frustum.min.y, lo.y), std::max(frustum.min.z, lo.z)};
    frustum.max = {std::min(frustum.max.x, hi.x), std::min(frustum.max.y, hi.y), std::min(frustum.max.z, hi.z)};
    frustum = frustum.expanded(2, 2, 2);
    prepare_scratch(frustum);

    pixel_x_.resize(size_t(K.width));
    pixel_y_.resize(size_t(K.height));
    for (int u = 0; u < K.width; ++u) pixel_x_[size_t(u)] = (double(u) + 0.5 - K.cx) / K.fx;
    for (int v = 0; v < K.height; ++v) pixel_y_[size_t(v)] = (double(v) + 0.5 - K.cy) / K.fy;
    tiles_x_ = (K.width + 7) / 8;
    tile_max_depth_.assign(size_t(tiles_x_) * size_t((K.height + 7) / 8), -1.0f);
    const double inv_res = 1.0 / geometry_.resolution_m();
    const double min2 = config_.min_range_m * config_.min_range_m, max2 = R * R;
    const auto Rw = T_world_camera.linear();
    const Vec3 c0 = Rw.col(0), c1 = Rw.col(1), c2 = Rw.col(2);
    VoxelIndex prev{INT32_MIN, INT32_MIN, INT32_MIN};
    bool any_valid = false;
    for (int v = 0; v < depth.height; ++v) {
      const float* row = depth.data + size_t(v) * size_t(depth.width);
      const double y = pixel_y_[size_t(v)];
      const Vec3 base = c1 * y + c2 * 1.0;
      const double yy1 = y * y + 1.0;
      float* tiles = tile_max_depth_.data() + size_t(v / 8) * size_t(tiles_x_);
      for (int u = 0; u < depth.width; ++u) {
        const float zf = row[u];
        if (!(zf > 0.0f) || !(zf < std::numeric_limits<float>::infinity())) continue;
        any_valid = true;
        tiles[u >> 3] = std::max(tiles[u >> 3], zf);
        const double x = pixel_x_[size_t(u)];
        const double z = double(zf);
        const double range2 = z * z * (x * x + yy1);
        if (range2 < min2) continue;
        ++stats_.valid_points;
        if (range2 > max2) {
          ++stats_.clipped_points;
          continue;
        }
        const Vec3 dir = c0 * x + base;
        ++stats_.hit_points;
        last_points_.push_back((o + dir * z).cast<float>());
        const Vec3 end = o + dir * (z + 1e-4);
        const VoxelIndex hv{floor_i(end.x() * inv_res), floor_i(end.y() * inv_res), floor_i(end.z() * inv_res)};
        if (hv == prev) continue;
        prev = hv;
        TRAVEXPLORER_ASSERT(frustum.contains(hv), "hit outside the frustum box");
        Scratch& sb = scratch_[slot(Grid::block_of(hv))];
        const int off = Grid::offset_of(hv);
        const uint64_t bit = uint64_t(1) << (off & 63);
        if (!(sb.hit[off >> 6] & bit)) ++stats_.unique_hit_voxels;
        sb.hit[off >> 6] |= bit;
      }
    }
    if (!any_valid) return update_;
    carve_frustum(DepthFreeSpaceRule(K, T_world_camera, config_.min_range_m, R), K, depth, frustum);
    apply_scratch();
    return update_;
  }

 private:
  struct Scratch {
    uint64_t hit[8];
    uint64_t miss[8];
    VoxelIndex block;
  };
  static constexpr uint32_t kNoSlot = 0xFFFFFFFFu;

  static int32_t floor_i(double x) {
    const int32_t i = int32_t(x);
    return i - int32_t(double(i) > x);
  }

  void prepare_scratch(const IndexBox& box) {
    dir_min_ = Grid::block_of(box.min);
    const VoxelIndex dir_max = Grid::block_of(box.max);
    dir_nx_ = dir_max.x - dir_min_.x + 1;
    dir_ny_ = dir_max.y - dir_min_.y + 1;
    dir_.assign(size_t(dir_nx_) * size_t(dir_ny_) * size_t(dir_max.z - dir_min_.z + 1), kNoSlot);
    used_ = 0;
  }

  uint32_t slot(const VoxelIndex& block) {
    const size_t lin =
        (size_t(block.z - dir_min_.z) * size_t(dir_ny_) + size_t(block.y - dir_min_.y)) * size_t(dir_nx_) +
        size_t(block.x - dir_min_.x);
    uint32_t& s = dir_[lin];
    if (s == kNoSlot) {
      if (used_ == scratch_.size()) scratch_.emplace_back();
      Scratch& b = scratch_[used_];
      std::memset(b.hit, 0, sizeof(b.hit) + sizeof(b.miss));
      b.block = block;
      s = uint32_t(used_++);
    }
    return s;
  }

  bool behind_all_surfaces(const Eigen::Matrix3d& Rt, const Vec3& o, const CameraIntrinsics& K,
                           const VoxelIndex& block) const {
    const double r = geometry_.resolution_m();
    double zmin = std::numeric_limits<double>::infinity();
    double umin = zmin, vmin = zmin, umax = -zmin, vmax = -zmin;
    for (int k = 0; k < 8; ++k) {
      const Vec3 corner((double(block.x * 8) + ((k & 1) ? 7.5 : 0.5)) * r,
                        (double(block.y * 8) + ((k & 2) ? 7.5 : 0.5)) * r,
                        (double(block.z * 8) + ((k & 4) ? 7.5 : 0.5)) * r);
      const Vec3 pc = Rt * (corner - o);
      if (pc.z() <= 1e-6) return false;
      const double u = K.fx * pc.x() / pc.z() + K.cx, v = K.fy * pc.y() / pc.z() + K.cy;
      zmin = std::min(zmin, pc.z());
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    if (umax < 0.0 || vmax < 0.0 || umin >= double(K.width) || vmin >= double(K.height)) return true;
    const int u0 = int(std::max(umin, 0.0)) >> 3, u1 = int(std::min(umax, double(K.width - 1))) >> 3;
    const int v0 = int(std::max(vmin, 0.0)) >> 3, v1 = int(std::min(vmax, double(K.height - 1))) >> 3;
    float dmax = -1.0f;
    for (int tv = v0; tv <= v1; ++tv)
      for (int tu = u0; tu <= u1; ++tu)
        dmax = std::max(dmax, tile_max_depth_[size_t(tv) * size_t(tiles_x_) + size_t(tu)]);
    return dmax <= 0.0f || zmin >= double(dmax);
  }

  void carve_frustum(const DepthFreeSpaceRule& rule, const CameraIntrinsics& K, DepthImageView depth,
                     const IndexBox& frustum) {
    const double r = geometry_.resolution_m();
    const double block_radius = 3.5 * r * std::sqrt(3.0) + 1e-9;
    const Eigen::Matrix3d& Rt = rule.R_camera_world();
    const Vec3& o = rule.origin();
    const double max_reach = config_.max_range_m + block_radius;
    Vec3 normals[4] = {Vec3(1.0, 0.0, K.cx / K.fx), Vec3(-1.0, 0.0, (K.width - K.cx) / K.fx),
                       Vec3(0.0, 1.0, K.cy / K.fy), Vec3(0.0, -1.0, (K.height - K.cy) / K.fy)};
    for (Vec3& n : normals) n.normalize();
    const VoxelIndex b0 = Grid::block_of(frustum.min), b1 = Grid::block_of(frustum.max);
    for (int32_t bz = b0.z; bz <= b1.z; ++bz)
      for (int32_t by = b0.y; by <= b1.y; ++by)
        for (int32_t bx = b0.x; bx <= b1.x; ++bx) {
          const Vec3 centre((double(bx * 8) + 4.0) * r, (double(by * 8) + 4.0) * r, (double(bz * 8) + 4.0) * r);
          const Vec3 rel = centre - o;
          if (rel.norm() > max_reach) continue;
          const Vec3 pc = Rt * rel;
          if (pc.z() < -block_radius) continue;
          if (normals[0].dot(pc) < -block_radius || normals[1].dot(pc) < -block_radius ||
              normals[2].dot(pc) < -block_radius || normals[3].dot(pc) < -block_radius)
            continue;
          if (behind_all_surfaces(Rt, o, K, {bx, by, bz})) continue;
          ++stats_.blocks_tested;
          uint64_t bits[8] = {0, 0, 0, 0, 0, 0, 0, 0};
          double dxs[8];
          for (int x = 0; x < 8; ++x) dxs[x] = (double(bx * 8 + x) + 0.5) * r - o.x();
          for (int z = 0; z < 8; ++z) {
            const double dz = (double(bz * 8 + z) + 0.5) * r - o.z();
            for (int y = 0; y < 8; ++y) {
              const double dy = (double(by * 8 + y) + 0.5) * r - o.y();
              const double yz2 = dy * dy + dz * dz;
              const double a0 = Rt(0, 1) * dy + Rt(0, 2) * dz, a1 = Rt(1, 1) * dy + Rt(1, 2) * dz,
                           a2 = Rt(2, 1) * dy + Rt(2, 2) * dz;
              for (int x = 0; x < 8; ++x) {
                int pu = 0, pv = 0;
                double zc = 0.0;
                if (rule.project_offset(dxs[x], yz2, a0, a1, a2, pu, pv, zc) &&
                    DepthFreeSpaceRule::free_before(depth(pu, pv), zc))
                  bits[z] |= uint64_t(1) << (y * 8 + x);
              }
            }
          }
          stats_.voxels_tested += 512;
          uint64_t any = 0;
          for (uint64_t w : bits) any |= w;
          if (any == 0) continue;
          uint64_t* miss = scratch_[slot({bx, by, bz})].miss;
          for (int w = 0; w < 8; ++w) miss[w] |= bits[w];
        }
  }

  void assign(Cell& c, Cell value, const VoxelIndex& v) {
    const bool was_unknown = c == VoxelMap::kUnknown;
    if (!was_unknown && c == value) return;
    const bool was_occ = !was_unknown && c >= l_occ_;
    c = value;
    update_.updated.extend(v);
    const bool occ = value >= l_occ_;
    if (occ && !was_occ)
      update_.became_occupied.push_back(v);
    else if (!occ && was_occ)
      update_.became_unoccupied.push_back(v);
    else if (!occ && was_unknown)
      update_.became_free.push_back(v);
  }
  void apply(Cell& c, int delta, const VoxelIndex& v) {
    const int base = c == VoxelMap::kUnknown ? 0 : int(c);
    assign(c, Cell(std::clamp(base + delta, int(l_min_), int(l_max_))), v);
  }

  void apply_scratch() {
    for (size_t s = 0; s < used_; ++s) {
      const Scratch& sb = scratch_[s];
      uint64_t any = 0;
      for (int w = 0; w < 8; ++w) any |= sb.hit[w] | sb.miss[w];
      if (any == 0) continue;
      auto& block = cells_.allocate_block(sb.block);
      for (int w = 0; w < 8; ++w) {
        for (uint64_t bits = sb.hit[w]; bits != 0; bits &= bits - 1) {
          const int off = w * 64 + std::countr_zero(bits);
          apply(block.data[off], l_hit_, Grid::voxel_of(sb.block, off));
        }
        for (uint64_t bits = sb.miss[w] & ~sb.hit[w]; bits != 0; bits &= bits - 1) {
          const int off = w * 64 + std::countr_zero(bits);
          apply(block.data[off], l_miss_, Grid::voxel_of(sb.block, off));
        }
      }
    }
  }

  VoxelMapConfig config_;
  GridGeometry geometry_;
  Cell l_hit_, l_miss_, l_min_, l_max_, l_occ_;
  Grid cells_{VoxelMap::kUnknown};
  OccupancyUpdate update_;
  IntegrationStats stats_;
  std::vector<Vec3f> last_points_;
  std::vector<double> pixel_x_, pixel_y_;
  std::vector<float> tile_max_depth_;
  int tiles_x_ = 0;
  std::vector<uint32_t> dir_;
  std::vector<Scratch> scratch_;
  size_t used_ = 0;
  VoxelIndex dir_min_;
  int32_t dir_nx_ = 0, dir_ny_ = 0;
};

}  // namespace travexplorer::testing
