# Tentabot occupancy values H of the K primitives, 5 frames every 5th step, as an image [1, n_stack, K] (Conv2d input).
kind: tentabot
n_stack: 5
n_skip: 5
layout: image
sensors: [lidar, depth]
occupancy_mode: radius
sigma_max: 1.0
min_height: 0.05
