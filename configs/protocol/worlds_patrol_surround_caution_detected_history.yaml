# @package _global_
# Protocol worlds_patrol_surround_caution_detected_history: worlds_patrol_surround_caution_detected
# with the detected walkers of three steps 0.3 s apart (observation.walkers_stack=3,
# observation.walkers_skip=2: now, 0.3 s and 0.6 s ago), so the policy sees how each walker's
# motion changes, not only its present velocity. Why: the walkers' own model forecasts them 3 s
# ahead 8-19% better from their acceleration than without it (tentarl.sim.pedestrians
# PedestrianSimulator.forecast; docs/results.md); this asks whether a policy uses that. Set before
# any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution_detected_history seed=0
defaults:
  - worlds_patrol_surround_caution_detected

protocol_name: worlds_patrol_surround_caution_detected_history
observation:
  walkers_stack: 3
  walkers_skip: 2
