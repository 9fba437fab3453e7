"""Motion primitives: kinematic models, velocity action tables and sampled trajectories.

A *motion primitive* is the path a robot follows when it holds one action for a horizon
``t_h``. The action space is a table of ``K`` actions (rows of ``[K, A]``); every action is
integrated from the origin of the robot frame R and ``T`` points evenly spaced in time are kept,
giving samples ``[K, T, 3]`` (METHOD section 1).

Index convention: for a velocity table with ``n_v`` linear and ``n_w`` angular samples, action
``j = i_v * n_w + i_w`` with ``v`` and ``w`` ascending. The occupancy vector uses the same index.

Examples:
    >>> from tentarl.primitives import MotionPrimitives
    >>> prims = MotionPrimitives.from_preset("turtlebot3")
    >>> prims.actions.shape, prims.samples.shape
    (torch.Size([105, 2]), torch.Size([105, 20, 3]))
    >>> prims.action_index(i_v=0, i_w=10)
    10
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field, replace

import torch

__all__ = [
    "KinematicModel",
    "DifferentialDrive",
    "Holonomic",
    "velocity_action_table",
    "PrimitiveConfig",
    "RobotPreset",
    "ROBOT_PRESETS",
    "get_preset",
    "MotionPrimitives",
]


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")


class KinematicModel(abc.ABC):
    """Maps an action table ``[K, A]`` to sampled trajectories ``[K, T, 3]`` in the robot frame.

    Subclasses define :attr:`action_dim` and :meth:`step`, the state update of one integration
    step; :meth:`rollout` integrates every action at once (one tensor op per step, no loop over
    actions) and keeps ``num_samples`` points evenly spaced in time, the last one included.

    Examples:
        >>> import torch
        >>> from tentarl.primitives import DifferentialDrive
        >>> model = DifferentialDrive()
        >>> samples = model.rollout(torch.tensor([[0.5, 0.0]]), horizon=2.0, dt=0.01, num_samples=4)
        >>> [round(x, 3) for x in samples[0, :, 0].tolist()]
        [0.25, 0.5, 0.75, 1.0]
    """

    #: number of columns of the action table
    action_dim: int = 0

    @abc.abstractmethod
    def initial_state(self, num_actions: int, *, dtype: torch.dtype) -> torch.Tensor:
        """State ``[K, S]`` at the origin of R; its first three columns are x, y, z."""

    @abc.abstractmethod
    def step(self, state: torch.Tensor, actions: torch.Tensor, dt: float) -> torch.Tensor:
        """Advances ``state [K, S]`` by ``dt`` seconds under ``actions [K, A]``."""

    def rollout(
        self,
        actions: torch.Tensor,
        *,
        horizon: float,
        dt: float,
        num_samples: int,
        max_path_length: float | None = None,
    ) -> torch.Tensor:
        """Integrates every action from the origin and returns samples ``[K, T, 3]``.

        Args:
            actions: action table ``[K, action_dim]``.
            horizon: time horizon ``t_h`` in seconds.
            dt: integration step in seconds (``horizon / dt`` steps, rounded).
            num_samples: ``T``, points kept per trajectory, evenly spaced in time at
                ``t_h * i / T`` for ``i = 1..T``.
            max_path_length: optional cap on the path length: a trajectory stops (its
                remaining samples repeat its last point) once it has travelled this far.

        Returns:
            Samples ``[K, T, 3]`` (x, y, z in R) with the dtype of ``actions``.

        Raises:
            ValueError: on a wrongly shaped action table or a non-positive horizon, step or
                sample count.
        """
        if actions.ndim != 2 or actions.shape[1] != self.action_dim:
            raise ValueError(
                f"{type(self).__name__} expects an action table of shape [K, {self.action_dim}], "
                f"got {tuple(actions.shape)}"
            )
        if not torch.isfinite(actions).all():
            raise ValueError("the action table holds non-finite values")
        _check_positive("horizon", horizon)
        _check_positive("dt", dt)
        if not isinstance(num_samples, int) or num_samples < 1:
            raise ValueError(f"num_samples must be a positive int, got {num_samples!r}")
        if max_path_length is not None:
            _check_positive("max_path_length", max_path_length)
        steps = max(int(round(horizon / dt)), num_samples)
        dt_eff = horizon / steps
        keep = {int(round(steps * i / num_samples)): i - 1 for i in range(1, num_samples + 1)}
        dtype = actions.dtype if actions.is_floating_point() else torch.float64
        acts = actions.to(dtype)
        state = self.initial_state(acts.shape[0], dtype=dtype)
        travelled = torch.zeros(acts.shape[0], dtype=dtype)
        out = torch.empty(acts.shape[0], num_samples, 3, dtype=dtype)
        for k in range(1, steps + 1):
            new_state = self.step(state, acts, dt_eff)
            if max_path_length is not None:
                seg = (new_state[:, :2] - state[:, :2]).norm(dim=-1)
                moving = travelled + seg <= max_path_length
                travelled = torch.where(moving, travelled + seg, travelled)
                new_state = torch.where(moving[:, None], new_state, state)
            state = new_state
            if k in keep:
                out[:, keep[k]] = state[:, :3]
        return out


@dataclass(frozen=True, kw_only=True)
class DifferentialDrive(KinematicModel):
    """Unicycle model: ``theta += w dt; x += v cos(theta) dt; y += v sin(theta) dt``.

    Actions are ``(v, w)`` rows. Samples lie at the constant height ``sample_height``.

    Examples:
        >>> import torch
        >>> from tentarl.primitives import DifferentialDrive
        >>> s = DifferentialDrive(sample_height=0.2).rollout(
        ...     torch.tensor([[0.5, 1.0]]), horizon=math.pi, dt=0.001, num_samples=2)
        >>> [round(v, 2) + 0.0 for v in s[0, -1].tolist()]  # half a circle of radius 0.5
        [0.0, 1.0, 0.2]
    """

    sample_height: float = 0.0
    action_dim: int = field(default=2, init=False)

    def initial_state(self, num_actions: int, *, dtype: torch.dtype) -> torch.Tensor:
        state = torch.zeros(num_actions, 4, dtype=dtype)  # x, y, z, theta
        state[:, 2] = self.sample_height
        return state

    def step(self, state: torch.Tensor, actions: torch.Tensor, dt: float) -> torch.Tensor:
        theta = state[:, 3] + actions[:, 1] * dt
        x = state[:, 0] + actions[:, 0] * torch.cos(theta) * dt
        y = state[:, 1] + actions[:, 0] * torch.sin(theta) * dt
        return torch.stack([x, y, state[:, 2], theta], dim=-1)


@dataclass(frozen=True, kw_only=True)
class Holonomic(KinematicModel):
    """Holonomic base: actions ``(vx, vy, w)`` in the body frame, which turns at rate ``w``.

    With ``w = 0`` the paths are straight lines along ``(vx, vy)``.

    Examples:
        >>> import torch
        >>> from tentarl.primitives import Holonomic
        >>> s = Holonomic().rollout(torch.tensor([[0.0, 0.5, 0.0]]), horizon=2.0, dt=0.01,
        ...                         num_samples=2)
        >>> [round(v, 3) for v in s[0, -1].tolist()]
        [0.0, 1.0, 0.0]
    """

    sample_height: float = 0.0
    action_dim: int = field(default=3, init=False)

    def initial_state(self, num_actions: int, *, dtype: torch.dtype) -> torch.Tensor:
        state = torch.zeros(num_actions, 4, dtype=dtype)
        state[:, 2] = self.sample_height
        return state

    def step(self, state: torch.Tensor, actions: torch.Tensor, dt: float) -> torch.Tensor:
        theta = state[:, 3] + actions[:, 2] * dt
        c, s = torch.cos(theta), torch.sin(theta)
        x = state[:, 0] + (actions[:, 0] * c - actions[:, 1] * s) * dt
        y = state[:, 1] + (actions[:, 0] * s + actions[:, 1] * c) * dt
        return torch.stack([x, y, state[:, 2], theta], dim=-1)


def velocity_action_table(
    *,
    v_min: float,
    v_max: float,
    n_v: int,
    w_max: float,
    n_w: int,
    dtype: torch.dtype = torch.float32,
) -> torch.Tensor:
    """The ``(v, w)`` table ``[n_v * n_w, 2]`` with row ``j = i_v * n_w + i_w``.

    ``v = linspace(v_min, v_max, n_v)`` and ``w = linspace(-w_max, w_max, n_w)``, both ascending.

    Examples:
        >>> from tentarl.primitives import velocity_action_table
        >>> t = velocity_action_table(v_min=0.0, v_max=1.0, n_v=2, w_max=1.0, n_w=3)
        >>> t.tolist()
        [[0.0, -1.0], [0.0, 0.0], [0.0, 1.0], [1.0, -1.0], [1.0, 0.0], [1.0, 1.0]]
    """
    for name, n in (("n_v", n_v), ("n_w", n_w)):
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"{name} must be a positive int, got {n!r}")
    for name, val in (("v_min", v_min), ("v_max", v_max), ("w_max", w_max)):
        if not math.isfinite(val):
            raise ValueError(f"{name} must be finite, got {val!r}")
    if v_max < v_min:
        raise ValueError(f"v_max ({v_max}) must be >= v_min ({v_min})")
    if w_max < 0:
        raise ValueError(f"w_max must be >= 0, got {w_max}")
    v = torch.linspace(v_min, v_max, n_v, dtype=torch.float64)
    # symmetric by construction, so that the middle column of an odd n_w is exactly w = 0
    half = (n_w - 1) / 2
    w = (torch.arange(n_w, dtype=torch.float64) - half) * (w_max / half if n_w > 1 else 0.0)
    vv, ww = torch.meshgrid(v, w, indexing="ij")
    return torch.stack([vv.reshape(-1), ww.reshape(-1)], dim=-1).to(dtype)


Box = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


@dataclass(frozen=True, kw_only=True)
class PrimitiveConfig:
    """How the primitives of a differential-drive robot are sampled (mirrors ``configs/robots``).

    Examples:
        >>> from tentarl.primitives import PrimitiveConfig
        >>> PrimitiveConfig(n_v=5, v_min=0.01, v_max=0.5, n_w=21, w_max=2.0).num_actions
        105
    """

    n_v: int
    v_min: float
    v_max: float
    n_w: int
    w_max: float
    horizon: float = 8.0
    dt: float = 0.01
    num_samples: int = 20
    max_path_length: float | None = 10.0
    sample_height: float = 0.0

    @property
    def num_actions(self) -> int:
        """``K = n_v * n_w``."""
        return self.n_v * self.n_w


@dataclass(frozen=True, kw_only=True)
class RobotPreset:
    """A robot's primitives, Priority/Support regions and footprint (REFERENCE-SETUP numbers).

    Boxes are axis-aligned ``((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))`` in metres; the
    Priority and Support boxes are relative to a sample point (x, y) and absolute in z.

    Examples:
        >>> from tentarl.primitives import ROBOT_PRESETS
        >>> ROBOT_PRESETS["turtlebot3"].tau_priority
        0.25
    """

    name: str
    primitives: PrimitiveConfig
    priority_box: Box
    support_box: Box
    footprint: Box
    height: float
    tau_priority: float
    tau_support: float
    resolution: float = 0.1


_TURTLEBOT3 = RobotPreset(
    name="turtlebot3",
    primitives=PrimitiveConfig(
        n_v=5, v_min=0.01, v_max=0.5, n_w=21, w_max=2.0, sample_height=0.2
    ),
    priority_box=((-0.25, 0.25), (-0.25, 0.25), (0.0, 0.65)),
    support_box=((-0.5, 0.5), (-0.5, 0.5), (0.0, 0.9)),
    footprint=((-0.2, 0.25), (-0.2, 0.2), (0.0, 0.6)),
    height=0.9,
    tau_priority=0.25,
    tau_support=0.5,
)

ROBOT_PRESETS: dict[str, RobotPreset] = {
    "turtlebot3": _TURTLEBOT3,
    # the Turtlebot3 that may also reverse: the paper's five forward speeds and two backward ones
    # (v = linspace(-0.235, 0.5, 7) = -0.235, -0.1125, 0.01, ..., 0.5), the same boxes
    "turtlebot3_reverse": replace(_TURTLEBOT3, name="turtlebot3_reverse",
                                  primitives=replace(_TURTLEBOT3.primitives, n_v=7, v_min=-0.235)),
    "stretch": RobotPreset(
        name="stretch",
        primitives=PrimitiveConfig(
            n_v=9, v_min=0.01, v_max=0.5, n_w=21, w_max=2.0, sample_height=0.3
        ),
        priority_box=((-0.3, 0.1), (-0.3, 0.3), (0.0, 1.45)),
        support_box=((-0.8, 0.5), (-0.8, 0.8), (0.0, 3.0)),
        footprint=((-0.25, 0.09), (-0.165, 0.165), (0.0, 1.45)),
        height=1.5,
        tau_priority=0.35,
        tau_support=0.8,
    ),
}


def get_preset(name: str) -> RobotPreset:
    """The :data:`ROBOT_PRESETS` entry ``name``, or a ValueError listing the known ones.

    Examples:
        >>> from tentarl.primitives import get_preset
        >>> get_preset("turtlebot3").primitives.num_actions
        105
    """
    if name not in ROBOT_PRESETS:
        raise ValueError(f"unknown robot preset {name!r}; known: {sorted(ROBOT_PRESETS)}")
    return ROBOT_PRESETS[name]


@dataclass(frozen=True)
class MotionPrimitives:
    """An action table and its sampled trajectories, with the index convention of METHOD 1.

    Attributes:
        actions: action table ``[K, A]`` (``(v, w)`` for a differential drive).
        samples: sample points ``[K, T, 3]`` in the robot frame.
        n_v: number of linear-velocity samples (``None`` for a non-grid table).
        n_w: number of angular-velocity samples (``None`` for a non-grid table).

    Examples:
        >>> from tentarl.primitives import MotionPrimitives
        >>> p = MotionPrimitives.from_preset("turtlebot3")
        >>> p.num_trajectories, p.num_samples, p.rest_action_index
        (105, 20, 10)
        >>> p.actions[p.rest_action_index].tolist()
        [0.009999999776482582, 0.0]
    """

    actions: torch.Tensor
    samples: torch.Tensor
    n_v: int | None = None
    n_w: int | None = None

    def __post_init__(self) -> None:
        if self.samples.ndim != 3 or self.samples.shape[-1] != 3:
            raise ValueError(f"samples must have shape [K, T, 3], got {tuple(self.samples.shape)}")
        if self.actions.ndim != 2 or self.actions.shape[0] != self.samples.shape[0]:
            raise ValueError(
                f"actions {tuple(self.actions.shape)} and samples {tuple(self.samples.shape)} "
                "disagree on the number of trajectories K"
            )
        if self.n_v is not None and self.n_w is not None:
            if self.n_v * self.n_w != self.actions.shape[0]:
                raise ValueError(
                    f"n_v * n_w = {self.n_v * self.n_w} but the table has {self.actions.shape[0]} rows"
                )

    @classmethod
    def build(
        cls,
        config: PrimitiveConfig,
        *,
        model: KinematicModel | None = None,
        dtype: torch.dtype = torch.float32,
    ) -> MotionPrimitives:
        """Samples the primitives of a velocity grid ``config`` under ``model``.

        Args:
            config: the velocity grid and integration settings.
            model: the kinematic model; a :class:`DifferentialDrive` at
                ``config.sample_height`` by default.
            dtype: dtype of the returned tensors (integration runs in float64).

        Examples:
            >>> from tentarl.primitives import MotionPrimitives, PrimitiveConfig
            >>> cfg = PrimitiveConfig(n_v=2, v_min=0.1, v_max=0.2, n_w=3, w_max=1.0, horizon=1.0,
            ...                       num_samples=5)
            >>> MotionPrimitives.build(cfg).samples.shape
            torch.Size([6, 5, 3])
        """
        model = model if model is not None else DifferentialDrive(sample_height=config.sample_height)
        table = velocity_action_table(
            v_min=config.v_min,
            v_max=config.v_max,
            n_v=config.n_v,
            w_max=config.w_max,
            n_w=config.n_w,
            dtype=torch.float64,
        )
        samples = model.rollout(
            table,
            horizon=config.horizon,
            dt=config.dt,
            num_samples=config.num_samples,
            max_path_length=config.max_path_length,
        )
        return cls(table.to(dtype), samples.to(dtype), config.n_v, config.n_w)

    @classmethod
    def from_preset(cls, name: str, *, dtype: torch.dtype = torch.float32) -> MotionPrimitives:
        """The primitives of a robot preset (a key of :data:`ROBOT_PRESETS`: ``"turtlebot3"``, ``"turtlebot3_reverse"``, ``"stretch"``).

        Examples:
            >>> from tentarl.primitives import MotionPrimitives
            >>> MotionPrimitives.from_preset("stretch").num_trajectories
            189
        """
        return cls.build(get_preset(name).primitives, dtype=dtype)

    @property
    def num_trajectories(self) -> int:
        """``K``."""
        return int(self.samples.shape[0])

    @property
    def num_samples(self) -> int:
        """``T``."""
        return int(self.samples.shape[1])

    def action_index(self, *, i_v: int, i_w: int) -> int:
        """The row ``j = i_v * n_w + i_w`` of a velocity-grid table.

        Examples:
            >>> from tentarl.primitives import MotionPrimitives
            >>> MotionPrimitives.from_preset("turtlebot3").action_index(i_v=2, i_w=3)
            45
        """
        if self.n_v is None or self.n_w is None:
            raise ValueError("action_index needs a velocity-grid table (n_v and n_w set)")
        if not (0 <= i_v < self.n_v and 0 <= i_w < self.n_w):
            raise ValueError(f"(i_v, i_w) = ({i_v}, {i_w}) outside [0, {self.n_v}) x [0, {self.n_w})")
        return i_v * self.n_w + i_w

    @property
    def rest_action_index(self) -> int:
        """The row closest to standstill (smallest ``|a|``; ties -> smallest index).

        For the paper's tables this is the slowest straight action ``(v_min, 0)``.
        """
        norms = self.actions.double().norm(dim=-1)
        return int(torch.argmin(norms).item())

    @property
    def path_lengths(self) -> torch.Tensor:
        """Path length ``[K]`` from the origin through every sample, in the xy plane."""
        return self.cumulative_lengths[:, -1]

    @property
    def cumulative_lengths(self) -> torch.Tensor:
        """Arc length ``[K, T]`` from the origin to each sample, in the xy plane."""
        xy = self.samples[..., :2]
        start = torch.zeros_like(xy[:, :1])
        seg = torch.diff(torch.cat([start, xy], dim=1), dim=1).norm(dim=-1)
        return seg.cumsum(dim=1)

    def to(self, *args, **kwargs) -> MotionPrimitives:
        """Moves (or casts) both tensors, like :meth:`torch.Tensor.to`."""
        return MotionPrimitives(
            self.actions.to(*args, **kwargs), self.samples.to(*args, **kwargs), self.n_v, self.n_w
        )
