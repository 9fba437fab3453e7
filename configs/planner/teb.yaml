# Timed Elastic Band on the LiDAR points, optimised with torch autograd (Adam);
# mirrored by tentarl.planners.TEBConfig.
num_poses: 12               # poses of the band, start and local goal included
local_goal_distance: 3.0    # m, the band ends here on the line to the goal when the goal is farther
min_obstacle_distance: 0.4  # m, poses and segment midpoints closer to a LiDAR point are penalised
iterations: 30              # Adam steps per control step
learning_rate: 0.05
homotopy_offsets: [0.0, -0.35, 0.35, -0.7, 0.7]   # sideways bends of the initial bands (x band length)
warm_start: true            # also start from the previous step's best band
selection_hysteresis: 0.8   # the warm-started band's cost x this when choosing (keeps its side)
max_linear_velocity: null   # m/s; null: the action table's largest v
max_angular_velocity: null  # rad/s; null: the action table's largest |w|
max_linear_acceleration: null   # m/s^2; null: the robot's drive limit
max_angular_acceleration: null  # rad/s^2; null: the robot's drive limit
min_time_step: 0.02         # s, smallest time interval
collision_distance: 0.3     # m, feasibility check: a band pose this close to a LiDAR point ...
feasibility_distance: 1.0   # m, ... within this far along the band -> stop and turn to open space
w_time: 1.0                 # travel time
w_obstacle: 200.0           # clearance violations
w_velocity: 20.0            # velocity-limit violations
w_acceleration: 1.0         # acceleration-limit violations
w_kinematics: 500.0         # non-holonomic (differential-drive) constraint
w_forward: 50.0             # driving backwards
beam_stride: 2              # every n-th LiDAR beam
