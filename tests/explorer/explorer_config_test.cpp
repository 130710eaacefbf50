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

TEST(ExplorerConfig, DefaultsAreValid) { EXPECT_FALSE(ExplorerConfig{}.validate().has_value()); }

TEST(ExplorerConfig, YamlRoundTripKeepsEveryField) {
  ExplorerConfig c;
  c.map.resolution_m = 0.1;
  c.inflation.radius_xy_m = 0.25;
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
}

TEST(ExplorerConfig, BundledFileHoldsTheDefaults) {
  const std::string path = std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/configs/travexplorer.yaml";
  const ExplorerConfig c = load_explorer_config(path);
  EXPECT_EQ(to_yaml(c), to_yaml(ExplorerConfig{}));
}

TEST(ExplorerConfig, BundledFileListsEveryField) {
  std::ifstream in(std::string(TRAVEXPLORER_SOURCE_DIR) + "/data/configs/travexplorer.yaml");
  std::stringstream file;
  file << in.rdbuf();
  // Every line of the compiled defaults' YAML (a key with its value) is in the file.
  std::istringstream defaults(to_yaml(ExplorerConfig{}));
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
  EXPECT_NE(error_of("inflation:\n  radius_xy_m: -1\n").find("IncrementalInflator"), std::string::npos);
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
  Explorer e(ExplorerConfig{}, nullptr, nullptr);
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
  Explorer e(ExplorerConfig{}, nullptr, nullptr);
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
