# Tentabot occupancy values H of the K primitives, 5 frames every 5th step, as channels [n_stack, K] (Conv1d input).
kind: tentabot
n_stack: 5
n_skip: 5
layout: channels
sensors: [lidar, depth]
occupancy_mode: radius
sigma_max: 1.0
min_height: 0.05
