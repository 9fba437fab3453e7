"""What only the critic reads in training: the nearest walkers, exactly, in the robot frame.

An asymmetric actor-critic (Pinto et al., "Asymmetric Actor Critic for Image-Based Robot
Learning", 2018) gives the value network state the policy cannot observe. The policy still acts
on its own observation (the occupancy values), so what it learns runs unchanged on a robot
without that state; only the advantages it learns from are better estimated. Here the extra
state is what the paper's observation shows only through stacked frames: where the nearest
walkers are and how fast they close in (``observation.critic_walkers``).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs.transforms import Transform

from tentarl.transforms._utils import leaf_spec, unbounded_like

__all__ = ["WalkersInRobotFrame", "walkers_in_robot_frame", "walkers_in_world_frame", "walker_bounds", "WALKER_FEATURES",
           "WALKER_RANGE"]

#: the values per walker slot: position (x, y) and velocity relative to the robot (vx, vy),
#: both in the robot frame, then 1 for a walker in the slot, 0 for an empty slot
WALKER_FEATURES = ("x", "y", "vx", "vy", "present")
#: walkers farther than this from the robot's centre (m) leave their slot empty
WALKER_RANGE = 6.0


def walker_bounds(slots: int, *, max_distance: float = WALKER_RANGE) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-value ``(low, high)`` of ``slots`` flat slots: positions within the range, velocities unbounded.

    Examples:
        >>> from tentarl.transforms.privileged import walker_bounds
        >>> low, high = walker_bounds(1)
        >>> low.tolist(), high.tolist()
        ([-6.0, -6.0, -inf, -inf, 0.0], [6.0, 6.0, inf, inf, 1.0])
    """
    low = torch.tensor([-max_distance, -max_distance, -math.inf, -math.inf, 0.0], dtype=torch.float64)
    high = torch.tensor([max_distance, max_distance, math.inf, math.inf, 1.0], dtype=torch.float64)
    return low.repeat(slots), high.repeat(slots)


def walkers_in_robot_frame(robot_pose: torch.Tensor, robot_velocity: torch.Tensor, pedestrians: torch.Tensor,
                           active: torch.Tensor, *, slots: int, max_distance: float) -> torch.Tensor:
    """The ``slots`` nearest active walkers within ``max_distance``, nearest first: ``[..., slots, 5]``.

    Args:
        robot_pose: ``[..., 3]`` ``(x, y, yaw)`` in the world frame.
        robot_velocity: ``[..., 2]`` measured ``(v, w)``; the robot moves at ``v`` along its yaw.
        pedestrians: ``[..., P, 4]`` ``(x, y, vx, vy)`` in the world frame.
        active: ``[..., P]`` bool; inactive rows never fill a slot.
        slots: walkers kept (the rest of the slots stay zero, with ``present = 0``).
        max_distance: walkers farther from the robot's centre (m) are left out.

    Returns:
        Per slot :data:`WALKER_FEATURES`: the walker's position and its velocity relative to the
        robot's, rotated into the robot frame (x ahead, y to the left), and ``present``.

    Examples:
        >>> import math, torch
        >>> from tentarl.transforms.privileged import walkers_in_robot_frame
        >>> pose = torch.tensor([[0.0, 0.0, math.pi / 2]])    # facing +y
        >>> vel = torch.tensor([[0.5, 0.0]])                   # driving at 0.5 m/s
        >>> peds = torch.tensor([[[0.0, 2.0, 0.0, -1.0],      # 2 m ahead, walking at it
        ...                       [0.0, 9.0, 0.0, 0.0],       # beyond max_distance
        ...                       [1.0, 0.0, 0.0, 0.0]]])     # 1 m to the right, standing
        >>> out = walkers_in_robot_frame(pose, vel, peds, torch.tensor([[True, True, True]]),
        ...                              slots=3, max_distance=5.0)
        >>> [[round(v, 3) + 0.0 for v in row] for row in out[0].tolist()]
        [[0.0, -1.0, -0.5, 0.0, 1.0], [2.0, 0.0, -1.5, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    if pedestrians.shape[-1] != 4 or pedestrians.shape[:-1] != active.shape:
        raise ValueError(f"walkers_in_robot_frame: pedestrians must be [..., P, 4] with active [..., P], got "
                         f"{tuple(pedestrians.shape)} and {tuple(active.shape)}")
    batch, count = pedestrians.shape[:-2], pedestrians.shape[-2]
    out = pedestrians.new_zeros((*batch, slots, len(WALKER_FEATURES)))
    if count == 0:
        return out
    pose = robot_pose.to(pedestrians.dtype)
    yaw = pose[..., 2:3]
    cos, sin = torch.cos(yaw), torch.sin(yaw)
    dx, dy = pedestrians[..., 0] - pose[..., 0:1], pedestrians[..., 1] - pose[..., 1:2]
    speed = robot_velocity[..., 0:1].to(pedestrians.dtype)
    rvx, rvy = pedestrians[..., 2] - speed * cos, pedestrians[..., 3] - speed * sin
    rows = torch.stack([cos * dx + sin * dy, -sin * dx + cos * dy, cos * rvx + sin * rvy, -sin * rvx + cos * rvy], -1)
    distance = torch.hypot(dx, dy)
    distance = torch.where(active & (distance <= max_distance), distance, math.inf)
    k = min(slots, count)
    nearest, order = torch.topk(distance, k, dim=-1, largest=False)  # sorted, nearest first
    present = torch.isfinite(nearest)
    picked = torch.gather(rows, -2, order[..., None].expand(*order.shape, 4))
    out[..., :k, :4] = torch.where(present[..., None], picked, 0.0)
    out[..., :k, 4] = present.to(out.dtype)
    return out


def walkers_in_world_frame(robot_pose: torch.Tensor, robot_velocity: torch.Tensor,
                           slots: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The inverse of :func:`walkers_in_robot_frame`: walker slots back in the world frame.

    Args:
        robot_pose: ``[..., 3]`` ``(x, y, yaw)``; robot_velocity: ``[..., 2]`` ``(v, w)``.
        slots: ``[..., S, 5]`` :data:`WALKER_FEATURES` rows (a flat ``[..., S * 5]`` input:
            ``slots.unflatten(-1, (-1, 5))``).

    Returns:
        ``[..., S, 2]`` positions and velocities in the world frame (zero in empty slots) and
        ``[..., S]`` bool, the slots that hold a walker.

    Examples:
        >>> import math, torch
        >>> from tentarl.transforms.privileged import walkers_in_robot_frame, walkers_in_world_frame
        >>> pose, vel = torch.tensor([[1.0, 0.0, math.pi / 2]]), torch.tensor([[0.5, 0.0]])
        >>> peds = torch.tensor([[[1.0, 2.0, 0.0, -1.0]]])
        >>> rows = walkers_in_robot_frame(pose, vel, peds, torch.tensor([[True]]), slots=2, max_distance=5.0)
        >>> xy, v, present = walkers_in_world_frame(pose, vel, rows)
        >>> [round(x, 3) + 0.0 for x in xy[0, 0].tolist() + v[0, 0].tolist()], present.tolist()
        ([1.0, 2.0, 0.0, -1.0], [[True, False]])
    """
    if slots.dim() < 2 or slots.shape[-1] != len(WALKER_FEATURES) or slots.shape[:-2] != robot_pose.shape[:-1]:
        raise ValueError(f"walkers_in_world_frame: slots must be [..., S, {len(WALKER_FEATURES)}] with the robot "
                         f"pose's batch {list(robot_pose.shape[:-1])}, got {list(slots.shape)}")
    pose = robot_pose.to(slots.dtype)[..., None, :]
    cos, sin = torch.cos(pose[..., 2]), torch.sin(pose[..., 2])
    present = slots[..., 4] > 0.5
    x, y, vx, vy = slots[..., 0], slots[..., 1], slots[..., 2], slots[..., 3]
    speed = robot_velocity.to(slots.dtype)[..., 0:1]  # [..., 1], against the slots [..., S]
    position = torch.stack([pose[..., 0] + cos * x - sin * y, pose[..., 1] + sin * x + cos * y], -1)
    velocity = torch.stack([cos * vx - sin * vy + speed * cos, sin * vx + cos * vy + speed * sin], -1)
    keep = present[..., None]
    return torch.where(keep, position, 0.0), torch.where(keep, velocity, 0.0), present


def add_walker_slots_spec(observation_spec: Composite, key, slots: int) -> Composite:
    """Adds ``key``: ``slots`` flat walker slots ``[*batch, slots * 5]`` with the walkers' dtype and device."""
    spec = leaf_spec(observation_spec, "pedestrians")
    observation_spec[key] = unbounded_like(spec, (*observation_spec.shape, slots * len(WALKER_FEATURES)))
    return observation_spec


class WalkersInRobotFrame(Transform):
    """Writes the nearest walkers' positions and velocities in the robot frame, flat ``[*batch, slots * 5]``.

    Privileged: it reads the env's ground truth (``"pedestrians"``, ``"pedestrians_active"``,
    ``"robot_pose"``, ``"robot_velocity"``), which no sensor gives. With
    ``observation.critic_walkers`` the training pipeline feeds it to the critic only, so a trained
    policy needs nothing a real robot lacks; with ``observation.walkers`` the policy reads it too,
    as a perfect people tracker would give it (a robot then needs one).

    Args:
        slots: walkers kept, nearest first (>= 1).
        max_distance: walkers farther than this (m) leave their slot empty (> 0).
        out_key: output key.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import WalkersInRobotFrame
        >>> td = TensorDict({"robot_pose": torch.zeros(2, 3), "robot_velocity": torch.zeros(2, 2),
        ...                  "pedestrians": torch.tensor([[[1.0, 0.0, -1.0, 0.0]]]).expand(2, 1, 4),
        ...                  "pedestrians_active": torch.ones(2, 1, dtype=torch.bool)}, batch_size=[2])
        >>> WalkersInRobotFrame(slots=2)(td)["critic_walkers"][0].tolist()
        [1.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, *, slots: int, max_distance: float = WALKER_RANGE, out_key="critic_walkers") -> None:
        if isinstance(slots, bool) or not isinstance(slots, int) or slots < 1:
            raise ValueError(f"WalkersInRobotFrame: slots must be an int >= 1, got {slots!r}")
        if not max_distance > 0:
            raise ValueError(f"WalkersInRobotFrame: max_distance must be > 0 (m), got {max_distance!r}")
        super().__init__(in_keys=["robot_pose", "robot_velocity", "pedestrians", "pedestrians_active"],
                         out_keys=[out_key])
        self.slots = slots
        self.max_distance = float(max_distance)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        missing = [k for k in self.in_keys if k not in next_tensordict.keys()]
        if missing:
            raise KeyError(f"{type(self).__name__}: the env gives no {missing}; it reads the navigation env's "
                           f"ground truth {self.in_keys}")
        pose, vel, peds, active = (next_tensordict.get(k) for k in self.in_keys)
        walkers = walkers_in_robot_frame(pose, vel, peds, active, slots=self.slots, max_distance=self.max_distance)
        next_tensordict.set(self.out_keys[0], walkers.flatten(-2))
        return next_tensordict

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return add_walker_slots_spec(observation_spec, self.out_keys[0], self.slots)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(slots={self.slots}, max_distance={self.max_distance}, out_key={self.out_keys[0]!r})"
