# Every number of the docking stack, with its default: simulated robot, world and sensors
# (sim), wheel speed loops (wheels), trial sampling (trials) and the two controller presets.
# Units are in the names. `agv-sim run --config FILE` and the ROS launch files take a file
# with any subset of these keys; the README explains where each number comes from.
# Regenerate with: .venv/bin/python scripts/write_config.py
sim:
  control_rate_hz: 50.0
  physics_substeps: 1
  max_time_s: 90.0
  rest_time_s: 1.0
  noise: true
  pwm_timeout_s: 0.2
  faults: []
  robot:
    wheel_radius_mm: 47.3
    track_width_mm: 300.0
    footprint_front_mm: 120.0
    footprint_rear_mm: 300.0
    footprint_half_width_mm: 150.0
    side_sensors:
      spacing_mm: 195.0
      lateral_mm: 150.0
      behind_mm: 87.0
    forward_sensor_x_mm: 120.0
    forward_sensor_y_mm: 100.0
    left_motor:
      dead_zone_pwm: 480.0
      gain_rad_s_per_pwm: 0.5
      time_constant_s: 0.08
      max_speed_rad_s: 20.0
      coast_time_constant_s: 0.0
    right_motor:
      dead_zone_pwm: 450.0
      gain_rad_s_per_pwm: 0.5
      time_constant_s: 0.08
      max_speed_rad_s: 20.0
      coast_time_constant_s: 0.0
    motor_spread:
      gain_sigma: 0.0
      dead_zone_sigma_pwm: 0.0
      time_constant_sigma: 0.0
      modes: []
    actuation_delay_s: 0.0
    pwm_slew_per_s: 0.0
    speed_noise_rad_s: 0.0
    speed_noise_time_s: 0.2
  world:
    side_wall_start_x_mm: -1500.0
    straight_wall_end_x_mm: 9000.0
    end_wall_x_mm: 6500.0
    end_wall_length_mm: 3000.0
    corner_angle_deg: 90.0
    gap_start_x_mm: 0.0
    gap_width_mm: 0.0
    uneven_amplitude_mm: 0.0
    uneven_step_mm: 400.0
    uneven_start_x_mm: -500.0
    uneven_end_x_mm: 6500.0
    box_start_x_mm: 0.0
    box_length_mm: 0.0
    box_depth_mm: 0.0
    clutter_count: 0
    clutter_x_mm:
    - -1000.0
    - 8000.0
    clutter_y_mm:
    - -4500.0
    - -2500.0
    clutter_size_mm:
    - 200.0
    - 700.0
    world_seed: 1
  pololu:
    rate_hz: 15.0
    noise_sigma_mm: 3.6
    resolution_mm: 1.0
    min_range_mm: 10.0
    max_range_mm: 2000.0
    dropout_probability: 0.01
    spike_probability: 0.03
    spike_min_mm: 5.0
    spike_max_mm: 10.0
    gain:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    offset_mm:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
  tfmini:
    rate_hz: 100.0
    noise_sigma_mm: 20.0
    resolution_mm: 10.0
    min_range_mm: 100.0
    max_range_mm: 12000.0
    dropout_probability: 0.005
    spike_probability: 0.0
    spike_min_mm: 5.0
    spike_max_mm: 10.0
    gain:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    offset_mm:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
  laser:
    beams: 360
    rate_hz: 7.66
    min_range_mm: 150.0
    max_range_mm: 12000.0
    noise_sigma_mm: 1.68
    resolution_mm: 1.0
    invalid_probability: 0.004
    mount_x_mm: -199.8
    mount_y_mm: -12.8
    mount_yaw_rad: -0.0302
    angle_min_rad: -3.1241390705108643
  encoders:
    noise_sigma_rad_s: 0.03
    resolution_rad_s: 0.04
  loop_step_quantiles_s: []
wheels:
  left:
    pid:
      kp: 5.0
      ki: 5.0
      kd: 0.1
      output_min: -1000.0
      output_max: 1000.0
      first_dt_s: 0.0
      integral_limit: 0.0
    dead_zone_offset_pwm: 480.0
    min_speed_rad_s: 2.5
    pwm_limit: 1000.0
    measurement_filter_s: 0.03
    offset_trim: true
    trim_range_pwm: 150.0
    anti_windup: true
    hold_integral: false
    stall_ramp_pwm_s: 0.0
    stall_speed_rad_s: 0.3
    stall_fraction: 0.0
    dead_zone_search: false
    search_delay_s: 0.0
    brake_pwm_per_rad_s: 0.0
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    overrun_brake_rad_s: 0.0
    brake_learn: false
    brake_boost_s: 0.0
    brake_creep_pwm_s: 0.0
    rein_pwm_s: 0.0
    gain_learn_swings: 0
    gain_swing_rad_s: 1.5
    identify_motor: false
    motor_time_constant_s: 0.0
  right:
    pid:
      kp: 6.0
      ki: 5.0
      kd: 0.1
      output_min: -1000.0
      output_max: 1000.0
      first_dt_s: 0.0
      integral_limit: 0.0
    dead_zone_offset_pwm: 450.0
    min_speed_rad_s: 2.5
    pwm_limit: 1000.0
    measurement_filter_s: 0.03
    offset_trim: true
    trim_range_pwm: 150.0
    anti_windup: true
    hold_integral: false
    stall_ramp_pwm_s: 0.0
    stall_speed_rad_s: 0.3
    stall_fraction: 0.0
    dead_zone_search: false
    search_delay_s: 0.0
    brake_pwm_per_rad_s: 0.0
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    overrun_brake_rad_s: 0.0
    brake_learn: false
    brake_boost_s: 0.0
    brake_creep_pwm_s: 0.0
    rein_pwm_s: 0.0
    gain_learn_swings: 0
    gain_swing_rad_s: 1.5
    identify_motor: false
    motor_time_constant_s: 0.0
legacy_wheels:
  left:
    pid:
      kp: 5.0
      ki: 5.0
      kd: 0.1
      output_min: -1000.0
      output_max: 1000.0
      first_dt_s: 0.0
      integral_limit: 0.0
    dead_zone_offset_pwm: 480.0
    min_speed_rad_s: 2.5
    pwm_limit: 1000.0
    measurement_filter_s: 0.0
    offset_trim: false
    trim_range_pwm: 150.0
    anti_windup: false
    hold_integral: false
    stall_ramp_pwm_s: 0.0
    stall_speed_rad_s: 0.3
    stall_fraction: 0.0
    dead_zone_search: false
    search_delay_s: 0.0
    brake_pwm_per_rad_s: 0.0
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    overrun_brake_rad_s: 0.0
    brake_learn: false
    brake_boost_s: 0.0
    brake_creep_pwm_s: 0.0
    rein_pwm_s: 0.0
    gain_learn_swings: 0
    gain_swing_rad_s: 1.5
    identify_motor: false
    motor_time_constant_s: 0.0
  right:
    pid:
      kp: 6.0
      ki: 5.0
      kd: 0.1
      output_min: -1000.0
      output_max: 1000.0
      first_dt_s: 0.0
      integral_limit: 0.0
    dead_zone_offset_pwm: 450.0
    min_speed_rad_s: 2.5
    pwm_limit: 1000.0
    measurement_filter_s: 0.0
    offset_trim: false
    trim_range_pwm: 150.0
    anti_windup: false
    hold_integral: false
    stall_ramp_pwm_s: 0.0
    stall_speed_rad_s: 0.3
    stall_fraction: 0.0
    dead_zone_search: false
    search_delay_s: 0.0
    brake_pwm_per_rad_s: 0.0
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    overrun_brake_rad_s: 0.0
    brake_learn: false
    brake_boost_s: 0.0
    brake_creep_pwm_s: 0.0
    rein_pwm_s: 0.0
    gain_learn_swings: 0
    gain_swing_rad_s: 1.5
    identify_motor: false
    motor_time_constant_s: 0.0
trials:
  distance_mm:
  - 250.0
  - 850.0
  angle_rad:
  - -0.3
  - 0.3
  wide_angle_share: 0.1
  wide_angle_rad:
  - -0.45
  - 0.45
  base_speed_rad_s:
  - 2.5
  - 2.8
  distance_setpoint_mm:
  - 300.0
  - 700.0
  front_setpoint_mm:
  - 150.0
  - 400.0
  end_wall_ahead_mm:
  - 3000.0
  - 6000.0
  min_clearance_mm: 30.0
controllers:
  default:
    distance_pid:
      kp: 0.002
      ki: 2.0e-05
      kd: 2.0e-05
      output_min: -0.3
      output_max: 0.3
      first_dt_s: 0.0
      integral_limit: 0.0
    align_pid:
      kp: 6.0
      ki: 4.0
      kd: 0.008
      output_min: -20.0
      output_max: 20.0
      first_dt_s: 0.0
      integral_limit: 0.0
    layout:
      spacing_mm: 195.0
      lateral_mm: 150.0
      behind_mm: 87.0
    wheel_radius_mm: 47.3
    track_width_mm: 300.0
    estimator:
      median_window: 5
      estimator_time_s: 8.0
      distance_estimator_time_s: 1.0
      front_estimator_time_s: 0.3
      measurement_lag_s: 0.17
      front_lag_s: 0.15
      startup_averaging: true
      angle_from_distance_gain: 0.05
      coupling_min_speed_mm_s: 30.0
      pair_distance: true
      laser_measurement_lag_s: 0.0
      laser_estimator_time_s: 2.0
    steering:
      setpoint_feedforward: true
      max_feedforward_rate_rad_s: 0.5
      conditional_integration: true
      capture_time_s: 1.0
      capture_band_mm: 20.0
      zero_angle_in_band: false
      allocation: shift
      min_wheel_speed_rad_s: 2.5
      tail_margin_mm: 0.0
      body_rear_mm: 300.0
      body_half_width_mm: 150.0
      align_learn_swings: 0
      align_swing_rad: 0.05
    stop:
      stop_rule: precise
      distance_tolerance_mm: 2.0
      angle_tolerance_rad: 0.012
      settle_time_s: 0.2
      legacy_band_fraction: 0.1
      legacy_side_difference_mm: 10.0
      stop_time_s: 0.08
      wheel_coast_s:
      - 0.0
      - 0.0
      landing_time_s: 6.0
      settle_straight: false
      docked_distance_band_mm: 10.0
      docked_angle_band_rad: 0.05
    corner:
      front_tolerance_mm: 3.0
      front_agreement_mm: 40.0
      forward_sensor_x_mm: 120.0
      forward_sensor_y_mm: 100.0
      side_wall_margin_mm: 50.0
      front_stale_s: 0.5
      reject_side_wall: true
      run_in_s: 0.3
      aim_at_rest_s: 0.5
      end_wall_band_mm: 0.0
    failure:
      wall_lost_time_s: 0.5
      approach_timeout_s: 60.0
      align_timeout_s: 30.0
      final_timeout_s: 60.0
    safety:
      min_distance_setpoint_mm: 180.0
      max_base_speed_rad_s: 20.0
    monitor:
      enabled: true
      stale_reading_s: 0.09
      scan_stale_reading_s: 0.2
      max_invalid_readings: 2
      fast_speed_mm_s: 150.0
      sensor_fault_s: 0.5
      consistency_window_s: 1.0
      consistency_tolerance_mm: 25.0
      consistency_noise_sigmas: 4.0
      pololu_noise_sigma_mm: 3.6
      tfmini_noise_sigma_mm: 20.0
      laser_noise_sigma_mm: 1.0
      fused_noise_sigma_mm: 1.0
      consistency_steps: 10
      consistency_tolerance_per_rad_mm: 100.0
      forward_check_max_angle_rad: 0.1
      tracking_error_rad_s: 1.2
      tracking_time_s: 0.1
      tracking_fraction: 0.6
      tracking_response_s: 0.15
      tracking_start_s: 0.0
      overspeed_factor: 2.0
      overspeed_margin_rad_s: 2.0
      runaway_time_s: 0.1
      tracking_progress_rad_s: 0.3
      output_hold_s: 0.04
      output_stale_s: 0.1
      frozen_output_steps: 3
      saturation_pwm: 1000.0
    undock:
      staging_offset_mm: 300.0
      max_staging_distance_mm: 1500.0
      reverse_speed_rad_s: 2.5
      staging_gain_rad_per_mm: 0.004
      max_turn_rad: 0.3
      staging_tolerance_mm: 15.0
      staging_angle_tolerance_rad: 0.03
      smoothing_s: 0.3
      staging_settle_s: 0.2
      undock_timeout_s: 30.0
      body_front_mm: 120.0
      body_half_width_mm: 150.0
      turn_clearance_mm: 20.0
    retry:
      retry_corridor_mm: 40.0
      retry_corridor_rad: 0.15
      retry_corridor_after_s: 2.0
      retry_corridor_hold_s: 0.0
      retry_staging_offset_mm: 100.0
      retry_staging_angle_rad: 0.15
      retry_wait_readings_s: 2.0
    trim:
      trim_enabled: false
      trim_stop_angle_rad: 0.03
      trim_tolerance_rad: 0.006
      trim_rest_s: 1.0
      trim_settle_rad: 0.002
      trim_speed_rad_s: 2.5
      trim_turn_per_step_rad: 0.0158
      trim_dead_steps: 0
      trim_max_steps: 5
      trim_max_pulses: 12
      trim_learn: false
      trim_timeout_s: 60.0
      trim_distance_band_mm: 0.0
      trim_sidestep_tolerance_rad: 0.02
      trim_max_sidesteps: 2
      trim_abort_rad: 0.3
    laser:
      angle_min_rad: -3.1241390705108643
      angle_increment_rad: 0.017453292519943295
      min_range_mm: 150.0
      max_range_mm: 12000.0
      range_resolution_mm: 1.0
      mount_x_mm: -199.8
      mount_y_mm: -12.8
      mount_yaw_rad: -0.0302
      side_sector_rad: 1.3089969389957472
      beam_stride: 2
      max_wall_range_mm: 3000.0
      end_sector_rad: 0.6108652381980153
      max_end_range_mm: 4000.0
      hypotheses: 32
      inlier_mm: 25.0
      refine_floor_mm: 4.0
      min_inliers: 12
      max_residual_mm: 15.0
      max_jump_mm: 60.0
      max_jump_rad: 0.15
      max_scan_age_s: 0.3
      track_gate_mm: 40.0
      lost_after_scans: 3
    fusion:
      tof_distance_sigma_mm: 1.5
      tof_angle_sigma_rad: 0.012
      laser_distance_sigma_mm: 1.0
      laser_angle_sigma_rad: 0.003
      gate_mm: 8.0
      gate_rad: 0.05
    range_correction:
      gain:
      - 1.0
      - 1.0
      - 1.0
      - 1.0
      offset_mm:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
  legacy:
    distance_pid:
      kp: 0.001
      ki: 0.0
      kd: 0.0
      output_min: -0.3
      output_max: 0.3
      first_dt_s: 0.0
      integral_limit: 0.0
    align_pid:
      kp: 3.0
      ki: 0.5
      kd: 0.008
      output_min: -20.0
      output_max: 20.0
      first_dt_s: 0.0
      integral_limit: 0.0
    layout:
      spacing_mm: 195.0
      lateral_mm: 150.0
      behind_mm: 87.0
    wheel_radius_mm: 47.3
    track_width_mm: 300.0
    estimator:
      median_window: 5
      estimator_time_s: 0.0
      distance_estimator_time_s: 2.5
      front_estimator_time_s: 0.3
      measurement_lag_s: 0.17
      front_lag_s: 0.15
      startup_averaging: false
      angle_from_distance_gain: 0.0
      coupling_min_speed_mm_s: 30.0
      pair_distance: false
      laser_measurement_lag_s: 0.0
      laser_estimator_time_s: 2.0
    steering:
      setpoint_feedforward: false
      max_feedforward_rate_rad_s: 0.5
      conditional_integration: false
      capture_time_s: 0.0
      capture_band_mm: 20.0
      zero_angle_in_band: true
      allocation: clamp
      min_wheel_speed_rad_s: 2.5
      tail_margin_mm: 0.0
      body_rear_mm: 300.0
      body_half_width_mm: 150.0
      align_learn_swings: 0
      align_swing_rad: 0.05
    stop:
      stop_rule: legacy
      distance_tolerance_mm: 2.0
      angle_tolerance_rad: 0.005
      settle_time_s: 0.0
      legacy_band_fraction: 0.1
      legacy_side_difference_mm: 10.0
      stop_time_s: 0.08
      wheel_coast_s:
      - 0.0
      - 0.0
      landing_time_s: 0.0
      settle_straight: false
      docked_distance_band_mm: 0.0
      docked_angle_band_rad: 0.0
    corner:
      front_tolerance_mm: 3.0
      front_agreement_mm: 40.0
      forward_sensor_x_mm: 120.0
      forward_sensor_y_mm: 100.0
      side_wall_margin_mm: 50.0
      front_stale_s: 0.5
      reject_side_wall: false
      run_in_s: 0.0
      aim_at_rest_s: 0.0
      end_wall_band_mm: 0.0
    failure:
      wall_lost_time_s: 0.5
      approach_timeout_s: 60.0
      align_timeout_s: 30.0
      final_timeout_s: 60.0
    safety:
      min_distance_setpoint_mm: 180.0
      max_base_speed_rad_s: 20.0
    monitor:
      enabled: true
      stale_reading_s: 0.09
      scan_stale_reading_s: 0.2
      max_invalid_readings: 2
      fast_speed_mm_s: 150.0
      sensor_fault_s: 0.5
      consistency_window_s: 1.0
      consistency_tolerance_mm: 25.0
      consistency_noise_sigmas: 4.0
      pololu_noise_sigma_mm: 3.6
      tfmini_noise_sigma_mm: 20.0
      laser_noise_sigma_mm: 1.0
      fused_noise_sigma_mm: 1.0
      consistency_steps: 10
      consistency_tolerance_per_rad_mm: 100.0
      forward_check_max_angle_rad: 0.1
      tracking_error_rad_s: 1.2
      tracking_time_s: 0.1
      tracking_fraction: 0.6
      tracking_response_s: 0.15
      tracking_start_s: 0.0
      overspeed_factor: 2.0
      overspeed_margin_rad_s: 2.0
      runaway_time_s: 0.1
      tracking_progress_rad_s: 0.3
      output_hold_s: 0.04
      output_stale_s: 0.1
      frozen_output_steps: 3
      saturation_pwm: 1000.0
    undock:
      staging_offset_mm: 300.0
      max_staging_distance_mm: 1500.0
      reverse_speed_rad_s: 2.5
      staging_gain_rad_per_mm: 0.004
      max_turn_rad: 0.3
      staging_tolerance_mm: 15.0
      staging_angle_tolerance_rad: 0.03
      smoothing_s: 0.3
      staging_settle_s: 0.2
      undock_timeout_s: 30.0
      body_front_mm: 120.0
      body_half_width_mm: 150.0
      turn_clearance_mm: 20.0
    retry:
      retry_corridor_mm: 40.0
      retry_corridor_rad: 0.15
      retry_corridor_after_s: 2.0
      retry_corridor_hold_s: 0.0
      retry_staging_offset_mm: 100.0
      retry_staging_angle_rad: 0.15
      retry_wait_readings_s: 2.0
    trim:
      trim_enabled: false
      trim_stop_angle_rad: 0.03
      trim_tolerance_rad: 0.006
      trim_rest_s: 1.0
      trim_settle_rad: 0.002
      trim_speed_rad_s: 2.5
      trim_turn_per_step_rad: 0.0158
      trim_dead_steps: 0
      trim_max_steps: 5
      trim_max_pulses: 12
      trim_learn: false
      trim_timeout_s: 60.0
      trim_distance_band_mm: 0.0
      trim_sidestep_tolerance_rad: 0.02
      trim_max_sidesteps: 2
      trim_abort_rad: 0.3
    laser:
      angle_min_rad: -3.1241390705108643
      angle_increment_rad: 0.017453292519943295
      min_range_mm: 150.0
      max_range_mm: 12000.0
      range_resolution_mm: 1.0
      mount_x_mm: -199.8
      mount_y_mm: -12.8
      mount_yaw_rad: -0.0302
      side_sector_rad: 1.3089969389957472
      beam_stride: 2
      max_wall_range_mm: 3000.0
      end_sector_rad: 0.6108652381980153
      max_end_range_mm: 4000.0
      hypotheses: 32
      inlier_mm: 25.0
      refine_floor_mm: 4.0
      min_inliers: 12
      max_residual_mm: 15.0
      max_jump_mm: 60.0
      max_jump_rad: 0.15
      max_scan_age_s: 0.3
      track_gate_mm: 40.0
      lost_after_scans: 3
    fusion:
      tof_distance_sigma_mm: 1.5
      tof_angle_sigma_rad: 0.012
      laser_distance_sigma_mm: 1.0
      laser_angle_sigma_rad: 0.003
      gate_mm: 8.0
      gate_rad: 0.05
    range_correction:
      gain:
      - 1.0
      - 1.0
      - 1.0
      - 1.0
      offset_mm:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
