#include "travexplorer/sim/rgbd_camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

namespace travexplorer::sim {

Validation RgbdCameraConfig::validate() const {
  if (width_px <= 0 || height_px <= 0) return ConfigIssue{"RgbdCameraConfig.width_px/height_px", "must be > 0"};
  if (!(hfov_deg > 1 && hfov_deg < 179))
    return ConfigIssue{"RgbdCameraConfig.hfov_deg", "must be in (1, 179) (got " + std::to_string(hfov_deg) + ")"};
  if (!(min_depth_m >= 0))
    return ConfigIssue{"RgbdCameraConfig.min_depth_m", "must be >= 0 (got " + std::to_string(min_depth_m) + ")"};
  if (!(max_depth_m > min_depth_m))
    return ConfigIssue{"RgbdCameraConfig.max_depth_m",
                       "must be > min_depth_m (got " + std::to_string(max_depth_m) + ")"};
  if (!(max_ray_m >= max_depth_m))
    return ConfigIssue{"RgbdCameraConfig.max_ray_m", "must be >= max_depth_m (got " + std::to_string(max_ray_m) + ")"};
  if (num_threads < 1 || num_threads > 64)
    return ConfigIssue{"RgbdCameraConfig.num_threads", "must be in [1, 64] (got " + std::to_string(num_threads) + ")"};
  return std::nullopt;
}

std::array<uint8_t, 3> category_colour(const std::string& c) {
  struct Entry {
    const char* name;
    std::array<uint8_t, 3> rgb;
  };
  static constexpr Entry kTable[] = {
      {"floor", {150, 120, 90}},    {"ceiling", {235, 235, 230}}, {"wall", {205, 200, 190}},
      {"stairs", {170, 110, 60}},   {"rug", {150, 40, 50}},       {"chair", {200, 60, 40}},
      {"bed", {70, 110, 200}},      {"plant", {40, 160, 50}},     {"toilet", {240, 240, 250}},
      {"tv_monitor", {30, 30, 35}}, {"sofa", {120, 70, 160}},     {"table", {140, 90, 40}},
      {"cabinet", {180, 150, 110}}, {"stool", {90, 60, 30}},      {"sink", {190, 200, 210}},
      {"picture", {220, 180, 40}},  {"towel", {60, 190, 200}},    {"counter", {110, 110, 120}},
  };
  for (const Entry& e : kTable)
    if (c == e.name) return e.rgb;
  uint64_t h = 1469598103934665603ull;
  for (char ch : c) h = (h ^ uint8_t(ch)) * 1099511628211ull;
  return {uint8_t(60 + (h & 0x7f) + 40), uint8_t(60 + ((h >> 8) & 0x7f)), uint8_t(60 + ((h >> 16) & 0x7f) + 20)};
}

RgbdCamera::RgbdCamera(const RayTracer& tracer, const Config& config) : tracer_(&tracer), config_(config) {
  ensure_valid(config_);
  K_ = CameraIntrinsics::from_hfov(config_.width_px, config_.height_px, config_.hfov_deg);
  const Scene& scene = tracer.scene();
  instance_colour_.resize(scene.instances().size());
  for (const Instance& inst : scene.instances()) {
    // Per-category colour with a small per-instance variation.
    const auto base = category_colour(inst.category);
    const double jitter = 0.9 + 0.2 * double((uint32_t(inst.id) * 2654435761u) >> 24) / 255.0;
    for (int k = 0; k < 3; ++k) instance_colour_[inst.id][k] = uint8_t(std::clamp(base[k] * jitter, 0.0, 255.0));
  }
  tri_normal_.resize(3 * scene.triangles().size());
  for (uint32_t t = 0; t < scene.triangles().size(); ++t) {
    const Vec3 nrm = scene.triangle_normal(t);
    for (int k = 0; k < 3; ++k) tri_normal_[3 * t + k] = float(nrm[k]);
  }
  for (int i = 1; i < config_.num_threads; ++i) workers_.emplace_back([this] { worker(); });
}

RgbdCamera::~RgbdCamera() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  start_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void RgbdCamera::worker() {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return quit_ || generation_ != seen; });
      if (quit_) return;
      seen = generation_;
    }
    render_units(seen);
  }
}

void RgbdCamera::render(const Pose& T_world_camera, RgbdFrame& frame) {
  const size_t n = size_t(K_.width) * K_.height;
  frame.width = K_.width;
  frame.height = K_.height;
  frame.depth_m.resize(n);
  frame.instance.resize(n);
  frame.rgb.resize(config_.colour ? 3 * n : 0);
  frame.T_world_camera = T_world_camera;
  frame_ = &frame;
  R_ = T_world_camera.linear().cast<float>();
  t_ = T_world_camera.translation().cast<float>();
  const int units = (K_.height + kTileH - 1) / kTileH;
  uint64_t gen = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    gen = ++generation_;
    units_done_.store(0, std::memory_order_relaxed);
    work_.store(gen << 32, std::memory_order_release);  // publishes the frame state
  }
  if (!workers_.empty()) start_cv_.notify_all();
  render_units(gen);
  // Threads take row pairs dynamically, so a descheduled worker costs at most
  // the pair it holds; wait for those in flight.
  while (units_done_.load(std::memory_order_acquire) < units) std::this_thread::yield();
  frame_ = nullptr;
}

void RgbdCamera::render_units(uint64_t gen) {
  const int units = (K_.height + kTileH - 1) / kTileH;
  for (;;) {
    uint64_t w = work_.load(std::memory_order_acquire);
    if ((w >> 32) != gen || int(w & 0xffffffffu) >= units) return;
    if (!work_.compare_exchange_weak(w, w + 1, std::memory_order_acq_rel)) continue;
    render_unit(int(w & 0xffffffffu));
    units_done_.fetch_add(1, std::memory_order_acq_rel);
  }
}

void RgbdCamera::render_unit(int unit) {
  // Packets of 16 rays cover 8x2 pixel tiles; a unit is one pair of rows.
  RgbdFrame& f = *frame_;
  const int W = K_.width, H = K_.height;
  const float fx_inv = float(1.0 / K_.fx), fy_inv = float(1.0 / K_.fy);
  const float cx = float(K_.cx), cy = float(K_.cy);
  const float tmax = float(config_.max_ray_m);
  const float dmin = float(config_.min_depth_m), dmax = float(config_.max_depth_m);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto& tri_inst = tracer_->scene().triangle_instances();
  const bool colour = config_.colour;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  {
    const int row0 = unit * kTileH;
    for (int col0 = 0; col0 < W; col0 += kTileW) {
      for (int k = 0; k < 16; ++k) {
        const int u = col0 + (k % kTileW), v = row0 + (k / kTileW);
        valid[k] = (u < W && v < H) ? -1 : 0;
        const float dxc = (float(u) + 0.5f - cx) * fx_inv, dyc = (float(v) + 0.5f - cy) * fy_inv;
        // World direction of the unit-z-depth camera ray: t equals z-depth.
        const Vec3f d = R_.col(0) * dxc + R_.col(1) * dyc + R_.col(2);
        rh.ray.org_x[k] = t_.x();
        rh.ray.org_y[k] = t_.y();
        rh.ray.org_z[k] = t_.z();
        rh.ray.dir_x[k] = d.x();
        rh.ray.dir_y[k] = d.y();
        rh.ray.dir_z[k] = d.z();
        rh.ray.tnear[k] = 0.0f;
        rh.ray.tfar[k] = tmax;
        rh.ray.time[k] = 0.0f;
        rh.ray.mask[k] = 0xffffffffu;
        rh.ray.id[k] = unsigned(k);
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, tracer_->native(), &ctx, &rh);
      for (int k = 0; k < 16; ++k) {
        if (!valid[k]) continue;
        const int u = col0 + (k % kTileW), v = row0 + (k / kTileW);
        const size_t p = size_t(v) * W + u;
        if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
          f.depth_m[p] = nan;
          f.instance[p] = -1;
          if (colour) std::fill_n(&f.rgb[3 * p], 3, uint8_t(0));
          continue;
        }
        const float z = rh.ray.tfar[k];
        f.depth_m[p] = (z >= dmin && z <= dmax) ? z : nan;
        const int32_t id = tri_inst[rh.hit.primID[k]];
        f.instance[p] = id;
        if (!colour) continue;
        uint8_t* rgb = &f.rgb[3 * p];
        // Lambert with a headlight at the camera plus sky light, distance
        // falloff; fixed-point colour scaling (light in 1/256 units).
        const float* n = &tri_normal_[3 * size_t(rh.hit.primID[k])];
        const float dx = rh.ray.dir_x[k], dy = rh.ray.dir_y[k], dz = rh.ray.dir_z[k];
        const float inv_len = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
        const float cos_view = std::abs(n[0] * dx + n[1] * dy + n[2] * dz) * inv_len;
        const float dist2 = z * z / (inv_len * inv_len);
        const float light = (0.25f + 0.6f * cos_view + 0.15f * std::abs(n[2])) / (1.0f + 0.03f * dist2);
        const int li = std::max(int(light * 256.0f), 31);
        const auto& c = instance_colour_[id];
        rgb[0] = uint8_t(std::min(255, (c[0] * li) >> 8));
        rgb[1] = uint8_t(std::min(255, (c[1] * li) >> 8));
        rgb[2] = uint8_t(std::min(255, (c[2] * li) >> 8));
      }
    }
  }
}

}  // namespace travexplorer::sim
