# wheel_controller_node private params (see the node's docstring): every one it reads, loaded by the launch
# files, so that none is left to what an earlier rosrun set on the master. Robot and sensor
# numbers live in agv.yaml. Regenerate with: .venv/bin/python scripts/write_config.py
config: ''
controller: default
cpus: ''
joint_names:
- vc200/left_wheel_joint
- vc200/right_wheel_joint
lockstep: false
lockstep_timeout_s: 0.1
queue_size: 0
rate_hz: 50.0
stale_timeout_s: 0.2
