#pragma once
/// Benchmark sets: generated buildings exported in the HM3D layout under a
/// scenes directory plus one Habitat ObjectNav episode file over all of them
/// (scene ids relative to the scenes directory, as Habitat's scenes_dir), and
/// the loading side: scene ids resolved to scenes, a per-scene cache of the
/// ray tracer, navigability graph and goal distance fields shared by workers.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/mesh_io.hpp"
#include "travexplorer/sim/nav_graph.hpp"
#include "travexplorer/sim/objectnav.hpp"
#include "travexplorer/sim/ray_tracer.hpp"

namespace travexplorer::sim {

/// Settings of generate_benchmark_set(). Episodes are drawn per building in
/// three classes, cross-floor up, cross-floor down and single-floor: every
/// (start node, category) pair with a geodesic in [min, max] is classified by
/// the floor of its closest goal, then each episode draws a category
/// uniformly among those the class has and a start uniformly among its nodes.
struct BenchmarkSetConfig {
  /// One generated building per seed (distinct), named scene_prefix + 4-digit seed.
  std::vector<uint64_t> building_seeds;
  BuildingConfig building;  ///< shared by all buildings (num_floors 0 draws it per seed)
  int episodes_per_building = 10;
  /// Share of cross-floor episodes per multi-floor building; they are split
  /// evenly into up (start floor below the goal's) and down, at least one each
  /// when the fraction is > 0.
  double cross_floor_fraction = 0.5;
  /// When true every multi-floor building must give both an up and a down
  /// episode; when false (default) a building short of one direction gives
  /// its share to the other and only the whole set must have both.
  bool both_directions_per_building = false;
  double min_geodesic_m = 1.0;
  double max_geodesic_m = 40.0;
  std::vector<std::string> categories = hm3d_categories();
  double view_point_distance_m = 1.0;
  std::string scene_prefix = "gen-";
  AgentConfig agent;         ///< body used for navigability (Habitat's defaults)
  NavGraphConfig nav_graph;  ///< ground truth used for the geodesics (default 0.1 m)
  [[nodiscard]] Validation validate() const;
};

/// Scene name of a building seed: prefix + seed zero-padded to 4 digits ("gen-0007").
[[nodiscard]] std::string benchmark_scene_name(const std::string& prefix, uint64_t seed);

/// Generates every building, writes it in the HM3D layout as
/// `<scenes_dir>/<name>/<name>.glb` (+ `.semantic.glb`, `.semantic.txt`),
/// reloads it with load_episode_scene (so the ground truth is computed on
/// exactly the scene a runner loads), builds its NavGraph and draws its
/// episodes. Scene ids are "<name>/<name>.glb" (relative to scenes_dir),
/// episode ids 0..N-1 over the whole set. With cross_floor_fraction > 0 and
/// a multi-floor building, the set has at least one up and one down episode. The generator settings, seeds and
/// per-building summaries are stored in ObjectNavDataset::generator_json (key
/// "travexplorer_generator" of the episode file). Deterministic for
/// (config, seed). Throws ConfigError on a bad config, InputError when a file
/// cannot be written or a building cannot provide its episodes.
[[nodiscard]] ObjectNavDataset generate_benchmark_set(const BenchmarkSetConfig& config, const std::string& scenes_dir,
                                                      uint64_t seed);

/// Path of `scene_id` under `scenes_dir` the way Habitat resolves it: a leading
/// "data/scene_datasets/" is stripped, an absolute scene id is kept as is.
[[nodiscard]] std::string resolve_scene_path(const std::string& scene_id, const std::string& scenes_dir);

/// Loads the scene of an episode: the HM3D layout when `<stem>.semantic.glb`
/// lies beside a `.glb` (labels from the semantic mesh and table), otherwise
/// OBJ / PLY / GLB through import_scene. Throws InputError naming the file
/// when it is missing or malformed.
[[nodiscard]] Scene load_episode_scene(const std::string& scene_id, const std::string& scenes_dir,
                                       const MeshImportConfig& config = MeshImportConfig());

/// Goals of an episode: dataset.goals_by_category[goals_key(scene_id, category)].
/// Throws InputError naming the episode and the missing key.
[[nodiscard]] const std::vector<ObjectGoal>& episode_goals(const ObjectNavDataset& dataset,
                                                           const ObjectNavEpisode& episode);

/// Settings of SceneCache (they must match the ones the episodes were made with).
struct SceneCacheConfig {
  std::string scenes_dir = ".";
  MeshImportConfig import;
  AgentConfig agent;
  NavGraphConfig nav_graph;
  [[nodiscard]] Validation validate() const;
};

/// Cache settings matching how `dataset` was generated: the agent body and
/// NavGraph settings recorded in its "travexplorer_generator" key (defaults
/// when the file has none, e.g. a Habitat file). Throws InputError naming the
/// field when the record is malformed.
[[nodiscard]] SceneCacheConfig scene_cache_config(const ObjectNavDataset& dataset, const std::string& scenes_dir);

/// One loaded scene with its ground truth, built once and immutable afterwards.
/// Non-copyable, non-movable (the tracer points into `scene`).
struct LoadedScene {
  LoadedScene() = default;
  LoadedScene(const LoadedScene&) = delete;
  LoadedScene& operator=(const LoadedScene&) = delete;

  std::string scene_id;
  std::string path;  ///< resolved file
  Scene scene;
  std::unique_ptr<RayTracer> tracer;
  std::unique_ptr<NavGraph> graph;
  /// DistanceToGoal field per category that has goals for this scene in the dataset.
  std::map<std::string, GoalDistanceField> goal_fields;
  /// Field of `category`; throws InputError when the dataset has no goals for it here.
  [[nodiscard]] const GoalDistanceField& goal_field(const std::string& category) const;
};

/// Per-scene cache for an episode runner: the first get() of a scene id loads
/// the scene and builds its RayTracer, NavGraph and the goal fields of every
/// category the dataset lists for it; later calls return the same object.
/// get() is thread-safe (different scenes load concurrently, one scene once)
/// and the returned LoadedScene is immutable, so worker threads may share it:
/// RayTracer queries and NavGraph / GoalDistanceField queries are const and
/// keep no scratch state. Each worker needs its own Agent and RgbdCamera.
class SceneCache {
 public:
  using Config = SceneCacheConfig;
  /// `dataset` (may be null: no goal fields) must outlive the cache.
  explicit SceneCache(const ObjectNavDataset* dataset, const Config& config = Config());
  /// Loads on first use; rethrows the InputError of a failed load (and retries on the next call).
  [[nodiscard]] const LoadedScene& get(const std::string& scene_id);
  /// Number of scenes loaded so far.
  [[nodiscard]] size_t size() const;
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  struct Slot {
    std::once_flag once;
    std::unique_ptr<LoadedScene> scene;
  };
  const ObjectNavDataset* dataset_;
  Config config_;
  mutable std::mutex mutex_;
  std::map<std::string, std::unique_ptr<Slot>> slots_;
  size_t num_loaded_ = 0;
};

}  // namespace travexplorer::sim
