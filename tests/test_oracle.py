"""The oracle upper bound (tentarl.evaluation.oracle): its grid growth, walkers that block or leave
a gap, agreement with real episodes, and its entry through tentarl-eval."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
import torch

from tentarl.envs import make_env
from tentarl.evaluation import evaluate_maps, resolve_policy
from tentarl.evaluation.cli import evaluate
from tentarl.evaluation.oracle import (
    OracleRobot,
    SpaceTimeReach,
    UnicycleReach,
    grow,
    heading_kernels,
    oracle_episodes,
    step_half_widths,
)
from tentarl.sim.maps import map_from_dict

ROBOT = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25)
UNICYCLE = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25, turn_rate=2.0)


def _room(obstacles=()):
    """A walled 6 x 4 m room, start (1, 2) and goal (5, 2), with ``obstacles`` (map YAML entries)."""
    return map_from_dict({
        "name": "room", "bounds": [[0, 6], [0, 4]],
        "start_regions": [{"x": [1, 1], "y": [2, 2]}], "goal_regions": [{"x": [5, 5], "y": [2, 2]}],
        "walls": [{"name": "south", "center": [3, -0.1], "size": [6.4, 0.2, 1]},
                  {"name": "north", "center": [3, 4.1], "size": [6.4, 0.2, 1]},
                  {"name": "west", "center": [-0.1, 2], "size": [0.2, 4.4, 1]},
                  {"name": "east", "center": [6.1, 2], "size": [0.2, 4.4, 1]}],
        "obstacles": list(obstacles), "pedestrians": [],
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


def test_heading_kernels_hold_every_move_of_the_cone_and_nothing_behind():
    gen = torch.Generator().manual_seed(0)
    for k in (2, 4):
        robot = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25,
                            cells_per_step=k, turn_rate=2.0)
        kernels = heading_kernels(robot).flip(2, 3)[:, 0]  # [H, 2m+1, 2m+1], indexed by the reached cell's offset
        m = k + 1
        for b in range(robot.heading_bins):
            heading = b * robot.heading_step
            # random moves of the cone from random points of cell (0, 0), in cell units
            p = torch.rand(20000, 2, generator=gen) - 0.5
            phi = heading + (torch.rand(20000, generator=gen) * 2 - 1) * robot.half_cone
            r = torch.rand(20000, generator=gen) * k
            q = p + torch.stack([r * torch.cos(phi), r * torch.sin(phi)], -1)
            cell = torch.floor(q + 0.5).long()
            assert bool(kernels[b, cell[:, 0] + m, cell[:, 1] + m].all()), (k, b)  # every move lands in the kernel
            # no cell whose every point lies behind the heading (the zero move keeps a point in its cell)
            i, j = torch.meshgrid(torch.arange(-m, m + 1), torch.arange(-m, m + 1), indexing="ij")
            ahead = i * math.cos(heading) + j * math.sin(heading)
            behind = ahead < -math.sqrt(2) + 1e-6  # its square and cell (0, 0)'s touch only behind the heading
            assert not bool(kernels[b][behind].any()), (k, b)
            # the cell just behind along -x: reached exactly when some direction of the cone has a -x part
            cone = heading + torch.linspace(-robot.half_cone, robot.half_cone, 1001, dtype=torch.float64)
            assert int(kernels[b][(i == -1) & (j == 0)].sum()) == int(bool((torch.cos(cone) < -1e-9).any())), (k, b)
        # never more than the any-direction robot's step
        half = step_half_widths(k)
        any_step = torch.zeros(2 * m + 1, 2 * m + 1, dtype=torch.bool)
        for jj, w in enumerate(half):
            any_step[m - w:m + w + 1, m - jj] = any_step[m - w:m + w + 1, m + jj] = True
        assert not bool((kernels.bool() & ~any_step).any()), k
    with pytest.raises(ValueError, match="arc_pieces must be an odd int >= 1, got 4"):
        heading_kernels(UNICYCLE, arc_pieces=4)


def test_the_unicycle_facing_the_goal_arrives_as_the_robot_driving_straight():
    room = _room()
    starts, goals = torch.tensor([[1.0, 2.0]] * 2), torch.tensor([[5.0, 2.0]] * 2)
    reach = UnicycleReach(room, starts, goals, headings=torch.tensor([0.0, math.pi]), robot=UNICYCLE)
    relaxed = SpaceTimeReach(room, starts, goals, robot=ROBOT)
    none, inactive = torch.zeros(2, 0, 2), torch.zeros(2, 0, dtype=torch.bool)
    for _ in range(100):
        reach.advance(none, inactive)
        relaxed.advance(none, inactive)
    straight = math.ceil((4.0 - 0.25) / (0.5 * 0.15))  # 50 actions at full speed
    facing, away = reach.arrival.tolist()
    assert facing == straight  # along a grid axis the cells gain nothing on the robot
    assert away >= straight + 5  # turning round costs it at least 5 actions (the robot: 10.5 at 2 rad/s)
    assert int(relaxed.arrival[0]) < facing  # the any-direction robot's rounding makes it faster
    with pytest.raises(ValueError, match=r"headings must be \[2\], got \(1,\)"):
        UnicycleReach(room, starts, goals, headings=torch.zeros(1), robot=UNICYCLE)
    with pytest.raises(ValueError, match="UnicycleReach needs a robot with a turn_rate"):
        UnicycleReach(room, starts, goals, headings=torch.zeros(2), robot=ROBOT)


def _niche_corridor():
    """A 1 m corridor (y 1.5-2.5) along x 0-6 with a 0.8 m niche in its south wall at x 0.6-1.4."""
    def wall(name, x0, x1, y0, y1):
        return {"name": name, "center": [(x0 + x1) / 2, (y0 + y1) / 2], "size": [x1 - x0, y1 - y0, 1]}

    return map_from_dict({
        "name": "niche", "bounds": [[-0.2, 6.2], [0.3, 2.7]],
        "start_regions": [{"x": [2.4, 2.4], "y": [2, 2]}], "goal_regions": [{"x": [5.5, 5.5], "y": [2, 2]}],
        "walls": [wall("north", -0.2, 6.2, 2.5, 2.7), wall("west", -0.2, 0.0, 0.3, 2.7),
                  wall("east", 6.0, 6.2, 0.3, 2.7), wall("south_a", -0.2, 0.6, 1.3, 1.5),
                  wall("south_b", 1.4, 6.2, 1.3, 1.5), wall("niche_w", 0.4, 0.6, 0.3, 1.5),
                  wall("niche_e", 1.4, 1.6, 0.3, 1.5), wall("niche_s", 0.4, 1.6, 0.3, 0.5)],
        "obstacles": [], "pedestrians": [], "pedestrian_size": [0.6, 0.6, 1.7],
    })


def test_a_walker_met_head_on_is_escaped_backwards_only_by_the_any_direction_robot():
    """A walker fills the corridor and walks at the robot; the niche 1.3 m behind it is the only
    way out. The any-direction robot backs into it; the unicycle makes it facing the niche, and
    facing the walker it is caught while it turns round. At every step the unicycle's cells lie
    inside the any-direction robot's."""
    spec = _niche_corridor()
    starts, goals = torch.tensor([[2.4, 2.0]] * 2), torch.tensor([[5.5, 2.0]] * 2)
    relaxed = SpaceTimeReach(spec, starts, goals, robot=ROBOT)
    reach = UnicycleReach(spec, starts, goals, headings=torch.tensor([0.0, math.pi]), robot=UNICYCLE)
    active = torch.ones(2, 1, dtype=torch.bool)
    for t in range(120):
        walker = torch.tensor([[[4.2 - 1.0 * 0.15 * (t + 1), 2.0]]]).expand(2, -1, -1)  # 1 m/s towards the robot
        relaxed.advance(walker, active)
        reach.advance(walker, active)
        live = relaxed.undecided  # a decided episode's cells are dropped
        assert not bool((reach.reach[live] & ~relaxed.reach[live]).any()), t
    assert (relaxed.arrival > 0).all() and (relaxed.emptied == -1).all()
    facing_walker, facing_niche = reach.arrival.tolist()
    assert facing_walker == -1 and int(reach.emptied[0]) > 0
    assert facing_niche > int(relaxed.arrival[1])


def test_the_unicycle_grown_in_its_window_is_grown_on_the_whole_grid():
    room = _room()
    starts = torch.tensor([[4.6, 2.0], [1.0, 2.0], [1.0, 0.6]])
    goals = torch.tensor([[5.0, 2.0], [5.0, 2.0], [5.0, 3.4]])
    headings = torch.tensor([0.0, math.pi / 2, -math.pi])
    coarse = dataclasses.replace(UNICYCLE, cells_per_step=2)  # the same code, a quarter of the cells
    reach = UnicycleReach(room, starts, goals, headings=headings, robot=coarse)
    whole = UnicycleReach(room, starts, goals, headings=headings, robot=coarse)
    ys = torch.arange(0.25, 4.0, 0.5)
    active = torch.ones(3, 8, dtype=torch.bool)
    active[2, 0] = False
    for t in range(60):
        x = max(5.8 - 0.15 * t, 0.2)
        walkers = torch.stack([torch.full_like(ys, x), ys], -1)[None].expand(3, -1, -1)
        reach.advance(walkers, active)
        whole.advance(walkers, active, window=False)
        assert torch.equal(reach.headed, whole.headed) and torch.equal(reach.reach, whole.reach), t
    assert torch.equal(reach.arrival, whole.arrival) and torch.equal(reach.emptied, whole.emptied)
    assert int(reach.arrival[0]) > 0 and int(reach.emptied[1]) > 0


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


@pytest.mark.parametrize("policy, world", [("oracle", "t0d"), ("foresight", "t0s")])
def test_tentarl_eval_runs_a_bound_and_refuses_reacting_walkers(policy, world, tmp_path, capsys):
    """The upper bound and the lower bound (tentarl.evaluation.foresight) through tentarl-eval."""
    out = tmp_path / policy
    evaluate([f"policy={policy}", f"maps=[{world}]", "episodes=2", "max_steps=200", "plots=false", f"output_dir={out}"])
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert rows[0]["policy"] == policy and rows[0]["success_rate"] == 1.0
    with pytest.raises(SystemExit) as info:
        evaluate([f"policy={policy}", "maps=[t0d]", "env.pedestrians_react_to_robot=true"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "need walkers that do not react" in err and policy in err and "env.pedestrians_react_to_robot=true" in err


def test_tentarl_eval_runs_the_unicycle_oracle_and_refuses_a_reversing_robot(tmp_path, capsys):
    args = ["maps=[t0d]", "episodes=2", "max_steps=200", "plots=false"]
    evaluate(["policy=oracle", *args, f"output_dir={tmp_path / 'any'}"])
    evaluate(["policy=oracle_unicycle", *args, f"output_dir={tmp_path / 'unicycle'}"])
    relaxed, unicycle = (json.loads((tmp_path / d / "results.json").read_text())["rows"][0] for d in ("any", "unicycle"))
    assert unicycle["policy"] == "oracle_unicycle" and unicycle["success_rate"] == 1.0
    assert unicycle["time_to_goal"] >= relaxed["time_to_goal"]  # the same episodes, a tighter robot
    with pytest.raises(SystemExit) as info:
        evaluate(["policy=oracle_unicycle", "robot=turtlebot3_reverse", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "robot='turtlebot3_reverse'" in err and "drives forward only" in err and "v = -0.235" in err


def test_a_relabelled_oracle_still_runs_as_its_policy(tmp_path):
    """``label=`` renames the policy in tables and files; the oracle it runs is still ``policy=``'s."""
    out = tmp_path / "upper"
    evaluate(["policy=oracle_unicycle", "label=upper_bound", "maps=[t0d]", "episodes=1", "max_steps=100",
              "plots=false", f"output_dir={out}"])
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert rows[0]["policy"] == "upper_bound" and rows[0]["episodes"] == 1
