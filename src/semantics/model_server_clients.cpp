// Eigen (via our headers) first: httplib pulls in <resolv.h>, whose `_res`
// macro breaks Eigen's parameter names.
#include "travexplorer/semantics/model_server_clients.hpp"

// Debian's cpp-httplib is a compiled library built with these options; the
// header must see the same ones so its classes match the library's layout.
#define CPPHTTPLIB_OPENSSL_SUPPORT
#define CPPHTTPLIB_ZLIB_SUPPORT
#define CPPHTTPLIB_BROTLI_SUPPORT
#include <httplib.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace travexplorer {

using nlohmann::json;

const char* to_string(BoxDetector detector) {
  switch (detector) {
    case BoxDetector::GroundingDino: return "gdino";
    case BoxDetector::Yolov7: return "yolov7";
  }
  return "?";
}
Validation ModelServerEndpoint::validate(const std::string& prefix) const {
  if (host.empty()) return ConfigIssue{prefix + ".host", "must not be empty"};
  if (port < 1 || port > 65535)
    return ConfigIssue{prefix + ".port", "must be in 1..65535 (got " + std::to_string(port) + ")"};
  if (!(connect_timeout_s > 0) || !std::isfinite(connect_timeout_s))
    return ConfigIssue{prefix + ".connect_timeout_s", "must be finite and > 0"};
  if (!(read_timeout_s > 0) || !std::isfinite(read_timeout_s))
    return ConfigIssue{prefix + ".read_timeout_s", "must be finite and > 0"};
  if (retries < 0 || retries > 10)
    return ConfigIssue{prefix + ".retries", "must be in 0..10 (got " + std::to_string(retries) + ")"};
  return std::nullopt;
}

Validation ModelServerConfig::validate() const {
  if (auto v = gdino.validate("ModelServer.gdino")) return v;
  if (auto v = blip2itm.validate("ModelServer.blip2itm")) return v;
  if (auto v = mobile_sam.validate("ModelServer.mobile_sam")) return v;
  if (auto v = yolov7.validate("ModelServer.yolov7")) return v;
  auto unit = [](double x) { return x >= 0 && x <= 1; };
  if (!unit(box_threshold)) return ConfigIssue{"ModelServer.box_threshold", "must be in [0, 1]"};
  if (!unit(text_threshold)) return ConfigIssue{"ModelServer.text_threshold", "must be in [0, 1]"};
  if (!unit(yolo_conf_thres)) return ConfigIssue{"ModelServer.yolo_conf_thres", "must be in [0, 1]"};
  if (!unit(yolo_iou_thres)) return ConfigIssue{"ModelServer.yolo_iou_thres", "must be in [0, 1]"};
  if (jpeg_quality < 1 || jpeg_quality > 100) return ConfigIssue{"ModelServer.jpeg_quality", "must be in 1..100"};
  return std::nullopt;
}

ModelServerClient::ModelServerClient(const Config& config, std::shared_ptr<const ImageCodec> codec)
    : config_(config), codec_(std::move(codec)), counters_(std::make_unique<Counters>()) {
  ensure_valid(config_);
  if (!codec_) throw ConfigError({"ModelServerClient.codec", "an ImageCodec is required"});
}

ModelServerStats ModelServerClient::stats() const {
  const Counters& c = *counters_;
  return {c.requests.load(), c.succeeded.load(), c.transport_failures.load(),
          c.timeouts.load(), c.retries.load(),   c.malformed.load()};
}

std::string ModelServerClient::encode_image(const RgbImage& image) const {
  const std::string jpeg = codec_->encode_jpeg(image, config_.jpeg_quality);
  return base64_encode({reinterpret_cast<const uint8_t*>(jpeg.data()), jpeg.size()});
}

namespace {
void set_timeout(httplib::Client& cli, double connect_s, double read_s) {
  auto split = [](double s, time_t& sec, time_t& usec) {
    sec = time_t(s);
    usec = time_t((s - double(sec)) * 1e6);
  };
  time_t s = 0, us = 0;
  split(connect_s, s, us);
  cli.set_connection_timeout(s, us);
  split(read_s, s, us);
  cli.set_read_timeout(s, us);
  cli.set_write_timeout(s, us);
}
}  // namespace

std::optional<std::string> ModelServerClient::post(const ModelServerEndpoint& ep, const char* path,
                                                   const std::string& body, std::string& error) const {
  Counters& c = *counters_;
  ++c.requests;
  const std::string where = std::string(path) + " at " + ep.host + ":" + std::to_string(ep.port);
  for (int attempt = 0; attempt <= ep.retries; ++attempt) {
    if (attempt > 0) ++c.retries;
    httplib::Client cli(ep.host, ep.port);
    set_timeout(cli, ep.connect_timeout_s, ep.read_timeout_s);
    cli.set_keep_alive(false);
    httplib::Result res = cli.Post(path, body, "application/json");
    if (!res) {
      const httplib::Error e = res.error();
      if (e == httplib::Error::Read || e == httplib::Error::ConnectionTimeout || e == httplib::Error::Write)
        ++c.timeouts;
      error = where + ": " + httplib::to_string(e) + " (attempt " + std::to_string(attempt + 1) + " of " +
              std::to_string(ep.retries + 1) + ")";
      continue;
    }
    if (res->status >= 500) {
      error = where + ": HTTP " + std::to_string(res->status);
      continue;
    }
    if (res->status != 200) {
      error = where + ": HTTP " + std::to_string(res->status);
      break;
    }
    return std::move(res->body);
  }
  ++c.transport_failures;
  return std::nullopt;
}

namespace {
std::string caption_of(std::span<const std::string> queries) {
  std::string caption;
  for (const auto& q : queries) {
    std::string t = q;
    std::replace(t.begin(), t.end(), '_', ' ');
    caption += t + " . ";
  }
  if (!caption.empty()) caption.pop_back();
  return caption;
}
}  // namespace

DetectionsResult ModelServerClient::parse_detections(const std::string& body, const char* route, int width,
                                                     int height) const {
  DetectionsResult out;
  auto fail = [&](const std::string& why) {
    count_malformed();
    out.ok = false;
    out.boxes.clear();
    out.error = std::string(route) + ": malformed response: " + why;
    return out;
  };
  const json j = json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
  for (const char* key : {"boxes", "logits", "phrases"})
    if (!j.contains(key) || !j[key].is_array()) return fail(std::string("missing array '") + key + "'");
  const json &boxes = j["boxes"], &logits = j["logits"], &phrases = j["phrases"];
  if (boxes.size() != logits.size() || boxes.size() != phrases.size())
    return fail("boxes/logits/phrases lengths differ (" + std::to_string(boxes.size()) + "/" +
                std::to_string(logits.size()) + "/" + std::to_string(phrases.size()) + ")");
  for (size_t i = 0; i < boxes.size(); ++i) {
    const json& b = boxes[i];
    if (!b.is_array() || b.size() != 4) return fail("box " + std::to_string(i) + " is not [x1, y1, x2, y2]");
    double v[4];
    for (int k = 0; k < 4; ++k) {
      if (!b[size_t(k)].is_number()) return fail("box " + std::to_string(i) + " has a non-number");
      v[k] = b[size_t(k)].get<double>();
      if (!std::isfinite(v[k]) || v[k] < -0.01 || v[k] > 1.01)
        return fail("box " + std::to_string(i) + " is not normalised to [0, 1]");
    }
    if (v[2] < v[0] || v[3] < v[1]) return fail("box " + std::to_string(i) + " has x2 < x1 or y2 < y1");
    if (!logits[i].is_number() || !std::isfinite(logits[i].get<double>()))
      return fail("logit " + std::to_string(i) + " is not a number");
    if (!phrases[i].is_string()) return fail("phrase " + std::to_string(i) + " is not a string");
    Box2D box;
    box.x1 = std::clamp(v[0], 0.0, 1.0) * width;
    box.y1 = std::clamp(v[1], 0.0, 1.0) * height;
    box.x2 = std::clamp(v[2], 0.0, 1.0) * width;
    box.y2 = std::clamp(v[3], 0.0, 1.0) * height;
    box.confidence = std::clamp(logits[i].get<double>(), 0.0, 1.0);
    box.phrase = phrases[i].get<std::string>();
    out.boxes.push_back(std::move(box));
  }
  ++counters_->succeeded;
  return out;
}

DetectionsResult ModelServerClient::detect_gdino(const std::string& image_b64, int width, int height,
                                                 std::span<const std::string> queries) const {
  const json req = {{"image", image_b64},
                    {"caption", caption_of(queries)},
                    {"box_threshold", config_.box_threshold},
                    {"text_threshold", config_.text_threshold}};
  DetectionsResult out;
  auto body = post(config_.gdino, "/gdino", req.dump(), out.error);
  if (!body) {
    out.ok = false;
    return out;
  }
  return parse_detections(*body, "/gdino", width, height);
}

DetectionsResult ModelServerClient::detect_yolov7(const std::string& image_b64, int width, int height) const {
  const json req = {{"image", image_b64},
                    {"agnostic_nms", config_.yolo_agnostic_nms},
                    {"conf_thres", config_.yolo_conf_thres},
                    {"iou_thres", config_.yolo_iou_thres}};
  DetectionsResult out;
  auto body = post(config_.yolov7, "/yolov7", req.dump(), out.error);
  if (!body) {
    out.ok = false;
    return out;
  }
  return parse_detections(*body, "/yolov7", width, height);
}

MaskResult ModelServerClient::segment_box(const std::string& image_b64, int width, int height, const Box2D& box) const {
  const json req = {
      {"image", image_b64},
      {"bbox", {int(std::floor(box.x1)), int(std::floor(box.y1)), int(std::ceil(box.x2)), int(std::ceil(box.y2))}}};
  MaskResult out;
  auto fail = [&](const std::string& why) {
    count_malformed();
    out.ok = false;
    out.mask = {};
    out.error = "/mobile_sam: malformed response: " + why;
    return out;
  };
  auto body = post(config_.mobile_sam, "/mobile_sam", req.dump(), out.error);
  if (!body) {
    out.ok = false;
    return out;
  }
  const json j = json::parse(*body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
  if (!j.contains("cropped_mask") || !j["cropped_mask"].is_string()) return fail("missing string 'cropped_mask'");
  auto bytes = base64_decode(j["cropped_mask"].get_ref<const std::string&>());
  if (!bytes) return fail("'cropped_mask' is not valid base64");
  if (bytes->size() != size_t(width) * height)
    return fail("mask has " + std::to_string(bytes->size()) + " bytes, the image " + std::to_string(width) + "x" +
                std::to_string(height) + " needs " + std::to_string(size_t(width) * height));
  out.mask.width = width;
  out.mask.height = height;
  out.mask.data = std::move(*bytes);
  for (uint8_t& b : out.mask.data) b = b != 0;
  ++counters_->succeeded;
  return out;
}

ScoreResult ModelServerClient::itm_score(const std::string& image_b64, const std::string& text) const {
  const json req = {{"image", image_b64}, {"txt", text}};
  ScoreResult out;
  auto body = post(config_.blip2itm, "/blip2itm", req.dump(), out.error);
  if (!body) {
    out.ok = false;
    return out;
  }
  const json j = json::parse(*body, nullptr, false);
  const char* key = nullptr;
  if (!j.is_discarded() && j.is_object()) {
    if (j.contains("response") && j["response"].is_number())
      key = "response";
    else if (j.contains("itm score") && j["itm score"].is_number())
      key = "itm score";
  }
  if (key == nullptr || !std::isfinite(j[key].get<double>())) {
    count_malformed();
    out.ok = false;
    out.error = "/blip2itm: malformed response: missing number 'response'";
    return out;
  }
  out.score = std::clamp(j[key].get<double>(), 0.0, 1.0);
  ++counters_->succeeded;
  return out;
}

ModelServerSegmenter::ModelServerSegmenter(std::shared_ptr<const ModelServerClient> client)
    : client_(std::move(client)) {
  TRAVEXPLORER_ASSERT(client_ != nullptr, "ModelServerSegmenter needs a client");
}

SegmentationResult ModelServerSegmenter::segment(const PerceptionFrame& frame,
                                                 std::span<const std::string> queries) const {
  SegmentationResult out;
  if (frame.rgb == nullptr || frame.rgb->empty()) {
    out.ok = false;
    out.error = "ModelServerSegmenter: the frame has no RGB image";
    return out;
  }
  const RgbImage& rgb = *frame.rgb;
  const std::string img = client_->encode_image(rgb);
  const DetectionsResult det = client_->config().detector == BoxDetector::GroundingDino
                                   ? client_->detect_gdino(img, rgb.width, rgb.height, queries)
                                   : client_->detect_yolov7(img, rgb.width, rgb.height);
  if (!det.ok) {
    out.ok = false;
    out.error = det.error;
    return out;
  }
  std::vector<std::string> norm;
  for (const auto& q : queries) {
    norm.push_back(normalize_label(q));
    out.per_query.push_back({q, {}});
  }
  for (const Box2D& box : det.boxes) {
    const std::string p = normalize_label(box.phrase);
    int q = -1;
    for (size_t i = 0; i < norm.size() && q < 0; ++i)
      if (p == norm[i]) q = int(i);
    for (size_t i = 0; i < norm.size() && q < 0; ++i)
      if (!p.empty() && (p.find(norm[i]) != std::string::npos || norm[i].find(p) != std::string::npos)) q = int(i);
    if (q < 0) continue;
    MaskResult m = client_->segment_box(img, rgb.width, rgb.height, box);
    if (!m.ok) {
      out.error = m.error;  // this box is skipped; the frame stays usable
      continue;
    }
    out.per_query[size_t(q)].masks.push_back({std::move(m.mask), box.confidence});
  }
  return out;
}

ModelServerScorer::ModelServerScorer(std::shared_ptr<const ModelServerClient> client) : client_(std::move(client)) {
  TRAVEXPLORER_ASSERT(client_ != nullptr, "ModelServerScorer needs a client");
}

ScoreResult ModelServerScorer::score(const PerceptionFrame& frame, const std::string& text) const {
  if (frame.rgb == nullptr || frame.rgb->empty()) return {0.0, false, "ModelServerScorer: the frame has no RGB image"};
  return client_->itm_score(client_->encode_image(*frame.rgb), text);
}

}  // namespace travexplorer
