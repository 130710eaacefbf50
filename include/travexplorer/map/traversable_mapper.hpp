#pragma once
/// TraversableMapper: the map pipeline of Sec. III-A/B in its one call order.
/// It owns the occupancy map, the traversability layer, the incremental
/// inflator and the ESDF, and turns one RGB-D frame (or an occupancy change
/// made elsewhere, or a pre-built map) into one MapUpdate holding every change
/// set of the pipeline:
///
///   VoxelMap::integrate_depth -> OccupancyUpdate
///   TraversabilityLayer: mark_footprint, update_geometric, update_semantic,
///                        update_mode (the sources and the mode of the frame)
///   TraversabilityLayer::update_support(OccupancyUpdate)
///   IncrementalInflator::update(OccupancyUpdate, pending candidates)
///   TraversabilityLayer::apply_inflation -> TraversableUpdate (M_trav, Eq. 1)
///   Esdf::update(InflationUpdate) -> EsdfUpdate
///
/// Consumers above the map module (frontiers, the path graph, the planner)
/// take the returned change sets. Not thread-safe; one per robot or episode.

#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace travexplorer {

/// The four components' configs; the map resolution is the one of `map`.
struct TraversableMapperConfig {
  VoxelMapConfig map;
  TraversabilityConfig traversability;
  InflatorConfig inflation;
  EsdfConfig esdf;
  /// Validates every component (field names carry the component's prefix).
  [[nodiscard]] Validation validate() const;
};

/// The mode hysteresis input of one frame (TraversabilityLayer::update_mode).
struct ModeInput {
  bool stairs_detected = false;
  double distance_to_stairs_m = std::numeric_limits<double>::infinity();
  bool planner_requests_stairs = false;
};

/// One frame's inputs. The images are views: they must stay valid for the call.
struct MapperFrame {
  DepthImageView depth;  ///< z-depth, metres; NaN/0 = no measurement
  CameraIntrinsics K;
  Pose T_world_camera = Pose::Identity();
  /// The robot's support point (the odometry origin at the feet): M_g's
  /// support plane, and the footprint's centre.
  Vec3 feet_world = Vec3::Zero();
  /// Proprioception: the support voxels of this disc round the feet join M_g
  /// and M_s (the robot stands there); 0 m marks the feet's own voxel. Unset:
  /// no footprint this frame.
  std::optional<double> footprint_radius_m;
  bool geometric = true;                ///< update M_g from this frame's points (false: M_s only)
  ImageView<uint8_t> traversable_mask;  ///< M_s source (nonzero = traversable); empty: no M_s update
  std::optional<ModeInput> mode;        ///< the mode is updated only when set
};

/// Every change set of one pipeline pass. The pointers name the components'
/// reused buffers: valid until the next call on the mapper.
struct MapUpdate {
  const OccupancyUpdate* occupancy = nullptr;
  const InflationUpdate* inflation = nullptr;
  const TraversableUpdate* traversable = nullptr;  ///< M_trav changes (B_m^t)
  const EsdfUpdate* esdf = nullptr;                ///< null after build_static (full recompute)
};

/// Milliseconds per stage of the last call (wall clock): integrate() fills
/// every field, propagate() only inflation and ESDF.
struct MapperTimings {
  double mapping_ms = 0;         ///< VoxelMap::integrate_depth
  double traversability_ms = 0;  ///< footprint, M_g, M_s, mode
  double inflation_ms = 0;       ///< support update, inflator, apply_inflation
  double esdf_ms = 0;
};

class TraversableMapper {
 public:
  using Config = TraversableMapperConfig;
  /// An empty map. Throws ConfigError on an invalid config.
  explicit TraversableMapper(const Config& config);
  /// Takes over a pre-built occupancy map (its resolution wins over
  /// config.map's). Throws ConfigError on an invalid config.
  TraversableMapper(const Config& config, VoxelMap&& map);
  TraversableMapper(const TraversableMapper&) = delete;
  TraversableMapper& operator=(const TraversableMapper&) = delete;

  /// One RGB-D frame through the whole pipeline. Throws InputError for bad
  /// image sizes or poses (as the components do).
  const MapUpdate& integrate(const MapperFrame& frame);
  /// Runs an occupancy change made to map() outside integrate() (e.g. the
  /// execute-review's v_front marking) through support, inflation, M_trav and
  /// the ESDF.
  const MapUpdate& propagate(const OccupancyUpdate& occupancy);
  /// Pre-built maps: static labelling from `seeds_world` (TraversabilityLayer::
  /// label_static), full inflation, M_trav, and the ESDF over the traversable
  /// voxels' bounding box expanded by the ESDF cap. Throws InputError when no
  /// seed has a support voxel below it.
  const MapUpdate& build_static(std::span<const Vec3> seeds_world);
  /// build_static for a path search over M_trav that reads the ESDF at the
  /// traversable voxels only, and only below `esdf_reach_m` (PathSearch's
  /// penalty Phi is 0 from d_safe_m on): the same labelling and the same
  /// M_trav; O_inf only within the reach of the candidates
  /// (IncrementalInflator::inflate_near); the ESDF only at the traversable
  /// voxels, equal to build_static's wherever it is below the reach
  /// (clamped to [resolution, esdf.max_distance_m]) and the cap elsewhere
  /// (Esdf::compute_at). The work follows the region reachable from the
  /// seeds instead of the map. Throws as build_static.
  const MapUpdate& build_static_local(std::span<const Vec3> seeds_world, double esdf_reach_m);
  /// Selects the traversability mode directly (e.g. m = s for the
  /// semantic-only ablation). The candidate changes wait in the layer and go
  /// through inflation with the next integrate() or propagate().
  void set_mode(TraversabilityMode mode) { trav_.set_mode(mode); }
  /// Support voxels the robot could not get onto leave M_m for good
  /// (TraversabilityLayer::refuse_support); the changes go through inflation
  /// with the next integrate() or propagate().
  void refuse_support(std::span<const VoxelIndex> voxels) { trav_.refuse_support(voxels); }

  /// The occupancy map; mutable for changes that propagate() then runs on.
  [[nodiscard]] VoxelMap& map() { return map_; }
  [[nodiscard]] const VoxelMap& map() const { return map_; }
  [[nodiscard]] const TraversabilityLayer& traversability() const { return trav_; }
  [[nodiscard]] const IncrementalInflator& inflator() const { return inflator_; }
  [[nodiscard]] const Esdf& esdf() const { return esdf_; }
  [[nodiscard]] const GridGeometry& geometry() const { return map_.geometry(); }
  [[nodiscard]] const MapperTimings& timings() const { return timings_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  /// Support, inflation, M_trav and ESDF for `occupancy`; adds to the timings.
  const MapUpdate& run_downstream(const OccupancyUpdate& occupancy);

  Config config_;
  VoxelMap map_;
  TraversabilityLayer trav_;
  IncrementalInflator inflator_;
  Esdf esdf_;
  MapUpdate update_;
  MapperTimings timings_;
  std::vector<VoxelIndex> static_voxels_;  ///< build_static_local: M_trav
};

}  // namespace travexplorer
