"""Synthetic sensor data without a simulator: analytic ray casts into random box rooms.

Used by the demo, the occupancy benchmark and tests, where a realistic point cloud (walls and
obstacles seen by a 2D LiDAR and a depth camera) is wanted without starting MuJoCo. Every world
of the batch is a rectangular room with box obstacles, all rays of all worlds are intersected
with all boxes in one batched slab test.

Examples:
    >>> import torch
    >>> from tentarl.scenes import synthetic_room_points
    >>> pts, valid = synthetic_room_points(batch=2, seed=0)
    >>> pts.shape[0], pts.shape[2], valid.dtype
    (2, 3, torch.bool)
"""

from __future__ import annotations

import math

import torch

__all__ = ["random_rooms", "cast_rays", "synthetic_room_points"]


def random_rooms(
    *,
    batch: int,
    generator: torch.Generator,
    num_obstacles: int = 6,
    room_size: tuple[float, float] = (7.0, 6.0),
) -> torch.Tensor:
    """Axis-aligned boxes ``[batch, 4 + num_obstacles, 2, 3]`` (lower, upper corners) in R.

    Each room is ``room_size`` metres, shifted so that the robot (at the origin) stands inside
    with at least 0.8 m to every wall; obstacles are 0.2 to 1.0 m boxes, 0.3 to 1.5 m tall, kept
    at least 0.6 m from the robot.

    Examples:
        >>> import torch
        >>> from tentarl.scenes import random_rooms
        >>> random_rooms(batch=3, generator=torch.Generator().manual_seed(0)).shape
        torch.Size([3, 10, 2, 3])
    """
    if batch < 1 or num_obstacles < 0:
        raise ValueError(f"batch must be >= 1 and num_obstacles >= 0, got {batch}, {num_obstacles}")
    w, h = room_size
    if w < 2 or h < 2:
        raise ValueError(f"room_size must be at least 2 x 2 m, got {room_size}")
    g = generator
    rand = lambda *s: torch.rand(*s, generator=g, dtype=torch.float64)  # noqa: E731
    x0 = -0.8 - rand(batch) * (w - 1.6)  # room's lower-left corner relative to the robot
    y0 = -0.8 - rand(batch) * (h - 1.6)
    t, height = 0.2, 2.5
    lo_x, hi_x, lo_y, hi_y = x0, x0 + w, y0, y0 + h
    walls = torch.stack(
        [
            torch.stack([lo_x - t, lo_y - t, torch.zeros(batch), lo_x, hi_y + t, torch.full((batch,), height)], -1),
            torch.stack([hi_x, lo_y - t, torch.zeros(batch), hi_x + t, hi_y + t, torch.full((batch,), height)], -1),
            torch.stack([lo_x, lo_y - t, torch.zeros(batch), hi_x, lo_y, torch.full((batch,), height)], -1),
            torch.stack([lo_x, hi_y, torch.zeros(batch), hi_x, hi_y + t, torch.full((batch,), height)], -1),
        ],
        dim=1,
    )  # [B, 4, 6]
    size = 0.2 + rand(batch, num_obstacles, 2) * 0.8
    tall = 0.3 + rand(batch, num_obstacles) * 1.2
    cx = lo_x[:, None] + size[..., 0] / 2 + rand(batch, num_obstacles) * (w - size[..., 0])
    cy = lo_y[:, None] + size[..., 1] / 2 + rand(batch, num_obstacles) * (h - size[..., 1])
    # push obstacles off the robot: at least 0.6 m between the robot and the box
    near = (cx.abs() < size[..., 0] / 2 + 0.6) & (cy.abs() < size[..., 1] / 2 + 0.6)
    cx = torch.where(near, cx + torch.sign(cx + 1e-9) * (size[..., 0] / 2 + 0.6), cx)
    obstacles = torch.stack(
        [cx - size[..., 0] / 2, cy - size[..., 1] / 2, torch.zeros_like(cx), cx + size[..., 0] / 2, cy + size[..., 1] / 2, tall],
        dim=-1,
    )
    return torch.cat([walls, obstacles], dim=1).reshape(batch, -1, 2, 3)


def cast_rays(
    origins: torch.Tensor,
    directions: torch.Tensor,
    boxes: torch.Tensor,
    *,
    max_range: float,
    floor: bool = True,
) -> torch.Tensor:
    """Distance along each ray to the first box (or the floor ``z = 0``); ``inf`` on a miss.

    One slab test over all rays ``[B, R]`` and boxes ``[B, O]``.

    Args:
        origins: ray origins ``[B, 3]`` or ``[B, R, 3]``.
        directions: unit directions ``[B, R, 3]`` or ``[R, 3]``.
        boxes: ``[B, O, 2, 3]`` lower and upper corners.
        max_range: hits beyond this are misses.
        floor: whether the plane ``z = 0`` stops rays.

    Examples:
        >>> import torch
        >>> from tentarl.scenes import cast_rays
        >>> box = torch.tensor([[[[2.0, -1.0, 0.0], [3.0, 1.0, 1.0]]]])
        >>> cast_rays(torch.tensor([[0.0, 0.0, 0.5]]), torch.tensor([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]),
        ...           box, max_range=5.0).tolist()
        [[2.0, inf]]
    """
    B = boxes.shape[0]
    d = directions.to(boxes.dtype).expand(B, *directions.shape[-2:])  # [B, R, 3]
    o = origins.to(boxes.dtype)
    o = o[:, None, :].expand_as(d) if o.ndim == 2 else o
    inv = 1.0 / torch.where(d.abs() < 1e-12, torch.full_like(d, 1e-12), d)
    lo, hi = boxes[:, None, :, 0, :], boxes[:, None, :, 1, :]  # [B, 1, O, 3]
    t1 = (lo - o[:, :, None]) * inv[:, :, None]
    t2 = (hi - o[:, :, None]) * inv[:, :, None]
    t_near = torch.minimum(t1, t2).amax(-1)
    t_far = torch.maximum(t1, t2).amin(-1)
    hit = (t_far >= t_near.clamp_min(0)) & (t_far > 0)
    t = torch.where(hit, t_near.clamp_min(0), torch.full_like(t_near, math.inf)).amin(-1)  # [B, R]
    if floor:
        t_floor = torch.where(d[..., 2] < -1e-9, -o[..., 2] / d[..., 2], torch.full_like(t, math.inf))
        t = torch.minimum(t, t_floor)
    return torch.where(t <= max_range, t, torch.full_like(t, math.inf))


def synthetic_room_points(
    *,
    batch: int,
    seed: int = 0,
    num_obstacles: int = 6,
    room_size: tuple[float, float] = (6.0, 5.0),
    lidar_beams: int = 360,
    lidar_height: float = 0.17,
    lidar_range: float = 3.5,
    depth_resolution: tuple[int, int] = (96, 72),
    depth_fov: tuple[float, float] = (1.59, 1.0),
    depth_origin: tuple[float, float, float] = (-0.05, 0.0, 0.18),
    depth_range: float = 6.0,
    floor_height: float = 0.05,
    dtype: torch.dtype = torch.float32,
) -> tuple[torch.Tensor, torch.Tensor]:
    """LiDAR plus depth-camera points ``[batch, P, 3]`` in R from random box rooms.

    The Turtlebot3's sensors by default (REFERENCE-SETUP): a 360-beam LiDAR 0.17 m up with a
    3.5 m range and a forward depth camera at (-0.05, 0, 0.18) with a 1.59 rad horizontal field
    of view; camera points at ``z <= floor_height`` are invalid, as the authors dropped them.

    Returns:
        ``(points, valid)``: points ``[batch, P, 3]`` (misses are ``inf``) and a bool mask.

    Examples:
        >>> from tentarl.scenes import synthetic_room_points
        >>> from tentarl.grid import EgoGrid
        >>> pts, valid = synthetic_room_points(batch=4, seed=1)
        >>> sigma = EgoGrid.from_preset("turtlebot3").voxelize(pts, valid=valid)
        >>> bool((sigma.sum(-1) > 100).all())
        True
    """
    g = torch.Generator().manual_seed(seed)
    boxes = random_rooms(batch=batch, generator=g, num_obstacles=num_obstacles, room_size=room_size)
    ang = torch.arange(lidar_beams, dtype=torch.float64) * (2 * math.pi / lidar_beams)
    lidar_dir = torch.stack([ang.cos(), ang.sin(), torch.zeros_like(ang)], -1)
    lidar_o = torch.tensor([0.0, 0.0, lidar_height], dtype=torch.float64).expand(batch, 3)
    r = cast_rays(lidar_o, lidar_dir, boxes, max_range=lidar_range, floor=False)
    lidar_pts = lidar_o[:, None] + r[..., None] * lidar_dir
    nu, nv = depth_resolution
    yaw = torch.linspace(depth_fov[0] / 2, -depth_fov[0] / 2, nu, dtype=torch.float64)
    pitch = torch.linspace(depth_fov[1] / 2, -depth_fov[1] / 2, nv, dtype=torch.float64)
    pp, yy = torch.meshgrid(pitch, yaw, indexing="ij")
    cam_dir = torch.stack([pp.cos() * yy.cos(), pp.cos() * yy.sin(), pp.sin()], -1).reshape(-1, 3)
    cam_o = torch.tensor(depth_origin, dtype=torch.float64).expand(batch, 3)
    rc = cast_rays(cam_o, cam_dir, boxes, max_range=depth_range, floor=True)
    cam_pts = cam_o[:, None] + rc[..., None] * cam_dir
    pts = torch.cat([lidar_pts, cam_pts], dim=1)
    valid = torch.isfinite(pts).all(-1)
    valid[:, lidar_beams:] &= cam_pts[..., 2] > floor_height
    return pts.to(dtype), valid
