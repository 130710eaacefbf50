// Local B-spline trajectory optimisation (Sec. V-D): one BSplineOptimizer
// call (target selection, Eq. z_i initial segment, CHOLMOD fit, L-BFGS,
// feasibility and re-allocation) on a ~20-30-control-point segment, with the
// jerk cost J_s and the minimum clearance of the trajectory before (the
// least-squares fit of the initial segment) and after, as counters.
//
// FROZEN SETTINGS -- do not change, results are compared across commits:
// BSplineOptimizerConfig defaults; the robot at rest at the path's start.
// Arg 0 (analytic): a corridor |y| < 0.6 m (distance to the nearer wall), a
// 2.5 m stair-like path along +x at y = 0.4/0.45 m (zig-zag of one voxel
// every three), rising one 0.05 m voxel every two.
// Arg 1 (Esdf): straight_stair(10) of the test worlds, r = 0.05 m, its two
// side walls (|y| in [0.5, 0.6]) inflated with the default InflatorConfig,
// Esdf (cap 1 m) over the flight; the path climbs the flight from x = 0.025
// to x = 2.525 m at y = 0.25/0.30 m (same zig-zag), at the support-voxel tops
// of the treads. Counters: J_s (all axes; z is never optimised) and its
// horizontal part jerk_xy (what the optimiser can change).
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <vector>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/planning/bspline_optimizer.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

class CorridorField final : public DistanceField {
 public:
  double distance_m(const Vec3& p, Vec3* g) const override {
    if (g != nullptr) *g = Vec3(0, p.y() >= 0 ? -1.0 : 1.0, 0);
    return 0.6 - std::abs(p.y());
  }
};

std::vector<Vec3> corridor_path() {
  std::vector<Vec3> path;
  for (int i = 0; i <= 50; ++i) path.emplace_back(0.05 * i, 0.4 + ((i / 3) % 2 == 0 ? 0.0 : 0.05), 0.05 * (i / 2));
  return path;
}

struct StairScene {
  GridGeometry grid{0.05};
  IncrementalInflator inflator{InflatorConfig{}, grid};
  Esdf esdf{EsdfConfig{}, grid};
  std::vector<Vec3> path;
  StairScene() {
    const sim::BoxWorld world = sim::straight_stair(10);
    sim::BoxWorld walls;
    for (const auto& b : world.boxes)
      if (b.label == "wall") walls.boxes.push_back(b);
    esdf.update(inflator, inflator.inflate_full(walls.rasterize(grid)));
    for (int i = 0; i <= 50; ++i) {
      const double x = 0.05 * i + 0.025;
      const double y = 0.25 + ((i / 3) % 2 == 0 ? 0.0 : 0.05);
      // Support surface: the top of the voxel holding the highest tread surface below.
      double top = 0.0;
      for (const auto& b : world.boxes)
        if (b.label == "stairs" && x >= b.min.x() && x < b.max.x()) top = std::max(top, b.max.z());
      path.emplace_back(x, y, std::ceil(top / 0.05 - 1e-9) * 0.05);
    }
  }
};

double trajectory_clearance(const BSplineTrajectory& b, const DistanceField& f) {
  double m = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 200; ++k) m = std::min(m, f.distance_m(b.position(b.duration_s() * k / 200), nullptr));
  return m;
}

/// Sum of the squared horizontal jerk control points.
double jerk_xy(const BSplineTrajectory& b) {
  const auto& Q = b.control_points;
  const double dt3 = b.knot_span_s * b.knot_span_s * b.knot_span_s;
  double s = 0;
  for (size_t i = 0; i + 3 < Q.size(); ++i) {
    Vec3 j = (Q[i + 3] - 3.0 * Q[i + 2] + 3.0 * Q[i + 1] - Q[i]) / dt3;
    j.z() = 0;
    s += j.squaredNorm();
  }
  return s;
}

void BM_BSplineOptimize(benchmark::State& state) {
  const CorridorField corridor;
  static StairScene* stair = new StairScene();
  const EsdfDistanceField esdf_field(stair->esdf);
  const bool use_esdf = state.range(0) == 1;
  const std::vector<Vec3> path = use_esdf ? stair->path : corridor_path();
  const DistanceField& field = use_esdf ? static_cast<const DistanceField&>(esdf_field) : corridor;
  BSplineOptimizer opt;
  MotionState start;
  start.position = path.front();
  for (auto _ : state) {
    const BSplineResult& r = opt.optimize(path, start, field);
    benchmark::DoNotOptimize(r.trajectory.control_points.data());
  }
  const BSplineResult& r = opt.last_result();
  state.counters["ctrl_pts"] = double(r.trajectory.control_points.size());
  state.counters["evals"] = r.evaluations;
  state.counters["realloc"] = r.reallocations;
  state.counters["ok"] = r.status == BSplineStatus::Ok ? 1 : 0;
  state.counters["jerk_before"] = r.cost_initial.smoothness;
  state.counters["jerk_after"] = r.cost_final.smoothness;
  BSplineTrajectory at_fit_dt = r.trajectory;
  at_fit_dt.knot_span_s = r.initial.knot_span_s;  // the same time allocation as the fit
  state.counters["jerk_xy_before"] = jerk_xy(r.initial);
  state.counters["jerk_xy_after"] = jerk_xy(at_fit_dt);
  state.counters["clear_before_m"] = trajectory_clearance(r.initial, field);
  state.counters["clear_after_m"] = trajectory_clearance(r.trajectory, field);
}
BENCHMARK(BM_BSplineOptimize)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(9)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace travexplorer

BENCHMARK_MAIN();
