"""EgoGrid: extent, flat index convention and point -> voxel occupancy."""

import pytest
import torch

from tentarl.grid import EgoGrid
from tentarl.primitives import ROBOT_PRESETS


def test_turtlebot3_grid_matches_the_authors():
    g = EgoGrid.from_preset("turtlebot3")
    assert g.shape == (60, 62, 11) and g.num_voxels == 40_920
    assert g.lower == pytest.approx((-1.4, -3.1, -0.1))
    assert g.upper == pytest.approx((4.6, 3.1, 1.0))


def test_flat_index_convention():
    g = EgoGrid(lower=(0, 0, 0), upper=(0.4, 0.3, 0.2), resolution=0.1)
    nx, ny, nz = g.shape
    c = g.centers()
    for ix, iy, iz in [(0, 0, 0), (3, 2, 1), (1, 0, 1), (2, 1, 0)]:
        v = (ix * ny + iy) * nz + iz
        assert torch.allclose(c[v], torch.tensor([0.05 + 0.1 * ix, 0.05 + 0.1 * iy, 0.05 + 0.1 * iz]))
        assert int(g.index_of(c[v])) == v


def test_voxelize_drops_and_clips():
    g = EgoGrid.from_preset("turtlebot3")
    fp = ROBOT_PRESETS["turtlebot3"].footprint
    pts = torch.tensor(
        [
            [[1.05, 0.05, 0.15], [1.06, 0.06, 0.16], [1.07, 0.07, 0.17],  # same voxel, 3 points
             [10.0, 0.0, 0.1],  # outside the grid
             [float("nan"), 0.0, 0.1], [float("inf"), 0.0, 0.1],  # non-finite
             [0.0, 0.0, 0.3],  # inside the footprint
             [2.05, 0.05, 0.15]],  # masked below
        ]
    ).repeat(2, 1, 1)
    valid = torch.ones(2, 8, dtype=torch.bool)
    valid[:, 7] = False
    s = g.voxelize(pts, valid=valid, footprint=fp, sigma_max=2.0)
    assert s.shape == (2, 40_920)
    assert float(s.sum()) == 4.0 and float(s.max()) == 2.0
    s1 = g.voxelize(pts, valid=valid, footprint=fp)
    assert float(s1.max()) == 1.0 and float(s1.sum()) == 2.0
    s_nofp = g.voxelize(pts, valid=valid)
    assert float(s_nofp.sum()) == 4.0  # the footprint point is counted without a footprint
    assert bool(s_nofp[0, g.index_of(torch.tensor([0.0, 0.0, 0.3]))] == 1)


def test_voxelize_batch_shapes_and_errors():
    g = EgoGrid(lower=(0, 0, 0), upper=(1, 1, 1), resolution=0.5)
    assert g.voxelize(torch.rand(2, 3, 5, 3)).shape == (2, 3, 8)
    with pytest.raises(ValueError, match=r"points must have shape \[\.\.\., P, 3\]"):
        g.voxelize(torch.rand(5, 2))
    with pytest.raises(ValueError, match="valid must have shape"):
        g.voxelize(torch.rand(2, 5, 3), valid=torch.ones(5, dtype=torch.bool))
    with pytest.raises(ValueError, match="sigma_max must be a finite positive"):
        g.voxelize(torch.rand(5, 3), sigma_max=0)
    with pytest.raises(ValueError, match="resolution must be a finite positive"):
        EgoGrid(lower=(0, 0, 0), upper=(1, 1, 1), resolution=0)
    with pytest.raises(ValueError, match="empty grid"):
        EgoGrid(lower=(0, 0, 0), upper=(0, 1, 1), resolution=0.1)
    with pytest.raises(ValueError, match="unknown robot preset"):
        EgoGrid.from_preset("roomba")
