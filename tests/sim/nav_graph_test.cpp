#include "travexplorer/sim/nav_graph.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "travexplorer/sim/building_generator.hpp"

namespace travexplorer::sim {
namespace {

TEST(NavGraph, DefaultConfigIsValid) {
  EXPECT_FALSE(NavGraphConfig{}.validate().has_value());
  NavGraphConfig bad;
  bad.resolution_m = 0;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "NavGraphConfig.resolution_m");
}

TEST(NavGraph, GeodesicGoesAroundAWall) {
  Scene s;
  s.add_box(s.add_instance("floor", -1, 0), Box3(Vec3(0, 0, -0.2), Vec3(6, 6, 0)));
  s.add_box(s.add_instance("wall", -1, 0), Box3(Vec3(2.9, 1.0, 0), Vec3(3.1, 6, 2.5)));
  const RayTracer tracer(s);
  const Agent agent(tracer);
  const NavGraph g(agent);
  // Open straight line: exactly the Euclidean distance (nodes at cell centres).
  EXPECT_NEAR(g.geodesic_distance(Vec3(0.55, 0.45, 0), Vec3(5.45, 0.45, 0)), 4.9, 1e-4);
  // Blocked by the wall: the path must detour round its end at y = 1.0 with
  // the body radius kept free, i.e. through the row of nodes at y = 0.75. It is
  // at least the Euclidean detour and at most the 8-connected (octile) length
  // through the node (2.95, 0.75) plus a few cells around the inflated corner.
  const double d = g.geodesic_distance(Vec3(1.05, 4.05, 0), Vec3(4.95, 4.05, 0));
  const double euclid = std::hypot(2.72 - 1.05, 4.05 - 0.82) + 0.56 + std::hypot(4.95 - 3.28, 4.05 - 0.82);
  auto octile = [](double dx, double dy) { return std::max(dx, dy) + (std::sqrt(2.0) - 1) * std::min(dx, dy); };
  const double grid = octile(1.9, 3.3) + octile(2.0, 3.3);
  EXPECT_GT(d, euclid);
  EXPECT_LT(d, grid + 0.4);
  // No floor node lies inside the wall or within the body radius of it (the
  // wall's top is a surface too, but one unreachable from the floor).
  for (const Vec3& p : g.positions())
    if (p.y() > 1.2 && p.z() < 0.2) {
      EXPECT_TRUE(p.x() < 2.9 - 0.18 + 1e-9 || p.x() > 3.1 + 0.18 - 1e-9) << p.transpose();
    }
}

TEST(NavGraph, GeodesicAcrossTwoFloorsMatchesAHandComputation) {
  // Floor 0 at z = 0, floor 1 at z = 3 with a stair opening [2.0, 6.5] x [1, 2];
  // a straight stair of 16 risers of 0.1875 m and 15 treads of 0.3 m climbs +x.
  Scene s;
  const int f0 = s.add_instance("floor", -1, 0), f1 = s.add_instance("floor", -1, 1);
  s.add_box(f0, Box3(Vec3(0, 0, -0.2), Vec3(12, 3, 0)));
  for (const Box3& b : {Box3(Vec3(0, 0, 2.8), Vec3(12, 1, 3)), Box3(Vec3(0, 2, 2.8), Vec3(12, 3, 3)),
                        Box3(Vec3(0, 1, 2.8), Vec3(2.0, 2, 3)), Box3(Vec3(6.5, 1, 2.8), Vec3(12, 2, 3))})
    s.add_box(f1, b);
  const int stairs = s.add_instance("stairs", -1, 0);
  const double r = 0.1875, t = 0.3;
  for (int i = 1; i <= 15; ++i)
    s.add_box(stairs, Box3(Vec3(2.0 + (i - 1) * t, 1, std::max(0.0, i * r - r - 0.1)), Vec3(2.0 + i * t, 2, i * r)));
  const RayTracer tracer(s);
  const Agent agent(tracer);
  const Vec3 A(1.05, 1.55, 0), B(8.05, 1.55, 3.0);
  {
    // Without slope smoothing every edge is its 3-D chord: along y = 1.55 the
    // route is 7.0 m horizontally and each of the 16 risers turns one 0.1 m
    // edge into sqrt(0.1^2 + 0.1875^2) = 0.2125 m.
    NavGraphConfig raw;
    raw.slope_window_m = 0;
    const NavGraph g0(agent, raw);
    EXPECT_NEAR(g0.geodesic_distance(A, B), 7.0 + 16 * (0.2125 - 0.1), 2e-3);
  }
  const NavGraph g(agent);
  // Default: the flight costs its sloped length. The 3.0 m rise is spread over
  // at least the 4.5 m between first and last riser and at most that plus the
  // +-0.4 m slope window and a cell on each side, so the length lies between
  // the two ramps (a wider ramp is shorter).
  const double d = g.geodesic_distance(A, B);
  auto ramp = [](double run) { return 7.0 - run + std::hypot(run, 3.0); };
  EXPECT_GT(d, ramp(4.5 + 2 * 0.4 + 2 * 0.1));
  EXPECT_LT(d, ramp(4.5));
  // The agent walking the same line: 28 steps of 0.25 m, 16 of them also
  // rising one riser: its path length p is within 3 % of the geodesic l.
  Agent walker(tracer);
  walker.reset(A, 0.0);
  for (int i = 0; i < 28; ++i) ASSERT_TRUE(walker.step(Action::kMoveForward).moved);
  EXPECT_NEAR(walker.state().position.z(), 3.0, 1e-4);
  EXPECT_NEAR(walker.path_length_m(), d, 0.03 * d);
  const double expected = d;
  // Symmetric, and both floors are in one component.
  EXPECT_NEAR(g.geodesic_distance(B, A), expected, 2e-3);
  const auto a = g.nearest_node(A), b = g.nearest_node(B);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(g.components()[*a], g.components()[*b]);
  // The upper-floor node beside the opening is not connected to the stair below it.
  const auto beside = g.nearest_node(Vec3(4.05, 2.25, 3.0));
  ASSERT_TRUE(beside);
  for (const auto& [n, len] : g.neighbours(*beside)) EXPECT_NEAR(g.position(n).z(), 3.0, 0.2 + 1e-6);
}

TEST(NavGraph, EveryGeneratedStairConnectsItsFloors) {
  BuildingConfig cfg;
  cfg.num_floors = 3;
  const Building b = generate_building(cfg, 9);
  const RayTracer tracer(b.scene);
  const Agent agent(tracer);
  NavGraphConfig gc;
  gc.resolution_m = 0.2;
  const NavGraph g(agent, gc);
  for (const StairInfo& st : b.stairs) {
    const double d = g.geodesic_distance(st.path.front(), st.path.back());
    ASSERT_TRUE(std::isfinite(d)) << to_string(st.kind);
    EXPECT_GE(d, (st.path.back() - st.path.front()).norm() - 0.3);
    double along = 0;
    for (size_t i = 1; i < st.path.size(); ++i) along += (st.path[i] - st.path[i - 1]).norm();
    EXPECT_LE(d, along + 2.5) << to_string(st.kind);
  }
}

}  // namespace
}  // namespace travexplorer::sim
