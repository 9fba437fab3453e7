# @package _global_
# Protocol worlds_patrol_levels: worlds_patrol with one curriculum level per family. Each family
# moves on (or back) by the window of its own last 50 episodes, so families the policy masters
# go on to harder worlds while crowds stay where the policy still learns; under worlds_patrol
# the one level of all families stayed at 0.6, held back by the dynamic ones. Beside the
# equal-budget comparison, not in it.
#   tentarl-train recipe=tentabot_fc protocol=worlds_patrol_levels seed=0
defaults:
  - worlds_patrol

protocol_name: worlds_patrol_levels
curriculum:
  worlds:
    per_family: true
    window: 50
