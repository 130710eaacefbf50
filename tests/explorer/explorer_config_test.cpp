// The explorer's YAML config: round trip, the bundled file, and bad input.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "travexplorer/explorer/explorer.hpp"

namespace travexplorer {
namespace {

std::string error_of(const std::string& yaml) {
  try {
    (void)parse_explorer_config(yaml, "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ExplorerConfig, DefaultsAreValid) {
  const ExplorerConfig defaults;
  EXPECT_FALSE(defaults.validate().has_value());
}

TEST(ExplorerConfig, YamlRoundTripKeepsEveryField) {
  ExplorerConfig c;
  c.map.resolution_m = 0.1;
  RobotBody body;
  body.radius_m = 0.25;
  body.trunk.top_m = 0.45;
  c.set_robot(body);
  c.tour.lambda_s_m = 3.5;
  c.tour.atsp.time_limit_s = 0.01;
  c.behaviour.traversable_categories = {"floor", "stairs", "carpet"};
  c.method.frontier_mode = FrontierMode::Projected2D;
  c.traversability.penetrating = false;
  const std::string text = to_yaml(c);
  const ExplorerConfig back = parse_explorer_config(text, "roundtrip.yaml");
  EXPECT_EQ(to_yaml(back), text);
  EXPECT_DOUBLE_EQ(back.map.resolution_m, 0.1);
  EXPECT_EQ(back.behaviour.traversable_categories.back(), "carpet");
  EXPECT_EQ(back.method.frontier_mode, FrontierMode::Projected2D);
  EXPECT_FALSE(back.traversability.penetrating);
  EXPECT_DOUBLE_EQ(back.inflation.radius_xy_m, 0.25);
  EXPECT_DOUBLE_EQ(back.control.continuous.body.height_m, 0.45);
}

TEST(ExplorerConfig, TheBodyIsDeclaredOnceAndEveryDerivedFieldFollowsIt) {
  RobotBody body;
  body.height_m = 1.1;
  body.radius_m = 0.3;
  body.max_climb_m = 0.15;
  body.max_slope_deg = 30;
  body.foothold_radius_m = 0.1;
  body.trunk = TrunkBox{0.9, 0.4, 0.5, 0.2};
  ExplorerConfig c;
  c.set_robot(body);
  ASSERT_FALSE(c.validate().has_value()) << c.validate()->what();
  EXPECT_DOUBLE_EQ(c.traversability.h_max_m, 1.1);
  EXPECT_DOUBLE_EQ(c.traversability.robot_height_m, 1.1);
  EXPECT_DOUBLE_EQ(c.traversability.max_climb_m, 0.15);
  EXPECT_DOUBLE_EQ(c.traversability.max_slope_deg, 30);
  EXPECT_DOUBLE_EQ(c.traversability.footprint_radius_m, 0.3);
  EXPECT_DOUBLE_EQ(c.inflation.radius_xy_m, 0.3);
  EXPECT_DOUBLE_EQ(c.inflation.max_height_m, 1.1);
  EXPECT_DOUBLE_EQ(c.frontier.column_half_height_m, 0.15);
  EXPECT_DOUBLE_EQ(c.frontier.band_max_m, 1.1);
  EXPECT_DOUBLE_EQ(c.path.foothold_radius_m, 0.1);
  EXPECT_DOUBLE_EQ(c.path.max_climb_m, 0.15);
  EXPECT_DOUBLE_EQ(c.control.continuous.body.length_m, 0.9);
  EXPECT_DOUBLE_EQ(c.control.continuous.body.width_m, 0.4);
  EXPECT_DOUBLE_EQ(c.control.continuous.body.height_m, 0.5);
  EXPECT_DOUBLE_EQ(c.control.continuous.body.bottom_clearance_m, 0.2);
  EXPECT_EQ(body_derived_fields().size(), 15u);
  // A component field set by hand no longer agrees with the body: refused, naming both.
  c.path.max_climb_m = 0.2;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "path.max_climb_m");
  EXPECT_NE(c.validate()->message.find("robot.max_climb_m"), std::string::npos) << c.validate()->message;
  // ... and so is a body changed without set_robot.
  ExplorerConfig d;
  d.robot.height_m = 1.0;
  ASSERT_TRUE(d.validate().has_value());
  EXPECT_EQ(d.validate()->field, "traversability.h_max_m");
}

TEST(ExplorerConfig, TheRobotBlockSetsTheBodyOfEveryComponent) {
  const ExplorerConfig c = parse_explorer_config("robot:\n  max_climb_m: 0.15\n  trunk:\n    top_m: 0.5\n", "r.yaml");
  EXPECT_DOUBLE_EQ(c.robot.max_climb_m, 0.15);
  EXPECT_DOUBLE_EQ(c.traversability.max_climb_m, 0.15);
  EXPECT_DOUBLE_EQ(c.path.max_climb_m, 0.15);
  EXPECT_DOUBLE_EQ(c.frontier.column_half_height_m, 0.15);
  EXPECT_DOUBLE_EQ(c.control.continuous.body.height_m, 0.5);
  EXPECT_NE(error_of("robot:\n  wingspan_m: 1\n").find("test.yaml:2: robot.wingspan_m: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("robot:\n  trunk: 1\n").find("robot.trunk: expected a mapping of keys"), std::string::npos)
      << error_of("robot:\n  trunk: 1\n");
}

TEST(ExplorerConfig, KeysDerivedFromTheBodyAreRefusedSayingWhereTheyMoved) {
  int yaml_keys = 0;
  for (const BodyDerivedField& f : body_derived_fields()) {
    const std::string path(f.path);
    if (path.rfind("control.body.", 0) == 0) continue;  // the collision box never had YAML keys
    ++yaml_keys;
    const size_t dot = path.find('.');
    const std::string yaml = path.substr(0, dot) + ":\n  " + path.substr(dot + 1) + ": 0.2\n";
    const std::string msg = error_of(yaml);
    SCOPED_TRACE(yaml);
    EXPECT_NE(msg.find("test.yaml:2: " + path + ": is derived from the robot's body"), std::string::npos) << msg;
    EXPECT_NE(msg.find("set " + std::string(f.body_path) + " in the robot: block"), std::string::npos) << msg;
  }
  EXPECT_EQ(yaml_keys, 11);
}

TEST(ExplorerConfig, InvariantsBetweenComponentsAreChecked) {
  ExplorerConfig c;
  c.inflation.min_height_m = 0.2;  // = the max climb: a step's edge would inflate the tread below
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "inflation.min_height_m");
  ExplorerConfig f;
  RobotBody wide_step;
  wide_step.foothold_radius_m = 0.2;  // beyond the 0.18 m radius: a step could jump over a wall
  f.set_robot(wide_step);
  ASSERT_TRUE(f.validate().has_value());
  EXPECT_EQ(f.validate()->field, "robot.foothold_radius_m");
  ExplorerConfig e;
  e.execute.front_max_height_m = 0.95;  // above the robot: v_front would mark what the robot passes under
  ASSERT_TRUE(e.validate().has_value());
  EXPECT_EQ(e.validate()->field, "execute.front_min_height_m");
  EXPECT_NE(error_of("robot:\n  max_climb_m: 0.3\n").find("inflation.min_height_m: must exceed robot.max_climb_m"),
            std::string::npos)
      << error_of("robot:\n  max_climb_m: 0.3\n");
}

TEST(ExplorerConfig, BundledFileHoldsTheDefaults) {
  const std::string path = std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/configs/travexplorer.yaml";
  const ExplorerConfig c = load_explorer_config(path);
  const ExplorerConfig defaults;
  EXPECT_EQ(to_yaml(c), to_yaml(defaults));
}

TEST(ExplorerConfig, BundledFileListsEveryField) {
  std::ifstream in(std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/configs/travexplorer.yaml");
  std::stringstream file;
  file << in.rdbuf();
  // Every line of the compiled defaults' YAML (a key with its value) is in the file.
  const ExplorerConfig compiled;
  std::istringstream defaults(to_yaml(compiled));
  for (std::string line; std::getline(defaults, line);)
    EXPECT_NE(file.str().find(line + "\n"), std::string::npos) << "missing from the bundled config: " << line;
}

TEST(ExplorerConfig, MethodNameAppliesTheMethodThenKeysOverride) {
  const ExplorerConfig c = parse_explorer_config("method:\n  name: frontier2d-value\n  value_map: false\n", "m.yaml");
  EXPECT_EQ(c.method.frontier_mode, FrontierMode::Projected2D);
  EXPECT_TRUE(c.method.single_floor);
  EXPECT_FALSE(c.method.value_map);
}

TEST(ExplorerConfig, BadInputNamesFileLineAndField) {
  EXPECT_NE(error_of("map:\n  resolution_m: abc\n").find("test.yaml:2: map.resolution_m: expected a number"),
            std::string::npos);
  EXPECT_NE(error_of("map:\n  resolution: 0.05\n").find("map.resolution: unknown key"), std::string::npos);
  EXPECT_NE(error_of("map:\n  resolution_m: .nan\n").find("finite"), std::string::npos);
  EXPECT_NE(error_of("inflation:\n  min_height_m: -1\n").find("IncrementalInflator"), std::string::npos);
  EXPECT_NE(error_of("robot:\n  radius_m: -1\n").find("robot.radius_m: must be in"), std::string::npos);
  EXPECT_NE(error_of("map: [1, 2\n").find("malformed YAML"), std::string::npos);
  EXPECT_NE(error_of("method:\n  name: magic\n").find("unknown method 'magic'"), std::string::npos);
  EXPECT_NE(error_of("traversability:\n  penetrating: maybe\n").find("expected true or false"), std::string::npos);
  EXPECT_NE(error_of("explorer:\n  look_around_turns: 99999999999\n").find("out of range"), std::string::npos);
  EXPECT_THROW((void)load_explorer_config("/nonexistent/x.yaml"), InputError);
}

TEST(ExplorerConfig, RetiredKeysAreRefusedWithWhatBecameOfThem) {
  EXPECT_NE(error_of("explorer:\n  floor_first_strict: false\n")
                .find("test.yaml:2: explorer.floor_first_strict: was removed: the storey rule is always strict"),
            std::string::npos);
  EXPECT_NE(error_of("method:\n  semantics: false\n").find("use method.value_map"), std::string::npos);
  for (const char* key : {"traversability:\n  skip_known_air: true\n", "tour:\n  front_cost_on_robot_row_only: true\n",
                          "explorer:\n  off_floor_penalty_m: 6\n", "explorer:\n  stairs_as_frontiers: true\n",
                          "explorer:\n  stairs_near_m: 2\n"})
    EXPECT_NE(error_of(key).find("was removed"), std::string::npos) << key;
}

TEST(ExplorerConfig, MethodsAndAblations) {
  for (std::string_view m : explorer_methods()) {
    ExplorerConfig c;
    apply_method(c, m);
    EXPECT_FALSE(c.validate().has_value()) << m;
    for (std::string_view a : explorer_ablations()) {
      ExplorerConfig d = c;
      apply_ablation(d, a);
      EXPECT_FALSE(d.validate().has_value()) << m << "+" << a;
    }
  }
  ExplorerConfig c;
  EXPECT_THROW(apply_method(c, "vlfm"), ConfigError);
  EXPECT_THROW(apply_ablation(c, "no-brain"), ConfigError);
  apply_ablation(c, "no-penetration");
  EXPECT_FALSE(c.traversability.penetrating);
  EXPECT_EQ(c.method.name, "travexplorer+no-penetration");
}

TEST(Explorer, RejectsBadObservations) {
  const ExplorerConfig config;
  Explorer e(config, nullptr, nullptr);
  e.reset("chair");
  ExplorerObservation obs;
  obs.K = CameraIntrinsics::from_hfov(64, 48, 79.0);
  std::vector<float> depth(32 * 24, 1.0f);
  obs.depth = {depth.data(), 32, 24};
  EXPECT_THROW(e.step(obs), InputError);  // size differs from K
  std::vector<float> ok(64 * 48, 1.0f);
  obs.depth = {ok.data(), 64, 48};
  obs.T_world_camera.matrix()(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(e.step(obs), InputError);
  EXPECT_THROW(e.reset(""), InputError);
}

TEST(Explorer, LookAroundComesFirst) {
  const ExplorerConfig config;
  Explorer e(config, nullptr, nullptr);
  e.reset("toilet");
  ExplorerObservation obs;
  obs.K = CameraIntrinsics::from_hfov(64, 48, 79.0);
  std::vector<float> depth(64 * 48, std::numeric_limits<float>::quiet_NaN());
  obs.depth = {depth.data(), 64, 48};
  obs.T_world_camera = camera_pose(Vec3(0, 0, 0.88), 0.0, 0.0);
  EXPECT_EQ(e.step(obs).action, ExplorerAction::LookDown);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(e.step(obs).action, ExplorerAction::TurnLeft) << i;
  EXPECT_EQ(e.step(obs).action, ExplorerAction::LookUp);
  EXPECT_EQ(e.perception_queries().front(), "toilet");
  EXPECT_EQ(e.value_prompt(), "Seems like there is a toilet ahead.");
}

}  // namespace
}  // namespace travexplorer
