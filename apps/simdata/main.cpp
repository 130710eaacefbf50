// travexplorer-simdata --out DIR --seed S --buildings 7,11 [options]
// Generates a benchmark set with travexplorer::sim::generate_benchmark_set:
// DIR/scenes/<name>/<name>.{glb,semantic.glb,semantic.txt} and
// DIR/episodes.json.gz (Habitat ObjectNav-v1, scene ids relative to
// DIR/scenes, generator settings under "travexplorer_generator"). The set is
// built in DIR.partial and renamed to DIR at the end, so a failed run leaves
// no half-written DIR. Prints per-building and total statistics.
// --show-buildings only prints the floors and stairs of the given seeds.
// Exit codes: 0 written, 1 the set could not be generated, 2 bad option.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "travexplorer/sim/benchmark_set.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;
using namespace travexplorer::sim;

namespace {

uintmax_t directory_bytes(const fs::path& dir) {
  uintmax_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) total += e.file_size();
  return total;
}

void print_summary(const ObjectNavDataset& ds, const fs::path& out) {
  const nlohmann::json gen = nlohmann::json::parse(ds.generator_json);
  std::printf("%-10s %-24s %6s %-34s %8s %4s %4s %8s %8s\n", "seed", "scene_id", "floors", "stairs", "episodes", "up",
              "down", "mean_l_m", "MB");
  for (const auto& b : gen["buildings"]) {
    std::string stairs;
    for (const auto& s : b["stairs"]) {
      if (!stairs.empty()) stairs.push_back(',');
      stairs.append(s["kind"].get<std::string>());
      if (s["open"].get<bool>()) stairs.append("(open)");
    }
    const std::string scene_id = b["scene_id"].get<std::string>();
    const fs::path scene_dir = out / "scenes" / fs::path(scene_id).parent_path();
    std::printf("%-10llu %-24s %6d %-34s %8d %4d %4d %8.2f %8.2f\n", b["seed"].get<unsigned long long>(),
                scene_id.c_str(), b["num_floors"].get<int>(), stairs.c_str(), b["episodes"].get<int>(),
                b["cross_floor_up"].get<int>(), b["cross_floor_down"].get<int>(), b["mean_geodesic_m"].get<double>(),
                double(directory_bytes(scene_dir)) / 1e6);
  }
  int up = 0, down = 0;
  double sum = 0, max_l = 0;
  int under_15 = 0;
  std::vector<double> ls;
  for (const ObjectNavEpisode& e : ds.episodes) {
    if (e.cross_floor()) (e.goal_floor > e.start_floor ? up : down)++;
    sum += e.geodesic_distance_m;
    max_l = std::max(max_l, e.geodesic_distance_m);
    under_15 += e.geodesic_distance_m < 15.0;
    ls.push_back(e.geodesic_distance_m);
  }
  std::sort(ls.begin(), ls.end());
  const size_t n = ds.episodes.size();
  std::printf("episodes %zu, cross-floor %d (%.0f%%: up %d, down %d), single-floor %zu\n", n, up + down,
              n ? 100.0 * (up + down) / double(n) : 0.0, up, down, n - size_t(up + down));
  if (n)
    std::printf("geodesic: mean %.2f m, median %.2f m, max %.2f m, %d of %zu under 15 m\n", sum / double(n), ls[n / 2],
                max_l, under_15, n);
  std::printf("files: episodes.json.gz %.1f kB, scenes %.2f MB\n",
              double(fs::file_size(out / "episodes.json.gz")) / 1e3, double(directory_bytes(out / "scenes")) / 1e6);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Generates a travexplorer benchmark set (HM3D-layout scenes + Habitat ObjectNav episodes)"};
  std::string out;
  uint64_t seed = 1;
  std::vector<uint64_t> buildings;
  BenchmarkSetConfig cfg;
  bool force = false, show_only = false;
  app.add_option("--out", out, "output directory (episodes.json.gz and scenes/)");
  app.add_option("--seed", seed, "episode seed of the set")->capture_default_str();
  app.add_option("--buildings", buildings, "building seeds (one building each)")->delimiter(',')->required();
  app.add_option("--floors", cfg.building.num_floors, "floors per building, 0 draws 1..3 from the seed")
      ->capture_default_str();
  app.add_option("--episodes-per-building", cfg.episodes_per_building)->capture_default_str();
  app.add_option("--cross-floor-fraction", cfg.cross_floor_fraction)->capture_default_str();
  app.add_option("--min-geodesic", cfg.min_geodesic_m, "metres")->capture_default_str();
  app.add_option("--max-geodesic", cfg.max_geodesic_m, "metres")->capture_default_str();
  app.add_option("--resolution", cfg.nav_graph.resolution_m, "NavGraph resolution, metres")->capture_default_str();
  app.add_flag("--force", force, "replace an existing output directory");
  app.add_flag("--show-buildings", show_only, "only print floors and stairs of the building seeds");
  CLI11_PARSE(app, argc, argv);
  cfg.building_seeds = buildings;
  const fs::path out_dir(out), partial(out + ".partial");
  try {
    if (show_only) {
      for (const uint64_t b : buildings) {
        const Building bld = generate_building(cfg.building, b);
        std::printf("seed %llu: %d floors, %zu triangles, stairs:", static_cast<unsigned long long>(b), bld.num_floors,
                    bld.scene.triangles().size());
        for (const StairInfo& s : bld.stairs) std::printf(" %s%s", to_string(s.kind), s.open ? "(open)" : "");
        std::printf("\n");
      }
      return 0;
    }
    if (out.empty()) throw ConfigError(ConfigIssue{"--out", "required unless --show-buildings"});
    ensure_valid(cfg);
    if (fs::exists(out_dir) && !force) throw InputError(out, 0, "", "exists (use --force to replace it)");
    fs::remove_all(partial);
    const ObjectNavDataset ds = generate_benchmark_set(cfg, (partial / "scenes").string(), seed);
    write_objectnav_dataset((partial / "episodes.json.gz").string(), ds);
    fs::remove_all(out_dir);
    fs::rename(partial, out_dir);
    print_summary(ds, out_dir);
    return 0;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "travexplorer-simdata: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-simdata: %s\n", e.what());
    std::error_code ec;
    if (!out.empty()) fs::remove_all(partial, ec);
    return 1;
  }
}
