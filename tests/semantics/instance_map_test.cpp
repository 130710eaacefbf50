// InstanceMap (Sec. IV-A): closed-form Eqs. 4-6, association gate, negative
// evidence with ray-cast visibility, reliability and goal voxels, on box worlds.
#include "travexplorer/semantics/instance_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

using sim::BoxWorld;

// A 4x4x4 block of down-sampling voxel centres starting at `corner` (64 points).
std::vector<Vec3f> cube_points(const Vec3& corner) {
  std::vector<Vec3f> pts;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) pts.push_back((corner + Vec3(i + 0.5, j + 0.5, k + 0.5) * 0.05).cast<float>());
  return pts;
}

const CameraIntrinsics kK = CameraIntrinsics::from_hfov(160, 120, 79.0);

TEST(InstanceMapConfig, DefaultsValidAndBadFieldNamed) {
  EXPECT_FALSE(InstanceMapConfig{}.validate().has_value());
  InstanceMapConfig c;
  c.delta_asso_m = 0.0;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "InstanceMap.delta_asso_m");
  c = {};
  c.min_observations = 0;
  EXPECT_EQ(c.validate()->field, "InstanceMap.min_observations");
  EXPECT_THROW(InstanceMap(c, {"bed"}, {}), ConfigError);
  EXPECT_THROW(InstanceMap(InstanceMapConfig{}, {}, {}), ConfigError);
}

TEST(InstanceMap, Eqs4to6ClosedForm) {
  InstanceMap im(InstanceMapConfig{}, {"bed"}, {"stairs"});
  VoxelMap map;  // empty: nothing occludes
  const Pose T = camera_pose({0, 0, 1.0}, 0.0, 0.0);
  const auto pts = cube_points({3.0, -0.1, 0.9});
  const int q = im.query_index("bed");
  std::vector<Detection3D> d{{q, 0.8, pts}};
  im.integrate_detections(d, {}, kK, T, map);
  ASSERT_EQ(im.clusters().size(), 1u);
  EXPECT_DOUBLE_EQ(im.clusters()[0].n, 64.0);
  EXPECT_DOUBLE_EQ(im.clusters()[0].gamma, 0.8);
  // Eq. 4-5 with a partly new cloud: n_q = |D(P_q)| = 64, P_y grows by the new voxels.
  const auto pts2 = cube_points({3.1, -0.1, 0.9});  // shifted 2 voxels: 32 new voxels
  d = {{q, 0.5, pts2}};
  im.integrate_detections(d, {}, kK, T, map);
  ASSERT_EQ(im.clusters().size(), 1u);
  const SemanticCluster& c = im.clusters()[0];
  EXPECT_DOUBLE_EQ(c.n, 128.0);
  EXPECT_NEAR(c.gamma, (64 * 0.8 + 64 * 0.5) / 128.0, 1e-12);
  EXPECT_EQ(c.points_world.size(), 96u);
  EXPECT_EQ(c.num_detections, 2);
  // Eq. 6: in view, no detection -> n~ = all 96 visible points at zero confidence.
  const double g0 = c.gamma;
  EXPECT_EQ(im.visible_support(c, kK, T, map), 96);
  im.integrate_detections({}, {}, kK, T, map);
  EXPECT_DOUBLE_EQ(im.clusters()[0].n, 224.0);
  EXPECT_NEAR(im.clusters()[0].gamma, 128.0 * g0 / 224.0, 1e-12);
  EXPECT_EQ(im.clusters()[0].num_negative, 1);
  // Looking away: no negative evidence.
  im.integrate_detections({}, {}, kK, camera_pose({0, 0, 1.0}, M_PI, 0.0), map);
  EXPECT_DOUBLE_EQ(im.clusters()[0].n, 224.0);
  // A query not asked this frame gets no negative evidence either.
  const int stairs_q = im.query_index("stairs");
  const std::vector<int> only_stairs{stairs_q};
  im.integrate_detections({}, only_stairs, kK, T, map);
  EXPECT_DOUBLE_EQ(im.clusters()[0].n, 224.0);
}

TEST(InstanceMap, OccludedClusterGetsNoNegativeEvidence) {
  InstanceMap im(InstanceMapConfig{}, {"bed"}, {});
  VoxelMap map;
  const Pose T = camera_pose({0, 0, 1.0}, 0.0, 0.0);
  const auto pts = cube_points({3.0, -0.1, 0.9});
  std::vector<Detection3D> d{{0, 0.8, pts}};
  im.integrate_detections(d, {}, kK, T, map);
  // A wall at x = 1.5 m between the camera and the cluster.
  std::vector<VoxelIndex> wall;
  for (int j = -20; j <= 20; ++j)
    for (int k = 0; k <= 40; ++k) wall.push_back({30, j, k});
  map.mark_occupied(wall);
  EXPECT_EQ(im.visible_support(im.clusters()[0], kK, T, map), 0);
  im.integrate_detections({}, {}, kK, T, map);
  EXPECT_DOUBLE_EQ(im.clusters()[0].n, 64.0);
  EXPECT_DOUBLE_EQ(im.clusters()[0].gamma, 0.8);
}

TEST(InstanceMap, AssociationGateSameLabelOnly) {
  InstanceMap im(InstanceMapConfig{}, {"chair", "bed"}, {});
  VoxelMap map;
  const Pose T = camera_pose({0, 0, 1.0}, 0.0, 0.0);
  const auto a = cube_points({3.0, -1.5, 0.5});
  const auto b = cube_points({3.0, 1.5, 0.5});    // 3 m apart
  const auto c = cube_points({3.05, -1.5, 0.5});  // overlaps a, other label
  std::vector<Detection3D> d{{0, 0.7, a}, {0, 0.7, b}, {1, 0.7, c}};
  im.integrate_detections(d, {}, kK, T, map);
  EXPECT_EQ(im.clusters().size(), 3u);
  // A second look at both chairs fuses into the existing two.
  d = {{0, 0.6, b}, {0, 0.6, a}};
  im.integrate_detections(d, {}, kK, T, map);
  ASSERT_EQ(im.clusters().size(), 3u);
  EXPECT_EQ(im.clusters()[0].num_detections, 2);
  EXPECT_EQ(im.clusters()[1].num_detections, 2);
  EXPECT_EQ(im.clusters()[2].num_detections, 1);
  EXPECT_NEAR((im.clusters()[0].centroid_world - im.clusters()[1].centroid_world).norm(), 3.0, 1e-6);
}

// A 6 x 6 m floor with a bed-sized box and a walled-off second box.
BoxWorld bedroom() {
  BoxWorld w;
  w.add({-1, -3, -0.1}, {5, 3, 0}, "floor");
  w.add({3.0, -0.5, 0}, {3.8, 0.5, 0.5}, "bed");
  return w;
}

Mask mask_of(const std::vector<int>& ids, int id) {
  Mask m(kK.width, kK.height);
  for (size_t i = 0; i < ids.size(); ++i) m.data[i] = ids[i] == id;
  return m;
}

TEST(InstanceMap, RepeatedTargetBecomesReliableFalsePositiveFades) {
  const BoxWorld w = bedroom();
  VoxelMap map;
  InstanceMap im(InstanceMapConfig{}, {"bed", "sofa"}, {"stairs"});
  std::vector<std::string> asked{"bed", "sofa", "stairs"};
  int bed_id = -1, fp_id = -1;
  for (int f = 0; f < 6; ++f) {
    const Pose T = camera_pose({0.0, -0.3 + 0.12 * f, 1.0}, 0.0, 0.35);
    const auto depth = w.render_depth(kK, T, 10.0);
    const DepthImageView dv{depth.data(), kK.width, kK.height};
    map.integrate_depth(dv, kK, T);
    const auto ids = w.render_box_ids(kK, T, 10.0);
    SegmentationResult seg;
    seg.per_query.resize(3);
    for (int i = 0; i < 3; ++i) seg.per_query[size_t(i)].query = asked[size_t(i)];
    seg.per_query[0].masks.push_back({mask_of(ids, 1), 0.7});
    if (f == 0) seg.per_query[1].masks.push_back({mask_of(ids, 1), 0.5});  // the bed once taken for a sofa
    const auto& st = im.integrate(seg, dv, kK, T, map);
    EXPECT_EQ(st.masks_rejected, 0);
    if (f == 0) {
      ASSERT_EQ(im.clusters().size(), 2u);
      bed_id = im.clusters()[0].id;
      fp_id = im.clusters()[1].id;
      EXPECT_FALSE(im.is_reliable(*im.find(bed_id))) << "one observation is not enough";
    }
  }
  ASSERT_EQ(im.clusters().size(), 2u);
  const SemanticCluster& bed = *im.find(bed_id);
  const SemanticCluster& fp = *im.find(fp_id);
  EXPECT_EQ(bed.num_detections, 6);
  EXPECT_TRUE(im.is_reliable(bed));
  EXPECT_GT(bed.gamma, 0.69);
  EXPECT_EQ(fp.num_negative, 5);
  EXPECT_LT(fp.gamma, im.config().reliable_confidence);
  EXPECT_FALSE(im.is_reliable(fp));
  // The bed's centroid lies on its visible surfaces.
  EXPECT_GT(bed.centroid_world.x(), 2.9);
  EXPECT_LT(bed.centroid_world.x(), 3.9);
  EXPECT_LT(std::abs(bed.centroid_world.y()), 0.5);

  // O_tar with a goal on the floor next to the bed (static labelling + inflation).
  VoxelMap gt;
  const OccupancyUpdate& occ = gt.mark_occupied(w.rasterize(gt.geometry()));
  OccupancyUpdate all;
  all.became_occupied.assign(occ.became_occupied.begin(), occ.became_occupied.end());
  TraversabilityLayer layer(TraversabilityConfig{}, gt.geometry());
  IncrementalInflator inflator(InflatorConfig{}, gt.geometry());
  const std::vector<Vec3> seeds{Vec3(0, 0, 0)};
  const TraversabilityUpdate& cand = layer.label_static(gt, seeds);
  layer.apply_inflation(inflator, cand, inflator.update(gt, layer, all, cand));
  const auto targets = im.targets(layer);
  ASSERT_EQ(targets.size(), 2u);
  EXPECT_EQ(targets[0].cluster_id, bed_id);
  EXPECT_TRUE(targets[0].reliable);
  ASSERT_TRUE(targets[0].goal.has_value());
  const VoxelIndex g = *targets[0].goal;
  EXPECT_TRUE(layer.is_traversable(g));
  EXPECT_EQ(g.z, -1);
  const Vec3 gc = gt.geometry().center_of(g);
  EXPECT_LT(gc.x(), 3.0);  // in front of the bed, where the camera saw it
  EXPECT_GT(gc.x(), 2.3);
  EXPECT_TRUE(im.stairs(layer).empty());
}

TEST(InstanceMap, RejectsMaskOfWrongSize) {
  InstanceMap im(InstanceMapConfig{}, {"bed"}, {});
  VoxelMap map;
  std::vector<float> depth(size_t(kK.width) * kK.height, 2.0f);
  SegmentationResult seg;
  seg.per_query.push_back({"bed", {}});
  Mask m(kK.width / 2, kK.height);
  std::fill(m.data.begin(), m.data.end(), 1);
  seg.per_query[0].masks.push_back({m, 0.9});
  const auto& st = im.integrate(seg, {depth.data(), kK.width, kK.height}, kK, camera_pose({0, 0, 1}, 0, 0), map);
  EXPECT_EQ(st.masks_rejected, 1);
  EXPECT_NE(st.last_error.find("80x120"), std::string::npos) << st.last_error;
  EXPECT_TRUE(im.clusters().empty());
}

}  // namespace
}  // namespace travexplorer

#include "travexplorer/semantics/simulated_perception.hpp"

namespace travexplorer {
namespace {

// End to end with the paper's simulated noise: a bed looked at from a sweep of
// poses becomes reliable; a sofa (a bed look-alike) never does.
TEST(InstanceMap, SimulatedPaperNoiseEndToEnd) {
  BoxWorld w;
  w.add({-1, -4, -0.1}, {6, 4, 0}, "floor");
  w.add({2.5, -1.8, 0}, {3.5, -0.8, 0.5}, "bed");
  w.add({2.5, 0.8, 0}, {3.3, 2.2, 0.45}, "sofa");
  const std::vector<SimInstance> table{{0, "floor", "bedroom"}, {1, "bed", "bedroom"}, {2, "sofa", "bedroom"}};
  int reliable_beds = 0, seeds = 0, sofa_clusters = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed, ++seeds) {
    SimulatedSegmenter seg(SimulatedSegmenterConfig::paper(seed), table);
    VoxelMap map;
    InstanceMap im(InstanceMapConfig{}, {"bed"}, {"stairs"});
    const std::vector<std::string> q{"bed", "stairs"};
    for (int f = 0; f < 16; ++f) {
      const Pose T = camera_pose({0.3 + 0.05 * f, 0.0, 1.0}, -0.3 + 0.04 * f, 0.35);
      const auto depth = w.render_depth(kK, T, 10.0);
      const auto ids = w.render_box_ids(kK, T, 10.0);
      const std::vector<int32_t> ids32(ids.begin(), ids.end());
      const DepthImageView dv{depth.data(), kK.width, kK.height};
      map.integrate_depth(dv, kK, T);
      const PerceptionFrame frame{nullptr, dv, {ids32.data(), kK.width, kK.height}, uint64_t(f)};
      im.integrate(seg.segment(frame, q), dv, kK, T, map);
    }
    for (const auto& c : im.clusters()) {
      const bool on_bed = c.centroid_world.y() < -0.5;
      if (c.query == im.query_index("bed") && !on_bed) {
        ++sofa_clusters;
        EXPECT_FALSE(im.is_reliable(c)) << "seed " << seed << ": sofa taken for a bed, gamma " << c.gamma;
      }
      if (c.query == im.query_index("bed") && on_bed && im.is_reliable(c)) ++reliable_beds;
      if (c.query == im.query_index("stairs")) {
        EXPECT_FALSE(im.is_reliable(c)) << "spurious stairs";
      }
    }
  }
  EXPECT_EQ(reliable_beds, seeds);
  EXPECT_GT(sofa_clusters, 0) << "the look-alike path was exercised";
}

}  // namespace
}  // namespace travexplorer

namespace travexplorer {
namespace {

// A tv on a thin wall above a cabinet: the nearest traversable voxel is
// behind the wall; with the occupancy map the goal voxel is the nearest one
// that sees the tv (beside the cabinet, on the tv's side).
TEST(InstanceMap, GoalVoxelPrefersALineOfSight) {
  BoxWorld w;
  w.add({-2.0, -1.0, -0.1}, {2.0, 1.0, 0.0}, "floor");
  w.add({0.0, -1.0, 0.0}, {0.1, 1.0, 2.5}, "wall");
  w.add({0.1, -0.3, 0.0}, {0.6, 0.3, 0.5}, "cabinet");
  VoxelMap map;
  const OccupancyUpdate occ = map.mark_occupied(w.rasterize(map.geometry()));
  TraversabilityLayer trav(TraversabilityConfig{}, map.geometry());
  const std::vector<Vec3> seeds{{-1.0, 0.0, 0.0}, {1.5, 0.0, 0.0}};
  const TraversabilityUpdate cand = trav.label_static(map, seeds);
  IncrementalInflator inflator(InflatorConfig{}, map.geometry());
  trav.apply_inflation(inflator, cand, inflator.update(map, trav, occ, cand));
  SemanticCluster tv;
  tv.query = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 4; ++k)
        tv.points_world.push_back(Vec3(0.125 + 0.05 * i, -0.125 + 0.05 * j, 0.825 + 0.05 * k).cast<float>());
  InstanceMap im(InstanceMapConfig{}, {"tv"}, {"stairs"});
  const GridGeometry& g = map.geometry();
  const std::optional<VoxelIndex> blind = im.goal_voxel(tv, trav);
  ASSERT_TRUE(blind.has_value());
  EXPECT_LT(g.center_of(*blind).x(), 0.0) << "the nearest voxel is behind the wall";
  const std::optional<VoxelIndex> seeing = im.goal_voxel(tv, trav, &map);
  ASSERT_TRUE(seeing.has_value());
  EXPECT_GT(g.center_of(*seeing).x(), 0.1) << "the goal is on the tv's side of the wall";
  EXPECT_TRUE(trav.is_traversable(*seeing));
}

}  // namespace
}  // namespace travexplorer
