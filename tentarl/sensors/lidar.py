"""A planar LiDAR as a fan of rays: configuration, beam directions and post-processing.

The beams lie in the xy plane of the sensor site (x forward, y left, z up). Beam ``i`` points at
``angle_min + i * angle_increment`` (counter-clockwise); a full circle (``fov = 2 pi``) starts
straight ahead, like the Turtlebot3 LDS-01 (``angle_min = 0``), a partial fan is centred on +x.

Casting is done by :class:`tentarl.sensors.raycast.RayCaster`; this module turns hit distances
into the readings of a real scanner: Gaussian range noise, randomly dropped beams (``nan``), no
return (``+inf``) beyond ``range_max`` or for a miss, and no reading (``nan``) below
``range_min``.

Examples:
    >>> from tentarl.sensors.lidar import LidarConfig
    >>> cfg = LidarConfig(num_beams=4, range_max=3.5)
    >>> [round(a, 4) for a in cfg.angles.tolist()]
    [0.0, 1.5708, 3.1416, 4.7124]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

__all__ = ["LidarConfig", "LidarReading", "lidar_directions", "process_lidar"]


@dataclass(frozen=True, kw_only=True)
class LidarConfig:
    """Settings of a 2D LiDAR (mirrors the ``lidar`` block of ``configs/robots/*.yaml``).

    Args:
        site: name of the sensor site in the robot's MJCF.
        num_beams: number of beams ``B``.
        fov: field of view in rad; ``2 pi`` for a full circle.
        range_min: shortest reading (m); closer hits read ``nan``.
        range_max: longest reading (m); the ray cut-off too.
        noise_std: standard deviation of the Gaussian range noise (m).
        drop_prob: probability that a beam returns nothing (``nan``).

    Examples:
        >>> from tentarl.sensors.lidar import LidarConfig
        >>> LidarConfig().num_beams, LidarConfig().range_max
        (360, 3.5)
        >>> LidarConfig(fov=math.pi, num_beams=3).angles.tolist()
        [-1.5707963267948966, 0.0, 1.5707963267948966]
    """

    site: str = "lidar"
    num_beams: int = 360
    fov: float = 2 * math.pi
    range_min: float = 0.12
    range_max: float = 3.5
    noise_std: float = 0.01
    drop_prob: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.site, str) or not self.site:
            raise ValueError(f"lidar.site must be a non-empty string, got {self.site!r}")
        if not isinstance(self.num_beams, int) or isinstance(self.num_beams, bool) or self.num_beams < 1:
            raise ValueError(f"lidar.num_beams must be a positive int, got {self.num_beams!r}")
        if not (math.isfinite(self.fov) and 0 < self.fov <= 2 * math.pi + 1e-9):
            raise ValueError(f"lidar.fov must lie in (0, 2 pi], got {self.fov!r}")
        if not (math.isfinite(self.range_min) and self.range_min >= 0):
            raise ValueError(f"lidar.range_min must be >= 0, got {self.range_min!r}")
        if not (math.isfinite(self.range_max) and self.range_max > self.range_min):
            raise ValueError(
                f"lidar.range_max must be finite and > range_min ({self.range_min}), got {self.range_max!r}"
            )
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"lidar.noise_std must be >= 0, got {self.noise_std!r}")
        if not (0.0 <= self.drop_prob < 1.0):
            raise ValueError(f"lidar.drop_prob must lie in [0, 1), got {self.drop_prob!r}")

    @property
    def full_circle(self) -> bool:
        """True when the beams cover the whole circle."""
        return self.fov >= 2 * math.pi - 1e-9

    @property
    def angle_min(self) -> float:
        """Angle of beam 0 (rad, counter-clockwise from +x)."""
        return 0.0 if self.full_circle else -self.fov / 2

    @property
    def angle_increment(self) -> float:
        """Angle between neighbouring beams (rad)."""
        if self.full_circle:
            return 2 * math.pi / self.num_beams
        return self.fov / (self.num_beams - 1) if self.num_beams > 1 else 0.0

    @property
    def angles(self) -> torch.Tensor:
        """Beam angles ``[B]`` (float64, rad)."""
        i = torch.arange(self.num_beams, dtype=torch.float64)
        return self.angle_min + i * self.angle_increment


def lidar_directions(config: LidarConfig) -> torch.Tensor:
    """Unit beam directions ``[B, 3]`` (float64) in the sensor frame.

    Examples:
        >>> from tentarl.sensors.lidar import LidarConfig, lidar_directions
        >>> lidar_directions(LidarConfig(num_beams=4))[1].round(decimals=6).tolist()
        [0.0, 1.0, 0.0]
    """
    a = config.angles
    return torch.stack([torch.cos(a), torch.sin(a), torch.zeros_like(a)], dim=-1)


@dataclass(frozen=True)
class LidarReading:
    """One scan of ``N`` worlds.

    Attributes:
        ranges: measured ranges ``[N, B]`` (m): ``+inf`` no return, ``nan`` dropped / too close.
        valid: ``[N, B]`` bool, True where ``ranges`` is a finite reading.
        points: hit points ``[N, B, 3]`` in the sensor frame, or the frame of the ``transform``
            given to :func:`process_lidar` (zeros where not valid).
        true_ranges: noise-free distance to the first surface ``[N, B]`` (``+inf`` for a miss
            within the cut-off), including hits closer than ``range_min``; used for the
            failure test and the closest-obstacle metric.
    """

    ranges: torch.Tensor
    valid: torch.Tensor
    points: torch.Tensor
    true_ranges: torch.Tensor


def _frame_rays(
    directions: torch.Tensor, transform: torch.Tensor | None, dtype: torch.dtype = torch.float64
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Ray directions rotated into the target frame, and its translation (``None``: none)."""
    dirs = directions.to(torch.float64)
    if transform is None:
        return dirs.to(dtype), None
    t = transform.to(torch.float64)
    rot = t[..., :3, :3]
    return (dirs @ rot.transpose(-1, -2)).to(dtype), t[..., None, :3, 3].to(dtype)


def process_lidar(
    dist: torch.Tensor,
    directions: torch.Tensor,
    config: LidarConfig,
    *,
    generator: torch.Generator | None = None,
    transform: torch.Tensor | None = None,
    dtype: torch.dtype = torch.float64,
) -> LidarReading:
    """Turns ray hit distances into LiDAR readings (noise, drops, range limits).

    Args:
        dist: ray distances ``[N, B]`` as returned by ``mj_multiRay`` (``-1`` = no hit).
        directions: beam directions ``[B, 3]`` in the sensor frame.
        config: the LiDAR settings.
        generator: source of the noise and drops (draws ``[N, B]`` normals then, when
            ``drop_prob > 0``, ``[N, B]`` uniforms, in that order), on ``dist``'s device: a
            generator of that device.
        transform: sensor -> target frame ``[4, 4]`` or ``[N, 4, 4]``; the points are returned
            in the target frame (e.g. R). ``None``: the sensor frame.
        dtype: floating dtype of the computation and of the returned tensors.

    Returns:
        A :class:`LidarReading` (tensors of ``dtype``).

    Examples:
        >>> import torch
        >>> from tentarl.sensors.lidar import LidarConfig, lidar_directions, process_lidar
        >>> cfg = LidarConfig(num_beams=4, noise_std=0.0, range_min=0.12, range_max=3.5)
        >>> r = process_lidar(torch.tensor([[1.0, -1.0, 5.0, 0.05]]), lidar_directions(cfg), cfg)
        >>> r.ranges.tolist(), r.valid.tolist()
        ([[1.0, inf, inf, nan]], [[True, False, False, False]])
        >>> T = torch.eye(4, dtype=torch.float64); T[2, 3] = 0.2  # sensor 0.2 m above the target
        >>> process_lidar(torch.tensor([[1.0, -1, -1, -1]]), lidar_directions(cfg), cfg,
        ...               transform=T).points[0, 0].tolist()
        [1.0, 0.0, 0.2]
    """
    dist = dist.to(dtype)
    hit = (dist >= 0) & (dist <= config.range_max)
    true_ranges = dist.masked_fill(~hit, math.inf)
    if config.noise_std > 0:
        noise = torch.randn(dist.shape, generator=generator, dtype=dtype, device=dist.device)
        ranges = true_ranges + config.noise_std * noise  # inf stays inf
        ranges.masked_fill_(ranges > config.range_max, math.inf)
    else:
        ranges = true_ranges.clone()
    ranges.masked_fill_(hit & (dist < config.range_min), math.nan)
    if config.drop_prob > 0:
        drop = torch.rand(dist.shape, generator=generator, dtype=dtype, device=dist.device) < config.drop_prob
        ranges.masked_fill_(drop, math.nan)
    valid = torch.isfinite(ranges)
    dirs, trans = _frame_rays(directions, transform, dtype)
    r = ranges.masked_fill(~valid, 0.0)[..., None]
    points = r * dirs if trans is None else torch.addcmul(valid[..., None] * trans, r, dirs)
    return LidarReading(ranges=ranges, valid=valid, points=points, true_ranges=true_ranges)
