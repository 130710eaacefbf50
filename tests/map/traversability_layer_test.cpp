// TraversabilityLayer: config validation, the geometric source M_g (2-D ray
// casting on the support plane), the semantic source M_s, the mode hysteresis
// and M_trav = M_m \ O_inf (Eq. 1), on box worlds with known answers.
#include "travexplorer/map/traversability_layer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "travexplorer/map/incremental_inflator.hpp"
#include "travexplorer/map/voxel_map.hpp"
#include "travexplorer/sim/box_world.hpp"
#include "support/configs.hpp"

namespace travexplorer {
namespace {

using sim::BoxWorld;

constexpr double kCameraHeight = 0.88;  // m above the support surface
constexpr double kPitchDown = 0.35;     // rad

CameraIntrinsics camera(int width = 320, int height = 240) { return CameraIntrinsics::from_hfov(width, height, 87.0); }

/// Renders a view of `w`, integrates it into `map` and feeds the hit points to
/// the geometric source, robot standing at `robot`.
void observe_geometric(const BoxWorld& w, VoxelMap& map, TraversabilityLayer& layer, const Vec3& robot, double yaw,
                       const CameraIntrinsics& K = camera()) {
  const Pose T = camera_pose(robot + Vec3(0, 0, kCameraHeight), yaw, kPitchDown);
  const std::vector<float> depth = w.render_depth(K, T, map.config().max_range_m);
  map.integrate_depth({depth.data(), K.width, K.height}, K, T);
  layer.update_geometric(map, map.last_points_world(), robot);
}

/// Whether column (i, j) holds an occupied voxel whose centre is in (h_min, h_max) above z = 0.
bool band_occupied(const VoxelMap& map, int i, int j) {
  for (int k = 5; k <= 17; ++k)  // centres 0.275 .. 0.875 m
    if (map.is_occupied({i, j, k})) return true;
  return false;
}

BoxWorld without(BoxWorld w, const std::string& label) {
  std::erase_if(w.boxes, [&](const sim::Box& b) { return b.label == label; });
  return w;
}

// ---------------------------------------------------------------- config

TEST(TraversabilityConfig, DefaultsAreValid) {
  EXPECT_FALSE(TraversabilityConfig{}.validate(0.05).has_value());
  EXPECT_FALSE(TraversabilityConfig{}.validate(0.10).has_value());
  EXPECT_NO_THROW(TraversabilityLayer(TraversabilityConfig{}, GridGeometry(0.05)));
}

TEST(TraversabilityConfig, EachBadFieldIsNamed) {
  struct Case {
    std::function<void(TraversabilityConfig&)> mutate;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](auto& c) { c.h_min_m = -0.1; }, "h_min_m"},
      {[](auto& c) { c.h_min_m = NAN; }, "h_min_m"},
      {[](auto& c) { c.h_min_m = 0.9; }, "h_max_m"},  // h_min >= h_max
      {[](auto& c) { c.h_max_m = c.h_min_m; }, "h_max_m"},
      {[](auto& c) { c.h_max_m = INFINITY; }, "h_max_m"},
      {[](auto& c) { c.max_ray_length_m = 0.0; }, "max_ray_length_m"},
      {[](auto& c) { c.max_ray_length_m = -2.0; }, "max_ray_length_m"},
      {[](auto& c) { c.robot_height_m = 0.01; }, "robot_height_m"},  // < resolution
      {[](auto& c) { c.max_climb_m = 0.0; }, "max_climb_m"},
      {[](auto& c) { c.max_climb_m = -0.2; }, "max_climb_m"},
      {[](auto& c) { c.max_climb_m = 1.0; }, "max_climb_m"},  // >= robot height
      {[](auto& c) { c.max_slope_deg = 0.0; }, "max_slope_deg"},
      {[](auto& c) { c.max_slope_deg = 90.0; }, "max_slope_deg"},
      {[](auto& c) { c.max_slope_deg = -10.0; }, "max_slope_deg"},
      {[](auto& c) { c.footprint_radius_m = 0.01; }, "footprint_radius_m"},
      {[](auto& c) { c.n_enter = 0; }, "n_enter"},
      {[](auto& c) { c.n_exit = 0; }, "n_exit"},
      {[](auto& c) { c.n_exit = -3; }, "n_exit"},
      {[](auto& c) { c.stair_far_m = -1.0; }, "stair_far_m"},
  };
  for (const Case& c : cases) {
    TraversabilityConfig config;
    c.mutate(config);
    const Validation issue = config.validate(0.05);
    ASSERT_TRUE(issue.has_value()) << c.field;
    EXPECT_EQ(issue->field, "TraversabilityLayer." + c.field);
    EXPECT_FALSE(issue->message.empty());
    try {
      TraversabilityLayer layer(config, GridGeometry(0.05));
      ADD_FAILURE() << "constructor accepted a bad " << c.field;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.field(), "TraversabilityLayer." + c.field);
    }
  }
  EXPECT_EQ(TraversabilityConfig{}.validate(0.0)->field, "TraversabilityLayer.resolution_m");
}

// ---------------------------------------------------------------- geometric source

TEST(GeometricTraversability, BandAndSupportLayerFollowTheRobot) {
  // Robot on a surface at z = 0.4 (support voxel k = 7): points 0.25..0.88 m
  // above it cast rays in layer 7; lower and higher points do not.
  VoxelMap map;  // empty: nothing blocks
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  const Vec3 robot(0.025, 0.025, 0.4);
  const std::vector<Vec3f> points = {
      Vec3f(1.025f, 0.025f, 0.4f + 0.5f),   // in the band, +x
      Vec3f(0.025f, 1.025f, 0.4f + 0.1f),   // too low (climbable), +y
      Vec3f(-1.025f, 0.025f, 0.4f + 1.0f),  // above the robot, -x
  };
  const TraversabilityUpdate& up = layer.update_geometric(map, points, robot);
  for (int i = 0; i <= 19; ++i) EXPECT_TRUE(layer.in_geometric({i, 0, 7})) << i;
  EXPECT_FALSE(layer.in_geometric({20, 0, 7})) << "the point's own cell is the obstacle";
  EXPECT_FALSE(layer.in_geometric({0, 5, 7}));
  EXPECT_FALSE(layer.in_geometric({-5, 0, 7}));
  EXPECT_FALSE(layer.in_geometric({5, 0, -1})) << "only the robot's support layer is marked";
  EXPECT_EQ(up.became_candidate.size(), 20u);
  EXPECT_TRUE(up.lost_candidate.empty());
  EXPECT_EQ(up.updated.min, VoxelIndex(0, 0, 7));
  EXPECT_EQ(up.updated.max, VoxelIndex(19, 0, 7));
  for (const VoxelIndex& v : up.became_candidate) EXPECT_TRUE(layer.is_candidate(v));
}

TEST(GeometricTraversability, RaysAreClippedToMaxLength) {
  VoxelMap map;
  TraversabilityConfig config;
  config.max_ray_length_m = 1.0;
  TraversabilityLayer layer(config, map.geometry());
  const std::vector<Vec3f> points = {Vec3f(3.025f, 0.025f, 0.5f)};
  layer.update_geometric(map, points, Vec3(0.025, 0.025, 0.0));
  for (int i = 0; i <= 19; ++i) EXPECT_TRUE(layer.in_geometric({i, 0, -1})) << i;
  for (int i = 21; i <= 60; ++i) EXPECT_FALSE(layer.in_geometric({i, 0, -1})) << i;
}

TEST(GeometricTraversability, SupportPointsCastRaysWhereNoObstacleIsSeen) {
  // A view through a door onto open floor: no point in the obstacle band, only
  // floor at the support plane (z = 0). The paper's rule adds nothing; with
  // support_rays the floor up to the farthest seen cell joins M_g.
  VoxelMap map;
  map.mark_occupied(std::vector<VoxelIndex>{{10, 0, 8}});  // a column at x = 10 with a voxel in the band
  const std::vector<Vec3f> floor = {Vec3f(1.025f, 0.025f, 0.0f), Vec3f(2.025f, 0.025f, 0.01f),
                                    Vec3f(0.525f, 0.025f, 0.2f)};  // the last is a low step: no ray
  for (const bool support_rays : {false, true}) {
    SCOPED_TRACE(support_rays ? "support rays" : "paper rule");
    TraversabilityConfig config;
    config.support_rays = support_rays;
    TraversabilityLayer layer(config, map.geometry());
    const TraversabilityUpdate& up = layer.update_geometric(map, floor, Vec3(0.025, 0.025, 0.0));
    if (!support_rays) {
      EXPECT_EQ(up.became_candidate.size(), 1u) << "only the robot's own cell";
      continue;
    }
    for (int i = 0; i <= 40; ++i) EXPECT_EQ(layer.in_geometric({i, 0, -1}), i != 10) << i;
    EXPECT_FALSE(layer.in_geometric({41, 0, -1})) << "nothing beyond the farthest seen floor";
    // A second frame of the same view adds nothing (the changes accumulate).
    const size_t first = up.became_candidate.size();
    EXPECT_EQ(first, 40u);
    EXPECT_EQ(layer.update_geometric(map, floor, Vec3(0.025, 0.025, 0.0)).became_candidate.size(), first);
  }
  // Beyond max_ray_length_m a seen floor cell is not marked, and the ray is clipped.
  TraversabilityConfig config;
  config.support_rays = true;
  config.max_ray_length_m = 1.0;
  TraversabilityLayer layer(config, map.geometry());
  layer.update_geometric(map, std::vector<Vec3f>{Vec3f(2.025f, 0.025f, 0.0f)}, Vec3(0.025, 0.025, 0.0));
  EXPECT_TRUE(layer.in_geometric({19, 0, -1}));
  EXPECT_FALSE(layer.in_geometric({21, 0, -1}));
  EXPECT_FALSE(layer.in_geometric({40, 0, -1}));
}

TEST(GeometricTraversability, RoomWithTable) {
  const BoxWorld w = sim::room_with_table();
  VoxelMap map;
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  for (double yaw : {0.0, M_PI / 2, M_PI, -M_PI / 2}) observe_geometric(w, map, layer, w.start, yaw, camera(640, 480));

  const VoxelIndex robot = map.geometry().index_of(Vec3(w.start - Vec3(0, 0, 1e-3)));
  EXPECT_EQ(robot.z, -1);
  EXPECT_TRUE(layer.in_geometric(robot));
  // The table's footprint (top 0.40..1.60 x -0.40..0.40 m) in cells.
  auto under_table = [](int i, int j) { return i >= 8 && i <= 31 && j >= -8 && j <= 7; };
  // Every floor cell between the robot and the walls is in M_g, except under the table.
  for (int j = -50; j <= 49; ++j)
    for (int i = -50; i <= 49; ++i)
      if (!under_table(i, j)) {
        ASSERT_TRUE(layer.in_geometric({i, j, -1})) << i << "," << j;
      }
  // Walls (their columns are in the band) and everything outside the room are not.
  for (int j = -55; j <= 55; ++j)
    for (int i : {-52, -51, 50, 51, 53}) EXPECT_FALSE(layer.in_geometric({i, j, -1})) << i << "," << j;
  // Only the support layer z = 0 is touched: the table top (k = 14) never is.
  size_t marked = 0;
  layer.for_each_flagged([&](const VoxelIndex& v, uint8_t f) {
    if (!(f & TraversabilityLayer::kGeometric)) return;
    ++marked;
    ASSERT_EQ(v.z, -1);
  });
  // Under the table (0.71 m clearance for a 0.88 m robot): a column whose
  // table voxels were observed is never in M_g; the top is seen at grazing
  // angles, so some columns were missed and rays pass them, but each of those
  // lies within the robot radius (0.18 m) of an observed table voxel, so the
  // downward inflation O_inf removes it from M_trav (see the inflation test).
  size_t observed = 0, leaked = 0;
  for (int j = -8; j <= 7; ++j)
    for (int i = 8; i <= 31; ++i) {
      const bool blocked = band_occupied(map, i, j);
      observed += blocked;
      if (blocked) {
        EXPECT_FALSE(layer.in_geometric({i, j, -1})) << i << "," << j;
      } else if (layer.in_geometric({i, j, -1})) {
        ++leaked;
        bool near = false;
        for (int dj = -3; dj <= 3; ++dj)
          for (int di = -3; di <= 3; ++di)
            if (di * di + dj * dj <= 12 && band_occupied(map, i + di, j + dj)) near = true;
        EXPECT_TRUE(near) << i << "," << j;
      }
    }
  EXPECT_GT(observed, 150u);  // of 384 cells
  EXPECT_LT(leaked, 384u - observed + 1);
  // The accumulated candidate changes are exactly M_g (mode g, never removed).
  EXPECT_EQ(layer.mode(), TraversabilityMode::Geometric);
  EXPECT_EQ(layer.pending_candidates().became_candidate.size(), marked);
  EXPECT_TRUE(layer.pending_candidates().lost_candidate.empty());
}

TEST(GeometricTraversability, TwoFloorsUseTheRobotsSupportLayer) {
  // A wall through both floors at x = 8.1 m. On the ground floor the balcony
  // (2.86 m up) is above the band, so the floor under it is reached; on the
  // upper floor (3.06 m) the rays mark the upper floor's support layer only.
  BoxWorld w = sim::two_floor_balcony();
  w.add({8.1, -3.0, -0.2}, {8.2, 3.0, 6.0}, "wall");
  VoxelMapConfig map_config;
  map_config.max_range_m = 8.0;
  VoxelMap map(map_config);
  TraversabilityConfig config;
  config.max_ray_length_m = 8.0;
  const double H = 18 * sim::kRiser;
  {
    TraversabilityLayer layer(config, map.geometry());
    const Vec3 robot(1.0, 1.0, 0.0);
    observe_geometric(w, map, layer, robot, 0.0);
    for (double x = 1.1; x < 8.0; x += 0.05) {
      const VoxelIndex v = map.geometry().index_of(Vec3(x, 1.0, -1e-3));
      EXPECT_TRUE(layer.in_geometric(v)) << "ground floor at x = " << x;
    }
    EXPECT_FALSE(layer.in_geometric(map.geometry().index_of(Vec3(8.15, 1.0, -1e-3)))) << "wall";
  }
  {
    TraversabilityLayer layer(config, map.geometry());
    const Vec3 robot(6.5, 1.0, H);
    const VoxelIndex upper = map.geometry().index_of(Vec3(robot - Vec3(0, 0, 1e-3)));
    ASSERT_EQ(upper.z, 61);
    observe_geometric(w, map, layer, robot, 0.0);
    for (double x = 6.55; x < 8.05; x += 0.05)
      EXPECT_TRUE(layer.in_geometric(map.geometry().index_of(Vec3(x, 1.0, H - 1e-3)))) << "upper floor at x = " << x;
    layer.for_each_flagged([&](const VoxelIndex& v, uint8_t f) {
      if (f & TraversabilityLayer::kGeometric) {
        ASSERT_EQ(v.z, upper.z);
      }
    });
  }
}

TEST(GeometricTraversability, PenetratingPassesALowObstacleNonPenetratingStops) {
  // A 0.5 m box in the middle of the room: the 0.88 m camera sees the wall
  // behind it, so the band points there cast rays across the box's cells.
  // Penetrating rays skip the box and mark the floor behind it (which the
  // robot may reach around the box); non-penetrating rays end at the box.
  BoxWorld w = without(sim::room_with_table(), "table");
  w.add({0.5, -0.25, 0.0}, {1.0, 0.25, 0.5}, "ottoman");
  auto behind = [](int i, int j) { return i >= 22 && i <= 47 && j >= -2 && j <= 1; };    // x 1.1..2.4 m
  auto in_front = [](int i, int j) { return i >= -18 && i <= 8 && j >= -2 && j <= 1; };  // x -0.9..0.45 m
  auto on_box = [](int i, int j) { return i >= 10 && i <= 19 && j >= -5 && j <= 4; };
  for (const bool penetrating : {true, false}) {
    SCOPED_TRACE(penetrating ? "penetrating" : "non-penetrating");
    VoxelMap map;
    TraversabilityConfig config;
    config.penetrating = penetrating;
    TraversabilityLayer layer(config, map.geometry());
    observe_geometric(w, map, layer, w.start, 0.0);
    int n_behind = 0, n_behind_marked = 0;
    for (int j = -6; j <= 6; ++j)
      for (int i = -20; i <= 49; ++i) {
        const bool g = layer.in_geometric({i, j, -1});
        if (on_box(i, j) && band_occupied(map, i, j)) {
          EXPECT_FALSE(g) << i << "," << j;
        }
        if (in_front(i, j)) {
          EXPECT_TRUE(g) << i << "," << j;
        }
        if (behind(i, j)) {
          ++n_behind;
          n_behind_marked += g;
        }
      }
    if (penetrating) {
      EXPECT_EQ(n_behind_marked, n_behind);
    } else {
      EXPECT_EQ(n_behind_marked, 0);
    }
  }
}

TEST(GeometricTraversability, FramesAreDeduplicatedAndSteadyStateAllocatesNothing) {
  const BoxWorld w = sim::room_with_table();
  VoxelMap map;
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  const CameraIntrinsics K = camera(640, 480);
  const Pose T = camera_pose(w.start + Vec3(0, 0, kCameraHeight), 0.0, kPitchDown);
  const std::vector<float> depth = w.render_depth(K, T, map.config().max_range_m);
  map.integrate_depth({depth.data(), K.width, K.height}, K, T);
  const std::vector<Vec3f> points(map.last_points_world().begin(), map.last_points_world().end());
  ASSERT_GT(points.size(), 200000u);
  const size_t first = layer.update_geometric(map, points, w.start).became_candidate.size();
  ASSERT_GT(first, 1000u);
  const size_t bytes = layer.memory_bytes();
  double best_ms = 1e9;
  for (int rep = 0; rep < 5; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    const TraversabilityUpdate& up = layer.update_geometric(map, points, w.start);
    best_ms =
        std::min(best_ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    EXPECT_EQ(up.became_candidate.size(), first) << "a repeated frame adds nothing";
    EXPECT_EQ(layer.memory_bytes(), bytes) << "steady state allocates nothing";
  }
  ::testing::Test::RecordProperty("update_geometric_640x480_ms", std::to_string(best_ms));
}

/// Obviously-correct M_g of one frame on an empty layer: a cell is crossed by
/// a ray when the segment robot -> endpoint-cell centre passes through its
/// interior (exact slab test over the segment's bounding box), entering it
/// within max_ray_length_m; cells are taken in order of entry. With
/// support_rays, points on the support plane (|z| <= r) are endpoints too,
/// and their own cell counts when it is within reach, not blocked and (for
/// non-penetrating rays) no blocked cell lies before it.
std::set<std::pair<int, int>> reference_geometric(const VoxelMap& map, const std::vector<Vec3f>& points,
                                                  const Vec3& robot, const TraversabilityConfig& c) {
  const double r = map.geometry().resolution_m();
  const int rx = int(std::floor(robot.x() / r)), ry = int(std::floor(robot.y() / r));
  std::set<std::pair<int, int>> ends;
  for (const Vec3f& p : points) {
    if (!(p.z() > c.h_min_m && p.z() < c.h_max_m)) continue;  // robot on z = 0
    Eigen::Vector2d q(p.x(), p.y());
    const Eigen::Vector2d h = q - robot.head<2>();
    q += 1e-4 * h.normalized();
    const std::pair<int, int> e{int(std::floor(q.x() / r)), int(std::floor(q.y() / r))};
    if (e != std::make_pair(rx, ry)) ends.insert(e);
  }
  auto blocked = [&](int i, int j) { return ends.count({i, j}) > 0 || band_occupied(map, i, j); };
  std::set<std::pair<int, int>> support;
  if (c.support_rays)
    for (const Vec3f& p : points) {
      if (!(std::abs(p.z()) <= r)) continue;
      const std::pair<int, int> e{int(std::floor(p.x() / r)), int(std::floor(p.y() / r))};
      if (e != std::make_pair(rx, ry) && ends.count(e) == 0) support.insert(e);
    }
  std::set<std::pair<int, int>> out{{rx, ry}};
  std::vector<std::pair<int, int>> all(ends.begin(), ends.end());
  all.insert(all.end(), support.begin(), support.end());
  for (const auto& [ex, ey] : all) {
    const Eigen::Vector2d a = robot.head<2>(), b((ex + 0.5) * r, (ey + 0.5) * r);
    const double len = (b - a).norm();
    const Eigen::Vector2d d = (b - a) / len;
    const double t_end = std::min(len, c.max_ray_length_m);
    std::vector<std::pair<double, std::pair<int, int>>> crossed;
    for (int j = std::min(ry, ey); j <= std::max(ry, ey); ++j)
      for (int i = std::min(rx, ex); i <= std::max(rx, ex); ++i) {
        double t0 = 0.0, t1 = len;
        for (int axis = 0; axis < 2; ++axis) {
          const double lo = (axis == 0 ? i : j) * r, hi = lo + r;
          if (std::abs(d[axis]) < 1e-15) {
            if (a[axis] <= lo || a[axis] >= hi) t1 = -1.0;
            continue;
          }
          double ta = (lo - a[axis]) / d[axis], tb = (hi - a[axis]) / d[axis];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        if (t1 > t0 && t0 <= t_end && !(i == ex && j == ey) && !(i == rx && j == ry)) crossed.push_back({t0, {i, j}});
      }
    std::sort(crossed.begin(), crossed.end());
    bool stopped = false;
    for (const auto& [t, cell] : crossed) {
      if (blocked(cell.first, cell.second)) {
        if (c.penetrating) continue;
        stopped = true;
        break;
      }
      out.insert(cell);
    }
    if (support.count({ex, ey}) && !stopped && len <= c.max_ray_length_m && !blocked(ex, ey)) out.insert({ex, ey});
  }
  return out;
}

TEST(GeometricTraversability, MatchesExactReferenceOnRandomScenes) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-1.6, 1.6), robot_xy(-0.4, 0.4), z(0.0, 1.2);
  std::uniform_int_distribution<int> cell(-35, 35), level(0, 22);
  for (int trial = 0; trial < 24; ++trial) {
    VoxelMap map;
    std::vector<VoxelIndex> occupied;
    for (int n = 0; n < 120; ++n) occupied.push_back({cell(rng), cell(rng), level(rng)});
    map.mark_occupied(occupied);
    std::vector<Vec3f> points;
    for (int n = 0; n < 400; ++n) points.push_back(Vec3(xy(rng), xy(rng), z(rng)).cast<float>());
    const Vec3 robot(robot_xy(rng), robot_xy(rng), 0.0);
    TraversabilityConfig config;
    config.penetrating = trial % 2 == 0;
    config.max_ray_length_m = trial % 3 == 0 ? 1.0 : 5.0;
    config.support_rays = trial % 4 < 2;
    TraversabilityLayer layer(config, map.geometry());
    layer.update_geometric(map, points, robot);
    std::set<std::pair<int, int>> got;
    layer.for_each_flagged([&](const VoxelIndex& v, uint8_t f) {
      if (f & TraversabilityLayer::kGeometric) {
        EXPECT_EQ(v.z, -1);
        got.insert({v.x, v.y});
      }
    });
    const std::set<std::pair<int, int>> want = reference_geometric(map, points, robot, config);
    EXPECT_GT(want.size(), 20u);
    EXPECT_EQ(got, want) << "trial " << trial << (config.penetrating ? " penetrating" : " non-penetrating");
  }
}

TEST(GeometricTraversability, NonFiniteRobotIsAnInputError) {
  VoxelMap map;
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  EXPECT_THROW(layer.update_geometric(map, {}, Vec3(NAN, 0, 0)), InputError);
}

// ---------------------------------------------------------------- semantic source

struct SemanticView {
  CameraIntrinsics K = camera();
  Pose T;
  std::vector<float> depth;
  std::vector<uint8_t> mask;
};

/// A view of `w` with the mask of pixels whose box is floor or stairs.
SemanticView semantic_view(const BoxWorld& w, const Vec3& camera_position, double yaw, double pitch_down,
                           double max_range_m) {
  SemanticView s;
  s.T = camera_pose(camera_position, yaw, pitch_down);
  s.depth = w.render_depth(s.K, s.T, max_range_m);
  const std::vector<int> ids = w.render_box_ids(s.K, s.T, max_range_m);
  s.mask.resize(ids.size());
  for (size_t i = 0; i < ids.size(); ++i)
    s.mask[i] = ids[i] >= 0 && (w.boxes[size_t(ids[i])].label == "floor" || w.boxes[size_t(ids[i])].label == "stairs");
  return s;
}

TEST(SemanticTraversability, StairTreadsEnterSemanticSet) {
  const BoxWorld w = sim::straight_stair();
  VoxelMap map;
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  const SemanticView s = semantic_view(w, {-1.0, 0.0, kCameraHeight}, 0.0, kPitchDown, map.config().max_range_m);
  const DepthImageView depth{s.depth.data(), s.K.width, s.K.height};
  map.integrate_depth(depth, s.K, s.T);
  const TraversabilityUpdate& up = layer.update_semantic(map, depth, {s.mask.data(), s.K.width, s.K.height}, s.K, s.T);
  // Treads 1-4 (tops 0.17..0.68 m) are seen from the bottom (tread 5 at
  // 0.85 m is level with the camera). Every observed top-surface voxel of a
  // tread is in M_s; the centre probes of treads 1-3 are (tread 4 is seen at
  // 6 deg, so its voxels are sampled only every other column).
  for (int t = 0; t < 4; ++t) {
    const sim::Probe& p = w.tread_tops[size_t(t)];
    const VoxelIndex v = map.geometry().index_of(Vec3(p.point - Vec3(0, 0, 1e-3)));
    if (t < 3) {
      EXPECT_TRUE(layer.in_semantic(v)) << p.what;
    }
    EXPECT_FALSE(layer.is_candidate(v)) << "mode g: M_s is not the candidate set";
    int surface = 0;
    for (int j = -9; j <= 9; ++j)
      for (int i = v.x - 2; i <= v.x + 2; ++i) {
        const VoxelIndex c{i, j, v.z};
        if (!map.is_occupied(c) || map.is_occupied({i, j, v.z + 1})) continue;
        ++surface;
        EXPECT_TRUE(layer.in_semantic(c)) << p.what << " cell " << i << "," << j;
      }
    EXPECT_GT(surface, 20) << p.what;
  }
  EXPECT_TRUE(layer.in_semantic(map.geometry().index_of(Vec3(-0.2, 0.0, -1e-3)))) << "floor";
  // Riser faces add only their top voxel: inside step 2, behind its riser.
  const VoxelIndex riser{5, 0, 4};
  EXPECT_TRUE(map.is_occupied(riser));
  EXPECT_FALSE(layer.in_semantic(riser));
  // Every M_s voxel is an occupied top surface, never a wall.
  size_t n = 0;
  layer.for_each_flagged([&](const VoxelIndex& v, uint8_t f) {
    if (!(f & TraversabilityLayer::kSemantic)) return;
    ++n;
    EXPECT_TRUE(map.is_occupied(v));
    EXPECT_FALSE(map.is_occupied({v.x, v.y, v.z + 1}));
    const Vec3 c = map.geometry().center_of(v);
    for (const sim::Box& b : w.boxes) {
      if (b.label != "wall") continue;
      EXPECT_FALSE(c.x() > b.min.x() && c.x() < b.max.x() && c.y() > b.min.y() && c.y() < b.max.y())
          << "wall voxel in M_s at " << c.transpose();
    }
  });
  EXPECT_GT(n, 300u);
  EXPECT_TRUE(up.became_candidate.empty());
  // Switching to m = s makes exactly M_s the candidate set.
  layer.update_mode(false, 0.0, true);
  ASSERT_EQ(layer.mode(), TraversabilityMode::Semantic);
  EXPECT_EQ(layer.pending_candidates().became_candidate.size(), n);
}

TEST(SemanticTraversability, BadInputsAreInputErrors) {
  const BoxWorld w = sim::straight_stair();
  VoxelMap map;
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  const SemanticView s = semantic_view(w, {-1.0, 0.0, kCameraHeight}, 0.0, kPitchDown, 5.0);
  const DepthImageView depth{s.depth.data(), s.K.width, s.K.height};
  const ImageView<uint8_t> mask{s.mask.data(), s.K.width, s.K.height};
  const ImageView<uint8_t> small_mask{s.mask.data(), s.K.width / 2, s.K.height};
  const DepthImageView small_depth{s.depth.data(), s.K.width, s.K.height - 1};
  EXPECT_THROW(layer.update_semantic(map, depth, small_mask, s.K, s.T), InputError);
  EXPECT_THROW(layer.update_semantic(map, small_depth, mask, s.K, s.T), InputError);
  EXPECT_THROW(layer.update_semantic(map, depth, {}, s.K, s.T), InputError);
  Pose nan_pose = s.T;
  nan_pose.translation().x() = NAN;
  EXPECT_THROW(layer.update_semantic(map, depth, mask, s.K, nan_pose), InputError);
  EXPECT_NO_THROW(layer.update_semantic(map, depth, mask, s.K, s.T));
}

// ---------------------------------------------------------------- mode hysteresis

/// A layer with one voxel only in M_g (`g`) and one only in M_s (`s`).
/// The mode tests use the paper's exclusive Eq. 1 (M_s alone in m = s) unless
/// they ask for the union.
struct TwoSourceLayer {
  VoxelMap map;
  TraversabilityLayer layer;
  VoxelIndex g{70, 60, -1};
  VoxelIndex s{0, 0, -1};
  explicit TwoSourceLayer(bool semantic_keeps_geometric = false)
      : layer(testing::with_union(semantic_keeps_geometric), map.geometry()) {
    const BoxWorld w = sim::cliff(0.0);                                               // flat floor at z = 0
    const SemanticView view = semantic_view(w, {0.0, 0.0, 1.0}, 0.0, M_PI / 2, 5.0);  // looking down
    const DepthImageView depth{view.depth.data(), view.K.width, view.K.height};
    map.integrate_depth(depth, view.K, view.T);
    layer.update_semantic(map, depth, {view.mask.data(), view.K.width, view.K.height}, view.K, view.T);
    const std::vector<Vec3f> obstacle = {Vec3f(4.0f, 3.025f, 0.5f)};
    layer.update_geometric(map, obstacle, Vec3(3.025, 3.025, 0.0));
  }
};

TEST(TraversabilityMode, SetupHasDisjointSources) {
  TwoSourceLayer t;
  EXPECT_TRUE(t.layer.in_geometric(t.g));
  EXPECT_FALSE(t.layer.in_semantic(t.g));
  EXPECT_TRUE(t.layer.in_semantic(t.s));
  EXPECT_FALSE(t.layer.in_geometric(t.s));
  EXPECT_EQ(t.layer.mode(), TraversabilityMode::Geometric);
  EXPECT_TRUE(t.layer.is_candidate(t.g));
  EXPECT_FALSE(t.layer.is_candidate(t.s));
}

bool listed(const std::vector<VoxelIndex>& list, const VoxelIndex& v) {
  return std::find(list.begin(), list.end(), v) != list.end();
}

TEST(TraversabilityMode, EnterNeedsNEnterConsecutiveStairFrames) {
  TwoSourceLayer t;
  TraversabilityLayer& l = t.layer;
  ASSERT_EQ(l.config().n_enter, 3);
  l.update_mode(true, 1.0, false);
  l.update_mode(true, 1.0, false);
  l.update_mode(false, 1.0, false);  // interrupted streak
  l.update_mode(true, 1.0, false);
  l.update_mode(true, 1.0, false);
  EXPECT_EQ(l.mode(), TraversabilityMode::Geometric);
  EXPECT_TRUE(l.is_candidate(t.g));
  const TraversabilityUpdate& up = l.update_mode(true, 1.0, false);  // third in a row
  EXPECT_EQ(l.mode(), TraversabilityMode::Semantic);
  EXPECT_FALSE(l.is_candidate(t.g));
  EXPECT_TRUE(l.is_candidate(t.s));
  EXPECT_TRUE(listed(up.lost_candidate, t.g));
  EXPECT_TRUE(listed(up.became_candidate, t.s));
  EXPECT_TRUE(up.updated.contains(t.g) && up.updated.contains(t.s));
}

TEST(TraversabilityMode, PlannerRequestSwitchesAtOnceAndHoldsTheMode) {
  TwoSourceLayer t;
  TraversabilityLayer& l = t.layer;
  l.update_mode(false, 100.0, true);
  EXPECT_EQ(l.mode(), TraversabilityMode::Semantic);
  EXPECT_TRUE(l.is_candidate(t.s));
  // While the request stands, being far from stairs does not switch back.
  for (int i = 0; i < 3 * l.config().n_exit; ++i) l.update_mode(false, 100.0, true);
  EXPECT_EQ(l.mode(), TraversabilityMode::Semantic);
}

TEST(TraversabilityMode, ExitNeedsNExitConsecutiveFarFrames) {
  TwoSourceLayer t;
  TraversabilityLayer& l = t.layer;
  const int n_exit = l.config().n_exit;
  const double far = l.config().stair_far_m + 0.1, near = l.config().stair_far_m - 0.1;
  l.update_mode(false, near, true);
  ASSERT_EQ(l.mode(), TraversabilityMode::Semantic);
  for (int i = 0; i < n_exit - 1; ++i) l.update_mode(false, far, false);
  l.update_mode(true, near, false);  // back near the stairs: the far streak restarts
  for (int i = 0; i < n_exit - 1; ++i) l.update_mode(false, far, false);
  l.update_mode(false, NAN, false);  // unknown distance counts as near
  for (int i = 0; i < n_exit - 1; ++i) l.update_mode(false, far, false);
  EXPECT_EQ(l.mode(), TraversabilityMode::Semantic);
  const TraversabilityUpdate& up = l.update_mode(false, far, false);  // n_exit-th far frame
  EXPECT_EQ(l.mode(), TraversabilityMode::Geometric);
  EXPECT_TRUE(l.is_candidate(t.g));
  EXPECT_FALSE(l.is_candidate(t.s));
  EXPECT_TRUE(listed(up.became_candidate, t.g));
  EXPECT_TRUE(listed(up.lost_candidate, t.s));
  // Re-entering needs a fresh streak of n_enter stair frames.
  l.update_mode(true, far, false);
  EXPECT_EQ(l.mode(), TraversabilityMode::Geometric);
  l.update_mode(true, far, false);
  l.update_mode(true, far, false);
  EXPECT_EQ(l.mode(), TraversabilityMode::Semantic);
}

TEST(TraversabilityMode, SemanticModeKeepsGeometricWhenAsked) {
  // semantic_keeps_geometric: m = s adds M_s to M_g, and the way back to g
  // drops only the voxels that are in M_s alone.
  TwoSourceLayer t(true);
  TraversabilityLayer& l = t.layer;
  EXPECT_TRUE(l.is_candidate(t.g));
  EXPECT_FALSE(l.is_candidate(t.s));
  const TraversabilityUpdate& up = l.update_mode(false, 1.0, true);  // g -> s
  ASSERT_EQ(l.mode(), TraversabilityMode::Semantic);
  EXPECT_TRUE(l.is_candidate(t.g)) << "the floor of M_g stays";
  EXPECT_TRUE(l.is_candidate(t.s));
  EXPECT_FALSE(listed(up.lost_candidate, t.g));
  EXPECT_TRUE(listed(up.became_candidate, t.s));
  // New M_g voxels join the candidates in m = s too.
  l.update_geometric(t.map, std::vector<Vec3f>{Vec3f(-2.0f, -3.025f, 0.5f)}, Vec3(-3.025, -3.025, 0.0));
  EXPECT_TRUE(l.in_geometric({-50, -61, -1}));
  EXPECT_TRUE(l.is_candidate({-50, -61, -1}));
  for (int i = 0; i < l.config().n_exit; ++i) l.update_mode(false, 100.0, false);
  ASSERT_EQ(l.mode(), TraversabilityMode::Geometric);
  EXPECT_TRUE(l.is_candidate(t.g));
  EXPECT_FALSE(l.is_candidate(t.s));
}

TEST(TraversabilityMode, SemanticUnionLeavesOutGeometricVoxelsObservedFree) {
  // A ray cast on a tread's plane (robot at z = 0.5, support layer k = 9)
  // crosses a stairwell: cells 5..14 along +x are observed free. In m = g they
  // are in M_g like the paper's rule has it; the union of m = s leaves them
  // out, follows later observations both ways, and m = g takes them back.
  VoxelMap map;
  std::vector<VoxelIndex> air;
  for (int i = 5; i <= 14; ++i) air.push_back({i, 0, 9});
  map.mark_free(air);
  TraversabilityLayer l(testing::with_union(true), map.geometry());
  l.update_geometric(map, std::vector<Vec3f>{Vec3f(1.025f, 0.025f, 1.0f)}, Vec3(0.025, 0.025, 0.5));
  for (int i = 0; i <= 19; ++i) {
    ASSERT_TRUE(l.in_geometric({i, 0, 9})) << i;
    EXPECT_TRUE(l.is_candidate({i, 0, 9})) << i;
  }
  const TraversabilityUpdate& up = l.update_mode(false, 1.0, true);  // g -> s
  ASSERT_EQ(l.mode(), TraversabilityMode::Semantic);
  for (int i = 0; i <= 19; ++i) {
    const bool in_air = i >= 5 && i <= 14;
    EXPECT_EQ(l.is_candidate({i, 0, 9}), !in_air) << i;
    EXPECT_EQ(listed(up.lost_candidate, {i, 0, 9}), in_air) << i;
  }
  // A voxel of the well observed occupied (a landing) comes back; a voxel
  // beyond the well observed free (the far edge of the well) goes.
  l.update_support(map.mark_occupied(std::vector<VoxelIndex>{{7, 0, 9}}));
  EXPECT_TRUE(l.is_candidate({7, 0, 9}));
  EXPECT_TRUE(listed(l.pending_candidates().became_candidate, {7, 0, 9}));
  l.update_support(map.mark_free(std::vector<VoxelIndex>{{17, 0, 9}}));
  EXPECT_FALSE(l.is_candidate({17, 0, 9}));
  EXPECT_TRUE(listed(l.pending_candidates().lost_candidate, {17, 0, 9}));
  EXPECT_TRUE(l.is_candidate({16, 0, 9}));
  // The robot's own cell and M_s voxels never count as air.
  EXPECT_TRUE(l.is_candidate({0, 0, 9}));
  for (int i = 0; i < l.config().n_exit; ++i) l.update_mode(false, 100.0, false);
  ASSERT_EQ(l.mode(), TraversabilityMode::Geometric);
  for (int i = 0; i <= 19; ++i) EXPECT_TRUE(l.is_candidate({i, 0, 9})) << i;
  // The paper's exclusive rule ignores occupancy: update_support does nothing.
  TraversabilityLayer paper(testing::paper_rule(), map.geometry());
  paper.update_geometric(map, std::vector<Vec3f>{Vec3f(1.025f, 0.025f, 1.0f)}, Vec3(0.025, 0.025, 0.5));
  paper.update_support(map.mark_free(std::vector<VoxelIndex>{{18, 0, 9}}));
  EXPECT_TRUE(paper.is_candidate({18, 0, 9}));
}

TEST(Proprioception, RefusedSupportLeavesTheCandidatesForGood) {
  // A ray marks cells 0..19 of layer 9 in M_g; the robot could not get onto
  // cells 7 and 8 (the map held a sliver of an edge there). They leave M_m,
  // and neither a new frame, the footprint, nor a mode switch brings them back.
  VoxelMap map;
  TraversabilityLayer l(TraversabilityConfig{}, map.geometry());
  const std::vector<Vec3f> hit{Vec3f(1.025f, 0.025f, 1.0f)};
  const Vec3 feet(0.025, 0.025, 0.5);
  l.update_geometric(map, hit, feet);
  ASSERT_TRUE(l.is_candidate({7, 0, 9}));
  (void)l.pending_candidates();
  const std::vector<VoxelIndex> refused{{7, 0, 9}, {8, 0, 9}};
  const TraversabilityUpdate& up = l.refuse_support(refused);
  EXPECT_TRUE(listed(up.lost_candidate, {7, 0, 9}));
  EXPECT_TRUE(listed(up.lost_candidate, {8, 0, 9}));
  EXPECT_TRUE(l.is_refused({8, 0, 9}));
  EXPECT_FALSE(l.is_candidate({7, 0, 9}));
  EXPECT_FALSE(l.is_candidate({8, 0, 9}));
  EXPECT_TRUE(l.is_candidate({6, 0, 9}));
  EXPECT_TRUE(l.is_candidate({9, 0, 9}));
  l.update_geometric(map, hit, Vec3(0.075, 0.025, 0.5));  // a later frame casts the same ray
  l.mark_footprint(Vec3(0.375, 0.025, 0.5), 0.15);        // the robot stands next to them
  EXPECT_FALSE(l.is_candidate({7, 0, 9}));
  EXPECT_FALSE(l.is_candidate({8, 0, 9}));
  EXPECT_TRUE(l.is_candidate({5, 0, 9})) << "the footprint still adds the others";
  l.update_mode(false, 1.0, true);  // g -> s (the union keeps M_g)
  EXPECT_FALSE(l.is_candidate({7, 0, 9}));
  for (int i = 0; i < l.config().n_exit; ++i) l.update_mode(false, 100.0, false);
  ASSERT_EQ(l.mode(), TraversabilityMode::Geometric);
  EXPECT_FALSE(l.is_candidate({8, 0, 9}));
  EXPECT_TRUE(l.is_candidate({9, 0, 9}));
}

TEST(Proprioception, CandidatesAheadAreTheFirstColumnPastTheFeet) {
  // Candidates on layer 9 (cells 0..19 along +x) and one a riser lower at
  // cell 3 of row 1; the feet stand in cell 1 near its +x face.
  VoxelMap map;
  TraversabilityLayer l(TraversabilityConfig{}, map.geometry());
  l.update_geometric(map, std::vector<Vec3f>{Vec3f(1.025f, 0.025f, 1.0f)}, Vec3(0.025, 0.025, 0.5));
  l.mark_footprint(Vec3(0.175, 0.075, 0.35), 0.0);  // cell (3, 1), layer 6
  std::vector<VoxelIndex> ahead;
  l.candidates_ahead(Vec3(0.095, 0.025, 0.5), 0.0, ahead);
  EXPECT_EQ(ahead, (std::vector<VoxelIndex>{{2, 0, 9}})) << "the next column along +x, not the feet's own";
  l.candidates_ahead(Vec3(0.055, 0.025, 0.5), std::numbers::pi, ahead);
  EXPECT_EQ(ahead, (std::vector<VoxelIndex>{{0, 0, 9}}));
  // Diagonally toward (3, 1): the first column past (1, 0) is (2, 1) with
  // nothing, so nothing is refused there.
  l.candidates_ahead(Vec3(0.095, 0.045, 0.5), std::numbers::pi / 4, ahead);
  EXPECT_TRUE(ahead.empty());
  // Within the climb: layer 6 is 3 voxels (0.15 m) below layer 9.
  l.candidates_ahead(Vec3(0.145, 0.075, 0.5), 0.0, ahead);
  EXPECT_EQ(ahead, (std::vector<VoxelIndex>{{3, 1, 6}}));
}

TEST(TraversabilityMode, StaticModeIgnoresHysteresisUntilSetMode) {
  TwoSourceLayer t;
  TraversabilityLayer& l = t.layer;
  l.set_mode(TraversabilityMode::Static);
  EXPECT_FALSE(l.is_candidate(t.g));
  EXPECT_FALSE(l.is_candidate(t.s));
  for (int i = 0; i < 5; ++i) l.update_mode(true, 0.0, true);
  EXPECT_EQ(l.mode(), TraversabilityMode::Static);
  l.set_mode(TraversabilityMode::Geometric);
  EXPECT_TRUE(l.is_candidate(t.g));
}

TEST(TraversabilityMode, CandidateChangesAccumulateUntilApplyInflation) {
  TwoSourceLayer t;
  TraversabilityLayer& l = t.layer;
  const size_t after_setup = l.pending_candidates().became_candidate.size();
  ASSERT_GT(after_setup, 0u);       // the M_g ray cells
  l.update_mode(false, 0.0, true);  // g -> s
  l.update_mode(false, 10.0, false);
  EXPECT_GE(l.pending_candidates().became_candidate.size(), after_setup + 1);
  EXPECT_TRUE(listed(l.pending_candidates().lost_candidate, t.g));
  IncrementalInflator inflator(InflatorConfig{}, t.map.geometry());
  const InflationUpdate none;
  const TraversableUpdate& trav = l.apply_inflation(inflator, l.pending_candidates(), none);
  EXPECT_TRUE(l.pending_candidates().empty()) << "apply_inflation consumes the changes";
  EXPECT_TRUE(l.is_traversable(t.s));
  EXPECT_FALSE(l.is_traversable(t.g));
  EXPECT_TRUE(listed(trav.became_traversable, t.s));
  EXPECT_FALSE(listed(trav.became_traversable, t.g)) << "g became and lost candidacy before apply";
}

// ---------------------------------------------------------------- M_trav (Eq. 1)

/// Reference M_trav: candidate and not inflated, over every flagged voxel.
void expect_matches_reference(const TraversabilityLayer& layer, const IncrementalInflator& inflator) {
  layer.for_each_flagged([&](const VoxelIndex& v, uint8_t f) {
    const bool want = (f & TraversabilityLayer::kCandidate) && !inflator.is_inflated(v);
    ASSERT_EQ(bool(f & TraversabilityLayer::kTraversable), want) << v.x << "," << v.y << "," << v.z;
  });
}

TEST(TraversableSet, IncrementalPipelineRemovesInflatedVoxels) {
  // Per frame: occupancy -> M_g -> O_inf (Eqs. 2-3) -> M_trav (Eq. 1).
  const BoxWorld w = sim::room_with_table();
  VoxelMap map;
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  IncrementalInflator inflator(InflatorConfig{}, map.geometry());
  const CameraIntrinsics K = camera();
  size_t added = 0;
  for (double yaw : {0.0, M_PI / 2, M_PI, -M_PI / 2}) {
    const Pose T = camera_pose(w.start + Vec3(0, 0, kCameraHeight), yaw, kPitchDown);
    const std::vector<float> depth = w.render_depth(K, T, map.config().max_range_m);
    const OccupancyUpdate& occ = map.integrate_depth({depth.data(), K.width, K.height}, K, T);
    const TraversabilityUpdate& cand = layer.update_geometric(map, map.last_points_world(), w.start);
    const InflationUpdate& inf = inflator.update(map, layer, occ, cand);
    const TraversableUpdate& trav = layer.apply_inflation(inflator, cand, inf);
    added += trav.became_traversable.size();
    for (const VoxelIndex& v : trav.became_traversable) EXPECT_TRUE(trav.updated.contains(v));
    EXPECT_TRUE(layer.pending_candidates().empty());
    expect_matches_reference(layer, inflator);
  }
  EXPECT_GT(added, 5000u);
  // The robot's floor is traversable; the floor under the table and next to
  // the walls are not (the room's not_traversable probes).
  EXPECT_TRUE(layer.is_traversable(map.geometry().index_of(Vec3(w.start - Vec3(0, 0, 1e-3)))));
  for (const sim::Probe& p : w.not_traversable) {
    const VoxelIndex v = map.geometry().index_of(Vec3(p.point - Vec3(0, 0, 1e-3)));
    EXPECT_FALSE(layer.is_traversable(v)) << p.what;
  }
  // No traversable voxel under the table top at all.
  for (int j = -8; j <= 7; ++j)
    for (int i = 8; i <= 31; ++i) EXPECT_FALSE(layer.is_traversable({i, j, -1})) << i << "," << j;
}

TEST(TraversableSet, StaticLabellingThroughInflation) {
  // Static mode on a rasterised stair: treads stay traversable after
  // inflation (they are candidates, so never sources), the floor by the side
  // walls of the flight is removed.
  const BoxWorld w = sim::straight_stair();
  VoxelMap map;
  const OccupancyUpdate& occ = map.mark_occupied(w.rasterize(map.geometry()));
  const std::vector<VoxelIndex> occupied(occ.became_occupied.begin(), occ.became_occupied.end());
  TraversabilityLayer layer(TraversabilityConfig{}, map.geometry());
  IncrementalInflator inflator(InflatorConfig{}, map.geometry());
  const std::vector<Vec3> seeds{w.start};
  const TraversabilityUpdate& cand = layer.label_static(map, seeds);
  OccupancyUpdate all;
  all.became_occupied = occupied;
  const InflationUpdate& inf = inflator.update(map, layer, all, cand);
  layer.apply_inflation(inflator, cand, inf);
  expect_matches_reference(layer, inflator);
  for (const sim::Probe& p : w.tread_tops) {
    const VoxelIndex top = map.geometry().index_of(Vec3(p.point - Vec3(0, 0, 1e-3)));
    const VoxelIndex v = map.is_occupied(top) ? top : VoxelIndex{top.x, top.y, top.z - 1};
    EXPECT_TRUE(layer.is_traversable(v)) << p.what;
  }
  // Tread 3 (top 0.51 m) next to the flight's side wall (y = 0.475 m, 2.5 cm
  // from it): a candidate, but inflated by the wall above it.
  const VoxelIndex edge = map.geometry().index_of(Vec3(0.7, 0.475, 0.51 - 0.05));
  ASSERT_TRUE(map.is_occupied(edge));
  ASSERT_FALSE(map.is_occupied({edge.x, edge.y, edge.z + 1}));
  EXPECT_TRUE(layer.is_candidate(edge));
  EXPECT_FALSE(layer.is_traversable(edge));
  // The open edge of the ground floor (no wall within the robot radius) stays.
  const VoxelIndex open_edge = map.geometry().index_of(Vec3(-1.0, 1.475, -1e-3));
  EXPECT_TRUE(layer.is_traversable(open_edge));
}

}  // namespace
}  // namespace travexplorer
