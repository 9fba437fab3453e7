"""What every classical planner shares: the TorchRL module interface, reset detection, frames.

A planner is a :class:`tensordict.nn.TensorDictModuleBase`: it reads the raw keys of a
:class:`tentarl.envs.NavigationEnv` tensordict (``("sensors", ...)``, ``"robot_pose"``,
``"goal"``, ``"robot_velocity"``) of ``N`` worlds and writes ``"action"`` ``[N]`` (int64), a row of
the env's action table ``env.primitives.actions``, exactly like a learned policy. Planners that
keep state across steps (the previous action, a warm-started band) keep it per world and
re-initialise a world when its episode restarts: when ``"is_init"`` (``InitTracker``) is true,
or, without that key, when ``("metrics", "step_count")`` is 0.

Examples:
    >>> import torch
    >>> from tentarl.planners.base import goal_in_robot_frame_xy, snap_to_table
    >>> from tentarl.primitives import MotionPrimitives
    >>> table = MotionPrimitives.from_preset("turtlebot3").actions
    >>> int(snap_to_table(torch.tensor([[0.5, 0.0]]), table)[0]) == 4 * 21 + 10
    True
    >>> goal_in_robot_frame_xy(torch.tensor([[1.0, 0.0, 1.5707963]]), torch.tensor([[1.0, 2.0]])).round().abs().tolist()
    [[2.0, 0.0]]
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from tentarl.primitives import MotionPrimitives

__all__ = [
    "Planner",
    "SteerTo",
    "goal_in_robot_frame_xy",
    "snap_to_table",
    "lidar_points_2d",
    "reset_worlds",
    "check_positive",
    "check_nonnegative",
]

#: the keys :func:`reset_worlds` reads to tell a restarted episode (``InitTracker``'s, the env's)
IS_INIT = "is_init"
STEP_COUNT = ("metrics", "step_count")
RESET_KEYS = (IS_INIT, STEP_COUNT)

LIDAR_POINTS = ("sensors", "lidar_points")
LIDAR_VALID = ("sensors", "lidar_valid")


def check_positive(prefix: str, name: str, value: Any) -> None:
    """Raises ``ValueError`` naming ``prefix.name`` unless ``value`` is a finite number > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{prefix}.{name} must be a finite number > 0, got {value!r}")


def check_nonnegative(prefix: str, name: str, value: Any) -> None:
    """Raises ``ValueError`` naming ``prefix.name`` unless ``value`` is a finite number >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ValueError(f"{prefix}.{name} must be a finite number >= 0, got {value!r}")


def goal_in_robot_frame_xy(robot_pose: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """The goal ``[N, 2]`` (world frame) in the robot frame R of ``robot_pose [N, 3]``.

    Examples:
        >>> import torch
        >>> from tentarl.planners.base import goal_in_robot_frame_xy
        >>> goal_in_robot_frame_xy(torch.tensor([[1.0, 1.0, 0.0]]), torch.tensor([[3.0, 0.0]])).tolist()
        [[2.0, -1.0]]
    """
    delta = goal.to(robot_pose.dtype) - robot_pose[..., :2]
    c, s = torch.cos(robot_pose[..., 2]), torch.sin(robot_pose[..., 2])
    return torch.stack([c * delta[..., 0] + s * delta[..., 1], -s * delta[..., 0] + c * delta[..., 1]], dim=-1)


def snap_to_table(commands: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
    """Index ``[...]`` of the action-table row nearest to each ``(v, w)`` command ``[..., 2]``.

    Distances are measured after scaling each column by its range in the table (so that 0.1 m/s
    and 0.1 rad/s do not weigh the same when the table spans 0.5 m/s and 4 rad/s).

    Examples:
        >>> import torch
        >>> from tentarl.planners.base import snap_to_table
        >>> table = torch.tensor([[0.1, -1.0], [0.1, 1.0], [0.5, 0.0]])
        >>> snap_to_table(torch.tensor([[0.2, 0.8], [0.45, 0.1]]), table).tolist()
        [1, 2]
    """
    table = table.to(commands.dtype)
    span = (table.amax(0) - table.amin(0)).clamp_min(1e-6)
    d = ((commands[..., None, :] - table) / span).square().sum(-1)
    return d.argmin(-1)


def lidar_points_2d(tensordict: TensorDictBase, *, stride: int = 1, far: float = 1e3) -> tuple[torch.Tensor, torch.Tensor]:
    """LiDAR returns in R as ``[N, B', 2]`` plus validity ``[N, B']`` (every ``stride``-th beam).

    Invalid beams (no return, dropped) are moved ``far`` away so that distance computations can
    take a plain minimum over all beams.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.planners.base import lidar_points_2d
        >>> td = TensorDict({("sensors", "lidar_points"): torch.tensor([[[1.0, 0.0, 0.2], [0.0, 0.0, 0.0]]]),
        ...                  ("sensors", "lidar_valid"): torch.tensor([[True, False]])}, [1])
        >>> pts, valid = lidar_points_2d(td)
        >>> pts[0, :, 0].tolist(), valid.tolist()
        ([1.0, 1000.0], [[True, False]])
    """
    pts = tensordict.get(LIDAR_POINTS)[..., ::stride, :2]
    valid = tensordict.get(LIDAR_VALID)[..., ::stride].to(torch.bool) & torch.isfinite(pts).all(-1)
    pts = torch.where(valid[..., None], pts, torch.full_like(pts, far))
    return pts, valid


def reset_worlds(tensordict: TensorDictBase) -> torch.Tensor | None:
    """Worlds ``[N]`` (bool) whose episode starts at this tensordict, or ``None`` if unknown.

    Reads ``"is_init"`` (written by ``torchrl.envs.InitTracker``) or else
    ``("metrics", "step_count") == 0`` (written by :class:`tentarl.envs.NavigationEnv`).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.planners.base import reset_worlds
        >>> td = TensorDict({("metrics", "step_count"): torch.tensor([[0], [7]])}, [2])
        >>> reset_worlds(td).tolist()
        [True, False]
    """
    batch = tensordict.batch_size
    is_init = tensordict.get(IS_INIT, None)
    if is_init is not None:
        return is_init.reshape(*batch, -1).any(-1)
    steps = tensordict.get(STEP_COUNT, None)
    if steps is not None:
        return steps.reshape(*batch, -1)[..., 0] == 0
    return None


class Planner(TensorDictModuleBase):
    """Base class: tensordict of ``N`` worlds in, ``"action"`` ``[N]`` (int64 row index) out.

    Subclasses implement :meth:`plan` and, if they keep per-world state, :meth:`reset_state`.

    Args:
        primitives: the env's motion primitives; their ``actions`` ``[K, 2]`` are the table.
        in_keys: the keys the planner reads.

    Attributes:
        action_table: ``[K, 2]`` the ``(v, w)`` rows (a buffer).
        last_commands: ``[N, 2]`` the continuous ``(v, w)`` each world asked for at the last call
            (before snapping to the table), for inspection.
    """

    def __init__(self, primitives: MotionPrimitives, *, in_keys: list) -> None:
        super().__init__()
        if not isinstance(primitives, MotionPrimitives):
            raise ValueError(f"primitives: expected a MotionPrimitives, got {type(primitives).__name__}")
        self.in_keys = list(in_keys)
        self.out_keys = ["action"]
        self.primitives = primitives
        self.register_buffer("action_table", primitives.actions.clone())
        self.num_worlds: int | None = None
        self.last_commands: torch.Tensor | None = None

    # -- per-world state -------------------------------------------------------------------
    def reset_state(self, mask: torch.Tensor, tensordict: TensorDictBase) -> None:
        """Re-initialises the state of the worlds in ``mask [N]`` (default: nothing kept)."""

    def reset(self) -> None:
        """Forgets the state of every world (the next call starts fresh episodes)."""
        self.num_worlds = None

    def plan(self, tensordict: TensorDictBase) -> torch.Tensor:  # pragma: no cover - abstract
        """The action index ``[N]`` of every world."""
        raise NotImplementedError

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if tensordict.batch_dims != 1:
            raise ValueError(
                f"{type(self).__name__} takes a tensordict with one batch dimension [N] (worlds), "
                f"got batch size {tuple(tensordict.batch_size)}"
            )
        for key in self.in_keys:
            if key not in tensordict.keys(True, True):
                raise KeyError(f"{type(self).__name__} needs the key {key!r} of the raw NavigationEnv output")
        n = tensordict.batch_size[0]
        mask = reset_worlds(tensordict)
        if self.num_worlds != n:
            mask = torch.ones(n, dtype=torch.bool, device=tensordict.device)
            self.num_worlds = n
        elif mask is None:
            mask = torch.zeros(n, dtype=torch.bool, device=tensordict.device)
        if bool(mask.any()):
            self.reset_state(mask.to(self.action_table.device), tensordict)
        with torch.no_grad():
            action = self.plan(tensordict)
        tensordict.set("action", action.to(torch.int64).to(tensordict.device))
        return tensordict


class SteerTo(TensorDictModuleBase):
    """Runs ``planner`` with ``goal_key`` (e.g. a geodesic ``"subgoal"``) in place of ``"goal"``.

    The planner sees a shallow copy of the tensordict whose ``"goal"`` is ``goal_key``; the
    action it writes is copied back. The env's own goal (reward, termination, metrics) is
    untouched.

    Args:
        planner: a planner module reading ``"goal"``.
        goal_key: the key to steer to instead.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tensordict.nn import TensorDictModule
        >>> from tentarl.planners.base import SteerTo
        >>> toward = TensorDictModule(lambda g: (g[:, 1] > 0).long(), in_keys=["goal"], out_keys=["action"])
        >>> td = TensorDict({"goal": torch.tensor([[0.0, -1.0]]), "subgoal": torch.tensor([[0.0, 1.0]])}, [1])
        >>> SteerTo(toward, goal_key="subgoal")(td)["action"].tolist(), td["goal"].tolist()
        ([1], [[0.0, -1.0]])
    """

    def __init__(self, planner: TensorDictModuleBase, *, goal_key: str = "subgoal") -> None:
        super().__init__()
        self.planner = planner
        self.goal_key = goal_key
        self.in_keys = [k if k != "goal" else goal_key for k in planner.in_keys]
        self.out_keys = list(planner.out_keys)

    def __getattr__(self, name: str) -> Any:
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self.planner, name)  # the planner's state (last_commands, ...)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        view = tensordict.copy()
        view.set("goal", tensordict.get(self.goal_key))
        out = self.planner(view)
        for key in self.out_keys:
            tensordict.set(key, out.get(key))
        return tensordict
