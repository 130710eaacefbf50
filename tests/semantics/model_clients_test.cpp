// HTTP clients of the model servers against a stub server on loopback that
// checks the request fields, answers fixed results or malformed ones; and a
// silent port (listening, never answering) for the timeout path.
#include "travexplorer/semantics/model_server_clients.hpp"

// Same options as Debian's compiled cpp-httplib (see model_server_clients.cpp).
#define CPPHTTPLIB_OPENSSL_SUPPORT
#define CPPHTTPLIB_ZLIB_SUPPORT
#define CPPHTTPLIB_BROTLI_SUPPORT
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <thread>

namespace travexplorer {
namespace {

using nlohmann::json;
constexpr int kW = 64, kH = 48;

TEST(Base64, RoundTripAndRejects) {
  for (size_t n = 0; n < 20; ++n) {
    std::vector<uint8_t> b(n);
    for (size_t i = 0; i < n; ++i) b[i] = uint8_t(i * 37 + 11);
    const std::string e = base64_encode(b);
    EXPECT_EQ(e.size() % 4, 0u);
    auto d = base64_decode(e);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(*d, b);
  }
  const std::vector<uint8_t> man{'M', 'a', 'n'};
  EXPECT_EQ(base64_encode(man), "TWFu");
  EXPECT_EQ(base64_encode(std::vector<uint8_t>{'M'}), "TQ==");
  EXPECT_FALSE(base64_decode("TWF").has_value());
  EXPECT_FALSE(base64_decode("TW!u").has_value());
  EXPECT_FALSE(base64_decode("T===").has_value());
  EXPECT_FALSE(base64_decode("TQ==TWFu").has_value());
}

RgbImage test_image() {
  RgbImage img(kW, kH);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      uint8_t* p = img.pixel(u, v);
      p[0] = uint8_t(u * 4);
      p[1] = uint8_t(v * 5);
      p[2] = 128;
    }
  return img;
}

TEST(LibJpegCodec, RoundTrip) {
  auto codec = make_libjpeg_codec();
  const RgbImage img = test_image();
  const std::string jpg = codec->encode_jpeg(img, 90);
  ASSERT_GT(jpg.size(), 100u);
  EXPECT_EQ(uint8_t(jpg[0]), 0xFF);
  EXPECT_EQ(uint8_t(jpg[1]), 0xD8);
  auto back = codec->decode_jpeg(jpg);
  ASSERT_TRUE(back.has_value());
  ASSERT_EQ(back->width, kW);
  ASSERT_EQ(back->height, kH);
  double err = 0;
  for (size_t i = 0; i < img.data.size(); ++i) err += std::abs(int(img.data[i]) - int(back->data[i]));
  EXPECT_LT(err / img.data.size(), 4.0) << "RGB order and quality 90 kept";
  EXPECT_FALSE(codec->decode_jpeg("not a jpeg").has_value());
}

enum class Mode { Good, MissingField, WrongLengths, BadBase64, WrongMaskSize, NotJson };

// The stub model server: one httplib::Server on 127.0.0.1 with all four routes.
struct StubServer {
  httplib::Server svr;
  std::thread thread;
  int port = 0;
  std::atomic<Mode> mode{Mode::Good};
  std::atomic<int> gdino_calls{0}, sam_calls{0}, itm_calls{0}, yolo_calls{0}, bad_requests{0};
  std::shared_ptr<const ImageCodec> codec = make_libjpeg_codec();

  bool image_ok(const json& j) {
    if (!j.contains("image") || !j["image"].is_string()) return false;
    auto bytes = base64_decode(j["image"].get<std::string>());
    if (!bytes) return false;
    auto img = codec->decode_jpeg({reinterpret_cast<const char*>(bytes->data()), bytes->size()});
    return img && img->width == kW && img->height == kH && img->pixel(kW - 1, 0)[0] > 200 && img->pixel(0, 0)[2] > 100;
  }
  void reply(httplib::Response& res, const json& j) { res.set_content(j.dump(), "application/json"); }

  StubServer() {
    auto detections = [this](httplib::Response& res) {
      const Mode m = mode.load();
      if (m == Mode::NotJson) return res.set_content("<html>oops</html>", "text/html");
      json out = {{"boxes", {{0.1, 0.1, 0.5, 0.5}, {0.5, 0.25, 0.75, 0.75}, {0.0, 0.0, 0.1, 0.1}}},
                  {"logits", {0.62, 0.41, 0.9}},
                  {"phrases", {"bed", "tv monitor", "lamp"}}};
      if (m == Mode::MissingField) out.erase("logits");
      if (m == Mode::WrongLengths) out["phrases"] = {"bed"};
      reply(res, out);
    };
    svr.Post("/gdino", [this, detections](const httplib::Request& req, httplib::Response& res) {
      ++gdino_calls;
      const json j = json::parse(req.body, nullptr, false);
      const bool ok = !j.is_discarded() && image_ok(j) && j.value("caption", "") == "bed . tv monitor ." &&
                      j.value("box_threshold", 0.0) == 0.35 && j.value("text_threshold", 0.0) == 0.25;
      if (!ok) {
        ++bad_requests;
        res.status = 400;
        return;
      }
      detections(res);
    });
    svr.Post("/yolov7", [this, detections](const httplib::Request& req, httplib::Response& res) {
      ++yolo_calls;
      const json j = json::parse(req.body, nullptr, false);
      if (j.is_discarded() || !image_ok(j) || !j.contains("conf_thres") || !j.contains("iou_thres") ||
          !j.contains("agnostic_nms")) {
        ++bad_requests;
        res.status = 400;
        return;
      }
      detections(res);
    });
    svr.Post("/mobile_sam", [this](const httplib::Request& req, httplib::Response& res) {
      ++sam_calls;
      const json j = json::parse(req.body, nullptr, false);
      if (j.is_discarded() || !image_ok(j) || !j.contains("bbox") || !j["bbox"].is_array() || j["bbox"].size() != 4) {
        ++bad_requests;
        res.status = 400;
        return;
      }
      const int x1 = j["bbox"][0], y1 = j["bbox"][1], x2 = j["bbox"][2], y2 = j["bbox"][3];
      std::vector<uint8_t> mask(size_t(kW) * kH, 0);
      for (int v = y1; v < y2; ++v)
        for (int u = x1; u < x2; ++u) mask[size_t(v) * kW + u] = 1;
      const Mode m = mode.load();
      if (m == Mode::WrongMaskSize) mask.resize(mask.size() / 2);
      std::string b64 = base64_encode(mask);
      if (m == Mode::BadBase64) b64[3] = '*';
      json out = {{"cropped_mask", b64}};
      if (m == Mode::MissingField) out = json{{"mask", b64}};
      reply(res, out);
    });
    svr.Post("/blip2itm", [this](const httplib::Request& req, httplib::Response& res) {
      ++itm_calls;
      const json j = json::parse(req.body, nullptr, false);
      if (j.is_discarded() || !image_ok(j) || j.value("txt", "") != "Seems like there is a bed ahead.") {
        ++bad_requests;
        res.status = 400;
        return;
      }
      if (mode.load() == Mode::MissingField) return reply(res, json{{"score", 0.4}});
      reply(res, json{{"response", 0.42}});
    });
    port = svr.bind_to_any_port("127.0.0.1");
    thread = std::thread([this] { svr.listen_after_bind(); });
    for (int i = 0; i < 200 && !svr.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~StubServer() {
    svr.stop();
    thread.join();
  }
};

ModelServerConfig config_for(int port) {
  ModelServerConfig c;
  for (ModelServerEndpoint* ep : {&c.gdino, &c.blip2itm, &c.mobile_sam, &c.yolov7}) {
    ep->port = port;
    ep->connect_timeout_s = 0.5;
    ep->read_timeout_s = 1.0;
    ep->retries = 1;
  }
  return c;
}

TEST(ModelServerConfig, DefaultsValidAndBadFieldNamed) {
  EXPECT_FALSE(ModelServerConfig{}.validate().has_value());
  EXPECT_EQ(ModelServerConfig{}.gdino.port, 12181);
  EXPECT_EQ(ModelServerConfig{}.yolov7.port, 12184);
  ModelServerConfig c;
  c.mobile_sam.port = 0;
  ASSERT_TRUE(c.validate().has_value());
  EXPECT_EQ(c.validate()->field, "ModelServer.mobile_sam.port");
  EXPECT_THROW(ModelServerClient(c, make_libjpeg_codec()), ConfigError);
  EXPECT_THROW(ModelServerClient(ModelServerConfig{}, nullptr), ConfigError);
}

TEST(ModelServerClients, RoundTripWithStubServer) {
  StubServer stub;
  ASSERT_GT(stub.port, 0);
  auto client = std::make_shared<ModelServerClient>(config_for(stub.port), make_libjpeg_codec());
  ModelServerSegmenter seg(client);
  ModelServerScorer scorer(client);
  const RgbImage img = test_image();
  PerceptionFrame frame;
  frame.rgb = &img;
  const std::vector<std::string> queries{"bed", "tv_monitor"};
  const SegmentationResult r = seg.segment(frame, queries);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(stub.bad_requests.load(), 0);
  ASSERT_EQ(r.per_query.size(), 2u);
  ASSERT_EQ(r.per_query[0].masks.size(), 1u);
  ASSERT_EQ(r.per_query[1].masks.size(), 1u);
  EXPECT_DOUBLE_EQ(r.per_query[0].masks[0].confidence, 0.62);
  EXPECT_DOUBLE_EQ(r.per_query[1].masks[0].confidence, 0.41);
  // bed box [0.1, 0.5] x [0.1, 0.5] of 64 x 48 -> pixels [6, 32) x [4, 24).
  const Mask& bed = r.per_query[0].masks[0].mask;
  EXPECT_EQ(bed.width, kW);
  EXPECT_EQ(bed.height, kH);
  EXPECT_EQ(bed.count(), size_t(32 - 6) * (24 - 4));
  EXPECT_TRUE(bed(10, 10));
  EXPECT_FALSE(bed(40, 10));
  EXPECT_EQ(stub.sam_calls.load(), 2) << "the unqueried 'lamp' box gets no SAM call";
  const ScoreResult s = scorer.score(frame, "Seems like there is a bed ahead.");
  ASSERT_TRUE(s.ok) << s.error;
  EXPECT_DOUBLE_EQ(s.score, 0.42);
  // YOLOv7 as the detector.
  ModelServerConfig yc = config_for(stub.port);
  yc.detector = BoxDetector::Yolov7;
  ModelServerSegmenter yseg(std::make_shared<ModelServerClient>(yc, make_libjpeg_codec()));
  const SegmentationResult yr = yseg.segment(frame, queries);
  ASSERT_TRUE(yr.ok) << yr.error;
  EXPECT_EQ(stub.yolo_calls.load(), 1);
  EXPECT_EQ(yr.per_query[0].masks.size(), 1u);
  EXPECT_EQ(stub.bad_requests.load(), 0);
  const ModelServerStats st = client->stats();
  EXPECT_EQ(st.requests, 4u);
  EXPECT_EQ(st.succeeded, 4u);
  EXPECT_EQ(st.malformed, 0u);
}

TEST(ModelServerClients, MalformedResponsesRejectedCountedSkipped) {
  StubServer stub;
  auto client = std::make_shared<ModelServerClient>(config_for(stub.port), make_libjpeg_codec());
  ModelServerSegmenter seg(client);
  ModelServerScorer scorer(client);
  const RgbImage img = test_image();
  PerceptionFrame frame;
  frame.rgb = &img;
  const std::vector<std::string> queries{"bed", "tv_monitor"};
  uint64_t malformed = 0;

  stub.mode = Mode::MissingField;  // detector without logits, SAM without cropped_mask, ITM without response
  SegmentationResult r = seg.segment(frame, queries);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("logits"), std::string::npos) << r.error;
  EXPECT_EQ(client->stats().malformed, ++malformed);
  ScoreResult s = scorer.score(frame, "Seems like there is a bed ahead.");
  EXPECT_FALSE(s.ok);
  EXPECT_EQ(client->stats().malformed, ++malformed);

  stub.mode = Mode::WrongLengths;
  r = seg.segment(frame, queries);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("lengths differ"), std::string::npos) << r.error;
  EXPECT_EQ(client->stats().malformed, ++malformed);

  stub.mode = Mode::NotJson;
  r = seg.segment(frame, queries);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(client->stats().malformed, ++malformed);

  stub.mode = Mode::BadBase64;  // boxes fine, every SAM mask undecodable: boxes skipped
  r = seg.segment(frame, queries);
  EXPECT_TRUE(r.ok);
  EXPECT_TRUE(r.per_query[0].masks.empty());
  EXPECT_TRUE(r.per_query[1].masks.empty());
  EXPECT_NE(r.error.find("base64"), std::string::npos) << r.error;
  malformed += 2;
  EXPECT_EQ(client->stats().malformed, malformed);

  stub.mode = Mode::WrongMaskSize;
  r = seg.segment(frame, queries);
  EXPECT_TRUE(r.ok);
  EXPECT_TRUE(r.per_query[0].masks.empty());
  EXPECT_NE(r.error.find("1536 bytes"), std::string::npos) << r.error;
  malformed += 2;
  EXPECT_EQ(client->stats().malformed, malformed);
  EXPECT_EQ(stub.bad_requests.load(), 0);
}

TEST(ModelServerClients, SilentPortTimesOutCleanly) {
  // A listening socket that never accepts or answers.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(fd, 16), 0);
  socklen_t len = sizeof(addr);
  ASSERT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const int port = ntohs(addr.sin_port);

  ModelServerConfig c = config_for(port);
  for (ModelServerEndpoint* ep : {&c.gdino, &c.blip2itm}) ep->read_timeout_s = 0.3;
  auto client = std::make_shared<ModelServerClient>(c, make_libjpeg_codec());
  ModelServerSegmenter seg(client);
  ModelServerScorer scorer(client);
  const RgbImage img = test_image();
  PerceptionFrame frame;
  frame.rgb = &img;
  const std::vector<std::string> queries{"bed"};
  const auto t0 = std::chrono::steady_clock::now();
  const SegmentationResult r = seg.segment(frame, queries);
  const ScoreResult s = scorer.score(frame, "Seems like there is a bed ahead.");
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(r.error.find("/gdino"), std::string::npos) << r.error;
  EXPECT_LT(elapsed, 3.0) << "2 calls x 2 attempts x 0.3 s, never a hang";
  EXPECT_GT(elapsed, 1.0);
  const ModelServerStats st = client->stats();
  EXPECT_EQ(st.requests, 2u);
  EXPECT_EQ(st.transport_failures, 2u);
  EXPECT_EQ(st.retries, 2u);
  EXPECT_EQ(st.timeouts, 4u);
  ::close(fd);

  // A port nobody listens on (just closed): refused at once, also reported.
  const auto t1 = std::chrono::steady_clock::now();
  const SegmentationResult dead = seg.segment(frame, queries);
  EXPECT_FALSE(dead.ok);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 2.0);
}

}  // namespace
}  // namespace travexplorer
