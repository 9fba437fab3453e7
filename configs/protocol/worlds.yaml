# @package _global_
# Protocol worlds: issue 8's equal-budget training on the world distribution (docs/results.md,
# "Generalization"): the fast PPO set, the world curriculum of tentarl.sim.worlds, the geodesic
# subgoal 2.5 m ahead and 2M frames for every recipe. The paper's non-reacting walkers.
#   tentarl-train recipe=tentabot_fc protocol=worlds seed=0
defaults:
  - override /ppo: fast
  - override /curriculum: worlds

protocol_name: worlds
observation:
  subgoal: 2.5
total_frames: 2000000
