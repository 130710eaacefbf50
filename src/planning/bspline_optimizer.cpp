#include "travexplorer/planning/bspline_optimizer.hpp"

#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <Eigen/CholmodSupport>
#include <Eigen/SparseCore>

#include "travexplorer/core/internal/validation_text.hpp"
#include "travexplorer/map/esdf.hpp"

namespace travexplorer {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

using internal::format_number;

Validation bad(const std::string& field, const std::string& message) {
  return ConfigIssue{"BSplineOptimizer." + field, message};
}

Validation positive(const char* field, double v) { return internal::require_positive("BSplineOptimizer", field, v); }

bool finite(const Vec3& v) { return v.allFinite(); }

double horizontal_norm(const Vec3& v) { return std::hypot(v.x(), v.y()); }

/// Arc length s(t) of a trapezoidal speed profile (polynomial in t per phase):
/// u0 -> peak with acceleration a, cruise at peak, peak -> u1 with -a.
struct SpeedProfile {
  double u0 = 0, u1 = 0, peak = 0, a = 1, t1 = 0, t2 = 0, t3 = 0, d1 = 0, d2 = 0;

  SpeedProfile(double length, double start, double cruise, double end, double accel) : a(accel) {
    u0 = std::min(start, cruise);
    u1 = std::min(end, cruise);
    peak = cruise;
    double acc_len = (peak * peak - u0 * u0) / (2 * a), dec_len = (peak * peak - u1 * u1) / (2 * a);
    if (acc_len + dec_len > length) {
      peak = std::sqrt(std::max(0.0, (2 * a * length + u0 * u0 + u1 * u1) / 2));
      if (peak < std::max(u0, u1)) {  // cannot reach the end speed: accelerate or brake throughout
        peak = std::max(u0, u1);
      }
      acc_len = std::max(0.0, (peak * peak - u0 * u0) / (2 * a));
      dec_len = std::max(0.0, length - acc_len);
      if (peak > 0) dec_len = std::min(dec_len, (peak * peak - u1 * u1) / (2 * a));
    }
    const double cruise_len = std::max(0.0, length - acc_len - dec_len);
    t1 = (peak - u0) / a;
    t2 = t1 + (peak > 1e-9 ? cruise_len / peak : 0.0);
    t3 = t2 + (peak - u1) / a;
    d1 = acc_len;
    d2 = acc_len + cruise_len;
    if (t3 <= 1e-9) t3 = 1e-9;
  }
  [[nodiscard]] double duration() const { return t3; }
  [[nodiscard]] double s(double t) const {
    if (t <= t1) return u0 * t + 0.5 * a * t * t;
    if (t <= t2) return d1 + peak * (t - t1);
    const double tau = std::min(t, t3) - t2;
    return d2 + peak * tau - 0.5 * a * tau * tau;
  }
  [[nodiscard]] double speed(double t) const {
    if (t <= t1) return u0 + a * t;
    if (t <= t2) return peak;
    return std::max(0.0, peak - a * (std::min(t, t3) - t2));
  }
  [[nodiscard]] double accel(double t) const {
    if (t < t1) return a;
    if (t <= t2) return 0.0;
    return -a;
  }
};

}  // namespace

// ---------------------------------------------------------------- distance field

EsdfDistanceField::EsdfDistanceField(const Esdf& esdf)
    : esdf_(&esdf), z_offset_m_(-0.5 * esdf.geometry().resolution_m()) {}
EsdfDistanceField::EsdfDistanceField(const Esdf& esdf, double z_offset_m) : esdf_(&esdf), z_offset_m_(z_offset_m) {}

double EsdfDistanceField::distance_m(const Vec3& p, Vec3* gradient) const {
  return esdf_->distance_m(Vec3(p.x(), p.y(), p.z() + z_offset_m_), gradient);
}

// ---------------------------------------------------------------- trajectory

double BSplineTrajectory::duration_s() const {
  if (empty()) return 0.0;
  return double(control_points.size() - 3) * knot_span_s;
}

namespace {
/// Segment index and local parameter u in [0, 1] of time t.
void locate(const BSplineTrajectory& b, double t, size_t& j, double& u) {
  const size_t segments = b.control_points.size() - 3;
  double x = std::clamp(t / b.knot_span_s, 0.0, double(segments));
  j = std::min(size_t(x), segments - 1);
  u = x - double(j);
}
}  // namespace

Vec3 BSplineTrajectory::position(double t) const {
  TRAVEXPLORER_ASSERT(!empty(), "empty trajectory");
  size_t j;
  double u;
  locate(*this, t, j, u);
  const double u2 = u * u, u3 = u2 * u;
  const double b0 = (1 - 3 * u + 3 * u2 - u3) / 6, b1 = (4 - 6 * u2 + 3 * u3) / 6,
               b2 = (1 + 3 * u + 3 * u2 - 3 * u3) / 6, b3 = u3 / 6;
  const auto& Q = control_points;
  return b0 * Q[j] + b1 * Q[j + 1] + b2 * Q[j + 2] + b3 * Q[j + 3];
}

Vec3 BSplineTrajectory::velocity(double t) const {
  TRAVEXPLORER_ASSERT(!empty(), "empty trajectory");
  size_t j;
  double u;
  locate(*this, t, j, u);
  const double u2 = u * u;
  const double b0 = (-3 + 6 * u - 3 * u2) / 6, b1 = (-12 * u + 9 * u2) / 6, b2 = (3 + 6 * u - 9 * u2) / 6,
               b3 = 3 * u2 / 6;
  const auto& Q = control_points;
  return (b0 * Q[j] + b1 * Q[j + 1] + b2 * Q[j + 2] + b3 * Q[j + 3]) / knot_span_s;
}

Vec3 BSplineTrajectory::acceleration(double t) const {
  TRAVEXPLORER_ASSERT(!empty(), "empty trajectory");
  size_t j;
  double u;
  locate(*this, t, j, u);
  const double b0 = 1 - u, b1 = -2 + 3 * u, b2 = 1 - 3 * u, b3 = u;
  const auto& Q = control_points;
  return (b0 * Q[j] + b1 * Q[j + 1] + b2 * Q[j + 2] + b3 * Q[j + 3]) / (knot_span_s * knot_span_s);
}

double BSplineTrajectory::max_control_speed_mps() const {
  double m = 0;
  for (size_t i = 0; i + 1 < control_points.size(); ++i)
    m = std::max(m, (control_points[i + 1] - control_points[i]).norm() / knot_span_s);
  return m;
}

double BSplineTrajectory::max_control_acceleration_mps2() const {
  double m = 0;
  for (size_t i = 0; i + 2 < control_points.size(); ++i)
    m = std::max(m, (control_points[i + 2] - 2 * control_points[i + 1] + control_points[i]).norm() /
                        (knot_span_s * knot_span_s));
  return m;
}

double BSplineTrajectory::max_yaw_rate_radps(int samples, double min_speed_mps) const {
  if (empty() || samples < 2) return 0.0;
  const double T = duration_s();
  double m = 0;
  for (int k = 0; k <= samples; ++k) {
    const double t = T * k / samples;
    const Vec3 v = velocity(t), a = acceleration(t);
    const double s2 = v.x() * v.x() + v.y() * v.y();
    if (s2 < min_speed_mps * min_speed_mps) continue;
    m = std::max(m, std::abs(v.x() * a.y() - v.y() * a.x()) / s2);
  }
  return m;
}

// ---------------------------------------------------------------- config

Validation BSplineOptimizerConfig::validate() const {
  if (auto e = positive("lookahead_m", lookahead_m)) return e;
  if (auto e = positive("height_tolerance_m", height_tolerance_m)) return e;
  if (auto e = positive("control_point_spacing_m", control_point_spacing_m)) return e;
  if (auto e = positive("cruise_speed_mps", cruise_speed_mps)) return e;
  if (max_control_points < 7 || max_control_points > 1000)
    return bad("max_control_points", "must be in [7, 1000] (got " + std::to_string(max_control_points) + ")");
  if (auto e = positive("v_max_mps", v_max_mps)) return e;
  if (auto e = positive("a_max_mps2", a_max_mps2)) return e;
  if (auto e = positive("yaw_rate_max_radps", yaw_rate_max_radps)) return e;
  if (cruise_speed_mps > v_max_mps)
    return bad("cruise_speed_mps",
               "must be <= v_max_mps (got " + format_number(cruise_speed_mps) + " > " + format_number(v_max_mps) + ")");
  if (!(d_min_m >= 0.0) || !std::isfinite(d_min_m))
    return bad("d_min_m", "must be >= 0 (got " + format_number(d_min_m) + ")");
  for (auto [name, v] : {std::pair{"lambda_smooth", lambda_smooth}, std::pair{"lambda_obstacle", lambda_obstacle},
                         std::pair{"lambda_feasibility", lambda_feasibility}}) {
    if (!(v >= 0.0) || !std::isfinite(v)) return bad(name, "must be >= 0 (got " + format_number(v) + ")");
  }
  if (max_iterations < 1) return bad("max_iterations", "must be >= 1 (got " + std::to_string(max_iterations) + ")");
  if (!(time_budget_s > 0.0))  // +inf: no wall clock (the iteration limit bounds L-BFGS)
    return ConfigIssue{"BSplineOptimizer.time_budget_s", "must be > 0, or +inf for no wall clock"};
  if (max_reallocations < 0)
    return bad("max_reallocations", "must be >= 0 (got " + std::to_string(max_reallocations) + ")");
  return std::nullopt;
}

const char* to_string(BSplineStatus status) {
  switch (status) {
    case BSplineStatus::Ok: return "ok";
    case BSplineStatus::TooShort: return "too_short";
    case BSplineStatus::Infeasible: return "infeasible";
  }
  return "?";
}

// ---------------------------------------------------------------- solver state

struct BSplineOptimizer::Solver {
  // Banded normal system of the fit.
  Eigen::SparseMatrix<double> normal;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>, Eigen::Lower> cholmod;
  Eigen::MatrixXd rhs, solution;
  std::vector<double> band;  // 3 diagonals (0, 1, 2) per row
  // NLopt, cached per dimension.
  nlopt_opt opt = nullptr;
  unsigned dim = 0;
  std::vector<double> x;
  // Objective state.
  const BSplineOptimizer* self = nullptr;
  const DistanceField* field = nullptr;
  std::vector<Vec3> Q, Q0, grad, normal_xy;
  bool lateral = true;
  double dt = 0;
  int evaluations = 0;

  ~Solver() {
    if (opt != nullptr) nlopt_destroy(opt);
  }
};

BSplineOptimizer::BSplineOptimizer(const Config& config) : config_(config), solver_(std::make_unique<Solver>()) {
  ensure_valid(config_);
}
BSplineOptimizer::~BSplineOptimizer() = default;
BSplineOptimizer::BSplineOptimizer(BSplineOptimizer&&) noexcept = default;
BSplineOptimizer& BSplineOptimizer::operator=(BSplineOptimizer&&) noexcept = default;

// ---------------------------------------------------------------- cost (EGO-Planner terms)

BSplineCostTerms BSplineOptimizer::cost(std::span<const Vec3> Q, double dt, const DistanceField& field,
                                        std::vector<Vec3>* gradient) const {
  TRAVEXPLORER_ASSERT(Q.size() >= 4 && dt > 0.0, "cost needs >= 4 control points and dt > 0");
  const size_t n = Q.size();
  if (gradient != nullptr) gradient->assign(n, Vec3::Zero());
  BSplineCostTerms c;
  const double inv_dt = 1.0 / dt, inv_dt2 = inv_dt * inv_dt, inv_dt3 = inv_dt2 * inv_dt;
  const double ls = config_.lambda_smooth, lo = config_.lambda_obstacle, lf = config_.lambda_feasibility;
  // J_s: squared jerk control points j_i = (a_{i+1} - a_i) / dt, i = 0..N-3.
  for (size_t i = 0; i + 3 < n; ++i) {
    const Vec3 j = (Q[i + 3] - 3.0 * Q[i + 2] + 3.0 * Q[i + 1] - Q[i]) * inv_dt3;
    c.smoothness += j.squaredNorm();
    if (gradient != nullptr) {
      const Vec3 g = (2.0 * ls * inv_dt3) * j;
      (*gradient)[i + 3] += g;
      (*gradient)[i + 2] -= 3.0 * g;
      (*gradient)[i + 1] += 3.0 * g;
      (*gradient)[i] -= g;
    }
  }
  // J_o: F_obs(d(Q_i)) = max(d_min^2 - d^2, 0), i = 0..N.
  const double dmin2 = config_.d_min_m * config_.d_min_m;
  c.min_clearance_m = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < n; ++i) {
    Vec3 gd = Vec3::Zero();
    const double d = field.distance_m(Q[i], gradient != nullptr ? &gd : nullptr);
    c.min_clearance_m = std::min(c.min_clearance_m, d);
    if (d * d < dmin2) {
      c.obstacle += dmin2 - d * d;
      if (gradient != nullptr) (*gradient)[i] -= (2.0 * lo * d) * gd;
    }
  }
  // J_f: F_lim(||v_i||, v_max), i = 0..N-1, and F_lim(||a_i||, a_max), i = 0..N-2.
  const double vmax2 = config_.v_max_mps * config_.v_max_mps, amax2 = config_.a_max_mps2 * config_.a_max_mps2;
  for (size_t i = 0; i + 1 < n; ++i) {
    const Vec3 v = (Q[i + 1] - Q[i]) * inv_dt;
    const double excess = v.squaredNorm() - vmax2;
    if (excess > 0.0) {
      c.feasibility += excess;
      if (gradient != nullptr) {
        const Vec3 g = (2.0 * lf * inv_dt) * v;
        (*gradient)[i + 1] += g;
        (*gradient)[i] -= g;
      }
    }
  }
  for (size_t i = 0; i + 2 < n; ++i) {
    const Vec3 a = (Q[i + 2] - 2.0 * Q[i + 1] + Q[i]) * inv_dt2;
    const double excess = a.squaredNorm() - amax2;
    if (excess > 0.0) {
      c.feasibility += excess;
      if (gradient != nullptr) {
        const Vec3 g = (2.0 * lf * inv_dt2) * a;
        (*gradient)[i + 2] += g;
        (*gradient)[i + 1] -= 2.0 * g;
        (*gradient)[i] += g;
      }
    }
  }
  c.total = ls * c.smoothness + lo * c.obstacle + lf * c.feasibility;
  return c;
}

void BSplineOptimizer::project_horizontal(std::vector<Vec3>& gradient) {
  for (Vec3& g : gradient) g.z() = 0.0;  // P_xy = diag(1, 1, 0)
}

// ---------------------------------------------------------------- local target

namespace {
size_t nearest_horizontal(std::span<const Vec3> path, const Vec3& p) {
  size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < path.size(); ++i) {
    const double d = std::hypot(path[i].x() - p.x(), path[i].y() - p.y()) + 0.5 * std::abs(path[i].z() - p.z());
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}
}  // namespace

size_t BSplineOptimizer::select_target(std::span<const Vec3> path, const Vec3& position) const {
  const size_t i0 = nearest_horizontal(path, position);
  if (i0 + 1 >= path.size()) return path.size() - 1;
  // Farthest point within the look-ahead (horizontal arc from x_s through Gamma).
  size_t far = i0 + 1;
  double arc = horizontal_norm(path[i0 + 1] - position);
  for (size_t i = i0 + 2; i < path.size(); ++i) {
    arc += horizontal_norm(path[i] - path[i - 1]);
    if (arc > config_.lookahead_m) break;
    far = i;
  }
  // Move back until the linear height of Eq. z_i stays within tolerance of Gamma.
  thread_local std::vector<double> sigma;
  sigma.assign(far - i0 + 1, 0.0);
  sigma[1] = horizontal_norm(path[i0 + 1] - position);
  for (size_t i = i0 + 2; i <= far; ++i) sigma[i - i0] = sigma[i - 1 - i0] + horizontal_norm(path[i] - path[i - 1]);
  for (size_t g = far; g > i0 + 1; --g) {
    const double sk = sigma[g - i0];
    if (sk <= 1e-9) continue;
    bool ok = true;
    for (size_t i = i0 + 1; i < g && ok; ++i) {
      const double z = position.z() + sigma[i - i0] / sk * (path[g].z() - position.z());
      ok = std::abs(z - path[i].z()) <= config_.height_tolerance_m;
    }
    if (ok) return g;
  }
  return i0 + 1;
}

// ---------------------------------------------------------------- least-squares fit

void BSplineOptimizer::fit(std::span<const Vec3> samples, double dt, const Vec3& start_velocity,
                           const Vec3& start_acceleration, const Vec3& end_velocity, BSplineTrajectory& out) {
  TRAVEXPLORER_ASSERT(samples.size() >= 2 && dt > 0.0, "fit needs >= 2 samples and dt > 0");
  Solver& s = *solver_;
  const size_t K = samples.size() - 1, M = K + 3;
  // Accumulate A^T W A (pentadiagonal, lower band kept) and A^T W b.
  s.band.assign(3 * M, 0.0);
  s.rhs.setZero(Eigen::Index(M), 3);
  auto add_row = [&](size_t c0, const double(&coef)[3], const Vec3& b, double w) {
    for (int p = 0; p < 3; ++p) {
      if (coef[p] == 0.0) continue;
      for (int q = 0; q <= p; ++q) {
        if (coef[q] == 0.0) continue;
        s.band[3 * (c0 + p) + (p - q)] += w * coef[p] * coef[q];
      }
      for (int a = 0; a < 3; ++a) s.rhs(Eigen::Index(c0 + p), a) += w * coef[p] * b[a];
    }
  };
  constexpr double kPos[3] = {1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0};
  constexpr double kVel[3] = {-0.5, 0.0, 0.5};  // times dt
  constexpr double kAcc[3] = {1.0, -2.0, 1.0};  // times dt^2
  constexpr double kEndWeight = 100.0;          // boundary rows: squared weight 10^2
  for (size_t k = 0; k <= K; ++k) add_row(k, kPos, samples[k], (k == 0 || k == K) ? kEndWeight : 1.0);
  add_row(0, kVel, start_velocity * dt, kEndWeight);
  add_row(0, kAcc, start_acceleration * (dt * dt), kEndWeight);
  add_row(K, kVel, end_velocity * dt, kEndWeight);
  add_row(K, kAcc, Vec3::Zero(), kEndWeight);

  s.triplets.clear();
  for (size_t r = 0; r < M; ++r)
    for (size_t o = 0; o < 3 && o <= r; ++o)
      if (s.band[3 * r + o] != 0.0) s.triplets.emplace_back(Eigen::Index(r), Eigen::Index(r - o), s.band[3 * r + o]);
  s.normal.resize(Eigen::Index(M), Eigen::Index(M));
  s.normal.setFromTriplets(s.triplets.begin(), s.triplets.end());
  s.cholmod.compute(s.normal);
  out.control_points.resize(M);
  out.knot_span_s = dt;
  if (s.cholmod.info() == Eigen::Success) {
    s.solution = s.cholmod.solve(s.rhs);
  }
  bool ok = s.cholmod.info() == Eigen::Success && s.solution.allFinite();
  if (ok) {
    for (size_t i = 0; i < M; ++i) out.control_points[i] = s.solution.row(Eigen::Index(i)).transpose();
  } else {
    // Never happens for K >= 1 (the system is positive definite); keep a finite answer anyway.
    for (size_t i = 0; i < M; ++i) out.control_points[i] = samples[std::min(i == 0 ? 0 : i - 1, K)];
  }
}

// ---------------------------------------------------------------- optimize

namespace {
double objective(unsigned n, const double* x, double* grad, void* data) {
  auto& s = *static_cast<BSplineOptimizer::Solver*>(data);
  (void)n;
  const size_t N1 = s.Q.size();
  if (s.lateral) {
    for (size_t i = 3, k = 0; i + 3 < N1; ++i, ++k) s.Q[i] = s.Q0[i] + x[k] * s.normal_xy[i];
  } else {
    for (size_t i = 3, k = 0; i + 3 < N1; ++i, k += 2) {
      s.Q[i].x() = x[k];
      s.Q[i].y() = x[k + 1];
    }
  }
  ++s.evaluations;
  const BSplineCostTerms c = s.self->cost(s.Q, s.dt, *s.field, grad != nullptr ? &s.grad : nullptr);
  if (grad != nullptr) {
    BSplineOptimizer::project_horizontal(s.grad);  // P_xy
    if (s.lateral) {
      for (size_t i = 3, k = 0; i + 3 < N1; ++i, ++k) grad[k] = s.normal_xy[i].dot(s.grad[i]);
    } else {
      for (size_t i = 3, k = 0; i + 3 < N1; ++i, k += 2) {
        grad[k] = s.grad[i].x();
        grad[k + 1] = s.grad[i].y();
      }
    }
  }
  if (!std::isfinite(c.total)) return std::numeric_limits<double>::max();
  return c.total;
}
}  // namespace

double BSplineOptimizer::horizontal_arc_of(const Vec3& p) const {
  // Projection onto the polyline of the initial samples (on Gamma, one knot
  // span apart: smoother than Gamma's voxel steps), arc lengths sample_sigma_.
  double best = std::numeric_limits<double>::infinity(), arc = 0.0;
  for (size_t i = 1; i < samples_.size(); ++i) {
    const Vec3& a = samples_[i - 1];
    const double dx = samples_[i].x() - a.x(), dy = samples_[i].y() - a.y();
    const double len2 = dx * dx + dy * dy;
    const double f = len2 > 1e-18 ? std::clamp(((p.x() - a.x()) * dx + (p.y() - a.y()) * dy) / len2, 0.0, 1.0) : 0.0;
    const double ex = a.x() + f * dx - p.x(), ey = a.y() + f * dy - p.y();
    const double d2 = ex * ex + ey * ey;
    if (d2 < best) {
      best = d2;
      arc = sample_sigma_[i - 1] + f * (sample_sigma_[i] - sample_sigma_[i - 1]);
    }
  }
  return arc;
}

const BSplineResult& BSplineOptimizer::optimize(std::span<const Vec3> path, const MotionState& start,
                                                const DistanceField& field) {
  if (path.size() < 2)
    throw InputError("BSplineOptimizer.optimize: path: needs at least 2 points (got " + std::to_string(path.size()) +
                     ")");
  for (size_t i = 0; i < path.size(); ++i)
    if (!finite(path[i])) throw InputError("BSplineOptimizer.optimize: path[" + std::to_string(i) + "]: not finite");
  if (!finite(start.position)) throw InputError("BSplineOptimizer.optimize: start.position: not finite");
  if (!finite(start.velocity)) throw InputError("BSplineOptimizer.optimize: start.velocity: not finite");
  if (!finite(start.acceleration)) throw InputError("BSplineOptimizer.optimize: start.acceleration: not finite");

  const auto t0 = Clock::now();
  BSplineResult& r = result_;
  r.status = BSplineStatus::TooShort;
  r.evaluations = 0;
  r.reallocations = 0;
  r.fit_ms = r.optimize_ms = 0.0;
  r.cost_initial = r.cost_final = BSplineCostTerms{};
  r.initial.control_points.clear();
  r.trajectory.control_points.clear();

  // Local target x_g and the polyline x_s, Gamma[i0+1..g].
  const size_t g = select_target(path, start.position);
  const size_t i0 = std::min(nearest_horizontal(path, start.position), g);
  r.target_index = g;
  r.local_target = path[g];
  polyline_.clear();
  polyline_.push_back(start.position);
  for (size_t i = i0 + 1; i <= g; ++i) polyline_.push_back(path[i]);
  sigma_.assign(polyline_.size(), 0.0);
  for (size_t i = 1; i < polyline_.size(); ++i)
    sigma_[i] = sigma_[i - 1] + horizontal_norm(polyline_[i] - polyline_[i - 1]);
  const double sigma_K = sigma_.back();
  if (sigma_K < 0.5 * config_.control_point_spacing_m) {
    r.fit_ms = ms_since(t0);
    return r;
  }

  // Time allocation: trapezoidal arc-length profile s(t) (polynomial per
  // phase) from the current speed along Gamma, to rest at Gamma's end.
  const Vec3 first_dir = [&] {
    for (size_t i = 1; i < polyline_.size(); ++i) {
      Vec3 d = polyline_[i] - polyline_[0];
      d.z() = 0;
      if (d.norm() > 1e-6) return Vec3(d.normalized());
    }
    return Vec3(1, 0, 0);
  }();
  const Vec3 last_dir = [&] {
    for (size_t i = polyline_.size() - 1; i > 0; --i) {
      Vec3 d = polyline_.back() - polyline_[i - 1];
      d.z() = 0;
      if (d.norm() > 1e-6) return Vec3(d.normalized());
    }
    return Vec3(first_dir);  // an explicit copy: a fixed-size vector has no move
  }();
  Vec3 v_s = start.velocity;
  v_s.z() = 0;
  const double u0 = std::clamp(v_s.dot(first_dir), 0.0, config_.cruise_speed_mps);
  const bool path_end = g + 1 == path.size();
  const double u1 = path_end ? 0.0 : config_.cruise_speed_mps;
  const SpeedProfile profile(sigma_K, u0, config_.cruise_speed_mps, u1, 0.5 * config_.a_max_mps2);
  const double T = profile.duration();
  const double dt_nominal = config_.control_point_spacing_m / config_.cruise_speed_mps;
  size_t K = size_t(std::ceil(T / dt_nominal));
  K = std::clamp<size_t>(K, 4, size_t(config_.max_control_points) - 3);
  const double dt = T / double(K);

  // Samples: horizontal position at arc s(t_k) along the polyline, height by
  // Eq. z_i = z_s + (sigma_i / sigma_K)(z_g - z_s).
  const double z_s = start.position.z(), z_g = path[g].z();
  const double slope = (z_g - z_s) / sigma_K;
  samples_.resize(K + 1);
  sample_sigma_.resize(K + 1);
  size_t seg = 1;
  for (size_t k = 0; k <= K; ++k) {
    const double sk = std::clamp(profile.s(double(k) * dt), 0.0, sigma_K);
    while (seg + 1 < polyline_.size() && sigma_[seg] < sk) ++seg;
    const double len = sigma_[seg] - sigma_[seg - 1];
    const double f = len > 1e-12 ? std::clamp((sk - sigma_[seg - 1]) / len, 0.0, 1.0) : 1.0;
    Vec3 p = polyline_[seg - 1] + f * (polyline_[seg] - polyline_[seg - 1]);
    p.z() = z_s + sk / sigma_K * (z_g - z_s);
    samples_[k] = p;
    sample_sigma_[k] = sk;
  }
  samples_.back() = Vec3(path[g].x(), path[g].y(), z_g);
  sample_sigma_.back() = sigma_K;
  Vec3 vel0(v_s.x(), v_s.y(), slope * u0);
  Vec3 acc0 = start.acceleration;
  acc0.z() = slope * profile.accel(0.0);
  const Vec3 vel1 = last_dir * u1 + Vec3(0, 0, slope * u1);
  fit(samples_, dt, vel0, acc0, vel1, r.initial);
  r.fit_ms = ms_since(t0);

  // L-BFGS on the horizontal components of Q_3..Q_{N-3} (the first and last
  // three control points hold the boundary states).
  const auto t1 = Clock::now();
  Solver& s = *solver_;
  s.self = this;
  s.field = &field;
  s.dt = dt;
  s.evaluations = 0;
  s.Q = r.initial.control_points;
  r.cost_initial = cost(s.Q, dt, field, nullptr);
  const size_t N1 = s.Q.size();
  s.lateral = config_.lateral_only;
  s.Q0 = s.Q;
  s.normal_xy.assign(N1, Vec3::Zero());
  for (size_t i = 1; i + 1 < N1; ++i) {
    Vec3 t = s.Q0[i + 1] - s.Q0[i - 1];
    t.z() = 0;
    if (t.norm() < 1e-9) t = first_dir;
    t.normalize();
    s.normal_xy[i] = Vec3(-t.y(), t.x(), 0.0);
  }
  const unsigned dim = unsigned((s.lateral ? 1 : 2) * (N1 - 6));
  if (dim > 0) {
    if (s.opt == nullptr || s.dim != dim) {
      if (s.opt != nullptr) nlopt_destroy(s.opt);
      s.opt = nlopt_create(NLOPT_LD_LBFGS, dim);
      s.dim = dim;
      nlopt_set_vector_storage(s.opt, 16);
    }
    nlopt_set_min_objective(s.opt, &objective, &s);
    nlopt_set_maxeval(s.opt, config_.max_iterations);
    if (std::isfinite(config_.time_budget_s)) nlopt_set_maxtime(s.opt, config_.time_budget_s);
    nlopt_set_ftol_rel(s.opt, 1e-6);
    nlopt_set_xtol_abs1(s.opt, 1e-5);
    s.x.resize(dim);
    if (s.lateral) {
      std::fill(s.x.begin(), s.x.end(), 0.0);
    } else {
      for (size_t i = 3, k = 0; i + 3 < N1; ++i, k += 2) {
        s.x[k] = s.Q[i].x();
        s.x[k + 1] = s.Q[i].y();
      }
    }
    double f = 0.0;
    const nlopt_result status = nlopt_optimize(s.opt, s.x.data(), &f);
    bool accept = status > 0 || status == NLOPT_ROUNDOFF_LIMITED;
    for (double v : s.x) accept = accept && std::isfinite(v);
    s.Q = r.initial.control_points;
    if (accept) {
      (void)objective(dim, s.x.data(), nullptr, &s);
      --s.evaluations;
      if (!(cost(s.Q, dt, field, nullptr).total <= r.cost_initial.total)) s.Q = r.initial.control_points;
    }
  }
  r.evaluations = s.evaluations;
  if (!s.lateral) {
    // The projected gradient never moves z, but the horizontal components may
    // slide along the segment; re-evaluate Eq. z_i at each free control point's
    // horizontal arc length so the height stays a function of the horizontal
    // position, as on Gamma.
    for (size_t i = 3; i + 3 < N1; ++i) {
      const double sigma_i = horizontal_arc_of(s.Q[i]);
      s.Q[i].z() = z_s + std::clamp(sigma_i, 0.0, sigma_K) / sigma_K * (z_g - z_s);
    }
  }
  r.trajectory.control_points = s.Q;
  r.trajectory.knot_span_s = dt;
  r.cost_final = cost(r.trajectory.control_points, dt, field, nullptr);

  // Feasibility: velocity and acceleration control points (convex hull),
  // yaw rate sampled; violations re-allocate time by scaling dt.
  r.status = BSplineStatus::Infeasible;
  for (int attempt = 0; attempt <= config_.max_reallocations; ++attempt) {
    const double rv = r.trajectory.max_control_speed_mps() / config_.v_max_mps;
    const double ra = std::sqrt(r.trajectory.max_control_acceleration_mps2() / config_.a_max_mps2);
    // Yaw rate where the body is actually moving (>= half the cruise speed):
    // slower, the robot turns in place within the yaw-rate limit (tracker).
    const double rw = r.trajectory.max_yaw_rate_radps(200, 0.5 * config_.cruise_speed_mps) / config_.yaw_rate_max_radps;
    const double ratio = std::max({rv, ra, rw});
    if (ratio <= 1.0) {
      r.status = BSplineStatus::Ok;
      break;
    }
    if (attempt == config_.max_reallocations) break;
    r.trajectory.knot_span_s *= ratio * 1.01;
    ++r.reallocations;
  }
  r.optimize_ms = ms_since(t1);
  return r;
}

}  // namespace travexplorer
