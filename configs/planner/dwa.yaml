# Dynamic Window Approach on the LiDAR points; mirrored by tentarl.planners.DWAConfig.
horizon: 2.0                # s, prediction time of each arc for the heading and progress terms
lookahead: 1.5              # m, the collision check follows each arc at least this far
num_steps: 12               # points per checked arc
robot_radius: 0.35          # m, a LiDAR point closer to the arc is a collision (env fails at 0.25 m)
max_clearance: 1.0          # m, the clearance term saturates here
window_time: 0.15           # s, the acceleration limits act over this time (one env action)
max_linear_acceleration: null   # m/s^2; null: the robot's drive limit
max_angular_acceleration: null  # rad/s^2; null: the robot's drive limit
braking_deceleration: null      # m/s^2 of the admissibility test; null: half the linear limit
v_samples: null             # null: the action-table rows; ints: a finer window grid snapped to the table
w_samples: null
w_heading: 1.0              # 1 - |bearing of the goal from the arc's end| / pi
w_clearance: 0.5            # clearance / max_clearance
w_velocity: 0.2             # v / v_max
w_progress: 1.0             # goal-distance reduction / (v_max horizon)
w_free: 1.0                 # min(free arc length, lookahead) / lookahead
beam_stride: 1              # every n-th LiDAR beam
