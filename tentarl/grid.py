"""The robot-centred voxel grid (METHOD sections 2 and 3).

An :class:`EgoGrid` is an axis-aligned box in the robot frame R cut into cubic voxels of edge
``resolution``; voxel ``(ix, iy, iz)`` has the flat index ``v = (ix * ny + iy) * nz + iz``.
:meth:`EgoGrid.voxelize` maps batched sensor points ``[..., P, 3]`` to the voxel occupancy
``sigma [..., V]``: the number of points per voxel clipped at ``sigma_max``, with points outside
the grid, non-finite points, masked-out points and points inside the robot's footprint dropped.

Examples:
    >>> import torch
    >>> from tentarl.grid import EgoGrid
    >>> grid = EgoGrid.from_preset("turtlebot3")
    >>> grid.shape, grid.num_voxels
    ((60, 62, 11), 40920)
    >>> sigma = grid.voxelize(torch.tensor([[1.05, 0.05, 0.15], [1.06, 0.04, 0.17]]))
    >>> float(sigma.sum()), int(sigma.argmax()) == int(grid.index_of(torch.tensor([1.05, 0.05, 0.15])))
    (1.0, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from tentarl.primitives import MotionPrimitives, get_preset

__all__ = ["EgoGrid", "Box"]

Box = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


def _as_triple(name: str, value: Sequence[float]) -> tuple[float, float, float]:
    vals = tuple(float(v) for v in value)
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{name} must be three finite numbers (x, y, z), got {value!r}")
    return vals  # type: ignore[return-value]


def _check_box(name: str, box: Box) -> tuple[tuple[float, float], ...]:
    try:
        out = tuple((float(lo), float(hi)) for lo, hi in box)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi)), got {box!r}") from None
    if len(out) != 3 or any(not (lo <= hi) for lo, hi in out):
        raise ValueError(f"{name} must be ((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi)) with lo <= hi, got {box!r}")
    return out


class EgoGrid:
    """A robot-centred voxel grid: extent, resolution, centres and the point -> voxel map.

    Args:
        lower: the grid's lower corner (x, y, z) in R, metres.
        upper: the grid's upper corner; ``(upper - lower) / resolution`` is rounded to whole
            voxels.
        resolution: voxel edge in metres.

    Raises:
        ValueError: on a non-positive resolution or an empty extent.

    Examples:
        >>> from tentarl.grid import EgoGrid
        >>> g = EgoGrid(lower=(0.0, -1.0, 0.0), upper=(2.0, 1.0, 0.5), resolution=0.5)
        >>> g.shape, g.centers()[:2].tolist()
        ((4, 4, 1), [[0.25, -0.75, 0.25], [0.25, -0.25, 0.25]])
    """

    def __init__(self, *, lower: Sequence[float], upper: Sequence[float], resolution: float) -> None:
        if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a finite positive number, got {resolution!r}")
        lo = _as_triple("lower", lower)
        hi = _as_triple("upper", upper)
        counts = tuple(int(round((h - l) / resolution)) for l, h in zip(lo, hi))
        if any(c < 1 for c in counts):
            raise ValueError(f"empty grid: lower={lo}, upper={hi}, resolution={resolution}")
        self.lower = lo
        self.resolution = float(resolution)
        self.shape: tuple[int, int, int] = counts  # type: ignore[assignment]
        self.upper = tuple(l + c * self.resolution for l, c in zip(lo, counts))
        # (dtype, device) -> (offset, dims, strides): built once per device, not at every call
        self._constants: dict[tuple[torch.dtype, torch.device], tuple[torch.Tensor, ...]] = {}
        self._boxes: dict[tuple[Box, torch.dtype, torch.device], tuple[torch.Tensor, torch.Tensor]] = {}

    def __repr__(self) -> str:
        ext = ", ".join(f"[{l:.2f}, {h:.2f}]" for l, h in zip(self.lower, self.upper))
        return f"EgoGrid(extent={ext}, resolution={self.resolution}, shape={self.shape})"

    @property
    def num_voxels(self) -> int:
        """``V = nx * ny * nz``."""
        nx, ny, nz = self.shape
        return nx * ny * nz

    @classmethod
    def from_primitives(
        cls,
        primitives: MotionPrimitives,
        *,
        pad: float | Sequence[float],
        z_range: tuple[float, float],
        resolution: float,
    ) -> EgoGrid:
        """The default extent: the primitives' xy bounding box padded by the support region.

        Each xy bound is snapped outward to a multiple of ``resolution`` so that the padded box
        lies strictly inside the grid (``floor(hi / r) + 1`` and ``ceil(lo / r) - 1`` voxels).
        For the Turtlebot3 this reproduces the authors' grid x [-1.4, 4.6], y [-3.1, 3.1].

        Args:
            primitives: the motion primitives.
            pad: the support region's reach around a sample (one number, or (x, y)).
            z_range: (z_lo, z_hi) of the grid, e.g. just below the floor to the robot's
                height plus a margin.
            resolution: voxel edge in metres.

        Examples:
            >>> from tentarl.grid import EgoGrid
            >>> from tentarl.primitives import MotionPrimitives
            >>> g = EgoGrid.from_primitives(MotionPrimitives.from_preset("turtlebot3"), pad=0.5,
            ...                             z_range=(-0.1, 1.0), resolution=0.1)
            >>> g.shape
            (60, 62, 11)
        """
        pads = (float(pad), float(pad)) if isinstance(pad, (int, float)) else tuple(float(p) for p in pad)
        if len(pads) != 2 or any(not math.isfinite(p) or p < 0 for p in pads):
            raise ValueError(f"pad must be a non-negative number or (x, y) pair, got {pad!r}")
        xy = primitives.samples[..., :2].reshape(-1, 2).double()
        origin = torch.zeros(1, 2, dtype=torch.float64)
        xy = torch.cat([xy, origin])
        lo = (xy.min(dim=0).values - torch.tensor(pads, dtype=torch.float64)) / resolution
        hi = (xy.max(dim=0).values + torch.tensor(pads, dtype=torch.float64)) / resolution
        eps = 1e-6
        lo_v = [math.ceil(float(v) - eps) - 1 for v in lo]
        hi_v = [math.floor(float(v) + eps) + 1 for v in hi]
        z_lo, z_hi = float(z_range[0]), float(z_range[1])
        if not z_hi > z_lo:
            raise ValueError(f"z_range must be (lo, hi) with lo < hi, got {z_range!r}")
        return cls(
            lower=(lo_v[0] * resolution, lo_v[1] * resolution, z_lo),
            upper=(hi_v[0] * resolution, hi_v[1] * resolution, z_hi),
            resolution=resolution,
        )

    @classmethod
    def from_preset(cls, name: str) -> EgoGrid:
        """The default grid of a robot preset (support-box padding, floor to height + margin).

        Examples:
            >>> from tentarl.grid import EgoGrid
            >>> EgoGrid.from_preset("turtlebot3").num_voxels
            40920
        """
        preset = get_preset(name)
        (sx_lo, sx_hi), (sy_lo, sy_hi), (_, sz_hi) = preset.support_box
        pad = (max(-sx_lo, sx_hi), max(-sy_lo, sy_hi))
        r = preset.resolution
        return cls.from_primitives(
            MotionPrimitives.from_preset(name), pad=pad, z_range=(-r, sz_hi + r), resolution=r
        )

    def centers(self, *, dtype: torch.dtype = torch.float32, device: torch.device | str | None = None) -> torch.Tensor:
        """Voxel centres ``[V, 3]`` in flat-index order ``v = (ix * ny + iy) * nz + iz``.

        Examples:
            >>> from tentarl.grid import EgoGrid
            >>> [round(c, 2) for c in EgoGrid.from_preset("turtlebot3").centers()[0].tolist()]
            [-1.35, -3.05, -0.05]
        """
        axes = [
            torch.tensor(lo, dtype=torch.float64) + (torch.arange(n, dtype=torch.float64) + 0.5) * self.resolution
            for lo, n in zip(self.lower, self.shape)
        ]
        cx, cy, cz = torch.meshgrid(*axes, indexing="ij")
        return torch.stack([cx, cy, cz], dim=-1).reshape(-1, 3).to(dtype=dtype, device=device)

    def _flat_index(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(flat index as float, inside mask) of points ``[..., 3]``; NaN and inf are outside."""
        inv = 1.0 / self.resolution
        key = (points.dtype, points.device)
        if key not in self._constants:
            _, ny, nz = self.shape
            self._constants[key] = tuple(torch.tensor(v, dtype=points.dtype, device=points.device) for v in
                                         ([-l * inv for l in self.lower], list(self.shape), [ny * nz, nz, 1]))
        offset, dims, strides = self._constants[key]
        ijk = torch.floor(points * inv + offset)
        inside = ((ijk >= 0) & (ijk < dims)).all(dim=-1)  # comparisons with NaN are False
        return ijk @ strides, inside

    def index_of(self, points: torch.Tensor) -> torch.Tensor:
        """Flat voxel index of each point ``[..., 3]``; ``-1`` where outside or non-finite.

        Examples:
            >>> import torch
            >>> from tentarl.grid import EgoGrid
            >>> g = EgoGrid(lower=(0, 0, 0), upper=(1, 1, 1), resolution=0.5)
            >>> g.index_of(torch.tensor([[0.75, 0.25, 0.25], [2.0, 0.0, 0.0]])).tolist()
            [4, -1]
        """
        if points.shape[-1] != 3:
            raise ValueError(f"points must have a last dimension of 3, got shape {tuple(points.shape)}")
        if not points.is_floating_point():
            points = points.double()
        flat, inside = self._flat_index(points.double() if self.num_voxels >= 2**24 else points)
        return torch.where(inside, flat, -1.0).long()

    def voxelize(
        self,
        points: torch.Tensor,
        *,
        valid: torch.Tensor | None = None,
        footprint: Box | None = None,
        sigma_max: float = 1.0,
    ) -> torch.Tensor:
        """Voxel occupancy ``sigma [..., V]`` of batched points ``[..., P, 3]`` in R.

        ``sigma_v = min(#points in v, sigma_max)``. Points outside the grid, non-finite points,
        points with ``valid == False`` and points inside ``footprint`` are dropped. One
        ``scatter_add`` over all points of all batch elements.

        Args:
            points: points ``[..., P, 3]`` in the robot frame.
            valid: optional mask ``[..., P]``; ``False`` drops the point.
            footprint: optional box ``((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))``; points
                inside it (the robot's own body) are dropped.
            sigma_max: the count at which a voxel saturates (1 gives a binary grid).

        Returns:
            ``[..., V]`` in the dtype of ``points`` (float32 for integer input).

        Examples:
            >>> import torch
            >>> from tentarl.grid import EgoGrid
            >>> g = EgoGrid(lower=(0, 0, 0), upper=(1, 1, 1), resolution=0.5)
            >>> pts = torch.tensor([[[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [0.9, 0.9, 0.9]]])
            >>> g.voxelize(pts, sigma_max=5.0).tolist()
            [[2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]
        """
        # fixed shapes, no data-dependent op (nothing waits for a GPU): a dropped point writes
        # into one extra slot past the last voxel, which is cut off
        index, keep, rows, batch_shape, dtype = self._point_indices(points, valid=valid, footprint=footprint,
                                                                    sigma_max=sigma_max)
        V = self.num_voxels
        index = torch.where(keep, index, rows * V).reshape(-1)
        out = torch.zeros(rows * V + 1, dtype=dtype, device=points.device)
        if float(sigma_max) <= 1.0:
            out.index_fill_(0, index, float(sigma_max))  # a voxel with any point saturates
        else:
            out.index_add_(0, index, torch.ones(index.shape, dtype=dtype, device=points.device))
            out.clamp_(max=float(sigma_max))
        return out[:-1].reshape(*batch_shape, V)

    def occupied_voxels(
        self,
        points: torch.Tensor,
        *,
        valid: torch.Tensor | None = None,
        footprint: Box | None = None,
        sigma_max: float = 1.0,
    ) -> tuple[torch.Tensor, torch.Tensor, int]:
        """The non-zero entries of :meth:`voxelize` without the dense ``[..., V]`` tensor.

        A batch of observations occupies a few hundred voxels each out of tens of thousands;
        the sparse occupancy path (:meth:`tentarl.occupancy.TrajectoryOccupancy.encode_points`)
        needs only these, so the dense grid (and the search for its non-zero voxels) is skipped.

        Args:
            points, valid, footprint, sigma_max: as for :meth:`voxelize`.

        Returns:
            ``(index, value, rows)``: ascending global indices ``b * V + v`` (int64) of the
            occupied voxels over the ``rows`` flattened batch elements, and their occupancy
            ``sigma`` (dtype of :meth:`voxelize`). ``voxelize(...).reshape(-1)[index] == value``
            and every other entry is zero.

        Examples:
            >>> import torch
            >>> from tentarl.grid import EgoGrid
            >>> g = EgoGrid(lower=(0, 0, 0), upper=(1, 1, 1), resolution=0.5)
            >>> pts = torch.tensor([[[0.9, 0.9, 0.9], [0.1, 0.1, 0.1], [0.2, 0.2, 0.2]]])
            >>> index, value, rows = g.occupied_voxels(pts, sigma_max=5.0)
            >>> index.tolist(), value.tolist(), rows
            ([0, 7], [2.0, 1.0], 1)
        """
        kept, rows, _, dtype = self._kept_indices(points, valid=valid, footprint=footprint, sigma_max=sigma_max)
        if float(sigma_max) <= 1.0:
            index = torch.unique(kept, sorted=True)
            value = torch.full(index.shape, float(sigma_max), dtype=dtype, device=points.device)
        else:
            index, counts = torch.unique(kept, sorted=True, return_counts=True)
            value = counts.to(dtype).clamp_(max=float(sigma_max))
        return index, value, rows

    def _kept_indices(
        self, points: torch.Tensor, *, valid: torch.Tensor | None, footprint: Box | None, sigma_max: float
    ) -> tuple[torch.Tensor, int, torch.Size, torch.dtype]:
        """Global indices ``b * V + v`` (int64) of the kept points, rows, batch shape, sigma's dtype."""
        index, keep, rows, batch_shape, dtype = self._point_indices(points, valid=valid, footprint=footprint,
                                                                    sigma_max=sigma_max)
        return index.masked_select(keep), rows, batch_shape, dtype

    def _point_indices(
        self, points: torch.Tensor, *, valid: torch.Tensor | None, footprint: Box | None, sigma_max: float
    ) -> tuple[torch.Tensor, torch.Tensor, int, torch.Size, torch.dtype]:
        """Global index ``b * V + v`` (int64, ``[rows, P]``; 0 where dropped) of every point, the kept
        mask ``[rows, P]``, rows, batch shape and sigma's dtype."""
        if points.ndim < 2 or points.shape[-1] != 3:
            raise ValueError(f"points must have shape [..., P, 3], got {tuple(points.shape)}")
        if valid is not None and valid.shape != points.shape[:-1]:
            raise ValueError(
                f"valid must have shape {tuple(points.shape[:-1])} (points without the last dim), "
                f"got {tuple(valid.shape)}"
            )
        if not (isinstance(sigma_max, (int, float)) and math.isfinite(sigma_max) and sigma_max > 0):
            raise ValueError(f"sigma_max must be a finite positive number, got {sigma_max!r}")
        if not points.is_floating_point():
            points = points.float()
        if self.num_voxels >= 2**24 and points.dtype != torch.float64:
            points = points.double()  # float32 holds integers exactly only up to 2**24
        flat, keep = self._flat_index(points)
        if valid is not None:
            keep = keep & valid.to(torch.bool)
        if footprint is not None:
            box = _check_box("footprint", footprint)
            key = (box, points.dtype, points.device)
            if key not in self._boxes:
                (x0, x1), (y0, y1), (z0, z1) = box
                self._boxes[key] = (torch.tensor([x0, y0, z0], dtype=points.dtype, device=points.device),
                                    torch.tensor([x1, y1, z1], dtype=points.dtype, device=points.device))
            lo, hi = self._boxes[key]
            keep = keep & ~((points >= lo) & (points <= hi)).all(dim=-1)
        batch_shape = points.shape[:-2]
        num_points = points.shape[-2]
        V = self.num_voxels
        rows = math.prod(batch_shape)  # (not reshape(-1, P): ambiguous for a cloud of P = 0 points)
        # global index b * V + v of every kept point, then one fill (or count) over all batches
        flat = torch.where(keep, flat, 0.0).long().reshape(rows, num_points)  # int64: exact for any batch
        row_offset = (torch.arange(rows, device=points.device) * V)[:, None]
        return flat + row_offset, keep.reshape(rows, num_points), rows, batch_shape, points.dtype
