# sim_node private params (see the node's docstring): every one it reads, loaded by the launch
# files, so that none is left to what an earlier rosrun set on the master. Robot and sensor
# numbers live in agv.yaml. Regenerate with: .venv/bin/python scripts/write_config.py
config: ''
controller_sensor: both
cpus: ''
initial_angle_rad: 0.1
initial_distance_mm: 600.0
initial_x_mm: 0.0
joint_names:
- vc200/left_wheel_joint
- vc200/right_wheel_joint
laser_frame: vc200/lidar_link
lockstep: true
lockstep_timeout_s: 0.1
noise: true
noise_seed: 0
queue_size: 0
range_frames:
- front_left
- front_right
- side_front
- side_rear
range_units: mm
real_time_factor: 1.0
reset_id: 0
wall: straight
world: ''
