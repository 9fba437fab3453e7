recipe_name: tentabot_1dcnn_fc
observation:
  kind: tentabot
  n_stack: 5
  n_skip: 5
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
  kind: conv1d
  hidden:
  - 400
  - 300
  channels:
  - 32
  - 32
  - 32
  kernels:
  - 2
  - 2
  - 2
  strides:
  - 2
  - 2
  - 2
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
  num_workers: 2
curriculum:
  stages:
  - t0s
  - t1s
  - t0d
  - t1d
  - t2d
  stage_frames: 200000
  success_threshold: null
  window: 100
robot: turtlebot3
env: {}
total_frames: null
seed: 0
device: cpu
env_device: cpu
collector: auto
threads: 1
output_dir: /tmp/final/curriculum_1dcnn
log_interval: 1
checkpoint_interval: 10
progress: false
resume: true
time_limit_minutes: 27
