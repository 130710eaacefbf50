#include "travexplorer/sim/ray_tracer.hpp"

#include <limits>
#include <stdexcept>
#include <string>

namespace travexplorer::sim {

bool cpu_renders_reference_bytes() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

RayTracer::RayTracer(const Scene& scene, const char* device_config) : scene_(&scene) {
  // kEmbreeDeviceConfig: BVH build on the calling thread (rendering threads are ours), kernels capped at AVX2.
  device_ = rtcNewDevice(device_config);
  if (!device_)
    throw std::runtime_error("RayTracer: rtcNewDevice failed (error " + std::to_string(rtcGetDeviceError(nullptr)) +
                             ")");
  rtc_scene_ = rtcNewScene(device_);
  rtcSetSceneBuildQuality(rtc_scene_, RTC_BUILD_QUALITY_HIGH);
  const auto& verts = scene.vertices();
  const auto& tris = scene.triangles();
  if (!tris.empty()) {
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), verts.size()));
    for (size_t i = 0; i < verts.size(); ++i) {
      vb[3 * i] = verts[i].x();
      vb[3 * i + 1] = verts[i].y();
      vb[3 * i + 2] = verts[i].z();
    }
    auto* ib = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tris.size()));
    for (size_t i = 0; i < tris.size(); ++i)
      for (int k = 0; k < 3; ++k) ib[3 * i + k] = tris[i][k];
    rtcCommitGeometry(geom);
    rtcAttachGeometry(rtc_scene_, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(rtc_scene_);
}

RayTracer::~RayTracer() { release(); }

void RayTracer::release() {
  if (rtc_scene_) rtcReleaseScene(rtc_scene_);
  if (device_) rtcReleaseDevice(device_);
  rtc_scene_ = nullptr;
  device_ = nullptr;
}

RayTracer::RayTracer(RayTracer&& o) noexcept : scene_(o.scene_), device_(o.device_), rtc_scene_(o.rtc_scene_) {
  o.device_ = nullptr;
  o.rtc_scene_ = nullptr;
}

RayTracer& RayTracer::operator=(RayTracer&& o) noexcept {
  if (this != &o) {
    release();
    scene_ = o.scene_;
    device_ = o.device_;
    rtc_scene_ = o.rtc_scene_;
    o.device_ = nullptr;
    o.rtc_scene_ = nullptr;
  }
  return *this;
}

namespace {
RTCRay make_ray(const Vec3& o, const Vec3& d, double t_min, double t_max) {
  RTCRay ray;
  ray.org_x = float(o.x());
  ray.org_y = float(o.y());
  ray.org_z = float(o.z());
  ray.dir_x = float(d.x());
  ray.dir_y = float(d.y());
  ray.dir_z = float(d.z());
  ray.tnear = float(t_min);
  ray.tfar = float(t_max);
  ray.time = 0;
  ray.mask = std::numeric_limits<unsigned>::max();
  ray.id = 0;
  ray.flags = 0;
  return ray;
}
}  // namespace

std::optional<RayHit> RayTracer::cast(const Vec3& origin, const Vec3& direction, double t_min, double t_max) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray = make_ray(origin, direction, t_min, t_max);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(rtc_scene_, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  RayHit hit;
  hit.distance_m = rh.ray.tfar;
  hit.triangle = rh.hit.primID;
  hit.instance_id = scene_->triangle_instances()[rh.hit.primID];
  hit.point = origin + hit.distance_m * direction;
  hit.normal = scene_->triangle_normal(rh.hit.primID);
  return hit;
}

bool RayTracer::occluded(const Vec3& origin, const Vec3& direction, double t_min, double t_max) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray = make_ray(origin, direction, t_min, t_max);
  rtcOccluded1(rtc_scene_, &ctx, &ray);
  return ray.tfar < 0;  // Embree sets tfar = -inf on a hit
}

}  // namespace travexplorer::sim
