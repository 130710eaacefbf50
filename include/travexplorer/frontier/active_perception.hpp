#pragma once
/// FOV-aware active perception (paper Sec. III-D): camera pitch decisions from
/// blind-spot frontiers and the virtual ground plane Pi_vg. Pure logic on
/// explicit inputs, shared by the explorer (look_down / look_up actions in
/// simulation) and the robot runner (pan-tilt commands).

#include <cstdint>
#include <span>
#include <vector>

#include "travexplorer/core/types.hpp"
#include "travexplorer/frontier/frontier_manager.hpp"

namespace travexplorer {

/// Camera action of one decision.
enum class CameraAction : uint8_t {
  None = 0,      ///< keep the current pitch
  LookDown = 1,  ///< pitch to ActivePerceptionConfig::look_down_pitch_rad
  LookUp = 2,    ///< restore default_pitch_rad
};
/// Name of a camera action ("none", "look_down", "look_up").
[[nodiscard]] const char* to_string(CameraAction action);

/// Why the camera is (or stays) pitched down.
enum class PerceptionReason : uint8_t {
  None = 0,
  BlindSpot = 1,      ///< an active frontier within d_blind
  VirtualGround = 2,  ///< more than N_down points below Pi_vg ahead
  Descending = 3,     ///< the robot's support height is decreasing
};
/// Name of a perception reason ("none", "blind_spot", ...).
[[nodiscard]] const char* to_string(PerceptionReason reason);

/// What the robot knows at one decision (after the frame was integrated and
/// the frontiers updated).
struct PerceptionInput {
  Vec3 robot_world{0, 0, 0};            ///< x_r: the robot's reference point (its support point works)
  double robot_support_z_m = 0.0;       ///< height of the surface the robot stands on
  double yaw_rad = 0.0;                 ///< heading (0 looks along +x)
  double pitch_down_rad = 0.0;          ///< current camera pitch (positive looks down)
  std::span<const Vec3f> points_world;  ///< P^t: the frame's observed points
};

/// One decision with its reason and evidence.
struct PerceptionDecision {
  CameraAction action = CameraAction::None;
  PerceptionReason reason = PerceptionReason::None;
  int points_below = 0;                  ///< points below Pi_vg ahead this frame
  std::vector<uint32_t> blind_clusters;  ///< ids of the blind-spot clusters looked at
  std::vector<uint32_t> made_dormant;    ///< ids moved to F_dor by this call
};

/// The Sec. III-D state machine. Blind spot: an active cluster with
/// d_i = ||p_i - x_r|| < d_blind (p_i: the representative point) -> LookDown;
/// at the next call made with the camera pitched down, every such cluster that
/// still exists with the same id (its cells were not changed by the look-down
/// frame) is irreducible and moved to F_dor, so the look is never repeated for
/// it. Virtual ground plane Pi_vg at z = support_z - vg_depth_m: more than
/// N_down points below it within vg_forward_m ahead (horizontal, in front of
/// the heading) -> LookDown; while the support height keeps decreasing the
/// camera stays down. With no reason left and a non-default pitch -> LookUp.
/// Not thread-safe.
class ActivePerception {
 public:
  using Config = ActivePerceptionConfig;

  /// Throws ConfigError when config.validate() fails.
  explicit ActivePerception(const Config& config = Config{});

  /// Decides the camera action for this frame; may move clusters of
  /// `frontiers` to F_dor. O(clusters + points).
  PerceptionDecision decide(FrontierManager& frontiers, const PerceptionInput& input);
  /// Number of points of `points_world` below Pi_vg within vg_forward_m ahead.
  [[nodiscard]] int count_below_virtual_ground(const PerceptionInput& input) const;
  /// Forgets the pending look-down and the descent history (e.g. a new episode).
  void reset();
  [[nodiscard]] const Config& config() const { return config_; }

 private:
  [[nodiscard]] bool pitched_down(double pitch_rad) const;

  Config config_;
  std::vector<uint32_t> awaiting_;  ///< blind clusters of the issued look-down
  bool has_last_support_ = false;
  double last_support_z_m_ = 0.0;
};

}  // namespace travexplorer
