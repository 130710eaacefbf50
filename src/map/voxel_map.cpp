#include "travexplorer/map/voxel_map.hpp"

#include <algorithm>
#include <cmath>

namespace travexplorer {

namespace {
float logit(double p) { return float(std::log(p / (1.0 - p))); }
VoxelMap::Cell quantise(float l) {
  return VoxelMap::Cell(std::lround(std::clamp(l * VoxelMap::kScale, -32000.0f, 32000.0f)));
}
}  // namespace

Validation VoxelMapConfig::validate() const {
  auto bad = [](const char* f, const std::string& m) { return ConfigIssue{std::string("VoxelMap.") + f, m}; };
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    return bad("resolution_m", "must be > 0 (got " + std::to_string(resolution_m) + ")");
  if (!(p_hit > 0.5 && p_hit < 1.0)) return bad("p_hit", "must be in (0.5, 1) (got " + std::to_string(p_hit) + ")");
  if (!(p_miss > 0.0 && p_miss < 0.5)) return bad("p_miss", "must be in (0, 0.5) (got " + std::to_string(p_miss) + ")");
  if (!(p_min > 0.0 && p_min < 0.5)) return bad("p_min", "must be in (0, 0.5) (got " + std::to_string(p_min) + ")");
  if (!(p_max > 0.5 && p_max < 1.0)) return bad("p_max", "must be in (0.5, 1) (got " + std::to_string(p_max) + ")");
  if (!(p_occupied > 0.5 && p_occupied <= p_max))
    return bad("p_occupied", "must be in (0.5, p_max] (got " + std::to_string(p_occupied) + ")");
  if (!(max_range_m > 0.0) || !std::isfinite(max_range_m))
    return bad("max_range_m", "must be finite and > 0 (got " + std::to_string(max_range_m) + ")");
  if (!(min_range_m >= 0.0 && min_range_m < max_range_m))
    return bad("min_range_m", "must be in [0, max_range_m) (got " + std::to_string(min_range_m) + ")");
  return std::nullopt;
}

VoxelMap::VoxelMap(const Config& config) : config_(config) {
  ensure_valid(config_);
  geometry_ = GridGeometry(config_.resolution_m);
  l_hit_ = quantise(logit(config_.p_hit));
  l_miss_ = quantise(logit(config_.p_miss));
  l_min_ = quantise(logit(config_.p_min));
  l_max_ = quantise(logit(config_.p_max));
  l_occ_ = quantise(logit(config_.p_occupied));
}

VoxelMap VoxelMap::clone() const {
  VoxelMap out(config_);
  out.cells_ = cells_.clone();
  return out;
}

VoxelState VoxelMap::state(const VoxelIndex& v) const {
  const Cell c = cells_.get(v);
  if (c == kUnknown) return VoxelState::Unknown;
  return c >= l_occ_ ? VoxelState::Occupied : VoxelState::Free;
}

float VoxelMap::log_odds(const VoxelIndex& v) const {
  const Cell c = cells_.get(v);
  return c == kUnknown ? 0.0f : float(c) / kScale;
}

size_t VoxelMap::num_occupied() const {
  size_t n = 0;
  for_each_occupied([&](const VoxelIndex&) { ++n; });
  return n;
}

size_t VoxelMap::memory_bytes() const { return cells_.memory_bytes(); }

namespace {
// Applies a clamped log-odds delta and records state flips.
template <typename Cell>
void apply(Cell& c, int delta, Cell l_min, Cell l_max, Cell l_occ, const VoxelIndex& v,
           OccupancyUpdate& up) {
  const bool was_unknown = c == VoxelMap::kUnknown;
  const bool was_occ = !was_unknown && c >= l_occ;
  const int base = was_unknown ? 0 : int(c);
  const Cell next = Cell(std::clamp(base + delta, int(l_min), int(l_max)));
  if (!was_unknown && next == c) return;
  c = next;
  up.updated.extend(v);
  const bool occ = next >= l_occ;
  if (occ && !was_occ) up.became_occupied.push_back(v);
  else if (!occ && was_occ) up.became_unoccupied.push_back(v);
  else if (!occ && was_unknown) up.became_free.push_back(v);
}
}  // namespace

const OccupancyUpdate& VoxelMap::mark_occupied(std::span<const VoxelIndex> voxels) {
  update_.clear();
  for (const VoxelIndex& v : voxels) apply(cells_.at(v), int(l_max_) * 4, l_min_, l_max_, l_occ_, v, update_);
  return update_;
}

const OccupancyUpdate& VoxelMap::mark_free(std::span<const VoxelIndex> voxels) {
  update_.clear();
  for (const VoxelIndex& v : voxels) apply(cells_.at(v), int(l_min_) * 4, l_min_, l_max_, l_occ_, v, update_);
  return update_;
}

const OccupancyUpdate& VoxelMap::integrate_points(std::span<const Vec3f> points_world,
                                                  const Vec3& origin_world) {
  // Simple reference integration: one 3-D DDA per point; hits win over misses
  // within one call (each voxel gets at most one update per call).
  update_.clear();
  last_points_.clear();
  scratch_hits_.clear();
  scratch_misses_.clear();
  const double r = geometry_.resolution_m();
  for (const Vec3f& pf : points_world) {
    if (!pf.allFinite()) continue;
    Vec3 p = pf.cast<double>();
    Vec3 d = p - origin_world;
    const double len = d.norm();
    if (len < 1e-9) continue;
    d /= len;
    bool hit = true;
    double end = len;
    if (len > config_.max_range_m) {
      hit = false;
      end = config_.max_range_m;
    } else if (len < config_.min_range_m) {
      continue;
    }
    if (hit) {
      last_points_.push_back(pf);
      scratch_hits_.push_back(geometry_.index_of(Vec3(origin_world + d * (len + 1e-4))));
    }
    const int steps = int(std::ceil(end / (0.5 * r)));
    for (int s = 0; s < steps; ++s)
      scratch_misses_.push_back(geometry_.index_of(Vec3(origin_world + d * ((s + 0.5) * end / steps))));
  }
  auto dedup = [](std::vector<VoxelIndex>& v) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  };
  dedup(scratch_hits_);
  dedup(scratch_misses_);
  for (const VoxelIndex& v : scratch_hits_) apply(cells_.at(v), l_hit_, l_min_, l_max_, l_occ_, v, update_);
  for (const VoxelIndex& v : scratch_misses_) {
    if (std::binary_search(scratch_hits_.begin(), scratch_hits_.end(), v)) continue;
    apply(cells_.at(v), l_miss_, l_min_, l_max_, l_occ_, v, update_);
  }
  return update_;
}

const OccupancyUpdate& VoxelMap::integrate_depth(DepthImageView depth, const CameraIntrinsics& K,
                                                 const Pose& T_world_camera) {
  ensure_valid_pose(T_world_camera, "VoxelMap::integrate_depth");
  if (K.validate()) throw InputError("VoxelMap::integrate_depth: " + K.validate()->what());
  if (depth.width != K.width || depth.height != K.height || depth.data == nullptr)
    throw InputError("VoxelMap::integrate_depth: depth image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + ", intrinsics expect " + std::to_string(K.width) +
                     "x" + std::to_string(K.height));
  std::vector<Vec3f> pts;
  pts.reserve(depth.size());
  for (int v = 0; v < depth.height; ++v)
    for (int u = 0; u < depth.width; ++u) {
      const float z = depth(u, v);
      if (!std::isfinite(z) || z <= 0.0f) continue;
      pts.push_back((T_world_camera * (K.ray(u, v) * z)).cast<float>());
    }
  return integrate_points(pts, T_world_camera.translation());
}

}  // namespace travexplorer
