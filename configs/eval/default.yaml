# @package _global_
# tentarl-eval's primary config; mirrored by tentarl.evaluation.config.EvalConfig. Examples:
#   tentarl-eval policy=dwa maps=[m1,m2,m3,m4,m5] episodes=50 seed=0
#   tentarl-eval policy=teb planner.iterations=20 maps=[m4] episodes=10
#   tentarl-eval policy=runs/tentabot_fc-seed0 maps=[m1] episodes=10
#   tentarl-eval policy=pretrained:tentabot_1dcnn_fc
# For a planner policy, the planner group follows it (planner=<policy>): override its
# parameters with planner.<name>=value (configs/planner/<policy>.yaml lists them).
defaults:
  - /planner: tentabot_heuristic
  - _self_

policy: tentabot_heuristic   # checkpoint path | pretrained:NAME | tentabot_heuristic | dwa | teb
maps: [m1, m2, m3, m4, m5]   # map names (configs/map) or YAML paths
episodes: 50                 # episodes per map, run as the parallel worlds of one env
seed: 0                      # map k's env is seeded with seed + k (same draws for every policy)
max_steps: null              # episode step limit; null: the env config's (2000, as the authors)
output_dir: null             # null: eval/<policy>-seed<seed>
plots: true                  # bar chart and one episode plot per map
threads: 1                   # torch threads (the machine may be shared)
env: {}                      # extra tentarl.make_env options (e.g. {use_depth_camera: false})
label: null                  # name in tables/charts; null: planner name, recipe or pretrained:NAME
