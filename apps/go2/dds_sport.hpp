#pragma once
/// The Go2's native sport interface over Cyclone DDS (INTERFACES.md
/// section 4), without ROS: Move (api_id 1008, JSON {"x","y","z"}, noreply)
/// and StopMove (1003, "{}") on rt/api/sport/request, and the robot's own
/// state from rt/sportmodestate. Types come from idl/*.idl through idlc.

#include <array>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "travexplorer/explorer/explorer.hpp"

namespace travexplorer::go2 {

/// Unitree sport api_ids (INTERFACES.md section 4).
enum class SportApi : int64_t {
  Damp = 1001,
  BalanceStand = 1002,
  StopMove = 1003,
  StandUp = 1004,
  StandDown = 1005,
  RecoveryStand = 1006,
  Euler = 1007,
  Move = 1008,
  Sit = 1009,
  SpeedLevel = 1015,
};

/// Topic names of the sport interface.
inline constexpr const char* kSportRequestTopic = "rt/api/sport/request";
inline constexpr const char* kSportResponseTopic = "rt/api/sport/response";
inline constexpr const char* kSportStateTopic = "rt/sportmodestate";

/// Move's parameter: {"x":vx,"y":vy,"z":vyaw} (m/s, m/s, rad/s).
[[nodiscard]] std::string move_parameter_json(const VelocityCommand& command);

/// The parts of SportModeState_ the runner uses.
struct SportState {
  uint32_t error_code = 0;
  uint8_t mode = 0;
  uint8_t gait_type = 0;
  std::array<double, 3> position{};  ///< robot odometry, m
  std::array<double, 3> velocity{};  ///< m/s
  double yaw_speed_radps = 0;
  double body_height_m = 0;
  std::array<double, 3> rpy_rad{};
  uint64_t samples = 0;  ///< states received so far
};

/// Publisher of sport requests and reader of the sport state on one DDS
/// domain. Thread-safe. The DDS entities are created in the constructor
/// (throws InputError when Cyclone cannot create them) and deleted in the
/// destructor.
class DdsSportClient {
 public:
  /// `network_interface` empty: Cyclone's default (or CYCLONEDDS_URI).
  explicit DdsSportClient(int domain_id, const std::string& network_interface = "");
  ~DdsSportClient();
  DdsSportClient(const DdsSportClient&) = delete;
  DdsSportClient& operator=(const DdsSportClient&) = delete;

  /// Sends Move (1008) with `command` (the caller has clamped it), noreply.
  void move(const VelocityCommand& command);
  /// Sends StopMove (1003) with "{}".
  void stop_move();
  /// Takes every pending state sample; returns the newest state seen so far (nullopt before the first).
  [[nodiscard]] std::optional<SportState> poll_state();
  /// Requests written so far.
  [[nodiscard]] uint64_t requests_sent() const;

 private:
  void send(SportApi api, const std::string& parameter);
  int32_t participant_ = 0;
  int32_t request_writer_ = 0;
  int32_t state_reader_ = 0;
  int64_t next_id_ = 1;
  uint64_t sent_ = 0;
  std::optional<SportState> state_;
  mutable std::mutex mutex_;
};

}  // namespace travexplorer::go2
