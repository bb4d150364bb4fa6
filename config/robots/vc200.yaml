# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with
# --config (agv-sim, the nodes' ~config). Provenance:
#   commit: "87eed63669c918f3b8146cac58073e9323fd9aea"
#   made: "2026-12-20T05:47:06Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9", "rides_new_500/ride_0_base_speed_2.8_without_rosbag", "rides_new_500/ride_1_base_speed_2.8_without_rosbag", "rides_new_500/ride_5_base_speed_2.5_without_rosbag", "rides_new_500/ride_6_base_speed_2.5_without_rosbag"]
#   controller: "legacy"
#   generations: 12
#   popsize: 8
#   repeats: 4
#   seed: 0
#   loss: 21.1109
# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the
# cross-validation folds' fits):
#   left_gain: 0.7089 +- 0.34 (folds: +- 0.38)
#   right_gain: 0.07848 +- 0.053 (folds: +- 0.37)
#   left_dead_zone: 477.3 +- 64 (folds: +- 70)
#   right_dead_zone: 402.2 +- 48 (folds: +- 30)
#   time_constant: 0.5877 +- 0.14 (folds: +- 0.014)
#   actuation_delay: 0.05651 +- 0.048 (folds: +- 0.0024)
#   pwm_slew: 1.19e+04 +- 1.3e+04 (folds: +- 6.3e+03)
# motor_spread: each trial (with noise on) draws its motors with the folds' spread
# (nodes/sim/robot.py MotorSpread; modes: one per fold, its fit's deviation from the
# folds' mean over sqrt(folds - 1) in [left log gain, right log gain, left dead zone
# PWM, right dead zone PWM, log lag]): agv-sim run/compare --repeats then give each
# start a range that holds that uncertainty too.
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones, PI gains for a 0.1 s response (lambda
# tune: tuning), the stop rule's coast and the monitor's tracking reference from the lag,
# tune: the turn away from the wall limited to keep the tail 60 mm off it.
controllers:
  default:
    monitor:
      tracking_response_s: 0.7442
      tracking_time_s: 0.6442
    steering:
      body_half_width_mm: 150.0
      body_rear_mm: 300.0
      tail_margin_mm: 60.0
    stop:
      angle_tolerance_rad: 0.008
      stop_time_s: 0.6442
sim:
  robot:
    actuation_delay_s: 0.056508
    left_motor:
      dead_zone_pwm: 477.330255
      gain_rad_s_per_pwm: 0.708924
      time_constant_s: 0.587692
    motor_spread:
      modes:
      - - -0.697
        - -0.1177
        - -43.6348
        - -16.2078
        - -0.1694
      - - 0.2755
        - 0.4229
        - -23.1753
        - 13.7243
        - 0.0345
      - - 0.2711
        - -0.5782
        - 23.4425
        - -14.1641
        - -0.0265
      - - 0.1505
        - 0.273
        - 43.3676
        - 16.6477
        - 0.1613
    pwm_slew_per_s: 11900.568174
    right_motor:
      dead_zone_pwm: 402.246871
      gain_rad_s_per_pwm: 0.078483
      time_constant_s: 0.587692
wheels:
  left:
    anti_windup: true
    dead_zone_offset_pwm: 372.637
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 9.0129
      kp: 5.2968
    stall_ramp_pwm_s: 325.03
  right:
    anti_windup: true
    dead_zone_offset_pwm: 356.532
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 81.4114
      kp: 47.8448
    stall_ramp_pwm_s: 141.93
