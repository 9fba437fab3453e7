"""The reward of :class:`tentarl.envs.NavigationEnv` as named terms (METHOD section 6).

Each term is a function ``term(inputs, config) -> [N]`` float64 of one step; the env writes
every term under ``("reward_terms", name)`` (float ``[N, 1]``) and ``"reward"`` as their sum
(in the order of :data:`REWARD_TERMS`):

* ``progress``: ``progress_weight * (d(t-1) - d(t))``, the progress towards the goal, while the
  episode goes on (0 at the step it ends);
* ``step``: ``step_penalty / max_steps`` while the episode goes on;
* ``goal``: ``goal_reward`` at a success;
* ``failure``: ``failure_reward`` at a failure (contact or too close);
* ``timeout``: ``timeout_reward`` at a timeout;
* ``personal_space``: ``-personal_space_weight * max(0, 1 - d_p / personal_space_distance)``
  while the episode goes on, ``d_p`` the robot-centre to nearest-pedestrian-centre distance: a
  penalty for intruding on a walker's space (not in the paper: ``personal_space_weight`` is 0
  by default, and the term is then 0).

So an ending step earns exactly its outcome's reward, as in the paper.

Examples:
    >>> import torch
    >>> from tentarl.envs.config import EnvConfig
    >>> from tentarl.envs.rewards import RewardInputs, reward_terms
    >>> from tentarl.envs.terminations import StepOutcome
    >>> none = StepOutcome.none(2)
    >>> done = StepOutcome(**{**none.__dict__, "success": torch.tensor([False, True])})
    >>> terms = reward_terms(RewardInputs(previous_distance=torch.tensor([2.0, 0.3]),
    ...                                   distance=torch.tensor([1.8, 0.2]), outcome=done), EnvConfig())
    >>> {k: [round(x, 4) for x in v.tolist()] for k, v in terms.items()}
    {'progress': [0.1, 0.0], 'step': [-0.0025, 0.0], 'goal': [0.0, 8.0], 'failure': [0.0, 0.0], 'timeout': [0.0, 0.0], 'personal_space': [0.0, 0.0]}
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from tentarl.envs.config import EnvConfig
from tentarl.envs.terminations import StepOutcome

__all__ = [
    "RewardInputs",
    "progress_term",
    "step_term",
    "goal_term",
    "failure_term",
    "timeout_term",
    "personal_space_term",
    "REWARD_TERMS",
    "reward_terms",
    "total_reward",
]


@dataclass(frozen=True)
class RewardInputs:
    """What the reward terms of one step read (``[N]`` tensors, float64 distances).

    Args:
        previous_distance: robot-goal distance before the step (m).
        distance: robot-goal distance after the step (m).
        outcome: the step's :class:`tentarl.envs.terminations.StepOutcome`.
        closest_pedestrian: robot-centre to nearest-pedestrian-centre distance after the step
            (m; ``inf``: none); ``None`` for no pedestrians.
    """

    previous_distance: torch.Tensor
    distance: torch.Tensor
    outcome: StepOutcome
    closest_pedestrian: torch.Tensor | None = None


def _ongoing(inputs: RewardInputs) -> torch.Tensor:
    o = inputs.outcome
    return ~(o.success | o.failure | o.timeout)


def _constant(mask: torch.Tensor, value: float, like: torch.Tensor) -> torch.Tensor:
    return torch.where(mask, torch.full_like(like, value), torch.zeros_like(like))


def progress_term(inputs: RewardInputs, config: EnvConfig) -> torch.Tensor:
    """``progress_weight * (d(t-1) - d(t))`` while the episode goes on, else 0."""
    value = config.progress_weight * (inputs.previous_distance - inputs.distance)
    return torch.where(_ongoing(inputs), value, torch.zeros_like(value))


def step_term(inputs: RewardInputs, config: EnvConfig) -> torch.Tensor:
    """``step_penalty / max_steps`` while the episode goes on, else 0."""
    return _constant(_ongoing(inputs), config.step_penalty / config.max_steps, inputs.distance)


def goal_term(inputs: RewardInputs, config: EnvConfig) -> torch.Tensor:
    """``goal_reward`` at a success, else 0."""
    return _constant(inputs.outcome.success, config.goal_reward, inputs.distance)


def failure_term(inputs: RewardInputs, config: EnvConfig) -> torch.Tensor:
    """``failure_reward`` at a failure, else 0."""
    return _constant(inputs.outcome.failure, config.failure_reward, inputs.distance)


def timeout_term(inputs: RewardInputs, config: EnvConfig) -> torch.Tensor:
    """``timeout_reward`` at a timeout, else 0."""
    return _constant(inputs.outcome.timeout, config.timeout_reward, inputs.distance)


def personal_space_term(inputs: RewardInputs, config: EnvConfig) -> torch.Tensor:
    """``-personal_space_weight * max(0, 1 - d_p / personal_space_distance)`` while the episode
    goes on, else 0 (and 0 without pedestrians or with the default weight 0).

    Examples:
        >>> import torch
        >>> from tentarl.envs.config import EnvConfig
        >>> from tentarl.envs.rewards import RewardInputs, personal_space_term
        >>> from tentarl.envs.terminations import StepOutcome
        >>> one = torch.ones(3, dtype=torch.float64)
        >>> inputs = RewardInputs(previous_distance=one, distance=one, outcome=StepOutcome.none(3),
        ...                       closest_pedestrian=torch.tensor([0.45, 0.9, float("inf")], dtype=torch.float64))
        >>> personal_space_term(inputs, EnvConfig(personal_space_weight=0.2, personal_space_distance=0.9)).tolist()
        [-0.1, -0.0, -0.0]
    """
    zero = torch.zeros_like(inputs.distance)
    if config.personal_space_weight == 0 or inputs.closest_pedestrian is None:
        return zero
    intrusion = (1.0 - inputs.closest_pedestrian.to(zero.dtype) / config.personal_space_distance).clamp(min=0.0)
    return torch.where(_ongoing(inputs), -config.personal_space_weight * intrusion, zero)


#: name -> term, in the order of the sum
REWARD_TERMS: dict[str, Callable[[RewardInputs, EnvConfig], torch.Tensor]] = {
    "progress": progress_term,
    "step": step_term,
    "goal": goal_term,
    "failure": failure_term,
    "timeout": timeout_term,
    "personal_space": personal_space_term,
}


def reward_terms(inputs: RewardInputs, config: EnvConfig) -> dict[str, torch.Tensor]:
    """Every term of :data:`REWARD_TERMS` for one step: ``{name: [N] float64}``."""
    return {name: term(inputs, config) for name, term in REWARD_TERMS.items()}


def total_reward(terms: dict[str, torch.Tensor]) -> torch.Tensor:
    """The reward: the sum of the terms, in the order of :data:`REWARD_TERMS`.

    Examples:
        >>> import torch
        >>> from tentarl.envs.rewards import total_reward
        >>> total_reward({"progress": torch.tensor([0.5]), "step": torch.tensor([-0.25])}).tolist()
        [0.25]
    """
    out = None
    for name in REWARD_TERMS:
        if name in terms:
            out = terms[name] if out is None else out + terms[name]
    if out is None:
        raise ValueError(f"terms: none of {list(REWARD_TERMS)} given, got {sorted(terms)}")
    return out
