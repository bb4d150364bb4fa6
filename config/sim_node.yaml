# sim_node private params (see the node's docstring); robot and sensor numbers live in agv.yaml
wall: straight
real_time_factor: 1.0
range_units: mm
noise: true
initial_distance_mm: 600.0
initial_angle_rad: 0.1
noise_seed: 0
controller_sensor: both
lockstep: true
lockstep_timeout_s: 0.1
queue_size: 0
cpus: any
reset_id: 0
# the legacy robot's recorded names (shared/data/legacy-robot/README.md)
joint_names: [vc200/left_wheel_joint, vc200/right_wheel_joint]
laser_frame: vc200/lidar_link
