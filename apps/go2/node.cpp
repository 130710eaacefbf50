#include "node.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <deque>
#include <fstream>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <nlohmann/json.hpp>

#include "travexplorer/semantics/model_server_clients.hpp"
#include "travexplorer/semantics/simulated_perception.hpp"
#include "dds_sport.hpp"
#include "discrete_executor.hpp"
#include "image_input.hpp"
#include "markers.hpp"
#include "ros_port.hpp"
#include "safety.hpp"

namespace travexplorer::go2 {
namespace {

std::atomic<bool> g_shutdown{false};

using Clock = std::chrono::steady_clock;
/// Period of the input-watchdog poll between control ticks (s).
constexpr double kWatchdogPollS = 0.02;
double mono_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

Pose to_pose(const PortPose& t) {
  Pose T = Pose::Identity();
  T.translation() = Vec3(t.p[0], t.p[1], t.p[2]);
  T.linear() = Eigen::Quaterniond(t.q_wxyz[0], t.q_wxyz[1], t.q_wxyz[2], t.q_wxyz[3]).normalized().toRotationMatrix();
  return T;
}

RawImage raw(const PortImage& m) {
  return {m.encoding, m.width, m.height, m.step, m.big_endian, std::span<const uint8_t>(m.data, m.size)};
}

/// One synchronised RGB-D frame (copied out of the callbacks).
struct Frame {
  double stamp = 0;
  int width = 0, height = 0;
  std::vector<float> depth_m;
  RgbImage rgb;                   ///< empty when no colour matched
  std::vector<int32_t> instance;  ///< SIMULATION: empty unless perception == sim
};

/// A frame with everything the explorer needs to step on it: the
/// intrinsics and the camera and body poses from TF at the frame's stamp.
struct StepInput {
  Frame frame;
  CameraIntrinsics K;
  Pose T_odom_camera, T_odom_body;
};

/// What one control tick did.
struct TickResult {
  bool finished = false;  ///< the mission ended: the final stops are sent, the result is filled
  VelocityCommand sent;   ///< the motion command sent (zero when stopped or in a dry run)
};

/// HTTP perception on its own thread: one request at a time; the planner
/// waits a bounded time for the answer, control never waits.
class PerceptionWorker {
 public:
  PerceptionWorker(const Segmenter* segmenter, const ImageTextScorer* scorer)
      : segmenter_(segmenter), scorer_(scorer), thread_([this] { loop(); }) {}
  ~PerceptionWorker() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  /// Submits a frame unless one is in flight; returns its ticket (0: busy).
  uint64_t submit(const RgbImage& rgb, std::vector<std::string> queries, std::string prompt) {
    std::lock_guard lock(mutex_);
    if (busy_) return 0;
    rgb_ = rgb;
    queries_ = std::move(queries);
    prompt_ = std::move(prompt);
    busy_ = true;
    ++ticket_;
    cv_.notify_all();
    return ticket_;
  }
  /// Waits up to `timeout_s` for the answer to `ticket`.
  bool wait(uint64_t ticket, double timeout_s, SegmentationResult& seg, ScoreResult& score) {
    std::unique_lock lock(mutex_);
    const bool ok =
        cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return done_ticket_ >= ticket || quit_; });
    if (!ok || done_ticket_ != ticket) return false;
    seg = seg_;
    score = score_;
    return true;
  }

 private:
  void loop() {
    std::unique_lock lock(mutex_);
    while (true) {
      cv_.wait(lock, [&] { return quit_ || (busy_ && done_ticket_ < ticket_); });
      if (quit_) return;
      const uint64_t t = ticket_;
      const RgbImage rgb = rgb_;
      const std::vector<std::string> q = queries_;
      const std::string prompt = prompt_;
      lock.unlock();
      PerceptionFrame f;
      f.rgb = &rgb;
      f.frame_id = t;
      SegmentationResult seg = segmenter_->segment(f, q);
      ScoreResult score = scorer_->score(f, prompt);
      lock.lock();
      seg_ = std::move(seg);
      score_ = score;
      done_ticket_ = t;
      busy_ = false;
      cv_.notify_all();
    }
  }
  const Segmenter* segmenter_;
  const ImageTextScorer* scorer_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool quit_ = false, busy_ = false;
  uint64_t ticket_ = 0, done_ticket_ = 0;
  RgbImage rgb_;
  std::vector<std::string> queries_;
  std::string prompt_;
  SegmentationResult seg_;
  ScoreResult score_;
  std::thread thread_;
};

}  // namespace

struct Go2Node::Impl {
  Config cfg;
  std::unique_ptr<RunnerPort> port;
  std::unique_ptr<DdsSportClient> dds;
  LogOnce log_once;

  // Inputs (in_mutex).
  std::mutex in_mutex;
  SafetyMonitor safety;
  std::deque<Frame> depth_frames;  // newest last, a few
  std::deque<std::pair<double, RgbImage>> colors;
  std::deque<std::pair<double, std::vector<int32_t>>> id_frames;
  std::optional<CameraIntrinsics> K;
  std::optional<Pose> T_odom_base;  // latest odometry
  double odom_path_m = 0;
  std::optional<double> joint_pitch_down;
  std::optional<std::vector<SimInstance>> sim_instances;
  double odom_stamp = -1e300, joint_stamp = -1e300;  // newest stamps (lock-step waits for the frame's)

  // Control state (ctl_mutex).
  std::mutex ctl_mutex;
  DiscreteActionExecutor executor;
  bool continuous = false;
  VelocityCommand continuous_cmd;
  double continuous_cmd_s = -1;
  double action_done_stamp = 0;
  std::optional<double> pitch_target;
  bool pitch_dirty = false;
  std::string phase = "look_around", action = "none", stop_reason = "none", goal_kind = "none";
  std::optional<Vec3> goal;
  int steps = 0;
  bool mission_done = false;
  bool target_reached = false;

  VelocityLimiter limiter;
  std::atomic<bool> quit{false};

  // Explorer stepping (the planner thread, or the lock-step loop).
  uint64_t next_frame_id = 0;
  double last_markers_s = -1e9;
  std::vector<PortMarker> markers;

  // Control ticks (the control loop or the lock-step loop), on the control
  // clock: monotonic, or the frame stamps in lock-step.
  double t_start = 0;  // the mission's start
  StopCause last_cause = StopCause::NotStarted;
  double stopped_since = 0, last_status = -1e9, last_pan = -1e9, last_dds_stop = -1e9;

  explicit Impl(const Config& c) : cfg(c), safety(c.safety), executor(c.executor), limiter(c.limits) {}
  /// The ROS connections go first: their spinner threads call into the
  /// members below until the port is gone.
  ~Impl() { port.reset(); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  /// The explorer's base frame (at the feet) in the body frame.
  Pose T_body_base() const {
    Pose T = Pose::Identity();
    T.translation() = Vec3(0, 0, -cfg.frames.body_height_m);
    return T;
  }

  // ---------- callbacks ----------
  void drop(const std::string& what) {
    if (log_once.first(what)) ros_log_warn("travexplorer-go2: dropped input: " + what + " (logged once)");
  }

  void on_info(const PortCameraInfo& m) {
    CameraIntrinsics k;
    k.width = int(m.width);
    k.height = int(m.height);
    k.fx = m.K[0];
    k.fy = m.K[4];
    k.cx = m.K[2] + 0.5;  // ROS: pixel centres at integers; travexplorer: at +0.5
    k.cy = m.K[5] + 0.5;
    if (k.validate()) return drop("camera_info: invalid intrinsics");
    std::lock_guard lock(in_mutex);
    K = k;
  }

  void on_depth(const PortImage& m) {
    Frame f;
    f.stamp = m.stamp_s;
    if (auto e = decode_depth(raw(m), cfg.depth_scale_m, f.depth_m)) return drop(*e);
    f.width = int(m.width);
    f.height = int(m.height);
    std::lock_guard lock(in_mutex);
    if (K && (K->width != f.width || K->height != f.height))
      return drop("depth: size " + std::to_string(f.width) + "x" + std::to_string(f.height) + " != camera_info " +
                  std::to_string(K->width) + "x" + std::to_string(K->height));
    safety.depth_received(cfg.lockstep ? f.stamp : mono_s());
    depth_frames.push_back(std::move(f));
    while (depth_frames.size() > 3) depth_frames.pop_front();
  }

  void on_color(const PortImage& m) {
    RgbImage rgb;
    if (auto e = decode_rgb(raw(m), rgb)) return drop(*e);
    std::lock_guard lock(in_mutex);
    colors.emplace_back(m.stamp_s, std::move(rgb));
    while (colors.size() > 4) colors.pop_front();
  }

  void on_ids(const PortImage& m) {
    std::vector<int32_t> ids;
    if (auto e = decode_instance_ids(raw(m), ids)) return drop(*e);
    std::lock_guard lock(in_mutex);
    id_frames.emplace_back(m.stamp_s, std::move(ids));
    while (id_frames.size() > 4) id_frames.pop_front();
  }

  void on_instances(const std::string& m) {
    try {
      const auto j = nlohmann::json::parse(m);
      std::vector<SimInstance> v;
      for (const auto& e : j.at("instances")) {
        SimInstance s;
        s.id = e.at("id").get<int32_t>();
        s.category = e.at("category").get<std::string>();
        s.room_type = e.value("room_type", "");
        v.push_back(std::move(s));
      }
      std::lock_guard lock(in_mutex);
      sim_instances = std::move(v);
    } catch (const std::exception& e) {
      drop(std::string("sim instances: ") + e.what());
    }
  }

  void on_odom(const PortPose& m) {
    const Eigen::Quaterniond rot(m.q_wxyz[0], m.q_wxyz[1], m.q_wxyz[2], m.q_wxyz[3]);
    const Vec3 p(m.p[0], m.p[1], m.p[2]);
    if (auto e = check_pose(p, rot)) return drop(*e);
    Pose T = Pose::Identity();
    T.linear() = rot.normalized().toRotationMatrix();
    T.translation() = p;
    std::lock_guard lock(in_mutex);
    if (cfg.lockstep && m.stamp_s < odom_stamp) return;  // a repeated old frame's odometry
    const Pose T_new = T * T_body_base();
    if (T_odom_base) odom_path_m += (T_new.translation() - T_odom_base->translation()).norm();
    T_odom_base = T_new;
    odom_stamp = std::max(odom_stamp, m.stamp_s);
    safety.odometry_received(cfg.lockstep ? m.stamp_s : mono_s());
  }

  void on_joint(const PortJointState& m) {
    std::lock_guard lock(in_mutex);
    if (cfg.lockstep && m.stamp_s < joint_stamp) return;  // a repeated old frame's joints
    joint_stamp = std::max(joint_stamp, m.stamp_s);
    for (size_t i = 0; i < m.names.size() && i < m.positions.size(); ++i)
      if (m.names[i] == cfg.frames.tilt_joint && std::isfinite(m.positions[i])) joint_pitch_down = m.positions[i];
  }

  void on_estop(bool on) {
    if (!on) return;
    std::lock_guard lock(in_mutex);
    if (!safety.estopped()) ros_log_error("travexplorer-go2: E-STOP received: stopping (latched until restart)");
    safety.trigger_estop();
  }

  // ---------- outputs ----------
  void send_motion(const VelocityCommand& c) {
    if (cfg.dry_run) return;
    if (cfg.output == OutputMode::Dds) {
      dds->move(c);
    } else {
      port->publish_cmd_vel(c.v_x_mps, c.v_y_mps, c.omega_z_radps);
    }
  }
  void send_stop() {
    limiter.reset();
    if (cfg.dry_run) return;
    if (cfg.output == OutputMode::Dds) {
      dds->stop_move();
    } else {
      port->publish_cmd_vel(0, 0, 0);
    }
  }
  void send_pan_tilt(double pitch_down_rad) {
    if (cfg.dry_run) return;
    port->publish_pan_tilt(cfg.frames.pan_joint, cfg.frames.tilt_joint, 0.0, pitch_down_rad, cfg.pitch_rate_radps);
  }

  /// Camera tilt: the head's joint state, else from the TF camera pose.
  double pitch_down(const Pose& T_odom_camera) {
    {
      std::lock_guard lock(in_mutex);
      if (joint_pitch_down) return *joint_pitch_down;
    }
    const Vec3 z = T_odom_camera.linear().col(2);  // optical axis
    return std::asin(std::clamp(-z.z(), -1.0, 1.0));
  }

  std::optional<Pose> lookup(const std::string& target, const std::string& source, double t, double timeout_s) {
    const PortTransform r = port->lookup(target, source, t, timeout_s);
    if (!r.ok) {
      drop("tf " + target + " <- " + source + " unavailable");
      return std::nullopt;
    }
    return to_pose(r.pose);
  }

  /// The newest synchronised frame newer than `after` (removes it), with
  /// the colour (HTTP perception) or instance image (sim perception) it needs.
  std::optional<Frame> take_frame(double after) {
    const bool need_rgb = cfg.perception == PerceptionSource::Http;
    const bool need_ids = cfg.perception == PerceptionSource::Sim;
    std::lock_guard lock(in_mutex);
    for (auto it = depth_frames.rbegin(); it != depth_frames.rend(); ++it) {
      if (it->stamp <= after) break;
      Frame f = *it;
      if (need_rgb) {
        const auto c = std::min_element(colors.begin(), colors.end(), [&](const auto& a, const auto& b) {
          return std::abs(a.first - f.stamp) < std::abs(b.first - f.stamp);
        });
        if (c == colors.end() || std::abs(c->first - f.stamp) > cfg.sync_tolerance_s) continue;
        if (c->second.width != f.width || c->second.height != f.height) {
          drop("color: size " + std::to_string(c->second.width) + "x" + std::to_string(c->second.height) +
               " != depth " + std::to_string(f.width) + "x" + std::to_string(f.height));
          continue;
        }
        f.rgb = c->second;
      }
      if (need_ids) {
        const auto c = std::find_if(id_frames.begin(), id_frames.end(),
                                    [&](const auto& a) { return std::abs(a.first - f.stamp) < 1e-4; });
        if (c == id_frames.end()) continue;
        if (c->second.size() != f.depth_m.size()) {
          drop("sim instance ids: size != depth size");
          continue;
        }
        f.instance = c->second;
      }
      depth_frames.clear();
      return f;
    }
    return std::nullopt;
  }

  // ---------- explorer step (planner thread, or the lock-step loop) ----------
  /// Steps the explorer on `in` and hands its output to the control side;
  /// `now` is the control clock (monotonic, or the frame stamp in lock-step).
  /// Returns null when the explorer rejected the observation.
  const ExplorerOutput* step_frame(Explorer& explorer, PerceptionWorker* worker, const StepInput& in, double now) {
    const Frame& frame = in.frame;
    ExplorerObservation obs;
    obs.rgb = frame.rgb.empty() ? nullptr : &frame.rgb;
    obs.depth = DepthImageView{frame.depth_m.data(), frame.width, frame.height};
    if (!frame.instance.empty())
      obs.instance_ids = ImageView<int32_t>{frame.instance.data(), frame.width, frame.height};
    obs.K = in.K;
    obs.T_world_camera = in.T_odom_camera;
    obs.T_world_base = in.T_odom_body * T_body_base();
    obs.camera_pitch_down_rad = pitch_down(in.T_odom_camera);
    obs.time_s = frame.stamp;
    obs.frame_id = next_frame_id++;
    const ExplorerOutput* out = nullptr;
    try {
      if (worker && obs.rgb) {
        SegmentationResult seg;
        ScoreResult score;
        ExplorerPerception perception;
        const uint64_t ticket = worker->submit(frame.rgb, explorer.perception_queries(), explorer.value_prompt());
        if (ticket != 0 && worker->wait(ticket, 3.0, seg, score)) {
          perception.segmentation = &seg;
          perception.score = &score;
        } else {
          drop("perception: model servers too slow or busy; stepping without semantics");
        }
        out = &explorer.step(obs, perception);
      } else if (worker) {
        out = &explorer.step(obs, ExplorerPerception{});
      } else {
        out = &explorer.step(obs);
      }
    } catch (const InputError& e) {
      drop(std::string("explorer rejected the observation: ") + e.what());
      return nullptr;
    }
    std::lock_guard lock(ctl_mutex);
    steps = explorer.steps();
    phase = to_string(out->phase);
    action = to_string(out->action);
    goal = explorer.goal_world();
    goal_kind = to_string(explorer.goal_kind());
    if (out->pitch_command_rad) {
      pitch_target = *out->pitch_command_rad;
      pitch_dirty = true;
    }
    if (out->action == ExplorerAction::Stop || out->phase == ExplorerPhase::Done) {
      stop_reason = to_string(out->stop_reason);
      target_reached = out->stop_reason == ExplorerStopReason::TargetReached;
      mission_done = true;
    } else if (out->velocity) {
      continuous = true;
      continuous_cmd = *out->velocity;
      continuous_cmd_s = now;
    } else {
      // FALLBACK: the discrete action, executed as velocity commands.
      continuous = false;
      std::optional<Pose> T;
      {
        std::lock_guard in_lock(in_mutex);
        T = T_odom_base;
      }
      executor.start(out->action, planar_state(T.value_or(obs.T_world_base)), obs.camera_pitch_down_rad, now);
      if (executor.pitch_target_rad()) {
        pitch_target = *executor.pitch_target_rad();
        pitch_dirty = true;
      }
      if (cfg.dry_run) {
        executor.abort();
        action_done_stamp = cfg.lockstep ? frame.stamp : ros_now_s();
      }
    }
    return out;
  }

  /// The desired velocity of one control period (ctl_mutex held): the
  /// continuous command while fresh, else the discrete FALLBACK's.
  VelocityCommand desired_velocity(double now, double period, const std::optional<Pose>& T,
                                   std::optional<double> joint_pitch) {
    VelocityCommand desired;
    if (continuous) {
      if (now - continuous_cmd_s < 0.5) desired = continuous_cmd;  // a stale plan is not followed
    } else if (!executor.idle() && T) {
      const double pitch = joint_pitch.value_or(pitch_target.value_or(0.0));
      desired = executor.update(planar_state(*T), pitch, now, period, cfg.limits);
      if (executor.idle()) action_done_stamp = cfg.lockstep ? now : ros_now_s();
    }
    return desired;
  }

  /// Publishes the markers when `marker_period_s` has passed since the last
  /// ones (on `now`'s clock), or when the mission is done.
  void publish_markers_if_due(const Explorer& explorer, const ExplorerOutput& out, double now, double stamp) {
    if (now - last_markers_s < cfg.marker_period_s && out.phase != ExplorerPhase::Done) return;
    last_markers_s = now;
    build_markers(explorer, markers);
    port->publish_markers(cfg.frames.odom, stamp, markers);
  }

  // ---------- planner thread ----------
  void planner_loop(Explorer& explorer, PerceptionWorker* worker) {
    double last_frame_stamp = 0;
    while (!quit.load()) {
      double after = last_frame_stamp;
      bool idle;
      {
        std::lock_guard lock(ctl_mutex);
        if (mission_done) return;
        idle = continuous || executor.idle();
        if (!continuous) after = std::max(after, action_done_stamp);
      }
      bool moving_allowed;
      {
        std::lock_guard lock(in_mutex);
        moving_allowed = safety.evaluate(mono_s()) == StopCause::None;
      }
      if (!idle || (!moving_allowed && !cfg.dry_run)) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      std::optional<Frame> frame = take_frame(after);
      if (!frame) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        continue;
      }
      std::optional<CameraIntrinsics> K_now;
      {
        std::lock_guard lock(in_mutex);
        K_now = K;
      }
      if (!K_now) {
        drop("no camera_info yet");
        continue;
      }
      const auto T_odom_camera = lookup(cfg.frames.odom, cfg.frames.camera, frame->stamp, 0.2);
      const auto T_odom_body = lookup(cfg.frames.odom, cfg.frames.body, frame->stamp, 0.2);
      if (!T_odom_camera || !T_odom_body) continue;
      last_frame_stamp = frame->stamp;
      StepInput in{std::move(*frame), *K_now, *T_odom_camera, *T_odom_body};
      if (const ExplorerOutput* out = step_frame(explorer, worker, in, mono_s()))
        publish_markers_if_due(explorer, *out, mono_s(), in.frame.stamp);
    }
  }

  // ---------- the control tick (both loops) ----------
  /// Starts the mission clock and the control ticks at `now`.
  void start_mission(double now) {
    t_start = now;
    stopped_since = now;
    std::lock_guard lock(in_mutex);
    safety.start_mission(now);
  }

  /// A new stop cause: log it and stop at once (also between control ticks).
  void begin_stop(StopCause cause, double now) {
    if (last_cause == StopCause::None) stopped_since = now;
    ros_log_warn(std::string("travexplorer-go2: stop: ") + to_string(cause));
    send_stop();
    last_dds_stop = now;
  }

  /// One control tick at `now` (the control clock): the watchdogs and the
  /// mission timeout; `step_explorer` when one is given (the lock-step loop;
  /// the live loop's planner thread steps on its own) and the robot is ready
  /// for a step; then the end of the mission (three stops, the final status,
  /// `result` filled), or the stop or the limited motion command on the
  /// output, the head command and the status. The live and the lock-step
  /// loop differ only in how they wait for and obtain the inputs.
  TickResult control_tick(double now, MissionResult& result, const std::function<void()>& step_explorer = {}) {
    const double period = 1.0 / cfg.control_rate_hz;
    StopCause cause;
    std::optional<Pose> T;
    std::optional<double> joint_pitch;
    {
      std::lock_guard lock(in_mutex);
      if (g_shutdown.load() || !ros_ok()) safety.trigger_shutdown();
      cause = safety.evaluate(now);
      T = T_odom_base;
      joint_pitch = joint_pitch_down;
    }
    bool done, idle;
    {
      std::lock_guard lock(ctl_mutex);
      done = mission_done;
      idle = continuous || executor.idle();
    }
    if (step_explorer && !done && idle && (cause == StopCause::None || cfg.dry_run)) step_explorer();
    TickResult r;
    if (done || cause == StopCause::MissionTimeout || cause == StopCause::Shutdown) {
      for (int i = 0; i < 3; ++i) send_stop();  // a stop before exit, repeated against loss
      std::lock_guard lock(ctl_mutex);
      if (!mission_done) stop_reason = to_string(cause);
      mission_done = true;
      port->publish_status(status_json(cause, now - t_start));
      result.finished = true;
      result.target_reached = target_reached;
      result.stop_reason = stop_reason;
      result.steps = steps;
      r.finished = true;
      return r;
    }
    if (cause != StopCause::None) {
      if (cause != last_cause) {
        begin_stop(cause, now);
      } else if (cfg.output == OutputMode::CmdVel) {
        send_stop();  // keep the bridge fed with zeros
      } else if (now - last_dds_stop > 1.0) {
        send_stop();
        last_dds_stop = now;
      }
    } else {
      VelocityCommand desired;
      {
        std::lock_guard lock(ctl_mutex);
        if (last_cause != StopCause::None) {
          if (last_cause != StopCause::NotStarted) ros_log_info("travexplorer-go2: fresh data: resuming");
          executor.pause_for(now - stopped_since);
        }
        desired = desired_velocity(now, period, T, joint_pitch);
      }
      r.sent = limiter.limit(desired, period);
      send_motion(r.sent);
      if (cfg.dry_run) r.sent = VelocityCommand{};
    }
    last_cause = cause;
    std::lock_guard lock(ctl_mutex);
    if (pitch_target && (pitch_dirty || now - last_pan > 1.0)) {
      send_pan_tilt(*pitch_target);
      pitch_dirty = false;
      last_pan = now;
    }
    if (now - last_status >= 0.5) {
      port->publish_status(status_json(cause, now - t_start));
      last_status = now;
    }
    return r;
  }

  // ---------- live loop ----------
  /// A control tick every control period on the monotonic clock; between
  /// ticks the input watchdogs are polled every kWatchdogPollS, so a stale
  /// input stops the robot within timeout + poll (not timeout + control
  /// period). The planner thread steps the explorer meanwhile.
  void live_loop(MissionResult& result) {
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / cfg.control_rate_hz));
    const auto poll = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kWatchdogPollS));
    auto next = Clock::now();
    while (true) {
      next += period;
      const double now = mono_s();
      // TF watchdog: the camera chain must be fresh.
      if (const PortTransform tf = port->lookup(cfg.frames.odom, cfg.frames.camera, 0.0, 0.0);
          tf.ok && ros_now_s() - tf.pose.stamp_s <= cfg.safety.tf_timeout_s) {
        std::lock_guard lock(in_mutex);
        safety.tf_received(now);
      }
      if (control_tick(now, result).finished) return;
      while (Clock::now() < next) {
        std::this_thread::sleep_until(std::min(next, Clock::now() + poll));
        if (last_cause != StopCause::None) continue;
        const double t = mono_s();
        StopCause fresh;
        {
          std::lock_guard lock(in_mutex);
          fresh = safety.evaluate(t);
        }
        if (fresh == StopCause::None || fresh == StopCause::MissionTimeout || fresh == StopCause::Shutdown) continue;
        begin_stop(fresh, t);
        last_cause = fresh;
      }
    }
  }

  // ---------- lock-step loop (SIMULATION) ----------
  /// Polls `pred` every millisecond for up to `timeout_s` of wall time (or shutdown).
  template <class Pred>
  bool wait_for(Pred pred, double timeout_s) {
    const double t0 = mono_s();
    while (!pred()) {
      if (g_shutdown.load() || !ros_ok() || mono_s() - t0 > timeout_s) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return true;
  }

  /// Waits (wall clock, 2 s each) until the odometry, the joint state and
  /// the TF of `frame`'s stamp are here (the bridge published them with it).
  std::optional<StepInput> wait_lockstep_inputs(Frame& frame) {
    const double s = frame.stamp;
    std::optional<CameraIntrinsics> K_now;
    const bool inputs = wait_for(
        [&] {
          std::lock_guard lock(in_mutex);
          K_now = K;
          return odom_stamp >= s - 1e-6 && joint_stamp >= s - 1e-6 && K.has_value();
        },
        2.0);
    if (!inputs) return std::nullopt;
    std::optional<Pose> T_cam, T_body;
    wait_for(
        [&] {
          const PortTransform a = port->lookup(cfg.frames.odom, cfg.frames.camera, s, 0.0);
          const PortTransform b = port->lookup(cfg.frames.odom, cfg.frames.body, s, 0.0);
          if (a.ok && b.ok) {
            T_cam = to_pose(a.pose);
            T_body = to_pose(b.pose);
          }
          return a.ok && b.ok;
        },
        2.0);
    if (!T_cam) return std::nullopt;
    return StepInput{std::move(frame), *K_now, *T_cam, *T_body};
  }

  /// One control tick per bridge frame, all on the frame stamps; the
  /// bridge advances only after the acknowledgement, so the machine's load
  /// cannot change the run. Returns the mission time (simulated seconds).
  double lockstep_loop(Explorer& explorer, PerceptionWorker* worker, MissionResult& result) {
    double last_stamp = -1e300, t = 0;
    bool started = false;
    auto ack = [&](double stamp, const VelocityCommand& c) {
      nlohmann::json j;
      j["stamp"] = stamp;
      j["v_x"] = c.v_x_mps;
      j["v_y"] = c.v_y_mps;
      j["omega_z"] = c.omega_z_radps;
      std::lock_guard lock(ctl_mutex);
      j["pitch_down_rad"] = pitch_target && !cfg.dry_run ? nlohmann::json(*pitch_target) : nlohmann::json();
      port->publish_lockstep_ack(j.dump());
    };
    while (true) {
      const bool shutdown = g_shutdown.load() || !ros_ok();
      std::optional<Frame> frame;
      if (!shutdown) frame = take_frame(last_stamp);
      if (!frame && !shutdown) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        continue;
      }
      std::optional<StepInput> in;
      if (frame) {
        in = wait_lockstep_inputs(*frame);
        if (!in && !g_shutdown.load()) {
          drop(
              "lockstep: odometry, joint state, camera_info or TF missing at a frame stamp; waiting for the bridge "
              "to repeat it");
          continue;
        }
      }
      if (in) {
        t = in->frame.stamp;
        last_stamp = t;
        if (!started) {
          started = true;
          start_mission(t);
        }
        std::lock_guard lock(in_mutex);
        safety.tf_received(t);
      }
      const TickResult r = !in ? control_tick(t, result) : control_tick(t, result, [&] {
        if (const ExplorerOutput* out = step_frame(explorer, worker, *in, t))
          publish_markers_if_due(explorer, *out, t, t);
      });
      if (in) ack(t, r.sent);
      if (r.finished) break;
    }
    return t - t_start;
  }
  /// Writes the report line and returns `result` with the path length.
  MissionResult finish(MissionResult result);

  std::string status_json(StopCause cause, double mission_s) {
    nlohmann::json j;
    j["phase"] = phase;
    j["action"] = action;
    j["stop_cause"] = to_string(cause);
    j["stop_reason"] = stop_reason;
    j["goal_kind"] = goal_kind;
    j["goal"] = goal ? nlohmann::json::array({goal->x(), goal->y(), goal->z()}) : nlohmann::json();
    j["steps"] = steps;
    j["mission_time_s"] = mission_s;
    j["target"] = cfg.target;
    j["output"] = to_string(cfg.output);
    j["perception"] = to_string(cfg.perception);
    j["dry_run"] = cfg.dry_run;
    j["lockstep"] = cfg.lockstep;
    j["control"] = continuous ? "continuous" : "discrete_fallback";
    j["done"] = mission_done;
    if (dds) {
      if (auto s = dds->poll_state())
        j["sport_state"] = {{"mode", s->mode},
                            {"error_code", s->error_code},
                            {"position", s->position},
                            {"velocity", s->velocity},
                            {"samples", s->samples}};
    }
    return j.dump();
  }
};

Go2Node::Go2Node(const Config& config) {
  ensure_valid(config);
  impl_ = std::make_unique<Impl>(config);
  Impl& m = *impl_;
  const Config& c = m.cfg;
  if (c.output == OutputMode::Dds) m.dds = std::make_unique<DdsSportClient>(c.dds_domain, c.dds_interface);
  RunnerTopics t;
  t.names = c.topics;
  t.lockstep = c.lockstep;
  t.sim_inputs = c.perception == PerceptionSource::Sim;
  t.cmd_vel_out = c.output == OutputMode::CmdVel;
  RunnerCallbacks cb;
  cb.color = [&m](const PortImage& x) { m.on_color(x); };
  cb.depth = [&m](const PortImage& x) { m.on_depth(x); };
  cb.instance_ids = [&m](const PortImage& x) { m.on_ids(x); };
  cb.camera_info = [&m](const PortCameraInfo& x) { m.on_info(x); };
  cb.odometry = [&m](const PortPose& x) { m.on_odom(x); };
  cb.joints = [&m](const PortJointState& x) { m.on_joint(x); };
  cb.estop = [&m](bool x) { m.on_estop(x); };
  cb.sim_instances = [&m](const std::string& x) { m.on_instances(x); };
  m.port = RunnerPort::create(t, std::move(cb));
}

Go2Node::~Go2Node() = default;

void Go2Node::request_shutdown() { g_shutdown.store(true); }

MissionResult Go2Node::run() {
  Impl& m = *impl_;
  const Config& c = m.cfg;
  ExplorerConfig ecfg = c.explorer_config.empty() ? ExplorerConfig() : load_explorer_config(c.explorer_config);
  if (c.lockstep) {
    // As travexplorer-sim without --realtime: iteration bounds, not the wall clock, end the solvers.
    ecfg.behaviour.deterministic = true;
  }

  // Perception backends.
  std::unique_ptr<Segmenter> segmenter;
  std::unique_ptr<ImageTextScorer> scorer;
  std::unique_ptr<PerceptionWorker> worker;
  std::shared_ptr<const ModelServerClient> client;
  if (c.perception == PerceptionSource::Sim) {
    ros_log_warn("travexplorer-go2: SIMULATION perception (ground-truth instance ids from " +
                 c.topics.sim_instance_ids + ")");
    const double t0 = mono_s();
    while (!g_shutdown.load() && ros_ok()) {
      {
        std::lock_guard lock(m.in_mutex);
        if (m.sim_instances) break;
      }
      if (mono_s() - t0 > 30) throw InputError("perception sim: no instance table on " + c.topics.sim_instances);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::vector<SimInstance> inst;
    {
      std::lock_guard lock(m.in_mutex);
      inst = m.sim_instances.value_or(std::vector<SimInstance>{});
    }
    segmenter = std::make_unique<SimulatedSegmenter>(SimulatedSegmenterConfig::perfect(1), inst);
    scorer = std::make_unique<SimulatedImageTextScorer>(SimulatedScorerConfig{}, inst);
  } else if (c.perception == PerceptionSource::Http) {
    client = std::make_shared<ModelServerClient>(c.model_servers, make_libjpeg_codec());
    segmenter = std::make_unique<ModelServerSegmenter>(client);
    scorer = std::make_unique<ModelServerScorer>(client);
    worker = std::make_unique<PerceptionWorker>(segmenter.get(), scorer.get());
  }
  const bool backends_in_step = c.perception == PerceptionSource::Sim;
  Explorer explorer(ecfg, backends_in_step ? segmenter.get() : nullptr, backends_in_step ? scorer.get() : nullptr);
  explorer.reset(c.target);
  ros_log_info("travexplorer-go2: target '" + c.target + "', output " + to_string(c.output) +
               (c.dry_run ? " (DRY RUN: no motion commands)" : "") + ", perception " + to_string(c.perception));

  MissionResult result;
  if (c.lockstep) {
    ros_log_warn("travexplorer-go2: LOCK-STEP with the simulator bridge (SIMULATION ONLY)");
    try {
      result.time_s = m.lockstep_loop(explorer, worker.get(), result);
    } catch (const std::exception& e) {
      ros_log_error(std::string("travexplorer-go2: planner failed: ") + e.what());
      for (int i = 0; i < 3; ++i) m.send_stop();
      result.finished = true;
      result.stop_reason = std::string("error: ") + e.what();
    }
    m.quit.store(true);
    return m.finish(result);
  }
  m.start_mission(mono_s());
  std::thread planner([&] {
    try {
      m.planner_loop(explorer, worker.get());
    } catch (const std::exception& e) {
      ros_log_error(std::string("travexplorer-go2: planner failed: ") + e.what());
      std::lock_guard lock(m.ctl_mutex);
      m.mission_done = true;
      m.stop_reason = std::string("error: ") + e.what();
    }
  });
  m.live_loop(result);
  m.quit.store(true);
  planner.join();
  result.time_s = mono_s() - m.t_start;
  return m.finish(result);
}

MissionResult Go2Node::Impl::finish(MissionResult result) {
  const Config& c = cfg;
  // ROS and DDS send from their own threads: give the final stops time to
  // leave the process before the connections close.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  {
    std::lock_guard lock(in_mutex);
    result.path_length_m = odom_path_m;
  }
  // The final report: one line like the simulator's results.jsonl.
  nlohmann::json r;
  r["target"] = c.target;
  r["success"] = result.target_reached;
  r["stop_reason"] = result.stop_reason;
  r["time_s"] = result.time_s;
  r["path_length_m"] = result.path_length_m;
  r["steps"] = result.steps;
  r["mission_timeout_s"] = c.safety.mission_timeout_s;
  r["output"] = to_string(c.output);
  r["perception"] = to_string(c.perception);
  r["dry_run"] = c.dry_run;
  r["lockstep"] = c.lockstep;
  if (!c.report_path.empty()) {
    std::ofstream out(c.report_path, std::ios::app);
    if (out)
      out << r.dump() << "\n";
    else
      ros_log_error("travexplorer-go2: cannot write the report to " + c.report_path);
  }
  ros_log_info("travexplorer-go2: mission ended: " + r.dump());
  return result;
}

}  // namespace travexplorer::go2
