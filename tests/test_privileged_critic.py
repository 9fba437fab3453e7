"""``observation.critic_walkers``: the critic (never the actor) reads the nearest walkers exactly,
from the transform's geometry to a run that trains, resumes and evaluates on the actor alone."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from tentarl.transforms import ObservationConfig, WalkersInRobotFrame, walkers_in_robot_frame, walkers_in_world_frame

TINY = ["ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8", "ppo.epochs=1",
        "progress=false", "checkpoint_interval=1"]


def test_walkers_are_rotated_into_the_robot_frame_nearest_first():
    g = torch.Generator().manual_seed(0)
    pose = torch.cat([torch.rand(4, 2, generator=g) * 4, (torch.rand(4, 1, generator=g) - 0.5) * 2 * math.pi], -1)
    vel = torch.stack([torch.rand(4, generator=g) * 0.5, torch.zeros(4)], -1)
    peds = torch.rand(4, 7, 4, generator=g) * 6 - 3
    active = torch.rand(4, 7, generator=g) > 0.3
    out = walkers_in_robot_frame(pose, vel, peds, active, slots=5, max_distance=3.0)
    assert out.shape == (4, 5, 5)
    for n in range(4):
        x, y, yaw = pose[n].tolist()
        robot_v = vel[n, 0] * torch.tensor([math.cos(yaw), math.sin(yaw)])
        rot = torch.tensor([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])  # world -> robot
        rows = []
        for p in range(7):
            d = peds[n, p, :2] - torch.tensor([x, y])
            if active[n, p] and d.norm() <= 3.0:
                rows.append((float(d.norm()), torch.cat([rot @ d, rot @ (peds[n, p, 2:] - robot_v), torch.ones(1)])))
        rows.sort(key=lambda r: r[0])
        expected = torch.zeros(5, 5)
        for k, (_, row) in enumerate(rows[:5]):
            expected[k] = row
        torch.testing.assert_close(out[n], expected, atol=1e-5, rtol=1e-5)
        # what the slots hold is the robot-frame geometry: distances survive the rotation
        kept = out[n, :, 4] > 0
        torch.testing.assert_close(out[n, kept, :2].norm(dim=-1), torch.tensor([r[0] for r in rows[:5]]))


def test_more_slots_than_walkers_and_no_walkers_at_all_stay_empty():
    pose, vel = torch.zeros(1, 3), torch.zeros(1, 2)
    one = walkers_in_robot_frame(pose, vel, torch.tensor([[[1.0, 1.0, 0.0, 0.0]]]), torch.ones(1, 1, dtype=torch.bool),
                                 slots=3, max_distance=6.0)
    assert one[0, :, 4].tolist() == [1.0, 0.0, 0.0] and one[0, 1:].abs().sum() == 0
    none = walkers_in_robot_frame(pose, vel, torch.zeros(1, 0, 4), torch.zeros(1, 0, dtype=torch.bool),
                                  slots=3, max_distance=6.0)
    assert none.shape == (1, 3, 5) and none.abs().sum() == 0


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="slots must be an int >= 1, got 0"):
        WalkersInRobotFrame(slots=0)
    with pytest.raises(ValueError, match="max_distance must be > 0"):
        WalkersInRobotFrame(slots=2, max_distance=0.0)
    with pytest.raises(ValueError, match="observation.critic_walkers: must be an int >= 0"):
        ObservationConfig(critic_walkers=-1)
    with pytest.raises(ValueError, match="critic_walkers=6 with observation.walkers=6"):
        ObservationConfig(critic_walkers=6, walkers=6)
    with pytest.raises(ValueError, match=r"pedestrians must be \[..., P, 4\].*\(1, 2, 3\)"):
        walkers_in_robot_frame(torch.zeros(1, 3), torch.zeros(1, 2), torch.zeros(1, 2, 3),
                               torch.ones(1, 2, dtype=torch.bool), slots=1, max_distance=1.0)
    t = WalkersInRobotFrame(slots=1)
    with pytest.raises(KeyError, match="pedestrians"):
        t(TensorDict({"robot_pose": torch.zeros(1, 3)}, [1]))


def test_the_env_writes_its_own_walkers_for_the_critic():
    from tentarl.envs import make_env
    from tentarl.training.config import recipe_config

    cfg = recipe_config("tentabot_fc", overrides=["observation.critic_walkers=3"])
    assert cfg.observation.vector_keys == ("target", "previous_action")  # the actor's inputs do not change
    env = make_env(map="t0d", num_envs=2, seed=1, recipe=cfg)
    td = env.reset()
    for _ in range(3):
        td.set("action", torch.randint(0, int(env.action_spec.space.n), (2,)))
        td = env.step(td)["next"]
    assert td["critic_walkers"].shape == (2, 15)
    expected = walkers_in_robot_frame(td["robot_pose"], td["robot_velocity"], td["pedestrians"],
                                      td["pedestrians_active"], slots=3, max_distance=6.0).flatten(-2)
    torch.testing.assert_close(td["critic_walkers"], expected)
    assert (td["critic_walkers"].view(2, 3, 5)[..., 4] > 0).any(), "T0(D) has walkers within 6 m of the robot"
    env.close()


def test_only_the_critic_reads_the_walkers_and_the_run_trains_resumes_and_evaluates(tmp_path):
    from tentarl.evaluation.cli import evaluate
    from tentarl.models import PolicySpec
    from tentarl.training import load_checkpoint, load_config, train

    run = tmp_path / "run"
    overrides = ["recipe=tentabot_fc", "curriculum.stages=[t0d]", "observation.critic_walkers=4", *TINY]
    train(load_config([*overrides, "total_frames=32"]), output_dir=run)
    state = load_checkpoint(run / "checkpoint.pt")
    spec = PolicySpec.from_plain(state["policy_spec"])
    assert spec.in_keys == ["observation", "target", "previous_action"] and spec.observation.critic_walkers == 4
    # the value net's first layer takes the 4 x 5 walker values beside the policy's inputs; the policy's does not
    first_layer = [v for k, v in state["critic"].items() if k.endswith("weight") and v.ndim == 2][0]
    policy_first = [v for k, v in state["policy"].items() if k.endswith("weight") and v.ndim == 2][0]
    assert first_layer.shape[1] == spec.frame_shape[0] + spec.vector_dim + 20
    assert policy_first.shape[1] == spec.frame_shape[0] + spec.vector_dim
    train(load_config([*overrides, "total_frames=64"]), output_dir=run)  # resumes from the checkpoint
    assert load_checkpoint(run / "checkpoint.pt")["frames"] >= 64
    out = evaluate([f"policy={run}", "maps=[t0d]", "episodes=1", "max_steps=3", "plots=false",
                    f"output_dir={tmp_path / 'eval'}"])
    assert out is not None


def test_protocol_worlds_patrol_surround_caution_critic_changes_only_the_critic():
    import dataclasses

    from tentarl.training import load_config

    critic = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_critic"])
    caution = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution"])
    assert critic == dataclasses.replace(caution, protocol_name="worlds_patrol_surround_caution_critic",
                                         observation=dataclasses.replace(caution.observation, critic_walkers=6))


def test_the_gym_box_of_the_walkers_input_contains_its_observations():
    # training, evaluation and export of a walkers policy: tests/test_surround.py (EXTRA_INPUTS)
    from tentarl.envs.gym_env import NavigationGymEnv
    from tentarl.training.config import recipe_config

    # positions within the range, velocities unbounded, the slot flag 0/1
    gym = NavigationGymEnv(map="t0d", recipe=recipe_config("tentabot_fc", overrides=["observation.walkers=3"]),
                           observation="dict", seed=0)
    box = gym.observation_space["walkers"]
    assert box.shape == (15,) and box.low[:5].tolist() == [-6.0, -6.0, -float("inf"), -float("inf"), 0.0]
    obs, _ = gym.reset(seed=0)
    assert box.contains(obs["walkers"])
    gym.close()


def test_protocol_worlds_patrol_surround_caution_walkers_adds_the_policy_input():
    import dataclasses

    from tentarl.training import load_config

    walkers = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_walkers"])
    caution = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution"])
    assert walkers == dataclasses.replace(caution, protocol_name="worlds_patrol_surround_caution_walkers",
                                          observation=dataclasses.replace(caution.observation, walkers=6))
    assert walkers.observation.vector_keys[-1] == "walkers"


def test_the_policy_reads_the_walkers_of_several_steps_present_last():
    from tentarl.envs import make_env
    from tentarl.training.config import recipe_config

    stacked = recipe_config("tentabot_fc", overrides=["observation.walkers=2", "observation.walkers_stack=3",
                                                      "observation.walkers_skip=2"])
    env = make_env(map="t0d", num_envs=2, seed=1, recipe=stacked)
    td = env.reset()
    assert td["walkers"].shape == (2, 30)
    history = [td["walkers"][:, 20:].clone()]  # after a reset every frame is the first
    torch.testing.assert_close(td["walkers"], history[0].repeat(1, 3))
    for _ in range(4):
        td.set("action", torch.ones(2, dtype=torch.int64))
        td = env.step(td)["next"]
        history.append(td["walkers"][:, 20:].clone())
        expected = walkers_in_robot_frame(td["robot_pose"], td["robot_velocity"], td["pedestrians"],
                                          td["pedestrians_active"], slots=2, max_distance=6.0).flatten(-2)
        torch.testing.assert_close(history[-1], expected)
    torch.testing.assert_close(td["walkers"], torch.cat([history[0], history[2], history[4]], dim=-1))
    assert "walkers_now" not in td.keys()
    env.close()
    with pytest.raises(ValueError, match="observation.walkers_stack=3 with observation.walkers=0"):
        ObservationConfig(walkers_stack=3)
    with pytest.raises(ValueError, match="observation.walkers_skip: must be an int >= 1, got 0"):
        ObservationConfig(walkers=2, walkers_skip=0)


def test_protocol_worlds_patrol_surround_caution_detected_history_stacks_the_detected_walkers():
    import dataclasses

    from tentarl.training import load_config

    history = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_detected_history"])
    detected = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_detected"])
    assert history == dataclasses.replace(
        detected, protocol_name="worlds_patrol_surround_caution_detected_history",
        observation=dataclasses.replace(detected.observation, walkers_stack=3, walkers_skip=2))


def test_walker_slots_go_back_to_the_world_frame():
    gen = torch.Generator().manual_seed(4)
    pose = torch.rand(3, 3, generator=gen, dtype=torch.float64) * torch.tensor([4.0, 4.0, 6.3], dtype=torch.float64)
    velocity = torch.rand(3, 2, generator=gen, dtype=torch.float64)
    peds = torch.rand(3, 5, 4, generator=gen, dtype=torch.float64) * 4 - 1
    active = torch.rand(3, 5, generator=gen) < 0.7
    rows = walkers_in_robot_frame(pose, velocity, peds, active, slots=6, max_distance=6.0)
    xy, v, present = walkers_in_world_frame(pose, velocity, rows)
    assert present.sum(-1).tolist() == active.sum(-1).tolist()  # all within 6 m; the sixth slot empty
    for world in range(3):
        got = torch.cat([xy[world][present[world]], v[world][present[world]]], -1)
        want = peds[world][active[world]]
        # nearest first against the given order: compare as sets of rows
        assert torch.allclose(got[got[:, 0].argsort()], want[want[:, 0].argsort()], atol=1e-9)
    assert bool((xy[~present] == 0).all() and (v[~present] == 0).all())
    with pytest.raises(ValueError, match=r"slots must be \[\.\.\., S, 5\] with the robot pose's batch \[3\], got \[3, 30\]"):
        walkers_in_world_frame(pose, velocity, rows.flatten(-2))


def test_the_policy_reads_where_its_walkers_will_be():
    from tentarl.envs import make_env
    from tentarl.sim.pedestrians import PedestrianSimulator
    from tentarl.training.config import recipe_config

    cfg = recipe_config("tentabot_fc", overrides=["observation.walkers=2", "observation.walkers_forecast=[5,20]"])
    assert cfg.observation.vector_keys[-2:] == ("walkers", "walkers_forecast")
    env = make_env(map="t0d", num_envs=2, seed=1, recipe=cfg)
    td = env.reset()
    for _ in range(6):
        td.set("action", torch.ones(2, dtype=torch.int64))
        td = env.step(td)["next"]
    forecast = td["walkers_forecast"].view(2, 2, 2, 2)  # world, slot, horizon, xy
    # the same as the model's forecast of the slots' walkers, put in the robot frame
    xy, v, present = walkers_in_world_frame(td["robot_pose"], td["robot_velocity"], td["walkers"].view(2, 2, 5))
    tracks = PedestrianSimulator.for_tracks(env.maps, 2, dt_internal=env.config.action_duration)
    ahead, _ = tracks.forecast(20, env.config.action_duration, positions=xy.double(), velocities=v.double(),
                               active=present)
    pose = td["robot_pose"].double()
    for k, step in enumerate((5, 20)):
        d = ahead[:, step - 1] - pose[:, None, :2]
        c, s = torch.cos(pose[:, 2:3]), torch.sin(pose[:, 2:3])
        local = torch.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1) * present[..., None]
        torch.testing.assert_close(forecast[:, :, k].double(), local, atol=1e-5, rtol=0)
    assert present.any(), "T0(D) has walkers within 6 m of the robot"
    env.close()
    from tentarl.envs.gym_env import NavigationGymEnv

    gym = NavigationGymEnv(map="t0d", recipe=cfg, observation="dict", seed=0)
    obs, _ = gym.reset(seed=0)
    assert gym.observation_space["walkers_forecast"].shape == (8,) and gym.observation_space.contains(obs)
    gym.close()
    for bad, message in [((20, 5), r"increasing ints >= 1 \(steps ahead\), got \[20, 5\]"), ((0,), "got \\[0\\]")]:
        with pytest.raises(ValueError, match=message):
            ObservationConfig(walkers=2, walkers_forecast=bad)
    with pytest.raises(ValueError, match=r"walkers_forecast=\[10\] with observation.walkers=0"):
        ObservationConfig(walkers_forecast=(10,))


def test_protocol_worlds_patrol_surround_caution_detected_forecast_adds_the_forecast():
    import dataclasses

    from tentarl.training import load_config

    forecast = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_detected_forecast"])
    detected = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_detected"])
    assert forecast == dataclasses.replace(
        detected, protocol_name="worlds_patrol_surround_caution_detected_forecast",
        observation=dataclasses.replace(detected.observation, walkers_forecast=(10, 20)))
    assert forecast.observation.vector_keys[-1] == "walkers_forecast"


def test_the_forecast_names_bad_input():
    from tentarl.sim.maps import load_map
    from tentarl.transforms import ForecastWalkers

    t = ForecastWalkers([load_map("t1d")], slots=2, step_time=0.15)
    good = {"robot_pose": torch.zeros(1, 3), "robot_velocity": torch.zeros(1, 2), "walkers": torch.zeros(1, 10)}
    for key, value, message in [("walkers", torch.zeros(1, 5), r"'walkers' must be \[1, 10\] \(2 slots\), got \[1, 5\]"),
                                ("robot_pose", torch.zeros(2, 3), r"'robot_pose' of shape \[2, 3\] for 1 maps"),
                                ("robot_pose", torch.full((1, 3), math.nan), "'robot_pose' holds non-finite values")]:
        with pytest.raises(ValueError, match=message):
            t._call(TensorDict({**good, key: value}, batch_size=[]))
    with pytest.raises(KeyError, match="the env gives no \\['walkers'\\]"):
        t._call(TensorDict({k: v for k, v in good.items() if k != "walkers"}, batch_size=[1]))
    with pytest.raises(ValueError, match=r"horizons must be increasing ints >= 1 \(steps ahead\), got \[\]"):
        ForecastWalkers([load_map("t1d")], slots=2, step_time=0.15, horizons=())
