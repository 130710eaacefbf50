#include "dds_sport.hpp"

#include <dds/dds.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "travexplorer/core/error.hpp"
#include "unitree_api.h"
#include "unitree_go.h"

namespace travexplorer::go2 {
namespace {

std::string number(double x) {
  if (!std::isfinite(x)) x = 0.0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", x);
  return buf;
}

}  // namespace

std::string move_parameter_json(const VelocityCommand& c) {
  return "{\"x\":" + number(c.v_x_mps) + ",\"y\":" + number(c.v_y_mps) + ",\"z\":" + number(c.omega_z_radps) + "}";
}

DdsSportClient::DdsSportClient(int domain_id, const std::string& network_interface) {
  if (!network_interface.empty()) {
    // Per-domain configuration: bind to one interface (the robot's wired network).
    const std::string xml = "<CycloneDDS><Domain id=\"" + std::to_string(domain_id) +
                            "\"><General><Interfaces><NetworkInterface name=\"" + network_interface +
                            "\"/></Interfaces></General></Domain></CycloneDDS>";
    const dds_entity_t domain = dds_create_domain(dds_domainid_t(domain_id), xml.c_str());
    if (domain < 0) throw InputError(std::string("DDS: cannot create domain: ") + dds_strretcode(domain));
  }
  participant_ = dds_create_participant(dds_domainid_t(domain_id), nullptr, nullptr);
  if (participant_ < 0)
    throw InputError(std::string("DDS: cannot create participant: ") + dds_strretcode(participant_));
  const dds_entity_t request_topic =
      dds_create_topic(participant_, &unitree_api_msg_dds__Request__desc, kSportRequestTopic, nullptr, nullptr);
  const dds_entity_t state_topic =
      dds_create_topic(participant_, &unitree_go_msg_dds__SportModeState__desc, kSportStateTopic, nullptr, nullptr);
  if (request_topic < 0 || state_topic < 0) {
    dds_delete(participant_);
    throw InputError("DDS: cannot create topics");
  }
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  request_writer_ = dds_create_writer(participant_, request_topic, qos, nullptr);
  dds_delete_qos(qos);
  dds_qos_t* rqos = dds_create_qos();
  dds_qset_reliability(rqos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(rqos, DDS_HISTORY_KEEP_LAST, 4);
  state_reader_ = dds_create_reader(participant_, state_topic, rqos, nullptr);
  dds_delete_qos(rqos);
  if (request_writer_ < 0 || state_reader_ < 0) {
    dds_delete(participant_);
    throw InputError("DDS: cannot create the request writer or the state reader");
  }
}

DdsSportClient::~DdsSportClient() {
  if (participant_ > 0) dds_delete(participant_);
}

void DdsSportClient::send(SportApi api, const std::string& parameter) {
  std::lock_guard lock(mutex_);
  unitree_api_msg_dds__Request_ req{};
  req.header.identity.id = next_id_++;
  req.header.identity.api_id = int64_t(api);
  req.header.lease.id = 0;
  req.header.policy.priority = 0;
  req.header.policy.noreply = true;
  req.parameter = const_cast<char*>(parameter.c_str());
  req.binary._length = 0;
  req.binary._maximum = 0;
  req.binary._buffer = nullptr;
  req.binary._release = false;
  if (dds_write(request_writer_, &req) == DDS_RETCODE_OK) ++sent_;
}

void DdsSportClient::move(const VelocityCommand& command) { send(SportApi::Move, move_parameter_json(command)); }

void DdsSportClient::stop_move() { send(SportApi::StopMove, "{}"); }

std::optional<SportState> DdsSportClient::poll_state() {
  std::lock_guard lock(mutex_);
  constexpr int kMax = 8;
  void* samples[kMax] = {};
  dds_sample_info_t infos[kMax];
  const int n = dds_take(state_reader_, samples, infos, kMax, kMax);
  for (int i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* s = static_cast<const unitree_go_msg_dds__SportModeState_*>(samples[i]);
    SportState st = state_.value_or(SportState{});
    st.error_code = s->error_code;
    st.mode = s->mode;
    st.gait_type = s->gait_type;
    for (int k = 0; k < 3; ++k) {
      st.position[k] = s->position[k];
      st.velocity[k] = s->velocity[k];
      st.rpy_rad[k] = s->imu_state.rpy[k];
    }
    st.yaw_speed_radps = s->yaw_speed;
    st.body_height_m = s->body_height;
    ++st.samples;
    state_ = st;
  }
  if (n > 0) dds_return_loan(state_reader_, samples, n);
  return state_;
}

uint64_t DdsSportClient::requests_sent() const {
  std::lock_guard lock(mutex_);
  return sent_;
}

}  // namespace travexplorer::go2
