# docking_node private params (see the node's docstring): every one it reads, loaded by the launch
# files, so that none is left to what an earlier rosrun set on the master. Robot and sensor
# numbers live in agv.yaml. Regenerate with: .venv/bin/python scripts/write_config.py
autostart: false
base_speed_rad_s: 2.6
config: ''
control_rate_hz: 50.0
controller: default
cpus: ''
distance_setpoint_mm: 400.0
fault_timeout_s: 1.0
front_setpoint_mm: 250.0
joint_names:
- vc200/left_wheel_joint
- vc200/right_wheel_joint
lockstep: false
lockstep_timeout_s: 0.1
max_docking_distance_mm: 20000.0
max_retries: 0
model_path: ''
queue_size: 0
range_units: mm
sensor: pololu
stale_timeout_s: 0.3
trigger: joint_states
wall: straight
