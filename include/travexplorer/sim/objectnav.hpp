#pragma once
/// ObjectNav ground truth on top of NavGraph: goal view points, an episode
/// generator (single- and cross-floor), Habitat-compatible episode files
/// (JSON, optionally gzip'd; Habitat y-up converted to z-up at the boundary)
/// and the metrics of INTERFACES.md section 1 (success, SPL, SoftSPL, SPT).

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/nav_graph.hpp"

namespace travexplorer::sim {

/// The six HM3D ObjectNav categories.
[[nodiscard]] const std::vector<std::string>& hm3d_categories();

/// A navigable pose from which a goal object is visible.
struct ViewPoint {
  Vec3 position;       ///< support point (feet), z-up world
  double yaw_rad = 0;  ///< heading towards the object's centre
  double iou = 0;      ///< fraction of the object's sample points visible from the camera (proxy for Habitat's iou)
  int node = -1;       ///< NavGraph node
};

/// One goal object instance with its view points.
struct ObjectGoal {
  int object_id = -1;
  std::string object_category;
  Vec3 position;  ///< centre of the object's bounding box
  int floor = 0;
  int room_id = -1;
  std::string room_name;
  std::vector<ViewPoint> view_points;
};

/// Navigable graph nodes within `max_distance_m` (horizontal, to the object's
/// bounding box, standing on the object's storey) from whose camera (0.88 m up)
/// at least one sample point of the object is seen unoccluded.
[[nodiscard]] std::vector<ViewPoint> compute_view_points(const NavGraph& graph, const Agent& agent, int instance_id,
                                                         double max_distance_m = 1.0);

/// Geodesic distance to the nearest view point of a set of goals (Habitat's
/// DistanceToGoal with distance_to: VIEW_POINTS).
class GoalDistanceField {
 public:
  GoalDistanceField(const NavGraph& graph, const std::vector<ObjectGoal>& goals);
  /// Distance from `p` (snapped to the graph), NavGraph::kUnreachable when off the graph.
  [[nodiscard]] double distance(const Vec3& p) const;
  /// Id of the goal whose view point is nearest (geodesically) to `p`, -1 if none.
  [[nodiscard]] int closest_goal(const Vec3& p) const;
  /// Geodesic distance of graph node n to the nearest view point.
  [[nodiscard]] double node_distance(int n) const { return dist_[n]; }
  [[nodiscard]] const NavGraph& graph() const { return *graph_; }

 private:
  const NavGraph* graph_;
  std::vector<double> dist_;
  std::vector<int> owner_;  // goal object id of the nearest view point per node
};

/// One ObjectNav episode (z-up world; converted to Habitat's y-up on write).
struct ObjectNavEpisode {
  std::string episode_id;
  std::string scene_id;
  Vec3 start_position;
  double start_yaw_rad = 0;
  std::string object_category;
  double geodesic_distance_m = 0;
  double euclidean_distance_m = 0;
  int closest_goal_object_id = -1;
  int start_floor = 0;
  int goal_floor = 0;  ///< floor of the closest goal
  uint64_t building_seed = 0;
  [[nodiscard]] bool cross_floor() const { return start_floor != goal_floor; }
};

/// Episodes plus goals of one or more scenes, as a Habitat content file holds them.
struct ObjectNavDataset {
  std::vector<ObjectNavEpisode> episodes;
  /// Key: basename(scene_id) + "_" + category (Habitat's goals_key).
  std::map<std::string, std::vector<ObjectGoal>> goals_by_category;
  std::map<std::string, int> category_to_task_category_id;
  std::map<std::string, int> category_to_scene_annotation_category_id;
  /// JSON text of the top-level "travexplorer_generator" object (generator
  /// settings and seeds, see benchmark_set.hpp); empty when the file has none.
  /// Habitat's loader ignores the key.
  std::string generator_json;
};

/// Habitat's goals_key: basename(scene_id) + "_" + category.
[[nodiscard]] std::string goals_key(const std::string& scene_id, const std::string& category);

/// True when the episode's category has an instance (a goal of its goals key)
/// on the start floor. A cross-floor episode (nearest instance on another
/// floor, Habitat's DistanceToGoal) can then still be solved on the start
/// floor by reaching a farther instance. Uses the goals' "floor" field, which
/// our generator writes (like the episodes' start_floor / goal_floor).
[[nodiscard]] bool category_on_start_floor(const ObjectNavDataset& dataset, const ObjectNavEpisode& episode);

/// Settings of generate_episodes().
struct EpisodeGeneratorConfig {
  int num_episodes = 20;
  double min_geodesic_m = 1.0;  ///< Habitat's generator also skips trivial episodes
  double max_geodesic_m = 40.0;
  double cross_floor_fraction = 0.5;  ///< target share of cross-floor episodes (when the building has stairs)
  double view_point_distance_m = 1.0;
  std::vector<std::string> categories = hm3d_categories();
  int max_attempts = 20000;
  [[nodiscard]] Validation validate() const;
};

/// The largest connected component of the NavGraph: the building's walkable space.
[[nodiscard]] int main_component(const NavGraph& graph);
/// Episode start candidates: the nodes of `component` that stand on a floor
/// or rug surface.
[[nodiscard]] std::vector<int> start_candidates(const NavGraph& graph, const Agent& agent, int component);

/// Random start poses on floor surfaces of the largest connected component and
/// reachable target categories; deterministic from `seed`. Fewer episodes than
/// requested are returned when the building cannot provide them.
[[nodiscard]] ObjectNavDataset generate_episodes(const Building& building, const std::string& scene_id,
                                                 const NavGraph& graph, const Agent& agent,
                                                 const EpisodeGeneratorConfig& config, uint64_t seed);

/// Writes `dataset` in Habitat's ObjectNav-v1 layout (gzip when the path ends
/// in ".gz"). Writes to a temporary file and renames it, so nothing partial is
/// left behind. Throws InputError naming the file on failure.
void write_objectnav_dataset(const std::string& path, const ObjectNavDataset& dataset);
/// Reads a Habitat ObjectNav-v1 file (plain or gzip'd JSON). Throws InputError
/// naming the file and the field when it is missing or malformed.
[[nodiscard]] ObjectNavDataset read_objectnav_dataset(const std::string& path);

/// Habitat y-up position [x, y, z] of a z-up world point, and back.
[[nodiscard]] std::array<double, 3> to_habitat_position(const Vec3& p_world);
[[nodiscard]] Vec3 from_habitat_position(const std::array<double, 3>& p_habitat);
/// Habitat rotation quaternion [x, y, z, w] (about +y, agent facing -z) of a z-up yaw, and back.
[[nodiscard]] std::array<double, 4> to_habitat_rotation(double yaw_rad);
[[nodiscard]] double from_habitat_rotation(const std::array<double, 4>& q_xyzw);

/// Oracle policy for ObjectNav (like Habitat's ShortestPathFollower): follows
/// the steepest descent of a GoalDistanceField with the discrete actions and
/// stops within `stop_distance_m`. Used to prove episodes are solvable.
class ShortestPathFollower {
 public:
  ShortestPathFollower(const GoalDistanceField& field, double stop_distance_m = 0.1, double lookahead_m = 0.6);
  /// Next action for the agent's current state.
  [[nodiscard]] Action next_action(const Agent& agent) const;

 private:
  const GoalDistanceField* field_;
  double stop_distance_m_, lookahead_m_;
};

/// Why an episode ended.
enum class EpisodeEnd { kStopCalled, kStepLimit, kNoFrontier, kStuck };
/// Name of an episode end ("stop_called", "step_limit", ...).
[[nodiscard]] const char* to_string(EpisodeEnd end);
/// Failure category of an unsuccessful episode.
enum class FailureCategory { kNone, kFalsePositive, kStepOut, kNoFrontier, kStuck };
[[nodiscard]] const char* to_string(FailureCategory f);

/// Settings of the metrics (paper: success distance 0.2 m; Habitat's task uses 0.1 m).
struct MetricsConfig {
  double success_distance_m = 0.2;
  int max_steps = 500;
  [[nodiscard]] Validation validate() const;
};

/// Per-episode results.
struct EpisodeMetrics {
  bool success = false;
  double spl = 0;
  double soft_spl = 0;
  double distance_to_goal_m = 0;   ///< at the end
  double geodesic_distance_m = 0;  ///< l: DistanceToGoal at reset
  double path_length_m = 0;        ///< p: sum of step displacements
  int steps = 0;
  FailureCategory failure = FailureCategory::kNone;
};

/// SPL = S * l / max(l, p).
[[nodiscard]] double spl(bool success, double l_m, double p_m);
/// SoftSPL = max(0, 1 - d / l) * l / max(l, p).
[[nodiscard]] double soft_spl(double d_m, double l_m, double p_m);
/// SPT = S * (1 - t / T_timeout) (paper, Sec. VI-A), clamped at 0.
[[nodiscard]] double spt(bool success, double t_s, double timeout_s);
/// Success = stop called and DistanceToGoal < success_distance; the rest follows INTERFACES.md.
[[nodiscard]] EpisodeMetrics evaluate_episode(EpisodeEnd end, double distance_to_goal_m, double geodesic_distance_m,
                                              double path_length_m, int steps,
                                              const MetricsConfig& config = MetricsConfig());

}  // namespace travexplorer::sim
