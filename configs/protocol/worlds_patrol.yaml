# @package _global_
# Protocol worlds_patrol: the worlds protocol with the eighth family, patrol (bunches of walkers
# pacing lines across the route, as M5's six agents do), among the families the curriculum
# draws (uniform over the eight). Then patrol is no longer a held-out family: M5 is the test of
# whether training on M5-like routes carries over. Not part of the equal-budget comparison.
#   tentarl-train recipe=tentabot_fc protocol=worlds_patrol seed=0
defaults:
  - worlds

protocol_name: worlds_patrol
curriculum:
  worlds:
    families: [clutter, corridor, rooms, office, dead_end, crowd, museum, patrol]
