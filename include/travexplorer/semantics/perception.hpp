#pragma once
/// Perception interfaces of the semantic module (paper Sec. IV): open-vocabulary
/// segmentation (Segmenter) and image-text relevance (ImageTextScorer), with the
/// small owning image types they exchange. The explorer sees only these
/// interfaces; simulated and HTTP model-server backends implement them.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "travexplorer/core/camera.hpp"

namespace travexplorer {

/// Owning 8-bit RGB image, row-major, 3 bytes per pixel in R, G, B order.
struct RgbImage {
  int width = 0, height = 0;
  std::vector<uint8_t> data;  ///< 3 * width * height bytes

  RgbImage() = default;
  /// A width x height image filled with `value` in every channel.
  RgbImage(int width_px, int height_px, uint8_t value = 0)
      : width(width_px), height(height_px), data(size_t(3) * width_px * height_px, value) {}
  [[nodiscard]] bool empty() const { return width <= 0 || height <= 0; }
  [[nodiscard]] uint8_t* pixel(int u, int v) { return data.data() + 3 * (size_t(v) * width + u); }
  [[nodiscard]] const uint8_t* pixel(int u, int v) const { return data.data() + 3 * (size_t(v) * width + u); }
};

/// Owning binary mask, one byte per pixel (0 = outside, non-zero = inside).
struct Mask {
  int width = 0, height = 0;
  std::vector<uint8_t> data;

  Mask() = default;
  Mask(int width_px, int height_px) : width(width_px), height(height_px), data(size_t(width_px) * height_px, 0) {}
  [[nodiscard]] uint8_t& operator()(int u, int v) { return data[size_t(v) * width + u]; }
  [[nodiscard]] uint8_t operator()(int u, int v) const { return data[size_t(v) * width + u]; }
  /// Number of pixels inside the mask. O(pixels).
  [[nodiscard]] size_t count() const {
    size_t n = 0;
    for (uint8_t b : data) n += b != 0;
    return n;
  }
  [[nodiscard]] ImageView<uint8_t> view() const { return {data.data(), width, height}; }
};

/// One segmented region R_q^t with its detection confidence s_q^t in [0, 1].
struct SegmentMask {
  Mask mask;
  double confidence = 0.0;
};

/// The masks found for one text query (zero or more).
struct QueryMasks {
  std::string query;
  std::vector<SegmentMask> masks;
};

/// Everything one camera frame offers a perception backend. Real backends
/// read `rgb`; the simulated ones read the simulator's instance-id image and
/// depth (the views may be empty for a real camera). `frame_id` keys the
/// simulated noise so results do not depend on call order.
struct PerceptionFrame {
  const RgbImage* rgb = nullptr;    ///< may be null for simulated backends
  DepthImageView depth;             ///< z-depth, metres (optional)
  ImageView<int32_t> instance_ids;  ///< simulator only: instance id per pixel, < 0 = none
  uint64_t frame_id = 0;
};

/// Result of one segmentation call: per query (same order as asked) its masks,
/// or ok = false with a readable error (server down, malformed answer); a
/// failed call means "no semantic update this frame", never a crash.
struct SegmentationResult {
  std::vector<QueryMasks> per_query;
  bool ok = true;
  std::string error;
};

/// Open-vocabulary segmentation: RGB + text queries -> masks with confidence.
/// Implementations must be safe to call from a worker thread, concurrently
/// with other const methods of the same object.
class Segmenter {
 public:
  virtual ~Segmenter() = default;
  /// Masks for every query in `queries`; masks have the frame's image size.
  [[nodiscard]] virtual SegmentationResult segment(const PerceptionFrame& frame,
                                                   std::span<const std::string> queries) const = 0;
};

/// Result of one image-text scoring call: score in [0, 1] when ok.
struct ScoreResult {
  double score = 0.0;
  bool ok = true;
  std::string error;
};

/// Image-text relevance (BLIP-2 ITM style): RGB + text -> score s^ in [0, 1].
/// Thread-safe like Segmenter.
class ImageTextScorer {
 public:
  virtual ~ImageTextScorer() = default;
  /// Relevance of `text` to the frame's image.
  [[nodiscard]] virtual ScoreResult score(const PerceptionFrame& frame, const std::string& text) const = 0;
};

/// Lower-case, spaces and '-' turned into '_' ("TV monitor" -> "tv_monitor"),
/// so query text and category names compare equal.
[[nodiscard]] std::string normalize_label(std::string_view text);

}  // namespace travexplorer
