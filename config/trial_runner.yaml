# trial_runner private params (see the node's docstring): every one it reads, loaded by the launch
# files, so that none is left to what an earlier rosrun set on the master. Robot and sensor
# numbers live in agv.yaml. Regenerate with: .venv/bin/python scripts/write_config.py
config: ''
controller: default
cpus: ''
idle_priority: true
max_retries: 0
noise: true
seed: 0
sensor: pololu
trial_timeout_s: 120.0
trials: 10
wall: both
world: ''
