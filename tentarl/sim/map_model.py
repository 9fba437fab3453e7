"""The map model: walls, obstacles, regions and pedestrian groups as validated dataclasses.

A map is a :class:`MapSpec`: walls and obstacles (boxes and vertical cylinders standing on the
ground), start and goal regions, and pedestrian groups with their routes. Constructing one
checks its values and its geometry (sizes and speeds within physical bounds, obstacles inside
the walls, regions clear of obstacles, pedestrian starts and waypoints in free space) and raises
:class:`ValueError` naming the offending field. Reading and writing maps (YAML), map names and
the checks that need a raster of the map (reachability) are :mod:`tentarl.sim.maps`.

Conventions: metres and radians, world frame, z = 0 is the ground, yaw counter-clockwise about +z
from +x. A box's ``size`` is its full extent ``(sx, sy, sz)`` along its local axes; its bottom face is
at ``elevation`` (0 by default: standing on the ground, so its centre is at ``elevation + sz / 2``).

Examples:
    >>> import torch
    >>> from tentarl.sim.maps import load_map
    >>> spec = load_map("t0s")
    >>> len(spec.walls), len(spec.obstacles), len(spec.start_regions)
    (8, 2, 4)
    >>> start, goal = spec.sample_start_goal(torch.Generator().manual_seed(0), 5)
    >>> start.shape, goal.shape
    (torch.Size([5, 3]), torch.Size([5, 2]))
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Union

import torch

__all__ = [
    "BoxObstacle",
    "CylinderObstacle",
    "Obstacle",
    "Region",
    "PedestrianGroup",
    "MapSpec",
    "ROUTES",
    "DEFAULT_CLEARANCE",
    "MAX_EXTENT",
    "MAX_PEDESTRIAN_SPEED",
    "MAX_PEDESTRIAN_SIZE",
    "MAX_GROUP_SIZE",
    "Rect",
    "rect_gap",
]

#: Pedestrian route kinds (see :class:`PedestrianGroup`).
ROUTES = ("cycle", "back_and_forth", "random_goals")
#: Default minimum distance (m) from start/goal regions to walls and obstacles: the circumradius of
#: the Turtlebot3 body box x [-0.2, 0.25], y [-0.2, 0.2] of the authors' task config.
DEFAULT_CLEARANCE = 0.32
#: Largest extent (m) of a map's free area and of any obstacle dimension (beyond it a value is a typo)
MAX_EXTENT = 200.0
#: Fastest pedestrian cruise speed (m/s; a brisk walk is 1.5-2, a run 3)
MAX_PEDESTRIAN_SPEED = 3.0
#: Largest pedestrian collision box side (m)
MAX_PEDESTRIAN_SIZE = 3.0
#: Most agents in one pedestrian group
MAX_GROUP_SIZE = 100
#: Tolerance (m) for obstacles touching the bounds or walls (the source footprints are rounded).
_TOL = 0.05
# region tables [K, 4] (x0, x1, y0, y1) float64 per (regions, device): built once, so that a
# reset on a CUDA device copies nothing from the host (the tensors are only read)
_REGION_TABLES: dict[tuple, torch.Tensor] = {}


def _region_table(regions: tuple, device: torch.device) -> torch.Tensor:
    key = (regions, str(device))
    table = _REGION_TABLES.get(key)
    if table is None:
        table = _REGION_TABLES[key] = torch.tensor(
            [[r.x[0], r.x[1], r.y[0], r.y[1]] for r in regions], dtype=torch.float64, device=device)
    return table

Vec2 = tuple[float, float]
#: An axis-aligned rectangle ``((x0, x1), (y0, y1))`` (m).
Rect = tuple[tuple[float, float], tuple[float, float]]


def rect_gap(a: Rect, b: Rect) -> float:
    """Smallest distance between two axis-aligned rectangles (0 if they meet or overlap).

    Examples:
        >>> from tentarl.sim.map_model import rect_gap
        >>> rect_gap(((0.0, 1.0), (0.0, 1.0)), ((4.0, 5.0), (5.0, 6.0)))     # 3 m across, 4 m up
        5.0
        >>> rect_gap(((0.0, 2.0), (0.0, 2.0)), ((1.0, 3.0), (1.0, 3.0)))
        0.0
    """
    gx = max(b[0][0] - a[0][1], a[0][0] - b[0][1], 0.0)
    gy = max(b[1][0] - a[1][1], a[1][0] - b[1][1], 0.0)
    return math.hypot(gx, gy)



def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _vec(value: Any, n: int, what: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != n:
        raise ValueError(f"{what}: expected {n} numbers, got {value!r}")
    out = tuple(value)
    if not all(_finite(v) for v in out):
        raise ValueError(f"{what}: expected {n} finite numbers, got {value!r}")
    return tuple(float(v) for v in out)


def _positive(value: Any, what: str, *, allow_zero: bool = False) -> float:
    if not _finite(value) or value < 0 or (value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{what}: expected a finite {kind} number, got {value!r}")
    return float(value)


def _at_most(value: float, upper: float, what: str, unit: str = "m") -> float:
    if value > upper:
        raise ValueError(f"{what}: {value!r} {unit} exceeds the limit of {upper} {unit}")
    return value


def _interval(value: Any, what: str) -> tuple[float, float]:
    lo, hi = _vec(value, 2, what)
    if lo > hi:
        raise ValueError(f"{what}: lower bound {lo} exceeds upper bound {hi}")
    return (lo, hi)


# --------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class BoxObstacle:
    """A box (wall block, cube, barrier part, table top...) with a vertical yaw axis.

    Args:
        name: Unique name within the map.
        center: ``(x, y)`` of the box centre in the world frame.
        size: Full extents ``(sx, sy, sz)`` along the box axes (positive).
        yaw: Rotation about +z (rad).
        movable: A free body (e.g. 1 kg cones) rather than a static one.
        elevation: Height of the bottom face above the ground (table tops); 0 = on the ground.
        kind: Source object type (``"wall"``, ``"BOX1"``, ``"JB-L"``...), for rendering and docs.

    Examples:
        >>> from tentarl.sim.map_model import BoxObstacle
        >>> box = BoxObstacle(name="b", center=(1.0, 0.0), size=(2.0, 1.0, 1.0), yaw=1.5707963)
        >>> [round(v, 3) for v in box.footprint_bounds()[0]]
        [0.5, 1.5]
        >>> round(box.distance((3.0, 0.0)), 3)
        1.5
    """

    name: str
    center: Vec2
    size: tuple[float, float, float]
    yaw: float = 0.0
    movable: bool = False
    elevation: float = 0.0
    kind: str = "box"

    def __post_init__(self) -> None:
        what = f"box {self.name!r}"
        object.__setattr__(self, "center", _vec(self.center, 2, f"{what}.center"))
        size = _vec(self.size, 3, f"{what}.size")
        for i, s in enumerate(size):
            _at_most(_positive(s, f"{what}.size[{i}]"), MAX_EXTENT, f"{what}.size[{i}]")
        object.__setattr__(self, "size", size)
        if not _finite(self.yaw):
            raise ValueError(f"{what}.yaw: expected a finite number, got {self.yaw!r}")
        object.__setattr__(self, "yaw", float(self.yaw))
        elevation = _positive(self.elevation, f"{what}.elevation", allow_zero=True)
        object.__setattr__(self, "elevation", _at_most(elevation, MAX_EXTENT, f"{what}.elevation"))

    @property
    def height(self) -> float:
        """Top of the box above the ground (m)."""
        return self.elevation + self.size[2]

    def corners(self) -> list[Vec2]:
        """The four footprint corners in the world frame (counter-clockwise)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        out = []
        for lx, ly in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)):
            out.append((self.center[0] + c * lx - s * ly, self.center[1] + s * lx + c * ly))
        return out

    def footprint_bounds(self) -> tuple[Vec2, Vec2]:
        """Axis-aligned bounds ``((xlo, xhi), (ylo, yhi))`` of the rotated footprint."""
        pts = self.corners()
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        return (min(xs), max(xs)), (min(ys), max(ys))

    def distance(self, point: Vec2) -> float:
        """Distance from a point to the footprint (0 inside)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = point[0] - self.center[0], point[1] - self.center[1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ex = max(abs(lx) - self.size[0] / 2, 0.0)
        ey = max(abs(ly) - self.size[1] / 2, 0.0)
        return math.hypot(ex, ey)


@dataclass(frozen=True, kw_only=True)
class CylinderObstacle:
    """A vertical cylinder (drum, cone body, table leg, hydrant...).

    Args:
        name: Unique name within the map.
        center: ``(x, y)`` of the axis.
        radius: Radius (positive).
        height: Height (positive).
        movable: A free body rather than a static one.
        elevation: Height of the bottom face above the ground; 0 = on the ground.
        kind: Source object type (``"CYL"``, ``"CONE"``...).

    Examples:
        >>> from tentarl.sim.map_model import CylinderObstacle
        >>> cyl = CylinderObstacle(name="c", center=(0.0, 0.0), radius=0.5, height=1.0)
        >>> cyl.distance((2.0, 0.0))
        1.5
    """

    name: str
    center: Vec2
    radius: float
    height: float
    movable: bool = False
    elevation: float = 0.0
    kind: str = "cylinder"

    def __post_init__(self) -> None:
        what = f"cylinder {self.name!r}"
        object.__setattr__(self, "center", _vec(self.center, 2, f"{what}.center"))
        for name in ("radius", "height", "elevation"):
            value = _positive(getattr(self, name), f"{what}.{name}", allow_zero=name == "elevation")
            object.__setattr__(self, name, _at_most(value, MAX_EXTENT, f"{what}.{name}"))

    def footprint_bounds(self) -> tuple[Vec2, Vec2]:
        """Axis-aligned bounds ``((xlo, xhi), (ylo, yhi))`` of the footprint disc."""
        (x, y), r = self.center, self.radius
        return (x - r, x + r), (y - r, y + r)

    def distance(self, point: Vec2) -> float:
        """Distance from a point to the footprint disc (0 inside)."""
        return max(math.hypot(point[0] - self.center[0], point[1] - self.center[1]) - self.radius, 0.0)


Obstacle = Union[BoxObstacle, CylinderObstacle]


def _depth_inside(obstacle: Obstacle, point: Vec2) -> float:
    """How deep ``point`` lies inside the obstacle's footprint (m; 0 outside)."""
    if isinstance(obstacle, CylinderObstacle):
        return max(obstacle.radius - math.hypot(point[0] - obstacle.center[0], point[1] - obstacle.center[1]), 0.0)
    c, s = math.cos(obstacle.yaw), math.sin(obstacle.yaw)
    dx, dy = point[0] - obstacle.center[0], point[1] - obstacle.center[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return max(min(obstacle.size[0] / 2 - abs(lx), obstacle.size[1] / 2 - abs(ly)), 0.0)


@dataclass(frozen=True, kw_only=True)
class Region:
    """An axis-aligned rectangle ``x`` x ``y`` (``lo == hi`` on both axes means a fixed point).

    Examples:
        >>> from tentarl.sim.map_model import Region
        >>> Region(x=(0.0, 1.0), y=(2.0, 2.0)).contains((0.5, 2.0))
        True
    """

    x: Vec2
    y: Vec2

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _interval(self.x, "region.x"))
        object.__setattr__(self, "y", _interval(self.y, "region.y"))

    @property
    def is_point(self) -> bool:
        """True for a fixed point."""
        return self.x[0] == self.x[1] and self.y[0] == self.y[1]

    def contains(self, point: Vec2, *, tol: float = 1e-9) -> bool:
        """Whether ``point`` lies inside the rectangle (borders included)."""
        return (self.x[0] - tol <= point[0] <= self.x[1] + tol) and (self.y[0] - tol <= point[1] <= self.y[1] + tol)

    def distance_to(self, obstacle: Obstacle) -> float:
        """Smallest distance between the rectangle and an obstacle footprint (0 if they meet).

        Boxes are measured through the axis-aligned bounds of their footprint (conservative for a
        rotated box); cylinders exactly.
        """
        if isinstance(obstacle, CylinderObstacle):
            cx = min(max(obstacle.center[0], self.x[0]), self.x[1])
            cy = min(max(obstacle.center[1], self.y[0]), self.y[1])
            return obstacle.distance((cx, cy))
        (bx0, bx1), (by0, by1) = obstacle.footprint_bounds()
        gx = max(bx0 - self.x[1], self.x[0] - bx1, 0.0)
        gy = max(by0 - self.y[1], self.y[0] - by1, 0.0)
        return math.hypot(gx, gy)


@dataclass(frozen=True, kw_only=True)
class PedestrianGroup:
    """A pedsim-style agent cluster: ``count`` agents placed uniformly in ``start +- spread / 2``.

    Every agent visits ``waypoints`` (discs of ``waypoint_radius``) in order. ``route``:

    - ``"cycle"``: after the last waypoint start over from the first (pedsim). A 2-entry cycle is
      back-and-forth; ``A, B, C, B`` is back-and-forth through ``B``.
    - ``"back_and_forth"``: ``w0 .. wn-1 .. w1`` then repeat (a cycle of the mirrored list).
    - ``"random_goals"``: walk to uniformly drawn free points of the map; ``waypoints`` is unused
      (may be empty).

    Args:
        name: Group name.
        start: Cluster centre.
        spread: Full widths ``(dx, dy)`` of the uniform placement.
        count: Number of agents.
        waypoints: Waypoint centres.
        waypoint_radius: Disc radius: a waypoint is reached within this distance of its centre.
        route: One of :data:`ROUTES`.
        speed_mean: Mean cruise speed (m/s of simulation time).
        speed_std: Standard deviation of the cruise speed (m/s); drawn per agent, clipped positive.
        relaxation_time: Time constant of the goal attraction (s of simulation time).
        walk_together: The agents form one social group (pedsim group forces: gaze, coherence
            and repulsion keep them together, walking abreast) instead of walking independently.

    Examples:
        >>> from tentarl.sim.map_model import PedestrianGroup
        >>> g = PedestrianGroup(name="g", start=(0, 0), waypoints=((1, 0), (2, 0), (3, 0)),
        ...                     route="back_and_forth", speed_mean=0.4, speed_std=0.08)
        >>> g.route_waypoints()
        ((1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (2.0, 0.0))
    """

    name: str
    start: Vec2
    spread: Vec2 = (0.0, 0.0)
    count: int = 1
    waypoints: tuple[Vec2, ...] = ()
    waypoint_radius: float = 1.0
    route: str = "cycle"
    speed_mean: float
    speed_std: float
    relaxation_time: float = 0.5
    walk_together: bool = False

    def __post_init__(self) -> None:
        what = f"pedestrian group {self.name!r}"
        if not isinstance(self.walk_together, bool):
            raise ValueError(f"{what}.walk_together: expected a bool, got {self.walk_together!r}")
        object.__setattr__(self, "start", _vec(self.start, 2, f"{what}.start"))
        spread = _vec(self.spread, 2, f"{what}.spread")
        for i, s in enumerate(spread):
            _at_most(_positive(s, f"{what}.spread[{i}]", allow_zero=True), MAX_EXTENT, f"{what}.spread[{i}]")
        object.__setattr__(self, "spread", spread)
        if not isinstance(self.count, int) or isinstance(self.count, bool) or self.count < 1:
            raise ValueError(f"{what}.count: expected a positive integer, got {self.count!r}")
        _at_most(self.count, MAX_GROUP_SIZE, f"{what}.count", "agents")
        if self.route not in ROUTES:
            raise ValueError(f"{what}.route: expected one of {ROUTES}, got {self.route!r}")
        if isinstance(self.waypoints, (str, bytes)):
            raise ValueError(f"{what}.waypoints: expected a list of (x, y), got {self.waypoints!r}")
        wps = tuple(_vec(w, 2, f"{what}.waypoints[{i}]") for i, w in enumerate(self.waypoints))
        if self.route != "random_goals" and not wps:
            raise ValueError(f"{what}.waypoints: route {self.route!r} needs at least one waypoint")
        object.__setattr__(self, "waypoints", wps)
        radius = _positive(self.waypoint_radius, f"{what}.waypoint_radius")
        object.__setattr__(self, "waypoint_radius", _at_most(radius, MAX_EXTENT, f"{what}.waypoint_radius"))
        for name in ("speed_mean", "speed_std"):
            value = _positive(getattr(self, name), f"{what}.{name}", allow_zero=name == "speed_std")
            object.__setattr__(self, name, _at_most(value, MAX_PEDESTRIAN_SPEED, f"{what}.{name}", "m/s"))
        object.__setattr__(self, "relaxation_time", _positive(self.relaxation_time, f"{what}.relaxation_time"))

    @property
    def spawn_area(self) -> Rect:
        """Where the group's agents are placed at a reset: ``start +- spread / 2`` on each axis.

        Examples:
            >>> from tentarl.sim.map_model import PedestrianGroup
            >>> g = PedestrianGroup(name="g", start=(1.0, 0.0), spread=(0.5, 0.0), waypoints=((3.0, 0.0),),
            ...                     speed_mean=0.5, speed_std=0.0)
            >>> g.spawn_area
            ((0.75, 1.25), (0.0, 0.0))
        """
        (sx, sy), (wx, wy) = self.start, self.spread
        return ((sx - wx / 2, sx + wx / 2), (sy - wy / 2, sy + wy / 2))

    def route_waypoints(self) -> tuple[Vec2, ...]:
        """The waypoint list as one repeating cycle (``back_and_forth`` mirrored)."""
        if self.route == "back_and_forth" and len(self.waypoints) > 2:
            return self.waypoints + self.waypoints[-2:0:-1]
        return self.waypoints


@dataclass(frozen=True, kw_only=True)
class MapSpec:
    """A navigation world: walls, obstacles, start/goal regions and pedestrians.

    Construction validates the geometry (see :func:`load_map`): obstacles inside ``bounds`` and not
    buried in walls, start/goal regions inside ``bounds`` and at least ``clearance`` from every
    wall and obstacle footprint, at least one region, two start regions when ``goal_regions`` is
    None, pedestrian starts inside ``bounds``.

    Args:
        name: Map name.
        description: One-line description (source world, approximations).
        walls: Wall blocks (boxes).
        obstacles: Static or movable boxes and cylinders.
        start_regions: Rectangles (or points) the robot starts in.
        goal_regions: Goal rectangles; ``None``: goals are drawn from ``start_regions`` with an
            index different from the start's (the authors' training worlds).
        start_yaw: Fixed start yaw; ``None``: uniform in ``[0, 2 pi)``.
        pedestrians: Pedestrian groups.
        pedestrian_size: Collision box of a pedestrian ``(sx, sy, sz)``.
        pedestrians_avoid_walls: Pedestrians are repelled by walls and obstacles. ``False``
            reproduces the authors' pedsim set-up, whose pedestrians ignored them.
        pedestrian_time_factor: pedsim's ``simulation_factor``: pedestrian interaction forces are
            those of pedsim with its clock running this many times slower (1 = real time).
        bounds: ``((xlo, xhi), (ylo, yhi))``, the inner free area (bounding box of it).
        clearance: Minimum distance from start/goal regions to walls and obstacles.

    Examples:
        >>> from tentarl.sim.map_model import BoxObstacle, MapSpec, Region
        >>> spec = MapSpec(name="demo", bounds=((0, 4), (0, 4)),
        ...                start_regions=(Region(x=(0.5, 1), y=(0.5, 1)), Region(x=(3, 3.5), y=(3, 3.5))),
        ...                obstacles=(BoxObstacle(name="b", center=(2, 2), size=(1, 1, 1)),))
        >>> spec.num_pedestrians
        0
    """

    name: str
    description: str = ""
    walls: tuple[BoxObstacle, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    start_regions: tuple[Region, ...]
    goal_regions: tuple[Region, ...] | None = None
    start_yaw: float | None = None
    pedestrians: tuple[PedestrianGroup, ...] = ()
    pedestrian_size: tuple[float, float, float] = (0.3, 0.3, 1.5)
    pedestrians_avoid_walls: bool = True
    pedestrian_time_factor: float = 1.0
    bounds: tuple[Vec2, Vec2]
    clearance: float = DEFAULT_CLEARANCE

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a non-empty string, got {self.name!r}")
        b = self.bounds
        if isinstance(b, (str, bytes)) or not hasattr(b, "__len__") or len(b) != 2:
            raise ValueError(f"bounds: expected ((xlo, xhi), (ylo, yhi)), got {b!r}")
        bx, by = _interval(b[0], "bounds[0]"), _interval(b[1], "bounds[1]")
        if bx[0] == bx[1] or by[0] == by[1]:
            raise ValueError(f"bounds: the free area must have a positive size, got {b!r}")
        for i, (lo, hi) in enumerate((bx, by)):
            _at_most(hi - lo, MAX_EXTENT, f"bounds[{i}] span")
        object.__setattr__(self, "bounds", (bx, by))
        object.__setattr__(self, "walls", tuple(self.walls))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "start_regions", tuple(self.start_regions))
        object.__setattr__(self, "pedestrians", tuple(self.pedestrians))
        if self.goal_regions is not None:
            object.__setattr__(self, "goal_regions", tuple(self.goal_regions))
        size = _vec(self.pedestrian_size, 3, "pedestrian_size")
        for i, s in enumerate(size):
            _at_most(_positive(s, f"pedestrian_size[{i}]"), MAX_PEDESTRIAN_SIZE, f"pedestrian_size[{i}]")
        object.__setattr__(self, "pedestrian_size", size)
        object.__setattr__(self, "clearance", _positive(self.clearance, "clearance", allow_zero=True))
        object.__setattr__(
            self, "pedestrian_time_factor", _positive(self.pedestrian_time_factor, "pedestrian_time_factor")
        )
        if self.start_yaw is not None:
            if not _finite(self.start_yaw):
                raise ValueError(f"start_yaw: expected a finite number or null, got {self.start_yaw!r}")
            object.__setattr__(self, "start_yaw", float(self.start_yaw))
        if not isinstance(self.pedestrians_avoid_walls, bool):
            raise ValueError(f"pedestrians_avoid_walls: expected a bool, got {self.pedestrians_avoid_walls!r}")
        self._validate()

    # ---------------------------------------------------------------- validation
    def _validate(self) -> None:
        for key, items, types in (
            ("walls", self.walls, (BoxObstacle,)),
            ("obstacles", self.obstacles, (BoxObstacle, CylinderObstacle)),
            ("start_regions", self.start_regions, (Region,)),
            ("goal_regions", self.goal_regions or (), (Region,)),
            ("pedestrians", self.pedestrians, (PedestrianGroup,)),
        ):
            for i, item in enumerate(items):
                if not isinstance(item, types):
                    raise ValueError(f"{key}[{i}]: expected {' or '.join(t.__name__ for t in types)}, got {item!r}")
        if not self.start_regions:
            raise ValueError("start_regions: at least one region is needed")
        if self.goal_regions is None and len(self.start_regions) < 2:
            raise ValueError(
                "start_regions: goal_regions is null, so goals are drawn from start_regions with a "
                "different index; at least two start regions are needed"
            )
        if self.goal_regions is not None and not self.goal_regions:
            raise ValueError("goal_regions: empty list (use null to draw goals from start_regions)")
        names = [o.name for o in self.walls + self.obstacles]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"obstacles: duplicate names {dup}")
        (xlo, xhi), (ylo, yhi) = self.bounds
        wall_bounds = [w.footprint_bounds() for w in self.walls]
        for i, obs in enumerate(self.obstacles):
            (ox0, ox1), (oy0, oy1) = obs.footprint_bounds()
            if ox0 < xlo - _TOL or ox1 > xhi + _TOL or oy0 < ylo - _TOL or oy1 > yhi + _TOL:
                raise ValueError(
                    f"obstacles[{i}] ({obs.name!r}): footprint x {ox0:.3f}..{ox1:.3f}, y {oy0:.3f}..{oy1:.3f} "
                    f"lies outside the walls (bounds {self.bounds})"
                )
            for w, ((wx0, wx1), (wy0, wy1)) in zip(self.walls, wall_bounds):
                depth = min(min(ox1, wx1) - max(ox0, wx0), min(oy1, wy1) - max(oy0, wy0))
                if depth > _TOL:
                    raise ValueError(
                        f"obstacles[{i}] ({obs.name!r}): overlaps wall {w.name!r} by {depth:.3f} m "
                        "(obstacle outside the walls)"
                    )
        regions = [("start_regions", self.start_regions)]
        if self.goal_regions is not None:
            regions.append(("goal_regions", self.goal_regions))
        for key, regs in regions:
            for i, reg in enumerate(regs):
                if reg.x[0] < xlo or reg.x[1] > xhi or reg.y[0] < ylo or reg.y[1] > yhi:
                    raise ValueError(f"{key}[{i}]: region x {reg.x}, y {reg.y} lies outside bounds {self.bounds}")
                for obs in self.walls + self.obstacles:
                    d = reg.distance_to(obs)
                    if d < self.clearance:
                        where = "inside" if d == 0 else f"{d:.3f} m from"
                        raise ValueError(
                            f"{key}[{i}]: region x {reg.x}, y {reg.y} is {where} obstacle {obs.name!r} "
                            f"(clearance {self.clearance} m)"
                        )
        for i, grp in enumerate(self.pedestrians):
            points = [("start", grp.start)] + [(f"waypoints[{k}]", w) for k, w in enumerate(grp.waypoints)]
            for what, (px, py) in points:
                if not (xlo - _TOL <= px <= xhi + _TOL and ylo - _TOL <= py <= yhi + _TOL):
                    raise ValueError(f"pedestrians[{i}] ({grp.name!r}).{what}: {(px, py)} lies outside bounds {self.bounds}")
                for obs in self.walls + self.obstacles:
                    depth = _depth_inside(obs, (px, py))
                    if depth > _TOL:
                        raise ValueError(
                            f"pedestrians[{i}] ({grp.name!r}).{what}: {(px, py)} lies {depth:.3f} m inside "
                            f"obstacle {obs.name!r}"
                        )

    # ---------------------------------------------------------------- queries
    @property
    def num_pedestrians(self) -> int:
        """Total number of pedestrian agents."""
        return sum(g.count for g in self.pedestrians)

    @property
    def is_training(self) -> bool:
        """True when goals are drawn from the start regions (the authors' training rule)."""
        return self.goal_regions is None

    def sample_start_goal(
        self,
        generator: torch.Generator,
        n: int,
        *,
        dtype: torch.dtype = torch.float32,
        device: torch.device | str | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Draw ``n`` start poses and goals.

        Training rule (``goal_regions`` is None): start region index uniform, ``x, y`` uniform inside
        it, yaw uniform in ``[0, 2 pi)`` (or ``start_yaw``); the goal region index is re-drawn until
        it differs from the start's (equivalently, uniform over the other indices), the goal uniform
        inside it. With ``goal_regions``: start as above, goal region index uniform over
        ``goal_regions``. Test maps have one point for each, so start and goal are fixed.

        Args:
            generator: Source of randomness (its device is used for drawing).
            n: Number of samples.
            dtype: Output dtype.
            device: Output device (default: CPU).

        Returns:
            ``(start [n, 3] (x, y, yaw), goal [n, 2] (x, y))``.

        Examples:
            >>> import torch
            >>> from tentarl.sim.maps import load_map
            >>> start, goal = load_map("testing_lvl_1").sample_start_goal(torch.Generator().manual_seed(1), 2)
            >>> start.tolist(), goal.tolist()
            ([[4.0, 3.0, 0.0], [4.0, 3.0, 0.0]], [[-4.0, -1.0], [-4.0, -1.0]])
        """
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            raise ValueError(f"n: expected a non-negative integer, got {n!r}")
        gdev = generator.device
        starts = _region_table(tuple(self.start_regions), gdev)
        k = starts.shape[0]
        s_idx = torch.randint(0, k, (n,), generator=generator, device=gdev)
        u = torch.rand(n, 2, generator=generator, device=gdev, dtype=torch.float64)
        box = starts[s_idx]
        sx = box[:, 0] + u[:, 0] * (box[:, 1] - box[:, 0])
        sy = box[:, 2] + u[:, 1] * (box[:, 3] - box[:, 2])
        yaw_u = torch.rand(n, generator=generator, device=gdev, dtype=torch.float64)
        if self.start_yaw is None:
            yaw = yaw_u * (2 * math.pi)
        else:
            yaw = torch.full_like(yaw_u, self.start_yaw)
        if self.goal_regions is None:
            goals = starts
            g_idx = (s_idx + 1 + torch.randint(0, k - 1, (n,), generator=generator, device=gdev)) % k
        else:
            goals = _region_table(tuple(self.goal_regions), gdev)
            g_idx = torch.randint(0, goals.shape[0], (n,), generator=generator, device=gdev)
        v = torch.rand(n, 2, generator=generator, device=gdev, dtype=torch.float64)
        gbox = goals[g_idx]
        gx = gbox[:, 0] + v[:, 0] * (gbox[:, 1] - gbox[:, 0])
        gy = gbox[:, 2] + v[:, 1] * (gbox[:, 3] - gbox[:, 2])
        start = torch.stack([sx, sy, yaw], dim=-1).to(dtype=dtype, device=device or "cpu")
        goal = torch.stack([gx, gy], dim=-1).to(dtype=dtype, device=device or "cpu")
        return start, goal

    def to_dict(self) -> dict[str, Any]:
        """A plain ``dict`` in the YAML schema of :func:`map_from_dict` (round-trips).

        Examples:
            >>> from tentarl.sim.maps import load_map, map_from_dict
            >>> spec = load_map("t2d")
            >>> map_from_dict(spec.to_dict()) == spec
            True
        """
        def box(b: BoxObstacle, with_type: bool) -> dict[str, Any]:
            d: dict[str, Any] = {"type": "box"} if with_type else {}
            d.update(name=b.name, kind=b.kind, center=list(b.center), size=list(b.size), yaw=b.yaw)
            if b.movable:
                d["movable"] = True
            if b.elevation:
                d["elevation"] = b.elevation
            return d

        def cyl(c: CylinderObstacle) -> dict[str, Any]:
            d: dict[str, Any] = {"type": "cylinder", "name": c.name, "kind": c.kind, "center": list(c.center),
                                 "radius": c.radius, "height": c.height}
            if c.movable:
                d["movable"] = True
            if c.elevation:
                d["elevation"] = c.elevation
            return d

        def region(r: Region) -> dict[str, Any]:
            return {"x": list(r.x), "y": list(r.y)}

        return {
            "name": self.name,
            "description": self.description,
            "bounds": [list(self.bounds[0]), list(self.bounds[1])],
            "clearance": self.clearance,
            "start_yaw": self.start_yaw,
            "start_regions": [region(r) for r in self.start_regions],
            "goal_regions": None if self.goal_regions is None else [region(r) for r in self.goal_regions],
            "pedestrians_avoid_walls": self.pedestrians_avoid_walls,
            "pedestrian_time_factor": self.pedestrian_time_factor,
            "pedestrian_size": list(self.pedestrian_size),
            "walls": [box(w, False) for w in self.walls],
            "obstacles": [box(o, True) if isinstance(o, BoxObstacle) else cyl(o) for o in self.obstacles],
            "pedestrians": [
                {"name": g.name, "start": list(g.start), "spread": list(g.spread), "count": g.count,
                 "waypoints": [list(w) for w in g.waypoints], "waypoint_radius": g.waypoint_radius,
                 "route": g.route, "speed_mean": g.speed_mean, "speed_std": g.speed_std,
                 "relaxation_time": g.relaxation_time, **({"walk_together": True} if g.walk_together else {})}
                for g in self.pedestrians
            ],
        }
