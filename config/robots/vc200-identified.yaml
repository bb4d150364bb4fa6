# Robot profile identified by agv-sim identify (pipeline/calibrate.py): the motors
# that, driven open loop by the PWM the legacy script sent (rebuilt from each log,
# pipeline/script_commands.py), follow the logged wheel speeds best (least squares);
# the motors alone, not the closed loop (no motor_spread). Use it with --config.
# Provenance:
#   commit: "106d68628f14f7588d8e47cbd809bb10f05f5147"
#   made: "2026-12-22T15:39:15Z"
#   rides: ["rides_500_2/ride_0", "rides_500_2/ride_1", "rides_500_2/ride_10", "rides_500_2/ride_11", "rides_500_2/ride_12", "rides_500_2/ride_14", "rides_500_2/ride_2", "rides_500_2/ride_4", "rides_500_2/ride_5", "rides_500_2/ride_6", "rides_500_2/ride_8", "rides_500_2/ride_9"]
#   evaluations: 300
#   wheel_trajectory_rms_rad_s: 0.96
#   start_rms_rad_s: 5.2423
# Each value's standard error (least squares, local, the residuals' correlation from
# row to row allowed for; pipeline/calibrate.py standard_errors):
#   left_gain: 0.163 +- 0.032
#   right_gain: 0.1525 +- 0.025
#   left_dead_zone: 463.5 +- 5.1
#   right_dead_zone: 434 +- 4.6
#   time_constant: 0.8744 +- 0.15
#   actuation_delay: 0.01762 +- 0.00071
#   pwm_slew: 1.547e+04 +- 4.3e+03
#   coast_time_constant: 1.942 +- 0.92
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
      ki: 1.6579
      kp: 3.8627
    monitor:
      runaway_time_s: 0.892
      tracking_response_s: 0.992
      tracking_start_s: 0.0
      tracking_time_s: 0.892
    steering:
      body_half_width_mm: 150.0
      body_rear_mm: 300.0
      tail_margin_mm: 60.0
    stop:
      angle_tolerance_rad: 0.006
      settle_straight: true
      stop_time_s: 0.1176
      wheel_coast_s:
      - 0.1176
      - 0.1176
sim:
  robot:
    actuation_delay_s: 0.017616
    left_motor:
      coast_time_constant_s: 1.941633
      dead_zone_pwm: 463.456817
      gain_rad_s_per_pwm: 0.162997
      time_constant_s: 0.874417
    pwm_slew_per_s: 15470.184217
    right_motor:
      coast_time_constant_s: 1.941633
      dead_zone_pwm: 434.013557
      gain_rad_s_per_pwm: 0.152495
      time_constant_s: 0.874417
wheels:
  left:
    anti_windup: true
    brake_pwm_per_rad_s: 47.511
    dead_zone_offset_pwm: 463.457
    dead_zone_search: false
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 52.162
      kp: 45.6113
    rein_pwm_s: 0.0
    search_delay_s: 0.0176
    stall_fraction: 0.0
    stall_ramp_pwm_s: 0.0
  right:
    anti_windup: true
    brake_pwm_per_rad_s: 50.783
    dead_zone_offset_pwm: 434.014
    dead_zone_search: false
    hold_integral: true
    offset_trim: true
    pid:
      kd: 0.0
      ki: 55.7543
      kp: 48.7525
    rein_pwm_s: 0.0
    search_delay_s: 0.0176
    stall_fraction: 0.0
    stall_ramp_pwm_s: 0.0
