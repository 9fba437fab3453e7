# @package _global_
# tentarl-train's primary config. Pick a recipe and override anything, e.g.
#   tentarl-train recipe=tentabot_1dcnn_fc ppo=fast ppo.num_envs=64 total_frames=200000 seed=1
defaults:
  - /recipe: tentabot_fc
  - _self_

robot: turtlebot3
env: {}                 # extra keyword options for tentarl.make_env
total_frames: null      # null: the curriculum's total (stages x stage_frames)
seed: 0
device: cpu             # where the networks and the update run (cpu / cuda)
env_device: cpu         # where the environments run
collector: auto         # single | multi | auto (multi when ppo.num_workers > 1)
threads: 1              # torch threads per process (1 is fastest on 2 shared cores; null: torch default)
output_dir: null        # null: runs/<recipe>-<ppo set>-seed<seed>; an existing folder resumes
log_interval: 1         # iterations between CSV / TensorBoard rows
checkpoint_interval: 10 # iterations between checkpoints (and one at the end)
progress: true          # progress bar on stderr
resume: true            # resume from <output_dir>/checkpoint.pt when it exists
time_limit_minutes: null  # stop (and checkpoint) after this much training time in this process
