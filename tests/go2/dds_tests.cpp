// DDS loopback: a Unitree-side test peer (this process) subscribes to
// rt/api/sport/request and publishes rt/sportmodestate; a forked child runs
// DdsSportClient behind the VelocityLimiter the way travexplorer-go2 does.
// Checks api_id, the JSON fields, noreply, the limits, StopMove, and that the
// client reads the state. A domain id unique to this run avoids cross-talk.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>
#include <vector>
#include <nlohmann/json.hpp>

#include "dds_sport.hpp"
#include "safety.hpp"
#include "unitree_api.h"
#include "unitree_go.h"

namespace travexplorer::go2 {
namespace {

constexpr int kMoves = 30;

int unique_domain() { return 1 + int(getpid() % 200); }

void use_loopback() {
  // Loopback only, unicast discovery: no traffic leaves the machine.
  setenv("CYCLONEDDS_URI",
         "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>",
         1);
}

// The robot side of the child: limited Move commands, StopMove, then wait for the state.
int run_client(int domain) {
  try {
    DdsSportClient client(domain);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // discovery
    VelocityLimiter limiter;
    for (int i = 0; i < kMoves; ++i) {
      client.move(limiter.limit({3.0, 0.4, -5.0}, 0.1));  // far beyond every limit
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    client.stop_move();
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
      if (auto s = client.poll_state(); s && s->samples > 0) {
        const bool ok =
            std::abs(s->position[0] - 1.5) < 1e-5 && std::abs(s->yaw_speed_radps - 0.25) < 1e-6 && s->mode == 1;
        // Keep the writer alive long enough for the peer to read everything.
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        return ok ? 0 : 3;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return 2;
  } catch (...) {
    return 4;
  }
}

TEST(DdsSport, MoveParameterJson) {
  const auto j = nlohmann::json::parse(move_parameter_json({0.5, -0.1, 0.25}));
  EXPECT_DOUBLE_EQ(j.at("x").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j.at("y").get<double>(), -0.1);
  EXPECT_DOUBLE_EQ(j.at("z").get<double>(), 0.25);
  const auto n = nlohmann::json::parse(move_parameter_json({std::nan(""), 0, 0}));
  EXPECT_DOUBLE_EQ(n.at("x").get<double>(), 0.0);  // never NaN on the wire
}

TEST(DdsSport, LoopbackPeerSeesLimitedMovesStopMoveAndAnswersWithState) {
  use_loopback();
  const int domain = unique_domain();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(run_client(domain));

  const dds_entity_t pp = dds_create_participant(dds_domainid_t(domain), nullptr, nullptr);
  ASSERT_GT(pp, 0);
  const dds_entity_t req_topic =
      dds_create_topic(pp, &unitree_api_msg_dds__Request__desc, kSportRequestTopic, nullptr, nullptr);
  const dds_entity_t state_topic =
      dds_create_topic(pp, &unitree_go_msg_dds__SportModeState__desc, kSportStateTopic, nullptr, nullptr);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t reader = dds_create_reader(pp, req_topic, qos, nullptr);
  dds_delete_qos(qos);
  const dds_entity_t writer = dds_create_writer(pp, state_topic, nullptr, nullptr);
  ASSERT_GT(reader, 0);
  ASSERT_GT(writer, 0);

  struct Seen {
    int64_t id, api_id;
    bool noreply;
    std::string parameter;
  };
  std::vector<Seen> seen;
  int status = -1;
  const auto t0 = std::chrono::steady_clock::now();
  unitree_go_msg_dds__SportModeState_ state{};
  state.mode = 1;
  state.position[0] = 1.5f;
  state.yaw_speed = 0.25f;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
    void* samples[16] = {};
    dds_sample_info_t infos[16];
    const int n = dds_take(reader, samples, infos, 16, 16);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* r = static_cast<const unitree_api_msg_dds__Request_*>(samples[i]);
      seen.push_back({r->header.identity.id, r->header.identity.api_id, r->header.policy.noreply,
                      r->parameter ? r->parameter : ""});
    }
    if (n > 0) dds_return_loan(reader, samples, n);
    ++state.stamp.nanosec;
    dds_write(writer, &state);
    const pid_t w = waitpid(child, &status, WNOHANG);
    if (w == child) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Drain what arrived just before the child exited.
  {
    void* samples[16] = {};
    dds_sample_info_t infos[16];
    int n;
    while ((n = dds_take(reader, samples, infos, 16, 16)) > 0) {
      for (int i = 0; i < n; ++i)
        if (infos[i].valid_data) {
          const auto* r = static_cast<const unitree_api_msg_dds__Request_*>(samples[i]);
          seen.push_back({r->header.identity.id, r->header.identity.api_id, r->header.policy.noreply,
                          r->parameter ? r->parameter : ""});
        }
      dds_return_loan(reader, samples, n);
    }
  }
  dds_delete(pp);
  if (status == -1) {
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    FAIL() << "client did not finish";
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "client: 2 = no state received, 3 = wrong state, 4 = DDS error";

  ASSERT_EQ(seen.size(), size_t(kMoves + 1));
  const VelocityLimitsConfig limits;
  double prev_x = 0, prev_y = 0;
  for (int i = 0; i < kMoves; ++i) {
    const Seen& s = seen[size_t(i)];
    EXPECT_EQ(s.api_id, 1008);
    EXPECT_TRUE(s.noreply);
    EXPECT_EQ(s.id, i + 1);
    const auto j = nlohmann::json::parse(s.parameter);
    ASSERT_EQ(j.size(), 3u) << s.parameter;
    const double x = j.at("x").get<double>(), y = j.at("y").get<double>(), z = j.at("z").get<double>();
    EXPECT_LE(std::hypot(x, y), limits.v_max_mps + 1e-4);
    EXPECT_LE(std::abs(z), limits.yaw_rate_max_radps + 1e-4);
    EXPECT_NEAR(z, -1.0, 1e-4);
    EXPECT_LE(std::hypot(x - prev_x, y - prev_y), limits.a_max_mps2 * 0.1 + 2e-4);  // a_max over 0.1 s
    EXPECT_GT(x, prev_x);
    prev_x = x;
    prev_y = y;
  }
  EXPECT_EQ(seen.back().api_id, 1003);
  EXPECT_EQ(seen.back().parameter, "{}");
  EXPECT_TRUE(seen.back().noreply);
}

}  // namespace
}  // namespace travexplorer::go2
