#include "image_input.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace travexplorer::go2 {
namespace {

std::optional<std::string> check_layout(const RawImage& image, uint32_t bytes_per_pixel) {
  if (image.width == 0 || image.height == 0)
    return "empty image (" + std::to_string(image.width) + "x" + std::to_string(image.height) + ")";
  if (image.width > 16384 || image.height > 16384) return "image too large";
  if (image.step < image.width * bytes_per_pixel)
    return "step " + std::to_string(image.step) + " < width * " + std::to_string(bytes_per_pixel);
  if (uint64_t(image.step) * image.height != image.data.size())
    return "data size " + std::to_string(image.data.size()) + " != step * height (" +
           std::to_string(uint64_t(image.step) * image.height) + ")";
  if (image.big_endian && bytes_per_pixel > 1) return "big-endian data not supported";
  return std::nullopt;
}

/// Reads every pixel of `image` as a `Pixel` (layout checked, any row
/// padding skipped) and writes `to_metres(pixel)` into `depth_m`, row-major.
template <class Pixel, class ToMetres>
std::optional<std::string> decode_depth_as(const RawImage& image, std::vector<float>& depth_m, ToMetres to_metres) {
  if (auto e = check_layout(image, uint32_t(sizeof(Pixel)))) return "depth: " + *e;
  depth_m.resize(size_t(image.width) * image.height);
  for (uint32_t v = 0; v < image.height; ++v) {
    const uint8_t* row = image.data.data() + size_t(v) * image.step;
    for (uint32_t u = 0; u < image.width; ++u) {
      Pixel x;
      std::memcpy(&x, row + sizeof(Pixel) * u, sizeof(Pixel));
      depth_m[size_t(v) * image.width + u] = to_metres(x);
    }
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> decode_depth(const RawImage& image, double mm_scale_m, std::vector<float>& depth_m) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (image.encoding == "16UC1" || image.encoding == "mono16")
    return decode_depth_as<uint16_t>(image, depth_m,
                                     [&](uint16_t mm) { return mm == 0 ? nan : float(mm * mm_scale_m); });
  if (image.encoding == "32FC1")
    return decode_depth_as<float>(image, depth_m, [&](float m) { return (std::isfinite(m) && m > 0) ? m : nan; });
  return "depth: unsupported encoding '" + std::string(image.encoding) + "' (want 16UC1 or 32FC1)";
}

std::optional<std::string> decode_rgb(const RawImage& image, RgbImage& rgb) {
  const bool bgr = image.encoding == "bgr8";
  if (image.encoding != "rgb8" && !bgr)
    return "color: unsupported encoding '" + std::string(image.encoding) + "' (want rgb8 or bgr8)";
  if (auto e = check_layout(image, 3)) return "color: " + *e;
  rgb.width = int(image.width);
  rgb.height = int(image.height);
  rgb.data.resize(size_t(3) * image.width * image.height);
  for (uint32_t v = 0; v < image.height; ++v) {
    const uint8_t* row = image.data.data() + size_t(v) * image.step;
    uint8_t* out = rgb.data.data() + size_t(3) * v * image.width;
    if (!bgr) {
      std::memcpy(out, row, size_t(3) * image.width);
    } else {
      for (uint32_t u = 0; u < image.width; ++u) {
        out[3 * u] = row[3 * u + 2];
        out[3 * u + 1] = row[3 * u + 1];
        out[3 * u + 2] = row[3 * u];
      }
    }
  }
  return std::nullopt;
}

std::optional<std::string> decode_instance_ids(const RawImage& image, std::vector<int32_t>& ids) {
  if (image.encoding != "32SC1")
    return "instance ids: unsupported encoding '" + std::string(image.encoding) + "' (want 32SC1)";
  if (auto e = check_layout(image, 4)) return "instance ids: " + *e;
  ids.resize(size_t(image.width) * image.height);
  for (uint32_t v = 0; v < image.height; ++v)
    std::memcpy(ids.data() + size_t(v) * image.width, image.data.data() + size_t(v) * image.step,
                size_t(4) * image.width);
  return std::nullopt;
}

std::optional<std::string> check_pose(const Vec3& position, const Eigen::Quaterniond& rotation) {
  if (!position.allFinite()) return "odometry: non-finite position";
  if (!rotation.coeffs().allFinite()) return "odometry: non-finite orientation";
  const double n = rotation.norm();
  if (std::abs(n - 1.0) > 1e-2) return "odometry: orientation quaternion not unit (norm " + std::to_string(n) + ")";
  return std::nullopt;
}

bool LogOnce::first(const std::string& key) {
  std::lock_guard lock(mutex_);
  return seen_.insert(key).second;
}

size_t LogOnce::count() const {
  std::lock_guard lock(mutex_);
  return seen_.size();
}

}  // namespace travexplorer::go2
