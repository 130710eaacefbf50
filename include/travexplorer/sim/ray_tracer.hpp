#pragma once
/// Embree 3 acceleration structure over a Scene: single rays for the agent's
/// physics queries and the native scene handle for the camera's ray packets.

#include <embree3/rtcore.h>

#include <optional>

#include "travexplorer/sim/scene.hpp"

namespace travexplorer::sim {

/// The Embree device configuration of every RayTracer. Embree picks its
/// kernels from the CPU at run time, and they do not render the same bytes:
/// on an AVX-512 machine the AVX-512, AVX2 and AVX kernels give three
/// different depth images of one view (RgbdCamera tests). Capping the kernels
/// at AVX2 makes every machine with AVX2 render the same bytes.
inline constexpr const char* kEmbreeDeviceConfig = "threads=1,max_isa=avx2";

/// True when this CPU has AVX2 and FMA, the instruction sets the simulator's
/// images (Embree's kernels, kEmbreeDeviceConfig) and its libm paths are the
/// same on; without them results are reproducible on the machine but can
/// differ from those of other machines.
[[nodiscard]] bool cpu_renders_reference_bytes();

/// Nearest intersection of a ray with the scene.
struct RayHit {
  double distance_m = 0;  ///< along the unit direction
  int instance_id = -1;   ///< Scene instance of the triangle
  uint32_t triangle = 0;  ///< triangle index in Scene::triangles()
  Vec3 point;             ///< hit point, world frame
  Vec3 normal;            ///< unit normal from the triangle's winding (outward for boxes)
};

/// Owns an Embree device and a static BVH over all triangles of a Scene (one
/// geometry; primID is the triangle index, mapped to instances through
/// Scene::triangle_instances()). The Scene must outlive the tracer. Queries are
/// const and thread-safe. Move-only.
class RayTracer {
 public:
  /// Builds the BVH. Throws std::runtime_error when Embree cannot start.
  explicit RayTracer(const Scene& scene) : RayTracer(scene, kEmbreeDeviceConfig) {}
  /// The same with another Embree device config: only for measuring what
  /// another kernel choice costs (bench_render); results are pinned to
  /// kEmbreeDeviceConfig.
  RayTracer(const Scene& scene, const char* device_config);
  ~RayTracer();
  RayTracer(const RayTracer&) = delete;
  RayTracer& operator=(const RayTracer&) = delete;
  RayTracer(RayTracer&& other) noexcept;
  RayTracer& operator=(RayTracer&& other) noexcept;

  /// Nearest hit of origin + t * direction for t in [t_min, t_max]; `direction` must be unit.
  [[nodiscard]] std::optional<RayHit> cast(const Vec3& origin, const Vec3& direction, double t_min, double t_max) const;
  /// True when anything is hit for t in [t_min, t_max] (faster than cast()).
  [[nodiscard]] bool occluded(const Vec3& origin, const Vec3& direction, double t_min, double t_max) const;
  [[nodiscard]] const Scene& scene() const { return *scene_; }
  /// The committed Embree scene, for packet tracing (rtcIntersect16 etc.).
  [[nodiscard]] RTCScene native() const { return rtc_scene_; }

 private:
  void release();
  const Scene* scene_ = nullptr;
  RTCDevice device_ = nullptr;
  RTCScene rtc_scene_ = nullptr;
};

}  // namespace travexplorer::sim
