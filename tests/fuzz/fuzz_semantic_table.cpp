// libFuzzer target: the HM3D semantic table "<stem>.semantic.txt", read by
// import_scene for a fixed, valid colour-labelled PLY (one triangle of
// colour 0x0A0B0C) beside it. An accepted table gives one instance.
#include <string>

#include "travexplorer/sim/mesh_io.hpp"
#include "fuzz_common.hpp"

namespace {
const std::string& ply_path() {
  static const std::string path = travexplorer::fuzz::write_scratch(
      "scene.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n"
      "0 0 0 10 11 12\n1 0 0 10 11 12\n0 1 0 10 11 12\n3 0 1 2\n");
  return path;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  const std::string& ply = ply_path();
  fuzz::write_scratch("scene.semantic.txt", std::string_view(reinterpret_cast<const char*>(data), size));
  fuzz::expect_clean([&] {
    const sim::Scene scene = sim::import_scene(ply);
    TRAVEXPLORER_FUZZ_CHECK(scene.triangles().size() == 1);
    TRAVEXPLORER_FUZZ_CHECK(scene.instances().size() >= 1);
  });
  return 0;
}
