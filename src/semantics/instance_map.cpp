#include "travexplorer/semantics/instance_map.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

std::string normalize_label(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char ch : text) {
    if (ch == ' ' || ch == '-') ch = '_';
    out.push_back(char(std::tolower(static_cast<unsigned char>(ch))));
  }
  return out;
}

namespace {
ConfigIssue issue(const char* field, const std::string& msg) { return {std::string("InstanceMap.") + field, msg}; }
std::string got(double v) { return " (got " + std::to_string(v) + ")"; }
}  // namespace

Validation InstanceMapConfig::validate() const {
  if (!(delta_asso_m > 0) || !std::isfinite(delta_asso_m))
    return issue("delta_asso_m", "must be finite and > 0" + got(delta_asso_m));
  if (!(downsample_voxel_m > 0) || !std::isfinite(downsample_voxel_m))
    return issue("downsample_voxel_m", "must be finite and > 0" + got(downsample_voxel_m));
  if (!(min_detection_confidence >= 0 && min_detection_confidence <= 1))
    return issue("min_detection_confidence", "must be in [0, 1]" + got(min_detection_confidence));
  if (min_detection_points < 1) return issue("min_detection_points", "must be >= 1" + got(min_detection_points));
  if (!(reliable_confidence >= 0 && reliable_confidence <= 1))
    return issue("reliable_confidence", "must be in [0, 1]" + got(reliable_confidence));
  if (min_observations < 1) return issue("min_observations", "must be >= 1" + got(min_observations));
  if (!(max_depth_m > 0) || !std::isfinite(max_depth_m))
    return issue("max_depth_m", "must be finite and > 0" + got(max_depth_m));
  if (pixel_stride < 1) return issue("pixel_stride", "must be >= 1" + got(pixel_stride));
  if (min_visible_points < 1) return issue("min_visible_points", "must be >= 1" + got(min_visible_points));
  if (!(visibility_margin_m >= 0) || !std::isfinite(visibility_margin_m))
    return issue("visibility_margin_m", "must be finite and >= 0" + got(visibility_margin_m));
  if (!(goal_search_radius_m >= 0) || !std::isfinite(goal_search_radius_m))
    return issue("goal_search_radius_m", "must be finite and >= 0" + got(goal_search_radius_m));
  if (!(goal_max_drop_m >= 0) || !std::isfinite(goal_max_drop_m))
    return issue("goal_max_drop_m", "must be finite and >= 0" + got(goal_max_drop_m));
  if (!(goal_max_rise_m >= 0) || !std::isfinite(goal_max_rise_m))
    return issue("goal_max_rise_m", "must be finite and >= 0" + got(goal_max_rise_m));
  if (!(stairs_goal_max_rise_m >= 0) || !std::isfinite(stairs_goal_max_rise_m))
    return issue("stairs_goal_max_rise_m", "must be finite and >= 0" + got(stairs_goal_max_rise_m));
  if (!(goal_eye_height_m >= 0) || goal_eye_height_m > 3.0)
    return issue("goal_eye_height_m", "must be in [0, 3] m" + got(goal_eye_height_m));
  if (stairs_label.empty()) return issue("stairs_label", "must not be empty");
  return std::nullopt;
}

InstanceMap::InstanceMap(const Config& config, std::vector<std::string> object_queries,
                         std::vector<std::string> landmark_queries)
    : config_(config) {
  ensure_valid(config_);
  if (object_queries.empty() && landmark_queries.empty())
    throw ConfigError({"InstanceMap.queries", "the query set Q = Q_obj u Q_land must not be empty"});
  num_object_queries_ = int(object_queries.size());
  queries_ = std::move(object_queries);  // Q_obj first, then Q_land
  queries_.insert(queries_.end(), std::make_move_iterator(landmark_queries.begin()),
                  std::make_move_iterator(landmark_queries.end()));
  for (std::string& q : queries_) q = normalize_label(q);
  for (size_t i = 0; i < queries_.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (queries_[i] == queries_[j])
        throw ConfigError({"InstanceMap.queries", "duplicate query '" + queries_[i] + "'"});
  stairs_query_ = query_index(config_.stairs_label);
}

int InstanceMap::query_index(std::string_view label) const {
  const std::string n = normalize_label(label);
  for (size_t i = 0; i < queries_.size(); ++i)
    if (queries_[i] == n) return int(i);
  return -1;
}

const SemanticCluster* InstanceMap::find(int cluster_id) const {
  for (const auto& c : clusters_)
    if (c.id == cluster_id) return &c;
  return nullptr;
}

const InstanceMapFrameStats& InstanceMap::integrate(const SegmentationResult& segmentation, DepthImageView depth,
                                                    const CameraIntrinsics& K, const Pose& T_world_camera,
                                                    const VoxelMap& map) {
  ensure_valid(K);
  ensure_valid_pose(T_world_camera, "InstanceMap::integrate");
  if (depth.width != K.width || depth.height != K.height)
    throw InputError("InstanceMap::integrate: depth image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + ", intrinsics say " + std::to_string(K.width) + "x" +
                     std::to_string(K.height));
  backprojected_.clear();
  det_offsets_.clear();
  detections_.clear();
  int rejected = 0;
  std::string error;
  thread_local std::vector<int> asked;  // small; reused per thread
  asked.clear();
  struct Pending {
    int query;
    double confidence;
  };
  thread_local std::vector<Pending> pending;
  pending.clear();
  if (segmentation.ok) {
    for (const QueryMasks& qm : segmentation.per_query) {
      const int q = query_index(qm.query);
      if (q < 0) continue;
      if (std::find(asked.begin(), asked.end(), q) == asked.end()) asked.push_back(q);
      for (const SegmentMask& m : qm.masks) {
        if (m.mask.width != depth.width || m.mask.height != depth.height ||
            m.mask.data.size() != size_t(m.mask.width) * m.mask.height) {
          ++rejected;
          error = "mask for '" + qm.query + "' is " + std::to_string(m.mask.width) + "x" +
                  std::to_string(m.mask.height) + ", depth image is " + std::to_string(depth.width) + "x" +
                  std::to_string(depth.height);
          continue;
        }
        det_offsets_.push_back(backprojected_.size());
        const int s = config_.pixel_stride;
        for (int v = 0; v < depth.height; v += s)
          for (int u = 0; u < depth.width; u += s) {
            if (!m.mask(u, v)) continue;
            const float d = depth(u, v);
            if (!(d > 0.0f) || !std::isfinite(d) || double(d) > config_.max_depth_m) continue;
            backprojected_.push_back(depth_point_world(T_world_camera, K.ray(u, v), d));
          }
        pending.push_back({q, m.confidence});
      }
    }
  }
  det_offsets_.push_back(backprojected_.size());
  for (size_t i = 0; i < pending.size(); ++i)
    detections_.push_back(
        {pending[i].query, pending[i].confidence,
         std::span<const Vec3f>(backprojected_.data() + det_offsets_[i], det_offsets_[i + 1] - det_offsets_[i])});
  if (asked.empty()) {
    // No query of Q answered: nothing to integrate, no negative evidence.
    stats_ = {};
    stats_.masks_rejected = rejected;
    stats_.last_error = error;
    return stats_;
  }
  integrate_detections(detections_, asked, K, T_world_camera, map);
  stats_.masks_rejected = rejected;
  stats_.last_error = error;
  return stats_;
}

void InstanceMap::downsample(std::span<const Vec3f> points) {
  det_keys_.clear();
  const GridGeometry g(config_.downsample_voxel_m);
  for (const Vec3f& p : points)
    if (p.allFinite()) det_keys_.push_back(pack_index(g.index_of(p)));
  std::sort(det_keys_.begin(), det_keys_.end());
  det_keys_.erase(std::unique(det_keys_.begin(), det_keys_.end()), det_keys_.end());
}

namespace {
VoxelIndex unpack_index(uint64_t key) {
  auto sext = [](uint64_t v) { return int32_t(v & (uint64_t(1) << 20) ? v | ~((uint64_t(1) << 21) - 1) : v); };
  constexpr uint64_t kMask = (uint64_t(1) << 21) - 1;
  return {sext((key >> 42) & kMask), sext((key >> 21) & kMask), sext(key & kMask)};
}
}  // namespace

void InstanceMap::fuse(SemanticCluster& c, double confidence) {
  // Eq. 4: P_y = D(P_y u P_q), n_y += n_q;  Eq. 5: gamma weighted by counts.
  const GridGeometry g(config_.downsample_voxel_m);
  merged_keys_.clear();
  std::set_union(c.voxel_keys.begin(), c.voxel_keys.end(), det_keys_.begin(), det_keys_.end(),
                 std::back_inserter(merged_keys_));
  c.voxel_keys.swap(merged_keys_);
  c.points_world.resize(c.voxel_keys.size());
  Vec3 sum = Vec3::Zero();
  for (size_t i = 0; i < c.voxel_keys.size(); ++i) {
    const Vec3 p = g.center_of(unpack_index(c.voxel_keys[i]));
    c.points_world[i] = p.cast<float>();
    sum += p;
  }
  c.centroid_world = sum / double(std::max<size_t>(1, c.voxel_keys.size()));
  const double n_q = double(det_keys_.size());
  const double n_new = c.n + n_q;
  c.gamma = (c.n * c.gamma + n_q * confidence) / n_new;
  c.n = n_new;
  ++c.num_detections;
}

const InstanceMapFrameStats& InstanceMap::integrate_detections(std::span<const Detection3D> detections,
                                                               std::span<const int> asked, const CameraIntrinsics& K,
                                                               const Pose& T_world_camera, const VoxelMap& map) {
  stats_ = {};
  matched_.assign(clusters_.size(), 0);
  const GridGeometry g(config_.downsample_voxel_m);
  for (const Detection3D& d : detections) {
    TRAVEXPLORER_ASSERT(d.query >= 0 && d.query < int(queries_.size()), "detection query index out of range");
    if (!(d.confidence >= config_.min_detection_confidence) || !(d.confidence <= 1.0)) {
      ++stats_.detections_skipped;
      continue;
    }
    downsample(d.points_world);
    if (int(det_keys_.size()) < config_.min_detection_points) {
      ++stats_.detections_skipped;
      continue;
    }
    Vec3 centroid = Vec3::Zero();
    for (uint64_t k : det_keys_) centroid += g.center_of(unpack_index(k));
    centroid /= double(det_keys_.size());
    int best = -1;
    double best_d = config_.delta_asso_m;
    for (size_t i = 0; i < clusters_.size(); ++i) {
      if (clusters_[i].query != d.query) continue;
      const double dist = (clusters_[i].centroid_world - centroid).norm();
      if (dist < best_d) {
        best_d = dist;
        best = int(i);
      }
    }
    ++stats_.detections_used;
    if (best >= 0) {
      fuse(clusters_[size_t(best)], d.confidence);
      matched_[size_t(best)] = 1;
      ++stats_.associated;
    } else {
      SemanticCluster c;
      c.id = next_id_++;
      c.query = d.query;
      fuse(c, d.confidence);
      clusters_.push_back(std::move(c));
      matched_.push_back(1);
      ++stats_.created;
    }
  }
  // Eq. 6: visible but unmatched clusters of the asked queries get n~ zero-confidence evidence.
  for (size_t i = 0; i < clusters_.size(); ++i) {
    if (matched_[i]) continue;
    SemanticCluster& c = clusters_[i];
    if (!asked.empty() && std::find(asked.begin(), asked.end(), c.query) == asked.end()) continue;
    const int n_vis = visible_support(c, K, T_world_camera, map);
    if (n_vis < config_.min_visible_points) continue;
    const double n_new = c.n + double(n_vis);
    c.gamma = c.n * c.gamma / n_new;
    c.n = n_new;
    ++c.num_negative;
    ++stats_.negative_updates;
  }
  return stats_;
}

int InstanceMap::visible_support(const SemanticCluster& cluster, const CameraIntrinsics& K, const Pose& T_world_camera,
                                 const VoxelMap& map) const {
  const Eigen::Matrix3d Rt = T_world_camera.linear().transpose();
  const Vec3 o = T_world_camera.translation();
  const GridGeometry& mg = map.geometry();
  const double res = mg.resolution_m();
  int visible = 0;
  for (const Vec3f& pf : cluster.points_world) {
    const Vec3 p = pf.cast<double>();
    const Vec3 delta = p - o;
    const double range = delta.norm();
    if (!(range <= config_.max_depth_m) || range < 1e-6) continue;
    const Vec3 pc = Rt * delta;
    if (!(pc.z() > 1e-6)) continue;
    const double u = K.fx * pc.x() / pc.z() + K.cx, v = K.fy * pc.y() / pc.z() + K.cy;
    if (!(u >= 0 && u < K.width && v >= 0 && v < K.height)) continue;
    // 3-D DDA from the camera towards p; blocked by an occupied voxel entered
    // before the ray is within visibility_margin_m of p.
    const double t_end = range - config_.visibility_margin_m;
    const Vec3 dir = delta / range;
    VoxelIndex cur = mg.index_of(o);
    int step[3];
    double t_max[3], t_delta[3];
    for (int a = 0; a < 3; ++a) {
      const double da = dir[a];
      const int ca = a == 0 ? cur.x : a == 1 ? cur.y : cur.z;
      if (da > 1e-12) {
        step[a] = 1;
        t_max[a] = ((ca + 1) * res - o[a]) / da;
        t_delta[a] = res / da;
      } else if (da < -1e-12) {
        step[a] = -1;
        t_max[a] = (ca * res - o[a]) / da;
        t_delta[a] = -res / da;
      } else {
        step[a] = 0;
        t_max[a] = std::numeric_limits<double>::infinity();
        t_delta[a] = std::numeric_limits<double>::infinity();
      }
    }
    bool blocked = false;
    double t = 0.0;
    while (t < t_end) {
      if (map.is_occupied(cur)) {
        blocked = true;
        break;
      }
      const int a = t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
      t = t_max[a];
      t_max[a] += t_delta[a];
      if (a == 0)
        cur.x += step[0];
      else if (a == 1)
        cur.y += step[1];
      else
        cur.z += step[2];
    }
    if (!blocked) ++visible;
  }
  return visible;
}

bool InstanceMap::is_reliable(const SemanticCluster& c) const {
  return c.gamma >= config_.reliable_confidence && c.num_detections >= config_.min_observations;
}

std::optional<VoxelIndex> InstanceMap::goal_voxel(const SemanticCluster& c, const TraversabilityLayer& trav) const {
  return goal_voxel(c, trav, nullptr);
}

std::optional<VoxelIndex> InstanceMap::goal_voxel(const SemanticCluster& c, const TraversabilityLayer& trav,
                                                  const VoxelMap* occupancy) const {
  if (c.points_world.empty()) return std::nullopt;
  const GridGeometry& g = trav.geometry();
  const double res = g.resolution_m();
  // Footprint: the map-grid columns under the cluster's points.
  thread_local std::vector<uint64_t> cols;
  cols.clear();
  double z_min = std::numeric_limits<double>::infinity();
  IndexBox box;
  for (const Vec3f& p : c.points_world) {
    const VoxelIndex v = g.index_of(p);
    cols.push_back(pack_index({v.x, v.y, 0}));
    z_min = std::min(z_min, double(p.z()));
    box.extend(VoxelIndex{v.x, v.y, 0});
  }
  std::sort(cols.begin(), cols.end());
  cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
  thread_local std::vector<std::pair<int32_t, int32_t>> foot;
  foot.clear();
  for (uint64_t k : cols) {
    const VoxelIndex v = unpack_index(k);
    foot.emplace_back(v.x, v.y);
  }
  const int32_t r = g.voxels_for(config_.goal_search_radius_m);
  const double r2 = (config_.goal_search_radius_m / res) * (config_.goal_search_radius_m / res);
  // A support voxel k has its surface at (k + 1) res.
  const int32_t k_lo = int32_t(std::floor((z_min - config_.goal_max_drop_m) / res)) - 1;
  const double max_rise_m = c.query == stairs_query_ ? config_.stairs_goal_max_rise_m : config_.goal_max_rise_m;
  const int32_t k_hi = int32_t(std::floor((z_min + max_rise_m) / res));
  std::optional<VoxelIndex> best;
  double best_cost = std::numeric_limits<double>::infinity();
  thread_local std::vector<std::pair<double, VoxelIndex>> ranked;
  ranked.clear();
  for (int32_t y = box.min.y - r; y <= box.max.y + r; ++y)
    for (int32_t x = box.min.x - r; x <= box.max.x + r; ++x) {
      double col_d2 = -1.0;
      for (int32_t k = k_hi; k >= k_lo; --k) {
        const VoxelIndex v{x, y, k};
        if (!trav.is_traversable(v)) continue;
        if (col_d2 < 0) {
          col_d2 = std::numeric_limits<double>::infinity();
          for (const auto& [fx, fy] : foot) {
            const double dx = x - fx, dy = y - fy;
            col_d2 = std::min(col_d2, dx * dx + dy * dy);
          }
        }
        if (col_d2 > r2) break;
        const double dz = std::abs((k + 1) * res - z_min);
        const double cost = std::sqrt(col_d2) * res + 1e-3 * dz;
        if (occupancy != nullptr) ranked.emplace_back(cost, v);
        if (cost < best_cost) {
          best_cost = cost;
          best = v;
        }
      }
    }
  if (occupancy == nullptr || ranked.empty()) return best;
  // Line of sight: nearest first, to the nearest of up to 64 cluster points.
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    return a.second < b.second;
  });
  // The cluster's own voxels are occupied: they do not block its view.
  thread_local std::vector<uint64_t> own;
  own.clear();
  for (const Vec3f& p : c.points_world) own.push_back(pack_index(g.index_of(p)));
  std::sort(own.begin(), own.end());
  const size_t stride = std::max<size_t>(1, c.points_world.size() / 64);
  const size_t max_tests = 48;
  for (size_t i = 0; i < ranked.size() && i < max_tests; ++i) {
    const VoxelIndex& v = ranked[i].second;
    const Vec3 eye = g.center_of(v) + Vec3(0, 0, 0.5 * res + config_.goal_eye_height_m);
    Vec3 target = c.points_world.front().cast<double>();
    double best_d2 = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < c.points_world.size(); k += stride) {
      const Vec3 p = c.points_world[k].cast<double>();
      const double d2 = (p - eye).squaredNorm();
      if (d2 < best_d2) best_d2 = d2, target = p;
    }
    const Vec3 d = target - eye;
    const double len = d.norm();
    bool clear = true;
    for (double t = 0.5 * res; t < len && clear; t += 0.5 * res) {
      const VoxelIndex w = g.index_of(Vec3(eye + d * (t / len)));
      clear = !occupancy->is_occupied(w) || std::binary_search(own.begin(), own.end(), pack_index(w));
    }
    if (clear) return v;
  }
  return best;
}

std::vector<ObjectCandidate> InstanceMap::candidates(bool landmarks, const TraversabilityLayer& trav) const {
  std::vector<ObjectCandidate> out;
  for (const auto& c : clusters_) {
    const bool is_stairs = c.query == stairs_query_;
    if (landmarks ? !is_stairs : is_landmark(c.query)) continue;
    ObjectCandidate o;
    o.cluster_id = c.id;
    o.label = queries_[size_t(c.query)];
    o.centroid_world = c.centroid_world;
    o.gamma = c.gamma;
    o.n = c.n;
    o.belief = c.gamma * c.n;
    o.reliable = is_reliable(c);
    o.goal = goal_voxel(c, trav);
    out.push_back(std::move(o));
  }
  std::stable_sort(out.begin(), out.end(), [](const ObjectCandidate& a, const ObjectCandidate& b) {
    if (a.reliable != b.reliable) return a.reliable;
    return a.belief > b.belief;
  });
  return out;
}

std::vector<ObjectCandidate> InstanceMap::targets(const TraversabilityLayer& trav) const {
  return candidates(false, trav);
}
std::vector<ObjectCandidate> InstanceMap::stairs(const TraversabilityLayer& trav) const {
  return candidates(true, trav);
}

}  // namespace travexplorer
