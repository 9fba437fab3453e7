# @package _global_
# Protocol worlds_patrol_uniform: worlds_patrol without the curriculum. Every training world's
# difficulty is drawn uniformly from [0, 1] from the first frame to the last (the level starts at
# the top, the interval below it is the whole axis, and it is never lowered): domain
# randomisation over the same families, seeds and draws. It asks whether the automatic
# curriculum, whose level stopped at 0.5-0.7 in 2M frames, is what keeps the policies off the
# test worlds at difficulty 0.75 and 1. Beside the equal-budget comparison, not in it; set
# before any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_fc protocol=worlds_patrol_uniform seed=0
defaults:
  - worlds_patrol

protocol_name: worlds_patrol_uniform
curriculum:
  worlds:
    start_difficulty: 1.0
    spread: 1.0
    lower_at: null
