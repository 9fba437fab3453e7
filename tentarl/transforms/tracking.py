"""The nearest walkers as the robot's own LiDAR shows them: a people tracker over its returns.

:class:`~tentarl.transforms.privileged.WalkersInRobotFrame` gives a policy the walkers exactly,
from the env's ground truth, however far, hidden or fast. :class:`TrackedWalkers` gives the same
slots (:data:`~tentarl.transforms.privileged.WALKER_FEATURES`) as a tracker on the robot would
estimate them from its LiDAR:

- **detection**: a walker is seen only when at least ``min_points`` LiDAR returns fall on it, so
  what the beams do not reach (beyond ``range_max``, behind a wall, behind another walker) is not
  seen;
- **position**: the mean of its returns (points on the side facing the sensor), moved back by the
  body radius along the line of sight;
- **velocity**: the difference of successive estimated positions over the time between them,
  exponentially smoothed; a new track starts at rest;
- **memory**: a walker lost from view is extrapolated at its last velocity for ``hold_steps``
  steps, then dropped.

What it is given: which returns come off a walker (``("sensors", "lidar_pedestrian")``, a perfect
people classifier) and which walker each belongs to (the nearest walker centre within ``gate``, a
perfect data association). So it models a tracker's limits of sight and of estimation, not its
misdetections or identity swaps.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs.transforms import Transform

from tentarl.transforms._utils import reset_mask
from tentarl.transforms.privileged import WALKER_RANGE, add_walker_slots_spec, walkers_in_robot_frame

__all__ = ["TrackedWalkers", "detect_walkers"]

#: the age of a track never seen (beyond any ``hold_steps``)
_NEVER = 1 << 30


def detect_walkers(points: torch.Tensor, on_walker: torch.Tensor, robot_pose: torch.Tensor, pedestrians: torch.Tensor,
                   active: torch.Tensor, *, lidar_origin: tuple[float, float], body_radius: float, gate: float,
                   min_points: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Which walkers the LiDAR sees and where it puts their centres, in the world frame.

    Args:
        points: ``[..., B, 2+]`` LiDAR returns in the robot frame R (x, y first).
        on_walker: ``[..., B]`` bool, the return is valid and comes off a walker.
        robot_pose: ``[..., 3]`` ``(x, y, yaw)`` in the world frame.
        pedestrians: ``[..., P, 2+]`` walker centres ``(x, y, ...)`` in the world frame: only to
            tell which walker a return belongs to (the nearest centre within ``gate``).
        active: ``[..., P]`` bool; inactive walkers get no returns.
        lidar_origin: the LiDAR's ``(x, y)`` in R (the line of sight starts there).
        body_radius: how far behind the mean of its returns a walker's centre lies (m).
        gate: returns farther than this from every active walker's centre belong to none (m).
        min_points: returns a walker needs to be seen.

    Returns:
        ``seen`` ``[..., P]`` bool and ``centres`` ``[..., P, 2]`` (zeros where not seen).

    Examples:
        >>> import torch
        >>> from tentarl.transforms.tracking import detect_walkers
        >>> pts = torch.tensor([[[1.8, -0.1], [1.8, 0.1], [3.0, 0.0]]])      # two returns on a walker, a wall
        >>> seen, centres = detect_walkers(pts, torch.tensor([[True, True, False]]), torch.zeros(1, 3),
        ...                                torch.tensor([[[2.0, 0.0]]]), torch.tensor([[True]]),
        ...                                lidar_origin=(0.0, 0.0), body_radius=0.2, gate=0.5, min_points=2)
        >>> seen.tolist(), [round(v, 3) for v in centres[0, 0].tolist()]
        ([[True]], [2.0, 0.0])
    """
    if on_walker.shape != points.shape[:-1] or pedestrians.shape[:-1] != active.shape:
        raise ValueError(f"detect_walkers: points [..., B, 2+] with on_walker [..., B] and pedestrians [..., P, 2+] with "
                         f"active [..., P], got {tuple(points.shape)}, {tuple(on_walker.shape)}, "
                         f"{tuple(pedestrians.shape)} and {tuple(active.shape)}")
    dtype = pedestrians.dtype
    count = pedestrians.shape[-2]
    seen = torch.zeros(active.shape, dtype=torch.bool, device=active.device)
    centres = pedestrians.new_zeros((*active.shape, 2))
    if count == 0:
        return seen, centres
    pose = robot_pose.to(dtype)
    cos, sin = torch.cos(pose[..., 2:3]), torch.sin(pose[..., 2:3])  # [..., 1]
    local = points[..., :2].to(dtype)
    world = torch.stack([pose[..., 0:1] + cos * local[..., 0] - sin * local[..., 1],
                         pose[..., 1:2] + sin * local[..., 0] + cos * local[..., 1]], -1)  # [..., B, 2]
    offset = world[..., :, None, :] - pedestrians[..., None, :, :2]  # [..., B, P, 2]
    gap2 = torch.where(active[..., None, :], offset.square().sum(-1), math.inf)  # squared, [..., B, P]
    nearest2, owner = gap2.min(dim=-1)  # [..., B]
    on = (on_walker & (nearest2 <= gate * gate)).to(dtype)
    hits = torch.zeros_like(centres[..., 0]).scatter_add_(-1, owner, on)  # returns per walker
    sums = torch.zeros_like(centres).scatter_add_(-2, owner[..., None].expand(*owner.shape, 2), local * on[..., None])
    mean = sums / hits.clamp(min=1)[..., None]  # in R
    origin = mean.new_tensor(lidar_origin)
    sight = mean - origin
    mean = mean + body_radius * sight / sight.norm(dim=-1, keepdim=True).clamp(min=1e-6)
    seen = hits >= min_points
    centre = torch.stack([pose[..., 0:1] + cos * mean[..., 0] - sin * mean[..., 1],
                          pose[..., 1:2] + sin * mean[..., 0] + cos * mean[..., 1]], -1)
    return seen, torch.where(seen[..., None], centre, 0.0)


class TrackedWalkers(Transform):
    """Writes the nearest walkers as a LiDAR people tracker estimates them, flat ``[*batch, slots * 5]``.

    The slots are those of :class:`~tentarl.transforms.privileged.WalkersInRobotFrame` (position
    and velocity relative to the robot, in the robot frame, and a 0/1 slot flag, nearest first);
    the values come from :func:`detect_walkers` and a constant-velocity track per walker (see the
    module docstring for what it estimates and what it is given). Its state is per world; a reset
    clears the tracks of the worlds it resets.

    Args:
        slots: walkers kept, nearest first (>= 1).
        lidar_origin: the LiDAR's ``(x, y)`` in the robot frame (``env.lidar_origin``).
        body_radius: the walkers' body radius (m; ``env.pedestrian_sim.radius``).
        step_time: time between two env steps (s; ``env.config.action_duration``).
        hold_steps: steps a lost track is extrapolated before it is dropped (>= 0).
        smoothing: weight of the newest velocity measurement, in (0, 1].
        min_points: LiDAR returns a walker needs to be seen (>= 1).
        gate: returns farther than this from every walker's centre belong to none (m).
        max_speed: a measured speed above this (m/s) starts a new track at rest (a walker that
            reappeared elsewhere).
        max_distance: tracks farther than this from the robot (m) leave their slot empty.
        out_key: output key.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms.tracking import TrackedWalkers
        >>> t = TrackedWalkers(slots=1, lidar_origin=(0.0, 0.0), body_radius=0.2, step_time=0.5)
        >>> def frame(x):   # a walker at (x, 0), seen by two returns 0.2 m in front of its centre
        ...     return TensorDict({("sensors", "lidar_points"): torch.tensor([[[x - 0.2, -0.01, 0.1], [x - 0.2, 0.01, 0.1]]]),
        ...                        ("sensors", "lidar_pedestrian"): torch.ones(1, 2, dtype=torch.bool),
        ...                        "robot_pose": torch.zeros(1, 3), "robot_velocity": torch.zeros(1, 2),
        ...                        "pedestrians": torch.tensor([[[x, 0.0, -1.0, 0.0]]]),
        ...                        "pedestrians_active": torch.ones(1, 1, dtype=torch.bool)}, [1])
        >>> [round(v, 2) for v in t._reset(TensorDict({}, [1]), frame(2.0))["walkers"][0].tolist()]
        [2.0, 0.0, 0.0, 0.0, 1.0]
        >>> [round(v, 2) for v in t._call(frame(1.5))["walkers"][0].tolist()]   # 0.5 m closer in 0.5 s
        [1.5, 0.0, -0.5, 0.0, 1.0]
    """

    def __init__(self, *, slots: int, lidar_origin: tuple[float, float], body_radius: float, step_time: float,
                 hold_steps: int = 3, smoothing: float = 0.5, min_points: int = 2, gate: float = 0.6,
                 max_speed: float = 2.5, max_distance: float = WALKER_RANGE, out_key="walkers") -> None:
        name = type(self).__name__
        for key, value in (("slots", slots), ("min_points", min_points)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: {key} must be an int >= 1, got {value!r}")
        if isinstance(hold_steps, bool) or not isinstance(hold_steps, int) or hold_steps < 0:
            raise ValueError(f"{name}: hold_steps must be an int >= 0, got {hold_steps!r}")
        for key, value in (("step_time", step_time), ("gate", gate), ("max_speed", max_speed),
                           ("max_distance", max_distance)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: {key} must be a finite number > 0, got {value!r}")
        if not (isinstance(body_radius, (int, float)) and math.isfinite(body_radius) and body_radius >= 0):
            raise ValueError(f"{name}: body_radius must be a finite number >= 0 (m), got {body_radius!r}")
        if not (isinstance(smoothing, (int, float)) and 0 < smoothing <= 1):
            raise ValueError(f"{name}: smoothing must lie in (0, 1], got {smoothing!r}")
        if len(lidar_origin) != 2:
            raise ValueError(f"{name}: lidar_origin must be (x, y) in the robot frame, got {lidar_origin!r}")
        super().__init__(in_keys=[("sensors", "lidar_points"), ("sensors", "lidar_pedestrian"), "robot_pose",
                                  "robot_velocity", "pedestrians", "pedestrians_active"], out_keys=[out_key])
        self.slots, self.hold_steps, self.min_points = slots, hold_steps, min_points
        self.lidar_origin = (float(lidar_origin[0]), float(lidar_origin[1]))
        self.body_radius, self.step_time, self.smoothing = float(body_radius), float(step_time), float(smoothing)
        self.gate, self.max_speed, self.max_distance = float(gate), float(max_speed), float(max_distance)
        self._position: torch.Tensor | None = None  # [*batch, P, 2] last measured centre (world frame)
        self._velocity: torch.Tensor | None = None  # [*batch, P, 2] smoothed velocity (world frame)
        self._age: torch.Tensor | None = None  # [*batch, P] steps since the last measurement

    def _inputs(self, td: TensorDictBase) -> list[torch.Tensor]:
        keys = set(td.keys(True, True))
        missing = [k for k in self.in_keys if k not in keys]
        if missing:
            raise KeyError(f"{type(self).__name__}: the env gives no {missing}; it reads the navigation env's LiDAR "
                           f"returns with their walker flags and the walkers' state {self.in_keys}")
        return [td.get(k) for k in self.in_keys]

    def _update(self, td: TensorDictBase, rows: torch.Tensor | None) -> TensorDictBase:
        """Measures, advances the tracks of ``rows`` (``None``: all) and writes the slots."""
        points, on_walker, pose, vel, peds, active = self._inputs(td)
        seen, centres = detect_walkers(points, on_walker, pose, peds, active, lidar_origin=self.lidar_origin,
                                       body_radius=self.body_radius, gate=self.gate, min_points=self.min_points)
        tracked = self._age <= self.hold_steps
        elapsed = (self._age + 1).to(centres.dtype)[..., None] * self.step_time
        measured = (centres - self._position) / elapsed
        jump = measured.norm(dim=-1) > self.max_speed
        fresh = seen & (~tracked | jump)
        blended = self.smoothing * measured + (1 - self.smoothing) * self._velocity
        velocity = torch.where(seen[..., None], torch.where(fresh[..., None], 0.0, blended), self._velocity)
        position = torch.where(seen[..., None], centres, self._position)
        age = torch.where(seen, 0, (self._age + 1).clamp(max=_NEVER))
        if rows is not None:
            velocity = torch.where(rows[..., None], velocity, self._velocity)
            position = torch.where(rows[..., None], position, self._position)
            age = torch.where(rows, age, self._age)
        self._position, self._velocity, self._age = position, velocity, age
        estimate = position + velocity * (age.to(position.dtype)[..., None] * self.step_time)
        walkers = walkers_in_robot_frame(pose, vel, torch.cat([estimate, velocity], -1), age <= self.hold_steps,
                                         slots=self.slots, max_distance=self.max_distance)
        td.set(self.out_keys[0], walkers.flatten(-2).to(points.dtype))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        peds = self._inputs(tensordict_reset)[4]
        batch = peds.shape[:-1]
        mask = reset_mask(tensordict, tensordict_reset.batch_size, peds.device)
        mask = mask.reshape(*tensordict_reset.batch_size, *([1] * (len(batch) - tensordict_reset.batch_dims)))
        mask = mask.expand(batch)
        if self._age is None or self._age.shape != batch or self._age.device != peds.device:
            self._position = peds.new_zeros((*batch, 2))
            self._velocity = peds.new_zeros((*batch, 2))
            self._age = torch.full(batch, _NEVER, dtype=torch.int64, device=peds.device)
            mask = torch.ones_like(mask)
        else:
            self._velocity = torch.where(mask[..., None], 0.0, self._velocity)
            self._age = torch.where(mask, _NEVER, self._age)
        return self._update(tensordict_reset, mask)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self._age is None:
            raise RuntimeError(f"{type(self).__name__}: step before the first reset (no tracks yet)")
        peds = self._inputs(next_tensordict)[4]
        if peds.shape[:-1] != self._age.shape:
            raise RuntimeError(f"{type(self).__name__}: walkers of shape {tuple(peds.shape)} do not match the tracks "
                               f"{tuple(self._age.shape)}; reset the environment first")
        return self._update(next_tensordict, None)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError(f"{type(self).__name__} tracks walkers step by step in an env; it does not run on stored "
                           "data (stored rollouts already hold its output)")

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return add_walker_slots_spec(observation_spec, self.out_keys[0], self.slots)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(slots={self.slots}, hold_steps={self.hold_steps}, smoothing={self.smoothing}, "
                f"min_points={self.min_points}, out_key={self.out_keys[0]!r})")
