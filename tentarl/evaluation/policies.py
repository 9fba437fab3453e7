"""What ``policy=`` names: a classical planner, a training checkpoint, a shipped policy, or the oracle.

:func:`resolve_policy` turns the string of ``tentarl-eval policy=...`` into a
:class:`PolicySource`, which builds the env a policy needs with :func:`tentarl.make_env` (the
raw :class:`tentarl.envs.NavigationEnv` for a planner; ``recipe=`` the checkpoint's
:class:`~tentarl.models.PolicySpec` for a learned policy) and the policy module for that env:

* ``tentabot_heuristic``, ``dwa``, ``teb``: :mod:`tentarl.planners`;
* ``pretrained:NAME``: ``tentarl/pretrained/NAME/checkpoint.pt`` in the installed package;
* ``oracle``, ``oracle_unicycle``: no policy but the upper bounds of :mod:`tentarl.evaluation.oracle`
  (whether any robot could have won each episode, knowing the walkers' future; the second keeps
  the robot's heading: forward only, at its top turn rate);
* ``foresight``: the lower bound of :mod:`tentarl.evaluation.foresight` (the real robot, driven by
  a planner that knows the walkers' future); ``foresight_cv``: the same planner on the walkers'
  exact present state, carried on at constant velocity; ``foresight_social``: that state run on by
  the walkers' social force model; ``foresight_detected``: the walkers a LiDAR-map detector finds,
  run on by that model;
* anything else: a run folder of ``tentarl-train`` (holding ``checkpoint.pt``) or a checkpoint
  file, loaded with ``weights_only=True``: its ``"policy"`` weights and ``"policy_spec"`` are
  needed. The learned policy acts greedily (the most likely action).

Examples:
    >>> from tentarl.evaluation.policies import resolve_policy
    >>> resolve_policy("dwa").kind
    'planner'
    >>> resolve_policy("/no/such/run")
    Traceback (most recent call last):
    ...
    tentarl.training.checkpoint.CheckpointError: checkpoint '/no/such/run' does not exist (give a tentarl-train run folder, a checkpoint file, pretrained:NAME, one of ['foresight', 'foresight_cv', 'foresight_detected', 'foresight_social', 'oracle', 'oracle_unicycle'] (the oracles) or one of ['dwa', 'teb', 'tentabot_heuristic'] (the planners))
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from tentarl.evaluation.oracle import FORESIGHT_DETECTED, FORESIGHT_PREDICTIONS, ORACLES
from tentarl.export import PRETRAINED_PREFIX, resolve_checkpoint
from tentarl.training.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint
from tentarl.training.pretrained import list_pretrained

__all__ = ["CheckpointError", "PolicySource", "resolve_policy", "list_pretrained", "load_eval_checkpoint",
           "PRETRAINED_PREFIX"]


def load_eval_checkpoint(path: str | os.PathLike) -> tuple[dict[str, Any], str]:
    """Loads a ``tentarl-train`` checkpoint (a run folder, a file or ``pretrained:NAME``); returns ``(state, file)``.

    Raises:
        CheckpointError: naming the file when it does not exist, cannot be read safely
            (``weights_only=True``), or lacks the ``"policy"`` / ``"policy_spec"`` entries.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.evaluation.policies import load_eval_checkpoint
        >>> bad = os.path.join(tempfile.mkdtemp(), "checkpoint.pt")
        >>> _ = open(bad, "wb").write(b"not a checkpoint")
        >>> load_eval_checkpoint(bad)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.training.checkpoint.CheckpointError: checkpoint '...checkpoint.pt' could not be read safely: not a torch file ...
    """
    try:
        file, _ = resolve_checkpoint(path)
    except CheckpointError:
        if os.fspath(path).startswith(PRETRAINED_PREFIX):
            raise
        from tentarl.planners import PLANNERS

        missing = os.path.join(path, CHECKPOINT_NAME) if os.path.isdir(path) else os.fspath(path)
        raise CheckpointError(
            f"checkpoint {missing!r} does not exist (give a tentarl-train run folder, a checkpoint file, "
            f"pretrained:NAME, one of {sorted(ORACLES)} (the oracles) or one of {sorted(PLANNERS)} (the planners))"
        ) from None
    state = load_checkpoint(file)
    missing = [k for k in ("policy", "policy_spec") if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint {file!r} lacks {missing}; was it written by tentarl-train?")
    return state, file


@dataclass
class PolicySource:
    """A resolved ``policy=`` value: builds the env it needs and the policy for that env.

    Attributes:
        name: a short name for tables and file names (planner name, recipe or ``pretrained:NAME``).
        kind: ``"planner"``, ``"checkpoint"`` or ``"oracle"`` (the upper bound of
            :mod:`tentarl.evaluation.oracle`, ``policy=oracle``).
        planner: the planner's or the oracle's name (``policy=`` as given; ``name`` may be relabelled).
        planner_config: the planner's config dataclass (planners, and the foresight planners'
            :class:`~tentarl.evaluation.foresight.ForesightConfig`).
        checkpoint: the checkpoint file (learned policies only).
        spec: the checkpoint's :class:`~tentarl.models.PolicySpec` (learned policies only).
        env_config: the test conditions (:class:`tentarl.envs.EnvConfig`; ``None``: the defaults).
        subgoal: planners only: steer to a subgoal this many metres along the geodesic path
            (:class:`~tentarl.transforms.subgoal.GeodesicSubgoal`); ``None``: to the goal.
        robot_choice: planners and the oracle: the robot to drive (a name or a robot YAML;
            ``None``: ``turtlebot3``); a learned policy drives its checkpoint's.
    """

    name: str
    kind: str
    planner: str | None = None
    planner_config: Any = None
    checkpoint: str | None = None
    spec: Any = None
    env_config: Any = None
    subgoal: float | None = None
    robot_choice: str | None = None
    _state: dict[str, Any] | None = field(default=None, repr=False)

    @property
    def robot(self) -> str:
        """The robot the policy drives: the checkpoint's, else ``robot_choice`` or ``"turtlebot3"``.

        Examples:
            >>> from tentarl.evaluation.policies import resolve_policy
            >>> resolve_policy("dwa").robot, resolve_policy("dwa", robot="turtlebot3_reverse").robot
            ('turtlebot3', 'turtlebot3_reverse')
        """
        if self.spec is not None:
            return self.spec.robot
        return self.robot_choice or "turtlebot3"

    def make_env(self, maps: Any, *, num_envs: int, seed: int, **options: Any):
        """The env of ``num_envs`` worlds on ``maps`` for this policy (``options``: EnvConfig fields)."""
        from tentarl.envs import make_env

        if self.kind == "oracle":  # the walkers' future or state, no sensor of its own: the LiDAR only
            from tentarl.evaluation.oracle import NEED_FIXED_FUTURE, check_oracle_env_config

            if self.planner in NEED_FIXED_FUTURE:
                check_oracle_env_config(self.env_config)
            options.setdefault("use_depth_camera", False)
            env = make_env(map=maps, robot=self.robot, num_envs=num_envs, seed=seed, config=self.env_config,
                           **options)
            if self.planner != FORESIGHT_DETECTED:
                return env
            from torchrl.envs import TransformedEnv

            from tentarl.transforms.pipeline import lidar_walkers

            # the walkers a people detector finds in the scan and the map, as the detected policies see them
            return TransformedEnv(env, lidar_walkers(env, source="lidar_map", slots=self.planner_config.walkers))
        if self.kind == "planner":
            from tentarl.planners import planner_uses_depth

            options.setdefault("use_depth_camera", planner_uses_depth(self.planner, self.planner_config))
            env = make_env(map=maps, robot=self.robot, num_envs=num_envs, seed=seed, config=self.env_config,
                           **options)
            if self.subgoal is None:
                return env
            from torchrl.envs import TransformedEnv

            from tentarl.transforms.subgoal import GeodesicSubgoal

            return TransformedEnv(env, GeodesicSubgoal(env.maps, lookahead=self.subgoal))
        env = make_env(map=maps, num_envs=num_envs, seed=seed, recipe=self.spec, config=self.env_config, **options)
        try:
            self.spec.check_env(env)
        except ValueError as err:
            raise CheckpointError(f"checkpoint {self.checkpoint!r}: {err}") from None
        return env

    def use_walkers_source(self, walkers_source: str) -> None:
        """Runs a checkpoint that reads walkers on another source of them (``observation.walkers_source``).

        Raises:
            CheckpointError: the policy is no checkpoint, or its policy reads no walkers.
        """
        if self.spec is None or not self.spec.observation.walkers:
            raise CheckpointError(f"walkers_source={walkers_source!r}: policy {self.name!r} reads no walkers "
                                  "(a checkpoint trained with observation.walkers > 0 does)")
        self.spec = replace(self.spec, observation=replace(self.spec.observation, walkers_source=walkers_source))

    def use_tracker(self, changes: dict[str, Any]) -> None:
        """Runs a checkpoint on a LiDAR walker source with some of its tracker's settings changed.

        Raises:
            CheckpointError: the policy is no checkpoint, or it reads no walkers from the LiDAR.
            ValueError: an unknown tracker setting or a bad value (named).
        """
        from tentarl.evaluation.config import tracker_with

        if self.spec is None or not self.spec.observation.walkers or \
                self.spec.observation.walkers_source not in ("lidar", "lidar_map"):
            raise CheckpointError(f"tracker: {changes!r}: policy {self.name!r} reads no walkers from the LiDAR "
                                  "(give walkers_source=lidar or lidar_map for one that reads walkers)")
        tracker = tracker_with(changes, self.spec.observation.tracker)
        self.spec = replace(self.spec, observation=replace(self.spec.observation, tracker=tracker))

    def make_policy(self, env: Any):
        """The policy module for ``env`` (built by :meth:`make_env`).

        Raises:
            ValueError: for the oracle, which is no policy (:func:`tentarl.evaluation.oracle.oracle_episodes`
                runs its episodes).
        """
        if self.kind == "oracle":
            raise ValueError("the oracle is no policy: its episodes come from tentarl.evaluation.oracle.oracle_episodes")
        if self.kind == "planner":
            from tentarl.planners import make_planner

            from tentarl.planners.base import SteerTo

            base = getattr(env, "base_env", env)
            planner = make_planner(self.planner, base, config=self.planner_config)
            return planner if self.subgoal is None else SteerTo(planner, goal_key="subgoal")
        net = self.spec.make_policy_net()
        try:
            net.load_state_dict(self._state["policy"])
        except RuntimeError as err:
            raise CheckpointError(
                f"checkpoint {self.checkpoint!r}: the policy weights do not fit the network of its own spec "
                f"(recipe {self.spec.recipe!r}): {str(err).splitlines()[0]}"
            ) from None
        return self.spec.make_actor(net).eval()


def resolve_policy(spec: str, *, planner_overrides: Any = None, robot: str | None = None) -> PolicySource:
    """Resolves a ``policy=`` string (planner name, ``pretrained:NAME``, run folder or file, or an oracle).

    Args:
        spec: the value of ``policy=``.
        planner_overrides: the planner's config dataclass, or a mapping of fields to change
            (planners; for ``foresight`` and its variants a mapping of
            :class:`~tentarl.evaluation.foresight.ForesightConfig` fields).
        robot: planners and the oracle: the robot to drive (``None``: ``turtlebot3``). For a
            checkpoint it must be ``None`` or the checkpoint's own robot.

    Raises:
        CheckpointError: for an unknown ``pretrained:`` name (listing the shipped ones), or a
            missing, unreadable or foreign checkpoint (naming the file).

    Examples:
        >>> from tentarl.evaluation.policies import resolve_policy
        >>> resolve_policy("teb", planner_overrides={"iterations": 5}).planner_config.iterations
        5
        >>> resolve_policy("pretrained:no_such_policy")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.training.checkpoint.CheckpointError: unknown pretrained policy 'no_such_policy' (looked for .../pretrained/no_such_policy/checkpoint.pt); shipped: [...]
    """
    from tentarl.models import PolicySpec
    from tentarl.planners import PLANNERS, load_planner_config

    if not isinstance(spec, str) or not spec:
        raise ValueError(f"policy must be a non-empty string, got {spec!r}")
    if spec in ORACLES:
        config = None
        if spec in FORESIGHT_PREDICTIONS:  # a planner of the real robot: its settings
            from tentarl.evaluation.foresight import ForesightConfig

            config = ForesightConfig.for_policy(spec, dict(planner_overrides or {}))
        return PolicySource(name=spec, kind="oracle", planner=spec, planner_config=config, robot_choice=robot)
    if spec in PLANNERS:
        cfg = planner_overrides
        if cfg is None or isinstance(cfg, Mapping):
            cfg = load_planner_config(spec, cfg)
        return PolicySource(name=spec, kind="planner", planner=spec, planner_config=cfg, robot_choice=robot)
    state, file = load_eval_checkpoint(spec)
    policy_spec = PolicySpec.from_plain(state["policy_spec"], where=f"checkpoint {file!r}: policy_spec")
    if robot is not None and robot != policy_spec.robot:
        raise CheckpointError(f"checkpoint {file!r} drives {policy_spec.robot!r}, not robot={robot!r}")
    name = spec if spec.startswith(PRETRAINED_PREFIX) else policy_spec.recipe
    return PolicySource(name=name, kind="checkpoint", checkpoint=file, spec=policy_spec, _state=state)
