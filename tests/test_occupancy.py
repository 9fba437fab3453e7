"""The occupancy core against a naive per-trajectory loop written from METHOD's equations."""

from __future__ import annotations

import math

import pytest
import torch

from tentarl.grid import EgoGrid
from tentarl.occupancy import TrajectoryOccupancy, classify_voxels, crash_indices, occupancy_values
from tentarl.planners.costs import closeness, heuristic_costs, navigability, select_heuristic_action, smoothness
from tentarl.primitives import DifferentialDrive, MotionPrimitives, get_preset, velocity_action_table

METHODS = ["dense", "sparse"]


# --------------------------------------------------------------------------- naive reference
def naive_radius_entries(samples, centers, tau_p, tau_s, support_weight=None, priority_weight=1.0):
    """METHOD 2, radius mode, one (trajectory, voxel) pair at a time."""
    entries = []
    K, T, _ = samples.shape
    for j in range(K):
        for v in range(centers.shape[0]):
            dists = [math.dist(centers[v].tolist(), samples[j, i].tolist()) for i in range(T)]
            d = min(dists)
            m = dists.index(d)  # first minimum
            if d < tau_p:
                entries.append((j, v, m, True, priority_weight))
            elif d < tau_s:
                if support_weight is None:
                    w = 1 - (d - tau_p) / (tau_s - tau_p)
                elif callable(support_weight):
                    w = float(support_weight(torch.tensor(d)))
                else:
                    w = support_weight
                entries.append((j, v, m, False, w))
    return entries


def naive_box_entries(samples, centers, pbox, sbox):
    entries = []
    K, T, _ = samples.shape
    for j in range(K):
        for i in range(T):
            for v in range(centers.shape[0]):
                rel = [float(centers[v, 0] - samples[j, i, 0]), float(centers[v, 1] - samples[j, i, 1]), float(centers[v, 2])]
                in_p = all(lo < r < hi for r, (lo, hi) in zip(rel, pbox))
                in_s = all(lo < r < hi for r, (lo, hi) in zip(rel, sbox))
                if in_s:
                    entries.append((j, v, i, in_p))
    return entries


def naive_H(sigma, entries, K, T, sigma_max):
    """METHOD 4 for one observation sigma [V]: crash index, alpha, normalised sum."""
    H = []
    for j in range(K):
        mine = [e for e in entries if e[0] == j]
        crashes = [m for (_, v, m, prio, _) in mine if prio and sigma[v] > 0]
        u = min(crashes) if crashes else T
        W = sum(w for (*_, w) in mine)
        total = sum((float(sigma[v]) if m < u else sigma_max) * w for (_, v, m, _, w) in mine)
        H.append(total / (sigma_max * W))
    return torch.tensor(H, dtype=torch.float64)


def random_setup(seed, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    K, T = 4, 5
    samples = torch.rand(K, T, 3, generator=g, dtype=torch.float64) * torch.tensor([1.0, 1.0, 0.2])
    samples = samples.cumsum(1) * 0.5  # wandering paths
    grid = EgoGrid(lower=(-0.3, -0.3, -0.1), upper=(1.6, 1.6, 0.3), resolution=0.19)
    return samples.to(dtype), grid.centers(dtype=dtype), g


def as_tuples(vc):
    return sorted(
        zip(vc.trajectory.tolist(), vc.voxel.tolist(), vc.sample.tolist(), vc.priority.tolist(), vc.weight.tolist())
    )


# --------------------------------------------------------------------------- classification
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("support_weight", [None, 0.3, lambda d: torch.exp(-d)])
def test_radius_classification_matches_naive(dtype, support_weight):
    samples, centers, _ = random_setup(0, dtype)
    vc = classify_voxels(samples, centers, tau_priority=0.15, tau_support=0.35, support_weight=support_weight)
    ref = naive_radius_entries(samples.double(), centers.double(), 0.15, 0.35, support_weight)
    got = as_tuples(vc)
    assert [g[:4] for g in got] == [r[:4] for r in sorted(ref)]
    assert torch.allclose(torch.tensor([g[4] for g in got]), torch.tensor([r[4] for r in sorted(ref)]), atol=1e-5)
    assert vc.weight.dtype == dtype
    # each (j, v) pair at most once in radius mode
    pairs = list(zip(vc.trajectory.tolist(), vc.voxel.tolist()))
    assert len(pairs) == len(set(pairs))


def test_box_classification_matches_naive():
    samples, centers, _ = random_setup(1)
    samples = samples * torch.tensor([1.0, 1.0, 0.0], dtype=samples.dtype)
    pbox = ((-0.15, 0.15), (-0.15, 0.15), (-0.05, 0.2))
    sbox = ((-0.3, 0.3), (-0.3, 0.3), (-0.1, 0.3))
    vc = classify_voxels(samples, centers, mode="box", priority_box=pbox, support_box=sbox)
    ref = sorted(naive_box_entries(samples, centers, pbox, sbox))
    assert [g[:4] for g in as_tuples(vc)] == ref
    assert bool((vc.weight[vc.priority] == 1).all())
    assert bool(((vc.weight > 0) & (vc.weight <= 1)).all())
    # a voxel may appear several times in one trajectory in box mode
    pairs = list(zip(vc.trajectory.tolist(), vc.voxel.tolist()))
    assert len(pairs) > len(set(pairs))


def test_turtlebot3_classification_size():
    occ = TrajectoryOccupancy.from_preset("turtlebot3")
    assert occ.grid.shape == (60, 62, 11)
    vc = occ.classification
    assert vc.num_trajectories == 105 and vc.num_samples == 20
    # exact counts, and the same from a brute-force distance of every centre to every sample
    assert vc.num_entries == 134_960 and int(vc.priority.sum()) == 30_036
    samples = MotionPrimitives.from_preset("turtlebot3").samples.double()
    centers = occ.grid.centers(dtype=torch.float64)
    d = torch.cdist(centers.expand(samples.shape[0], -1, -1), samples).min(dim=-1).values  # [K, V]
    preset = get_preset("turtlebot3")
    assert int((d < preset.tau_support).sum()) == vc.num_entries
    assert int((d < preset.tau_priority).sum()) == int(vc.priority.sum())
    assert bool((vc.total_weight > 0).all())


# --------------------------------------------------------------------------- values vs naive
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("sigma_max", [1.0, 3.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_values_match_naive(method, dtype, sigma_max, seed):
    samples, centers, g = random_setup(seed, dtype)
    support = [None, 0.5, lambda d: 1.0 / (1.0 + d)][seed]
    vc = classify_voxels(samples, centers, tau_priority=0.2, tau_support=0.4, support_weight=support, priority_weight=1.5)
    ref_entries = naive_radius_entries(samples.double(), centers.double(), 0.2, 0.4, support, priority_weight=1.5)
    V = centers.shape[0]
    occ_mask = torch.rand(2, 3, V, generator=g) < 0.08
    values = torch.randint(1, int(sigma_max) + 1, (2, 3, V), generator=g).to(dtype)
    values = torch.where(torch.rand(2, 3, V, generator=g) < 0.3, values * 0.5, values)
    sigma = torch.where(occ_mask, values, torch.zeros_like(values)).clamp(max=sigma_max)
    H = occupancy_values(sigma, vc, sigma_max=sigma_max, method=method)
    assert H.shape == (2, 3, 4) and H.dtype == dtype
    ref = torch.stack([naive_H(s, ref_entries, 4, 5, sigma_max) for s in sigma.reshape(-1, V).double()]).reshape(2, 3, 4)
    tol = 1e-5 if dtype == torch.float32 else 1e-12
    assert torch.allclose(H.double(), ref, atol=tol), (H, ref)


@pytest.mark.parametrize("method", METHODS)
def test_box_mode_values_match_naive(method):
    samples, centers, g = random_setup(3)
    samples = samples * torch.tensor([1.0, 1.0, 0.0], dtype=samples.dtype)
    pbox = ((-0.15, 0.15), (-0.15, 0.15), (-0.05, 0.2))
    sbox = ((-0.3, 0.3), (-0.3, 0.3), (-0.1, 0.3))
    vc = classify_voxels(samples, centers, mode="box", priority_box=pbox, support_box=sbox, support_weight=0.25)
    entries = [(j, v, m, p, 1.0 if p else 0.25) for j, v, m, p in naive_box_entries(samples, centers, pbox, sbox)]
    sigma = (torch.rand(5, centers.shape[0], generator=g, dtype=torch.float64) < 0.1).double()
    H = occupancy_values(sigma, vc, method=method)
    ref = torch.stack([naive_H(s, entries, 4, 5, 1.0) for s in sigma])
    assert torch.allclose(H, ref, atol=1e-12)


def test_dense_and_sparse_agree_on_turtlebot3_rooms():
    from tentarl.scenes import synthetic_room_points

    occ = TrajectoryOccupancy.from_preset("turtlebot3")
    pts, valid = synthetic_room_points(batch=6, seed=3)
    sigma = occ.grid.voxelize(pts, valid=valid)
    dense = occupancy_values(sigma, occ.classification, method="dense")
    sparse = occupancy_values(sigma, occ.classification, method="sparse")
    assert torch.allclose(dense, sparse, atol=1e-5)
    assert bool((sparse > 0).any())
    assert torch.equal(
        crash_indices(sigma, occ.classification, method="dense"), crash_indices(sigma, occ.classification, method="sparse")
    )


# --------------------------------------------------------------------------- properties
@pytest.fixture(scope="module")
def small():
    table = velocity_action_table(v_min=0.1, v_max=0.5, n_v=3, w_max=1.0, n_w=3, dtype=torch.float64)
    samples = DifferentialDrive(sample_height=0.2).rollout(table, horizon=3.0, dt=0.01, num_samples=6)
    grid = EgoGrid.from_primitives(MotionPrimitives(table, samples, 3, 3), pad=0.5, z_range=(-0.1, 0.6), resolution=0.1)
    vc = classify_voxels(samples, grid.centers(dtype=torch.float64), tau_priority=0.2, tau_support=0.45)
    return samples, grid, vc


@pytest.mark.parametrize("method", METHODS)
def test_empty_grid_is_zero_and_range(small, method):
    _, grid, vc = small
    assert torch.equal(occupancy_values(torch.zeros(3, grid.num_voxels, dtype=torch.float64), vc, method=method), torch.zeros(3, 9, dtype=torch.float64))
    g = torch.Generator().manual_seed(0)
    sigma = (torch.rand(16, grid.num_voxels, generator=g) < 0.05).double()
    H = occupancy_values(sigma, vc, method=method)
    assert bool(((H >= 0) & (H <= 1 + 1e-12)).all())
    assert torch.allclose(occupancy_values(torch.ones(1, grid.num_voxels, dtype=torch.float64), vc, method=method), torch.ones(1, 9, dtype=torch.float64))


@pytest.mark.parametrize("method", METHODS)
def test_first_priority_blocked_gives_one(small, method):
    _, grid, vc = small
    for j in range(vc.num_trajectories):
        sel = (vc.trajectory == j) & vc.priority & (vc.sample == 0)
        v = int(vc.voxel[sel][0])
        sigma = torch.zeros(grid.num_voxels, dtype=torch.float64)
        sigma[v] = 1.0
        H = occupancy_values(sigma, vc, method=method)
        assert float(H[j]) == pytest.approx(1.0)
        assert int(crash_indices(sigma, vc, method=method)[j]) == 0


@pytest.mark.parametrize("method", METHODS)
def test_monotone_in_every_voxel(small, method):
    _, grid, vc = small
    g = torch.Generator().manual_seed(1)
    sigma = (torch.rand(grid.num_voxels, generator=g) < 0.03).double() * 0.5
    base = occupancy_values(sigma, vc, method=method)
    used = torch.unique(vc.voxel)[::7]
    bumped = sigma.repeat(len(used), 1)
    bumped[torch.arange(len(used)), used] = 1.0
    H = occupancy_values(bumped, vc, method=method)
    assert bool((H >= base - 1e-12).all())
    assert bool((H > base + 1e-9).any())


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
@pytest.mark.parametrize("method", METHODS)
def test_cuda_matches_cpu(method):
    from tentarl.scenes import synthetic_room_points

    occ = TrajectoryOccupancy.from_preset("turtlebot3")
    pts, valid = synthetic_room_points(batch=8, seed=0)
    sigma = occ.grid.voxelize(pts, valid=valid)
    cpu = occ(sigma)
    occ_cuda = TrajectoryOccupancy.from_preset("turtlebot3", method=method).to("cuda")
    sigma_cuda = occ.grid.voxelize(pts.cuda(), valid=valid.cuda())
    gpu = occ_cuda(sigma_cuda)
    assert gpu.device.type == "cuda"
    assert torch.allclose(gpu.cpu(), cpu, atol=1e-5)


# --------------------------------------------------------------------------- bad input
def test_bad_input_errors(small):
    samples, grid, vc = small
    centers = grid.centers(dtype=torch.float64)
    with pytest.raises(ValueError, match="samples must be a tensor of shape"):
        classify_voxels(samples[0], centers, tau_priority=0.2, tau_support=0.4)
    with pytest.raises(ValueError, match="centers must be a tensor of shape"):
        classify_voxels(samples, centers[:, :2], tau_priority=0.2, tau_support=0.4)
    with pytest.raises(ValueError, match="tau_priority must be a finite positive"):
        classify_voxels(samples, centers, tau_priority=float("nan"), tau_support=0.4)
    with pytest.raises(ValueError, match="tau_support must be a finite positive"):
        classify_voxels(samples, centers, tau_priority=0.2, tau_support=-1.0)
    with pytest.raises(ValueError, match=r"tau_priority \(0.4\) must be smaller than tau_support \(0.4\)"):
        classify_voxels(samples, centers, tau_priority=0.4, tau_support=0.4)
    with pytest.raises(ValueError, match="samples holds non-finite"):
        classify_voxels(samples * float("inf"), centers, tau_priority=0.2, tau_support=0.4)
    with pytest.raises(ValueError, match="trajectory 0 .* has no Priority or Support voxel"):
        classify_voxels(samples + 100.0, centers, tau_priority=0.2, tau_support=0.4)
    with pytest.raises(ValueError, match='mode must be "radius" or "box"'):
        classify_voxels(samples, centers, tau_priority=0.2, tau_support=0.4, mode="sphere")
    with pytest.raises(ValueError, match="needs priority_box"):
        classify_voxels(samples, centers, mode="box")
    sigma = torch.zeros(grid.num_voxels, dtype=torch.float64)
    with pytest.raises(ValueError, match=rf"voxel_occupancy must have shape \[\.\.\., {grid.num_voxels}\]"):
        occupancy_values(sigma[:-1], vc)
    for method in METHODS:
        bad = sigma.clone()
        bad[5] = 2.0
        with pytest.raises(ValueError, match=r"\[0, sigma_max=1.0\]; found 2.0"):
            occupancy_values(bad, vc, method=method)
        bad[5] = float("nan")
        with pytest.raises(ValueError, match="found nan"):
            occupancy_values(bad, vc, method=method)
    with pytest.raises(ValueError, match="sigma_max must be a finite positive"):
        occupancy_values(sigma, vc, sigma_max=0.0)
    with pytest.raises(ValueError, match="method must be"):
        occupancy_values(sigma, vc, method="fast")


def test_module_reports_action_of_empty_trajectory():
    prims = MotionPrimitives.from_preset("turtlebot3")
    tiny = EgoGrid(lower=(-2.5, -0.5, -0.1), upper=(-1.5, 0.5, 1.0), resolution=0.1)  # behind the robot
    with pytest.raises(ValueError, match=r"has no Priority or Support voxel.*\[action \["):
        TrajectoryOccupancy(prims, tiny, tau_priority=0.25, tau_support=0.5)


def test_module_state_dict_and_methods():
    occ = TrajectoryOccupancy.from_preset("turtlebot3", method="dense")
    assert {"trajectory", "voxel", "sample", "priority", "weight"} <= set(occ.state_dict())
    sigma = torch.zeros(2, occ.grid.num_voxels)
    assert torch.equal(occ.crash_indices(sigma), torch.full((2, 105), 20))


# --------------------------------------------------------------------------- heuristics
def test_heuristic_terms():
    prims = MotionPrimitives.from_preset("turtlebot3")
    lengths = prims.cumulative_lengths
    T = prims.num_samples
    u = torch.full((105,), T)
    assert bool((navigability(u, lengths) == 1).all())
    assert bool((navigability(torch.zeros(105, dtype=torch.long), lengths) == 0).all())
    assert bool((navigability(torch.full((105,), T - 1), lengths) == -1).all())
    goal = torch.tensor([3.0, 0.0])
    c = closeness(prims.samples, goal)
    straight_fast = prims.action_index(i_v=4, i_w=10)
    assert int(c.argmin()) == straight_fast and float(c.max()) == 1.0
    s = smoothness(prims.samples, torch.tensor(straight_fast))
    assert float(s[straight_fast]) == 0.0
    costs = heuristic_costs(torch.zeros(105), c, s)
    nav = torch.ones(105, dtype=torch.long)
    assert int(select_heuristic_action(costs, nav)) == straight_fast
    nav[straight_fast] = 0  # blocked: never chosen while another is not
    assert int(select_heuristic_action(costs, nav)) != straight_fast
    # batched goals
    assert closeness(prims.samples, torch.tensor([[3.0, 0.0], [0.0, 3.0]])).shape == (2, 105)
