// The map pipeline's call order (traversable_mapper.hpp): the only place it lives.

#include "travexplorer/map/traversable_mapper.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace travexplorer {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

const TraversableMapperConfig& checked(const TraversableMapperConfig& config) {
  ensure_valid(config);
  return config;
}

}  // namespace

Validation TraversableMapperConfig::validate() const {
  if (auto v = map.validate()) return v;
  const double r = map.resolution_m;
  if (auto v = traversability.validate(r)) return v;
  if (auto v = inflation.validate(r)) return v;
  return esdf.validate(r);
}

TraversableMapper::TraversableMapper(const Config& config)
    : config_(checked(config)),
      map_(config.map),
      trav_(config.traversability, map_.geometry()),
      inflator_(config.inflation, map_.geometry()),
      esdf_(config.esdf, map_.geometry()) {}

TraversableMapper::TraversableMapper(const Config& config, VoxelMap&& map)
    : config_(checked(config)),
      map_(std::move(map)),
      trav_(config.traversability, map_.geometry()),
      inflator_(config.inflation, map_.geometry()),
      esdf_(config.esdf, map_.geometry()) {
  config_.map.resolution_m = map_.geometry().resolution_m();
}

const MapUpdate& TraversableMapper::integrate(const MapperFrame& frame) {
  timings_ = MapperTimings{};
  auto t = Clock::now();
  const OccupancyUpdate& occupancy = map_.integrate_depth(frame.depth, frame.K, frame.T_world_camera);
  timings_.mapping_ms = ms_since(t);

  t = Clock::now();
  if (frame.footprint_radius_m) trav_.mark_footprint(frame.feet_world, *frame.footprint_radius_m);
  if (frame.geometric) trav_.update_geometric(map_, map_.last_points_world(), frame.feet_world);
  if (!frame.traversable_mask.empty())
    trav_.update_semantic(map_, frame.depth, frame.traversable_mask, frame.K, frame.T_world_camera);
  if (frame.mode)
    trav_.update_mode(frame.mode->stairs_detected, frame.mode->distance_to_stairs_m,
                      frame.mode->planner_requests_stairs);
  timings_.traversability_ms = ms_since(t);
  return run_downstream(occupancy);
}

const MapUpdate& TraversableMapper::propagate(const OccupancyUpdate& occupancy) {
  timings_ = MapperTimings{};
  return run_downstream(occupancy);
}

const MapUpdate& TraversableMapper::run_downstream(const OccupancyUpdate& occupancy) {
  auto t = Clock::now();
  trav_.update_support(occupancy);
  const TraversabilityUpdate& candidates = trav_.pending_candidates();
  const InflationUpdate& inflation = inflator_.update(map_, trav_, occupancy, candidates);
  const TraversableUpdate& traversable = trav_.apply_inflation(inflator_, candidates, inflation);
  timings_.inflation_ms += ms_since(t);
  t = Clock::now();
  const EsdfUpdate& esdf = esdf_.update(inflator_, inflation);
  timings_.esdf_ms += ms_since(t);
  update_ = MapUpdate{&occupancy, &inflation, &traversable, &esdf};
  return update_;
}

const MapUpdate& TraversableMapper::build_static(std::span<const Vec3> seeds_world) {
  timings_ = MapperTimings{};
  auto t = Clock::now();
  trav_.label_static(map_, seeds_world);
  timings_.traversability_ms = ms_since(t);
  t = Clock::now();
  const InflationUpdate& inflation = inflator_.inflate_full(map_, trav_);
  const TraversableUpdate& traversable = trav_.apply_inflation(inflator_, trav_.pending_candidates(), inflation);
  timings_.inflation_ms = ms_since(t);
  t = Clock::now();
  IndexBox domain;
  trav_.for_each_traversable([&](const VoxelIndex& v) { domain.extend(v); });
  const int32_t cap = esdf_.cap_voxels();
  esdf_.compute_full(inflator_, domain.expanded(cap, cap, cap));
  timings_.esdf_ms = ms_since(t);
  update_ = MapUpdate{nullptr, &inflation, &traversable, nullptr};
  return update_;
}

const MapUpdate& TraversableMapper::build_static_local(std::span<const Vec3> seeds_world, double esdf_reach_m) {
  timings_ = MapperTimings{};
  auto t = Clock::now();
  trav_.label_static(map_, seeds_world);
  timings_.traversability_ms = ms_since(t);
  t = Clock::now();
  const double r = map_.geometry().resolution_m();
  const double reach_m = std::clamp(esdf_reach_m, r, config_.esdf.max_distance_m);
  const InflationUpdate& inflation = inflator_.inflate_near(map_, trav_, int32_t(std::ceil(reach_m / r - 1e-9)));
  const TraversableUpdate& traversable = trav_.apply_inflation(inflator_, trav_.pending_candidates(), inflation);
  timings_.inflation_ms = ms_since(t);
  t = Clock::now();
  static_voxels_.clear();
  trav_.for_each_traversable([&](const VoxelIndex& v) { static_voxels_.push_back(v); });
  esdf_.compute_at(inflator_, static_voxels_, reach_m);
  timings_.esdf_ms = ms_since(t);
  update_ = MapUpdate{nullptr, &inflation, &traversable, nullptr};
  return update_;
}

}  // namespace travexplorer
