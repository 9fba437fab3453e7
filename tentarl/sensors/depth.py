"""A depth camera as a pinhole grid of rays: configuration, ray directions, post-processing.

No OpenGL: every pixel is a ray from the camera site, cast with ``mj_multiRay`` (all pixels of a
world in one call). The camera site frame is x forward (optical axis), y left, z up. Pixel
``(r, c)`` (row-major, top row first, left column first) looks through the image-plane point
``(1, -u_c, -v_r)`` with ``u_c, v_r`` the pixel centres on a plane at unit distance spanning the
fields of view. The *depth* of a hit is its distance along the optical axis, as a real depth
camera reports it; readings outside ``[range_min, range_max]`` are invalid.

In the robot frame R, points at ``z <= floor_z`` (0.05 m) are dropped as floor, as the authors
did (so the env does not even cast rays at the floor plane: it is not in the ray geom groups).

Resolution: ray cost dominates a step (about 0.35 us a ray in a furnished room), so the default
is a modest 32 x 24 = 768 rays; at 3 m the columns are then 0.15 m apart, 1.5 voxels of the
0.1 m grid. Raise ``width``/``height`` when sensing detail matters more than speed.

Examples:
    >>> from tentarl.sensors.depth import DepthCameraConfig, depth_directions
    >>> cfg = DepthCameraConfig(width=4, height=3)
    >>> depth_directions(cfg).shape
    torch.Size([12, 3])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

__all__ = [
    "DepthCameraConfig",
    "DepthReading",
    "depth_directions",
    "process_depth",
    "drop_floor",
    "castable_pixels",
    "scatter_pixels",
]


@dataclass(frozen=True, kw_only=True)
class DepthCameraConfig:
    """Settings of a depth camera (mirrors ``depth_camera`` in ``configs/robots/*.yaml``).

    Args:
        site: name of the camera site in the robot's MJCF.
        width: pixels per row (horizontal resolution).
        height: pixel rows (vertical resolution).
        h_fov: horizontal field of view (rad); 1.59 for the authors' D435-class camera.
        v_fov: vertical field of view (rad); ``None``: square pixels,
            ``2 atan(tan(h_fov / 2) * height / width)``.
        range_min: nearest valid depth (m).
        range_max: farthest valid depth (m); the ray cut-off is the matching slant range.
        floor_z: points at or below this height in R are dropped as floor (m).
        noise_std: standard deviation of Gaussian depth noise (m); 0 = exact.

    Examples:
        >>> from tentarl.sensors.depth import DepthCameraConfig
        >>> cfg = DepthCameraConfig()
        >>> cfg.num_rays, round(cfg.vertical_fov, 3)
        (768, 1.305)
    """

    site: str = "depth_camera"
    width: int = 32
    height: int = 24
    h_fov: float = 1.59
    v_fov: float | None = None
    range_min: float = 0.3
    range_max: float = 6.0
    floor_z: float = 0.05
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.site, str) or not self.site:
            raise ValueError(f"depth_camera.site must be a non-empty string, got {self.site!r}")
        for name in ("width", "height"):
            val = getattr(self, name)
            if not isinstance(val, int) or isinstance(val, bool) or val < 1:
                raise ValueError(f"depth_camera.{name} must be a positive int, got {val!r}")
        if not (math.isfinite(self.h_fov) and 0 < self.h_fov < math.pi):
            raise ValueError(f"depth_camera.h_fov must lie in (0, pi), got {self.h_fov!r}")
        if self.v_fov is not None and not (math.isfinite(self.v_fov) and 0 < self.v_fov < math.pi):
            raise ValueError(f"depth_camera.v_fov must lie in (0, pi) or be null, got {self.v_fov!r}")
        if not (math.isfinite(self.range_min) and self.range_min >= 0):
            raise ValueError(f"depth_camera.range_min must be >= 0, got {self.range_min!r}")
        if not (math.isfinite(self.range_max) and self.range_max > self.range_min):
            raise ValueError(
                f"depth_camera.range_max must be finite and > range_min ({self.range_min}), "
                f"got {self.range_max!r}"
            )
        if not math.isfinite(self.floor_z):
            raise ValueError(f"depth_camera.floor_z must be finite, got {self.floor_z!r}")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"depth_camera.noise_std must be >= 0, got {self.noise_std!r}")

    @property
    def num_rays(self) -> int:
        """``D = width * height``."""
        return self.width * self.height

    @property
    def vertical_fov(self) -> float:
        """The vertical field of view in rad (derived for square pixels when ``v_fov`` is None)."""
        if self.v_fov is not None:
            return self.v_fov
        return 2 * math.atan(math.tan(self.h_fov / 2) * self.height / self.width)

    @property
    def cutoff(self) -> float:
        """Longest slant range a valid pixel can have (m): the ray cut-off."""
        tu = math.tan(self.h_fov / 2)
        tv = math.tan(self.vertical_fov / 2)
        return self.range_max * math.sqrt(1 + tu * tu + tv * tv)


def _centres(n: int, half_tan: float) -> torch.Tensor:
    # pixel centres on the unit-distance image plane, from +half_tan down to -half_tan
    k = torch.arange(n, dtype=torch.float64)
    return half_tan * (1 - (2 * k + 1) / n)


def depth_directions(config: DepthCameraConfig) -> torch.Tensor:
    """Unit ray directions ``[H * W, 3]`` (float64) in the camera frame, row-major.

    Examples:
        >>> from tentarl.sensors.depth import DepthCameraConfig, depth_directions
        >>> d = depth_directions(DepthCameraConfig(width=3, height=1, v_fov=0.1))
        >>> d[1].tolist()  # the middle pixel looks along the optical axis
        [1.0, 0.0, 0.0]
        >>> bool(d[0, 1] > 0)  # the left column looks left (+y)
        True
    """
    u = _centres(config.width, math.tan(config.h_fov / 2))
    v = _centres(config.height, math.tan(config.vertical_fov / 2))
    vv, uu = torch.meshgrid(v, u, indexing="ij")
    rays = torch.stack([torch.ones_like(uu), uu, vv], dim=-1).reshape(-1, 3)
    return rays / rays.norm(dim=-1, keepdim=True)


@dataclass(frozen=True)
class DepthReading:
    """One depth frame of ``N`` worlds.

    Attributes:
        depth: depth along the optical axis ``[N, D]`` (m), ``+inf`` where nothing was hit.
        valid: ``[N, D]`` bool: a hit with depth in ``[range_min, range_max]`` (and above
            ``floor_z`` when :func:`process_depth` was given it).
        points: hit points ``[N, D, 3]`` in the camera frame, or the frame of the ``transform``
            given to :func:`process_depth` (zeros where not valid).
    """

    depth: torch.Tensor
    valid: torch.Tensor
    points: torch.Tensor


def process_depth(
    dist: torch.Tensor,
    directions: torch.Tensor,
    config: DepthCameraConfig,
    *,
    generator: torch.Generator | None = None,
    transform: torch.Tensor | None = None,
    floor_z: float | None = None,
    dtype: torch.dtype = torch.float64,
) -> DepthReading:
    """Turns ray hit distances into depth readings and points.

    Args:
        dist: slant distances ``[N, D]`` from ``mj_multiRay`` (``-1`` = no hit).
        directions: ray directions ``[D, 3]`` in the camera frame.
        config: the camera settings.
        generator: source of the depth noise (``[N, D]`` normals, only when ``noise_std > 0``), on
            ``dist``'s device.
        transform: camera -> target frame ``[4, 4]`` or ``[N, 4, 4]`` (e.g. -> R); ``None``:
            points in the camera frame.
        floor_z: when given, points at or below this height in the target frame are not
            valid (the floor test of :func:`drop_floor`, fused).
        dtype: floating dtype of the computation and of the returned tensors.

    Returns:
        A :class:`DepthReading` (tensors of ``dtype``).

    Examples:
        >>> import torch
        >>> from tentarl.sensors.depth import DepthCameraConfig, depth_directions, process_depth
        >>> cfg = DepthCameraConfig(width=1, height=1)
        >>> r = process_depth(torch.tensor([[2.0]]), depth_directions(cfg), cfg)
        >>> r.depth.tolist(), r.points.tolist()
        ([[2.0]], [[[2.0, 0.0, 0.0]]])
    """
    from tentarl.sensors.lidar import _frame_rays

    dist = dist.to(dtype)
    cos = directions.to(dtype)[:, 0]
    hit = dist >= 0
    slant = dist.masked_fill(~hit, math.inf)
    if config.noise_std > 0:
        noise = torch.randn(dist.shape, generator=generator, dtype=dtype, device=dist.device)
        slant = slant + (config.noise_std / cos) * noise  # depth noise along the optical axis
    depth = slant * cos
    valid = hit & (depth >= config.range_min) & (depth <= config.range_max)
    dirs, trans = _frame_rays(directions, transform, dtype)
    r = slant.masked_fill(~valid, 0.0)
    if floor_z is not None:
        z = r * dirs[..., 2] + (trans[..., 2] if trans is not None else 0.0)
        valid = valid & (z > floor_z)
        r = r.masked_fill(~valid, 0.0)
    if trans is None:
        points = r[..., None] * dirs
    else:
        points = torch.addcmul(valid[..., None] * trans, r[..., None], dirs)
    return DepthReading(depth=depth, valid=valid, points=points)


def drop_floor(points_r: torch.Tensor, valid: torch.Tensor, *, floor_z: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Drops robot-frame points at or below ``floor_z`` (sets them to zero, clears ``valid``).

    Examples:
        >>> import torch
        >>> from tentarl.sensors.depth import drop_floor
        >>> p, v = drop_floor(torch.tensor([[[1.0, 0, 0.02], [1.0, 0, 0.3]]]), torch.tensor([[True, True]]),
        ...                   floor_z=0.05)
        >>> v.tolist()
        [[False, True]]
    """
    valid = valid & (points_r[..., 2] > floor_z)
    return points_r.masked_fill(~valid[..., None], 0.0), valid




def castable_pixels(
    config: DepthCameraConfig, directions: torch.Tensor, camera_to_robot: torch.Tensor
) -> torch.Tensor | None:
    """The pixels of a rigidly mounted camera whose ray can give a valid point (``None``: all).

    A ray that falls to the floor height ``floor_z`` of R before its depth reaches
    ``range_min`` can only give a point dropped as floor or as too close, so it need not be
    cast. The set is fixed for a rigid mount on a flat floor (the base does not tilt).

    Args:
        config: the camera settings (``floor_z``, ``range_min``).
        directions: pixel ray directions ``[D, 3]`` in the camera frame
            (:func:`depth_directions`).
        camera_to_robot: the camera -> R transform ``[4, 4]``.

    Returns:
        int64 indices ``[D']`` of the pixels to cast, or ``None`` when every pixel may hit.

    Examples:
        >>> import torch
        >>> from tentarl.sensors.depth import DepthCameraConfig, castable_pixels, depth_directions
        >>> cfg = DepthCameraConfig(width=4, height=8)
        >>> T = torch.eye(4, dtype=torch.float64); T[2, 3] = 0.1  # 0.1 m up, looking ahead
        >>> castable_pixels(cfg, depth_directions(cfg), T).tolist()  # the bottom 4 rows are skipped
        [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
    """
    if tuple(camera_to_robot.shape) != (4, 4):
        raise ValueError(f"camera_to_robot must have shape [4, 4], got {tuple(camera_to_robot.shape)}")
    cam = camera_to_robot.to(torch.float64)
    dirs = directions.to(torch.float64)
    dirs_r = dirs @ cam[:3, :3].T
    height = float(cam[2, 3]) - config.floor_z
    falls = dirs_r[:, 2] < 0
    # depth (along the optical axis) at which the ray reaches the floor height
    reach = torch.where(falls, height / (-dirs_r[:, 2]).clamp(min=1e-12), torch.inf) * dirs[:, 0]
    keep = reach >= config.range_min
    return None if bool(keep.all()) else keep.nonzero().view(-1)


def scatter_pixels(dist: torch.Tensor, pixels: torch.Tensor | None, num_pixels: int) -> torch.Tensor:
    """The full image ``[N, num_pixels]`` of distances cast only at ``pixels`` (misses: -1).

    Examples:
        >>> import torch
        >>> from tentarl.sensors.depth import scatter_pixels
        >>> scatter_pixels(torch.tensor([[2.0, 3.0]]), torch.tensor([0, 2]), 3).tolist()
        [[2.0, -1.0, 3.0]]
    """
    if pixels is None:
        return dist
    full = dist.new_full((dist.shape[0], num_pixels), -1.0)
    full[:, pixels] = dist
    return full
