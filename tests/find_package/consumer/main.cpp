// A tiny robot-software stand-in that links the installed libraries. The core
// library is reached through the umbrella header alone, so a public header
// that needs something the package does not provide fails this build.
#include <cmath>
#include <cstdio>

#include <travexplorer/sim/box_world.hpp>
#include <travexplorer/sim/building_generator.hpp>
#include <travexplorer/sim/ray_tracer.hpp>
#include <travexplorer/travexplorer.hpp>

namespace tx = travexplorer;

namespace {

int fail(const char* what) {
  std::printf("consumer failed: %s\n", what);
  return 1;
}

}  // namespace

int main() {
  tx::BlockGrid<float> grid(0.0f);
  grid.at({1, 2, 3}) = 1.5f;
  if (grid.get({1, 2, 3}) != 1.5f) return fail("BlockGrid");

  // A 4-node cycle 0 -> 1 -> 2 -> 3 -> 0 of unit arcs among arcs of 9.
  tx::CostMatrix costs(4, 9);
  for (int i = 0; i < 4; ++i) costs(i, (i + 1) % 4) = 1;
  tx::AtspSolver solver;
  if (solver.solve(costs).length != 4) return fail("AtspSolver");

  // travexplorer::sim: a generated two-floor building has one staircase, and
  // a ray cast straight down onto its approach point (on the lower floor)
  // hits the floor 1 m below the origin (Embree through the exported target).
  tx::sim::BuildingConfig config;
  config.num_floors = 2;
  const tx::sim::Building building = tx::sim::generate_building(config, 7);
  if (building.stairs.size() != 1) return fail("generate_building: expected one staircase");
  const tx::Vec3 approach = building.stairs.front().path.front();
  const tx::sim::RayTracer tracer(building.scene);
  const auto hit = tracer.cast(approach + tx::Vec3(0, 0, 1.0), tx::Vec3(0, 0, -1), 0.0, 5.0);
  if (!hit || std::abs(hit->distance_m - 1.0) > 1e-3)
    return fail("RayTracer: the floor under the stair's approach point");

  // The analytic box world: straight down onto the first tread.
  const tx::sim::BoxWorld stair = tx::sim::straight_stair(10);
  const tx::Vec3 tread = stair.tread_tops.front().point;
  const double t = stair.raycast(tread + tx::Vec3(0, 0, 1.0), tx::Vec3(0, 0, -1), 5.0);
  if (std::abs(t - 1.0) > 1e-9) return fail("BoxWorld::raycast onto the first tread");

  std::printf("consumer ok (travexplorer %s, %zu triangles in the generated building)\n", tx::version(),
              building.scene.triangles().size());
  return 0;
}
