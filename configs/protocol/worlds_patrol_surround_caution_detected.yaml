# @package _global_
# Protocol worlds_patrol_surround_caution_detected: worlds_patrol_surround_caution_walkers with the
# six walkers as a people tracker on the robot's raw LiDAR scan and the static map finds them
# (observation.walkers_source=lidar_map, tentarl.transforms.DetectedWalkers): returns farther than
# 0.15 m from the map's walls and ground obstacles, clustered in beam order, greedy
# nearest-neighbour association, the same tracks as the _tracked protocol. Unlike _tracked it is
# given nothing about the walkers (no classifier, no association): only the scan, the robot's pose
# on its map and the map. Set before any run, not tuned on a test suite (the tracker's settings are
# observation.tracker's defaults).
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution_detected seed=0
defaults:
  - worlds_patrol_surround_caution_walkers

protocol_name: worlds_patrol_surround_caution_detected
observation:
  walkers_source: lidar_map
