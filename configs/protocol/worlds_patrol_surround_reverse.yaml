# @package _global_
# Protocol worlds_patrol_surround_reverse: worlds_patrol_surround driven by the Turtlebot3 that may
# also reverse (configs/robots/turtlebot3_reverse.yaml: the paper's five forward speeds and
# v = -0.235 and -0.1125 m/s, 147 actions and primitives instead of 105). Most pedestrian failures
# left are walkers walking into the robot (`walked into` in families.md), and the forward-only
# robot can only turn away from one; the oracle, which may step back, wins every episode of
# `procedural`. It asks whether backing away is what is missing. It changes the robot and so the
# action space and the policy's inputs: beside the equal-budget comparison, not in it; set before
# any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_reverse seed=0
defaults:
  - worlds_patrol_surround

protocol_name: worlds_patrol_surround_reverse
robot: turtlebot3_reverse
