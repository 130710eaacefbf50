# travexplorer-go2 on a Unitree Go2 (docs/go2.md). Every key is optional;
# the values below are the defaults. Unknown keys are errors.
target: chair                 # object category to find (--target overrides)
explorer_config: ""           # explorer YAML (data/configs/travexplorer.yaml layout); "" = built-in defaults
perception: http              # http (model servers) | sim (SIMULATION: sim bridge ground truth) | none
output: cmd_vel               # cmd_vel (geometry_msgs/Twist) | dds (Unitree sport API over Cyclone DDS)
dry_run: false                # publish everything except motion commands
control_rate_hz: 10.0         # command and watchdog rate
sync_tolerance_s: 0.05        # colour and depth stamps must agree this well
depth_scale_m: 0.001          # 16UC1 unit (D435i: 1 mm)
pitch_rate_radps: 1.0         # pan-tilt speed sent with the head command
dds_domain: 0                 # the Go2 uses domain 0
dds_interface: ""             # e.g. eth0 (the robot's wired network); "" = Cyclone's default
report_path: go2_results.jsonl  # one JSON line appended per mission
marker_period_s: 1.0          # RViz markers this often
lockstep: false               # SIMULATION ONLY: step in lock-step with travexplorer-go2-simbridge --lockstep

topics:
  color: camera/color/image_raw                      # sensor_msgs/Image rgb8 (bgr8 accepted)
  depth: camera/aligned_depth_to_color/image_raw     # sensor_msgs/Image 16UC1 mm (32FC1 m accepted)
  camera_info: camera/color/camera_info              # sensor_msgs/CameraInfo
  odometry: /Odometry                                # nav_msgs/Odometry (FAST-LIO2)
  cmd_vel: /cmd_vel                                  # geometry_msgs/Twist (out)
  pan_tilt_command: /pan_tilt/command                # sensor_msgs/JointState (out): pan, tilt positions
  pan_tilt_state: /pan_tilt/joint_states             # sensor_msgs/JointState (in)
  estop: /travexplorer/estop                         # std_msgs/Bool (in): true latches a stop
  status: /travexplorer/status                       # std_msgs/String (out): JSON status
  markers: /travexplorer/markers                     # visualization_msgs/MarkerArray (out)
  sim_instance_ids: /sim/instance_ids                # SIMULATION ONLY: sensor_msgs/Image 32SC1
  sim_instances: /sim/instances                      # SIMULATION ONLY: std_msgs/String JSON, latched
  sim_lockstep_ack: /sim/lockstep_ack                # SIMULATION ONLY: std_msgs/String JSON (out, lockstep)

frames:
  odom: camera_init           # FAST-LIO2 world frame (the explorer's world)
  body: body                  # FAST-LIO2 body frame
  camera: camera_color_optical_frame
  pan_joint: pan_joint
  tilt_joint: tilt_joint      # positive looks down
  body_height_m: 0.0          # feet this far below the body frame origin

limits:
  v_max_mps: 1.0
  a_max_mps2: 0.25
  yaw_rate_max_radps: 1.0

safety:
  odometry_timeout_s: 0.2
  depth_timeout_s: 0.5
  tf_timeout_s: 0.5
  mission_timeout_s: 300.0

executor:                     # FALLBACK: discrete explorer actions executed as velocity commands
  forward_step_m: 0.25
  turn_step_deg: 30.0
  tilt_step_deg: 30.0
  min_pitch_down_deg: -30.0
  max_pitch_down_deg: 60.0
  position_tolerance_m: 0.01
  yaw_tolerance_deg: 1.0
  tilt_tolerance_deg: 2.0
  stall_time_s: 1.5
  max_action_time_s: 6.0

model_servers:
  detector: gdino             # gdino | yolov7
  gdino: {host: 127.0.0.1, port: 12181, connect_timeout_s: 1.0, read_timeout_s: 3.0, retries: 1}
  blip2itm: {host: 127.0.0.1, port: 12182, connect_timeout_s: 1.0, read_timeout_s: 3.0, retries: 1}
  mobile_sam: {host: 127.0.0.1, port: 12183, connect_timeout_s: 1.0, read_timeout_s: 3.0, retries: 1}
  yolov7: {host: 127.0.0.1, port: 12184, connect_timeout_s: 1.0, read_timeout_s: 3.0, retries: 1}
  box_threshold: 0.35
  text_threshold: 0.25
  jpeg_quality: 90
