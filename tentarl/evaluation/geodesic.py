"""Shortest collision-free start-goal path lengths of a map, for SPL.

The map's ground footprint is rasterised (cell ``resolution``); a cell is blocked when its
centre lies within ``inflation`` of a wall or obstacle that stands on the ground (table tops and
other elevated parts, ``elevation > 0``, do not block: the robot may pass under them, and
leaving an obstacle out can only shorten the path). Dijkstra over the free cells with a
16-neighbourhood (the 8 king moves plus the 8 knight moves, within about 2.7% of the Euclidean
length in free space) gives the length from the goal cell to every cell. The result is clamped
below by the straight-line distance and is meant as a (slightly loose) lower bound of what a
robot of half-width ``inflation`` can drive; with ``inflation`` at the robot's half-width
(0.2 m for the Turtlebot3) every successful episode's path is at least about this long.

Examples:
    >>> from tentarl.evaluation.geodesic import shortest_path_lengths
    >>> from tentarl.sim.maps import load_map
    >>> spec = load_map("t0s")
    >>> l = shortest_path_lengths(spec, [(-2.0, -1.0)], [(2.0, 1.0)])
    >>> 4.47 <= float(l[0]) < 6.0    # at least the straight 4.47 m; the cubes may add a detour
    True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tentarl.sim.maps import BoxObstacle, CylinderObstacle, MapSpec

__all__ = ["occupancy_raster", "shortest_path_lengths"]

_MOVES = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1),
          (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)]


def occupancy_raster(spec: MapSpec, *, resolution: float = 0.05, inflation: float = 0.2,
                     margin: float = 0.5) -> tuple[np.ndarray, tuple[float, float]]:
    """Blocked cells ``[nx, ny]`` (bool) of ``spec`` and the world position of cell ``(0, 0)``'s centre.

    Examples:
        >>> from tentarl.evaluation.geodesic import occupancy_raster
        >>> from tentarl.sim.maps import load_map
        >>> blocked, origin = occupancy_raster(load_map("t0s"), resolution=0.1)
        >>> blocked.dtype, bool(blocked.any()), bool((~blocked).any())
        (dtype('bool'), True, True)
    """
    if not (isinstance(resolution, (int, float)) and resolution > 0):
        raise ValueError(f"resolution must be > 0, got {resolution!r}")
    if not (isinstance(inflation, (int, float)) and inflation >= 0):
        raise ValueError(f"inflation must be >= 0, got {inflation!r}")
    (xlo, xhi), (ylo, yhi) = spec.bounds
    x0, y0 = xlo - margin, ylo - margin
    nx = int(math.ceil((xhi - xlo + 2 * margin) / resolution))
    ny = int(math.ceil((yhi - ylo + 2 * margin) / resolution))
    xs = x0 + (np.arange(nx) + 0.5) * resolution
    ys = y0 + (np.arange(ny) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    blocked = np.zeros((nx, ny), dtype=bool)
    for obs in (*spec.walls, *spec.obstacles):
        if getattr(obs, "elevation", 0.0) > 0:
            continue
        if isinstance(obs, BoxObstacle):
            c, s = math.cos(obs.yaw), math.sin(obs.yaw)
            dx, dy = gx - obs.center[0], gy - obs.center[1]
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            ex = np.maximum(np.abs(lx) - obs.size[0] / 2, 0.0)
            ey = np.maximum(np.abs(ly) - obs.size[1] / 2, 0.0)
            blocked |= ex * ex + ey * ey < inflation * inflation + 1e-12
        elif isinstance(obs, CylinderObstacle):
            d = np.hypot(gx - obs.center[0], gy - obs.center[1]) - obs.radius
            blocked |= d < inflation
    # the outside of the free area counts as blocked (maps are walled, this closes gaps)
    outside = (gx < xlo) | (gx > xhi) | (gy < ylo) | (gy > yhi)
    return blocked | outside, (x0 + 0.5 * resolution, y0 + 0.5 * resolution)


def shortest_path_lengths(
    spec: MapSpec,
    starts: Sequence[Sequence[float]],
    goals: Sequence[Sequence[float]],
    *,
    resolution: float = 0.05,
    inflation: float = 0.2,
) -> np.ndarray:
    """Shortest free path length (m) from each start ``(x, y)`` to its goal ``(x, y)``.

    A start or goal cell that is blocked (e.g. within ``inflation`` of a wall) is moved to the
    nearest free cell; a pair with no free path gets the straight-line distance.

    Examples:
        >>> from tentarl.evaluation.geodesic import shortest_path_lengths
        >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region
        >>> wall = BoxObstacle(name="w", center=(0.0, -0.5), size=(0.2, 3.0, 1.0))   # gap at y > 1
        >>> spec = MapSpec(name="gap", bounds=((-2, 2), (-2, 2)), obstacles=(wall,),
        ...                start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))))
        >>> # around the wall's end, kept 0.2 m (the inflation) away: 2 x 1.39 + 0.6
        >>> round(float(shortest_path_lengths(spec, [(-1, 0)], [(1, 0)])[0]), 1)
        3.4
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    starts_a = np.asarray(starts, dtype=float).reshape(-1, 2)
    goals_a = np.asarray(goals, dtype=float).reshape(-1, 2)
    if starts_a.shape != goals_a.shape:
        raise ValueError(f"starts and goals must pair up, got {starts_a.shape[0]} and {goals_a.shape[0]}")
    straight = np.hypot(*(goals_a - starts_a).T)
    if starts_a.shape[0] == 0:
        return straight
    blocked, (ox, oy) = occupancy_raster(spec, resolution=resolution, inflation=inflation)
    nx, ny = blocked.shape
    free = ~blocked
    idx = -np.ones((nx, ny), dtype=np.int64)
    idx[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    for dx, dy in _MOVES:
        a = free[max(0, -dx):nx - max(0, dx), max(0, -dy):ny - max(0, dy)]
        b = free[max(0, dx):nx - max(0, -dx) or None, max(0, dy):ny - max(0, -dy) or None]
        ok = a & b
        if abs(dx) + abs(dy) == 3:  # a knight move also needs the two cells it cuts through
            sx, sy = int(np.sign(dx)), int(np.sign(dy))
            step1 = (sx, 0) if abs(dx) == 2 else (0, sy)
            for mx, my in (step1, (sx, sy)):
                c = free[max(0, -dx) + mx:nx - max(0, dx) + mx or None, max(0, -dy) + my:ny - max(0, dy) + my or None]
                ok &= c
        ia = idx[max(0, -dx):nx - max(0, dx), max(0, -dy):ny - max(0, dy)][ok]
        ib = idx[max(0, dx):nx - max(0, -dx) or None, max(0, dy):ny - max(0, -dy) or None][ok]
        rows.append(ia)
        cols.append(ib)
        weights.append(np.full(ia.shape, resolution * math.hypot(dx, dy)))
    n = int(free.sum())
    graph = csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    free_cells = np.argwhere(free)
    centres = np.stack([ox + free_cells[:, 0] * resolution, oy + free_cells[:, 1] * resolution], -1)

    def cell_of(points: np.ndarray) -> np.ndarray:
        d = ((points[:, None, :] - centres[None, :, :]) ** 2).sum(-1) if len(points) * n < 5e7 else None
        if d is not None:
            return d.argmin(1)
        return np.array([((centres - p) ** 2).sum(-1).argmin() for p in points])

    goal_keys, goal_inverse = np.unique(np.round(goals_a, 6), axis=0, return_inverse=True)
    goal_cells = cell_of(goal_keys)
    start_cells = cell_of(starts_a)
    dist = dijkstra(graph, directed=False, indices=goal_cells)  # [G, n]
    out = dist[goal_inverse.reshape(-1), start_cells]
    out = np.where(np.isfinite(out), out, straight)
    return np.maximum(out, straight)
