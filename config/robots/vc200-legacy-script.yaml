# The legacy preset on the calibrated VC200 as the legacy script ran it, for sweeps that
# stand in for the real rides (README "Transfer"): agv-sim run --controller legacy --config
# config/robots/vc200-legacy-script.yaml. The profile (base) with what a ride replay sets
# (pipeline/rides.py replay_config) for the rides_500_2 campaign: no fault monitor (the script
# had none); the first step of the docking and wheel PIDs integrating over the script's pause
# before its first step (2.28 s, the median of 1.9-2.4 s; simple-pid times its first step from
# its creation); the script's loop rate (65 Hz: its rides' median is 63.5, and the 5 Hz
# recorder must divide it) and its median over loop
# iterations, which amounted to the latest reading; its ToF readings dropping as often as
# its logs show: never (0 of ~5,000 samples; the default model drops 1 %); and its loop's
# steps, each drawn from the campaign's logged step lengths (the quantile-wise median of
# its rides' 0, 5, ..., 100 % quantiles: pipeline/rides.py loop_steps_s) instead of one
# length.
base: vc200.yaml
sim:
  control_rate_hz: 65.0
  loop_step_quantiles_s: [0.0013, 0.0027, 0.0032, 0.0036, 0.0077, 0.0082, 0.0084, 0.0087,
    0.009, 0.0115, 0.0135, 0.014, 0.0146, 0.0186, 0.0193, 0.0209, 0.0245, 0.0268, 0.0309,
    0.0385, 0.0711]
  pololu:
    dropout_probability: 0.0
controllers:
  legacy:
    monitor:
      enabled: false
    estimator:
      median_window: 1
    distance_pid:
      first_dt_s: 2.28
    align_pid:
      first_dt_s: 2.28
legacy_wheels:
  left:
    pid:
      first_dt_s: 2.28
  right:
    pid:
      first_dt_s: 2.28
