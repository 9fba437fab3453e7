"""Batched evaluation episodes: the episodes of one map run as the parallel worlds of one env.

:func:`run_episodes` resets an env of ``N`` worlds once and steps all of them until every
world has ended its first episode (goal, failure or ``max_steps``); a world that has finished
keeps being stepped but nothing more is recorded for it. The outcome and the failure's causes
are the env's own ``("metrics", ...)`` outcome keys (:mod:`tentarl.envs.terminations`). Each world's episode becomes an
:class:`tentarl.evaluation.metrics.EpisodeLog`. :func:`evaluate_maps` does this for several maps
with one :class:`~tentarl.evaluation.policies.PolicySource`.

Examples:
    >>> from tentarl.evaluation import evaluate_maps, resolve_policy
    >>> logs = evaluate_maps(resolve_policy("dwa"), ["t0s"], episodes=2, seed=0, max_steps=5)
    >>> [e.outcome for e in logs["t0s"]], logs["t0s"][0].steps
    (['timeout', 'timeout'], 5)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from tentarl.evaluation.metrics import FAILURE_CAUSES, OUTCOMES, EpisodeLog
from tentarl.evaluation.policies import PolicySource

__all__ = ["run_episodes", "evaluate_maps", "closing_speeds"]


_UNSET = object()


def _base(env: Any) -> Any:
    return getattr(env, "base_env", env)


def closing_speeds(state: Any, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor] | None:
    """How fast the robot and its nearest pedestrian close in on each other at the start of an action.

    Args:
        state: the env's tensordict at the start of the action (root ``"robot_pose"``,
            ``"pedestrians"``, ``"pedestrians_active"`` and the chosen ``"action"``).
        actions: the env's action table ``[A, 2]`` (``env.primitives.actions``: ``(v, w)`` rows).

    Returns:
        ``(robot, pedestrian)``, each ``[N]`` (m/s along the line between them): the robot's
        commanded forward speed projected on the direction to the pedestrian, and the
        pedestrian's velocity projected on the direction to the robot; ``None`` when the state
        has no pedestrian entries or no world has an active pedestrian (then there is nobody to close in on).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.evaluation.runner import closing_speeds
        >>> state = TensorDict({"robot_pose": torch.tensor([[0.0, 0.0, 0.0]]), "action": torch.tensor([1]),
        ...                     "pedestrians": torch.tensor([[[2.0, 0.0, -0.8, 0.0]]]),
        ...                     "pedestrians_active": torch.tensor([[True]])}, batch_size=[1])
        >>> robot, walker = closing_speeds(state, torch.tensor([[0.0, 0.0], [0.3, 0.0]]))
        >>> robot.tolist(), walker.tolist()   # head-on: the robot at 0.3 m/s, the walker at 0.8
        ([0.30000001192092896], [0.800000011920929])
    """
    keys = state.keys()
    if "pedestrians" not in keys or "pedestrians_active" not in keys:
        return None
    peds = state.get("pedestrians").cpu()
    active = state.get("pedestrians_active").cpu()
    if not bool(active.any()):
        return None
    pose = state.get("robot_pose").cpu().to(peds.dtype)
    rows = torch.arange(pose.shape[0])
    rel = peds[..., :2] - pose[:, None, :2]  # robot -> each pedestrian
    nearest = rel.norm(dim=-1).masked_fill(~active, math.inf).argmin(-1)
    towards = rel[rows, nearest]
    towards = towards / towards.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    speed = actions.to(peds.dtype).cpu()[state.get("action").reshape(-1).cpu(), 0]
    heading = torch.stack((pose[:, 2].cos(), pose[:, 2].sin()), dim=-1)
    robot = speed * (heading * towards).sum(-1)
    walker = -(peds[rows, nearest, 2:4] * towards).sum(-1)
    return robot, walker


def run_episodes(
    env: Any,
    policy: Callable,
    *,
    map_name: str = "",
    max_steps: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    spl_reference: str = "geodesic",
    spl_inflation: float = 0.2,
    record_pedestrians: bool = False,
) -> list[EpisodeLog]:
    """One episode per world of ``env`` with ``policy``; returns their logs (world order).

    Args:
        env: a :class:`tentarl.envs.NavigationEnv`, or a ``TransformedEnv`` around one.
        policy: a tensordict module writing ``"action"`` (run under the deterministic
            exploration type: a learned categorical actor takes its most likely action).
        map_name: recorded in the logs.
        max_steps: stop after this many steps (episodes still running are timeouts); default:
            the env's ``max_steps``.
        progress: called as ``progress(step, worlds_finished)`` after every step.
        spl_reference: the shortest path of SPL: ``"geodesic"`` (the free path around the map's
            walls and ground obstacles, :mod:`tentarl.evaluation.geodesic`) or ``"straight"``
            (the start-goal distance); the goal tolerance is subtracted from either.
        spl_inflation: obstacle inflation of the geodesic (m; the robot's half-width).
        record_pedestrians: keep every pedestrian's position at every step in the logs
            (``EpisodeLog.pedestrian_tracks``; for pictures of failures).

    Examples:
        >>> from tentarl.envs import make_env
        >>> from tentarl.evaluation import run_episodes
        >>> from tentarl.planners import make_planner
        >>> env = make_env(map="t0s", num_envs=2, seed=0, max_steps=3, use_depth_camera=False)
        >>> logs = run_episodes(env, make_planner("dwa", env), map_name="t0s")
        >>> [(e.outcome, e.steps) for e in logs]
        [('timeout', 3), ('timeout', 3)]
    """
    base = _base(env)
    n = base.num_envs
    cfg = base.config
    limit = cfg.max_steps if max_steps is None else min(int(max_steps), cfg.max_steps)
    dt = float(cfg.action_duration)
    tolerance = float(cfg.goal_tolerance)
    if hasattr(policy, "reset"):
        try:
            policy.reset()
        except TypeError:
            pass
    td = env.reset()
    pose = td.get("robot_pose").to(torch.float64).cpu()
    goal = td.get("goal").to(torch.float64).cpu()
    positions: list[list[tuple[float, float]]] = [[(float(p[0]), float(p[1]))] for p in pose]
    ped_dist: list[list[float]] = [[] for _ in range(n)]
    steps = [0] * n
    outcome: list[str | None] = [None] * n
    causes: list[tuple[str, ...]] = [()] * n
    closing: list[tuple[float, float] | None] = [None] * n
    path = [0.0] * n
    active = torch.ones(n, dtype=torch.bool)
    tracks: list[list[tuple[tuple[float, float], ...]]] = [[] for _ in range(n)]

    def record(state: Any, worlds: list[int]) -> None:
        xy = state.get("pedestrians")[..., :2].to(torch.float64).cpu()
        xy = torch.where(state.get("pedestrians_active").cpu()[..., None], xy, math.nan)
        for i in worlds:
            tracks[i].append(tuple((float(x), float(y)) for x, y in xy[i].tolist()))

    if record_pedestrians:
        record(td, list(range(n)))
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for t in range(limit):
            td = policy(td)
            td = env.step(td)  # the root keeps the state at the start of the action
            nxt = td.get("next")
            done = nxt.get("done").reshape(n).cpu()
            ended = {k: nxt.get(("metrics", k)).reshape(n).cpu() for k in OUTCOMES + FAILURE_CAUSES}
            p = nxt.get("robot_pose").cpu()
            closest = nxt.get(("metrics", "closest_pedestrian")).reshape(n).cpu()
            length = nxt.get(("metrics", "path_length")).reshape(n).cpu()
            if record_pedestrians:
                record(nxt, torch.nonzero(active).view(-1).tolist())
            speeds: Any = _UNSET
            for i in torch.nonzero(active).view(-1).tolist():
                steps[i] = t + 1
                positions[i].append((float(p[i, 0]), float(p[i, 1])))
                d = float(closest[i])
                ped_dist[i].append(d if not math.isnan(d) else math.inf)
                path[i] = float(length[i])
                if bool(done[i]) or t + 1 == limit:
                    # the env's outcome; an episode still running at the evaluation's own step
                    # limit is a timeout
                    outcome[i] = next((k for k in OUTCOMES if bool(ended[k][i])), "timeout")
                    if outcome[i] == "failure":
                        causes[i] = tuple(k for k in FAILURE_CAUSES if bool(ended[k][i]))
                        if "pedestrian" in causes[i]:
                            if speeds is _UNSET:  # once per step, for all worlds
                                speeds = closing_speeds(td, base.primitives.actions)
                            if speeds is not None:
                                closing[i] = (float(speeds[0][i]), float(speeds[1][i]))
                    active[i] = False
            if progress is not None:
                progress(t + 1, int((~active).sum()))
            if not bool(active.any()):
                break
            td = step_mdp(td)
    if spl_reference == "geodesic":
        from tentarl.evaluation.geodesic import shortest_path_lengths

        specs = base.maps
        reference = [0.0] * n
        for spec in {id(m): m for m in specs}.values():  # one raster per distinct map
            worlds = [i for i in range(n) if specs[i] is spec]
            lengths = shortest_path_lengths(spec, pose[worlds, :2].numpy(), goal[worlds].numpy(),
                                            inflation=spl_inflation)
            for i, length in zip(worlds, lengths.tolist()):
                reference[i] = length
    elif spl_reference == "straight":
        reference = [float((goal[i] - pose[i, :2]).norm()) for i in range(n)]
    else:
        raise ValueError(f"spl_reference must be 'geodesic' or 'straight', got {spl_reference!r}")
    logs = []
    for i in range(n):
        logs.append(EpisodeLog(
            outcome=outcome[i] or "timeout", causes=causes[i], steps=steps[i], dt=dt, path_length=path[i],
            shortest_path=max(reference[i] - tolerance, 0.0), pedestrian_distance=tuple(ped_dist[i]),
            map=map_name, episode=i, positions=tuple(positions[i]),
            goal=(float(goal[i, 0]), float(goal[i, 1])), pedestrian_tracks=tuple(tracks[i]),
            pedestrian_closing=closing[i],
        ))
    return logs


def evaluate_maps(
    source: PolicySource,
    maps: Sequence[str],
    *,
    episodes: int,
    seed: int = 0,
    max_steps: int | None = None,
    env_options: dict[str, Any] | None = None,
    log: Callable[[str], None] | None = None,
) -> dict[str, list[EpisodeLog]]:
    """``episodes`` episodes of ``source`` on each map (one env of ``episodes`` worlds per map).

    The env of map number ``k`` is seeded with ``seed + k``, so every policy meets the same
    starts, goals and pedestrian draws for a given seed.

    Args:
        source: the policy (see :func:`tentarl.evaluation.policies.resolve_policy`).
        maps: map names (or YAML paths).
        episodes: episodes (= parallel worlds) per map.
        seed: base seed.
        max_steps: episode step limit (default: the env config's, 2,000 as the authors).
        env_options: extra :func:`tentarl.envs.make_env` options.
        log: called with one line per map when it is done.

    Examples:
        >>> from tentarl.evaluation import evaluate_maps, resolve_policy
        >>> out = evaluate_maps(resolve_policy("tentabot_heuristic", planner_overrides={"sensors": ["lidar"]}),
        ...                     ["t0s"], episodes=1, max_steps=2)
        >>> list(out), len(out["t0s"])
        (['t0s'], 1)
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    if not maps:
        raise ValueError("maps: at least one map is needed")
    opts = dict(env_options or {})
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps must be an int >= 1 or null, got {max_steps!r}")
        opts["max_steps"] = max_steps
    out: dict[str, list[EpisodeLog]] = {}
    for k, name in enumerate(maps):
        tic = time.monotonic()
        env = source.make_env(name, num_envs=episodes, seed=seed + k, **opts)
        try:
            policy = source.make_policy(env)
            label = name if isinstance(name, str) else getattr(name, "name", str(name))
            out[label] = run_episodes(env, policy, map_name=label)
        finally:
            env.close()
        if log is not None:
            logs = out[label]
            wins = sum(e.success for e in logs)
            log(f"{source.name} on {label}: {wins}/{len(logs)} successes, "
                f"{max(e.steps for e in logs)} steps, {time.monotonic() - tic:.1f} s")
    return out
