# The legacy preset on the calibrated VC200 as the legacy script ran it, for sweeps that
# stand in for the real rides (README "Transfer"): agv-sim run --controller legacy --config
# config/robots/vc200-legacy-script.yaml. The profile (base) with what a ride replay sets
# (pipeline/rides.py replay_config): no fault monitor (the script had none), and the first
# step of the docking and wheel PIDs integrating over the script's pause before its first step
# (rides_500_2: 2.28 s, the median of 1.9-2.4 s; simple-pid times its first step from its
# creation).
base: vc200.yaml
controllers:
  legacy:
    monitor:
      enabled: false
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
