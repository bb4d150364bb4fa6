# Robot profile fitted by agv-sim calibrate (pipeline/calibrate.py); use it with
# --config (agv-sim, the nodes' ~config). Provenance:
#   commit: "e3c9c27924e5b4645a87509341ba82af2e38f6ad+dirty"
#   made: "2026-12-19T22:17:55Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9", "rides_new_500/ride_0_base_speed_2.8_without_rosbag", "rides_new_500/ride_1_base_speed_2.8_without_rosbag", "rides_new_500/ride_5_base_speed_2.5_without_rosbag", "rides_new_500/ride_6_base_speed_2.5_without_rosbag"]
#   controller: "legacy"
#   generations: 12
#   popsize: 8
#   repeats: 4
#   seed: 0
#   loss: 15.6567
# Uncertainty of each value (CMA-ES's standard deviation at the end; spread of the
# cross-validation folds' fits):
#   left_gain: 0.715 +- 0.3 (folds: +- 0.13)
#   right_gain: 0.2082 +- 0.071 (folds: +- 0.059)
#   left_dead_zone: 348.8 +- 40 (folds: +- 50)
#   right_dead_zone: 436.5 +- 18 (folds: +- 17)
#   time_constant: 0.226 +- 0.068 (folds: +- 0.14)
# motor_spread: each trial (with noise on) draws its motors with the folds' spread
# (nodes/sim/robot.py MotorSpread): agv-sim run/compare --repeats then give each start
# a range that holds that uncertainty too.
sim:
  robot:
    left_motor:
      dead_zone_pwm: 348.816663
      gain_rad_s_per_pwm: 0.714965
      time_constant_s: 0.225993
    motor_spread:
      dead_zone_sigma_pwm: 33.35
      gain_sigma: 0.6296
      time_constant_sigma: 0.3412
    right_motor:
      dead_zone_pwm: 436.509294
      gain_rad_s_per_pwm: 0.208204
      time_constant_s: 0.225993
