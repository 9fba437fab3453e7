"""What a fresh draw of worlds costs: building, first batch and shutdown of the multi-process collector.

``curriculum=worlds`` rebuilds the ``MultiSyncCollector`` every ``refresh_every`` iterations
(new worlds for every worker), so the start method of its worker processes matters. One
process per start method (a program can choose it once); each builds the collector of the run
``--repeats`` times, takes two batches and shuts it down, and the table prints the medians.
The machine may be shared with other jobs: compare methods within one run only.

    python benchmarks/bench_collector_start.py                         # forkserver and spawn
    python benchmarks/bench_collector_start.py --methods forkserver --repeats 5
    python benchmarks/bench_collector_start.py --overrides recipe=laser_fc
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

DEFAULT_OVERRIDES = ["recipe=tentabot_1dcnn_fc", "ppo=fast", "curriculum=worlds", "observation.subgoal=2.5",
                     "progress=false", "logger=none"]


def measure(method: str, overrides: list[str], repeats: int) -> dict[str, float]:
    """Median seconds of build / first batch / second batch / shutdown with start ``method``."""
    from tentarl.training import PPOTrainer, load_config

    cfg = load_config([*overrides, f"start_method={method}"])
    trainer = PPOTrainer(cfg, output_dir=tempfile.mkdtemp(prefix="bench-collector-"))
    rows = []
    for _ in range(repeats):
        t0 = time.monotonic()
        collector = trainer.make_collector(trainer.curriculum.map_name)
        t1 = time.monotonic()
        batches = iter(collector)
        next(batches)
        t2 = time.monotonic()
        next(batches)
        t3 = time.monotonic()
        collector.shutdown()
        t4 = time.monotonic()
        rows.append((t1 - t0, t2 - t1, t3 - t2, t4 - t3))
    keys = ("build", "first batch", "second batch", "shutdown")
    return {k: statistics.median(r[i] for r in rows) for i, k in enumerate(keys)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=["forkserver", "spawn"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--overrides", nargs="*", default=DEFAULT_OVERRIDES)
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:  # one start method per process
        print(json.dumps(measure(args.child, args.overrides, args.repeats)))
        return
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores; overrides: {' '.join(args.overrides)}")
    print("| start method | build s | first batch s | second batch s | shutdown s | rebuild cost s |")
    print("|---|---|---|---|---|---|")
    for method in args.methods:
        out = subprocess.run([sys.executable, __file__, "--child", method, "--repeats", str(args.repeats),
                              "--overrides", *args.overrides], capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        extra = r["build"] + r["shutdown"] + max(r["first batch"] - r["second batch"], 0.0)
        print(f"| {method} | {r['build']:.2f} | {r['first batch']:.2f} | {r['second batch']:.2f} | "
              f"{r['shutdown']:.2f} | {extra:.2f} |")


if __name__ == "__main__":
    main()
