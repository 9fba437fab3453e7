"""The oracle upper bound (tentarl.evaluation.oracle): its grid growth, walkers that block or leave
a gap, agreement with real episodes, and its entry through tentarl-eval."""

from __future__ import annotations

import json
import math

import pytest
import torch

from tentarl.envs import make_env
from tentarl.evaluation import evaluate_maps, resolve_policy
from tentarl.evaluation.cli import evaluate
from tentarl.evaluation.oracle import OracleRobot, SpaceTimeReach, grow, oracle_episodes, step_half_widths
from tentarl.sim.maps import map_from_dict

ROBOT = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25)


def _room():
    """A walled 6 x 4 m room, start (1, 2) and goal (5, 2)."""
    return map_from_dict({
        "name": "room", "bounds": [[0, 6], [0, 4]],
        "start_regions": [{"x": [1, 1], "y": [2, 2]}], "goal_regions": [{"x": [5, 5], "y": [2, 2]}],
        "walls": [{"name": "south", "center": [3, -0.1], "size": [6.4, 0.2, 1]},
                  {"name": "north", "center": [3, 4.1], "size": [6.4, 0.2, 1]},
                  {"name": "west", "center": [-0.1, 2], "size": [0.2, 4.4, 1]},
                  {"name": "east", "center": [6.1, 2], "size": [0.2, 4.4, 1]}],
        "obstacles": [], "pedestrians": [],
    })


def test_grow_is_the_dilation_by_the_cells_one_action_can_reach():
    cells = torch.rand(2, 30, 23, generator=torch.Generator().manual_seed(0)) < 0.02
    for k in (1, 2, 3, 4):
        half = step_half_widths(k)
        m = len(half) - 1
        kernel = torch.zeros(1, 1, 2 * m + 1, 2 * m + 1)
        for i in range(-m, m + 1):
            for j in range(-m, m + 1):
                # the squares of cells (0, 0) and (i, j) are within k cell sizes of each other
                kernel[0, 0, i + m, j + m] = float(max(abs(i) - 1, 0) ** 2 + max(abs(j) - 1, 0) ** 2 <= k * k)
        expected = torch.nn.functional.conv2d(cells[:, None].float(), kernel, padding=m)[:, 0] > 0.5
        assert torch.equal(grow(cells, half), expected), k
    with pytest.raises(ValueError, match=r"half_widths must not increase, got \[1, 2\]"):
        grow(cells, [1, 2])


def test_in_an_empty_room_the_oracle_is_no_slower_than_the_robot_driving_straight():
    room = _room()
    reach = SpaceTimeReach(room, torch.tensor([[1.0, 2.0]]), torch.tensor([[5.0, 2.0]]), robot=ROBOT)
    none, inactive = torch.zeros(1, 0, 2), torch.zeros(1, 0, dtype=torch.bool)
    for _ in range(100):
        reach.advance(none, inactive)
    straight = math.ceil((4.0 - 0.25) / (0.5 * 0.15))  # 50 actions at full speed
    arrival = int(reach.arrival[0])
    # an upper bound, and not a loose one: the grid lets it gain at most a cell per action
    k = ROBOT.cells_per_step
    assert straight * k / (k + 1) - 1 <= arrival <= straight
    with pytest.raises(ValueError, match=r"walkers must be \[1, P, 2\] with active \[1, P\], got \(2, 0, 2\)"):
        reach.advance(torch.zeros(2, 0, 2), torch.zeros(2, 0, dtype=torch.bool))


def _sweep(reach: SpaceTimeReach, active: torch.Tensor) -> None:
    """A line of walkers across the room, 0.5 m apart, walking from x = 5.8 to x = 0.2 at 1 m/s."""
    ys = torch.arange(0.25, 4.0, 0.5)
    for t in range(100):
        x = max(5.8 - 1.0 * 0.15 * t, 0.2)
        walkers = torch.stack([torch.full_like(ys, x), ys], -1)[None]
        reach.advance(walkers, active)


def test_a_line_of_walkers_sweeping_the_room_leaves_the_oracle_nowhere_to_be():
    room = _room()
    starts, goals = torch.tensor([[1.0, 2.0]]), torch.tensor([[5.0, 2.0]])
    walled = SpaceTimeReach(room, starts, goals, robot=ROBOT)
    _sweep(walled, torch.ones(1, 8, dtype=torch.bool))
    assert int(walled.arrival[0]) == -1 and int(walled.emptied[0]) > 0
    # one walker inactive (y = 1.75): a gap of 1 m, wider than the 0.7 m the two beside it take
    gap = SpaceTimeReach(room, starts, goals, robot=ROBOT)
    active = torch.ones(1, 8, dtype=torch.bool)
    active[0, 3] = False
    _sweep(gap, active)
    assert int(gap.arrival[0]) > 0 and int(gap.emptied[0]) == -1


def test_growing_only_the_box_around_the_reachable_cells_is_growing_the_whole_grid():
    """advance works in a window around the undecided episodes' cells; the whole grid, step by
    step, gives the same cells, arrivals and emptyings (one episode arrives early, one is swept)."""
    room = _room()
    starts = torch.tensor([[4.6, 2.0], [1.0, 2.0], [1.0, 0.6]])
    goals = torch.tensor([[5.0, 2.0], [5.0, 2.0], [5.0, 3.4]])
    reach = SpaceTimeReach(room, starts, goals, robot=ROBOT)
    whole = SpaceTimeReach(room, starts, goals, robot=ROBOT)
    ys = torch.arange(0.25, 4.0, 0.5)
    active = torch.ones(3, 8, dtype=torch.bool)
    active[2, 0] = False  # a gap along the south wall for the third episode
    for t in range(60):
        x = max(5.8 - 0.15 * t, 0.2)
        walkers = torch.stack([torch.full_like(ys, x), ys], -1)[None].expand(3, -1, -1)
        reach.advance(walkers, active)
        whole.advance(walkers, active, window=False)
        assert torch.equal(reach.reach, whole.reach), t
    assert torch.equal(reach.arrival, whole.arrival) and torch.equal(reach.emptied, whole.emptied)
    assert int(reach.arrival[0]) > 0 and int(reach.emptied[1]) > 0 and int(reach.arrival[2]) > 0


def test_every_episode_dwa_wins_the_oracle_wins_no_later():
    """The oracle meets the starts, goals and walkers of the evaluation, and bounds it from above."""
    map_name = "corridor/1000001@0.25"
    dwa = evaluate_maps(resolve_policy("dwa"), [map_name], episodes=6, seed=3, max_steps=250)[map_name]
    oracle = evaluate_maps(resolve_policy("oracle"), [map_name], episodes=6, seed=3, max_steps=250)[map_name]
    assert [e.positions[0] for e in oracle] == [e.positions[0] for e in dwa]
    assert [e.goal for e in oracle] == [e.goal for e in dwa]
    assert any(e.success for e in dwa)
    for d, o in zip(dwa, oracle):
        if d.success:
            assert o.success and o.steps <= d.steps, (d, o)


def test_walkers_that_react_to_the_robot_are_refused():
    env = make_env(map="t0d", num_envs=1, use_depth_camera=False, pedestrians_react_to_robot=True)
    with pytest.raises(ValueError, match="got env.pedestrians_react_to_robot=true"):
        oracle_episodes(env)
    with pytest.raises(ValueError, match="the oracle is no policy"):
        resolve_policy("oracle").make_policy(env)


def test_tentarl_eval_runs_the_oracle_and_refuses_reacting_walkers(tmp_path, capsys):
    out = tmp_path / "oracle"
    evaluate(["policy=oracle", "maps=[t0d]", "episodes=2", "max_steps=200", "plots=false", f"output_dir={out}"])
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert rows[0]["policy"] == "oracle" and rows[0]["success_rate"] == 1.0
    with pytest.raises(SystemExit) as info:
        evaluate(["policy=oracle", "maps=[t0d]", "env.pedestrians_react_to_robot=true"])
    assert info.value.code == 2
    assert "env.pedestrians_react_to_robot=true" in capsys.readouterr().err
