"""Pictures of typical failures: the worlds of a suite run where a policy failed, replayed and drawn.

:func:`failure_gallery` reads the ``suite.json`` a ``tentarl-eval suite=...`` run wrote, picks per
family the first world (in suite order) with a pedestrian failure, a static failure and a
timeout, replays that world with the same seed (world ``k`` of a suite is seeded with
``seed + k``, and the policy acts greedily, so the replay is the evaluated episode), records the
pedestrians and draws the episode: the map, the robot's path (coloured by outcome), the last
seconds of every pedestrian's track and where everybody was when the episode ended.
Command line::

    python -m tentarl.evaluation.failures eval/tentabot_1dcnn_fc-procedural --out docs/img/failures

Examples:
    >>> import tempfile, pathlib
    >>> from tentarl.evaluation.failures import plot_failure
    >>> from tentarl.evaluation.metrics import EpisodeLog
    >>> from tentarl.sim.maps import load_map
    >>> log = EpisodeLog(outcome="failure", causes=("contact", "pedestrian"), steps=2, dt=0.15,
    ...                  path_length=1.0, shortest_path=2.0, positions=((0.0, 0.0), (0.5, 0.0), (1.0, 0.0)),
    ...                  goal=(3.0, 0.0), pedestrian_tracks=(((2.0, 0.0),), ((1.6, 0.0),), ((1.3, 0.0),)))
    >>> plot_failure(load_map("t0s"), log, pathlib.Path(tempfile.mkdtemp()) / "f.png").suffix
    '.png'
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tentarl.evaluation.metrics import EpisodeLog
from tentarl.files import atomic_write_text

__all__ = ["KINDS", "failure_kind", "plot_failure", "failure_gallery", "main"]

#: The kinds of failure a gallery shows, in order.
KINDS = ("pedestrian", "static", "timeout")



#: the suite.json world-row key of each kind
_RATE = {"pedestrian": "pedestrian_rate", "static": "static_failure_rate", "timeout": "timeout_rate"}


def failure_kind(log: EpisodeLog) -> str | None:
    """``"pedestrian"``, ``"static"`` or ``"timeout"`` for a failed episode, ``None`` for a success.

    Examples:
        >>> from tentarl.evaluation.failures import failure_kind
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> failure_kind(EpisodeLog(outcome="failure", causes=("too_close",), steps=3, dt=0.15,
        ...                         path_length=0.1, shortest_path=1.0))
        'static'
    """
    if log.outcome == "timeout":
        return "timeout"
    if log.outcome == "failure":
        return "pedestrian" if "pedestrian" in log.causes else "static"
    return None


def plot_failure(spec: Any, log: EpisodeLog, path: str | Path, *, trail_seconds: float = 3.0,
                 title: str | None = None) -> Path:
    """Draws one episode of ``log`` on map ``spec``: path, pedestrian trails and final positions.

    Args:
        spec: the world's :class:`~tentarl.sim.maps.MapSpec`.
        log: the episode, with ``pedestrian_tracks`` recorded.
        path: the PNG to write.
        trail_seconds: how much of every pedestrian's track to draw before the end (s).
        title: the axes title (default: world, outcome, causes and time).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    from tentarl.evaluation.report import _OUTCOME_COLORS
    from tentarl.render import render_map, save_png

    kind = failure_kind(log) or "success"
    head = title or (f"{spec.name}: {kind}" + (f" ({', '.join(log.causes)})" if log.causes else "")
                     + f" at {log.time:.1f} s")
    ax = render_map(spec, title=head, show_routes=False, show_regions=False)
    xs, ys = [p[0] for p in log.positions], [p[1] for p in log.positions]
    color = _OUTCOME_COLORS[log.outcome]
    ax.plot(xs, ys, "-", color=color, lw=1.4, zorder=6, label="robot")
    ax.plot(xs[:1], ys[:1], "o", color="#1f77b4", ms=5, zorder=7)
    ax.plot(xs[-1:], ys[-1:], "X" if log.outcome != "success" else "o", color=color, ms=8, zorder=8)
    if log.goal is not None:
        ax.plot([log.goal[0]], [log.goal[1]], "*", color="#d62728", ms=12, zorder=7, label="goal")
    tracks = log.pedestrian_tracks
    if tracks:
        keep = max(1, int(round(trail_seconds / log.dt)))
        recent = tracks[-keep:]
        for j in range(len(recent[-1])):
            px = [step[j][0] for step in recent if not math.isnan(step[j][0])]
            py = [step[j][1] for step in recent if not math.isnan(step[j][1])]
            if not px:
                continue
            ax.plot(px, py, "-", color="#9467bd", lw=1.0, alpha=0.8, zorder=5)
            ax.plot(px[-1:], py[-1:], "o", color="#9467bd", ms=6, zorder=6,
                    label="pedestrian (last %.0f s)" % trail_seconds if j == 0 else None)
    ax.legend(fontsize=7, loc="best")
    return save_png(ax, path)


def failure_gallery(
    run_dir: str | Path,
    *,
    out_dir: str | Path,
    policy: str | None = None,
    families: Sequence[str] | None = None,
    maps: Sequence[str] | None = None,
    kinds: Sequence[str] = KINDS,
) -> list[dict[str, Any]]:
    """Pictures of the first failure of each kind per family (or per map) in a suite run.

    Args:
        run_dir: a ``tentarl-eval suite=...`` output folder (``suite.json``, ``config.json``).
        out_dir: where the PNGs and ``failures.md`` go.
        policy: the policy to replay (default: the run's ``policy`` in ``config.json``).
        families: only these families (default: all of the suite's).
        maps: instead of one picture per family and kind, one per map of these (names as in
            the suite's results, e.g. ``m5``; pictures ``<map>_<kind>.png``, ``/`` written ``-``).
        kinds: failure kinds to look for (:data:`KINDS`).

    Returns:
        One dict per picture: family, kind, world, episode, file.

    Raises:
        FileNotFoundError: ``run_dir`` lacks ``suite.json`` or ``config.json`` (named).
        ValueError: an unknown kind or a map the suite run does not hold (named).
    """
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.evaluation.runner import run_episodes
    from tentarl.sim.maps import load_map

    bad = [k for k in kinds if k not in KINDS]
    if bad:
        raise ValueError(f"kinds: unknown {bad}; known: {list(KINDS)}")
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    from tentarl.evaluation.suites import read_suite_results

    for f in (run_dir / "suite.json", run_dir / "config.json"):
        if not f.is_file():
            raise FileNotFoundError(f"{f}: not found (give a tentarl-eval suite=... output folder)")
    suite = read_suite_results(run_dir)
    config = json.loads((run_dir / "config.json").read_text())
    cfg = config.get("config", config)
    source = resolve_policy(policy or cfg["policy"], robot=cfg.get("robot"))
    if cfg.get("subgoal") is not None and source.kind == "planner":
        source.subgoal = cfg["subgoal"]
    seed = int(cfg.get("seed", 0))
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = suite["maps"]
    if maps is not None:
        missing = [m for m in maps if m not in {row["map"] for row in rows}]
        if missing:
            raise ValueError(f"maps: {missing} not in the suite run {run_dir} (its maps: {[r['map'] for r in rows]})")
        units = [(m, lambda row, m=m: row["map"] == m) for m in maps]
    else:
        units = [(f, lambda row, f=f: row["family"] == f) for f in families or sorted({row["family"] for row in rows})]
    made: list[dict[str, Any]] = []
    for unit, selects in units:
        for kind in kinds:
            hit = next(((k, row) for k, row in enumerate(rows) if selects(row) and row.get(_RATE[kind], 0.0) > 1e-9),
                       None)
            if hit is None:
                continue
            k, row = hit
            family = row["family"]
            episodes = int(row["episodes"])
            env = source.make_env(row["map"], num_envs=episodes, seed=seed + k,
                                  max_steps=cfg.get("max_steps") or None)
            try:
                logs = run_episodes(env, source.make_policy(env), map_name=row["map"], record_pedestrians=True)
            finally:
                env.close()
            log = next((e for e in logs if failure_kind(e) == kind), None)
            if log is None:  # pragma: no cover - the replay differs from the evaluation
                raise RuntimeError(f"{row['map']}: the replay (seed {seed + k}) has no {kind} failure; "
                                   "was the suite run with another seed or max_steps?")
            name = f"{unit}_{kind}.png".replace("/", "-")  # a world name holds a slash
            plot_failure(load_map(row["map"]), log, out_dir / name)
            made.append({"family": family, "kind": kind, "world": row["map"], "episode": log.episode, "file": name})
    per = "map" if maps is not None else "family"
    lines = [f"Failures of `{source.name}` on suite `{suite.get('suite')}` (first of each kind per {per})", "",
             "| family | kind | world | episode | picture |", "|---|---|---|---|---|"]
    lines += [f"| {m['family']} | {m['kind']} | `{m['world']}` | {m['episode']} | ![]({m['file']}) |" for m in made]
    atomic_write_text("\n".join(lines) + "\n", out_dir / "failures.md")
    return made


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tentarl.evaluation.failures RUN_DIR --out DIR``; exit code 2 on bad input."""
    parser = argparse.ArgumentParser(prog="python -m tentarl.evaluation.failures",
                                     description="Pictures of the first failure of each kind per family of a suite run.")
    parser.add_argument("run_dir", help="a tentarl-eval suite=... output folder")
    parser.add_argument("--out", required=True, help="folder for the PNGs and failures.md")
    parser.add_argument("--policy", default=None, help="policy to replay (default: the run's)")
    parser.add_argument("--families", nargs="+", default=None)
    parser.add_argument("--maps", nargs="+", default=None, help="one picture per map of these (e.g. m5)")
    parser.add_argument("--kinds", nargs="+", default=list(KINDS))
    args = parser.parse_args(argv)
    try:
        made = failure_gallery(args.run_dir, out_dir=args.out, policy=args.policy, families=args.families,
                               maps=args.maps, kinds=args.kinds)
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for m in made:
        print(f"{m['family']:>9} {m['kind']:>10}  {m['world']}  episode {m['episode']}  -> {Path(args.out) / m['file']}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
