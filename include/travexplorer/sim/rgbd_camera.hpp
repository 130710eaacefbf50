#pragma once
/// Ray-traced RGB-D + instance camera (Embree ray packets, rows rendered on a
/// small persistent thread pool). Habitat ObjectNav defaults: 640x480, HFOV
/// 79 deg, depth range 0.0-5.0 m (the paper's; Habitat uses 0.5-5.0).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "travexplorer/core/camera.hpp"
#include "travexplorer/core/error.hpp"
#include "travexplorer/sim/ray_tracer.hpp"

namespace travexplorer::sim {

/// Settings of RgbdCamera.
struct RgbdCameraConfig {
  int width_px = 640;
  int height_px = 480;
  double hfov_deg = 79.0;
  double min_depth_m = 0.0;  ///< z-depth below this is NaN
  double max_depth_m = 5.0;  ///< z-depth beyond this is NaN
  double max_ray_m = 60.0;   ///< RGB and instance images see up to this z-depth
  int num_threads = 2;       ///< rendering threads including the caller
  /// Shade the RGB image. false leaves RgbdFrame::rgb empty and renders the
  /// depth and instance images only (all the simulated perception backends
  /// read), the same as with it.
  bool colour = true;
  [[nodiscard]] Validation validate() const;
};

/// One rendered frame. Images are row-major, width x height.
struct RgbdFrame {
  int width = 0, height = 0;
  std::vector<float> depth_m;              ///< z-depth along the optical axis; NaN = no measurement
  std::vector<int32_t> instance;           ///< Scene instance id, -1 where nothing is hit
  std::vector<uint8_t> rgb;                ///< 3 bytes per pixel, R G B; empty when the camera renders no colour
  Pose T_world_camera = Pose::Identity();  ///< optical frame (x right, y down, z forward)
  [[nodiscard]] DepthImageView depth_view() const { return {depth_m.data(), width, height}; }
  [[nodiscard]] ImageView<int32_t> instance_view() const { return {instance.data(), width, height}; }
};

/// Per-category RGB colour used by the renderer (HM3D categories and structure
/// have fixed colours; other strings get a colour from their hash).
[[nodiscard]] std::array<uint8_t, 3> category_colour(const std::string& category);

/// Pinhole RGB-D camera over a RayTracer. render() is not re-entrant (one
/// frame at a time per camera); it allocates nothing once the frame buffers
/// have their size. Row pairs are taken dynamically by the caller and the
/// num_threads - 1 workers.
class RgbdCamera {
 public:
  using Config = RgbdCameraConfig;
  /// Starts num_threads - 1 worker threads. Throws ConfigError on a bad config.
  explicit RgbdCamera(const RayTracer& tracer, const Config& config = Config());
  ~RgbdCamera();
  RgbdCamera(const RgbdCamera&) = delete;
  RgbdCamera& operator=(const RgbdCamera&) = delete;

  [[nodiscard]] const CameraIntrinsics& intrinsics() const { return K_; }
  [[nodiscard]] const Config& config() const { return config_; }
  /// Renders depth, instance ids and shaded RGB seen from `T_world_camera`.
  void render(const Pose& T_world_camera, RgbdFrame& frame);

 private:
  static constexpr int kTileW = 8, kTileH = 2;  // one 16-ray packet
  void render_units(uint64_t generation);
  void render_unit(int unit);
  void worker();

  const RayTracer* tracer_;
  Config config_;
  CameraIntrinsics K_;
  std::vector<std::array<uint8_t, 3>> instance_colour_;
  std::vector<float> tri_normal_;  // unit normal per triangle, xyz
  // The frame being rendered.
  RgbdFrame* frame_ = nullptr;
  Eigen::Matrix3f R_;
  Vec3f t_;
  // Thread pool.
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  bool quit_ = false;
  std::atomic<uint64_t> work_{0};   // (generation << 32) | next row pair
  std::atomic<int> units_done_{0};  // row pairs finished in this frame
};

}  // namespace travexplorer::sim
