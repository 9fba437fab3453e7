"""Tables, files and figures of an evaluation: text table, CSV/JSON, rate bars, episode plots.

Rows are the dicts of :func:`tentarl.evaluation.metrics.summarize` plus ``"policy"`` and
``"map"``. The bar chart follows the paper's test figure (one group of bars per map, one bar per
policy) with 95% Wilson intervals as error bars, one panel per outcome; the episode plot draws
every episode's path of one map on the map (:mod:`tentarl.render`), coloured by outcome.

Command line, to put several evaluations into one chart::

    python -m tentarl.evaluation.report eval/dwa-seed0/results.csv eval/teb-seed0/results.csv --out rates.png

Examples:
    >>> from tentarl.evaluation.report import format_table
    >>> row = {"policy": "dwa", "map": "m1", "episodes": 10, "success_rate": 0.9, "success_rate_lo": 0.596,
    ...        "success_rate_hi": 0.982, "failure_rate": 0.1, "failure_rate_lo": 0.018,
    ...        "failure_rate_hi": 0.404, "timeout_rate": 0.0, "timeout_rate_lo": 0.0, "timeout_rate_hi": 0.278,
    ...        "time_to_goal": 14.2, "path_length": 6.1, "spl": 0.85, "closest_pedestrian": 0.9,
    ...        "personal_space_time": 2.1, "intimate_space_time": 0.0}
    >>> print(format_table([row]).splitlines()[2][:40])
    dwa     m1   10  0.90 [0.60, 0.98]  0.10
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tentarl.evaluation.metrics import EpisodeLog
from tentarl.files import atomic_write_json, atomic_write_text

__all__ = ["COLUMNS", "format_table", "markdown_table", "write_csv", "read_csv", "write_json", "plot_rates",
           "plot_episodes", "plot_episode_grid", "load_episode_logs", "main"]

#: CSV columns, in order
COLUMNS = (
    "policy", "map", "episodes",
    "success_rate", "success_rate_lo", "success_rate_hi",
    "failure_rate", "failure_rate_lo", "failure_rate_hi",
    "timeout_rate", "timeout_rate_lo", "timeout_rate_hi",
    "contact_rate", "too_close_rate", "pedestrian_rate", "walked_into_rate", "from_behind_rate",
    "time_to_goal", "time_to_goal_std", "path_length", "path_length_std", "spl",
    "closest_pedestrian", "min_closest_pedestrian", "personal_space_time", "intimate_space_time",
)

_OUTCOME_COLORS = {"success": "#2ca02c", "failure": "#d62728", "timeout": "#ff7f0e"}


def _num(x: Any, fmt: str = "{:.2f}") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return fmt.format(x)


def _rate(row: Mapping[str, Any], name: str) -> str:
    return f"{_num(row[f'{name}_rate'])} [{_num(row[f'{name}_rate_lo'])}, {_num(row[f'{name}_rate_hi'])}]"


_HEADER = ("policy", "map", "n", "success [95% CI]", "failure [95% CI]", "timeout [95% CI]", "time (s)",
           "path (m)", "SPL", "closest ped (m)", "personal (s)", "intimate (s)")


def _cells(row: Mapping[str, Any]) -> list[str]:
    return [str(row["policy"]), str(row["map"]), str(row["episodes"]), _rate(row, "success"), _rate(row, "failure"),
            _rate(row, "timeout"), _num(row["time_to_goal"], "{:.1f}"), _num(row["path_length"], "{:.1f}"),
            _num(row["spl"]), _num(row["closest_pedestrian"]), _num(row["personal_space_time"], "{:.1f}"),
            _num(row["intimate_space_time"], "{:.1f}")]


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """A fixed-width text table of evaluation rows (the one ``tentarl-eval`` prints).

    Time to goal and path length are means over successful episodes; closest pedestrian is the
    mean of the per-episode minimum distance; personal/intimate are seconds per episode.
    """
    table = [list(_HEADER)] + [_cells(r) for r in rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(_HEADER))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def markdown_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The same table in Markdown (for docs/evaluation.md).

    Examples:
        >>> from tentarl.evaluation.report import markdown_table
        >>> markdown_table([]).splitlines()[1].count("|")
        13
    """
    lines = ["| " + " | ".join(_HEADER) + " |", "|" + "---|" * len(_HEADER)]
    lines += ["| " + " | ".join(_cells(r)) + " |" for r in rows]
    return "\n".join(lines)


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Writes the rows with :data:`COLUMNS` (NaN as empty cells); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO(newline="")
    w = csv.DictWriter(buffer, fieldnames=list(COLUMNS), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k)) for k in COLUMNS})
    return atomic_write_text(buffer.getvalue(), path)


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Reads rows written by :func:`write_csv` (numbers as floats, empty cells as NaN).

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.evaluation.report import read_csv, write_csv
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
        >>> _ = write_csv([{"policy": "dwa", "map": "m1", "episodes": 2, "spl": float("nan")}], p)
        >>> r = read_csv(p)[0]
        >>> r["policy"], r["episodes"], r["spl"]
        ('dwa', 2, nan)
    """
    if not Path(path).is_file():
        raise ValueError(f"results file {str(path)!r} does not exist")
    out = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            row: dict[str, Any] = {}
            for k, v in r.items():
                if k in ("policy", "map"):
                    row[k] = v
                elif k == "episodes":
                    row[k] = int(v)
                else:
                    row[k] = float(v) if v not in ("", None) else math.nan
            for old, new in _LEGACY_OUTCOMES.items():  # results written before the outcome keys
                for suffix in ("_rate", "_rate_lo", "_rate_hi"):
                    if old + suffix in row and new + suffix not in row:
                        row[new + suffix] = row.pop(old + suffix)
            out.append(row)
    return out


#: outcome names of files written before the env's outcome keys ("collision" was any failure)
_LEGACY_OUTCOMES = {"collision": "failure"}


def load_episode_logs(path: str | Path) -> dict[str, list[EpisodeLog]]:
    """Reads the ``episodes.json`` of a ``tentarl-eval`` run back into :class:`EpisodeLog` lists per map.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> from tentarl.evaluation.report import load_episode_logs, write_json
        >>> log = EpisodeLog(outcome="success", steps=1, dt=0.15, path_length=0.1, shortest_path=0.1,
        ...                  pedestrian_distance=(float("inf"),), map="t0s", positions=((0.0, 0.0), (0.1, 0.0)))
        >>> p = write_json({"t0s": [log.to_dict()]}, pathlib.Path(tempfile.mkdtemp()) / "episodes.json")
        >>> load_episode_logs(p)["t0s"][0] == log
        True
    """
    if not Path(path).is_file():
        raise ValueError(f"episodes file {str(path)!r} does not exist")
    data = json.loads(Path(path).read_text())
    out: dict[str, list[EpisodeLog]] = {}
    for name, episodes in data.items():
        out[name] = [EpisodeLog(
            outcome=_LEGACY_OUTCOMES.get(e["outcome"], e["outcome"]), causes=tuple(e.get("causes", ())), steps=e["steps"], dt=e["dt"], path_length=e["path_length"],
            shortest_path=e["shortest_path"], map=e.get("map", name), episode=e.get("episode", 0),
            pedestrian_distance=tuple(math.inf if d is None else d for d in e.get("pedestrian_distance", [])),
            positions=tuple(tuple(p) for p in e.get("positions", [])),
            goal=tuple(e["goal"]) if e.get("goal") is not None else None,
            pedestrian_closing=tuple(e["pedestrian_closing"]) if e.get("pedestrian_closing") is not None else None,
            pedestrian_bearing=e.get("pedestrian_bearing"),
        ) for e in episodes]
    return out


def write_json(data: Any, path: str | Path) -> Path:
    """Writes ``data`` as JSON (NaN and inf as null), atomically; returns the path."""
    return atomic_write_json(data, path)


def plot_rates(rows: Sequence[Mapping[str, Any]], path: str | Path, *, title: str | None = None) -> Path:
    """Bar chart of success / failure / timeout rates per map and policy with 95% Wilson bars.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.evaluation.report import plot_rates
        >>> rows = [{"policy": p, "map": m, "success_rate": 0.5, "success_rate_lo": 0.2, "success_rate_hi": 0.8,
        ...          "failure_rate": 0.5, "failure_rate_lo": 0.2, "failure_rate_hi": 0.8,
        ...          "timeout_rate": 0.0, "timeout_rate_lo": 0.0, "timeout_rate_hi": 0.3}
        ...         for p in ("dwa", "teb") for m in ("m1", "m2")]
        >>> plot_rates(rows, pathlib.Path(tempfile.mkdtemp()) / "rates.png").stat().st_size > 5000
        True
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    maps = list(dict.fromkeys(r["map"] for r in rows))
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    by = {(r["policy"], r["map"]): r for r in rows}
    fig = Figure(figsize=(min(14.0, max(6.0, 1.1 * len(maps) * max(1, len(policies)) ** 0.5 + 2)), 7.5), dpi=110)
    FigureCanvasAgg(fig)
    width = 0.8 / max(len(policies), 1)
    x = np.arange(len(maps))
    for k, outcome in enumerate(("success", "failure", "timeout")):
        ax = fig.add_subplot(3, 1, k + 1)
        for j, pol in enumerate(policies):
            vals, lo, hi = [], [], []
            for m in maps:
                r = by.get((pol, m))
                v = r[f"{outcome}_rate"] if r else math.nan
                vals.append(v)
                lo.append(max(v - r[f"{outcome}_rate_lo"], 0.0) if r else 0.0)
                hi.append(max(r[f"{outcome}_rate_hi"] - v, 0.0) if r else 0.0)
            ax.bar(x + (j - (len(policies) - 1) / 2) * width, vals, width, yerr=[lo, hi], capsize=2,
                   label=pol, error_kw={"elinewidth": 0.8})
        ax.set_ylim(0, 1.05)
        ax.set_ylabel(f"{outcome} rate")
        ax.set_xticks(x)
        ax.set_xticklabels(maps if k == 2 else [""] * len(maps))
        ax.grid(axis="y", alpha=0.3)
        if k == 2:  # timeouts are usually rare: room for the legend
            ax.legend(fontsize=8, ncol=min(len(policies), 3), loc="upper right")
        if k == 0:
            n = sorted({int(r.get("episodes", 0)) for r in rows if r.get("episodes")})
            ax.set_title(title or f"outcomes per map ({'/'.join(map(str, n))} episodes; 95% Wilson intervals)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def _episode_view(spec: Any, logs: Sequence[EpisodeLog]):
    from tentarl.render import scenario_view

    try:
        view = scenario_view(spec)
    except (ValueError, IndexError):
        return None
    xs = [p[0] for e in logs for p in e.positions]
    ys = [p[1] for e in logs for p in e.positions]
    if xs:  # widen the view to every driven path
        (x0, x1), (y0, y1) = view
        view = ((min(x0, min(xs) - 0.5), max(x1, max(xs) + 0.5)), (min(y0, min(ys) - 0.5), max(y1, max(ys) + 0.5)))
    return view


def _draw_episodes(ax: Any, logs: Sequence[EpisodeLog], *, legend: bool = True) -> dict[str, int]:
    counts = {o: sum(e.outcome == o for e in logs) for o in _OUTCOME_COLORS}
    for e in logs:
        if not e.positions:
            continue
        px = [p[0] for p in e.positions]
        py = [p[1] for p in e.positions]
        color = _OUTCOME_COLORS[e.outcome]
        ax.plot(px, py, "-", color=color, lw=1.0, alpha=0.75, zorder=6)
        ax.plot(px[-1:], py[-1:], "x" if e.outcome != "success" else "o", color=color, ms=4, zorder=7)
    if legend:
        handles = [ax.plot([], [], "-", color=c, label=f"{o} ({counts[o]})")[0] for o, c in _OUTCOME_COLORS.items()]
        ax.legend(handles=handles, fontsize=7, loc="best")
    return counts


def plot_episodes(spec: Any, logs: Sequence[EpisodeLog], path: str | Path, *, title: str | None = None) -> Path:
    """Top-down plot of every episode's path on map ``spec``, coloured by outcome.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> from tentarl.evaluation.report import plot_episodes
        >>> from tentarl.sim.maps import load_map
        >>> log = EpisodeLog(outcome="success", steps=2, dt=0.15, path_length=1.0, shortest_path=1.0,
        ...                  positions=((0.0, 0.0), (0.5, 0.0), (1.0, 0.0)), goal=(1.0, 0.0))
        >>> plot_episodes(load_map("t0s"), [log], pathlib.Path(tempfile.mkdtemp()) / "t0s.png").suffix
        '.png'
    """
    from tentarl.render import render_map, save_png

    counts = {o: sum(e.outcome == o for e in logs) for o in _OUTCOME_COLORS}
    head = title or f"{spec.name}: " + ", ".join(f"{k} {v}" for k, v in counts.items())
    ax = render_map(spec, view=_episode_view(spec, logs), title=head, show_routes=True)
    _draw_episodes(ax, logs)
    return save_png(ax, path)


def plot_episode_grid(
    specs: Sequence[Any],
    logs: Mapping[str, Mapping[str, Sequence[EpisodeLog]]],
    path: str | Path,
    *,
    panel_size: float = 2.6,
) -> Path:
    """One panel per (policy, map): rows are the policies of ``logs[policy][map_name]``, columns the maps.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> from tentarl.evaluation.report import plot_episode_grid
        >>> from tentarl.sim.maps import load_map
        >>> log = EpisodeLog(outcome="timeout", steps=1, dt=0.15, path_length=0.1, shortest_path=1.0,
        ...                  positions=((0.0, 0.0), (0.1, 0.0)))
        >>> p = plot_episode_grid([load_map("t0s")], {"dwa": {"t0s": [log]}}, pathlib.Path(tempfile.mkdtemp()) / "g.png")
        >>> p.stat().st_size > 5000
        True
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from tentarl.render import render_map

    policies = list(logs)
    fig = Figure(figsize=(panel_size * len(specs), panel_size * len(policies) + 0.3), dpi=100)
    FigureCanvasAgg(fig)
    for i, pol in enumerate(policies):
        for j, spec in enumerate(specs):
            ax = fig.add_subplot(len(policies), len(specs), i * len(specs) + j + 1)
            episodes = logs[pol].get(spec.name, [])
            counts = {o: sum(e.outcome == o for e in episodes) for o in _OUTCOME_COLORS}
            title = f"{pol}\n{spec.name}: " + "/".join(str(counts[o]) for o in _OUTCOME_COLORS)
            render_map(spec, ax=ax, view=_episode_view(spec, episodes), title=title, show_routes=True)
            _draw_episodes(ax, episodes, legend=False)
            ax.title.set_fontsize(7)
            ax.tick_params(labelsize=5)
    fig.suptitle("paths by outcome: success (green) / failure (red) / timeout (orange)", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tentarl.evaluation.report A.csv B.csv ... --out chart.png [--markdown]``."""
    parser = argparse.ArgumentParser(prog="python -m tentarl.evaluation.report",
                                     description="Merge tentarl-eval results.csv files into one chart/table.")
    parser.add_argument("csv", nargs="+")
    parser.add_argument("--out", default=None, help="bar chart PNG to write")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args(argv)
    rows = [r for p in args.csv for r in read_csv(p)]
    print(markdown_table(rows) if args.markdown else format_table(rows))
    if args.out:
        print(f"wrote {plot_rates(rows, args.out)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
