# LiDAR baseline: every 4th of the 360 beams (90) / range_max, 5 frames every 5th step, flat.
kind: laser
n_stack: 5
n_skip: 5
layout: flat
scan_downsample: 4
