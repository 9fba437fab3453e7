# @package _global_
# Protocol worlds_patrol_surround_caution_detected_forecast: worlds_patrol_surround_caution_detected
# with, beside the detected walkers, where each will be 1.5 s and 3 s ahead
# (observation.walkers_forecast=[10,20], tentarl.transforms.ForecastWalkers: the detected slots
# run on by the walkers' social force model among the map's walls, the intentions read back from
# the tracked motion). Why: the same forecast of the walkers' exact state takes the foresight
# planner from 0.59 / 0.76 / 0.70 (constant velocity, the detected policies' level) to
# 0.81 / 0.92 / 0.83 on the dynamic families (docs/results.md, "A lower bound: foresight"); this
# asks whether a policy given the forecast of the walkers it detects gains as much. Set before any
# run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution_detected_forecast seed=0
defaults:
  - worlds_patrol_surround_caution_detected

protocol_name: worlds_patrol_surround_caution_detected_forecast
observation:
  walkers_forecast: [10, 20]
