#pragma once
/// Basic geometric types: world points (Eigen, metres, z up) and integer voxel
/// indices with an axis-aligned box of indices.

#include <algorithm>
#include <cstdint>
#include <functional>
#include <limits>
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace travexplorer {

using Vec3 = Eigen::Vector3d;    ///< world point or vector, metres, z up
using Vec3f = Eigen::Vector3f;   ///< compact world point, metres
using Pose = Eigen::Isometry3d;  ///< rigid transform, e.g. T_world_camera

/// Integer voxel index (i, j, k) along (x, y, z). Voxel (i,j,k) spans
/// [i*r, (i+1)*r) x [j*r, (j+1)*r) x [k*r, (k+1)*r) for resolution r.
struct VoxelIndex {
  int32_t x = 0, y = 0, z = 0;
  constexpr VoxelIndex() = default;
  constexpr VoxelIndex(int32_t xi, int32_t yi, int32_t zi) : x(xi), y(yi), z(zi) {}
  constexpr VoxelIndex operator+(const VoxelIndex& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr VoxelIndex operator-(const VoxelIndex& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr bool operator==(const VoxelIndex& o) const = default;
  constexpr bool operator<(const VoxelIndex& o) const {
    if (z != o.z) return z < o.z;
    if (y != o.y) return y < o.y;
    return x < o.x;
  }
  [[nodiscard]] int64_t squared_norm() const { return int64_t(x) * x + int64_t(y) * y + int64_t(z) * z; }
};

/// 64-bit key of an index; unique for |coordinates| < 2^20.
[[nodiscard]] constexpr uint64_t pack_index(const VoxelIndex& v) {
  constexpr uint64_t kMask = (uint64_t(1) << 21) - 1;
  return ((uint64_t(uint32_t(v.x)) & kMask) << 42) | ((uint64_t(uint32_t(v.y)) & kMask) << 21) |
         (uint64_t(uint32_t(v.z)) & kMask);
}

/// A well-mixed hash of an index (splitmix64 finaliser of the packed key).
[[nodiscard]] constexpr uint64_t hash_index(const VoxelIndex& v) {
  uint64_t h = pack_index(v) + 0x9E3779B97F4A7C15ull;
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}

struct VoxelIndexHash {
  size_t operator()(const VoxelIndex& v) const { return size_t(hash_index(v)); }
};

/// Inclusive axis-aligned box of voxel indices; empty() when min > max.
struct IndexBox {
  VoxelIndex min{std::numeric_limits<int32_t>::max(), std::numeric_limits<int32_t>::max(),
                 std::numeric_limits<int32_t>::max()};
  VoxelIndex max{std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::min(),
                 std::numeric_limits<int32_t>::min()};

  [[nodiscard]] bool empty() const { return min.x > max.x || min.y > max.y || min.z > max.z; }
  void extend(const VoxelIndex& v) {
    min = {std::min(min.x, v.x), std::min(min.y, v.y), std::min(min.z, v.z)};
    max = {std::max(max.x, v.x), std::max(max.y, v.y), std::max(max.z, v.z)};
  }
  void extend(const IndexBox& b) {
    if (b.empty()) return;
    extend(b.min);
    extend(b.max);
  }
  [[nodiscard]] bool contains(const VoxelIndex& v) const {
    return v.x >= min.x && v.x <= max.x && v.y >= min.y && v.y <= max.y && v.z >= min.z && v.z <= max.z;
  }
  [[nodiscard]] bool intersects(const IndexBox& b) const {
    return !empty() && !b.empty() && min.x <= b.max.x && b.min.x <= max.x && min.y <= b.max.y && b.min.y <= max.y &&
           min.z <= b.max.z && b.min.z <= max.z;
  }
  /// The box grown by (dx, dy, dz) voxels on every side.
  [[nodiscard]] IndexBox expanded(int32_t dx, int32_t dy, int32_t dz) const {
    if (empty()) return *this;
    IndexBox b;
    b.min = {min.x - dx, min.y - dy, min.z - dz};
    b.max = {max.x + dx, max.y + dy, max.z + dz};
    return b;
  }
  [[nodiscard]] int64_t volume() const {
    return empty() ? 0 : int64_t(max.x - min.x + 1) * (max.y - min.y + 1) * (max.z - min.z + 1);
  }
  /// Calls f(VoxelIndex) for every index in the box, x fastest.
  template <typename F>
  void for_each(F&& f) const {
    if (empty()) return;
    for (int32_t z = min.z; z <= max.z; ++z)
      for (int32_t y = min.y; y <= max.y; ++y)
        for (int32_t x = min.x; x <= max.x; ++x) f(VoxelIndex{x, y, z});
  }
};

}  // namespace travexplorer

template <>
struct std::hash<travexplorer::VoxelIndex> {
  size_t operator()(const travexplorer::VoxelIndex& v) const { return size_t(travexplorer::hash_index(v)); }
};
