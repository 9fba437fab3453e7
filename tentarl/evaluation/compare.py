"""Several policies side by side on one suite: per-family IQM and 95% intervals, one column each.

Each policy is given as ``NAME=FOLDER[,FOLDER...]``: its ``tentarl-eval suite=...`` folders, one
per training seed (a planner has one). Every policy's column is
:func:`tentarl.evaluation.aggregate.aggregate_runs` over its folders (IQM over seeds x worlds,
stratified bootstrap 95% interval; with one folder the interval reflects the worlds only), so
the table compares policies on the same worlds with the same statistics (a policy with one
folder gets an interval over the family's worlds instead, as ``aggregate_scores`` says; the
column header gives the number of runs). The last row is the mean of the family IQMs; before
it, where the suite has any, the same mean over the dynamic families (those of
:data:`tentarl.sim.worlds.FAMILIES` marked ``dynamic``: walkers on the route), the figure the
issue's "ahead of the best classical planner on the dynamic families" is read from. Command line::

    python -m tentarl.evaluation.compare \\
        tentabot_1dcnn_fc=eval/t1-seed0,eval/t1-seed1,eval/t1-seed2 dwa=eval/dwa \\
        --metric success_rate --out eval/compare --plot

writes ``compare.md``, ``compare.json`` and with ``--plot`` ``compare.png`` (grouped bars with
the intervals). ``--by-difficulty`` splits every family by the difficulty of its generated
worlds (rows ``corridor @0.75``; the plot then draws one panel per family, the metric against
the difficulty): where along the difficulty axis each policy breaks.

Examples:
    >>> import json, tempfile, pathlib
    >>> from tentarl.evaluation.compare import compare_policies, markdown
    >>> with tempfile.TemporaryDirectory() as d:
    ...     runs = {}
    ...     for name, s in (("a", 0.9), ("b", 0.5)):
    ...         p = pathlib.Path(d) / name; p.mkdir()
    ...         rows = [{"map": f"corridor/{1000000 + i}", "family": "corridor", "success_rate": s} for i in range(4)]
    ...         _ = (p / "suite.json").write_text(json.dumps({"suite": "procedural", "policy": name, "maps": rows}))
    ...         runs[name] = [p]
    ...     table = compare_policies(runs, metric="success_rate")
    >>> print(markdown(table).splitlines()[2])
    | corridor | 0.90 [0.90, 0.90] | 0.50 [0.50, 0.50] |
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tentarl.evaluation.aggregate import aggregate_runs, row_label
from tentarl.files import atomic_write_text

__all__ = ["compare_policies", "markdown", "plot", "plot_by_difficulty", "parse_policy_args", "main"]


def compare_policies(runs: Mapping[str, Sequence[str | Path]], *, metric: str = "success_rate", reps: int = 2000,
                     seed: int = 0, families: Sequence[str] | None = None,
                     by_difficulty: bool = False) -> dict[str, Any]:
    """Per-family IQM and interval of ``metric`` for each policy of ``runs`` (name -> its folders).

    ``families`` keeps only these families (each folder must have them): a planner measured on
    part of a suite (``tentarl-eval ... families=[...]``) is then compared with the policies
    measured on all of it, on the same worlds, and a policy's seeds may mix full and partial
    evaluations. With ``by_difficulty`` a row is a family at one
    difficulty of its generated worlds, labelled ``"corridor @0.75"``
    (:func:`~tentarl.evaluation.aggregate.aggregate_runs` with ``by_difficulty``).

    Returns:
        ``{"metric", "families": [...], "family_of": {row label: family}, "policies": [...],
        "cells": {policy: {label: row}}, "runs": {policy: number of folders}}``; a row has
        ``iqm``, ``iqm_lo``, ``iqm_hi`` and ``mean`` (and ``difficulty`` with ``by_difficulty``).

    Raises:
        ValueError: no policies, policies on different suites or worlds, a policy without one
            of ``families``, or what :func:`~tentarl.evaluation.aggregate.aggregate_runs`
            refuses (naming the folder).
    """
    if not runs:
        raise ValueError("compare: give at least one policy as NAME=FOLDER[,FOLDER...]")
    cells: dict[str, dict[str, dict[str, Any]]] = {}
    keep = None if families is None else list(families)
    order: list[str] = []  # the row labels in order of first appearance
    family_of: dict[str, str] = {}
    worlds: dict[str, list[tuple[str, int]]] = {}
    for name, folders in runs.items():
        try:
            rows = aggregate_runs(list(folders), metrics=[metric], reps=reps, seed=seed,
                                  by_difficulty=by_difficulty, families=keep)
        except ValueError as e:
            raise ValueError(f"compare: {name!r}: {e}") from e
        labels = [row_label(r) for r in rows]
        cells[name] = dict(zip(labels, rows))
        worlds[name] = [(label, r["tasks"]) for label, r in zip(labels, rows)]
        for label, r in zip(labels, rows):
            family_of[label] = r["family"]
            if label not in order:
                order.append(label)
    first = next(iter(worlds))
    for name, w in worlds.items():
        if w != worlds[first]:
            raise ValueError(f"compare: {name!r} was evaluated on other families or worlds than {first!r}: {w} vs {worlds[first]}")
    from tentarl.sim.worlds import FAMILIES

    dynamic = [f for f in order if family_of[f] in FAMILIES and FAMILIES[family_of[f]].dynamic]
    return {"metric": metric, "families": order, "family_of": family_of, "dynamic_families": dynamic,
            "policies": list(runs),
            "cells": cells, "runs": {name: len(folders) for name, folders in runs.items()}}


def markdown(table: Mapping[str, Any]) -> str:
    """The comparison as a markdown table: a row per family (IQM [95% CI]) and the means of the IQMs.

    The means: over the dynamic families (a row only where the table has static ones too) and over all.
    """
    policies = table["policies"]
    head = "| family | " + " | ".join(f"{p} ({table['runs'][p]} run{'s' if table['runs'][p] > 1 else ''})"
                                     for p in policies) + " |"
    lines = [head, "|---" * (1 + len(policies)) + "|"]
    for fam in table["families"]:
        cells = [table["cells"][p][fam] for p in policies]
        lines.append(f"| {fam} | " + " | ".join(f"{c['iqm']:.2f} [{c['iqm_lo']:.2f}, {c['iqm_hi']:.2f}]" for c in cells) + " |")
    def mean_row(label: str, families: Sequence[str]) -> str:
        means = [sum(table["cells"][p][f]["iqm"] for f in families) / len(families) for p in policies]
        return f"| {label} | " + " | ".join(f"{m:.2f}" for m in means) + " |"

    dynamic = table.get("dynamic_families", [])
    if dynamic and list(dynamic) != list(table["families"]):  # else it is the last row again
        names = dict.fromkeys(table.get("family_of", {}).get(f, f) for f in dynamic)  # families, not their rows
        lines.append(mean_row(f"mean of IQMs, dynamic ({', '.join(names)})", dynamic))
    lines.append(mean_row("mean of IQMs", table["families"]))
    return "\n".join(lines)


def plot(table: Mapping[str, Any], path: str | Path) -> Path:
    """Grouped bars (one group per family, one bar per policy) with the 95% intervals; returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fams, policies = table["families"], table["policies"]
    x = np.arange(len(fams))
    width = 0.8 / len(policies)
    fig, ax = plt.subplots(figsize=(min(16.0, max(7.0, 4.0 + 0.25 * len(fams) * len(policies))), 4.2))
    # the default cycle repeats after 10 colours: beyond that each policy gets its own from tab20
    colors = plt.get_cmap("tab10" if len(policies) <= 10 else "tab20").colors
    for k, p in enumerate(policies):
        c = [table["cells"][p][f] for f in fams]
        iqm = np.array([r["iqm"] for r in c])
        err = np.clip(np.array([[r["iqm"] - r["iqm_lo"] for r in c], [r["iqm_hi"] - r["iqm"] for r in c]]), 0, None)
        ax.bar(x + (k - (len(policies) - 1) / 2) * width, iqm, width, yerr=err, capsize=2, label=p,
               color=colors[k % len(colors)])
    ax.set_xticks(x, fams)
    ax.set_ylabel(f"{table['metric']} (IQM, 95% CI)")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the bars, never over them
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_by_difficulty(table: Mapping[str, Any], path: str | Path) -> Path:
    """One panel per family of a ``by_difficulty`` table: each policy's IQM against the
    difficulty, its 95% interval shaded; returns ``path``.

    Raises:
        ValueError: a table made without ``by_difficulty``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    any_cell = next(iter(next(iter(table["cells"].values())).values()), {})
    if "difficulty" not in any_cell:
        raise ValueError("compare: plot_by_difficulty needs a table made with by_difficulty=True")
    families = list(dict.fromkeys(table["family_of"][label] for label in table["families"]))
    cols = min(4, len(families))
    rows = -(-len(families) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), sharey=True, squeeze=False)
    colors = plt.get_cmap("tab10" if len(table["policies"]) <= 10 else "tab20").colors
    for ax, fam in zip(axes.flat, families):
        labels = [lab for lab in table["families"] if table["family_of"][lab] == fam]
        for k, p in enumerate(table["policies"]):
            c = [table["cells"][p][lab] for lab in labels]
            x = [r["difficulty"] for r in c]
            ax.plot(x, [r["iqm"] for r in c], marker="o", ms=3, color=colors[k % len(colors)], label=p)
            ax.fill_between(x, [r["iqm_lo"] for r in c], [r["iqm_hi"] for r in c], color=colors[k % len(colors)],
                            alpha=0.15, lw=0)
        ax.set_title(fam, fontsize=10)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("difficulty", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(families):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"{table['metric']} (IQM)", fontsize=8)
    handles, names = axes.flat[0].get_legend_handles_labels()
    if len(families) < rows * cols:  # in the first empty panel
        axes.flat[len(families)].legend(handles, names, fontsize=8, loc="center")
        fig.tight_layout()
    else:  # below the panels
        fig.legend(handles, names, fontsize=8, loc="lower center", ncol=min(len(names), 4))
        fig.tight_layout(rect=(0, 0.08, 1, 1))
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def parse_policy_args(items: Sequence[str]) -> dict[str, list[str]]:
    """``["name=f1,f2", ...]`` -> ``{"name": ["f1", "f2"]}``.

    Raises:
        ValueError: an item without ``=``, an empty name or folder list, a name given twice.
    """
    runs: dict[str, list[str]] = {}
    for item in items:
        name, sep, folders = item.partition("=")
        parts = [f for f in folders.split(",") if f]
        if not sep or not name or not parts:
            raise ValueError(f"compare: expected NAME=FOLDER[,FOLDER...], got {item!r}")
        if name in runs:
            raise ValueError(f"compare: policy {name!r} given twice")
        runs[name] = parts
    return runs


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tentarl.evaluation.compare NAME=FOLDER[,FOLDER...]... [--metric M] [--families F,G] [--out DIR] [--plot]``; exit 2 on bad input."""
    parser = argparse.ArgumentParser(prog="python -m tentarl.evaluation.compare",
                                     description="Policies side by side on one suite (per-family IQM, 95% CI).")
    parser.add_argument("policies", nargs="+", help="NAME=FOLDER[,FOLDER...] (one eval folder per training seed)")
    parser.add_argument("--metric", default="success_rate")
    parser.add_argument("--reps", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--families", default=None,
                        help="comma-separated families to keep (e.g. corridor,office,crowd; default: all)")
    parser.add_argument("--out", default=None, help="folder for compare.md, compare.json (and compare.png)")
    parser.add_argument("--plot", action="store_true", help="also draw compare.png (needs --out)")
    parser.add_argument("--by-difficulty", action="store_true",
                        help="a row per family and difficulty of the generated worlds; --plot draws a panel per family")
    args = parser.parse_args(argv)
    try:
        if args.plot and not args.out:
            raise ValueError("compare: --plot needs --out")
        families = None if args.families is None else [f for f in args.families.split(",") if f]
        if families is not None and not families:
            raise ValueError(f"compare: --families names no family: {args.families!r}")
        table = compare_policies(parse_policy_args(args.policies), metric=args.metric, reps=args.reps, seed=args.seed,
                                 families=families, by_difficulty=args.by_difficulty)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)  # the messages name their source (compare:, aggregate:, a folder)
        return 2
    text = markdown(table)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(text + "\n", out / "compare.md")
        atomic_write_text(json.dumps(table, indent=1), out / "compare.json")
        if args.plot:
            (plot_by_difficulty if args.by_difficulty else plot)(table, out / "compare.png")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
