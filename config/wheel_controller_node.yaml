# wheel_controller_node private params (see the node's docstring); the wheel loops' gains
# live in agv.yaml (wheels, legacy_wheels)
controller: default
rate_hz: 50.0
stale_timeout_s: 0.2
lockstep: false
lockstep_timeout_s: 0.1
queue_size: 0
cpus: any
# /joint_states names of the wheels, [left, right] (the legacy robot's)
joint_names: [vc200/left_wheel_joint, vc200/right_wheel_joint]
