#pragma once
/// Explorer: the closed loop of the paper's Fig. 2. One object owns the whole
/// pipeline and turns each RGB-D observation into one action:
///   integrate depth -> traversability (mode switching) -> incremental
///   inflation -> ESDF -> frontier update -> segmentation -> InstanceMap /
///   ValueMap -> TourPlanner (activation, ATSP, path) -> execute-review ->
///   active-perception camera decision -> action.
/// It starts with a look-around (look down, a full turn, look up), stops only
/// at a reliable, visible target instance, and reports per-module timings in
/// a struct the caller reads (the library never prints).
///
/// The explorer's world frame is whatever frame the odometry and the camera
/// pose are given in; it never sees ground truth.

#include <chrono>
#include <cstdint>
#include <iterator>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/explorer/candidate_pool.hpp"
#include "travexplorer/explorer/continuous_control.hpp"
#include "travexplorer/explorer/explorer_policy.hpp"
#include "travexplorer/frontier/active_perception.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"
#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/planning/execute_review.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "travexplorer/planning/tour_planner.hpp"
#include "travexplorer/semantics/instance_map.hpp"
#include "travexplorer/semantics/perception.hpp"
#include "travexplorer/semantics/value_map.hpp"

namespace travexplorer {

/// Which set the current goal came from.
enum class GoalKind : uint8_t { None = 0, Target = 1, Stair = 2, Frontier = 3, SemanticFrontier = 4 };
/// "none", "target", "stair", "frontier", "semantic_frontier".
[[nodiscard]] const char* to_string(GoalKind kind);

/// One observation. The images are views: they must stay valid for the call.
struct ExplorerObservation {
  const RgbImage* rgb = nullptr;    ///< may be null with simulated perception
  DepthImageView depth;             ///< z-depth, metres; NaN/0 = no measurement
  ImageView<int32_t> instance_ids;  ///< simulator only (SimulatedSegmenter); empty on a robot
  CameraIntrinsics K;
  Pose T_world_camera = Pose::Identity();  ///< optical frame (x right, y down, z forward)
  Pose T_world_base = Pose::Identity();    ///< odometry: origin at the feet, x forward, z up
  double camera_pitch_down_rad = 0.0;      ///< current camera tilt, positive looks down
  double time_s = 0.0;                     ///< observation time (continuous mode, logs)
  uint64_t frame_id = 0;                   ///< keys simulated perception noise
};

/// Perception results computed by the caller (e.g. on a worker thread) for
/// step(observation, perception). Either may be absent: absent means "no
/// semantic update of that kind this frame".
struct ExplorerPerception {
  const SegmentationResult* segmentation = nullptr;  ///< answers explorer.perception_queries()
  const ScoreResult* score = nullptr;                ///< answers explorer.value_prompt()
};

/// Body-velocity command of the continuous mode (tracker output, 10 Hz).
struct VelocityCommand {
  double v_x_mps = 0.0;
  double v_y_mps = 0.0;
  double omega_z_radps = 0.0;
};

/// Output of one step.
struct ExplorerOutput {
  ExplorerAction action = ExplorerAction::Stop;
  ExplorerPhase phase = ExplorerPhase::LookAround;
  ExplorerStopReason stop_reason = ExplorerStopReason::None;  ///< set when phase == Done
  std::optional<VelocityCommand> velocity;                    ///< continuous mode only
  std::optional<double> pitch_command_rad;                    ///< desired camera tilt (pan-tilt head), when it changes
};

/// Milliseconds spent per module in the last step (wall clock).
struct ExplorerTimings {
  double mapping_ms = 0;         ///< VoxelMap::integrate_depth
  double traversability_ms = 0;  ///< M_g, M_s, mode switching
  double inflation_ms = 0;       ///< IncrementalInflator + apply_inflation
  double esdf_ms = 0;
  double frontier_ms = 0;    ///< FrontierManager update + active perception
  double perception_ms = 0;  ///< Segmenter / ImageTextScorer calls (0 when given by the caller)
  double semantics_ms = 0;   ///< InstanceMap + ValueMap
  double graph_ms = 0;       ///< PathSearch update
  double planning_ms = 0;    ///< candidate pool, TourPlanner, path
  double control_ms = 0;     ///< execute-review, camera decision
  double total_ms = 0;       ///< everything except perception_ms
};

/// The per-module fields of ExplorerTimings (every field but perception_ms
/// and total_ms) with their names ("mapping", ...), for logs and summaries.
inline constexpr std::pair<const char*, double ExplorerTimings::*> kExplorerModuleTimings[] = {
    {"mapping", &ExplorerTimings::mapping_ms},     {"traversability", &ExplorerTimings::traversability_ms},
    {"inflation", &ExplorerTimings::inflation_ms}, {"esdf", &ExplorerTimings::esdf_ms},
    {"frontier", &ExplorerTimings::frontier_ms},   {"semantics", &ExplorerTimings::semantics_ms},
    {"graph", &ExplorerTimings::graph_ms},         {"planning", &ExplorerTimings::planning_ms},
    {"control", &ExplorerTimings::control_ms}};
inline constexpr size_t kNumExplorerModules = std::size(kExplorerModuleTimings);

/// Method switches: the full system, the baselines built from its parts and
/// the paper's ablations (apply_method / apply_ablation set these).
struct ExplorerMethodConfig {
  std::string name = "travexplorer";
  FrontierMode frontier_mode = FrontierMode::Traversable;
  bool single_floor = false;            ///< frontier2d-value: plan only on the start floor's height band
  bool semantic_traversability = true;  ///< mode switching to M_s near stairs (false: M_g only)
  bool semantic_only = false;           ///< ablation: M_s only (no 2-D raycast traversability)
  bool active_perception = true;        ///< Sec. III-D camera decisions
  bool value_map = true;                ///< ValueMap utility in J_front
  bool instance_fusion = true;          ///< false: single-frame detections (no Eqs. 4-6 fusion)
  bool tour = true;                     ///< ATSP tour; false: nearest candidate (greedy)
};

/// Explorer settings beyond the components' own configs (the YAML section
/// `explorer`, flat: the pool's and the policy's keys sit beside these).
struct ExplorerBehaviourConfig {
  /// Objects whose masks make M_s (traversable categories).
  std::vector<std::string> traversable_categories{"floor", "stairs", "rug"};
  std::vector<std::string> landmark_queries{"stairs"};           ///< Q_land
  std::string value_prompt = "Seems like there is a {} ahead.";  ///< {} = target category (VLFM)
  /// Stairs count as detected (the mode hysteresis input) with a stair mask
  /// of at least this many pixels while the instance map holds a stair cluster.
  int stairs_detected_pixels = 2000;
  double footprint_m = 0.15;       ///< disc under the feet added to M_g and M_s every step
  double start_footprint_m = 0.5;  ///< the same at the first step
  /// The solvers (ATSP, B-spline optimiser) run without a wall clock, bounded
  /// by their iteration limits alone, so a run's results depend on its
  /// inputs only, not on the machine's speed or load (the episode runner's
  /// default; a robot keeps the time budgets).
  bool deterministic = false;
  CandidatePoolConfig pool;     ///< what enters the candidate pool
  ExplorerPolicyConfig policy;  ///< the behaviour rules' thresholds
  [[nodiscard]] Validation validate() const;
};

/// Everything the explorer is made of, with the paper's defaults; one YAML
/// file maps onto it (load_explorer_config).
///
/// The robot's body is declared once, in `robot`. The component fields that
/// describe the body (body_derived_fields() lists them: traversability
/// h_max_m, robot_height_m, max_climb_m, max_slope_deg, footprint_radius_m;
/// inflation radius_xy_m, max_height_m; frontier column_half_height_m,
/// band_max_m; path foothold_radius_m, max_climb_m; the continuous
/// controller's collision box) are written by set_robot, and validate()
/// refuses a config in which one of them disagrees with the body.
struct ExplorerConfig {
  RobotBody robot;
  VoxelMapConfig map;
  TraversabilityConfig traversability;
  InflatorConfig inflation;
  EsdfConfig esdf;
  FrontierConfig frontier;
  InstanceMapConfig instances;
  ValueMapConfig value_map;
  PathSearchConfig path;
  /// The tour is re-solved every step, so the ATSP gets 5 ms (the per-step
  /// budget is 20 ms); Held-Karp solves n <= 12 exactly anyway.
  TourPlannerConfig tour = [] {
    TourPlannerConfig t;
    t.atsp.time_limit_s = 0.005;
    return t;
  }();
  ExecuteReviewConfig execute;
  ExplorerBehaviourConfig behaviour;
  ExplorerMethodConfig method;
  /// Discrete actions or continuous velocity control (Sec. V-D); in the
  /// continuous mode step() also fills ExplorerOutput::velocity.
  ExplorerControlConfig control;
  /// Sets the body and every component field derived from it.
  void set_robot(const RobotBody& body);
  /// Validates the body, that every derived field agrees with it, every
  /// component (field names are prefixed by the component), and the
  /// invariants between components: the inflation's min height above the
  /// max climb, the execute-review's front band inside the inflation band.
  [[nodiscard]] Validation validate() const;
};

/// A component field derived from the body: its YAML path and the body's.
struct BodyDerivedField {
  std::string_view path;       ///< e.g. "traversability.max_climb_m"
  std::string_view body_path;  ///< e.g. "robot.max_climb_m"
};
/// Every component field of ExplorerConfig that set_robot writes.
[[nodiscard]] std::span<const BodyDerivedField> body_derived_fields();

/// Names of the methods apply_method knows: travexplorer, frontier2d-value,
/// nearest-frontier, frontier3d.
[[nodiscard]] std::span<const std::string_view> explorer_methods();
/// Names of the ablations apply_ablation knows: no-penetration,
/// semantic-only, no-active-perception, no-value-map, no-instance-fusion.
[[nodiscard]] std::span<const std::string_view> explorer_ablations();
/// Switches `config` to a method. Throws ConfigError("method", ...) for an unknown name.
void apply_method(ExplorerConfig& config, std::string_view method);
/// Applies one ablation on top of the method. Throws ConfigError for an unknown name.
void apply_ablation(ExplorerConfig& config, std::string_view ablation);

/// Reads a YAML config (data/configs/travexplorer.yaml layout) over the
/// defaults; unknown keys, wrong types and invalid values throw InputError
/// naming the file, the line and the field.
[[nodiscard]] ExplorerConfig load_explorer_config(const std::string& path);
/// The same from YAML text (`source_name` names it in errors).
[[nodiscard]] ExplorerConfig parse_explorer_config(const std::string& yaml_text, const std::string& source_name);
/// The config as YAML (every field), so a run records what it used.
[[nodiscard]] std::string to_yaml(const ExplorerConfig& config);

/// A point of the executed trajectory (for pictures and logs).
struct TrajectoryPoint {
  Vec3 position = Vec3::Zero();
  double yaw_rad = 0.0;
};

/// The closed-loop explorer. Not thread-safe; one per episode or robot.
class Explorer {
 public:
  using Config = ExplorerConfig;
  /// `segmenter` and `scorer` may be null: then only step(obs, perception)
  /// feeds semantics. They must outlive the explorer. Throws ConfigError.
  Explorer(const Config& config, const Segmenter* segmenter, const ImageTextScorer* scorer);
  ~Explorer();
  Explorer(const Explorer&) = delete;
  Explorer& operator=(const Explorer&) = delete;

  /// Starts an episode for `target_category` (any text; normalized): clears
  /// every map and restarts the look-around.
  void reset(const std::string& target_category);
  /// One closed-loop step: reviews the previous action against the odometry,
  /// updates the maps with this observation, runs the perception backends
  /// given at construction, plans and returns the next action.
  /// Throws InputError for an observation with bad sizes or a non-rigid pose.
  const ExplorerOutput& step(const ExplorerObservation& observation);
  /// The same with perception results computed by the caller.
  const ExplorerOutput& step(const ExplorerObservation& observation, const ExplorerPerception& perception);

  /// The text queries a caller-side segmenter must answer (target first, then
  /// landmarks, then traversable categories; duplicates removed).
  [[nodiscard]] const std::vector<std::string>& perception_queries() const { return queries_; }
  /// The image-text prompt for the scorer.
  [[nodiscard]] const std::string& value_prompt() const { return prompt_; }
  [[nodiscard]] const std::string& target() const { return target_; }

  [[nodiscard]] const ExplorerTimings& timings() const { return timings_; }
  [[nodiscard]] const ExplorerOutput& last_output() const { return output_; }
  [[nodiscard]] ExplorerPhase phase() const { return output_.phase; }
  [[nodiscard]] int steps() const { return steps_; }
  [[nodiscard]] const Config& config() const { return config_; }

  // Read access for pictures, markers and tests.
  [[nodiscard]] const TraversableMapper& mapper() const;
  [[nodiscard]] const VoxelMap& map() const;
  [[nodiscard]] const TraversabilityLayer& traversability() const;
  [[nodiscard]] const IncrementalInflator& inflator() const;
  [[nodiscard]] const Esdf& esdf() const;
  [[nodiscard]] const FrontierManager& frontiers() const;
  [[nodiscard]] const InstanceMap& instances() const;
  [[nodiscard]] const ValueMap& value_map() const;
  [[nodiscard]] const PathSearch& path_search() const;
  /// The last tour plan (order over the last candidate pool).
  [[nodiscard]] const TourPlan& tour() const;
  [[nodiscard]] std::span<const Candidate> candidate_pool() const;
  /// The current path to the goal, support-voxel centres in world metres.
  [[nodiscard]] std::span<const Vec3> path_world() const { return path_world_; }
  [[nodiscard]] GoalKind goal_kind() const { return goal_kind_; }
  [[nodiscard]] std::optional<Vec3> goal_world() const { return goal_world_; }
  [[nodiscard]] std::span<const TrajectoryPoint> trajectory() const { return trajectory_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Config config_;
  const Segmenter* segmenter_ = nullptr;
  const ImageTextScorer* scorer_ = nullptr;
  std::string target_;
  std::string prompt_;
  std::vector<std::string> queries_;
  ExplorerOutput output_;
  ExplorerTimings timings_;
  std::chrono::steady_clock::time_point t_step_;  ///< start of the current step (timings)
  int steps_ = 0;
  std::vector<Vec3> path_world_;
  GoalKind goal_kind_ = GoalKind::None;
  std::optional<Vec3> goal_world_;
  std::vector<TrajectoryPoint> trajectory_;
};

}  // namespace travexplorer
