"""Pedestrians: routes followed in order, agents keep apart, wall avoidance flag, determinism, and the
forecast of their future from their present state (``PedestrianSimulator.forecast``)."""

from __future__ import annotations

import pytest
import torch

from tentarl.sim.maps import BoxObstacle, MapSpec, PedestrianGroup, Region, load_map
from tentarl.sim.pedestrians import PedestrianSimulator
from tentarl.sim.procedural import random_room
from tentarl.sim.worlds import resolve_world

DT = 0.15  # one env step


@pytest.fixture(autouse=True)
def _one_thread():
    """Small tensors: intra-op threads only add contention on a shared machine."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _run(sim: PedestrianSimulator, steps: int, record=None):
    for t in range(steps):
        sim.step(DT)
        if record is not None:
            record(t, sim)


def test_shapes_padding_and_inactive_rows():
    maps = [load_map("t1d"), load_map("t0d"), load_map("t0s")]
    sim = PedestrianSimulator(maps)
    sim.reset(torch.ones(3, dtype=torch.bool), generator=torch.Generator().manual_seed(0))
    assert sim.positions.shape == (3, 13, 2) and sim.velocities.shape == (3, 13, 2)
    assert sim.active.sum(-1).tolist() == [13, 2, 0]
    _run(sim, 10)
    assert torch.all(sim.positions[~sim.active] == 0) and torch.all(sim.velocities[~sim.active] == 0)
    assert torch.isfinite(sim.state).all()
    assert sim.state.shape == (3, 13, 4)


def test_route_followed_in_order_within_bounded_time():
    """T2(D) agent 4 circles q2 -> q3 -> q4 -> q1: each waypoint disc is entered in that order, a
    lap (about 26 m at ~0.4 m/s) within 120 s."""
    spec = load_map("t2d")
    sim = PedestrianSimulator([spec])
    sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
    agent = 3
    route = spec.pedestrians[agent].waypoints
    visits: list[int] = []
    prev = int(sim.waypoint_index[0, agent])

    def record(t, s):
        nonlocal prev
        idx = int(s.waypoint_index[0, agent])
        if idx != prev:
            reached = prev
            pos = s.positions[0, agent]
            assert torch.dist(pos, torch.tensor(route[reached], dtype=pos.dtype)) < 1.0 + 0.1
            visits.append(reached)
            prev = idx

    _run(sim, int(120 / DT), record)
    assert len(visits) >= 4
    for a, b in zip(visits, visits[1:]):
        assert b == (a + 1) % len(route)


def test_back_and_forth_turns_about_a_radius_before_the_centre():
    """M2: one agent walks (5.75, -4) <-> (0, -4); it turns near x = 1 and x = 4.75 (MAPS.md)."""
    sim = PedestrianSimulator([load_map("m2")])
    sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
    xs = []
    _run(sim, int(200 / DT), lambda t, s: xs.append(float(s.positions[0, 0, 0])))
    xs = torch.tensor(xs)
    assert 0.8 < xs.min() < 1.2 and 4.5 < xs.max() <= 5.8
    assert (xs[1:] - xs[:-1] < 0).any() and (xs[1:] - xs[:-1] > 0).any()


@pytest.mark.parametrize("name", ["t1d", "t2d", "m5"])
def test_agents_keep_apart(name):
    """After the initial clusters (spawned within 0.1 m) have spread, centres stay > 0.3 m apart,
    the width of the pedestrian collision box."""
    sim = PedestrianSimulator([load_map(name)] * 2)
    sim.reset(torch.ones(2, dtype=torch.bool), generator=torch.Generator().manual_seed(3))
    _run(sim, 100)
    min_d = float("inf")

    def record(t, s):
        nonlocal min_d
        p = s.positions[0][s.active[0]]
        d = torch.cdist(p, p) + torch.eye(len(p)) * 1e9
        min_d = min(min_d, float(d.min()))

    _run(sim, 600, record)
    assert min_d > 0.3


def _wall_map(avoid: bool) -> MapSpec:
    """A 10 x 4 m room split by a wall at x = 0 (gap-free); the agent's route crosses it."""
    return MapSpec(
        name="split", bounds=((-5.0, 5.0), (-2.0, 2.0)), pedestrians_avoid_walls=avoid,
        walls=(BoxObstacle(name="outer_s", kind="wall", center=(0, -2.5), size=(12, 1, 3)),
               BoxObstacle(name="outer_n", kind="wall", center=(0, 2.5), size=(12, 1, 3)),
               BoxObstacle(name="outer_w", kind="wall", center=(-5.5, 0), size=(1, 4, 3)),
               BoxObstacle(name="outer_e", kind="wall", center=(5.5, 0), size=(1, 4, 3)),
               BoxObstacle(name="middle", kind="wall", center=(0, 0), size=(0.4, 4, 3))),
        start_regions=(Region(x=(-3, -3), y=(0, 0)),), goal_regions=(Region(x=(3, 3), y=(0, 0)),),
        pedestrians=(PedestrianGroup(name="p", start=(-3.0, 0.5), waypoints=((3.0, 0.5), (-3.0, 0.5)),
                                     waypoint_radius=0.5, speed_mean=1.0, speed_std=0.0),),
    )


def test_avoid_walls_keeps_pedestrians_inside_the_walls():
    for avoid in (True, False):
        sim = PedestrianSimulator([_wall_map(avoid)])
        sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
        xs, ys = [], []
        _run(sim, 200, lambda t, s: (xs.append(float(s.positions[0, 0, 0])), ys.append(float(s.positions[0, 0, 1]))))
        if avoid:  # blocked by the middle wall, never inside any wall footprint
            assert max(xs) < -0.2 - 0.15
            assert -2.0 + 0.15 < min(ys) and max(ys) < 2.0 - 0.15
        else:  # the authors' pedestrians: straight through the wall
            assert max(xs) > 2.0


def test_avoid_walls_none_follows_each_map():
    sim = PedestrianSimulator([_wall_map(True), _wall_map(False)])
    sim.reset(torch.ones(2, dtype=torch.bool), generator=torch.Generator().manual_seed(0))
    xmax = torch.full((2,), -10.0, dtype=torch.float64)

    def record(t, s):
        xmax.copy_(torch.maximum(xmax, s.positions[:, 0, 0]))

    _run(sim, 60, record)
    assert xmax[0] < 0 and xmax[1] > 2.0


def test_shipped_maps_pedestrians_stay_in_bounds():
    for name in ["t0d", "t1d", "t2d", "testing_lvl_10"]:
        spec = load_map(name)
        sim = PedestrianSimulator([spec])
        sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
        (xlo, xhi), (ylo, yhi) = spec.bounds
        for _ in range(300):
            sim.step(DT)
            p = sim.positions[0][sim.active[0]]
            assert (p[:, 0] > xlo).all() and (p[:, 0] < xhi).all() and (p[:, 1] > ylo).all() and (p[:, 1] < yhi).all()


def test_speeds_follow_the_map():
    sim = PedestrianSimulator([load_map("t1d")] * 20)
    sim.reset(torch.ones(20, dtype=torch.bool), generator=torch.Generator().manual_seed(0))
    _run(sim, 60)
    speed = sim.velocities.norm(dim=-1)[sim.active]
    assert speed.max() < 0.402 + 4 * 0.078
    assert 0.25 < speed.median() < 0.5


def test_deterministic_and_partial_reset():
    maps = [load_map("t2d"), load_map("t1d")]
    a, b = PedestrianSimulator(maps), PedestrianSimulator(maps)
    for s in (a, b):
        s.reset(torch.ones(2, dtype=torch.bool), generator=torch.Generator().manual_seed(5))
        _run(s, 50)
    assert torch.equal(a.positions, b.positions) and torch.equal(a.velocities, b.velocities)
    before = a.positions.clone()
    a.reset(torch.tensor([True, False]), generator=torch.Generator().manual_seed(6))
    assert torch.equal(a.positions[1], before[1])
    assert not torch.equal(a.positions[0], before[0])
    assert torch.all(a.velocities[0] == 0)


def test_random_goals_and_robot_reaction():
    spec = random_room(seed=2, size=(8.0, 6.0), num_obstacles=4, num_pedestrians=3, pedestrian_route="random_goals",
                       speed_mean=0.6, speed_std=0.0)
    sim = PedestrianSimulator([spec], react_to_robot=True)
    sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
    targets = {tuple(sim.targets[0, 0].tolist())}
    robot = torch.zeros(1, 2, dtype=torch.float64)
    for _ in range(600):
        sim.step(DT, robot_xy=robot)
        targets.add(tuple(sim.targets[0, 0].tolist()))
    assert len(targets) >= 3  # new goals drawn on arrival
    assert torch.isfinite(sim.positions).all()
    # reaction to the robot: an agent walking at a robot standing on its path is deflected
    spec2 = _wall_map(False)
    near = []
    for react in (False, True):
        s = PedestrianSimulator([spec2], react_to_robot=react)
        s.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
        r = torch.tensor([[0.0, 0.55]], dtype=torch.float64)
        d = []
        for _ in range(60):
            s.step(DT, robot_xy=r)
            d.append(float(torch.dist(s.positions[0, 0], r[0])))
        near.append(min(d))
    assert near[0] < 0.1 < 0.3 < near[1]


def test_float32_and_bad_input():
    sim = PedestrianSimulator([load_map("t0d")], dtype=torch.float32)
    sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
    sim.step(DT)
    assert sim.positions.dtype == torch.float32
    with pytest.raises(ValueError, match="mask"):
        sim.reset(torch.tensor([1]), generator=torch.Generator())
    with pytest.raises(ValueError, match="dt"):
        sim.step(0.0)
    with pytest.raises(ValueError, match="maps"):
        PedestrianSimulator([])


def test_tabulated_field_matches_the_exact_field():
    """The 5 cm grid (bilinear) reproduces the closest-point signed distance within 3 cm."""
    spec = load_map("t2d")
    sim = PedestrianSimulator([spec])
    (xlo, xhi), (ylo, yhi) = spec.bounds
    g = torch.Generator().manual_seed(0)
    x = xlo + torch.rand(1, 3000, generator=g, dtype=torch.float64) * (xhi - xlo)
    y = ylo + torch.rand(1, 3000, generator=g, dtype=torch.float64) * (yhi - ylo)
    exact, nx, ny = sim._obstacle_field(x, y)
    grid, gx, gy = sim._grid_field(x, y)
    near = exact < 2.0
    assert (exact - grid).abs()[near].max() < 0.03
    # away from the medial axis (where the nearest obstacle switches) the normals agree too
    free = near & (exact > 0.1)
    agree = ((nx - gx) ** 2 + (ny - gy) ** 2).sqrt() < 0.2
    assert agree[free].float().mean() > 0.95
    exact_sim = PedestrianSimulator([spec], field_resolution=None)
    for s in (sim, exact_sim):
        s.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(1))
        _run(s, 100)
    assert (sim.positions - exact_sim.positions).norm(dim=-1).max() < 0.5


def test_react_probability_mixes_reacting_and_non_reacting_worlds():
    """With ``react_probability=0.5`` each world's walkers either feel the robot (exactly as with
    ``react_to_robot`` always on) or do not (exactly as with it off), drawn at reset."""
    from tentarl.sim.maps import load_map
    from tentarl.sim.pedestrians import PedestrianSimulator

    maps = [load_map("t2d")] * 24  # fixed routes: no random goals, so the extra draw shifts nothing
    sims = {k: PedestrianSimulator(maps, react_to_robot=k != "off", react_probability=0.5 if k == "mixed" else 1.0)
            for k in ("on", "off", "mixed")}
    for sim in sims.values():
        sim.reset(torch.ones(24, dtype=torch.bool), generator=torch.Generator().manual_seed(7))
    robot = sims["on"].positions[:, 0, :] + torch.tensor([0.4, 0.0], dtype=torch.float64)  # beside walker 0
    for _ in range(10):
        for sim in sims.values():
            sim.step(0.15, robot_xy=robot)
    reacting = sims["mixed"].reacting.view(-1).bool()
    assert 0 < int(reacting.sum()) < 24
    assert not torch.equal(sims["on"].state, sims["off"].state)  # the robot's force matters here
    torch.testing.assert_close(sims["mixed"].state[reacting], sims["on"].state[reacting], rtol=0, atol=0)
    torch.testing.assert_close(sims["mixed"].state[~reacting], sims["off"].state[~reacting], rtol=0, atol=0)
    with pytest.raises(ValueError, match=r"react_probability: expected a number in \[0, 1\], got 1.5"):
        PedestrianSimulator(maps[:1], react_to_robot=True, react_probability=1.5)


def test_env_config_names_a_bad_react_probability():
    from tentarl.envs.config import EnvConfig

    with pytest.raises(ValueError, match=r"env.pedestrians_react_probability must be a number in \[0, 1\], got -0.1"):
        EnvConfig(pedestrians_react_probability=-0.1)


# --------------------------------------------- forecast: the walkers' future from their present state
def _walking(maps, steps: int = 30) -> PedestrianSimulator:
    sim = PedestrianSimulator(maps, avoid_walls=True)
    sim.reset(torch.ones(len(maps), dtype=torch.bool), generator=torch.Generator().manual_seed(3))
    for _ in range(steps):
        sim.step(DT)
    return sim


def test_the_simulator_steps_on_as_if_nothing_was_forecast():
    maps = [resolve_world("crowd/5@1"), resolve_world("corridor/5@1")]
    plain, probed = _walking(maps), _walking(maps)
    probed.forecast(12, DT, acceleration=torch.ones(2, probed.num_pedestrians, 2, dtype=torch.float64))
    for _ in range(20):
        plain.step(DT)
        probed.step(DT)
    assert torch.equal(plain.state, probed.state)
    assert torch.equal(plain.targets, probed.targets) and torch.equal(plain.waypoint_index, probed.waypoint_index)


def test_a_lone_walker_in_steady_motion_walks_on_in_a_straight_line():
    room = MapSpec(name="hall", bounds=((-20.0, 20.0), (-20.0, 20.0)),
                   start_regions=(Region(x=(0, 0), y=(-10, -10)),), goal_regions=(Region(x=(0, 0), y=(10, 10)),),
                   pedestrians=(PedestrianGroup(name="p", start=(-15.0, 0.0), waypoints=((15.0, 3.0), (-15.0, 0.0)),
                                                waypoint_radius=0.5, speed_mean=0.8, speed_std=0.0),))
    sim = _walking([room], steps=40)
    here, velocity = sim.positions[0, 0].clone(), sim.velocities[0, 0].clone()
    assert float(velocity.norm()) == pytest.approx(0.8, abs=1e-3)
    positions, velocities = sim.forecast(20, DT)
    ahead = here + velocity * DT * torch.arange(1, 21, dtype=torch.float64)[:, None]
    assert torch.allclose(positions[0, :, 0], ahead, atol=1e-3)
    assert torch.allclose(velocities[0, :, 0], velocity.expand(20, 2), atol=1e-3)


def test_walkers_among_others_are_forecast_better_than_at_constant_velocity():
    """Reading intentions back through the model beats carrying each walker on unchanged (3 s ahead)."""
    maps = [resolve_world("corridor/7@1"), resolve_world("office/7@1"), resolve_world("crowd/7@1")]
    sim = _walking(maps, steps=20)
    errors = {"forecast": [], "constant velocity": []}
    previous = sim.velocities.clone()
    for _ in range(4):
        sim.step(DT)
        acceleration = (sim.velocities - previous) / DT
        previous = sim.velocities.clone()
        forecast, _ = sim.forecast(20, DT, acceleration=acceleration)
        constant = sim.positions[:, None] + sim.velocities[:, None] * DT * torch.arange(1, 21)[None, :, None, None]
        active = sim.active.clone()
        for _ in range(20):
            sim.step(DT)
        errors["forecast"].append((forecast[:, -1] - sim.positions).norm(dim=-1)[active])
        errors["constant velocity"].append((constant[:, -1] - sim.positions).norm(dim=-1)[active])
        previous = sim.velocities.clone()
    mean = {name: float(torch.cat(e).mean()) for name, e in errors.items()}
    assert mean["forecast"] < 0.8 * mean["constant velocity"], mean


def test_a_bad_step_count_or_acceleration_is_named():
    sim = _walking([resolve_world("corridor/5@1")], steps=2)
    with pytest.raises(ValueError, match="steps: expected an int >= 1, got 0"):
        sim.forecast(0, DT)
    with pytest.raises(ValueError, match=r"acceleration: expected shape \[1, \d+, 2\], got \[1, 2\]"):
        sim.forecast(3, DT, acceleration=torch.zeros(1, 2))


def test_tracked_walkers_are_forecast_as_the_simulator_forecasts_its_own():
    """A tracker's walkers on a for_tracks simulator: the same forecast as the true walkers' own
    (a corridor: no groups, which a tracker could not know)."""
    maps = [resolve_world("corridor/7@1"), resolve_world("corridor/8@0.5")]
    sim = _walking(maps, steps=15)
    own, _ = sim.forecast(12, DT)
    tracks = PedestrianSimulator.for_tracks(maps, sim.num_pedestrians)
    before, present = tracks.state.clone(), tracks.active.clone()
    told, _ = tracks.forecast(12, DT, positions=sim.positions, velocities=sim.velocities, active=sim.active)
    torch.testing.assert_close(told, own)
    assert torch.equal(tracks.state, before) and torch.equal(tracks.active, present)
    # fewer walkers seen than there are: the others are simply absent
    seen = sim.active.clone()
    seen[:, 0] = False
    partial, _ = tracks.forecast(12, DT, positions=sim.positions, velocities=sim.velocities, active=seen)
    assert bool((partial[:, :, 0] == 0).all()) and torch.isfinite(partial).all()


def test_bad_tracks_are_named():
    maps = [resolve_world("corridor/5@1")]
    with pytest.raises(ValueError, match="slots: expected an int >= 1, got 0"):
        PedestrianSimulator.for_tracks(maps, 0)
    tracks = PedestrianSimulator.for_tracks(maps, 3)
    xy = torch.zeros(1, 3, 2, dtype=torch.float64)
    with pytest.raises(ValueError, match="give positions, velocities and active together"):
        tracks.forecast(2, DT, positions=xy)
    with pytest.raises(ValueError, match=r"active: expected shape \[1, 3\], got \[1, 2\]"):
        tracks.forecast(2, DT, positions=xy, velocities=xy, active=torch.ones(1, 2, dtype=torch.bool))
    with pytest.raises(ValueError, match=r"velocities: expected shape \[1, 3, 2\], got \[3, 2\]"):
        tracks.forecast(2, DT, positions=xy, velocities=xy[0], active=torch.ones(1, 3, dtype=torch.bool))
