# tentarl-eval's primary config: the schema (tentarl.evaluation.EvalConfig) and the planner
# group (its parameters when the policy is a planner: planner.<field>=value). Examples:
#   tentarl-eval policy=dwa maps=[m1,m2,m3,m4,m5] episodes=50 seed=0
#   tentarl-eval policy=teb planner.iterations=20 maps=[m4] episodes=10
#   tentarl-eval policy=runs/tentabot_fc-fast-seed0 maps=[m1] episodes=10
#   tentarl-eval policy=pretrained:tentabot_1dcnn_fc
defaults:
  - eval_schema
  - planner: tentabot_heuristic
  - suite: null
  - _self_
  - override hydra/job_logging: none

hydra:
  output_subdir: null
  run:
    dir: .
  sweep:
    dir: eval
    subdir: .
  job:
    chdir: false
  help:
    app_name: tentarl-eval
    template: |-
      tentarl-eval: evaluates a policy on maps; writes a table, CSV/JSON and figures.

      Usage: tentarl-eval [-m] [key=value ...] [--cfg job] [--help]

        policy=<run folder | checkpoint file | pretrained:NAME | tentabot_heuristic | dwa | teb | oracle>
        maps=[m1,m2,m3,m4,m5] episodes=50 seed=0 max_steps=null output_dir=PATH plots=true
        threads=1 env.<field>=value planner.<field>=value (planner policies: planner=<policy>
        is picked for you) suite=NAME (a group below; replaces maps)

      Groups:
      ${tentarl_groups:planner,suite}
        robot=NAME (planners and the oracle; a key: a robot YAML path or one of configs/robots)
      ${tentarl_groups:robots}

      Defaults (tentarl.evaluation.EvalConfig):
      $CONFIG
