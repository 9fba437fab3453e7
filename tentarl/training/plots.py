"""Training curves from a run's ``log.csv``: success / failure / timeout rates, episode return,
frames/s, against wall-clock minutes or frames (PNG via matplotlib); for world-curriculum runs
that log them, each family's success window and (``per_family``) level in a third row.

    python -m tentarl.training.plots RUN_DIR [RUN_DIR ...] --out curves.png [--x frames]

Against frames, runs measured on different machines (or beside other jobs) line up; against
minutes, the curves show what a user waits for.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
from collections.abc import Sequence

from tentarl.training.curriculum import draw_label_level
from tentarl.training.run_folder import LOG_NAME

__all__ = ["read_log", "training_figure", "plot_runs", "X_AXES"]

#: What the curves are drawn against: the log column, its divisor and the axis label.
#: (The divisor: seconds to minutes, frames to millions.)
X_AXES = {"minutes": ("time", 60, "wall-clock minutes"), "frames": ("frames", 1e6, "frames (millions)")}


def read_log(run_dir: str | os.PathLike) -> dict[str, list]:
    """Columns of ``<run_dir>/log.csv`` (numbers as floats, other cells as strings).

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.training.plots import read_log
        >>> d = tempfile.mkdtemp(); _ = pathlib.Path(d, "log.csv").write_text("frames,map\\n10,t0s\\n")
        >>> read_log(d)
        {'frames': [10.0], 'map': ['t0s']}
    """
    path = os.path.join(os.fspath(run_dir), LOG_NAME)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list] = {k: [] for k in (rows[0] if rows else [])}
    for r in rows:
        for k in cols:
            v = r.get(k, "")
            try:
                cols[k].append(float(v))
            except ValueError:
                cols[k].append(v)
    return cols


def _smooth(values: list[float], k: int) -> list[float]:
    out, acc = [], []
    for v in values:
        if isinstance(v, float) and math.isfinite(v):
            acc.append(v)
        acc = acc[-k:]
        out.append(sum(acc) / len(acc) if acc else float("nan"))
    return out


#: The columns every run's log needs for the curves (plus the x axis's, and ``failure_rate`` or,
#: in logs before the outcome keys, ``collision_rate``).
CURVE_COLUMNS = ("success_rate_window", "episode_return", "timeout_rate", "fps")


def missing_columns(cols: dict[str, list], *, x: str = "minutes") -> list[str]:
    """The columns :func:`training_figure` needs that a log (:func:`read_log`) lacks.

    Examples:
        >>> from tentarl.training.plots import missing_columns
        >>> missing_columns({"frames": [], "time": [], "fps": []}, x="frames")
        ['success_rate_window', 'episode_return', 'timeout_rate', 'failure_rate']
    """
    need = [X_AXES[x][0], *CURVE_COLUMNS]
    out = [k for k in need if k not in cols]
    if "failure_rate" not in cols and "collision_rate" not in cols:
        out.append("failure_rate")
    return out


def _family_columns(cols: dict[str, list], prefix: str) -> dict[str, list]:
    return {k[len(prefix):]: v for k, v in cols.items() if k.startswith(prefix)}


def training_figure(run_dirs: Sequence[str], *, labels: Sequence[str] | None = None,
                    target_success: float | None = 0.9, smooth: int = 5, x: str = "minutes"):
    """The curves of the runs as a matplotlib figure: 2 x 2 panels (success, return,
    failure/timeout, frames/s), and a third row (each family's success window, each family's
    level) when a run's log has the per-family columns (``success_window_<family>``,
    ``level_<family>``; colour: the family, line style: the run). A run with one shared level
    shows it in the level panel (its ``level`` column; in logs written before that column, the
    level of each draw of worlds, from the ``map`` column: ``worlds@0.30``).

    Args:
        run_dirs: run folders (``log.csv`` each).
        labels: one legend label per run (default: the folder names).
        target_success: a dashed line on the success panel (``None``: none).
        smooth: moving-average length for the return, failure and frames/s curves.
        x: the horizontal axis, a key of :data:`X_AXES` (``"minutes"`` or ``"frames"``).

    Raises:
        ValueError: an unknown ``x``.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.training.plots import training_figure
        >>> d = tempfile.mkdtemp()
        >>> head = "frames,time,map,success_rate_window,episode_return,failure_rate,timeout_rate,fps"
        >>> _ = pathlib.Path(d, "log.csv").write_text(head + ",success_window_crowd,level_crowd\\n"
        ...                                           "10,60,worlds@0.00,0.5,1.0,0.2,0.3,400,0.4,0.0\\n")
        >>> len(training_figure([d]).axes)
        6
    """
    if x not in X_AXES:
        raise ValueError(f"x must be one of {sorted(X_AXES)}, got {x!r}")
    column, divisor, x_label = X_AXES[x]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(labels) if labels else [os.path.basename(os.path.normpath(d)) for d in run_dirs]
    logs = [read_log(d) for d in run_dirs]
    per_family = any(_family_columns(c, "success_window_") or _family_columns(c, "level_") for c in logs)
    fig, axes = plt.subplots(3 if per_family else 2, 2, figsize=(11, 10.5 if per_family else 7))
    styles = ("-", "--", ":", "-.")
    family_colors: dict[str, str] = {}
    family_labels: dict[str, set[str]] = {}
    for k, (c, lab) in enumerate(zip(logs, labels)):
        xs = [t / divisor for t in c[column]]  # minutes or millions of frames
        (line,) = axes[0, 0].plot(xs, c["success_rate_window"], label=lab)
        col = line.get_color()
        axes[0, 1].plot(xs, _smooth(c["episode_return"], smooth), color=col, label=lab)
        failures = c["failure_rate"] if "failure_rate" in c else c["collision_rate"]  # logs before the outcome keys
        axes[1, 0].plot(xs, _smooth(failures, smooth), color=col, label=f"{lab} failure")
        axes[1, 0].plot(xs, _smooth(c["timeout_rate"], smooth), "--", color=col, label=f"{lab} timeout")
        axes[1, 1].plot(xs, _smooth(c["fps"], smooth), color=col, label=lab)
        for ax, prefix in ((axes[2, 0], "success_window_"), (axes[2, 1], "level_")) if per_family else ():
            families = _family_columns(c, prefix)
            for fam, values in families.items():
                color = family_colors.setdefault(fam, f"C{len(family_colors) % 10}")
                # one legend entry per family (its colour) and, below, one per run (its line style):
                # runs x families entries would cover the panel
                label = fam if fam not in family_labels.setdefault(prefix, set()) else "_nolegend_"
                family_labels[prefix].add(fam)
                ax.plot(xs, values, styles[k % len(styles)], color=color, lw=1.0, label=label, gid=f"{lab} {fam}")
            if families and len(logs) > 1:
                ax.plot([], [], styles[k % len(styles)], color="grey", lw=1.0, label=f"{lab} (line style)")
        maps = c.get("map", [])  # a curriculum step: the map, or the world draw's difficulty (worlds@0.30)
        # one shared level: its log column, or (logs written before it) the level of each draw's label
        shared = c.get("level") or [draw_label_level(m) for m in maps]
        if per_family and not _family_columns(c, "level_") and any(isinstance(v, float) for v in shared):
            axes[2, 1].plot(xs, [v if isinstance(v, float) else float("nan") for v in shared], styles[k % len(styles)],
                            color=col, lw=1.2, drawstyle="steps-post", label=f"{lab} (one level)")
        if _family_columns(c, "level_"):  # per-family levels: the third row shows them, no label per change
            maps = []
        for i in range(1, len(maps)):
            if maps[i] != maps[i - 1]:
                for ax in axes.flat:
                    ax.axvline(xs[i], color="grey", lw=0.6, ls=":")
                axes[0, 0].text(xs[i], 0.02, str(c["map"][i]), fontsize=7, rotation=90)
    if target_success is not None:
        axes[0, 0].axhline(target_success, color="k", lw=0.8, ls="--")
    axes[0, 0].set(title="success rate (last 100 episodes of the stage)", ylim=(0, 1.02))
    axes[0, 1].set(title="episode return")
    axes[1, 0].set(title="failure / timeout rate", ylim=(0, 1.02))
    axes[1, 1].set(title="frames/s incl. updates")
    if per_family:
        axes[2, 0].set(title="success rate per family (its last window of episodes)", ylim=(0, 1.02))
        axes[2, 1].set(title="curriculum level (per family, or a run's one level)", ylim=(-0.02, 1.02))
    for ax in axes.flat:
        ax.set_xlabel(x_label)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_runs(run_dirs: Sequence[str], out: str, *, labels: Sequence[str] | None = None,
              target_success: float | None = 0.9, smooth: int = 5, x: str = "minutes") -> str:
    """Writes :func:`training_figure` of the runs to ``out`` (PNG); returns ``out``."""
    fig = training_figure(run_dirs, labels=labels, target_success=target_success, smooth=smooth, x=x)
    import matplotlib.pyplot as plt  # after training_figure chose the Agg backend
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tentarl.training.plots RUN_DIR... --out PNG``; exit 2 naming a run without a usable log."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+")
    p.add_argument("--out", required=True)
    p.add_argument("--labels", nargs="*")
    p.add_argument("--x", choices=sorted(X_AXES), default="minutes", help="horizontal axis (default: minutes)")
    a = p.parse_args(argv)
    for run in a.runs:
        if not os.path.isfile(os.path.join(run, LOG_NAME)):
            print(f"error: {run}: no {LOG_NAME} (a tentarl-train run folder)", file=sys.stderr)
            return 2
    if a.labels and len(a.labels) != len(a.runs):
        print(f"error: --labels: {len(a.labels)} labels for {len(a.runs)} runs", file=sys.stderr)
        return 2
    for run in a.runs:
        missing = missing_columns(read_log(run), x=a.x)
        if missing:
            print(f"error: {os.path.join(run, LOG_NAME)} has no column {', '.join(missing)}", file=sys.stderr)
            return 2
    print(plot_runs(a.runs, a.out, labels=a.labels, x=a.x))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
