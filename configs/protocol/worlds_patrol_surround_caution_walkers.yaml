# @package _global_
# Protocol worlds_patrol_surround_caution_walkers: worlds_patrol_surround_caution with the six
# nearest walkers within 6 m as a policy input (observation.walkers=6: position and velocity
# relative to the robot, in the robot frame, as a perfect people tracker would give them). Not
# the paper's observation: a robot running such a policy needs a tracker. A critic that reads the
# same walkers (worlds_patrol_surround_caution_critic, seed 0) fitted the values better and gave
# no better policy; this asks whether the policy itself, knowing where the walkers go, keeps away
# from them: an upper bound on what perceiving the walkers' motion buys. Set before any run, not
# tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution_walkers seed=0
defaults:
  - worlds_patrol_surround_caution

protocol_name: worlds_patrol_surround_caution_walkers
observation:
  walkers: 6
