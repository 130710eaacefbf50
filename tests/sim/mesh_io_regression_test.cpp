// Regression found by tests/fuzz/fuzz_scene (issue 10): assimp 5.2's PLY
// reader never returns on a header without "end_header", so a hostile scene
// file hung travexplorer-sim. import_scene now checks the PLY header first
// and throws an InputError naming the file and "header".
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "travexplorer/sim/mesh_io.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;

namespace {

TEST(MeshIoRegression, PlyWithoutEndHeaderIsAnInputErrorNotAHang) {
  const fs::path dir = fs::temp_directory_path() / ("travexplorer_mesh_io_regression_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 0\n"
      "property list uchar int vertex_indices\n";
  const std::string body = "0 0 0 10 11 12\n1 0 0 10 11 12\n0 1 0 10 11 12\n3 0 1 2\n";
  std::ofstream(dir / "scene.semantic.txt") << "HM3D Semantic Annotations\n0,0A0B0C,\"chair\",0\n";
  std::ofstream(dir / "scene.ply") << header << "end_headez\n" << body;  // the fuzzer's input
  const auto start = std::chrono::steady_clock::now();
  try {
    (void)sim::import_scene((dir / "scene.ply").string());
    ADD_FAILURE() << "accepted a PLY without end_header";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.ply"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("header"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  // The same file with its end_header loads.
  std::string valid = header;
  valid.replace(valid.find("element face 0"), 14, "element face 1");
  std::ofstream(dir / "scene.ply", std::ios::trunc) << valid << "end_header\n" << body;
  const sim::Scene scene = sim::import_scene((dir / "scene.ply").string());
  EXPECT_EQ(scene.instances().size(), 1u);
  EXPECT_EQ(scene.instances()[0].category, "chair");
}

}  // namespace
