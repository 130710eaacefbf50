#include "travexplorer/planning/body_collision.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <string>

#include "travexplorer/core/internal/validation_text.hpp"

namespace travexplorer {

namespace {
using internal::format_number;
Validation positive(const char* field, double v) { return internal::require_positive("BodyCollision", field, v); }
/// OctoMap keys put voxel boundaries at multiples of the resolution, like
/// GridGeometry: voxel i has key i + 2^15.
octomap::OcTreeKey key_of(const VoxelIndex& v) {
  constexpr int32_t kOffset = 32768;
  return octomap::OcTreeKey(octomap::key_type(v.x + kOffset), octomap::key_type(v.y + kOffset),
                            octomap::key_type(v.z + kOffset));
}
bool in_key_range(const VoxelIndex& v) {
  constexpr int32_t kLim = 32767;
  return std::abs(v.x) < kLim && std::abs(v.y) < kLim && std::abs(v.z) < kLim;
}
}  // namespace

Validation BodyCollisionConfig::validate() const {
  if (auto e = positive("length_m", length_m)) return e;
  if (auto e = positive("width_m", width_m)) return e;
  if (auto e = positive("height_m", height_m)) return e;
  if (!(bottom_clearance_m >= 0.0) || !(bottom_clearance_m < height_m))
    return ConfigIssue{"BodyCollision.bottom_clearance_m",
                       "must be in [0, height_m) (got " + format_number(bottom_clearance_m) + ")"};
  if (auto e = positive("sample_spacing_m", sample_spacing_m)) return e;
  return std::nullopt;
}

struct BodyCollisionChecker::Impl {
  std::shared_ptr<octomap::OcTree> tree;
  std::shared_ptr<fcl::Boxd> box;
  mutable std::unique_ptr<fcl::CollisionObjectd> tree_object;  // rebuilt lazily after changes
  mutable bool dirty = true;
  size_t occupied = 0;
  float occupied_log_odds = 0;
  float free_log_odds = 0;

  const fcl::CollisionObjectd& object() const {
    if (dirty || !tree_object) {
      tree_object = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(tree));
      dirty = false;
    }
    return *tree_object;
  }
  void set(const VoxelIndex& v, bool occ) {
    if (!in_key_range(v)) return;
    const octomap::OcTreeKey k = key_of(v);
    octomap::OcTreeNode* node = tree->search(k);
    const bool was = node != nullptr && tree->isNodeOccupied(node);
    if (occ) {
      if (!was) {
        tree->setNodeValue(k, occupied_log_odds, true);
        ++occupied;
      }
    } else if (was) {
      // Marked free rather than deleted (OctoMap's deleteNode can leave
      // pruned inner nodes inconsistent).
      --occupied;
      tree->setNodeValue(k, free_log_odds, true);
    }
    dirty = true;
  }
};

BodyCollisionChecker::BodyCollisionChecker(const Config& config, double resolution_m)
    : config_(config), resolution_m_(resolution_m), impl_(std::make_unique<Impl>()) {
  ensure_valid(config_);
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m))
    throw ConfigError(
        ConfigIssue{"BodyCollision.resolution_m", "must be > 0 (got " + format_number(resolution_m) + ")"});
  impl_->tree = std::make_shared<octomap::OcTree>(resolution_m);
  impl_->occupied_log_odds = impl_->tree->getClampingThresMaxLog();
  impl_->free_log_odds = impl_->tree->getClampingThresMinLog();
  impl_->box =
      std::make_shared<fcl::Boxd>(config_.length_m, config_.width_m, config_.height_m - config_.bottom_clearance_m);
}
BodyCollisionChecker::~BodyCollisionChecker() = default;
BodyCollisionChecker::BodyCollisionChecker(BodyCollisionChecker&&) noexcept = default;
BodyCollisionChecker& BodyCollisionChecker::operator=(BodyCollisionChecker&&) noexcept = default;

void BodyCollisionChecker::rebuild(const VoxelMap& map) {
  impl_->tree->clear();
  impl_->occupied = 0;
  map.for_each_occupied([&](const VoxelIndex& v) {
    if (!in_key_range(v)) return;
    impl_->tree->setNodeValue(key_of(v), impl_->occupied_log_odds, true);
    ++impl_->occupied;
  });
  impl_->tree->updateInnerOccupancy();
  impl_->dirty = true;
}

void BodyCollisionChecker::update(const OccupancyUpdate& update) {
  for (const VoxelIndex& v : update.became_occupied) impl_->set(v, true);
  for (const VoxelIndex& v : update.became_unoccupied) impl_->set(v, false);
  impl_->tree->updateInnerOccupancy();
}

void BodyCollisionChecker::add_occupied(std::span<const VoxelIndex> voxels) {
  for (const VoxelIndex& v : voxels) impl_->set(v, true);
  impl_->tree->updateInnerOccupancy();
}

size_t BodyCollisionChecker::num_occupied() const { return impl_->occupied; }

bool BodyCollisionChecker::collides(const Vec3& feet_world, double yaw_rad, double pitch_rad) const {
  if (impl_->occupied == 0) return false;
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(-pitch_rad, Vec3::UnitY())).toRotationMatrix();
  const double h = config_.height_m - config_.bottom_clearance_m;
  const Vec3 centre = feet_world + R * Vec3(0, 0, config_.bottom_clearance_m + 0.5 * h);
  fcl::Transform3d T = fcl::Transform3d::Identity();
  T.linear() = R;
  T.translation() = centre;
  const fcl::CollisionObjectd body(impl_->box, T);
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  fcl::collide(&body, &impl_->object(), request, result);
  return result.isCollision();
}

std::optional<double> BodyCollisionChecker::first_collision_s(const BSplineTrajectory& trajectory,
                                                              double initial_yaw_rad) const {
  if (trajectory.empty()) return std::nullopt;
  double polygon = 0;
  for (size_t i = 0; i + 1 < trajectory.control_points.size(); ++i)
    polygon += (trajectory.control_points[i + 1] - trajectory.control_points[i]).norm();
  const double T = trajectory.duration_s();
  const int n = std::max(2, int(std::ceil(polygon / config_.sample_spacing_m)));
  double yaw = initial_yaw_rad;
  for (int k = 0; k <= n; ++k) {
    const double t = T * k / n;
    const Vec3 v = trajectory.velocity(t);
    const double vh = std::hypot(v.x(), v.y());
    if (vh >= 0.05) yaw = std::atan2(v.y(), v.x());
    const double pitch = config_.pitch_with_slope && vh >= 0.05 ? std::atan2(v.z(), vh) : 0.0;
    if (collides(trajectory.position(t), yaw, pitch)) return t;
  }
  return std::nullopt;
}

std::optional<size_t> BodyCollisionChecker::first_collision(std::span<const Vec3> path_world) const {
  if (path_world.empty()) return std::nullopt;
  for (size_t i = 0; i < path_world.size(); ++i) {
    const size_t a = i + 1 < path_world.size() ? i : (i > 0 ? i - 1 : i);
    const size_t b = a + 1 < path_world.size() ? a + 1 : a;
    const Vec3 d = path_world[b] - path_world[a];
    const double dh = std::hypot(d.x(), d.y());
    const double yaw = dh > 1e-9 ? std::atan2(d.y(), d.x()) : 0.0;
    const double pitch = config_.pitch_with_slope && dh > 1e-9 ? std::atan2(d.z(), dh) : 0.0;
    if (collides(path_world[i], yaw, pitch)) return i;
  }
  return std::nullopt;
}

}  // namespace travexplorer
