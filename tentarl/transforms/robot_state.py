"""The non-stacked parts of the observation: the goal in the robot frame and the last command."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs.transforms import Transform

from tentarl.transforms._utils import leaf_spec, reset_mask, unbounded_like

__all__ = ["TargetObservation", "PreviousAction", "goal_in_robot_frame"]


def goal_in_robot_frame(robot_pose: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """Distance and yaw ``[..., 2]`` of ``goal [..., 2]`` seen from ``robot_pose [..., 3]``.

    The yaw is ``atan2(dy, dx) - yaw_robot`` wrapped to ``[-pi, pi]`` (METHOD 5, o_target).

    Examples:
        >>> import math, torch
        >>> from tentarl.transforms.robot_state import goal_in_robot_frame
        >>> pose = torch.tensor([[1.0, 1.0, math.pi / 2]])
        >>> [round(v, 4) for v in goal_in_robot_frame(pose, torch.tensor([[1.0, 3.0]]))[0].tolist()]
        [2.0, 0.0]
        >>> [round(v, 4) for v in goal_in_robot_frame(pose, torch.tensor([[2.0, 1.0]]))[0].tolist()]
        [1.0, -1.5708]
    """
    delta = goal - robot_pose[..., :2]
    dist = delta.norm(dim=-1)
    yaw = torch.atan2(delta[..., 1], delta[..., 0]) - robot_pose[..., 2]
    yaw = torch.remainder(yaw + math.pi, 2 * math.pi) - math.pi
    return torch.stack([dist, yaw], dim=-1)


class TargetObservation(Transform):
    """Writes ``o_target = [d_target, theta_target]`` (goal distance and yaw in R).

    Stateless: computed from ``"robot_pose"`` ``[*batch, 3]`` and ``"goal"`` ``[*batch, 2]`` at
    every step and at reset.

    Args:
        pose_key: the robot pose ``(x, y, yaw)`` in the world frame.
        goal_key: the goal ``(x, y)`` in the world frame.
        out_key: output key, ``[*batch, 2]``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import TargetObservation
        >>> td = TensorDict({"robot_pose": torch.tensor([[0.0, 0.0, 0.0]]),
        ...                  "goal": torch.tensor([[3.0, 4.0]])}, batch_size=[1])
        >>> TargetObservation()(td)["target"][0, 0].item()
        5.0
    """

    def __init__(self, *, pose_key="robot_pose", goal_key="goal", out_key="target") -> None:
        super().__init__(in_keys=[pose_key, goal_key], out_keys=[out_key])

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        pose = next_tensordict.get(self.in_keys[0])
        goal = next_tensordict.get(self.in_keys[1])
        next_tensordict.set(self.out_keys[0], goal_in_robot_frame(pose, goal.to(pose.dtype)))
        return next_tensordict

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        spec = leaf_spec(observation_spec, self.in_keys[0])
        observation_spec[self.out_keys[0]] = unbounded_like(spec, (*observation_spec.shape, 2))
        return observation_spec


class PreviousAction(Transform):
    """Writes ``o_action = [v_prev, w_prev]``, the command of the last action taken.

    After a step the value is the row of ``action_table`` chosen by the action of that step; at
    reset (of the worlds in the ``"_reset"`` mask) it is the row ``rest_index``, the action
    closest to standstill (``MotionPrimitives.rest_action_index``, for the paper's tables the
    slowest straight action ``(0.01, 0)``).

    Args:
        action_table: ``[K, A]`` commands, one row per discrete action.
        rest_index: the row used at reset (default: smallest norm, ties -> first).
        action_key: the discrete action index ``[*batch]`` (int) written by the policy; a
            one-hot ``[*batch, K]`` action is accepted too.
        out_key: output key, ``[*batch, A]``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.primitives import MotionPrimitives
        >>> from tentarl.transforms import PreviousAction
        >>> prims = MotionPrimitives.from_preset("turtlebot3")
        >>> t = PreviousAction(prims.actions, rest_index=prims.rest_action_index)
        >>> t._reset(TensorDict({}, [2]), TensorDict({}, [2]))["previous_action"][0].tolist()
        [0.009999999776482582, 0.0]
        >>> td = TensorDict({"action": torch.tensor([104, 0])}, [2])
        >>> t._step(td, TensorDict({}, [2]))["previous_action"].tolist()
        [[0.5, 2.0], [0.009999999776482582, -2.0]]
    """

    def __init__(
        self,
        action_table: torch.Tensor,
        *,
        rest_index: int | None = None,
        action_key="action",
        out_key="previous_action",
    ) -> None:
        table = torch.as_tensor(action_table, dtype=torch.float32)
        if table.ndim != 2 or table.shape[0] < 1:
            raise ValueError(f"PreviousAction: action_table must be [K, A], got {tuple(table.shape)}")
        if rest_index is None:
            rest_index = int(table.double().norm(dim=-1).argmin())
        if not 0 <= rest_index < table.shape[0]:
            raise ValueError(f"PreviousAction: rest_index {rest_index} outside [0, {table.shape[0]})")
        super().__init__(in_keys=[action_key], out_keys=[out_key])
        self.rest_index = int(rest_index)
        self.register_buffer("action_table", table.clone())

    def _lookup(self, action: torch.Tensor) -> torch.Tensor:
        if action.dtype == torch.bool or action.is_floating_point():
            if action.shape[-1] != self.action_table.shape[0]:
                raise ValueError(
                    f"PreviousAction: a one-hot action needs {self.action_table.shape[0]} columns, "
                    f"got {tuple(action.shape)}"
                )
            action = action.long().argmax(-1)
        return self.action_table[action.long()]

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get(self.in_keys[0])
        next_tensordict.set(self.out_keys[0], self._lookup(action))
        return next_tensordict

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict  # the value is written by _step (it needs the action of step t)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], self._lookup(tensordict.get(self.in_keys[0])))
        return tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        batch = tensordict_reset.batch_size
        rest = self.action_table[self.rest_index].to(tensordict_reset.device or self.action_table.device)
        value = rest.expand(*batch, rest.shape[-1]).clone()
        previous = tensordict.get(self.out_keys[0], None) if tensordict is not None else None
        if previous is not None and previous.shape == value.shape:
            mask = reset_mask(tensordict, batch, value.device).unsqueeze(-1)
            value = torch.where(mask, value, previous.to(value.device))
        tensordict_reset.set(self.out_keys[0], value)
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = unbounded_like(
            observation_spec, (*observation_spec.shape, self.action_table.shape[-1]), dtype=torch.float32
        )
        return observation_spec
