"""``observation.walkers_source=lidar_map``: walkers found by the robot itself in its raw scan
(:class:`tentarl.transforms.DetectedWalkers`): background subtraction on the static map,
clustering, nearest-neighbour association, tracks."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from tentarl.sim.geodesic import BlockedCells
from tentarl.sim.maps import BoxObstacle, MapSpec, Region
from tentarl.transforms import DetectedWalkers, TrackerConfig, associate_nearest, cluster_returns, moving_returns
from tentarl.transforms.tracking import centre_behind_returns

RADIUS = 0.2
BEAMS = 360


def _room(*obstacles) -> MapSpec:
    return MapSpec(name="room", bounds=((-6, 6), (-6, 6)), obstacles=tuple(obstacles),
                   start_regions=(Region(x=(-1, -1), y=(-1, -1)), Region(x=(1, 1), y=(-1, -1))))


def _scan(walkers, *, boxes=(), reach=3.5):
    """A 360-beam scan from the origin of a robot at rest at (0, 0, 0): ``[1, B, 3]`` points in R
    and ``[1, B]`` valid flags, against round walkers ``(x, y)`` and axis-aligned boxes
    ``(cx, cy, half_x, half_y)`` (exact ray casting)."""
    angles = torch.arange(BEAMS, dtype=torch.float64) * (2 * math.pi / BEAMS)
    d = torch.stack([torch.cos(angles), torch.sin(angles)], -1)  # [B, 2]
    best = torch.full((BEAMS,), math.inf, dtype=torch.float64)
    for x, y in walkers:
        c = torch.tensor([x, y], dtype=torch.float64)
        along = d @ c
        miss2 = c.square().sum() - along.square()
        hit = along - (RADIUS ** 2 - miss2).clamp(min=0).sqrt()
        best = torch.where((miss2 <= RADIUS ** 2) & (hit > 0), torch.minimum(best, hit), best)
    for cx, cy, hx, hy in boxes:
        with torch.no_grad():
            inv = 1.0 / torch.where(d.abs() < 1e-12, 1e-12, d)
            t1 = (torch.tensor([cx - hx, cy - hy], dtype=torch.float64) * inv)
            t2 = (torch.tensor([cx + hx, cy + hy], dtype=torch.float64) * inv)
            near = torch.minimum(t1, t2).max(-1).values
            far = torch.maximum(t1, t2).min(-1).values
            best = torch.where((near <= far) & (near > 0), torch.minimum(best, near), best)
    valid = best <= reach
    pts = torch.where(valid[:, None], d * best[:, None], math.nan)
    return torch.cat([pts, torch.full((BEAMS, 1), 0.2, dtype=torch.float64)], -1)[None].float(), valid[None]


def _frame(walkers, *, boxes=(), worlds=1):
    pts, valid = _scan(walkers, boxes=boxes)
    n = worlds
    return TensorDict({("sensors", "lidar_points"): pts.expand(n, -1, -1).clone(),
                       ("sensors", "lidar_valid"): valid.expand(n, -1).clone(), "robot_pose": torch.zeros(n, 3),
                       "robot_velocity": torch.zeros(n, 2)}, [n])


def _detector(maps, **tracker):
    return DetectedWalkers(maps, slots=3, lidar_origin=(0.0, 0.0), body_radius=RADIUS, step_time=0.15, full_circle=True,
                           tracker=TrackerConfig(**tracker))


def test_returns_on_the_static_map_are_background_and_the_rest_are_candidates():
    box = BoxObstacle(name="b", center=(0.0, 2.5), size=(1.0, 1.0, 0.5))
    pts, valid = _scan([(2.0, 0.0)], boxes=[(0.0, 2.5, 0.5, 0.5)])
    static = BlockedCells([_room(box)], resolution=0.05, inflation=0.15)
    moving = moving_returns(pts, valid, torch.zeros(1, 3), static)
    on_walker = (pts[0, :, :2] - torch.tensor([2.0, 0.0])).norm(dim=-1) < RADIUS + 1e-3
    on_box = (pts[0, :, 1] > 1.9) & valid[0]
    assert on_walker.sum() >= 5 and on_box.sum() >= 10
    assert moving[0, on_walker].all() and not moving[0, on_box].any()
    assert not moving[0, ~valid[0]].any()  # no return, no candidate
    broken = pts.clone()
    broken[0, on_walker.nonzero()[0, 0], 0] = math.nan  # a beam flagged valid without a finite point
    assert int(moving_returns(broken, valid, torch.zeros(1, 3), static).sum()) == int(moving.sum()) - 1
    # the same walker seen from a robot elsewhere: the lookup follows the robot's pose
    moved = moving_returns(pts, valid, torch.tensor([[0.0, -3.0, 0.0]]), static)
    assert moved[0, on_walker].all() and moved[0, on_box].all()  # the box's returns now fall in free space


def test_clusters_split_at_gaps_join_across_the_seam_and_skip_what_is_too_small_or_too_wide():
    walkers = [(2.0, 0.0), (0.0, 2.0), (-1.5, -1.5)]
    pts, valid = _scan(walkers)
    found, mean, count = cluster_returns(pts, valid, cluster_gap=0.3, min_points=2, max_width=0.8, full_circle=True)
    assert int(found.sum()) == 3  # the walker at angle 0 spans the seam and is one cluster
    centres = centre_behind_returns(mean[0][found[0]], (0.0, 0.0), RADIUS)
    gap = (centres[:, None] - torch.tensor(walkers, dtype=centres.dtype)[None]).norm(dim=-1)  # [cluster, walker]
    assert (gap.min(dim=0).values < 0.35 * RADIUS).all() and (gap.min(dim=1).values < 0.35 * RADIUS).all()
    found, _, _ = cluster_returns(pts, valid, cluster_gap=0.3, min_points=2, max_width=0.8, full_circle=False)
    assert int(found.sum()) == 4  # without the seam the first walker is two clusters
    found, _, _ = cluster_returns(pts, valid, cluster_gap=0.3, min_points=50, max_width=0.8, full_circle=True)
    assert not found.any()
    wall, wall_valid = _scan([], boxes=[(2.0, 0.0, 0.1, 1.5)])  # a 3 m wall segment is no walker
    found, _, count = cluster_returns(wall, wall_valid, cluster_gap=0.3, min_points=2, max_width=0.8, full_circle=True)
    assert count.max() > 30 and not found.any()


def test_walkers_abreast_are_one_wide_cluster_until_cut_at_their_widest_gap():
    three = [(2.0, -0.6), (2.0, 0.0), (2.0, 0.6)]  # abreast across the seam (angle 0), bodies 0.2 m apart
    pts, valid = _scan(three)
    kw = dict(cluster_gap=0.3, min_points=2, max_width=0.8)
    assert not cluster_returns(pts, valid, full_circle=True, **kw)[0].any()  # one cluster, 1.6 m wide
    found, mean, _ = cluster_returns(pts, valid, full_circle=True, splits=1, **kw)
    assert int(found.sum()) == 1  # one cut: one walker apart, the other two still one cluster
    for splits in (2, 3):
        found, mean, count = cluster_returns(pts, valid, full_circle=True, splits=splits, **kw)
        centres = centre_behind_returns(mean[0][found[0]], (0.0, 0.0), RADIUS)
        gap = (centres[:, None] - torch.tensor(three, dtype=centres.dtype)[None]).norm(dim=-1)
        assert int(found.sum()) == 3 and (gap.min(dim=0).values < 0.5 * RADIUS).all()
        assert int(count[0][found[0]].sum()) == int(valid.sum())  # every return in one of the three
    # a walker alone is never cut, and a wall not on the map stays too wide to be one
    pts, valid = _scan([(2.0, 1.0)])
    assert torch.equal(cluster_returns(pts, valid, full_circle=True, splits=3, **kw)[1],
                       cluster_returns(pts, valid, full_circle=True, **kw)[1])
    wall, wall_valid = _scan([], boxes=[(2.0, 0.0, 0.1, 1.5)])
    assert not cluster_returns(wall, wall_valid, full_circle=True, splits=2, **kw)[0].any()
    with pytest.raises(ValueError, match="splits must be an int >= 0, got -1"):
        cluster_returns(pts, valid, full_circle=True, splits=-1, **kw)


def test_association_takes_the_nearest_pairs_first_within_the_gate():
    tracks = torch.tensor([[[0.0, 0.0], [0.5, 0.0], [9.0, 9.0]]])
    dets = torch.tensor([[[0.45, 0.0], [0.0, 0.1], [3.0, 3.0]]])
    alive = torch.tensor([[True, True, True]])
    found = torch.ones(1, 3, dtype=torch.bool)
    # row by row, track 0 would take detection 0 (0.45 away) and leave track 1 without its 0.05
    assert associate_nearest(tracks, alive, dets, found, gate=0.6).tolist() == [[1, 0, -1]]
    assert associate_nearest(tracks, alive, dets, found, gate=0.08).tolist() == [[-1, 0, -1]]
    assert associate_nearest(tracks, torch.tensor([[False, True, True]]), dets, found, gate=0.6).tolist() == [[-1, 0, -1]]
    assert associate_nearest(tracks, alive, dets, torch.tensor([[False, False, True]]), gate=0.6).tolist() == [[-1] * 3]


def test_two_walkers_passing_each_other_keep_their_tracks_and_velocities():
    t = _detector([_room()])
    speed, dt = 1.0, 0.15
    def at(step):
        x = 2.5 - speed * dt * step
        return _frame([(x, 0.6), (-x, -0.6)])
    out = t._reset(TensorDict({}, [1]), at(0))["walkers"].view(1, 3, 5)
    assert int(out[0, :, 4].sum()) == 2 and out[0, :, 2:4].abs().sum() == 0  # new tracks start at rest
    for step in range(1, 30):
        out = t._call(at(step))["walkers"].view(1, 3, 5)
    assert int(out[0, :, 4].sum()) == 2
    velocities = sorted(round(float(v), 1) for v in out[0, :2, 2])
    assert velocities == [-speed, speed]  # walker 1 at -1 m/s in x, walker 2 at +1 m/s
    assert out[0, :2, 3].abs().max() < 0.1
    # each slot's velocity points the way its walker went: identities did not swap when they passed
    for row in out[0, :2]:
        assert torch.sign(row[2]) == torch.sign(row[0])
    assert int((t._age <= t.tracker.hold_steps).sum()) == 2  # two tracks, no spurious ones


def test_the_wall_is_no_walker_one_beside_it_is_and_a_lost_walker_is_held_then_dropped():
    wall = BoxObstacle(name="w", center=(0.0, 2.3), size=(6.0, 0.2, 1.0))
    t = _detector([_room(wall)], hold_steps=2)
    out = t._reset(TensorDict({}, [1]), _frame([], boxes=[(0.0, 2.3, 3.0, 0.1)]))["walkers"].view(1, 3, 5)
    assert out[0, :, 4].sum() == 0  # the wall's returns are the map's
    t._reset(TensorDict({}, [1]), _frame([(1.0, 1.95)], boxes=[(0.0, 2.3, 3.0, 0.1)]))
    out = t._call(_frame([(1.0, 1.95)], boxes=[(0.0, 2.3, 3.0, 0.1)]))["walkers"].view(1, 3, 5)
    # 5 cm from the wall: its flanks are lost to the margin, its front is seen
    assert out[0, :, 4].sum() == 1 and (out[0, 0, :2] - torch.tensor([1.0, 1.95])).norm() < 0.1
    out = t._call(_frame([(2.0, 0.0)], boxes=[(0.0, 2.3, 3.0, 0.1)]))["walkers"].view(1, 3, 5)
    assert out[0, :, 4].sum() == 2  # a new walker, and the first one held
    t._reset(TensorDict({}, [1]), _frame([(2.0, 0.0)], boxes=[(0.0, 2.3, 3.0, 0.1)]))
    out = t._call(_frame([(2.0, 0.0)], boxes=[(0.0, 2.3, 3.0, 0.1)]))["walkers"].view(1, 3, 5)
    assert out[0, :, 4].sum() == 1 and (out[0, 0, :2] - torch.tensor([2.0, 0.0])).norm() < 0.1
    for _ in range(2):
        assert t._call(_frame([], boxes=[(0.0, 2.3, 3.0, 0.1)]))["walkers"].view(1, 3, 5)[0, :, 4].sum() == 1
    assert t._call(_frame([], boxes=[(0.0, 2.3, 3.0, 0.1)]))["walkers"].view(1, 3, 5)[0, :, 4].sum() == 0


def test_a_localisation_error_moves_the_map_under_the_scan_not_the_walkers():
    post = BoxObstacle(name="p", center=(0.0, 2.5), size=(0.3, 0.3, 0.5))  # a post the map holds
    scene = dict(boxes=[(0.0, 2.5, 0.15, 0.15)])
    seen = [(2.0, 0.0)]

    def run(**tracker):
        t = _detector([_room(post)], **tracker)
        outs = [t._reset(TensorDict({}, [1]), _frame(seen, **scene))["walkers"].view(1, 3, 5)]
        outs += [t._call(_frame(seen, **scene))["walkers"].view(1, 3, 5) for _ in range(5)]
        return torch.stack(outs)

    exact = run()
    assert exact[:, 0, :, 4].sum(-1).eq(1).all()  # the walker only: the post is the map's
    biased = run(pose_error=1.0, pose_error_yaw=0.3)  # the robot believes itself elsewhere
    assert biased[:, 0, :, 4].sum(-1).eq(2).all()  # the post is off the map where it believes it is: a walker
    walker = biased[:, 0][biased[:, 0, :, 0] > 1.0]  # the real walker, in the robot frame
    torch.testing.assert_close(walker, exact[:, 0, :1].reshape(-1, 5), atol=1e-4, rtol=0)  # a bias moves no walker
    jittered = run(pose_jitter=0.05, pose_jitter_yaw=0.02)
    assert jittered[-1, 0, 0, 2:4].norm() > 0.05 and exact[-1, 0, 0, 2:4].norm() == 0  # a walker at rest seems to move
    torch.testing.assert_close(run(pose_jitter=0.05, pose_jitter_yaw=0.02), jittered)  # the same draws each time
    with pytest.raises(ValueError, match="observation.tracker.pose_error must be a finite number >= 0, got -0.1"):
        TrackerConfig(pose_error=-0.1)


def test_capacity_keeps_the_nearest_and_a_partial_reset_clears_only_its_worlds():
    walkers = [(1.0, 0.0), (0.0, 1.5), (-2.0, 0.0), (0.0, -2.5), (3.0, 0.0)]
    t = _detector([_room(), _room()], capacity=3)
    t._reset(TensorDict({}, [2]), _frame(walkers, worlds=2))
    kept = t._position[0, t._age[0] == 0]
    assert sorted(round(float(p.norm()), 1) for p in kept) == [1.0, 1.5, 2.0]
    step = _frame([(x * 0.95, y * 0.95) for x, y in walkers], worlds=2)
    before = t._call(step.clone())["walkers"].view(2, 3, 5)
    after = t._reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, [2]), step.clone())["walkers"].view(2, 3, 5)
    assert after[0, :, 2:4].abs().sum() == 0 and before[0, :, 2:4].abs().sum() > 0
    torch.testing.assert_close(after[1], before[1])


def test_bad_input_is_named():
    from tentarl.transforms import ObservationConfig

    with pytest.raises(ValueError, match="observation.tracker.cluster_gap must be a finite number > 0, got 0"):
        TrackerConfig(cluster_gap=0)
    with pytest.raises(ValueError, match="observation.tracker.capacity must be an int >= 1"):
        TrackerConfig(capacity=0)
    with pytest.raises(ValueError, match="walkers_source='lidar_map' with observation.walkers=0"):
        ObservationConfig(walkers_source="lidar_map")
    with pytest.raises(ValueError, match="maps must hold one map per world"):
        _detector([])
    t = _detector([_room()])
    with pytest.raises(ValueError, match="robot_pose of 1 worlds"):
        t._reset(TensorDict({}, [2]), _frame([], worlds=2))
    nan_pose = _frame([(2.0, 0.0)])
    nan_pose["robot_pose"][0, 2] = math.nan
    with pytest.raises(ValueError, match="'robot_pose' holds non-finite values"):
        t._reset(TensorDict({}, [1]), nan_pose)
    with pytest.raises(KeyError, match="lidar_valid"):
        t._reset(TensorDict({}, [1]), TensorDict({"robot_pose": torch.zeros(1, 3)}, [1]))
    with pytest.raises(ValueError, match="cluster_returns: points"):
        cluster_returns(torch.zeros(1, 4, 2), torch.zeros(1, 3, dtype=torch.bool), cluster_gap=0.3, min_points=2,
                        max_width=0.8, full_circle=True)


def test_the_tracker_settings_are_one_config_group_a_recipe_can_override():
    from tentarl.config import ConfigError
    from tentarl.training.config import recipe_config

    cfg = recipe_config("tentabot_fc", overrides=["observation.walkers=2", "observation.walkers_source=lidar_map",
                                                  "observation.tracker.gate=0.4"])
    assert cfg.observation.tracker == TrackerConfig(gate=0.4)
    with pytest.raises(ConfigError, match="observation.tracker.hold_steps must be an int >= 0"):
        recipe_config("tentabot_fc", overrides=["observation.tracker.hold_steps=-2"])


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu():
    box = BoxObstacle(name="b", center=(0.0, 2.5), size=(1.0, 1.0, 0.5))
    walkers = [(2.0, 0.3), (-1.0, 1.5), (0.5, -2.0)]
    frames = [_frame([(x - 0.1 * k, y) for x, y in walkers], boxes=[(0.0, 2.5, 0.5, 0.5)], worlds=2) for k in range(4)]
    outputs = []
    for device in ("cpu", "cuda"):
        t = _detector([_room(box), _room()])
        out = [t._reset(TensorDict({}, [2], device=device), frames[0].clone().to(device))["walkers"]]
        out += [t._call(f.clone().to(device))["walkers"] for f in frames[1:]]
        assert out[-1].device.type == device
        outputs.append(torch.stack(out).cpu())
    torch.testing.assert_close(outputs[1], outputs[0], atol=1e-5, rtol=1e-5)
    assert outputs[0][-1].view(2, 3, 5)[:, :, 4].sum() > 0
