"""The foresight lower bound (tentarl.evaluation.foresight): its geometry checks, the recorded
walkers' future, agreement with the oracle's upper bound, and its entry through tentarl-eval."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from tentarl.envs import make_env
from tentarl.evaluation.cli import evaluate
from tentarl.evaluation.foresight import (
    ForesightConfig,
    ForesightPlanner,
    WalkerFuture,
    _clearance_fields,
    _cover_discs,
    foresight_episodes,
    record_walker_future,
)
from tentarl.evaluation.oracle import oracle_episodes
from test_oracle import _room


@pytest.mark.parametrize("field, value, message", [
    ("horizon", 0, "horizon must be an int >= 1"),
    ("samples", True, "samples must be an int >= 1"),
    ("mutations", -1, "mutations must be an int >= 0"),
    ("margin", -0.1, "margin must be a finite number >= 0"),
    ("resolution", float("nan"), "resolution must be a finite number > 0"),
    ("piece", 3, r"piece \(3\) must divide horizon \(20\)"),
    ("prediction", "kalman", r"prediction: unknown 'kalman'; known: \['recorded', 'constant_velocity', 'social_force', 'detected_social_force'\]"),
])
def test_bad_settings_are_refused_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        ForesightConfig(**{field: value})


def test_the_discs_cover_the_footprint_and_reach_little_beyond_its_sides():
    centres, radius = _cover_discs(-0.2, 0.25, -0.2, 0.2, count=3)
    xs, ys = torch.meshgrid(torch.linspace(-0.2, 0.25, 46, dtype=torch.float64),
                            torch.linspace(-0.2, 0.2, 41, dtype=torch.float64), indexing="ij")
    points = torch.stack([xs, ys], -1).reshape(-1, 2)
    assert bool(((points[:, None] - centres).norm(dim=-1).min(dim=1).values <= radius + 1e-12).all())
    assert radius - 0.2 < 0.015  # at most 1.5 cm beyond the sides of the Turtlebot3's 0.4 m


def test_the_clearance_field_never_exceeds_the_distance_to_a_wall_or_an_obstacle():
    spec = _room([{"name": "pillar", "type": "cylinder", "center": [3.0, 2.0], "radius": 0.3, "height": 1.0}])
    field = _clearance_fields([spec], resolution=0.025)
    points = torch.rand(1, 4000, 2, generator=torch.Generator().manual_seed(0), dtype=torch.float64) \
        * torch.tensor([6.0, 4.0], dtype=torch.float64)
    x, y = points[0, :, 0], points[0, :, 1]
    true = torch.minimum(torch.minimum(x, 6 - x), torch.minimum(y, 4 - y))
    true = torch.minimum(true, (points[0] - torch.tensor([3.0, 2.0], dtype=torch.float64)).norm(dim=-1) - 0.3)
    got = field(points)[0]
    free = true > 0
    assert bool((got[free] <= true[free] + 1e-9).all())
    assert float((true[free] - got[free]).max()) < 0.06  # a lower bound, within about two cells


def _box_corners(centre, yaw, half):
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * half
    return centre + local @ np.array([[c, s], [-s, c]])


def _segment_distance(p, a, b):
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def _inside(p, poly):
    signs = [np.cross(poly[(i + 1) % 4] - poly[i], p - poly[i]) for i in range(4)]
    return all(v >= 0 for v in signs) or all(v <= 0 for v in signs)


def _crosses(a, b, c, d):
    def orient(p, q, r):
        return np.sign(np.cross(q - p, r - p))
    return orient(a, b, c) != orient(a, b, d) and orient(c, d, a) != orient(c, d, b)


def _rect_distance(p, q):
    """The distance between two convex quadrilaterals (0 when they overlap)."""
    if _inside(p[0], q) or _inside(q[0], p):
        return 0.0
    best = math.inf
    for i in range(4):
        a, b = p[i], p[(i + 1) % 4]
        for j in range(4):
            c, d = q[j], q[(j + 1) % 4]
            if _crosses(a, b, c, d):
                return 0.0
            best = min(best, _segment_distance(a, c, d), _segment_distance(b, c, d),
                       _segment_distance(c, a, b), _segment_distance(d, a, b))
    return best


def test_the_footprint_check_holds_every_walker_box_within_the_margin_and_none_far_beyond():
    """The separating-axis test against each walker's box grown by the margin, checked against the
    exact distance between the two boxes: a hit whenever closer than the margin, never beyond
    the grown box's corners (the margin times sqrt 2)."""
    env = make_env(map="t0s", num_envs=1, seed=0, use_depth_camera=False)
    margin, horizon = 0.1, 4
    g = torch.Generator().manual_seed(1)
    cases = 64
    walker = torch.rand(horizon + 1, 1, 1, 2, generator=g, dtype=torch.float64) * 1.4 - 0.7
    walker_yaw = torch.rand(horizon + 1, 1, 1, generator=g, dtype=torch.float64) * 2 * math.pi
    half = torch.tensor([[0.2, 0.12]], dtype=torch.float64)
    future = WalkerFuture(positions=walker, yaw=walker_yaw, active=torch.ones(horizon + 1, 1, 1, dtype=torch.bool))
    planner = ForesightPlanner(env, future, config=ForesightConfig(horizon=horizon, piece=2, margin=margin))
    planner.near = -1.0  # the footprint alone
    planner.half_size = half  # a walker longer than wide, so that its heading matters
    poses = torch.cat([torch.rand(1, cases, horizon, 2, generator=g, dtype=torch.float64) * 0.4 - 0.2,
                       torch.rand(1, cases, horizon, 1, generator=g, dtype=torch.float64) * 2 * math.pi], dim=-1)
    hit = planner._walker_failures(poses[..., :2], poses, future.window(1, horizon))[0]  # [K, H]
    (x0, x1), (y0, y1) = planner.footprint
    checked = 0
    for k in range(cases):
        for h in range(horizon):
            x, y, yaw = poses[0, k, h].tolist()
            c, s = math.cos(yaw), math.sin(yaw)
            centre = np.array([x, y]) + np.array([[c, -s], [s, c]]) @ np.array([(x0 + x1) / 2, (y0 + y1) / 2])
            robot = _box_corners(centre, yaw, np.array([(x1 - x0) / 2, (y1 - y0) / 2]))
            box = _box_corners(walker[h + 1, 0, 0].numpy(), float(walker_yaw[h + 1, 0, 0]), half[0].numpy())
            d = _rect_distance(robot, box)
            if d < margin - 1e-6:
                assert bool(hit[k, h]), (k, h, d)
                checked += 1
            elif d > margin * math.sqrt(2) + 1e-6:
                assert not bool(hit[k, h]), (k, h, d)
                checked += 1
    assert checked > cases * horizon * 0.8


def test_two_envs_of_one_seed_share_the_walkers_future_and_another_seed_is_refused():
    def env(seed):
        return make_env(map="t0d", num_envs=2, seed=seed, max_steps=100, use_depth_camera=False)

    a, b = record_walker_future(env(4), steps=30), record_walker_future(env(4), steps=30)
    assert torch.equal(a.positions, b.positions) and torch.equal(a.active, b.active)
    assert float((a.positions[-1] - a.positions[0]).abs().max()) > 0.1  # the walkers walk
    with pytest.raises(ValueError, match="not where the recorded future has them"):
        foresight_episodes(env(5), env(4), config=ForesightConfig(samples=16, mutations=4))


def test_foresight_wins_and_the_oracle_wins_every_episode_it_wins_no_later():
    """The lower bound drives the real robot: it meets the evaluation's starts, goals and walkers,
    and every episode it wins the upper bound wins, no later."""
    def env():
        return make_env(map="t0d", num_envs=3, seed=3, max_steps=200, use_depth_camera=False)

    config = ForesightConfig(samples=64, mutations=16)
    foresight = foresight_episodes(env(), env(), config=config)
    oracle = oracle_episodes(env())
    assert [e.positions[0] for e in foresight][0] == pytest.approx(oracle[0].positions[0], abs=1e-5)
    assert [e.goal for e in foresight] == [e.goal for e in oracle]
    assert sum(e.success for e in foresight) >= 2
    for f, o in zip(foresight, oracle):
        if f.success:
            assert o.success and o.steps <= f.steps, (f, o)


def test_constant_velocity_carries_each_walker_on_and_needs_no_future():
    from tensordict import TensorDict

    env = make_env(map="t0d", num_envs=1, seed=0, use_depth_camera=False)
    config = ForesightConfig(horizon=4, piece=2, prediction="constant_velocity")
    future = record_walker_future(make_env(map="t0d", num_envs=1, seed=0, max_steps=10, use_depth_camera=False), steps=5)
    with pytest.raises(ValueError, match="reads the walkers' present state; give no future"):
        ForesightPlanner(env, future, config=config)
    with pytest.raises(ValueError, match="prediction='recorded' needs the walkers' future"):
        ForesightPlanner(env)
    planner = ForesightPlanner(env, config=config)
    peds = torch.tensor([[[1.0, 2.0, 0.5, -1.0], [0.0, 0.0, 0.0, 0.0]]])
    td = TensorDict({"pedestrians": peds, "pedestrians_active": torch.tensor([[True, False]])}, batch_size=[1])
    pos, yaw, active = planner._expected_walkers(td)
    dt = env.config.action_duration
    assert pos.shape == (1, 4, 2, 2) and active.shape == (1, 4, 2)
    expected = torch.tensor([[1.0 + 0.5 * dt * k, 2.0 - dt * k] for k in range(1, 5)], dtype=torch.float64)
    assert torch.allclose(pos[0, :, 0], expected)
    assert yaw[0, :, 0].tolist() == pytest.approx([math.atan2(-1.0, 0.5)] * 4)
    assert active[0, :, 0].all() and not active[0, :, 1].any()


@pytest.mark.parametrize("policy, prediction", [("foresight_cv", "constant_velocity"),
                                                ("foresight_social", "social_force"),
                                                ("foresight_detected", "detected_social_force")])
def test_tentarl_eval_runs_the_present_state_planners_on_walkers_that_react(tmp_path, policy, prediction):
    """Without foresight, walkers that react are fine: the planner reads their present state
    (``policy=foresight`` refuses them: tests/test_oracle.py)."""
    evaluate([f"policy={policy}", "maps=[t0d]", "episodes=2", "max_steps=150", "plots=false",
              "env.pedestrians_react_to_robot=true", f"output_dir={tmp_path / 'run'}"])
    rows = json.loads((tmp_path / "run" / "results.json").read_text())["rows"]
    assert rows[0]["policy"] == policy
    assert json.loads((tmp_path / "run" / "config.json").read_text())["planner_config"]["prediction"] == prediction


def test_tentarl_eval_takes_foresight_settings_a_label_and_refuses_unknown_ones(tmp_path, capsys):
    out = tmp_path / "short"
    evaluate(["policy=foresight", "foresight.horizon=8", "foresight.samples=32", "label=short_horizon", "maps=[t0s]",
              "episodes=1", "max_steps=120", "plots=false", f"output_dir={out}"])
    config = json.loads((out / "config.json").read_text())
    assert config["planner_config"]["horizon"] == 8 and config["planner_config"]["prediction"] == "recorded"
    assert config["planner"] is None  # the planner group drives nothing here
    assert json.loads((out / "results.json").read_text())["rows"][0]["policy"] == "short_horizon"
    for bad, message in [("foresight.horizn=8", "unknown setting 'horizn'"),
                         ("foresight.prediction=recorded", "foresight.prediction is set by the policy"),
                         ("foresight.piece=3", r"piece (3) must divide horizon (20)")]:
        with pytest.raises(SystemExit) as info:
            evaluate(["policy=foresight", bad, "maps=[t0s]"])
        assert info.value.code == 2
        assert message in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        evaluate(["policy=dwa", "foresight.horizon=8", "maps=[t0s]"])
    assert info.value.code == 2 and "not policy='dwa'" in capsys.readouterr().err
