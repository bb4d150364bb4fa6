# The calibrated VC200 (vc200.yaml) with its fitted motors in every trial: no per-trial draws
# around them (motor_spread off). `agv-sim run --config config/robots/vc200-nominal.yaml`
# checks our default controller on the robot as fitted; vc200.yaml across its uncertainty.
base: vc200.yaml
sim:
  robot:
    motor_spread:
      gain_sigma: 0.0
      dead_zone_sigma_pwm: 0.0
      time_constant_sigma: 0.0
      modes: []
