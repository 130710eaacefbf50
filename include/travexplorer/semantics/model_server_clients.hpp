#pragma once
/// HTTP clients of the VLFM / ApexNav model servers (INTERFACES.md section 2):
/// /gdino and /yolov7 boxes, /mobile_sam masks from boxes, /blip2itm scores,
/// with images sent as base64 of a JPEG of the RGB array. A dead or slow
/// server times out (per-request connect/read timeouts, bounded retries) and
/// yields ok = false with a reason; malformed answers are rejected, counted
/// and skipped. The JPEG codec is injected (make_libjpeg_codec() is the
/// libjpeg implementation) so the clients can be tested with a stub.

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/semantics/perception.hpp"

namespace travexplorer {

/// Standard base64 (RFC 4648, '=' padding) of bytes.
[[nodiscard]] std::string base64_encode(std::span<const uint8_t> bytes);
/// Inverse of base64_encode; nullopt for characters outside the alphabet,
/// a length that is not a multiple of 4 or misplaced padding.
[[nodiscard]] std::optional<std::vector<uint8_t>> base64_decode(std::string_view text);

/// JPEG encoder/decoder for RgbImage (RGB order). Thread-safe.
class ImageCodec {
 public:
  virtual ~ImageCodec() = default;
  /// JPEG bytes of `image` at `quality` (1..100).
  [[nodiscard]] virtual std::string encode_jpeg(const RgbImage& image, int quality) const = 0;
  /// Decoded image, or nullopt for data that is not a JPEG.
  [[nodiscard]] virtual std::optional<RgbImage> decode_jpeg(std::string_view jpeg) const = 0;
};
/// The libjpeg(-turbo) codec (link with libjpeg).
[[nodiscard]] std::shared_ptr<const ImageCodec> make_libjpeg_codec();

/// Where one model server listens and how patiently to talk to it.
struct ModelServerEndpoint {
  std::string host = "127.0.0.1";
  int port = 0;
  double connect_timeout_s = 1.0;
  double read_timeout_s = 3.0;  ///< also the write timeout
  int retries = 1;              ///< extra attempts after a transport failure or HTTP 5xx
  /// Names the bad field with `prefix`, e.g. "ModelServer.gdino.port: must be in 1..65535".
  [[nodiscard]] Validation validate(const std::string& prefix) const;
};

/// Which box detector answers the open-vocabulary queries.
enum class BoxDetector : uint8_t { GroundingDino, Yolov7 };
/// The detector as the model-server configuration spells it ("gdino", "yolov7").
[[nodiscard]] const char* to_string(BoxDetector detector);

/// Model-server settings (ports and thresholds of VLFM / ApexNav).
struct ModelServerConfig {
  ModelServerEndpoint gdino{"127.0.0.1", 12181};
  ModelServerEndpoint blip2itm{"127.0.0.1", 12182};
  ModelServerEndpoint mobile_sam{"127.0.0.1", 12183};
  ModelServerEndpoint yolov7{"127.0.0.1", 12184};
  BoxDetector detector = BoxDetector::GroundingDino;
  double box_threshold = 0.35;    ///< /gdino (ApexNav)
  double text_threshold = 0.25;   ///< /gdino (ApexNav)
  double yolo_conf_thres = 0.25;  ///< /yolov7 (ApexNav)
  double yolo_iou_thres = 0.45;   ///< /yolov7 (ApexNav)
  bool yolo_agnostic_nms = false;
  int jpeg_quality = 90;
  /// Names the first bad field.
  [[nodiscard]] Validation validate() const;
};

/// A detector box in pixels with its logit and phrase.
struct Box2D {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;  ///< pixels, x right, y down
  double confidence = 0;
  std::string phrase;
};

/// Boxes of one detector call, or ok = false with the reason.
struct DetectionsResult {
  std::vector<Box2D> boxes;
  bool ok = true;
  std::string error;
};

/// A SAM mask, or ok = false with the reason.
struct MaskResult {
  Mask mask;
  bool ok = true;
  std::string error;
};

/// Counters of one client (atomic; read any time).
struct ModelServerStats {
  uint64_t requests = 0;  ///< calls made (each may take several attempts)
  uint64_t succeeded = 0;
  uint64_t transport_failures = 0;  ///< calls that failed on connect/timeout/HTTP status after all retries
  uint64_t timeouts = 0;            ///< attempts that ended in a connect or read timeout
  uint64_t retries = 0;             ///< extra attempts
  uint64_t malformed = 0;           ///< answers rejected as malformed
};

/// Raw clients of the four routes. Thread-safe: every call opens its own connection.
class ModelServerClient {
 public:
  using Config = ModelServerConfig;
  /// Throws ConfigError for a bad config or a null codec.
  ModelServerClient(const Config& config, std::shared_ptr<const ImageCodec> codec);

  /// base64 of the JPEG of `image` (what every route sends as `image`).
  [[nodiscard]] std::string encode_image(const RgbImage& image) const;
  /// /gdino with caption "q1 . q2 ." (boxes returned in pixels).
  [[nodiscard]] DetectionsResult detect_gdino(const std::string& image_b64, int width, int height,
                                              std::span<const std::string> queries) const;
  /// /yolov7 (boxes returned in pixels).
  [[nodiscard]] DetectionsResult detect_yolov7(const std::string& image_b64, int width, int height) const;
  /// /mobile_sam for one pixel box; the mask must be width x height.
  [[nodiscard]] MaskResult segment_box(const std::string& image_b64, int width, int height, const Box2D& box) const;
  /// /blip2itm; the cosine score is clamped to [0, 1].
  [[nodiscard]] ScoreResult itm_score(const std::string& image_b64, const std::string& text) const;

  [[nodiscard]] ModelServerStats stats() const;
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  struct Counters {
    std::atomic<uint64_t> requests{0}, succeeded{0}, transport_failures{0}, timeouts{0}, retries{0}, malformed{0};
  };
  /// POSTs JSON; returns the body or nullopt with `error` set (counted).
  std::optional<std::string> post(const ModelServerEndpoint& ep, const char* path, const std::string& body,
                                  std::string& error) const;
  DetectionsResult parse_detections(const std::string& body, const char* route, int width, int height) const;
  void count_malformed() const { ++counters_->malformed; }

  Config config_;
  std::shared_ptr<const ImageCodec> codec_;
  std::unique_ptr<Counters> counters_;
};

/// Segmenter over the model servers: detector boxes (GroundingDINO or
/// YOLOv7) -> one /mobile_sam mask per box -> per-query masks with the box
/// logit as confidence. A box is assigned to the query whose normalized text
/// equals, contains or is contained in the box phrase. A failed detector call
/// fails the frame (ok = false); a failed or malformed SAM answer drops that box.
class ModelServerSegmenter final : public Segmenter {
 public:
  explicit ModelServerSegmenter(std::shared_ptr<const ModelServerClient> client);
  [[nodiscard]] SegmentationResult segment(const PerceptionFrame& frame,
                                           std::span<const std::string> queries) const override;

 private:
  std::shared_ptr<const ModelServerClient> client_;
};

/// ImageTextScorer over /blip2itm. The text is sent as given (VLFM's prompt is
/// "Seems like there is a <target> ahead.").
class ModelServerScorer final : public ImageTextScorer {
 public:
  explicit ModelServerScorer(std::shared_ptr<const ModelServerClient> client);
  [[nodiscard]] ScoreResult score(const PerceptionFrame& frame, const std::string& text) const override;

 private:
  std::shared_ptr<const ModelServerClient> client_;
};

}  // namespace travexplorer
