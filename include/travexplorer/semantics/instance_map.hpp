#pragma once
/// Probabilistic instance map of Sec. IV-A: per-query 3-D semantic clusters
/// with fused point clouds, observation counts n and fused confidences gamma
/// (Eqs. 4-6), and the candidate sets O_tar / O_stair for the planner.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/semantics/perception.hpp"

namespace travexplorer {

class VoxelMap;
class TraversabilityLayer;

/// InstanceMap settings.
struct InstanceMapConfig {
  double delta_asso_m = 1.0;               ///< association gate on centroid distance (delta_asso)
  double downsample_voxel_m = 0.05;        ///< voxel size of D(.)
  double min_detection_confidence = 0.25;  ///< detections below this are ignored
  int min_detection_points = 10;           ///< detections with fewer points (after D) are ignored
  double reliable_confidence = 0.4;        ///< gamma threshold for "reliable"
  int min_observations = 2;                ///< positive detections needed for "reliable"
  double max_depth_m = 5.0;                ///< back-projection and visibility range
  int pixel_stride = 1;                    ///< back-project every n-th pixel in u and v
  int min_visible_points = 3;              ///< n~ below this: cluster not "in view" (no Eq. 6)
  double visibility_margin_m = 0.10;       ///< ray ignores occupied voxels this close to the point
  double goal_search_radius_m = 1.5;       ///< horizontal search radius for a goal voxel
  double goal_max_drop_m = 1.5;            ///< goal support may lie this far below the cluster bottom
  double goal_max_rise_m = 0.3;            ///< ... and this far above it
  /// Stairs: the goal may lie this far above the cluster's lowest point (a
  /// descending flight seen from the floor above has its lowest visible tread
  /// far below the floor one walks to).
  double stairs_goal_max_rise_m = 3.2;
  double goal_eye_height_m = 0.6;       ///< line-of-sight test height above a goal voxel's surface
  std::string stairs_label = "stairs";  ///< landmark label that feeds O_stair
  /// Names the first bad field, e.g. "InstanceMap.delta_asso_m: must be > 0 (got 0)".
  [[nodiscard]] Validation validate() const;
};

/// A detection d_q^t = (P_q^t, s_q^t, q) with its world points.
struct Detection3D {
  int query = -1;                       ///< index into InstanceMap::queries()
  double confidence = 0.0;              ///< s_q^t
  std::span<const Vec3f> points_world;  ///< P_q^t before down-sampling
};

/// One semantic cluster y: label q_y, fused cloud P_y (down-sampled), n_y, gamma_y.
struct SemanticCluster {
  int id = 0;
  int query = -1;
  std::vector<Vec3f> points_world;   ///< P_y, one point per down-sampling voxel (its centre)
  std::vector<uint64_t> voxel_keys;  ///< sorted keys of those voxels (same order as points)
  Vec3 centroid_world = Vec3::Zero();
  double n = 0.0;          ///< n_y (Eq. 4 / 6)
  double gamma = 0.0;      ///< gamma_y (Eq. 5 / 6)
  int num_detections = 0;  ///< frames with positive evidence
  int num_negative = 0;    ///< frames with negative evidence (Eq. 6)
};

/// A planner candidate of O_tar or O_stair.
struct ObjectCandidate {
  int cluster_id = 0;
  std::string label;
  Vec3 centroid_world = Vec3::Zero();
  double gamma = 0.0;
  double n = 0.0;
  double belief = 0.0;             ///< gamma * n, used to rank candidates of a query
  bool reliable = false;           ///< gamma >= threshold and enough observations
  std::optional<VoxelIndex> goal;  ///< nearest traversable support voxel, if any
};

/// What one integrate() call did (counters for tests and logs).
struct InstanceMapFrameStats {
  int detections_used = 0;
  int detections_skipped = 0;  ///< too few points / low confidence
  int masks_rejected = 0;      ///< mask size differs from the depth image
  int associated = 0;
  int created = 0;
  int negative_updates = 0;
  std::string last_error;  ///< why the last mask was rejected
};

/// The instance map. Queries are fixed at construction: Q = Q_obj u Q_land.
/// Not thread-safe (call from the mapping thread).
class InstanceMap {
 public:
  using Config = InstanceMapConfig;

  /// Throws ConfigError for an invalid config or an empty query set.
  InstanceMap(const Config& config, std::vector<std::string> object_queries, std::vector<std::string> landmark_queries);

  /// Back-projects every mask of `segmentation` with `depth` (z-depth, metres,
  /// same size as the masks, else the mask is rejected and counted) and calls
  /// integrate_detections. Queries of the result not in Q are ignored; queries
  /// of Q missing from the result get no negative evidence this frame.
  const InstanceMapFrameStats& integrate(const SegmentationResult& segmentation, DepthImageView depth,
                                         const CameraIntrinsics& K, const Pose& T_world_camera, const VoxelMap& map);
  /// Positive evidence (Eqs. 4-5) for each detection, new clusters where none
  /// associates, then negative evidence (Eq. 6) for clusters of the `asked`
  /// queries (indices; empty span = all queries) that got no detection but
  /// have >= min_visible_points points visible from the camera
  /// (visible_support()).
  const InstanceMapFrameStats& integrate_detections(std::span<const Detection3D> detections, std::span<const int> asked,
                                                    const CameraIntrinsics& K, const Pose& T_world_camera,
                                                    const VoxelMap& map);

  /// n~: points of `cluster` that project into the image, lie within
  /// max_depth_m, and whose ray from the camera crosses no occupied voxel of
  /// `map` before reaching within visibility_margin_m of the point.
  [[nodiscard]] int visible_support(const SemanticCluster& cluster, const CameraIntrinsics& K,
                                    const Pose& T_world_camera, const VoxelMap& map) const;

  /// Reliable: gamma >= reliable_confidence and num_detections >= min_observations.
  [[nodiscard]] bool is_reliable(const SemanticCluster& c) const;
  /// O_tar: clusters of the object queries, best belief first.
  [[nodiscard]] std::vector<ObjectCandidate> targets(const TraversabilityLayer& trav) const;
  /// O_stair: clusters labelled stairs_label, best belief first.
  [[nodiscard]] std::vector<ObjectCandidate> stairs(const TraversabilityLayer& trav) const;
  /// Nearest traversable voxel to the cluster's footprint (horizontal
  /// distance <= goal_search_radius_m, support between goal_max_drop_m below
  /// and goal_max_rise_m above the cluster's lowest point), ties broken by
  /// vertical gap; none when no such voxel exists.
  [[nodiscard]] std::optional<VoxelIndex> goal_voxel(const SemanticCluster& c, const TraversabilityLayer& trav) const;
  /// The same, preferring voxels that see the cluster: with `occupancy`, the
  /// nearest voxel with a clear line of sight from goal_eye_height_m above
  /// its surface to the cluster wins (a voxel behind a thin wall is closer
  /// horizontally but useless); without one visible, the nearest.
  [[nodiscard]] std::optional<VoxelIndex> goal_voxel(const SemanticCluster& c, const TraversabilityLayer& trav,
                                                     const VoxelMap* occupancy) const;

  [[nodiscard]] const std::vector<SemanticCluster>& clusters() const { return clusters_; }
  [[nodiscard]] const SemanticCluster* find(int cluster_id) const;
  [[nodiscard]] const std::vector<std::string>& queries() const { return queries_; }
  /// Index of `label` (normalized) in queries(), or -1.
  [[nodiscard]] int query_index(std::string_view label) const;
  [[nodiscard]] bool is_landmark(int query) const { return query >= num_object_queries_; }
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const InstanceMapFrameStats& last_stats() const { return stats_; }

 private:
  void downsample(std::span<const Vec3f> points);
  void fuse(SemanticCluster& c, double confidence);
  [[nodiscard]] std::vector<ObjectCandidate> candidates(bool landmarks, const TraversabilityLayer& trav) const;

  Config config_;
  std::vector<std::string> queries_;
  int num_object_queries_ = 0;
  int stairs_query_ = -1;
  std::vector<SemanticCluster> clusters_;
  int next_id_ = 1;
  InstanceMapFrameStats stats_;
  // Scratch reused across frames.
  std::vector<uint64_t> det_keys_;
  std::vector<uint64_t> merged_keys_;
  std::vector<Vec3f> merged_points_;
  std::vector<Vec3f> backprojected_;
  std::vector<size_t> det_offsets_;
  std::vector<Detection3D> detections_;
  std::vector<uint8_t> matched_;
};

}  // namespace travexplorer
