"""Seeded procedural rooms: a walled rectangle with random boxes, cylinders and pedestrians.

:func:`random_room` returns a validated :class:`~tentarl.sim.maps.MapSpec` in the training layout
(goal regions drawn from the start regions with a different index). The same arguments give the same
map. Placement is rejection sampling (a one-off construction, not on the simulation hot path).

Examples:
    >>> from tentarl.sim.procedural import random_room
    >>> spec = random_room(seed=3, size=(8.0, 6.0), num_obstacles=6, num_pedestrians=3)
    >>> len(spec.obstacles), spec.num_pedestrians, len(spec.start_regions)
    (6, 3, 4)
    >>> spec == random_room(seed=3, size=(8.0, 6.0), num_obstacles=6, num_pedestrians=3)
    True
"""

from __future__ import annotations

import math
import random

from tentarl.sim.maps import (
    DEFAULT_CLEARANCE,
    ROUTES,
    BoxObstacle,
    CylinderObstacle,
    MapSpec,
    PedestrianGroup,
    Region,
    rect_gap,
)

__all__ = ["random_room"]


def random_room(
    *,
    seed: int,
    size: tuple[float, float] = (8.0, 6.0),
    num_obstacles: int = 8,
    num_pedestrians: int = 0,
    density: float | None = None,
    num_regions: int = 4,
    region_size: float = 1.0,
    obstacle_size: tuple[float, float] = (0.3, 1.2),
    obstacle_height: float = 1.0,
    cylinder_fraction: float = 0.5,
    min_gap: float = 0.6,
    pedestrian_route: str = "cycle",
    num_waypoints: int = 3,
    speed_mean: float = 0.4,
    speed_std: float = 0.08,
    clearance: float = DEFAULT_CLEARANCE,
    avoid_walls: bool = True,
    name: str | None = None,
    max_tries: int = 2000,
) -> MapSpec:
    """A random walled room.

    Args:
        seed: Seed of the placement (same seed, same map).
        size: Inner free area ``(w, h)`` in m, centred at the origin.
        num_obstacles: Number of obstacles (ignored when ``density`` is given).
        num_pedestrians: Number of pedestrians (one agent per group).
        density: Target fraction of the free area covered by obstacle footprints; sets the count.
        num_regions: Number of start/goal rectangles (at least 2).
        region_size: Side of the square start/goal rectangles.
        obstacle_size: ``(min, max)`` footprint side (boxes) or diameter (cylinders).
        obstacle_height: Height of the obstacles.
        cylinder_fraction: Probability that an obstacle is a cylinder rather than a yawed box.
        min_gap: Minimum free gap between obstacles (and between obstacles and walls).
        pedestrian_route: ``"cycle"`` (random waypoint loop) or ``"random_goals"`` or
            ``"back_and_forth"``.
        num_waypoints: Waypoints per pedestrian route.
        speed_mean: Mean pedestrian speed (m/s).
        speed_std: Standard deviation of the pedestrian speed.
        clearance: Minimum distance between start/goal regions and obstacles.
        avoid_walls: ``pedestrians_avoid_walls`` of the map.
        name: Map name (default ``"random_<seed>"``).
        max_tries: Rejection-sampling attempts per placed item.

    Returns:
        A validated :class:`~tentarl.sim.maps.MapSpec`.

    Raises:
        ValueError: on bad arguments, or when the items do not fit (e.g. too many obstacles).

    Examples:
        >>> from tentarl.sim.procedural import random_room
        >>> spec = random_room(seed=0, size=(10.0, 8.0), density=0.08)
        >>> 0 < len(spec.obstacles)
        True
    """
    w, h = size
    if not (w > 0 and h > 0 and math.isfinite(w) and math.isfinite(h)):
        raise ValueError(f"size: expected two positive numbers, got {size!r}")
    if num_regions < 2:
        raise ValueError(f"num_regions: at least 2 are needed, got {num_regions}")
    if num_obstacles < 0 or num_pedestrians < 0:
        raise ValueError(f"num_obstacles / num_pedestrians must be >= 0, got {num_obstacles}, {num_pedestrians}")
    lo, hi = obstacle_size
    if not 0 < lo <= hi:
        raise ValueError(f"obstacle_size: expected 0 < min <= max, got {obstacle_size!r}")
    if pedestrian_route not in ROUTES:
        raise ValueError(f"pedestrian_route: expected one of {ROUTES}, got {pedestrian_route!r}")
    if not 0.0 <= cylinder_fraction <= 1.0:
        raise ValueError(f"cylinder_fraction: expected a value in [0, 1], got {cylinder_fraction}")
    if density is not None:
        if not 0.0 <= density < 1.0:
            raise ValueError(f"density: expected a value in [0, 1), got {density}")
        mean_area = ((lo + hi) / 2) ** 2 * (1 - cylinder_fraction + cylinder_fraction * math.pi / 4)
        num_obstacles = int(round(density * w * h / mean_area))
    rng = random.Random(seed)
    bx, by = (-w / 2, w / 2), (-h / 2, h / 2)
    t = 1.0
    walls = (
        BoxObstacle(name="wall_s", kind="wall", center=(0.0, by[0] - t / 2), size=(w + 2 * t, t, 3.0)),
        BoxObstacle(name="wall_n", kind="wall", center=(0.0, by[1] + t / 2), size=(w + 2 * t, t, 3.0)),
        BoxObstacle(name="wall_w", kind="wall", center=(bx[0] - t / 2, 0.0), size=(t, h, 3.0)),
        BoxObstacle(name="wall_e", kind="wall", center=(bx[1] + t / 2, 0.0), size=(t, h, 3.0)),
    )
    margin = clearance + 0.05
    regions: list[Region] = []
    for _ in range(num_regions):
        for _ in range(max_tries):
            x0 = rng.uniform(bx[0] + margin, bx[1] - margin - region_size)
            y0 = rng.uniform(by[0] + margin, by[1] - margin - region_size)
            reg = Region(x=(x0, x0 + region_size), y=(y0, y0 + region_size))
            if all(rect_gap((reg.x, reg.y), (r.x, r.y)) >= 1.0 for r in regions):
                regions.append(reg)
                break
        else:
            raise ValueError(f"num_regions: could not place {num_regions} regions of {region_size} m in {size}")
    obstacles: list[BoxObstacle | CylinderObstacle] = []
    for i in range(num_obstacles):
        for _ in range(max_tries):
            d = rng.uniform(lo, hi)
            x = rng.uniform(bx[0], bx[1])
            y = rng.uniform(by[0], by[1])
            if rng.random() < cylinder_fraction:
                obs: BoxObstacle | CylinderObstacle = CylinderObstacle(
                    name=f"cyl_{i}", kind="CYL", center=(x, y), radius=d / 2, height=obstacle_height)
            else:
                obs = BoxObstacle(name=f"box_{i}", kind="BOX", center=(x, y), size=(d, rng.uniform(lo, hi), obstacle_height),
                                  yaw=rng.uniform(-math.pi, math.pi))
            fb = obs.footprint_bounds()
            inside = fb[0][0] >= bx[0] + min_gap and fb[0][1] <= bx[1] - min_gap and fb[1][0] >= by[0] + min_gap and fb[1][1] <= by[1] - min_gap
            if not inside:
                continue
            if any(r.distance_to(obs) < max(clearance, min_gap) for r in regions):
                continue
            if any(rect_gap(fb, o.footprint_bounds()) < min_gap for o in obstacles):
                continue
            obstacles.append(obs)
            break
        else:
            raise ValueError(f"num_obstacles: could only place {len(obstacles)} of {num_obstacles} obstacles in {size}")

    def free_point() -> tuple[float, float]:
        for _ in range(max_tries):
            p = (rng.uniform(bx[0] + 0.5, bx[1] - 0.5), rng.uniform(by[0] + 0.5, by[1] - 0.5))
            if all(o.distance(p) > 0.6 for o in obstacles):
                return (round(p[0], 4), round(p[1], 4))
        raise ValueError(f"num_pedestrians: no free point for a pedestrian in {size}")

    peds = []
    for i in range(num_pedestrians):
        wps = tuple(free_point() for _ in range(max(num_waypoints, 2 if pedestrian_route != "random_goals" else 0)))
        start = free_point()
        peds.append(PedestrianGroup(name=f"p{i}", start=start, spread=(0.0, 0.0), count=1,
                                    waypoints=() if pedestrian_route == "random_goals" else wps,
                                    waypoint_radius=0.5, route=pedestrian_route, speed_mean=speed_mean,
                                    speed_std=speed_std))
    return MapSpec(
        name=name or f"random_{seed}",
        description=f"Procedural room {w} x {h} m (seed {seed}): {len(obstacles)} obstacles, {num_pedestrians} pedestrians.",
        walls=walls, obstacles=tuple(obstacles), start_regions=tuple(regions), bounds=(bx, by),
        pedestrians=tuple(peds), pedestrians_avoid_walls=avoid_walls, clearance=clearance,
    )
