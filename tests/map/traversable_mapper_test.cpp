// TraversableMapper: its one call order gives the layers that the components
// give when called by hand in the documented order, and its pre-built-map
// path equals label_static + full inflation + a full ESDF.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/route.hpp"

namespace travexplorer {
namespace {

using sim::BoxWorld;

CameraIntrinsics camera() {
  CameraIntrinsics K;
  K.width = 160;
  K.height = 120;
  K.fx = K.fy = 80.0;
  K.cx = 79.5;
  K.cy = 59.5;
  return K;
}

/// Views from the ground floor of a straight stair: a turn in place, then up
/// the first treads.
struct View {
  Vec3 feet;
  double yaw;
};
std::vector<View> route() {
  std::vector<View> v;
  for (int k = 0; k < 8; ++k) v.push_back({Vec3(-1.0, 0.0, 0.0), k * M_PI / 4});
  for (int k = 0; k < 4; ++k) v.push_back({Vec3(0.14 + 0.28 * k, 0.0, 0.17 * (k + 1)), 0.0});
  return v;
}

/// Every flag byte of the layer, as (voxel, flags) in storage order.
std::vector<std::pair<VoxelIndex, uint8_t>> flags_of(const TraversabilityLayer& t) {
  std::vector<std::pair<VoxelIndex, uint8_t>> out;
  t.for_each_flagged([&](const VoxelIndex& v, uint8_t f) { out.emplace_back(v, f); });
  return out;
}

// Esdf::update against Esdf::update_reference on a real exploration sequence
// (multi_room, through a door with a looking sweep): every frame the same
// EsdfUpdate (`changed` in the same order, the same boxes), and at the end the
// same field on every voxel either update examined.
TEST(TraversableMapper, EsdfUpdateEqualsItsReferenceOnAnExplorationRoute) {
  const BoxWorld w = sim::multi_room();
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(320, 240, 79.0);
  TraversableMapperConfig config;
  VoxelMap map(config.map);
  TraversabilityLayer trav(config.traversability, map.geometry());
  IncrementalInflator inflator(config.inflation, map.geometry());
  Esdf fast(config.esdf, map.geometry()), reference(config.esdf, map.geometry());
  const Vec3 waypoints[] = {{6.0, 2.0, 0}, {6.0, 7.5, 0}, {9.0, 7.5, 0}, {10.0, 5.5, 0}};
  IndexBox examined;
  size_t changed = 0, raised_frames = 0;
  int k = 0;
  for (const testing::RoutePose& pose : testing::route_poses(waypoints)) {
    const Vec3& support = pose.support;
    const Pose& T = pose.T_world_camera;
    const std::vector<float> depth = w.render_depth(K, T, 5.0);
    const OccupancyUpdate& occ = map.integrate_depth(DepthImageView{depth.data(), K.width, K.height}, K, T);
    trav.update_geometric(map, map.last_points_world(), support);
    trav.update_support(occ);
    const TraversabilityUpdate& cand = trav.pending_candidates();
    const InflationUpdate& inf = inflator.update(map, trav, occ, cand);
    trav.apply_inflation(inflator, cand, inf);
    const EsdfUpdate& up = fast.update(inflator, inf);
    const EsdfUpdate& ref = reference.update_reference(inflator, inf);
    ASSERT_EQ(up.changed, ref.changed) << "frame " << k;
    ASSERT_EQ(up.updated.min, ref.updated.min) << "frame " << k;
    ASSERT_EQ(up.updated.max, ref.updated.max) << "frame " << k;
    ASSERT_EQ(up.recomputed.min, ref.recomputed.min) << "frame " << k;
    ASSERT_EQ(up.recomputed.max, ref.recomputed.max) << "frame " << k;
    if (!up.recomputed.empty()) examined.extend(up.recomputed);
    changed += up.changed.size();
    raised_frames += fast.last_stats().recomputed_voxels > 0;
    ++k;
  }
  EXPECT_GT(changed, 100000u);
  EXPECT_GT(raised_frames, 0u) << "the route removes obstacles somewhere";
  size_t mismatches = 0;
  examined.for_each([&](const VoxelIndex& v) {
    mismatches += fast.squared_distance_voxels(v) != reference.squared_distance_voxels(v);
  });
  EXPECT_EQ(mismatches, 0u);
}

TEST(TraversableMapper, IntegrateEqualsTheComponentsCalledInTheDocumentedOrder) {
  const BoxWorld w = sim::straight_stair(6);
  const CameraIntrinsics K = camera();
  TraversableMapperConfig config;
  TraversableMapper mapper(config);
  // The same pipeline by hand.
  VoxelMap map(config.map);
  TraversabilityLayer trav(config.traversability, map.geometry());
  IncrementalInflator inflator(config.inflation, map.geometry());
  Esdf esdf(config.esdf, map.geometry());
  size_t listed = 0;
  int step = 0;
  for (const View& v : route()) {
    const Pose T = camera_pose(v.feet + Vec3(0, 0, 0.88), v.yaw, 0.5);
    const std::vector<float> depth = w.render_depth(K, T, 5.0);
    // Stair pixels as the traversable mask on every second frame, and the
    // mode input every frame (stairs "detected" from the fifth frame on).
    std::vector<int> ids = w.render_box_ids(K, T, 5.0);
    std::vector<uint8_t> mask_data(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) mask_data[i] = ids[i] >= 0 && w.boxes[size_t(ids[i])].label != "wall";
    const ImageView<uint8_t> mask{mask_data.data(), K.width, K.height};
    const DepthImageView dv{depth.data(), K.width, K.height};
    MapperFrame frame;
    frame.depth = dv;
    frame.K = K;
    frame.T_world_camera = T;
    frame.feet_world = v.feet;
    frame.footprint_radius_m = step == 0 ? 0.5 : 0.15;
    if (step % 2 == 1) frame.traversable_mask = mask;
    frame.mode = ModeInput{step >= 4, 0.5, false};
    const MapUpdate& u = mapper.integrate(frame);

    const OccupancyUpdate& occ = map.integrate_depth(dv, K, T);
    trav.mark_footprint(v.feet, *frame.footprint_radius_m);
    trav.update_geometric(map, map.last_points_world(), v.feet);
    if (step % 2 == 1) trav.update_semantic(map, dv, mask, K, T);
    trav.update_mode(step >= 4, 0.5, false);
    trav.update_support(occ);
    const TraversabilityUpdate& cand = trav.pending_candidates();
    const InflationUpdate& inf = inflator.update(map, trav, occ, cand);
    const TraversableUpdate& tu = trav.apply_inflation(inflator, cand, inf);
    const EsdfUpdate& eu = esdf.update(inflator, inf);

    ASSERT_NE(u.occupancy, nullptr);
    ASSERT_NE(u.traversable, nullptr);
    ASSERT_NE(u.esdf, nullptr);
    EXPECT_EQ(u.occupancy->became_occupied, occ.became_occupied) << "frame " << step;
    EXPECT_EQ(u.traversable->became_traversable, tu.became_traversable) << "frame " << step;
    EXPECT_EQ(u.traversable->became_untraversable, tu.became_untraversable) << "frame " << step;
    EXPECT_EQ(u.inflation->became_inflated, inf.became_inflated) << "frame " << step;
    EXPECT_EQ(u.esdf->changed.size(), eu.changed.size()) << "frame " << step;
    listed += u.traversable->became_traversable.size();
    ++step;
  }
  EXPECT_EQ(mapper.traversability().mode(), TraversabilityMode::Semantic);
  EXPECT_EQ(flags_of(mapper.traversability()), flags_of(trav));
  EXPECT_GT(listed, 100u) << "the route maps a floor and treads";
  // The robot's treads are traversable.
  for (int k = 0; k < 3; ++k)
    EXPECT_TRUE(mapper.traversability().is_traversable(
        mapper.geometry().index_of(Vec3(0.14 + 0.28 * k, 0.0, 0.17 * (k + 1) - 1e-3))))
        << "tread " << k;
}

TEST(TraversableMapper, PropagateRunsAnOutsideOccupancyChangeThroughInflation) {
  const BoxWorld w = sim::room_with_table();
  const CameraIntrinsics K = camera();
  TraversableMapper mapper(TraversableMapperConfig{});
  for (int k = 0; k < 8; ++k) {
    const Pose T = camera_pose(w.start + Vec3(0, 0, 0.88), k * M_PI / 4, 0.5);
    const std::vector<float> depth = w.render_depth(K, T, 5.0);
    MapperFrame frame;
    frame.depth = DepthImageView{depth.data(), K.width, K.height};
    frame.K = K;
    frame.T_world_camera = T;
    frame.feet_world = w.start;
    frame.footprint_radius_m = 0.5;
    mapper.integrate(frame);
  }
  // A traversable floor voxel 1 m away; marking a voxel 0.4 m above it
  // occupied (a blocked move) must inflate it out of M_trav.
  const VoxelIndex floor = mapper.geometry().index_of(Vec3(w.start + Vec3(-1.0, 0, -1e-3)));
  ASSERT_TRUE(mapper.traversability().is_traversable(floor));
  const VoxelIndex above{floor.x, floor.y, floor.z + 8};
  const OccupancyUpdate& occ = mapper.map().mark_occupied(std::vector<VoxelIndex>{above});
  const MapUpdate& u = mapper.propagate(occ);
  EXPECT_FALSE(mapper.traversability().is_traversable(floor));
  EXPECT_FALSE(u.traversable->became_untraversable.empty());
  EXPECT_TRUE(mapper.inflator().is_inflated(floor));
  EXPECT_EQ(mapper.timings().mapping_ms, 0.0) << "propagate integrates no depth";
}

TEST(TraversableMapper, BuildStaticEqualsLabelStaticWithFullInflationAndEsdf) {
  const BoxWorld w = sim::straight_stair(8);
  TraversableMapperConfig config;
  VoxelMap source(config.map);
  source.mark_occupied(w.rasterize(source.geometry()));
  VoxelMap copy(config.map);
  copy.mark_occupied(w.rasterize(copy.geometry()));
  TraversableMapper mapper(config, std::move(source));
  const std::vector<Vec3> seeds{w.start};
  const MapUpdate& u = mapper.build_static(seeds);

  TraversabilityLayer trav(config.traversability, copy.geometry());
  trav.label_static(copy, seeds);
  IncrementalInflator inflator(config.inflation, copy.geometry());
  trav.apply_inflation(inflator, trav.pending_candidates(), inflator.inflate_full(copy, trav));
  Esdf esdf(config.esdf, copy.geometry());
  IndexBox domain;
  trav.for_each_traversable([&](const VoxelIndex& v) { domain.extend(v); });
  esdf.compute_full(inflator, domain.expanded(esdf.cap_voxels(), esdf.cap_voxels(), esdf.cap_voxels()));

  EXPECT_EQ(mapper.traversability().mode(), TraversabilityMode::Static);
  EXPECT_EQ(flags_of(mapper.traversability()), flags_of(trav));
  EXPECT_EQ(u.esdf, nullptr) << "a full recompute has no change set";
  EXPECT_FALSE(u.traversable->became_traversable.empty());
  size_t compared = 0;
  trav.for_each_traversable([&](const VoxelIndex& v) {
    EXPECT_EQ(mapper.esdf().distance_m(v), esdf.distance_m(v));
    ++compared;
  });
  EXPECT_GT(compared, 500u);
  // Every tread is labelled (a rasterised tread has its top voxel up to two
  // voxels below the surface point).
  for (const sim::Probe& p : w.tread_tops) {
    const VoxelIndex top = mapper.geometry().index_of(Vec3(p.point - Vec3(0, 0, 1e-3)));
    bool labelled = false;
    for (int d = 0; d <= 2; ++d) labelled |= mapper.traversability().in_static({top.x, top.y, top.z - d});
    EXPECT_TRUE(labelled) << p.what;
  }
}

TEST(TraversableMapper, InvalidConfigIsRefusedWithTheField) {
  TraversableMapperConfig config;
  config.inflation.radius_xy_m = -1.0;
  try {
    TraversableMapper mapper(config);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("IncrementalInflator"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace travexplorer
