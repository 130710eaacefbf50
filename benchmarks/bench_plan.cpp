#include <benchmark/benchmark.h>

#include <cstring>
#include <iostream>
#include <string>

#include "travexplorer/map/octomap_io.hpp"
#include "support/plan_maps.hpp"

using namespace travexplorer;

namespace {
void write_maps(const std::string& dir) {
  for (const auto& [name, make] : {std::pair{"office", +[] { return testing::office_map(); }},
                                   std::pair{"corridor", +[] { return testing::corridor_map(); }}}) {
    testing::PlanMap m = make();
    const std::string path = dir + "/" + name + ".bt";
    save_octomap(m.map, path);
    IndexBox box;
    m.map.for_each_occupied([&](const VoxelIndex& v) { box.extend(v); });
    const double r = m.map.geometry().resolution_m();
              << box.max.z << "\n";
    std::cout << path << ": " << m.map.num_occupied() << " occupied voxels, extent " << (box.max.x - box.min.x + 1) * r
              << " x " << (box.max.y - box.min.y + 1) * r << " x " << (box.max.z - box.min.z + 1) * r << " m; START "
              << m.start.x() << ',' << m.start.y() << ',' << m.start.z() << " GOAL " << m.goal.x() << ',' << m.goal.y()
              << ',' << m.goal.z() << "\n";
  }
}
}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--write_maps=", 13) == 0) {
      write_maps(argv[i] + 13);
      return 0;
    }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
