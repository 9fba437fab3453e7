"""The laser baselines' observations: down-sampled scan, Guldenring laser image, NavRep rings;
and the nearest return per sector around the robot (``observation.surround_sectors``).

Functional core (plain tensors, batched over any leading dims) plus one TorchRL transform per
representation. Input everywhere: the raw ranges ``[..., B]`` of a 2D LiDAR in metres, with
``+inf`` for "no return" and ``nan`` for a dropped beam (the env's
``("sensors", "lidar_ranges")``). METHOD section 5 states the three representations.
"""

from __future__ import annotations

import math
from typing import Literal

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs.transforms import Transform

from tentarl.transforms._utils import leaf_spec, unbounded_like

__all__ = [
    "normalize_scan",
    "laser_image",
    "ring_edges",
    "laser_rings",
    "LaserScan",
    "LaserImage",
    "LaserRings",
    "beam_sectors",
    "sector_ranges",
    "LaserSectors",
]

DEFAULT_RANGES_KEY = ("sensors", "lidar_ranges")


def _check_ranges(range_min: float, range_max: float) -> None:
    if not (math.isfinite(range_min) and math.isfinite(range_max) and 0 <= range_min < range_max):
        raise ValueError(f"need 0 <= range_min < range_max (finite), got {range_min!r}, {range_max!r}")


def normalize_scan(
    ranges: torch.Tensor, *, range_min: float, range_max: float, downsample: int = 4
) -> torch.Tensor:
    """Every ``downsample``-th beam, divided by ``range_max`` (METHOD 5, the ``laser`` input).

    No return (``+inf``, or anything beyond ``range_max``) gives 1; a dropped beam (``nan``) or
    a reading below ``range_min`` gives ``range_min / range_max``.

    Examples:
        >>> import torch
        >>> from tentarl.transforms import normalize_scan
        >>> r = torch.tensor([1.75, 9.0, float("inf"), 0.0, float("nan"), 0.05, 3.5, 1.0])
        >>> [round(v, 4) for v in normalize_scan(r, range_min=0.12, range_max=3.5, downsample=1).tolist()]
        [0.5, 1.0, 1.0, 0.0343, 0.0343, 0.0343, 1.0, 0.2857]
        >>> normalize_scan(torch.rand(2, 360) * 3, range_min=0.12, range_max=3.5).shape
        torch.Size([2, 90])
    """
    _check_ranges(range_min, range_max)
    if not isinstance(downsample, int) or downsample < 1:
        raise ValueError(f"downsample must be an int >= 1, got {downsample!r}")
    r = ranges[..., ::downsample]
    low = range_min / range_max
    out = torch.where(torch.isnan(r) | (r < range_min), torch.full_like(r, range_min), r)
    return (out / range_max).clamp(low, 1.0)


def _clean_ranges(ranges: torch.Tensor, range_min: float, range_max: float):
    """(hit mask, distance) with no-return -> (False, range_max), dropped/short -> (True, range_min)."""
    short = torch.isnan(ranges) | (ranges < range_min)
    none = ~short & (ranges >= range_max)  # inf or beyond range: no return
    dist = torch.where(short, torch.full_like(ranges, range_min), ranges)
    dist = torch.where(none, torch.full_like(ranges, range_max), dist)
    return ~none, dist


def _image_geometry(size: int, resolution: float, angles: torch.Tensor, origin):
    """Cell centres relative to the sensor: distances [S*S], nearest beam [S*S]."""
    half = size / 2.0
    idx = torch.arange(size, dtype=torch.float64)
    x = (half - idx - 0.5) * resolution  # row 0 is the front
    y = (half - idx - 0.5) * resolution  # column 0 is the left
    cx, cy = torch.meshgrid(x, y, indexing="ij")
    cx = cx.reshape(-1) - origin[0]
    cy = cy.reshape(-1) - origin[1]
    dist = torch.hypot(cx, cy)
    ang = torch.atan2(cy, cx)
    diff = torch.remainder(ang[:, None] - angles.double()[None, :] + math.pi, 2 * math.pi) - math.pi
    beam = diff.abs().argmin(dim=1)
    return dist, beam


def laser_image(
    ranges: torch.Tensor,
    angles: torch.Tensor,
    *,
    range_min: float,
    range_max: float,
    size: int = 64,
    resolution: float = 0.1,
    origin: tuple[float, float] = (0.0, 0.0),
) -> torch.Tensor:
    """The robot-centred laser image ``[..., size, size]`` of Guldenring et al. (METHOD 5).

    Cell ``(i, j)`` covers ``x in [(S/2 - i - 1) r, (S/2 - i) r)``, ``y in [(S/2 - j - 1) r,
    (S/2 - j) r)`` in R (row 0 in front of the robot, column 0 on its left). A cell is 1 (free)
    when its centre is closer to the sensor than the range of the beam nearest to it in angle
    and it holds no return; cells holding a return or lying behind one are 0. A no-return beam
    frees its cells up to ``range_max``; a dropped or too-short beam counts as a return at
    ``range_min``. ``origin`` is the sensor's position in R.

    Args:
        ranges: ``[..., B]`` ranges in metres.
        angles: ``[B]`` beam angles in R (radians, counter-clockwise from x).
        range_min, range_max: the sensor's limits.
        size: cells per side.
        resolution: cell edge in metres.
        origin: sensor position ``(x, y)`` in R.

    Examples:
        >>> import math, torch
        >>> from tentarl.transforms import laser_image
        >>> angles = torch.tensor([0.0, math.pi / 2, math.pi, -math.pi / 2])
        >>> ranges = torch.tensor([1.2, float("inf"), 0.6, 1.6])   # front, left, back, right
        >>> img = laser_image(ranges, angles, range_min=0.1, range_max=1.5, size=4, resolution=1.0)
        >>> img.int().tolist()
        [[0, 0, 0, 0], [0, 1, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]]
    """
    _check_ranges(range_min, range_max)
    if ranges.shape[-1] != angles.shape[-1]:
        raise ValueError(f"ranges {tuple(ranges.shape)} and angles {tuple(angles.shape)} disagree on B")
    dist, beam = _image_geometry(size, resolution, angles, origin)
    return _laser_image(ranges, angles, dist.to(ranges.device), beam.to(ranges.device),
                        range_min=range_min, range_max=range_max, size=size,
                        resolution=resolution, origin=origin)


def _laser_image(ranges, angles, cell_dist, cell_beam, *, range_min, range_max, size, resolution, origin):
    hit, dist = _clean_ranges(ranges, range_min, range_max)
    batch = ranges.shape[:-1]
    free = cell_dist.to(dist.dtype) < dist[..., cell_beam]  # [..., S*S]
    img = torch.cat([free.to(torch.float32), free.new_zeros(*batch, 1, dtype=torch.float32)], -1)
    # cells that hold a return
    a = angles.to(dist)
    px = origin[0] + dist * torch.cos(a)
    py = origin[1] + dist * torch.sin(a)
    half = size / 2.0
    i = torch.floor(half - px / resolution)
    j = torch.floor(half - py / resolution)
    inside = hit & (i >= 0) & (i < size) & (j >= 0) & (j < size)
    flat = torch.where(inside, (i * size + j), torch.full_like(i, size * size)).long()
    img = img.scatter(-1, flat, 0.0)
    return img[..., : size * size].reshape(*batch, size, size)


def ring_edges(
    *,
    range_levels: int = 64,
    range_min: float,
    range_max: float,
    expansion_term: float = 3.12,
    min_resolution: float = 0.01,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Lower and upper edges ``[R]`` of NavRep's expanding range bins.

    Bin 0 is ``[0, range_min)``, the last bin ``[range_max, inf)``; the ``R - 2`` bins between
    have depths ``min_resolution + c x^expansion_term`` (``x`` evenly spaced in [0, 1]) scaled to
    fill ``[range_min, range_max]``, as ``navrep.tools.rings.generate_rings``.

    Examples:
        >>> from tentarl.transforms import ring_edges
        >>> lo, hi = ring_edges(range_levels=6, range_min=0.1, range_max=1.0)
        >>> [round(v, 3) for v in hi.tolist()]
        [0.1, 0.11, 0.141, 0.336, 1.0, inf]
    """
    if not isinstance(range_levels, int) or range_levels < 3:
        raise ValueError(f"range_levels must be an int >= 3, got {range_levels!r}")
    _check_ranges(range_min, range_max)
    n = range_levels - 2
    x = torch.linspace(0, 1, n, dtype=torch.float64)
    curve = x.pow(expansion_term)
    span = range_max - min_resolution * n - range_min
    if span <= 0:
        raise ValueError(
            f"min_resolution {min_resolution} x {n} bins does not fit in [{range_min}, {range_max}]"
        )
    depths = curve / (curve.sum() / span) + min_resolution
    hi = torch.cat([torch.tensor([range_min], dtype=torch.float64), range_min + depths.cumsum(0),
                    torch.tensor([math.inf], dtype=torch.float64)])
    hi[-2] = range_max  # exact, against rounding of the cumulative sum
    lo = torch.cat([torch.zeros(1, dtype=torch.float64), hi[:-1]])
    return lo, hi


def laser_rings(
    ranges: torch.Tensor,
    *,
    range_min: float,
    range_max: float,
    angle_levels: int = 64,
    range_levels: int = 64,
    expansion_term: float = 3.12,
    min_resolution: float = 0.01,
    convention: Literal["paper", "tentabot_code"] = "paper",
) -> torch.Tensor:
    """NavRep's polar rings ``[..., angle_levels, range_levels]`` with values in {0, 0.5, 1}.

    Beam ``i`` of ``B`` belongs to angular sector ``floor(i * A / B)`` (beams ordered by angle);
    range bins are :func:`ring_edges`. With ``convention="paper"`` (METHOD 5) a cell is 2 (hit)
    when a beam of its sector returns inside it, 1 (free) when a beam of its sector passes
    all the way through it, else 0 (unknown); no-return beams pass through every bin below
    ``range_max``, dropped (``nan``) beams are ignored, readings below ``range_min`` hit bin 0.
    ``convention="tentabot_code"`` reproduces the authors' loop instead: 2 on a hit, else 1 when
    a beam of the sector ended before the cell (the cell lies behind a return), else 0; there
    no-return beams mark nothing. The result is divided by 2.

    Examples:
        >>> import torch
        >>> from tentarl.transforms import laser_rings
        >>> r = torch.tensor([0.5, 0.5, float("inf"), float("nan")])   # 4 beams -> 2 sectors
        >>> laser_rings(r, range_min=0.1, range_max=1.0, angle_levels=2, range_levels=6).tolist()
        [[0.5, 0.5, 0.5, 0.5, 1.0, 0.0], [0.5, 0.5, 0.5, 0.5, 0.5, 0.0]]
        >>> laser_rings(r, range_min=0.1, range_max=1.0, angle_levels=2, range_levels=6,
        ...             convention="tentabot_code").tolist()
        [[0.0, 0.0, 0.0, 0.0, 1.0, 0.5], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    lo, hi = ring_edges(range_levels=range_levels, range_min=range_min, range_max=range_max,
                        expansion_term=expansion_term, min_resolution=min_resolution)
    return _laser_rings(ranges, hi[:-1].to(ranges.device, torch.float64), range_max=range_max,
                        angle_levels=angle_levels, range_levels=range_levels, convention=convention)


def _laser_rings(ranges, finite_hi, *, range_max, angle_levels, range_levels, convention):
    if convention not in ("paper", "tentabot_code"):
        raise ValueError(f"unknown rings convention {convention!r}; known: ['paper', 'tentabot_code']")
    B = ranges.shape[-1]
    A, R = angle_levels, range_levels
    if B < A:
        raise ValueError(f"laser rings need at least angle_levels={A} beams, got {B}")
    batch = ranges.shape[:-1]
    dropped = torch.isnan(ranges)
    none = ~dropped & (ranges >= range_max)
    hit = ~dropped & ~none
    d = torch.where(hit, ranges, torch.zeros_like(ranges)).double()
    bins = torch.bucketize(d, finite_hi, right=True)  # bin b: lo_b <= d < hi_b
    sector = (torch.arange(B, device=ranges.device) * A) // B  # navrep's i_to_j
    sector = sector.expand(*batch, B)
    flat = torch.where(hit, sector * R + bins, torch.full_like(bins, A * R))
    hits = torch.zeros(*batch, A * R + 1, dtype=torch.bool, device=ranges.device)
    hits = hits.scatter(-1, flat, True)[..., : A * R].reshape(*batch, A, R)
    cols = torch.arange(R, device=ranges.device)
    if convention == "paper":
        passed = torch.where(hit, bins, torch.where(none, torch.full_like(bins, R - 1), torch.zeros_like(bins)))
        reach = torch.zeros(*batch, A, dtype=torch.long, device=ranges.device)
        reach = reach.scatter_reduce(-1, sector, passed, reduce="amax")
        other = cols < reach.unsqueeze(-1)
    else:
        first = torch.where(hit, bins, torch.full_like(bins, R))
        nearest = torch.full((*batch, A), R, dtype=torch.long, device=ranges.device)
        nearest = nearest.scatter_reduce(-1, sector, first, reduce="amin")
        other = cols > nearest.unsqueeze(-1)
    value = torch.where(hits, 2.0, torch.where(other, 1.0, 0.0))
    return (value / 2.0).to(torch.float32)


class _RangesTransform(Transform):
    """Shared plumbing: one ranges key in, one key out, applied at steps and at reset."""

    def __init__(self, in_key, out_key) -> None:
        super().__init__(in_keys=[in_key], out_keys=[out_key])

    def _out_shape(self, num_beams: int) -> tuple[int, ...]:
        raise NotImplementedError

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        spec = leaf_spec(observation_spec, self.in_keys[0])
        nb = len(observation_spec.shape)
        if len(spec.shape) != nb + 1:
            raise ValueError(f"{type(self).__name__}: {self.in_keys[0]!r} must be [*batch, B], got {tuple(spec.shape)}")
        shape = (*observation_spec.shape, *self._out_shape(spec.shape[-1]))
        observation_spec[self.out_keys[0]] = unbounded_like(spec, shape, dtype=torch.float32)
        return observation_spec


class LaserScan(_RangesTransform):
    """Down-samples and normalises the scan: ``[*batch, B] -> [*batch, B / downsample]``.

    See :func:`normalize_scan` (the paper: every 4th of 360 beams -> 90 values in (0, 1]).

    Args:
        range_min, range_max: the LiDAR's limits in metres.
        downsample: keep every ``downsample``-th beam.
        in_key: the raw ranges.
        out_key: output key.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import LaserScan
        >>> td = TensorDict({("sensors", "lidar_ranges"): torch.full((2, 360), 1.75)}, [2])
        >>> out = LaserScan(range_min=0.12, range_max=3.5)(td)
        >>> out["scan"].shape, out["scan"][0, 0].item()
        (torch.Size([2, 90]), 0.5)
    """

    def __init__(self, *, range_min: float, range_max: float, downsample: int = 4,
                 in_key=DEFAULT_RANGES_KEY, out_key="scan") -> None:
        _check_ranges(range_min, range_max)
        if not isinstance(downsample, int) or downsample < 1:
            raise ValueError(f"LaserScan: downsample must be an int >= 1, got {downsample!r}")
        super().__init__(in_key, out_key)
        self.range_min, self.range_max, self.downsample = float(range_min), float(range_max), downsample

    def _apply_transform(self, ranges: torch.Tensor) -> torch.Tensor:
        return normalize_scan(ranges, range_min=self.range_min, range_max=self.range_max,
                              downsample=self.downsample).to(torch.float32)

    def _out_shape(self, num_beams: int) -> tuple[int, ...]:
        return (len(range(0, num_beams, self.downsample)),)


class LaserImage(_RangesTransform):
    """The 64 x 64 laser image of Guldenring et al.: ``[*batch, B] -> [*batch, 1, S, S]``.

    See :func:`laser_image`; the per-cell geometry (distance, nearest beam) is computed once.

    Args:
        angles: ``[B]`` beam angles in R (the env's ``env.lidar.angles``).
        range_min, range_max: the LiDAR's limits in metres.
        size: cells per side.
        resolution: cell edge in metres.
        origin: the LiDAR's position ``(x, y)`` in R.
        in_key, out_key: keys.

    Examples:
        >>> import math, torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import LaserImage
        >>> angles = torch.linspace(-math.pi, math.pi, 361)[:-1]
        >>> t = LaserImage(angles, range_min=0.12, range_max=3.5)
        >>> td = TensorDict({("sensors", "lidar_ranges"): torch.full((3, 360), 1.0)}, [3])
        >>> img = t(td)["laser_image"]
        >>> img.shape, img[0, 0, 32, 32].item(), img[0, 0, 0, 0].item()
        (torch.Size([3, 1, 64, 64]), 1.0, 0.0)
    """

    def __init__(self, angles: torch.Tensor, *, range_min: float, range_max: float, size: int = 64,
                 resolution: float = 0.1, origin: tuple[float, float] = (0.0, 0.0),
                 in_key=DEFAULT_RANGES_KEY, out_key="laser_image") -> None:
        _check_ranges(range_min, range_max)
        if not isinstance(size, int) or size < 1:
            raise ValueError(f"LaserImage: size must be an int >= 1, got {size!r}")
        if not resolution > 0:
            raise ValueError(f"LaserImage: resolution must be > 0, got {resolution!r}")
        super().__init__(in_key, out_key)
        angles = torch.as_tensor(angles, dtype=torch.float32).reshape(-1)
        dist, beam = _image_geometry(size, resolution, angles, origin)
        self.range_min, self.range_max = float(range_min), float(range_max)
        self.size, self.resolution, self.origin = size, float(resolution), tuple(float(o) for o in origin)
        self.register_buffer("angles", angles)
        self.register_buffer("cell_dist", dist.to(torch.float32))
        self.register_buffer("cell_beam", beam)

    def _apply_transform(self, ranges: torch.Tensor) -> torch.Tensor:
        if ranges.shape[-1] != self.angles.shape[0]:
            raise ValueError(f"LaserImage: built for {self.angles.shape[0]} beams, got {ranges.shape[-1]}")
        img = _laser_image(ranges, self.angles, self.cell_dist, self.cell_beam, range_min=self.range_min,
                           range_max=self.range_max, size=self.size, resolution=self.resolution,
                           origin=self.origin)
        return img.unsqueeze(-3)

    def _out_shape(self, num_beams: int) -> tuple[int, ...]:
        return (1, self.size, self.size)


class LaserRings(_RangesTransform):
    """NavRep's polar rings: ``[*batch, B] -> [*batch, 1, angle_levels, range_levels]``.

    See :func:`laser_rings` (values 0 unknown, 0.5 free, 1 hit with the default convention).

    Args:
        range_min, range_max: the LiDAR's limits (the rings' first and last edges).
        angle_levels, range_levels: grid size (64 x 64 in NavRep and the paper).
        expansion_term, min_resolution: the range bins' growth (NavRep defaults).
        convention: ``"paper"`` (METHOD 5) or ``"tentabot_code"`` (the authors' loop).
        in_key, out_key: keys.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import LaserRings
        >>> td = TensorDict({("sensors", "lidar_ranges"): torch.full((2, 360), 1.0)}, [2])
        >>> rings = LaserRings(range_min=0.12, range_max=3.5)(td)["laser_rings"]
        >>> rings.shape, sorted(set(rings.unique().tolist()))
        (torch.Size([2, 1, 64, 64]), [0.0, 0.5, 1.0])
    """

    def __init__(self, *, range_min: float, range_max: float, angle_levels: int = 64,
                 range_levels: int = 64, expansion_term: float = 3.12, min_resolution: float = 0.01,
                 convention: Literal["paper", "tentabot_code"] = "paper",
                 in_key=DEFAULT_RANGES_KEY, out_key="laser_rings") -> None:
        if convention not in ("paper", "tentabot_code"):
            raise ValueError(f"LaserRings: unknown convention {convention!r}; known: ['paper', 'tentabot_code']")
        if not isinstance(angle_levels, int) or angle_levels < 1:
            raise ValueError(f"LaserRings: angle_levels must be an int >= 1, got {angle_levels!r}")
        _, hi = ring_edges(range_levels=range_levels, range_min=range_min, range_max=range_max,
                           expansion_term=expansion_term, min_resolution=min_resolution)
        super().__init__(in_key, out_key)
        self.range_min, self.range_max = float(range_min), float(range_max)
        self.angle_levels, self.range_levels, self.convention = angle_levels, range_levels, convention
        self.register_buffer("finite_edges", hi[:-1].clone())

    def _apply_transform(self, ranges: torch.Tensor) -> torch.Tensor:
        rings = _laser_rings(ranges, self.finite_edges.to(ranges.device), range_max=self.range_max,
                             angle_levels=self.angle_levels, range_levels=self.range_levels,
                             convention=self.convention)
        return rings.unsqueeze(-3)

    def _out_shape(self, num_beams: int) -> tuple[int, ...]:
        return (1, self.angle_levels, self.range_levels)


def beam_sectors(angles: torch.Tensor, sectors: int) -> torch.Tensor:
    """The sector ``[B]`` of every beam: ``sectors`` equal slices of the full circle around R.

    Sector ``k`` holds the yaws in ``[-pi + 2 pi k / S, -pi + 2 pi (k + 1) / S)``: sector 0 starts
    straight behind the robot and they go counter-clockwise (right side, front, left side), so
    with an even ``S`` the middle two sectors meet straight ahead. A beam on a boundary (to a
    micro-radian) belongs to the sector it starts.

    Raises:
        ValueError: for ``sectors < 1`` or a sector that no beam falls into (a LiDAR whose field
            of view does not go round, or more sectors than beams).

    Examples:
        >>> import math, torch
        >>> from tentarl.transforms import beam_sectors
        >>> beam_sectors(torch.tensor([0.0, math.pi / 2, math.pi, -math.pi / 2]), 4).tolist()
        [2, 3, 0, 1]
    """
    if isinstance(sectors, bool) or not isinstance(sectors, int) or sectors < 1:
        raise ValueError(f"sectors must be an int >= 1, got {sectors!r}")
    # shifted by a micro-radian so that a beam on a boundary (float32 angles) starts its sector
    yaw = torch.remainder(torch.as_tensor(angles, dtype=torch.float64).reshape(-1) + math.pi + 1e-6, 2 * math.pi)
    index = (yaw * sectors / (2 * math.pi)).floor().long().clamp(0, sectors - 1)
    empty = sorted(set(range(sectors)) - set(index.tolist()))
    if empty:
        raise ValueError(f"sectors={sectors}: no LiDAR beam falls into sector(s) {empty} "
                         f"({index.numel()} beams); use fewer sectors or a LiDAR that sees all round")
    return index


def sector_ranges(ranges: torch.Tensor, sector: torch.Tensor, *, sectors: int, range_min: float,
                  range_max: float) -> torch.Tensor:
    """The nearest return per sector, ``[..., B] -> [..., S]``, divided by ``range_max``.

    One ``scatter_reduce`` (minimum) over the beams. Beams are cleaned as for :func:`normalize_scan`:
    no return (``+inf`` or beyond ``range_max``) counts as ``range_max`` (so an empty sector is
    1), a dropped beam (``nan``) or a reading below ``range_min`` as ``range_min``.

    Args:
        ranges: ``[..., B]`` ranges in metres.
        sector: ``[B]`` each beam's sector (:func:`beam_sectors`).
        sectors: ``S``.
        range_min, range_max: the LiDAR's limits.

    Examples:
        >>> import torch
        >>> from tentarl.transforms import sector_ranges
        >>> r = torch.tensor([[1.75, float("inf"), 0.35, 3.0]])
        >>> sector_ranges(r, torch.tensor([0, 0, 1, 1]), sectors=2, range_min=0.12, range_max=3.5).tolist()
        [[0.5, 0.10000000149011612]]
    """
    _check_ranges(range_min, range_max)
    if sector.shape != ranges.shape[-1:]:
        raise ValueError(f"sector_ranges: {tuple(sector.shape)} sectors for {ranges.shape[-1]} beams")
    short = torch.isnan(ranges) | (ranges < range_min)
    dist = torch.where(short, torch.full_like(ranges, range_min), ranges.clamp(max=range_max))
    out = torch.full((*ranges.shape[:-1], sectors), range_max, dtype=ranges.dtype, device=ranges.device)
    out = out.scatter_reduce(-1, sector.to(ranges.device).expand_as(dist), dist, reduce="amin")
    return (out / range_max).to(torch.float32)


class LaserSectors(_RangesTransform):
    """The nearest LiDAR return in each of ``sectors`` slices around the robot: ``[*batch, B] -> [*batch, S]``.

    The motion primitives of a forward-driving robot look ahead and to the sides; what comes from
    behind (a walker overtaking) is in no occupancy value. This input covers the full circle (see
    :func:`beam_sectors` for the order and :func:`sector_ranges` for the values, in
    ``[range_min / range_max, 1]``, 1 meaning nothing within range). It is the
    ``observation.surround_sectors`` option, an addition to the paper's observation.

    Args:
        angles: ``[B]`` beam angles in R (the env's ``env.lidar.angles``).
        sectors: ``S``.
        range_min, range_max: the LiDAR's limits in metres.
        in_key, out_key: keys.

    Examples:
        >>> import math, torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import LaserSectors
        >>> angles = torch.linspace(-math.pi, math.pi, 361)[:-1]
        >>> ranges = torch.full((2, 360), float("inf"))
        >>> ranges[:, 0] = 0.7   # one return straight behind
        >>> t = LaserSectors(angles, sectors=8, range_min=0.12, range_max=3.5)
        >>> [round(v, 2) for v in t(TensorDict({("sensors", "lidar_ranges"): ranges}, [2]))["surround"][0].tolist()]
        [0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    """

    def __init__(self, angles: torch.Tensor, *, sectors: int, range_min: float, range_max: float,
                 in_key=DEFAULT_RANGES_KEY, out_key="surround") -> None:
        _check_ranges(range_min, range_max)
        sector = beam_sectors(angles, sectors)
        super().__init__(in_key, out_key)
        self.sectors, self.range_min, self.range_max = sectors, float(range_min), float(range_max)
        self.register_buffer("sector", sector)

    def _apply_transform(self, ranges: torch.Tensor) -> torch.Tensor:
        if ranges.shape[-1] != self.sector.shape[0]:
            raise ValueError(f"LaserSectors: built for {self.sector.shape[0]} beams, got {ranges.shape[-1]}")
        return sector_ranges(ranges, self.sector, sectors=self.sectors, range_min=self.range_min,
                             range_max=self.range_max)

    def _out_shape(self, num_beams: int) -> tuple[int, ...]:
        return (self.sectors,)
