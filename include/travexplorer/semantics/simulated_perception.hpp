#pragma once
/// SIMULATION backends of the perception interfaces, for the simulator only:
/// SimulatedSegmenter answers queries from the simulator's instance-id image
/// with a documented noise model (docs/perception.md), and
/// SimulatedImageTextScorer is a BLIP-2 stand-in computed from visible
/// evidence. Both are deterministic for a seed: every random draw is a
/// counter-based hash of (seed, frame_id, instance, purpose), so results do
/// not depend on call order or threads. These are not real detectors.

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/semantics/perception.hpp"

namespace travexplorer {

/// One simulated object instance: id in the instance-id image, category, room type.
struct SimInstance {
  int32_t id = -1;
  std::string category;   ///< e.g. "bed", "tv_monitor", "stairs"
  std::string room_type;  ///< e.g. "bedroom", "bathroom" (may be empty)
};

/// SimulatedSegmenter noise model (SIMULATION). Use the presets.
struct SimulatedSegmenterConfig {
  uint64_t seed = 0;
  double miss_base = 0.10;        ///< miss probability of a large, near instance
  double miss_per_5m = 0.15;      ///< + this * (d / 5 m), d = mean depth of its pixels
  int full_size_px = 500;         ///< >= this many pixels: distance model alone
  int min_size_px = 100;          ///< at (and below) this size: miss_at_min_size
  double miss_at_min_size = 0.9;  ///< linear between min_size_px and full_size_px
  double true_confidence_min = 0.45, true_confidence_max = 0.90;
  double false_positive_rate = 0.15;  ///< per frame, times the instance's confusability c ~ U[0,1]
  double false_confidence_min = 0.30, false_confidence_max = 0.65;
  double spurious_stairs_rate = 0.02;          ///< frames with a spurious stairs mask
  int erosion_min_px = 1, erosion_max_px = 2;  ///< mask erosion radius, uniform integer
  double error_scale = 1.0;                    ///< multiplies every error probability (harsh: 2), clamped to 1
  std::string stairs_label = "stairs";
  /// Look-alike categories: every pair inside one group can be confused.
  std::vector<std::vector<std::string>> confusion_groups = default_confusion_groups();

  /// No noise: every visible instance found, confidence 1, no false positives, no erosion.
  static SimulatedSegmenterConfig perfect(uint64_t seed = 0);
  /// The model fixed in advance in issue 5 (defaults above).
  static SimulatedSegmenterConfig paper(uint64_t seed = 0);
  /// paper() with every error rate doubled (miss, false positive, spurious stairs).
  static SimulatedSegmenterConfig harsh(uint64_t seed = 0);
  static std::vector<std::vector<std::string>> default_confusion_groups();
  /// Names the first bad field, e.g. "SimulatedSegmenter.miss_base: must be in [0, 1]".
  [[nodiscard]] Validation validate() const;
};

/// SIMULATION: open-vocabulary segmentation from the simulator's instance ids.
/// Thread-safe (no mutable state).
class SimulatedSegmenter final : public Segmenter {
 public:
  using Config = SimulatedSegmenterConfig;
  /// Throws ConfigError for a bad config or duplicate instance ids.
  SimulatedSegmenter(const Config& config, std::vector<SimInstance> instances);

  /// Requires frame.instance_ids (and frame.depth of the same size for the
  /// distance term; without depth d = 0). ok = false when they are missing.
  [[nodiscard]] SegmentationResult segment(const PerceptionFrame& frame,
                                           std::span<const std::string> queries) const override;

  /// Miss probability of a visible true instance covering `pixels` at mean depth `distance_m`.
  [[nodiscard]] double miss_probability(int pixels, double distance_m) const;
  /// Per-episode confusability c in [0, 1) of an instance (hash of seed and id).
  [[nodiscard]] double confusability(int32_t instance_id) const;
  /// True when categories a and b are look-alikes (same confusion group, a != b).
  [[nodiscard]] bool confusable(std::string_view a, std::string_view b) const;
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const std::vector<SimInstance>& instances() const { return instances_; }

 private:
  Config config_;
  std::vector<SimInstance> instances_;  // categories normalized
  std::vector<std::vector<std::string>> groups_;
};

/// Co-occurrence evidence for one target of the scorer.
struct CoOccurrence {
  std::string target;
  std::vector<std::string> objects;  ///< objects often seen with the target
  std::vector<std::string> rooms;    ///< room types that usually hold it
};

/// SimulatedImageTextScorer settings (SIMULATION; formula in docs/perception.md).
struct SimulatedScorerConfig {
  uint64_t seed = 0;
  double base = 0.05;         ///< score with no evidence
  double k_target = 25.0;     ///< gain per image fraction of the target
  double k_objects = 4.0;     ///< gain per image fraction of co-occurring objects
  double k_rooms = 0.8;       ///< gain per image fraction of instances in the target's rooms
  double noise_sigma = 0.03;  ///< Gaussian noise on the score
  std::vector<CoOccurrence> co_occurrence = default_co_occurrence();
  static std::vector<CoOccurrence> default_co_occurrence();
  /// Names the first bad field.
  [[nodiscard]] Validation validate() const;
};

/// SIMULATION: BLIP-2 stand-in. s = clamp(base + (1 - base)(1 - exp(-(k_t f_t
/// + k_o f_o + k_r f_r))) + sigma * N(0,1), 0, 1), f_* = image fractions of the
/// target, co-occurring objects, and instances in the target's rooms. The
/// target is the longest known category contained in the (normalized) text.
/// Thread-safe.
class SimulatedImageTextScorer final : public ImageTextScorer {
 public:
  using Config = SimulatedScorerConfig;
  SimulatedImageTextScorer(const Config& config, std::vector<SimInstance> instances);
  [[nodiscard]] ScoreResult score(const PerceptionFrame& frame, const std::string& text) const override;
  /// The noise-free part of the score for a frame and text.
  [[nodiscard]] double expected_score(const PerceptionFrame& frame, const std::string& text) const;
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  [[nodiscard]] std::string target_of(const std::string& text) const;
  Config config_;
  std::vector<SimInstance> instances_;
};

namespace internal {
/// Counter-based random number: uniform in [0, 1) from a hash of the keys.
[[nodiscard]] double hash_uniform(uint64_t seed, uint64_t a, uint64_t b, uint64_t c, uint64_t salt);
/// 64-bit FNV-1a of a string (query keys for the hash).
[[nodiscard]] uint64_t hash_string(std::string_view s);
/// Pixel rectangle [u0, u1) x [v0, v1).
struct PixelBox {
  int u0 = 0, v0 = 0, u1 = 0, v1 = 0;
};
/// One instance's pixels in a frame: count, bounding box, depth sum and count of valid depths.
struct InstancePixels {
  int pixels = 0;
  PixelBox box{INT32_MAX, INT32_MAX, 0, 0};
  double depth_sum = 0.0;  ///< valid depths (> 0, finite) summed in pixel (raster) order
  int depth_n = 0;
};
/// Counts the pixels of every instance slot: slot_of(id) is its slot in
/// `out` or -1. Walks runs of one id along each row (one slot lookup and one
/// box update per run); `depth` may be empty.
template <typename SlotOf>
void count_instance_pixels(ImageView<int32_t> ids, ImageView<float> depth, SlotOf&& slot_of,
                           std::span<InstancePixels> out) {
  const bool has_depth = !depth.empty();
  for (int v = 0; v < ids.height; ++v) {
    const int32_t* row = &ids.data[size_t(v) * size_t(ids.width)];
    for (int u = 0; u < ids.width;) {
      const int32_t id = row[u];
      int end = u + 1;
      while (end < ids.width && row[end] == id) ++end;
      const int s = slot_of(id);
      if (s >= 0) {
        InstancePixels& p = out[size_t(s)];
        p.pixels += end - u;
        p.box.u0 = std::min(p.box.u0, u);
        p.box.u1 = std::max(p.box.u1, end);
        p.box.v0 = std::min(p.box.v0, v);
        p.box.v1 = std::max(p.box.v1, v + 1);
        if (has_depth)
          for (int k = u; k < end; ++k) {
            const float d = depth(k, v);
            if (d > 0.0f && std::isfinite(d)) {
              p.depth_sum += d;
              ++p.depth_n;
            }
          }
      }
      u = end;
    }
  }
}
/// Buffers of erode_mask, reused between calls.
struct ErodeScratch {
  std::vector<uint8_t> rows;  // the horizontal pass over the box
  std::vector<int> runs;      // per column of the box: consecutive rows inside
};
/// Erodes a binary mask with a (2r+1)^2 square; pixels outside the image
/// count as outside. Every pixel outside `inside` must be 0: only the box is
/// visited (erosion leaves the rest 0). Returns the pixels left in the mask.
size_t erode_mask(Mask& mask, int radius_px, const PixelBox& inside, ErodeScratch& scratch);
}  // namespace internal

}  // namespace travexplorer
