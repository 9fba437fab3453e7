"""Top-down matplotlib renderer of maps and episodes (PNG and GIF), independent of the env.

Everything takes plain tensors or arrays: a :class:`~tentarl.sim.maps.MapSpec`, robot poses,
pedestrian states ``(x, y, vx, vy)``, LiDAR points in the world frame, a path. Figures are built on
matplotlib's Agg canvas directly (no pyplot, no GUI backend needed).

Command line: ``python -m tentarl.render --all-maps docs/img/maps`` writes one PNG per shipped map.

Examples:
    >>> import tempfile, pathlib
    >>> from tentarl.sim.maps import load_map
    >>> from tentarl.render import render_map, save_png
    >>> ax = render_map(load_map("t2d"))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = save_png(ax, pathlib.Path(d) / "t2d.png")
    ...     p.stat().st_size > 10_000
    True
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from tentarl.sim.maps import BoxObstacle, CylinderObstacle, MapSpec

__all__ = ["render_map", "render_frame", "scenario_view", "save_png", "figure_to_array", "save_episode_gif", "main"]

_COLORS = {
    "wall": "#4d4d4d",
    "static": "#8c6d46",
    "movable": "#e8893a",
    "elevated": "#b9a27f",
    "start": "#2ca02c",
    "goal": "#d62728",
    "region": "#1f77b4",
    "route": "#9467bd",
    "pedestrian": "#9467bd",
    "robot": "#1f3fbf",
    "lidar": "#e31a1c",
    "path": "#1f77b4",
}


def _array(x: Any) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.asarray(x, dtype=float)


def _new_ax(spec: MapSpec, figsize: tuple[float, float] | None, dpi: int) -> Axes:
    (xlo, xhi), (ylo, yhi) = spec.bounds
    if figsize is None:
        w, h = xhi - xlo + 2.5, yhi - ylo + 2.5
        scale = 8.0 / max(w, h)
        figsize = (max(w * scale, 3.0), max(h * scale, 3.0) + 0.4)
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig.add_subplot(1, 1, 1)


def _draw_obstacle(ax: Axes, obs: BoxObstacle | CylinderObstacle, *, wall: bool) -> None:
    if wall:
        color, alpha, ls, z = _COLORS["wall"], 1.0, "-", 2
    elif obs.elevation > 0:  # table tops: drawn as outlines above the floor items
        color, alpha, ls, z = _COLORS["elevated"], 0.35, "--", 1
    else:
        color, alpha, ls, z = (_COLORS["movable"] if obs.movable else _COLORS["static"]), 0.95, "-", 3
    if isinstance(obs, BoxObstacle):
        patch = Polygon(obs.corners(), closed=True, facecolor=color, edgecolor="black" if not wall else color,
                        linewidth=0.4, alpha=alpha, linestyle=ls, zorder=z)
    else:
        patch = Circle(obs.center, obs.radius, facecolor=color, edgecolor="black", linewidth=0.4, alpha=alpha,
                       zorder=z)
    ax.add_patch(patch)


def render_map(
    spec: MapSpec,
    *,
    ax: Axes | None = None,
    show_regions: bool = True,
    show_routes: bool = True,
    title: str | None = None,
    view: tuple[tuple[float, float], tuple[float, float]] | None = None,
    figsize: tuple[float, float] | None = None,
    dpi: int = 100,
) -> Axes:
    """Draw walls, obstacles, start/goal regions and pedestrian routes of a map.

    Walls are dark grey, static obstacles brown, movable ones orange, elevated parts (table tops)
    dashed outlines; training start/goal regions blue (goals are drawn from them), test starts
    green with a yaw arrow, goals red; pedestrian waypoint discs and routes purple with a marker at
    each group's start.

    Args:
        spec: The map.
        ax: Axes to draw into (default: a new Agg figure).
        show_regions: Draw start/goal regions.
        show_routes: Draw pedestrian routes and waypoint discs.
        title: Axes title (default: name and description's first sentence).
        view: ``((xlo, xhi), (ylo, yhi))`` to show (default: the bounds plus 1 m).
        figsize: Figure size in inches for a new figure.
        dpi: Resolution of a new figure.

    Returns:
        The axes drawn into.

    Examples:
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.render import render_map
        >>> ax = render_map(load_map("m5"), view=((15, 26), (-7, 6)))
        >>> [float(v) for v in ax.get_xlim()]
        [15.0, 26.0]
    """
    if not isinstance(spec, MapSpec):
        raise ValueError(f"spec: expected a MapSpec, got {type(spec).__name__}")
    if ax is None:
        ax = _new_ax(spec, figsize, dpi)
    for w in spec.walls:
        _draw_obstacle(ax, w, wall=True)
    for o in sorted(spec.obstacles, key=lambda o: -o.elevation):
        _draw_obstacle(ax, o, wall=False)
    if show_regions:
        if spec.goal_regions is None:
            for i, r in enumerate(spec.start_regions):
                ax.add_patch(Rectangle((r.x[0], r.y[0]), r.x[1] - r.x[0], r.y[1] - r.y[0], facecolor=_COLORS["region"],
                                       alpha=0.25, edgecolor=_COLORS["region"], zorder=4))
                ax.text((r.x[0] + r.x[1]) / 2, (r.y[0] + r.y[1]) / 2, f"#{i}", ha="center", va="center", fontsize=7,
                        color=_COLORS["region"], zorder=5)
        else:
            for r in spec.start_regions:
                _draw_region_or_point(ax, r, _COLORS["start"], yaw=spec.start_yaw)
            for r in spec.goal_regions:
                _draw_region_or_point(ax, r, _COLORS["goal"], marker="*")
    if show_routes:
        for g in spec.pedestrians:
            route = g.route_waypoints()
            if route:
                pts = np.array(list(route) + [route[0]])
                ax.plot(pts[:, 0], pts[:, 1], ":", color=_COLORS["route"], linewidth=1.0, zorder=5)
                for wx, wy in g.waypoints:
                    ax.add_patch(Circle((wx, wy), g.waypoint_radius, facecolor="none", edgecolor=_COLORS["route"],
                                        linewidth=0.5, alpha=0.4, zorder=5))
            ax.plot([g.start[0]], [g.start[1]], "o", color=_COLORS["pedestrian"], markersize=4, zorder=6)
            if g.count > 1:
                ax.text(g.start[0] + 0.15, g.start[1] + 0.15, f"x{g.count}", fontsize=6, color=_COLORS["pedestrian"],
                        zorder=6)
    (xlo, xhi), (ylo, yhi) = view if view is not None else (
        (spec.bounds[0][0] - 1.0, spec.bounds[0][1] + 1.0), (spec.bounds[1][0] - 1.0, spec.bounds[1][1] + 1.0))
    ax.set_xlim(float(xlo), float(xhi))
    ax.set_ylim(float(ylo), float(yhi))
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.grid(True, linewidth=0.3, alpha=0.4)
    if title is None:
        title = f"{spec.name}: {spec.description.split(':')[0]}"
    ax.set_title(title, fontsize=9)
    return ax


def _draw_region_or_point(ax: Axes, r, color: str, *, yaw: float | None = None, marker: str = "o") -> None:
    if r.is_point:
        ax.plot([r.x[0]], [r.y[0]], marker, color=color, markersize=9 if marker == "*" else 6, zorder=7)
        if yaw is not None:
            ax.arrow(r.x[0], r.y[0], 0.6 * math.cos(yaw), 0.6 * math.sin(yaw), width=0.04, color=color, zorder=7)
    else:
        ax.add_patch(Rectangle((r.x[0], r.y[0]), r.x[1] - r.x[0], r.y[1] - r.y[0], facecolor=color, alpha=0.25,
                               edgecolor=color, zorder=4))


def render_frame(
    spec: MapSpec,
    *,
    robot_pose: Any = None,
    goal: Any = None,
    pedestrians: Any = None,
    pedestrians_active: Any = None,
    lidar_points: Any = None,
    lidar_valid: Any = None,
    lidar_frame: str = "world",
    path: Any = None,
    robot_radius: float = 0.2,
    pedestrian_size: float | None = None,
    ax: Axes | None = None,
    view: tuple[tuple[float, float], tuple[float, float]] | None = None,
    title: str | None = None,
    figsize: tuple[float, float] | None = None,
    dpi: int = 100,
) -> Axes:
    """Draw one moment of an episode on top of the map.

    Args:
        spec: The map.
        robot_pose: ``(x, y, yaw)`` of the robot.
        goal: ``(x, y)`` of the goal.
        pedestrians: ``[P, 4]`` ``(x, y, vx, vy)``; drawn as boxes with velocity arrows (x 2 s).
        pedestrians_active: ``[P]`` bool mask (default: all rows).
        lidar_points: ``[B, 2 or 3]`` LiDAR hits (non-finite rows are skipped).
        lidar_valid: ``[B]`` bool mask of the hits to draw (the env's ``lidar_valid``).
        lidar_frame: ``"world"``, or ``"robot"`` for points in the robot frame R (the env's
            ``("sensors", "lidar_points")``), moved to the world with ``robot_pose``.
        path: ``[T, 2+]`` robot positions so far.
        robot_radius: Radius of the robot disc.
        pedestrian_size: Side of the pedestrian squares (default: the map's pedestrian box).
        ax: Axes to draw into (default: a new figure).
        view: Shown area (default: the map's bounds plus 1 m).
        title: Axes title.
        figsize: Figure size for a new figure.
        dpi: Resolution of a new figure.

    Returns:
        The axes drawn into.

    Examples:
        >>> import torch
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.render import render_frame
        >>> ax = render_frame(load_map("t0d"), robot_pose=torch.tensor([2.2, 0.0, 3.14]), goal=(-2.2, 0.0),
        ...                   pedestrians=torch.tensor([[0.0, 1.0, 0.2, 0.0]]),
        ...                   lidar_points=torch.tensor([[2.99, 0.0, 0.17]]), path=[[2.5, 0.0], [2.2, 0.0]])
        >>> len(ax.patches) > 10
        True
    """
    ax = render_map(spec, ax=ax, show_regions=False, show_routes=False, view=view, title=title or spec.name,
                    figsize=figsize, dpi=dpi)
    if path is not None:
        p = _array(path)
        if p.ndim == 2 and len(p):
            ax.plot(p[:, 0], p[:, 1], "-", color=_COLORS["path"], linewidth=1.2, zorder=8)
    if lidar_frame not in ("world", "robot"):
        raise ValueError(f"lidar_frame: expected 'world' or 'robot', got {lidar_frame!r}")
    if lidar_points is not None:
        lp = _array(lidar_points)
        lp = lp.reshape(-1, lp.shape[-1])[:, :2].copy()
        if lidar_frame == "robot":
            if robot_pose is None:
                raise ValueError("lidar_frame='robot' needs robot_pose")
            rx, ry, ryaw = _array(robot_pose).reshape(-1)[:3]
            c, s_ = math.cos(ryaw), math.sin(ryaw)
            lp = np.stack([rx + c * lp[:, 0] - s_ * lp[:, 1], ry + s_ * lp[:, 0] + c * lp[:, 1]], axis=1)
        ok = np.isfinite(lp).all(axis=1)
        if lidar_valid is not None:
            ok &= _array(lidar_valid).astype(bool).reshape(-1)
        ax.scatter(lp[ok, 0], lp[ok, 1], s=3, color=_COLORS["lidar"], zorder=9, linewidths=0)
    if goal is not None:
        g = _array(goal).reshape(-1)
        ax.plot([g[0]], [g[1]], "*", color=_COLORS["goal"], markersize=12, zorder=10)
    if pedestrians is not None:
        ped = _array(pedestrians).reshape(-1, 4)
        act = np.ones(len(ped), bool) if pedestrians_active is None else _array(pedestrians_active).astype(bool).reshape(-1)
        side = pedestrian_size or spec.pedestrian_size[0]
        for (x, y, vx, vy) in ped[act]:
            ax.add_patch(Rectangle((x - side / 2, y - side / 2), side, side, facecolor=_COLORS["pedestrian"],
                                   edgecolor="black", linewidth=0.4, zorder=10))
            if vx * vx + vy * vy > 1e-8:
                ax.arrow(x, y, 2.0 * vx, 2.0 * vy, width=0.02, head_width=0.12, color=_COLORS["pedestrian"],
                         length_includes_head=True, zorder=10)
    if robot_pose is not None:
        x, y, yaw = _array(robot_pose).reshape(-1)[:3]
        ax.add_patch(Circle((x, y), robot_radius, facecolor=_COLORS["robot"], edgecolor="black", linewidth=0.5,
                            alpha=0.9, zorder=11))
        ax.plot([x, x + 1.5 * robot_radius * math.cos(yaw)], [y, y + 1.5 * robot_radius * math.sin(yaw)], "-",
                color="white", linewidth=1.5, zorder=12)
    return ax


def save_png(target: Axes | Figure, path: str | Path, *, dpi: int | None = None) -> Path:
    """Save the figure of ``target`` (axes or figure) as a PNG; returns the path.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.render import render_map, save_png
        >>> with tempfile.TemporaryDirectory() as d:
        ...     save_png(render_map(load_map("t0s")), pathlib.Path(d) / "a.png").suffix
        '.png'
    """
    fig = target.figure if isinstance(target, Axes) else target
    if fig.canvas is None or not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=dpi or fig.dpi, bbox_inches="tight")
    return path


def figure_to_array(target: Axes | Figure) -> np.ndarray:
    """Rasterise a figure to an ``[H, W, 3]`` uint8 array.

    Examples:
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.render import figure_to_array, render_map
        >>> img = figure_to_array(render_map(load_map("t0s"), figsize=(4, 3), dpi=50))
        >>> img.shape, img.dtype
        ((150, 200, 3), dtype('uint8'))
    """
    fig = target.figure if isinstance(target, Axes) else target
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def save_episode_gif(
    spec: MapSpec,
    frames: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    fps: float = 6.67,
    figsize: tuple[float, float] | None = None,
    dpi: int = 80,
    view: tuple[tuple[float, float], tuple[float, float]] | None = None,
) -> Path:
    """Write an animated GIF, one :func:`render_frame` per entry of ``frames``.

    Args:
        spec: The map.
        frames: Keyword arguments of :func:`render_frame` per frame (``robot_pose``, ``goal``,
            ``pedestrians``, ``pedestrians_active``, ``lidar_points``, ``path``, ``title``...).
        path: Output ``.gif`` path.
        fps: Frames per second (default: one env step of 0.15 s per frame).
        figsize: Figure size in inches.
        dpi: Resolution.
        view: Shown area (default: the bounds plus 1 m).

    Returns:
        The path written.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.render import save_episode_gif
        >>> frames = [{"robot_pose": (2.2 - 0.2 * k, 0.0, 3.14), "goal": (-2.2, 0.0)} for k in range(3)]
        >>> with tempfile.TemporaryDirectory() as d:
        ...     p = save_episode_gif(load_map("t0d"), frames, pathlib.Path(d) / "ep.gif", dpi=40)
        ...     p.read_bytes()[:6]
        b'GIF89a'
    """
    from PIL import Image

    if not frames:
        raise ValueError("frames: at least one frame is needed")
    images = []
    for i, kw in enumerate(frames):
        kw = dict(kw)
        kw.setdefault("title", f"{spec.name}  step {i}")
        ax = render_frame(spec, figsize=figsize, dpi=dpi, view=view, **kw)
        images.append(Image.fromarray(figure_to_array(ax)))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:], duration=int(round(1000 / fps)),
                   loop=0)
    return path


def scenario_view(spec: MapSpec, *, margin: float = 3.0) -> tuple[tuple[float, float], tuple[float, float]]:
    """The part of a map around its start/goal regions and pedestrian routes (plus ``margin``),
    clipped to the bounds plus 1 m; useful for the validation world, whose five scenarios share
    one 36 x 12 m world.

    Examples:
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.render import scenario_view
        >>> scenario_view(load_map("m2"))
        ((-3.0, 8.75), (-7.0, -1.0))
    """
    xs: list[float] = []
    ys: list[float] = []
    for r in spec.start_regions + (spec.goal_regions or ()):
        xs += list(r.x)
        ys += list(r.y)
    for g in spec.pedestrians:
        for wx, wy in g.waypoints + (g.start,):
            xs.append(wx)
            ys.append(wy)
    (bx0, bx1), (by0, by1) = spec.bounds
    return ((max(min(xs) - margin, bx0 - 1.0), min(max(xs) + margin, bx1 + 1.0)),
            (max(min(ys) - margin, by0 - 1.0), min(max(ys) + margin, by1 + 1.0)))


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m tentarl.render --all-maps OUT_DIR`` or ``--map NAME --out FILE``.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.render import main
        >>> with tempfile.TemporaryDirectory() as d:
        ...     main(["--map", "t0s", "--out", str(pathlib.Path(d) / "t0s.png")])
        0
    """
    from tentarl.sim.maps import list_maps, load_map

    parser = argparse.ArgumentParser(prog="python -m tentarl.render", description="Render tentarl maps to PNG.")
    parser.add_argument("--all-maps", metavar="DIR", help="write DIR/<name>.png for every shipped map")
    parser.add_argument("--map", help="map name or YAML path")
    parser.add_argument("--out", help="output PNG for --map")
    parser.add_argument("--dpi", type=int, default=100)
    args = parser.parse_args(argv)
    if args.all_maps:
        for name in list_maps():
            spec = load_map(name)
            view = scenario_view(spec) if spec.goal_regions is not None and name.startswith("m") else None
            save_png(render_map(spec, dpi=args.dpi, view=view), Path(args.all_maps) / f"{name}.png")
        return 0
    if args.map and args.out:
        save_png(render_map(load_map(args.map), dpi=args.dpi), args.out)
        return 0
    parser.error("give --all-maps DIR, or --map NAME --out FILE")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
