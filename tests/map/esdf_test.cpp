#include "travexplorer/map/esdf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <unordered_set>
#include <vector>

namespace travexplorer {
namespace {

constexpr double kRes = 0.05;

InflatorConfig small_kernel() {  // a plus-shaped disc (r_xy = 1 voxel) on the source's layer and the one below
  InflatorConfig c;
  c.radius_xy_m = 0.05;
  c.min_height_m = 0.0;
  c.max_height_m = 0.05;
  return c;
}

EsdfConfig cap(double m) {
  EsdfConfig c;
  c.max_distance_m = m;
  return c;
}

// Brute force: for every inflated voxel in `obstacle_box`, the squared voxel
// distance to every voxel of `query`, min'd; then capped.
class BruteForce {
 public:
  BruteForce(const IndexBox& query, double max_distance_m)
      : query_(query), max_m_(max_distance_m), nx_(query.max.x - query.min.x + 1), ny_(query.max.y - query.min.y + 1) {
    best_.resize(size_t(query.volume()));
  }
  void compute(const IncrementalInflator& inflator, const IndexBox& obstacle_box) {
    std::fill(best_.begin(), best_.end(), INT64_MAX);
    const int32_t R = int32_t(std::ceil(max_m_ / kRes)) + 1;
    obstacle_box.for_each([&](const VoxelIndex& o) {
      if (!inflator.is_inflated(o)) return;
      for (int dz = -R; dz <= R; ++dz)
        for (int dy = -R; dy <= R; ++dy)
          for (int dx = -R; dx <= R; ++dx) {
            const VoxelIndex v{o.x + dx, o.y + dy, o.z + dz};
            if (!query_.contains(v)) continue;
            int64_t& b = best_[index(v)];
            b = std::min<int64_t>(b, int64_t(dx) * dx + int64_t(dy) * dy + int64_t(dz) * dz);
          }
    });
  }
  /// Capped distance in metres (Euclidean between voxel centres).
  [[nodiscard]] double distance_m(const VoxelIndex& v) const {
    const int64_t b = best_[index(v)];
    if (b == INT64_MAX) return max_m_;
    return std::min(max_m_, std::sqrt(double(b)) * kRes);
  }

 private:
  [[nodiscard]] size_t index(const VoxelIndex& v) const {
    return (size_t(v.z - query_.min.z) * ny_ + (v.y - query_.min.y)) * nx_ + (v.x - query_.min.x);
  }
  IndexBox query_;
  double max_m_;
  int nx_, ny_;
  std::vector<int64_t> best_;
};

TEST(EsdfConfig, DefaultsAreValidAndBadValuesNamed) {
  EXPECT_FALSE(EsdfConfig{}.validate(kRes).has_value());
  EXPECT_EQ(EsdfConfig{}.max_distance_m, 1.0);
  for (double bad : {0.0, -1.0, 0.01, std::nan(""), 100.0}) {
    const Validation v = cap(bad).validate(kRes);
    ASSERT_TRUE(v.has_value()) << bad;
    EXPECT_EQ(v->field, "Esdf.max_distance_m");
  }
  EXPECT_THROW(Esdf(cap(0.01), GridGeometry(kRes)), ConfigError);
  const Esdf esdf(EsdfConfig{}, GridGeometry(kRes));
  EXPECT_EQ(esdf.cap_squared_voxels(), 400);
  EXPECT_EQ(esdf.cap_voxels(), 20);
}

TEST(Esdf, SafetyPenaltyFormula) {
  EXPECT_DOUBLE_EQ(safety_penalty(0.0, 0.5), 1.0);
  EXPECT_DOUBLE_EQ(safety_penalty(0.125, 0.5), 0.75);
  EXPECT_DOUBLE_EQ(safety_penalty(0.25, 0.5), 0.5);
  EXPECT_DOUBLE_EQ(safety_penalty(0.5, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(safety_penalty(0.9, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(safety_penalty(1.0, 2.0), 0.5);
}

TEST(Esdf, EmptyMapReadsAsCap) {
  const Esdf esdf(EsdfConfig{}, GridGeometry(kRes));
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{3, -4, 5}), 1.0);
  Vec3 g;
  EXPECT_DOUBLE_EQ(esdf.distance_m(Vec3(0.3, 0.1, -2.0), &g), 1.0);
  EXPECT_EQ(g, Vec3::Zero());
}

TEST(Esdf, AnalyticDistancesToOneSource) {
  const GridGeometry g(kRes);
  IncrementalInflator inflator(small_kernel(), g);
  const std::vector<VoxelIndex> sources{{0, 0, 0}};
  Esdf esdf(EsdfConfig{}, g);
  esdf.update(inflator, inflator.inflate_full(sources));
  // O_inf = the plus {(0,0), (+-1,0), (0,+-1)} on layers z = 0 and -1.
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{1, 0, 0}), 0.0);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{0, 0, 5}), 0.25);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{5, 0, 0}), 0.20);                          // to (1,0,0)
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{4, 4, 0}), std::sqrt(9.0 + 16.0) * kRes);  // to (1,0,0)
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{0, 0, -7}), 0.30);                         // to (0,0,-1)
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{30, 0, 0}), 1.0);                          // capped
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{21, 0, 0}), 1.0);                          // exactly 20 voxels: the cap
  EXPECT_NEAR(esdf.distance_m(VoxelIndex{20, 1, 0}), std::sqrt(19.0 * 19 + 1) * kRes, 1e-12);
  // Removing the source clears everything it caused.
  const std::vector<VoxelIndex> none;
  esdf.update(inflator, inflator.inflate_full(none));
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{1, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(esdf.distance_m(VoxelIndex{5, 0, 0}), 1.0);
}

struct EsdfCase {
  double cap_m;
  int universe;  // voxels per side of the box where sources flip
  int initial;   // sources at the start
  int per_step;  // source flips per step
  int steps;
  uint32_t seed;
};

void PrintTo(const EsdfCase& c, std::ostream* os) {
  *os << "cap " << c.cap_m << " m, " << c.steps << " steps, seed " << c.seed;
}

class EsdfRandom : public ::testing::TestWithParam<EsdfCase> {};

// Random source flips drive the inflator; after every step the incrementally
// updated ESDF equals the brute-force capped distance on every voxel of a box
// that covers everything within the cap, and every changed voxel is reported.
TEST_P(EsdfRandom, IncrementalEqualsBruteForce) {
  const EsdfCase ec = GetParam();
  const GridGeometry g(kRes);
  IncrementalInflator inflator(small_kernel(), g);
  Esdf esdf(cap(ec.cap_m), g);
  std::mt19937 rng(ec.seed);
  const int n = ec.universe;
  const IndexBox universe{{0, 0, 0}, {n - 1, n - 1, n - 1}};
  const IndexBox obstacle_box = universe.expanded(2, 2, 2);
  const int32_t R = esdf.cap_voxels();
  const IndexBox query = obstacle_box.expanded(R + 2, R + 2, R + 2);
  BruteForce brute(query, ec.cap_m);
  std::unordered_set<VoxelIndex> sources;
  std::vector<VoxelIndex> flipped, before;
  std::vector<double> previous(size_t(query.volume()), ec.cap_m);
  for (int step = 0; step < ec.steps; ++step) {
    flipped.clear();
    const int flips = step == 0 ? ec.initial : 1 + int(rng() % ec.per_step);
    for (int i = 0; i < flips; ++i) {
      const VoxelIndex v{int(rng() % n), int(rng() % n), int(rng() % n)};
      if (!sources.erase(v)) sources.insert(v);
      flipped.push_back(v);
    }
    const InflationUpdate& inflation =
        inflator.update({flipped}, [&](const VoxelIndex& v) { return sources.count(v) > 0; });
    const EsdfUpdate& up = esdf.update(inflator, inflation);
    std::unordered_set<VoxelIndex> changed(up.changed.begin(), up.changed.end());

    brute.compute(inflator, obstacle_box);
    size_t mismatches = 0, unreported = 0, i = 0;
    query.for_each([&](const VoxelIndex& v) {
      const double d = esdf.distance_m(v);
      mismatches += std::abs(d - brute.distance_m(v)) > 1e-12;
      if (d != previous[i]) unreported += !changed.count(v) || !up.updated.contains(v);
      previous[i++] = d;
    });
    ASSERT_EQ(mismatches, 0u) << "step " << step;
    ASSERT_EQ(unreported, 0u) << "step " << step;
  }
}

std::string esdf_case_name(const ::testing::TestParamInfo<EsdfCase>& info) {
  const char* names[] = {"Cap020", "Cap035", "Cap100"};
  return names[info.index];
}

INSTANTIATE_TEST_SUITE_P(Caps, EsdfRandom,
                         ::testing::Values(EsdfCase{0.2, 16, 60, 6, 300, 11u}, EsdfCase{0.35, 14, 30, 4, 150, 12u},
                                           EsdfCase{1.0, 24, 12, 3, 30, 13u}),
                         esdf_case_name);

// compute_full on a box larger than one tile (96 voxels) equals brute force.
TEST(Esdf, ComputeFullMatchesBruteForceAcrossTiles) {
  const GridGeometry g(kRes);
  IncrementalInflator inflator(small_kernel(), g);
  std::vector<VoxelIndex> sources;
  std::mt19937 rng(5);
  for (int x = 0; x < 230; x += 1 + int(rng() % 9)) sources.push_back({x, int(rng() % 6), int(rng() % 6)});
  inflator.inflate_full(sources);
  const EsdfConfig config = cap(0.3);
  Esdf full(config, g), incremental(config, g);
  const IndexBox obstacle_box{{-2, -2, -2}, {232, 8, 8}};
  const IndexBox query = obstacle_box.expanded(8, 8, 8);
  full.compute_full(inflator, query);
  incremental.update(inflator, inflator.last_update());
  BruteForce brute(query, config.max_distance_m);
  brute.compute(inflator, obstacle_box);
  size_t mismatches = 0;
  query.for_each([&](const VoxelIndex& v) {
    mismatches += std::abs(full.distance_m(v) - brute.distance_m(v)) > 1e-12;
    mismatches += std::abs(incremental.distance_m(v) - brute.distance_m(v)) > 1e-12;
  });
  EXPECT_EQ(mismatches, 0u);
  EXPECT_GT(full.last_update().recomputed.max.x - full.last_update().recomputed.min.x, 96);
  // 2 bytes per allocated voxel plus block headers and the table.
  EXPECT_LT(double(full.memory_bytes()) / double(full.num_allocated_voxels()), 2.2);
}

// The trilinear interpolant: equals the voxel value at voxel centres, and its
// analytic gradient matches central finite differences inside a cell.
TEST(Esdf, InterpolationGradientMatchesFiniteDifferences) {
  const GridGeometry g(kRes);
  IncrementalInflator inflator(InflatorConfig{}, g);
  std::vector<VoxelIndex> wall;
  for (int y = -10; y <= 10; ++y)
    for (int z = 0; z < 30; ++z) wall.push_back({0, y, z});
  inflator.inflate_full(wall);
  Esdf esdf(EsdfConfig{}, g);
  esdf.update(inflator, inflator.last_update());
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  int nontrivial = 0;
  for (int i = 0; i < 500; ++i) {
    // A random cell near the wall, a random point inside it away from faces.
    const Vec3 cell(int(rng() % 40) - 20, int(rng() % 40) - 20, int(rng() % 40) - 20);
    const Vec3 t(0.05 + 0.9 * uni(rng), 0.05 + 0.9 * uni(rng), 0.05 + 0.9 * uni(rng));
    const Vec3 p = (cell + Vec3::Constant(0.5) + t) * kRes;
    Vec3 grad;
    const double d = esdf.distance_m(p, &grad);
    EXPECT_GE(d, 0.0);
    EXPECT_LE(d, 1.0);
    const double h = 1e-6;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = h;
      const double fd = (esdf.distance_m(Vec3(p + e)) - esdf.distance_m(Vec3(p - e))) / (2 * h);
      EXPECT_NEAR(grad[a], fd, 1e-6) << "axis " << a << " at " << p.transpose();
    }
    nontrivial += grad.norm() > 0.1;
  }
  EXPECT_GT(nontrivial, 200);
  for (const VoxelIndex v : {VoxelIndex{3, 2, 1}, VoxelIndex{-7, 0, 4}, VoxelIndex{12, -3, -2}})
    EXPECT_NEAR(esdf.distance_m(g.center_of(v)), esdf.distance_m(v), 1e-12);
  // Away from the wall (+x) the distance grows with x: the gradient points away.
  Vec3 grad;
  (void)esdf.distance_m(Vec3(0.33, 0.01, 0.51), &grad);
  EXPECT_GT(grad.x(), 0.5);
}

}  // namespace
}  // namespace travexplorer
