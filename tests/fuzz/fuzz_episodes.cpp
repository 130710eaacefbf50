// libFuzzer target: Habitat ObjectNav episode files (read_objectnav_dataset)
// and the generator record they may carry (scene_cache_config). The first
// byte picks the form: plain .json, raw bytes as .json.gz (the gzip reader on
// corrupt streams), or the input gzip'd into a .json.gz (the JSON reader
// behind gzip).
#include <zlib.h>

#include <string>

#include "travexplorer/sim/benchmark_set.hpp"
#include "travexplorer/sim/objectnav.hpp"
#include "fuzz_common.hpp"

namespace {
std::string gzip(std::string_view in) {
  z_stream zs{};
  if (deflateInit2(&zs, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) __builtin_trap();
  std::string out(deflateBound(&zs, uLong(in.size())) + 32, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = uInt(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = uInt(out.size());
  if (deflate(&zs, Z_FINISH) != Z_STREAM_END) __builtin_trap();
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  if (size < 1) return 0;
  const std::string_view body(reinterpret_cast<const char*>(data + 1), size - 1);
  std::string path;
  switch (data[0] % 3) {
    case 0: path = fuzz::write_scratch("episodes.json", body); break;
    case 1: path = fuzz::write_scratch("episodes.json.gz", body); break;
    default: path = fuzz::write_scratch("episodes.json.gz", gzip(body)); break;
  }
  fuzz::expect_clean([&] {
    const sim::ObjectNavDataset set = sim::read_objectnav_dataset(path);
    for (const sim::ObjectNavEpisode& e : set.episodes) {
      TRAVEXPLORER_FUZZ_CHECK(e.start_position.allFinite());
      TRAVEXPLORER_FUZZ_CHECK(std::isfinite(e.start_yaw_rad));
    }
    const sim::SceneCacheConfig cache = sim::scene_cache_config(set, fuzz::scratch_dir().string());
    TRAVEXPLORER_FUZZ_CHECK(!cache.validate());
  });
  return 0;
}
