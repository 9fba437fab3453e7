"""Throughput of NavigationEnv: env steps/s and where the time goes.

Prints, for N = 1, 16, 64 worlds of T2(D) with full sensing (LiDAR 360 beams + the depth camera
of configs/robots/turtlebot3.yaml), world-steps per second (``N`` x batched steps per second)
and the split of a step (shares of wall time): physics (``mj_step`` x 15, pedestrian mocap
update, kinematics and collision refresh), pedestrians (social force model; runs in a worker
thread during ``mj_step``, so only the time waited for it after ``mj_step`` counts), ray casts
(``mj_multiRay`` in the thread pool) and tensor work (everything else: noise, frames, metrics,
TensorDict, TorchRL's step). ``cpu ms/step`` is the CPU time of all threads per batched step
(``time.process_time``), the figure that does not depend on other processes' load.

The ``backend`` and ``device`` columns name the physics: ``mujoco`` (MuJoCo C, CPU; the
default) or ``warp`` (MuJoCo Warp on ``--device``: ``cpu`` is Warp's CPU device, for checking,
``cuda`` a GPU). With the warp backend the stage split is not measured (the device runs
asynchronously); steps/s are timed after a device synchronisation.

``--physics-only`` times the warp backend's own loop without the env (no TorchRL, no
pedestrian model, no sensor post-processing): drive commands in, 15 physics steps, LiDAR and
depth rays cast and handed to torch, per step; it is what a GPU session can run first.

Usage:
    python benchmarks/bench_env.py [--steps 200] [--sizes 1 16 64] [--threads 2] [--map t2d]
    python benchmarks/bench_env.py --backend warp --device cuda --sizes 1024 4096 --steps 50
    python benchmarks/bench_env.py --backend warp --device cuda --physics-only --sizes 4096 16384
"""

from __future__ import annotations

import argparse
import os
import time

import torch


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def bench(map_name: str, n: int, steps: int, threads: int, robot: str, depth: bool, *,
          backend: str = "mujoco", device: str = "cpu") -> dict[str, float]:
    from tentarl.envs import make_env

    env = make_env(map=map_name, robot=robot, num_envs=n, seed=0, num_threads=threads, use_depth_camera=depth,
                   backend=backend, device=device)
    gen = torch.Generator().manual_seed(0)
    k = env.primitives.num_trajectories
    td = env.reset()
    for _ in range(5):  # warm-up (and, on a device, kernel loading / graph capture)
        td["action"] = torch.randint(0, k, (n,), generator=gen).to(env.device)
        td = env.step_and_maybe_reset(td)[1]
    _sync(device)
    env.timings = {}
    cpu = time.process_time()
    tic = time.perf_counter()
    for _ in range(steps):
        td["action"] = torch.randint(0, k, (n,), generator=gen).to(env.device)
        td = env.step_and_maybe_reset(td)[1]
    _sync(device)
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


def bench_physics(map_name: str, n: int, steps: int, robot: str, depth: bool, *, device: str) -> dict[str, float]:
    """The warp backend alone: drive, 15 physics steps, LiDAR (+ depth) rays, per batched step."""
    from tentarl.sensors.depth import depth_directions
    from tentarl.sensors.lidar import lidar_directions
    from tentarl.sim.maps import load_map
    from tentarl.sim.robots import load_robot
    from tentarl.sim.warp_worlds import WarpWorlds

    rob = load_robot(robot)
    worlds = WarpWorlds([load_map(map_name)] * n, robot=rob, device=device)
    dev = worlds.device
    sensors = [(rob.config.lidar.site, lidar_directions(rob.config.lidar), rob.config.lidar.range_max)]
    cam = rob.config.depth_camera
    if depth and cam is not None:
        sensors.append((cam.site, depth_directions(cam), cam.cutoff))
    sensors = [(site, d.to(dev, torch.float32), cut) for site, d, cut in sensors]
    gen = torch.Generator(device=dev).manual_seed(0)
    worlds.set_robot_poses(torch.ones(n, dtype=torch.bool, device=dev), torch.zeros(n, 3, device=dev))

    def one_step():
        vw = torch.rand(n, 2, generator=gen, device=dev) * torch.tensor([0.22, 2.0], device=dev)
        worlds.set_drive(vw - torch.tensor([0.0, 1.0], device=dev))
        worlds.step(15)
        for site, dirs, cut in sensors:
            pos, rot = worlds.site_pose(site)
            worlds.cast(pos, dirs @ rot.transpose(1, 2), cutoff=cut)
        worlds.contacts()

    for _ in range(3):
        one_step()
    _sync(device)
    cpu, tic = time.process_time(), time.perf_counter()
    for _ in range(steps):
        one_step()
    _sync(device)
    total = time.perf_counter() - tic
    return {"steps_per_s": n * steps / total, "batched_ms": 1e3 * total / steps,
            "cpu_ms": 1e3 * (time.process_time() - cpu) / steps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="t2d")
    parser.add_argument("--robot", default="turtlebot3")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64])
    parser.add_argument("--threads", type=int, default=2, help="ray-cast threads")
    parser.add_argument("--no-depth", action="store_true", help="LiDAR only")
    parser.add_argument("--backend", default="mujoco", choices=["mujoco", "warp"], help="physics backend")
    parser.add_argument("--device", default="cpu", help="env device (warp: cpu or cuda)")
    parser.add_argument("--physics-only", action="store_true", help="the warp backend's loop alone (see above)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"map {args.map}, robot {args.robot}, depth camera {'off' if args.no_depth else 'on'}, "
          f"{args.threads} ray thread(s), torch threads 1, {os.cpu_count()} CPUs, load avg {load:.2f}")
    print(f"{'backend':>7} {'device':>6} {'N':>5} {'env steps/s':>12} {'ms/batch step':>14} {'cpu ms/step':>12} "
          f"{'physics':>8} {'peds':>6} {'rays':>6} {'tensor':>7}")
    split = args.backend == "mujoco"
    for n in args.sizes:
        steps = max(20, args.steps if n > 1 else args.steps * 4)
        if args.physics_only:
            if args.backend != "warp":
                parser.error("--physics-only times the warp backend: add --backend warp")
            r = bench_physics(args.map, n, steps, args.robot, not args.no_depth, device=args.device)
            split = False
        else:
            r = bench(args.map, n, steps, args.threads, args.robot, not args.no_depth, backend=args.backend,
                      device=args.device)
        shares = (f"{r['physics']:>8.0%} {r['pedestrians']:>6.0%} {r['ray_casts']:>6.0%} {r['tensor_work']:>7.0%}"
                  if split else f"{'-':>8} {'-':>6} {'-':>6} {'-':>7}")
        print(f"{args.backend:>7} {args.device:>6} {n:>5} {r['steps_per_s']:>12.0f} {r['batched_ms']:>14.2f} "
              f"{r['cpu_ms']:>12.2f} {shares}", flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load avg after: {load:.2f} (other agents may share this machine)")


if __name__ == "__main__":
    main()
