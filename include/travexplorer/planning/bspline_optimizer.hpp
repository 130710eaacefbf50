#pragma once
/// BSplineOptimizer: the local trajectory optimisation of Sec. V-D. A local
/// segment of the searched path Gamma (support-surface points, world metres)
/// from the robot state x_s to a look-ahead target x_g is initialised (height
/// by Eq. z_i = z_s + (sigma_i / sigma_K)(z_g - z_s)), fitted by a uniform
/// cubic B-spline (least squares, banded normal system solved by CHOLMOD),
/// and its horizontal control-point components minimise
/// J = lambda_s J_s + lambda_o J_o + lambda_f J_f (EGO-Planner's terms, the
/// gradient projected by P_xy = diag(1,1,0)) with NLopt's L-BFGS. A
/// feasibility check against v_max, a_max and the yaw-rate limit re-allocates
/// time (uniform knot-span scaling) when violated.

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"

namespace travexplorer {

class Esdf;

/// Distance to the nearest obstacle at a world point, with its gradient: the
/// d(Q) of J_o. Implementations must be const-thread-compatible.
class DistanceField {
 public:
  virtual ~DistanceField() = default;
  /// Distance (m) at p (finite); if `gradient` is non-null it receives d d / d p.
  [[nodiscard]] virtual double distance_m(const Vec3& p, Vec3* gradient) const = 0;
};

/// The explorer's Esdf as a DistanceField. Path points lie on the support
/// surface (top of the support voxel) while the Esdf lives on support-voxel
/// centres, so queries are shifted by `z_offset_m` (default: minus half a voxel).
class EsdfDistanceField final : public DistanceField {
 public:
  /// `esdf` must outlive this object.
  explicit EsdfDistanceField(const Esdf& esdf);
  EsdfDistanceField(const Esdf& esdf, double z_offset_m);
  [[nodiscard]] double distance_m(const Vec3& p, Vec3* gradient) const override;

 private:
  const Esdf* esdf_;
  double z_offset_m_;
};

/// Robot motion state at the start of the local segment (world frame).
struct MotionState {
  Vec3 position = Vec3::Zero();      ///< feet on the support surface, m
  Vec3 velocity = Vec3::Zero();      ///< m/s (z is ignored: the height follows Gamma)
  Vec3 acceleration = Vec3::Zero();  ///< m/s^2 (z ignored)
};

/// Uniform cubic B-spline p(t) = sum_i Q_i B_i(t), t in [0, duration].
/// Knot span dt; segment j (t in [j dt, (j+1) dt)) uses Q_j..Q_{j+3}.
struct BSplineTrajectory {
  std::vector<Vec3> control_points;  ///< Q_0..Q_N (N + 1 >= 4)
  double knot_span_s = 0.0;          ///< dt
  double start_time_s = 0.0;         ///< clock time of t = 0 (set by the caller)

  [[nodiscard]] bool empty() const { return control_points.size() < 4 || !(knot_span_s > 0.0); }
  /// (N - 2) dt.
  [[nodiscard]] double duration_s() const;
  /// Position at local time t (clamped to [0, duration]).
  [[nodiscard]] Vec3 position(double t_s) const;
  [[nodiscard]] Vec3 velocity(double t_s) const;
  [[nodiscard]] Vec3 acceleration(double t_s) const;
  /// Largest ||v_i|| / ||a_i|| over the velocity / acceleration control points
  /// (a bound of the curve's by the convex-hull property).
  [[nodiscard]] double max_control_speed_mps() const;
  [[nodiscard]] double max_control_acceleration_mps2() const;
  /// Largest |yaw rate| of the horizontal velocity direction over `samples`
  /// uniform samples, where the horizontal speed is >= min_speed_mps.
  [[nodiscard]] double max_yaw_rate_radps(int samples = 200, double min_speed_mps = 0.05) const;
};

/// BSplineOptimizer settings (limits: the paper's Go2 values; weights ours).
struct BSplineOptimizerConfig {
  double lookahead_m = 3.0;  ///< horizontal arc length from x_s to the local target x_g
  /// x_g is moved back along Gamma until every path point before it is within
  /// this height of the linear height interpolation (so Eq. z_i keeps Gamma's
  /// profile). 0.25 m, the inflator's min_height: on a real stair the linear
  /// height departs from the treads by up to a riser plus quantisation
  /// (0.17 + 0.05 m), which must not cut the segment at every tread, while a
  /// floor-to-stair kink of a storey's height still ends the segment.
  double height_tolerance_m = 0.25;
  double control_point_spacing_m = 0.2;  ///< nominal arc length per knot span at cruise speed
  double cruise_speed_mps = 0.5;         ///< initial time allocation
  int max_control_points = 40;           ///< the knot span grows to keep N + 1 at most this
  double v_max_mps = 1.0;                ///< Go2 (paper)
  double a_max_mps2 = 0.25;              ///< Go2 (paper)
  double yaw_rate_max_radps = 1.0;       ///< Go2 (paper); checked where the horizontal speed is >= cruise / 2
  double d_min_m = 0.3;                  ///< F_obs(d) = max(d_min^2 - d^2, 0); d is the distance to O_inf
  double lambda_smooth = 1.0;            ///< lambda_s
  double lambda_obstacle = 200.0;        ///< lambda_o
  double lambda_feasibility = 10.0;      ///< lambda_f
  /// true: each free control point moves along its horizontal normal to the
  /// initial control polygon (the P_xy-projected gradient restricted further
  /// to that normal), so points cannot slide along the segment and every
  /// height z_i stays where Eq. z_i put it. false: the literal P_xy update on
  /// (x, y), heights re-interpolated at each point's arc length afterwards.
  bool lateral_only = true;
  int max_iterations = 200;      ///< L-BFGS evaluations
  double time_budget_s = 0.005;  ///< L-BFGS wall-clock budget; +inf: none (iterations bound it)
  int max_reallocations = 3;     ///< time re-allocations after optimisation
  [[nodiscard]] Validation validate() const;
};

/// Outcome of one optimisation.
enum class BSplineStatus : uint8_t {
  Ok = 0,          ///< optimised and feasible (possibly after re-allocation)
  TooShort = 1,    ///< x_s is within one control spacing of Gamma's end: nothing to optimise
  Infeasible = 2,  ///< the limits still fail after max_reallocations
};
[[nodiscard]] const char* to_string(BSplineStatus status);

/// The cost terms of J (unweighted) and the minimum ESDF distance of the control points.
struct BSplineCostTerms {
  double smoothness = 0.0;   ///< J_s
  double obstacle = 0.0;     ///< J_o
  double feasibility = 0.0;  ///< J_f
  double total = 0.0;        ///< lambda-weighted sum
  double min_clearance_m = 0.0;
};

/// What optimize() produced. Buffers reused across calls.
struct BSplineResult {
  BSplineStatus status = BSplineStatus::TooShort;
  BSplineTrajectory initial;     ///< the least-squares fit of the initial segment
  BSplineTrajectory trajectory;  ///< optimised, re-allocated
  Vec3 local_target = Vec3::Zero();
  size_t target_index = 0;  ///< index of x_g in Gamma
  BSplineCostTerms cost_initial;
  BSplineCostTerms cost_final;  ///< of the optimised control points at the optimisation's knot span
  int evaluations = 0;          ///< cost evaluations by L-BFGS
  int reallocations = 0;
  double fit_ms = 0.0;
  double optimize_ms = 0.0;
};

/// Local B-spline optimiser. Not thread-safe; one per planner.
class BSplineOptimizer {
 public:
  using Config = BSplineOptimizerConfig;
  /// Throws ConfigError naming the bad field.
  explicit BSplineOptimizer(const Config& config = Config());
  ~BSplineOptimizer();
  BSplineOptimizer(BSplineOptimizer&&) noexcept;
  BSplineOptimizer& operator=(BSplineOptimizer&&) noexcept;

  /// Optimises the local segment of `path` (>= 2 finite points) from `start`.
  /// Throws InputError naming the field for a short path or non-finite input.
  /// Never returns non-finite control points.
  const BSplineResult& optimize(std::span<const Vec3> path, const MotionState& start, const DistanceField& field);

  /// J and its analytic gradient (unprojected, one Vec3 per control point)
  /// for control points Q at knot span dt (the first and last three points
  /// are included; optimize() keeps them fixed). Exposed for tests.
  [[nodiscard]] BSplineCostTerms cost(std::span<const Vec3> Q, double dt, const DistanceField& field,
                                      std::vector<Vec3>* gradient) const;
  /// P_xy applied to a gradient (z components zeroed).
  static void project_horizontal(std::vector<Vec3>& gradient);

  /// Local target selection: index of x_g in `path` for a robot at `position`.
  [[nodiscard]] size_t select_target(std::span<const Vec3> path, const Vec3& position) const;
  /// Least-squares uniform cubic B-spline fit of samples p(k dt), k = 0..K,
  /// with start/end velocity and acceleration rows: K + 3 control points.
  /// Solved with CHOLMOD on the banded normal system.
  void fit(std::span<const Vec3> samples, double dt, const Vec3& start_velocity, const Vec3& start_acceleration,
           const Vec3& end_velocity, BSplineTrajectory& out);

  [[nodiscard]] const BSplineResult& last_result() const { return result_; }
  [[nodiscard]] const Config& config() const { return config_; }

  /// Implementation state (CHOLMOD factor, NLopt handle, buffers); opaque.
  struct Solver;

 private:
  Config config_;
  BSplineResult result_;
  std::unique_ptr<Solver> solver_;
  /// Horizontal arc length (sigma) of p's nearest point on the initial samples' polyline.
  [[nodiscard]] double horizontal_arc_of(const Vec3& p) const;
  std::vector<Vec3> polyline_, samples_;
  std::vector<double> sigma_, sample_sigma_;
};

}  // namespace travexplorer
