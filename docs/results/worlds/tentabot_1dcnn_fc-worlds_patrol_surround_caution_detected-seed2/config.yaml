recipe_name: tentabot_1dcnn_fc
protocol_name: worlds_patrol_surround_caution_detected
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
  subgoal: 2.5
  surround_sectors: 16
  critic_walkers: 0
  walkers: 6
  walkers_source: lidar_map
  tracker:
    min_points: 2
    hold_steps: 3
    smoothing: 0.5
    gate: 0.6
    max_speed: 2.5
    static_margin: 0.15
    cluster_gap: 0.3
    max_width: 0.8
    capacity: 16
    splits: 0
    pose_error: 0.0
    pose_error_yaw: 0.0
    pose_jitter: 0.0
    pose_jitter_yaw: 0.0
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
  name: fast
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
  worlds:
    families:
    - clutter
    - corridor
    - rooms
    - office
    - dead_end
    - crowd
    - museum
    - patrol
    maps: []
    weights: null
    start_difficulty: 0.0
    max_difficulty: 1.0
    step: 0.1
    raise_at: 0.8
    lower_at: 0.4
    spread: 0.3
    window: 200
    per_family: false
    refresh_every: 20
    total_frames: 5000000
robot: turtlebot3
env:
  action_duration: 0.15
  timestep: 0.01
  max_steps: 2000
  goal_tolerance: 0.25
  failure_distance: 0.25
  contact_failure: true
  goal_reward: 8.0
  failure_reward: -15.0
  timeout_reward: -5.0
  progress_weight: 0.5
  step_penalty: -5.0
  personal_space_weight: 0.0
  personal_space_distance: 0.9
  use_depth_camera: true
  num_threads: 2
  world_margin: 1.0
  pedestrians_avoid_walls: null
  pedestrians_react_to_robot: false
  pedestrians_react_probability: 1.0
total_frames: 2000000
seed: 2
device: cpu
env_device: cpu
backend: mujoco
sync_free: null
collector: auto
ray_address: null
threads: 1
update_threads: 2
start_method: forkserver
output_dir: /work/runs/s35/cnn-detected2
log_interval: 1
logger: csv
checkpoint_interval: 10
progress: false
resume: true
time_limit_minutes: null
snapshot_every_frames: 1000000
