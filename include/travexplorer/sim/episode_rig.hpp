#pragma once
/// The one closed loop of the Explorer in the simulator: the camera renders
/// the agent's view, the explorer decides, the agent carries the decision
/// out. EpisodeRig does one step of it; run_episode() loops it until the
/// explorer stops or the step limit, with hooks for the caller's
/// measurements, traces and recordings. The runner (travexplorer-sim), the
/// soak and the explorer's end-to-end tests all drive the explorer with it.

#include <cstdint>
#include <functional>

#include "travexplorer/explorer/explorer.hpp"
#include "travexplorer/sim/agent.hpp"
#include "travexplorer/sim/objectnav.hpp"
#include "travexplorer/sim/ray_tracer.hpp"
#include "travexplorer/sim/rgbd_camera.hpp"

namespace travexplorer::sim {

/// What one step of the loop did, for the caller's hooks. The pointers are
/// valid until the rig's next step (the output until the explorer's next
/// step or reset).
struct EpisodeStep {
  int index = 0;                                     ///< step (discrete) or control period (continuous), from 0
  const ExplorerObservation* observation = nullptr;  ///< what the explorer saw
  const ExplorerOutput* output = nullptr;            ///< what it decided
  AgentState before;                                 ///< the agent's true state when observed
  StepOutcome moved;                                 ///< the agent's outcome of the applied decision
  double render_ms = 0.0;                            ///< wall clock of the RGB-D render
  double decide_cpu_ms = 0.0;                        ///< this thread's CPU time in Explorer::step
};

/// The simulated robot of one episode: the agent, its camera and the frame
/// buffer. Builds the explorer's observation from the agent (odometry pose,
/// as a robot would report it) and applies the explorer's output back: a
/// discrete action, or in the continuous mode the pitch command and one
/// control period of body velocity. Perception backends stay with the
/// caller (they are the explorer's). Not thread-safe; one rig per worker.
class EpisodeRig {
 public:
  /// The agent and camera over `tracer` (which must outlive the rig).
  EpisodeRig(const RayTracer& tracer, const AgentConfig& agent_config, const RgbdCameraConfig& camera_config);

  /// Places the agent at the episode's start pose; the explorer's world frame
  /// is this pose composed with the odometry. Throws InputError when the pose
  /// is off the floor or inside geometry (Agent::reset).
  void reset(const Vec3& position, double yaw_rad);

  /// Renders the agent's view and returns the observation of frame
  /// `frame_id` at time frame_id * control_period_s. Valid until the next call.
  const ExplorerObservation& observe(uint64_t frame_id);

  /// Carries out the explorer's decision. Discrete: the action (stop included,
  /// the agent records it). Continuous: the head's pitch target, then one
  /// period of body velocity (a missing velocity is zero, the agent has no
  /// lateral motion); nothing on stop.
  StepOutcome apply(const ExplorerOutput& output, ExplorerControlMode mode);

  /// observe(index), explorer.step, apply, in the explorer's control mode.
  /// The rig allocates nothing here once the frame buffer has its size.
  const EpisodeStep& step(Explorer& explorer, int index);

  [[nodiscard]] Agent& agent() { return agent_; }
  [[nodiscard]] const Agent& agent() const { return agent_; }
  [[nodiscard]] const RgbdCamera& camera() const { return camera_; }
  /// The frame of the last observe().
  [[nodiscard]] const RgbdFrame& frame() const { return frame_; }
  /// The start pose of the last reset(): the origin of the explorer's world frame.
  [[nodiscard]] const Pose& T_world_start() const { return T_world_start_; }

 private:
  Agent agent_;
  RgbdCamera camera_;
  RgbdFrame frame_;
  ExplorerObservation observation_;
  EpisodeStep step_;
  Pose T_world_start_ = Pose::Identity();
};

/// The caller's hooks into run_episode(); either may be empty.
struct EpisodeHooks {
  /// Before step `index` renders; returning false cancels the episode.
  std::function<bool(int index)> before_step;
  /// After each step's decision was applied (the stop step included).
  std::function<void(const EpisodeStep& step)> after_step;
};

/// How an episode loop ended.
struct EpisodeRun {
  EpisodeEnd end = EpisodeEnd::kStepLimit;
  ExplorerStopReason stop_reason = ExplorerStopReason::None;  ///< None unless the explorer stopped
  bool cancelled = false;                                     ///< before_step returned false: not a result
  /// Explorer decisions: discrete actions including the final stop, or
  /// control periods until the stop decision or the limit (SPL's and SPT's steps).
  int steps = 0;
  double path_length_m = 0.0;              ///< the agent's (SPL's p)
  Vec3 end_position_world = Vec3::Zero();  ///< the agent's true position at the end
};

/// How the explorer's stop ends an episode (None, which the explorer never
/// stops with, counts as a stop call).
[[nodiscard]] EpisodeEnd episode_end(ExplorerStopReason reason);

/// Steps `explorer` (already reset to its target) on the rig (already reset
/// to the start pose) from index 0 until it stops or `max_steps` steps.
[[nodiscard]] EpisodeRun run_episode(EpisodeRig& rig, Explorer& explorer, int max_steps,
                                     const EpisodeHooks& hooks = {});

}  // namespace travexplorer::sim
