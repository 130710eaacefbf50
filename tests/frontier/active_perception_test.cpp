// FOV-aware active perception (Sec. III-D): an irreducible blind-spot frontier
// goes dormant after one look-down; a descending stair ahead triggers the
// downward look, which is kept while descending and released afterwards.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "travexplorer/frontier/active_perception.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

TEST(ActivePerceptionConfig, DefaultsValidAndBadFieldsNamed) {
  EXPECT_FALSE(ActivePerceptionConfig{}.validate().has_value());
  ActivePerceptionConfig c;
  c.d_blind_m = -1.0;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "ActivePerception.d_blind_m");
  EXPECT_THROW(ActivePerception{c}, ConfigError);
  c = {};
  c.n_down = -3;
  EXPECT_EQ(c.validate()->field, "ActivePerception.n_down");
  c = {};
  c.look_down_pitch_rad = -0.2;
  EXPECT_EQ(c.validate()->field, "ActivePerception.look_down_pitch_rad");
}

TEST(ActivePerception, IrreducibleBlindSpotFrontierGoesDormantAfterOneLookDown) {
  // Static map of a cliff: the platform edge (0.4 m drop) is a frontier that
  // no observation removes. The robot stands on the platform next to it.
  const sim::BoxWorld w = sim::cliff(0.4);
  VoxelMap map;
  map.mark_occupied(w.rasterize(map.geometry()));
  TraversabilityLayer trav(TraversabilityConfig{}, map.geometry());
  IncrementalInflator inflator(InflatorConfig{}, map.geometry());
  const TraversabilityUpdate& cand = trav.label_static(map, std::vector<Vec3>{w.upper});
  trav.apply_inflation(inflator, cand, inflator.inflate_full(map, trav));
  FrontierManager frontiers(FrontierConfig{}, map.geometry());
  frontiers.extract_full(trav);
  ActivePerception ap;

  PerceptionInput in;
  in.robot_world = Vec3(0.4, 0.0, 0.4);
  in.robot_support_z_m = 0.4;
  in.yaw_rad = 0.0;
  in.pitch_down_rad = 0.0;
  PerceptionDecision d = ap.decide(frontiers, in);
  ASSERT_EQ(d.action, CameraAction::LookDown);
  EXPECT_EQ(d.reason, PerceptionReason::BlindSpot);
  ASSERT_FALSE(d.blind_clusters.empty());
  for (uint32_t id : d.blind_clusters) {
    const FrontierCluster* c = frontiers.find(id);
    ASSERT_NE(c, nullptr);
    EXPECT_LT((c->representative_world - in.robot_world).norm(), ap.config().d_blind_m);
  }
  const std::vector<uint32_t> looked = d.blind_clusters;

  // The look-down frame observes nothing new (the map is complete): same clusters.
  frontiers.extract_full(trav);
  in.pitch_down_rad = ap.config().look_down_pitch_rad;
  d = ap.decide(frontiers, in);
  std::vector<uint32_t> dormant = d.made_dormant;
  std::sort(dormant.begin(), dormant.end());
  std::vector<uint32_t> expected = looked;
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(dormant, expected);
  for (uint32_t id : looked) EXPECT_TRUE(frontiers.find(id)->dormant);
  EXPECT_EQ(d.action, CameraAction::LookUp);  // no reason left to look down
  EXPECT_TRUE(d.blind_clusters.empty());

  // Never repeated: later frames at the same place give no camera action.
  in.pitch_down_rad = 0.0;
  for (int i = 0; i < 3; ++i) {
    frontiers.extract_full(trav);  // dormancy survives re-extraction of unchanged cells
    d = ap.decide(frontiers, in);
    EXPECT_EQ(d.action, CameraAction::None);
    EXPECT_TRUE(d.made_dormant.empty());
  }
  for (uint32_t id : looked) EXPECT_TRUE(frontiers.find(id)->dormant);
}

TEST(ActivePerception, ResolvedBlindSpotIsNotMadeDormant) {
  const sim::BoxWorld w = sim::cliff(0.4);
  VoxelMap map;
  map.mark_occupied(w.rasterize(map.geometry()));
  TraversabilityLayer trav(TraversabilityConfig{}, map.geometry());
  IncrementalInflator inflator(InflatorConfig{}, map.geometry());
  const TraversabilityUpdate& cand = trav.label_static(map, std::vector<Vec3>{w.upper});
  trav.apply_inflation(inflator, cand, inflator.inflate_full(map, trav));
  FrontierManager frontiers(FrontierConfig{}, map.geometry());
  frontiers.extract_full(trav);
  ActivePerception ap;
  PerceptionInput in;
  in.robot_world = Vec3(0.4, 0.0, 0.4);
  in.robot_support_z_m = 0.4;
  const PerceptionDecision d = ap.decide(frontiers, in);
  ASSERT_EQ(d.action, CameraAction::LookDown);
  // The look-down "resolves" the frontiers: they are gone after the update.
  FrontierManager empty(FrontierConfig{}, map.geometry());
  in.pitch_down_rad = ap.config().look_down_pitch_rad;
  const PerceptionDecision d2 = ap.decide(empty, in);
  EXPECT_TRUE(d2.made_dormant.empty());
  EXPECT_EQ(d2.action, CameraAction::LookUp);
}

/// The frame's points from a camera on the upper floor of a straight stair.
std::vector<Vec3f> frame_points(const sim::BoxWorld& w, const Vec3& support, double yaw) {
  const CameraIntrinsics K = CameraIntrinsics::from_hfov(320, 240, 79.0);
  const Pose T = camera_pose(support + Vec3(0, 0, 0.88), yaw, 0.0);
  const std::vector<float> depth = w.render_depth(K, T, 5.0);
  VoxelMap map;
  map.integrate_depth(DepthImageView{depth.data(), K.width, K.height}, K, T);
  const auto pts = map.last_points_world();
  return {pts.begin(), pts.end()};
}

TEST(ActivePerception, DescendingStairAheadTriggersTheDownwardLook) {
  const sim::BoxWorld w = sim::straight_stair(10);
  const double L = 10 * sim::kTread, H = 10 * sim::kRiser;
  const Vec3 support(L + 2.0, 0.0, H);  // 2 m behind the top edge of the flight
  FrontierManager frontiers(FrontierConfig{}, GridGeometry(0.05));
  ActivePerception ap;

  // Facing the descending flight (-x): the treads below Pi_vg are seen.
  const std::vector<Vec3f> down_pts = frame_points(w, support, M_PI);
  PerceptionInput in;
  in.robot_world = support;
  in.robot_support_z_m = H;
  in.yaw_rad = M_PI;
  in.points_world = down_pts;
  PerceptionDecision d = ap.decide(frontiers, in);
  EXPECT_GT(d.points_below, ap.config().n_down);
  EXPECT_EQ(d.action, CameraAction::LookDown);
  EXPECT_EQ(d.reason, PerceptionReason::VirtualGround);

  // Facing away (+x, the end of the upper floor): nothing below the plane.
  ActivePerception ap2;
  const std::vector<Vec3f> flat_pts = frame_points(w, support, 0.0);
  in.yaw_rad = 0.0;
  in.points_world = flat_pts;
  d = ap2.decide(frontiers, in);
  EXPECT_EQ(d.points_below, 0);
  EXPECT_EQ(d.action, CameraAction::None);

  // Descending the flight with the camera down: it stays down, even when no
  // point is below the plane, and is restored once the support stops dropping.
  in.points_world = {};
  in.pitch_down_rad = ap.config().look_down_pitch_rad;
  in.yaw_rad = M_PI;
  for (int step = 9; step >= 1; --step) {  // the last decision was made on the upper floor (step 10)
    in.robot_support_z_m = step * sim::kRiser;
    in.robot_world = Vec3((step - 0.5) * sim::kTread, 0, in.robot_support_z_m);
    d = ap.decide(frontiers, in);
    EXPECT_NE(d.action, CameraAction::LookUp) << "step " << step;
    EXPECT_EQ(d.reason, PerceptionReason::Descending) << "step " << step;
  }
  in.robot_support_z_m = 0.0;
  in.robot_world = Vec3(-1.0, 0, 0);
  d = ap.decide(frontiers, in);  // last drop onto the ground floor
  EXPECT_EQ(d.reason, PerceptionReason::Descending);
  d = ap.decide(frontiers, in);  // flat again
  EXPECT_EQ(d.action, CameraAction::LookUp);
  in.pitch_down_rad = 0.0;
  d = ap.decide(frontiers, in);
  EXPECT_EQ(d.action, CameraAction::None);
}

}  // namespace
}  // namespace travexplorer
