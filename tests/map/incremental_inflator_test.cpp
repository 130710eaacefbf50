#include "travexplorer/map/incremental_inflator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <unordered_set>
#include <vector>

#include "travexplorer/sim/box_world.hpp"

namespace travexplorer {
namespace {

constexpr double kRes = 0.05;

// N_inf straight from the definition of Sec. III-B (independent of
// InflationKernel): a disc (dx^2 + dy^2) r^2 <= r_xy^2 and a downward range
// min_height <= dz r <= max_height.
std::vector<VoxelIndex> kernel_offsets(const InflatorConfig& c, double r) {
  std::vector<VoxelIndex> out;
  for (int dz = 0; dz * r <= c.max_height_m * (1 + 1e-9); ++dz) {
    if (dz * r < c.min_height_m * (1 - 1e-9)) continue;
    for (int dy = -20; dy <= 20; ++dy)
      for (int dx = -20; dx <= 20; ++dx)
        if ((dx * dx + dy * dy) * r * r <= c.radius_xy_m * c.radius_xy_m * (1 + 1e-9)) out.push_back({dx, dy, -dz});
  }
  return out;
}

// Dense brute-force O_inf over a box: every source marks its whole kernel.
class DenseOracle {
 public:
  DenseOracle(const IndexBox& box, const InflatorConfig& c) : box_(box), offsets_(kernel_offsets(c, kRes)) {
    nx_ = box.max.x - box.min.x + 1;
    ny_ = box.max.y - box.min.y + 1;
    nz_ = box.max.z - box.min.z + 1;
    inflated_.assign(size_t(nx_) * ny_ * nz_, 0);
  }
  void compute(const std::vector<VoxelIndex>& sources) {
    std::fill(inflated_.begin(), inflated_.end(), 0);
    for (const VoxelIndex& s : sources)
      for (const VoxelIndex& d : offsets_) {
        const VoxelIndex v = s + d;
        ASSERT_TRUE(box_.contains(v)) << "oracle box too small";
        inflated_[index(v)] = 1;
      }
  }
  [[nodiscard]] bool inflated(const VoxelIndex& v) const { return box_.contains(v) && inflated_[index(v)]; }
  [[nodiscard]] const IndexBox& box() const { return box_; }

 private:
  [[nodiscard]] size_t index(const VoxelIndex& v) const {
    return (size_t(v.z - box_.min.z) * ny_ + (v.y - box_.min.y)) * nx_ + (v.x - box_.min.x);
  }
  IndexBox box_;
  std::vector<VoxelIndex> offsets_;
  int nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<uint8_t> inflated_;
};

// A boolean per voxel of a box.
class DenseMask {
 public:
  explicit DenseMask(const IndexBox& box)
      : box_(box), nx_(box.max.x - box.min.x + 1), ny_(box.max.y - box.min.y + 1), bits_(size_t(box.volume()), 0) {}
  void clear() { std::fill(bits_.begin(), bits_.end(), 0); }
  void set(const VoxelIndex& v) {
    if (box_.contains(v)) bits_[index(v)] = 1;
  }
  [[nodiscard]] bool get(const VoxelIndex& v) const { return box_.contains(v) && bits_[index(v)]; }

 private:
  [[nodiscard]] size_t index(const VoxelIndex& v) const {
    return (size_t(v.z - box_.min.z) * ny_ + (v.y - box_.min.y)) * nx_ + (v.x - box_.min.x);
  }
  IndexBox box_;
  int nx_, ny_;
  std::vector<uint8_t> bits_;
};

IndexBox box_of(std::span<const VoxelIndex> vs) {
  IndexBox b;
  for (const VoxelIndex& v : vs) b.extend(v);
  return b;
}

// Support candidates of a rasterized world: the top voxel of each column run
// with `headroom` free voxels above it, optionally only at one z level.
std::vector<VoxelIndex> support_candidates(const std::vector<VoxelIndex>& occupied, int headroom,
                                           int only_z = INT32_MIN) {
  std::unordered_set<VoxelIndex> occ(occupied.begin(), occupied.end());
  std::vector<VoxelIndex> out;
  for (const VoxelIndex& v : occupied) {
    if (only_z != INT32_MIN && v.z != only_z) continue;
    bool free_above = true;
    for (int dz = 1; dz <= headroom && free_above; ++dz) free_above = !occ.count({v.x, v.y, v.z + dz});
    if (free_above) out.push_back(v);
  }
  return out;
}

std::vector<VoxelIndex> minus(const std::vector<VoxelIndex>& a, const std::vector<VoxelIndex>& b) {
  std::unordered_set<VoxelIndex> sb(b.begin(), b.end());
  std::vector<VoxelIndex> out;
  for (const VoxelIndex& v : a)
    if (!sb.count(v)) out.push_back(v);
  return out;
}

// Inflates `sources` both ways (full reference and one incremental update from
// empty), checks they agree with each other and with the oracle, and returns
// the full one.
IncrementalInflator inflate_checked(const std::vector<VoxelIndex>& sources, const InflatorConfig& c = {}) {
  const GridGeometry g(kRes);
  IncrementalInflator full(c, g), inc(c, g);
  full.inflate_full(sources);
  std::unordered_set<VoxelIndex> set(sources.begin(), sources.end());
  inc.update({sources}, [&](const VoxelIndex& v) { return set.count(v) > 0; });
  const IndexBox box = box_of(sources).expanded(8, 8, 20);
  DenseOracle oracle(box, c);
  oracle.compute(sources);
  size_t mismatches = 0;
  box.for_each([&](const VoxelIndex& v) {
    mismatches += full.is_inflated(v) != oracle.inflated(v);
    mismatches += inc.is_inflated(v) != oracle.inflated(v);
  });
  EXPECT_EQ(mismatches, 0u);
  return full;
}

TEST(InflatorConfig, DefaultsAreValid) {
  EXPECT_FALSE(InflatorConfig{}.validate(kRes).has_value());
  const InflationKernel k = InflationKernel::from(InflatorConfig{}, kRes);
  EXPECT_EQ(k.radius, 3);
  EXPECT_EQ(k.dz_min, 5);   // 0.25 m: a 0.2 m climb never inflates the tread below
  EXPECT_EQ(k.dz_max, 17);  // 0.88 m: the robot's height
  EXPECT_EQ(k.disc_size(), 37);
  EXPECT_EQ(k.num_layers(), 13);
  EXPECT_EQ(size_t(k.disc_size() * k.num_layers()), kernel_offsets(InflatorConfig{}, kRes).size());
}

TEST(InflatorConfig, RejectsBadFieldsByName) {
  auto field = [](const InflatorConfig& c) {
    const Validation v = c.validate(kRes);
    return v ? v->field : std::string();
  };
  InflatorConfig c;
  c.radius_xy_m = 0.01;
  EXPECT_EQ(field(c), "IncrementalInflator.radius_xy_m");
  EXPECT_NE(c.validate(kRes)->what().find("got 0.01"), std::string::npos);
  c = {};
  c.radius_xy_m = std::nan("");
  EXPECT_EQ(field(c), "IncrementalInflator.radius_xy_m");
  c = {};
  c.min_height_m = -0.1;
  EXPECT_EQ(field(c), "IncrementalInflator.min_height_m");
  c = {};
  c.min_height_m = 0.9;
  EXPECT_EQ(field(c), "IncrementalInflator.min_height_m");
  c = {};
  c.min_height_m = c.max_height_m;
  EXPECT_EQ(field(c), "IncrementalInflator.min_height_m");
  c = {};
  c.max_height_m = std::nan("");
  EXPECT_EQ(field(c), "IncrementalInflator.max_height_m");
  c = {};
  c.max_height_m = -1.0;
  EXPECT_EQ(field(c), "IncrementalInflator.max_height_m");
  c = {};
  c.min_height_m = 0.26;  // no whole layer between 0.26 and 0.29 at 0.05 m
  c.max_height_m = 0.29;
  EXPECT_EQ(field(c), "IncrementalInflator.max_height_m");
  c = {};
  c.radius_xy_m = 0.01;
  try {
    IncrementalInflator inflator(c, GridGeometry(kRes));
    FAIL() << "constructor accepted radius_xy_m < resolution";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "IncrementalInflator.radius_xy_m");
  }
}

// A wall: one column of sources from the floor to 2.5 m on a floor of
// candidates. The floor support voxels (k = -1) within r_xy are inflated --
// exactly the disc -- and nothing is inflated above the wall top minus
// min_height (the kernel points down only).
TEST(IncrementalInflator, WallInflatesExactDiscBelowNothingAbove) {
  std::vector<VoxelIndex> wall;
  for (int z = 0; z < 50; ++z) wall.push_back({0, 0, z});  // 0 .. 2.5 m
  const IncrementalInflator inflator = inflate_checked(wall);
  const double r_xy = InflatorConfig{}.radius_xy_m;
  int floor_inflated = 0;
  for (int y = -10; y <= 10; ++y)
    for (int x = -10; x <= 10; ++x) {
      const bool in_disc = (x * x + y * y) * kRes * kRes <= r_xy * r_xy;
      EXPECT_EQ(inflator.is_inflated({x, y, -1}), in_disc) << x << "," << y;
      floor_inflated += inflator.is_inflated({x, y, -1});
      for (int z = -30; z <= 70; ++z) {
        // Wall top voxel 49; inflated layers: 49 - 17 .. 49 - 5 below the top
        // and 0 - 17 .. 0 - 5 below the bottom, i.e. z in [-17, 44].
        const bool expected = in_disc && z >= -17 && z <= 44;
        ASSERT_EQ(inflator.is_inflated({x, y, z}), expected) << x << "," << y << "," << z;
      }
    }
  EXPECT_EQ(floor_inflated, 37);
  for (int z = 45; z <= 70; ++z) EXPECT_FALSE(inflator.is_inflated({0, 0, z})) << "upward at z=" << z;
}

// Steps: the riser of a 0.17 m step (climbable) must not inflate the floor in
// front of it; a 0.30 m step does, within r_xy of its edge.
TEST(IncrementalInflator, RiserDoesNotInflateTreadBelow) {
  for (const double step_m : {0.17, 0.30}) {
    sim::BoxWorld w;
    w.add({-1.0, -0.5, -0.05}, {0.0, 0.5, 0.0}, "floor");
    w.add({0.0, -0.5, -0.05}, {1.0, 0.5, step_m}, "stairs");
    const std::vector<VoxelIndex> occ = w.rasterize(GridGeometry(kRes));
    const std::vector<VoxelIndex> cand = support_candidates(occ, 17);
    const IncrementalInflator inflator = inflate_checked(minus(occ, cand));
    const int top = int(std::floor(step_m / kRes - 0.5));  // the tread's support voxel
    for (int y = -6; y < 6; ++y) {                         // away from the side edges
      for (int x = -20; x < 0; ++x) {
        const bool near = x >= -3;  // within r_xy of the step edge
        const bool expected = step_m > 0.25 && near;
        EXPECT_EQ(inflator.is_inflated({x, y, -1}), expected) << step_m << ": floor x=" << x << " y=" << y;
      }
      for (int x = 0; x < 20; ++x) EXPECT_FALSE(inflator.is_inflated({x, y, top})) << "tread x=" << x;
    }
  }
}

// A table top at 0.75 m (< robot height) inflates the floor below it and
// within r_xy around it; open floor stays free.
TEST(IncrementalInflator, TableTopInflatesFloorBelow) {
  const sim::BoxWorld w = sim::room_with_table();
  const GridGeometry g(kRes);
  const std::vector<VoxelIndex> occ = w.rasterize(g);
  const std::vector<VoxelIndex> cand = support_candidates(occ, 17, -1);  // floor level only
  const IncrementalInflator inflator = inflate_checked(minus(occ, cand));
  auto support = [&](const Vec3& p) { return g.index_of(Vec3(p - Vec3(0, 0, 1e-3))); };
  // Every floor support voxel under the top (x in [0.4, 1.6], y in [-0.4, 0.4]).
  int under = 0;
  for (int x = 8; x < 32; ++x)
    for (int y = -8; y < 8; ++y) {
      EXPECT_TRUE(inflator.is_inflated({x, y, -1})) << x << "," << y;
      ++under;
    }
  EXPECT_EQ(under, 24 * 16);
  EXPECT_TRUE(inflator.is_inflated(support({1.0, 0.0, 0.0})));
  // The top spans y voxels -8..7: r_xy = 3.6 voxels reaches y = 10, not 11.
  EXPECT_TRUE(inflator.is_inflated({20, 10, -1}));
  EXPECT_FALSE(inflator.is_inflated({20, 11, -1}));
  EXPECT_TRUE(inflator.is_inflated({20, -11, -1}));
  EXPECT_FALSE(inflator.is_inflated({20, -12, -1}));
  EXPECT_TRUE(inflator.is_inflated(support({2.4, 0.0, 0.0})));  // next to the wall
  EXPECT_FALSE(inflator.is_inflated(support(w.start)));
  for (const sim::Probe& p : w.not_traversable)
    if (p.what != "table top") {
      EXPECT_TRUE(inflator.is_inflated(support(p.point))) << p.what;
    }
  // The same table at 0.95 m (above the robot) leaves the floor free.
  sim::BoxWorld high;
  high.add({-1.0, -1.0, -0.05}, {1.0, 1.0, 0.0}, "floor");
  high.add({-0.5, -0.5, 0.91}, {0.5, 0.5, 0.95}, "table");
  const std::vector<VoxelIndex> occ_high = high.rasterize(g);
  const IncrementalInflator high_inflator = inflate_checked(minus(occ_high, support_candidates(occ_high, 17, -1)));
  EXPECT_FALSE(high_inflator.is_inflated(support({0.0, 0.0, 0.0})));
}

// Every tread of a straight stair keeps its support voxels un-inflated when
// the tread tops are candidates: risers (0.17 m) are climbable and the next
// riser up is a full tread away.
TEST(IncrementalInflator, StraightStairTreadsStayUninflated) {
  const sim::BoxWorld w = sim::straight_stair(10);
  const GridGeometry g(kRes);
  const std::vector<VoxelIndex> occ = w.rasterize(g);
  const std::vector<VoxelIndex> cand = support_candidates(occ, 17);
  const IncrementalInflator inflator = inflate_checked(minus(occ, cand));
  std::unordered_set<VoxelIndex> cand_set(cand.begin(), cand.end());
  ASSERT_EQ(w.tread_tops.size(), 10u);
  std::unordered_set<VoxelIndex> occ_set(occ.begin(), occ.end());
  for (const sim::Probe& t : w.tread_tops) {
    // The tread's support voxel: the top occupied voxel of the probe's column
    // (tread tops at multiples of 0.17 m are not voxel-aligned).
    VoxelIndex v = g.index_of(Vec3(t.point - Vec3(0, 0, 1e-3)));
    while (!occ_set.count(v) && v.z > -10) --v.z;
    EXPECT_TRUE(cand_set.count(v)) << t.what;
    EXPECT_FALSE(inflator.is_inflated(v)) << t.what;
  }
  // All tread support voxels farther than r_xy from the side walls (|y| < 0.5).
  int checked = 0;
  for (const VoxelIndex& v : cand) {
    const Vec3 c = g.center_of(v);
    if (c.x() < 0.0 || c.x() > 10 * sim::kTread || std::abs(c.y()) > 0.5 - 0.18 - 0.05) continue;
    EXPECT_FALSE(inflator.is_inflated(v)) << v.x << "," << v.y << "," << v.z;
    ++checked;
  }
  EXPECT_GT(checked, 10 * 5 * 5);
  // ... while the side walls do inflate the tread edges next to them.
  VoxelIndex edge = g.index_of(Vec3(w.tread_tops[4].point + Vec3(0, 0.45, -1e-3)));
  while (!occ_set.count(edge) && edge.z > -10) --edge.z;
  ASSERT_TRUE(cand_set.count(edge));
  EXPECT_TRUE(inflator.is_inflated(edge));
}

// The map-level overloads with the real TraversabilityLayer (static mode) on
// the straight stair: the incremental update from the occupancy and candidate
// change sets equals inflate_full(map, trav) and the oracle; every tread stays
// traversable after apply_inflation (M_trav = M_m \ O_inf, Eq. 1); then
// an obstacle placed on tread 5 and removed again is tracked exactly.
TEST(IncrementalInflator, PipelineWithTraversabilityLayer) {
  const sim::BoxWorld w = sim::straight_stair(10);
  VoxelMap map;
  const GridGeometry& g = map.geometry();
  OccupancyUpdate occ = map.mark_occupied(w.rasterize(g));  // a copy: the map reuses its buffer
  TraversabilityLayer trav(TraversabilityConfig{}, g);
  const std::vector<Vec3> seeds{w.start};
  TraversabilityUpdate cand = trav.label_static(map, seeds);
  IncrementalInflator inflator(InflatorConfig{}, g), reference(InflatorConfig{}, g);
  const InflationUpdate& up = inflator.update(map, trav, occ, cand);
  trav.apply_inflation(inflator, cand, up);
  reference.inflate_full(map, trav);

  std::vector<VoxelIndex> sources;
  map.for_each_occupied([&](const VoxelIndex& v) {
    if (!trav.is_candidate(v)) sources.push_back(v);
  });
  const IndexBox box = box_of(sources).expanded(8, 8, 20);
  DenseOracle oracle(box, InflatorConfig{});
  oracle.compute(sources);
  size_t mismatches = 0;
  box.for_each([&](const VoxelIndex& v) {
    mismatches += inflator.is_inflated(v) != oracle.inflated(v);
    mismatches += reference.is_inflated(v) != oracle.inflated(v);
  });
  EXPECT_EQ(mismatches, 0u);
  auto support = [&](const Vec3& p) {
    VoxelIndex v = g.index_of(Vec3(p - Vec3(0, 0, 1e-3)));
    while (!map.is_occupied(v) && v.z > -10) --v.z;
    return v;
  };
  for (const sim::Probe& t : w.tread_tops) {
    EXPECT_TRUE(trav.is_candidate(support(t.point))) << t.what;
    EXPECT_FALSE(inflator.is_inflated(support(t.point))) << t.what;
    EXPECT_TRUE(trav.is_traversable(support(t.point))) << t.what;
  }

  // A 0.4 m box standing on tread 5 blocks the tread under it; removing it
  // restores the tread.
  const Vec3 t5 = w.tread_tops[4].point;
  std::vector<VoxelIndex> box_voxels;
  const VoxelIndex base = support(t5);
  for (int z = 1; z <= 8; ++z)
    for (int y = -2; y <= 2; ++y)
      for (int x = -2; x <= 2; ++x) box_voxels.push_back({base.x + x, base.y + y, base.z + z});
  for (int round = 0; round < 2; ++round) {
    const OccupancyUpdate& o = round == 0 ? map.mark_occupied(box_voxels) : map.mark_free(box_voxels);
    OccupancyUpdate occ_step = o;
    TraversabilityUpdate none;
    const InflationUpdate& step = inflator.update(map, trav, occ_step, none);
    EXPECT_FALSE(step.empty());
    reference.inflate_full(map, trav);
    size_t diff = 0;
    box.for_each([&](const VoxelIndex& v) { diff += inflator.is_inflated(v) != reference.is_inflated(v); });
    EXPECT_EQ(diff, 0u) << "round " << round;
    // Under the box (0.25 .. 0.4 m above) tread 5 is blocked; afterwards free again.
    EXPECT_EQ(inflator.is_inflated(base), round == 0) << "round " << round;
  }
}

struct RandomCase {
  InflatorConfig config;
  uint32_t seed;
};

void PrintTo(const RandomCase& c, std::ostream* os) {
  *os << "r_xy " << c.config.radius_xy_m << " m, heights " << c.config.min_height_m << ".." << c.config.max_height_m
      << " m, seed " << c.seed;
}

class InflatorRandom : public ::testing::TestWithParam<RandomCase> {};

// >= 1000 random steps of occupancy flips and candidate flips (with duplicate
// and flip-back entries in the change lists): after every step the
// incremental O_inf equals the brute-force full inflation on every voxel, and
// every voxel whose state changed is reported in the update.
TEST_P(InflatorRandom, IncrementalEqualsFullAfterEveryStep) {
  const RandomCase rc = GetParam();
  const GridGeometry g(kRes);
  VoxelMap map(VoxelMapConfig{});
  BlockGrid<uint8_t> cand(0);
  IncrementalInflator inflator(rc.config, g);
  IncrementalInflator reference(rc.config, g);
  std::mt19937 rng(rc.seed);
  const IndexBox universe{{0, 0, 0}, {13, 13, 35}};
  auto random_voxel = [&] { return VoxelIndex{int(rng() % 14), int(rng() % 14), int(rng() % 36)}; };
  auto is_source = [&](const VoxelIndex& v) { return map.is_occupied(v) && !cand.get(v); };
  const IndexBox check = universe.expanded(8, 8, 0).expanded(0, 0, 20);
  DenseOracle oracle(check, rc.config);

  std::vector<VoxelIndex> occupied_list, unoccupied_list, became_cand, lost_cand, sources, before_list;
  DenseMask before(check), listed_on(check), listed_off(check);
  auto snapshot = [&] {
    before.clear();
    check.for_each([&](const VoxelIndex& v) {
      if (inflator.is_inflated(v)) before.set(v);
    });
  };
  snapshot();
  for (int step = 0; step < 1200; ++step) {
    occupied_list.clear();
    unoccupied_list.clear();
    became_cand.clear();
    lost_cand.clear();
    const int n_occ = step == 0 ? 600 : int(rng() % 7);
    for (int i = 0; i < n_occ; ++i) {
      const VoxelIndex v = random_voxel();
      const int what = int(rng() % 10);
      const OccupancyUpdate& up = what < 5 ? map.mark_occupied({&v, 1}) : map.mark_free({&v, 1});
      occupied_list.insert(occupied_list.end(), up.became_occupied.begin(), up.became_occupied.end());
      unoccupied_list.insert(unoccupied_list.end(), up.became_unoccupied.begin(), up.became_unoccupied.end());
      if (what == 9) {  // flip back within the same step: listed, net unchanged
        const OccupancyUpdate& back = map.is_occupied(v) ? map.mark_free({&v, 1}) : map.mark_occupied({&v, 1});
        occupied_list.insert(occupied_list.end(), back.became_occupied.begin(), back.became_occupied.end());
        unoccupied_list.insert(unoccupied_list.end(), back.became_unoccupied.begin(), back.became_unoccupied.end());
      }
    }
    const int n_cand = step == 0 ? 200 : int(rng() % 5);
    for (int i = 0; i < n_cand; ++i) {
      const VoxelIndex v = random_voxel();
      uint8_t& c = cand.at(v);
      c ^= 1;
      (c ? became_cand : lost_cand).push_back(v);
      if (rng() % 8 == 0) {  // flip back, and a duplicate entry
        c ^= 1;
        (c ? became_cand : lost_cand).push_back(v);
        became_cand.push_back(v);
      }
    }
    const InflationUpdate& up = inflator.update({occupied_list, unoccupied_list, became_cand, lost_cand}, is_source);

    sources.clear();
    universe.for_each([&](const VoxelIndex& v) {
      if (is_source(v)) sources.push_back(v);
    });
    oracle.compute(sources);
    listed_on.clear();
    listed_off.clear();
    for (const VoxelIndex& v : up.became_inflated) listed_on.set(v);
    for (const VoxelIndex& v : up.became_uninflated) listed_off.set(v);
    size_t mismatches = 0, unreported = 0;
    check.for_each([&](const VoxelIndex& v) {
      const bool now = inflator.is_inflated(v);
      mismatches += now != oracle.inflated(v);
      const bool was = before.get(v);
      if (now != was) {
        unreported += now ? !listed_on.get(v) : !listed_off.get(v);
        unreported += !up.updated.contains(v);
      }
    });
    ASSERT_EQ(mismatches, 0u) << "step " << step;
    ASSERT_EQ(unreported, 0u) << "step " << step;
    for (const VoxelIndex& v : sources) ASSERT_TRUE(inflator.is_source(v));

    if (step % 100 == 99) {
      reference.inflate_full(sources);
      size_t ref_mismatches = 0;
      check.for_each(
          [&](const VoxelIndex& v) { ref_mismatches += reference.is_inflated(v) != inflator.is_inflated(v); });
      ASSERT_EQ(ref_mismatches, 0u) << "inflate_full differs at step " << step;
    }
    if (step == 600) {  // continue incrementally from a full state; nothing changes
      const InflationUpdate& same = inflator.inflate_full(sources);
      ASSERT_TRUE(same.empty());
      ASSERT_TRUE(same.updated.empty());
    }
    snapshot();
  }
}

InflatorConfig config_of(double r_xy, double min_h, double max_h) {
  InflatorConfig c;
  c.radius_xy_m = r_xy;
  c.min_height_m = min_h;
  c.max_height_m = max_h;
  return c;
}

std::string case_name(const ::testing::TestParamInfo<RandomCase>& info) {
  const char* names[] = {"Defaults", "Radius012Height0To030", "Radius005Height005To010"};
  return names[info.index];
}

INSTANTIATE_TEST_SUITE_P(Kernels, InflatorRandom,
                         ::testing::Values(RandomCase{InflatorConfig{}, 1u}, RandomCase{config_of(0.12, 0.0, 0.3), 2u},
                                           RandomCase{config_of(0.05, 0.05, 0.1), 3u}),
                         case_name);

TEST(IncrementalInflator, CloneIsIndependentAndMemoryIsCompact) {
  std::vector<VoxelIndex> wall;
  for (int y = 0; y < 40; ++y)
    for (int z = 0; z < 50; ++z) wall.push_back({0, y, z});
  IncrementalInflator a(InflatorConfig{}, GridGeometry(kRes));
  a.inflate_full(wall);
  IncrementalInflator b = a.clone();
  std::vector<VoxelIndex> none;
  const InflationUpdate& cleared = b.inflate_full(none);
  EXPECT_TRUE(a.is_inflated({2, 10, 0}));
  EXPECT_FALSE(b.is_inflated({2, 10, 0}));
  // The full update is the exact difference: every voxel a inflates, once.
  EXPECT_TRUE(cleared.became_inflated.empty());
  std::unordered_set<VoxelIndex> off(cleared.became_uninflated.begin(), cleared.became_uninflated.end());
  EXPECT_EQ(off.size(), cleared.became_uninflated.size());
  size_t inflated = 0;
  a.counts().for_each([&](const VoxelIndex& v, uint16_t c) {
    if (c == 0) return;
    ++inflated;
    EXPECT_TRUE(off.count(v));
  });
  EXPECT_EQ(off.size(), inflated);
  // Half the wall back: only its new voxels are reported.
  std::vector<VoxelIndex> half(wall.begin(), wall.begin() + 20 * 50);
  const InflationUpdate& regrown = b.inflate_full(half);
  EXPECT_TRUE(regrown.became_uninflated.empty());
  EXPECT_FALSE(regrown.became_inflated.empty());
  for (const VoxelIndex& v : regrown.became_inflated) EXPECT_TRUE(b.is_inflated(v));
  // 2 bytes of coverage + 1 byte of source bit / column count per voxel, plus
  // per-block headers and the hash tables.
  const double bytes_per_voxel = double(a.memory_bytes()) / double(a.num_allocated_voxels());
  EXPECT_LT(bytes_per_voxel, 3.5);
}

}  // namespace
}  // namespace travexplorer
