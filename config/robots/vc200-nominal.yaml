# The calibrated VC200 (vc200.yaml) with its fitted motors in every trial: no per-trial draws
# around them (motor_spread off), and our default controller tuned for those motors (below:
# `agv-sim tune config/robots/vc200-nominal.yaml -o config/robots/vc200-nominal.yaml --force`;
# offsets at the dead zones, no stall ramp). `agv-sim run --config` this file checks our
# controller on the robot as fitted; vc200.yaml (tuned for its spread) across its uncertainty.
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones (with a spread: below them, and a start that
# tune: searches them), PI gains for a 0.1 s response (lambda tuning), the stop
# tune: rule's coast and the monitor's tracking reference from the lag, a straight settle
# tune: before the stop, the turn away from the wall limited to keep the tail 60 mm
# tune: off it; a wheel whose motor lags more than its braked stop takes brakes at a stop,
# tune: and the alignment PID is slowed for wheels that answer slower than 0.12 s or
# tune: coast longer than 1.25 s.
# tune: a stop scatters the heading by 0.0044 rad (sd: the wheels' speed noise over its
# tune: run-on, pipeline/tune.py stop_scatter_rad; without the motors' spread):
# tune: its dockings' angle at rest should reach about 0.0087 rad p95, beyond the stop's 0.006
# tune: rad band; a docking that comes to rest outside the band is trimmed there by pulses
# tune: fitted to these motors (1 dead steps, 0.00849 rad per step, rescaled per robot:
# tune: controllers.default.trim; vc200-nominal.yaml: 0.008 rad p95).
base: vc200.yaml
controllers:
  default:
    align_pid:
      integral_limit: 0.0
      ki: 1.5503
      kp: 3.7354
    corner:
      end_wall_band_mm: 0.0
    monitor:
      runaway_time_s: 1.3989
      tracking_response_s: 1.4989
      tracking_start_s: 0.0
      tracking_time_s: 1.3989
    retry:
      retry_corridor_hold_s: 0.0
    steering:
      align_learn_swings: 0
      body_half_width_mm: 150.0
      body_rear_mm: 300.0
      tail_margin_mm: 60.0
    stop:
      angle_tolerance_rad: 0.006
      distance_tolerance_mm: 2.0
      settle_straight: true
      stop_time_s: 0.2193
      wheel_coast_s:
      - 0.2193
      - 0.2193
    trim:
      trim_dead_steps: 1
      trim_distance_band_mm: 0.0
      trim_enabled: true
      trim_learn: true
      trim_max_pulses: 12
      trim_stop_angle_rad: 0.006
      trim_timeout_s: 60.0
      trim_turn_per_step_rad: 0.00849
sim:
  max_time_s: 90.0
  robot:
    motor_spread:
      dead_zone_sigma_pwm: 0.0
      gain_sigma: 0.0
      modes: []
      time_constant_sigma: 0.0
wheels:
  left:
    anti_windup: true
    brake_boost_s: 0.0
    brake_creep_pwm_s: 0.0
    brake_learn: false
    brake_pwm_per_rad_s: 13.038
    dead_zone_offset_pwm: 305.627
    dead_zone_search: false
    gain_learn_swings: 0
    gain_swing_rad_s: 1.5
    hold_integral: true
    identify_motor: false
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    motor_time_constant_s: 0.0
    offset_trim: true
    overrun_brake_rad_s: 0.0
    pid:
      kd: 0.0
      ki: 11.1972
      kp: 14.6249
    rein_pwm_s: 0.0
    search_delay_s: 0.0928
    stall_fraction: 0.0
    stall_ramp_pwm_s: 0.0
  right:
    anti_windup: true
    brake_boost_s: 0.0
    brake_creep_pwm_s: 0.0
    brake_learn: false
    brake_pwm_per_rad_s: 26.63
    dead_zone_offset_pwm: 425.466
    dead_zone_search: false
    gain_learn_swings: 0
    gain_swing_rad_s: 1.5
    hold_integral: true
    identify_motor: false
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    motor_time_constant_s: 0.0
    offset_trim: true
    overrun_brake_rad_s: 0.0
    pid:
      kd: 0.0
      ki: 22.8704
      kp: 29.8715
    rein_pwm_s: 0.0
    search_delay_s: 0.0928
    stall_fraction: 0.0
    stall_ramp_pwm_s: 0.0
