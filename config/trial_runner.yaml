# trial_runner private params (see the node's docstring); out_dir has no default
trials: 10
seed: 0
wall: both
controller: default
trial_timeout_s: 120.0
noise: true
idle_priority: true
cpus: any
