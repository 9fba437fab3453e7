# @package _global_
# Protocol worlds_patrol_surround: worlds_patrol with one input more, the nearest LiDAR return in
# each of 16 slices of the full circle (observation.surround_sectors=16, stacked like the
# occupancy frames: 5 x 16 values). The motion primitives of the forward-driving turtlebot reach
# at most 0.83 m behind its centre, so a walker overtaking from behind is in no occupancy value
# until it is beside the robot; in evaluation 38% of the pedestrian failures in corridors, offices
# and crowds of the shipped worlds_patrol policy had the walker behind the robot's side line when
# the last action began (`from behind` in families.md). It asks whether seeing all round is what
# is missing. It changes the policy's inputs, so it is beside the equal-budget comparison, not in
# it; set before any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_fc protocol=worlds_patrol_surround seed=0
defaults:
  - worlds_patrol

protocol_name: worlds_patrol_surround
observation:
  surround_sectors: 16
