"""PedestrianSimulator.forecast: the walkers' future from their present state, by their own model."""

from __future__ import annotations

import pytest
import torch

from tentarl.sim.maps import MapSpec, PedestrianGroup, Region
from tentarl.sim.pedestrians import PedestrianSimulator
from tentarl.sim.worlds import resolve_world

DT = 0.15  # one env step


@pytest.fixture(autouse=True)
def _one_thread():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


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
