#include "travexplorer/sim/objectnav.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

namespace travexplorer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "travexplorer_sim_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

TEST(ObjectNavConfig, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(EpisodeGeneratorConfig{}.validate().has_value());
  EXPECT_EQ(EpisodeGeneratorConfig{}.categories, hm3d_categories());
  EpisodeGeneratorConfig bad;
  bad.cross_floor_fraction = 1.5;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "EpisodeGeneratorConfig.cross_floor_fraction");
  MetricsConfig m;
  m.success_distance_m = 0;
  ASSERT_TRUE(m.validate().has_value());
  EXPECT_EQ(m.validate()->field, "MetricsConfig.success_distance_m");
}

TEST(ObjectNavMetrics, MatchTheHabitatDefinitions) {
  EXPECT_FALSE(MetricsConfig{}.validate().has_value());
  EXPECT_DOUBLE_EQ(MetricsConfig{}.success_distance_m, 0.2);
  // SPL = S * l / max(l, p).
  EXPECT_DOUBLE_EQ(spl(true, 5.0, 10.0), 0.5);
  EXPECT_DOUBLE_EQ(spl(true, 5.0, 4.0), 1.0);
  EXPECT_DOUBLE_EQ(spl(false, 5.0, 5.0), 0.0);
  // SoftSPL = max(0, 1 - d/l) * l / max(l, p).
  EXPECT_DOUBLE_EQ(soft_spl(1.0, 4.0, 8.0), 0.75 * 0.5);
  EXPECT_DOUBLE_EQ(soft_spl(6.0, 4.0, 8.0), 0.0);
  EXPECT_DOUBLE_EQ(soft_spl(0.0, 4.0, 2.0), 1.0);
  // SPT = SR (1 - t / T).
  EXPECT_DOUBLE_EQ(spt(true, 75.0, 300.0), 0.75);
  EXPECT_DOUBLE_EQ(spt(false, 75.0, 300.0), 0.0);
  // Success needs stop and DistanceToGoal strictly below 0.2 m.
  EpisodeMetrics m = evaluate_episode(EpisodeEnd::kStopCalled, 0.19, 6.0, 12.0, 80);
  EXPECT_TRUE(m.success);
  EXPECT_DOUBLE_EQ(m.spl, 0.5);
  EXPECT_EQ(m.failure, FailureCategory::kNone);
  m = evaluate_episode(EpisodeEnd::kStopCalled, 0.2, 6.0, 12.0, 80);
  EXPECT_FALSE(m.success);
  EXPECT_EQ(m.failure, FailureCategory::kFalsePositive);
  EXPECT_DOUBLE_EQ(m.spl, 0.0);
  EXPECT_NEAR(m.soft_spl, (1 - 0.2 / 6.0) * 0.5, 1e-12);
  EXPECT_EQ(evaluate_episode(EpisodeEnd::kStepLimit, 0.0, 6.0, 12.0, 500).failure, FailureCategory::kStepOut);
  EXPECT_FALSE(evaluate_episode(EpisodeEnd::kStepLimit, 0.0, 6.0, 12.0, 500).success);
  EXPECT_EQ(evaluate_episode(EpisodeEnd::kNoFrontier, 3.0, 6.0, 12.0, 90).failure, FailureCategory::kNoFrontier);
  EXPECT_EQ(evaluate_episode(EpisodeEnd::kStuck, 3.0, 6.0, 12.0, 90).failure, FailureCategory::kStuck);
  MetricsConfig habitat;
  habitat.success_distance_m = 0.1;
  EXPECT_FALSE(evaluate_episode(EpisodeEnd::kStopCalled, 0.15, 6.0, 6.0, 30, habitat).success);
}

TEST(ObjectNav, CategoryOnStartFloorLooksAtEveryInstanceOfTheCategoryInTheScene) {
  ObjectNavDataset ds;
  auto goal = [](int id, const std::string& cat, int floor) {
    ObjectGoal g;
    g.object_id = id;
    g.object_category = cat;
    g.floor = floor;
    return g;
  };
  ds.goals_by_category[goals_key("a/a.glb", "bed")] = {goal(1, "bed", 1), goal(2, "bed", 0)};
  ds.goals_by_category[goals_key("a/a.glb", "tv_monitor")] = {goal(3, "tv_monitor", 1)};
  ds.goals_by_category[goals_key("b/b.glb", "bed")] = {goal(4, "bed", 2)};
  ObjectNavEpisode e;
  e.scene_id = "a/a.glb";
  e.object_category = "bed";
  e.start_floor = 0;
  e.goal_floor = 1;  // the nearest bed is upstairs; the farther one is on the start floor
  EXPECT_TRUE(category_on_start_floor(ds, e));
  e.object_category = "tv_monitor";
  EXPECT_FALSE(category_on_start_floor(ds, e));
  e.scene_id = "b/b.glb";  // another scene's beds do not count
  e.object_category = "bed";
  EXPECT_FALSE(category_on_start_floor(ds, e));
  e.object_category = "toilet";  // no goals at all
  EXPECT_FALSE(category_on_start_floor(ds, e));
}

TEST(ObjectNavIo, HabitatFrameConversionRoundTripsAndFacesTheSameWay) {
  const Vec3 p(1.5, -2.0, 3.0);
  const auto h = to_habitat_position(p);
  EXPECT_DOUBLE_EQ(h[1], 3.0);  // Habitat y is our z (up)
  EXPECT_TRUE(from_habitat_position(h).isApprox(p));
  for (double yaw : {0.0, 0.5, kPi / 2, -2.0, 3.0}) {
    const auto q = to_habitat_rotation(yaw);
    EXPECT_NEAR(std::remainder(from_habitat_rotation(q) - yaw, 2 * kPi), 0.0, 1e-12);
    // Rotate Habitat's forward (-z) by q and map back: it must be our heading.
    const Eigen::Quaterniond qh(q[3], q[0], q[1], q[2]);
    const Vec3 fwd_h = qh * Vec3(0, 0, -1);
    const Vec3 fwd = from_habitat_position({fwd_h.x(), fwd_h.y(), fwd_h.z()});
    EXPECT_NEAR(fwd.x(), std::cos(yaw), 1e-12);
    EXPECT_NEAR(fwd.y(), std::sin(yaw), 1e-12);
    EXPECT_NEAR(fwd.z(), 0.0, 1e-12);
  }
}

TEST(ObjectNav, ViewPointsAreNearTheObjectAndSeeIt) {
  Scene s;
  s.add_box(s.add_instance("floor", -1, 0), Box3(Vec3(-5, -5, -0.2), Vec3(5, 5, 0)));
  const int chair = s.add_instance("chair", -1, 0);
  s.add_box(chair, Box3(Vec3(0, 0, 0), Vec3(0.5, 0.5, 0.9)));
  // A tall wall right behind the chair hides it from the +x side.
  s.add_box(s.add_instance("wall", -1, 0), Box3(Vec3(0.6, -3, 0), Vec3(0.7, 3, 2.5)));
  const RayTracer tracer(s);
  const Agent agent(tracer);
  const NavGraph g(agent);
  const auto vps = compute_view_points(g, agent, chair, 1.0);
  ASSERT_GT(vps.size(), 20u);
  for (const ViewPoint& vp : vps) {
    const Vec3& p = vp.position;
    const double dx = std::max({0.0, -p.x(), p.x() - 0.5}), dy = std::max({0.0, -p.y(), p.y() - 0.5});
    EXPECT_LE(std::hypot(dx, dy), 1.0 + 1e-9);
    EXPECT_LT(p.x(), 0.6) << "seen through the wall";
    EXPECT_GT(vp.iou, 0.0);
    EXPECT_LE(vp.iou, 1.0);
    // Yaw points at the chair.
    EXPECT_NEAR(std::remainder(vp.yaw_rad - std::atan2(0.25 - p.y(), 0.25 - p.x()), 2 * kPi), 0.0, 1e-9);
  }
  ObjectGoal goal;
  goal.object_id = chair;
  goal.view_points = vps;
  const GoalDistanceField field(g, {goal});
  EXPECT_NEAR(field.distance(vps.front().position), 0.0, 1e-9);
  EXPECT_EQ(field.closest_goal(Vec3(-3, 0, 0)), chair);
  // From (-3, 0.25) the nearest view point is at x ~ -1 on a straight line.
  EXPECT_NEAR(field.distance(Vec3(-2.95, 0.25, 0)), 2.95 - 1.0, 0.15);
}

class GeneratedEpisodes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    BuildingConfig cfg;
    cfg.num_floors = 3;
    building_ = new Building(generate_building(cfg, 77));
    tracer_ = new RayTracer(building_->scene);
    agent_ = new Agent(*tracer_);
    NavGraphConfig gc;
    gc.resolution_m = 0.2;
    graph_ = new NavGraph(*agent_, gc);
    EpisodeGeneratorConfig ec;
    ec.num_episodes = 30;
    ec.cross_floor_fraction = 0.5;
    dataset_ = new ObjectNavDataset(generate_episodes(*building_, "generated/seed_77.glb", *graph_, *agent_, ec, 5));
  }
  static void TearDownTestSuite() {
    delete dataset_;
    delete graph_;
    delete agent_;
    delete tracer_;
    delete building_;
  }
  static inline Building* building_ = nullptr;
  static inline RayTracer* tracer_ = nullptr;
  static inline Agent* agent_ = nullptr;
  static inline NavGraph* graph_ = nullptr;
  static inline ObjectNavDataset* dataset_ = nullptr;
};

TEST_F(GeneratedEpisodes, AreReachableValidAndHalfCrossFloor) {
  const ObjectNavDataset& ds = *dataset_;
  ASSERT_EQ(ds.episodes.size(), 30u);
  int cross = 0, up = 0, down = 0;
  std::set<std::string> cats;
  for (const ObjectNavEpisode& e : ds.episodes) {
    cats.insert(e.object_category);
    EXPECT_GE(e.geodesic_distance_m, 1.0);
    EXPECT_TRUE(std::isfinite(e.geodesic_distance_m));
    EXPECT_EQ(building_->scene.instance(e.closest_goal_object_id).category, e.object_category);
    EXPECT_EQ(e.building_seed, 77u);
    if (e.cross_floor()) {
      ++cross;
      (e.goal_floor > e.start_floor ? up : down)++;
    }
    // The start pose is a valid agent pose, and the stored distance is the field's.
    Agent a(*tracer_);
    EXPECT_NO_THROW(a.reset(e.start_position, e.start_yaw_rad));
    const auto& goals = ds.goals_by_category.at(goals_key(e.scene_id, e.object_category));
    const GoalDistanceField field(*graph_, goals);
    EXPECT_NEAR(field.distance(e.start_position), e.geodesic_distance_m, 1e-9);
    // A geodesic is never shorter than the straight line to the nearest view point.
    double nearest_vp = 1e9;
    for (const ObjectGoal& g : goals)
      for (const ViewPoint& vp : g.view_points)
        nearest_vp = std::min(nearest_vp, (vp.position - e.start_position).norm());
    EXPECT_GE(e.geodesic_distance_m + 1e-6, nearest_vp);
  }
  EXPECT_EQ(cross, 15);
  EXPECT_GT(up, 0);
  EXPECT_GT(down, 0);
  EXPECT_GE(cats.size(), 3u);
  // Deterministic for a seed.
  EpisodeGeneratorConfig ec;
  ec.num_episodes = 30;
  const ObjectNavDataset again = generate_episodes(*building_, "generated/seed_77.glb", *graph_, *agent_, ec, 5);
  ASSERT_EQ(again.episodes.size(), ds.episodes.size());
  for (size_t i = 0; i < ds.episodes.size(); ++i)
    EXPECT_EQ(again.episodes[i].start_position, ds.episodes[i].start_position);
}

TEST_F(GeneratedEpisodes, AnOracleSolvesThemWithHabitatMetrics) {
  int successes = 0, cross_successes = 0;
  for (const ObjectNavEpisode& e : dataset_->episodes) {
    const auto& goals = dataset_->goals_by_category.at(goals_key(e.scene_id, e.object_category));
    const GoalDistanceField field(*graph_, goals);
    const ShortestPathFollower oracle(field);
    Agent agent(*tracer_);
    agent.reset(e.start_position, e.start_yaw_rad);
    EpisodeEnd end = EpisodeEnd::kStepLimit;
    for (int step = 0; step < 500; ++step) {
      const Action a = oracle.next_action(agent);
      agent.step(a);
      if (a == Action::kStop) {
        end = EpisodeEnd::kStopCalled;
        break;
      }
    }
    const EpisodeMetrics m = evaluate_episode(end, field.distance(agent.state().position), e.geodesic_distance_m,
                                              agent.path_length_m(), agent.num_steps());
    if (m.success) {
      ++successes;
      cross_successes += e.cross_floor();
      EXPECT_EQ(building_->floor_of(agent.state().position.z()),
                building_->scene.instance(field.closest_goal(agent.state().position)).floor);
      EXPECT_GT(m.spl, 0.8) << "oracle path far longer than the geodesic";
      EXPECT_GT(m.path_length_m, 0.9 * m.geodesic_distance_m) << "geodesic longer than a real path";
      EXPECT_LE(m.spl, 1.0);
    }
  }
  EXPECT_GE(successes, 28) << "of 30 episodes";
  EXPECT_GE(cross_successes, 14) << "of 15 cross-floor episodes";
}

TEST_F(GeneratedEpisodes, RoundTripThroughJsonAndGzip) {
  for (const std::string name : {"episodes.json", "episodes.json.gz"}) {
    const std::string path = temp_path(name);
    write_objectnav_dataset(path, *dataset_);
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
    const ObjectNavDataset r = read_objectnav_dataset(path);
    ASSERT_EQ(r.episodes.size(), dataset_->episodes.size());
    for (size_t i = 0; i < r.episodes.size(); ++i) {
      const ObjectNavEpisode &a = dataset_->episodes[i], &b = r.episodes[i];
      EXPECT_EQ(a.episode_id, b.episode_id);
      EXPECT_EQ(a.scene_id, b.scene_id);
      EXPECT_EQ(a.object_category, b.object_category);
      EXPECT_LT((a.start_position - b.start_position).norm(), 1e-9);
      EXPECT_NEAR(std::remainder(a.start_yaw_rad - b.start_yaw_rad, 2 * kPi), 0.0, 1e-9);
      EXPECT_DOUBLE_EQ(a.geodesic_distance_m, b.geodesic_distance_m);
      EXPECT_EQ(a.start_floor, b.start_floor);
      EXPECT_EQ(a.goal_floor, b.goal_floor);
      EXPECT_EQ(a.closest_goal_object_id, b.closest_goal_object_id);
      EXPECT_EQ(a.building_seed, b.building_seed);
    }
    ASSERT_EQ(r.goals_by_category.size(), dataset_->goals_by_category.size());
    for (const auto& [key, goals] : dataset_->goals_by_category) {
      const auto& rg = r.goals_by_category.at(key);
      ASSERT_EQ(rg.size(), goals.size());
      for (size_t k = 0; k < goals.size(); ++k) {
        EXPECT_EQ(rg[k].object_id, goals[k].object_id);
        ASSERT_EQ(rg[k].view_points.size(), goals[k].view_points.size());
        EXPECT_LT((rg[k].view_points[0].position - goals[k].view_points[0].position).norm(), 1e-9);
      }
    }
    EXPECT_EQ(r.category_to_task_category_id, dataset_->category_to_task_category_id);
  }
  // The file is Habitat's layout: y-up start positions and the goals_key.
  std::ifstream in(temp_path("episodes.json"));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"goals_by_category\""), std::string::npos);
  EXPECT_NE(text.find("seed_77.glb_"), std::string::npos);
  EXPECT_NE(text.find("\"view_points\""), std::string::npos);
}

TEST(ObjectNavIo, BadFilesGiveErrorsNamingFileAndField) {
  auto message_of = [](const std::string& path) {
    try {
      (void)read_objectnav_dataset(path);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string missing = temp_path("does_not_exist.json");
  EXPECT_NE(message_of(missing).find("does_not_exist.json"), std::string::npos);
  auto write = [](const std::string& path, const std::string& text) { std::ofstream(path) << text; };
  const std::string bad = temp_path("malformed.json");
  write(bad, "{\"episodes\": [");
  EXPECT_NE(message_of(bad).find("malformed JSON"), std::string::npos);
  const std::string no_scene = temp_path("no_scene.json");
  write(
      no_scene,
      R"({"episodes": [{"episode_id": "0", "start_position": [0,0,0], "start_rotation": [0,0,0,1], "object_category": "chair"}]})");
  EXPECT_NE(message_of(no_scene).find("episodes[0].scene_id: missing field"), std::string::npos)
      << message_of(no_scene);
  const std::string bad_pos = temp_path("bad_pos.json");
  write(
      bad_pos,
      R"({"episodes": [{"episode_id": "0", "scene_id": "a.glb", "start_position": [0,0], "start_rotation": [0,0,0,1], "object_category": "chair"}]})");
  EXPECT_NE(message_of(bad_pos).find("episodes[0].start_position"), std::string::npos);
  const std::string unknown = temp_path("unknown_cat.json");
  write(
      unknown,
      R"({"goals_by_category": {"a.glb_chair": []}, "episodes": [{"episode_id": "0", "scene_id": "a.glb", "start_position": [0,0,0], "start_rotation": [0,0,0,1], "object_category": "unicorn"}]})");
  EXPECT_NE(message_of(unknown).find("unknown category 'unicorn'"), std::string::npos);
  // Writing into a missing directory fails cleanly and leaves nothing behind.
  const std::string nowhere = temp_path("no_such_dir/out.json.gz");
  EXPECT_THROW(write_objectnav_dataset(nowhere, ObjectNavDataset{}), InputError);
  EXPECT_FALSE(std::filesystem::exists(nowhere));
  EXPECT_FALSE(std::filesystem::exists(nowhere + ".tmp"));
}

}  // namespace
}  // namespace travexplorer::sim
