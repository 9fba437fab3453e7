"""Figures of the method: primitives coloured by occupancy value, Priority/Support voxels.

``python -m tentarl.figures docs/img`` writes the figures used in ``docs/method.md``.

Examples:
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from tentarl.figures import plot_primitives
    >>> from tentarl.primitives import MotionPrimitives
    >>> ax = plot_primitives(MotionPrimitives.from_preset("turtlebot3"))
    >>> len(ax.lines)
    105
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import torch  # noqa: E402

from tentarl.grid import EgoGrid  # noqa: E402
from tentarl.occupancy import VoxelClassification  # noqa: E402
from tentarl.primitives import MotionPrimitives  # noqa: E402

__all__ = ["plot_primitives", "plot_occupied_voxels", "plot_trajectory_voxels", "write_method_figures"]


def plot_primitives(
    primitives: MotionPrimitives,
    *,
    values: torch.Tensor | None = None,
    ax: plt.Axes | None = None,
    cmap: str = "RdYlGn_r",
    highlight: int | None = None,
) -> plt.Axes:
    """Draws every primitive top-down, coloured by ``values [K]`` (e.g. H) when given.

    Examples:
        >>> import torch
        >>> from tentarl.figures import plot_primitives
        >>> from tentarl.primitives import MotionPrimitives
        >>> p = MotionPrimitives.from_preset("turtlebot3")
        >>> ax = plot_primitives(p, values=torch.linspace(0, 1, 105), highlight=52)
        >>> ax.get_xlabel()
        'x in R [m]'
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    samples = primitives.samples.detach().cpu().double()
    colormap = plt.get_cmap(cmap)
    for j in range(primitives.num_trajectories):
        xy = torch.cat([torch.zeros(1, 2, dtype=samples.dtype), samples[j, :, :2]])
        if values is None:
            color, width = "tab:blue", 0.8
        else:
            color, width = colormap(float(values[j].clamp(0, 1))), 1.2
        if highlight == j:
            width = 3.0
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=width, marker="." if highlight == j else None)
    if values is not None:
        sm = plt.cm.ScalarMappable(cmap=colormap, norm=plt.Normalize(0, 1))
        plt.colorbar(sm, ax=ax, fraction=0.04, label="occupancy value H")
    ax.set_aspect("equal")
    ax.set_xlabel("x in R [m]")
    ax.set_ylabel("y in R [m]")
    return ax


def plot_occupied_voxels(grid: EgoGrid, sigma: torch.Tensor, *, ax: plt.Axes, color: str = "0.35") -> plt.Axes:
    """Draws the xy projection of the occupied voxels of ``sigma [V]`` as squares.

    Examples:
        >>> import matplotlib.pyplot as plt
        >>> import torch
        >>> from tentarl.figures import plot_occupied_voxels
        >>> from tentarl.grid import EgoGrid
        >>> g = EgoGrid(lower=(0, 0, 0), upper=(1, 1, 1), resolution=0.5)
        >>> ax = plot_occupied_voxels(g, torch.tensor([1.0, 0, 0, 0, 0, 0, 0, 1.0]), ax=plt.gca())
        >>> len(ax.patches)
        2
    """
    centers = grid.centers(dtype=torch.float64)[sigma.detach().cpu() > 0]
    r = grid.resolution
    xy = torch.unique(torch.floor(centers[:, :2] / r).long(), dim=0).double() * r
    for x, y in xy.tolist():
        ax.add_patch(plt.Rectangle((x, y), r, r, color=color, lw=0))
    return ax


def plot_trajectory_voxels(
    primitives: MotionPrimitives,
    grid: EgoGrid,
    voxels: VoxelClassification,
    trajectory: int,
    *,
    ax: plt.Axes | None = None,
) -> plt.Axes:
    """Priority (red) and Support (orange, by weight) voxels of one trajectory, top-down.

    Examples:
        >>> from tentarl.figures import plot_trajectory_voxels
        >>> from tentarl.occupancy import TrajectoryOccupancy
        >>> occ = TrajectoryOccupancy.from_preset("turtlebot3")
        >>> ax = plot_trajectory_voxels(occ.primitives, occ.grid, occ.classification, 60)
        >>> ax.get_title().startswith("trajectory 60")
        True
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    sel = voxels.trajectory.cpu() == trajectory
    centers = grid.centers(dtype=torch.float64)
    vox, prio, w = voxels.voxel.cpu()[sel], voxels.priority.cpu()[sel], voxels.weight.cpu()[sel].double()
    # one square per xy column: Priority if any voxel of the column is, else the largest weight
    cols = torch.floor(centers[vox, :2] / grid.resolution).long()
    best: dict[tuple[int, int], tuple[bool, float]] = {}
    for (cx, cy), p, ww in zip(cols.tolist(), prio.tolist(), w.tolist()):
        old = best.get((cx, cy), (False, 0.0))
        best[(cx, cy)] = (old[0] or p, max(old[1], ww))
    r = grid.resolution
    for (cx, cy), (p, ww) in best.items():
        color = (0.85, 0.1, 0.1, 0.9) if p else (1.0, 0.6, 0.0, 0.15 + 0.6 * ww)
        ax.add_patch(plt.Rectangle((cx * r, cy * r), r, r, color=color, lw=0))
    s = primitives.samples[trajectory].detach().cpu().double()
    ax.plot(s[:, 0], s[:, 1], "k.-", lw=1.5, ms=6, label="samples")
    v, w_ = primitives.actions[trajectory].tolist()[:2]
    ax.set_title(f"trajectory {trajectory} (v={v:.2f} m/s, w={w_:.2f} rad/s): Priority red, Support orange")
    ax.set_aspect("equal")
    ax.set_xlim(grid.lower[0], grid.upper[0])
    ax.set_ylim(grid.lower[1], grid.upper[1])
    ax.set_xlabel("x in R [m]")
    ax.set_ylabel("y in R [m]")
    return ax


def write_method_figures(out_dir: str | Path, *, seed: int = 0) -> list[Path]:
    """Writes the figures of docs/method.md into ``out_dir``; returns their paths.

    Examples:
        >>> import tempfile
        >>> from tentarl.figures import write_method_figures
        >>> paths = write_method_figures(tempfile.mkdtemp())
        >>> [p.name for p in paths]
        ['primitives_turtlebot3.png', 'priority_support_voxels.png', 'occupancy_values_room.png']
    """
    from tentarl.occupancy import TrajectoryOccupancy
    from tentarl.primitives import ROBOT_PRESETS
    from tentarl.scenes import synthetic_room_points

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    occ = TrajectoryOccupancy.from_preset("turtlebot3")
    prims, grid = occ.primitives, occ.grid
    paths = []
    fig, ax = plt.subplots(figsize=(6.5, 6))
    plot_primitives(prims, ax=ax)
    ax.set_title("Turtlebot3: 105 primitives (5 v x 21 w, 8 s, 20 samples)")
    ax.add_patch(plt.Rectangle((grid.lower[0], grid.lower[1]), grid.upper[0] - grid.lower[0], grid.upper[1] - grid.lower[1], fill=False, ls="--", color="0.4"))
    paths.append(out / "primitives_turtlebot3.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 6.5))
    plot_trajectory_voxels(prims, grid, occ.classification, prims.action_index(i_v=4, i_w=12), ax=ax)
    paths.append(out / "priority_support_voxels.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    pts, valid = synthetic_room_points(batch=1, seed=seed)
    sigma = grid.voxelize(pts, valid=valid, footprint=ROBOT_PRESETS["turtlebot3"].footprint)
    H = occ(sigma)[0]
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    plot_occupied_voxels(grid, sigma[0], ax=ax)
    plot_primitives(prims, values=H, ax=ax)
    ax.set_xlim(grid.lower[0], grid.upper[0])
    ax.set_ylim(grid.lower[1], grid.upper[1])
    ax.set_title("occupancy values H in a synthetic room (grey: occupied voxels)")
    paths.append(out / "occupancy_values_room.png")
    fig.savefig(paths[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return paths


def main() -> None:
    """``python -m tentarl.figures OUT_DIR``: writes the method figures."""
    parser = argparse.ArgumentParser(description="Write the figures of docs/method.md")
    parser.add_argument("out_dir", nargs="?", default="docs/img")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for p in write_method_figures(args.out_dir, seed=args.seed):
        print(p)


if __name__ == "__main__":
    main()
