"""Timed Elastic Band (Roesmann et al., 2012/2017) on the 2D LiDAR points, optimised with torch.

The band of one world is a sequence of ``n`` poses ``s_i = (x_i, y_i, yaw_i)`` in R and ``n - 1``
time intervals ``dT_i > 0``. The first pose is the robot (the origin of R, fixed); the last
position is the local goal: the goal, or the point ``local_goal_distance`` along the straight
line to it when it is farther (fixed; its yaw is free). The objective is a weighted sum of
squared soft-constraint violations, as in TEB:

* travel time ``sum dT_i`` (``w_time``);
* obstacle clearance: every pose and segment midpoint at least ``min_obstacle_distance`` from
  every LiDAR point (``w_obstacle``);
* velocity limits: ``v_i = forward displacement / dT_i`` in ``[0, v_max]`` and
  ``|w_i| = |yaw_{i+1} - yaw_i| / dT_i <= w_max`` (``w_velocity``);
* acceleration limits on consecutive velocities (the first from the measured velocity)
  (``w_acceleration``);
* differential-drive kinematics: the non-holonomic constraint
  ``|(cos yaw_i + cos yaw_{i+1}) dy_i - (sin yaw_i + sin yaw_{i+1}) dx_i| = 0`` (both poses on
  one circular arc) (``w_kinematics``) and forward driving (``w_forward``).

All worlds and several initial bands per world (a straight line to the local goal, bands bent
sideways by ``homotopy_offsets``, and the previous step's solution, warm-started) are optimised
together by Adam with autograd for ``iterations`` steps; the band of least cost wins (the
warm-started one with a discount, ``selection_hysteresis``, so the robot keeps its side). Its first
segment gives the command ``(v, w)`` (arc length and turn over ``dT_0``), snapped to the nearest
row of the action table. As in TEB, the chosen band is checked for feasibility over its first
``feasibility_distance`` metres (no pose closer than ``collision_distance`` to a LiDAR point);
an infeasible band (e.g. the goal behind a wall) makes the robot stop and turn towards the
farthest LiDAR return instead.

Examples:
    >>> from tentarl.planners import TEBConfig
    >>> TEBConfig().num_poses, TEBConfig().iterations
    (12, 30)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDictBase

from tentarl.planners.base import (
    LIDAR_POINTS,
    LIDAR_VALID,
    Planner,
    check_nonnegative,
    check_positive,
    goal_in_robot_frame_xy,
    lidar_points_2d,
    snap_to_table,
)
from tentarl.primitives import MotionPrimitives

__all__ = ["TEBConfig", "TEBPlanner", "band_cost", "nearest_distance"]


@dataclass(kw_only=True)
class TEBConfig:
    """Parameters of :class:`TEBPlanner`; the defaults are the shipped parameters (``planner=<name>``).

    Args:
        num_poses: poses of the band, start and local goal included.
        local_goal_distance: the band ends at most this far away, on the line to the goal (m).
        min_obstacle_distance: poses and segment midpoints closer to a LiDAR point are penalised
            (m; the env fails an episode when a LiDAR range drops below 0.25 m).
        iterations: Adam steps per control step.
        learning_rate: Adam step size.
        homotopy_offsets: sideways bends of the initial bands, as fractions of the band length
            (0 is the straight line); one band per entry, plus the warm start.
        warm_start: also start from the previous step's best band (moved into the new R).
        selection_hysteresis: the warm-started band's cost is multiplied by this when the best
            band is chosen (< 1 keeps the robot on its side of an obstacle instead of switching
            sides from one step to the next; 1: no preference).
        max_linear_velocity: ``v_max`` (m/s); ``None``: the action table's largest ``v``.
        max_angular_velocity: ``w_max`` (rad/s); ``None``: the action table's largest ``|w|``.
        max_linear_acceleration: (m/s^2); ``None``: the env robot's drive limit.
        max_angular_acceleration: (rad/s^2); ``None``: the env robot's drive limit.
        min_time_step: smallest ``dT`` (s).
        collision_distance: feasibility check: the best band is infeasible when a pose or
            segment midpoint within ``feasibility_distance`` of the robot (along the band) is
            closer than this to a LiDAR point (m); then the robot stops (slowest table row) and
            turns at half its angular limit towards the farthest LiDAR return (as TEB's
            recovery). The env fails an
            episode when a LiDAR range drops below 0.25 m.
        feasibility_distance: how far along the band the feasibility check looks (m).
        w_time: weight of the travel time.
        w_obstacle: weight of the clearance violations.
        w_velocity: weight of the velocity-limit violations.
        w_acceleration: weight of the acceleration-limit violations.
        w_kinematics: weight of the non-holonomic constraint.
        w_forward: weight of driving backwards.
        beam_stride: use every n-th LiDAR beam.

    Examples:
        >>> from tentarl.planners import TEBConfig
        >>> TEBConfig(homotopy_offsets=(0.0, 0.3)).homotopy_offsets
        (0.0, 0.3)
        >>> TEBConfig(num_poses=2)
        Traceback (most recent call last):
        ...
        ValueError: teb.num_poses must be an int >= 3, got 2
    """

    num_poses: int = 12
    local_goal_distance: float = 3.0
    min_obstacle_distance: float = 0.4
    iterations: int = 30
    learning_rate: float = 0.05
    homotopy_offsets: tuple[float, ...] = (0.0, -0.35, 0.35, -0.7, 0.7)
    warm_start: bool = True
    selection_hysteresis: float = 0.8
    max_linear_velocity: float | None = None
    max_angular_velocity: float | None = None
    max_linear_acceleration: float | None = None
    max_angular_acceleration: float | None = None
    min_time_step: float = 0.02
    collision_distance: float = 0.3
    feasibility_distance: float = 1.0
    w_time: float = 1.0
    w_obstacle: float = 200.0
    w_velocity: float = 20.0
    w_acceleration: float = 1.0
    w_kinematics: float = 500.0
    w_forward: float = 50.0
    beam_stride: int = 2

    def __post_init__(self) -> None:
        p = "teb"
        for name, lo in (("num_poses", 3), ("iterations", 1), ("beam_stride", 1)):
            v = getattr(self, name)
            if v < lo:
                raise ValueError(f"{p}.{name} must be an int >= {lo}, got {v!r}")
        for name in ("local_goal_distance", "min_obstacle_distance", "learning_rate", "min_time_step",
                     "selection_hysteresis", "collision_distance", "feasibility_distance"):
            check_positive(p, name, getattr(self, name))
        for name in ("max_linear_velocity", "max_angular_velocity", "max_linear_acceleration",
                     "max_angular_acceleration"):
            if getattr(self, name) is not None:
                check_positive(p, name, getattr(self, name))
        for name in ("w_time", "w_obstacle", "w_velocity", "w_acceleration", "w_kinematics", "w_forward"):
            check_nonnegative(p, name, getattr(self, name))
        offsets = tuple(self.homotopy_offsets)
        if not offsets or not all(math.isfinite(o) for o in offsets):
            raise ValueError(f"{p}.homotopy_offsets must be a non-empty list of finite numbers, got {list(offsets)}")
        self.homotopy_offsets = tuple(float(o) for o in offsets)


def _wrap(a: torch.Tensor) -> torch.Tensor:
    return torch.atan2(torch.sin(a), torch.cos(a))


def _hinge(x: torch.Tensor) -> torch.Tensor:
    return torch.relu(x).square()


def _resample(xy: torch.Tensor, n: int) -> torch.Tensor:
    """``n`` points evenly spaced by arc length along the polylines ``xy [N, m, 2]`` (ends kept)."""
    seg = (xy[:, 1:] - xy[:, :-1]).norm(dim=-1)  # [N, m-1]
    cum = torch.cat([torch.zeros(xy.shape[0], 1, dtype=xy.dtype), seg.cumsum(-1)], -1)  # [N, m]
    target = torch.linspace(0, 1, n, dtype=xy.dtype)[None] * cum[:, -1:]  # [N, n]
    hi = torch.searchsorted(cum.contiguous(), target.contiguous(), right=False).clamp(1, xy.shape[1] - 1)
    lo = hi - 1
    c_lo, c_hi = cum.gather(1, lo), cum.gather(1, hi)
    t = ((target - c_lo) / (c_hi - c_lo).clamp_min(1e-9)).clamp(0, 1)[..., None]
    p_lo = xy.gather(1, lo[..., None].expand(-1, -1, 2))
    p_hi = xy.gather(1, hi[..., None].expand(-1, -1, 2))
    out = p_lo + t * (p_hi - p_lo)
    out[:, 0], out[:, -1] = xy[:, 0], xy[:, -1]
    return out


def nearest_distance(probes: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Distance ``[..., P]`` of each probe ``[..., P, 2]`` to its nearest point of ``points [..., B, 2]``.

    The nearest point is found without autograd; only the distance to it carries a gradient
    (the gradient of a minimum), which keeps the backward pass small.

    Examples:
        >>> import torch
        >>> from tentarl.planners.teb import nearest_distance
        >>> nearest_distance(torch.tensor([[0.0, 0.0], [2.0, 0.0]]), torch.tensor([[1.0, 0.0], [2.0, 0.5]])).tolist()
        [1.0, 0.5]
    """
    lead = torch.broadcast_shapes(probes.shape[:-2], points.shape[:-2])
    probes = probes.expand(*lead, *probes.shape[-2:])
    points = points.expand(*lead, *points.shape[-2:])
    with torch.no_grad():
        # per coordinate: the same sums as ((p - q) ** 2).sum(-1), without the [..., P, B, 2] tensor
        p = probes.detach()
        dx = p[..., :, None, 0] - points[..., None, :, 0]
        dy = p[..., :, None, 1] - points[..., None, :, 1]
        idx = (dx * dx + dy * dy).argmin(-1)  # [..., P]
    nearest = points.gather(-2, idx[..., None].expand(*idx.shape, 2))
    return (probes - nearest).square().sum(-1).clamp_min(1e-12).sqrt()


def band_cost(
    xy: torch.Tensor,
    yaw: torch.Tensor,
    dt: torch.Tensor,
    points: torch.Tensor,
    velocity0: torch.Tensor,
    *,
    config: TEBConfig,
    limits: tuple[float, float, float, float],
) -> torch.Tensor:
    """TEB objective ``[...]`` of bands ``xy [..., n, 2]``, ``yaw [..., n]``, ``dt [..., n-1]``.

    Args:
        xy: positions (R), first = robot, last = local goal.
        yaw: headings.
        dt: time intervals (> 0).
        points: LiDAR points ``[..., B, 2]`` (far away where invalid).
        velocity0: measured ``(v, w)`` ``[..., 2]`` (start of the acceleration terms).
        config: the weights and distances.
        limits: ``(v_max, w_max, a_v, a_w)``.

    Examples:
        >>> import torch
        >>> from tentarl.planners.teb import TEBConfig, band_cost
        >>> xy = torch.stack([torch.linspace(0, 2, 5), torch.zeros(5)], -1)[None]
        >>> far = torch.full((1, 3, 2), 1e3)
        >>> near = torch.tensor([[[1.0, 0.1], [1e3, 1e3], [1e3, 1e3]]])
        >>> args = dict(config=TEBConfig(), limits=(0.5, 2.0, 2.5, 10.0))
        >>> free = band_cost(xy, torch.zeros(1, 5), torch.ones(1, 4), far, torch.tensor([[0.5, 0.0]]), **args)
        >>> blocked = band_cost(xy, torch.zeros(1, 5), torch.ones(1, 4), near, torch.tensor([[0.5, 0.0]]), **args)
        >>> round(float(free), 3), bool(blocked > free + 10)
        (4.0, True)
    """
    c = config
    v_max, w_max, a_v, a_w = limits
    seg = xy[..., 1:, :] - xy[..., :-1, :]  # [..., n-1, 2]
    c0, s0 = torch.cos(yaw[..., :-1]), torch.sin(yaw[..., :-1])
    c1, s1 = torch.cos(yaw[..., 1:]), torch.sin(yaw[..., 1:])
    # non-holonomic: both poses on one arc; forward: displacement along the heading
    kin = (c0 + c1) * seg[..., 1] - (s0 + s1) * seg[..., 0]
    forward = c0 * seg[..., 0] + s0 * seg[..., 1]
    dyaw = _wrap(yaw[..., 1:] - yaw[..., :-1])
    length = seg.norm(dim=-1)
    v = torch.where(forward >= 0, length, -length) / dt
    w = dyaw / dt
    cost = c.w_time * dt.sum(-1)
    cost = cost + c.w_kinematics * kin.square().sum(-1) + c.w_forward * _hinge(-forward).sum(-1)
    cost = cost + c.w_velocity * (_hinge(v - v_max) + _hinge(-v) + _hinge(w.abs() - w_max)).sum(-1)
    v_all = torch.cat([velocity0[..., :1], v], -1)
    w_all = torch.cat([velocity0[..., 1:], w], -1)
    dt_mid = torch.cat([dt[..., :1], 0.5 * (dt[..., 1:] + dt[..., :-1])], -1)
    acc_v = (v_all[..., 1:] - v_all[..., :-1]) / dt_mid
    acc_w = (w_all[..., 1:] - w_all[..., :-1]) / dt_mid
    cost = cost + c.w_acceleration * (_hinge(acc_v.abs() - a_v) + _hinge(acc_w.abs() - a_w)).sum(-1)
    # clearance of the poses (not the fixed start) and the segment midpoints
    probes = torch.cat([xy[..., 1:, :], 0.5 * (xy[..., 1:, :] + xy[..., :-1, :])], -2)
    cost = cost + c.w_obstacle * _hinge(c.min_obstacle_distance - nearest_distance(probes, points)).sum(-1)
    return cost


class TEBPlanner(Planner):
    """Timed-elastic-band planner over the LiDAR points (see the module docstring).

    Reads ``("sensors", "lidar_points")``, ``("sensors", "lidar_valid")``, ``"robot_pose"``,
    ``"goal"`` and ``"robot_velocity"``; writes ``"action"`` ``[N]``. Keeps the last best band
    per world (world frame) for the warm start; cleared when a world's episode starts.

    Args:
        primitives: the env's motion primitives (the action table; its limits are the default
            velocity limits).
        config: the parameters (default :class:`TEBConfig`).
        max_linear_acceleration: the robot's ``a_v`` when the config leaves it ``None``.
        max_angular_acceleration: the robot's ``a_w`` when the config leaves it ``None``.
        beam_angles: ``[B]`` LiDAR beam angles in R (``env.lidar.angles``), used by the recovery
            turn to find open space in beams without a return; ``None``: a full circle from
            straight ahead, counter-clockwise.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.planners import TEBConfig, TEBPlanner
        >>> from tentarl.primitives import MotionPrimitives
        >>> prims = MotionPrimitives.from_preset("turtlebot3")
        >>> planner = TEBPlanner(prims, config=TEBConfig(iterations=10))
        >>> td = TensorDict({("sensors", "lidar_points"): torch.zeros(1, 8, 3),
        ...                  ("sensors", "lidar_valid"): torch.zeros(1, 8, dtype=torch.bool),
        ...                  "robot_pose": torch.zeros(1, 3), "goal": torch.tensor([[4.0, 0.0]]),
        ...                  "robot_velocity": torch.tensor([[0.5, 0.0]])}, [1])
        >>> v, w = prims.actions[planner(td)["action"][0]].tolist()
        >>> v > 0.3, abs(w) < 0.5
        (True, True)
    """

    def __init__(self, primitives: MotionPrimitives, *, config: TEBConfig | None = None,
                 max_linear_acceleration: float = 2.5, max_angular_acceleration: float = 10.0,
                 beam_angles: torch.Tensor | None = None) -> None:
        config = config or TEBConfig()
        self.beam_angles = None if beam_angles is None else torch.as_tensor(beam_angles, dtype=torch.float32).cpu()
        if not isinstance(config, TEBConfig):
            raise ValueError(f"config: expected a TEBConfig, got {type(config).__name__}")
        super().__init__(primitives, in_keys=[LIDAR_POINTS, LIDAR_VALID, "robot_pose", "goal", "robot_velocity"])
        self.config = config
        table = primitives.actions
        self.limits = (
            float(config.max_linear_velocity or table[:, 0].max()),
            float(config.max_angular_velocity or table[:, 1].abs().max()),
            float(config.max_linear_acceleration or max_linear_acceleration),
            float(config.max_angular_acceleration or max_angular_acceleration),
        )
        self._band_xy: torch.Tensor | None = None  # [N, n, 2] world frame
        self._band_yaw: torch.Tensor | None = None  # [N, n]
        self._band_dt: torch.Tensor | None = None  # [N, n-1]
        self._band_valid: torch.Tensor | None = None  # [N]
        self.last_cost: torch.Tensor | None = None
        self.last_infeasible: torch.Tensor | None = None

    @classmethod
    def from_env(cls, env: Any, **overrides: Any) -> TEBPlanner:
        """The planner for ``env`` (its action table and drive limits), with config ``overrides``.

        Examples:
            >>> from types import SimpleNamespace
            >>> from tentarl.planners import TEBPlanner
            >>> from tentarl.primitives import MotionPrimitives
            >>> env = SimpleNamespace(primitives=MotionPrimitives.from_preset("turtlebot3"))
            >>> TEBPlanner.from_env(env, iterations=5).limits
            (0.5, 2.0, 2.5, 10.0)
        """
        drive = getattr(getattr(getattr(env, "robot_model", None), "config", None), "drive", None)
        kw = {}
        if drive is not None:
            kw = dict(max_linear_acceleration=drive.max_linear_acceleration,
                      max_angular_acceleration=drive.max_angular_acceleration)
        lidar = getattr(env, "lidar", None)
        if lidar is not None and getattr(lidar, "angles", None) is not None:
            kw["beam_angles"] = lidar.angles
        return cls(env.primitives, config=TEBConfig(**overrides), **kw)

    def reset(self) -> None:
        super().reset()
        self._band_valid = None

    def reset_state(self, mask: torch.Tensor, tensordict: TensorDictBase) -> None:
        if self._band_valid is None or self._band_valid.shape != mask.shape:
            self._band_valid = torch.zeros(mask.shape, dtype=torch.bool)
        self._band_valid = self._band_valid & ~mask.cpu()

    def _initial_bands(self, goal: torch.Tensor, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Initial bands ``xy [N, H, n, 2]``, ``yaw [N, H, n]``, ``dt [N, H, n-1]`` in R."""
        c = self.config
        n_pose = c.num_poses
        n = goal.shape[0]
        s = torch.linspace(0, 1, n_pose, dtype=goal.dtype)  # [n]
        dist = goal.norm(dim=-1).clamp_min(1e-6)  # [N]
        direction = goal / dist[:, None]
        normal = torch.stack([-direction[:, 1], direction[:, 0]], -1)
        offsets = torch.tensor(c.homotopy_offsets, dtype=goal.dtype)  # [H]
        bend = torch.sin(math.pi * s)  # 0 at both ends
        xy = (s[None, None, :, None] * goal[:, None, None, :]
              + (offsets[None, :, None, None] * dist[:, None, None, None]) * bend[None, None, :, None]
              * normal[:, None, None, :])  # [N, H, n, 2]
        seg = xy[..., 1:, :] - xy[..., :-1, :]
        heading = torch.atan2(seg[..., 1], seg[..., 0])
        yaw = torch.cat([torch.zeros(n, len(offsets), 1, dtype=goal.dtype), heading], -1)
        v_ref = 0.8 * self.limits[0]
        dt = (seg.norm(dim=-1) / v_ref).clamp_min(c.min_time_step)
        # add the time to turn towards the band first
        dt[..., 0] = dt[..., 0] + _wrap(heading[..., 0]).abs() / self.limits[1]
        if c.warm_start and self._band_valid is not None and bool(self._band_valid.any()):
            wx, wyaw, wdt = self._warm_band(pose, goal)
            xy = torch.cat([xy, wx[:, None]], 1)
            yaw = torch.cat([yaw, wyaw[:, None]], 1)
            dt = torch.cat([dt, wdt[:, None]], 1)
        return xy, yaw, dt

    def _warm_band(self, pose: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The previous best band's path in the current R: poses the robot has passed (behind it)
        dropped, start re-pinned to the robot and end to the local goal, then resampled evenly
        by arc length (a straight line for worlds without a band)."""
        c, s = torch.cos(pose[:, 2]), torch.sin(pose[:, 2])
        d = self._band_xy - pose[:, None, :2]
        x = c[:, None] * d[..., 0] + s[:, None] * d[..., 1]
        y = -s[:, None] * d[..., 0] + c[:, None] * d[..., 1]
        xy = torch.stack([x, y], -1)
        # a pose is passed if it and every pose before it lie behind the robot
        passed = torch.cumprod((x <= 0).to(xy.dtype), dim=1).bool()
        xy = torch.where(passed[..., None], torch.zeros_like(xy), xy)
        xy[:, 0] = 0.0
        xy[:, -1] = goal
        valid = self._band_valid[:, None, None]
        n_pose = xy.shape[1]
        straight = torch.linspace(0, 1, n_pose, dtype=goal.dtype)[None, :, None] * goal[:, None, :]
        xy = torch.where(valid, xy, straight)
        xy = _resample(xy, n_pose)
        seg = xy[:, 1:] - xy[:, :-1]
        heading = torch.atan2(seg[..., 1], seg[..., 0])
        yaw = torch.cat([torch.zeros(xy.shape[0], 1, dtype=xy.dtype), heading], 1)
        dt = (seg.norm(dim=-1) / (0.8 * self.limits[0])).clamp_min(self.config.min_time_step)
        dt[:, 0] = dt[:, 0] + _wrap(heading[:, 0]).abs() / self.limits[1]
        return xy, yaw, dt

    def optimise(self, tensordict: TensorDictBase) -> dict[str, torch.Tensor]:
        """Optimises all bands; returns the best one per world (R frame) and its cost."""
        c = self.config
        pose = tensordict.get("robot_pose").to(torch.float32).cpu()
        goal = goal_in_robot_frame_xy(pose, tensordict.get("goal").to(torch.float32).cpu())
        dist = goal.norm(dim=-1, keepdim=True)
        local = torch.where(dist > c.local_goal_distance, goal / dist.clamp_min(1e-6) * c.local_goal_distance, goal)
        vel = tensordict.get("robot_velocity").to(torch.float32).cpu()
        pts, _ = lidar_points_2d(tensordict, stride=c.beam_stride)
        pts = pts.to(torch.float32).cpu()
        xy0, yaw0, dt0 = self._initial_bands(local, pose)
        n, h, n_pose, _ = xy0.shape
        inner_xy = xy0[:, :, 1:-1].clone().requires_grad_(True)
        inner_yaw = yaw0[:, :, 1:].clone().requires_grad_(True)
        dt_param = torch.log(torch.expm1((dt0 - c.min_time_step).clamp_min(1e-3))).requires_grad_(True)
        start = torch.zeros(n, h, 1, 2)
        end = local[:, None, None, :].expand(n, h, 1, 2)
        yaw_start = torch.zeros(n, h, 1)
        points = pts[:, None]  # [N, 1, B, 2]
        vel0 = vel[:, None, :].expand(n, h, 2)

        def assemble():
            xy = torch.cat([start, inner_xy, end], 2)
            yaw = torch.cat([yaw_start, inner_yaw], 2)
            dt = torch.nn.functional.softplus(dt_param) + c.min_time_step
            return xy, yaw, dt

        opt = torch.optim.Adam([inner_xy, inner_yaw, dt_param], lr=c.learning_rate)
        with torch.enable_grad():
            for _ in range(c.iterations):
                opt.zero_grad(set_to_none=True)
                xy, yaw, dt = assemble()
                cost = band_cost(xy, yaw, dt, points, vel0, config=c, limits=self.limits)
                cost.sum().backward()
                opt.step()
        with torch.no_grad():
            xy, yaw, dt = assemble()
            cost = band_cost(xy, yaw, dt, points, vel0, config=c, limits=self.limits)
            select = cost.clone()
            if h > len(c.homotopy_offsets):  # the last band is the warm start
                warm = self._band_valid.to(cost.device)
                select[:, -1] = torch.where(warm, cost[:, -1] * c.selection_hysteresis, cost[:, -1])
            best = select.argmin(-1)  # [N]
            idx = torch.arange(n)
            return {"xy": xy[idx, best], "yaw": yaw[idx, best], "dt": dt[idx, best], "cost": cost[idx, best],
                    "all_cost": cost}

    def plan(self, tensordict: TensorDictBase) -> torch.Tensor:
        band = self.optimise(tensordict)
        xy, yaw, dt = band["xy"], band["yaw"], band["dt"]
        d1 = xy[:, 1]
        turn = _wrap(yaw[:, 1] - yaw[:, 0])
        chord = d1.norm(dim=-1)
        half = 0.5 * turn
        sinc = torch.where(half.abs() > 1e-4, torch.sin(half) / torch.where(half.abs() > 1e-4, half, 1.0), 1.0)
        arc = chord / sinc.clamp_min(1e-3)
        forward = d1[:, 0] >= 0
        v = torch.where(forward, arc, -arc) / dt[:, 0]
        w = turn / dt[:, 0]
        command = torch.stack([v, w], -1)
        # feasibility check of the band's first part; infeasible: stop and turn to open space
        c = self.config
        pts, valid = lidar_points_2d(tensordict, stride=c.beam_stride)
        pts = pts.to(torch.float32).cpu()
        probes = torch.cat([xy[:, 1:], 0.5 * (xy[:, 1:] + xy[:, :-1])], 1)  # [N, 2(n-1), 2]
        along = torch.cat([xy[:, 1:] - xy[:, :-1]], 1).norm(dim=-1).cumsum(-1)  # arc length to pose i+1
        reach = torch.cat([along, along - 0.5 * (xy[:, 1:] - xy[:, :-1]).norm(dim=-1)], 1)
        near = nearest_distance(probes, pts)
        infeasible = ((near < c.collision_distance) & (reach <= c.feasibility_distance)).any(-1)
        self.last_infeasible = infeasible
        if bool(infeasible.any()):
            ranges = torch.where(valid.cpu(), pts.norm(dim=-1), torch.full_like(pts[..., 0], 1e3))
            bearing = torch.atan2(pts[..., 1], pts[..., 0])
            # beams without a return are open space too (lidar_points are zero there)
            num_beams = tensordict.get(LIDAR_POINTS).shape[-2]
            if self.beam_angles is not None and self.beam_angles.numel() == num_beams:
                beam_angle = self.beam_angles
            else:  # a full circle from straight ahead, counter-clockwise (the shipped robots)
                beam_angle = torch.arange(num_beams, dtype=torch.float32) * (2 * math.pi / max(num_beams, 1))
            beam_angle = beam_angle[::c.beam_stride].to(torch.float32)
            bearing = torch.where(valid.cpu(), bearing, _wrap(beam_angle).expand_as(bearing))
            target = bearing.gather(-1, ranges.argmax(-1, keepdim=True))[:, 0]
            w_rec = torch.where(target >= 0, 0.5, -0.5) * self.limits[1]
            recovery = torch.stack([torch.zeros_like(w_rec), w_rec], -1)
            command = torch.where(infeasible[:, None], recovery, command)
        self.last_commands = command
        self.last_cost = band["cost"]
        # keep the band (world frame) for the warm start
        pose = tensordict.get("robot_pose").to(torch.float32).cpu()
        c, s = torch.cos(pose[:, 2]), torch.sin(pose[:, 2])
        wx = pose[:, None, 0] + c[:, None] * xy[..., 0] - s[:, None] * xy[..., 1]
        wy = pose[:, None, 1] + s[:, None] * xy[..., 0] + c[:, None] * xy[..., 1]
        self._band_xy = torch.stack([wx, wy], -1)
        self._band_yaw = yaw + pose[:, None, 2]
        self._band_dt = dt
        self._band_valid = torch.ones(pose.shape[0], dtype=torch.bool)
        return snap_to_table(command, self.action_table.cpu())
