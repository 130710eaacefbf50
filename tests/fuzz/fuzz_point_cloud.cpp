// libFuzzer target: the .pcd and .ply point-cloud readers of the planning
// map loader (load_point_cloud). The first byte picks the extension. Every
// returned point must be finite (non-finite points are dropped).
#include <string>

#include "travexplorer/planning/map_loader.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  if (size < 1) return 0;
  const std::string ext = (data[0] & 1) ? ".ply" : ".pcd";
  const std::string path =
      fuzz::write_scratch("cloud" + ext, std::string_view(reinterpret_cast<const char*>(data + 1), size - 1));
  fuzz::expect_clean([&] {
    const std::vector<Vec3f> points = load_point_cloud(path);
    for (const Vec3f& p : points) TRAVEXPLORER_FUZZ_CHECK(p.allFinite());
  });
  return 0;
}
