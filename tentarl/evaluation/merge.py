"""One suite result from evaluations of its parts (``tentarl-eval suite=S families=[...]``).

A suite can be split by families across jobs (machines of a cluster, or a slow planner run
family by family): with ``families=`` each map keeps the seed it has in a run of the whole
suite, so the parts' episodes are the ones a whole run would have had. This module joins the
parts' folders into one folder that :mod:`tentarl.evaluation.aggregate` and
:mod:`tentarl.evaluation.compare` read like any other: ``suite.json`` and ``families.md``
(every row of the suite's tables is per map, per family or per family and difficulty, so the
rows of disjoint families are put together, not recomputed), ``results.csv`` and a
``config.json`` that records the parts.

The parts must be of one suite, one policy and the same evaluation settings (seed,
``max_steps``, episodes, environment, planner, subgoal); what does not change an episode
(``output_dir``, ``threads``, ``maps_at_once``, ``plots``, the environment's ``num_threads``)
may differ. Command line::

    python -m tentarl.evaluation.merge eval/teb-dynamic eval/teb-static --out eval/teb

Examples:
    >>> import json, tempfile, pathlib
    >>> from tentarl.evaluation.merge import merge_suite_results
    >>> from tentarl.evaluation.metrics import EpisodeLog
    >>> from tentarl.evaluation.suites import Suite, write_suite_results
    >>> from tentarl.sim.worlds import resolve_world
    >>> ok = EpisodeLog(outcome="success", steps=10, dt=0.15, path_length=5.0, shortest_path=5.0)
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for fam in ("corridor", "crowd"):          # two jobs, one family each
    ...     world = resolve_world(f"{fam}/1000000")
    ...     _ = write_suite_results(Suite("s", "", 1, (world,), (fam,)), {world.name: [ok]}, d / fam, policy="dwa")
    ...     cfg = {"policy": "dwa", "seed": 0, "families": [fam], "output_dir": str(d / fam),
    ...            "suite": {"name": "s", "worlds": {"families": ["corridor", "crowd"]}}}
    ...     _ = (d / fam / "config.json").write_text(json.dumps(cfg))
    >>> doc = merge_suite_results([d / "crowd", d / "corridor"], out=d / "all")
    >>> [r["family"] for r in doc["families"]], doc["missing_families"], doc["without_difficulties"]
    (['corridor', 'crowd'], [], [])
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tentarl.files import atomic_write_text

__all__ = ["merge_suite_results", "main", "IGNORED_SETTINGS"]

#: ``config.json`` keys that may differ between parts: none of them changes an episode.
IGNORED_SETTINGS = ("output_dir", "threads", "maps_at_once", "plots", "families", "env.num_threads")


def _settings(config: Mapping[str, Any]) -> dict[str, Any]:
    """The settings of a part that must agree with the other parts' (flattened one level for ``env``)."""
    flat = {k: v for k, v in config.items() if k != "env"}
    flat.update({f"env.{k}": v for k, v in (config.get("env") or {}).items()})
    return {k: v for k, v in flat.items() if k not in IGNORED_SETTINGS}


def _suite_families(suite: Mapping[str, Any]) -> list[str]:
    """The family labels a suite config lists, in its order (groups, then generated families)."""
    from tentarl.sim.worlds import list_families

    worlds = suite.get("worlds")
    return list(suite.get("groups") or {}) + ([] if worlds is None else list(worlds.get("families") or list_families()))


def merge_suite_results(folders: Sequence[str | Path], *, out: str | Path) -> dict[str, Any]:
    """Join suite results of disjoint families of one suite into ``out``.

    Args:
        folders: ``tentarl-eval suite=S families=[...]`` output folders (``suite.json`` and
            ``config.json`` each).
        out: folder for the joined ``suite.json``, ``families.md``, ``results.csv`` and
            ``config.json`` (``merged_from``: the parts).

    Returns:
        The joined suite document, with ``missing_families``: families the suite lists that no
        part holds (empty when the parts make the whole suite), and ``without_difficulties``:
        parts whose ``suite.json`` has no per-difficulty rows (written before they existed; the
        joined ``difficulties`` then cover the other parts only).

    Raises:
        ValueError: fewer than two folders, a folder without ``suite.json`` or ``config.json``,
            parts of different suites or policies, a setting that differs (named, with both
            values), a family or map in two parts.
    """
    from tentarl.evaluation.report import write_csv
    from tentarl.evaluation.suites import read_suite_results, write_suite_doc

    if len(folders) < 2:
        raise ValueError(f"merge: at least two folders are needed, got {len(folders)}")
    docs, configs = [], []
    for f in folders:
        doc = read_suite_results(f)
        for key, name in (("maps", "map"), ("families", "family")):
            if any(not isinstance(r, dict) or name not in r for r in doc.get(key) or []):
                raise ValueError(f"{f}: suite.json has a {key} row without {name!r}")
        docs.append(doc)
        path = Path(f) / "config.json"
        if not path.is_file():
            raise ValueError(f"{f}: no config.json (the settings of a tentarl-eval run)")
        try:
            configs.append(json.loads(path.read_text()))
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: not valid JSON: {e}") from None
    first = folders[0]
    for f, d, c in zip(folders[1:], docs[1:], configs[1:]):
        for key in ("suite", "policy"):
            if d.get(key) != docs[0].get(key):
                raise ValueError(f"merge: {f} holds {key} {d.get(key)!r}, {first} {docs[0].get(key)!r}")
        a, b = _settings(configs[0]), _settings(c)
        for key in sorted(set(a) | set(b)):
            if a.get(key) != b.get(key):
                raise ValueError(f"merge: setting {key!r} differs: {b.get(key)!r} in {f}, "
                                 f"{a.get(key)!r} in {first}")
    seen_fam: dict[str, str | Path] = {}
    seen_map: dict[str, str | Path] = {}
    for f, d in zip(folders, docs):
        for row in d.get("families") or []:
            if row["family"] in seen_fam:
                raise ValueError(f"merge: family {row['family']!r} is in both {seen_fam[row['family']]} and {f}")
            seen_fam[row["family"]] = f
        for row in d["maps"]:
            if row["map"] in seen_map:
                raise ValueError(f"merge: map {row['map']!r} is in both {seen_map[row['map']]} and {f}")
            seen_map[row["map"]] = f
    listed = _suite_families(configs[0].get("suite") or {})
    order = {fam: i for i, fam in enumerate(listed + [fam for fam in seen_fam if fam not in listed])}

    def rows(key: str) -> list[dict[str, Any]]:
        together = [r for d in docs for r in d.get(key) or []]
        return sorted(together, key=lambda r: order.get(r.get("family", ""), len(order)))  # stable: keeps map order

    doc = {"suite": docs[0]["suite"], "policy": docs[0]["policy"], "maps": rows("maps"),
           "families": rows("families"), "difficulties": rows("difficulties")}
    out_dir = Path(out)
    write_suite_doc(doc, out_dir)
    write_csv(doc["maps"], out_dir / "results.csv")
    families = [fam for fam in order if fam in seen_fam]
    config = {**configs[0], "families": families, "output_dir": str(out_dir),
              "merged_from": [{"folder": str(f), "families": c.get("families"), "output_dir": c.get("output_dir")}
                              for f, c in zip(folders, configs)]}
    atomic_write_text(json.dumps(config, indent=1, default=str), out_dir / "config.json")
    return {**doc, "missing_families": [fam for fam in listed if fam not in seen_fam],
            "without_difficulties": [str(f) for f, d in zip(folders, docs) if "difficulties" not in d]}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tentarl.evaluation.merge FOLDER FOLDER... --out DIR``; exit 2 on bad input."""
    parser = argparse.ArgumentParser(prog="python -m tentarl.evaluation.merge",
                                     description="One suite result from evaluations of its families (families=[...]).")
    parser.add_argument("folders", nargs="+", help="tentarl-eval suite=S families=[...] output folders")
    parser.add_argument("--out", required=True, help="folder for the joined suite.json, families.md, results.csv, config.json")
    args = parser.parse_args(argv)
    try:
        doc = merge_suite_results(args.folders, out=args.out)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print((Path(args.out) / "families.md").read_text(), end="")
    if doc["missing_families"]:
        print(f"note: the suite's families {doc['missing_families']} are in none of the parts")
    for folder in doc["without_difficulties"]:
        print(f"note: {folder} has no per-difficulty rows (its suite.json predates them); "
              "the joined difficulty table leaves its families out")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
