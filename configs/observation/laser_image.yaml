# Laser image after Guldenring et al.: 64 x 64 robot-centred cells of 0.1 m (free 1, else 0).
# The authors used no stacking for this variant.
kind: laser_image
n_stack: 1
n_skip: 1
layout: channels
image_size: 64
image_resolution: 0.1
