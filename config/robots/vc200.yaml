# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with
# --config (agv-sim, the nodes' ~config). Provenance:
#   commit: "d4b2e025dd0039de87ae18399a42314be874d7ce+dirty"
#   made: "2026-12-19T23:06:14Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9", "rides_new_500/ride_0_base_speed_2.8_without_rosbag", "rides_new_500/ride_1_base_speed_2.8_without_rosbag", "rides_new_500/ride_5_base_speed_2.5_without_rosbag", "rides_new_500/ride_6_base_speed_2.5_without_rosbag"]
#   controller: "legacy"
#   generations: 12
#   popsize: 8
#   repeats: 4
#   seed: 0
#   loss: 15.6334
# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the
# cross-validation folds' fits):
#   left_gain: 0.1434 +- 0.2 (folds: +- 0.3)
#   right_gain: 0.06187 +- 0.054 (folds: +- 0.017)
#   left_dead_zone: 429.7 +- 83 (folds: +- 43)
#   right_dead_zone: 390.6 +- 89 (folds: +- 28)
#   time_constant: 0.2517 +- 0.24 (folds: +- 0.17)
# motor_spread: each trial (with noise on) draws its motors with the folds' spread
# (nodes/sim/robot.py MotorSpread): agv-sim run/compare --repeats then give each start
# a range that holds that uncertainty too.
# tune: the default controller fitted to these motors by agv-sim tune (pipeline/tune.py):
# tune: wheel loop offsets at the dead zones, PI gains for a 0.1 s response (lambda
# tune: tuning), the stop rule's coast and the monitor's tracking reference from the lag.
controllers:
  default:
    monitor:
      tracking_response_s: 0.3517
      tracking_time_s: 0.2517
    stop:
      stop_time_s: 0.2517
sim:
  robot:
    left_motor:
      dead_zone_pwm: 429.735788
      gain_rad_s_per_pwm: 0.143369
      time_constant_s: 0.251733
    motor_spread:
      dead_zone_sigma_pwm: 35.77
      gain_sigma: 0.7769
      time_constant_sigma: 0.6651
    right_motor:
      dead_zone_pwm: 390.582848
      gain_rad_s_per_pwm: 0.061873
      time_constant_s: 0.251733
wheels:
  left:
    anti_windup: true
    dead_zone_offset_pwm: 429.736
    offset_trim: true
    pid:
      kd: 0.0
      ki: 69.7501
      kp: 17.5584
  right:
    anti_windup: true
    dead_zone_offset_pwm: 390.583
    offset_trim: true
    pid:
      kd: 0.0
      ki: 161.6214
      kp: 40.6854
