# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with
# --config (agv-sim, the nodes' ~config). Provenance:
#   commit: "c80a7dfc963d1b118b44adb2319ccefac0dd6dab+dirty"
#   made: "2026-12-20T03:02:25Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9", "rides_new_500/ride_0_base_speed_2.8_without_rosbag", "rides_new_500/ride_1_base_speed_2.8_without_rosbag", "rides_new_500/ride_5_base_speed_2.5_without_rosbag", "rides_new_500/ride_6_base_speed_2.5_without_rosbag"]
#   controller: "legacy"
#   generations: 12
#   popsize: 8
#   repeats: 4
#   seed: 0
#   loss: 20.7435
# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the
# cross-validation folds' fits):
#   left_gain: 0.5719 +- 0.14 (folds: +- 0.25)
#   right_gain: 0.09135 +- 0.024 (folds: +- 0.026)
#   left_dead_zone: 470.2 +- 12 (folds: +- 72)
#   right_dead_zone: 408.1 +- 18 (folds: +- 37)
#   time_constant: 0.08277 +- 0.014 (folds: +- 0.21)
#   actuation_delay: 0.0362 +- 0.011 (folds: +- 0.035)
# motor_spread: each trial (with noise on) draws its motors with the folds' spread
# (nodes/sim/robot.py MotorSpread): agv-sim run/compare --repeats then give each start
# a range that holds that uncertainty too.
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones, PI gains for a 0.1 s response (lambda
# tune: tuning), the stop rule's coast and the monitor's tracking reference from the lag.
controllers:
  default:
    monitor:
      tracking_response_s: 0.219
      tracking_time_s: 0.119
    stop:
      stop_time_s: 0.119
sim:
  robot:
    actuation_delay_s: 0.036204
    left_motor:
      dead_zone_pwm: 470.182165
      gain_rad_s_per_pwm: 0.571943
      time_constant_s: 0.082768
    motor_spread:
      dead_zone_sigma_pwm: 54.72
      gain_sigma: 0.5833
      time_constant_sigma: 0.6313
    right_motor:
      dead_zone_pwm: 408.123377
      gain_rad_s_per_pwm: 0.091352
      time_constant_s: 0.082768
wheels:
  left:
    anti_windup: true
    dead_zone_offset_pwm: 470.182
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 12.8368
      kp: 1.0625
  right:
    anti_windup: true
    dead_zone_offset_pwm: 408.123
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 80.3695
      kp: 6.652
