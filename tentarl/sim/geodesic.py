"""Geodesic geometry of a map's free space: path lengths (SPL), reachability, distance fields, paths.

The map's ground footprint is rasterised (cell ``resolution``); a cell is blocked when its
centre lies within ``inflation`` of a wall or obstacle that stands on the ground (table tops and
other elevated parts, ``elevation > 0``, do not block: the robot may pass under them, and
leaving an obstacle out can only shorten the path). Dijkstra over the free cells with a
16-neighbourhood (the 8 king moves plus the 8 knight moves, within about 2.7% of the Euclidean
length in free space) gives the length from the goal cell to every cell. The result is clamped
below by the straight-line distance and is meant as a (slightly loose) lower bound of what a
robot of half-width ``inflation`` can drive; with ``inflation`` at the robot's half-width
(0.2 m for the Turtlebot3) every successful episode's path is at least about this long.

:class:`FreeSpace` keeps the raster, its graph and its connected components for one map and
answers the other questions asked of the same grid: is a region reachable from another
(:mod:`tentarl.sim.worlds` validation), the distance to a target from every cell and the
direction of steepest descent (pedestrian routing in :mod:`tentarl.sim.pedestrians`), the
shortest path as a few corner points (pedestrian waypoints, the subgoal transform).

Examples:
    >>> from tentarl.sim.geodesic import shortest_path_lengths
    >>> from tentarl.sim.maps import load_map
    >>> spec = load_map("t0s")
    >>> l = shortest_path_lengths(spec, [(-2.0, -1.0)], [(2.0, 1.0)])
    >>> 4.47 <= float(l[0]) < 6.0    # at least the straight 4.47 m; the cubes may add a detour
    True
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
import torch

from tentarl.sim.maps import BoxObstacle, CylinderObstacle, MapSpec, Region

__all__ = ["BlockedCells", "FreeSpace", "RasterTable", "free_space", "occupancy_raster", "shortest_path_lengths"]

_MOVES = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1),
          (2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1)]

#: Shortest-path trees (one per goal cell) a FreeSpace keeps for re-plans towards the same goal.
_TREES_KEPT = 64


def _free_graph(free: np.ndarray, resolution: float):
    """The 16-neighbour graph (``scipy.sparse`` CSR, edge weights in m) over the free cells of
    ``free`` [nx, ny], numbered in row-major order of ``np.argwhere(free)``."""
    from scipy.sparse import csr_matrix

    nx, ny = free.shape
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
    return csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def occupancy_raster(spec: MapSpec, *, resolution: float = 0.05, inflation: float = 0.2,
                     margin: float = 0.5) -> tuple[np.ndarray, tuple[float, float]]:
    """Blocked cells ``[nx, ny]`` (bool) of ``spec`` and the world position of cell ``(0, 0)``'s centre.

    Examples:
        >>> from tentarl.sim.geodesic import occupancy_raster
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


@functools.lru_cache(maxsize=256)
def _shared_raster(spec: MapSpec, resolution: float, inflation: float) -> tuple[np.ndarray, tuple[float, float]]:
    """:func:`occupancy_raster` of one map, computed once for :class:`FreeSpace` and
    :class:`BlockedCells` (read-only: both only read it)."""
    blocked, origin = occupancy_raster(spec, resolution=resolution, inflation=inflation)
    blocked.setflags(write=False)
    return blocked, origin


class RasterTable:
    """Rasters of values, one per world, in one flat table looked up for all worlds at once.

    A point reads the cell whose centre is nearest; points beyond a raster read its edge (so a
    raster that is blocked, or zero, around its map reads so outside it too). Worlds that share a
    raster (the same tensor) share its entries.

    Args:
        rasters: per world ``(origin, values)``: the world position of cell ``(0, 0)``'s centre and
            a ``[nx, ny]`` tensor.
        resolution: cell edge (m).

    Examples:
        >>> import torch
        >>> from tentarl.sim.geodesic import RasterTable
        >>> values = torch.arange(6.0).reshape(3, 2)          # cells (0..2, 0..1) of 1 m
        >>> table = RasterTable([((0.0, 0.0), values)], resolution=1.0)
        >>> table(torch.tensor([[[1.1, 0.9], [9.0, -9.0]]])).tolist()   # cell (1, 1); beyond: the edge (2, 0)
        [[3.0, 4.0]]
    """

    def __init__(self, rasters: Sequence[tuple[tuple[float, float], torch.Tensor]], *, resolution: float) -> None:
        self.resolution = float(resolution)
        tables, meta, offset, index = [], [], 0, {}
        for origin, values in rasters:
            key = id(values)
            if key not in index:
                index[key] = (origin[0], origin[1], values.shape[0], values.shape[1], offset)
                tables.append(values.reshape(-1))
                offset += values.numel()
            meta.append(index[key])
        self.table = torch.cat(tables) if tables else torch.zeros(0)
        m = torch.tensor(meta, dtype=torch.float64).reshape(-1, 5)
        self._origin = m[:, 0:2]  # [N, 2]
        self._cells = m[:, 2:4].long()  # [N, 2] (nx, ny)
        self._offset = m[:, 4].long()  # [N]

    def __len__(self) -> int:
        return self._offset.shape[0]

    def __call__(self, points: torch.Tensor) -> torch.Tensor:
        """``[N, ..., 2]`` world-frame points -> ``[N, ...]`` the value of world ``i``'s raster there."""
        if points.dim() < 2 or points.shape[0] != len(self) or points.shape[-1] != 2:
            raise ValueError(f"{type(self).__name__}: points must be [{len(self)}, ..., 2] (one row per world), "
                             f"got {tuple(points.shape)}")
        if self.table.device != points.device:  # moved once, kept where the points are
            self.table, self._origin = self.table.to(points.device), self._origin.to(points.device)
            self._cells, self._offset = self._cells.to(points.device), self._offset.to(points.device)
        lead = (len(self),) + (1,) * (points.dim() - 2)
        origin = self._origin.view(*lead, 2)
        cells = self._cells.view(*lead, 2)
        index = ((points.to(torch.float64) - origin) / self.resolution).round().clamp(min=0).long()
        index = torch.minimum(index, cells - 1)
        flat = self._offset.view(lead) + index[..., 0] * cells[..., 1] + index[..., 1]
        return self.table[flat]


class BlockedCells(RasterTable):
    """The blocked cells of each world's map in one flat table, looked up for all worlds at once.

    World ``i``'s raster is :func:`occupancy_raster` of ``maps[i]`` (built once per distinct map and
    shared with :class:`FreeSpace` at the same resolution and inflation);
    a point is looked up in the cell whose centre is nearest, and points beyond the raster read
    its edge (outside the map's bounds: blocked).

    Args:
        maps: one map per world.
        resolution: cell edge (m).
        inflation: a cell is blocked when its centre lies within this of a wall or an obstacle
            standing on the ground (m).

    Examples:
        >>> import torch
        >>> from tentarl.sim.geodesic import BlockedCells
        >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region
        >>> box = BoxObstacle(name="b", center=(1.0, 0.0), size=(0.4, 0.4, 0.5))
        >>> spec = MapSpec(name="one box", bounds=((-2, 2), (-2, 2)), obstacles=(box,),
        ...                start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(-1, -1), y=(1, 1))))
        >>> cells = BlockedCells([spec], resolution=0.05, inflation=0.1)
        >>> cells(torch.tensor([[[0.75, 0.0], [0.5, 0.0], [5.0, 0.0]]])).tolist()   # near the box, free, outside
        [[True, False, True]]
    """

    def __init__(self, maps: Sequence[MapSpec], *, resolution: float, inflation: float) -> None:
        self.inflation = float(inflation)
        rasters = {}
        for spec in maps:
            if spec not in rasters:
                blocked, origin = _shared_raster(spec, float(resolution), self.inflation)
                rasters[spec] = (origin, torch.from_numpy(blocked.copy()))
        super().__init__([rasters[spec] for spec in maps], resolution=resolution)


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
        >>> from tentarl.sim.geodesic import shortest_path_lengths
        >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region
        >>> wall = BoxObstacle(name="w", center=(0.0, -0.5), size=(0.2, 3.0, 1.0))   # gap at y > 1
        >>> spec = MapSpec(name="gap", bounds=((-2, 2), (-2, 2)), obstacles=(wall,),
        ...                start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))))
        >>> # around the wall's end, kept 0.2 m (the inflation) away: 2 x 1.39 + 0.6
        >>> round(float(shortest_path_lengths(spec, [(-1, 0)], [(1, 0)])[0]), 1)
        3.4
    """
    from scipy.sparse.csgraph import dijkstra

    starts_a = np.asarray(starts, dtype=float).reshape(-1, 2)
    goals_a = np.asarray(goals, dtype=float).reshape(-1, 2)
    if starts_a.shape != goals_a.shape:
        raise ValueError(f"starts and goals must pair up, got {starts_a.shape[0]} and {goals_a.shape[0]}")
    straight = np.hypot(*(goals_a - starts_a).T)
    if starts_a.shape[0] == 0:
        return straight
    blocked, (ox, oy) = occupancy_raster(spec, resolution=resolution, inflation=inflation)
    free = ~blocked
    graph = _free_graph(free, resolution)
    n = graph.shape[0]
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
    dist = dijkstra(graph, directed=True, indices=goal_cells)  # the graph holds both directions  # [G, n]
    out = dist[goal_inverse.reshape(-1), start_cells]
    out = np.where(np.isfinite(out), out, straight)
    return np.maximum(out, straight)


class FreeSpace:
    """The free cells of one map for a round body of radius ``inflation``, with their graph.

    Cells are those of :func:`occupancy_raster`; a point belongs to the cell whose centre is
    nearest. Two cells are connected when the 16-neighbour graph of
    :func:`shortest_path_lengths` joins them (its components are the 8-connected components of
    the free cells: a knight move needs the two cells it cuts through).

    Args:
        spec: The map.
        resolution: Cell side (m).
        inflation: Radius of the body (m): cells whose centre is closer than this to a wall or an
            obstacle standing on the ground are blocked.

    Examples:
        >>> from tentarl.sim.geodesic import FreeSpace
        >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region
        >>> wall = BoxObstacle(name="w", center=(0.0, -0.5), size=(0.2, 3.0, 1.0))   # gap at y > 1
        >>> spec = MapSpec(name="gap", bounds=((-2, 2), (-2, 2)), obstacles=(wall,),
        ...                start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))))
        >>> fs = FreeSpace(spec, resolution=0.05)
        >>> fs.is_free([(-1.0, 0.0), (0.0, 0.0)]).tolist()
        [True, False]
        >>> path = fs.path((-1.0, 0.0), (1.0, 0.0))       # around the wall's end
        >>> bool(path[:, 1].max() > 1.0), path[0].tolist(), path[-1].tolist()
        (True, [-1.0, 0.0], [1.0, 0.0])
        >>> d = fs.distance_fields([(1.0, 0.0)])            # geodesic distance from every cell
        >>> abs(float(d[0][fs.cells([(-1.0, 0.0)])][0]) - 3.38) < 0.1   # 2 x 1.39 + 0.6 by hand
        True
    """

    def __init__(self, spec: MapSpec, *, resolution: float = 0.1, inflation: float = 0.2) -> None:
        from scipy import ndimage

        self.spec = spec
        self.resolution = float(resolution)
        self.inflation = float(inflation)
        self.blocked, self.origin = _shared_raster(spec, resolution, inflation)
        self.free = ~self.blocked
        self.shape = self.free.shape
        self.index = -np.ones(self.shape, dtype=np.int64)
        self.index[self.free] = np.arange(int(self.free.sum()))
        self.labels, self.num_components = ndimage.label(self.free, structure=np.ones((3, 3), dtype=bool))
        if self.free.any():
            self._nearest_free = ndimage.distance_transform_edt(
                self.blocked, return_distances=False, return_indices=True)
        else:
            self._nearest_free = None
        self._graph = None
        self._trees: dict[int, np.ndarray] = {}  # goal cell -> predecessors (most recent last)

    @property
    def graph(self):
        """The 16-neighbour graph over the free cells (``scipy.sparse`` CSR, weights in m)."""
        if self._graph is None:
            self._graph = _free_graph(self.free, self.resolution)
        return self._graph

    def cells(self, points: Sequence[Sequence[float]] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid indices ``(ix, iy)`` of the cells of ``points`` [M, 2] (clipped to the grid)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        ix = np.clip(np.rint((pts[:, 0] - self.origin[0]) / self.resolution).astype(np.int64), 0, self.shape[0] - 1)
        iy = np.clip(np.rint((pts[:, 1] - self.origin[1]) / self.resolution).astype(np.int64), 0, self.shape[1] - 1)
        return ix, iy

    def centres(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """World positions ``[M, 2]`` of cell centres."""
        return np.stack([self.origin[0] + np.asarray(ix) * self.resolution,
                         self.origin[1] + np.asarray(iy) * self.resolution], axis=-1)

    def is_free(self, points) -> np.ndarray:
        """``[M]`` bool: the cell of each point is free."""
        return self.free[self.cells(points)]

    def component(self, points) -> np.ndarray:
        """``[M]`` connected-component label of each point's cell (0: blocked)."""
        return self.labels[self.cells(points)]

    def snap(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Cells of ``points``, each moved to the nearest free cell when blocked."""
        ix, iy = self.cells(points)
        if self._nearest_free is None:
            raise ValueError(f"map {self.spec.name!r}: no free cell for a body of radius {self.inflation} m")
        return self._nearest_free[0][ix, iy], self._nearest_free[1][ix, iy]

    def region_cells(self, region: Region) -> tuple[np.ndarray, np.ndarray]:
        """Cells whose centres lie in ``region`` (the nearest cell for a point or a thin region)."""
        (ix0, ix1), (iy0, iy1) = self.cells([(region.x[0], region.y[0]), (region.x[1], region.y[1])])
        ixs, iys = np.arange(int(ix0), int(ix1) + 1), np.arange(int(iy0), int(iy1) + 1)
        gx, gy = np.meshgrid(ixs, iys, indexing="ij")
        return gx.ravel(), gy.ravel()

    def distance_fields(self, targets) -> np.ndarray:
        """Geodesic distance (m) from every cell to each target: ``[G, nx, ny]``, ``inf`` where
        blocked or unreachable. A blocked target is moved to the nearest free cell."""
        from scipy.sparse.csgraph import dijkstra

        tx, ty = self.snap(targets)
        dist = dijkstra(self.graph, directed=True, indices=self.index[tx, ty])  # [G, n_free]; both directions stored
        out = np.full((len(tx), *self.shape), np.inf)
        out[:, self.free] = dist
        return out

    def descent_directions(self, targets) -> np.ndarray:
        """Unit steps ``[G, nx, ny, 2]`` along the shortest path to each target from every cell
        (towards the neighbour of least distance); zero at the target, on blocked cells and where
        the target cannot be reached."""
        dist = self.distance_fields(targets)
        g, nx, ny = dist.shape
        pad = 2
        padded = np.full((g, nx + 2 * pad, ny + 2 * pad), np.inf)
        padded[:, pad:pad + nx, pad:pad + ny] = dist
        best = np.full(dist.shape, np.inf)
        step = np.zeros((*dist.shape, 2))
        for dx, dy in _MOVES:
            nb = padded[:, pad + dx:pad + dx + nx, pad + dy:pad + dy + ny] + self.resolution * math.hypot(dx, dy)
            better = nb < best
            best = np.where(better, nb, best)
            norm = math.hypot(dx, dy)
            step[better] = (dx / norm, dy / norm)
        moving = np.isfinite(dist) & (best < dist + 1e-9) & (dist > 0)
        step[~moving] = 0.0
        return step

    def path(self, start: Sequence[float], goal: Sequence[float]) -> np.ndarray | None:
        """The shortest free path from ``start`` to ``goal`` as corner points ``[L, 2]`` (start and
        goal included, straight free segments between them), or ``None`` if there is none."""
        from scipy.sparse.csgraph import dijkstra

        (sx,), (sy,) = self.snap([start])
        (gx,), (gy,) = self.snap([goal])
        s, t = int(self.index[sx, sy]), int(self.index[gx, gy])
        pred = self._trees.pop(t, None)  # the shortest-path tree towards t (re-plans keep their goal)
        if pred is None:
            # the graph stores both directions of every edge: directed=True skips scipy's transpose
            _, pred = dijkstra(self.graph, directed=True, indices=t, return_predecessors=True)
        self._trees[t] = pred
        while len(self._trees) > _TREES_KEPT:
            self._trees.pop(next(iter(self._trees)))
        if s != t and pred[s] < 0:
            return None
        chain = [s]
        while chain[-1] != t:
            chain.append(int(pred[chain[-1]]))
        cells = np.argwhere(self.free)[chain]
        pts = self.centres(cells[:, 0], cells[:, 1])
        keep = [0]
        while keep[-1] < len(pts) - 1:  # string pulling: jump to the farthest visible cell
            keep.append(self._farthest_visible(pts, keep[-1]))
        out = pts[keep]
        out[0], out[-1] = start, goal
        return out

    def _farthest_visible(self, pts: np.ndarray, i: int) -> int:
        # the largest j > i + 1 whose segment from pts[i] is free (else i + 1): every segment
        # sampled as segment_free does (a quarter cell; shorter ones repeat their end point)
        a, b = pts[i], pts[i + 2:]
        if not len(b):
            return i + 1
        counts = np.maximum(2, np.ceil(np.hypot(*(b - a).T) / (self.resolution / 4)).astype(np.int64) + 1)
        k = np.arange(int(counts.max()))[None, :]
        t = (np.minimum(k, counts[:, None] - 1) / (counts[:, None] - 1))[..., None]   # [M, S, 1]
        samples = a + t * (b - a)[:, None, :]
        free = self.is_free(samples.reshape(-1, 2)).reshape(samples.shape[:2]).all(axis=1)
        seen = np.flatnonzero(free)
        return i + 2 + int(seen[-1]) if seen.size else i + 1

    def segment_free(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Whether every cell along the segment ``a``-``b`` (sampled at a quarter cell) is free."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(math.ceil(np.hypot(*(b - a)) / (self.resolution / 4))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return bool(self.is_free(a + t * (b - a)).all())


@functools.lru_cache(maxsize=128)
def free_space(spec: MapSpec, *, resolution: float = 0.1, inflation: float = 0.2) -> FreeSpace:
    """A cached :class:`FreeSpace` of ``spec`` (maps are immutable and hashable).

    Examples:
        >>> from tentarl.sim.geodesic import free_space
        >>> from tentarl.sim.maps import load_map
        >>> free_space(load_map("t0s")) is free_space(load_map("t0s"))
        True
    """
    return FreeSpace(spec, resolution=resolution, inflation=inflation)
