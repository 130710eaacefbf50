// libFuzzer target: scene files through the assimp wrappers (import_scene):
// the first byte picks OBJ (labels from names), PLY (labels from vertex
// colours, with a fixed semantic table beside it) or GLB. Every triangle of
// an accepted scene must refer to an existing instance and vertex.
#include <string>

#include "travexplorer/sim/mesh_io.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  if (size < 1) return 0;
  static const bool table_written = [] {
    fuzz::write_scratch(
        "scene.semantic.txt",
        "HM3D Semantic Annotations\n0,0A0B0C,\"chair\",0\n1,FF0000,\"floor\",0\n2,000000,\"wall\",-1\n");
    return true;
  }();
  (void)table_written;
  static const char* const kExt[] = {".obj", ".ply", ".glb"};
  const std::string path = fuzz::write_scratch(std::string("scene") + kExt[data[0] % 3],
                                               std::string_view(reinterpret_cast<const char*>(data + 1), size - 1));
  fuzz::expect_clean([&] {
    const sim::Scene scene = sim::import_scene(path);
    const auto& tris = scene.triangles();
    TRAVEXPLORER_FUZZ_CHECK(tris.size() == scene.triangle_instances().size());
    for (size_t t = 0; t < tris.size(); ++t) {
      const int id = scene.triangle_instances()[t];
      TRAVEXPLORER_FUZZ_CHECK(id >= 0 && size_t(id) < scene.instances().size());
      for (uint32_t v : tris[t]) TRAVEXPLORER_FUZZ_CHECK(v < scene.vertices().size());
    }
  });
  return 0;
}
