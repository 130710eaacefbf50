// libFuzzer target: model-server responses. An in-process HTTP server on
// 127.0.0.1 answers every route with the fuzz input; the first byte picks the
// call (/gdino, /yolov7, /mobile_sam, /blip2itm, the full segmenter) and the
// HTTP status. For the segmenter the body is "<detector answer>\0<SAM answer>".
// A malformed answer must give ok = false with a reason and count as
// malformed; an accepted one must satisfy the documented ranges. base64_decode
// gets the raw bytes as well.
// Eigen (via our headers) before httplib: <resolv.h> defines `_res`.
#include "travexplorer/semantics/model_server_clients.hpp"

#define CPPHTTPLIB_OPENSSL_SUPPORT
#define CPPHTTPLIB_ZLIB_SUPPORT
#define CPPHTTPLIB_BROTLI_SUPPORT
#include <httplib.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <string>
#include <thread>

#include "fuzz_common.hpp"

namespace {

constexpr int kWidth = 8, kHeight = 6;

struct StubServer {
  httplib::Server svr;
  std::thread thread;
  int port = 0;
  std::mutex mutex;
  std::string detector_body, sam_body;
  int status = 200;

  StubServer() {
    auto answer = [this](bool sam) {
      return [this, sam](const httplib::Request&, httplib::Response& res) {
        std::lock_guard<std::mutex> lock(mutex);
        res.status = status;
        res.set_content(sam ? sam_body : detector_body, "application/json");
      };
    };
    svr.Post("/gdino", answer(false));
    svr.Post("/yolov7", answer(false));
    svr.Post("/blip2itm", answer(false));
    svr.Post("/mobile_sam", answer(true));
    port = svr.bind_to_any_port("127.0.0.1");
    if (port <= 0) __builtin_trap();
    thread = std::thread([this] { svr.listen_after_bind(); });
    while (!svr.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
};

StubServer& server() {
  static StubServer* s = new StubServer();  // never destroyed: libFuzzer exits with the thread running
  return *s;
}

std::shared_ptr<const travexplorer::ModelServerClient> client() {
  static const auto c = [] {
    travexplorer::ModelServerConfig config;
    for (auto* ep : {&config.gdino, &config.yolov7, &config.mobile_sam, &config.blip2itm}) {
      ep->port = server().port;
      ep->retries = 0;
      ep->connect_timeout_s = 2.0;
      ep->read_timeout_s = 5.0;
    }
    return std::make_shared<const travexplorer::ModelServerClient>(config, travexplorer::make_libjpeg_codec());
  }();
  return c;
}

void check_boxes(const travexplorer::DetectionsResult& r) {
  if (!r.ok) {
    TRAVEXPLORER_FUZZ_CHECK(!r.error.empty() && r.boxes.empty());
    return;
  }
  for (const auto& b : r.boxes) {
    TRAVEXPLORER_FUZZ_CHECK(0 <= b.x1 && b.x1 <= b.x2 && b.x2 <= kWidth);
    TRAVEXPLORER_FUZZ_CHECK(0 <= b.y1 && b.y1 <= b.y2 && b.y2 <= kHeight);
    TRAVEXPLORER_FUZZ_CHECK(0 <= b.confidence && b.confidence <= 1);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace travexplorer;
  if (size < 1) return 0;
  const std::string body(reinterpret_cast<const char*>(data + 1), size - 1);
  (void)base64_decode(body);
  StubServer& s = server();
  const int mode = data[0] % 5;
  {
    std::lock_guard<std::mutex> lock(s.mutex);
    s.status = (data[0] & 0x80) ? ((data[0] & 0x40) ? 500 : 404) : 200;
    const size_t nul = body.find('\0');
    s.detector_body = mode == 4 ? body.substr(0, nul) : body;
    s.sam_body = mode == 4 ? (nul == std::string::npos ? std::string() : body.substr(nul + 1)) : body;
  }
  const auto c = client();
  const std::string image_b64 = "AAAA";
  const std::vector<std::string> queries{"chair", "couch"};
  switch (mode) {
    case 0: check_boxes(c->detect_gdino(image_b64, kWidth, kHeight, queries)); break;
    case 1: check_boxes(c->detect_yolov7(image_b64, kWidth, kHeight)); break;
    case 2: {
      const MaskResult m = c->segment_box(image_b64, kWidth, kHeight, Box2D{1, 1, 5, 4, 0.9, "chair"});
      if (m.ok) {
        TRAVEXPLORER_FUZZ_CHECK(m.mask.width == kWidth && m.mask.height == kHeight);
        TRAVEXPLORER_FUZZ_CHECK(m.mask.data.size() == size_t(kWidth) * kHeight);
      } else {
        TRAVEXPLORER_FUZZ_CHECK(!m.error.empty());
      }
      break;
    }
    case 3: {
      const ScoreResult r = c->itm_score(image_b64, "Seems like there is a chair ahead.");
      if (r.ok)
        TRAVEXPLORER_FUZZ_CHECK(std::isfinite(r.score) && 0 <= r.score && r.score <= 1);
      else
        TRAVEXPLORER_FUZZ_CHECK(!r.error.empty());
      break;
    }
    default: {
      static const ModelServerSegmenter segmenter(c);
      static const RgbImage rgb(kWidth, kHeight, 128);
      PerceptionFrame frame;
      frame.rgb = &rgb;
      const SegmentationResult r = segmenter.segment(frame, queries);
      if (r.ok) {
        TRAVEXPLORER_FUZZ_CHECK(r.per_query.size() == queries.size());
        for (const auto& q : r.per_query)
          for (const auto& m : q.masks) TRAVEXPLORER_FUZZ_CHECK(m.mask.width == kWidth && m.mask.height == kHeight);
      } else {
        TRAVEXPLORER_FUZZ_CHECK(!r.error.empty());
      }
      break;
    }
  }
  return 0;
}
