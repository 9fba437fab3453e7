# @package _global_
# Protocol worlds_patrol_surround_space: worlds_patrol_surround plus the personal-space reward
# term of worlds_social (0.1 per step at contact, falling linearly to 0 at 1.2 m centre distance
# to the nearest walker; the same numbers, not tuned). worlds_social added the term together
# with reacting walkers and T2(D) and without the all-round input, and its pedestrian figures
# did not improve; worlds_patrol_surround added the input without the term and its failures from
# behind did not fall. This one asks whether the two together teach the policy to keep its
# distance before a walker closes in (from behind included). It changes the reward, so it is
# beside the equal-budget comparison, not in it; set before any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_fc protocol=worlds_patrol_surround_space seed=0
defaults:
  - worlds_patrol_surround

protocol_name: worlds_patrol_surround_space
env:
  personal_space_weight: 0.1
  personal_space_distance: 1.2
