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
