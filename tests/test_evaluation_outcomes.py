"""Evaluation outcomes through tentarl-eval's own code path, with a scripted policy and maps.

The policy is a real checkpoint in tentarl-train's format whose network always prefers the
fastest straight-ahead primitive (v = 0.5 m/s, w = 0): its output layer is zero but for the bias.
Three maps, each a 12 x 3 m corridor with the robot starting at the origin facing +x:

- ``go``: the goal 1 m ahead -> success;
- ``wall``: a block whose face is 1 m ahead (the goal behind it) -> failure by contact;
- ``far``: the goal 10 m ahead, 20 steps allowed -> timeout.

Hand values: the drive accelerates at its limit a = 2.5 m/s^2 to v = 0.5 m/s, so after n steps
of dt = 0.15 s the robot is at x(n) = v dt n - v^2 / (2 a) = 0.075 n - 0.05 m (the velocity
tracking's 20 ms time constant adds under 2 mm of lag, hence the 5 mm tolerance). The goal
counts within 0.25 m, so ``go`` succeeds at the first n with x(n) > 0.75 (n = 11) and its SPL
is 0.75 / x(11); the turtlebot's body reaches 0.25 m ahead of its centre, so the block (face
at x = 1.0) is touched at the first n with x(n) >= 0.75 (n = 11), where the block holds it at
x = 0.75; ``far`` ends after its 20 steps at x(20) = 1.45 m. Failures and timeouts have SPL 0.
"""

from __future__ import annotations

import json
import math

import pytest
import torch
import yaml

from tentarl.envs import make_env
from tentarl.evaluation.cli import evaluate
from tentarl.models import PolicySpec
from tentarl.training.config import recipe_config

V, A, DT, TOL, FRONT = 0.5, 2.5, 0.15, 0.25, 0.25


def x_after(n: int) -> float:
    """Distance driven after ``n`` steps from standstill (acceleration limit, then cruise)."""
    t = n * DT
    t_acc = V / A
    return 0.5 * A * t * t if t <= t_acc else V * t - V * V / (2 * A)


def first_step(condition) -> int:
    return next(n for n in range(1, 1000) if condition(x_after(n)))


def _wall(name, cx, cy, sx, sy):
    return {"name": name, "kind": "wall", "center": [cx, cy], "size": [sx, sy, 1.0], "yaw": 0.0}


def _corridor(name, goal, obstacles=()):
    return {
        "name": name, "bounds": [[-1.0, 11.0], [-1.5, 1.5]], "clearance": 0.3, "start_yaw": 0.0,
        "start_regions": [{"x": [0.0, 0.0], "y": [0.0, 0.0]}],
        "goal_regions": [{"x": [goal, goal], "y": [0.0, 0.0]}],
        "walls": [_wall("south", 5.0, -1.6, 12.4, 0.2), _wall("north", 5.0, 1.6, 12.4, 0.2),
                  _wall("west", -1.1, 0.0, 0.2, 3.4), _wall("east", 11.1, 0.0, 0.2, 3.4)],
        "obstacles": list(obstacles), "pedestrians": [],
    }


MAPS = {
    "go": _corridor("go", 1.0),
    "wall": _corridor("wall", 3.0, [{"type": "box", "name": "block", "kind": "BOX1", "center": [1.1, 0.0],
                                     "size": [0.2, 1.6, 1.0], "yaw": 0.0}]),
    "far": _corridor("far", 10.0),
}


@pytest.fixture(scope="module")
def scripted_checkpoint(tmp_path_factory):
    """The always-straight-ahead policy as a tentarl-train checkpoint."""
    folder = tmp_path_factory.mktemp("scripted")
    go = folder / "go.yaml"
    go.write_text(yaml.safe_dump(MAPS["go"], sort_keys=False))
    cfg = recipe_config("laser_fc")
    env = make_env(map=str(go), num_envs=1, seed=0, recipe=cfg)
    spec = PolicySpec.from_env(env, cfg)
    actions = env.base_env.primitives.actions
    env.close()
    fast = int(torch.argmax(actions[:, 0] - 10 * actions[:, 1].abs()))
    assert actions[fast].tolist() == [V, 0.0]
    net = spec.make_policy_net()
    head = [m for m in net.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        head.weight.zero_()
        head.bias.fill_(-10.0)
        head.bias[fast] = 10.0
    torch.save({"policy": net.state_dict(), "policy_spec": spec.to_plain()}, folder / "checkpoint.pt")
    return folder / "checkpoint.pt"


def _evaluate(checkpoint, maps, folder, *, max_steps):
    """tentarl-eval of ``checkpoint`` on the map dicts ``maps``: {name: (row, episodes)}."""
    paths = {}
    for name, data in maps.items():
        paths[name] = folder / f"{name}.yaml"
        paths[name].write_text(yaml.safe_dump(data, sort_keys=False))
    out = folder / "eval"
    result = evaluate([f"policy={checkpoint}", f"maps=[{','.join(str(p) for p in paths.values())}]",
                       "episodes=2", f"max_steps={max_steps}", f"output_dir={out}", "plots=false"])
    rows = {r["map"]: r for r in result["rows"]}
    episodes = json.loads((out / "episodes.json").read_text())
    return {name: (rows[str(p)], episodes[str(p)]) for name, p in paths.items()}


@pytest.fixture(scope="module")
def evaluation(scripted_checkpoint, tmp_path_factory):
    return _evaluate(scripted_checkpoint, MAPS, tmp_path_factory.mktemp("maps"), max_steps=20)


def _check_straight(logs, x_end, steps):
    for e in logs:
        assert e["steps"] == steps and len(e["positions"]) == steps + 1
        xs = [p[0] for p in e["positions"]]
        assert xs[0] == pytest.approx(0.0, abs=1e-6)
        assert all(abs(p[1]) < 1e-3 for p in e["positions"])       # straight ahead
        assert xs[-1] == pytest.approx(x_end, abs=5e-3)
        assert e["path_length"] == pytest.approx(xs[-1], abs=1e-3)  # path = the straight distance


def test_the_scripted_policy_reaches_the_goal(evaluation):
    row, logs = evaluation["go"]
    steps = first_step(lambda x: 1.0 - x < TOL)
    assert steps == 11
    _check_straight(logs, x_after(steps), steps)
    assert all(e["outcome"] == "success" and e["causes"] == [] for e in logs)
    # the previous position was still outside the goal tolerance
    assert all(1.0 - e["positions"][-2][0] >= TOL for e in logs)
    assert (row["success_rate"], row["failure_rate"], row["timeout_rate"]) == (1.0, 0.0, 0.0)
    shortest = 1.0 - TOL
    assert all(e["shortest_path"] == pytest.approx(shortest, abs=0.02) for e in logs)
    assert row["spl"] == pytest.approx(shortest / x_after(steps), abs=0.02)
    assert row["time_to_goal"] == pytest.approx(steps * DT)
    assert row["path_length"] == pytest.approx(x_after(steps), abs=5e-3)


def test_the_scripted_policy_hits_the_block(evaluation):
    row, logs = evaluation["wall"]
    steps = first_step(lambda x: x + FRONT >= 1.0)
    assert steps == 11
    _check_straight(logs, 1.0 - FRONT, steps)  # held by the block, short of x(11) = 0.775
    assert all(e["outcome"] == "failure" and "contact" in e["causes"] and "pedestrian" not in e["causes"]
               for e in logs)
    assert (row["success_rate"], row["failure_rate"], row["timeout_rate"]) == (0.0, 1.0, 0.0)
    assert (row["contact_rate"], row["pedestrian_rate"]) == (1.0, 0.0)
    assert row["spl"] == 0.0 and math.isnan(row["time_to_goal"])


def test_the_scripted_policy_times_out(evaluation):
    row, logs = evaluation["far"]
    _check_straight(logs, x_after(20), 20)
    assert all(e["outcome"] == "timeout" and e["causes"] == [] for e in logs)
    assert all(math.hypot(10.0 - e["positions"][-1][0], e["positions"][-1][1]) > TOL for e in logs)
    assert (row["success_rate"], row["failure_rate"], row["timeout_rate"]) == (0.0, 0.0, 1.0)
    assert row["spl"] == 0.0


def _with_walker(name, start_x, waypoint_x, speed):
    data = _corridor(name, 10.0)
    data["pedestrians"] = [{"name": "walker", "start": [start_x, 0.0], "waypoints": [[waypoint_x, 0.0]],
                            "waypoint_radius": 0.3, "speed_mean": speed, "speed_std": 0.0}]
    return data


def test_who_closed_in_at_a_pedestrian_failure(scripted_checkpoint, tmp_path):
    """The scripted policy drives straight ahead at 0.5 m/s. ``head_on``: a walker comes the
    other way, both close in, so the robot is not walked into. ``from_behind``: a faster walker
    catches up from behind; the robot moves away from them (closing speed -0.5) and the walker
    closes in: walked into."""
    maps = {"head_on": _with_walker("head_on", 4.0, -0.9, 0.8),
            "from_behind": _with_walker("from_behind", -0.8, 10.5, 1.6)}
    result = _evaluate(scripted_checkpoint, maps, tmp_path, max_steps=40)
    for name, robot_closing, walker_min, walked_into, behind in (("head_on", V, 0.3, 0.0, False),
                                                                 ("from_behind", -V, 1.0, 1.0, True)):
        row, episodes = result[name]
        for e in episodes:
            assert e["outcome"] == "failure" and "pedestrian" in e["causes"]
            robot, walker = e["pedestrian_closing"]
            assert robot == pytest.approx(robot_closing, abs=1e-3) and walker > walker_min
            # the walker walks the robot's line: dead ahead (0) or dead behind (+-pi)
            assert abs(e["pedestrian_bearing"]) == pytest.approx(math.pi if behind else 0.0, abs=0.05)
        assert (row["pedestrian_rate"], row["walked_into_rate"], row["from_behind_rate"]) == (1.0, walked_into,
                                                                                              float(behind))
