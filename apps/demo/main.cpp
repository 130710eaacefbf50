// travexplorer-demo: a simulated RGB-D camera walks up a stair world; each
// frame goes through the explorer's map pipeline (TraversableMapper: VoxelMap
// -> TraversabilityLayer -> IncrementalInflator -> Esdf), and the demo writes
// pictures of the traversable map.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "travexplorer/map/traversable_mapper.hpp"
#include "travexplorer/sim/box_world.hpp"

namespace tx = travexplorer;
namespace fs = std::filesystem;

namespace {

struct Frame {
  tx::Vec3 support;  // point on the walking surface under the robot
  double yaw_rad;
  double pitch_down_rad;
};

// Waypoints every 0.25 m along a polyline of support points, with a look-around
// at the start and the camera pitched down on stairs.
std::vector<Frame> plan_walk(const tx::sim::BoxWorld& w) {
  std::vector<tx::Vec3> poly{w.start};
  const tx::Vec3 first = w.tread_tops.front().point, last = w.tread_tops.back().point;
  const tx::Vec3 dir = (last - first).normalized();
  poly.push_back(tx::Vec3(first.x(), first.y(), 0.0) - tx::Vec3(dir.x(), dir.y(), 0).normalized() * 0.6);
  for (const auto& t : w.tread_tops) poly.push_back(t.point);
  poly.push_back(last + tx::Vec3(dir.x(), dir.y(), 0).normalized() * 0.6 + tx::Vec3(0, 0, tx::sim::kRiser));
  poly.push_back(w.upper);
  std::vector<Frame> frames;
  frames.reserve(12);
  for (int k = 0; k < 12; ++k) frames.push_back({w.start, k * M_PI / 6, 0.0});
  for (size_t i = 0; i + 1 < poly.size(); ++i) {
    const tx::Vec3 a = poly[i], b = poly[i + 1];
    const tx::Vec3 d = b - a;
    const double len = std::hypot(d.x(), d.y());
    const double yaw = std::atan2(d.y(), d.x());
    const bool on_stairs = std::abs(d.z()) > 0.05;
    const int n = std::max(1, int(std::ceil(len / 0.25)));
    for (int s = 0; s < n; ++s) {
      const tx::Vec3 p = a + d * (double(s) / n);
      frames.push_back({p, yaw, on_stairs ? M_PI / 6 : 0.0});
    }
  }
  for (int k = 0; k < 12; ++k) frames.push_back({w.upper, k * M_PI / 6, 0.0});
  return frames;
}

cv::Vec3b height_colour(double t) {  // t in [0,1]: blue -> green -> red
  t = std::clamp(t, 0.0, 1.0);
  const double r = std::clamp(2.0 * t - 0.5, 0.0, 1.0), g = 1.0 - std::abs(2.0 * t - 1.0),
               b = std::clamp(1.5 - 2.0 * t, 0.0, 1.0);
  return cv::Vec3b(uchar(255 * b), uchar(255 * g), uchar(255 * r));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"travexplorer-demo: traversability mapping on a synthetic two-floor stair world"};
  std::string world_name = "two_floor_balcony";
  std::string out_dir = "out/demo";
  app.add_option("--world", world_name, "straight_stair | l_stair | u_stair | two_floor_balcony")
      ->check(CLI::IsMember({"straight_stair", "l_stair", "u_stair", "two_floor_balcony"}));
  app.add_option("--out", out_dir, "output directory for the pictures");
  CLI11_PARSE(app, argc, argv);

  try {
    const std::map<std::string, tx::sim::BoxWorld (*)()> worlds{
        {"straight_stair", [] { return tx::sim::straight_stair(); }},
        {"l_stair", [] { return tx::sim::l_stair(); }},
        {"u_stair", [] { return tx::sim::u_stair(); }},
        {"two_floor_balcony", [] { return tx::sim::two_floor_balcony(); }}};
    const tx::sim::BoxWorld world = worlds.at(world_name)();
    fs::create_directories(out_dir);

    tx::TraversableMapper mapper(tx::TraversableMapperConfig{});
    const tx::VoxelMap& map = mapper.map();
    const tx::TraversabilityLayer& trav = mapper.traversability();
    const tx::IncrementalInflator& inflator = mapper.inflator();
    const tx::GridGeometry& grid = mapper.geometry();
    const tx::CameraIntrinsics K = tx::CameraIntrinsics::from_hfov(640, 480, 79.0);

    std::vector<uint8_t> mask(size_t(K.width) * K.height);
    std::map<std::string, double> ms;
    const std::vector<Frame> frames = plan_walk(world);
    int semantic_frames = 0;
    for (const Frame& f : frames) {
      const tx::Pose T = tx::camera_pose(f.support + tx::Vec3(0, 0, 0.88), f.yaw_rad, f.pitch_down_rad);
      const std::vector<float> depth = world.render_depth(K, T, 5.0);
      const std::vector<int> ids = world.render_box_ids(K, T, 5.0);
      int stair_pixels = 0;
      for (size_t i = 0; i < ids.size(); ++i) {
        const std::string* label = ids[i] >= 0 ? &world.boxes[size_t(ids[i])].label : nullptr;
        const bool stairs = label && *label == "stairs";
        stair_pixels += stairs;
        mask[i] = label && (stairs || *label == "floor" || *label == "balcony");
      }
      double d_stairs = 1e9;
      for (const auto& t : world.tread_tops) d_stairs = std::min(d_stairs, (t.point - f.support).norm());
      // One frame through the explorer's map pipeline (no footprint: the
      // walk is scripted, not a robot's odometry).
      tx::MapperFrame frame;
      frame.depth = tx::DepthImageView{depth.data(), K.width, K.height};
      frame.K = K;
      frame.T_world_camera = T;
      frame.feet_world = f.support;
      frame.traversable_mask = tx::ImageView<uint8_t>{mask.data(), K.width, K.height};
      frame.mode = tx::ModeInput{stair_pixels > 2000, d_stairs, false};
      mapper.integrate(frame);
      const tx::MapperTimings& t = mapper.timings();
      ms["occupancy"] += t.mapping_ms;
      ms["traversability"] += t.traversability_ms;
      ms["inflation"] += t.inflation_ms;
      ms["esdf"] += t.esdf_ms;
      semantic_frames += trav.mode() == tx::TraversabilityMode::Semantic;
    }

    // Pictures: top-down (x right, y up) coloured by the height of the highest
    // traversable voxel; side view (x right, z up). Occupied grey, inflated red.
    tx::IndexBox box;
    map.for_each_occupied([&](const tx::VoxelIndex& v) { box.extend(v); });
    const int W = box.max.x - box.min.x + 1, H = box.max.y - box.min.y + 1, Z = box.max.z - box.min.z + 1;
    const int s = 3;
    cv::Mat top(H * s, W * s, CV_8UC3, cv::Scalar(30, 30, 30)), side(Z * s, W * s, CV_8UC3, cv::Scalar(30, 30, 30));
    std::vector<int> best(size_t(W) * H, INT32_MIN);
    auto put = [&](cv::Mat& img, int px, int py, cv::Vec3b c) {
      cv::rectangle(img, cv::Rect(px * s, py * s, s, s), cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
    };
    map.for_each_occupied([&](const tx::VoxelIndex& v) {
      put(side, v.x - box.min.x, box.max.z - v.z,
          inflator.is_inflated(v) ? cv::Vec3b(40, 40, 160) : cv::Vec3b(110, 110, 110));
    });
    size_t n_trav = 0;
    trav.for_each_traversable([&](const tx::VoxelIndex& v) {
      ++n_trav;
      if (!box.contains(v)) return;
      int& b = best[size_t(v.y - box.min.y) * W + (v.x - box.min.x)];
      b = std::max(b, v.z);
      put(side, v.x - box.min.x, box.max.z - v.z, height_colour(double(v.z - box.min.z) / std::max(1, Z - 1)));
    });
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const int z = best[size_t(y) * W + x];
        if (z != INT32_MIN) put(top, x, H - 1 - y, height_colour(double(z - box.min.z) / std::max(1, Z - 1)));
      }
    const std::string top_path = (fs::path(out_dir) / "traversable_top.png").string();
    const std::string side_path = (fs::path(out_dir) / "traversable_side.png").string();
    if (!cv::imwrite(top_path, top) || !cv::imwrite(side_path, side))
      throw tx::InputError(out_dir, 0, "", "cannot write the pictures");

    size_t treads_ok = 0;
    for (const auto& t : world.tread_tops)
      treads_ok += trav.is_traversable(grid.index_of(tx::Vec3(t.point - tx::Vec3(0, 0, 1e-3))));
    std::printf("world %s: %zu frames (%d in semantic mode)\n", world.name.c_str(), frames.size(), semantic_frames);
    std::printf("occupied voxels %zu, traversable voxels %zu, treads traversable %zu/%zu\n", map.num_occupied(), n_trav,
                treads_ok, world.tread_tops.size());
    for (const auto& [stage, total] : ms)
      std::printf("  %-16s %8.2f ms/frame\n", stage.c_str(), total / double(frames.size()));
    std::printf("wrote %s and %s\n", top_path.c_str(), side_path.c_str());
    return 0;
  } catch (const tx::ConfigError& e) {
    std::fprintf(stderr, "travexplorer-demo: config error: %s\n", e.what());
    return 2;
  } catch (const tx::InputError& e) {
    std::fprintf(stderr, "travexplorer-demo: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "travexplorer-demo: %s\n", e.what());
    return 1;
  }
}
