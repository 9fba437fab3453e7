# LiDAR baseline: every 4th of the 360 beams (90) / range_max, 5 frames every 5th step, as channels [n_stack, 90] (Conv1d).
kind: laser
n_stack: 5
n_skip: 5
layout: channels
scan_downsample: 4
