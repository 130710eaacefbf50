#pragma once
/// ContinuousController: the continuous-control execution layer of Sec. V-D
/// ("for real-world settings where discrete actions are no longer
/// applicable, this execution layer is replaced by local trajectory
/// optimization"). It owns a BSplineOptimizer, a BodyCollisionChecker and a
/// TrajectoryTracker and turns the explorer's intent (follow the path Γ,
/// turn, tilt, hold) into a 10 Hz body-velocity command and a camera pitch
/// command. When the optimiser fails or the body would collide, it follows
/// Γ directly (TrajectoryTracker::track_path) until the next replan.

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/body_collision.hpp"
#include "travexplorer/planning/bspline_optimizer.hpp"
#include "travexplorer/planning/execute_review.hpp"
#include "travexplorer/planning/trajectory_tracker.hpp"

namespace travexplorer {

/// How the explorer drives the body.
enum class ExplorerControlMode : uint8_t {
  Discrete = 0,    ///< Habitat actions (move_forward 0.25 m, turn 30 deg, look up/down)
  Continuous = 1,  ///< velocity commands at 10 Hz from the B-spline optimiser and the tracker
};
/// "discrete" / "continuous".
[[nodiscard]] const char* to_string(ExplorerControlMode mode);

/// Settings of the continuous mode.
struct ContinuousControlConfig {
  BSplineOptimizerConfig optimizer;
  BodyCollisionConfig body;
  TrajectoryTrackerConfig tracker;
  double replan_period_s = 0.5;       ///< re-optimise the local segment this often
  double replan_deviation_m = 0.3;    ///< ... or when the robot is this far from the trajectory
  double tilt_step_deg = 30.0;        ///< camera pitch change per look-up / look-down intent
  double min_pitch_down_deg = -30.0;  ///< camera limits (the pan-tilt head)
  double max_pitch_down_deg = 60.0;
  bool check_body = true;  ///< reject trajectories whose body box hits an occupied voxel
  /// A curve point stands on the map when a traversable voxel lies within
  /// this height below or above it (the curve runs just above the support).
  double support_search_m = 0.3;
  /// true: track the time-parametrised trajectory (TrajectoryTracker::track).
  /// false (default): pursue the optimised curve geometrically at the
  /// tracker's cruise speed (track_path on the dense curve). Uniform time
  /// re-allocation slows the whole segment for one sharp corner, and
  /// replanning from that slow start every 0.5 s compounds it until the
  /// robot stands still (measured in the closed loop: a knot span of 0.4 s
  /// stretched to 1.66 s, commanded speed 0), so the timing is left to the
  /// tracker's clamps (v, a, yaw rate) and the curve keeps the smoothing and
  /// clearance of the optimisation.
  bool track_time = false;
  [[nodiscard]] Validation validate() const;
};

/// The explorer's control settings (ExplorerConfig::control).
struct ExplorerControlConfig {
  ExplorerControlMode mode = ExplorerControlMode::Discrete;
  ContinuousControlConfig continuous;
  [[nodiscard]] Validation validate() const { return continuous.validate(); }
};

/// True when a support-surface point stands on traversable ground (e.g. a
/// traversable voxel within a few voxels below or above it).
using SupportCheck = StandingCheck;

/// What the explorer wants this control period.
enum class ControlIntent : uint8_t { Hold = 0, FollowPath = 1, TurnLeft = 2, TurnRight = 3, LookUp = 4, LookDown = 5 };
/// "hold", "follow_path", "turn_left", "turn_right", "look_up", "look_down".
[[nodiscard]] const char* to_string(ControlIntent intent);

/// One period's command.
struct ContinuousControlOutput {
  BodyVelocityCommand velocity;
  std::optional<double> pitch_command_rad;  ///< camera tilt to go to (positive looks down), when it changes
  bool trajectory = false;                  ///< tracking an optimised trajectory (false: path fallback or in place)
};

/// Counters since reset().
struct ContinuousControlStats {
  int optimisations = 0;        ///< BSplineOptimizer calls
  int accepted = 0;             ///< optimised, feasible and collision-free
  int rejected_infeasible = 0;  ///< status != Ok
  int rejected_collision = 0;   ///< the body box hit an occupied voxel
  int rejected_support = 0;     ///< the curve left the traversable surface
  int safety_stops = 0;         ///< forward commands zeroed: this period's move would leave the traversable surface
  double last_optimize_ms = 0;
  double max_optimize_ms = 0;
};

/// Continuous execution layer. Not thread-safe; one per robot.
class ContinuousController {
 public:
  using Config = ContinuousControlConfig;
  /// Voxels of `resolution_m` for the body check. Throws ConfigError.
  ContinuousController(const Config& config, double resolution_m);

  /// Forgets the trajectory, the last command and the counters (keeps the obstacles).
  void reset();
  /// Applies a change set of the occupancy map to the body-collision octree.
  void update_obstacles(const OccupancyUpdate& update) { body_.update(update); }
  /// Replaces the obstacles by the occupied voxels of `map`.
  void rebuild_obstacles(const VoxelMap& map) { body_.rebuild(map); }

  /// One control period at `time_s` for a robot at `pose` whose camera is
  /// tilted `pitch_down_rad`. `path_world` is Γ (support-surface points);
  /// `field` is d(Q) of J_o; `support` (may be null) rejects curves that
  /// leave the traversable surface (J_o only sees obstacles, not drop-offs
  /// such as an open stair side), keeps the pursuit's chord on it (see
  /// TrajectoryTracker::track_path) and stops the translation of a command
  /// whose move this period would step from supported onto unsupported
  /// ground (the turn continues; the robot accelerates again from rest).
  /// Hold and look intents brake while still steering along the path, so a
  /// moving body does not coast straight off it. Throws InputError for a
  /// non-finite pose or time.
  const ContinuousControlOutput& step(ControlIntent intent, std::span<const Vec3> path_world,
                                      const DistanceField& field, const PlanarPose& pose, double pitch_down_rad,
                                      double time_s, const SupportCheck* support = nullptr);

  /// True once when the body has been commanded forward (>= 0.15 m/s) for the
  /// last 10 periods but moved less than 0.05 m: something the map does not
  /// hold blocks it. The explorer then runs the execute-review of Sec. V-C
  /// (v_front marked occupied, replan). Clears the flag.
  bool take_blocked() {
    const bool b = blocked_;
    blocked_ = false;
    return b;
  }

  [[nodiscard]] const BSplineTrajectory& trajectory() const { return trajectory_; }
  [[nodiscard]] bool has_trajectory() const { return !trajectory_.empty(); }
  [[nodiscard]] const ContinuousControlStats& stats() const { return stats_; }
  [[nodiscard]] const BSplineOptimizer& optimizer() const { return optimizer_; }
  [[nodiscard]] const BodyCollisionChecker& body() const { return body_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  void replan(std::span<const Vec3> path_world, const DistanceField& field, const PlanarPose& pose, double time_s,
              const SupportCheck* support);
  /// Braking: along the path (steering) while moving, else in place.
  BodyVelocityCommand brake(std::span<const Vec3> path_world, const PlanarPose& pose, const SupportCheck* support);
  /// The safety stop of step() applied to `v`; a move along an edge of
  /// `path_world` at the robot is let through.
  BodyVelocityCommand guard(const BodyVelocityCommand& v, const PlanarPose& pose, const SupportCheck* support,
                            std::span<const Vec3> path_world = {});

  Config config_;
  BSplineOptimizer optimizer_;
  BodyCollisionChecker body_;
  double resolution_m_;
  TrajectoryTracker tracker_;
  BSplineTrajectory trajectory_;
  ContinuousControlOutput output_;
  ContinuousControlStats stats_;
  std::optional<double> last_plan_time_s_;
  Vec3 last_path_end_ = Vec3::Zero();
  std::vector<Vec3> curve_;             ///< the accepted trajectory sampled every ~0.05 m
  std::vector<Vec3> recent_positions_;  ///< blocked detection: positions of the last forward periods
  bool blocked_ = false;
};

}  // namespace travexplorer
