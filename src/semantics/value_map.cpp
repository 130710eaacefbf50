#include "travexplorer/semantics/value_map.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "travexplorer/map/traversability_layer.hpp"

namespace travexplorer {

Validation ValueMapConfig::validate() const {
  auto bad = [](const char* f, double v, const char* m) {
    return ConfigIssue{std::string("ValueMap.") + f, std::string(m) + " (got " + std::to_string(v) + ")"};
  };
  if (!(max_range_m > 0) || !std::isfinite(max_range_m))
    return bad("max_range_m", max_range_m, "must be finite and > 0");
  if (!(depth_tolerance_m >= 0) || !std::isfinite(depth_tolerance_m))
    return bad("depth_tolerance_m", depth_tolerance_m, "must be finite and >= 0");
  if (!(neighbourhood_radius_m >= 0) || !std::isfinite(neighbourhood_radius_m))
    return bad("neighbourhood_radius_m", neighbourhood_radius_m, "must be finite and >= 0");
  return std::nullopt;
}

ValueMap::ValueMap(const Config& config, const GridGeometry& geometry) : config_(config), geometry_(geometry) {
  ensure_valid(config_);
}

ValueCell ValueMap::fuse(ValueCell prev, double omega, double score) {
  // Eq. 7.
  const double r0 = prev.r, s0 = prev.s;
  const double den = r0 + omega;
  if (!(den > 0.0)) return prev;
  ValueCell out;
  out.s = float((r0 * s0 + omega * score) / den);
  out.r = float((r0 * r0 + omega * omega) / den);
  return out;
}

const ValueMapFrameStats& ValueMap::update(double score, DepthImageView depth, const CameraIntrinsics& K,
                                           const Pose& T_world_camera, const TraversabilityLayer& trav) {
  stats_ = {};
  if (!(score >= 0.0 && score <= 1.0))
    throw InputError("ValueMap::update: score must be in [0, 1] (got " + std::to_string(score) + ")");
  ensure_valid(K);
  ensure_valid_pose(T_world_camera, "ValueMap::update");
  if (depth.width != K.width || depth.height != K.height || depth.data == nullptr)
    throw InputError("ValueMap::update: depth image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + ", intrinsics say " + std::to_string(K.width) + "x" +
                     std::to_string(K.height));
  TRAVEXPLORER_ASSERT(std::abs(trav.geometry().resolution_m() - geometry_.resolution_m()) < 1e-12,
                      "ValueMap and TraversabilityLayer must share the grid resolution");
  const Eigen::Matrix3d Rt = T_world_camera.linear().transpose();
  const Vec3 o = T_world_camera.translation();
  const Vec3 fwd = T_world_camera.linear().col(2);
  const double heading = std::atan2(fwd.y(), fwd.x());
  const double fov = K.hfov_rad();
  const double res = geometry_.resolution_m();
  const double range = config_.max_range_m;
  const double range2 = range * range;
  using Flags = BlockGrid<uint8_t>;
  const Flags& flags = trav.flags();
  const VoxelIndex lo = geometry_.index_of(Vec3(o - Vec3::Constant(range)));
  const VoxelIndex hi = geometry_.index_of(Vec3(o + Vec3::Constant(range)));
  const VoxelIndex blo = Flags::block_of(lo), bhi = Flags::block_of(hi);
  for (int32_t bz = blo.z; bz <= bhi.z; ++bz)
    for (int32_t by = blo.y; by <= bhi.y; ++by)
      for (int32_t bx = blo.x; bx <= bhi.x; ++bx) {
        const Flags::Block* b = flags.find_block({bx, by, bz});
        if (b == nullptr) continue;
        ValueCell* out_block = nullptr;
        for (int off = 0; off < Flags::kVoxelsPerBlock; ++off) {
          if (!(b->data[size_t(off)] & TraversabilityLayer::kTraversable)) continue;
          const VoxelIndex v = Flags::voxel_of(b->index, off);
          // The walkable surface is the support voxel's top face.
          const Vec3 c = geometry_.center_of(v) + Vec3(0, 0, 0.5 * res);
          const Vec3 d = c - o;
          const double d2 = d.squaredNorm();
          if (d2 > range2) continue;
          ++stats_.voxels_tested;
          const Vec3 pc = Rt * d;
          if (!(pc.z() > 1e-6)) continue;
          const double uf = K.fx * pc.x() / pc.z() + K.cx, vf = K.fy * pc.y() / pc.z() + K.cy;
          if (!(uf >= 0 && uf < K.width && vf >= 0 && vf < K.height)) continue;
          const float meas = depth(int(uf), int(vf));
          if (!(meas > 0.0f) || !std::isfinite(meas)) continue;
          if (pc.z() > double(meas) + config_.depth_tolerance_m) continue;
          double theta = std::atan2(d.y(), d.x()) - heading;
          theta = std::remainder(theta, 2.0 * std::numbers::pi);
          // A pitched camera sees image corners beyond +-FOV/2 horizontally; there omega = 0 (no-op).
          if (std::abs(theta) >= 0.5 * fov) continue;
          const double cw = std::cos(std::numbers::pi * theta / fov);
          const double omega = cw * cw;
          if (out_block == nullptr) out_block = &cells_.allocate_block(b->index).data[0];
          ValueCell& cell = out_block[off];
          cell = fuse(cell, omega, score);
          ++stats_.voxels_updated;
        }
      }
  return stats_;
}

double ValueMap::utility(const VoxelIndex& candidate, const TraversabilityLayer& trav) const {
  const int32_t r = int32_t(std::floor(config_.neighbourhood_radius_m / geometry_.resolution_m() + 1e-9));
  const int64_t r2 = int64_t(r) * r;
  double best = 0.0;
  for (int32_t dz = -r; dz <= r; ++dz)
    for (int32_t dy = -r; dy <= r; ++dy)
      for (int32_t dx = -r; dx <= r; ++dx) {
        if (int64_t(dx) * dx + int64_t(dy) * dy + int64_t(dz) * dz > r2) continue;
        const VoxelIndex v = candidate + VoxelIndex{dx, dy, dz};
        const ValueCell* c = cells_.find(v);
        if (c == nullptr || !(c->r > 0.0f) || !trav.is_traversable(v)) continue;
        best = std::max(best, double(c->s));
      }
  return best;
}

}  // namespace travexplorer
