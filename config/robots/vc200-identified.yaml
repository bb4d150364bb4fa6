# Robot profile identified by agv-sim identify (pipeline/calibrate.py): the motors
# that, driven open loop by the PWM the legacy script sent (rebuilt from each log,
# pipeline/script_commands.py), follow the logged wheel speeds best (least squares);
# the motors alone, not the closed loop (no motor_spread). Use it with --config.
# Provenance:
#   commit: "01ec081439a4bca59ba0445d422de18612738cb7+dirty"
#   made: "2026-12-24T12:01:54Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9"]
#   evaluations: 300
#   starts: [[0.0, 0.08], [0.0, 0.1], [0.0, 0.5], [0.0, 1.0], [0.15, 0.1], [0.15, 0.5], [0.15, 1.0], [0.3, 0.1], [0.3, 0.5], [0.3, 1.0]]
#   wheel_trajectory_rms_rad_s: 0.8293
#   start_rms_rad_s: 5.2423
# Each value's standard error (least squares, local, the residuals' correlation from
# row to row allowed for; pipeline/calibrate.py standard_errors):
#   left_gain: 0.1396 +- 0.026
#   right_gain: 0.1335 +- 0.018
#   left_dead_zone: 458.7 +- 5.8
#   right_dead_zone: 429.8 +- 4.3
#   time_constant: 0.6497 +- 0.093
#   actuation_delay: 0.1556 +- 0.0012
#   pwm_slew: 2.05e+04 +- 1.1e+04
#   coast_time_constant: 1.034 +- 0.31
# speed_noise_rad_s: measured (pipeline/wheel_turns.py): over 0.6 s of motion the rides' wheels
# turn the robot 0.0591 rad (sd) beyond what these motors predict from the
# commands (turn gain 0.5427); replayed as the script ran (pipeline/closed_loop_noise.py,
# 4 replays per ride) with a speed noise of 1.2715 rad/s they leave
# 0.0589 rad unexplained (turn gain 0.5825; open loop the match was 1.117 rad/s).
# Cross-validated by ride (4 folds, each fold's motors identified from its training rides' wheel logs):
#   its motors: docking distance MAE 462 mm (0.81 x the training folds' mean predictor),
#     time MAE 3.4 s, final distance MAE 24.9 mm, overshoot 40 % (real 44 %), 90 % interval
#     covers 50 %
#   drawn with the folds' spread: docking distance MAE 477 mm (0.84 x the training folds'
#     mean predictor), time MAE 3.5 s, final distance MAE 24.4 mm, overshoot 40 % (real 44
#     %), 90 % interval covers 62 %
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones (with a spread: below them, and a start that
# tune: searches them), PI gains for a 0.1 s response (lambda tuning), the stop
# tune: rule's coast and the monitor's tracking reference from the lag, a straight settle
# tune: before the stop, the turn away from the wall limited to keep the tail 60 mm
# tune: off it; a wheel whose motor lags more than its braked stop takes brakes at a stop,
# tune: and the alignment PID is slowed for wheels that answer slower than 0.12 s or
# tune: coast longer than 1.25 s.
# tune: a stop scatters the heading by 0.0509 rad (sd: the wheels' speed noise over its
# tune: run-on, pipeline/tune.py stop_scatter_rad; without the motors' spread):
# tune: its dockings' angle at rest should reach about 0.1019 rad p95, beyond the stop's 0.006
# tune: rad band; so the heading is trimmed at rest (controllers.default.trim) by pulses fitted
# tune: to these motors (1 dead steps, 0.01117 rad per step, rescaled per robot;
# tune: vc200-identified.yaml: ~0.008 rad p95), a docking more than 3 mm off its side setpoint
# tune: sidesteps there (four pivots at rest; vc200-identified.yaml: p95 2.9 mm on both walls),
# tune: and a retry backs it off only after 1 s outside its corridor
# tune: (controllers.default.retry).
controllers:
  default:
    align_pid:
      ki: 0.8814
      kp: 2.8166
    corner:
      end_wall_band_mm: 10.0
    monitor:
      runaway_time_s: 0.8054
      tracking_response_s: 0.9054
      tracking_start_s: 0.0
      tracking_time_s: 0.8054
    retry:
      retry_corridor_hold_s: 1.0
    steering:
      align_learn_swings: 0
      body_half_width_mm: 150.0
      body_rear_mm: 300.0
      tail_margin_mm: 60.0
    stop:
      angle_tolerance_rad: 0.006
      distance_tolerance_mm: 3.0
      settle_straight: true
      stop_time_s: 0.3935
      wheel_coast_s:
      - 0.3935
      - 0.3935
    trim:
      trim_dead_steps: 1
      trim_distance_band_mm: 3.0
      trim_enabled: true
      trim_learn: true
      trim_max_pulses: 12
      trim_timeout_s: 120.0
      trim_turn_per_step_rad: 0.01117
sim:
  max_time_s: 270.0
  robot:
    actuation_delay_s: 0.155631
    left_motor:
      coast_time_constant_s: 1.034175
      dead_zone_pwm: 458.705772
      gain_rad_s_per_pwm: 0.139593
      time_constant_s: 0.649737
    pwm_slew_per_s: 20497.797132
    right_motor:
      coast_time_constant_s: 1.034175
      dead_zone_pwm: 429.844478
      gain_rad_s_per_pwm: 0.133455
      time_constant_s: 0.649737
    speed_noise_rad_s: 1.2715
wheels:
  left:
    anti_windup: true
    brake_boost_s: 0.0
    brake_learn: false
    brake_pwm_per_rad_s: 7.79
    dead_zone_offset_pwm: 458.706
    dead_zone_search: false
    gain_learn_swings: 0
    gain_swing_rad_s: 5.086
    hold_integral: true
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    offset_trim: true
    overrun_brake_rad_s: 0.0
    pid:
      kd: 0.0
      ki: 28.0235
      kp: 18.2079
    rein_pwm_s: 0.0
    search_delay_s: 0.1556
    stall_fraction: 0.0
    stall_ramp_pwm_s: 0.0
  right:
    anti_windup: true
    brake_boost_s: 0.0
    brake_learn: false
    brake_pwm_per_rad_s: 8.148
    dead_zone_offset_pwm: 429.844
    dead_zone_search: false
    gain_learn_swings: 0
    gain_swing_rad_s: 5.086
    hold_integral: true
    motor_gain_rad_s_per_pwm: 0.0
    motor_gain_sd: 0.0
    offset_trim: true
    overrun_brake_rad_s: 0.0
    pid:
      kd: 0.0
      ki: 29.3124
      kp: 19.0454
    rein_pwm_s: 0.0
    search_delay_s: 0.1556
    stall_fraction: 0.0
    stall_ramp_pwm_s: 0.0
