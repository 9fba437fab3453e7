"""Throughput of NavigationEnv: env steps/s and where the time goes.

Prints, for N = 1, 16, 64 worlds of T2(D) with full sensing (LiDAR 360 beams + the depth camera
of configs/robot/turtlebot3.yaml), world-steps per second (``N`` x batched steps per second)
and the split of a step (shares of wall time): physics (``mj_step`` x 15, pedestrian mocap
update, kinematics and collision refresh), pedestrians (social force model; runs in a worker
thread during ``mj_step``, so only the time waited for it after ``mj_step`` counts), ray casts
(``mj_multiRay`` in the thread pool) and tensor work (everything else: noise, frames, metrics,
TensorDict, TorchRL's step). ``cpu ms/step`` is the CPU time of all threads per batched step
(``time.process_time``), the figure that does not depend on other processes' load.

Usage:
    python benchmarks/bench_env.py [--steps 200] [--sizes 1 16 64] [--threads 2] [--map t2d]
"""

from __future__ import annotations

import argparse
import os
import time

import torch


def bench(map_name: str, n: int, steps: int, threads: int, robot: str, depth: bool) -> dict[str, float]:
    from tentarl.envs import make_env

    env = make_env(map=map_name, robot=robot, num_envs=n, seed=0, num_threads=threads, use_depth_camera=depth)
    gen = torch.Generator().manual_seed(0)
    k = env.primitives.num_trajectories
    td = env.reset()
    for _ in range(5):  # warm-up
        td["action"] = torch.randint(0, k, (n,), generator=gen)
        td = env.step_and_maybe_reset(td)[1]
    env.timings = {}
    cpu = time.process_time()
    tic = time.perf_counter()
    for _ in range(steps):
        td["action"] = torch.randint(0, k, (n,), generator=gen)
        td = env.step_and_maybe_reset(td)[1]
    total = time.perf_counter() - tic
    cpu = time.process_time() - cpu
    t = env.timings
    out = {
        "steps_per_s": n * steps / total,
        "batched_ms": 1e3 * total / steps,
        "cpu_ms": 1e3 * cpu / steps,
        "physics": t.get("physics", 0.0) / total,
        "pedestrians": t.get("pedestrians", 0.0) / total,
        "ray_casts": t.get("ray_casts", 0.0) / total,
    }
    out["tensor_work"] = 1.0 - out["physics"] - out["pedestrians"] - out["ray_casts"]
    env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="t2d")
    parser.add_argument("--robot", default="turtlebot3")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64])
    parser.add_argument("--threads", type=int, default=2, help="ray-cast threads")
    parser.add_argument("--no-depth", action="store_true", help="LiDAR only")
    args = parser.parse_args()
    torch.set_num_threads(1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"map {args.map}, robot {args.robot}, depth camera {'off' if args.no_depth else 'on'}, "
          f"{args.threads} ray thread(s), torch threads 1, {os.cpu_count()} CPUs, load avg {load:.2f}")
    print(f"{'N':>4} {'env steps/s':>12} {'ms/batch step':>14} {'cpu ms/step':>12} {'physics':>8} {'peds':>6} "
          f"{'rays':>6} {'tensor':>7}")
    for n in args.sizes:
        steps = max(20, args.steps if n > 1 else args.steps * 4)
        r = bench(args.map, n, steps, args.threads, args.robot, not args.no_depth)
        print(f"{n:>4} {r['steps_per_s']:>12.0f} {r['batched_ms']:>14.2f} {r['cpu_ms']:>12.2f} {r['physics']:>8.0%} "
              f"{r['pedestrians']:>6.0%} {r['ray_casts']:>6.0%} {r['tensor_work']:>7.0%}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load avg after: {load:.2f} (other agents may share this machine)")


if __name__ == "__main__":
    main()
