#include "travexplorer/sim/episode_rig.hpp"

#include <chrono>
#include <ctime>

#include "travexplorer/sim/explorer_bridge.hpp"

namespace travexplorer::sim {
namespace {

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

}  // namespace

EpisodeRig::EpisodeRig(const RayTracer& tracer, const AgentConfig& agent_config, const RgbdCameraConfig& camera_config)
    : agent_(tracer, agent_config), camera_(tracer, camera_config) {}

void EpisodeRig::reset(const Vec3& position, double yaw_rad) {
  agent_.reset(position, yaw_rad);
  T_world_start_ = agent_.T_world_base();
}

const ExplorerObservation& EpisodeRig::observe(uint64_t frame_id) {
  const Pose T_world_camera_true = agent_.T_world_camera();
  const auto t0 = std::chrono::steady_clock::now();
  camera_.render(T_world_camera_true, frame_);
  step_.render_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  ExplorerObservation& obs = observation_;
  obs.rgb = nullptr;  // the simulated backends read the instance ids
  obs.depth = frame_.depth_view();
  obs.instance_ids = frame_.instance_view();
  obs.K = camera_.intrinsics();
  obs.T_world_base = T_world_start_ * agent_.T_start_base_odometry();
  const Pose T_base_camera = agent_.T_world_base().inverse() * T_world_camera_true;
  obs.T_world_camera = obs.T_world_base * T_base_camera;
  obs.camera_pitch_down_rad = agent_.state().pitch_down_rad;
  obs.time_s = double(frame_id) * agent_.config().control_period_s;
  obs.frame_id = frame_id;
  return obs;
}

StepOutcome EpisodeRig::apply(const ExplorerOutput& output, ExplorerControlMode mode) {
  if (mode != ExplorerControlMode::Continuous) return agent_.step(to_sim_action(output.action));
  if (output.action == ExplorerAction::Stop) return {};
  if (output.pitch_command_rad) agent_.command_pitch(*output.pitch_command_rad);
  const VelocityCommand v = output.velocity.value_or(VelocityCommand{});
  return agent_.step_velocity(v.v_x_mps, v.omega_z_radps);
}

const EpisodeStep& EpisodeRig::step(Explorer& explorer, int index) {
  step_.index = index;
  step_.observation = &observe(uint64_t(index));
  step_.before = agent_.state();
  const double cpu0_ms = thread_cpu_ms();
  step_.output = &explorer.step(*step_.observation);
  step_.decide_cpu_ms = thread_cpu_ms() - cpu0_ms;
  step_.moved = apply(*step_.output, explorer.config().control.mode);
  return step_;
}

EpisodeEnd episode_end(ExplorerStopReason reason) {
  switch (reason) {
    case ExplorerStopReason::NoFrontier: return EpisodeEnd::kNoFrontier;
    case ExplorerStopReason::Stuck: return EpisodeEnd::kStuck;
    case ExplorerStopReason::None:
    case ExplorerStopReason::TargetReached: break;
  }
  return EpisodeEnd::kStopCalled;
}

EpisodeRun run_episode(EpisodeRig& rig, Explorer& explorer, int max_steps, const EpisodeHooks& hooks) {
  EpisodeRun run;
  for (int index = 0; index < max_steps; ++index) {
    if (hooks.before_step && !hooks.before_step(index)) {
      run.cancelled = true;
      break;
    }
    const EpisodeStep& s = rig.step(explorer, index);
    run.steps = index + 1;
    const bool stopped = s.output->action == ExplorerAction::Stop;
    if (stopped) run.stop_reason = s.output->stop_reason;
    if (hooks.after_step) hooks.after_step(s);
    if (stopped) {
      run.end = episode_end(run.stop_reason);
      break;
    }
  }
  run.path_length_m = rig.agent().path_length_m();
  run.end_position_world = rig.agent().state().position;
  return run;
}

}  // namespace travexplorer::sim
