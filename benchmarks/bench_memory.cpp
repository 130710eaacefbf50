// Memory of the whole map stack on a 40 x 40 x 10 m building explored at
// 0.05 m: every voxel of the volume observed (free or occupied), three floors
// with a grid of rooms, then static traversability, full inflation and the
// ESDF. Reports bytes per allocated voxel across all layers and the process's
// resident size. Settings are frozen: do not change them between versions.
// The stages are called one by one, in TraversableMapper::build_static's
// order, rather than through the mapper: the resident size is read between
// them, the full pass's change lists are released before it, and the ESDF
// covers the whole volume (build_static covers the traversable voxels' box).

#include <benchmark/benchmark.h>

#include <malloc.h>

#include <fstream>
#include <string>
#include <vector>

#include "travexplorer/map/esdf.hpp"
#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/voxel_map.hpp"

namespace tx = travexplorer;

namespace {

double status_mib(const char* key) {  // VmRSS / VmHWM from /proc/self/status, MiB
  std::ifstream in("/proc/self/status");
  std::string k;
  while (in >> k) {
    if (k == key) {
      double kb = 0;
      in >> kb;
      return kb / 1024.0;
    }
    std::getline(in, k);
  }
  return -1.0;
}

void BM_MapMemory40x40x10(benchmark::State& state) {
  for (auto _ : state) {
    const double rss_before = status_mib("VmRSS:");
    tx::VoxelMap map{tx::VoxelMapConfig{}};
    const int X = 800, Y = 800, Z = 200;  // 40 x 40 x 10 m at 0.05 m
    const int floor_k[3] = {0, 66, 132};  // floors every 3.3 m
    std::vector<tx::VoxelIndex> free_row, occ;
    for (int z = 0; z < Z; ++z) {
      occ.clear();
      free_row.clear();
      bool is_floor = false;
      for (int f : floor_k) is_floor |= (z >= f && z < f + 4);
      for (int y = 0; y < Y; ++y)
        for (int x = 0; x < X; ++x) {
          // walls every 5 m in x and y with a 1 m door in each wall segment
          const bool wall = (x % 100 < 2 || y % 100 < 2) && !((x % 100) >= 40 && (x % 100) < 60) &&
                            !((y % 100) >= 40 && (y % 100) < 60);
          ((is_floor || wall) ? occ : free_row).push_back({x, y, z});
        }
      map.mark_free(free_row);
      map.mark_occupied(occ);
    }
    malloc_trim(0);
    state.counters["rss_after_occupancy_MiB"] = status_mib("VmRSS:") - rss_before;
    const std::vector<tx::Vec3> seeds{{2.5 + 0.0, 2.5, 0.2}};
    tx::TraversabilityLayer trav(tx::TraversabilityConfig{}, map.geometry());
    trav.label_static(map, seeds);
    tx::IncrementalInflator inflator(tx::InflatorConfig{}, map.geometry());
    const tx::InflationUpdate& inf = inflator.inflate_full(map, trav);
    trav.apply_inflation(inflator, tx::TraversabilityUpdate{}, inf);
    inflator.shrink_buffers();  // the full pass's change lists are not steady-state memory
    malloc_trim(0);
    state.counters["rss_after_inflation_MiB"] = status_mib("VmRSS:") - rss_before;
    tx::Esdf esdf(tx::EsdfConfig{}, map.geometry());
    tx::IndexBox domain;
    domain.extend(tx::VoxelIndex{0, 0, 0});
    domain.extend(tx::VoxelIndex{X - 1, Y - 1, Z - 1});
    esdf.compute_full(inflator, domain);
    const double total =
        double(map.memory_bytes() + trav.memory_bytes() + inflator.memory_bytes() + esdf.memory_bytes());
    state.counters["allocated_voxels_M"] = double(map.num_allocated_voxels()) / 1e6;
    state.counters["bytes_per_voxel_all_layers"] = total / double(map.num_allocated_voxels());
    state.counters["occupancy_MiB"] = double(map.memory_bytes()) / (1 << 20);
    state.counters["traversability_MiB"] = double(trav.memory_bytes()) / (1 << 20);
    state.counters["inflation_MiB"] = double(inflator.memory_bytes()) / (1 << 20);
    state.counters["esdf_MiB"] = double(esdf.memory_bytes()) / (1 << 20);
    state.counters["layers_MiB"] = total / (1 << 20);
    // Resident size of the layers: give the heap freed by the construction
    // (row buffers, change lists, EDT scratch) back first, then read VmRSS.
    malloc_trim(0);
    state.counters["rss_MiB"] = status_mib("VmRSS:") - rss_before;
    state.counters["peak_rss_MiB"] = status_mib("VmHWM:");
  }
}
BENCHMARK(BM_MapMemory40x40x10)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
