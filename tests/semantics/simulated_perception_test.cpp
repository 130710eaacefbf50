// SIMULATION backends: reproducible from a seed, independent of call order,
// and their empirical miss / false-positive / spurious-stairs rates match the
// documented model within statistical tolerance.
#include "travexplorer/semantics/simulated_perception.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include "support/reference_perception.hpp"

namespace travexplorer {
namespace {

constexpr int kW = 160, kH = 120;

// Instance-id image with rectangles: id -> [u0, u1) x [v0, v1); constant depth.
struct Scene {
  std::vector<int32_t> ids = std::vector<int32_t>(size_t(kW) * kH, -1);
  std::vector<float> depth = std::vector<float>(size_t(kW) * kH, 2.5f);
  void rect(int32_t id, int u0, int v0, int w, int h) {
    for (int v = v0; v < v0 + h; ++v)
      for (int u = u0; u < u0 + w; ++u) ids[size_t(v) * kW + u] = id;
  }
  PerceptionFrame frame(uint64_t f) const { return {nullptr, {depth.data(), kW, kH}, {ids.data(), kW, kH}, f}; }
};

// Masks of the result overlapping instance `id` in the scene.
int hits(const QueryMasks& qm, const Scene& s, int32_t id) {
  int n = 0;
  for (const auto& m : qm.masks) {
    bool any = false;
    for (size_t i = 0; i < m.mask.data.size() && !any; ++i) any = m.mask.data[i] && s.ids[i] == id;
    n += any;
  }
  return n;
}

const std::vector<SimInstance> kInstances{{1, "bed", "bedroom"},       {2, "sofa", "living_room"},
                                          {3, "sofa", "living_room"},  {4, "sofa", "living_room"},
                                          {5, "chair", "dining_room"}, {6, "bed", "bedroom"}};

TEST(SimulatedSegmenter, PresetsValid) {
  EXPECT_FALSE(SimulatedSegmenterConfig::paper().validate().has_value());
  EXPECT_FALSE(SimulatedSegmenterConfig::perfect().validate().has_value());
  EXPECT_FALSE(SimulatedSegmenterConfig::harsh().validate().has_value());
  auto c = SimulatedSegmenterConfig::paper();
  c.miss_base = 1.5;
  EXPECT_EQ(c.validate()->field, "SimulatedSegmenter.miss_base");
  EXPECT_FALSE(SimulatedScorerConfig{}.validate().has_value());
}

TEST(SimulatedSegmenter, PerfectFindsEveryVisibleInstanceExactly) {
  Scene s;
  s.rect(1, 10, 10, 30, 30);
  s.rect(2, 80, 10, 30, 30);
  SimulatedSegmenter seg(SimulatedSegmenterConfig::perfect(3), kInstances);
  const std::vector<std::string> q{"bed", "sofa", "chair", "stairs"};
  for (uint64_t f = 0; f < 50; ++f) {
    const auto r = seg.segment(s.frame(f), q);
    ASSERT_TRUE(r.ok);
    ASSERT_EQ(r.per_query.size(), 4u);
    ASSERT_EQ(r.per_query[0].masks.size(), 1u);
    EXPECT_EQ(r.per_query[0].masks[0].mask.count(), 900u);
    EXPECT_EQ(r.per_query[0].masks[0].confidence, 1.0);
    EXPECT_EQ(r.per_query[1].masks.size(), 1u);
    EXPECT_TRUE(r.per_query[2].masks.empty());
    EXPECT_TRUE(r.per_query[3].masks.empty());
  }
  PerceptionFrame none;
  EXPECT_FALSE(seg.segment(none, q).ok);
}

TEST(SimulatedSegmenter, MissModelOfTheIssue) {
  SimulatedSegmenter seg(SimulatedSegmenterConfig::paper(), kInstances);
  EXPECT_NEAR(seg.miss_probability(500, 0.0), 0.10, 1e-12);
  EXPECT_NEAR(seg.miss_probability(900, 5.0), 0.25, 1e-12);
  EXPECT_NEAR(seg.miss_probability(100, 2.0), 0.9, 1e-12);
  EXPECT_NEAR(seg.miss_probability(300, 0.0), 0.5, 1e-12);  // halfway between 0.9 and 0.1
  SimulatedSegmenter harsh(SimulatedSegmenterConfig::harsh(), kInstances);
  EXPECT_NEAR(harsh.miss_probability(900, 5.0), 0.5, 1e-12);
  EXPECT_NEAR(harsh.miss_probability(100, 0.0), 1.0, 1e-12);
}

TEST(SimulatedSegmenter, ReproducibleAndOrderIndependent) {
  Scene s;
  s.rect(1, 10, 10, 30, 30);
  s.rect(2, 80, 10, 40, 40);
  s.rect(5, 10, 60, 20, 20);
  const std::vector<std::string> q{"bed", "sofa", "stairs"};
  SimulatedSegmenter a(SimulatedSegmenterConfig::paper(42), kInstances);
  SimulatedSegmenter b(SimulatedSegmenterConfig::paper(42), kInstances);
  SimulatedSegmenter c(SimulatedSegmenterConfig::paper(43), kInstances);
  int differ = 0;
  std::vector<SegmentationResult> forward;
  for (uint64_t f = 0; f < 200; ++f) forward.push_back(a.segment(s.frame(f), q));
  for (int f = 199; f >= 0; --f) {  // reverse order, other object, reordered queries
    const std::vector<std::string> q2{"stairs", "bed", "sofa"};
    const auto r = b.segment(s.frame(uint64_t(f)), q2);
    const auto& fw = forward[size_t(f)];
    for (int i = 0; i < 3; ++i) {
      const auto& x = fw.per_query[size_t(i)];
      const auto& y = r.per_query[size_t((i + 1) % 3)];
      ASSERT_EQ(x.query, y.query);
      ASSERT_EQ(x.masks.size(), y.masks.size());
      for (size_t k = 0; k < x.masks.size(); ++k) {
        EXPECT_EQ(x.masks[k].confidence, y.masks[k].confidence);
        EXPECT_EQ(x.masks[k].mask.data, y.masks[k].mask.data);
      }
    }
    const auto rc = c.segment(s.frame(uint64_t(f)), q);
    differ += rc.per_query[0].masks.size() != fw.per_query[0].masks.size();
  }
  EXPECT_GT(differ, 10) << "another seed gives other draws";
}

TEST(SimulatedSegmenter, ConcurrentCallsMatchSerialOnes) {
  Scene s;
  s.rect(1, 10, 10, 30, 30);
  s.rect(2, 80, 10, 40, 40);
  const std::vector<std::string> q{"bed", "sofa", "stairs"};
  const SimulatedSegmenter seg(SimulatedSegmenterConfig::harsh(5), kInstances);
  std::vector<size_t> serial, par(100, 0);
  for (uint64_t f = 0; f < 100; ++f) {
    const auto r = seg.segment(s.frame(f), q);
    serial.push_back(r.per_query[0].masks.size() * 100 + r.per_query[1].masks.size() * 10 +
                     r.per_query[2].masks.size());
  }
  auto worker = [&](uint64_t first) {
    for (uint64_t f = first; f < 100; f += 2) {
      const auto r = seg.segment(s.frame(f), q);
      par[f] = r.per_query[0].masks.size() * 100 + r.per_query[1].masks.size() * 10 + r.per_query[2].masks.size();
    }
  };
  std::thread a(worker, 0), b(worker, 1);
  a.join();
  b.join();
  EXPECT_EQ(par, serial);
}

TEST(SimulatedSegmenter, EmpiricalRatesMatchModel) {
  Scene s;
  s.rect(1, 5, 5, 30, 30);   // bed, 900 px at 2.5 m: miss 0.175
  s.rect(6, 50, 5, 15, 20);  // bed, 300 px: miss 0.9 + (0.175 - 0.9) * 0.5 = 0.5375
  s.rect(2, 80, 5, 25, 25);  // sofas: look-alikes of bed
  s.rect(3, 110, 5, 25, 25);
  s.rect(4, 80, 60, 25, 25);
  s.rect(5, 10, 60, 25, 25);  // chair: not confusable with bed
  SimulatedSegmenter seg(SimulatedSegmenterConfig::paper(7), kInstances);
  const std::vector<std::string> q{"bed", "stairs"};
  const int N = 6000;
  int det1 = 0, det6 = 0, stairs = 0, chair_fp = 0;
  int fp[5] = {0, 0, 0, 0, 0};
  double conf_min = 1, conf_max = 0, fconf_min = 1, fconf_max = 0;
  for (int f = 0; f < N; ++f) {
    const auto r = seg.segment(s.frame(uint64_t(f)), q);
    const QueryMasks& bed = r.per_query[0];
    det1 += hits(bed, s, 1);
    det6 += hits(bed, s, 6);
    for (int id = 2; id <= 4; ++id) fp[id] += hits(bed, s, id);
    chair_fp += hits(bed, s, 5);
    stairs += int(r.per_query[1].masks.size());
    for (const auto& m : bed.masks) {
      const bool is_true = hits(QueryMasks{"", {m}}, s, 1) || hits(QueryMasks{"", {m}}, s, 6);
      double& lo = is_true ? conf_min : fconf_min;
      double& hi = is_true ? conf_max : fconf_max;
      lo = std::min(lo, m.confidence);
      hi = std::max(hi, m.confidence);
      // Erosion of 1-2 px: a 30x30 box keeps 28x28 or 26x26 pixels.
      if (hits(QueryMasks{"", {m}}, s, 1)) {
        EXPECT_TRUE(m.mask.count() == 784u || m.mask.count() == 676u) << m.mask.count();
      }
    }
  }
  auto tol = [&](double p) { return 4.5 * std::sqrt(p * (1 - p) / N) + 1e-9; };
  EXPECT_NEAR(1.0 - double(det1) / N, 0.175, tol(0.175));
  EXPECT_NEAR(1.0 - double(det6) / N, 0.5375, tol(0.5375));
  for (int id = 2; id <= 4; ++id) {
    const double p = 0.15 * seg.confusability(id);
    EXPECT_NEAR(double(fp[id]) / N, p, tol(p)) << "instance " << id << " c = " << seg.confusability(id);
  }
  EXPECT_EQ(chair_fp, 0);
  EXPECT_NEAR(double(stairs) / N, 0.02, tol(0.02));
  EXPECT_GE(conf_min, 0.45);
  EXPECT_LE(conf_max, 0.90);
  EXPECT_LT(conf_min, 0.47);
  EXPECT_GT(conf_max, 0.88);
  EXPECT_GE(fconf_min, 0.30);
  EXPECT_LE(fconf_max, 0.65);

  // Harsh doubles the rates.
  SimulatedSegmenter harsh(SimulatedSegmenterConfig::harsh(7), kInstances);
  int h1 = 0, hs = 0, hfp = 0;
  for (int f = 0; f < N; ++f) {
    const auto r = harsh.segment(s.frame(uint64_t(f)), q);
    h1 += hits(r.per_query[0], s, 1);
    hfp += hits(r.per_query[0], s, 2);
    hs += int(r.per_query[1].masks.size());
  }
  EXPECT_NEAR(1.0 - double(h1) / N, 0.35, tol(0.35));
  EXPECT_NEAR(double(hs) / N, 0.04, tol(0.04));
  const double p2 = std::min(1.0, 0.30 * harsh.confusability(2));
  EXPECT_NEAR(double(hfp) / N, p2, tol(p2));
}

TEST(SimulatedImageTextScorer, EvidenceRaisesScore) {
  const std::vector<SimInstance> inst{
      {1, "toilet", "bathroom"}, {2, "sink", "bathroom"}, {3, "bed", "bedroom"}, {4, "wall", "bathroom"}};
  SimulatedImageTextScorer sc(SimulatedScorerConfig{}, inst);
  const std::string text = "Seems like there is a toilet ahead.";
  Scene empty, room, sink, toilet;
  room.rect(4, 0, 0, kW, kH / 2);  // bathroom wall only
  sink = room;
  sink.rect(2, 10, 70, 30, 30);
  toilet = sink;
  toilet.rect(1, 60, 70, 40, 40);
  const double s0 = sc.expected_score(empty.frame(0), text);
  const double s1 = sc.expected_score(room.frame(0), text);
  const double s2 = sc.expected_score(sink.frame(0), text);
  const double s3 = sc.expected_score(toilet.frame(0), text);
  EXPECT_NEAR(s0, 0.05, 1e-12);
  EXPECT_LT(s0, s1);
  EXPECT_LT(s1, s2);
  EXPECT_LT(s2, s3);
  // Closed form for the toilet view: fractions of the 160 x 120 image.
  const double total = kW * kH;
  const double room_px = kW * kH / 2 + 900 + 1600;
  const double x = 25.0 * 1600 / total + 4.0 * 900 / total + 0.8 * room_px / total;
  EXPECT_NEAR(s3, 0.05 + 0.95 * (1 - std::exp(-x)), 1e-12);
  // A bed in view says nothing about a toilet.
  Scene bed;
  bed.rect(3, 0, 0, 50, 50);
  EXPECT_NEAR(sc.expected_score(bed.frame(0), text), 0.05, 1e-12);
  // Noise: reproducible, zero-mean, sigma 0.03.
  double sum = 0, sum2 = 0;
  const int N = 4000;
  for (int f = 0; f < N; ++f) {
    const ScoreResult r = sc.score(toilet.frame(uint64_t(f)), text);
    ASSERT_TRUE(r.ok);
    EXPECT_EQ(r.score, sc.score(toilet.frame(uint64_t(f)), text).score);
    sum += r.score - s3;
    sum2 += (r.score - s3) * (r.score - s3);
  }
  EXPECT_NEAR(sum / N, 0.0, 0.003);
  EXPECT_NEAR(std::sqrt(sum2 / N), 0.03, 0.003);
  EXPECT_FALSE(sc.score(PerceptionFrame{}, text).ok);
}

/// The erosion by its definition: a pixel stays when its whole (2r+1)^2 window is inside the image and the mask.
Mask brute_force_erosion(const Mask& m, int r) {
  Mask e(m.width, m.height);
  for (int v = 0; v < m.height; ++v)
    for (int u = 0; u < m.width; ++u) {
      bool all = true;
      for (int dv = -r; dv <= r; ++dv)
        for (int du = -r; du <= r; ++du) {
          const int x = u + du, y = v + dv;
          all = all && x >= 0 && y >= 0 && x < m.width && y < m.height && m(x, y);
        }
      e(u, v) = all;
    }
  return e;
}

TEST(ErodeMask, MatchesBruteForce) {
  Mask m(40, 30);
  for (int v = 0; v < 30; ++v)
    for (int u = 0; u < 40; ++u) m(u, v) = ((u * 7 + v * 3) % 11) < 8 || (u > 5 && u < 30 && v > 4 && v < 25);
  internal::ErodeScratch scratch;
  for (int r = 0; r <= 2; ++r) {
    Mask e = m;
    const size_t left = internal::erode_mask(e, r, {0, 0, 40, 30}, scratch);
    const Mask expected = r == 0 ? m : brute_force_erosion(m, r);
    EXPECT_EQ(e.data, expected.data) << "r=" << r;
    EXPECT_EQ(left, expected.count()) << "r=" << r;
  }
}

TEST(ErodeMask, VisitingOnlyTheBoxOfTheMaskGivesTheFullImageResult) {
  // Random blobs inside random boxes, some touching the image border.
  std::mt19937 rng(5);
  internal::ErodeScratch scratch;
  for (int trial = 0; trial < 200; ++trial) {
    const int w = 30 + int(rng() % 40), h = 20 + int(rng() % 30);
    internal::PixelBox box;
    box.u0 = int(rng() % uint32_t(w));
    box.v0 = int(rng() % uint32_t(h));
    box.u1 = box.u0 + 1 + int(rng() % uint32_t(w - box.u0));
    box.v1 = box.v0 + 1 + int(rng() % uint32_t(h - box.v0));
    Mask m(w, h);
    const uint32_t density = 4 + rng() % 6;  // of 10
    for (int v = box.v0; v < box.v1; ++v)
      for (int u = box.u0; u < box.u1; ++u) m(u, v) = rng() % 10 < density;
    const int r = 1 + int(rng() % 3);
    const Mask expected = brute_force_erosion(m, r);
    const size_t left = internal::erode_mask(m, r, box, scratch);
    ASSERT_EQ(m.data, expected.data) << "trial " << trial;
    ASSERT_EQ(left, expected.count()) << "trial " << trial;
  }
}

TEST(CountInstancePixels, RunsGiveThePerPixelCountsBoxesAndDepthSums) {
  // Random runs of ids (some unknown, some background) and depths with holes.
  std::mt19937 rng(9);
  const int w = 97, h = 61;
  std::vector<int32_t> ids(size_t(w) * h);
  std::vector<float> depth(ids.size());
  for (size_t i = 0; i < ids.size();) {
    const int32_t id = int32_t(rng() % 9) - 2;  // -2..6; slots for 0..4 only
    for (size_t k = rng() % 30; k > 0 && i < ids.size(); --k, ++i) {
      ids[i] = id;
      depth[i] = rng() % 5 == 0 ? (rng() % 2 ? 0.0f : std::numeric_limits<float>::quiet_NaN())
                                : 0.5f + float(rng() % 1000) * 1e-3f;
    }
  }
  auto slot_of = [](int32_t id) { return id >= 0 && id < 5 ? int(id) : -1; };
  std::vector<internal::InstancePixels> runs(5), per_pixel(5);
  internal::count_instance_pixels({ids.data(), w, h}, {depth.data(), w, h}, slot_of,
                                  std::span<internal::InstancePixels>(runs));
  testing::count_instance_pixels_per_pixel({ids.data(), w, h}, {depth.data(), w, h}, slot_of,
                                           std::span<internal::InstancePixels>(per_pixel));
  for (size_t s = 0; s < 5; ++s) {
    EXPECT_EQ(runs[s].pixels, per_pixel[s].pixels) << s;
    EXPECT_GT(runs[s].pixels, 0) << s;
    EXPECT_EQ(runs[s].box.u0, per_pixel[s].box.u0) << s;
    EXPECT_EQ(runs[s].box.u1, per_pixel[s].box.u1) << s;
    EXPECT_EQ(runs[s].box.v0, per_pixel[s].box.v0) << s;
    EXPECT_EQ(runs[s].box.v1, per_pixel[s].box.v1) << s;
    EXPECT_EQ(runs[s].depth_sum, per_pixel[s].depth_sum) << s << ": the same sum in the same order";
    EXPECT_EQ(runs[s].depth_n, per_pixel[s].depth_n) << s;
  }
}

}  // namespace
}  // namespace travexplorer
