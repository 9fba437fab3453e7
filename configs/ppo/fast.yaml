# Tuned for many parallel worlds on a small CPU: 32 worlds x 64 steps per rollout, large
# minibatches, few epochs (the update is most of the cost).
num_envs: 32
frames_per_batch: 2048
minibatch_size: 512
epochs: 4
lr: 3.0e-4
anneal_lr: false
gamma: 0.99
lmbda: 0.95
clip_epsilon: 0.2
entropy_coeff: 0.001
critic_coeff: 0.5
max_grad_norm: 0.5
normalize_advantage: true
num_workers: 2           # collector processes, each stepping num_envs / num_workers worlds
