#pragma once
/// ExplorerPolicy: the explorer's behaviour as an explicit state machine over
/// the candidate pool and the tour (docs/explorer.md, "One step" and the
/// rules below it). Phases: look-around, explore (a frontier or a stair
/// landmark is the goal), stair transition (a stair was reached: m = s is
/// held and the frontiers off the old floor lead), approach (a reliable
/// target is in the pool), done. The class holds the state and applies the
/// rules in their order; what needs the maps it asks of a PolicyWorld, so it
/// steps on scripted inputs (tests/explorer/explorer_policy_test.cpp). Each
/// rule is a small class or function here:
///   - LookAround: look down, a full turn, look up; renewed once when
///     candidates run out;
///   - goal commitment: a new goal must be goal_switch_margin_m cheaper;
///   - PursuitBudget: a frontier pursued too long goes dormant;
///   - StairTransition: reaching a stair starts it; a floor change or a step
///     limit ends it, and the stair counts as used;
///   - stop_test: stop only at a reliable, visible target within reach on
///     the robot's storey, else turn towards it and level the camera;
///   - ProgressWatchdog: no progress for too long is Stuck.

#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/frontier/active_perception.hpp"
#include "travexplorer/planning/execute_review.hpp"
#include "travexplorer/planning/tour_planner.hpp"

namespace travexplorer {

/// What the explorer asks the body to do next (Habitat ObjectNav actions).
enum class ExplorerAction : uint8_t {
  Stop = 0,
  MoveForward = 1,
  TurnLeft = 2,
  TurnRight = 3,
  LookUp = 4,
  LookDown = 5,
};
/// Habitat's spelling ("move_forward", ...).
[[nodiscard]] const char* to_string(ExplorerAction action);

/// Phase of the explorer's state machine.
enum class ExplorerPhase : uint8_t {
  LookAround = 0,       ///< initial (or renewed) look-around
  Explore = 1,          ///< following the tour to a frontier or a stair landmark
  Approach = 2,         ///< a reliable target is in the pool (the stop test runs)
  Done = 3,             ///< stopped; see ExplorerStopReason
  StairTransition = 4,  ///< a stair was reached: m = s is held, frontiers off the old floor lead
};
[[nodiscard]] const char* to_string(ExplorerPhase phase);

/// Why the explorer stopped.
enum class ExplorerStopReason : uint8_t {
  None = 0,
  TargetReached = 1,  ///< a reliable target is within stop distance and visible
  NoFrontier = 2,     ///< no reachable candidate left after a renewed look-around
  Stuck = 3,          ///< no progress for too long (execute-review gave up)
};
[[nodiscard]] const char* to_string(ExplorerStopReason reason);

/// Every threshold of the behaviour rules (the YAML section `explorer`).
struct ExplorerPolicyConfig {
  double stop_distance_m = 0.85;         ///< horizontal distance from the target's points to stop at
  double stop_max_rise_m = 0.3;          ///< target top must be above feet - this ...
  double stop_max_drop_m = 1.6;          ///< ... and its bottom below feet + this: same storey
  int max_align_attempts = 16;           ///< steps spent facing a target in reach but not in view, then it is given up
  double align_yaw_tolerance_rad = 0.3;  ///< facing the target within this
  double level_pitch_tolerance_rad = 0.1;  ///< the camera counts as level within this
  int look_around_turns = 12;              ///< turns of the look-around (12 x 30 deg = 360 deg)
  bool look_around_down = true;            ///< look down before the turn, up after it
  int max_renewed_look_arounds = 1;        ///< look-arounds granted when candidates run out
  int no_candidate_steps = 3;              ///< steps without a reachable candidate before a renewed look-around
  int max_stuck_steps = 80;                ///< steps without progress before Stuck
  double stuck_progress_m = 0.25;          ///< progress: moved this far over max_stuck_steps ...
  double stuck_spread_m = 0.5;             ///< ... or strayed this far from where the window began
  /// A frontier pursued (over all the steps it was the goal) for more than
  /// base + per_m x (length of its first path) steps goes dormant; 0 = off.
  int frontier_pursuit_base_steps = 40;
  double frontier_pursuit_steps_per_m = 8.0;
  /// Also match a pursuit by place (goal within pursuit_place_radius_m
  /// horizontally and pursuit_place_height_m vertically), so a mode switch
  /// that re-creates a frontier under a new id keeps its spent steps.
  bool frontier_pursuit_by_place = true;
  double pursuit_place_radius_m = 1.0;
  double pursuit_place_height_m = 0.6;
  int replan_period_steps = 3;        ///< the tour is re-solved this often (the path every step)
  double goal_switch_margin_m = 1.0;  ///< a new goal must be this much cheaper to replace the current one
  int camera_cooldown_steps = 6;      ///< steps between two active-perception camera moves
  /// The planner requests m = s while a stair landmark goal is this close.
  double stair_request_distance_m = 2.5;
  /// A stair transition ends when the support height has changed by this
  /// much (a new floor) or after transition_max_steps.
  double transition_floor_change_m = 2.0;
  int transition_max_steps = 250;
  [[nodiscard]] Validation validate() const;
};

/// The look-around script: actions still to emit, popped one per step.
class LookAround {
 public:
  /// Look down (optional), `turn_steps` turns left, look up (optional).
  void start(int turn_steps, bool look_down);
  /// A renewed look-around: turns only.
  void start_turns(int turn_steps);
  [[nodiscard]] bool active() const { return !script_.empty(); }
  /// The next scripted action (active() must hold).
  ExplorerAction next();
  void abandon() { script_.clear(); }

 private:
  std::vector<ExplorerAction> script_;  // popped from the back
};

/// Steps spent pursuing each frontier, accumulated across goal switches, and
/// the budget set when it was first pursued.
class PursuitBudget {
 public:
  explicit PursuitBudget(const ExplorerPolicyConfig& config) : config_(&config) {}
  /// Charges one step to the pursuit of frontier `id` at `place` (or of a
  /// frontier pursued at that place, when matching by place); a new pursuit
  /// gets base + per_m x `path_length_m()` steps, evaluated only then.
  /// Returns true when the pursuit is over its budget.
  template <class PathLength>
  bool charge(uint64_t id, const Vec3& place, const PathLength& path_length_m) {
    Pursuit* p = find(id, place);
    if (p == nullptr) {
      pursuits_.push_back(
          {id, place, 0,
           config_->frontier_pursuit_base_steps + int(config_->frontier_pursuit_steps_per_m * path_length_m())});
      p = &pursuits_.back();
    }
    return ++p->steps > p->budget;
  }
  [[nodiscard]] bool enabled() const { return config_->frontier_pursuit_base_steps > 0; }

 private:
  struct Pursuit {
    uint64_t id;
    Vec3 place;
    int steps;
    int budget;
  };
  Pursuit* find(uint64_t id, const Vec3& place);
  const ExplorerPolicyConfig* config_;
  std::vector<Pursuit> pursuits_;
};

/// The cross-floor transition as the candidate pool sees it.
struct TransitionView {
  bool active = false;
  double z0_m = 0.0;  ///< support height where it started
  int stair = -1;     ///< cluster being crossed (left out of O_stair)
};

/// The cross-floor transition of Sec. V-A (O_stair starts it).
class StairTransition {
 public:
  explicit StairTransition(const ExplorerPolicyConfig& config) : config_(&config) {}
  void start(double z0_m, int stair) {
    active_ = true;
    z0_m_ = z0_m;
    steps_ = 0;
    stair_ = stair;
  }
  /// One step at support height z_m. Returns true when this step ends the
  /// transition (floor changed or out of steps): the stair then counts as used.
  bool tick(double z_m);
  /// Ends it without success (no candidate during the transition).
  void abort() { active_ = false; }
  [[nodiscard]] bool active() const { return active_; }
  [[nodiscard]] double z0_m() const { return z0_m_; }
  [[nodiscard]] int stair() const { return stair_; }
  [[nodiscard]] TransitionView view() const { return {active_, z0_m_, stair_}; }

 private:
  const ExplorerPolicyConfig* config_;
  bool active_ = false;
  double z0_m_ = 0.0;
  int steps_ = 0;
  int stair_ = -1;
};

/// No progress for too long: positions of the last max_stuck_steps steps.
class ProgressWatchdog {
 public:
  /// `window` positions make the verdict (max_stuck_steps, or the same
  /// distance in control periods in the continuous mode).
  ProgressWatchdog(const ExplorerPolicyConfig& config, size_t window) : config_(&config), window_(window) {}
  void record(const Vec3& position);
  /// Full window, less than stuck_progress_m from its first to its last
  /// position, and never stuck_spread_m away from the first.
  [[nodiscard]] bool stuck() const;

 private:
  const ExplorerPolicyConfig* config_;
  size_t window_;
  std::vector<Vec3> positions_;
};

/// Goal commitment: keep the current goal unless the new one is cheaper
/// (J_geo(x_r, v) + J_front(v), mm) by more than the margin.
[[nodiscard]] inline bool keep_current_goal(int64_t current_cost_mm, int64_t new_cost_mm, double margin_m) {
  return new_cost_mm > current_cost_mm - int64_t(1000.0 * margin_m);
}

/// A reliable target as the stop test sees it.
struct StopTarget {
  double horizontal_m = 0.0;  ///< from the robot to its nearest fused point
  double z_min_m = 0.0, z_max_m = 0.0;
  Vec3 centre_world = Vec3::Zero();
  bool given_up = false;  ///< given up as a goal: it stops the robot, but is not aligned to
};

/// What the stop test decided.
struct StopDecision {
  enum class Kind : uint8_t {
    None,    ///< no target in reach: go on
    Stop,    ///< a target in reach is in view: stop (TargetReached)
    Align,   ///< a target in reach is not in view: `action` faces it or levels the camera
    GiveUp,  ///< alignment took too long: give `target` up, then go on
  } kind = Kind::None;
  ExplorerAction action = ExplorerAction::Stop;
  size_t target = 0;  ///< index of the target it concerns
};

/// The turn that faces `p` from the robot (left for a positive yaw error).
[[nodiscard]] ExplorerAction turn_towards(const Vec3& robot_world, double yaw_rad, const Vec3& p);

/// The stop test over the reliable targets in their order: within reach
/// (stop_distance_m) and on the robot's storey, a target with at least
/// `min_visible` fused points in view (`visible_points(i)`, asked only for
/// those in reach) stops the robot; one not in view is faced (a turn until
/// the yaw error is within align_yaw_tolerance_rad, then the camera is
/// levelled), for at most max_align_attempts steps counted in
/// `align_attempts`, then given up. Given-up targets are not aligned to.
template <class VisiblePoints>
[[nodiscard]] StopDecision stop_test(std::span<const StopTarget> targets, const Vec3& robot_world, double yaw_rad,
                                     double camera_pitch_down_rad, int min_visible, int& align_attempts,
                                     const ExplorerPolicyConfig& config, VisiblePoints&& visible_points) {
  for (size_t i = 0; i < targets.size(); ++i) {
    const StopTarget& t = targets[i];
    const bool same_storey =
        t.z_max_m > robot_world.z() - config.stop_max_rise_m && t.z_min_m < robot_world.z() + config.stop_max_drop_m;
    if (t.horizontal_m > config.stop_distance_m || !same_storey) continue;
    if (visible_points(i) >= min_visible) return {StopDecision::Kind::Stop, ExplorerAction::Stop, i};
    if (t.given_up) continue;
    if (++align_attempts > config.max_align_attempts) return {StopDecision::Kind::GiveUp, ExplorerAction::Stop, i};
    const Vec3& c = t.centre_world;
    const double d_yaw = wrap_angle(std::atan2(c.y() - robot_world.y(), c.x() - robot_world.x()) - yaw_rad);
    ExplorerAction a = ExplorerAction::TurnLeft;
    if (std::abs(d_yaw) > config.align_yaw_tolerance_rad)
      a = turn_towards(robot_world, yaw_rad, c);
    else if (camera_pitch_down_rad > config.level_pitch_tolerance_rad)
      a = ExplorerAction::LookUp;
    else if (camera_pitch_down_rad < -config.level_pitch_tolerance_rad)
      a = ExplorerAction::LookDown;
    return {StopDecision::Kind::Align, a, i};
  }
  return {};
}

/// The stop test's verdict as the policy reads it (PolicyWorld::stop_test).
struct StopVerdict {
  StopDecision::Kind kind = StopDecision::Kind::None;
  ExplorerAction action = ExplorerAction::Stop;  ///< Align: the turn or the camera move
  int cluster = -1;                              ///< GiveUp: the target's instance cluster
};

/// What ExplorerPolicy asks of the maps, and the effects it orders on them.
/// The Explorer implements it over its components; tests script it. The
/// policy asks each query only where its rule needs it, in the rules' order:
/// next_action has state (ExecuteReview), the stop test and the path length
/// cost map queries.
class PolicyWorld {
 public:
  virtual ~PolicyWorld() = default;
  /// After a move_forward towards the goal at `goal_voxel`: execute-review
  /// (Sec. V-C; a v_front marking runs through the maps inside). True when
  /// the goal is to be dropped.
  virtual bool review_goal(const VoxelIndex& goal_voxel) = 0;
  /// J_front(v) of a pool candidate in mm (TourPlanner::front_cost_mm).
  [[nodiscard]] virtual int64_t front_cost_mm(const Candidate& candidate) const = 0;
  /// stop_test over the reliable targets from the pose and the camera of
  /// this step; the alignment steps are counted in `align_attempts`.
  virtual StopVerdict stop_test(int& align_attempts) = 0;
  /// The next action along the path to this step's goal (ExecuteReview::next_action: Stop at the goal).
  virtual DiscreteAction next_action() = 0;
  /// Length of the path to this step's goal, m.
  [[nodiscard]] virtual double path_length_m() const = 0;

  /// The frontier goes dormant (reached but not cleared, or over its budget).
  virtual void frontier_dormant(uint32_t frontier) = 0;
  /// The target leaves the pool (CandidatePool::fail_target).
  virtual void target_failed(int cluster, int step) = 0;
  /// The stair ranks behind the used ones (CandidatePool::fail_stair).
  virtual void stair_failed(int cluster) = 0;
  /// The stair was crossed once more (CandidatePool::add_stair_use).
  virtual void stair_used(int cluster) = 0;
};

/// The steps the rules count in: a discrete action each, or control periods
/// in the continuous mode; and the camera's look-down pitch.
struct PolicyActionSpace {
  int look_around_turn_steps = 0;    ///< steps of the look-around's full turn
  size_t watchdog_window = 0;        ///< positions the progress watchdog judges
  double look_down_pitch_rad = 0.0;  ///< ActivePerceptionConfig::look_down_pitch_rad
  /// Discrete actions: look_around_turns turns and a max_stuck_steps window.
  [[nodiscard]] static PolicyActionSpace discrete(const ExplorerPolicyConfig& config, double look_down_pitch_rad) {
    return {config.look_around_turns, size_t(config.max_stuck_steps), look_down_pitch_rad};
  }
};

/// The goal chosen for a step (the pool, the tour, the commitment and a path).
struct PolicyGoal {
  uint64_t id = 0;  ///< candidate id (candidate_key)
  CandidateKind kind = CandidateKind::GeometricFrontier;
  uint32_t source = 0;                     ///< the frontier or instance cluster it stands for
  VoxelIndex voxel;                        ///< goal voxel on M_trav
  Vec3 voxel_centre_world = Vec3::Zero();  ///< centre of the goal voxel (pursuits are placed there)
  Vec3 goal_world = Vec3::Zero();          ///< top of the goal voxel: where the robot stands
};

/// One step's inputs of ExplorerPolicy::decide.
struct PolicyInput {
  Vec3 robot_world = Vec3::Zero();  ///< x_r, the feet
  double yaw_rad = 0.0;
  double camera_pitch_down_rad = 0.0;
  bool reliable_target = false;              ///< the pool has a reliable target (CandidatePool::best_target)
  std::optional<PolicyGoal> goal;            ///< none: no reachable candidate
  CameraAction camera = CameraAction::None;  ///< active perception's decision (Sec. III-D)
};

/// What ExplorerPolicy::decide decided.
struct PolicyDecision {
  ExplorerAction action = ExplorerAction::Stop;
  ExplorerPhase phase = ExplorerPhase::LookAround;
  ExplorerStopReason stop_reason = ExplorerStopReason::None;  ///< set when phase == Done
  bool follow_path = false;  ///< the action follows the path (the continuous controller tracks it)
};

/// The explorer's state machine. Per step, in this order: begin_step (the
/// review), requests_stair_mode (the map update), transition_view and
/// start_floor_z_m (the pool), hold_goal, commit_goal (the goal choice),
/// decide (the action). Not thread-safe.
class ExplorerPolicy {
 public:
  using Config = ExplorerPolicyConfig;
  /// Starts in the look-around. Throws ConfigError on an invalid config.
  ExplorerPolicy(const Config& config, const PolicyActionSpace& space);
  ExplorerPolicy(const ExplorerPolicy&) = delete;
  ExplorerPolicy& operator=(const ExplorerPolicy&) = delete;

  /// Begins step `step` at x_r (the first fixes the start floor). After a
  /// move_forward towards a goal the world reviews it; a goal it drops has
  /// its effect: a frontier goes dormant, a target or a stair fails.
  void begin_step(int step, const Vec3& robot_world, PolicyWorld& world);
  /// The planner requests m = s during a stair transition and while a stair
  /// landmark goal is within stair_request_distance_m (Sec. V-A).
  [[nodiscard]] bool requests_stair_mode(const Vec3& robot_world) const;
  [[nodiscard]] TransitionView transition_view() const { return transition_.view(); }
  /// Support height of the first step.
  [[nodiscard]] double start_floor_z_m() const { return start_floor_z_m_; }

  /// The current goal's index in `pool` while it is held: for
  /// replan_period_steps after a re-solve, unless it left the pool or a
  /// target appeared. None: the caller re-solves the tour this step.
  [[nodiscard]] std::optional<size_t> hold_goal(std::span<const Candidate> pool);
  /// Goal commitment after a re-solve: the current goal stays instead of
  /// `next` while it is reachable in `plan`, not a stair and in the same
  /// activated set, unless `next` is goal_switch_margin_m cheaper in
  /// J_geo(x_r, v) + J_front(v).
  [[nodiscard]] std::optional<size_t> commit_goal(std::span<const Candidate> pool, const TourPlan& plan,
                                                  std::optional<size_t> next, const PolicyWorld& world) const;
  /// The rules in their order: the goal is tracked, the watchdog records,
  /// then the stop test, the look-around, Stuck, the stair transition, no
  /// candidate, the camera cooldown, the pursuit budget, the path and the
  /// arrival. Done is final: later calls repeat it.
  PolicyDecision decide(const PolicyInput& in, PolicyWorld& world);

  [[nodiscard]] ExplorerPhase phase() const { return phase_; }
  [[nodiscard]] const std::optional<PolicyGoal>& goal() const { return goal_; }
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  void track(const std::optional<PolicyGoal>& goal);
  void drop_goal(PolicyWorld& world);
  PolicyDecision without_candidate(bool level, PolicyWorld& world);
  std::optional<ExplorerAction> camera_move(CameraAction camera, double pitch_down_rad, bool level);
  void charge_pursuit(const PolicyGoal& goal, PolicyWorld& world);
  void arrive(const PolicyGoal& goal, double z_m, PolicyWorld& world);
  PolicyDecision act(ExplorerAction action, bool follow_path = false);
  PolicyDecision done(ExplorerStopReason why);

  Config config_;
  PolicyActionSpace space_;
  LookAround look_;
  PursuitBudget pursuits_;
  StairTransition transition_;
  ProgressWatchdog watchdog_;
  ExplorerPhase phase_ = ExplorerPhase::LookAround;
  ExplorerStopReason stop_reason_ = ExplorerStopReason::None;
  ExplorerAction last_action_ = ExplorerAction::Stop;
  int step_ = 0;
  bool started_ = false;
  double start_floor_z_m_ = 0.0;
  int renewed_look_arounds_ = 0;
  int no_candidate_steps_ = 0;  ///< consecutive steps without a goal
  int align_attempts_ = 0;      ///< stop-test alignment steps for the current goal
  int last_plan_step_ = -1000;
  int camera_cooldown_ = 0;  ///< steps until active perception may move the camera again
  std::optional<PolicyGoal> goal_;
};

}  // namespace travexplorer
