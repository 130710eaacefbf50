#include "travexplorer/semantics/simulated_perception.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace travexplorer {
namespace internal {

namespace {
constexpr uint64_t mix64(uint64_t h) {
  h += 0x9E3779B97F4A7C15ull;
  h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9ull;
  h = (h ^ (h >> 27)) * 0x94D049BB133111EBull;
  return h ^ (h >> 31);
}
}  // namespace

double hash_uniform(uint64_t seed, uint64_t a, uint64_t b, uint64_t c, uint64_t salt) {
  uint64_t h = mix64(seed ^ 0x5EEDull);
  h = mix64(h ^ a);
  h = mix64(h ^ (b + 0x632BE59BD9B4E019ull));
  h = mix64(h ^ (c + 0x8CB92BA72F3D8DD7ull));
  h = mix64(h ^ salt);
  return double(h >> 11) * 0x1.0p-53;
}

uint64_t hash_string(std::string_view s) {
  uint64_t h = 1469598103934665603ull;
  for (char ch : s) {
    h ^= uint8_t(ch);
    h *= 1099511628211ull;
  }
  return h;
}

size_t erode_mask(Mask& mask, int r, const PixelBox& box, ErodeScratch& scratch) {
  const int w = mask.width;
  const int bw = box.u1 - box.u0, bh = box.v1 - box.v0;
  if (bw <= 0 || bh <= 0) return 0;
  size_t inside = 0;
  if (r <= 0) {
    for (int v = box.v0; v < box.v1; ++v)
      for (int u = box.u0; u < box.u1; ++u) inside += mask.data[size_t(v) * w + u] != 0;
    return inside;
  }
  const int full = 2 * r + 1;
  // Horizontal pass: rows(u, v) = all of mask(u-r..u+r, v), i.e. the run of
  // inside pixels ending at u + r is at least 2r + 1 long. Outside the box
  // every pixel is 0, so a run never leaves it.
  scratch.rows.assign(size_t(bw) * size_t(bh), 0);
  for (int v = 0; v < bh; ++v) {
    const uint8_t* row = &mask.data[size_t(v + box.v0) * w + box.u0];
    uint8_t* out = &scratch.rows[size_t(v) * bw];
    int run = 0;
    for (int x = 0; x < bw; ++x) {
      run = row[x] ? run + 1 : 0;
      if (run >= full) out[x - r] = 1;
    }
  }
  // Vertical pass, row by row: mask(u, y - r) = all of rows(u, y-2r..y).
  for (int v = box.v0; v < box.v1; ++v) std::fill_n(&mask.data[size_t(v) * w + box.u0], bw, uint8_t(0));
  scratch.runs.assign(size_t(bw), 0);
  for (int y = 0; y < bh; ++y) {
    const uint8_t* row = &scratch.rows[size_t(y) * bw];
    for (int x = 0; x < bw; ++x) {
      int& run = scratch.runs[size_t(x)];
      run = row[x] ? run + 1 : 0;
      if (run >= full) {
        mask.data[size_t(y - r + box.v0) * w + box.u0 + x] = 1;
        ++inside;
      }
    }
  }
  return inside;
}

}  // namespace internal

namespace {
enum Salt : uint64_t {
  kMiss = 1,
  kConf = 2,
  kConfus = 3,
  kFalse = 4,
  kFalseConf = 5,
  kStairs = 6,
  kStairsBox = 7,
  kErode = 8,
  kNoise1 = 9,
  kNoise2 = 10
};

ConfigIssue seg_issue(const char* f, const std::string& m) { return {std::string("SimulatedSegmenter.") + f, m}; }
bool prob(double p) { return p >= 0.0 && p <= 1.0; }
}  // namespace

std::vector<std::vector<std::string>> SimulatedSegmenterConfig::default_confusion_groups() {
  return {{"sofa", "bed"},    {"chair", "stool", "seating"},   {"tv_monitor", "picture"}, {"plant", "towel"},
          {"toilet", "sink"}, {"cabinet", "chest_of_drawers"}, {"table", "counter"},      {"bathtub", "shower"}};
}

SimulatedSegmenterConfig SimulatedSegmenterConfig::paper(uint64_t seed) {
  SimulatedSegmenterConfig c;
  c.seed = seed;
  return c;
}

SimulatedSegmenterConfig SimulatedSegmenterConfig::perfect(uint64_t seed) {
  SimulatedSegmenterConfig c;
  c.seed = seed;
  c.miss_base = c.miss_per_5m = c.miss_at_min_size = 0.0;
  c.full_size_px = 1;
  c.min_size_px = 0;
  c.true_confidence_min = c.true_confidence_max = 1.0;
  c.false_positive_rate = 0.0;
  c.spurious_stairs_rate = 0.0;
  c.erosion_min_px = c.erosion_max_px = 0;
  return c;
}

SimulatedSegmenterConfig SimulatedSegmenterConfig::harsh(uint64_t seed) {
  SimulatedSegmenterConfig c = paper(seed);
  c.error_scale = 2.0;
  return c;
}

Validation SimulatedSegmenterConfig::validate() const {
  if (!prob(miss_base)) return seg_issue("miss_base", "must be in [0, 1] (got " + std::to_string(miss_base) + ")");
  if (!(miss_per_5m >= 0) || !std::isfinite(miss_per_5m)) return seg_issue("miss_per_5m", "must be finite and >= 0");
  if (!prob(miss_at_min_size)) return seg_issue("miss_at_min_size", "must be in [0, 1]");
  if (min_size_px < 0 || full_size_px <= min_size_px)
    return seg_issue("full_size_px", "must be > min_size_px >= 0 (got " + std::to_string(full_size_px) +
                                         " <= " + std::to_string(min_size_px) + ")");
  if (!prob(true_confidence_min) || !prob(true_confidence_max) || true_confidence_min > true_confidence_max)
    return seg_issue("true_confidence_min", "need 0 <= true_confidence_min <= true_confidence_max <= 1");
  if (!prob(false_positive_rate)) return seg_issue("false_positive_rate", "must be in [0, 1]");
  if (!prob(false_confidence_min) || !prob(false_confidence_max) || false_confidence_min > false_confidence_max)
    return seg_issue("false_confidence_min", "need 0 <= false_confidence_min <= false_confidence_max <= 1");
  if (!prob(spurious_stairs_rate)) return seg_issue("spurious_stairs_rate", "must be in [0, 1]");
  if (erosion_min_px < 0 || erosion_max_px < erosion_min_px || erosion_max_px > 16)
    return seg_issue("erosion_min_px", "need 0 <= erosion_min_px <= erosion_max_px <= 16");
  if (!(error_scale >= 0) || !std::isfinite(error_scale)) return seg_issue("error_scale", "must be finite and >= 0");
  if (stairs_label.empty()) return seg_issue("stairs_label", "must not be empty");
  return std::nullopt;
}

SimulatedSegmenter::SimulatedSegmenter(const Config& config, std::vector<SimInstance> instances)
    : config_(config), instances_(std::move(instances)) {
  ensure_valid(config_);
  for (auto& inst : instances_) {
    inst.category = normalize_label(inst.category);
    inst.room_type = normalize_label(inst.room_type);
  }
  for (size_t i = 0; i < instances_.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (instances_[i].id == instances_[j].id)
        throw ConfigError(
            {"SimulatedSegmenter.instances", "duplicate instance id " + std::to_string(instances_[i].id)});
  for (const auto& g : config_.confusion_groups) {
    groups_.emplace_back();
    for (const auto& s : g) groups_.back().push_back(normalize_label(s));
  }
  config_.stairs_label = normalize_label(config_.stairs_label);
}

double SimulatedSegmenter::miss_probability(int pixels, double distance_m) const {
  const Config& c = config_;
  const double at_full = c.miss_base + c.miss_per_5m * (std::max(0.0, distance_m) / 5.0);
  double p;
  if (pixels >= c.full_size_px)
    p = at_full;
  else if (pixels <= c.min_size_px)
    p = c.miss_at_min_size;
  else
    p = c.miss_at_min_size +
        (at_full - c.miss_at_min_size) * double(pixels - c.min_size_px) / double(c.full_size_px - c.min_size_px);
  return std::clamp(p * c.error_scale, 0.0, 1.0);
}

double SimulatedSegmenter::confusability(int32_t instance_id) const {
  return internal::hash_uniform(config_.seed, uint64_t(int64_t(instance_id)), 0, 0, kConfus);
}

bool SimulatedSegmenter::confusable(std::string_view a, std::string_view b) const {
  if (a == b) return false;
  for (const auto& g : groups_) {
    const bool ha = std::find(g.begin(), g.end(), a) != g.end();
    const bool hb = std::find(g.begin(), g.end(), b) != g.end();
    if (ha && hb) return true;
  }
  return false;
}

SegmentationResult SimulatedSegmenter::segment(const PerceptionFrame& frame,
                                               std::span<const std::string> queries) const {
  SegmentationResult out;
  const ImageView<int32_t> ids = frame.instance_ids;
  if (ids.empty()) {
    out.ok = false;
    out.error = "SimulatedSegmenter: the frame has no instance-id image (simulation backend)";
    return out;
  }
  const bool has_depth = !frame.depth.empty();
  if (has_depth && (frame.depth.width != ids.width || frame.depth.height != ids.height)) {
    out.ok = false;
    out.error = "SimulatedSegmenter: depth and instance-id images differ in size";
    return out;
  }
  const Config& c = config_;
  const uint64_t f = frame.frame_id;
  // Per-instance pixel counts and mean depth.
  const size_t n = instances_.size();
  std::vector<internal::InstancePixels> counts(n);
  auto slot_of = [&](int32_t id) -> int {
    for (size_t i = 0; i < n; ++i)
      if (instances_[i].id == id) return int(i);
    return -1;
  };
  std::vector<int> slot_cache;  // id -> slot for small non-negative ids
  int32_t max_id = -1;
  for (const auto& inst : instances_) max_id = std::max(max_id, inst.id);
  if (max_id >= 0 && max_id < (1 << 20)) {
    slot_cache.assign(size_t(max_id) + 1, -1);
    for (size_t i = 0; i < n; ++i)
      if (instances_[i].id >= 0) slot_cache[size_t(instances_[i].id)] = int(i);
  }
  auto slot = [&](int32_t id) -> int {
    if (id < 0) return -1;
    if (!slot_cache.empty()) return id < int32_t(slot_cache.size()) ? slot_cache[size_t(id)] : -1;
    return slot_of(id);
  };
  internal::count_instance_pixels(ids, frame.depth, slot, std::span<internal::InstancePixels>(counts));
  internal::ErodeScratch scratch;
  // The instance's pixels, eroded, and how many are left; only its bounding box is visited.
  auto make_mask = [&](size_t s, size_t& left) {
    Mask m(ids.width, ids.height);
    const int32_t id = instances_[s].id;
    const internal::PixelBox& box = counts[s].box;
    for (int v = box.v0; v < box.v1; ++v)
      for (int u = box.u0; u < box.u1; ++u) m(u, v) = ids(u, v) == id;
    const int span = c.erosion_max_px - c.erosion_min_px + 1;
    const int r = c.erosion_min_px +
                  std::min(span - 1, int(internal::hash_uniform(c.seed, f, uint64_t(int64_t(id)), 0, kErode) * span));
    left = internal::erode_mask(m, r, box, scratch);
    return m;
  };
  auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  for (const std::string& query : queries) {
    QueryMasks qm;
    qm.query = query;
    const std::string q = normalize_label(query);
    const uint64_t qh = internal::hash_string(q);
    for (size_t s = 0; s < n; ++s) {
      if (counts[s].pixels == 0) continue;
      const SimInstance& inst = instances_[s];
      const uint64_t id = uint64_t(int64_t(inst.id));
      if (inst.category == q) {
        const double d = counts[s].depth_n ? counts[s].depth_sum / counts[s].depth_n : 0.0;
        if (internal::hash_uniform(c.seed, f, id, 0, kMiss) < miss_probability(counts[s].pixels, d)) continue;
        size_t left = 0;
        Mask m = make_mask(s, left);
        if (left == 0) continue;
        const double conf =
            lerp(c.true_confidence_min, c.true_confidence_max, internal::hash_uniform(c.seed, f, id, 0, kConf));
        qm.masks.push_back({std::move(m), conf});
      } else if (confusable(inst.category, q)) {
        const double p = std::min(1.0, c.false_positive_rate * c.error_scale * confusability(inst.id));
        if (!(internal::hash_uniform(c.seed, f, id, qh, kFalse) < p)) continue;
        size_t left = 0;
        Mask m = make_mask(s, left);
        if (left == 0) continue;
        const double conf =
            lerp(c.false_confidence_min, c.false_confidence_max, internal::hash_uniform(c.seed, f, id, qh, kFalseConf));
        qm.masks.push_back({std::move(m), conf});
      }
    }
    if (q == c.stairs_label &&
        internal::hash_uniform(c.seed, f, 0, 0, kStairs) < std::min(1.0, c.spurious_stairs_rate * c.error_scale)) {
      // A spurious rectangle of 1/6 x 1/6 of the image at a random place.
      Mask m(ids.width, ids.height);
      const int bw = std::max(1, ids.width / 6), bh = std::max(1, ids.height / 6);
      const int u0 = int(internal::hash_uniform(c.seed, f, 1, 0, kStairsBox) * (ids.width - bw + 1));
      const int v0 = int(internal::hash_uniform(c.seed, f, 2, 0, kStairsBox) * (ids.height - bh + 1));
      for (int v = v0; v < v0 + bh; ++v)
        for (int u = u0; u < u0 + bw; ++u) m(u, v) = 1;
      const double conf =
          lerp(c.false_confidence_min, c.false_confidence_max, internal::hash_uniform(c.seed, f, 3, 0, kStairsBox));
      qm.masks.push_back({std::move(m), conf});
    }
    out.per_query.push_back(std::move(qm));
  }
  return out;
}

std::vector<CoOccurrence> SimulatedScorerConfig::default_co_occurrence() {
  return {{"toilet", {"sink", "bathtub", "shower", "towel", "mirror"}, {"bathroom"}},
          {"sink", {"toilet", "mirror", "towel", "counter"}, {"bathroom", "kitchen"}},
          {"bed", {"nightstand", "wardrobe", "lamp", "pillow"}, {"bedroom"}},
          {"sofa", {"tv_monitor", "cushion", "coffee_table", "table"}, {"living_room"}},
          {"tv_monitor", {"sofa", "cabinet", "coffee_table"}, {"living_room", "bedroom"}},
          {"chair", {"table", "desk"}, {"dining_room", "office", "kitchen"}},
          {"plant", {"sofa", "window"}, {"living_room"}},
          {"bathtub", {"toilet", "sink", "towel"}, {"bathroom"}},
          {"stairs", {"railing"}, {"hallway", "stairwell"}}};
}

Validation SimulatedScorerConfig::validate() const {
  auto bad = [](const char* f, const char* m) { return ConfigIssue{std::string("SimulatedImageTextScorer.") + f, m}; };
  if (!prob(base)) return bad("base", "must be in [0, 1]");
  if (!(k_target >= 0) || !std::isfinite(k_target)) return bad("k_target", "must be finite and >= 0");
  if (!(k_objects >= 0) || !std::isfinite(k_objects)) return bad("k_objects", "must be finite and >= 0");
  if (!(k_rooms >= 0) || !std::isfinite(k_rooms)) return bad("k_rooms", "must be finite and >= 0");
  if (!(noise_sigma >= 0) || !std::isfinite(noise_sigma)) return bad("noise_sigma", "must be finite and >= 0");
  return std::nullopt;
}

SimulatedImageTextScorer::SimulatedImageTextScorer(const Config& config, std::vector<SimInstance> instances)
    : config_(config), instances_(std::move(instances)) {
  ensure_valid(config_);
  for (auto& inst : instances_) {
    inst.category = normalize_label(inst.category);
    inst.room_type = normalize_label(inst.room_type);
  }
  for (auto& co : config_.co_occurrence) {
    co.target = normalize_label(co.target);
    for (auto& o : co.objects) o = normalize_label(o);
    for (auto& r : co.rooms) r = normalize_label(r);
  }
}

std::string SimulatedImageTextScorer::target_of(const std::string& text) const {
  const std::string t = normalize_label(text);
  std::string best;
  auto consider = [&](const std::string& cat) {
    if (cat.size() > best.size() && t.find(cat) != std::string::npos) best = cat;
  };
  for (const auto& co : config_.co_occurrence) consider(co.target);
  for (const auto& inst : instances_) consider(inst.category);
  return best;
}

double SimulatedImageTextScorer::expected_score(const PerceptionFrame& frame, const std::string& text) const {
  const ImageView<int32_t> ids = frame.instance_ids;
  const std::string target = target_of(text);
  if (ids.empty() || target.empty()) return config_.base;
  const CoOccurrence* co = nullptr;
  for (const auto& c : config_.co_occurrence)
    if (c.target == target) co = &c;
  // Per-instance class: 1 target, 2 co-occurring object, and whether its room counts.
  std::vector<uint8_t> kind(instances_.size(), 0), room(instances_.size(), 0);
  for (size_t i = 0; i < instances_.size(); ++i) {
    const SimInstance& inst = instances_[i];
    if (inst.category == target)
      kind[i] = 1;
    else if (co && std::find(co->objects.begin(), co->objects.end(), inst.category) != co->objects.end())
      kind[i] = 2;
    room[i] = co && !inst.room_type.empty() &&
              std::find(co->rooms.begin(), co->rooms.end(), inst.room_type) != co->rooms.end();
  }
  size_t n_t = 0, n_o = 0, n_r = 0;
  int32_t last_id = INT32_MIN;
  int last_slot = -1;
  for (size_t p = 0; p < ids.size(); ++p) {
    const int32_t id = ids.data[p];
    if (id < 0) continue;
    if (id != last_id) {
      last_id = id;
      last_slot = -1;
      for (size_t i = 0; i < instances_.size(); ++i)
        if (instances_[i].id == id) last_slot = int(i);
    }
    if (last_slot < 0) continue;
    n_t += kind[size_t(last_slot)] == 1;
    n_o += kind[size_t(last_slot)] == 2;
    n_r += room[size_t(last_slot)];
  }
  const double total = double(ids.size());
  const double x = config_.k_target * n_t / total + config_.k_objects * n_o / total + config_.k_rooms * n_r / total;
  return config_.base + (1.0 - config_.base) * (1.0 - std::exp(-x));
}

ScoreResult SimulatedImageTextScorer::score(const PerceptionFrame& frame, const std::string& text) const {
  ScoreResult r;
  if (frame.instance_ids.empty()) {
    r.ok = false;
    r.error = "SimulatedImageTextScorer: the frame has no instance-id image (simulation backend)";
    return r;
  }
  const uint64_t th = internal::hash_string(normalize_label(text));
  // Box-Muller from two counter-based uniforms.
  const double u1 = std::max(1e-12, internal::hash_uniform(config_.seed, frame.frame_id, th, 0, kNoise1));
  const double u2 = internal::hash_uniform(config_.seed, frame.frame_id, th, 0, kNoise2);
  const double g = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  r.score = std::clamp(expected_score(frame, text) + config_.noise_sigma * g, 0.0, 1.0);
  return r;
}

}  // namespace travexplorer
