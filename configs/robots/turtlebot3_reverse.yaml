# The Turtlebot3 that may also drive backwards: the action table adds v = -0.235 and -0.1125 m/s to
# the paper's five forward speeds (147 actions; tentarl.primitives.ROBOT_PRESETS). Everything else
# is turtlebot3's. Used by protocol worlds_patrol_surround_reverse.
base: turtlebot3
name: turtlebot3_reverse
preset: turtlebot3_reverse
