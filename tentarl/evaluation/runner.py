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
from tentarl.evaluation.oracle import FORESIGHT, FORESIGHT_PREDICTIONS
from tentarl.evaluation.policies import PolicySource

__all__ = [
    "run_episodes", "run_episodes_together", "evaluate_maps", "map_seeds", "closing_speeds", "pedestrian_bearing",
    "reference_lengths",
]


_UNSET = object()


def reference_lengths(maps: Sequence[Any], starts: torch.Tensor, goals: torch.Tensor, *,
                      spl_reference: str = "geodesic", spl_inflation: float = 0.2) -> list[float]:
    """The reference start-goal length of each world's episode, for SPL (m, goal tolerance not subtracted).

    Args:
        maps: the map of each world (``env.maps``).
        starts, goals: ``[N, 2]`` start and goal positions.
        spl_reference: ``"geodesic"`` (around the map's ground obstacles, inflated by
            ``spl_inflation``; one raster per distinct map) or ``"straight"``.
        spl_inflation: obstacle inflation of the geodesic (m).

    Examples:
        >>> import torch
        >>> from tentarl.evaluation.runner import reference_lengths
        >>> from tentarl.sim.maps import load_map
        >>> reference_lengths([load_map("t0s")], torch.tensor([[0.0, 0.0]]), torch.tensor([[3.0, 4.0]]),
        ...                   spl_reference="straight")
        [5.0]
    """
    n = len(maps)
    starts, goals = torch.as_tensor(starts, dtype=torch.float64), torch.as_tensor(goals, dtype=torch.float64)
    if spl_reference == "straight":
        return (goals - starts).norm(dim=-1).tolist()
    if spl_reference != "geodesic":
        raise ValueError(f"spl_reference must be 'geodesic' or 'straight', got {spl_reference!r}")
    from tentarl.evaluation.geodesic import shortest_path_lengths

    reference = [0.0] * n
    for spec in {id(m): m for m in maps}.values():  # one raster per distinct map
        worlds = [i for i in range(n) if maps[i] is spec]
        lengths = shortest_path_lengths(spec, starts[worlds].numpy(), goals[worlds].numpy(), inflation=spl_inflation)
        for i, length in zip(worlds, lengths.tolist()):
            reference[i] = length
    return reference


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
    approach = _approach(state, actions)
    return None if approach is None else approach[:2]


def pedestrian_bearing(state: Any) -> torch.Tensor | None:
    """Where the robot's nearest pedestrian is, seen from the robot: its yaw in R ``[N]`` (radians).

    0 is straight ahead, ``+-pi / 2`` beside the robot, ``+-pi`` behind it (wrapped to ``[-pi, pi]``,
    positive to the left), from the same state and the same nearest pedestrian as
    :func:`closing_speeds`.

    Args:
        state: the env's tensordict at the start of an action (root ``"robot_pose"``,
            ``"pedestrians"`` and ``"pedestrians_active"``).

    Returns:
        ``[N]`` yaws, or ``None`` when the state has no pedestrian entries or no active pedestrian.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.evaluation.runner import pedestrian_bearing
        >>> state = TensorDict({"robot_pose": torch.tensor([[0.0, 0.0, 1.5707964]]),
        ...                     "pedestrians": torch.tensor([[[0.0, -1.0, 0.0, 1.0]]]),
        ...                     "pedestrians_active": torch.tensor([[True]])}, batch_size=[1])
        >>> round(abs(pedestrian_bearing(state).item()), 4)   # facing +y, the walker at -y: behind
        3.1416
    """
    approach = _approach(state, None)
    return None if approach is None else approach[2]


def _approach(state: Any, actions: torch.Tensor | None) -> tuple[Any, Any, torch.Tensor] | None:
    """``(robot closing speed, walker closing speed, walker bearing)``, each ``[N]``, of the
    robot's nearest active pedestrian, found once for both (the speeds ``None`` without
    ``actions``); ``None`` without active pedestrians."""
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
    yaw = torch.atan2(towards[:, 1], towards[:, 0]) - pose[:, 2]
    bearing = torch.remainder(yaw + math.pi, 2 * math.pi) - math.pi
    if actions is None:
        return None, None, bearing
    towards = towards / towards.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    speed = actions.to(pose.dtype).cpu()[state.get("action").reshape(-1).cpu(), 0]
    heading = torch.stack((pose[:, 2].cos(), pose[:, 2].sin()), dim=-1)
    robot = speed * (heading * towards).sum(-1)
    walker = -(peds[rows, nearest, 2:4] * towards).sum(-1)
    return robot, walker, bearing


class _Episodes:
    """The record of one env's first episode per world, step by step (:func:`run_episodes_together`)."""

    def __init__(self, env: Any, td: Any, *, map_name: str, limit: int, record_pedestrians: bool) -> None:
        self.base, self.map_name, self.limit = _base(env), map_name, limit
        n = self.n = self.base.num_envs
        self.pose = td.get("robot_pose").to(torch.float64).cpu()
        self.goal = td.get("goal").to(torch.float64).cpu()
        self.positions: list[list[tuple[float, float]]] = [[(float(p[0]), float(p[1]))] for p in self.pose]
        self.ped_dist: list[list[float]] = [[] for _ in range(n)]
        self.steps = [0] * n
        self.outcome: list[str | None] = [None] * n
        self.causes: list[tuple[str, ...]] = [()] * n
        self.closing: list[tuple[float, float] | None] = [None] * n
        self.bearing: list[float | None] = [None] * n
        self.path = [0.0] * n
        self.active = torch.ones(n, dtype=torch.bool)
        self.record_pedestrians = record_pedestrians
        self.tracks: list[list[tuple[tuple[float, float], ...]]] = [[] for _ in range(n)]
        if record_pedestrians:
            self._record(td, list(range(n)))

    def _record(self, state: Any, worlds: list[int]) -> None:
        xy = state.get("pedestrians")[..., :2].to(torch.float64).cpu()
        xy = torch.where(state.get("pedestrians_active").cpu()[..., None], xy, math.nan)
        for i in worlds:
            self.tracks[i].append(tuple((float(x), float(y)) for x, y in xy[i].tolist()))

    def after_step(self, td: Any, t: int) -> None:
        """Records step ``t`` (0-based) from ``td``, the output of ``env.step``, for the worlds still running."""
        n = self.n
        nxt = td.get("next")
        done = nxt.get("done").reshape(n).cpu()
        ended = {k: nxt.get(("metrics", k)).reshape(n).cpu() for k in OUTCOMES + FAILURE_CAUSES}
        p = nxt.get("robot_pose").cpu()
        closest = nxt.get(("metrics", "closest_pedestrian")).reshape(n).cpu()
        length = nxt.get(("metrics", "path_length")).reshape(n).cpu()
        if self.record_pedestrians:
            self._record(nxt, torch.nonzero(self.active).view(-1).tolist())
        approach: Any = _UNSET
        for i in torch.nonzero(self.active).view(-1).tolist():
            self.steps[i] = t + 1
            self.positions[i].append((float(p[i, 0]), float(p[i, 1])))
            d = float(closest[i])
            self.ped_dist[i].append(d if not math.isnan(d) else math.inf)
            self.path[i] = float(length[i])
            if bool(done[i]) or t + 1 == self.limit:
                # the env's outcome; an episode still running at the evaluation's own step
                # limit is a timeout
                self.outcome[i] = next((k for k in OUTCOMES if bool(ended[k][i])), "timeout")
                if self.outcome[i] == "failure":
                    self.causes[i] = tuple(k for k in FAILURE_CAUSES if bool(ended[k][i]))
                    if "pedestrian" in self.causes[i]:
                        if approach is _UNSET:  # once per step, for all worlds
                            approach = _approach(td, self.base.primitives.actions)
                        if approach is not None:
                            robot, walker, bearing = approach
                            self.closing[i] = (float(robot[i]), float(walker[i]))
                            self.bearing[i] = float(bearing[i])
                self.active[i] = False

    def logs(self, *, spl_reference: str, spl_inflation: float) -> list[EpisodeLog]:
        n, base = self.n, self.base
        pose, goal = self.pose, self.goal
        reference = reference_lengths(base.maps, pose[:, :2], goal, spl_reference=spl_reference,
                                      spl_inflation=spl_inflation)
        dt, tolerance = float(base.config.action_duration), float(base.config.goal_tolerance)
        return [EpisodeLog(
            outcome=self.outcome[i] or "timeout", causes=self.causes[i], steps=self.steps[i], dt=dt,
            path_length=self.path[i], shortest_path=max(reference[i] - tolerance, 0.0),
            pedestrian_distance=tuple(self.ped_dist[i]), map=self.map_name, episode=i,
            positions=tuple(self.positions[i]), goal=(float(goal[i, 0]), float(goal[i, 1])),
            pedestrian_tracks=tuple(self.tracks[i]), pedestrian_closing=self.closing[i],
            pedestrian_bearing=self.bearing[i],
        ) for i in range(n)]


def _act_together(policy: Callable, tds: list[Any]) -> list[Any]:
    """One call of ``policy`` for the worlds of all ``tds``; writes each its ``"action"`` rows."""
    if len(tds) == 1:
        return [policy(tds[0])]
    keys = list(getattr(policy, "in_keys", None) or [])
    if not keys:
        raise ValueError(f"maps_at_once > 1 needs a policy with in_keys (a tensordict module), got {type(policy).__name__}")
    from tentarl.planners.base import RESET_KEYS  # what a planner reads to tell a restarted episode

    keys += [k for k in RESET_KEYS if k not in keys]
    parts = [td.select(*keys, strict=False) for td in tds]
    try:
        joint = torch.cat(parts, 0)
    except (RuntimeError, KeyError) as err:
        shapes = [{str(k): tuple(v.shape) for k, v in p.items(True, True)} for p in parts[:2]]
        raise ValueError(f"maps_at_once > 1: the policy's inputs {keys} differ between the maps' envs "
                         f"(first two: {shapes}); evaluate these maps one at a time") from err
    action = policy(joint).get("action")
    first = 0
    for td in tds:
        n = td.batch_size[0]
        td.set("action", action[first:first + n].to(td.device))
        first += n
    return tds


def map_seeds(seed: int, indices: Sequence[int]) -> list[int]:
    """The env seed of each map, by its index in the full map list: ``seed + index``.

    Examples:
        >>> from tentarl.evaluation.runner import map_seeds
        >>> map_seeds(3, [0, 1, 5])
        [3, 4, 8]
    """
    return [int(seed) + int(k) for k in indices]


def run_episodes_together(
    envs: Sequence[Any],
    policy: Callable,
    *,
    map_names: Sequence[str] | None = None,
    max_steps: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    spl_reference: str = "geodesic",
    spl_inflation: float = 0.2,
    record_pedestrians: bool = False,
) -> list[list[EpisodeLog]]:
    """:func:`run_episodes` on several envs side by side, with one ``policy`` call per step for all.

    Every env is reset once, then all are stepped together until every world of every env has
    ended its first episode; at each step the policy sees the worlds of all envs as one batch
    (the keys it reads, concatenated env after env) and each env gets its own rows of the
    action. Each env keeps its own seed, maps and draws, so every world meets the start, goal
    and walkers it meets in :func:`run_episodes` one env at a time, and a policy that acts on
    each world independently of the others (the planners, a learned policy) takes the same
    actions up to floating-point rounding: a batch of 5 rows and one of 100 can take different
    vector paths through the same kernels (seen with TEB: the last world of a 5-world env
    parted from its one-at-a-time episode by a few centimetres after 20-40 steps; DWA and
    short TEB episodes agree exactly). So the episodes are equivalent draws of the same test,
    not bit-identical ones, in a fraction of the policy calls. That is what makes the batched
    TEB band optimisation affordable on a suite of many maps.

    Args:
        envs: :class:`tentarl.envs.NavigationEnv` s (or ``TransformedEnv`` s around them) with
            the same observation keys and shapes; a world count of their own each.
        policy: as in :func:`run_episodes`; with more than one env, a tensordict module with
            ``in_keys``.
        map_names: one per env, recorded in the logs (default ``""``).
        max_steps, progress, spl_reference, spl_inflation, record_pedestrians: as in
            :func:`run_episodes` (``progress`` counts the worlds of all envs).

    Returns:
        The logs of each env, in env order (world order within each).

    Raises:
        ValueError: no envs, ``map_names`` of another length, an unknown ``spl_reference``, or
            policy inputs whose shapes differ between the envs (naming the keys).

    Examples:
        >>> from tentarl.envs import make_env
        >>> from tentarl.evaluation import run_episodes_together
        >>> from tentarl.planners import make_planner
        >>> envs = [make_env(map=m, num_envs=2, seed=k, max_steps=3, use_depth_camera=False)
        ...         for k, m in enumerate(["t0s", "m1"])]
        >>> logs = run_episodes_together(envs, make_planner("dwa", envs[0]), map_names=["t0s", "m1"])
        >>> [[(e.map, e.steps) for e in env_logs] for env_logs in logs]
        [[('t0s', 3), ('t0s', 3)], [('m1', 3), ('m1', 3)]]
    """
    envs = list(envs)
    if not envs:
        raise ValueError("run_episodes_together: give at least one env")
    names = [""] * len(envs) if map_names is None else list(map_names)
    if len(names) != len(envs):
        raise ValueError(f"map_names: {len(names)} names for {len(envs)} envs")
    if spl_reference not in ("geodesic", "straight"):
        raise ValueError(f"spl_reference must be 'geodesic' or 'straight', got {spl_reference!r}")
    limits = []
    for env in envs:
        cfg = _base(env).config
        limits.append(cfg.max_steps if max_steps is None else min(int(max_steps), cfg.max_steps))
    limit = max(limits)
    if callable(getattr(policy, "reset", None)):  # a planner's per-run state (Planner.reset takes no argument)
        policy.reset()
    tds = [env.reset() for env in envs]
    books = [_Episodes(env, td, map_name=name, limit=lim, record_pedestrians=record_pedestrians)
             for env, td, name, lim in zip(envs, tds, names, limits)]
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for t in range(limit):
            tds = _act_together(policy, tds)
            tds = [env.step(td) for env, td in zip(envs, tds)]  # the root keeps the state at the start of the action
            for book, td in zip(books, tds):
                if bool(book.active.any()):
                    book.after_step(td, t)
            if progress is not None:
                progress(t + 1, sum(int((~b.active).sum()) for b in books))
            if not any(bool(b.active.any()) for b in books):
                break
            tds = [step_mdp(td) for td in tds]
    return [book.logs(spl_reference=spl_reference, spl_inflation=spl_inflation) for book in books]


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
    return run_episodes_together([env], policy, map_names=[map_name], max_steps=max_steps, progress=progress,
                                 spl_reference=spl_reference, spl_inflation=spl_inflation,
                                 record_pedestrians=record_pedestrians)[0]


def evaluate_maps(
    source: PolicySource,
    maps: Sequence[str],
    *,
    episodes: int,
    seed: int = 0,
    seeds: Sequence[int] | None = None,
    max_steps: int | None = None,
    env_options: dict[str, Any] | None = None,
    maps_at_once: int = 1,
    log: Callable[[str], None] | None = None,
) -> dict[str, list[EpisodeLog]]:
    """``episodes`` episodes of ``source`` on each map (one env of ``episodes`` worlds per map).

    The env of map number ``k`` is seeded with ``seed + k`` (or ``seeds[k]``), so every policy
    meets the same starts, goals and pedestrian draws for a given seed.

    Args:
        source: the policy (see :func:`tentarl.evaluation.policies.resolve_policy`).
        maps: map names (or YAML paths).
        episodes: episodes (= parallel worlds) per map.
        seed: base seed.
        seeds: the seed of each map's env instead of ``seed + k`` (one per map): a part of a
            suite evaluated with the seeds its maps have in the whole suite meets the same draws.
        max_steps: episode step limit (default: the env config's, 2,000 as the authors).
        env_options: extra :func:`tentarl.envs.make_env` options.
        maps_at_once: this many maps run side by side with one policy call per step for all
            of them (:func:`run_episodes_together`): the same starts, goals and walkers, the
            same actions up to floating-point rounding, fewer and larger policy calls (what a
            batched planner such as TEB needs to be affordable on a suite).
        log: called with one line per map when it is done.

    Raises:
        ValueError: ``episodes`` or ``maps_at_once`` not an int >= 1, no maps, a bad
            ``max_steps``, ``seeds`` of another length than ``maps``.

    Examples:
        >>> from tentarl.evaluation import evaluate_maps, resolve_policy
        >>> out = evaluate_maps(resolve_policy("tentabot_heuristic", planner_overrides={"sensors": ["lidar"]}),
        ...                     ["t0s"], episodes=1, max_steps=2)
        >>> list(out), len(out["t0s"])
        (['t0s'], 1)
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    if isinstance(maps_at_once, bool) or not isinstance(maps_at_once, int) or maps_at_once < 1:
        raise ValueError(f"maps_at_once must be an int >= 1, got {maps_at_once!r}")
    if not maps:
        raise ValueError("maps: at least one map is needed")
    if seeds is None:
        seeds = map_seeds(seed, range(len(maps)))
    elif len(seeds) != len(maps):
        raise ValueError(f"seeds: {len(seeds)} seeds for {len(maps)} maps")
    opts = dict(env_options or {})
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps must be an int >= 1 or null, got {max_steps!r}")
        opts["max_steps"] = max_steps
    out: dict[str, list[EpisodeLog]] = {}
    for first in range(0, len(maps), maps_at_once):
        chunk = list(maps[first:first + maps_at_once])
        labels = [name if isinstance(name, str) else getattr(name, "name", str(name)) for name in chunk]
        tic = time.monotonic()
        envs: list[Any] = []
        try:
            for k, name in enumerate(chunk):
                envs.append(source.make_env(name, num_envs=episodes, seed=int(seeds[first + k]), **opts))
            if source.kind == "oracle" and source.planner == FORESIGHT:
                # the lower bound: a second env of the same seed, driven knowing the first's walkers
                from tentarl.evaluation.foresight import foresight_episodes

                recorded = list(envs)
                for k, name in enumerate(chunk):
                    envs.append(source.make_env(name, num_envs=episodes, seed=int(seeds[first + k]), **opts))
                logs = [foresight_episodes(rec, env, map_name=label, config=source.planner_config)
                        for rec, env, label in zip(recorded, envs[len(chunk):], labels)]
            elif source.kind == "oracle" and source.planner in FORESIGHT_PREDICTIONS:
                # the same planner on the walkers' present state (constant velocity, social force)
                from tentarl.evaluation.foresight import foresight_episodes

                logs = [foresight_episodes(None, env, map_name=label, config=source.planner_config)
                        for env, label in zip(envs, labels)]
            elif source.kind == "oracle":  # the upper bounds: no policy, the walkers' known future
                from tentarl.evaluation.oracle import ORACLES, oracle_episodes

                logs = [oracle_episodes(env, map_name=label, kinematics=ORACLES[source.planner])
                        for env, label in zip(envs, labels)]
            else:
                logs = run_episodes_together(envs, source.make_policy(envs[0]), map_names=labels)
        finally:
            for env in envs:
                env.close()
        seconds = time.monotonic() - tic
        for label, map_logs in zip(labels, logs):
            out[label] = map_logs
            if log is not None:
                wins = sum(e.success for e in map_logs)
                together = f" ({len(chunk)} maps together)" if len(chunk) > 1 else ""
                log(f"{source.name} on {label}: {wins}/{len(map_logs)} successes, "
                    f"{max(e.steps for e in map_logs)} steps, {seconds:.1f} s{together}")
    return out
