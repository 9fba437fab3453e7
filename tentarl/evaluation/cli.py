"""Console entry point ``tentarl-eval`` (a ``@hydra.main`` app).

::

    tentarl-eval policy=dwa maps=[m1,m2,m3,m4,m5] episodes=50 seed=0
    tentarl-eval policy=teb planner.iterations=20 maps=[m4] episodes=10 max_steps=600
    tentarl-eval policy=runs/tentabot_fc-fast-seed0 maps=[m1] episodes=10
    tentarl-eval policy=pretrained:tentabot_1dcnn_fc
    tentarl-eval -m policy=pretrained:laser_fc,pretrained:tentabot_fc maps=[m1]
    tentarl-eval policy=dwa --cfg job

Writes to ``output_dir`` (default ``eval/<policy>-seed<seed>``): ``results.csv`` and
``results.json`` (one row per map: rates with 95% Wilson intervals, time to goal, path length,
SPL, pedestrian distances), ``episodes.json`` (every episode: outcome, path, per-step
pedestrian distance), ``config.json``, ``rates.png`` (bar chart) and ``episodes_<map>.png``
(top-down plot of the episodes). The configs are read from the installed package
(``pkg://tentarl.configs``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["evaluate", "run_evaluation"]


def run_evaluation(config: Any, *, echo: Any = print) -> dict[str, Any]:
    """Runs one validated :class:`tentarl.evaluation.config.EvalConfig`; returns the results.

    Returns:
        ``{"rows": [summary per map], "output_dir": str, "files": {name: path}, "seconds": float}``.

    Examples:
        >>> import tempfile
        >>> from tentarl.evaluation.cli import run_evaluation
        >>> from tentarl.evaluation.config import EvalConfig
        >>> cfg = EvalConfig(policy="dwa", maps=["t0s"], episodes=2, max_steps=4, plots=False,
        ...                  output_dir=tempfile.mkdtemp())
        >>> out = run_evaluation(cfg, echo=lambda *a: None)
        >>> out["rows"][0]["map"], out["rows"][0]["timeout_rate"], sorted(out["files"])
        ('t0s', 1.0, ['config', 'csv', 'episodes', 'json'])
    """
    import torch

    from tentarl.evaluation.metrics import summarize
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.evaluation.report import format_table, plot_episodes, plot_rates, write_csv, write_json
    from tentarl.evaluation.runner import evaluate_maps, map_seeds

    if config.threads is not None:
        torch.set_num_threads(config.threads)
    overrides = config.planner if config.policy in _planners() else config.foresight or None
    source = resolve_policy(config.policy, planner_overrides=overrides, robot=config.robot)
    source.env_config = config.env_config
    source.subgoal = config.subgoal
    if config.walkers_source is not None:
        source.use_walkers_source(config.walkers_source)
    if config.tracker:
        source.use_tracker(config.tracker)
    if config.label is not None:
        source.name = config.label
    safe = source.name.replace("pretrained:", "pretrained-").replace("/", "_")
    out_dir = Path(config.output_dir or Path("eval") / f"{safe}-seed{config.seed}")
    out_dir.mkdir(parents=True, exist_ok=True)
    tic = time.monotonic()
    suite = None
    if config.suite is not None:  # a named suite replaces maps (resolved and validated here)
        from tentarl.evaluation.suites import load_suite

        suite = load_suite(config.suite)
    episodes = config.episodes or (suite.episodes if suite is not None else 50)
    seeds = None
    if suite is not None and config.families is not None:  # each map keeps its seed of the whole suite
        suite, index = suite.only(config.families)
        seeds = map_seeds(config.seed, index)
    maps = {m.name: m for m in suite.maps} if suite is not None else {m: m for m in config.maps}
    logs = evaluate_maps(source, list(maps.values()), episodes=episodes, seed=config.seed, seeds=seeds,
                         max_steps=config.max_steps, maps_at_once=config.maps_at_once, log=echo)
    rows = [{"policy": source.name, "map": name, **summarize(map_logs)} for name, map_logs in logs.items()]
    seconds = time.monotonic() - tic
    echo(format_table(rows))
    files = {
        "csv": write_csv(rows, out_dir / "results.csv"),
        "json": write_json({"policy": source.name, "checkpoint": source.checkpoint, "rows": rows,
                            "seconds": seconds}, out_dir / "results.json"),
        "episodes": write_json({name: [e.to_dict() for e in map_logs] for name, map_logs in logs.items()},
                               out_dir / "episodes.json"),
        "config": write_json(_recorded_settings(config, source), out_dir / "config.json"),
    }
    if suite is not None:  # suite.json (per map and per family) and families.md
        from tentarl.evaluation.suites import write_suite_results

        written = write_suite_results(suite, logs, out_dir, policy=source.name)
        files.update({Path(p).stem: p for p in written["files"].values()})
        echo((out_dir / "families.md").read_text())
    if config.plots:
        from tentarl.sim.maps import load_map

        files["rates"] = plot_rates(rows, out_dir / "rates.png", title=f"{source.name}: outcomes per map "
                                    f"({episodes} episodes, seed {config.seed}; 95% Wilson intervals)")
        for name, map_logs in logs.items():
            spec = load_map(name) if isinstance(maps[name], str) else maps[name]
            stem = name.replace("/", "_").replace("@", "_d") if "/" in spec.name else Path(name).stem
            files[f"episodes_{stem}"] = plot_episodes(spec, map_logs, out_dir / f"episodes_{stem}.png")
    echo(f"wrote {out_dir} ({', '.join(sorted(p.name for p in map(Path, files.values())))}) in {seconds:.0f} s")
    return {"rows": rows, "output_dir": str(out_dir), "files": {k: str(v) for k, v in files.items()},
            "seconds": seconds}


def _planners() -> list[str]:
    from tentarl.planners import PLANNERS

    return list(PLANNERS)


def _recorded_settings(config: Any, source: Any) -> dict[str, Any]:
    """What ``config.json`` records: the settings, the policy they resolved to and its planner's
    settings; the ``planner`` group only where the policy is a planner (else it drives nothing)."""
    settings = {**config.to_dict(), "resolved_policy": source.name, "planner_config": _asdict(source.planner_config)}
    if source.kind != "planner":
        settings["planner"] = None
    return settings


def _asdict(x: Any) -> Any:
    import dataclasses

    return dataclasses.asdict(x) if dataclasses.is_dataclass(x) else None


def evaluate(argv: Sequence[str] | None = None) -> dict[str, Any] | None:
    """``tentarl-eval``: hydra composes :class:`~tentarl.evaluation.EvalConfig` from ``argv``, then evaluates.

    ``planner=<policy>`` is added for a planner policy, so that ``planner.<field>=value``
    reaches its parameters. A bad override, an unknown map or planner, or a missing / corrupt /
    unsafe checkpoint stops with exit code 2 and a message naming the offending value or file.

    Examples:
        >>> from tentarl.evaluation.cli import evaluate
        >>> evaluate(["policy=/no/such/checkpoint.pt", "maps=[m1]"])
        Traceback (most recent call last):
        ...
        SystemExit: 2
    """
    import sys

    from tentarl.cli import run_app
    from tentarl.evaluation.config import eval_overrides

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        args = eval_overrides(args)
    except ValueError as err:
        print(f"tentarl-eval: error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
    return run_app(run_evaluation, prog="tentarl-eval", config_name="eval", argv=args)


def evaluate_main() -> int:
    """Console script ``tentarl-eval``: runs :func:`evaluate` and exits 0 on success."""
    evaluate()
    return 0
