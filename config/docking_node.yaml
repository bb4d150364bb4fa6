# docking_node private params (see the node's docstring)
controller: default
wall: straight
sensor: pololu
distance_setpoint_mm: 400.0
front_setpoint_mm: 250.0
base_speed_rad_s: 2.6
range_units: mm
autostart: false
control_rate_hz: 50.0
stale_timeout_s: 0.3
fault_timeout_s: 1.0
trigger: joint_states
model_path: ""
max_docking_distance_mm: 20000.0
lockstep: false
lockstep_timeout_s: 0.1
queue_size: 0
cpus: any
# /joint_states names of the wheels, [left, right] (the legacy robot's)
joint_names: [vc200/left_wheel_joint, vc200/right_wheel_joint]
