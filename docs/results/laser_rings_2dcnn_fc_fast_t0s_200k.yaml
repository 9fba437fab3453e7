recipe_name: laser_rings_2dcnn_fc
observation:
  kind: laser_rings
  n_stack: 1
  n_skip: 1
  layout: channels
  sensors:
  - lidar
  - depth
  occupancy_mode: radius
  sigma_max: 1.0
  min_height: 0.05
  occupancy_method: auto
  scan_downsample: 4
  image_size: 64
  image_resolution: 0.1
  rings_angle_levels: 64
  rings_range_levels: 64
  rings_convention: paper
  drop_raw: true
model:
  kind: conv2d
  hidden:
  - 600
  - 400
  channels:
  - 32
  - 64
  - 64
  kernels:
  - 8
  - 4
  - 3
  strides:
  - 4
  - 2
  - 1
  activation: relu
  ortho_init: true
ppo:
  num_envs: 32
  frames_per_batch: 2048
  minibatch_size: 512
  epochs: 4
  lr: 0.0003
  anneal_lr: false
  gamma: 0.99
  lmbda: 0.95
  clip_epsilon: 0.2
  entropy_coeff: 0.001
  critic_coeff: 0.5
  max_grad_norm: 0.5
  normalize_advantage: true
  num_workers: 1
curriculum:
  stages:
  - t0s
  stage_frames: 1000000
  success_threshold: null
  window: 100
robot: turtlebot3
env: {}
total_frames: 200000
seed: 0
device: cpu
env_device: cpu
collector: auto
threads: 1
output_dir: /tmp/final/t0s_200k_laser_rings_2dcnn_fc
log_interval: 1
checkpoint_interval: 10
progress: false
resume: true
time_limit_minutes: 11
