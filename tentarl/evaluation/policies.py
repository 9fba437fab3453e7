"""What ``policy=`` names: a classical planner, a training checkpoint, or a shipped policy.

:func:`resolve_policy` turns the string of ``tentarl-eval policy=...`` into a
:class:`PolicySource`, which builds the env a policy needs (the raw
:class:`tentarl.envs.NavigationEnv` for a planner; the same env with the variant's observation
transforms for a learned policy) and the policy module for that env:

* ``tentabot_heuristic``, ``dwa``, ``teb``: :mod:`tentarl.planners`;
* ``pretrained:NAME``: ``tentarl/pretrained/NAME/checkpoint.pt`` in the installed package;
* anything else: a run folder of ``tentarl-train`` (holding ``checkpoint.pt``) or a checkpoint
  file. The checkpoint is the dict ``tentarl.training.PPOTrainer.state_dict()`` writes:
  ``"actor"`` (the ProbabilisticActor's state dict) and ``"config"`` (the resolved training
  config) are needed. The learned policy acts greedily (the most likely action).

Examples:
    >>> from tentarl.evaluation.policies import resolve_policy
    >>> resolve_policy("dwa").kind
    'planner'
    >>> resolve_policy("/no/such/run")
    Traceback (most recent call last):
    ...
    tentarl.evaluation.policies.CheckpointError: checkpoint '/no/such/run' does not exist (give a tentarl-train run folder, a checkpoint file, pretrained:NAME or one of ['dwa', 'teb', 'tentabot_heuristic'])
"""

from __future__ import annotations

import importlib.resources
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

__all__ = ["CheckpointError", "PolicySource", "resolve_policy", "list_pretrained", "load_eval_checkpoint",
           "PRETRAINED_PREFIX"]

PRETRAINED_PREFIX = "pretrained:"
_CHECKPOINT_NAME = "checkpoint.pt"


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable or not written by ``tentarl-train`` (names the file)."""


def _pretrained_root() -> Path:
    return Path(str(importlib.resources.files("tentarl"))) / "pretrained"


def list_pretrained() -> list[str]:
    """Names of the policies shipped in ``tentarl/pretrained/<NAME>/checkpoint.pt``.

    Examples:
        >>> from tentarl.evaluation.policies import list_pretrained
        >>> isinstance(list_pretrained(), list)
        True
    """
    root = _pretrained_root()
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if (p / _CHECKPOINT_NAME).is_file())


def load_eval_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], str]:
    """Loads a ``tentarl-train`` checkpoint (a run folder or a file); returns ``(state, file)``.

    Raises:
        CheckpointError: naming the file when it does not exist, cannot be unpickled, or lacks
            the ``"actor"`` / ``"config"`` entries.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.evaluation.policies import load_eval_checkpoint
        >>> bad = os.path.join(tempfile.mkdtemp(), "checkpoint.pt")
        >>> _ = open(bad, "wb").write(b"not a checkpoint")
        >>> load_eval_checkpoint(bad)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.evaluation.policies.CheckpointError: checkpoint '...checkpoint.pt' could not be read (corrupt or not a torch file): ...
    """
    file = os.fspath(path)
    if os.path.isdir(file):
        file = os.path.join(file, _CHECKPOINT_NAME)
    if not os.path.isfile(file):
        from tentarl.planners import PLANNERS

        raise CheckpointError(
            f"checkpoint {file!r} does not exist (give a tentarl-train run folder, a checkpoint file, "
            f"pretrained:NAME or one of {sorted(PLANNERS)})"
        )
    try:
        state = torch.load(file, map_location="cpu", weights_only=False)
    except Exception as err:  # noqa: BLE001 - any unpickling failure means a bad file
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise CheckpointError(f"checkpoint {file!r} could not be read (corrupt or not a torch file): {msg}") from None
    if not isinstance(state, Mapping):
        raise CheckpointError(f"checkpoint {file!r} holds a {type(state).__name__}, not a tentarl-train state dict")
    missing = [k for k in ("actor", "config") if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint {file!r} lacks {missing}; was it written by tentarl-train?")
    return dict(state), file


@dataclass
class PolicySource:
    """A resolved ``policy=`` value: builds the env it needs and the policy for that env.

    Attributes:
        name: a short name for tables and file names (planner name, recipe or ``pretrained:NAME``).
        kind: ``"planner"`` or ``"checkpoint"``.
        planner: the planner name (planners only).
        planner_config: the planner's config dataclass (planners only).
        checkpoint: the checkpoint file (learned policies only).
        train_config: the checkpoint's :class:`tentarl.training.TrainConfig` (learned policies).
    """

    name: str
    kind: str
    planner: str | None = None
    planner_config: Any = None
    checkpoint: str | None = None
    train_config: Any = None
    _state: dict[str, Any] | None = field(default=None, repr=False)

    @property
    def robot(self) -> str:
        """The robot preset the policy drives."""
        return self.train_config.robot if self.train_config is not None else "turtlebot3"

    def env_options(self) -> dict[str, Any]:
        """Options for :func:`tentarl.envs.make_env` the policy needs (e.g. skip the depth camera)."""
        if self.kind == "planner":
            from tentarl.planners import planner_uses_depth

            return {"use_depth_camera": planner_uses_depth(self.planner, self.planner_config)}
        opts = dict(self.train_config.env)
        obs = self.train_config.observation
        if obs.kind != "tentabot" or "depth" not in obs.sensors:
            opts.setdefault("use_depth_camera", False)
        return opts

    def make_env(self, maps: Any, *, num_envs: int, seed: int, **options: Any):
        """The env of ``num_envs`` worlds on ``maps`` for this policy (options override the policy's)."""
        from tentarl.envs import make_env

        opts = {**self.env_options(), **options}
        base = make_env(map=maps, robot=self.robot, num_envs=num_envs, seed=seed, **opts)
        if self.kind == "planner":
            return base
        from torchrl.envs import Compose, InitTracker, TransformedEnv

        from tentarl.transforms import build_observation_transforms

        obs = build_observation_transforms(self.train_config.observation, base, robot=self.robot)
        return TransformedEnv(base, Compose(InitTracker(), *obs))

    def make_policy(self, env: Any):
        """The policy module for ``env`` (built by :meth:`make_env`)."""
        if self.kind == "planner":
            from tentarl.planners import make_planner

            base = getattr(env, "base_env", env)
            return make_planner(self.planner, base, config=self.planner_config)
        from tentarl.models import build_actor_critic
        from tentarl.transforms import FRAMES_KEY, VECTOR_KEYS

        actor, _ = build_actor_critic(self.train_config.model, observation_spec=env.observation_spec,
                                      action_spec=env.action_spec_unbatched, frames_key=FRAMES_KEY,
                                      vector_keys=VECTOR_KEYS)
        try:
            actor.load_state_dict(self._state["actor"])
        except (RuntimeError, KeyError) as err:
            raise CheckpointError(
                f"checkpoint {self.checkpoint!r}: the actor does not fit the network of its own config "
                f"(recipe {self.train_config.recipe_name!r}): {str(err).splitlines()[0]}"
            ) from None
        return actor.eval()


def resolve_policy(spec: str, *, planner_overrides: Mapping[str, Any] | None = None) -> PolicySource:
    """Resolves a ``policy=`` string (planner name, ``pretrained:NAME``, run folder or file).

    Args:
        spec: the value of ``policy=``.
        planner_overrides: planner config fields to change (planners only).

    Raises:
        ValueError: for an unknown ``pretrained:`` name (listing the shipped ones).
        CheckpointError: for a missing, unreadable or foreign checkpoint (naming the file).

    Examples:
        >>> from tentarl.evaluation.policies import resolve_policy
        >>> resolve_policy("teb", planner_overrides={"iterations": 5}).planner_config.iterations
        5
        >>> resolve_policy("pretrained:no_such_policy")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: unknown pretrained policy 'no_such_policy' (looked for .../pretrained/no_such_policy/checkpoint.pt); shipped: [...]
    """
    from tentarl.planners import PLANNERS, load_planner_config

    if not isinstance(spec, str) or not spec:
        raise ValueError(f"policy must be a non-empty string, got {spec!r}")
    if spec in PLANNERS:
        return PolicySource(name=spec, kind="planner", planner=spec,
                            planner_config=load_planner_config(spec, planner_overrides))
    if spec.startswith(PRETRAINED_PREFIX):
        name = spec[len(PRETRAINED_PREFIX):]
        file = _pretrained_root() / name / _CHECKPOINT_NAME
        if not name or not file.is_file():
            raise ValueError(f"unknown pretrained policy {name!r} (looked for {file}); shipped: {list_pretrained()}")
        source = _from_checkpoint(str(file))
        source.name = spec
        return source
    return _from_checkpoint(spec)


def _from_checkpoint(path: str) -> PolicySource:
    from tentarl.training.config import TrainConfig

    state, file = load_eval_checkpoint(path)
    data = dict(state["config"]) if isinstance(state["config"], Mapping) else state["config"]
    if isinstance(data, dict):  # evaluation runs where it is: a GPU-trained run loads on the CPU
        data.update(device="cpu", env_device="cpu")
    try:
        config = TrainConfig.from_dict(data)
    except (TypeError, ValueError) as err:
        raise CheckpointError(f"checkpoint {file!r}: its training config is not valid here: {err}") from None
    return PolicySource(name=config.recipe_name, kind="checkpoint", checkpoint=file, train_config=config, _state=state)
