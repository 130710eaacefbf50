#pragma once
/// Pinhole camera model and non-owning image views. Camera frame is the
/// optical frame: x right, y down, z forward (as ROS/RealSense publish it).

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/types.hpp"

namespace travexplorer {

/// Pinhole intrinsics in pixels for a width x height image.
struct CameraIntrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;

  /// Square pixels from a horizontal field of view, principal point centred.
  static CameraIntrinsics from_hfov(int width_px, int height_px, double hfov_deg) {
    CameraIntrinsics k;
    k.width = width_px;
    k.height = height_px;
    k.fx = k.fy = 0.5 * width_px / std::tan(0.5 * hfov_deg * std::numbers::pi / 180.0);
    k.cx = 0.5 * width_px;
    k.cy = 0.5 * height_px;
    return k;
  }
  [[nodiscard]] Validation validate() const {
    if (width <= 0 || height <= 0) return ConfigIssue{"CameraIntrinsics.width/height", "must be > 0"};
    if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy))
      return ConfigIssue{"CameraIntrinsics.fx/fy", "must be finite and > 0"};
    if (!std::isfinite(cx) || !std::isfinite(cy)) return ConfigIssue{"CameraIntrinsics.cx/cy", "must be finite"};
    return std::nullopt;
  }
  /// Unit-depth ray (z = 1) through the centre of pixel (u, v).
  [[nodiscard]] Vec3 ray(double u, double v) const { return {(u + 0.5 - cx) / fx, (v + 0.5 - cy) / fy, 1.0}; }
  /// Horizontal field of view in radians.
  [[nodiscard]] double hfov_rad() const { return 2.0 * std::atan(0.5 * width / fx); }
};

/// Non-owning row-major image view.
template <typename T>
struct ImageView {
  const T* data = nullptr;
  int width = 0, height = 0;
  [[nodiscard]] const T& operator()(int u, int v) const { return data[size_t(v) * width + u]; }
  [[nodiscard]] bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  [[nodiscard]] size_t size() const { return size_t(width) * height; }
};

/// Depth in metres along the optical axis (z), one float per pixel. NaN, inf,
/// zero and negative values mean "no measurement".
using DepthImageView = ImageView<float>;

/// True when every entry of the pose is finite and its rotation is orthonormal.
[[nodiscard]] inline bool is_valid_pose(const Pose& T) {
  if (!T.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-3 &&
         std::abs(R.determinant() - 1.0) < 1e-3;
}

/// Throws InputError when the pose is not a finite rigid transform.
inline void ensure_valid_pose(const Pose& T, const char* what) {
  if (!is_valid_pose(T))
    throw InputError(std::string(what) +
                     ": pose must be a finite rigid transform (got NaN/inf or non-orthonormal rotation)");
}

}  // namespace travexplorer

namespace travexplorer {

/// Rotation from the optical frame (x right, y down, z forward) to a z-up body
/// frame that looks along +x.
[[nodiscard]] inline Eigen::Matrix3d R_body_optical() {
  Eigen::Matrix3d R;
  R << 0, 0, 1,  //
      -1, 0, 0,  //
      0, -1, 0;
  return R;
}

/// T_world_camera of an optical-frame camera at `position_world`, heading
/// `yaw_rad` about +z (0 looks along +x) and pitched down by `pitch_down_rad`
/// (positive looks down, as Habitat's look_down).
[[nodiscard]] inline Pose camera_pose(const Vec3& position_world, double yaw_rad, double pitch_down_rad) {
  Pose T = Pose::Identity();
  T.translation() = position_world;
  T.linear() = (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch_down_rad, Vec3::UnitY()))
                   .toRotationMatrix() *
               R_body_optical();
  return T;
}

}  // namespace travexplorer
