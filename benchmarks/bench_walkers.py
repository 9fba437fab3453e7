"""Cost of the walker inputs per batched env step: the ground truth against the LiDAR tracker.

Prints, for ``N`` worlds with ``P`` walkers and a ``B``-beam LiDAR, the milliseconds per call of
``WalkersInRobotFrame`` (``observation.walkers_source=truth``: a top-k and a gather) and of
``TrackedWalkers`` (``walkers_source=lidar``: per-return nearest-walker assignment ``[N, B, P]``,
two scatter-adds, the track update, then the same top-k) and of ``DetectedWalkers``
(``walkers_source=lidar_map``: the map lookup of every return, the clustering's cumulative ops
and scatters over ``[N, B]``, the greedy association's rounds over ``[N, T, K]``, the track
update), on synthetic frames where about a tenth of the returns fall on walkers (for the
detector, returns scattered over T0(S)'s free space: a worst case of many small clusters). All
are tensor programs over all worlds; no Python loop over worlds, walkers or beams (the
association loops over its rounds, at most ``capacity``).

``--accuracy`` measures instead what the tracker gets right in the real env: on generated worlds
(``--worlds``, each with ``--envs`` worlds driven by random actions for ``--steps`` steps), of
the walkers within the LiDAR's range, the share it tracks (a tracked slot within 0.5 m of the
walker), the median and 90th-percentile errors of their positions and velocities, and the share
of tracked slots with no walker within 0.5 m.

Usage:
    python benchmarks/bench_walkers.py [--sizes 16 64 256] [--walkers 10 30] [--beams 360] [--device cpu] [--threads 1]
    python benchmarks/bench_walkers.py --accuracy [--worlds corridor/1000015@1 crowd/1000019@1] [--steps 150]
        [--sources lidar_map] [--overrides observation.tracker.splits=2]
    python benchmarks/bench_walkers.py --figure docs/img/walkers_lidar_map.png --worlds crowd/1000019@1 --steps 40
"""

from __future__ import annotations

import argparse
import math
import time

import torch
from tensordict import TensorDict

from tentarl.sim.maps import load_map
from tentarl.transforms import DetectedWalkers, TrackedWalkers, WalkersInRobotFrame


def frame(n: int, p: int, b: int, device: str, gen: torch.Generator) -> TensorDict:
    peds = torch.cat([torch.rand(n, p, 2, generator=gen) * 8 - 4, torch.randn(n, p, 2, generator=gen) * 0.5], -1)
    points = torch.cat([torch.rand(n, b, 2, generator=gen) * 7 - 3.5, torch.full((n, b, 1), 0.1)], -1)
    flags = torch.rand(n, b, generator=gen) < 0.1
    td = TensorDict({("sensors", "lidar_points"): points, ("sensors", "lidar_pedestrian"): flags,
                     ("sensors", "lidar_valid"): torch.ones(n, b, dtype=torch.bool),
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


def accuracy(world: str, *, source: str, envs: int, steps: int, slots: int, seed: int,
             overrides: list[str]) -> dict[str, float]:
    """What the tracker gets right on one generated world (see the module docstring)."""
    from tentarl.envs import make_env
    from tentarl.training.config import recipe_config
    from tentarl.transforms import walkers_in_robot_frame

    cfg = recipe_config("tentabot_fc", overrides=[f"observation.walkers={slots}", f"observation.walkers_source={source}",
                                                  *overrides])
    env = make_env(map=world, num_envs=envs, seed=seed, recipe=cfg)
    reach = env.lidar.range_max
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    found, in_range, false, tracked, pos_err, vel_err = 0, 0, 0, 0, [], []
    for _ in range(steps):
        td.set("action", torch.randint(0, env.primitives.num_trajectories, (envs,), generator=gen))
        td = env.step_and_maybe_reset(td)[1]
        est = td["walkers"].view(envs, slots, 5)
        truth = walkers_in_robot_frame(td["robot_pose"], td["robot_velocity"], td["pedestrians"],
                                       td["pedestrians_active"], slots=td["pedestrians"].shape[1], max_distance=reach)
        has_est, has_truth = est[..., 4] > 0, truth[..., 4] > 0
        gap = (truth[:, :, None, :2] - est[:, None, :, :2]).norm(dim=-1)  # [N, truth, est]
        gap = torch.where(has_truth[:, :, None] & has_est[:, None, :], gap, float("inf"))
        best, which = gap.min(dim=-1)  # per true walker: the nearest tracked slot
        hit = best <= 0.5
        in_range += int(has_truth.sum())
        found += int(hit.sum())
        pos_err.append(best[hit])
        matched = torch.gather(est[..., 2:4], 1, which[..., None].expand(-1, -1, 2))
        vel_err.append((matched - truth[..., 2:4]).norm(dim=-1)[hit])
        tracked += int(has_est.sum())
        false += int((has_est & (gap.min(dim=1).values > 0.5)).sum())
    env.close()
    pos, vel = torch.cat(pos_err), torch.cat(vel_err)
    q = torch.tensor([0.5, 0.9])
    return {"world": world, "source": source, "walkers in range": in_range, "tracked": found / max(in_range, 1),
            "position error (m), median / p90": tuple(torch.quantile(pos, q).tolist()) if pos.numel() else (math.nan,) * 2,
            "velocity error (m/s), median / p90": tuple(torch.quantile(vel, q).tolist()) if vel.numel() else (math.nan,) * 2,
            "false tracks": false / max(tracked, 1)}


def figure(path: str, *, world: str, steps: int, slots: int, seed: int, overrides: list[str]) -> None:
    """One step of ``walkers_source=lidar_map`` on ``world``, in the robot frame: the map's returns
    (grey), the clusters (coloured; small dots: too few returns or too wide), the true walkers
    (circles, with their velocity relative to the robot) and the tracker's slots (crosses, with
    theirs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tentarl.envs import make_env
    from tentarl.training.config import recipe_config
    from tentarl.transforms import cluster_returns, moving_returns, walkers_in_robot_frame

    cfg = recipe_config("tentabot_fc", overrides=[f"observation.walkers={slots}", "observation.walkers_source=lidar_map",
                                                  "observation.drop_raw=false", *overrides])
    env = make_env(map=world, num_envs=1, seed=seed, recipe=cfg)
    detector = next(t for t in env.transform if isinstance(t, DetectedWalkers))
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    for _ in range(steps):
        td.set("action", torch.randint(0, env.primitives.num_trajectories, (1,), generator=gen))
        td = env.step_and_maybe_reset(td)[1]
    pts, valid = td["sensors", "lidar_points"], td["sensors", "lidar_valid"]
    cfg_t = detector.tracker
    moving = moving_returns(pts, valid, td["robot_pose"], detector.static)
    found, _, _ = cluster_returns(pts, moving, cluster_gap=cfg_t.cluster_gap, min_points=cfg_t.min_points,
                                  max_width=cfg_t.max_width, full_circle=detector.full_circle, splits=cfg_t.splits)
    truth = walkers_in_robot_frame(td["robot_pose"], td["robot_velocity"], td["pedestrians"], td["pedestrians_active"],
                                   slots=td["pedestrians"].shape[1], max_distance=8.0)[0]
    est = td["walkers"].view(1, slots, 5)[0]
    env.close()
    xy = pts[0, :, :2]
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    ax.scatter(*xy[valid[0] & ~moving[0]].T, s=4, color="0.6", label="returns on the map (background)")
    ax.scatter(*xy[moving[0]].T, s=10, color="tab:orange", label="returns off the map (candidates)")
    for i, row in enumerate(truth[truth[:, 4] > 0]):
        ax.add_patch(plt.Circle(row[:2].tolist(), 0.2, fill=False, color="tab:blue", lw=1.2,
                                label="walkers (truth)" if i == 0 else None))
        ax.arrow(*row[:2].tolist(), *(0.6 * row[2:4]).tolist(), color="tab:blue", width=0.01, head_width=0.06)
    for i, row in enumerate(est[est[:, 4] > 0]):
        ax.plot(*row[:2].tolist(), "x", color="tab:red", ms=9, mew=2, label="tracked slots" if i == 0 else None)
        ax.arrow(*row[:2].tolist(), *(0.6 * row[2:4]).tolist(), color="tab:red", width=0.01, head_width=0.06)
    ax.add_patch(plt.Circle((0, 0), 3.5, fill=False, ls=":", color="0.4"))
    ax.plot(0, 0, marker=(3, 0, -90), ms=14, color="k", label="robot (x forward)")
    ax.set_aspect("equal")
    ax.set_xlim(-4.5, 4.5)
    ax.set_ylim(-4.5, 4.5)
    ax.set_title(f"walkers_source=lidar_map on {world}, step {steps} ({int(found.sum())} clusters; arrows: 0.6 s of "
                 "relative motion)", fontsize=9)
    ax.legend(loc="lower left", fontsize=7)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--walkers", type=int, nargs="+", default=[10, 30])
    parser.add_argument("--beams", type=int, default=360)
    parser.add_argument("--slots", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    parser.add_argument("--accuracy", action="store_true", help="the tracker against the truth in the env")
    parser.add_argument("--worlds", nargs="+", default=["corridor/1000015@1", "office/1000011@1", "crowd/1000019@1"])
    parser.add_argument("--sources", nargs="+", default=["lidar", "lidar_map"], choices=["lidar", "lidar_map"])
    parser.add_argument("--figure", default=None, help="write one step of lidar_map on --worlds[0] to this PNG")
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--overrides", nargs="*", default=[],
                        help="recipe overrides for --accuracy and --figure, e.g. observation.tracker.splits=2")
    args = parser.parse_args()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if args.figure:
        figure(args.figure, world=args.worlds[0], steps=args.steps, slots=args.slots, seed=0, overrides=args.overrides)
        return
    if args.accuracy:
        print(f"LiDAR tracker against the truth: {args.envs} worlds x {args.steps} random-action steps per world name"
              + (f", overrides {' '.join(args.overrides)}" if args.overrides else ""))
        print("| world | walkers_source | walkers in range (walker-steps) | tracked | position error (m), median / p90 | "
              "velocity error (m/s), median / p90 | false tracks |")
        print("|---|---|---|---|---|---|---|")
        for world in args.worlds:
            for source in args.sources:
                r = accuracy(world, source=source, envs=args.envs, steps=args.steps, slots=args.slots, seed=0,
                             overrides=args.overrides)
                p, v = r["position error (m), median / p90"], r["velocity error (m/s), median / p90"]
                print(f"| {world} | {source} | {r['walkers in range']} | {r['tracked']:.2f} | {p[0]:.3f} / {p[1]:.3f} | "
                      f"{v[0]:.3f} / {v[1]:.3f} | {r['false tracks']:.3f} |", flush=True)
        return
    gen = torch.Generator().manual_seed(0)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, device {args.device}, "
          f"{args.beams} beams, {args.slots} slots")
    print("| worlds N | walkers P | truth (ms/step) | `lidar` tracker (ms/step) | `lidar_map` detector + tracker "
          "(ms/step) | lidar / truth | lidar_map / truth |")
    print("|---|---|---|---|---|---|---|")
    room = load_map("t0s")
    for n in args.sizes:
        for p in args.walkers:
            td = frame(n, p, args.beams, args.device, gen)
            truth = WalkersInRobotFrame(slots=args.slots, out_key="walkers")
            tracker = TrackedWalkers(slots=args.slots, lidar_origin=(0.0, 0.0), body_radius=0.2, step_time=0.15)
            detector = DetectedWalkers([room] * n, slots=args.slots, lidar_origin=(0.0, 0.0), body_radius=0.2,
                                       step_time=0.15, full_circle=True)
            for t in (tracker, detector):
                t._reset(TensorDict({}, [n], device=args.device), td.clone())
            t_truth = timed(truth._call, td, args.device, args.repeats)
            t_track = timed(tracker._call, td, args.device, args.repeats)
            t_detect = timed(detector._call, td, args.device, args.repeats)
            print(f"| {n} | {p} | {t_truth:.3f} | {t_track:.3f} | {t_detect:.3f} | {t_track / t_truth:.1f} | "
                  f"{t_detect / t_truth:.1f} |", flush=True)


if __name__ == "__main__":
    main()
