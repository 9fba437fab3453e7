"""NavigationEnv: specs for every map and robot, step/reset invariants, partial resets,
determinism, reward and episode end (METHOD section 6), drive limits, configs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from test_env_fixtures import corridor, random_room
from tentarl.envs import EnvConfig, NavigationEnv, load_env_config, make_env
from tentarl.sim.maps import list_maps
from tentarl.sim.robots import load_robot_config

def _fast_straight(env) -> int:
    a = env.primitives.actions
    return int(torch.argmin((a[:, 0] - a[:, 0].max()).abs() + a[:, 1].abs()).item())


def _act(env, td, index):
    td = td.clone()
    td["action"] = torch.full((env.num_envs,), index, dtype=torch.int64)
    return td


@pytest.mark.parametrize("name", list_maps())
def test_check_env_specs_every_map_turtlebot3(name):
    env = make_env(map=name, num_envs=2, seed=0, use_depth_camera=False, num_threads=1)
    check_env_specs(env, seed=0)
    assert env.maps[0].name == name


_STRETCH_FAST = ("t0s", "t2d", "m4", "testing_lvl_7")


@pytest.mark.parametrize(
    "name",
    [n if n in _STRETCH_FAST else pytest.param(n, marks=pytest.mark.slow) for n in list_maps()],
)
def test_check_env_specs_every_map_stretch(name):
    # specs do not depend on the map beyond the pedestrian count: a fast subset by default,
    # every map with -m slow
    env = make_env(map=name, robot="stretch", num_envs=1, seed=0, num_threads=1)
    check_env_specs(env, seed=0)


def test_mixed_maps_full_sensing():
    env = make_env(map=["t0s", "t2d", "m5"], num_envs=3, seed=0)
    check_env_specs(env, seed=0)
    assert [m.name for m in env.maps] == ["t0s", "t2d", "m5"]
    td = env.reset()
    assert td["pedestrians"].shape[1] == env.pedestrian_sim.num_pedestrians
    assert not td["pedestrians_active"][0].any() and td["pedestrians_active"][1].sum() == 6


def test_every_world_senses_its_own_map():
    env = make_env(map="t0s", num_envs=5, seed=2)
    td = env.reset()
    # the 6 x 4 m room is closed: most beams of every world return (corners can be > 3.5 m)
    assert (td["sensors", "lidar_valid"].sum(-1) > 250).all()
    assert torch.isfinite(td["metrics", "closest_obstacle"]).all()
    assert (td["sensors", "depth_valid"].sum(-1) > 50).all()
    # the robot body sits at its pose in its own world (map frame + the world's offset)
    base = [env.mj_model.body(f"w{i}_base").id for i in range(5)]
    xpos = env.mj_data.xpos[base][:, :2]
    expected = td["robot_pose"][:, :2].double().numpy() + env.layout.offsets
    assert np.allclose(xpos, expected, atol=1e-5)


def test_output_keys_shapes_dtypes():
    env = make_env(map="t2d", num_envs=3, seed=0)
    td = env.reset()
    n, b, d, p = 3, 360, env.depth_camera.num_rays, env.pedestrian_sim.num_pedestrians
    expected = {
        ("sensors", "lidar_ranges"): ((n, b), torch.float32),
        ("sensors", "lidar_points"): ((n, b, 3), torch.float32),
        ("sensors", "lidar_valid"): ((n, b), torch.bool),
        ("sensors", "depth_points"): ((n, d, 3), torch.float32),
        ("sensors", "depth_valid"): ((n, d), torch.bool),
        "robot_pose": ((n, 3), torch.float32),
        "robot_velocity": ((n, 2), torch.float32),
        "goal": ((n, 2), torch.float32),
        "pedestrians": ((n, p, 4), torch.float32),
        "pedestrians_active": ((n, p), torch.bool),
        **{("metrics", k): ((n, 1), torch.bool) for k in ("success", "failure", "timeout", "contact", "too_close", "pedestrian")},
        **{("reward_terms", k): ((n, 1), torch.float32) for k in ("progress", "step", "goal", "failure", "timeout", "personal_space")},
        ("metrics", "closest_obstacle"): ((n, 1), torch.float32),
        ("metrics", "closest_pedestrian"): ((n, 1), torch.float32),
        ("metrics", "path_length"): ((n, 1), torch.float32),
        ("metrics", "step_count"): ((n, 1), torch.int64),
    }
    for key, (shape, dtype) in expected.items():
        assert td[key].shape == shape and td[key].dtype == dtype, key
    out = env.step(_act(env, td, 0))["next"]
    for key in ("reward", "done", "terminated", "truncated"):
        assert out[key].shape == (n, 1)
    assert env.action_spec.space.n == 105 and env.lidar.angles.shape == (360,)


def test_step_invariants():
    env = make_env(map="t2d", num_envs=4, seed=3)
    td = env.reset()
    goal0 = td["goal"].clone()
    gen = torch.Generator().manual_seed(0)
    (xlo, xhi), (ylo, yhi) = env.maps[0].bounds
    for t in range(1, 9):
        td["action"] = torch.randint(0, 105, (4,), generator=gen)
        out = env.step(td)["next"]
        alive = ~out["done"].view(-1)
        assert (out["metrics", "step_count"].view(-1) == t).all()
        assert torch.equal(out["goal"], goal0)
        pose = out["robot_pose"]
        assert ((pose[:, 0] > xlo) & (pose[:, 0] < xhi) & (pose[:, 1] > ylo) & (pose[:, 1] < yhi)).all()
        assert ((pose[:, 2] >= -math.pi) & (pose[:, 2] < math.pi)).all()
        s = out["sensors"]
        assert torch.equal(s["lidar_valid"], torch.isfinite(s["lidar_ranges"]))
        r = s["lidar_ranges"][s["lidar_valid"]]
        assert (r >= env.lidar.range_min - 0.05).all() and (r <= env.lidar.range_max).all()
        assert (s["lidar_points"][~s["lidar_valid"]] == 0).all()
        # a LiDAR point lies at its range from the LiDAR (at (-0.032, 0, 0.172) in R)
        rel = s["lidar_points"] - torch.tensor([-0.032, 0.0, 0.172])
        assert torch.allclose(rel.norm(dim=-1)[s["lidar_valid"]], r, atol=1e-4)
        assert (s["depth_points"][s["depth_valid"]][:, 2] > 0.05).all()
        assert (out["metrics", "path_length"] >= td["metrics", "path_length"] - 1e-6).all() or not alive.all()
        assert (out["robot_velocity"][:, 0].abs() <= 0.5 + 1e-3).all()
        td = out.clone()
        td.set("done", out["done"])


def test_the_reversing_turtlebot_backs_away_along_its_heading():
    """turtlebot3_reverse: its slowest row (v = -0.235 m/s, w = 0) drives the base backwards."""
    env = make_env(map="t0s", robot="turtlebot3_reverse", num_envs=2, seed=0, use_depth_camera=False)
    assert env.action_spec.space.n == 147
    td = env.reset()
    start = td["robot_pose"].clone()
    back = env.primitives.action_index(i_v=0, i_w=10)
    for _ in range(6):
        td = env.step(_act(env, td, back))["next"]
    heading = torch.stack([start[:, 2].cos(), start[:, 2].sin()], -1)
    along = ((td["robot_pose"][:, :2] - start[:, :2]) * heading).sum(-1)
    # 0.9 s at up to 0.235 m/s, less the 0.1 s the drive takes to reach it
    assert (along < -0.15).all() and (along > -0.235 * 0.9 - 1e-3).all(), along
    assert (td["robot_velocity"][:, 0] < -0.2).all()


@pytest.mark.parametrize("robot", ["turtlebot3", "stretch"])
def test_partial_reset_leaves_other_worlds_untouched(robot):
    env = make_env(map="t2d", robot=robot, num_envs=3, seed=0)
    td = env.reset()
    for _ in range(4):
        td = env.step(_act(env, td, _fast_straight(env)))["next"]
    qpos = env.mj_data.qpos.copy()
    qvel = env.mj_data.qvel.copy()
    peds = env.pedestrian_sim.positions.clone()
    before = td.clone()
    td.set("_reset", torch.tensor([[False], [True], [False]]))
    after = env.reset(td)
    keep = [0, 2]
    lay = env.layout
    for i in keep:
        idx = np.concatenate([lay.qpos_base[i], lay.qpos_joints[i]])
        assert np.array_equal(env.mj_data.qpos[idx], qpos[idx])
        assert np.array_equal(env.mj_data.qvel[lay.dof_base[i]], qvel[lay.dof_base[i]])
        assert torch.equal(env.pedestrian_sim.positions[i], peds[i])
    for key in ("robot_pose", "goal", ("sensors", "lidar_ranges"), ("metrics", "step_count"),
                ("metrics", "path_length"), "pedestrians"):
        torch.testing.assert_close(after[key][keep], before[key][keep], rtol=0, atol=0, equal_nan=True)
    assert after["metrics", "step_count"][1, 0] == 0 and after["metrics", "path_length"][1, 0] == 0
    assert not torch.equal(after["robot_pose"][1], before["robot_pose"][1])
    # the reset world's joints are back at their targets and it senses its surroundings
    q = env.mj_data.qpos[lay.qpos_joints[1]]
    assert np.allclose(q, [env.robot_model.initial_joint_positions()[j] for j in lay.joint_names])
    assert after["sensors", "lidar_valid"][1].any()


def _rollout(seed, steps=8, n=3):
    env = make_env(map=["t2d", "t1d", "t0s"], num_envs=n, seed=seed)
    gen = torch.Generator().manual_seed(7)
    actions = torch.randint(0, 105, (steps, n), generator=gen)
    td = env.reset()
    outs = [td.clone()]
    for a in actions:
        td["action"] = a
        td = env.step_and_maybe_reset(td)[1]
        outs.append(td.exclude("action").clone())
    return torch.stack(outs, dim=0)


def test_determinism_same_seed_bit_for_bit():
    a, b = _rollout(5), _rollout(5)
    for key in a.keys(include_nested=True, leaves_only=True):
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, equal_nan=True, msg=str(key))
    c = _rollout(6, steps=1)
    assert not torch.equal(a["robot_pose"][0], c["robot_pose"][0])


def test_seeding_reseeds():
    env = make_env(map="t0s", num_envs=4, seed=0)
    env.set_seed(11)
    a = env.reset()["robot_pose"]
    env.set_seed(11)
    b = env.reset()["robot_pose"]
    assert torch.equal(a, b)
    assert not torch.equal(b, env.reset()["robot_pose"])


def test_contact_ends_episode_with_failure_reward():
    # failure_distance 0: only a real MuJoCo contact can end this episode; a timeout reward
    # unlike the failure reward tells the two ends apart
    env = make_env(map=corridor(wall_x=1.0), num_envs=1, seed=0, failure_distance=0.0,
                   use_depth_camera=False, timeout_reward=-2.5)
    td = env.reset()
    fast = _fast_straight(env)
    for t in range(40):
        out = env.step(_act(env, td, fast))["next"]
        if out["done"].item():
            break
        assert out["reward"].item() > -1.0
        td = out
    assert out["terminated"].item() and not out["truncated"].item()
    assert out["metrics", "failure"].item() and out["metrics", "contact"].item()
    assert not out["metrics", "too_close"].item() and not out["metrics", "pedestrian"].item()
    assert out["reward"].item() == -5.0 and out["reward_terms", "failure"].item() == -5.0
    # the front of the body box (x = 0.25) touches the block face at x = 1
    assert 0.70 < out["robot_pose"][0, 0].item() < 0.80


def test_lidar_failure_distance_ends_episode():
    # a box 0.22 m to the robot's left: the LiDAR (on the body axis) reads 0.22 < 0.25 while the
    # body box (y up to 0.2) does not touch it
    from tentarl.sim.maps import BoxObstacle, MapSpec

    base = corridor(wall_x=4.0)
    side = BoxObstacle(name="side", center=(0.0, 0.22 + 0.25), size=(1.0, 0.5, 1.0))
    spec = MapSpec(name="side", walls=base.walls, obstacles=base.obstacles + (side,),
                   start_regions=base.start_regions, goal_regions=base.goal_regions, start_yaw=0.0,
                   bounds=base.bounds, clearance=0.0)
    env = make_env(map=spec, num_envs=1, seed=0, use_depth_camera=False)
    td = env.reset()
    assert abs(td["metrics", "closest_obstacle"].item() - 0.22) < 1e-4
    out = env.step(_act(env, td, env.primitives.rest_action_index))["next"]
    assert out["terminated"].item() and out["reward"].item() == -5.0
    assert out["metrics", "failure"].item() and out["metrics", "too_close"].item()
    assert not out["metrics", "contact"].item()  # ended by the LiDAR rule, not by a contact
    assert not out["metrics", "pedestrian"].item()


def test_goal_reward_and_progress_reward():
    env = make_env(map=corridor(wall_x=4.0, goal_x=1.0), num_envs=1, seed=0, use_depth_camera=False)
    td = env.reset()
    fast = _fast_straight(env)
    d_prev = (td["robot_pose"][0, :2] - td["goal"][0]).norm().item()
    for _ in range(30):
        out = env.step(_act(env, td, fast))["next"]
        if out["done"].item():
            break
        d = (out["robot_pose"][0, :2].double() - out["goal"][0].double()).norm().item()
        assert out["reward"].item() == pytest.approx(0.5 * (d_prev - d) - 5 / 2000, abs=1e-5)
        d_prev = d
        td = out
    assert out["terminated"].item() and out["metrics", "success"].item()
    assert not (out["metrics", "failure"].item() or out["metrics", "timeout"].item())
    assert out["reward"].item() == 8.0 and out["reward_terms", "goal"].item() == 8.0
    assert out["reward_terms", "progress"].item() == 0.0 and out["reward_terms", "step"].item() == 0.0
    assert (out["robot_pose"][0, :2] - out["goal"][0]).norm().item() < 0.25
    assert out["metrics", "path_length"].item() == pytest.approx(out["robot_pose"][0, 0].item(), abs=1e-3)


def test_truncation_after_max_steps():
    # a timeout reward unlike the failure reward (-5), so that one cannot pass for the other
    env = make_env(map=corridor(wall_x=4.0), num_envs=2, seed=0, max_steps=3, use_depth_camera=False,
                   timeout_reward=-2.5)
    td = env.reset()
    rest = env.primitives.rest_action_index
    for t in range(3):
        out = env.step(_act(env, td, rest))["next"]
        td = out
    assert out["truncated"].all() and not out["terminated"].any() and out["done"].all()
    assert (out["reward"] == -2.5).all() and (out["reward_terms", "timeout"] == -2.5).all()
    assert (out["reward_terms", "failure"] == 0.0).all()
    assert out["metrics", "timeout"].all() and not out["metrics", "failure"].any()


def test_acceleration_limit_and_velocity_tracking():
    env = make_env(map=corridor(wall_x=4.0), num_envs=1, seed=0, use_depth_camera=False)
    td = env.reset()
    fast = _fast_straight(env)
    out = env.step(_act(env, td, fast))["next"]
    v1 = out["robot_velocity"][0, 0].item()
    a_max = load_robot_config("turtlebot3").drive.max_linear_acceleration
    assert v1 <= a_max * 0.15 + 0.01 and v1 > 0.8 * a_max * 0.15  # force-limited ramp
    out = env.step(_act(env, out, fast))["next"]
    assert out["robot_velocity"][0, 0].item() == pytest.approx(0.5, abs=0.01)
    # turning in place: yaw rate ramps at max_angular_acceleration then tracks
    k = int(torch.argmin((env.primitives.actions[:, 0] - 0.01).abs() * 10 + (env.primitives.actions[:, 1] - 2.0).abs()))
    for _ in range(3):
        out = env.step(_act(env, out, k))["next"]
    assert out["robot_velocity"][0, 1].item() == pytest.approx(2.0, abs=0.05)


def test_pedestrians_follow_simulator_and_block_robot():
    env = make_env(map="t2d", num_envs=2, seed=0, use_depth_camera=False)
    td = env.reset()
    out = env.step(_act(env, td, 0))["next"]
    sim = env.pedestrian_sim
    torch.testing.assert_close(out["pedestrians"], sim.state.float())
    # the mocap bodies of the physics model sit at the simulated positions (+ world offset)
    lay = env.layout
    for i in range(2):
        mp = env.mj_data.mocap_pos[lay.mocap[i]]
        assert np.allclose(mp[:, :2], sim.positions[i].numpy() + lay.offsets[i], atol=1e-9)


def test_bad_options_raise():
    with pytest.raises(ValueError, match=r"EnvConfig has no option\(s\) \['speed'\]"):
        make_env(map="t0s", speed=3)
    with pytest.raises(ValueError, match="max_steps"):
        make_env(map="t0s", max_steps=0)
    with pytest.raises(ValueError, match="unknown robot"):
        make_env(map="t0s", robot="r2d2")
    with pytest.raises(ValueError, match="num_envs"):
        make_env(map="t0s", num_envs=0)
    with pytest.raises(ValueError, match="maps"):
        NavigationEnv([])


def test_config_files_validated(tmp_path):
    assert load_env_config() == EnvConfig()
    bad = tmp_path / "env.yaml"
    bad.write_text("max_steps: 10\nrewardz: 1\n")
    with pytest.raises(ValueError, match=r"env.yaml.*rewardz"):
        load_env_config(bad)
    robot = tmp_path / "robot.yaml"
    robot.write_text("name: r\nasset: turtlebot3\npreset: turtlebot3\nlidar:\n  num_beams: -3\n")
    with pytest.raises(ValueError, match=r"robot.yaml: lidar.num_beams"):
        load_robot_config(robot)
    robot.write_text("name: r\nasset: turtlebot3\npreset: turtlebot3\ndepth_camera:\n  pixels: 3\n")
    with pytest.raises(ValueError, match=r"depth_camera.*pixels"):
        load_robot_config(robot)


def test_a_robot_yaml_may_start_from_another_and_hold_only_what_differs(tmp_path):
    base = load_robot_config("turtlebot3")
    rev = load_robot_config("turtlebot3_reverse")
    assert (rev.name, rev.preset) == ("turtlebot3_reverse", "turtlebot3_reverse")
    assert (rev.asset, rev.drive, rev.lidar, rev.depth_camera) == (base.asset, base.drive, base.lidar, base.depth_camera)
    # mappings merge key by key: one LiDAR number changed, the others the base's
    robot = tmp_path / "noisy.yaml"
    robot.write_text("base: turtlebot3\nname: noisy\nlidar:\n  noise_std: 0.05\n")
    noisy = load_robot_config(robot)
    assert noisy.lidar.noise_std == 0.05 and noisy.lidar.num_beams == base.lidar.num_beams
    assert noisy.depth_camera == base.depth_camera
    robot.write_text("base: r2d2\nname: x\n")
    with pytest.raises(ValueError, match=r"unknown robot 'r2d2'; shipped: \[.*'turtlebot3'"):
        load_robot_config(robot)
    robot.write_text(f"base: {robot}\nname: x\n")
    with pytest.raises(ValueError, match=r"noisy.yaml: base: .* leads back to noisy.yaml"):
        load_robot_config(robot)
    robot.write_text("base: turtlebot3\nname: x\nlidar:\n  num_beams: -3\n")
    with pytest.raises(ValueError, match=r"noisy.yaml: lidar.num_beams"):
        load_robot_config(robot)


def test_random_starts_differ_across_worlds():
    env = make_env(map=random_room(), num_envs=8, seed=0, use_depth_camera=False)
    td = env.reset()
    assert td["robot_pose"][:, :2].unique(dim=0).shape[0] == 8
    # goals are drawn from the other start region (the training rule)
    start_left = td["robot_pose"][:, 0] < 0
    goal_left = td["goal"][:, 0] < 0
    assert torch.equal(start_left, ~goal_left)


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_outputs_on_cuda_device():
    env = make_env(map="t2d", num_envs=2, seed=0, device="cuda")
    check_env_specs(env, seed=0)
    td = env.rollout(3, break_when_any_done=False)
    assert td["next", "sensors", "depth_points"].device.type == "cuda"
    assert td["next", "reward"].device.type == "cuda"


def test_pedestrian_walking_into_robot_is_a_collision():
    from tentarl.sim.maps import PedestrianGroup

    # a pedestrian walks along y = 0 towards the (almost) standing robot; only a real contact
    # can end the episode (failure_distance 0)
    walker = PedestrianGroup(name="walker", start=(1.5, 0.0), waypoints=((-4.0, 0.0),), waypoint_radius=0.3,
                             speed_mean=0.4, speed_std=0.0)
    spec = corridor(wall_x=4.0, pedestrians=(walker,))
    env = make_env(map=spec, num_envs=1, seed=0, failure_distance=0.0, use_depth_camera=False)
    td = env.reset()
    assert not td["metrics", "contact"].item()
    for _ in range(40):
        out = env.step(_act(env, td, env.primitives.rest_action_index))["next"]
        if out["done"].item():
            break
        td = out
    assert out["metrics", "contact"].item() and out["terminated"].item()
    assert out["metrics", "failure"].item() and out["metrics", "pedestrian"].item()
    assert out["reward"].item() == -5.0
    # the boxes touch: pedestrian centre about 0.15 m in front of the body box (x up to 0.25)
    gap = out["pedestrians"][0, 0, 0].item() - out["robot_pose"][0, 0].item()
    assert 0.25 < gap < 0.45
    assert out["metrics", "closest_pedestrian"].item() == pytest.approx(gap, abs=0.02)
