"""Time ``PedestrianSimulator.step`` (one env step, 0.15 s) for N worlds of a map.

    python benchmarks/bench_pedestrians.py --maps t1d t2d m5 --num-worlds 64 --threads 1

Prints the best-of-repeats wall time and the process CPU time per call. The machine may be shared
with other jobs: CPU time is the steadier figure then.
"""

from __future__ import annotations

import argparse
import time

import torch

from tentarl.sim.maps import load_map
from tentarl.sim.pedestrians import PedestrianSimulator


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", nargs="+", default=["t1d", "t2d", "m5"])
    parser.add_argument("--num-worlds", type=int, default=64)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--dtype", choices=["float64", "float32"], default="float64")
    parser.add_argument("--exact-field", action="store_true", help="field_resolution=None (no grid)")
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    dtype = getattr(torch, args.dtype)
    for name in args.maps:
        spec = load_map(name)
        t0 = time.perf_counter()
        sim = PedestrianSimulator([spec] * args.num_worlds, dtype=dtype, device=args.device,
                                  field_resolution=None if args.exact_field else 0.05)
        build = time.perf_counter() - t0
        gen = torch.Generator(device=args.device).manual_seed(0)
        sim.reset(torch.ones(args.num_worlds, dtype=torch.bool, device=args.device), generator=gen)
        for _ in range(20):
            sim.step(0.15)
        best_wall, best_cpu = float("inf"), float("inf")
        for _ in range(args.repeats):
            if args.device != "cpu":
                torch.cuda.synchronize()
            w, c = time.perf_counter(), time.process_time()
            for _ in range(args.steps):
                sim.step(0.15)
            if args.device != "cpu":
                torch.cuda.synchronize()
            best_wall = min(best_wall, (time.perf_counter() - w) / args.steps)
            best_cpu = min(best_cpu, (time.process_time() - c) / args.steps)
        print(f"{name}: N={args.num_worlds} P={sim.num_pedestrians} obstacles={len(spec.walls) + len(spec.obstacles)} "
              f"{args.dtype} threads={args.threads}: {best_wall * 1e3:.3f} ms/step wall, {best_cpu * 1e3:.3f} ms/step CPU "
              f"(build {build:.2f} s)")


if __name__ == "__main__":
    main()
