# tentarl-train's primary config: the schema (tentarl.training.TrainConfig, whose fields are
# the defaults) and a recipe; nothing else. Examples:
#   tentarl-train recipe=tentabot_1dcnn_fc ppo=fast ppo.num_envs=64 total_frames=200000 seed=1
#   tentarl-train -m seed=0,1,2 recipe=laser_fc ppo=fast
#   tentarl-train recipe=laser_fc --cfg job
#   tentarl-train recipe=laser_fc protocol=worlds seed=0   (docs/recipes.md, "Protocols")
defaults:
  - train_schema
  - recipe: tentabot_fc
  - protocol: null
  - _self_
  - override hydra/job_logging: none

hydra:
  output_subdir: null   # no .hydra/ folder: the run folder holds config.yaml
  run:
    dir: .              # nothing is created in the working directory
  sweep:
    dir: runs           # -m writes runs/multirun.yaml; each job its own run folder
    subdir: .
  job:
    chdir: false
  help:
    app_name: tentarl-train
    template: |-
      tentarl-train: trains one recipe with PPO (TorchRL collector, GAE, ClipPPOLoss).

      Usage: tentarl-train [-m] [key=value ...] [--cfg job] [--help]

      Groups (pick one option each; a recipe picks observation, model, ppo and curriculum;
        a protocol, e.g. protocol=worlds, then overrides ppo, curriculum and the budget):
      ${tentarl_groups:curriculum,model,observation,ppo,protocol,recipe}

      Common overrides: total_frames=N seed=N device=cpu|cuda ppo.num_envs=N
        ppo.num_workers=N output_dir=PATH (default runs/<recipe>-<protocol or ppo set>-seed<seed>; an
        existing run folder resumes, if its settings are these but for total_frames, devices, threads
        and logging) resume=false (start over; the old run moves to previous/<UTC time>/)
        progress=false threads=N env.<field>=value robot=NAME (a key, not a group: a robot YAML path
        or one of configs/robots, listed here)
      ${tentarl_groups:robots}
      Sweeps: tentarl-train -m seed=0,1,2 ...   Resolved config: --cfg job

      Defaults of this command line (tentarl.training.TrainConfig):
      $CONFIG
