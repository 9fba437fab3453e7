# Tentabot heuristic planner (METHOD section 8); mirrored by tentarl.planners.HeuristicConfig.
# Weights are the authors' Turtlebot3 values (occupancy 3, closeness 5, smoothness 1).
w_occupancy: 3.0
w_closeness: 5.0
w_smoothness: 1.0
sensors: [lidar, depth]     # point sources of the occupancy values
occupancy_mode: radius      # radius (the paper) | box (the authors' code)
sigma_max: 1.0              # binary voxel occupancy, as the authors
min_height: 0.05            # points at or below this height (m, in R) are floor
method: auto                # occupancy-value implementation: auto | dense | sparse
tau_priority: null          # m, Priority radius (radius mode); null: the robot preset's (0.25, the paper)
tau_support: null           # m, Support radius; null: the preset's (0.5)
