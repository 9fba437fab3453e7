"""Layout helpers shared by the world families: walls from segments, furniture, placement, validation.

A :class:`WorldBuilder` collects walls, obstacles, start/goal regions and pedestrian groups of one
world while a family's generator places them with its seeded ``random.Random``; ``build()``
returns the validated :class:`~tentarl.sim.maps.MapSpec` (the map model's own checks plus
:func:`tentarl.sim.worlds.validate.validate_world`). Placement is rejection sampling against the
footprints placed so far and against keep-out rectangles (regions, doorways, aisles): a one-off
construction, not on the simulation hot path.

Examples:
    >>> import random
    >>> from tentarl.sim.worlds.builder import WorldBuilder
    >>> b = WorldBuilder("demo", bounds=((-3.0, 3.0), (-2.0, 2.0)), rng=random.Random(0))
    >>> b.add_region((-2.5, -1.5), (-1.0, 1.0)); b.add_region((1.5, 2.5), (-1.0, 1.0))
    >>> b.place_box(size=(0.6, 0.6), height=0.8) is not None
    True
    >>> spec = b.build(description="a demo room")
    >>> len(spec.walls), len(spec.obstacles), len(spec.start_regions)
    (4, 1, 2)
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

from tentarl.sim.maps import (
    DEFAULT_CLEARANCE,
    BoxObstacle,
    CylinderObstacle,
    MapSpec,
    Obstacle,
    PedestrianGroup,
    Rect,
    Region,
    rect_gap,
)

__all__ = ["WorldBuilder", "Rect", "lerp", "WALKER_START_GAP"]

#: Least distance (m) from a pedestrian's start to every start and goal region of a generated
#: world; `paper_random`'s widened start regions keep it from the walkers' spawn areas too
#: (:func:`tentarl.evaluation.suites.widen_regions`).
WALKER_START_GAP = 1.5
#: Thickness and height of generated walls (m).
WALL_THICKNESS, WALL_HEIGHT = 0.2, 2.0


def lerp(easy: float, hard: float, difficulty: float) -> float:
    """Linear interpolation from the ``easy`` value (difficulty 0) to the ``hard`` one (1).

    Examples:
        >>> from tentarl.sim.worlds.builder import lerp
        >>> lerp(3.0, 1.5, 0.5)
        2.25
    """
    return easy + (hard - easy) * difficulty


def _r(v: float) -> float:
    return round(float(v), 4)


class WorldBuilder:
    """Collects the parts of one world and validates the result.

    Args:
        name: Map name (the world name, e.g. ``"corridor/17"``).
        bounds: Inner free area ``((xlo, xhi), (ylo, yhi))``; outer walls are added around it.
        rng: The generator's seeded random source.
        clearance: Regions' minimum distance to walls and obstacles (and the robot radius of the
            reachability check).
        outer_walls: Add the four walls around ``bounds``.
    """

    def __init__(self, name: str, *, bounds: Rect, rng: random.Random, clearance: float = DEFAULT_CLEARANCE,
                 outer_walls: bool = True) -> None:
        self.name = name
        self.bounds = ((_r(bounds[0][0]), _r(bounds[0][1])), (_r(bounds[1][0]), _r(bounds[1][1])))
        self.rng = rng
        self.clearance = clearance
        self.walls: list[BoxObstacle] = []
        self.obstacles: list[Obstacle] = []
        self.start_regions: list[Region] = []
        self.goal_regions: list[Region] = []
        self.pedestrians: list[PedestrianGroup] = []
        self.keep_out: list[Rect] = []
        self._count: dict[str, int] = {}
        self._outer = 4 if outer_walls else 0
        if outer_walls:
            (xlo, xhi), (ylo, yhi) = self.bounds
            t = WALL_THICKNESS
            self.wall((xlo - t, ylo - t / 2), (xhi + t, ylo - t / 2))
            self.wall((xlo - t, yhi + t / 2), (xhi + t, yhi + t / 2))
            self.wall((xlo - t / 2, ylo), (xlo - t / 2, yhi))
            self.wall((xhi + t / 2, ylo), (xhi + t / 2, yhi))

    # ------------------------------------------------------------------ parts
    def _name(self, prefix: str) -> str:
        k = self._count.get(prefix, 0)
        self._count[prefix] = k + 1
        return f"{prefix}_{k}"

    def wall(self, a: tuple[float, float], b: tuple[float, float], *, thickness: float = WALL_THICKNESS) -> BoxObstacle:
        """An axis-aligned wall block along the segment ``a``-``b`` (its centre line)."""
        (x0, y0), (x1, y1) = a, b
        if abs(y1 - y0) < 1e-9:
            size = (abs(x1 - x0), thickness, WALL_HEIGHT)
        elif abs(x1 - x0) < 1e-9:
            size = (thickness, abs(y1 - y0), WALL_HEIGHT)
        else:
            raise ValueError(f"{self.name}: wall {a}-{b} is not axis-aligned")
        if min(size[:2]) <= 0:
            raise ValueError(f"{self.name}: wall {a}-{b} has zero length")
        w = BoxObstacle(name=self._name("wall"), kind="wall", center=(_r((x0 + x1) / 2), _r((y0 + y1) / 2)),
                        size=(_r(size[0]), _r(size[1]), size[2]))
        self.walls.append(w)
        return w

    def wall_with_doors(self, a: tuple[float, float], b: tuple[float, float], doors: Sequence[tuple[float, float]],
                        *, thickness: float = WALL_THICKNESS) -> None:
        """A wall along ``a``-``b`` with openings: ``doors`` are ``(position along the wall from a, width)``;
        each doorway becomes a keep-out rectangle (no furniture in it)."""
        (x0, y0), (x1, y1) = a, b
        length = math.hypot(x1 - x0, y1 - y0)
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        cuts = sorted((max(p - w / 2, 0.0), min(p + w / 2, length)) for p, w in doors)
        s = 0.0
        for c0, c1 in cuts:
            if c0 - s > 0.05:
                self.wall((x0 + ux * s, y0 + uy * s), (x0 + ux * c0, y0 + uy * c0), thickness=thickness)
            p0 = (x0 + ux * c0, y0 + uy * c0)
            p1 = (x0 + ux * c1, y0 + uy * c1)
            m = 0.6  # keep the approach to the doorway free on both sides
            self.keep_out.append(((min(p0[0], p1[0]) - m, max(p0[0], p1[0]) + m),
                                  (min(p0[1], p1[1]) - m, max(p0[1], p1[1]) + m)))
            s = c1
        if length - s > 0.05:
            self.wall((x0 + ux * s, y0 + uy * s), (x1, y1), thickness=thickness)

    def add_region(self, x: tuple[float, float], y: tuple[float, float], *, goal: bool = False) -> None:
        """A start region (or a goal region with ``goal``); it becomes keep-out for furniture."""
        reg = Region(x=(_r(x[0]), _r(x[1])), y=(_r(y[0]), _r(y[1])))
        (self.goal_regions if goal else self.start_regions).append(reg)
        m = self.clearance + 0.1
        self.keep_out.append(((reg.x[0] - m, reg.x[1] + m), (reg.y[0] - m, reg.y[1] + m)))

    def fits(self, obstacle: Obstacle, *, gap: float, inside: Rect | None = None) -> bool:
        """Whether ``obstacle`` lies in ``inside`` (default: the bounds) at least ``gap`` from the
        walls, the obstacles placed so far and the keep-out rectangles."""
        fb = obstacle.footprint_bounds()
        (xlo, xhi), (ylo, yhi) = inside or self.bounds
        if fb[0][0] < xlo or fb[0][1] > xhi or fb[1][0] < ylo or fb[1][1] > yhi:
            return False
        if any(rect_gap(fb, k) < 1e-9 for k in self.keep_out):
            return False
        walls = [w.footprint_bounds() for w in self.walls]
        inner, outer = walls[self._outer:], walls[:self._outer]
        if any(rect_gap(fb, w) < gap for w in inner) or any(rect_gap(fb, w) < min(gap, 0.05) for w in outer):
            return False
        return all(rect_gap(fb, o.footprint_bounds()) >= gap for o in self.obstacles)

    def add(self, obstacle: Obstacle) -> Obstacle:
        """Adds an obstacle without checks."""
        self.obstacles.append(obstacle)
        return obstacle

    def box(self, center: tuple[float, float], size: tuple[float, float], *, height: float = 0.8,
            yaw: float = 0.0, kind: str = "BOX", elevation: float = 0.0) -> BoxObstacle:
        """A box obstacle (not added)."""
        return BoxObstacle(name=self._name(kind.lower()), kind=kind, center=(_r(center[0]), _r(center[1])),
                           size=(_r(size[0]), _r(size[1]), height), yaw=_r(yaw), elevation=elevation)

    def cylinder(self, center: tuple[float, float], radius: float, *, height: float = 0.8,
                 kind: str = "CYL") -> CylinderObstacle:
        """A cylinder obstacle (not added)."""
        return CylinderObstacle(name=self._name(kind.lower()), kind=kind, center=(_r(center[0]), _r(center[1])),
                                radius=_r(radius), height=height)

    def random_point(self, inside: Rect | None = None, *, margin: float = 0.0) -> tuple[float, float]:
        """A uniform point of ``inside`` (default: the bounds) shrunk by ``margin``."""
        (xlo, xhi), (ylo, yhi) = inside or self.bounds
        return (self.rng.uniform(xlo + margin, max(xhi - margin, xlo + margin)),
                self.rng.uniform(ylo + margin, max(yhi - margin, ylo + margin)))

    def place(self, make, *, gap: float, inside: Rect | None = None, tries: int = 200) -> list[Obstacle] | None:
        """Draws ``make(point) -> obstacle or list of obstacles`` at uniform points until all its
        parts fit (see :meth:`fits`); adds and returns them, or ``None`` after ``tries``."""
        for _ in range(tries):
            parts = make(self.random_point(inside))
            parts = parts if isinstance(parts, list) else [parts]
            if all(self.fits(p, gap=gap, inside=inside) for p in parts):
                # the parts of one piece of furniture may touch each other: check, then add all
                self.obstacles.extend(parts)
                return parts
        return None

    def place_box(self, *, size: tuple[float, float], height: float = 0.8, gap: float = 0.7,
                  inside: Rect | None = None, yaw: float | None = None, kind: str = "BOX") -> list[Obstacle] | None:
        """A box of footprint ``size`` at a random free place (random yaw unless ``yaw``)."""
        return self.place(lambda p: self.box(p, size, height=height, kind=kind,
                                             yaw=self.rng.uniform(-math.pi, math.pi) if yaw is None else yaw),
                          gap=gap, inside=inside)

    def place_cylinder(self, *, radius: float, height: float = 0.8, gap: float = 0.7,
                       inside: Rect | None = None, kind: str = "CYL") -> list[Obstacle] | None:
        """A cylinder of ``radius`` at a random free place."""
        return self.place(lambda p: self.cylinder(p, radius, height=height, kind=kind), gap=gap, inside=inside)

    def table(self, center: tuple[float, float], size: tuple[float, float], *, yaw: float = 0.0,
              height: float = 0.75, leg: float = 0.05, kind: str = "TABLE") -> list[Obstacle]:
        """A table: an elevated top (not seen by a low LiDAR, the robot may pass under) on four legs."""
        c, s = math.cos(yaw), math.sin(yaw)
        top = self.box(center, size, height=0.04, yaw=yaw, kind=kind, elevation=height - 0.04)
        legs = []
        for lx, ly in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            dx, dy = lx * (size[0] / 2 - leg), ly * (size[1] / 2 - leg)
            legs.append(self.cylinder((center[0] + c * dx - s * dy, center[1] + s * dx + c * dy), leg,
                                      height=height - 0.04, kind=f"{kind}_LEG"))
        return [top, *legs]

    def l_shape(self, corner: tuple[float, float], arms: tuple[float, float], *, depth: float = 0.5,
                height: float = 0.9, yaw: float = 0.0, kind: str = "SOFA") -> list[Obstacle]:
        """An L-shaped piece (corner sofa, corner desk): two boxes meeting at ``corner``."""
        c, s = math.cos(yaw), math.sin(yaw)

        def at(lx: float, ly: float) -> tuple[float, float]:
            return (corner[0] + c * lx - s * ly, corner[1] + s * lx + c * ly)

        a = self.box(at(arms[0] / 2, depth / 2), (arms[0], depth), height=height, yaw=yaw, kind=kind)
        b = self.box(at(depth / 2, depth + (arms[1] - depth) / 2), (depth, arms[1] - depth), height=height,
                     yaw=yaw, kind=kind)
        return [a, b]

    # ------------------------------------------------------------------ pedestrians
    def pedestrian(self, *, start: tuple[float, float], waypoints: Sequence[tuple[float, float]] = (),
                   route: str = "cycle", speed: float = 0.6, speed_std: float = 0.1, count: int = 1,
                   spread: tuple[float, float] = (0.0, 0.0), together: bool = False,
                   waypoint_radius: float = 0.4) -> PedestrianGroup:
        """Adds a pedestrian group; waypoints are routed around obstacles at :meth:`build`."""
        g = PedestrianGroup(name=self._name("ped"), start=(_r(start[0]), _r(start[1])),
                            spread=(_r(spread[0]), _r(spread[1])), count=count,
                            waypoints=tuple((_r(x), _r(y)) for x, y in waypoints), waypoint_radius=waypoint_radius,
                            route=route, speed_mean=_r(speed), speed_std=_r(speed_std), walk_together=together)
        self.pedestrians.append(g)
        return g

    def far_from_regions(self, point: tuple[float, float], distance: float) -> bool:
        """Whether ``point`` is at least ``distance`` from every start and goal region."""
        for reg in self.start_regions + self.goal_regions:
            dx = max(reg.x[0] - point[0], point[0] - reg.x[1], 0.0)
            dy = max(reg.y[0] - point[1], point[1] - reg.y[1], 0.0)
            if math.hypot(dx, dy) < distance:
                return False
        return True

    # ------------------------------------------------------------------ result
    def build(self, *, description: str, route_pedestrians: bool = True) -> MapSpec:
        """The validated map (raises ``ValueError`` naming the world and the failed check)."""
        from tentarl.sim.worlds.validate import route_waypoints, validate_world

        spec = MapSpec(
            name=self.name, description=description, bounds=self.bounds, walls=tuple(self.walls),
            obstacles=tuple(self.obstacles), start_regions=tuple(self.start_regions),
            goal_regions=tuple(self.goal_regions) if self.goal_regions else None,
            pedestrians=tuple(self.pedestrians), clearance=self.clearance, pedestrians_avoid_walls=True,
        )
        if route_pedestrians and spec.pedestrians:
            spec = route_waypoints(spec)
        validate_world(spec)
        return spec
