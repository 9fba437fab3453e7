# NavigationEnv defaults: the authors' numbers (REFERENCE-SETUP "Control and episodes",
# METHOD section 6). Mirrored by tentarl.envs.config.EnvConfig (unknown keys are refused).
action_duration: 0.15        # s of simulated time one action is held
timestep: 0.01               # MuJoCo step (15 physics steps per env step)
max_steps: 2000              # n_max: truncation
goal_tolerance: 0.25         # tau_target (m)
failure_distance: 0.25       # tau_fail: any (noise-free) LiDAR range below it ends the episode
contact_failure: true        # a real contact ends it too
goal_reward: 8.0             # mu_goal
failure_reward: -5.0         # mu_fail
timeout_reward: -5.0         # the authors gave mu_fail at n_max as well
progress_weight: 0.5         # alpha_target
step_penalty: -5.0           # alpha_step_pen (divided by max_steps each step)
use_depth_camera: true
num_threads: 2               # ray-cast threads (MuJoCo releases the GIL)
world_margin: 1.0            # m between batched worlds, beyond the longest ray
pedestrians_avoid_walls: null   # null: per map; false reproduces the authors' pedestrians
pedestrians_react_to_robot: false
