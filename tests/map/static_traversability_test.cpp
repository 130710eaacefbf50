// Static-mode labelling (TraversabilityLayer::label_static) on box worlds with
// known answers: stairs, landings, balconies, ramps, tables and cliffs.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

using sim::BoxWorld;

struct Labelled {
  VoxelMap map;
  TraversabilityLayer layer;
};

/// Rasterises the world into a VoxelMap (all boxes occupied) and labels it.
Labelled label(const BoxWorld& w, const std::vector<Vec3>& seeds, const TraversabilityConfig& config = {}) {
  VoxelMap map;
  map.mark_occupied(w.rasterize(map.geometry()));
  TraversabilityLayer layer(config, map.geometry());
  layer.label_static(map, seeds);
  return {std::move(map), std::move(layer)};
}

/// The support voxel below a surface point: the voxel containing
/// point - (0,0,1e-3), or the occupied voxel up to two voxels below it (a
/// rasterised box keeps only voxels whose centre is inside, so a tread top at
/// 0.17 m has its highest occupied voxel at 0.10-0.15 m).
std::optional<VoxelIndex> support_below(const VoxelMap& map, const Vec3& point) {
  const VoxelIndex top = map.geometry().index_of(Vec3(point - Vec3(0, 0, 1e-3)));
  for (int d = 0; d <= 2; ++d) {
    const VoxelIndex v{top.x, top.y, top.z - d};
    if (map.is_occupied(v)) return v;
  }
  return std::nullopt;
}

void expect_static(const Labelled& l, const Vec3& point, const std::string& what, bool expected) {
  const std::optional<VoxelIndex> v = support_below(l.map, point);
  ASSERT_TRUE(v.has_value()) << what << ": no occupied voxel below the probe";
  EXPECT_EQ(l.layer.in_static(*v), expected) << what;
  EXPECT_EQ(l.layer.is_candidate(*v), expected) << what << " (candidate follows the static set)";
}

/// A not-traversable probe: neither its own voxel nor the occupied voxel just
/// below it (a surface within one voxel) is in the static set.
void expect_not_static(const Labelled& l, const Vec3& point, const std::string& what) {
  const VoxelIndex top = l.map.geometry().index_of(Vec3(point - Vec3(0, 0, 1e-3)));
  EXPECT_FALSE(l.layer.in_static(top)) << what;
  EXPECT_FALSE(l.layer.in_static({top.x, top.y, top.z - 1})) << what;
}

void check_world(const BoxWorld& w) {
  SCOPED_TRACE(w.name);
  const Labelled l = label(w, {w.start});
  EXPECT_EQ(l.layer.mode(), TraversabilityMode::Static);
  for (const sim::Probe& p : w.tread_tops) expect_static(l, p.point, p.what, true);
  // The landing connects both flights: the flood from the start reaches the top.
  expect_static(l, w.upper, "upper level reached from the start", true);
  for (const sim::Probe& p : w.traversable) expect_static(l, p.point, p.what, true);
  for (const sim::Probe& p : w.not_traversable) expect_not_static(l, p.point, p.what);

  // Every labelled voxel is an occupied support voxel with robot_height_m of headroom.
  const int headroom = l.map.geometry().voxels_for(l.layer.config().robot_height_m);
  size_t labelled = 0;
  l.layer.for_each_flagged([&](const VoxelIndex& v, uint8_t f) {
    if (!(f & TraversabilityLayer::kStatic)) return;
    ++labelled;
    ASSERT_TRUE(l.map.is_occupied(v));
    for (int i = 1; i <= headroom; ++i) ASSERT_FALSE(l.map.is_occupied({v.x, v.y, v.z + i}));
  });
  EXPECT_GT(labelled, 100u);
  // The accumulated candidate changes name exactly the labelled voxels.
  EXPECT_EQ(l.layer.pending_candidates().became_candidate.size(), labelled);

  // Without seeds the largest component is the building: it holds both ends.
  const Labelled all = label(w, {});
  expect_static(all, w.start, "start, largest component", true);
  expect_static(all, w.upper, "upper, largest component", true);
}

TEST(StaticTraversability, StraightStair) { check_world(sim::straight_stair()); }
TEST(StaticTraversability, LStairLandingConnectsFlights) { check_world(sim::l_stair()); }
TEST(StaticTraversability, UStairOpenTreadsAndOverhang) { check_world(sim::u_stair()); }
TEST(StaticTraversability, TwoFloorBalcony) { check_world(sim::two_floor_balcony()); }
TEST(StaticTraversability, Ramp15Degrees) { check_world(sim::ramp()); }
TEST(StaticTraversability, Ramp30Degrees) { check_world(sim::ramp(30.0, 0.6)); }

TEST(StaticTraversability, SteepRampIsRejectedBySlopeNotClimb) {
  // 60 deg: each 5 cm column rises 8.7 cm (< max climb), but the surface over
  // the footprint is steeper than max_slope_deg.
  const BoxWorld w = sim::ramp(60.0, 1.0);
  const Labelled l = label(w, {w.start});
  expect_static(l, w.start, "ground floor", true);
  expect_static(l, w.upper, "platform above the steep ramp", false);
  const double L = 1.0 / std::tan(60.0 * M_PI / 180.0);
  expect_static(l, {0.5 * L, 0.0, 0.5}, "middle of the steep ramp", false);
  // The same ramp is accepted when the robot may climb 65 deg slopes.
  TraversabilityConfig steep;
  steep.max_slope_deg = 65.0;
  const Labelled l2 = label(w, {w.start}, steep);
  expect_static(l2, w.upper, "platform, max_slope 65 deg", true);
}

TEST(StaticTraversability, CliffDropAboveMaxClimbDisconnects) {
  {
    const BoxWorld w = sim::cliff(0.4);
    const Labelled l = label(w, {w.start});
    expect_static(l, w.start, "lower floor", true);
    expect_static(l, w.upper, "platform 0.4 m up", false);
    // Seeded on the platform instead, only the platform is labelled.
    const Labelled up = label(w, {w.upper});
    expect_static(up, w.upper, "platform from its own seed", true);
    expect_static(up, w.start, "lower floor from the platform", false);
  }
  {
    const BoxWorld w = sim::cliff(0.15);
    const Labelled l = label(w, {w.start});
    expect_static(l, w.start, "lower floor", true);
    expect_static(l, w.upper, "platform 0.15 m up", true);
  }
}

TEST(StaticTraversability, TableTopAndFloorUnderTableNeverTraversable) {
  const BoxWorld w = sim::room_with_table();
  for (const bool seeded : {true, false}) {
    SCOPED_TRACE(seeded ? "seeded" : "largest component");
    const Labelled l = label(w, seeded ? std::vector<Vec3>{w.start} : std::vector<Vec3>{});
    expect_static(l, w.start, "floor", true);
    expect_static(l, {1.0, 0.0, 0.75}, "table top", false);
    expect_static(l, {1.0, 0.0, 0.0}, "floor under the table (0.71 m headroom)", false);
    // The floor by the wall is a support voxel; only inflation removes it (Eq. 1).
    expect_static(l, {2.4, 0.0, 0.0}, "floor next to the wall", true);
  }
  // A table seed labels only the table top: it is an island.
  const Labelled top = label(w, {Vec3(1.0, 0.0, 0.75)});
  expect_static(top, {1.0, 0.0, 0.75}, "table top from its own seed", true);
  expect_static(top, w.start, "floor from the table top", false);
}

TEST(StaticTraversability, HeadroomFollowsRobotHeight) {
  // A 0.8 m high slab over part of the floor: too low for the 0.88 m robot,
  // enough for a 0.6 m one.
  BoxWorld w = sim::cliff(0.0);
  w.add({-1.0, -1.5, 0.8}, {-0.5, 1.5, 0.85}, "shelf");
  const Labelled tall = label(w, {w.start});
  expect_static(tall, {-0.75, 0.0, 0.0}, "floor under the shelf, robot 0.88 m", false);
  TraversabilityConfig small;
  small.robot_height_m = 0.6;
  small.h_max_m = 0.6;
  const Labelled low = label(w, {w.start}, small);
  expect_static(low, {-0.75, 0.0, 0.0}, "floor under the shelf, robot 0.6 m", true);
}

TEST(StaticTraversability, RelabellingReplacesTheSetAndListsChanges) {
  const BoxWorld w = sim::cliff(0.4);
  VoxelMap map;
  map.mark_occupied(w.rasterize(map.geometry()));
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  const VoxelIndex lower = *support_below(map, w.start), upper = *support_below(map, w.upper);
  const std::vector<Vec3> seed_lower{w.start}, seed_upper{w.upper};
  layer.label_static(map, seed_lower);
  ASSERT_TRUE(layer.in_static(lower));
  ASSERT_FALSE(layer.in_static(upper));
  const size_t first = layer.pending_candidates().became_candidate.size();
  const TraversabilityUpdate& up = layer.label_static(map, seed_upper);
  EXPECT_FALSE(layer.in_static(lower));
  EXPECT_TRUE(layer.in_static(upper));
  EXPECT_FALSE(layer.is_candidate(lower));
  EXPECT_TRUE(layer.is_candidate(upper));
  // Accumulated: the first labelling's additions plus the second's changes.
  EXPECT_GT(up.became_candidate.size(), first);
  EXPECT_EQ(up.lost_candidate.size(), first);
  EXPECT_TRUE(up.updated.contains(lower));
  EXPECT_TRUE(up.updated.contains(upper));
}

TEST(StaticTraversability, SeedWithoutSupportIsAnInputError) {
  const BoxWorld w = sim::cliff(0.4);
  VoxelMap map;
  map.mark_occupied(w.rasterize(map.geometry()));
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  const std::vector<Vec3> in_the_air{Vec3(-1.5, 0.0, 2.0)};
  EXPECT_THROW(layer.label_static(map, in_the_air), InputError);
  // A bad seed next to a good one is ignored.
  const std::vector<Vec3> mixed{Vec3(-1.5, 0.0, 2.0), w.start};
  layer.label_static(map, mixed);
  EXPECT_TRUE(layer.in_static(*support_below(map, w.start)));
}

}  // namespace
}  // namespace travexplorer
