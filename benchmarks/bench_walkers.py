"""Cost of the walker inputs per batched env step: the ground truth against the LiDAR tracker.

Prints, for ``N`` worlds with ``P`` walkers and a ``B``-beam LiDAR, the milliseconds per call of
``WalkersInRobotFrame`` (``observation.walkers_source=truth``: a top-k and a gather) and of
``TrackedWalkers`` (``walkers_source=lidar``: per-return nearest-walker assignment ``[N, B, P]``,
two scatter-adds, the track update, then the same top-k), on synthetic frames where about a
tenth of the returns fall on walkers. Both are one tensor program over all worlds; no Python
loop over worlds, walkers or beams.

Usage:
    python benchmarks/bench_walkers.py [--sizes 16 64 256] [--walkers 10 30] [--beams 360] [--device cpu]
"""

from __future__ import annotations

import argparse
import time

import torch
from tensordict import TensorDict

from tentarl.transforms import TrackedWalkers, WalkersInRobotFrame


def frame(n: int, p: int, b: int, device: str, gen: torch.Generator) -> TensorDict:
    peds = torch.cat([torch.rand(n, p, 2, generator=gen) * 8 - 4, torch.randn(n, p, 2, generator=gen) * 0.5], -1)
    points = torch.cat([torch.rand(n, b, 2, generator=gen) * 7 - 3.5, torch.full((n, b, 1), 0.1)], -1)
    flags = torch.rand(n, b, generator=gen) < 0.1
    td = TensorDict({("sensors", "lidar_points"): points, ("sensors", "lidar_pedestrian"): flags,
                     "robot_pose": torch.zeros(n, 3), "robot_velocity": torch.zeros(n, 2), "pedestrians": peds,
                     "pedestrians_active": torch.ones(n, p, dtype=torch.bool)}, [n])
    return td.to(device)


def timed(fn, td: TensorDict, device: str, repeats: int) -> float:
    for _ in range(3):
        fn(td)
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    tic = time.perf_counter()
    for _ in range(repeats):
        fn(td)
    if device.startswith("cuda"):
        torch.cuda.synchronize()
    return (time.perf_counter() - tic) / repeats * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--walkers", type=int, nargs="+", default=[10, 30])
    parser.add_argument("--beams", type=int, default=360)
    parser.add_argument("--slots", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    gen = torch.Generator().manual_seed(0)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, device {args.device}, "
          f"{args.beams} beams, {args.slots} slots")
    print("| worlds N | walkers P | truth (ms/step) | LiDAR tracker (ms/step) | tracker / truth |")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        for p in args.walkers:
            td = frame(n, p, args.beams, args.device, gen)
            truth = WalkersInRobotFrame(slots=args.slots, out_key="walkers")
            tracker = TrackedWalkers(slots=args.slots, lidar_origin=(0.0, 0.0), body_radius=0.2, step_time=0.15)
            tracker._reset(TensorDict({}, [n], device=args.device), td.clone())
            t_truth = timed(truth._call, td, args.device, args.repeats)
            t_track = timed(tracker._call, td, args.device, args.repeats)
            print(f"| {n} | {p} | {t_truth:.3f} | {t_track:.3f} | {t_track / t_truth:.1f} |")


if __name__ == "__main__":
    main()
