// ExecuteReview (Sec. V-C): discrete actions from the heading difference, the
// predicted pose of the action model, v_front marked occupied when a forward
// action fails, a replan that goes around it, and the dormant goal.
#include "travexplorer/planning/execute_review.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

constexpr double kDeg = M_PI / 180.0;

TEST(ExecuteReview, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(ExecuteReviewConfig{}.validate().has_value());
  ExecuteReviewConfig c;
  c.stuck_distance_m = 0.3;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "ExecuteReview.stuck_distance_m");
  EXPECT_THROW(ExecuteReview{c}, ConfigError);
}

TEST(ExecuteReview, ActionsFollowTheHeadingDifference) {
  ExecuteReview er;
  const std::vector<Vec3> ahead = {{0, 0, 0}, {0.5, 0, 0}, {1.0, 0, 0}, {2.0, 0, 0}};
  EXPECT_EQ(er.next_action({{0, 0, 0}, 0.0}, ahead), DiscreteAction::MoveForward);
  EXPECT_NEAR(er.predicted().position.x(), 0.25, 1e-12);
  EXPECT_NEAR(er.predicted().yaw_rad, 0.0, 1e-12);
  EXPECT_EQ(er.next_action({{0, 0, 0}, 10 * kDeg}, ahead), DiscreteAction::MoveForward) << "within 15 deg";
  const std::vector<Vec3> left = {{0, 0, 0}, {0, 1, 0}, {0, 2, 0}};
  EXPECT_EQ(er.next_action({{0, 0, 0}, 0.0}, left), DiscreteAction::TurnLeft);
  EXPECT_NEAR(er.predicted().yaw_rad, 30 * kDeg, 1e-12);
  EXPECT_EQ(er.predicted().position, Vec3(0, 0, 0));
  const std::vector<Vec3> right = {{0, 0, 0}, {0, -1, 0}, {0, -2, 0}};
  EXPECT_EQ(er.next_action({{0, 0, 0}, 0.0}, right), DiscreteAction::TurnRight);
  EXPECT_EQ(er.next_action({{0, 0, 0}, 170 * kDeg}, ahead), DiscreteAction::TurnRight) << "shortest turn";
  EXPECT_EQ(er.next_action({{1.9, 0, 0}, 0.0}, ahead), DiscreteAction::Stop) << "at the goal";
  EXPECT_EQ(er.next_action({{0, 0, 0}, 0.0}, {}), DiscreteAction::Stop);
  // The waypoint is the look-ahead point past the nearest path point.
  EXPECT_EQ(er.waypoint({0.45, 0.1, 0}, ahead), Vec3(1.0, 0, 0));
  EXPECT_EQ(er.waypoint({0, 0, 0}, ahead), Vec3(0.5, 0, 0));
  // A turn is never reviewed as stuck.
  VoxelMap map;
  er.next_action({{0, 0, 0}, 0.0}, left);
  EXPECT_FALSE(er.review({{0, 0, 0}, 30 * kDeg}, map, {0, 0, 0}).stuck);
}

/// A 6 x 4 m floor (no walls): label, inflate, ESDF, graph.
struct Floor {
  VoxelMap map;
  TraversabilityLayer trav{TraversabilityConfig{}, map.geometry()};
  IncrementalInflator inflator{InflatorConfig{}, map.geometry()};
  Esdf esdf{EsdfConfig{}, map.geometry()};
  PathSearch search{PathSearchConfig{}, map.geometry()};
  Floor() {
    sim::BoxWorld w;
    w.add({-3, -2, -0.2}, {3, 2, 0}, "floor");
    map.mark_occupied(w.rasterize(map.geometry()));
    trav.label_static(map, std::vector<Vec3>{Vec3(0, 0, 0)});
    trav.apply_inflation(inflator, trav.pending_candidates(), inflator.inflate_full(map, trav));
    search.rebuild(trav);
  }
  std::vector<Vec3> path_world(const Vec3& a, const Vec3& b) {
    const auto p = search.find_path(search.snap_point(a), search.snap_point(b));
    std::vector<Vec3> out;
    if (p)
      for (const VoxelIndex& v : p->voxels) out.push_back(map.geometry().center_of(v) + Vec3(0, 0, 0.025));
    return out;
  }
};

TEST(ExecuteReview, BlockedForwardMarksVFrontAndTheReplanGoesAround) {
  Floor f;
  const Vec3 start(-1.0, 0.0, 0.0), goal(2.0, 0.0, 0.0);
  std::vector<Vec3> path = f.path_world(start, goal);
  ASSERT_FALSE(path.empty());
  ExecuteReview er;
  // An unmapped obstacle right ahead: the forward action does not move the robot.
  const PlanarPose pose{start, 0.0};
  ASSERT_EQ(er.next_action(pose, path), DiscreteAction::MoveForward);
  const VoxelIndex goal_voxel = f.map.geometry().index_of(Vec3(goal - Vec3(0, 0, 1e-3)));
  const ReviewResult& r = er.review(pose, f.map, goal_voxel);
  ASSERT_TRUE(r.stuck);
  EXPECT_NEAR(r.error_m, 0.25, 1e-9);
  ASSERT_FALSE(r.blocked.empty());
  const VoxelIndex front = f.map.geometry().index_of(Vec3(start + Vec3(0.25, 0, 0.3)));
  for (const VoxelIndex& v : r.blocked) {
    EXPECT_EQ(v.x, front.x);
    EXPECT_EQ(v.y, front.y);
    EXPECT_TRUE(f.map.is_occupied(v));
    const double h = f.map.geometry().center_of(v).z();
    EXPECT_GE(h, 0.25);
    EXPECT_LE(h, 0.65);
  }
  ASSERT_NE(r.occupancy, nullptr);
  EXPECT_EQ(r.occupancy->became_occupied.size(), r.blocked.size());
  // Caller side: incremental inflation, M_trav, graph; then replan.
  const InflationUpdate& inf = f.inflator.update(f.map, f.trav, *r.occupancy, f.trav.pending_candidates());
  const TraversableUpdate& tu = f.trav.apply_inflation(f.inflator, f.trav.pending_candidates(), inf);
  EXPECT_FALSE(tu.became_untraversable.empty());
  EXPECT_TRUE(f.search.update(f.trav, tu));
  const std::vector<Vec3> replanned = f.path_world(start, goal);
  ASSERT_FALSE(replanned.empty());
  const Vec3 block_c = f.map.geometry().center_of(front);
  double closest = 1e9;
  for (const Vec3& p : replanned) closest = std::min(closest, std::hypot(p.x() - block_c.x(), p.y() - block_c.y()));
  EXPECT_GE(closest, 0.18 - 0.05) << "the new path keeps the inflation radius from v_front";
  bool old_passed = false;
  for (const Vec3& p : path) old_passed |= std::hypot(p.x() - block_c.x(), p.y() - block_c.y()) < 0.1;
  EXPECT_TRUE(old_passed) << "the old path went through v_front";
}

TEST(ExecuteReview, RepeatedFailuresNearOneGoalMakeItDormant) {
  Floor f;
  ExecuteReview er;  // max_failures = 3
  const std::vector<Vec3> path = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  const VoxelIndex goal{40, 0, -1}, near_goal{44, 2, -1}, other{-40, 0, -1};
  auto fail = [&](const VoxelIndex& g, double y) {
    const PlanarPose pose{{0, y, 0}, 0.0};
    EXPECT_EQ(er.next_action(pose, path), DiscreteAction::MoveForward);
    return er.review({{0.05, y, 0}, 0.0}, f.map, g);
  };
  EXPECT_FALSE(fail(goal, 0.0).dormant_goal.has_value());
  EXPECT_FALSE(fail(near_goal, 0.0).dormant_goal.has_value());
  const ReviewResult third = fail(goal, 0.0);
  ASSERT_TRUE(third.dormant_goal.has_value());
  EXPECT_EQ(*third.dormant_goal, goal);
  EXPECT_EQ(er.failures(), 0);
  // A failure elsewhere restarts the count.
  fail(goal, 0.0);
  fail(other, 0.0);
  EXPECT_EQ(er.failures(), 1);
  // A forward action that moved as predicted is not a failure.
  er.next_action({{0, 0, 0}, 0.0}, path);
  EXPECT_FALSE(er.review({{0.24, 0.01, 0}, 0.0}, f.map, goal).stuck);
}

}  // namespace
}  // namespace travexplorer
