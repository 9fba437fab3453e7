"""Aggregation over training seeds: interquartile mean and stratified bootstrap 95% intervals.

As in Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice" (the ``rliable``
library's ``get_interval_estimates`` with its default percentile bootstrap): a score matrix
``[runs, tasks]`` (runs: training seeds; tasks: the worlds of a family) is summarised by the
interquartile mean (IQM, the mean of all ``runs x tasks`` scores after cutting the lowest and
highest 25%, ``scipy.stats.trim_mean(x, 0.25)`` as ``rliable``), and
its 95% interval comes from the stratified bootstrap: each replicate resamples, for every task
on its own, the runs with replacement. ``rliable`` itself pulls ``arch``, ``pandas`` and
``seaborn``; this module does the same computation in numpy (one vectorised gather for all
replicates).

:func:`aggregate_runs` reads the ``suite.json`` files that ``tentarl-eval suite=...`` writes
(one folder per training seed of one policy) and returns one row per family and metric.
Command line::

    python -m tentarl.evaluation.aggregate eval/seed0 eval/seed1 eval/seed2 --out eval/aggregate

Examples:
    >>> import numpy as np
    >>> from tentarl.evaluation.aggregate import iqm, stratified_bootstrap_ci
    >>> scores = np.array([[1.0, 0.8, 0.9], [0.6, 0.7, 1.0], [0.9, 0.9, 0.2]])   # 3 seeds x 3 worlds
    >>> round(iqm(scores), 4)      # 9 scores, 2 cut at each end: mean of 0.7, 0.8, 0.9, 0.9, 0.9
    0.84
    >>> lo, hi = stratified_bootstrap_ci(scores, iqm, reps=2000, seed=0)
    >>> bool(lo <= iqm(scores) <= hi), bool(hi - lo > 0)
    (True, True)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tentarl.evaluation.suites import world_difficulty
from tentarl.files import atomic_write_text

__all__ = ["iqm", "stratified_bootstrap_ci", "aggregate_scores", "aggregate_runs", "row_label", "main", "METRICS"]

#: Per-map metrics aggregated by default (higher is better for success and SPL).
METRICS = ("success_rate", "pedestrian_rate", "static_failure_rate", "timeout_rate", "spl")


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all entries: ``scipy.stats.trim_mean(x, 0.25)`` over the flattened
    scores (the mean after cutting the lowest and highest 25%), as ``rliable.metrics.aggregate_iqm``.

    Examples:
        >>> from tentarl.evaluation.aggregate import iqm
        >>> iqm([0.0, 1.0, 2.0, 3.0, 100.0])     # drops 0 and 100
        2.0
    """
    from scipy.stats import trim_mean

    x = np.asarray(scores, dtype=float).reshape(-1)
    if x.size == 0:
        raise ValueError("iqm: no scores")
    return float(trim_mean(x, 0.25))


def _iqm_rows(x: np.ndarray) -> np.ndarray:
    """IQM of each row of ``x`` [B, M] (the same cut as ``trim_mean``)."""
    m = x.shape[1]
    cut = int(0.25 * m)
    s = np.sort(x, axis=1)
    return s[:, cut:m - cut].mean(axis=1)


def stratified_bootstrap_ci(scores: np.ndarray, statistic: Callable[[np.ndarray], float] = iqm, *,
                            reps: int = 2000, confidence: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile interval of ``statistic`` under the stratified bootstrap of ``scores`` [runs, tasks].

    Each replicate draws, independently for every task (column), ``runs`` row indices with
    replacement. For :func:`iqm` all replicates are computed in one vectorised pass.

    Args:
        scores: ``[runs, tasks]`` (a 1-D array is one task).
        statistic: Function of a ``[runs, tasks]`` array (default: :func:`iqm`).
        reps: Bootstrap replicates.
        confidence: Interval coverage.
        seed: Seed of the resampling.

    Returns:
        ``(lo, hi)``.
    """
    x = np.asarray(scores, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.size == 0:
        raise ValueError(f"scores: expected a non-empty [runs, tasks] array, got shape {x.shape}")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    runs, tasks = x.shape
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, runs, size=(reps, runs, tasks))
    samples = np.take_along_axis(np.broadcast_to(x, (reps, runs, tasks)), idx, axis=1)  # [B, runs, tasks]
    if statistic is iqm:
        stats = _iqm_rows(samples.reshape(reps, -1))
    else:
        stats = np.array([statistic(s) for s in samples])
    a = (1 - confidence) / 2 * 100
    lo, hi = np.percentile(stats, [a, 100 - a])
    return float(lo), float(hi)


def aggregate_scores(scores: np.ndarray, *, reps: int = 2000, seed: int = 0) -> dict[str, Any]:
    """IQM, mean and the bootstrap 95% interval of the IQM of ``scores`` [runs, tasks].

    With several runs the interval is the stratified bootstrap over runs (``"interval":
    "runs"``). With one run there is no spread over runs to resample, and that interval would
    have zero width: the tasks are resampled instead (``"interval": "tasks"``, a plain
    bootstrap over the worlds of the family).

    Examples:
        >>> import numpy as np
        >>> from tentarl.evaluation.aggregate import aggregate_scores
        >>> out = aggregate_scores(np.ones((3, 4)))
        >>> out["iqm"], out["iqm_lo"], out["iqm_hi"], out["runs"], out["tasks"], out["interval"]
        (1.0, 1.0, 1.0, 3, 4, 'runs')
        >>> one = aggregate_scores(np.array([[0.0, 1.0, 1.0, 0.6, 0.8, 1.0]]))
        >>> one["interval"], bool(one["iqm_lo"] < one["iqm"] < one["iqm_hi"])
        ('tasks', True)
    """
    x = np.asarray(scores, dtype=float)
    if x.ndim == 1:  # as in stratified_bootstrap_ci: one task
        x = x[:, None]
    by_tasks = x.shape[0] == 1 and x.shape[1] > 1
    lo, hi = stratified_bootstrap_ci(x.T if by_tasks else x, iqm, reps=reps, seed=seed)
    return {"iqm": iqm(x), "iqm_lo": lo, "iqm_hi": hi, "mean": float(x.mean()), "runs": int(x.shape[0]),
            "tasks": int(x.shape[1]), "interval": "tasks" if by_tasks else "runs"}


def _read(folder: str | Path) -> dict[str, Any]:
    from tentarl.evaluation.suites import read_suite_results

    return read_suite_results(folder)


def aggregate_runs(folders: Sequence[str | Path], *, metrics: Sequence[str] = METRICS, reps: int = 2000,
                   seed: int = 0, by_difficulty: bool = False,
                   families: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One row per (family, metric) over the runs in ``folders`` (one ``suite.json`` each, same suite).

    The tasks of a family are its maps; every run must hold the same maps. ``families`` keeps
    only the maps of these families before that check, so that a run evaluated on part of a
    suite (``tentarl-eval ... families=[...]``, or joined by ``tentarl.evaluation.merge``) can
    stand beside runs evaluated on all of it; every run must hold each of them. With
    ``by_difficulty`` a row is one (family, difficulty, metric), over the family's generated
    worlds of that difficulty (read from their names, ``family/seed@d``; other maps are left
    out), and carries ``difficulty``.

    Raises:
        ValueError: a folder without ``suite.json``, runs of different suites or map sets, a
            folder without one of ``families``, an unknown metric (naming it).

    Examples:
        >>> import json, tempfile, pathlib
        >>> from tentarl.evaluation.aggregate import aggregate_runs
        >>> with tempfile.TemporaryDirectory() as d:
        ...     dirs = []
        ...     for k, s in enumerate([0.9, 1.0, 0.8]):
        ...         p = pathlib.Path(d) / f"seed{k}"; p.mkdir()
        ...         rows = [{"map": f"corridor/{1000000 + i}", "family": "corridor", "success_rate": s} for i in range(4)]
        ...         _ = (p / "suite.json").write_text(json.dumps({"suite": "procedural", "policy": "x", "maps": rows}))
        ...         dirs.append(p)
        ...     row = aggregate_runs(dirs, metrics=["success_rate"])[0]
        >>> row["family"], row["metric"], round(row["iqm"], 3), row["runs"], row["tasks"]
        ('corridor', 'success_rate', 0.9, 3, 4)
    """
    if not folders:
        raise ValueError("aggregate: at least one eval folder is needed")
    docs = [_read(f) for f in folders]
    suites = {d.get("suite") for d in docs}
    if len(suites) > 1:
        raise ValueError(f"aggregate: the folders hold different suites {sorted(map(str, suites))}")
    if families is not None:
        keep = set(families)
        for f, d in zip(folders, docs):
            missing = sorted(keep - {r.get("family", "") for r in d["maps"]})
            if missing:
                raise ValueError(f"aggregate: {f} has no results for the families {missing}")
        docs = [{**d, "maps": [r for r in d["maps"] if r.get("family", "") in keep]} for d in docs]
    maps0 = [(r["map"], r.get("family", "")) for r in docs[0]["maps"]]
    for f, d in zip(folders, docs):
        maps = [(r["map"], r.get("family", "")) for r in d["maps"]]
        if sorted(maps) != sorted(maps0):
            raise ValueError(f"aggregate: {f} holds other maps than {folders[0]}")
    for m in metrics:
        if m not in docs[0]["maps"][0]:
            raise ValueError(f"aggregate: unknown metric {m!r} (in suite.json: {sorted(docs[0]['maps'][0])})")
    groups: dict[tuple[str, float | None], list[str]] = {}
    for n, fam in maps0:
        d = world_difficulty(n) if by_difficulty else None
        if d is not None or not by_difficulty:
            groups.setdefault((fam, d), []).append(n)
    if by_difficulty and not groups:
        raise ValueError(f"aggregate: {folders[0]} holds no generated world (family/seed@d) to split by difficulty")
    order = {f: i for i, f in enumerate(dict.fromkeys(fam for _, fam in maps0))}
    rows = []
    for (fam, difficulty), names in sorted(groups.items(), key=lambda kv: (order[kv[0][0]], kv[0][1] or 0.0)):
        where = {"family": fam} if difficulty is None else {"family": fam, "difficulty": difficulty}
        for metric in metrics:
            table = np.array([[next(r[metric] for r in d["maps"] if r["map"] == n) for n in names] for d in docs],
                             dtype=float)
            if np.isnan(table).any():  # e.g. SPL undefined: drop the tasks with a missing score
                table = table[:, ~np.isnan(table).any(axis=0)]
            if table.size == 0:
                continue
            rows.append({"suite": docs[0].get("suite"), "policy": docs[0].get("policy"), **where,
                         "metric": metric, **aggregate_scores(table, reps=reps, seed=seed)})
    return rows


def row_label(row: dict[str, Any]) -> str:
    """A row's name in the tables: its family, with ``@difficulty`` for a ``by_difficulty`` row.

    Examples:
        >>> from tentarl.evaluation.aggregate import row_label
        >>> row_label({"family": "corridor"}), row_label({"family": "corridor", "difficulty": 0.75})
        ('corridor', 'corridor @0.75')
    """
    return row["family"] if "difficulty" not in row else f"{row['family']} @{row['difficulty']:g}"


def _table(rows: list[dict[str, Any]]) -> str:
    lines = ["| family | metric | IQM | 95% CI | mean | runs | worlds |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {row_label(r)} | {r['metric']} | {r['iqm']:.3f} | [{r['iqm_lo']:.3f}, {r['iqm_hi']:.3f}] | "
                     f"{r['mean']:.3f} | {r['runs']} | {r['tasks']} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tentarl.evaluation.aggregate FOLDER... [--out DIR] [--metrics ...]``; exit 2 on bad input."""
    parser = argparse.ArgumentParser(prog="python -m tentarl.evaluation.aggregate",
                                     description="IQM and stratified bootstrap 95% intervals over training seeds.")
    parser.add_argument("folders", nargs="+", help="eval output folders (one suite.json each, one per training seed)")
    parser.add_argument("--metrics", nargs="+", default=list(METRICS))
    parser.add_argument("--reps", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="folder for aggregate.json and aggregate.md")
    parser.add_argument("--by-difficulty", action="store_true",
                        help="one row per family and difficulty of the generated worlds (family/seed@d)")
    args = parser.parse_args(argv)
    try:
        rows = aggregate_runs(args.folders, metrics=args.metrics, reps=args.reps, seed=args.seed,
                              by_difficulty=args.by_difficulty)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)  # the messages name their source (aggregate:, a folder)
        return 2
    text = _table(rows)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(json.dumps(rows, indent=1), out / "aggregate.json")
        atomic_write_text(text + "\n", out / "aggregate.md")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
