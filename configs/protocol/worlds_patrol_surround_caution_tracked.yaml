# @package _global_
# Protocol worlds_patrol_surround_caution_tracked: worlds_patrol_surround_caution_walkers with the
# six walkers as the robot's own LiDAR shows them (observation.walkers_source=lidar,
# tentarl.transforms.TrackedWalkers): a walker is seen only where at least two LiDAR returns fall on
# it (3.5 m range, not through walls or other walkers), its position is the mean of its returns
# moved back by the body radius, its velocity the smoothed difference of successive positions, and
# a lost walker is extrapolated for three steps. Which returns are walkers and whose they are is
# given (a perfect classifier and data association). The ground-truth walkers (seed 0) took the
# dynamic families from 0.46 to 0.78; this asks how much of that survives the sensor. Set before
# any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution_tracked seed=0
defaults:
  - worlds_patrol_surround_caution_walkers

protocol_name: worlds_patrol_surround_caution_tracked
observation:
  walkers_source: lidar
