# The authors' PPO (Stable-Baselines3 defaults they kept; REFERENCE-SETUP): one world,
# rollouts of 1,000 steps, minibatch 50, 10 epochs.
num_envs: 1
frames_per_batch: 1000
minibatch_size: 50
epochs: 10
lr: 2.0e-4
anneal_lr: false
gamma: 0.99
lmbda: 0.95
clip_epsilon: 0.2
entropy_coeff: 0.001
critic_coeff: 0.5
max_grad_norm: 0.5
normalize_advantage: true
num_workers: 1           # collector processes, each stepping num_envs / num_workers worlds
