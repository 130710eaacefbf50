# travexplorer explorer configuration: every field with its default (the paper's
# values where it gives them; the choices it leaves open are ours, see docs/).
# Load with --config; unknown keys and bad values are errors naming the line.
# The robot's body, declared once: the traversability layer, the inflation,
# the frontier rule, the path search and the continuous controller's
# collision box derive their body fields from it (setting one of those keys is
# an error that names the robot key to set instead).
robot:
  height_m: 0.88
  radius_m: 0.18
  max_climb_m: 0.2
  max_slope_deg: 45
  foothold_radius_m: 0.12
  camera_height_m: 0.88
  trunk:
    length_m: 0.7
    width_m: 0.31
    top_m: 0.4
    bottom_m: 0.25
map:
  resolution_m: 0.05
  p_hit: 0.9
  p_miss: 0.48
  p_min: 0.1
  p_max: 0.98
  p_occupied: 0.8
  max_range_m: 5
  min_range_m: 0
traversability:
  h_min_m: 0.25
  penetrating: true
  max_ray_length_m: 5
  support_rays: true
  n_enter: 3
  n_exit: 10
  stair_far_m: 1.5
  semantic_keeps_geometric: true
inflation:
  min_height_m: 0.25
esdf:
  max_distance_m: 1
frontier:
  headroom_layers: 4
  min_cluster_size: 8
  max_cluster_size: 400
  max_cluster_extent_m: 1
  aabb_removal: false
  band_min_m: 0.1
active_perception:
  d_blind_m: 1
  n_down: 100
  vg_depth_m: 0.3
  vg_forward_m: 4
  look_down_pitch_rad: 0.5
  default_pitch_rad: 0
  descend_rate_m: 0.03
instances:
  delta_asso_m: 1
  downsample_voxel_m: 0.05
  min_detection_confidence: 0.25
  min_detection_points: 10
  reliable_confidence: 0.4
  min_observations: 2
  max_depth_m: 5
  pixel_stride: 1
  min_visible_points: 3
  visibility_margin_m: 0.1
  goal_search_radius_m: 1.5
  goal_max_drop_m: 1.5
  goal_max_rise_m: 0.3
  stairs_goal_max_rise_m: 3.2
  goal_eye_height_m: 0.6
  stairs_label: "stairs"
value_map:
  max_range_m: 5
  depth_tolerance_m: 0.1
  neighbourhood_radius_m: 0.5
path:
  lambda_esdf_m: 0.05
  d_safe_m: 0.3
  snap_radius_m: 0.3
tour:
  lambda_g_m: 0
  lambda_s_m: 2
  lambda_value_m: 1
  atsp:
    time_limit_s: 0.005
    seed: 1
    runs: 1
    candidates: 6
    max_trials: 0
    exact_max_n: 12
execute:
  lookahead_m: 0.5
  forward_step_m: 0.25
  turn_step_deg: 30
  turn_threshold_deg: 15
  stuck_distance_m: 0.1
  goal_reached_m: 0.2
  front_distance_m: 0.25
  front_min_height_m: 0.3
  front_max_height_m: 0.6
  max_failures: 3
  same_goal_radius_m: 0.5
explorer:
  traversable_categories: ["floor", "stairs", "rug"]
  landmark_queries: ["stairs"]
  value_prompt: "Seems like there is a {} ahead."
  stairs_detected_pixels: 2000
  footprint_m: 0.15
  start_footprint_m: 0.5
  deterministic: false
  frontier_limit: 10
  floor_first_band_m: 0.6
  transition_band_m: 0.3
  failed_target_retry_steps: 100
  goal_refresh_steps: 10
  approach_gap_m: 1.5
  stop_distance_m: 0.85
  stop_max_rise_m: 0.3
  stop_max_drop_m: 1.6
  max_align_attempts: 16
  align_yaw_tolerance_rad: 0.3
  level_pitch_tolerance_rad: 0.1
  look_around_turns: 12
  look_around_down: true
  max_renewed_look_arounds: 1
  no_candidate_steps: 3
  max_stuck_steps: 80
  stuck_progress_m: 0.25
  stuck_spread_m: 0.5
  frontier_pursuit_base_steps: 40
  frontier_pursuit_steps_per_m: 8
  frontier_pursuit_by_place: true
  pursuit_place_radius_m: 1
  pursuit_place_height_m: 0.6
  replan_period_steps: 3
  goal_switch_margin_m: 1
  camera_cooldown_steps: 6
  stair_request_distance_m: 2.5
  transition_floor_change_m: 2
  transition_max_steps: 250
method:
  name: "travexplorer"
  frontier_mode: traversable
  single_floor: false
  semantic_traversability: true
  semantic_only: false
  active_perception: true
  value_map: true
  instance_fusion: true
  tour: true
control:
  mode: discrete
  v_max_mps: 1
  a_max_mps2: 0.25
  yaw_rate_max_radps: 1
  tracker_v_max_mps: 1
  tracker_a_max_mps2: 0.25
  tracker_yaw_rate_max_radps: 1
  holonomic: true
  check_body: true
