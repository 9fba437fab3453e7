"""How far ahead the walkers can be told from their present state: constant velocity against their own model.

For each world (``--worlds``, ``--envs`` episodes each, the robot standing still so that it
changes nothing), the env runs ``--steps`` steps; at every step from ``--warmup`` on, each
active walker's position ``k`` steps ahead is forecast three ways from the present state and
compared with where it is then:

- ``constant velocity``: present position plus present velocity times the time ahead (what
  ``policy=foresight_cv`` and the LiDAR trackers assume);
- ``model``: ``PedestrianSimulator.forecast`` without the acceleration (intentions read back
  through the social force model from the present state alone, walkers in steady motion);
- ``model + acceleration``: the same with each walker's acceleration over the last step (what
  ``policy=foresight_social`` uses);
- ``tracks``: the walkers as a tracker would hand them over, on a simulator of tracked walkers
  (``PedestrianSimulator.for_tracks``: no groups, one model step per env step; what
  ``ForecastWalkers``, the policy input ``observation.walkers_forecast``, runs), from their exact
  present positions and velocities.

Prints the mean and 90th-percentile error (m) at each horizon (``--ahead``, steps of 0.15 s)
and the milliseconds per forecast (all the env's worlds, the longest horizon) of the last two. A tensor program
over worlds and walkers per forecast; the loop is over steps ahead, as in the simulator.

``--input-cost`` times instead an env step of ``--envs`` worlds (the ``--worlds`` cycled) with the
detected protocol's walker input (6 slots from the LiDAR-map detector, the all-round input),
without and with the forecast as a policy input (``observation.walkers_forecast=[10,20]``),
random actions, ``--steps`` steps after 5 of warm-up.

Usage:
    python benchmarks/bench_walker_forecast.py [--worlds corridor/1000003@1 office/1000003@1 crowd/1000003@1]
        [--envs 4] [--steps 120] [--warmup 10] [--ahead 5 10 20] [--threads 1]
    python benchmarks/bench_walker_forecast.py --input-cost --envs 16 --steps 30
        [--worlds crowd/3@1 corridor/3@1 office/3@1 clutter/3@1]
"""

from __future__ import annotations

import argparse
import time

import torch
from torchrl.envs.utils import step_mdp

from tentarl.envs import make_env


def measure(world: str, *, envs: int, steps: int, warmup: int, ahead: list[int]) -> dict:
    env = make_env(map=world, num_envs=envs, seed=0, max_steps=steps + max(ahead) + 1, use_depth_camera=False)
    sim, dt, horizon = env.pedestrian_sim, env.config.action_duration, max(ahead)
    from tentarl.sim.pedestrians import PedestrianSimulator

    tracks = PedestrianSimulator.for_tracks(env.maps, sim.num_pedestrians, dt_internal=dt)
    td = env.reset()
    stand = torch.full((envs,), env.primitives.rest_action_index, dtype=torch.int64)
    times = torch.arange(1, horizon + 1, dtype=torch.float64)[None, :, None, None] * dt
    positions, active, forecasts = [], [], {"constant velocity": [], "model": [], "model + acceleration": [],
                                            "tracks": []}
    previous, seconds = None, {"model + acceleration": 0.0, "tracks": 0.0}
    for _ in range(steps + horizon):
        walkers = td["pedestrians"].to(torch.float64)
        positions.append(walkers[..., :2])
        active.append(td["pedestrians_active"].bool())
        if len(positions) <= steps:
            forecasts["constant velocity"].append(walkers[:, None, :, :2] + times * walkers[:, None, :, 2:4])
            forecasts["model"].append(sim.forecast(horizon, dt)[0].to(torch.float64))
            acceleration = None if previous is None else (walkers[..., 2:4] - previous) / dt
            tic = time.perf_counter()
            forecasts["model + acceleration"].append(sim.forecast(horizon, dt, acceleration=acceleration)[0]
                                                     .to(torch.float64))
            seconds["model + acceleration"] += time.perf_counter() - tic
            tic = time.perf_counter()
            forecasts["tracks"].append(tracks.forecast(horizon, dt, positions=walkers[..., :2], velocities=walkers[..., 2:4],
                                                       active=active[-1])[0].to(torch.float64))
            seconds["tracks"] += time.perf_counter() - tic
        previous = walkers[..., 2:4]
        td = step_mdp(env.step(td.set("action", stand)))
    env.close()
    positions, active = torch.stack(positions), torch.stack(active)
    errors = {}
    for name, made in forecasts.items():
        for k in ahead:
            err = [(made[t][:, k - 1] - positions[t + k]).norm(dim=-1)[active[t] & active[t + k]]
                   for t in range(warmup, steps)]
            err = torch.cat(err)
            errors[(name, k)] = (float(err.mean()), float(err.quantile(0.9)))
    return {"errors": errors, "ms": {k: 1000 * v / steps for k, v in seconds.items()},
            "walkers": int(active[0].sum()) / envs}


def input_cost(worlds: list[str], *, envs: int, steps: int) -> None:
    from tentarl.training.config import recipe_config

    maps = [worlds[i % len(worlds)] for i in range(envs)]
    base = ["observation.walkers=6", "observation.walkers_source=lidar_map", "observation.surround_sectors=16"]
    print(f"env step of {envs} worlds ({', '.join(sorted(set(maps)))}), tentabot_1dcnn_fc, {steps} steps")
    print("| walker input | ms per step |")
    print("|---|---|")
    for label, extra in (("detected walkers", []), ("detected walkers + forecast [10, 20]",
                                                    ["observation.walkers_forecast=[10,20]"])):
        env = make_env(map=maps, num_envs=envs, seed=0, recipe=recipe_config("tentabot_1dcnn_fc", overrides=base + extra))
        td, n = env.reset(), int(env.action_spec.space.n)
        gen = torch.Generator().manual_seed(0)
        for i in range(steps + 5):
            if i == 5:
                tic = time.perf_counter()
            td.set("action", torch.randint(0, n, (envs,), generator=gen))
            td = env.step(td)["next"]
        print(f"| {label} | {(time.perf_counter() - tic) / steps * 1000:.1f} |", flush=True)
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", nargs="+", default=["corridor/1000003@1", "office/1000003@1", "crowd/1000003@1"])
    parser.add_argument("--envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--ahead", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--input-cost", action="store_true", help="time an env step without and with the forecast input")
    args = parser.parse_args()
    if args.warmup >= args.steps:
        parser.error(f"--warmup ({args.warmup}) must be below --steps ({args.steps})")
    torch.set_num_threads(args.threads)
    if args.input_cost:
        input_cost(args.worlds, envs=args.envs, steps=args.steps)
        return
    print(f"forecast error (m): mean / 90th percentile; {args.envs} episodes per world, the robot standing, "
          f"steps {args.warmup}-{args.steps - 1}; {args.threads} thread(s)")
    header = "| world | walkers per episode | forecast | " + " | ".join(f"{k * 0.15:.2f} s" for k in args.ahead) + " | ms per forecast |"
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for world in args.worlds:
        out = measure(world, envs=args.envs, steps=args.steps, warmup=args.warmup, ahead=args.ahead)
        for name in ("constant velocity", "model", "model + acceleration", "tracks"):
            cells = " | ".join(f"{out['errors'][(name, k)][0]:.2f} / {out['errors'][(name, k)][1]:.2f}" for k in args.ahead)
            ms = f"{out['ms'][name]:.1f}" if name in out["ms"] else ""
            print(f"| {world} | {out['walkers']:g} | {name} | {cells} | {ms} |", flush=True)


if __name__ == "__main__":
    main()
