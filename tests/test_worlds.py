"""World families (tentarl.sim.worlds): names, determinism, difficulty, validation."""

from __future__ import annotations

import math

import pytest

from tentarl.sim.geodesic import free_space
from tentarl.sim.maps import BoxObstacle, MapSpec, PedestrianGroup, Region, load_map
from tentarl.sim.worlds import (
    TEST_SEEDS,
    TRAIN_SEEDS,
    family_params,
    generate_world,
    is_world_name,
    list_families,
    parse_world_name,
    resolve_world,
    world_name,
)
from tentarl.sim.worlds.validate import ROBOT_RADIUS, route_waypoints, validate_world

FAMILIES = ["clutter", "corridor", "rooms", "office", "dead_end", "crowd", "museum", "patrol"]


def test_families_are_the_seven_of_the_issue_and_patrol():
    assert sorted(list_families()) == sorted(FAMILIES)
    # the training protocol keeps the issue's seven; patrol is a family it never draws
    from tentarl.training.curriculum import WorldCurriculumConfig

    assert sorted(WorldCurriculumConfig().families) == sorted(set(FAMILIES) - {"patrol"})


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("difficulty", [0.0, 1.0])
def test_every_family_gives_valid_reachable_worlds(family, difficulty):
    for seed in (0, 1, 2):
        spec = generate_world(family, seed=seed, difficulty=difficulty)
        assert isinstance(spec, MapSpec)
        validate_world(spec)  # does not raise
        fs = free_space(spec, resolution=0.1, inflation=ROBOT_RADIUS)
        regions = list(spec.start_regions) + list(spec.goal_regions or ())
        assert len(regions) >= 2
        # regions are regions, not points, and one component holds them all
        assert all(r.x[1] - r.x[0] >= 0.5 and r.y[1] - r.y[0] >= 0.3 for r in regions)
        labels = {int(fs.labels[fs.region_cells(r)].min()) for r in regions}
        assert len(labels) == 1 and 0 not in labels


def test_same_name_same_world_and_seeds_differ():
    a = generate_world("clutter", seed=5, difficulty=0.7)
    b = generate_world("clutter", seed=5, difficulty=0.7)
    c = generate_world("clutter", seed=6, difficulty=0.7)
    assert a == b
    assert a.obstacles != c.obstacles
    assert resolve_world("clutter/5@0.7") == a  # same geometry under its name
    assert resolve_world("clutter/5@0.7").name == "clutter/5@0.7"


def test_names_parse_and_bad_names_fail_naming_the_part():
    assert parse_world_name("corridor/17") == ("corridor", 17, 0.5)
    assert parse_world_name("crowd/3@1") == ("crowd", 3, 1.0)
    assert world_name("rooms", 4, 0.25) == "rooms/4@0.25"
    assert is_world_name("office/2@0.3") and not is_world_name("configs/map/m1.yaml") and not is_world_name("m1")
    with pytest.raises(ValueError, match="unknown family 'maze'"):
        resolve_world("maze/1")
    with pytest.raises(ValueError, match="seed 'x1' is not a non-negative integer"):
        resolve_world("corridor/x1")
    with pytest.raises(ValueError, match="difficulty '1.5' is not a number in"):
        resolve_world("corridor/1@1.5")
    with pytest.raises(ValueError, match="difficulty 'hard'"):
        resolve_world("corridor/1@hard")
    with pytest.raises(ValueError, match="unknown parameter 'colour'"):
        generate_world("corridor", seed=1, colour="red")
    with pytest.raises(ValueError, match="CorridorParams.width: expected 0 <= lo <= hi"):
        generate_world("corridor", seed=1, width=(3.0, 2.0))
    with pytest.raises(ValueError, match="seed must be an int >= 0"):
        generate_world("corridor", seed=-1)


def test_world_names_work_where_map_names_do():
    assert load_map("corridor/9") == resolve_world("corridor/9")
    from tentarl.envs import make_env

    env = make_env(map=["corridor/9", "crowd/9@0.2"], num_envs=2, seed=0, use_depth_camera=False, max_steps=5)
    try:
        assert [m.name for m in env.maps] == ["corridor/9", "crowd/9@0.2"]
        td = env.reset()
        assert td["pedestrians_active"][1].sum() >= 10  # the crowd's people
    finally:
        env.close()


def test_corridor_dimensions_follow_the_issue_and_the_difficulty():
    for d in (0.0, 1.0):
        p = family_params("corridor", d)
        for seed in range(5):
            spec = generate_world("corridor", seed=seed, difficulty=d)
            (x0, x1), (y0, y1) = spec.bounds
            assert p.length[0] - 1e-6 <= x1 - x0 <= p.length[1] + 1e-6
            assert p.width[0] - 1e-6 <= y1 - y0 <= p.width[1] + 1e-6
            assert 8.0 <= x1 - x0 <= 20.0 and 1.5 <= y1 - y0 <= 3.0
            # walkers in both directions: oncoming and overtaking for either robot heading
            heading = {math.copysign(1.0, g.waypoints[0][0]) for g in spec.pedestrians}
            if len(spec.pedestrians) >= 2:
                assert heading == {-1.0, 1.0}


def _segments_cross(p, q, a, b):
    def side(o, u, v):
        return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])

    return side(p, q, a) * side(p, q, b) < 0 and side(a, b, p) * side(a, b, q) < 0


@pytest.mark.parametrize("difficulty", [0.0, 1.0])
def test_patrol_lines_cross_the_route_like_m5(difficulty):
    params = family_params("patrol", difficulty)
    for seed in range(4):
        spec = generate_world("patrol", seed=seed, difficulty=difficulty)
        (start,), (goal,) = spec.start_regions, spec.goal_regions
        centre = [((r.x[0] + r.x[1]) / 2, (r.y[0] + r.y[1]) / 2) for r in (start, goal)]
        patrols = [g for g in spec.pedestrians if g.route == "cycle"]
        assert params.lines[0] <= len(patrols) <= params.lines[1]
        for g in patrols:
            assert params.walkers[0] <= g.count <= params.walkers[1]
            assert params.speed[0] <= g.speed_mean <= params.speed[1]
            # back and forth between the two ends of a line that cuts the straight route
            assert _segments_cross(g.waypoints[0], g.waypoints[-1], *centre), (seed, g.waypoints)
            for end in (g.waypoints[0], g.waypoints[-1]):
                for r in (start, goal):
                    dx = max(r.x[0] - end[0], end[0] - r.x[1], 0.0)
                    dy = max(r.y[0] - end[1], end[1] - r.y[1], 0.0)
                    assert math.hypot(dx, dy) >= 1.0 - 1e-3


@pytest.mark.parametrize("suite,count,fingerprint", [
    ("procedural", 140, "81d2834129658e7f22c059ab3fc16e3dd44af531b3f9bf60317af224c1acb252"),
    ("patrol", 20, "6bae637d8faebd37d1d5867c21edbec38e0f56b94fce09b065f1b5a83e55bac2"),
])
def test_the_published_test_worlds_stay_as_they_were(suite, count, fingerprint):
    # docs/results.md reports policies on these worlds; a change to a family's generator that
    # alters them makes every published figure incomparable with a new evaluation.
    # Fingerprint of load_suite(suite).maps, taken when those figures were measured.
    import hashlib

    from tentarl.evaluation.suites import load_suite

    maps = load_suite(suite).maps
    assert len(maps) == count
    assert hashlib.sha256(repr(list(maps)).encode()).hexdigest() == fingerprint


def test_crowd_has_10_to_30_people_and_groups_walking_together():
    counts = [generate_world("crowd", seed=s, difficulty=d).num_pedestrians for s in range(4) for d in (0.0, 1.0)]
    assert 10 <= min(counts) and max(counts) <= 30
    spec = generate_world("crowd", seed=1, difficulty=1.0)
    groups = [g for g in spec.pedestrians if g.walk_together]
    assert groups and all(2 <= g.count <= 4 for g in groups)


def test_difficulty_makes_worlds_harder():
    def mean(values):
        return sum(values) / len(values)

    easy = [generate_world("clutter", seed=s, difficulty=0.0) for s in range(4)]
    hard = [generate_world("clutter", seed=s, difficulty=1.0) for s in range(4)]
    assert mean([len(m.obstacles) for m in hard]) > mean([len(m.obstacles) for m in easy])
    doors = [family_params("rooms", d).door for d in (0.0, 1.0)]
    assert doors[0][0] > doors[1][1] and 0.9 <= doors[1][0] and doors[0][1] <= 1.5


def test_rooms_are_joined_by_doors_of_the_issue_width():
    for seed in range(3):
        spec = generate_world("rooms", seed=seed, difficulty=1.0)
        lo, hi = family_params("rooms", 1.0).door
        (bx0, bx1), (by0, by1) = spec.bounds
        inner = [w for w in spec.walls if bx0 < w.center[0] < bx1 and by0 < w.center[1] < by1]
        gaps = []
        for axis in (0, 1):  # walls along y (vertical, axis 0 fixed) and along x
            lines = {}
            for w in inner:
                if (w.size[1] > w.size[0]) == (axis == 0):
                    lines.setdefault(round(w.center[axis], 3), []).append(w)
            for segs in lines.values():
                spans = sorted((w.center[1 - axis] - w.size[1 - axis] / 2, w.center[1 - axis] + w.size[1 - axis] / 2)
                               for w in segs)
                gaps += [b[0] - a[1] for a, b in zip(spans, spans[1:])]
        assert gaps and all(lo - 1e-3 <= g <= hi + 1e-3 for g in gaps), gaps
        assert 0.9 <= lo and hi <= 1.5


def test_dead_end_pocket_lies_between_start_and_goal():
    spec = generate_world("dead_end", seed=2, difficulty=1.0)
    s, g = spec.start_regions[0], spec.goal_regions[0]
    mid_y = (s.y[0] + s.y[1]) / 2
    fs = free_space(spec, resolution=0.1, inflation=ROBOT_RADIUS)
    straight = fs.segment_free(((s.x[0] + s.x[1]) / 2, mid_y), ((g.x[0] + g.x[1]) / 2, mid_y))
    assert not straight  # the straight line runs into the U


def test_validation_names_an_unreachable_region_and_a_blocked_waypoint():
    wall = BoxObstacle(name="split", center=(0.0, 0.0), size=(0.2, 4.0, 1.0))
    regs = (Region(x=(-1.5, -1.0), y=(0.0, 0.5)), Region(x=(1.0, 1.5), y=(0.0, 0.5)))
    spec = MapSpec(name="split", bounds=((-2, 2), (-2, 2)), obstacles=(wall,), start_regions=regs)
    with pytest.raises(ValueError, match=r"world 'split': start_regions\[1\].*not reachable"):
        validate_world(spec)
    box = BoxObstacle(name="box", center=(0.0, 1.0), size=(1.0, 1.0, 1.0))
    ped = PedestrianGroup(name="p", start=(0.0, -1.5), waypoints=((0.0, 0.4),), speed_mean=0.5, speed_std=0.0)
    spec = MapSpec(name="ped", bounds=((-2, 2), (-2, 2)), obstacles=(box,), pedestrians=(ped,),
                   start_regions=(Region(x=(-1.6, -1.2), y=(-1.6, -1.2)), Region(x=(1.2, 1.6), y=(-1.6, -1.2))))
    with pytest.raises(ValueError, match=r"pedestrians\[0\] \('p'\).waypoints\[0\]"):
        validate_world(spec)


def test_routed_waypoints_go_around_obstacles():
    wall = BoxObstacle(name="w", center=(0.0, -0.5), size=(0.2, 3.0, 1.0))  # open above y = 1
    ped = PedestrianGroup(name="p", start=(-1.2, 0.0), waypoints=((-1.2, 0.0), (1.2, 0.0)), speed_mean=0.5,
                          speed_std=0.0, route="back_and_forth")
    spec = MapSpec(name="gap", bounds=((-2, 2), (-2, 2)), obstacles=(wall,), pedestrians=(ped,),
                   start_regions=(Region(x=(-1.7, -1.4), y=(-1.7, -1.4)), Region(x=(1.4, 1.7), y=(-1.7, -1.4))))
    routed = route_waypoints(spec).pedestrians[0]
    assert routed.route == "cycle" and routed.waypoints[0] == (-1.2, 0.0)
    assert len(routed.waypoints) > 2 and max(y for _, y in routed.waypoints) > 1.0
    fs = free_space(spec, resolution=0.1, inflation=0.2)
    cyc = list(routed.waypoints) + [routed.waypoints[0]]
    assert all(fs.segment_free(a, b) for a, b in zip(cyc, cyc[1:]))


def test_train_and_test_seeds_are_disjoint():
    assert TRAIN_SEEDS.stop <= TEST_SEEDS.start
