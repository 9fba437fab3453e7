# The same five stages, moving on early once the success rate over the last 100 episodes of
# the stage reaches 0.9 (or when the stage's 200k frames are spent).
stages: [t0s, t1s, t0d, t1d, t2d]
stage_frames: 200000
success_threshold: 0.9
window: 100
