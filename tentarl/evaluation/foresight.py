"""Could this robot have won? A lower bound on success: the real robot, driven with the walkers' future known.

The oracles of :mod:`tentarl.evaluation.oracle` bound success from above with a relaxed robot
(no acceleration limit, cells that drift sideways), so an episode they win may still be lost by
the Turtlebot3. ``policy=foresight`` bounds it from below: it *drives the real robot in the
real env* (the same MuJoCo physics, LiDAR, failure rule and action table as every policy) with
a planner that knows where every walker will be. An episode it wins can be won by a policy of
this robot; its success rate is what perfect prediction of the walkers buys a simple planner.

How: the paper's walkers do not react to the robot, so their paths are fixed by the env's seed.
:func:`record_walker_future` steps one env of the evaluation's seed to the step limit and keeps
every walker's position and heading (:class:`WalkerFuture`); :func:`foresight_episodes` then runs
a second env of the same seed with :class:`ForesightPlanner` and checks at every step that its
walkers are where the record says (a mismatch raises). The planner is sampling model-predictive
control over the action table:

- candidates: ``horizon`` actions each, made of pieces of ``piece`` equal actions drawn
  uniformly from the table, mutations of the previous step's best plan, every constant action,
  and that plan shifted by one action;
- each is rolled out with the drive's model (velocity commands tracked at the drive's
  acceleration limits, :class:`tentarl.sim.robots.DriveConfig`) from the measured pose and velocity;
- a candidate fails at the first action after which its LiDAR lies within ``failure_distance +
  margin`` of a wall, a ground obstacle (a raster at ``resolution``) or a walker's box at that
  step (the box the env places: its size, heading along its velocity), or its footprint
  (``RobotPreset.footprint``: the Turtlebot3's body reaches 0.32 m from its centre, beyond the
  LiDAR's 0.25 m; as discs that cover it) within ``margin`` of a wall or an obstacle, or its
  footprint within ``margin`` of a walker's box;
  the walkers checked are the ``walkers`` nearest over the horizon;
- the best is the one reaching the goal soonest; else, among those that never fail, the one
  ending nearest the goal along the geodesic (the free path around walls and obstacles,
  :class:`tentarl.sim.geodesic.FreeSpace`); else the one that fails latest. Its first action is
  taken, and the rest is kept to start the next step's search.

Its losses are the planner's or the robot's, not proof that the episode is lost: together with
the oracle's upper bound it brackets what any policy of this robot can reach.

Run it as a policy: ``tentarl-eval policy=foresight suite=procedural 'families=[corridor]'
max_steps=800`` writes the same files as any policy. Reacting walkers
(``env.pedestrians_react_to_robot=true``) are refused, as for the oracles.

``policy=foresight_cv`` is the same planner without the foresight
(``ForesightConfig(prediction="constant_velocity")``): it reads each walker's exact present
position and velocity from the env (ground truth, not a sensor) and expects it to carry on at
that velocity over the horizon. It records nothing, so it also runs on reacting walkers. Between
the two lies what knowing the walkers' future is worth to this planner.

``policy=foresight_social`` starts from the same exact present state and runs it on with the
walkers' own social force model (:meth:`tentarl.sim.pedestrians.PedestrianSimulator.forecast`):
every force between walkers and from walls and obstacles, each walker keeping its present
direction and speed as its intention (not its waypoints or goals, which no robot could know). It
asks how much of the gap a model of how walkers avoid each other and the walls closes; it too
runs on reacting walkers (predicted as if they did not react).

``policy=foresight_detected`` has no ground truth about the walkers: it forecasts, with the same
model, the walkers a LiDAR-map people detector finds (:class:`tentarl.transforms.DetectedWalkers`
on the env, as the detected protocol's policies see them; a
:meth:`~tentarl.sim.pedestrians.PedestrianSimulator.for_tracks` simulator of its slots).

Examples:
    >>> from tentarl.envs import make_env
    >>> from tentarl.evaluation.foresight import ForesightConfig, foresight_episodes
    >>> envs = [make_env(map="t0s", num_envs=2, seed=0, max_steps=200, use_depth_camera=False) for _ in range(2)]
    >>> [e.outcome for e in foresight_episodes(envs[0], envs[1], config=ForesightConfig(samples=64))]
    ['success', 'success']
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import torch
from torchrl.envs.utils import step_mdp

from tentarl.evaluation.metrics import EpisodeLog
from tentarl.evaluation.oracle import (FORESIGHT, FORESIGHT_CV, FORESIGHT_DETECTED, FORESIGHT_PREDICTIONS,
                                         FORESIGHT_SOCIAL, check_oracle_env_config)
from tentarl.planners.base import Planner
from tentarl.sim.geodesic import RasterTable
from tentarl.sim.pedestrians import walker_heading

__all__ = ["FORESIGHT", "FORESIGHT_CV", "FORESIGHT_DETECTED", "FORESIGHT_SOCIAL", "PREDICTIONS", "ForesightConfig",
           "ForesightPlanner", "WalkerFuture", "foresight_episodes", "record_walker_future"]

# the footprint is checked against walls and obstacles as this many discs that cover it (the
# Turtlebot3's 0.45 x 0.4 m: radius 0.214 m, reaching at most 1.4 cm beyond its sides)
_FOOTPRINT_DISCS = 3

#: what :attr:`ForesightConfig.prediction` may name
PREDICTIONS = tuple(FORESIGHT_PREDICTIONS.values())



@dataclass(frozen=True, kw_only=True)
class ForesightConfig:
    """Settings of :class:`ForesightPlanner`.

    Args:
        horizon: actions looked ahead (20: 3 s at the Turtlebot3's 0.15 s per action).
        piece: a sampled candidate holds each action for this many steps (divides ``horizon``).
        samples: candidates drawn uniformly per world and step.
        mutations: candidates made from the previous best plan, one piece redrawn from a random
            point on.
        margin: clearance kept beyond the env's ``failure_distance`` (m), for the drive model's
            and the raster's errors.
        resolution: cell size of the static raster and the geodesic field (m).
        substeps: integration steps of the drive model per action.
        walkers: the walkers checked per world and step: those nearest the robot over the horizon
            (with ``"detected_social_force"`` also the detector's slots).
        prediction: where the planner expects the walkers: ``"recorded"`` (their recorded
            future, :func:`record_walker_future`: the lower bound), ``"constant_velocity"``
            (each walker's present position and velocity, from the env's ground truth, carried
            on unchanged over the horizon: what perfect sensing without foresight gives) or
            ``"social_force"`` (the same present state run on by the walkers' own social force
            model, each walker keeping its present direction and speed as its intention:
            :meth:`tentarl.sim.pedestrians.PedestrianSimulator.forecast`; what perfect sensing and
            a perfect model of how walkers avoid each other and the walls give, without their goals)
            or ``"detected_social_force"`` (the walkers a LiDAR-map people detector finds, in the
            env's ``"walkers"`` slots, run on by the same model on a
            :meth:`~tentarl.sim.pedestrians.PedestrianSimulator.for_tracks` simulator: no ground
            truth about the walkers).
        seed: seed of the candidates' draws.

    Examples:
        >>> from tentarl.evaluation.foresight import ForesightConfig
        >>> ForesightConfig().horizon
        20
        >>> ForesightConfig(horizon=10, piece=4)
        Traceback (most recent call last):
        ...
        ValueError: ForesightConfig.piece (4) must divide horizon (10)
    """

    horizon: int = 20
    piece: int = 4
    samples: int = 256
    mutations: int = 64
    margin: float = 0.02
    resolution: float = 0.025
    substeps: int = 3
    walkers: int = 8
    prediction: str = "recorded"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.prediction not in PREDICTIONS:
            raise ValueError(f"ForesightConfig.prediction: unknown {self.prediction!r}; known: {list(PREDICTIONS)}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("str", str):
                continue
            if f.type in ("int", int):
                low = 0 if f.name in ("mutations", "seed") else 1
                if isinstance(v, bool) or not isinstance(v, int) or v < low:
                    raise ValueError(f"ForesightConfig.{f.name} must be an int >= {low}, got {v!r}")
            else:
                low_ok = v >= 0 if f.name == "margin" else v > 0
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not low_ok:
                    raise ValueError(f"ForesightConfig.{f.name} must be a finite number "
                                     f"{'>= 0' if f.name == 'margin' else '> 0'}, got {v!r}")
        if self.horizon % self.piece:
            raise ValueError(f"ForesightConfig.piece ({self.piece}) must divide horizon ({self.horizon})")

    @classmethod
    def for_policy(cls, policy: str, changes: dict[str, Any] | None = None) -> ForesightConfig:
        """The settings of ``policy=foresight`` or ``foresight_cv`` with ``changes`` (``foresight.<field>=value``).

        Raises:
            ValueError: another policy, an unknown setting (naming the known ones), ``prediction``
                (the policy's name sets it) or a bad value.

        Examples:
            >>> from tentarl.evaluation.foresight import ForesightConfig
            >>> ForesightConfig.for_policy("foresight_cv", {"horizon": 30, "piece": 5}).prediction
            'constant_velocity'
            >>> ForesightConfig.for_policy("foresight", {"horizn": 30})  # doctest: +ELLIPSIS
            Traceback (most recent call last):
            ...
            ValueError: foresight: unknown setting 'horizn'; known: ['horizon', 'piece', ...]
        """
        names = FORESIGHT_PREDICTIONS
        if policy not in names:
            raise ValueError(f"foresight: {dict(changes or {})!r} is for policy=" + " or ".join(names)
                             + f", not policy={policy!r}")
        known = [f.name for f in fields(cls) if f.name != "prediction"]
        for key in changes or {}:
            if key == "prediction":
                raise ValueError("foresight.prediction is set by the policy: "
                                 + ", ".join(f"policy={name} ({how})" for name, how in names.items()))
            if key not in known:
                raise ValueError(f"foresight: unknown setting {key!r}; known: {known}")
        return cls(prediction=names[policy], **dict(changes or {}))


@dataclass(frozen=True)
class WalkerFuture:
    """Every walker of ``N`` worlds at steps ``0..T-1`` (step 0: after the reset; step ``t``: after ``t`` actions).

    Attributes:
        positions: ``[T, N, P, 2]`` centres (m, map frame).
        yaw: ``[T, N, P]`` headings of their boxes (rad).
        active: ``[T, N, P]`` bool.
    """

    positions: torch.Tensor
    yaw: torch.Tensor
    active: torch.Tensor

    @property
    def steps(self) -> int:
        """``T``: the steps recorded."""
        return self.positions.shape[0]

    def window(self, first: int, count: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Steps ``first .. first + count - 1`` as ``[N, count, P, ...]`` (past the record: its last step)."""
        index = torch.arange(first, first + count).clamp(max=self.steps - 1)
        return (self.positions[index].transpose(0, 1), self.yaw[index].transpose(0, 1),
                self.active[index].transpose(0, 1))


def _walker_rows(td: Any) -> tuple[torch.Tensor, torch.Tensor]:
    peds = td.get("pedestrians").to(torch.float64).cpu()
    active = td.get("pedestrians_active").cpu().bool()
    return peds, active


def record_walker_future(env: Any, *, steps: int) -> WalkerFuture:
    """Resets ``env`` and steps it ``steps`` times (the robot's actions do not matter to walkers
    that do not react to it), keeping every walker's position and heading.

    A world whose episode ends is stepped on without a reset (``NavigationEnv._step`` never
    resets a world), so its walkers walk on as in an unbroken episode.

    Raises:
        ValueError: walkers that react to the robot (``env.pedestrians_react_to_robot``), or
            ``steps`` below 1.

    Examples:
        >>> from tentarl.envs import make_env
        >>> from tentarl.evaluation.foresight import record_walker_future
        >>> env = make_env(map="m1", num_envs=2, seed=0, max_steps=50, use_depth_camera=False)
        >>> future = record_walker_future(env, steps=10)
        >>> tuple(future.positions.shape), future.steps
        ((11, 2, 2, 2), 11)
    """
    base = getattr(env, "base_env", env)
    check_oracle_env_config(base.config)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps must be an int >= 1, got {steps!r}")
    td = env.reset()
    peds, active = _walker_rows(td)
    positions, headings, actives = [peds[..., :2]], [], [active]
    yaw = torch.zeros(peds.shape[:2], dtype=torch.float64)
    yaw = walker_heading(peds[..., 2:4], yaw)
    headings.append(yaw)
    action = torch.zeros(base.num_envs, dtype=torch.int64)
    for _ in range(steps):
        out = env.step(td.set("action", action))
        td = step_mdp(out)
        peds, active = _walker_rows(td)
        yaw = walker_heading(peds[..., 2:4], yaw)
        positions.append(peds[..., :2])
        headings.append(yaw)
        actives.append(active)
    return WalkerFuture(positions=torch.stack(positions), yaw=torch.stack(headings), active=torch.stack(actives))


def _cover_discs(x0: float, x1: float, y0: float, y1: float, *, count: int) -> tuple[torch.Tensor, float]:
    """``count`` discs along the rectangle ``[x0, x1] x [y0, y1]`` that cover it: centres ``[count, 2]`` and radius."""
    step = (x1 - x0) / count
    centres = torch.stack([x0 + step * (torch.arange(count, dtype=torch.float64) + 0.5),
                           torch.full((count,), (y0 + y1) / 2, dtype=torch.float64)], dim=-1)
    return centres, math.hypot(step / 2, (y1 - y0) / 2)


def _goal_fields(maps: list, goals: torch.Tensor, *, resolution: float, inflation: float) -> RasterTable:
    """The geodesic distance (m) to each world's goal from every cell of its map (``inf`` where
    blocked, unreachable or beyond the map): one search per map for all its worlds' goals."""
    from tentarl.sim.geodesic import free_space

    rasters: list = [None] * len(maps)
    worlds: dict[Any, list[int]] = {}
    for i, spec in enumerate(maps):
        worlds.setdefault(spec, []).append(i)
    for spec, rows in worlds.items():
        fs = free_space(spec, resolution=resolution, inflation=inflation)
        fields_ = torch.from_numpy(fs.distance_fields(goals[rows].tolist()))
        for i, values in zip(rows, fields_):
            rasters[i] = (fs.origin, values)
    return RasterTable(rasters, resolution=resolution)


def _clearance_fields(maps: list, *, resolution: float) -> RasterTable:
    """A lower bound of the distance (m) from any point of each cell of each world's map to the
    nearest wall or ground obstacle: the distance between the cell's centre and the nearest
    blocked cell centre of :func:`tentarl.sim.geodesic.occupancy_raster`, less a cell's diagonal
    (half of it for a point of the cell, half for the obstacle's surface from the nearest centre
    inside it). Beyond the raster (the map's bounds and a margin, all blocked) it reads its edge."""
    from scipy import ndimage

    from tentarl.sim.geodesic import occupancy_raster

    done: dict[Any, tuple[tuple[float, float], torch.Tensor]] = {}
    for spec in maps:
        if spec not in done:
            blocked, origin = occupancy_raster(spec, resolution=resolution, inflation=0.0)
            rounding = resolution * math.sqrt(2.0)
            done[spec] = (origin, torch.from_numpy(ndimage.distance_transform_edt(~blocked) * resolution - rounding))
    return RasterTable([done[spec] for spec in maps], resolution=resolution)


def _headings(now: torch.Tensor, ahead: torch.Tensor) -> torch.Tensor:
    """``[N, H, P]`` the walkers' box headings along a forecast's velocities ``ahead`` ``[N, H, P, 2]``,
    from their present velocities ``now`` ``[N, P, 2]`` (:func:`walker_heading`)."""
    yaw = [walker_heading(now, torch.zeros(now.shape[:2], dtype=now.dtype))]
    for step in range(ahead.shape[1]):
        yaw.append(walker_heading(ahead[:, step], yaw[-1]))
    return torch.stack(yaw[1:], dim=1)


class ForesightPlanner(Planner):
    """Sampling model-predictive control with the walkers' future known (see the module docstring).

    Args:
        env: the env it drives (a :class:`tentarl.envs.NavigationEnv` or a ``TransformedEnv``).
        future: the walkers of ``env``'s episodes (:func:`record_walker_future` on an env of the
            same seed); only with ``config.prediction="recorded"``.
        config: its settings. With ``prediction="social_force"`` the planner forecasts from
            ``env.pedestrian_sim`` (:meth:`~tentarl.sim.pedestrians.PedestrianSimulator.forecast`,
            with each walker's acceleration over the last step).

    Raises:
        ValueError: a ``future`` of another world count than ``env``; at a step, walkers that are
            not where ``future`` says (the envs' seeds or conditions differ, or walkers react).
    """

    def __init__(self, env: Any, future: WalkerFuture | None = None, *, config: ForesightConfig | None = None) -> None:
        base = getattr(env, "base_env", env)
        super().__init__(base.primitives, in_keys=["robot_pose", "robot_velocity", "goal", "pedestrians",
                                                   "pedestrians_active"])
        self.config = config or ForesightConfig()
        recorded = self.config.prediction == "recorded"
        if recorded and future is None:
            raise ValueError("ForesightPlanner: prediction='recorded' needs the walkers' future "
                             "(record_walker_future on an env of the same seed)")
        if not recorded and future is not None:
            raise ValueError(f"ForesightPlanner: prediction={self.config.prediction!r} reads the walkers' present "
                             "state; give no future")
        if future is not None and future.positions.shape[1] != base.num_envs:
            raise ValueError(f"future: {future.positions.shape[1]} worlds recorded for an env of {base.num_envs}")
        cfg = base.config
        self.future = future
        self.pedestrian_sim = base.pedestrian_sim if self.config.prediction == "social_force" else None
        self.maps = list(base.maps)
        self.tracks = None  # the model of the detected walkers
        if self.config.prediction == "detected_social_force":
            from tentarl.sim.pedestrians import PedestrianSimulator

            self.in_keys = [*self.in_keys, "walkers"]
            self.tracks = PedestrianSimulator.for_tracks(self.maps, self.config.walkers)
        self.half_size = torch.tensor([[m.pedestrian_size[0] / 2, m.pedestrian_size[1] / 2] for m in self.maps],
                                      dtype=torch.float64)
        self.dt = float(cfg.action_duration)
        self.near = float(cfg.failure_distance) + self.config.margin
        self.goal_tolerance = float(cfg.goal_tolerance)
        self.lidar_origin = torch.tensor(base.lidar_origin, dtype=torch.float64)
        drive = base.robot_model.config.drive
        self.accel = torch.tensor([drive.max_linear_acceleration, drive.max_angular_acceleration], dtype=torch.float64)
        self.v_max = float(self.action_table[:, 0].abs().max())
        self.clearance = _clearance_fields(self.maps, resolution=self.config.resolution)
        (x0, x1), (y0, y1) = self.footprint = tuple(tuple(map(float, r)) for r in base.robot.footprint[:2])
        discs, self.disc_radius = _cover_discs(x0, x1, y0, y1, count=_FOOTPRINT_DISCS)
        self._points = torch.cat([self.lidar_origin[None], discs])  # the LiDAR, then the discs' centres
        self.generator = torch.Generator().manual_seed(self.config.seed)
        self.steps = 0
        self.plans: torch.Tensor | None = None
        self.goals: RasterTable | None = None
        self._last_walker_velocity: torch.Tensor | None = None
        #: ``[N]`` the steps at which no candidate stayed clear over the whole horizon (a diagnostic)
        self.unsafe_steps = torch.zeros(base.num_envs, dtype=torch.int64)

    def reset(self) -> None:
        super().reset()
        self.steps, self.plans, self.goals = 0, None, None
        self._last_walker_velocity = None

    def reset_state(self, mask: torch.Tensor, tensordict: Any) -> None:
        if not bool(mask.all()):
            raise ValueError("ForesightPlanner plans one episode per world from its start: every world must "
                             "start together (one reset of the env)")
        self.steps, self._last_walker_velocity = 0, None
        goal = tensordict.get("goal").to(torch.float64).cpu()
        self.goals = _goal_fields(self.maps, goal, resolution=self.config.resolution * 2, inflation=self.near)
        stop = int((self.action_table[:, 0].abs() + self.action_table[:, 1].abs()).argmin())
        self.plans = torch.full((goal.shape[0], self.config.horizon), stop, dtype=torch.int64)
        self.unsafe_steps = torch.zeros(goal.shape[0], dtype=torch.int64)

    def _check_walkers(self, tensordict: Any) -> None:
        peds, active = _walker_rows(tensordict)
        t = min(self.steps, self.future.steps - 1)
        rec, rec_active = self.future.positions[t], self.future.active[t]
        both = active & rec_active
        off = torch.where(both, (peds[..., :2] - rec).norm(dim=-1), torch.zeros((), dtype=torch.float64))
        parted = ((active != rec_active) | (off > 1e-4)).any(-1)  # [N]
        if bool(parted.any()):
            world = int(parted.nonzero()[0])
            raise ValueError(f"foresight: at step {self.steps} the walkers of world {world} are not where the "
                             "recorded future has them; the envs must share seed, maps and conditions, and "
                             "walkers must not react to the robot")

    def _candidates(self, n: int) -> torch.Tensor:
        c, k, g = self.config, self.action_table.shape[0], self.generator
        pieces = c.horizon // c.piece
        drawn = torch.randint(k, (n, c.samples, pieces), generator=g).repeat_interleave(c.piece, dim=-1)
        shifted = torch.cat([self.plans[:, 1:], self.plans[:, -1:]], dim=1)
        mutated = shifted[:, None].repeat(1, c.mutations, 1)
        if c.mutations:
            start = torch.randint(c.horizon, (n, c.mutations, 1), generator=g)
            fresh = torch.randint(k, (n, c.mutations, 1), generator=g)
            mutated = torch.where(torch.arange(c.horizon) >= start, fresh, mutated)
        constant = torch.arange(k)[None, :, None].expand(n, k, c.horizon)
        return torch.cat([shifted[:, None], mutated, drawn, constant], dim=1)  # [N, K, H]

    def _rollout(self, pose: torch.Tensor, velocity: torch.Tensor, plans: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Poses ``[N, K, H, 3]`` after each action of ``plans`` from ``pose`` ``[N, 3]`` at ``velocity`` ``[N, 2]``."""
        n, k, h = plans.shape
        command = self.action_table.to(torch.float64)[plans]  # [N, K, H, 2]
        sub = self.dt / self.config.substeps
        bound = self.accel * sub
        x = pose[:, None, 0].expand(n, k).clone()
        y = pose[:, None, 1].expand(n, k).clone()
        yaw = pose[:, None, 2].expand(n, k).clone()
        vw = velocity[:, None, :].expand(n, k, 2).clone()
        out = []
        for step in range(h):
            for _ in range(self.config.substeps):
                vw = vw + torch.maximum(torch.minimum(command[:, :, step] - vw, bound), -bound)
                mid = yaw + 0.5 * vw[..., 1] * sub
                x = x + vw[..., 0] * torch.cos(mid) * sub
                y = y + vw[..., 0] * torch.sin(mid) * sub
                yaw = yaw + vw[..., 1] * sub
            out.append(torch.stack([x, y, yaw], dim=-1))
        return torch.stack(out, dim=2), command

    def _expected_walkers(self, tensordict: Any) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Where the walkers will be after each action of the horizon: ``[N, H, P, 2]`` positions,
        ``[N, H, P]`` headings and active flags (recorded, carried on at constant velocity, or run
        on by the social force model)."""
        h = self.config.horizon
        if self.future is not None:
            return self.future.window(self.steps + 1, h)
        if self.tracks is not None:  # the detected walkers, in the world frame, run on by the model
            from tentarl.transforms.privileged import WALKER_FEATURES, walkers_in_world_frame

            pose = tensordict.get("robot_pose").to(torch.float64).cpu()
            velocity = tensordict.get("robot_velocity").to(torch.float64).cpu()
            slots = tensordict.get("walkers").to(torch.float64).cpu()
            if slots.shape[-1] != self.tracks.num_pedestrians * len(WALKER_FEATURES):
                raise ValueError(f"foresight_detected: the env's 'walkers' hold {slots.shape[-1]} values, the planner "
                                 f"expects foresight.walkers={self.tracks.num_pedestrians} slots of "
                                 f"{len(WALKER_FEATURES)}")
            xy, v, present = walkers_in_world_frame(pose, velocity, slots.unflatten(-1, (-1, len(WALKER_FEATURES))))
            pos, vel = self.tracks.forecast(h, self.dt, positions=xy, velocities=v, active=present)
            return pos, _headings(v, vel), present[:, None].expand(-1, h, -1)
        peds, active = _walker_rows(tensordict)
        if self.pedestrian_sim is not None:
            # their accelerations over the last step (none yet at the first: steady motion)
            velocity, last = peds[..., 2:4], self._last_walker_velocity
            acceleration = None if last is None else (velocity - last) / self.dt
            self._last_walker_velocity = velocity
            sim = self.pedestrian_sim
            ahead = sim.forecast(h, self.dt, acceleration=None if acceleration is None
                                 else acceleration.to(device=sim.device, dtype=sim.dtype))
            pos, vel = (t.to(torch.float64).cpu() for t in ahead)
            return pos, _headings(peds[..., 2:4], vel), active[:, None].expand(-1, h, -1)
        ahead = torch.arange(1, h + 1, dtype=torch.float64)[None, :, None, None] * self.dt
        pos = peds[:, None, :, :2] + ahead * peds[:, None, :, 2:4]
        yaw = walker_heading(peds[..., 2:4], torch.zeros(peds.shape[:2], dtype=torch.float64))[:, None].expand(-1, h, -1)
        return pos, yaw, active[:, None].expand(-1, h, -1)

    def _walker_failures(self, lidar: torch.Tensor, poses: torch.Tensor,
                         walkers: tuple[torch.Tensor, torch.Tensor, torch.Tensor]) -> torch.Tensor:
        """``[N, K, H]`` whether a walker's box (at that step) comes within ``near`` of the LiDAR or
        within ``margin`` of the footprint."""
        pos, yaw, active = walkers  # [N, H, P, ...]
        n, k, h = lidar.shape[:3]
        if pos.shape[2] == 0 or not bool(active.any()):
            return torch.zeros(n, k, h, dtype=torch.bool)
        # the walkers that can come near in the horizon: those nearest (over the window) to the robot now
        here = poses[:, 0, 0, None, None, :2]  # [N, 1, 1, 2]
        m = min(self.config.walkers, pos.shape[2])
        nearest = (pos - here).norm(dim=-1).masked_fill(~active, torch.inf).min(dim=1).values.topk(m, largest=False).indices
        take = nearest[:, None, :].expand(n, h, m)
        pos = pos.gather(2, take[..., None].expand(n, h, m, 2))[:, None]  # [N, 1, H, M, 2]
        yaw, active = yaw.gather(2, take)[:, None], active.gather(2, take)[:, None]  # [N, 1, H, M]
        half = self.half_size[:, None, None, None, :]  # [N, 1, 1, 1, 2]
        # the LiDAR to each walker's box, in the walker's frame
        d = lidar[:, :, :, None, :] - pos
        c, s = torch.cos(yaw), torch.sin(yaw)
        along, across = c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]
        to_box = torch.hypot((along.abs() - half[..., 0]).clamp(min=0), (across.abs() - half[..., 1]).clamp(min=0))
        # the footprint against each walker's box grown by the margin: they overlap unless one of
        # the four axes of the two boxes separates them (the separating axis theorem)
        (x0, x1), (y0, y1) = self.footprint
        theta = poses[..., 2, None]  # [N, K, H, 1]
        ct, st = torch.cos(theta), torch.sin(theta)
        centre = poses[..., None, :2] + torch.stack([ct * (x0 + x1) / 2 - st * (y0 + y1) / 2,
                                                     st * (x0 + x1) / 2 + ct * (y0 + y1) / 2], dim=-1)
        r = pos - centre  # [N, K, H, M, 2]
        rx, ry = (x1 - x0) / 2, (y1 - y0) / 2
        wx, wy = half[..., 0] + self.config.margin, half[..., 1] + self.config.margin
        cd, sd = (c * ct + s * st).abs(), (s * ct - c * st).abs()  # |cos|, |sin| of the walker's yaw less the robot's
        apart = (((ct * r[..., 0] + st * r[..., 1]).abs() > rx + wx * cd + wy * sd)
                 | ((-st * r[..., 0] + ct * r[..., 1]).abs() > ry + wx * sd + wy * cd)
                 | ((c * r[..., 0] + s * r[..., 1]).abs() > rx * cd + ry * sd + wx)
                 | ((-s * r[..., 0] + c * r[..., 1]).abs() > rx * sd + ry * cd + wy))
        hit = ((to_box < self.near) | ~apart) & active
        return hit.any(-1)

    def plan(self, tensordict: Any) -> torch.Tensor:
        if self.future is not None:
            self._check_walkers(tensordict)
        pose = tensordict.get("robot_pose").to(torch.float64).cpu()
        velocity = tensordict.get("robot_velocity").to(torch.float64).cpu()
        goal = tensordict.get("goal").to(torch.float64).cpu()
        n, h = pose.shape[0], self.config.horizon
        plans = self._candidates(n)
        poses, _ = self._rollout(pose, velocity, plans)
        c, s = torch.cos(poses[..., 2])[..., None], torch.sin(poses[..., 2])[..., None]
        local = self._points  # [1 + D, 2]: the LiDAR, then the footprint's discs
        points = torch.stack([poses[..., 0, None] + c * local[:, 0] - s * local[:, 1],
                              poses[..., 1, None] + s * local[:, 0] + c * local[:, 1]], dim=-1)  # [N, K, H, 1 + D, 2]
        room = self.clearance(points)  # [N, K, H, 1 + D]
        lidar = points[..., 0, :]
        bad = (room[..., 0] < self.near) | (room[..., 1:] < self.disc_radius + self.config.margin).any(-1) \
            | self._walker_failures(lidar, poses, self._expected_walkers(tensordict))
        steps = torch.arange(h)
        first_bad = torch.where(bad, steps, h).min(dim=-1).values
        arrived = (poses[..., :2] - goal[:, None, None]).norm(dim=-1) <= self.goal_tolerance - 0.02
        first_goal = torch.where(arrived, steps, h).min(dim=-1).values
        to_go = self.goals(poses[:, :, -1, :2]) / (self.v_max * self.dt)  # in actions at top speed
        cost = torch.where(first_goal < first_bad, first_goal.to(torch.float64),
                           torch.where(first_bad >= h, h + to_go, 1e6 - 1e3 * first_bad + to_go.clamp(max=1e3)))
        best = cost.argmin(dim=-1)
        rows = torch.arange(n)
        chosen = plans[rows, best]
        self.unsafe_steps += first_bad[rows, best] < h
        self.plans = chosen
        self.steps += 1
        self.last_commands = self.action_table[chosen[:, 0]]
        return chosen[:, 0]


def foresight_episodes(record_env: Any | None, env: Any, *, map_name: str = "", max_steps: int | None = None,
                       config: ForesightConfig | None = None, spl_reference: str = "geodesic",
                       spl_inflation: float = 0.2) -> list[EpisodeLog]:
    """One episode per world of ``env`` driven by :class:`ForesightPlanner`.

    Args:
        record_env: an env of the same maps, seed and conditions as ``env``, stepped first to
            record the walkers' future (:func:`record_walker_future`); left reset and stepped.
            ``None`` with another ``config.prediction`` (nothing is recorded).
        env: the env the planner drives (its episodes are the evaluation's).
        map_name, max_steps, spl_reference, spl_inflation: as in :func:`tentarl.evaluation.run_episodes`.
        config: the planner's settings.

    Raises:
        ValueError: walkers that react to the robot; walkers of ``env`` that leave the recorded
            paths (named by world and step).
    """
    from tentarl.evaluation.runner import run_episodes

    base = getattr(env, "base_env", env)
    limit = base.config.max_steps if max_steps is None else min(int(max_steps), base.config.max_steps)
    config = config or ForesightConfig()
    future = record_walker_future(record_env, steps=limit) if config.prediction == "recorded" else None
    planner = ForesightPlanner(env, future, config=config)
    return run_episodes(env, planner, map_name=map_name, max_steps=limit, spl_reference=spl_reference,
                        spl_inflation=spl_inflation)
