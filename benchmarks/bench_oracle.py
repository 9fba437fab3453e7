"""What one action of the oracle's reachable-set growth costs, in its window and on the whole grid.

:class:`tentarl.evaluation.oracle.SpaceTimeReach` grows only the box around the undecided
episodes' reachable cells that one action can reach (``advance``); the whole grid gives the same
cells (tests/test_oracle.py) at the cost of every cell of the map. The last columns time
:class:`~tentarl.evaluation.oracle.UnicycleReach` (``policy=oracle_unicycle``: 16 heading grids,
in its window; every episode starting along +x). This script times them on
shipped maps, ``--episodes`` episodes from the map's start point, walkers where the map puts
them at its start (held still), for the first ``--steps`` actions and the next ones, and prints
milliseconds per action. The machine may be shared with other jobs: compare the columns within
one run only.

    python benchmarks/bench_oracle.py                          # m1 and m5, 50 episodes
    python benchmarks/bench_oracle.py --maps m3 --episodes 20 --steps 100
"""

from __future__ import annotations

import argparse
import time

import torch


def _walkers(spec, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Every walker at its group's start point, ``[n, P, 2]`` and ``[n, P]`` (all active)."""
    points = [p.start for p in spec.pedestrians for _ in range(p.count)]
    xy = torch.tensor(points, dtype=torch.float64).reshape(1, -1, 2).expand(n, -1, -1)
    return xy, torch.ones(n, xy.shape[1], dtype=torch.bool)


def measure(map_name: str, *, episodes: int, steps: int) -> dict[str, float]:
    """Milliseconds per action: window and whole grid, over actions ``[0, steps)`` and ``[steps, 2 steps)``."""
    from tentarl.envs import make_env
    from tentarl.evaluation.oracle import OracleRobot, SpaceTimeReach, UnicycleReach

    env = make_env(map=map_name, num_envs=1, seed=0, use_depth_camera=False)
    robot = OracleRobot.of_env(env)
    spec = env.maps[0]
    region = spec.start_regions[0]
    goal = spec.goal_regions[0] if spec.goal_regions else region
    starts = torch.tensor([[sum(region.x) / 2, sum(region.y) / 2]], dtype=torch.float64).expand(episodes, -1)
    goals = torch.tensor([[sum(goal.x) / 2, sum(goal.y) / 2]], dtype=torch.float64).expand(episodes, -1)
    walkers, active = _walkers(spec, episodes)
    reach = SpaceTimeReach(spec, starts, goals, robot=robot)
    whole = SpaceTimeReach(spec, starts, goals, robot=robot)
    unicycle = UnicycleReach(spec, starts, goals, headings=torch.zeros(episodes),
                             robot=OracleRobot.of_env(env, kinematics="unicycle"))
    out = {"cells": float(reach.shape[0] * reach.shape[1])}
    for phase in ("early", "late"):
        t_window = t_whole = t_unicycle = 0.0
        for _ in range(steps):
            t0 = time.perf_counter()
            reach.advance(walkers, active)
            t1 = time.perf_counter()
            whole.advance(walkers, active, window=False)
            t2 = time.perf_counter()
            unicycle.advance(walkers, active)
            t3 = time.perf_counter()
            t_window, t_whole, t_unicycle = t_window + t1 - t0, t_whole + t2 - t1, t_unicycle + t3 - t2
        if not torch.equal(whole.reach, reach.reach):
            raise RuntimeError(f"{map_name}: the window and the whole grid disagree")
        out[f"{phase} window"] = 1000 * t_window / steps
        out[f"{phase} whole"] = 1000 * t_whole / steps
        out[f"{phase} unicycle"] = 1000 * t_unicycle / steps
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", nargs="+", default=["m1", "m5"])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--steps", type=int, default=50, help="actions per phase (early, then late)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"ms per action, {args.episodes} episodes, one thread; early: actions 1-{args.steps}, "
          f"late: {args.steps + 1}-{2 * args.steps}")
    print("| map | cells | early, window | early, whole grid | late, window | late, whole grid "
          "| early, unicycle window | late, unicycle window |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.maps:
        r = measure(name, episodes=args.episodes, steps=args.steps)
        print(f"| {name} | {r['cells']:,.0f} | {r['early window']:.1f} | {r['early whole']:.1f} | "
              f"{r['late window']:.1f} | {r['late whole']:.1f} | {r['early unicycle']:.1f} | {r['late unicycle']:.1f} |")


if __name__ == "__main__":
    main()
