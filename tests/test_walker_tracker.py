"""``observation.walkers_source=lidar``: the nearest walkers as a tracker over the robot's LiDAR
estimates them (:class:`tentarl.transforms.TrackedWalkers`), from its geometry to the real env."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from tentarl.transforms import DetectedWalkers, TrackedWalkers, TrackerConfig, detect_walkers, walkers_in_robot_frame

RADIUS = 0.2


def _returns_on_circle(robot_pose, centre, *, radius, count, lidar=(0.0, 0.0)):
    """``count`` returns on the near half of a circle of ``radius`` around ``centre``, in the robot frame."""
    x, y, yaw = robot_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = centre[0] - x, centre[1] - y
    local = torch.tensor([c * dx + s * dy, -s * dx + c * dy])  # the centre in R
    facing = math.atan2(lidar[1] - local[1], lidar[0] - local[0])  # from the centre towards the sensor
    angles = facing + torch.linspace(-math.pi / 3, math.pi / 3, count)
    return local + radius * torch.stack([torch.cos(angles), torch.sin(angles)], -1)


def _frame(points, flags, pose, peds, active=None):
    n = points.shape[0]
    return TensorDict({("sensors", "lidar_points"): torch.cat([points, torch.full((*points.shape[:-1], 1), 0.1)], -1),
                       ("sensors", "lidar_pedestrian"): flags, "robot_pose": pose, "robot_velocity": torch.zeros(n, 2),
                       "pedestrians": peds,
                       "pedestrians_active": torch.ones(peds.shape[:-1], dtype=torch.bool) if active is None else active},
                      [n])


def test_a_walker_seen_from_any_side_is_placed_at_its_centre():
    g = torch.Generator().manual_seed(3)
    for _ in range(20):
        pose = [float(v) for v in (torch.rand(3, generator=g) * torch.tensor([4.0, 4.0, 2 * math.pi]) - 2)]
        centre = [float(v) for v in torch.rand(2, generator=g) * 6 - 3]
        pts = _returns_on_circle(pose, centre, radius=RADIUS, count=9)
        seen, centres = detect_walkers(pts[None], torch.ones(1, 9, dtype=torch.bool), torch.tensor([pose]),
                                       torch.tensor([[centre]]), torch.ones(1, 1, dtype=torch.bool),
                                       lidar_origin=(0.0, 0.0), body_radius=RADIUS, gate=0.6, min_points=2)
        assert seen.tolist() == [[True]]
        # the mean of an arc lies inside the circle, so moving it back by the radius overshoots a little
        assert (centres[0, 0] - torch.tensor(centre)).norm() < 0.35 * RADIUS


def test_only_flagged_returns_near_a_walker_count_and_each_counts_for_its_own_walker():
    pose = torch.zeros(1, 3)
    peds = torch.tensor([[[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0]]])
    a = _returns_on_circle([0, 0, 0], [2.0, 0.0], radius=RADIUS, count=5)
    b = _returns_on_circle([0, 0, 0], [0.0, 2.0], radius=RADIUS, count=1)  # too few returns to be seen
    wall = torch.tensor([[-2.0, 0.0], [-2.0, 0.1], [4.0, 4.0]])  # on walker 3 but not flagged / flagged but far
    pts = torch.cat([a, b, wall])[None]
    flags = torch.tensor([[True] * 5 + [True] + [False, False, True]])
    seen, centres = detect_walkers(pts, flags, pose, peds, torch.ones(1, 3, dtype=torch.bool), lidar_origin=(0.0, 0.0),
                                   body_radius=RADIUS, gate=0.6, min_points=2)
    assert seen.tolist() == [[True, False, False]]
    assert centres[0, 1:].abs().sum() == 0
    # an inactive walker owns no returns: its returns go to nobody
    seen, _ = detect_walkers(pts, flags, pose, peds, torch.tensor([[False, True, True]]), lidar_origin=(0.0, 0.0),
                             body_radius=RADIUS, gate=0.6, min_points=2)
    assert not seen.any()


def _tracker(**kw):
    return TrackedWalkers(slots=2, lidar_origin=(0.0, 0.0), body_radius=RADIUS, step_time=0.15,
                          tracker=TrackerConfig(**kw))


def _walker_at(x, y, *, seen=True):
    pts = _returns_on_circle([0, 0, 0], [x, y], radius=RADIUS, count=7)
    return _frame(pts[None], torch.full((1, 7), seen), torch.zeros(1, 3), torch.tensor([[[x, y, 0.0, 0.0]]]))


def test_a_walker_at_constant_velocity_is_tracked_at_that_velocity_then_held_then_dropped():
    t = _tracker(hold_steps=2)
    out = t._reset(TensorDict({}, [1]), _walker_at(3.0, 1.0))["walkers"].view(1, 2, 5)
    assert out[0, 0, 4] == 1 and out[0, 0, 2:4].abs().sum() == 0  # a new track starts at rest
    x = 3.0
    for _ in range(12):  # walking at -1 m/s along x, 0.15 m per step
        x -= 0.15
        out = t._call(_walker_at(x, 1.0))["walkers"].view(1, 2, 5)
    torch.testing.assert_close(out[0, 0, 2:4], torch.tensor([-1.0, 0.0]), atol=0.02, rtol=0)
    last = out[0, 0, :2].clone()
    for k in (1, 2):  # lost from view: extrapolated at its velocity
        out = t._call(_walker_at(x - 0.15 * k, 1.0, seen=False))["walkers"].view(1, 2, 5)
        assert out[0, 0, 4] == 1
        torch.testing.assert_close(out[0, 0, :2], last + torch.tensor([-0.15 * k, 0.0]), atol=0.01, rtol=0)
    out = t._call(_walker_at(x - 0.45, 1.0, seen=False))["walkers"].view(1, 2, 5)
    assert out[0].abs().sum() == 0  # held for hold_steps, then dropped


def test_a_walker_that_jumps_starts_a_new_track_at_rest():
    t = _tracker()
    t._reset(TensorDict({}, [1]), _walker_at(3.0, 1.0))
    t._call(_walker_at(2.9, 1.0))
    out = t._call(_walker_at(-2.0, -1.0))["walkers"].view(1, 2, 5)  # 5 m in one step: a respawned walker
    assert out[0, 0, 4] == 1 and out[0, 0, 2:4].abs().sum() == 0


def test_a_partial_reset_clears_only_the_tracks_of_the_worlds_it_resets():
    def two(x):
        pts = _returns_on_circle([0, 0, 0], [x, 0.5], radius=RADIUS, count=7)
        return _frame(pts.expand(2, 7, 2), torch.ones(2, 7, dtype=torch.bool), torch.zeros(2, 3),
                      torch.tensor([[[x, 0.5, 0.0, 0.0]]]).expand(2, 1, 4))

    t = _tracker()
    t._reset(TensorDict({}, [2]), two(3.0))
    t._call(two(2.85))
    before = t._call(two(2.7))["walkers"].view(2, 2, 5)
    after = t._reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, [2]), two(2.7))["walkers"].view(2, 2, 5)
    assert after[0, 0, 2:4].abs().sum() == 0  # the reset world starts its tracks again
    torch.testing.assert_close(after[1], before[1])  # the other world keeps them (no step happened)
    assert before[1, 0, 2] < -0.5


def test_bad_input_is_named():
    from tentarl.transforms import ObservationConfig

    with pytest.raises(ValueError, match="walkers_source: unknown 'radar'"):
        ObservationConfig(walkers=2, walkers_source="radar")
    with pytest.raises(ValueError, match="walkers_source='lidar' with observation.walkers=0"):
        ObservationConfig(walkers_source="lidar")
    with pytest.raises(ValueError, match=r"observation.tracker.pose_error=0.1 is read by walkers_source='lidar_map' only"):
        TrackedWalkers(slots=2, lidar_origin=(0.0, 0.0), body_radius=0.2, step_time=0.15,
                       tracker=TrackerConfig(pose_error=0.1))
    with pytest.raises(ValueError, match="hold_steps must be an int >= 0, got -1"):
        _tracker(hold_steps=-1)
    with pytest.raises(ValueError, match="smoothing must lie in"):
        _tracker(smoothing=0.0)
    with pytest.raises(ValueError, match="step_time must be a finite number > 0"):
        TrackedWalkers(slots=1, lidar_origin=(0.0, 0.0), body_radius=0.2, step_time=0.0)
    with pytest.raises(KeyError, match="lidar_pedestrian"):
        _tracker()._reset(TensorDict({}, [1]), TensorDict({"pedestrians": torch.zeros(1, 1, 4)}, [1]))
    bad = _walker_at(1.0, 0.0)
    bad["pedestrians"][0, 0, 2] = math.nan
    with pytest.raises(ValueError, match="'pedestrians' holds non-finite values"):
        _tracker()._reset(TensorDict({}, [1]), bad)
    with pytest.raises(RuntimeError, match="before the first reset"):
        _tracker()._call(_walker_at(1.0, 0.0))
    with pytest.raises(ValueError, match="on_walker"):
        detect_walkers(torch.zeros(1, 4, 2), torch.zeros(1, 3, dtype=torch.bool), torch.zeros(1, 3), torch.zeros(1, 1, 2),
                       torch.ones(1, 1, dtype=torch.bool), lidar_origin=(0.0, 0.0), body_radius=0.2, gate=0.6,
                       min_points=1)


@pytest.mark.parametrize("source, kind", [("lidar", TrackedWalkers), ("lidar_map", DetectedWalkers)])
def test_in_the_env_the_tracker_sees_what_the_lidar_reaches_and_places_it_near_the_truth(source, kind):
    from tentarl.envs import make_env
    from tentarl.training.config import recipe_config

    cfg = recipe_config("tentabot_fc", overrides=["observation.walkers=4", f"observation.walkers_source={source}"])
    env = make_env(map="t0d", num_envs=3, seed=2, recipe=cfg)
    tracker = [t for t in env.transform if isinstance(t, kind)]
    assert len(tracker) == 1 and tracker[0].body_radius == env.pedestrian_sim.radius
    td = env.reset()
    errors, hits = [], 0
    for step in range(30):
        td.set("action", torch.full((3,), env.primitives.rest_action_index))  # the robot stands still
        td = env.step(td)["next"]
        tracked = td["walkers"].view(3, 4, 5)
        truth = walkers_in_robot_frame(td["robot_pose"], td["robot_velocity"], td["pedestrians"],
                                       td["pedestrians_active"], slots=16, max_distance=6.0)
        for n in range(3):
            for row in tracked[n][tracked[n, :, 4] > 0]:
                gap = (truth[n, :, :2] - row[:2]).norm(dim=-1)
                gap = torch.where(truth[n, :, 4] > 0, gap, math.inf)
                errors.append(float(gap.min()))
                hits += 1
                # nothing is tracked beyond what the LiDAR reaches (plus a held track's few steps)
                assert row[:2].norm() <= env.lidar.range_max + RADIUS + 3 * 0.15 * 1.5
    env.close()
    assert hits > 20, "T0(D)'s walkers come within the LiDAR's reach of a robot standing at its start"
    errors = torch.tensor(errors)
    assert errors.median() < 0.15 and errors.max() < 0.6


@pytest.mark.parametrize("protocol, source", [("worlds_patrol_surround_caution_tracked", "lidar"),
                                              ("worlds_patrol_surround_caution_detected", "lidar_map")])
def test_the_lidar_walker_protocols_change_only_the_walkers_source(protocol, source):
    import dataclasses

    from tentarl.training import load_config

    tracked = load_config(["recipe=tentabot_1dcnn_fc", f"protocol={protocol}"])
    walkers = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution_walkers"])
    assert tracked == dataclasses.replace(walkers, protocol_name=protocol,
                                          observation=dataclasses.replace(walkers.observation, walkers_source=source))


def test_a_walkers_policy_is_evaluated_on_the_tracker_it_did_not_train_with(tmp_path, capsys):
    import json

    from tentarl.evaluation.cli import evaluate
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.training import load_config, train

    tiny = ["ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8", "ppo.epochs=1", "progress=false",
            "total_frames=16", "curriculum.stages=[t0d]"]
    run = tmp_path / "walkers"
    train(load_config(["recipe=tentabot_fc", "observation.walkers=3", *tiny]), output_dir=run)  # the ground truth
    source = resolve_policy(str(run))
    source.use_walkers_source("lidar")
    env = source.make_env("t0d", num_envs=1, seed=0)
    assert [type(t).__name__ for t in env.transform].count("TrackedWalkers") == 1
    env.close()
    out = tmp_path / "eval"
    evaluate([f"policy={run}", "walkers_source=lidar", "maps=[t0d]", "episodes=1", "max_steps=3", "plots=false",
              f"output_dir={out}"])
    assert json.loads((out / "config.json").read_text())["walkers_source"] == "lidar"
    # on the detector with one tracker setting changed; the others stay as trained
    source = resolve_policy(str(run))
    source.use_walkers_source("lidar_map")
    source.use_tracker({"splits": 1, "max_width": 0.6})
    env = source.make_env("t0d", num_envs=1, seed=0)
    detector = next(t for t in env.transform if type(t).__name__ == "DetectedWalkers")
    assert (detector.tracker.splits, detector.tracker.max_width, detector.tracker.gate) == (1, 0.6, 0.6)
    env.close()
    evaluate([f"policy={run}", "walkers_source=lidar_map", "tracker.splits=1", "maps=[t0d]", "episodes=1",
              "max_steps=3", "plots=false", f"output_dir={out}"])
    assert json.loads((out / "config.json").read_text())["tracker"] == {"splits": 1}
    for args, message in ((["walkers_source=lidar_map", "tracker.split=1"], "tracker: unknown setting 'split'"),
                          (["walkers_source=lidar_map", "tracker.splits=-1"], "observation.tracker.splits must be"),
                          (["tracker.splits=1"], "reads no walkers from the LiDAR")):
        with pytest.raises(SystemExit) as stop:
            evaluate([f"policy={run}", *args, "maps=[t0d]", "episodes=1", "max_steps=3", "plots=false",
                      f"output_dir={tmp_path / 'bad'}"])
        assert stop.value.code == 2 and message in capsys.readouterr().err
    # a policy that reads no walkers, a planner and an unknown source are refused, naming the value
    plain = tmp_path / "plain"
    train(load_config(["recipe=tentabot_fc", *tiny]), output_dir=plain)
    for args, message in (([f"policy={plain}"], "reads no walkers"), (["policy=dwa"], "is for learned policies"),
                          ([f"policy={run}", "walkers_source=radar"], "walkers_source: unknown 'radar'")):
        with pytest.raises(SystemExit) as stop:
            evaluate([*args, *(["walkers_source=lidar"] if "walkers_source=radar" not in args else []),
                      "maps=[t0d]", "episodes=1", "max_steps=3", "plots=false", f"output_dir={tmp_path / 'bad'}"])
        assert stop.value.code == 2 and message in capsys.readouterr().err
