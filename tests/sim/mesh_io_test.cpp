#include "travexplorer/sim/mesh_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "travexplorer/sim/building_generator.hpp"

namespace travexplorer::sim {
namespace {

std::string temp_dir() {
  const auto dir = std::filesystem::temp_directory_path() / "travexplorer_mesh_io_test";
  std::filesystem::create_directories(dir);
  return dir.string();
}

/// Triangle area per category: a labelling- and order-independent fingerprint.
std::map<std::string, double> area_by_category(const Scene& s) {
  std::map<std::string, double> out;
  for (uint32_t t = 0; t < s.triangles().size(); ++t) {
    const auto& tri = s.triangles()[t];
    const Vec3 a = s.vertices()[tri[0]].cast<double>(), b = s.vertices()[tri[1]].cast<double>(),
               c = s.vertices()[tri[2]].cast<double>();
    out[s.instance(s.triangle_instances()[t]).category] += 0.5 * (b - a).cross(c - a).norm();
  }
  return out;
}

void expect_same_labels(const Scene& original, const Scene& loaded, const std::string& what) {
  EXPECT_EQ(loaded.triangles().size(), original.triangles().size()) << what;
  EXPECT_EQ(loaded.instances().size(), original.instances().size()) << what;
  const auto a = area_by_category(original), b = area_by_category(loaded);
  ASSERT_EQ(a.size(), b.size()) << what;
  for (const auto& [cat, area] : a) {
    ASSERT_TRUE(b.count(cat)) << what << ": lost category " << cat;
    EXPECT_NEAR(b.at(cat), area, 1e-3 * area + 1e-4) << what << ": " << cat;
  }
  EXPECT_TRUE(loaded.bounds().isApprox(original.bounds(), 1e-5)) << what;
  // Every toilet stays a toilet on its floor.
  for (int id : original.instances_of("toilet")) {
    bool found = false;
    for (const Instance& inst : loaded.instances())
      found = found || (inst.category == "toilet" && inst.floor == original.instance(id).floor &&
                        inst.bounds.isApprox(original.instance(id).bounds, 1e-5));
    EXPECT_TRUE(found) << what;
  }
}

class MeshIo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    BuildingConfig cfg;
    cfg.num_floors = 2;
    building_ = new Building(generate_building(cfg, 31));
  }
  static void TearDownTestSuite() { delete building_; }
  static inline Building* building_ = nullptr;
};

TEST_F(MeshIo, ObjRoundTripKeepsCategoriesByName) {
  const std::string path = temp_dir() + "/building.obj";
  export_scene(building_->scene, path);
  expect_same_labels(building_->scene, import_scene(path), "obj");
}

TEST_F(MeshIo, GlbRoundTripKeepsCategoriesByNameAndConvertsYUp) {
  const std::string path = temp_dir() + "/building.glb";
  export_scene(building_->scene, path);
  expect_same_labels(building_->scene, import_scene(path), "glb");
  MeshImportConfig raw;
  raw.gltf_is_y_up = false;
  const Scene y_up = import_scene(path, raw);
  EXPECT_NEAR(y_up.bounds().max().y(), building_->scene.bounds().max().z(), 1e-4);  // y holds the height
}

TEST_F(MeshIo, PlyRoundTripKeepsCategoriesByColour) {
  const std::string path = temp_dir() + "/building.ply";
  export_scene(building_->scene, path);
  ASSERT_TRUE(std::filesystem::exists(temp_dir() + "/building.semantic.txt"));
  expect_same_labels(building_->scene, import_scene(path), "ply");
}

TEST_F(MeshIo, Hm3dLayoutRoundTrip) {
  export_hm3d_scene(building_->scene, temp_dir(), "GEN31");
  for (const char* f : {"GEN31.glb", "GEN31.semantic.glb", "GEN31.semantic.txt"})
    ASSERT_TRUE(std::filesystem::exists(temp_dir() + "/" + f)) << f;
  std::ifstream table(temp_dir() + "/GEN31.semantic.txt");
  std::string first;
  std::getline(table, first);
  EXPECT_EQ(first, "HM3D Semantic Annotations");
  const Scene s = load_hm3d_scene(temp_dir() + "/GEN31.glb");
  expect_same_labels(building_->scene, s, "hm3d");
  EXPECT_GT(s.rooms().size(), 0u);  // regions become rooms
}

TEST(MeshIoErrors, DefaultConfigIsValid) {
  EXPECT_FALSE(MeshImportConfig{}.validate().has_value());
  MeshImportConfig bad;
  bad.floor_to_floor_m = -3;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "MeshImportConfig.floor_to_floor_m");
}

TEST(MeshIoErrors, NameTheFileAndTheProblem) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { (void)import_scene(temp_dir() + "/missing.obj"); }).find("missing.obj: file not found"),
            std::string::npos);
  const std::string garbage = temp_dir() + "/garbage.glb";
  std::ofstream(garbage) << "not a glb";
  EXPECT_NE(message([&] { (void)import_scene(garbage); }).find("garbage.glb"), std::string::npos);
  Scene s;
  s.add_box(s.add_instance("chair", -1, 0), Box3(Vec3(0, 0, 0), Vec3(1, 1, 1)));
  EXPECT_NE(message([&] { export_scene(s, temp_dir() + "/x.stl"); }).find("unsupported extension"), std::string::npos);
  // A PLY whose semantic table lacks a colour.
  const std::string ply = temp_dir() + "/lonely.ply";
  export_scene(s, ply);
  std::ofstream(temp_dir() + "/lonely.semantic.txt") << "HM3D Semantic Annotations\n";
  EXPECT_NE(message([&] { (void)import_scene(ply); }).find("not in the table"), std::string::npos);
  std::ofstream(temp_dir() + "/lonely.semantic.txt") << "wrong header\n";
  EXPECT_NE(message([&] { (void)import_scene(ply); }).find("lonely.semantic.txt:1"), std::string::npos);
}

}  // namespace
}  // namespace travexplorer::sim
