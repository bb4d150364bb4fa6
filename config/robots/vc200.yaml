# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with
# --config (agv-sim, the nodes' ~config). Provenance:
#   commit: "5460f7d8a46b00b686c774a4f127add1a4d2a659"
#   made: "2026-12-23T17:20:07Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9", "rides_new_500/ride_0_base_speed_2.8_without_rosbag", "rides_new_500/ride_1_base_speed_2.8_without_rosbag", "rides_new_500/ride_5_base_speed_2.5_without_rosbag", "rides_new_500/ride_6_base_speed_2.5_without_rosbag"]
#   controller: "legacy"
#   generations: 12
#   popsize: 8
#   repeats: 4
#   seed: 0
#   loss: 20.0444
#   started_from: {"fold": 4, "loss": 21.2}
# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the
# cross-validation folds' fits):
#   left_gain: 0.4633 +- 0.42 (folds: +- 0.041)
#   right_gain: 0.2268 +- 0.22 (folds: +- 0.023)
#   left_dead_zone: 305.6 +- 34 (folds: +- 26)
#   right_dead_zone: 425.5 +- 55 (folds: +- 48)
#   time_constant: 1.306 +- 0.45 (folds: +- 0.41)
#   actuation_delay: 0.09275 +- 0.07 (folds: +- 0.12)
#   pwm_slew: 1.261e+04 +- 1.3e+04 (folds: +- 6.7e+03)
#   coast_time_constant: 1.173 +- 1.3 (folds: +- 0.62)
#   speed_noise: 0.145 +- 0.17 (folds: +- 0.58)
# motor_spread: each trial (with noise on) draws its motors with the folds' spread
# (nodes/sim/robot.py MotorSpread; modes: one per fold, its fit's deviation from the
# folds' mean over sqrt(folds - 1) in [left log gain, right log gain, left dead zone
# PWM, right dead zone PWM, log lag]): agv-sim run/compare --repeats then give each
# start a range that holds that uncertainty too.
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones (with a spread: below them, and a start that
# tune: searches them), PI gains for a 0.3093 s response (lambda tuning), the stop
# tune: rule's coast and the monitor's tracking reference from the lag, a straight settle
# tune: before the stop, the turn away from the wall limited to keep the tail 60 mm
# tune: off it; a wheel whose motor lags more than its braked stop takes brakes at a stop,
# tune: and the alignment PID is slowed for wheels that answer slower than 0.12 s or
# tune: coast longer than 1.25 s.
# tune: a stop scatters the heading by 0.0113 rad (sd: the wheels' speed noise over its
# tune: run-on, pipeline/tune.py stop_scatter_rad; without the motors' spread):
# tune: its dockings' angle at rest should reach about 0.0226 rad p95, beyond the stop's 0.006
# tune: rad band; its motors are drawn per trial, so a docking that comes to rest outside the
# tune: band is trimmed there by pulses fitted to its nominal motors (1 dead steps, 0.00849 rad
# tune: per step, rescaled per robot, up to 20 pulses, one more than 10 mm off its side setpoint
# tune: sidesteps there: controllers.default.trim; an L meeting its end wall within 10 mm docks
# tune: there: controllers.default.corner), a wheel its stop's brake turns backward halves its
# tune: brake (wheels.<side>.brake_learn), one its brake slows too little doubles it
# tune: (wheels.<side>.brake_boost_s), one whose speed swings quickly about its setpoint halves
# tune: its PI gains (wheels.<side>.gain_learn_swings), each wheel's kp follows the motor its
# tune: driving identifies (wheels.<side>.identify_motor) and a robot that swings about the
# tune: wall's angle halves its alignment PID (controllers.default.steering.align_learn_swings;
# tune: vc200.yaml: ~0.009 rad p95).
controllers:
  default:
    align_pid:
      integral_limit: 0.5
      ki: 0.3563
      kp: 1.7908
    corner:
      end_wall_band_mm: 10.0
    monitor:
      runaway_time_s: 1.3989
      tracking_response_s: 1.7082
      tracking_start_s: 5.595504
      tracking_time_s: 1.3989
    retry:
      retry_corridor_hold_s: 2.0
    steering:
      align_learn_swings: 4
      body_half_width_mm: 150.0
      body_rear_mm: 300.0
      tail_margin_mm: 60.0
    stop:
      angle_tolerance_rad: 0.006
      distance_tolerance_mm: 2.0
      settle_straight: true
      stop_time_s: 0.296
      wheel_coast_s:
      - 0.2929
      - 0.2991
    trim:
      trim_dead_steps: 1
      trim_distance_band_mm: 10.0
      trim_enabled: true
      trim_learn: true
      trim_max_pulses: 20
      trim_timeout_s: 120.0
      trim_turn_per_step_rad: 0.00849
sim:
  max_time_s: 270.0
  robot:
    actuation_delay_s: 0.092753
    left_motor:
      coast_time_constant_s: 1.173128
      dead_zone_pwm: 305.626548
      gain_rad_s_per_pwm: 0.463328
      time_constant_s: 1.306123
    motor_spread:
      modes:
      - - 0.0286
        - 0.1129
        - 10.083
        - 22.6299
        - -0.2436
      - - 0.2226
        - -0.0463
        - 4.4032
        - -8.7237
        - 0.336
      - - -0.208
        - -0.1683
        - -22.6598
        - -35.5177
        - 0.1553
      - - -0.0432
        - 0.1017
        - 8.1735
        - 21.6115
        - -0.2477
    pwm_slew_per_s: 12614.744015
    right_motor:
      coast_time_constant_s: 1.173128
      dead_zone_pwm: 425.466183
      gain_rad_s_per_pwm: 0.226843
      time_constant_s: 1.306123
    speed_noise_rad_s: 0.144974
wheels:
  left:
    anti_windup: true
    brake_boost_s: 0.3093
    brake_creep_pwm_s: 28.4
    brake_learn: true
    brake_pwm_per_rad_s: 6.956
    dead_zone_offset_pwm: 239.42
    dead_zone_search: true
    gain_learn_swings: 8
    gain_swing_rad_s: 1.5
    hold_integral: true
    identify_motor: true
    motor_gain_rad_s_per_pwm: 0.463328
    motor_gain_sd: 0.309
    motor_time_constant_s: 1.306123
    offset_trim: true
    overrun_brake_rad_s: 0.5
    pid:
      kd: 0.0
      ki: 2.5068
      kp: 7.0115
    rein_pwm_s: 14.2
    search_delay_s: 0.0928
    stall_fraction: 0.5
    stall_ramp_pwm_s: 28.4
  right:
    anti_windup: true
    brake_boost_s: 0.3093
    brake_creep_pwm_s: 51.61
    brake_learn: true
    brake_pwm_per_rad_s: 14.207
    dead_zone_offset_pwm: 305.134
    dead_zone_search: true
    gain_learn_swings: 8
    gain_swing_rad_s: 1.5
    hold_integral: true
    identify_motor: true
    motor_gain_rad_s_per_pwm: 0.226843
    motor_gain_sd: 0.2314
    motor_time_constant_s: 1.306123
    offset_trim: true
    overrun_brake_rad_s: 0.5
    pid:
      kd: 0.0
      ki: 5.1202
      kp: 14.3211
    rein_pwm_s: 25.8
    search_delay_s: 0.0928
    stall_fraction: 0.5
    stall_ramp_pwm_s: 51.61
