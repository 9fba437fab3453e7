# The paper's curriculum: T0(S) -> T1(S) -> T0(D) -> T1(D) -> T2(D), 200k steps each (1M).
# Budget only: a stage ends when its frames are spent.
stages: [t0s, t1s, t0d, t1d, t2d]
stage_frames: 200000
success_threshold: null
window: 100
