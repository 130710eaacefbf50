// libFuzzer target: OctoMap .bt / .ot files (load_octomap, the .bt loader of
// travexplorer-plan). The first byte picks the extension.
#include <string>

#include "travexplorer/map/octomap_io.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  if (size < 1) return 0;
  const std::string ext = (data[0] & 1) ? ".ot" : ".bt";
  const std::string path =
      fuzz::write_scratch("map" + ext, std::string_view(reinterpret_cast<const char*>(data + 1), size - 1));
  fuzz::expect_clean([&] {
    const VoxelMap map = load_octomap(path);
    TRAVEXPLORER_FUZZ_CHECK(map.geometry().resolution_m() > 0);
  });
  return 0;
}
