#pragma once
/// Validation and conversion of the robot's raw inputs (image buffers as a
/// sensor_msgs/Image carries them, odometry poses) in plain C++, so the
/// malformed-input rules are unit-tested without ROS: a bad message yields a
/// reason string and is dropped, never a crash and never motion.

#include <cstdint>
#include <mutex>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "travexplorer/core/types.hpp"
#include "travexplorer/semantics/perception.hpp"

namespace travexplorer::go2 {

/// The fields of a sensor_msgs/Image that matter here.
struct RawImage {
  std::string_view encoding;
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t step = 0;  ///< bytes per row
  bool big_endian = false;
  std::span<const uint8_t> data;
};

/// Depth in metres from a "16UC1" (millimetres times `mm_scale_m`, 0 = no
/// measurement) or "32FC1" (metres, NaN/0 = none) image into `depth_m`
/// (resized to width*height; invalid pixels become NaN). Returns the reason
/// when the image is malformed (unknown encoding, step or data size wrong,
/// big-endian data, zero size); `depth_m` is then unspecified.
[[nodiscard]] std::optional<std::string> decode_depth(const RawImage& image, double mm_scale_m,
                                                      std::vector<float>& depth_m);

/// RGB from an "rgb8" (or "bgr8", channels swapped) image into `rgb`.
/// Returns the reason when malformed.
[[nodiscard]] std::optional<std::string> decode_rgb(const RawImage& image, RgbImage& rgb);

/// Simulation-only instance ids from a "32SC1" image. Returns the reason when malformed.
[[nodiscard]] std::optional<std::string> decode_instance_ids(const RawImage& image, std::vector<int32_t>& ids);

/// The reason an odometry pose is unusable (non-finite position, non-unit or
/// non-finite quaternion), or nullopt.
[[nodiscard]] std::optional<std::string> check_pose(const Vec3& position, const Eigen::Quaterniond& rotation);

/// Logs each distinct message key once (thread-safe); returns true the first time.
class LogOnce {
 public:
  [[nodiscard]] bool first(const std::string& key);
  [[nodiscard]] size_t count() const;

 private:
  mutable std::mutex mutex_;
  std::set<std::string> seen_;
};

}  // namespace travexplorer::go2
