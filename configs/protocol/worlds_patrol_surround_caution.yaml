# @package _global_
# Protocol worlds_patrol_surround_caution: worlds_patrol_surround with a failure that costs three
# times the paper's (env.failure_reward=-15; the timeout keeps -5). In the paper's reward a
# collision and a timeout cost the same (-5), and waiting is almost free (the step penalty is -5
# spread over the 2000 steps of an episode): pushing past a walker is then never worse than
# waiting for it, and the world-trained policies time out in 0 of the 700 `procedural` episodes
# while 30-70% of their corridor, office and crowd episodes end at a walker (families.md of
# tentabot_1dcnn_fc with worlds_patrol_surround, seed 0). It asks whether a failure that costs
# more than a timeout teaches the policy to hold back. It changes the reward, so it is beside the
# equal-budget comparison, not in it; the factor was set before any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution seed=0
defaults:
  - worlds_patrol_surround

protocol_name: worlds_patrol_surround_caution
env:
  failure_reward: -15.0
