"""Training throughput of the fast tentabot_fc recipe, updates included, per collector arrangement.

Runs a few PPO iterations (collection + GAE + minibatch epochs) per arrangement and prints
frames/s, steady state (the first iteration, which builds and warms up, is left out) and
overall (with start-up). The machine may be shared with other jobs: rerun, and compare
arrangements within one run only.

    python benchmarks/bench_train.py                       # all arrangements, 5 iterations each
    python benchmarks/bench_train.py --arrangements single-1 --iterations 10
    python benchmarks/bench_train.py --recipe laser_fc --overrides ppo.num_envs=64 ppo.frames_per_batch=4096
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
import time

ARRANGEMENTS = {
    # name: overrides
    "single-1": ["collector=single", "ppo.num_workers=1", "threads=1"],
    "single-2": ["collector=single", "ppo.num_workers=1", "threads=2"],
    "multi-2": ["collector=multi", "ppo.num_workers=2", "threads=1"],
}


def run(recipe: str, arrangement: str, iterations: int, extra: list[str]) -> dict[str, float]:
    from tentarl.training import PPOTrainer, load_config

    probe = load_config([f"recipe={recipe}", "ppo=fast", *extra])
    frames = probe.ppo.frames_per_batch * iterations
    cfg = load_config([f"recipe={recipe}", "ppo=fast", f"total_frames={frames}", "progress=false",
                       "curriculum=t0s", *ARRANGEMENTS[arrangement], *extra])
    with tempfile.TemporaryDirectory() as d:
        t0 = time.monotonic()
        summary = PPOTrainer(cfg, output_dir=d).run()
        wall = time.monotonic() - t0
        with open(os.path.join(d, "log.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
    steady = rows[1:] or rows
    sec = sum(cfg.ppo.frames_per_batch / float(r["fps"]) for r in steady)
    coll = sum(cfg.ppo.frames_per_batch / float(r["collect_fps"]) for r in steady)
    n = cfg.ppo.frames_per_batch * len(steady)
    return {"steady_fps": n / sec, "collect_fps": n / coll, "update_s_per_iter": (sec - coll) / len(steady),
            "overall_fps": summary["frames"] / wall, "wall_s": wall}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--recipe", default="tentabot_fc")
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--arrangements", nargs="+", default=list(ARRANGEMENTS), choices=list(ARRANGEMENTS))
    p.add_argument("--overrides", nargs="*", default=[], help="extra key=value overrides")
    a = p.parse_args()
    print(f"recipe {a.recipe} (ppo=fast{' ' + ' '.join(a.overrides) if a.overrides else ''}), "
          f"{a.iterations} iterations; load average before: {os.getloadavg()[0]:.2f}")
    print(f"{'arrangement':<12} {'frames/s':>9} {'collect f/s':>12} {'update s/it':>12} {'overall f/s':>12} {'wall s':>7}")
    for name in a.arrangements:
        r = run(a.recipe, name, a.iterations, a.overrides)
        print(f"{name:<12} {r['steady_fps']:>9.0f} {r['collect_fps']:>12.0f} {r['update_s_per_iter']:>12.2f} "
              f"{r['overall_fps']:>12.0f} {r['wall_s']:>7.1f}")
    print(f"load average after: {os.getloadavg()[0]:.2f} (2 cores; other jobs may share them)")


if __name__ == "__main__":
    main()
