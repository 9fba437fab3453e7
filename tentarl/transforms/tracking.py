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
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs.transforms import Transform

from tentarl.transforms._utils import reset_mask
from tentarl.transforms.privileged import WALKER_RANGE, add_walker_slots_spec, walkers_in_robot_frame

__all__ = ["TrackedWalkers", "TrackerConfig", "WalkerTracks", "centre_behind_returns", "detect_walkers", "to_world_frame"]

#: the age of a track never seen (beyond any ``hold_steps``)
_NEVER = 1 << 30


@dataclass(kw_only=True)
class TrackerConfig:
    """The people tracker's settings (``observation.tracker``), for both LiDAR walker sources.

    Attributes:
        min_points: LiDAR returns a walker (``"lidar"``) or a cluster (``"lidar_map"``) needs
            to be seen.
        hold_steps: steps a lost track is extrapolated at its last velocity before it is dropped.
        smoothing: weight of the newest velocity measurement, in (0, 1].
        gate: ``"lidar"``: returns farther than this from every walker's centre belong to none;
            ``"lidar_map"``: a detection farther than this from a track's predicted position is
            not that track's (m).
        max_speed: a measured speed above this (m/s) restarts the track at rest.
        static_margin: ``"lidar_map"``: returns within this of the static map (walls, ground
            obstacles) are the map's, not a walker's (m).
        cluster_gap: ``"lidar_map"``: successive returns (in beam order) farther apart than this
            start a new cluster (m).
        max_width: ``"lidar_map"``: clusters wider than this (twice their largest distance from
            their mean) are not a walker (m).
        capacity: ``"lidar_map"``: tracks kept per world (the slots are the nearest of them).
        splits: ``"lidar_map"``: rounds of cutting a cluster wider than ``max_width`` in two at its
            widest gap between successive returns, so that walkers abreast are found apart
            (:func:`~tentarl.transforms.people_detector.cluster_returns`); ``0`` drops wide clusters.
        pose_error: ``"lidar_map"``: standard deviation (m, per axis) of the error of the robot's
            own position estimate, drawn per world at each episode start and held through the
            episode (a localisation bias): the map is subtracted, and the tracks are kept, where
            the robot believes it is. ``0``: perfect localisation.
        pose_error_yaw: ``"lidar_map"``: the same for its heading (rad).
        pose_jitter: ``"lidar_map"``: standard deviation (m, per axis) of a fresh position error
            added at every step on top of the bias.
        pose_jitter_yaw: ``"lidar_map"``: the same for its heading (rad).

    Examples:
        >>> from tentarl.transforms import TrackerConfig
        >>> TrackerConfig().hold_steps, TrackerConfig(gate=0.4).gate
        (3, 0.4)
        >>> TrackerConfig(smoothing=0.0)
        Traceback (most recent call last):
        ...
        ValueError: observation.tracker.smoothing must lie in (0, 1], got 0.0
    """

    min_points: int = 2
    hold_steps: int = 3
    smoothing: float = 0.5
    gate: float = 0.6
    max_speed: float = 2.5
    static_margin: float = 0.15
    cluster_gap: float = 0.3
    max_width: float = 0.8
    capacity: int = 16
    splits: int = 0
    pose_error: float = 0.0
    pose_error_yaw: float = 0.0
    pose_jitter: float = 0.0
    pose_jitter_yaw: float = 0.0

    def __post_init__(self) -> None:
        where = "observation.tracker"
        for key in ("min_points", "capacity"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{where}.{key} must be an int >= 1, got {value!r}")
        for key in ("hold_steps", "splits"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{where}.{key} must be an int >= 0, got {value!r}")
        for key in ("gate", "max_speed", "cluster_gap", "max_width"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{where}.{key} must be a finite number > 0, got {value!r}")
        for key in ("static_margin", "pose_error", "pose_error_yaw", "pose_jitter", "pose_jitter_yaw"):
            value = getattr(self, key)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{where}.{key} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.smoothing, (int, float)) and 0 < self.smoothing <= 1):
            raise ValueError(f"{where}.smoothing must lie in (0, 1], got {self.smoothing!r}")


#: the settings only :class:`~tentarl.transforms.people_detector.DetectedWalkers` reads
DETECTOR_ONLY = ("static_margin", "cluster_gap", "max_width", "capacity", "splits", "pose_error", "pose_error_yaw",
                 "pose_jitter", "pose_jitter_yaw")


def to_world_frame(robot_pose: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
    """Points ``[..., K, 2]`` in the robot frame R to the world frame, for poses ``[..., 3]``.

    Examples:
        >>> import math, torch
        >>> from tentarl.transforms.tracking import to_world_frame
        >>> to_world_frame(torch.tensor([[1.0, 0.0, math.pi / 2]]), torch.tensor([[[1.0, 0.0]]])).round().tolist()
        [[[1.0, 1.0]]]
    """
    cos, sin = torch.cos(robot_pose[..., 2:3]), torch.sin(robot_pose[..., 2:3])  # [..., 1]
    return torch.stack([robot_pose[..., 0:1] + cos * local[..., 0] - sin * local[..., 1],
                        robot_pose[..., 1:2] + sin * local[..., 0] + cos * local[..., 1]], -1)


def centre_behind_returns(mean: torch.Tensor, lidar_origin: tuple[float, float], body_radius: float) -> torch.Tensor:
    """A body's centre from the mean ``[..., 2]`` of its returns (robot frame): ``body_radius``
    farther along the line of sight from the LiDAR at ``lidar_origin`` (the returns lie on the side
    facing the sensor).

    Examples:
        >>> import torch
        >>> from tentarl.transforms.tracking import centre_behind_returns
        >>> centre_behind_returns(torch.tensor([[0.0, 1.8]]), (0.0, 0.0), 0.2).tolist()
        [[0.0, 2.0]]
    """
    sight = mean - mean.new_tensor(lidar_origin)
    return mean + body_radius * sight / sight.norm(dim=-1, keepdim=True).clamp(min=1e-6)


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
    local = points[..., :2].to(dtype)
    world = to_world_frame(pose, local)  # [..., B, 2]
    offset = world[..., :, None, :] - pedestrians[..., None, :, :2]  # [..., B, P, 2]
    gap2 = torch.where(active[..., None, :], offset.square().sum(-1), math.inf)  # squared, [..., B, P]
    nearest2, owner = gap2.min(dim=-1)  # [..., B]
    on = (on_walker & (nearest2 <= gate * gate)).to(dtype)
    hits = torch.zeros_like(centres[..., 0]).scatter_add_(-1, owner, on)  # returns per walker
    sums = torch.zeros_like(centres).scatter_add_(-2, owner[..., None].expand(*owner.shape, 2), local * on[..., None])
    mean = sums / hits.clamp(min=1)[..., None]  # in R
    seen = hits >= min_points
    centre = to_world_frame(pose, centre_behind_returns(mean, lidar_origin, body_radius))
    return seen, torch.where(seen[..., None], centre, 0.0)


class WalkerTracks(Transform):
    """The part the LiDAR walker trackers share: constant-velocity tracks per world, written as slots.

    A subclass says how many tracks a world has (:meth:`_track_shape`) and which of them a step
    measures, and where (:meth:`_measure`); this class advances the tracks (velocity from
    successive positions, smoothed; a new or jumping track at rest; a lost one extrapolated for
    ``tracker.hold_steps`` steps, then dropped), clears those of the worlds a reset resets and
    writes the nearest as :func:`~tentarl.transforms.privileged.walkers_in_robot_frame` slots,
    flat ``[*batch, slots * 5]``.

    Args:
        in_keys: what the subclass reads (``"robot_pose"`` and ``"robot_velocity"`` among them).
        slots: walkers kept, nearest first (>= 1).
        lidar_origin: the LiDAR's ``(x, y)`` in the robot frame (``env.lidar_origin``).
        body_radius: the walkers' body radius (m): their centres lie this far behind their returns.
        step_time: time between two env steps (s; ``env.config.action_duration``).
        tracker: the tracker's settings (default :class:`TrackerConfig`).
        max_distance: tracks farther than this from the robot (m) leave their slot empty.
        out_key: output key.
    """

    #: what the env must give, for the missing-key error
    needs = "the robot's pose and velocity"
    #: inputs beyond the robot's pose and velocity that must be finite
    finite_keys: tuple = ()

    def __init__(self, *, in_keys: list, slots: int, lidar_origin: tuple[float, float], body_radius: float,
                 step_time: float, tracker: TrackerConfig | None = None, max_distance: float = WALKER_RANGE,
                 out_key: str = "walkers") -> None:
        name = type(self).__name__
        if isinstance(slots, bool) or not isinstance(slots, int) or slots < 1:
            raise ValueError(f"{name}: slots must be an int >= 1, got {slots!r}")
        if not (isinstance(body_radius, (int, float)) and math.isfinite(body_radius) and body_radius >= 0):
            raise ValueError(f"{name}: body_radius must be a finite number >= 0 (m), got {body_radius!r}")
        if len(lidar_origin) != 2:
            raise ValueError(f"{name}: lidar_origin must be (x, y) in the robot frame, got {lidar_origin!r}")
        for key, value in (("step_time", step_time), ("max_distance", max_distance)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: {key} must be a finite number > 0, got {value!r}")
        tracker = TrackerConfig() if tracker is None else tracker
        if not isinstance(tracker, TrackerConfig):
            raise TypeError(f"{name}: tracker must be a TrackerConfig, got {type(tracker).__name__}")
        super().__init__(in_keys=in_keys, out_keys=[out_key])
        self.slots, self.tracker = slots, tracker
        self.lidar_origin = (float(lidar_origin[0]), float(lidar_origin[1]))
        self.body_radius = float(body_radius)
        self.step_time, self.max_distance = float(step_time), float(max_distance)
        self._position: torch.Tensor | None = None  # [*batch, T, 2] last measured centre (world frame)
        self._velocity: torch.Tensor | None = None  # [*batch, T, 2] smoothed velocity (world frame)
        self._age: torch.Tensor | None = None  # [*batch, T] steps since the last measurement

    def _inputs(self, td: TensorDictBase) -> dict:
        keys = set(td.keys(True, True))
        missing = [k for k in self.in_keys if k not in keys]
        if missing:
            raise KeyError(f"{type(self).__name__}: the env gives no {missing}; it reads {self.needs} {self.in_keys}")
        inputs = {k: td.get(k) for k in self.in_keys}
        for key in ("robot_pose", "robot_velocity", *self.finite_keys):
            if not bool(torch.isfinite(inputs[key]).all()):
                raise ValueError(f"{type(self).__name__}: {key!r} holds non-finite values (nan or inf); the tracks "
                                 "need finite poses and velocities")
        return inputs

    def _track_shape(self, inputs: dict) -> tuple[torch.Size, torch.dtype, torch.device]:
        """The tracks' shape ``[*batch, T]``, with the dtype and device of their state (each tracker's own)."""
        raise NotImplementedError(f"{type(self).__name__} must say how many tracks a world has (_track_shape)")

    def _measure(self, inputs: dict, tracked: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``seen`` ``[*batch, T]`` and the measured centres ``[*batch, T, 2]`` (world frame), given
        which tracks are alive (``tracked``); each tracker's own."""
        raise NotImplementedError(f"{type(self).__name__} must say what a step measures (_measure)")

    def _localised(self, inputs: dict, rows: torch.Tensor | None) -> dict:
        """``inputs`` with ``"robot_pose"`` as the tracker believes it (``rows``: the worlds a reset
        starts, ``None`` on a step); the tracks and the slots read that pose. Default: the true pose."""
        return inputs

    def _predicted(self) -> torch.Tensor:
        """``[*batch, T, 2]``: where each track's constant-velocity motion puts it now (world frame)."""
        steps = (self._age + 1).clamp(max=self.tracker.hold_steps + 1).to(self._position.dtype)
        return self._position + self._velocity * (steps[..., None] * self.step_time)

    def _update(self, td: TensorDictBase, rows: torch.Tensor | None) -> TensorDictBase:
        """Measures, advances the tracks of ``rows`` (``None``: all) and writes the slots."""
        inputs = self._localised(self._inputs(td), rows)
        cfg, dt = self.tracker, self.step_time
        tracked = self._age <= cfg.hold_steps
        seen, centres = self._measure(inputs, tracked)
        elapsed = (self._age + 1).to(centres.dtype)[..., None] * dt
        measured = (centres - self._position) / elapsed
        jump = measured.norm(dim=-1) > cfg.max_speed
        fresh = seen & (~tracked | jump)
        blended = cfg.smoothing * measured + (1 - cfg.smoothing) * self._velocity
        velocity = torch.where(seen[..., None], torch.where(fresh[..., None], 0.0, blended), self._velocity)
        position = torch.where(seen[..., None], centres, self._position)
        age = torch.where(seen, 0, (self._age + 1).clamp(max=_NEVER))
        if rows is not None:
            velocity = torch.where(rows[..., None], velocity, self._velocity)
            position = torch.where(rows[..., None], position, self._position)
            age = torch.where(rows, age, self._age)
        self._position, self._velocity, self._age = position, velocity, age
        estimate = position + velocity * (age.to(position.dtype)[..., None] * dt)
        pose, vel = inputs["robot_pose"], inputs["robot_velocity"]
        walkers = walkers_in_robot_frame(pose, vel, torch.cat([estimate, velocity], -1), age <= cfg.hold_steps,
                                         slots=self.slots, max_distance=self.max_distance)
        td.set(self.out_keys[0], walkers.flatten(-2).to(inputs[("sensors", "lidar_points")].dtype))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        shape, dtype, device = self._track_shape(self._inputs(tensordict_reset))
        mask = reset_mask(tensordict, tensordict_reset.batch_size, device)
        mask = mask.reshape(*tensordict_reset.batch_size, *([1] * (len(shape) - tensordict_reset.batch_dims)))
        mask = mask.expand(shape)
        if self._age is None or self._age.shape != shape or self._age.device != device:
            self._position = torch.zeros((*shape, 2), dtype=dtype, device=device)
            self._velocity = torch.zeros((*shape, 2), dtype=dtype, device=device)
            self._age = torch.full(shape, _NEVER, dtype=torch.int64, device=device)
            mask = torch.ones_like(mask)
        else:
            self._velocity = torch.where(mask[..., None], 0.0, self._velocity)
            self._age = torch.where(mask, _NEVER, self._age)
        return self._update(tensordict_reset, mask)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        if self._age is None:
            raise RuntimeError(f"{type(self).__name__}: step before the first reset (no tracks yet)")
        shape = self._track_shape(self._inputs(next_tensordict))[0]
        if shape != self._age.shape:
            raise RuntimeError(f"{type(self).__name__}: tracks of shape {tuple(shape)} asked for, "
                               f"{tuple(self._age.shape)} kept; reset the environment first")
        return self._update(next_tensordict, None)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError(f"{type(self).__name__} tracks walkers step by step in an env; it does not run on stored "
                           "data (stored rollouts already hold its output)")

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return add_walker_slots_spec(observation_spec, self.out_keys[0], self.slots)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(slots={self.slots}, tracker={self.tracker}, out_key={self.out_keys[0]!r})"


class TrackedWalkers(WalkerTracks):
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
        tracker: the tracker's settings (:class:`TrackerConfig`: ``min_points``, ``hold_steps``,
            ``smoothing``, ``gate``, ``max_speed``).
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

    needs = "the navigation env's LiDAR returns with their walker flags and the walkers' state"
    finite_keys = ("pedestrians",)

    def __init__(self, *, slots: int, lidar_origin: tuple[float, float], body_radius: float, step_time: float,
                 tracker: TrackerConfig | None = None, max_distance: float = WALKER_RANGE,
                 out_key: str = "walkers") -> None:
        super().__init__(in_keys=[("sensors", "lidar_points"), ("sensors", "lidar_pedestrian"), "robot_pose",
                                  "robot_velocity", "pedestrians", "pedestrians_active"], slots=slots,
                         lidar_origin=lidar_origin, body_radius=body_radius, step_time=step_time, tracker=tracker,
                         max_distance=max_distance, out_key=out_key)
        default = TrackerConfig()
        ignored = [k for k in DETECTOR_ONLY if getattr(self.tracker, k) != getattr(default, k)]
        if ignored:
            raise ValueError(f"{type(self).__name__}: observation.tracker.{ignored[0]}="
                             f"{getattr(self.tracker, ignored[0])!r} is read by walkers_source='lidar_map' only; the "
                             "labelled tracker (walkers_source='lidar') would ignore it")

    def _track_shape(self, inputs: dict) -> tuple[torch.Size, torch.dtype, torch.device]:
        peds = inputs["pedestrians"]
        return peds.shape[:-1], peds.dtype, peds.device

    def _measure(self, inputs, tracked):
        return detect_walkers(inputs[("sensors", "lidar_points")], inputs[("sensors", "lidar_pedestrian")],
                              inputs["robot_pose"], inputs["pedestrians"], inputs["pedestrians_active"],
                              lidar_origin=self.lidar_origin, body_radius=self.body_radius, gate=self.tracker.gate,
                              min_points=self.tracker.min_points)
