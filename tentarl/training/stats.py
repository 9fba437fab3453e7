"""Episode statistics of a collected batch: the one reader of the env's outcome keys in training.

The env writes the outcome of every step (:mod:`tentarl.envs.terminations`): bool
``("metrics", "success" | "failure" | "timeout")``, exactly one true at the step an episode
ends, and the failure's causes ``("metrics", "contact" | "too_close" | "pedestrian")``; and the
reward terms ``("reward_terms", name)`` (:mod:`tentarl.envs.rewards`). :func:`episode_stats`
reads them from a batch ``[..., T]`` of a TorchRL collector, for the training log and the
curriculum.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tentarl.training.stats import episode_stats
    >>> def flags(*v): return torch.tensor(v)[:, None]
    >>> nxt = TensorDict({
    ...     "done": flags(False, True, True, True),
    ...     "episode_reward": torch.tensor([[0.0], [8.0], [-5.0], [-4.5]]),
    ...     "metrics": {"success": flags(False, True, False, False), "failure": flags(False, False, True, False),
    ...                 "timeout": flags(False, False, False, True), "contact": flags(False, False, True, False),
    ...                 "too_close": flags(False, False, False, False), "pedestrian": flags(False, False, True, False)},
    ...     "reward_terms": {"goal": torch.tensor([[0.0], [8.0], [0.0], [0.0]])},
    ... }, batch_size=[4])
    >>> s = episode_stats(TensorDict({"next": nxt}, batch_size=[4]))
    >>> s["episodes"], s["success_rate"], s["failure_rate"], s["timeout_rate"], s["pedestrian_rate"]
    (3, 0.3333333333333333, 0.3333333333333333, 0.3333333333333333, 0.3333333333333333)
    >>> s["success"].tolist(), s["returns"].tolist(), s["reward_terms"]["goal"]
    ([True, False, False], [8.0, -5.0, -4.5], 2.0)
"""

from __future__ import annotations

import math
from typing import Any

import torch
from tensordict import TensorDictBase

__all__ = ["OUTCOMES", "FAILURE_CAUSES", "episode_stats", "episode_worlds"]

#: the outcomes of an episode (exactly one per ended episode)
OUTCOMES = ("success", "failure", "timeout")
#: the causes of a failure (any number of them per failed episode)
FAILURE_CAUSES = ("contact", "too_close", "pedestrian")


def episode_stats(batch: TensorDictBase) -> dict[str, Any]:
    """Outcomes, returns and reward terms of the episodes that ended in a collected batch.

    Args:
        batch: a collector batch (any batch shape) with the env's ``"next"`` entries; the
            return is read from ``("next", "episode_reward")`` (TorchRL's ``RewardSum``) when
            present.

    Returns:
        A dict with ``episodes`` (how many ended); ``returns`` ``[E]`` float; one bool ``[E]``
        tensor per outcome (``success``, ``failure``, ``timeout``) and per failure cause
        (``contact``, ``too_close``, ``pedestrian``), one entry per ended episode; the rates
        ``<name>_rate`` of each (fractions of the ended episodes; the three outcome rates sum
        to 1; NaN when no episode ended); and ``reward_terms``: ``{name: mean per step}`` over
        all steps of the batch.

    Raises:
        KeyError: the batch lacks ``("next", "done")`` or an outcome key of the env.
        ValueError: an ended episode has not exactly one outcome (an env that breaks the
            contract).
    """
    nxt = batch.get("next")
    done = nxt.get("done").reshape(-1).bool()
    n = int(done.sum())
    out: dict[str, Any] = {"episodes": n}
    ret = nxt.get("episode_reward", None)
    out["returns"] = ret.reshape(-1)[done] if ret is not None else torch.zeros(0)
    for name in OUTCOMES + FAILURE_CAUSES:
        out[name] = nxt.get(("metrics", name)).reshape(-1)[done].bool()
    count = sum(out[name].long() for name in OUTCOMES) if n else torch.zeros(0, dtype=torch.long)
    if n and not bool((count == 1).all()):
        raise ValueError(f"episode_stats: {int((count != 1).sum())} ended episode(s) without exactly one outcome")
    for name in OUTCOMES + FAILURE_CAUSES:
        out[f"{name}_rate"] = int(out[name].sum()) / n if n else math.nan
    terms = nxt.get("reward_terms", None)
    out["reward_terms"] = (
        {k: float(terms.get(k).float().mean()) for k in terms.keys()} if terms is not None else {}
    )
    return out


def episode_worlds(batch: TensorDictBase) -> torch.Tensor:
    """The world of each episode that ended in ``batch``, in the order of :func:`episode_stats`.

    A world is an index over the batch's leading dimensions flattened (time is the last), which
    for a collector's batch is the env index in the order of the world names it was built with
    (``[N, T]`` from one env of ``N`` worlds, ``[W, N / W, T]`` stacked from ``W`` workers).

    Args:
        batch: a collector batch ``[..., T]`` with ``("next", "done")``.

    Returns:
        ``[E]`` long tensor, one entry per ended episode.

    Raises:
        ValueError: ``("next", "done")`` holds more than one flag per step.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.training.stats import episode_worlds
        >>> done = torch.tensor([[False, True, False], [True, False, True]])[..., None]   # 2 worlds x 3 steps
        >>> episode_worlds(TensorDict({"next": {"done": done}}, batch_size=[2, 3])).tolist()
        [0, 1, 1]
    """
    done = batch.get(("next", "done"))
    if done.numel() != batch.numel():
        raise ValueError(f"episode_worlds: ('next', 'done') of shape {tuple(done.shape)} is not one flag per step "
                         f"of the batch {tuple(batch.batch_size)}")
    steps = batch.batch_size[-1] if batch.ndim else 1
    return torch.nonzero(done.reshape(-1).bool()).reshape(-1) // steps
