# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with
# --config (agv-sim, the nodes' ~config). Provenance:
#   commit: "c23c647efaabb9f230306160d56c7c09cb2685e6"
#   made: "2026-12-20T08:47:05Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9", "rides_new_500/ride_0_base_speed_2.8_without_rosbag", "rides_new_500/ride_1_base_speed_2.8_without_rosbag", "rides_new_500/ride_5_base_speed_2.5_without_rosbag", "rides_new_500/ride_6_base_speed_2.5_without_rosbag"]
#   controller: "legacy"
#   generations: 12
#   popsize: 8
#   repeats: 4
#   seed: 0
#   loss: 17.8536
#   started_from: {"fold": 3, "loss": 17.8947}
# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the
# cross-validation folds' fits):
#   left_gain: 0.9385 +- 0.23 (folds: +- 0.36)
#   right_gain: 0.1761 +- 0.089 (folds: +- 0.36)
#   left_dead_zone: 435.2 +- 30 (folds: +- 52)
#   right_dead_zone: 361.8 +- 31 (folds: +- 26)
#   time_constant: 0.05548 +- 0.019 (folds: +- 0.011)
#   actuation_delay: 0.005301 +- 0.014 (folds: +- 0.0025)
#   pwm_slew: 1.114e+04 +- 4.5e+03 (folds: +- 7.1e+03)
# motor_spread: each trial (with noise on) draws its motors with the folds' spread
# (nodes/sim/robot.py MotorSpread; modes: one per fold, its fit's deviation from the
# folds' mean over sqrt(folds - 1) in [left log gain, right log gain, left dead zone
# PWM, right dead zone PWM, log lag]): agv-sim run/compare --repeats then give each
# start a range that holds that uncertainty too.
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones (with a spread: below them, and a start that
# tune: searches them), PI gains for a 0.1 s response (lambda tuning), the stop
# tune: rule's coast and the monitor's tracking reference from the lag, a straight settle
# tune: before the stop, the turn away from the wall limited to keep the tail 60 mm
# tune: off it; a wheel whose motor lags more than its braked stop takes brakes at a stop,
# tune: and the alignment PID is slowed for wheels that answer slower than 0.12 s or
# tune: coast longer than 1.25 s.
controllers:
  default:
    align_pid:
      ki: 4.0
      kp: 6.0
    monitor:
      runaway_time_s: 0.1
      tracking_response_s: 0.1608
      tracking_start_s: 0.4
      tracking_time_s: 0.2345
    steering:
      body_half_width_mm: 150.0
      body_rear_mm: 300.0
      tail_margin_mm: 60.0
    stop:
      angle_tolerance_rad: 0.006
      settle_straight: true
      stop_time_s: 0.0544
      wheel_coast_s:
      - 0.0544
      - 0.0544
sim:
  robot:
    actuation_delay_s: 0.005301
    left_motor:
      dead_zone_pwm: 435.155611
      gain_rad_s_per_pwm: 0.938531
      time_constant_s: 0.055484
    motor_spread:
      modes:
      - - -0.5911
        - 0.2086
        - -17.3391
        - 7.4504
        - -0.1005
      - - 0.2401
        - 0.3141
        - -31.9405
        - 5.8382
        - 0.0116
      - - 0.2357
        - -0.687
        - 14.6772
        - -22.0502
        - -0.0494
      - - 0.1152
        - 0.1643
        - 34.6023
        - 8.7616
        - 0.1384
    pwm_slew_per_s: 11135.693268
    right_motor:
      dead_zone_pwm: 361.812937
      gain_rad_s_per_pwm: 0.17608
      time_constant_s: 0.055484
wheels:
  left:
    anti_windup: true
    brake_pwm_per_rad_s: 0.0
    dead_zone_offset_pwm: 304.447
    dead_zone_search: true
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 10.1186
      kp: 0.5614
    rein_pwm_s: 392.12
    search_delay_s: 0.0053
    stall_fraction: 0.5
    stall_ramp_pwm_s: 784.25
  right:
    anti_windup: true
    brake_pwm_per_rad_s: 0.0
    dead_zone_offset_pwm: 297.949
    dead_zone_search: true
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 53.9334
      kp: 2.9924
    rein_pwm_s: 191.59
    search_delay_s: 0.0053
    stall_fraction: 0.5
    stall_ramp_pwm_s: 383.18
