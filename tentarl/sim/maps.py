"""Maps as files: YAML loading with validation, names, saving, and the map-level checks.

The map model (:class:`MapSpec` and its parts) is :mod:`tentarl.sim.map_model`, re-exported
here. Maps ship as YAML in ``configs/map/<name>.yaml`` (package data ``tentarl.configs``);
:func:`load_map` reads one by name, by path, or a generated world ``family/seed``
(:func:`tentarl.sim.worlds.resolve_world`), and validates it, raising :class:`ValueError` that
names the file and the offending key. On top of the model's own checks, a loaded map must let
the robot reach every goal region from every start region (:func:`check_reachable`, on the
free-space raster of :mod:`tentarl.sim.geodesic`).

Examples:
    >>> import torch
    >>> from tentarl.sim.maps import load_map, list_maps
    >>> "t2d" in list_maps()
    True
    >>> spec = load_map("t0s")
    >>> len(spec.walls), len(spec.obstacles), len(spec.start_regions)
    (8, 2, 4)
    >>> start, goal = spec.sample_start_goal(torch.Generator().manual_seed(0), 5)
    >>> start.shape, goal.shape
    (torch.Size([5, 3]), torch.Size([5, 2]))
"""

from __future__ import annotations

import functools
import re
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from tentarl.config import is_yaml_path
from tentarl.sim import map_model
from tentarl.sim.map_model import *  # noqa: F403 - the map model is re-exported here
from tentarl.sim.map_model import BoxObstacle, CylinderObstacle, MapSpec, Obstacle, PedestrianGroup, Region, _interval, _vec

__all__ = [
    *map_model.__all__,
    "REACHABILITY_RADIUS",
    "load_map",
    "list_maps",
    "map_path",
    "map_from_dict",
    "save_map",
    "check_reachable",
    "check_map_list",
]


# --------------------------------------------------------------------------------------------
# YAML schema
# --------------------------------------------------------------------------------------------

_MAP_KEYS = {f.name for f in fields(MapSpec)}
_REQUIRED_MAP_KEYS = {"name", "bounds", "start_regions"}
_BOX_KEYS = {"type", *(f.name for f in fields(BoxObstacle))}
_CYL_KEYS = {"type", *(f.name for f in fields(CylinderObstacle))}
_REGION_KEYS = {"x", "y"}
_PED_KEYS = {f.name for f in fields(PedestrianGroup)}


def _check_keys(d: Any, allowed: set[str], required: set[str], key: str) -> dict[str, Any]:
    if not isinstance(d, dict):
        raise ValueError(f"{key}: expected a mapping, got {type(d).__name__} {d!r}")
    for k in d:
        if k not in allowed:
            raise ValueError(f"{key}.{k}: unknown key (allowed: {sorted(allowed)})" if key else
                             f"{k}: unknown key (allowed: {sorted(allowed)})")
    for k in required:
        if k not in d:
            raise ValueError(f"{key + '.' if key else ''}{k}: missing required key")
    return d


def _typed(d: dict[str, Any], name: str, kind: type | tuple[type, ...], key: str) -> None:
    if name in d and d[name] is not None:
        v = d[name]
        ok = isinstance(v, kind) and not (isinstance(v, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)))
        if not ok:
            names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            raise ValueError(f"{key}.{name}: expected {names}, got {type(v).__name__} {v!r}")


def _list(d: dict[str, Any], name: str, key: str) -> list[Any]:
    v = d.get(name)
    if v is None:
        return []
    if not isinstance(v, list):
        raise ValueError(f"{key}{name}: expected a list, got {type(v).__name__} {v!r}")
    return v


def _box_from(d: dict[str, Any], key: str, *, wall: bool) -> BoxObstacle:
    allowed = _BOX_KEYS - ({"type"} if wall else set())
    _check_keys(d, allowed, {"name", "center", "size"}, key)
    _typed(d, "name", str, key)
    _typed(d, "kind", str, key)
    _typed(d, "movable", bool, key)
    for k in ("yaw", "elevation"):
        _typed(d, k, (int, float), key)
    kwargs = {k: v for k, v in d.items() if k != "type"}
    if wall:
        kwargs.setdefault("kind", "wall")
    return BoxObstacle(**kwargs)


def _obstacle_from(d: dict[str, Any], key: str) -> Obstacle:
    if not isinstance(d, dict):
        raise ValueError(f"{key}: expected a mapping, got {d!r}")
    kind = d.get("type")
    if kind == "box":
        return _box_from(d, key, wall=False)
    if kind == "cylinder":
        _check_keys(d, _CYL_KEYS, {"name", "center", "radius", "height"}, key)
        _typed(d, "name", str, key)
        _typed(d, "kind", str, key)
        _typed(d, "movable", bool, key)
        for k in ("radius", "height", "elevation"):
            _typed(d, k, (int, float), key)
        return CylinderObstacle(**{k: v for k, v in d.items() if k != "type"})
    raise ValueError(f"{key}.type: expected 'box' or 'cylinder', got {kind!r}")


def _region_from(d: Any, key: str) -> Region:
    _check_keys(d, _REGION_KEYS, _REGION_KEYS, key)
    return Region(x=_interval(d["x"], f"{key}.x"), y=_interval(d["y"], f"{key}.y"))


def _ped_from(d: dict[str, Any], key: str) -> PedestrianGroup:
    _check_keys(d, _PED_KEYS, {"name", "start", "speed_mean", "speed_std"}, key)
    _typed(d, "name", str, key)
    _typed(d, "route", str, key)
    _typed(d, "count", int, key)
    _typed(d, "walk_together", bool, key)
    for k in ("waypoint_radius", "speed_mean", "speed_std", "relaxation_time"):
        _typed(d, k, (int, float), key)
    kwargs = dict(d)
    if "waypoints" in kwargs:
        if not isinstance(kwargs["waypoints"], list):
            raise ValueError(f"{key}.waypoints: expected a list of [x, y], got {kwargs['waypoints']!r}")
        kwargs["waypoints"] = tuple(_vec(w, 2, f"{key}.waypoints[{i}]") for i, w in enumerate(kwargs["waypoints"]))
    return PedestrianGroup(**kwargs)


def map_from_dict(data: Any, *, source: str = "<dict>") -> MapSpec:
    """Build and validate a :class:`MapSpec` from the YAML schema.

    Every error is a :class:`ValueError` whose message starts with ``source`` and names the key,
    e.g. ``"bad.yaml: obstacles[2].colour: unknown key"``.

    Args:
        data: The parsed YAML mapping.
        source: File name used in error messages.

    Returns:
        The validated map.

    Examples:
        >>> from tentarl.sim.maps import map_from_dict
        >>> d = {"name": "m", "bounds": [[0, 4], [0, 4]], "colour": "red",
        ...      "start_regions": [{"x": [1, 1], "y": [1, 1]}], "goal_regions": [{"x": [3, 3], "y": [3, 3]}]}
        >>> try:
        ...     map_from_dict(d, source="m.yaml")
        ... except ValueError as e:
        ...     print(str(e).split(" (")[0])
        m.yaml: colour: unknown key
    """
    try:
        d = _check_keys(data, _MAP_KEYS, _REQUIRED_MAP_KEYS, "")
        key = ""
        for k, t in (("name", str), ("description", str), ("pedestrians_avoid_walls", bool),
                     ("start_yaw", (int, float)), ("clearance", (int, float)),
                     ("pedestrian_time_factor", (int, float))):
            if k in d and d[k] is not None and (not isinstance(d[k], t) or (t is not bool and isinstance(d[k], bool))):
                raise ValueError(f"{k}: expected {getattr(t, '__name__', 'number')}, got {type(d[k]).__name__} {d[k]!r}")
        bounds = d["bounds"]
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise ValueError(f"bounds: expected [[xlo, xhi], [ylo, yhi]], got {bounds!r}")
        kwargs: dict[str, Any] = {
            "name": d["name"],
            "bounds": (_interval(bounds[0], "bounds[0]"), _interval(bounds[1], "bounds[1]")),
            "walls": tuple(_box_from(w, f"walls[{i}]", wall=True) for i, w in enumerate(_list(d, "walls", key))),
            "obstacles": tuple(_obstacle_from(o, f"obstacles[{i}]") for i, o in enumerate(_list(d, "obstacles", key))),
            "start_regions": tuple(_region_from(r, f"start_regions[{i}]") for i, r in enumerate(_list(d, "start_regions", key))),
            "pedestrians": tuple(_ped_from(p, f"pedestrians[{i}]") for i, p in enumerate(_list(d, "pedestrians", key))),
        }
        if d.get("goal_regions") is not None:
            kwargs["goal_regions"] = tuple(
                _region_from(r, f"goal_regions[{i}]") for i, r in enumerate(_list(d, "goal_regions", key))
            )
        for k in ("description", "start_yaw", "pedestrians_avoid_walls", "clearance", "pedestrian_time_factor"):
            if k in d and (d[k] is not None or k == "start_yaw"):
                kwargs[k] = d[k]
        if "pedestrian_size" in d:
            kwargs["pedestrian_size"] = _vec(d["pedestrian_size"], 3, "pedestrian_size")
        spec = MapSpec(**kwargs)
        check_reachable(spec)
        return spec
    except ValueError as e:
        raise ValueError(f"{source}: {e}") from None
    except TypeError as e:  # e.g. a list where a mapping is expected inside a constructor
        raise ValueError(f"{source}: {e}") from None


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def _map_dir() -> Path:
    try:
        return Path(str(resources.files("tentarl.configs").joinpath("map")))
    except ModuleNotFoundError:  # running from a source tree without an install
        return Path(__file__).resolve().parents[2] / "configs" / "map"


def _natural_key(name: str) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def list_maps() -> list[str]:
    """Names of the shipped maps (``configs/map/*.yaml``), in natural order.

    Examples:
        >>> from tentarl.sim.maps import list_maps
        >>> list_maps()[:5]
        ['m1', 'm2', 'm3', 'm4', 'm5']
    """
    return sorted((p.stem for p in _map_dir().glob("*.yaml")), key=_natural_key)


def map_path(name: str) -> Path:
    """Path of a shipped map file; ``ValueError`` for an unknown name.

    Examples:
        >>> from tentarl.sim.maps import map_path
        >>> map_path("t0s").name
        't0s.yaml'
    """
    path = _map_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"map {name!r}: no such map (available: {list_maps()})")
    return path


def load_map(name_or_path: str | Path) -> MapSpec:
    """Load and validate a map by name (``"t0s"``: ``configs/map/t0s.yaml``) or file path.

    Args:
        name_or_path: a shipped map's name (``"t0s"``), a YAML file path (``.yaml``/``.yml`` or a
            :class:`~pathlib.Path`), or a generated world ``"family/seed"`` (a name with ``/``
            and no YAML suffix, resolved by :func:`tentarl.sim.worlds.resolve_world`).

    Raises:
        ValueError: unknown map name, empty file, unreadable YAML, unknown key, wrong type,
            non-positive or absurd size (:data:`MAX_EXTENT`), pedestrian faster than
            :data:`MAX_PEDESTRIAN_SPEED`, obstacle outside the walls, start/goal region inside or
            closer than ``clearance`` to an obstacle, pedestrian start or waypoint inside an
            obstacle, a goal region the robot cannot reach from a start region
            (:func:`check_reachable`), empty region list... The message starts with the file and
            names the key.

    Examples:
        >>> from tentarl.sim.maps import load_map
        >>> spec = load_map("m5")
        >>> spec.start_yaw, spec.goal_regions[0].x, spec.num_pedestrians
        (-0.785, (24.0, 24.0), 6)
    """
    import yaml

    if not isinstance(name_or_path, (str, Path)):
        raise ValueError(f"map: expected a name, a YAML path or a world name 'family/seed', got {name_or_path!r}")
    text = str(name_or_path)
    if isinstance(name_or_path, str) and "/" in text and not is_yaml_path(text):
        from tentarl.sim.worlds import resolve_world  # generated worlds (imported only when asked for)

        return resolve_world(text)
    if isinstance(name_or_path, Path) or is_yaml_path(text):
        path = Path(name_or_path)
        if not path.is_file():
            raise ValueError(f"map file {str(path)!r}: no such file")
    else:
        path = map_path(text)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: invalid YAML: {e}") from None
    if data is None:
        raise ValueError(f"{path}: the file is empty (expected a map: name, bounds, start_regions, ...)")
    return map_from_dict(data, source=str(path))


def save_map(spec: MapSpec, path: str | Path) -> Path:
    """Write a map as YAML (loadable with :func:`load_map`).

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.sim.maps import load_map, save_map
        >>> with tempfile.TemporaryDirectory() as d:
        ...     p = save_map(load_map("t0d"), pathlib.Path(d) / "copy.yaml")
        ...     load_map(p) == load_map("t0d")
        True
    """
    import yaml

    path = Path(path)
    path.write_text(yaml.safe_dump(spec.to_dict(), sort_keys=False, default_flow_style=None, width=110))
    return path


#: Radius (m) of the body whose free space :func:`check_reachable` rasterises: the half-width of
#: the Turtlebot3 body box (y +-0.2 m), as the SPL reference of :mod:`tentarl.evaluation.geodesic`
REACHABILITY_RADIUS = 0.2
#: Cell side (m) of that raster
_REACHABILITY_RESOLUTION = 0.1


@functools.lru_cache(maxsize=128)
def _unreachable(spec: MapSpec, radius: float) -> tuple[tuple[str, int, int], ...]:
    from tentarl.sim.geodesic import FreeSpace

    space = FreeSpace(spec, resolution=_REACHABILITY_RESOLUTION, inflation=radius)

    def components(region: Region) -> set[int]:
        labels = space.labels[space.region_cells(region)]
        return set(labels[labels > 0].tolist())

    starts = [components(r) for r in spec.start_regions]
    key, goals = ("goal_regions", [components(r) for r in spec.goal_regions]) if spec.goal_regions else (
        "start_regions", starts)
    return tuple((key, j, i) for i, s in enumerate(starts) for j, g in enumerate(goals)
                 if not (key == "start_regions" and i == j) and not (s & g))


def check_reachable(spec: MapSpec, *, radius: float = REACHABILITY_RADIUS) -> None:
    """Raises ValueError unless every goal region can be reached from every start region.

    Reachable means joined by free cells of the map's raster (:class:`tentarl.sim.geodesic.FreeSpace`,
    cells of 0.1 m whose centres are at least ``radius`` from every wall and ground obstacle).
    For a training map (no ``goal_regions``) every pair of start regions must be joined.

    Examples:
        >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region, check_reachable
        >>> wall = BoxObstacle(name="split", center=(2.0, 2.0), size=(0.2, 4.0, 1.0))
        >>> spec = MapSpec(name="split", bounds=((0, 4), (0, 4)), obstacles=(wall,),
        ...                start_regions=(Region(x=(1, 1), y=(2, 2)),), goal_regions=(Region(x=(3, 3), y=(2, 2)),))
        >>> check_reachable(spec)
        Traceback (most recent call last):
        ...
        ValueError: goal_regions[0] (x (3.0, 3.0), y (2.0, 2.0)) cannot be reached from start_regions[0] (x (1.0, 1.0), y (2.0, 2.0)) by a robot of radius 0.2 m
    """
    for key, j, i in _unreachable(spec, float(radius)):
        goal = (spec.goal_regions if key == "goal_regions" else spec.start_regions)[j]
        start = spec.start_regions[i]
        raise ValueError(
            f"{key}[{j}] (x {goal.x}, y {goal.y}) cannot be reached from start_regions[{i}] "
            f"(x {start.x}, y {start.y}) by a robot of radius {radius} m"
        )


def check_map_list(maps) -> list[MapSpec]:
    """``maps`` as a non-empty list of :class:`MapSpec` (one per world), else a ValueError.

    Examples:
        >>> from tentarl.sim.maps import check_map_list, load_map
        >>> len(check_map_list([load_map("t0s")] * 2))
        2
    """
    maps = list(maps)
    if not maps:
        raise ValueError("maps: at least one map is needed")
    for i, m in enumerate(maps):
        if not isinstance(m, MapSpec):
            raise ValueError(f"maps[{i}]: expected a MapSpec, got {type(m).__name__}")
    return maps
