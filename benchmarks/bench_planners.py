"""Planner cost per control step against the number of worlds (one CPU thread by default).

Feeds each planner the raw output of a real :class:`tentarl.envs.NavigationEnv` (``N`` worlds
of one map, after a reset), so the sensor data have the real shapes (360 LiDAR beams, 768 depth
points), and times ``planner(td)`` only (not the env step).

::

    python benchmarks/bench_planners.py                       # N = 1, 10, 50 on m5
    python benchmarks/bench_planners.py --worlds 1 64 --map t2d --repeats 10 --threads 2

The machine may be shared with other jobs: compare numbers from one run only.
"""

from __future__ import annotations

import argparse
import json
import time

import torch


def bench(name: str, num_worlds: int, *, map_name: str, repeats: int, warmup: int) -> dict:
    from tentarl.envs import make_env
    from tentarl.planners import make_planner, planner_uses_depth

    env = make_env(map=map_name, num_envs=num_worlds, seed=0, use_depth_camera=planner_uses_depth(name),
                   num_threads=1)
    planner = make_planner(name, env)
    td = env.reset()
    for _ in range(warmup):
        planner(td.clone())
    times = []
    for _ in range(repeats):
        x = td.clone()
        tic = time.perf_counter()
        planner(x)
        times.append(time.perf_counter() - tic)
    env.close()
    times.sort()
    med = times[len(times) // 2]
    return {"planner": name, "worlds": num_worlds, "median_ms": 1e3 * med, "best_ms": 1e3 * times[0],
            "worlds_per_s": num_worlds / med}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--planners", nargs="+", default=["tentabot_heuristic", "dwa", "teb"])
    p.add_argument("--worlds", nargs="+", type=int, default=[1, 10, 50])
    p.add_argument("--map", default="m5")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--warmup", type=int, default=1)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", action="store_true", help="print JSON lines instead of a table")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    if not args.json:
        print(f"map {args.map}, {args.threads} thread(s), median of {args.repeats}")
        print(f"{'planner':20s} {'worlds':>6s} {'ms/step':>9s} {'best ms':>9s} {'worlds/s':>9s}")
    for name in args.planners:
        for n in args.worlds:
            r = bench(name, n, map_name=args.map, repeats=args.repeats, warmup=args.warmup)
            if args.json:
                print(json.dumps(r))
            else:
                print(f"{r['planner']:20s} {r['worlds']:6d} {r['median_ms']:9.1f} {r['best_ms']:9.1f} "
                      f"{r['worlds_per_s']:9.0f}")


if __name__ == "__main__":
    main()
