"""Command-line entry points that need no training: ``tentarl-demo``.

Examples:
    >>> from tentarl.cli import run_demo
    >>> import tempfile, os
    >>> H = run_demo(seed=0, out=os.path.join(tempfile.mkdtemp(), "demo.png"), quiet=True)
    >>> tuple(H.shape)
    (105,)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

__all__ = ["run_demo", "demo"]


def run_demo(*, seed: int = 0, out: str | Path = "tentarl-demo.png", quiet: bool = False) -> torch.Tensor:
    """Builds the Turtlebot3 primitives and grid, fills the grid from a synthetic room, prints the
    occupancy values as an ``n_v x n_w`` table and writes a picture of the primitives coloured by H.

    Returns:
        The occupancy values ``H [K]``.
    """
    import matplotlib.pyplot as plt

    from tentarl.figures import plot_occupied_voxels, plot_primitives
    from tentarl.occupancy import TrajectoryOccupancy
    from tentarl.primitives import ROBOT_PRESETS
    from tentarl.scenes import synthetic_room_points

    t0 = time.perf_counter()
    occ = TrajectoryOccupancy.from_preset("turtlebot3")
    t_build = time.perf_counter() - t0
    prims, grid, vc = occ.primitives, occ.grid, occ.classification
    pts, valid = synthetic_room_points(batch=1, seed=seed)
    sigma = grid.voxelize(pts, valid=valid, footprint=ROBOT_PRESETS["turtlebot3"].footprint)
    H = occ(sigma)[0]
    if not quiet:
        print(f"primitives: K={prims.num_trajectories} ({prims.n_v} v x {prims.n_w} w), T={prims.num_samples} samples")
        print(f"grid: {grid}")
        print(f"classification: {vc}  (built in {t_build:.2f} s)")
        print(f"synthetic room (seed {seed}): {int(valid.sum())} sensor points -> {int((sigma > 0).sum())} occupied voxels")
        w = prims.actions[: prims.n_w, 1].tolist()
        print("\noccupancy values H (rows: v ascending, columns: w ascending)")
        print("  v \\ w " + " ".join(f"{x:5.1f}" for x in w))
        for i_v in range(prims.n_v):
            row = H[i_v * prims.n_w : (i_v + 1) * prims.n_w]
            print(f"  {float(prims.actions[i_v * prims.n_w, 0]):5.3f} " + " ".join(f"{float(h):5.2f}" for h in row))
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    plot_occupied_voxels(grid, sigma[0], ax=ax)
    plot_primitives(prims, values=H, ax=ax, highlight=int(H.argmin()))
    ax.set_xlim(grid.lower[0], grid.upper[0])
    ax.set_ylim(grid.lower[1], grid.upper[1])
    ax.set_title(f"tentarl demo: occupancy values of the Turtlebot3 primitives (seed {seed})")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    if not quiet:
        print(f"\nwrote {out}")
    return H


def demo(argv: list[str] | None = None) -> None:
    """``tentarl-demo [--seed N] [--out FILE]``: the occupancy-value demo of :func:`run_demo`."""
    parser = argparse.ArgumentParser(prog="tentarl-demo", description=run_demo.__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of the synthetic room")
    parser.add_argument("--out", default="tentarl-demo.png", help="picture to write")
    args = parser.parse_args(argv)
    run_demo(seed=args.seed, out=args.out)


if __name__ == "__main__":
    demo()
