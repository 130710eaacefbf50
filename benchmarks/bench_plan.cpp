// travexplorer-plan's pipeline on the synthetic stand-ins of its maps
// (tests/support/plan_maps.hpp: the 0.02 m office, 1.63 M occupied voxels,
// and the 0.08 m corridor, 0.16 M): the whole-map TraversableMapper::
// build_static (the baseline: full inflation, ESDF over the traversable box
// padded by the 1 m cap) against build_static_local (inflation within
// d_safe of the candidates, ESDF at the traversable voxels below d_safe).
// BM_StaticBuild times the map build alone, BM_PlanQuery the build, the graph
// rebuild and the START -> GOAL search as the CLI runs them (the map copy is
// not timed). The maps and queries are fixed: do not change them, or the
// figures in benchmarks/RESULTS.md stop being comparable.
//
// Run: build/benchmarks/bench_plan --benchmark_repetitions=5 --benchmark_min_time=0.1
//        --benchmark_report_aggregates_only=true
// The maps as .bt files (for the CLI): build/benchmarks/bench_plan --write_maps=/tmp/plan

#include <benchmark/benchmark.h>

#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "travexplorer/map/octomap_io.hpp"
#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/planning/path_search.hpp"
#include "support/plan_maps.hpp"

using namespace travexplorer;

namespace {

const testing::PlanMap& office() {
  static const testing::PlanMap m = testing::office_map();
  return m;
}
const testing::PlanMap& corridor() {
  static const testing::PlanMap m = testing::corridor_map();
  return m;
}

enum class Build { Whole, Local };

/// One CLI run without loading and writing: the map build, then (with
/// `query`) the graph and the path.
void plan(benchmark::State& state, const testing::PlanMap& m, Build how, bool query) {
  const std::vector<Vec3> seeds{m.start, m.goal};
  const PathSearchConfig search_config;
  size_t nodes = 0;
  uint32_t cost = 0;
  for (auto _ : state) {
    state.PauseTiming();
    VoxelMap copy = m.map.clone();
    state.ResumeTiming();
    TraversableMapperConfig config;
    config.map.resolution_m = copy.geometry().resolution_m();
    TraversableMapper mapper(config, std::move(copy));
    if (how == Build::Local)
      mapper.build_static_local(seeds, search_config.d_safe_m);
    else
      mapper.build_static(seeds);
    if (query) {
      PathSearch search(search_config, mapper.geometry());
      search.rebuild(mapper.traversability(), &mapper.esdf());
      const auto path = search.find_path(search.snap_point(m.start), search.snap_point(m.goal));
      nodes = search.num_nodes();
      cost = path ? path->cost_mm : 0;
    }
    benchmark::ClobberMemory();
  }
  state.counters["nodes"] = double(nodes);
  state.counters["cost_mm"] = double(cost);
}

void BM_StaticBuild(benchmark::State& state, const testing::PlanMap& (*map)(), Build how) {
  plan(state, map(), how, false);
}
void BM_PlanQuery(benchmark::State& state, const testing::PlanMap& (*map)(), Build how) {
  plan(state, map(), how, true);
}

BENCHMARK_CAPTURE(BM_StaticBuild, office_whole, office, Build::Whole)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StaticBuild, office_local, office, Build::Local)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StaticBuild, corridor_whole, corridor, Build::Whole)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StaticBuild, corridor_local, corridor, Build::Local)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlanQuery, office_whole, office, Build::Whole)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlanQuery, office_local, office, Build::Local)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlanQuery, corridor_whole, corridor, Build::Whole)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlanQuery, corridor_local, corridor, Build::Local)->Unit(benchmark::kMillisecond);

/// Writes the stand-ins as office.bt and corridor.bt into `dir` and prints
/// their sizes and queries.
void write_maps(const std::string& dir) {
  for (const auto& [name, map] : {std::pair{"office", &office}, std::pair{"corridor", &corridor}}) {
    const testing::PlanMap& m = map();
    const std::string path = dir + "/" + name + ".bt";
    save_octomap(m.map, path);
    IndexBox box;
    m.map.for_each_occupied([&](const VoxelIndex& v) { box.extend(v); });
    const double r = m.map.geometry().resolution_m();
    std::cout << path << ": " << m.map.num_occupied() << " occupied voxels of " << r << " m, extent "
              << (box.max.x - box.min.x + 1) * r << " x " << (box.max.y - box.min.y + 1) * r << " x "
              << (box.max.z - box.min.z + 1) * r << " m; START " << m.start.x() << ',' << m.start.y() << ','
              << m.start.z() << " GOAL " << m.goal.x() << ',' << m.goal.y() << ',' << m.goal.z() << "\n";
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
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
