# @package _global_
# Protocol worlds_patrol_surround_caution_critic: worlds_patrol_surround_caution with a critic
# that also reads the six nearest walkers within 6 m exactly (position and velocity relative to
# the robot, in the robot frame: observation.critic_walkers=6), an asymmetric actor-critic. The
# policy's inputs are unchanged, so the trained actor runs on the same observation as before.
# In the caution runs 43-58% of the corridor, office and crowd episodes still end at a walker,
# most of them walkers closing the last gap; the value net, seeing only occupancy frames, has to
# infer from them when a walker will arrive, and its advantages are what the policy learns
# avoidance from. It asks whether a critic that knows the walkers teaches the policy to keep
# away from them earlier. Set before any run, not tuned on a test suite.
#   tentarl-train recipe=tentabot_1dcnn_fc protocol=worlds_patrol_surround_caution_critic seed=0
defaults:
  - worlds_patrol_surround_caution

protocol_name: worlds_patrol_surround_caution_critic
observation:
  critic_walkers: 6
