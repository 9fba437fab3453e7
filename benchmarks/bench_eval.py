"""Evaluation wall time: maps one at a time against maps side by side (``maps_at_once``).

Runs :func:`tentarl.evaluation.evaluate_maps` for each policy on the same maps, once per
``maps_at_once`` value, and prints the seconds, the episode steps per second (worlds x steps
recorded) and whether the episodes equal those of the first setting bit for bit (each map keeps
its own env, seed and draws, so they start the same; a batch of another size can round
differently, and a long TEB episode then parts by centimetres). The default maps are the first test worlds of the three dynamic
families of ``procedural``, with a short step limit.

::

    python benchmarks/bench_eval.py                                   # teb and dwa, 1 and 6 maps at once
    python benchmarks/bench_eval.py --policies teb --at-once 1 3 6 --max-steps 100

The machine may be shared with other jobs: compare numbers from one run only.
"""

from __future__ import annotations

import argparse
import time

import torch

DEFAULT_MAPS = [f"{family}/{1000000 + k}@{d}" for family in ("corridor", "office", "crowd")
                for k, d in enumerate((0.25, 0.5))]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policies", nargs="+", default=["teb", "dwa"])
    p.add_argument("--maps", nargs="+", default=DEFAULT_MAPS)
    p.add_argument("--episodes", type=int, default=5, help="worlds per map")
    p.add_argument("--max-steps", type=int, default=60)
    p.add_argument("--at-once", nargs="+", type=int, default=[1, 6])
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    from tentarl.evaluation import evaluate_maps, resolve_policy

    torch.set_num_threads(args.threads)
    print(f"{len(args.maps)} maps x {args.episodes} episodes, max_steps {args.max_steps}, {args.threads} thread(s)")
    print(f"{'policy':8s} {'at once':>7s} {'seconds':>8s} {'steps/s':>8s} {'same episodes':>14s}")
    for name in args.policies:
        source = resolve_policy(name)
        first = None
        for k in args.at_once:
            tic = time.perf_counter()
            logs = evaluate_maps(source, args.maps, episodes=args.episodes, seed=0, max_steps=args.max_steps,
                                 maps_at_once=k)
            seconds = time.perf_counter() - tic
            episodes = {m: [e.to_dict() for e in v] for m, v in logs.items()}
            same = "-" if first is None else str(episodes == first)
            first = episodes if first is None else first
            steps = sum(e["steps"] for v in episodes.values() for e in v)
            print(f"{name:8s} {k:7d} {seconds:8.1f} {steps / seconds:8.1f} {same:>14s}")


if __name__ == "__main__":
    main()
