"""Observation transforms: frame stack vs a reference history, laser image / rings by hand,
scan normalisation, goal and previous action, occupancy encoder vs the functional core."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from tentarl.grid import EgoGrid
from tentarl.occupancy import occupancy_values
from tentarl.primitives import ROBOT_PRESETS, MotionPrimitives
from tentarl.transforms import (
    LaserImage,
    LaserRings,
    LaserScan,
    OccupancyEncoder,
    PreviousAction,
    SkipFrameStack,
    TargetObservation,
    laser_image,
    laser_rings,
    normalize_scan,
    ring_edges,
)


def _reference_stack(history: list[list[torch.Tensor]], n_stack: int, n_skip: int) -> torch.Tensor:
    """Frames t - (n-1) s, ..., t of each world's list (oldest first), first frame repeated."""
    out = []
    for frames in history:
        t = len(frames) - 1
        idx = [max(t - (n_stack - 1 - i) * n_skip, 0) for i in range(n_stack)]
        out.append(torch.stack([frames[i] for i in idx]))
    return torch.stack(out)


@pytest.mark.parametrize("n_stack,n_skip", [(5, 5), (3, 1), (1, 1), (4, 2)])
@pytest.mark.parametrize("layout", ["flat", "channels", "image"])
def test_frame_stack_matches_reference_under_partial_resets(n_stack, n_skip, layout):
    g = torch.Generator().manual_seed(0)
    n, f = 6, 7
    t = SkipFrameStack(n_stack, n_skip, layout=layout, in_key="obs", out_key="stack")
    first = torch.randn(n, f, generator=g)
    out = t._reset(TensorDict({}, [n]), TensorDict({"obs": first}, [n]))
    history = [[first[i]] for i in range(n)]
    for step in range(40):
        if step % 3 == 2:  # a partial reset of random worlds
            mask = torch.rand(n, generator=g) < 0.4
            frame = torch.randn(n, f, generator=g)
            out = t._reset(TensorDict({"_reset": mask[:, None]}, [n]), TensorDict({"obs": frame}, [n]))
            for i in range(n):
                if mask[i]:
                    history[i] = [frame[i]]
            # rows not reset: the base env keeps the previous output, the history is unchanged
        else:
            frame = torch.randn(n, f, generator=g)
            out = t._call(TensorDict({"obs": frame}, [n]))
            for i in range(n):
                history[i].append(frame[i])
        ref = _reference_stack(history, n_stack, n_skip)
        got = out["stack"]
        if layout == "flat":
            assert got.shape == (n, n_stack * f)
            got = got.reshape(n, n_stack, f)
        elif layout == "channels":
            assert got.shape == (n, n_stack, f)
        else:
            assert got.shape == (n, 1, n_stack, f)
            got = got[:, 0]
        if step % 3 == 2:
            rows = mask
            torch.testing.assert_close(got[rows], ref[rows])
            # worlds not reset still hold their own history
            keep = ~mask
            stacked = t.history[keep][:, ::n_skip]
            torch.testing.assert_close(stacked, ref[keep])
        else:
            torch.testing.assert_close(got, ref)


def test_frame_stack_channels_of_images_and_errors():
    t = SkipFrameStack(2, 1, layout="channels", in_key="img", out_key="stack")
    img = torch.arange(2 * 1 * 3 * 3, dtype=torch.float32).reshape(2, 1, 3, 3)
    out = t._reset(TensorDict({}, [2]), TensorDict({"img": img}, [2]))
    assert out["stack"].shape == (2, 2, 3, 3)
    with pytest.raises(ValueError, match="image"):
        SkipFrameStack(2, 1, layout="image", in_key="img")._reset(TensorDict({}, [2]), TensorDict({"img": img}, [2]))
    with pytest.raises(ValueError, match="n_skip"):
        SkipFrameStack(2, 0)
    with pytest.raises(ValueError, match="layout"):
        SkipFrameStack(2, 1, layout="cube")


def test_frame_stack_state_dict_and_reset_of_all():
    t = SkipFrameStack(3, 2, in_key="obs", out_key="s")
    t._reset(TensorDict({}, [2]), TensorDict({"obs": torch.ones(2, 4)}, [2]))
    assert t.state_dict()["history"].shape == (2, 5, 4)


def test_laser_scan_normalisation():
    r = torch.tensor([[1.75, math.inf, math.nan, 0.05, 7.0, 3.5, 0.12, 0.7]])
    out = normalize_scan(r, range_min=0.12, range_max=3.5, downsample=1)
    expected = torch.tensor([[0.5, 1.0, 0.12 / 3.5, 0.12 / 3.5, 1.0, 1.0, 0.12 / 3.5, 0.2]])
    torch.testing.assert_close(out, expected)
    assert normalize_scan(torch.rand(3, 360), range_min=0.12, range_max=3.5).shape == (3, 90)
    ranges = torch.arange(360, dtype=torch.float32)[None] / 10
    td = TensorDict({("sensors", "lidar_ranges"): ranges}, [1])
    scan = LaserScan(range_min=0.12, range_max=3.5)(td)["scan"]
    torch.testing.assert_close(scan[0, :3], torch.tensor([0.12, 0.4, 0.8]) / 3.5)


def test_laser_image_hand_computed():
    # 4 beams along +x, +y, -x, -y; a 4 x 4 image of 1 m cells; centres at +-0.5, +-1.5.
    angles = torch.tensor([0.0, math.pi / 2, math.pi, -math.pi / 2])
    # front return at 1.0 (the hit point (1, 0) lies on the edge of rows 0/1: floor -> row 1)
    ranges = torch.tensor([[1.2, math.inf, 0.3, math.nan]])
    img = laser_image(ranges, angles, range_min=0.2, range_max=2.0, size=4, resolution=1.0)
    # Cell centres (x, y) by (row, col): row i -> x = 1.5 - i, col j -> y = 1.5 - j.
    # Nearest beam of each cell by angle (ties -> first beam in the list).
    # Inner cells (dist 0.707): (1,1) 45deg -> beam 0 (1.2) free; (1,2) -45deg -> beam 0 free;
    # (2,1) 135deg -> beam 1 (no return, 2.0) free; (2,2) -135deg -> beam 2 (0.3) blocked.
    # Outer cells (dist 1.58 or 2.12): (0,1), (0,2): beam 0 (1.2) -> 0; (1,0) y=1.5 beam 1 -> 1.58 < 2 free;
    # (2,0) -> beam 1 free; (1,3), (2,3) -> beam 3 (nan -> return at 0.2) -> 0; corners 2.12 > 2 -> 0;
    # (3,1), (3,2) -> beam 2 -> 0. Hits: beam 0 at (1.2, 0) -> row floor(2 - 1.2) = 0, col 2.
    expected = torch.tensor([[
        [0, 0, 0, 0],
        [1, 1, 1, 0],
        [1, 1, 0, 0],
        [0, 0, 0, 0],
    ]], dtype=torch.float32)
    torch.testing.assert_close(img, expected)
    t = LaserImage(angles, range_min=0.2, range_max=2.0, size=4, resolution=1.0)
    out = t(TensorDict({("sensors", "lidar_ranges"): ranges}, [1]))["laser_image"]
    torch.testing.assert_close(out, expected[:, None])


def test_laser_image_marks_the_cell_holding_a_return():
    angles = torch.tensor([0.0])
    # one beam straight ahead, return at 0.55 m; cells of 0.1 m; 10 x 10 -> centre cells around 0
    img = laser_image(torch.tensor([0.55]), angles, range_min=0.1, range_max=3.0, size=10, resolution=0.1)
    # the column j = 5 (y in [-0.1, 0)) ... the hit (0.55, 0) sits in row floor(5 - 5.5) = -1 -> outside
    assert img.shape == (10, 10)
    img2 = laser_image(torch.tensor([0.25]), angles, range_min=0.1, range_max=3.0, size=10, resolution=0.1)
    # hit (0.25, 0): row floor(5 - 2.5) = 2, col floor(5 - 0) = 5: centre (0.25, -0.05) dist 0.255 >= 0.25
    assert img2[2, 5] == 0
    # the cell in front of it (row 3, centre x = 0.15) is free
    assert img2[3, 5] == 1 and img2[3, 4] == 1


def test_ring_edges_follow_navrep():
    lo, hi = ring_edges(range_levels=6, range_min=0.1, range_max=1.0)
    # x = [0, 1/3, 2/3, 1] ** 3.12, scaled so the 4 middle depths (each + 0.01) fill [0.1, 1.0]
    curve = torch.tensor([0.0, 1 / 3, 2 / 3, 1.0], dtype=torch.float64) ** 3.12
    depths = curve / curve.sum() * (1.0 - 0.1 - 0.04) + 0.01
    expected_hi = torch.cat([torch.tensor([0.1]), 0.1 + depths.cumsum(0), torch.tensor([math.inf])]).double()
    torch.testing.assert_close(hi, expected_hi)
    torch.testing.assert_close(lo[1:], hi[:-1])
    assert lo[0] == 0


def test_laser_rings_hand_computed():
    # edges (range_levels=6, 0.1 .. 1.0): [0, .1) [.1, .11) [.11, .141) [.141, .336) [.336, 1) [1, inf)
    # 6 beams -> 3 sectors of 2 beams
    r = torch.tensor([0.2, 0.05, math.inf, math.nan, 0.5, 0.12])
    rings = laser_rings(r, range_min=0.1, range_max=1.0, angle_levels=3, range_levels=6)
    expected = torch.tensor([
        # sector 0: 0.2 -> bin 3 (hit), 0.05 -> bin 0 (hit); free: bins passed by 0.2 -> 0..2
        [2, 1, 1, 2, 0, 0],
        # sector 1: inf passes bins 0..4, nan ignored
        [1, 1, 1, 1, 1, 0],
        # sector 2: 0.5 -> bin 4 hit, 0.12 -> bin 2 hit; free below 4
        [1, 1, 2, 1, 2, 0],
    ], dtype=torch.float32) / 2
    torch.testing.assert_close(rings, expected)
    code = laser_rings(r, range_min=0.1, range_max=1.0, angle_levels=3, range_levels=6,
                       convention="tentabot_code")
    expected_code = torch.tensor([
        [2, 1, 1, 2, 1, 1],  # behind the nearest return (bin 0) everything is 1, hits 2
        [0, 0, 0, 0, 0, 0],  # no-return and dropped beams mark nothing
        [0, 0, 2, 1, 2, 1],
    ], dtype=torch.float32) / 2
    torch.testing.assert_close(code, expected_code)
    t = LaserRings(range_min=0.1, range_max=1.0, angle_levels=3, range_levels=6)
    out = t(TensorDict({("sensors", "lidar_ranges"): r[None]}, [1]))["laser_rings"]
    torch.testing.assert_close(out, expected[None, None])


def test_target_observation():
    pose = torch.tensor([[0.0, 0.0, 0.0], [1.0, 1.0, math.pi], [0.0, 0.0, -math.pi / 2]])
    goal = torch.tensor([[3.0, 4.0], [0.0, 1.0], [1.0, 0.0]])
    out = TargetObservation()(TensorDict({"robot_pose": pose, "goal": goal}, [3]))["target"]
    torch.testing.assert_close(out[:, 0], torch.tensor([5.0, 1.0, 1.0]))
    torch.testing.assert_close(out[:, 1], torch.tensor([math.atan2(4, 3), 0.0, math.pi / 2]), atol=1e-6, rtol=0)
    assert (out[:, 1].abs() <= math.pi).all()


def test_previous_action_partial_reset():
    prims = MotionPrimitives.from_preset("turtlebot3")
    t = PreviousAction(prims.actions, rest_index=prims.rest_action_index)
    rest = prims.actions[prims.rest_action_index]
    out = t._reset(TensorDict({}, [3]), TensorDict({}, [3]))
    torch.testing.assert_close(out["previous_action"], rest.expand(3, 2))
    nxt = t._step(TensorDict({"action": torch.tensor([0, 50, 104])}, [3]), TensorDict({}, [3]))
    torch.testing.assert_close(nxt["previous_action"], prims.actions[[0, 50, 104]])
    state = TensorDict({"_reset": torch.tensor([[False], [True], [False]]),
                        "previous_action": nxt["previous_action"]}, [3])
    out = t._reset(state, TensorDict({}, [3]))["previous_action"]
    torch.testing.assert_close(out[1], rest)
    torch.testing.assert_close(out[[0, 2]], prims.actions[[0, 104]])


def test_occupancy_encoder_equals_core_function():
    g = torch.Generator().manual_seed(0)
    enc = OccupancyEncoder.from_preset("turtlebot3")
    preset = ROBOT_PRESETS["turtlebot3"]
    grid = EgoGrid.from_preset("turtlebot3")
    n = 3
    lidar = torch.rand(n, 50, 3, generator=g) * torch.tensor([6.0, 6.0, 0.0]) - torch.tensor([1.4, 3.0, -0.2])
    depth = torch.rand(n, 80, 3, generator=g) * torch.tensor([5.0, 4.0, 1.0]) + torch.tensor([0.0, -2.0, 0.0])
    lv = torch.rand(n, 50, generator=g) < 0.8
    dv = torch.rand(n, 80, generator=g) < 0.8
    td = TensorDict({("sensors", "lidar_points"): lidar, ("sensors", "lidar_valid"): lv,
                     ("sensors", "depth_points"): depth, ("sensors", "depth_valid"): dv}, [n])
    got = enc(td)["occupancy"]
    points = torch.cat([lidar, depth], 1)
    valid = torch.cat([lv, dv], 1) & (points[..., 2] > 0.05)
    sigma = grid.voxelize(points, valid=valid, footprint=preset.footprint, sigma_max=1.0)
    expected = occupancy_values(sigma, enc.occupancy.classification, sigma_max=1.0)
    torch.testing.assert_close(got, expected.float())
    assert got.shape == (n, 105) and (got >= 0).all() and (got <= 1).all() and got.max() > 0
    # a point inside the footprint changes nothing
    inside = TensorDict({("sensors", "lidar_points"): torch.tensor([[[0.1, 0.0, 0.3]]]),
                         ("sensors", "lidar_valid"): torch.tensor([[True]]),
                         ("sensors", "depth_points"): torch.zeros(1, 1, 3),
                         ("sensors", "depth_valid"): torch.tensor([[False]])}, [1])
    assert enc(inside)["occupancy"].abs().sum() == 0


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_occupancy_encoder_on_cuda_matches_cpu():
    g = torch.Generator().manual_seed(1)
    enc = OccupancyEncoder.from_preset("turtlebot3", sensors=["lidar"])
    pts = torch.rand(4, 360, 3, generator=g) * 4 - torch.tensor([1.0, 2.0, -0.1])
    td = TensorDict({("sensors", "lidar_points"): pts, ("sensors", "lidar_valid"): torch.ones(4, 360, dtype=torch.bool)}, [4])
    cpu = enc(td.clone())["occupancy"]
    gpu = enc.to("cuda")(td.to("cuda"))["occupancy"]
    torch.testing.assert_close(gpu.cpu(), cpu, atol=1e-5, rtol=0)
