"""The world families: one seeded generator and one parameter dataclass per family.

Every family maps a difficulty ``d`` in ``[0, 1]`` to its parameters (``Params.at(d)``: 0 easy,
1 hard, linear in between); any parameter can be overridden by name. A generator draws the
concrete geometry from a ``random.Random`` seeded by the world's seed and returns a validated
:class:`~tentarl.sim.maps.MapSpec` (see :mod:`tentarl.sim.worlds.builder`). Ranges are
``(lo, hi)`` pairs a value is drawn from uniformly per world.

========== =================================================================================
family     world
========== =================================================================================
clutter    open room with boxes, cylinders and furniture (tables, L-shaped sofas, shelves)
corridor   a corridor 1.5-3 m wide and 8-20 m long; pedestrians oncoming and overtaking
rooms      rooms on a grid joined by doors 0.9-1.5 m wide, furniture, walkers between rooms
office     open-plan office: desk rows and columns, crossing traffic in the aisles
dead_end   U-shaped pockets and dead-end bays between start and goal
crowd      a hall with 10-30 pedestrians, singles and groups walking abreast
museum     furnished exhibition rooms in the style of M4/M5 (tables, pedestals, benches)
patrol     bunches of 2-8 walkers pacing back and forth on lines across the route (M5's
           agents), in a hall with exhibits; not in the ``worlds`` training protocol, and its
           own test suite (``suite=patrol``): a family the shipped policies never saw
========== =================================================================================

Examples:
    >>> import random
    >>> from tentarl.sim.worlds.families import FAMILIES
    >>> sorted(FAMILIES)
    ['clutter', 'corridor', 'crowd', 'dead_end', 'museum', 'office', 'patrol', 'rooms']
    >>> params = FAMILIES["corridor"].params.at(1.0)
    >>> params.width
    (1.5, 1.8)
    >>> spec = FAMILIES["corridor"].generate(params, random.Random(3), "corridor/3@1")
    >>> (spec.bounds[1][1] - spec.bounds[1][0]) <= 1.8, spec.num_pedestrians >= 2
    (True, True)
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from tentarl.sim.maps import MapSpec
from tentarl.sim.worlds.builder import WALKER_START_GAP, WorldBuilder, lerp

__all__ = ["Family", "FAMILIES", "ClutterParams", "CorridorParams", "RoomsParams", "OfficeParams",
           "DeadEndParams", "CrowdParams", "MuseumParams", "PatrolParams"]

Range = tuple[float, float]


def _rng(lo_easy: float, hi_easy: float, lo_hard: float, hi_hard: float, d: float) -> Range:
    return (round(lerp(lo_easy, lo_hard, d), 4), round(lerp(hi_easy, hi_hard, d), 4))


def _draw(rng: random.Random, r: Range) -> float:
    return rng.uniform(r[0], r[1])


def _count(rng: random.Random, r: tuple[int, int]) -> int:
    return rng.randint(int(r[0]), int(r[1]))


def _check_params(p: Any) -> None:
    """Type and range checks shared by every parameter dataclass (names the field)."""
    for f in fields(p):
        v = getattr(p, f.name)
        what = f"{type(p).__name__}.{f.name}"
        if isinstance(v, tuple):
            if len(v) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                                      for x in v):
                raise ValueError(f"{what}: expected a pair (lo, hi) of finite numbers, got {v!r}")
            if v[0] < 0 or v[0] > v[1]:
                raise ValueError(f"{what}: expected 0 <= lo <= hi, got {v!r}")
        elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"{what}: expected a finite number >= 0, got {v!r}")


class _Params:
    def __post_init__(self) -> None:
        _check_params(self)


def _int_range(easy: tuple[int, int], hard: tuple[int, int], d: float) -> tuple[int, int]:
    return (int(round(lerp(easy[0], hard[0], d))), int(round(lerp(easy[1], hard[1], d))))


def _two_ends(b: WorldBuilder, length: float, width: float, depth: float = 1.0) -> None:
    """Start/goal regions at both ends of a room along x (the robot may go either way)."""
    (xlo, xhi), (ylo, yhi) = b.bounds
    m = b.clearance + 0.05
    y0, y1 = ylo + m, yhi - m
    b.add_region((xlo + m, xlo + m + depth), (y0, y1))
    b.add_region((xhi - m - depth, xhi - m), (y0, y1))


def _corner_regions(b: WorldBuilder, size: float) -> None:
    """Four start/goal regions of side ``size`` in the corners of the bounds."""
    (xlo, xhi), (ylo, yhi) = b.bounds
    m = b.clearance + 0.05
    for x in ((xlo + m, xlo + m + size), (xhi - m - size, xhi - m)):
        for y in ((ylo + m, ylo + m + size), (yhi - m - size, yhi - m)):
            b.add_region(x, y)


def _free_points(b: WorldBuilder, k: int, *, away: float = WALKER_START_GAP, margin: float = 0.6,
                 inside=None) -> list[tuple[float, float]]:
    """``k`` points at least 0.6 m from every obstacle and ``away`` from the regions (pedestrian starts)."""
    from tentarl.sim.maps import CylinderObstacle

    out = []
    for _ in range(400 * max(k, 1)):
        if len(out) == k:
            break
        p = b.random_point(inside, margin=margin)
        probe = CylinderObstacle(name="probe", center=p, radius=0.3, height=1.0)
        if b.fits(probe, gap=0.3, inside=inside) and b.far_from_regions(p, away):
            out.append(p)
    return out


# ------------------------------------------------------------------------------------- clutter
@dataclass(frozen=True, kw_only=True)
class ClutterParams(_Params):
    """Open room with clutter.

    Args:
        size_x: Room length range (m). size_y: Room width range (m).
        density: Fraction of the floor covered by obstacle footprints.
        furniture: Fraction of the obstacles that are furniture (tables, L-sofas, shelves).
        gap: Smallest free gap between obstacles (m).
        pedestrians: Range of the number of random-goal walkers (routed around the clutter).
        speed: Walker speed range (m/s).
    """

    size_x: Range
    size_y: Range
    density: Range
    furniture: float
    gap: float
    pedestrians: tuple[int, int]
    speed: Range

    @classmethod
    def at(cls, d: float) -> ClutterParams:
        return cls(size_x=(8.0, 10.0), size_y=(6.0, 8.0), density=_rng(0.03, 0.05, 0.10, 0.14, d), furniture=0.4,
                   gap=round(lerp(1.1, 0.8, d), 3), pedestrians=_int_range((0, 0), (1, 3), d),
                   speed=_rng(0.3, 0.5, 0.5, 0.9, d))


def _clutter(p: ClutterParams, rng: random.Random, name: str) -> MapSpec:
    w, h = _draw(rng, p.size_x), _draw(rng, p.size_y)
    b = WorldBuilder(name, bounds=((-w / 2, w / 2), (-h / 2, h / 2)), rng=rng)
    _corner_regions(b, 1.2)
    target = _draw(rng, p.density) * w * h
    area, misses = 0.0, 0
    while area < target and misses < 30:
        kind = rng.random()
        if kind < p.furniture:
            piece = rng.choice(("table", "sofa", "shelf"))
            yaw = rng.choice((0.0, math.pi / 2, math.pi, -math.pi / 2)) + rng.uniform(-0.2, 0.2)
            if piece == "table":
                sx, sy = rng.uniform(0.8, 1.4), rng.uniform(0.6, 0.9)
                parts = b.place(lambda q: b.table(q, (sx, sy), yaw=yaw), gap=p.gap)
                a = 0.05
            elif piece == "sofa":
                arms = (rng.uniform(1.2, 2.0), rng.uniform(1.0, 1.6))
                parts = b.place(lambda q: b.l_shape(q, arms, yaw=yaw), gap=p.gap)
                a = (arms[0] + arms[1]) * 0.5
            else:
                sx = rng.uniform(1.0, 2.0)
                parts = b.place_box(size=(sx, 0.4), height=1.6, gap=p.gap, yaw=yaw, kind="SHELF")
                a = sx * 0.4
        elif kind < p.furniture + (1 - p.furniture) / 2:
            r = rng.uniform(0.15, 0.45)
            parts = b.place_cylinder(radius=r, gap=p.gap)
            a = math.pi * r * r
        else:
            sx, sy = rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0)
            parts = b.place_box(size=(sx, sy), gap=p.gap)
            a = sx * sy
        if parts is None:
            misses += 1
        else:
            area += a
    for q in _free_points(b, _count(rng, p.pedestrians)):
        b.pedestrian(start=q, route="random_goals", speed=_draw(rng, p.speed))
    return b.build(description=f"Open room {w:.1f} x {h:.1f} m with {len(b.obstacles)} clutter parts, "
                               f"{len(b.pedestrians)} walkers.")


# ------------------------------------------------------------------------------------ corridor
@dataclass(frozen=True, kw_only=True)
class CorridorParams(_Params):
    """A straight corridor with people walking both ways.

    Args:
        length: Length range (m). width: Width range (m).
        oncoming: Range of the number of walkers heading along -x or +x in the opposite
            lane of a robot going the other way (half of them each way).
        slow_walkers: Range of the number of slow walkers (the robot overtakes them, or
            they block the lane).
        speed: Walker speed range (m/s). slow_speed: Slow walkers' speed range (m/s).
    """

    length: Range
    width: Range
    oncoming: tuple[int, int]
    slow_walkers: tuple[int, int]
    speed: Range
    slow_speed: Range

    @classmethod
    def at(cls, d: float) -> CorridorParams:
        return cls(length=_rng(8.0, 12.0, 14.0, 20.0, d), width=_rng(2.6, 3.0, 1.5, 1.8, d),
                   oncoming=_int_range((1, 1), (2, 4), d), slow_walkers=_int_range((0, 0), (1, 2), d),
                   speed=_rng(0.4, 0.6, 0.6, 1.1, d), slow_speed=(0.15, 0.3))


def _corridor(p: CorridorParams, rng: random.Random, name: str) -> MapSpec:
    length, width = _draw(rng, p.length), _draw(rng, p.width)
    b = WorldBuilder(name, bounds=((-length / 2, length / 2), (-width / 2, width / 2)), rng=rng)
    _two_ends(b, length, width)
    ends = (-length / 2 + 0.6, length / 2 - 0.6)
    lane = max(width / 2 - 0.45, 0.0)
    n_fast, n_slow = _count(rng, p.oncoming), _count(rng, p.slow_walkers)
    for k in range(n_fast + n_slow):
        slow = k >= n_fast
        y = rng.uniform(-lane, lane)
        x = rng.uniform(ends[0] + 1.8, ends[1] - 1.8)
        forward = (k % 2 == 0)
        wps = [(ends[1], y), (ends[0], y)] if forward else [(ends[0], y), (ends[1], y)]
        b.pedestrian(start=(x, y), waypoints=wps, route="cycle", speed=_draw(rng, p.slow_speed if slow else p.speed),
                     speed_std=0.05)
    return b.build(description=f"Corridor {length:.1f} m x {width:.2f} m, {n_fast} walkers both ways, "
                               f"{n_slow} slow.", route_pedestrians=False)


# --------------------------------------------------------------------------------------- rooms
@dataclass(frozen=True, kw_only=True)
class RoomsParams(_Params):
    """Rooms on a grid joined by doors.

    Args:
        grid: Range of rooms per side (columns and rows drawn in it).
        room: Room side range (m). door: Door width range (m).
        furniture: Range of the number of furniture pieces per room.
        pedestrians: Range of walkers cycling between rooms. speed: Their speed range (m/s).
    """

    grid: tuple[int, int]
    room: Range
    door: Range
    furniture: tuple[int, int]
    pedestrians: tuple[int, int]
    speed: Range

    @classmethod
    def at(cls, d: float) -> RoomsParams:
        return cls(grid=(2, 3), room=(3.5, 5.0), door=_rng(1.3, 1.5, 0.9, 1.1, d),
                   furniture=_int_range((0, 1), (1, 3), d), pedestrians=_int_range((0, 1), (1, 3), d),
                   speed=_rng(0.3, 0.5, 0.5, 0.9, d))


def _rooms(p: RoomsParams, rng: random.Random, name: str) -> MapSpec:
    nx, ny = _count(rng, p.grid), _count(rng, (2, 2))
    sx, sy = _draw(rng, p.room), _draw(rng, p.room)
    w, h = nx * sx, ny * sy
    b = WorldBuilder(name, bounds=((0.0, w), (0.0, h)), rng=rng)
    t = 0.2
    # interior walls with one door per shared side: the rooms form a connected grid
    for i in range(1, nx):
        x = i * sx
        doors = [(j * sy + rng.uniform(0.9, sy - 0.9), _draw(rng, p.door)) for j in range(ny)]
        b.wall_with_doors((x, 0.0), (x, h), doors, thickness=t)
    for j in range(1, ny):
        y = j * sy
        doors = [(i * sx + rng.uniform(0.9, sx - 0.9), _draw(rng, p.door)) for i in range(nx)]
        b.wall_with_doors((0.0, y), (w, y), doors, thickness=t)
    m = b.clearance + 0.25
    cells = [(i, j) for i in range(nx) for j in range(ny)]
    far = [(0, 0), (nx - 1, ny - 1), (nx - 1, 0), (0, ny - 1)]
    for i, j in far[: 2 if nx * ny < 6 else 4]:
        cx, cy = (i + 0.5) * sx, (j + 0.5) * sy
        b.add_region((cx - 0.5, cx + 0.5), (cy - 0.5, cy + 0.5))
    for i, j in cells:
        inside = ((i * sx + t / 2 + 0.05, (i + 1) * sx - t / 2 - 0.05), (j * sy + t / 2 + 0.05, (j + 1) * sy - t / 2 - 0.05))
        for _ in range(_count(rng, p.furniture)):
            if rng.random() < 0.5:
                b.place_box(size=(rng.uniform(0.6, 1.4), rng.uniform(0.4, 0.8)), gap=0.8, inside=inside,
                            yaw=rng.choice((0.0, math.pi / 2)), kind="CABINET")
            else:
                b.place(lambda q: b.table(q, (rng.uniform(0.8, 1.2), rng.uniform(0.6, 0.8))), gap=0.8, inside=inside)
    del m
    for _ in range(_count(rng, p.pedestrians)):
        rooms = rng.sample(cells, min(3, len(cells)))
        wps = []
        for i, j in rooms:
            inside = ((i * sx + 0.6, (i + 1) * sx - 0.6), (j * sy + 0.6, (j + 1) * sy - 0.6))
            wps += _free_points(b, 1, away=0.8, inside=inside)
        if len(wps) >= 2:
            b.pedestrian(start=wps[0], waypoints=wps, route="cycle", speed=_draw(rng, p.speed))
    return b.build(description=f"{nx} x {ny} rooms of {sx:.1f} x {sy:.1f} m joined by doors, "
                               f"{len(b.pedestrians)} walkers.")


# -------------------------------------------------------------------------------------- office
@dataclass(frozen=True, kw_only=True)
class OfficeParams(_Params):
    """Open-plan office: desk rows, columns, people crossing the aisles.

    Args:
        size_x: Floor length range (m). size_y: Floor width range (m).
        aisle: Aisle width range between desk rows (m).
        desk_fill: Fraction of desk slots that hold a desk.
        crossing: Range of walkers crossing the aisles (cycles across the floor).
        wandering: Range of random-goal walkers. speed: Their speed range (m/s).
    """

    size_x: Range
    size_y: Range
    aisle: Range
    desk_fill: float
    crossing: tuple[int, int]
    wandering: tuple[int, int]
    speed: Range

    @classmethod
    def at(cls, d: float) -> OfficeParams:
        return cls(size_x=(10.0, 14.0), size_y=(8.0, 11.0), aisle=_rng(1.6, 2.0, 1.1, 1.4, d),
                   desk_fill=round(lerp(0.5, 0.9, d), 3), crossing=_int_range((1, 2), (3, 5), d),
                   wandering=_int_range((0, 0), (1, 2), d), speed=_rng(0.4, 0.6, 0.6, 1.0, d))


def _office(p: OfficeParams, rng: random.Random, name: str) -> MapSpec:
    w, h = _draw(rng, p.size_x), _draw(rng, p.size_y)
    b = WorldBuilder(name, bounds=((-w / 2, w / 2), (-h / 2, h / 2)), rng=rng)
    _two_ends(b, w, h, depth=1.0)
    aisle = _draw(rng, p.aisle)
    desk = (1.4, 0.7)
    # desk blocks (two desks face to face) in columns between x = -w/2 + 2 and w/2 - 2, aisles between
    x, cols = -w / 2 + 2.0 + desk[0] / 2, []
    while x + desk[0] / 2 < w / 2 - 2.0:
        cols.append(x)
        x += desk[0] + aisle
    y, rows = -h / 2 + aisle, []
    while y + 2 * desk[1] < h / 2 - aisle + 1e-9:
        rows.append(y + desk[1])
        y += 2 * desk[1] + aisle
    for cx in cols:
        for cy in rows:
            if rng.random() < p.desk_fill:
                for side in (-1, 1):
                    piece = b.box((cx, cy + side * desk[1] / 2), desk, height=0.75, kind="DESK")
                    if b.fits(piece, gap=0.0):
                        b.add(piece)
    for _ in range(rng.randint(1, 3)):
        b.place_cylinder(radius=0.25, height=2.0, gap=max(aisle - 0.2, 0.9), kind="COLUMN")
    xs = [c + desk[0] / 2 + aisle / 2 for c in cols[:-1]] or [0.0]
    for k in range(_count(rng, p.crossing)):  # up and down the aisles between desk columns
        ax = rng.choice(xs) + rng.uniform(-0.15, 0.15)
        ends = [(ax, -h / 2 + 0.6), (ax, h / 2 - 0.6)]
        if k % 2:
            ends.reverse()
        b.pedestrian(start=(ax, rng.uniform(-h / 2 + 1.0, h / 2 - 1.0)), waypoints=ends, route="cycle",
                     speed=_draw(rng, p.speed))
    for q in _free_points(b, _count(rng, p.wandering)):
        b.pedestrian(start=q, route="random_goals", speed=_draw(rng, p.speed))
    return b.build(description=f"Office {w:.1f} x {h:.1f} m, {len(b.obstacles)} desks/columns, aisles "
                               f"{aisle:.2f} m, {len(b.pedestrians)} walkers.")


# ------------------------------------------------------------------------------------ dead_end
@dataclass(frozen=True, kw_only=True)
class DeadEndParams(_Params):
    """U-shaped pockets and dead-end bays that open towards the start.

    Args:
        size_x: Room length range (m). size_y: Room width range (m).
        pocket_width: Inner width range of the U (m). pocket_depth: Its depth range (m).
        bays: Range of dead-end bays (three-sided alcoves on the side walls).
        pedestrians: Range of walkers. speed: Their speed range (m/s).
    """

    size_x: Range
    size_y: Range
    pocket_width: Range
    pocket_depth: Range
    bays: tuple[int, int]
    pedestrians: tuple[int, int]
    speed: Range

    @classmethod
    def at(cls, d: float) -> DeadEndParams:
        return cls(size_x=(9.0, 12.0), size_y=(7.0, 9.0), pocket_width=_rng(1.5, 2.0, 2.5, 3.5, d),
                   pocket_depth=_rng(1.0, 1.5, 2.0, 3.0, d), bays=_int_range((0, 1), (1, 2), d),
                   pedestrians=_int_range((0, 0), (0, 2), d), speed=_rng(0.3, 0.5, 0.5, 0.8, d))


def _dead_end(p: DeadEndParams, rng: random.Random, name: str) -> MapSpec:
    w, h = _draw(rng, p.size_x), _draw(rng, p.size_y)
    b = WorldBuilder(name, bounds=((-w / 2, w / 2), (-h / 2, h / 2)), rng=rng)
    m = b.clearance + 0.05
    ys = rng.uniform(-h / 2 + 1.5, h / 2 - 1.5)
    b.add_region((-w / 2 + m, -w / 2 + m + 1.2), (ys - 0.8, ys + 0.8))
    pw, pd = _draw(rng, p.pocket_width), _draw(rng, p.pocket_depth)
    pw = min(pw, h - 2.5)
    # the U opens towards -x (the start side), centred on the straight line start -> goal
    cy = min(max(ys + rng.uniform(-0.3, 0.3), -h / 2 + pw / 2 + 1.1), h / 2 - pw / 2 - 1.1)
    bx = rng.uniform(0.5, 1.5)  # x of the U's back wall
    x_open = bx - pd
    b.wall((bx, cy - pw / 2 - 0.1), (bx, cy + pw / 2 + 0.1))
    b.wall((x_open, cy - pw / 2), (bx, cy - pw / 2))
    b.wall((x_open, cy + pw / 2), (bx, cy + pw / 2))
    b.keep_out.append(((x_open - 0.2, bx + 0.2), (cy - pw / 2 - 0.2, cy + pw / 2 + 0.2)))
    gy = min(max(cy + rng.uniform(-0.5, 0.5), -h / 2 + m + 0.8), h / 2 - m - 0.8)
    b.add_region((w / 2 - m - 1.2, w / 2 - m), (gy - 0.8, gy + 0.8), goal=True)
    for _ in range(_count(rng, p.bays)):  # three-sided alcoves against the north or south wall
        bw, bd = rng.uniform(1.2, 1.8), rng.uniform(1.0, 1.8)
        x0 = rng.uniform(-w / 2 + 2.2, w / 2 - 2.2 - bw)
        if any(x0 - 0.6 < k[0][1] and x0 + bw + 0.6 > k[0][0] and abs(k[1][0]) < h for k in b.keep_out[-1:]):
            continue
        side = rng.choice((-1, 1))
        y_wall = side * h / 2
        y_in = y_wall - side * bd
        b.wall((x0, y_wall), (x0, y_in))
        b.wall((x0 + bw, y_wall), (x0 + bw, y_in))
        b.keep_out.append(((x0 - 0.2, x0 + bw + 0.2), tuple(sorted((y_wall, y_in)))))
    for q in _free_points(b, _count(rng, p.pedestrians)):
        b.pedestrian(start=q, route="random_goals", speed=_draw(rng, p.speed))
    return b.build(description=f"Room {w:.1f} x {h:.1f} m with a U-pocket {pw:.1f} x {pd:.1f} m "
                               f"between start and goal, {len(b.pedestrians)} walkers.")


# --------------------------------------------------------------------------------------- crowd
@dataclass(frozen=True, kw_only=True)
class CrowdParams(_Params):
    """A hall with a crowd: singles and groups walking abreast.

    Args:
        size_x: Hall length range (m). size_y: Hall width range (m).
        pedestrians: Range of the total number of people (10-30 at the extremes).
        group_fraction: Fraction of the people walking in groups of 2-4.
        speed: Walking speed range (m/s). columns: Range of columns in the hall.
    """

    size_x: Range
    size_y: Range
    pedestrians: tuple[int, int]
    group_fraction: float
    speed: Range
    columns: tuple[int, int]

    @classmethod
    def at(cls, d: float) -> CrowdParams:
        return cls(size_x=(12.0, 16.0), size_y=(9.0, 12.0), pedestrians=_int_range((10, 14), (24, 30), d),
                   group_fraction=0.5, speed=_rng(0.4, 0.6, 0.6, 1.1, d), columns=(0, 3))


def _crowd(p: CrowdParams, rng: random.Random, name: str) -> MapSpec:
    w, h = _draw(rng, p.size_x), _draw(rng, p.size_y)
    b = WorldBuilder(name, bounds=((-w / 2, w / 2), (-h / 2, h / 2)), rng=rng)
    _two_ends(b, w, h, depth=1.0)
    for _ in range(_count(rng, p.columns)):
        b.place_cylinder(radius=0.3, height=2.5, gap=1.5, kind="COLUMN")
    total = _count(rng, p.pedestrians)
    placed = 0
    inner = ((-w / 2 + 2.0, w / 2 - 2.0), (-h / 2 + 0.8, h / 2 - 0.8))
    while placed < total:
        size = 1 if rng.random() >= p.group_fraction else min(rng.randint(2, 4), total - placed)
        (start,) = _free_points(b, 1, away=1.8, inside=inner, margin=0.5) or [None]
        if start is None:
            break
        across = rng.random() < 0.5  # half walk across the robot's path (along y), half along it
        if across:
            a, c = (start[0], -h / 2 + 0.7), (start[0] + rng.uniform(-2, 2), h / 2 - 0.7)
        else:
            a, c = (-w / 2 + 0.7, start[1]), (w / 2 - 0.7, start[1] + rng.uniform(-2, 2))
        c = (min(max(c[0], -w / 2 + 0.7), w / 2 - 0.7), min(max(c[1], -h / 2 + 0.7), h / 2 - 0.7))
        wps = [a, c] if rng.random() < 0.5 else [c, a]
        # a group starts side by side, across its walking direction
        spread = ((0.3, 0.6 * size) if not across else (0.6 * size, 0.3)) if size > 1 else (0.0, 0.0)
        b.pedestrian(start=start, waypoints=wps, route="cycle", count=size, spread=spread, together=size > 1,
                     speed=_draw(rng, p.speed), speed_std=0.05, waypoint_radius=0.6)
        placed += size
    return b.build(description=f"Hall {w:.1f} x {h:.1f} m with {placed} people "
                               f"({sum(g.count for g in b.pedestrians if g.walk_together)} in groups).")


# -------------------------------------------------------------------------------------- museum
@dataclass(frozen=True, kw_only=True)
class MuseumParams(_Params):
    """Furnished exhibition rooms in the style of M4/M5: tables, marble pedestals, benches,
    free-standing partitions, visitors walking between exhibits.

    Args:
        size_x: Hall length range (m). size_y: Hall width range (m).
        exhibits: Range of exhibits (tables, pedestals, display cases, benches).
        partitions: Range of free-standing partition walls.
        visitors: Range of random-goal visitors. speed: Their speed range (m/s).
    """

    size_x: Range
    size_y: Range
    exhibits: tuple[int, int]
    partitions: tuple[int, int]
    visitors: tuple[int, int]
    speed: Range

    @classmethod
    def at(cls, d: float) -> MuseumParams:
        return cls(size_x=(14.0, 20.0), size_y=(9.0, 12.0), exhibits=_int_range((8, 12), (18, 26), d),
                   partitions=_int_range((0, 1), (2, 3), d), visitors=_int_range((0, 2), (3, 6), d),
                   speed=_rng(0.3, 0.5, 0.4, 0.8, d))


def _exhibits(b: WorldBuilder, rng: random.Random, count: int) -> None:
    """Places up to ``count`` museum exhibits: tables, marble pedestals, display cases, benches."""
    for _ in range(count):
        kind = rng.random()
        yaw = rng.choice((0.0, math.pi / 2)) + rng.uniform(-0.1, 0.1)
        if kind < 0.4:
            size = (rng.uniform(1.0, 1.8), rng.uniform(0.6, 1.0))
            b.place(lambda q: b.table(q, size, yaw=yaw), gap=1.0)
        elif kind < 0.65:
            b.place_box(size=(0.6, 0.6), height=1.1, gap=1.0, yaw=yaw, kind="MARBLE")
        elif kind < 0.85:
            b.place_box(size=(rng.uniform(1.2, 2.0), 0.5), height=1.0, gap=1.0, yaw=yaw, kind="CASE")
        else:
            b.place_box(size=(1.6, 0.45), height=0.45, gap=1.0, yaw=yaw, kind="BENCH")


def _museum(p: MuseumParams, rng: random.Random, name: str) -> MapSpec:
    w, h = _draw(rng, p.size_x), _draw(rng, p.size_y)
    b = WorldBuilder(name, bounds=((-w / 2, w / 2), (-h / 2, h / 2)), rng=rng)
    m = b.clearance + 0.05
    b.add_region((-w / 2 + m, -w / 2 + m + 2.0), (h / 2 - m - 2.0, h / 2 - m))
    b.add_region((w / 2 - m - 2.0, w / 2 - m), (-h / 2 + m, -h / 2 + m + 2.0))
    b.add_region((-w / 2 + m, -w / 2 + m + 2.0), (-h / 2 + m, -h / 2 + m + 2.0))
    b.add_region((w / 2 - m - 2.0, w / 2 - m), (h / 2 - m - 2.0, h / 2 - m))
    for _ in range(_count(rng, p.partitions)):  # a partition across part of the hall, off-centre
        x = rng.uniform(-w / 4, w / 4)
        side = rng.choice((-1, 1))
        length = rng.uniform(0.35, 0.55) * h
        y0 = side * h / 2
        b.wall((x, y0), (x, y0 - side * length))
    _exhibits(b, rng, _count(rng, p.exhibits))
    for q in _free_points(b, _count(rng, p.visitors)):
        b.pedestrian(start=q, route="random_goals", speed=_draw(rng, p.speed))
    return b.build(description=f"Exhibition hall {w:.1f} x {h:.1f} m, {len(b.obstacles)} exhibit parts, "
                               f"{len(b.pedestrians)} visitors.")


# -------------------------------------------------------------------------------------- patrol
@dataclass(frozen=True, kw_only=True)
class PatrolParams(_Params):
    """A furnished hall crossed by bunches of walkers pacing back and forth on one line, as M5's
    six agents do on x = 20 m across the robot's way: start and goal in opposite corners, each
    patrol line crossing the straight start-goal route between 30% and 70% of its length.

    Args:
        size_x: Hall length range (m). size_y: Hall width range (m).
        lines: Range of patrol lines.
        walkers: Range of walkers per line (one bunch, starting within ``spread`` of each other).
        spread: Range of the bunch's half-extent at the start (m; M5: 0.1).
        line_length: Range of a line's length (m), shortened to stay 1 m from the regions.
        angle: Largest deviation of a line from square across the route (rad).
        speed: Walker speed range (m/s; M5: 0.2 with a spread of 0.04).
        exhibits: Range of museum exhibits kept off the lines (tables, pedestals, cases, benches).
        visitors: Range of random-goal visitors besides the patrols.
    """

    size_x: Range
    size_y: Range
    lines: tuple[int, int]
    walkers: tuple[int, int]
    spread: Range
    line_length: Range
    angle: float
    speed: Range
    exhibits: tuple[int, int]
    visitors: tuple[int, int]

    @classmethod
    def at(cls, d: float) -> PatrolParams:
        return cls(size_x=(10.0, 14.0), size_y=(8.0, 11.0), lines=_int_range((1, 1), (1, 2), d),
                   walkers=_int_range((2, 4), (5, 8), d), spread=(0.1, 0.5), line_length=_rng(4.0, 6.0, 6.0, 9.0, d),
                   angle=0.5, speed=_rng(0.2, 0.4, 0.3, 0.8, d), exhibits=_int_range((2, 4), (6, 10), d),
                   visitors=_int_range((0, 0), (0, 2), d))


def _patrol(p: PatrolParams, rng: random.Random, name: str) -> MapSpec:
    w, h = _draw(rng, p.size_x), _draw(rng, p.size_y)
    b = WorldBuilder(name, bounds=((-w / 2, w / 2), (-h / 2, h / 2)), rng=rng)
    m = b.clearance + 0.05
    sx, sy = rng.choice((-1, 1)), rng.choice((-1, 1))  # the start's corner; the goal's is opposite
    corners = []
    for k, (cx, cy) in enumerate(((sx, sy), (-sx, -sy))):  # k = 0: start region, 1: goal region
        x = (w / 2 - m - 1.4, w / 2 - m) if cx > 0 else (-w / 2 + m, -w / 2 + m + 1.4)
        y = (h / 2 - m - 1.4, h / 2 - m) if cy > 0 else (-h / 2 + m, -h / 2 + m + 1.4)
        b.add_region(x, y, goal=k == 1)
        corners.append((sum(x) / 2, sum(y) / 2))
    (x0, y0), (x1, y1) = corners
    route = math.atan2(y1 - y0, x1 - x0)
    n_lines = _count(rng, p.lines)
    lo, hi = (0.3, 0.7)
    lines = []
    for k in range(n_lines):  # lines at distinct fractions of the route, in their own slice of it
        t = rng.uniform(lo + (hi - lo) * k / n_lines, lo + (hi - lo) * (k + 1) / n_lines)
        cross = (x0 + t * (x1 - x0), y0 + t * (y1 - y0))
        a = route + math.pi / 2 + rng.uniform(-p.angle, p.angle)
        half = _draw(rng, p.line_length) / 2
        ends = []
        for sign in (1, -1):  # walk out from the crossing point until the hall or a region stops it
            s, step = 0.0, 0.1
            while s + step <= half:
                q = (cross[0] + sign * (s + step) * math.cos(a), cross[1] + sign * (s + step) * math.sin(a))
                if not (-w / 2 + 0.7 <= q[0] <= w / 2 - 0.7 and -h / 2 + 0.7 <= q[1] <= h / 2 - 0.7) \
                        or not b.far_from_regions(q, 1.0):
                    break
                s += step
            ends.append((cross[0] + sign * s * math.cos(a), cross[1] + sign * s * math.sin(a)))
        lines.append(ends)
        for j in range(11):  # furniture keeps off a 1.6 m band along the line
            q = (ends[0][0] + (ends[1][0] - ends[0][0]) * j / 10, ends[0][1] + (ends[1][1] - ends[0][1]) * j / 10)
            b.keep_out.append(((q[0] - 0.8, q[0] + 0.8), (q[1] - 0.8, q[1] + 0.8)))
    _exhibits(b, rng, _count(rng, p.exhibits))
    walkers = 0
    for a_end, c_end in lines:
        f = rng.random()
        start = (a_end[0] + f * (c_end[0] - a_end[0]), a_end[1] + f * (c_end[1] - a_end[1]))
        n = _count(rng, p.walkers)
        spread = _draw(rng, p.spread)
        wps = [a_end, c_end] if rng.random() < 0.5 else [c_end, a_end]
        b.pedestrian(start=start, waypoints=wps, route="cycle", count=n, spread=(spread, spread),
                     speed=_draw(rng, p.speed), speed_std=0.04, waypoint_radius=1.0)
        walkers += n
    for q in _free_points(b, _count(rng, p.visitors)):
        b.pedestrian(start=q, route="random_goals", speed=_draw(rng, p.speed))
    return b.build(description=f"Hall {w:.1f} x {h:.1f} m, {walkers} walkers pacing {len(lines)} line(s) across "
                               f"the route, {len(b.obstacles)} exhibit parts.")


# ------------------------------------------------------------------------------------ registry
@dataclass(frozen=True)
class Family:
    """A world family: its parameter dataclass and generator."""

    name: str
    params: type
    generate: Callable[[Any, random.Random, str], MapSpec]
    dynamic: bool
    description: str


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("clutter", ClutterParams, _clutter, False, "open room with boxes, cylinders and furniture"),
    Family("corridor", CorridorParams, _corridor, True, "corridor with oncoming and overtaking walkers"),
    Family("rooms", RoomsParams, _rooms, False, "rooms joined by doors 0.9-1.5 m wide"),
    Family("office", OfficeParams, _office, True, "desks and columns with crossing traffic"),
    Family("dead_end", DeadEndParams, _dead_end, False, "U-shaped pockets and dead-end bays"),
    Family("crowd", CrowdParams, _crowd, True, "10-30 people, groups walking abreast"),
    Family("museum", MuseumParams, _museum, False, "furnished exhibition rooms in the style of M4/M5"),
    Family("patrol", PatrolParams, _patrol, True, "bunches of walkers pacing a line across the route (M5)"),
)}
