#include "travexplorer/sim/rgbd_camera.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>

#include "travexplorer/sim/building_generator.hpp"
#include "travexplorer/sim/ray_tracer.hpp"

namespace travexplorer::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(RgbdCamera, DefaultsMatchHabitatAndValidate) {
  const RgbdCameraConfig cfg;
  EXPECT_FALSE(cfg.validate().has_value());
  EXPECT_EQ(cfg.width_px, 640);
  EXPECT_EQ(cfg.height_px, 480);
  EXPECT_DOUBLE_EQ(cfg.hfov_deg, 79.0);
  EXPECT_DOUBLE_EQ(cfg.max_depth_m, 5.0);
  RgbdCameraConfig bad;
  bad.max_depth_m = -1;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "RgbdCameraConfig.max_depth_m");
  Scene s;
  s.add_box(s.add_instance("wall", -1, 0), Box3(Vec3(1, -1, -1), Vec3(2, 1, 1)));
  const RayTracer tracer(s);
  EXPECT_THROW(RgbdCamera(tracer, bad), ConfigError);
  const RgbdCamera cam(tracer);
  EXPECT_NEAR(cam.intrinsics().fx, 320.0 / std::tan(39.5 * kPi / 180), 1e-9);
  EXPECT_NEAR(cam.intrinsics().hfov_rad(), 79.0 * kPi / 180, 1e-9);
}

TEST(RgbdCamera, DepthOfAFrontoParallelPlaneIsItsDistance) {
  Scene s;
  const int wall = s.add_instance("wall", -1, 0);
  s.add_box(wall, Box3(Vec3(3.0, -50, -50), Vec3(3.5, 50, 50)));  // face at x = 3
  const RayTracer tracer(s);
  RgbdCamera cam(tracer);
  RgbdFrame f;
  const Pose T = camera_pose(Vec3(0, 0, 0.88), 0.0, 0.0);
  cam.render(T, f);
  ASSERT_EQ(f.width, 640);
  ASSERT_EQ(f.height, 480);
  EXPECT_TRUE(f.T_world_camera.isApprox(T));
  for (size_t p = 0; p < f.depth_m.size(); ++p) {
    ASSERT_NEAR(f.depth_m[p], 3.0, 2e-4) << "pixel " << p;  // z-depth, not ray length
    ASSERT_EQ(f.instance[p], wall);
  }
}

TEST(RgbdCamera, DepthOfATiltedFloorMatchesTheAnalyticIntersection) {
  Scene s;
  const int floor = s.add_instance("floor", -1, 0);
  s.add_box(floor, Box3(Vec3(-50, -50, -0.2), Vec3(50, 50, 0.0)));
  const RayTracer tracer(s);
  RgbdCamera cam(tracer);
  RgbdFrame f;
  const double h = 0.88, pitch = 30 * kPi / 180, yaw = 0.7;
  const Pose T = camera_pose(Vec3(1.0, 2.0, h), yaw, pitch);
  cam.render(T, f);
  const CameraIntrinsics& K = cam.intrinsics();
  int measured = 0, beyond = 0;
  for (int v = 0; v < K.height; v += 3) {
    for (int u = 0; u < K.width; u += 3) {
      const Vec3 d_world = T.linear() * K.ray(u, v);  // unit z-depth ray
      const float depth = f.depth_m[size_t(v) * K.width + u];
      if (d_world.z() >= -1e-9) {
        EXPECT_TRUE(std::isnan(depth));
        EXPECT_EQ(f.instance[size_t(v) * K.width + u], -1);
        continue;
      }
      const double z_depth = -h / d_world.z();
      if (z_depth > 5.0) {
        EXPECT_TRUE(std::isnan(depth)) << "beyond range must be NaN";
        ++beyond;
        continue;
      }
      EXPECT_NEAR(depth, z_depth, 1e-4 * z_depth + 1e-5) << u << "," << v;
      EXPECT_EQ(f.instance[size_t(v) * K.width + u], floor);
      ++measured;
    }
  }
  EXPECT_GT(measured, 10000);
  EXPECT_GT(beyond, 100);
}

TEST(RgbdCamera, InstanceImageLabelsTheRightObject) {
  Scene s;
  const int floor = s.add_instance("floor", -1, 0);
  s.add_box(floor, Box3(Vec3(-10, -10, -0.2), Vec3(10, 10, 0.0)));
  const int chair = s.add_instance("chair", -1, 0);
  s.add_box(chair, Box3(Vec3(2.0, 0.5, 0.0), Vec3(2.5, 1.0, 0.9)));  // left of the optical axis
  const int toilet = s.add_instance("toilet", -1, 0);
  s.add_box(toilet, Box3(Vec3(2.0, -1.0, 0.0), Vec3(2.5, -0.5, 0.9)));  // right
  const int wall = s.add_instance("wall", -1, 0);
  s.add_box(wall, Box3(Vec3(7.0, -10, -1), Vec3(7.5, 10, 5)));  // beyond depth range
  const RayTracer tracer(s);
  RgbdCamera cam(tracer);
  RgbdFrame f;
  const Pose T = camera_pose(Vec3(0, 0, 0.6), 0.0, 0.0);
  cam.render(T, f);
  const CameraIntrinsics& K = cam.intrinsics();
  auto pixel_of = [&](const Vec3& p_world) {
    const Vec3 p = T.inverse() * p_world;
    return std::pair<int, int>{int(std::floor(K.fx * p.x() / p.z() + K.cx)),
                               int(std::floor(K.fy * p.y() / p.z() + K.cy))};
  };
  const auto [uc, vc] = pixel_of(Vec3(2.0, 0.75, 0.6));
  const auto [ut, vt] = pixel_of(Vec3(2.0, -0.75, 0.6));
  EXPECT_LT(uc, K.width / 2);
  EXPECT_GT(ut, K.width / 2);
  EXPECT_EQ(f.instance[size_t(vc) * K.width + uc], chair);
  EXPECT_EQ(f.instance[size_t(vt) * K.width + ut], toilet);
  EXPECT_NEAR(f.depth_m[size_t(vc) * K.width + uc], 2.0, 1e-3);
  // Centre pixel sees the far wall: labelled, but beyond the 5 m depth range.
  const size_t centre = size_t(K.height / 2) * K.width + K.width / 2;
  EXPECT_EQ(f.instance[centre], wall);
  EXPECT_TRUE(std::isnan(f.depth_m[centre]));
  // Different categories get different colours; shading is not black.
  const uint8_t* rc = &f.rgb[3 * (size_t(vc) * K.width + uc)];
  const uint8_t* rt = &f.rgb[3 * (size_t(vt) * K.width + ut)];
  EXPECT_GT(int(rc[0]) + rc[1] + rc[2], 60);
  EXPECT_NE(std::make_tuple(rc[0], rc[1], rc[2]), std::make_tuple(rt[0], rt[1], rt[2]));
  EXPECT_NE(category_colour("chair"), category_colour("toilet"));
}

/// The generated three-floor building (seed 42) of the frame tests.
Building three_floor_building() {
  BuildingConfig cfg;
  cfg.num_floors = 3;
  return generate_building(cfg, 42);
}

TEST(RgbdCamera, PacketRenderAgreesWithSingleRaysInAGeneratedBuilding) {
  const Building b = three_floor_building();
  const RayTracer tracer(b.scene);
  RgbdCameraConfig ccfg;
  ccfg.num_threads = 2;
  RgbdCamera cam(tracer, ccfg);
  RgbdFrame f;
  const StairInfo& st = b.stairs.front();
  const Pose T = camera_pose(st.path.front() + Vec3(0, 0, 0.88), 0.0, 0.0);
  cam.render(T, f);
  const CameraIntrinsics& K = cam.intrinsics();
  int checked = 0, with_depth = 0, label_mismatch = 0;
  for (int v = 1; v < K.height; v += 17) {
    for (int u = 3; u < K.width; u += 13) {
      const Vec3 d = T.linear() * K.ray(u, v);
      const auto hit = tracer.cast(T.translation(), d.normalized(), 0.0, 100.0);
      const size_t p = size_t(v) * K.width + u;
      ASSERT_TRUE(hit.has_value()) << "a closed building must not leak rays";
      const double z = hit->distance_m / d.norm();
      // Where two instances meet at the hit point (a wall entering the
      // ceiling) either label is right; it must at least contain the hit.
      if (f.instance[p] != hit->instance_id) {
        ++label_mismatch;
        ASSERT_GE(f.instance[p], 0);
        EXPECT_TRUE(b.scene.instance(f.instance[p]).bounds.exteriorDistance(hit->point) < 1e-3);
      }
      if (!std::isnan(f.depth_m[p])) {
        ++with_depth;
        EXPECT_NEAR(f.depth_m[p], z, 2e-3);
      } else {
        EXPECT_GT(z, 5.0 - 1e-3);
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(with_depth, 100);
  EXPECT_LT(label_mismatch, checked / 50);
  // Rendering twice gives the same images (threads do not race).
  RgbdFrame g;
  cam.render(T, g);
  EXPECT_EQ(f.instance, g.instance);
  EXPECT_EQ(f.rgb, g.rgb);
}

TEST(RgbdCamera, WithoutColourTheDepthAndInstanceImagesAreTheSame) {
  BuildingConfig cfg;
  cfg.num_floors = 2;
  const Building b = generate_building(cfg, 7);
  const RayTracer tracer(b.scene);
  RgbdCameraConfig with;
  with.num_threads = 1;
  RgbdCameraConfig without = with;
  without.colour = false;
  RgbdCamera shaded(tracer, with), plain(tracer, without);
  for (const Vec3& p : {b.stairs.front().path.front(), b.stairs.front().path.back()}) {
    const Pose T = camera_pose(p + Vec3(0, 0, 0.88), 0.7, 0.3);
    RgbdFrame f, g;
    shaded.render(T, f);
    plain.render(T, g);
    EXPECT_EQ(f.rgb.size(), 3 * f.instance.size());
    EXPECT_TRUE(g.rgb.empty());
    EXPECT_EQ(f.instance, g.instance);
    ASSERT_EQ(f.depth_m.size(), g.depth_m.size());
    EXPECT_EQ(0, std::memcmp(f.depth_m.data(), g.depth_m.data(), f.depth_m.size() * sizeof(float)))
        << "bit-identical depth, NaNs included";
  }
}

/// FNV-1a over the bytes of a frame's depth (float bits, NaNs included) and instance images.
uint64_t frame_hash(const RgbdFrame& f) {
  uint64_t h = 1469598103934665603ull;
  auto add = [&h](const void* data, size_t bytes) {
    const auto* p = static_cast<const uint8_t*>(data);
    for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  };
  add(f.depth_m.data(), f.depth_m.size() * sizeof(float));
  add(f.instance.data(), f.instance.size() * sizeof(int32_t));
  return h;
}

TEST(RgbdCamera, RenderedFramesHaveThePinnedBytesOnEveryAvx2Machine) {
  // The images every result depends on, pinned: a change of Embree's kernels
  // (kEmbreeDeviceConfig), of the camera model or of the building generator
  // shows here first. The hashes were taken on an AVX-512 machine with the
  // kernels capped at AVX2; uncapped, that machine rendered other bytes
  // (0xdab3e47d9832440e, 0xc547097a57f36dd6), and with `isa=avx` others again.
  if (!cpu_renders_reference_bytes()) GTEST_SKIP() << "this CPU lacks AVX2/FMA: its images may differ by design";
  const Building b = three_floor_building();
  const RayTracer tracer(b.scene);
  RgbdCameraConfig ccfg;
  ccfg.num_threads = 2;
  ccfg.colour = false;
  RgbdCamera cam(tracer, ccfg);
  const StairInfo& st = b.stairs.front();
  const Pose poses[] = {camera_pose(st.path.front() + Vec3(0, 0, 0.88), 0.7, 0.3),
                        camera_pose(st.path.back() + Vec3(0, 0, 0.88), -2.1, -0.2)};
  const uint64_t pinned[] = {0x4985ad78fc44a599ull, 0xe8e3cb083d0a5f84ull};
  for (size_t i = 0; i < 2; ++i) {
    RgbdFrame f;
    cam.render(poses[i], f);
    EXPECT_EQ(frame_hash(f), pinned[i]) << "view " << i << ": 0x" << std::hex << frame_hash(f);
  }
}

TEST(RgbdCamera, NoRayEscapesTheBuildingFromAnyStairPoint) {
  for (uint64_t seed : {3ull, 11ull}) {
    BuildingConfig cfg;
    cfg.num_floors = 3;
    const Building b = generate_building(cfg, seed);
    const RayTracer tracer(b.scene);
    RgbdCamera cam(tracer);
    RgbdFrame f;
    for (const StairInfo& st : b.stairs)
      for (const Vec3& p : st.path)
        for (int k = 0; k < 6; ++k)
          for (double pitch : {-0.5, 0.0, 1.0}) {
            cam.render(camera_pose(p + Vec3(0, 0, 0.88), k * kPi / 3, pitch), f);
            for (int32_t id : f.instance) ASSERT_GE(id, 0) << "ray escaped (seed " << seed << ")";
          }
  }
}

}  // namespace
}  // namespace travexplorer::sim
