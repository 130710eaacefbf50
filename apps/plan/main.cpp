// travexplorer-plan MAP START GOAL [--out DIR] [--format csv|json|both] [--timings]
// Plans a 3-D path over a pre-built map (.bt/.ot OctoMap, .ply or .pcd point
// cloud): static traversability labelling seeded at START and GOAL, inflation
// and ESDF where the search reads them, foothold-graph search (Sec. V-B). Writes path.csv / path.json and
// path.png (top-down and side view) atomically into DIR. --timings prints the
// wall time of each stage to stderr.
// Exit codes: 0 path written, 1 no path or runtime failure, 2 bad input (file, point, option).
#include <chrono>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "travexplorer/map/traversability_layer.hpp"
#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/planning/map_loader.hpp"
#include "travexplorer/planning/path_search.hpp"

namespace fs = std::filesystem;
using namespace travexplorer;

namespace {

using Clock = std::chrono::steady_clock;

/// Wall time per stage, printed by --timings.
class StageTimer {
 public:
  explicit StageTimer(bool enabled) : enabled_(enabled), t0_(Clock::now()), t_(t0_) {}
  /// Ends the stage `name` (started at the previous call).
  void lap(const char* name) { lap(name, ms_since(t_)); }
  /// Records a stage measured elsewhere, then restarts the clock.
  void lap(const char* name, double ms) {
    if (enabled_) std::fprintf(stderr, "timing %-14s %9.1f ms\n", name, ms);
    t_ = Clock::now();
  }
  void total() const {
    if (enabled_) std::fprintf(stderr, "timing %-14s %9.1f ms\n", "total", ms_since(t0_));
  }

 private:
  static double ms_since(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  }
  bool enabled_;
  Clock::time_point t0_, t_;
};

Vec3 parse_point(const std::string& text, const char* what) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string t; std::getline(in, t, ',');) {
    try {
      size_t used = 0;
      v.push_back(std::stod(t, &used));
      if (used != t.size()) throw std::invalid_argument("trailing");
    } catch (...) {
      throw InputError(std::string(what) + R"(: expected "x,y,z" in metres (got ")" + text + "\")");
    }
  }
  if (v.size() != 3 || !Vec3(v[0], v[1], v[2]).allFinite())
    throw InputError(std::string(what) + R"(: expected "x,y,z" in metres (got ")" + text + "\")");
  if (Vec3(v[0], v[1], v[2]).cwiseAbs().maxCoeff() > 1.0e5)  // voxel indices must fit in int32
    throw InputError(std::string(what) + ": expected coordinates within +-100000 m (got \"" + text + "\")");
  return {v[0], v[1], v[2]};
}

/// Writes bytes to `path` atomically (temporary file in the same directory, then rename).
void write_atomic(const fs::path& path, const std::string& bytes) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out || !out.write(bytes.data(), std::streamsize(bytes.size())) || !out.flush())
      throw InputError(path.string() + ": cannot write the file");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot write the file (rename failed)");
  }
}

/// Top-down (x-y) and side (x-z) views: traversable voxels shaded by height,
/// other occupied voxels dark, the path red, start green, goal blue.
std::string render_png(const VoxelMap& map, const TraversabilityLayer& trav, const std::vector<Vec3>& path) {
  IndexBox box;
  trav.for_each_traversable([&](const VoxelIndex& v) { box.extend(v); });
  for (const Vec3& p : path) box.extend(map.geometry().index_of(p));
  box = box.expanded(4, 4, 4);
  const int nx = box.max.x - box.min.x + 1, ny = box.max.y - box.min.y + 1, nz = box.max.z - box.min.z + 1;
  const int scale = std::max(1, std::min(4, 1200 / std::max({nx, ny, nz})));
  cv::Mat top(ny * scale, nx * scale, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat side(nz * scale, nx * scale, CV_8UC3, cv::Scalar(255, 255, 255));
  auto cell = [&](cv::Mat& img, int u, int v, const cv::Scalar& c) {
    cv::rectangle(img, cv::Rect(u * scale, v * scale, scale, scale), c, cv::FILLED);
  };
  map.for_each_occupied([&](const VoxelIndex& v) {
    if (!box.contains(v) || trav.is_traversable(v)) return;
    cell(side, v.x - box.min.x, box.max.z - v.z, cv::Scalar(90, 90, 90));
  });
  std::vector<int32_t> top_z(size_t(nx) * ny, INT32_MIN);
  trav.for_each_traversable([&](const VoxelIndex& v) {
    int32_t& z = top_z[size_t(v.y - box.min.y) * nx + (v.x - box.min.x)];
    z = std::max(z, v.z);
    cell(side, v.x - box.min.x, box.max.z - v.z, cv::Scalar(200, 170, 120));
  });
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      const int32_t z = top_z[size_t(y) * nx + x];
      if (z == INT32_MIN) continue;
      const double t = double(z - box.min.z) / std::max(1, nz - 1);
      const int g = int(220 - 140 * t);
      cell(top, x, ny - 1 - y, cv::Scalar(g, g, g));
    }
  auto to_top = [&](const Vec3& p) {
    const VoxelIndex v = map.geometry().index_of(p);
    return cv::Point((v.x - box.min.x) * scale + scale / 2, (ny - 1 - (v.y - box.min.y)) * scale + scale / 2);
  };
  auto to_side = [&](const Vec3& p) {
    const VoxelIndex v = map.geometry().index_of(p);
    return cv::Point((v.x - box.min.x) * scale + scale / 2, (box.max.z - v.z) * scale + scale / 2);
  };
  for (size_t i = 1; i < path.size(); ++i) {
    cv::line(top, to_top(path[i - 1]), to_top(path[i]), cv::Scalar(0, 0, 230), std::max(1, scale / 2 + 1));
    cv::line(side, to_side(path[i - 1]), to_side(path[i]), cv::Scalar(0, 0, 230), std::max(1, scale / 2 + 1));
  }
  if (!path.empty()) {
    for (cv::Mat* img : {&top, &side}) {
      const bool is_top = img == &top;
      cv::circle(*img, is_top ? to_top(path.front()) : to_side(path.front()), 3 * scale, cv::Scalar(0, 170, 0),
                 cv::FILLED);
      cv::circle(*img, is_top ? to_top(path.back()) : to_side(path.back()), 3 * scale, cv::Scalar(200, 60, 0),
                 cv::FILLED);
    }
  }
  const int h = std::max(top.rows, side.rows);
  cv::Mat canvas(h, top.cols + side.cols + 10, CV_8UC3, cv::Scalar(255, 255, 255));
  top.copyTo(canvas(cv::Rect(0, 0, top.cols, top.rows)));
  side.copyTo(canvas(cv::Rect(top.cols + 10, 0, side.cols, side.rows)));
  std::vector<uchar> png;
  if (!cv::imencode(".png", canvas, png)) throw InputError("path.png: PNG encoding failed");
  return std::string(png.begin(), png.end());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"travexplorer-plan: 3-D path over traversable voxels of a pre-built map"};
  std::string map_file, start_text, goal_text, out_dir = ".", format = "csv";
  double resolution = 0.05;
  bool timings = false;
  app.add_option("MAP", map_file, "map file: .bt/.ot OctoMap, .ply or .pcd point cloud")->required();
  app.add_option("START", start_text, "start standing point \"x,y,z\" (m, z up)")->required();
  app.add_option("GOAL", goal_text, "goal standing point \"x,y,z\" (m, z up)")->required();
  app.add_option("--out", out_dir, "output directory (created if missing)");
  app.add_option("--format", format, "path file format")->check(CLI::IsMember({"csv", "json", "both"}));
  app.add_option("--resolution", resolution, "voxel size for point clouds (m)")->check(CLI::PositiveNumber);
  app.add_flag("--timings", timings, "print the wall time of each stage to stderr");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);          // --help
    std::cerr << "travexplorer-plan: " << e.what() << "\n";  // one line, exit 2
    return 2;
  }
  try {
    const Vec3 start = parse_point(start_text, "START");
    const Vec3 goal = parse_point(goal_text, "GOAL");
    VoxelMapConfig mc;
    mc.resolution_m = resolution;
    TraversableMapperConfig config;
    config.map = mc;
    StageTimer timer(timings);
    TraversableMapper mapper(config, load_map(map_file, mc));
    timer.lap("load");
    const GridGeometry& g = mapper.geometry();
    const PathSearchConfig search_config;
    try {
      // The search reads the ESDF at its nodes only, and Phi only below d_safe.
      mapper.build_static_local(std::vector<Vec3>{start, goal}, search_config.d_safe_m);
    } catch (const InputError&) {
      throw InputError(map_file + ": START " + start_text + " and GOAL " + goal_text +
                       ": expected points on (or up to 0.2 m above) a support surface of the map");
    }
    timer.lap("label_static", mapper.timings().traversability_ms);
    timer.lap("inflation", mapper.timings().inflation_ms);
    timer.lap("esdf", mapper.timings().esdf_ms);
    const TraversabilityLayer& trav = mapper.traversability();
    const Esdf& esdf = mapper.esdf();
    PathSearch search(search_config, g);
    search.rebuild(trav, &esdf);
    timer.lap("graph");
    const int32_t s = search.snap_point(start), t = search.snap_point(goal);
    if (s < 0)
      throw InputError(map_file + ": START " + start_text +
                       ": expected a point on a traversable support surface (none within " +
                       std::to_string(search.config().snap_radius_m) + " m)");
    if (t < 0)
      throw InputError(map_file + ": GOAL " + goal_text +
                       ": expected a point on a traversable support surface (none within " +
                       std::to_string(search.config().snap_radius_m) + " m)");
    const auto path = search.find_path(s, t);
    timer.lap("search");
    if (!path) {
      std::cerr << "travexplorer-plan: no path from START " << start_text << " to GOAL " << goal_text << " over "
                << search.num_nodes() << " traversable voxels of " << map_file << "\n";
      return 1;
    }
    // Standing points: voxel centre x, y and the top face z.
    std::vector<Vec3> points;
    double length = 0.0;
    for (const VoxelIndex& v : path->voxels) {
      points.push_back(g.center_of(v) + Vec3(0, 0, 0.5 * g.resolution_m()));
      if (points.size() > 1) length += (points.back() - points[points.size() - 2]).norm();
    }
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (!fs::is_directory(out_dir)) throw InputError(out_dir + ": expected a writable output directory");
    const fs::path dir(out_dir);
    if (format == "csv" || format == "both") {
      std::ostringstream csv;
      csv.precision(6);
      csv << "index,x_m,y_m,z_m\n";
      for (size_t i = 0; i < points.size(); ++i)
        csv << i << ',' << std::fixed << points[i].x() << ',' << points[i].y() << ',' << points[i].z() << '\n';
      write_atomic(dir / "path.csv", csv.str());
    }
    if (format == "json" || format == "both") {
      nlohmann::json j;
      j["map"] = map_file;
      j["start"] = {start.x(), start.y(), start.z()};
      j["goal"] = {goal.x(), goal.y(), goal.z()};
      j["cost"] = path->cost_mm / 1000.0;
      j["length_m"] = length;
      j["resolution_m"] = g.resolution_m();
      j["traversable_voxels"] = search.num_nodes();
      nlohmann::json pts = nlohmann::json::array();
      for (const Vec3& p : points) pts.push_back({p.x(), p.y(), p.z()});
      j["path"] = pts;
      write_atomic(dir / "path.json", j.dump(2) + "\n");
    }
    timer.lap("write_path");
    write_atomic(dir / "path.png", render_png(mapper.map(), trav, points));
    timer.lap("png");
    timer.total();
    std::cout << "path: " << points.size() << " voxels, length " << length << " m, cost " << path->cost_mm / 1000.0
              << " -> " << (dir / "path.png").string() << "\n";
    return 0;
  } catch (const InputError& e) {
    std::cerr << "travexplorer-plan: " << e.what() << "\n";
    return 2;
  } catch (const ConfigError& e) {
    std::cerr << "travexplorer-plan: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {  // e.g. std::bad_alloc: a runtime failure, not a crash
    std::cerr << "travexplorer-plan: runtime failure: " << e.what() << "\n";
    return 1;
  }
}
