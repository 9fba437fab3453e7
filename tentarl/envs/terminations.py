"""How an episode ends: named termination tests and the one outcome of every env step.

At every step :func:`step_outcome` decides, for each of the ``N`` worlds, whether the episode
ends and how (METHOD section 6). Exactly one of ``success``, ``failure``, ``timeout`` is true at
the step an episode ends, all are false before. Precedence, when several tests fire at the same
step:

1. **success**: the goal is within ``goal_tolerance`` (:func:`goal_reached`), even if the robot
   also touches or nearly touches something, and even on the ``max_steps``-th step;
2. **failure**: a real contact of the robot (:func:`in_contact`, when ``contact_failure``) or a
   noise-free LiDAR range below ``failure_distance`` (:func:`too_close`), also on the
   ``max_steps``-th step (terminated, not truncated);
3. **timeout**: ``max_steps`` steps elapsed (:func:`timed_out`; truncated).

The causes of a failure are kept apart: ``contact`` (physical contact), ``too_close`` (a range
below ``tau_fail``), both possibly true, and ``pedestrian`` (the contact or the short range was
with a pedestrian rather than static geometry). They are false unless ``failure`` is.

Examples:
    >>> import torch
    >>> from tentarl.envs.config import EnvConfig
    >>> from tentarl.envs.terminations import step_outcome
    >>> o = step_outcome(goal_distance=torch.tensor([0.1, 3.0, 3.0, 3.0]),
    ...                  closest_range=torch.tensor([0.2, 0.2, 1.0, 1.0]),
    ...                  closest_pedestrian_range=torch.tensor([9.0, 0.2, 9.0, 9.0]),
    ...                  contact=torch.tensor([False, False, False, False]),
    ...                  pedestrian_contact=torch.tensor([False, False, False, False]),
    ...                  steps=torch.tensor([5, 5, 5, 2000]), config=EnvConfig())
    >>> o.success.tolist(), o.failure.tolist(), o.timeout.tolist()
    ([True, False, False, False], [False, True, False, False], [False, False, False, True])
    >>> o.too_close.tolist(), o.pedestrian.tolist(), o.terminated.tolist()
    ([False, True, False, False], [False, True, False, False], [True, True, False, False])
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

from tentarl.envs.config import EnvConfig

__all__ = ["OUTCOME_KEYS", "StepOutcome", "goal_reached", "too_close", "in_contact", "timed_out", "step_outcome"]

#: the bool ``[N, 1]`` entries of ``("metrics", name)`` the env writes at every step
OUTCOME_KEYS = ("success", "failure", "timeout", "contact", "too_close", "pedestrian")


@dataclass(frozen=True)
class StepOutcome:
    """The outcome of one step in ``N`` worlds (bool ``[N]`` each; see the module docstring)."""

    success: torch.Tensor
    failure: torch.Tensor
    timeout: torch.Tensor
    contact: torch.Tensor
    too_close: torch.Tensor
    pedestrian: torch.Tensor

    @property
    def terminated(self) -> torch.Tensor:
        """Episode ended by the task (success or failure)."""
        return self.success | self.failure

    @property
    def truncated(self) -> torch.Tensor:
        """Episode cut by the step limit (timeout)."""
        return self.timeout

    @classmethod
    def none(cls, n: int, *, device: torch.device | str | None = None) -> StepOutcome:
        """No episode ends (the outcome written at reset), on ``device`` (default: CPU).

        Examples:
            >>> from tentarl.envs.terminations import StepOutcome
            >>> StepOutcome.none(2).terminated.tolist()
            [False, False]
        """
        return cls(**{f.name: torch.zeros(n, dtype=torch.bool, device=device) for f in fields(cls)})

    def as_metrics(self) -> dict[str, torch.Tensor]:
        """``{name: [N, 1] bool}`` for the ``("metrics", name)`` entries (:data:`OUTCOME_KEYS`)."""
        return {name: getattr(self, name)[:, None].clone() for name in OUTCOME_KEYS}


def goal_reached(goal_distance: torch.Tensor, *, goal_tolerance: float) -> torch.Tensor:
    """The goal is within ``goal_tolerance`` (``tau_target``) of the robot.

    Examples:
        >>> import torch
        >>> from tentarl.envs.terminations import goal_reached
        >>> goal_reached(torch.tensor([0.1, 0.25, 1.0]), goal_tolerance=0.25).tolist()
        [True, False, False]
    """
    return goal_distance < goal_tolerance


def too_close(closest_range: torch.Tensor, *, failure_distance: float) -> torch.Tensor:
    """A noise-free LiDAR range is below ``failure_distance`` (``tau_fail``).

    Examples:
        >>> import torch
        >>> from tentarl.envs.terminations import too_close
        >>> too_close(torch.tensor([0.1, float("inf")]), failure_distance=0.25).tolist()
        [True, False]
    """
    return closest_range < failure_distance


def in_contact(contact: torch.Tensor, *, contact_failure: bool) -> torch.Tensor:
    """A real contact of the robot ends the episode (only when ``contact_failure``).

    Examples:
        >>> import torch
        >>> from tentarl.envs.terminations import in_contact
        >>> in_contact(torch.tensor([True, False]), contact_failure=False).tolist()
        [False, False]
    """
    return contact if contact_failure else torch.zeros_like(contact)


def timed_out(steps: torch.Tensor, *, max_steps: int) -> torch.Tensor:
    """``max_steps`` (``n_max``) steps have elapsed.

    Examples:
        >>> import torch
        >>> from tentarl.envs.terminations import timed_out
        >>> timed_out(torch.tensor([1999, 2000]), max_steps=2000).tolist()
        [False, True]
    """
    return steps >= max_steps


def step_outcome(
    *,
    goal_distance: torch.Tensor,
    closest_range: torch.Tensor,
    closest_pedestrian_range: torch.Tensor,
    contact: torch.Tensor,
    pedestrian_contact: torch.Tensor,
    steps: torch.Tensor,
    config: EnvConfig,
) -> StepOutcome:
    """The outcome of a step with the precedence of the module docstring.

    Args:
        goal_distance: ``[N]`` robot-goal distance after the step (m).
        closest_range: ``[N]`` smallest noise-free LiDAR range (anything hit; m, inf if none).
        closest_pedestrian_range: ``[N]`` the same over the beams that hit a pedestrian.
        contact: ``[N]`` bool, the robot touches anything.
        pedestrian_contact: ``[N]`` bool, the robot touches a pedestrian.
        steps: ``[N]`` steps taken in the episode, this one included.
        config: the env settings (``goal_tolerance``, ``failure_distance``,
            ``contact_failure``, ``max_steps``).
    """
    success = goal_reached(goal_distance, goal_tolerance=config.goal_tolerance)
    touching = in_contact(contact, contact_failure=config.contact_failure)
    close = too_close(closest_range, failure_distance=config.failure_distance)
    failure = (touching | close) & ~success
    timeout = timed_out(steps, max_steps=config.max_steps) & ~success & ~failure
    by_pedestrian = in_contact(pedestrian_contact, contact_failure=config.contact_failure) | too_close(
        closest_pedestrian_range, failure_distance=config.failure_distance
    )
    return StepOutcome(
        success=success,
        failure=failure,
        timeout=timeout,
        contact=failure & touching,
        too_close=failure & close,
        pedestrian=failure & by_pedestrian,
    )
