# @package _global_
# Protocol worlds_social: the worlds protocol plus three changes aimed at issue 8's pedestrian
# targets (not the paper's protocol, so not part of the equal-budget comparison):
# - walkers react to the robot in half of the episodes (drawn per world at every reset);
# - a personal-space term, 0.1 per step at contact and falling linearly to 0 at 1.2 m centre
#   distance (the outer edge of Hall's personal distance; chosen before any run, not tuned);
# - the paper's training map T2(D) drawn beside the seven families (weights uniform over the
#   eight), for walkers that share a line in a narrow passage as in M5.
#   tentarl-train recipe=tentabot_fc protocol=worlds_social seed=0
defaults:
  - worlds

protocol_name: worlds_social
env:
  pedestrians_react_to_robot: true
  pedestrians_react_probability: 0.5
  personal_space_weight: 0.1
  personal_space_distance: 1.2
curriculum:
  worlds:
    maps: [t2d]
