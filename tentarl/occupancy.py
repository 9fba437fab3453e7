"""Occupancy values of motion primitives: the functional core of tentarl (METHOD sections 2, 4, 8).

Offline, :func:`classify_voxels` lists, for every trajectory ``j``, the voxels of the ego grid
that lie in its Priority or Support region: a flat list of ``L`` entries
``(trajectory j, voxel v, sample m, weight beta, priority flag)``. Online,
:func:`occupancy_values` turns a batch of voxel occupancies ``sigma [..., V]`` into one value
per trajectory ``H [..., K]`` in ``[0, 1]``:

* crash index ``u_j = min{m_e : priority_e and sigma_{v_e} > 0}`` (``T`` when free);
* ``alpha_e = sigma_{v_e}`` if ``m_e < u_j`` else ``sigma_max``;
* ``H_j = sum_e alpha_e beta_e / (sigma_max W_j)`` with ``W_j = sum_e beta_e``.

Two implementations sit behind one API: ``method="dense"`` gathers all ``L`` entries (best on a
GPU); ``method="sparse"`` touches only the entries of occupied voxels through a voxel-sorted
(CSR) index, using the equivalent form
``H_j = (sum_{e: m_e < u_j} sigma beta + sigma_max Wtail_j(u_j)) / (sigma_max W_j)``
(best on a CPU). ``method="auto"`` picks sparse on CPU and dense on CUDA.

Examples:
    >>> import torch
    >>> from tentarl.grid import EgoGrid
    >>> from tentarl.occupancy import classify_voxels, occupancy_values
    >>> from tentarl.primitives import MotionPrimitives
    >>> prims = MotionPrimitives.from_preset("turtlebot3")
    >>> grid = EgoGrid.from_preset("turtlebot3")
    >>> voxels = classify_voxels(prims.samples, grid.centers(), tau_priority=0.25, tau_support=0.5)
    >>> sigma = torch.zeros(2, grid.num_voxels)
    >>> sigma[1] = grid.voxelize(torch.tensor([[1.05, 0.05, 0.15]]))  # a point 1 m ahead
    >>> H = occupancy_values(sigma, voxels)
    >>> H.shape, float(H[0].max()), bool(H[1, prims.action_index(i_v=4, i_w=10)] > 0.5)
    (torch.Size([2, 105]), 0.0, True)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import torch

from tentarl.grid import Box, EgoGrid
from tentarl.primitives import MotionPrimitives

__all__ = [
    "VoxelClassification",
    "classify_voxels",
    "occupancy_values",
    "crash_indices",
    "TrajectoryOccupancy",
]

Method = Literal["auto", "dense", "sparse"]
SupportWeight = float | Callable[[torch.Tensor], torch.Tensor] | None

_CHUNK_ELEMENTS = 4_000_000  # K-chunk size of the offline classification (memory bound)


def _candidates(centers: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """Indices of the voxel centres inside the box [lo, hi] (a chunk's reach), as int64."""
    return torch.nonzero(((centers >= lo) & (centers <= hi)).all(-1)).squeeze(1)


@dataclass(frozen=True)
class _SparseIndex:
    """Voxel-sorted (CSR) view of the entries plus per-trajectory weight tables."""

    voxel_ptr: torch.Tensor  # [V + 1] int64
    trajectory_sample: torch.Tensor  # [L] int64 j * T + m, entries sorted by voxel
    priority: torch.Tensor  # [L] bool
    weight: torch.Tensor  # [L] float
    total_weight: torch.Tensor  # [K]
    tail_weight: torch.Tensor  # [K * (T + 1)], flat: Wtail_j(u) at j * (T + 1) + u


class VoxelClassification:
    """The flat entry list of :func:`classify_voxels` (all tensors of shape ``[L]``).

    Attributes:
        trajectory: int64 trajectory index ``j`` of each entry.
        voxel: int64 flat voxel index ``v``.
        sample: int64 sample index ``m`` (0-based: sample ``m`` is ``p_{j, m+1}``).
        priority: bool, ``True`` for a Priority entry.
        weight: float ``beta``.
        num_trajectories: ``K``.
        num_samples: ``T``.
        num_voxels: ``V``, the size of the grid the entries index into.

    Examples:
        >>> import torch
        >>> from tentarl.occupancy import VoxelClassification
        >>> vc = VoxelClassification(trajectory=torch.tensor([0, 0]), voxel=torch.tensor([3, 5]),
        ...     sample=torch.tensor([0, 1]), priority=torch.tensor([True, False]),
        ...     weight=torch.tensor([1.0, 0.5]), num_trajectories=1, num_samples=2, num_voxels=8)
        >>> vc.num_entries, vc.total_weight.tolist()
        (2, [1.5])
    """

    def __init__(
        self,
        *,
        trajectory: torch.Tensor,
        voxel: torch.Tensor,
        sample: torch.Tensor,
        priority: torch.Tensor,
        weight: torch.Tensor,
        num_trajectories: int,
        num_samples: int,
        num_voxels: int,
    ) -> None:
        L = trajectory.shape[0]
        for name, t in (("voxel", voxel), ("sample", sample), ("priority", priority), ("weight", weight)):
            if t.shape != (L,):
                raise ValueError(f"{name} must have shape [{L}] like trajectory, got {tuple(t.shape)}")
        self.trajectory = trajectory.long()
        self.voxel = voxel.long()
        self.sample = sample.long()
        self.priority = priority.bool()
        self.weight = weight
        self.num_trajectories = int(num_trajectories)
        self.num_samples = int(num_samples)
        self.num_voxels = int(num_voxels)
        self._sparse_cache: dict[tuple, _SparseIndex] = {}

    def __repr__(self) -> str:
        return (
            f"VoxelClassification(entries={self.num_entries}, trajectories={self.num_trajectories}, "
            f"samples={self.num_samples}, voxels={self.num_voxels}, priority={int(self.priority.sum())})"
        )

    @property
    def num_entries(self) -> int:
        """``L``, the number of (trajectory, voxel, sample) entries."""
        return int(self.trajectory.shape[0])

    @property
    def device(self) -> torch.device:
        """The device of the entry tensors."""
        return self.trajectory.device

    @property
    def total_weight(self) -> torch.Tensor:
        """``W_j = sum of beta over j's entries``, shape ``[K]``."""
        out = torch.zeros(self.num_trajectories, dtype=self.weight.dtype, device=self.device)
        return out.index_add_(0, self.trajectory, self.weight)

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> VoxelClassification:
        """A copy on ``device`` with weights cast to ``dtype`` (index tensors stay int64).

        Examples:
            >>> import torch
            >>> from tentarl.occupancy import classify_voxels
            >>> vc = classify_voxels(torch.zeros(1, 1, 3), torch.zeros(1, 3), tau_priority=0.1,
            ...                      tau_support=0.2)
            >>> vc.to(dtype=torch.float64).weight.dtype
            torch.float64
        """
        return VoxelClassification(
            trajectory=self.trajectory.to(device),
            voxel=self.voxel.to(device),
            sample=self.sample.to(device),
            priority=self.priority.to(device),
            weight=self.weight.to(device=device, dtype=dtype or self.weight.dtype),
            num_trajectories=self.num_trajectories,
            num_samples=self.num_samples,
            num_voxels=self.num_voxels,
        )

    def sparse_index(self, *, device: torch.device, dtype: torch.dtype) -> _SparseIndex:
        """The voxel-sorted index used by the sparse path (built once per device and dtype)."""
        key = (str(device), dtype)
        if key not in self._sparse_cache:
            K, T, V = self.num_trajectories, self.num_samples, self.num_voxels
            order = torch.argsort(self.voxel * (K * T) + self.trajectory * T + self.sample)
            counts = torch.bincount(self.voxel, minlength=V)
            ptr = torch.zeros(V + 1, dtype=torch.long)
            ptr[1:] = counts.cumsum(0)
            weight = self.weight.to(torch.float64)
            per_sample = torch.zeros(K * T, dtype=torch.float64).index_add_(
                0, self.trajectory * T + self.sample, weight
            ).reshape(K, T)
            tail = torch.zeros(K, T + 1, dtype=torch.float64)
            tail[:, :T] = per_sample.flip(1).cumsum(1).flip(1)
            self._sparse_cache[key] = _SparseIndex(
                voxel_ptr=ptr.to(device),
                trajectory_sample=(self.trajectory * T + self.sample)[order].to(device),
                priority=self.priority[order].to(device),
                weight=self.weight[order].to(device=device, dtype=dtype),
                total_weight=tail[:, 0].to(device=device, dtype=dtype),
                tail_weight=tail.reshape(-1).to(device=device, dtype=dtype),
            )
        return self._sparse_cache[key]


def _check_threshold(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return float(value)


def _check_points(name: str, t: torch.Tensor, ndim: int) -> None:
    if not isinstance(t, torch.Tensor) or t.ndim != ndim or t.shape[-1] != 3:
        shape = "[K, T, 3]" if ndim == 3 else "[V, 3]"
        got = tuple(t.shape) if isinstance(t, torch.Tensor) else type(t).__name__
        raise ValueError(f"{name} must be a tensor of shape {shape}, got {got}")
    if t.numel() == 0:
        raise ValueError(f"{name} is empty: shape {tuple(t.shape)}")
    if not torch.isfinite(t).all():
        raise ValueError(f"{name} holds non-finite values")


def _support_weights(d: torch.Tensor, tau_p: float, tau_s: float, support_weight: SupportWeight) -> torch.Tensor:
    if support_weight is None:
        return 1.0 - (d - tau_p) / (tau_s - tau_p)
    if callable(support_weight):
        w = support_weight(d)
        if not isinstance(w, torch.Tensor) or w.shape != d.shape:
            raise ValueError("support_weight callable must return a tensor shaped like its distance input")
        return w.to(d.dtype)
    return torch.full_like(d, _check_threshold("support_weight", support_weight))


def _box_offsets(name: str, box: Box | None) -> tuple[tuple[float, float], ...]:
    if box is None:
        raise ValueError(f'mode="box" needs {name}=((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))')
    try:
        out = tuple((float(lo), float(hi)) for lo, hi in box)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi)), got {box!r}") from None
    if len(out) != 3 or any(not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) for lo, hi in out):
        raise ValueError(f"{name} must hold three finite (lo, hi) pairs with lo < hi, got {box!r}")
    return out


def classify_voxels(
    samples: torch.Tensor,
    centers: torch.Tensor,
    *,
    tau_priority: float | None = None,
    tau_support: float | None = None,
    priority_weight: float = 1.0,
    support_weight: SupportWeight = None,
    mode: Literal["radius", "box"] = "radius",
    priority_box: Box | None = None,
    support_box: Box | None = None,
) -> VoxelClassification:
    """Lists the Priority and Support voxels of every trajectory (METHOD section 2).

    Radius mode (the paper, default): with ``d = min_i ||c_v - p_{j,i}||`` and ``m`` its argmin
    (ties -> smallest ``i``), voxel ``v`` is a Priority voxel of ``j`` if ``d < tau_priority``
    and a Support voxel if ``tau_priority <= d < tau_support``; each (j, v) pair appears once.

    Box mode (the authors' IROS-22 code): for every sample ``p_{j,i}``, each voxel whose centre
    lies strictly inside ``priority_box`` gives a Priority entry ``(j, v, m=i)``, and each
    other voxel strictly inside ``support_box`` a Support entry. The boxes are axis-aligned in R;
    their x and y ranges are offsets from the sample point, their z range is an absolute height
    band (the authors' boxes stand on the floor). A voxel may appear for several samples of one
    trajectory. The default Support weight falls off linearly with the box-normalised distance
    ``s`` (0 on the Priority box, 1 on the Support box): ``beta = 1 - s``.

    Args:
        samples: trajectory samples ``[K, T, 3]`` in R.
        centers: voxel centres ``[V, 3]`` (e.g. :meth:`tentarl.grid.EgoGrid.centers`).
        tau_priority: Priority radius (radius mode).
        tau_support: Support radius, larger than ``tau_priority`` (radius mode).
        priority_weight: ``beta`` of Priority entries.
        support_weight: ``None`` for the linear fall-off
            ``1 - (d - tau_P) / (tau_S - tau_P)``, a float for a constant, or a callable
            mapping distances to weights.
        mode: ``"radius"`` or ``"box"``.
        priority_box: box mode's Priority box ``((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))``.
        support_box: box mode's Support box, containing the Priority box.

    Returns:
        A :class:`VoxelClassification`, entries sorted by (trajectory, sample, voxel).

    Raises:
        ValueError: on wrong shapes, non-finite values, non-positive thresholds,
            ``tau_priority >= tau_support``, missing boxes, or a trajectory with no voxel.

    Examples:
        >>> import torch
        >>> from tentarl.occupancy import classify_voxels
        >>> samples = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
        >>> centers = torch.tensor([[0.1, 0.0, 0.0], [1.0, 0.3, 0.0], [3.0, 0.0, 0.0]])
        >>> vc = classify_voxels(samples, centers, tau_priority=0.2, tau_support=0.5)
        >>> vc.voxel.tolist(), vc.sample.tolist(), vc.priority.tolist()
        ([0, 1], [0, 1], [True, False])
        >>> [round(w, 3) for w in vc.weight.tolist()]
        [1.0, 0.667]
    """
    _check_points("samples", samples, 3)
    _check_points("centers", centers, 2)
    pw = _check_threshold("priority_weight", priority_weight)
    K, T, _ = samples.shape
    V = centers.shape[0]
    dtype = samples.dtype if samples.is_floating_point() else torch.float32
    s64, c64 = samples.double().cpu(), centers.double().cpu()
    chunk = max(1, min(8, _CHUNK_ELEMENTS // (T * V)))
    parts: list[tuple[torch.Tensor, ...]] = []
    if mode == "radius":
        if tau_priority is None or tau_support is None:
            raise ValueError('mode="radius" needs tau_priority and tau_support')
        tau_p = _check_threshold("tau_priority", tau_priority)
        tau_s = _check_threshold("tau_support", tau_support)
        if tau_p >= tau_s:
            raise ValueError(f"tau_priority ({tau_p}) must be smaller than tau_support ({tau_s})")
        for k0 in range(0, K, chunk):
            sk = s64[k0 : k0 + chunk]
            cand = _candidates(c64, sk.reshape(-1, 3).amin(0) - tau_s, sk.reshape(-1, 3).amax(0) + tau_s)
            dist = torch.cdist(sk, c64[cand].expand(sk.shape[0], -1, 3))  # [k, T, V']
            d, m = dist.min(dim=1)  # first minimum: ties -> smallest sample index
            j, v = torch.nonzero(d < tau_s, as_tuple=True)
            dd = d[j, v]
            prio = dd < tau_p
            w = torch.where(prio, torch.full_like(dd, pw), _support_weights(dd, tau_p, tau_s, support_weight))
            parts.append((j + k0, cand[v], m[j, v], prio, w))
    elif mode == "box":
        (px, py, pz) = _box_offsets("priority_box", priority_box)
        (sx, sy, sz) = _box_offsets("support_box", support_box)
        if not (sx[0] <= px[0] and px[1] <= sx[1] and sy[0] <= py[0] and py[1] <= sy[1] and sz[0] <= pz[0] and pz[1] <= sz[1]):
            raise ValueError(f"support_box {support_box!r} must contain priority_box {priority_box!r}")
        for k0 in range(0, K, chunk):
            sk = s64[k0 : k0 + chunk]
            lo = sk.reshape(-1, 3).amin(0) + torch.tensor([sx[0], sy[0], 0.0], dtype=torch.float64)
            hi = sk.reshape(-1, 3).amax(0) + torch.tensor([sx[1], sy[1], 0.0], dtype=torch.float64)
            lo[2], hi[2] = sz[0], sz[1]
            cand = _candidates(c64, lo, hi)
            cc = c64[cand]
            rel = cc[None, None] - sk[:, :, None]  # [k, T, V', 3]
            rel[..., 2] = cc[:, 2]  # z is an absolute height band
            lo_p = torch.tensor([px[0], py[0], pz[0]], dtype=torch.float64)
            hi_p = torch.tensor([px[1], py[1], pz[1]], dtype=torch.float64)
            lo_s = torch.tensor([sx[0], sy[0], sz[0]], dtype=torch.float64)
            hi_s = torch.tensor([sx[1], sy[1], sz[1]], dtype=torch.float64)
            in_p = ((rel > lo_p) & (rel < hi_p)).all(-1)
            in_s = ((rel > lo_s) & (rel < hi_s)).all(-1)
            j, m, v = torch.nonzero(in_s, as_tuple=True)
            prio = in_p[j, m, v]
            r = rel[j, m, v]
            # box-normalised distance: 0 inside the priority range of an axis, 1 on the support edge
            below = ((lo_p - r) / (lo_p - lo_s).clamp_min(1e-12)).clamp_min(0)
            above = ((r - hi_p) / (hi_s - hi_p).clamp_min(1e-12)).clamp_min(0)
            s = torch.maximum(below, above).amax(-1).clamp(0, 1)
            if support_weight is None:
                sw = 1.0 - s
            else:
                sw = _support_weights(s, 0.0, 1.0, support_weight)
            w = torch.where(prio, torch.full_like(s, pw), sw)
            parts.append((j + k0, cand[v], m, prio, w))
    else:
        raise ValueError(f'mode must be "radius" or "box", got {mode!r}')
    j, v, m, prio, w = (torch.cat(p) for p in zip(*parts))
    order = torch.argsort((j * T + m) * V + v)
    j, v, m, prio, w = j[order], v[order], m[order], prio[order], w[order]
    if torch.any(w < 0) or not torch.isfinite(w).all():
        raise ValueError("support_weight produced negative or non-finite weights")
    totals = torch.zeros(K, dtype=torch.float64).index_add_(0, j, w)
    empty = torch.nonzero(totals <= 0).flatten()
    if empty.numel():
        j0 = int(empty[0])
        raise ValueError(
            f"trajectory {j0} (of {K}; {empty.numel()} in all) has no Priority or Support voxel "
            f"(total weight 0); its last sample is {samples[j0, -1].tolist()}: enlarge the grid or "
            "the thresholds"
        )
    return VoxelClassification(
        trajectory=j.to(samples.device),
        voxel=v.to(samples.device),
        sample=m.to(samples.device),
        priority=prio.to(samples.device),
        weight=w.to(device=samples.device, dtype=dtype),
        num_trajectories=K,
        num_samples=T,
        num_voxels=V,
    )


def _check_occupancy(sigma: torch.Tensor, voxels: VoxelClassification, sigma_max: float) -> None:
    if not isinstance(sigma, torch.Tensor) or sigma.ndim < 1 or sigma.shape[-1] != voxels.num_voxels:
        got = tuple(sigma.shape) if isinstance(sigma, torch.Tensor) else type(sigma).__name__
        raise ValueError(f"voxel_occupancy must have shape [..., {voxels.num_voxels}] (the grid's V), got {got}")
    if not sigma.is_floating_point():
        raise ValueError(f"voxel_occupancy must be a floating-point tensor, got {sigma.dtype}")


def _check_values(values: torch.Tensor, sigma_max: float) -> None:
    bad = ~((values >= 0) & (values <= sigma_max))  # also catches NaN
    if bool(bad.any()):
        first = float(values[bad][0])
        raise ValueError(
            f"voxel_occupancy values must lie in [0, sigma_max={sigma_max}]; found {first} "
            f"({int(bad.sum())} bad voxels)"
        )


def _dense(sigma: torch.Tensor, voxels: VoxelClassification, sigma_max: float, *,
           check: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """All-entries gather: sigma [B, V] -> (H [B, K], u [B, K]).

    ``check=False`` skips the value check (a read of the device) for occupancy built by
    :meth:`tentarl.grid.EgoGrid.voxelize`, which lies in ``[0, sigma_max]`` by construction.
    """
    if check:
        _check_values(sigma, sigma_max)
    B = sigma.shape[0]
    K, T = voxels.num_trajectories, voxels.num_samples
    traj = voxels.trajectory.expand(B, -1)
    g = sigma[:, voxels.voxel]  # [B, L]
    hit = voxels.priority & (g > 0)
    m = torch.where(hit, voxels.sample, torch.full_like(voxels.sample, T))
    u = torch.full((B, K), T, dtype=torch.long, device=sigma.device)
    u.scatter_reduce_(1, traj, m, reduce="amin")
    alpha = torch.where(voxels.sample < u.gather(1, traj), g, torch.full_like(g, sigma_max))
    weight = voxels.weight.to(sigma.dtype)
    num = torch.zeros(B, K, dtype=sigma.dtype, device=sigma.device).scatter_add_(1, traj, alpha * weight)
    total = torch.zeros(K, dtype=sigma.dtype, device=sigma.device).index_add_(0, voxels.trajectory, weight)
    return num / (sigma_max * total), u


def _occupied(flat: torch.Tensor) -> torch.Tensor:
    """Flat indices of the non-zero entries of ``flat`` (NaN counts as non-zero).

    ``torch.nonzero`` over millions of floats dominates the sparse path, so the mask is packed
    8 voxels to an int64 word first: only the few non-zero words are expanded and re-checked.
    """
    mask = flat.bool()  # NaN is truthy, so NaN voxels are found and rejected by the value check
    if mask.numel() % 8 or not mask.is_contiguous():
        return torch.nonzero(mask).squeeze(1)
    words = torch.nonzero(mask.view(torch.int64)).squeeze(1)
    pos = (words.unsqueeze(1) * 8 + torch.arange(8, device=flat.device)).reshape(-1)
    return pos.masked_select(mask.index_select(0, pos))


def _sparse(sigma: torch.Tensor, voxels: VoxelClassification, sigma_max: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Occupied-entries path through the voxel-sorted index: sigma [B, V] -> (H, u)."""
    B, V = sigma.shape
    flat = sigma.reshape(-1)
    occ = _occupied(flat)
    vals = flat.index_select(0, occ)
    _check_values(vals, sigma_max)
    return _sparse_entries(occ, vals, B, voxels, sigma_max)


def _sparse_entries(
    occ: torch.Tensor, vals: torch.Tensor, B: int, voxels: VoxelClassification, sigma_max: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """The sparse path from the occupied voxels: global indices ``b * V + v`` and values -> (H, u)."""
    idx = voxels.sparse_index(device=vals.device, dtype=vals.dtype)
    V = voxels.num_voxels
    K, T = voxels.num_trajectories, voxels.num_samples
    sigma = vals  # device and dtype of the result
    b = torch.div(occ, V, rounding_mode="floor")
    v = occ - b * V
    start = idx.voxel_ptr.index_select(0, v)
    counts = idx.voxel_ptr.index_select(0, v + 1) - start
    owner = torch.repeat_interleave(counts)  # occupied-voxel index of each touched entry
    shift = start - (torch.cumsum(counts, 0) - counts)
    entry = torch.arange(owner.shape[0], device=sigma.device) + shift.index_select(0, owner)
    # slot = (b * K + j) * T + m: batch element, trajectory and sample of each touched entry
    slot = (b * (K * T)).index_select(0, owner) + idx.trajectory_sample.index_select(0, entry)
    key = torch.div(slot, T, rounding_mode="floor")
    m = slot - key * T
    u = torch.full((B * K,), T, dtype=torch.long, device=sigma.device)
    u.scatter_reduce_(0, key, torch.where(idx.priority.index_select(0, entry), m, T), reduce="amin")
    weight = vals.index_select(0, owner) * idx.weight.index_select(0, entry)
    contrib = torch.where(m < u.index_select(0, key), weight, 0.0)
    num = torch.zeros(B * K, dtype=sigma.dtype, device=sigma.device).index_add_(0, key, contrib)
    tail_at = (torch.arange(K, device=sigma.device) * (T + 1)).repeat(B) + u
    num = num + sigma_max * idx.tail_weight.index_select(0, tail_at)
    H = num.reshape(B, K) / (sigma_max * idx.total_weight)
    return H, u.reshape(B, K)


def _run(sigma: torch.Tensor, voxels: VoxelClassification, sigma_max: float, method: Method) -> tuple[torch.Tensor, torch.Tensor]:
    _check_occupancy(sigma, voxels, sigma_max)
    sm = _check_threshold("sigma_max", sigma_max)
    if method not in ("auto", "dense", "sparse"):
        raise ValueError(f'method must be "auto", "dense" or "sparse", got {method!r}')
    if voxels.device != sigma.device:
        raise ValueError(
            f"voxel_occupancy is on {sigma.device} but the classification is on {voxels.device}: "
            "move one with .to(device)"
        )
    if method == "auto":
        method = "dense" if sigma.device.type == "cuda" else "sparse"
    batch = sigma.shape[:-1]
    flat = sigma.reshape(-1, sigma.shape[-1])
    H, u = (_dense if method == "dense" else _sparse)(flat, voxels, sm)
    K = voxels.num_trajectories
    return H.reshape(*batch, K), u.reshape(*batch, K)


def occupancy_values(
    voxel_occupancy: torch.Tensor,
    voxels: VoxelClassification,
    *,
    sigma_max: float = 1.0,
    method: Method = "auto",
) -> torch.Tensor:
    """Occupancy value ``H [..., K]`` of every trajectory (METHOD section 4).

    Args:
        voxel_occupancy: ``sigma [..., V]`` with any leading batch shape, values in
            ``[0, sigma_max]`` (e.g. :meth:`tentarl.grid.EgoGrid.voxelize`).
        voxels: the classification of :func:`classify_voxels`, on the same device.
        sigma_max: the saturation count of a voxel.
        method: ``"sparse"`` (occupied entries only; fastest on CPU), ``"dense"`` (all
            entries; fastest on GPU) or ``"auto"`` (sparse on CPU, dense on CUDA).

    Returns:
        ``H`` in ``[0, 1]``, shape ``[..., K]``, dtype of ``voxel_occupancy``.

    Raises:
        ValueError: on a wrong last dimension, values outside ``[0, sigma_max]`` (or NaN), a
            non-positive ``sigma_max``, an unknown method, or mismatched devices.

    Examples:
        >>> import torch
        >>> from tentarl.occupancy import classify_voxels, occupancy_values
        >>> samples = torch.tensor([[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]])
        >>> centers = torch.tensor([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.4, 0.0]])
        >>> vc = classify_voxels(samples, centers, tau_priority=0.2, tau_support=0.5)
        >>> H = occupancy_values(torch.tensor([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]), vc)
        >>> [round(h, 4) for h in H[:, 0].tolist()]  # support clutter only; blocked from sample 2 on
        [0.1429, 0.5714]
    """
    return _run(voxel_occupancy, voxels, sigma_max, method)[0]


def crash_indices(
    voxel_occupancy: torch.Tensor,
    voxels: VoxelClassification,
    *,
    sigma_max: float = 1.0,
    method: Method = "auto",
) -> torch.Tensor:
    """Crash index ``u [..., K]``: the first sample whose Priority region is occupied (``T`` if none).

    Examples:
        >>> import torch
        >>> from tentarl.occupancy import classify_voxels, crash_indices
        >>> samples = torch.tensor([[[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]])
        >>> centers = torch.tensor([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
        >>> vc = classify_voxels(samples, centers, tau_priority=0.2, tau_support=0.5)
        >>> crash_indices(torch.tensor([[0.0, 0.0], [0.0, 1.0]]), vc).tolist()
        [[2], [1]]
    """
    return _run(voxel_occupancy, voxels, sigma_max, method)[1]


class TrajectoryOccupancy(torch.nn.Module):
    """Primitives + grid + classification as a module: ``sigma [..., V] -> H [..., K]``.

    Holds the entry list as buffers, so ``.to(device)`` and ``state_dict()`` carry it.

    Args:
        primitives: the motion primitives.
        grid: the ego grid.
        tau_priority: Priority radius (radius mode).
        tau_support: Support radius (radius mode).
        priority_weight: ``beta`` of Priority entries.
        support_weight: see :func:`classify_voxels`.
        mode: ``"radius"`` or ``"box"``.
        priority_box: box mode's Priority box.
        support_box: box mode's Support box.
        sigma_max: saturation count.
        method: ``"auto"``, ``"dense"`` or ``"sparse"``.

    Examples:
        >>> import torch
        >>> from tentarl.occupancy import TrajectoryOccupancy
        >>> occ = TrajectoryOccupancy.from_preset("turtlebot3")
        >>> occ(torch.zeros(4, occ.grid.num_voxels)).shape
        torch.Size([4, 105])
    """

    def __init__(
        self,
        primitives: MotionPrimitives,
        grid: EgoGrid,
        *,
        tau_priority: float | None = None,
        tau_support: float | None = None,
        priority_weight: float = 1.0,
        support_weight: SupportWeight = None,
        mode: Literal["radius", "box"] = "radius",
        priority_box: Box | None = None,
        support_box: Box | None = None,
        sigma_max: float = 1.0,
        method: Method = "auto",
    ) -> None:
        super().__init__()
        self.primitives = primitives
        self.grid = grid
        self.sigma_max = _check_threshold("sigma_max", sigma_max)
        if method not in ("auto", "dense", "sparse"):
            raise ValueError(f'method must be "auto", "dense" or "sparse", got {method!r}')
        self.method = method
        try:
            vc = classify_voxels(
                primitives.samples,
                grid.centers(dtype=primitives.samples.dtype),
                tau_priority=tau_priority,
                tau_support=tau_support,
                priority_weight=priority_weight,
                support_weight=support_weight,
                mode=mode,
                priority_box=priority_box,
                support_box=support_box,
            )
        except ValueError as err:
            if "has no Priority or Support voxel" in str(err):
                j = int(str(err).split()[1])
                raise ValueError(f"{err} [action {primitives.actions[j].tolist()}]") from None
            raise
        self.num_trajectories = vc.num_trajectories
        self.num_samples = vc.num_samples
        self.num_voxels = vc.num_voxels
        for name in ("trajectory", "voxel", "sample", "priority", "weight"):
            self.register_buffer(name, getattr(vc, name))
        self._classification: VoxelClassification | None = None

    @classmethod
    def from_preset(cls, name: str, *, mode: Literal["radius", "box"] = "radius",
                    primitives: MotionPrimitives | None = None, **kwargs) -> TrajectoryOccupancy:
        """The encoder of a robot preset (its primitives, grid, thresholds or boxes).

        ``primitives``: use these (e.g. an env's ``env.primitives``) instead of building the preset's.

        Examples:
            >>> from tentarl.occupancy import TrajectoryOccupancy
            >>> TrajectoryOccupancy.from_preset("turtlebot3", mode="box").num_trajectories
            105
        """
        from tentarl.primitives import get_preset

        p = get_preset(name)
        prims = primitives if primitives is not None else MotionPrimitives.from_preset(name)
        if mode == "box":
            prims = MotionPrimitives(prims.actions, prims.samples * torch.tensor([1.0, 1.0, 0.0]), prims.n_v, prims.n_w)
            kwargs.setdefault("priority_box", p.priority_box)
            kwargs.setdefault("support_box", p.support_box)
        else:
            kwargs.setdefault("tau_priority", p.tau_priority)
            kwargs.setdefault("tau_support", p.tau_support)
        return cls(prims, EgoGrid.from_preset(name), mode=mode, **kwargs)

    @property
    def classification(self) -> VoxelClassification:
        """The entry list as a :class:`VoxelClassification` on the module's device."""
        vc = self._classification
        if vc is None or vc.device != self.trajectory.device or vc.weight.dtype != self.weight.dtype:
            vc = VoxelClassification(
                trajectory=self.trajectory,
                voxel=self.voxel,
                sample=self.sample,
                priority=self.priority,
                weight=self.weight,
                num_trajectories=self.num_trajectories,
                num_samples=self.num_samples,
                num_voxels=self.num_voxels,
            )
            self._classification = vc
        return vc

    def forward(self, voxel_occupancy: torch.Tensor) -> torch.Tensor:
        """``H [..., K]`` of ``voxel_occupancy [..., V]``."""
        return occupancy_values(voxel_occupancy, self.classification, sigma_max=self.sigma_max, method=self.method)

    def encode_points(
        self,
        points: torch.Tensor,
        *,
        valid: torch.Tensor | None = None,
        footprint: Box | None = None,
    ) -> torch.Tensor:
        """``H [..., K]`` of sensor points ``[..., P, 3]`` in R: ``forward(grid.voxelize(points, ...))``.

        The same values as voxelizing then calling the module, bit for bit. On the sparse path
        (CPU) the dense ``[..., V]`` grid is never built: the occupied voxels come straight from
        :meth:`tentarl.grid.EgoGrid.occupied_voxels` (a sort of the kept points), which skips
        zeroing, filling and scanning ``V`` voxels per observation.

        Args:
            points: points ``[..., P, 3]`` (robot frame R), on the module's device.
            valid: optional mask ``[..., P]``.
            footprint: optional box whose points are dropped (the robot's body).

        Examples:
            >>> import torch
            >>> from tentarl.occupancy import TrajectoryOccupancy
            >>> occ = TrajectoryOccupancy.from_preset("turtlebot3")
            >>> pts = torch.tensor([[[1.0, 0.0, 0.1], [0.5, 0.3, 0.1]]])
            >>> bool(torch.equal(occ.encode_points(pts), occ(occ.grid.voxelize(pts))))
            True
        """
        method = self.method
        if method == "auto":
            method = "dense" if points.device.type == "cuda" else "sparse"
        vc = self.classification
        if vc.device != points.device:
            raise ValueError(
                f"points are on {points.device} but the classification is on {vc.device}: move one with .to(device)"
            )
        if method == "dense":  # fixed shapes and no value check: nothing waits for a GPU
            sigma = self.grid.voxelize(points, valid=valid, footprint=footprint, sigma_max=self.sigma_max)
            H, _ = _dense(sigma.reshape(-1, self.grid.num_voxels), vc, self.sigma_max, check=False)
            return H.reshape(*points.shape[:-2], self.num_trajectories)
        index, value, rows = self.grid.occupied_voxels(points, valid=valid, footprint=footprint, sigma_max=self.sigma_max)
        H, _ = _sparse_entries(index, value, rows, vc, self.sigma_max)
        return H.reshape(*points.shape[:-2], self.num_trajectories)

    def crash_indices(self, voxel_occupancy: torch.Tensor) -> torch.Tensor:
        """Crash index ``u [..., K]`` of ``voxel_occupancy [..., V]``."""
        return crash_indices(voxel_occupancy, self.classification, sigma_max=self.sigma_max, method=self.method)
