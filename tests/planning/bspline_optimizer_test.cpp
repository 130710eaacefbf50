// BSplineOptimizer (Sec. V-D): analytic gradients of J_s, J_o, J_f against
// central finite differences, the P_xy projection, the height profile on a
// stair path with lower jerk and higher clearance, the limits after time
// re-allocation, the CHOLMOD least-squares fit, bad input and finite output.
#include "travexplorer/planning/bspline_optimizer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "travexplorer/core/voxel_grid.hpp"
#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"

namespace travexplorer {
namespace {

/// Distance to a vertical cylinder of radius r around (cx, cy): smooth off the axis.
class CylinderField final : public DistanceField {
 public:
  CylinderField(double cx, double cy, double r) : cx_(cx), cy_(cy), r_(r) {}
  double distance_m(const Vec3& p, Vec3* g) const override {
    const double dx = p.x() - cx_, dy = p.y() - cy_, n = std::hypot(dx, dy);
    if (g != nullptr) *g = Vec3(dx / n, dy / n, 0.0);
    return n - r_;
  }

 private:
  double cx_, cy_, r_;
};

/// A corridor |y| < half_width between two walls (distance to the nearer wall).
class CorridorField final : public DistanceField {
 public:
  explicit CorridorField(double half_width) : w_(half_width) {}
  double distance_m(const Vec3& p, Vec3* g) const override {
    if (g != nullptr) *g = Vec3(0, p.y() >= 0 ? -1.0 : 1.0, 0);
    return w_ - std::abs(p.y());
  }

 private:
  double w_;
};

/// Free space everywhere.
class FreeField final : public DistanceField {
 public:
  double distance_m(const Vec3&, Vec3* g) const override {
    if (g != nullptr) g->setZero();
    return 10.0;
  }
};

/// A broken field: NaN everywhere.
class NanField final : public DistanceField {
 public:
  double distance_m(const Vec3&, Vec3* g) const override {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (g != nullptr) *g = Vec3(nan, nan, nan);
    return nan;
  }
};

/// Relative error of the analytic gradient of `opt`'s J against central differences.
double gradient_error(const BSplineOptimizer& opt, std::vector<Vec3> Q, double dt, const DistanceField& f) {
  std::vector<Vec3> g;
  (void)opt.cost(Q, dt, f, &g);
  const double h = 1e-6;
  double num = 0, den = 0;
  for (size_t i = 0; i < Q.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const double q = Q[i][a];
      Q[i][a] = q + h;
      const double fp = opt.cost(Q, dt, f, nullptr).total;
      Q[i][a] = q - h;
      const double fm = opt.cost(Q, dt, f, nullptr).total;
      Q[i][a] = q;
      const double fd = (fp - fm) / (2 * h);
      num += (g[i][a] - fd) * (g[i][a] - fd);
      den += fd * fd;
    }
  }
  EXPECT_GT(den, 1e-6) << "the term must be active for the comparison to mean anything";
  return std::sqrt(num / den);
}

BSplineOptimizerConfig only(double ls, double lo, double lf) {
  BSplineOptimizerConfig c;
  c.lambda_smooth = ls;
  c.lambda_obstacle = lo;
  c.lambda_feasibility = lf;
  return c;
}

TEST(BSplineOptimizer, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(BSplineOptimizerConfig{}.validate().has_value());
  auto field_of = [](BSplineOptimizerConfig c) { return c.validate() ? c.validate()->field : std::string(); };
  BSplineOptimizerConfig c;
  c.v_max_mps = 0.0;
  EXPECT_EQ(field_of(c), "BSplineOptimizer.v_max_mps");
  EXPECT_THROW(BSplineOptimizer{c}, ConfigError);
  c = {};
  c.a_max_mps2 = -0.1;
  EXPECT_EQ(field_of(c), "BSplineOptimizer.a_max_mps2");
  c = {};
  c.yaw_rate_max_radps = 0.0;
  EXPECT_EQ(field_of(c), "BSplineOptimizer.yaw_rate_max_radps");
  c = {};
  c.yaw_rate_max_radps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(field_of(c), "BSplineOptimizer.yaw_rate_max_radps");
  c = {};
  c.cruise_speed_mps = 1.5;
  EXPECT_EQ(field_of(c), "BSplineOptimizer.cruise_speed_mps");
  c = {};
  c.lambda_obstacle = -1;
  EXPECT_EQ(field_of(c), "BSplineOptimizer.lambda_obstacle");
  try {
    c = {};
    c.a_max_mps2 = 0;
    BSplineOptimizer o(c);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("BSplineOptimizer.a_max_mps2: must be > 0 (got 0)"), std::string::npos)
        << e.what();
  }
}

TEST(BSplineOptimizer, AnalyticGradientsMatchCentralDifferencesPerTerm) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double dt = 0.3;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Vec3> Q(20);
    // Smoothness: any control points.
    for (auto& q : Q) q = Vec3(u(rng), u(rng), u(rng));
    EXPECT_LT(gradient_error(BSplineOptimizer(only(1, 0, 0)), Q, dt, FreeField()), 1e-4) << "J_s, trial " << trial;
    // Obstacle: points between 0.05 and 0.45 m from a cylinder of radius 0.1 (d_min 0.5).
    BSplineOptimizerConfig co = only(0, 1, 0);
    co.d_min_m = 0.5;
    for (size_t i = 0; i < Q.size(); ++i) {
      const double ang = 3.0 * u(rng), rad = 0.15 + 0.2 * (1 + u(rng));
      Q[i] = Vec3(rad * std::cos(ang), rad * std::sin(ang), 0.3 * u(rng));
    }
    EXPECT_LT(gradient_error(BSplineOptimizer(co), Q, dt, CylinderField(0, 0, 0.1)), 1e-4) << "J_o, trial " << trial;
    // Feasibility: spread-out points, so velocities (~3 m/s) and accelerations exceed the limits.
    for (auto& q : Q) q = Vec3(u(rng), u(rng), 0.2 * u(rng));
    EXPECT_LT(gradient_error(BSplineOptimizer(only(0, 0, 1)), Q, dt, FreeField()), 1e-4) << "J_f, trial " << trial;
    // All three together at the default weights.
    EXPECT_LT(gradient_error(BSplineOptimizer(), Q, dt, CylinderField(0.05, 0.02, 0.05)), 1e-4) << "J, trial " << trial;
  }
}

TEST(BSplineOptimizer, ProjectedGradientHasNoHeightComponent) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> Q(15);
  for (auto& q : Q) q = Vec3(u(rng), u(rng), u(rng));
  BSplineOptimizer opt;
  std::vector<Vec3> g;
  (void)opt.cost(Q, 0.25, CylinderField(0, 0, 0.1), &g);
  const std::vector<Vec3> raw = g;
  double raw_z = 0;
  for (const Vec3& v : raw) raw_z += std::abs(v.z());
  ASSERT_GT(raw_z, 1e-3) << "the unprojected gradient has a height component";
  BSplineOptimizer::project_horizontal(g);
  for (size_t i = 0; i < g.size(); ++i) {
    EXPECT_EQ(g[i].z(), 0.0);
    EXPECT_EQ(g[i].x(), raw[i].x());
    EXPECT_EQ(g[i].y(), raw[i].y());
  }
}

TEST(BSplineOptimizer, LeastSquaresFitReproducesAStraightConstantSpeedLine) {
  BSplineOptimizer opt;
  const double dt = 0.4;
  const Vec3 v(0.5, 0.2, 0.1);
  std::vector<Vec3> samples;
  for (int k = 0; k <= 12; ++k) samples.push_back(Vec3(1, 2, 3) + v * (k * dt));
  BSplineTrajectory b;
  opt.fit(samples, dt, v, Vec3::Zero(), v, b);
  ASSERT_EQ(b.control_points.size(), samples.size() + 2);
  for (int k = 0; k <= 12; ++k) {
    EXPECT_LT((b.position(k * dt) - samples[k]).norm(), 1e-9) << k;
    EXPECT_LT((b.velocity(k * dt) - v).norm(), 1e-9) << k;
  }
  EXPECT_NEAR(b.duration_s(), 12 * dt, 1e-12);
}

/// A stair flight along +x in a corridor |y| < 0.6: support-surface points
/// every voxel (0.05 m), one voxel up every two, zig-zagging by a voxel near
/// the +y wall like an 8-connected graph path.
std::vector<Vec3> stair_path() {
  std::vector<Vec3> path;
  for (int i = 0; i <= 50; ++i) {
    const double x = 0.05 * i;
    const double y = 0.4 + ((i / 3) % 2 == 0 ? 0.0 : 0.05);
    const double z = 0.05 * (i / 2);
    path.emplace_back(x, y, z);
  }
  return path;
}

/// Height of the flight (along +x) at p's x: the path's heights
/// interpolated linearly in x.
double path_height_at(const std::vector<Vec3>& path, const Vec3& p) {
  if (p.x() <= path.front().x()) return path.front().z();
  for (size_t i = 1; i < path.size(); ++i) {
    if (p.x() <= path[i].x()) {
      const double f = (p.x() - path[i - 1].x()) / (path[i].x() - path[i - 1].x());
      return path[i - 1].z() + f * (path[i].z() - path[i - 1].z());
    }
  }
  return path.back().z();
}

double min_clearance(const BSplineTrajectory& b, const DistanceField& f) {
  double m = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 400; ++k) m = std::min(m, f.distance_m(b.position(b.duration_s() * k / 400), nullptr));
  return m;
}

TEST(BSplineOptimizer, StairPathKeepsItsHeightProfileWhileJerkDropsAndClearanceRises) {
  const std::vector<Vec3> path = stair_path();
  const CorridorField field(0.6);
  BSplineOptimizer opt;
  MotionState start;
  start.position = path[0];
  const BSplineResult& r = opt.optimize(path, start, field);
  ASSERT_EQ(r.status, BSplineStatus::Ok) << to_string(r.status);
  ASSERT_EQ(r.target_index, path.size() - 1) << "the whole 2.5 m flight is one local segment";
  EXPECT_GE(r.trajectory.control_points.size(), 15u);
  EXPECT_GT(r.evaluations, 1);
  // Height: the boundary control points keep their z, and the trajectory stays
  // within one voxel of the path's height where it passes.
  ASSERT_EQ(r.initial.control_points.size(), r.trajectory.control_points.size());
  const size_t n = r.initial.control_points.size();
  for (size_t i : {size_t(0), size_t(1), size_t(2), n - 3, n - 2, n - 1})
    EXPECT_EQ(r.trajectory.control_points[i], r.initial.control_points[i]) << i;
  double max_dz = 0;
  for (int k = 0; k <= 300; ++k) {
    const Vec3 p = r.trajectory.position(r.trajectory.duration_s() * k / 300);
    max_dz = std::max(max_dz, std::abs(p.z() - path_height_at(path, p)));
  }
  EXPECT_LE(max_dz, 0.05) << "max |dz| to the path";
  // Jerk drops, clearance rises.
  EXPECT_LT(r.cost_final.smoothness, 0.5 * r.cost_initial.smoothness);
  EXPECT_LT(r.cost_final.total, r.cost_initial.total);
  const double c0 = min_clearance(r.initial, field), c1 = min_clearance(r.trajectory, field);
  EXPECT_GT(c1, c0 + 0.03) << "clearance " << c0 << " -> " << c1;
  EXPECT_GT(r.cost_final.min_clearance_m, r.cost_initial.min_clearance_m);
  // Ends where the path ends, starts where the robot stands.
  EXPECT_LT((r.trajectory.position(0) - path.front()).norm(), 0.02);
  EXPECT_LT((r.trajectory.position(r.trajectory.duration_s()) - path.back()).norm(), 0.02);
}

TEST(BSplineOptimizer, LimitsHoldAfterTimeReallocation) {
  // A sharp corner taken at full speed: the yaw rate (and the acceleration)
  // exceed the limits until the knot span is stretched.
  std::vector<Vec3> path;
  for (int i = 0; i <= 20; ++i) path.emplace_back(0.05 * i, 0, 0);
  for (int i = 1; i <= 20; ++i) path.emplace_back(1.0, 0.05 * i, 0);
  BSplineOptimizerConfig c;
  c.cruise_speed_mps = 1.0;
  c.control_point_spacing_m = 0.3;
  BSplineOptimizer opt(c);
  MotionState start;
  start.velocity = Vec3(1.0, 0, 0);
  const BSplineResult& r = opt.optimize(path, start, FreeField());
  ASSERT_EQ(r.status, BSplineStatus::Ok);
  EXPECT_GE(r.reallocations, 1);
  EXPECT_GT(r.trajectory.knot_span_s, r.initial.knot_span_s);
  EXPECT_LE(r.trajectory.max_control_speed_mps(), c.v_max_mps);
  EXPECT_LE(r.trajectory.max_control_acceleration_mps2(), c.a_max_mps2);
  EXPECT_LE(r.trajectory.max_yaw_rate_radps(200, 0.5 * c.cruise_speed_mps), c.yaw_rate_max_radps)
      << "yaw rate where the body moves at >= cruise / 2";
  // Dense samples of the curve itself (convex hull: never above the control-point bounds).
  const BSplineTrajectory& b = r.trajectory;
  for (int k = 0; k <= 500; ++k) {
    const double t = b.duration_s() * k / 500;
    EXPECT_LE(b.velocity(t).norm(), c.v_max_mps + 1e-9);
    EXPECT_LE(b.acceleration(t).norm(), c.a_max_mps2 + 1e-9);
  }
  // The same problem before re-allocation violated a limit.
  const double before = std::max({r.initial.max_control_speed_mps() / c.v_max_mps,
                                  std::sqrt(r.initial.max_control_acceleration_mps2() / c.a_max_mps2),
                                  r.initial.max_yaw_rate_radps(200, 0.5 * c.cruise_speed_mps) / c.yaw_rate_max_radps});
  EXPECT_GT(before, 1.0);
}

TEST(BSplineOptimizer, BadInputIsNamed) {
  BSplineOptimizer opt;
  const FreeField f;
  MotionState s;
  auto message = [&](std::vector<Vec3> path, const MotionState& st) {
    try {
      (void)opt.optimize(path, st, f);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({}, s).find("path: needs at least 2 points (got 0)"), std::string::npos);
  EXPECT_NE(message({Vec3(1, 0, 0)}, s).find("path: needs at least 2 points (got 1)"), std::string::npos);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message({Vec3(0, 0, 0), Vec3(nan, 0, 0)}, s).find("path[1]: not finite"), std::string::npos);
  MotionState bad = s;
  bad.position.y() = nan;
  EXPECT_NE(message({Vec3(0, 0, 0), Vec3(1, 0, 0)}, bad).find("start.position"), std::string::npos);
  bad = s;
  bad.velocity.x() = std::numeric_limits<double>::infinity();
  EXPECT_NE(message({Vec3(0, 0, 0), Vec3(1, 0, 0)}, bad).find("start.velocity"), std::string::npos);
  // Nothing left to optimise: the robot is at the end of the path.
  const BSplineResult& r = opt.optimize(std::vector<Vec3>{Vec3(0, 0, 0), Vec3(0.02, 0, 0)}, s, f);
  EXPECT_EQ(r.status, BSplineStatus::TooShort);
  EXPECT_TRUE(r.trajectory.empty());
}

TEST(BSplineOptimizer, NeverReturnsNonFiniteControlPoints) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  BSplineOptimizer opt;
  const CylinderField cyl(0.3, 0.1, 0.05);
  const NanField nan_field;
  int optimised = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<Vec3> path;
    const int n = 2 + trial % 30;
    Vec3 p(u(rng), u(rng), 0.1 * u(rng));
    for (int i = 0; i < n; ++i) {
      path.push_back(p);
      if (trial % 7 == 0 && i % 3 == 0) continue;  // duplicate points
      if (trial % 11 == 0)
        p.z() += 0.05;  // vertical stacks
      else
        p += Vec3(0.2 * u(rng), 0.2 * u(rng), 0.02 * u(rng));
    }
    MotionState s;
    s.position = path[0] + Vec3(0.1 * u(rng), 0.1 * u(rng), 0);
    s.velocity = Vec3(u(rng), u(rng), 0);
    s.acceleration = Vec3(u(rng), u(rng), 0);
    const DistanceField& f = trial % 5 == 0 ? static_cast<const DistanceField&>(nan_field) : cyl;
    const BSplineResult& r = opt.optimize(path, s, f);
    for (const Vec3& q : r.trajectory.control_points) ASSERT_TRUE(q.allFinite()) << "trial " << trial;
    for (const Vec3& q : r.initial.control_points) ASSERT_TRUE(q.allFinite()) << "trial " << trial;
    if (!r.trajectory.empty()) {
      ++optimised;
      EXPECT_TRUE(std::isfinite(r.trajectory.knot_span_s) && r.trajectory.knot_span_s > 0);
    }
  }
  EXPECT_GT(optimised, 30);
}

TEST(BSplineOptimizer, EsdfDistanceFieldQueriesSupportVoxelCentres) {
  // A wall of inflated voxels at x = 1.0 m: the adapter's distance equals the
  // Esdf's at the support-voxel centre half a voxel below the surface point.
  const GridGeometry grid(0.05);
  IncrementalInflator inflator(InflatorConfig{}, grid);
  std::vector<VoxelIndex> wall;
  for (int j = -10; j <= 10; ++j)
    for (int k = 0; k <= 20; ++k) wall.push_back({20, j, k});
  Esdf esdf(EsdfConfig{}, grid);
  esdf.update(inflator, inflator.inflate_full(wall));
  const EsdfDistanceField f(esdf);
  Vec3 g;
  const Vec3 p(0.6, 0.0, 0.05);
  EXPECT_DOUBLE_EQ(f.distance_m(p, &g), esdf.distance_m(Vec3(0.6, 0.0, 0.025), nullptr));
  EXPECT_LT(f.distance_m(p, nullptr), 1.0);
  EXPECT_LT(g.x(), 0.0) << "the distance falls toward the wall";
}

}  // namespace
}  // namespace travexplorer
