""":class:`PolicySpec`: what rebuilding a trained actor needs, computed once from the env's specs.

Every checkpoint stores it as plain data (``"policy_spec"``) next to the policy weights
(``"policy"``, the :class:`~tentarl.models.PolicyNet` state dict); evaluation and export read
it and rebuild the network and its environment from it -- nothing is re-derived from a config
or parsed out of parameter names.

Examples:
    >>> from tentarl.envs import make_env
    >>> from tentarl.models import PolicySpec
    >>> from tentarl.training.config import recipe_config
    >>> cfg = recipe_config("laser_fc")
    >>> spec = PolicySpec.from_env(make_env(map="t0s", num_envs=2, recipe=cfg), cfg)
    >>> spec.in_keys, spec.input_shapes["observation"], spec.num_actions
    (['observation', 'target', 'previous_action'], [450], 105)
    >>> PolicySpec.from_plain(spec.to_plain()) == spec
    True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from torchrl.data import Categorical

from tentarl.models.actor_critic import ModelConfig, PolicyNet, build_feature_net, wrap_actor
from tentarl.transforms import FRAMES_KEY, VECTOR_KEYS, ObservationConfig

__all__ = ["PolicySpec"]


@dataclass(kw_only=True)
class PolicySpec:
    """The recipe, inputs and actions of a trained actor (stored in every checkpoint).

    Attributes:
        recipe: the recipe name.
        robot: the robot config name.
        observation: the observation variant (rebuilds the policy's env transforms).
        model: the network variant.
        frames_key: the stacked-frames input.
        vector_keys: the vector inputs after the frames, in order.
        input_shapes: per-world shape of every input key.
        num_actions: ``K``, the number of motion primitives (categorical actions).
    """

    recipe: str
    robot: str
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    frames_key: str = FRAMES_KEY
    vector_keys: tuple[str, ...] = VECTOR_KEYS
    input_shapes: dict[str, list[int]] = field(default_factory=dict)
    num_actions: int = 0

    def __post_init__(self) -> None:
        self.vector_keys = tuple(self.vector_keys)
        if self.vector_keys != self.observation.vector_keys:
            raise ValueError(f"policy spec: vector_keys {list(self.vector_keys)} differ from those its observation "
                             f"gives {list(self.observation.vector_keys)}")
        self.input_shapes = {k: [int(s) for s in v] for k, v in self.input_shapes.items()}
        missing = [k for k in self.in_keys if k not in self.input_shapes]
        if missing:
            raise ValueError(f"policy spec: no input shape for {missing}; has {sorted(self.input_shapes)}")
        for key in self.vector_keys:
            if len(self.input_shapes[key]) != 1:
                raise ValueError(f"policy spec: vector input {key!r} must be 1-D, got {self.input_shapes[key]}")
        if self.num_actions < 1:
            raise ValueError(f"policy spec: num_actions must be >= 1, got {self.num_actions}")

    @classmethod
    def from_env(cls, env: Any, config: Any) -> PolicySpec:
        """Reads the inputs and actions off the specs of ``env`` (built by ``make_env(recipe=config)``).

        Args:
            env: the policy environment.
            config: its :class:`tentarl.training.TrainConfig`.
        """
        obs = env.observation_spec
        batch = len(obs.shape)
        shapes = {}
        vector_keys = config.observation.vector_keys
        for key in (FRAMES_KEY, *vector_keys):
            if key not in obs.keys():
                raise ValueError(f"the env has no policy input {key!r}; it has {sorted(map(str, obs.keys()))}")
            shapes[key] = list(obs[key].shape[batch:])
        space = getattr(env.action_spec_unbatched, "space", None)
        if getattr(space, "n", None) is None:
            raise ValueError(f"the action spec must be categorical, got {type(env.action_spec_unbatched).__name__}")
        return cls(recipe=config.recipe_name, robot=config.robot, observation=config.observation, model=config.model,
                   vector_keys=vector_keys, input_shapes=shapes, num_actions=int(space.n))

    @property
    def in_keys(self) -> list[str]:
        """The network's input keys: the frames, then the vectors."""
        return [self.frames_key, *self.vector_keys]

    @property
    def frame_shape(self) -> list[int]:
        """Per-world shape of the stacked frames."""
        return self.input_shapes[self.frames_key]

    @property
    def vector_dim(self) -> int:
        """Total size of the vector inputs."""
        return sum(self.input_shapes[k][0] for k in self.vector_keys)

    def make_policy_net(self) -> PolicyNet:
        """A fresh :class:`PolicyNet` of this shape (load a checkpoint's ``"policy"`` into it)."""
        features = build_feature_net(self.model, self.frame_shape, self.vector_dim)
        return PolicyNet(features, self.num_actions, ortho_init=False)

    def make_actor(self, policy_net: PolicyNet | None = None, *, device: torch.device | str | None = None):
        """The ``ProbabilisticActor`` over ``policy_net`` (default: a fresh one) for a policy env."""
        net = policy_net if policy_net is not None else self.make_policy_net()
        return wrap_actor(net.to(device), in_keys=self.in_keys, action_spec=Categorical(self.num_actions))

    def check_env(self, env: Any) -> None:
        """Fails naming the key when ``env``'s policy inputs differ from this spec's."""
        obs = env.observation_spec
        batch = len(obs.shape)
        for key, shape in self.input_shapes.items():
            have = list(obs[key].shape[batch:]) if key in obs.keys() else None
            if have != shape:
                raise ValueError(f"recipe {self.recipe!r}: the policy takes {key!r} of shape {shape}, the env gives {have}")

    def to_plain(self) -> dict[str, Any]:
        """Plain data (dicts, lists, numbers, strings): what a checkpoint stores."""
        from tentarl.config import to_plain

        return to_plain(self)

    @classmethod
    def from_plain(cls, data: Any, *, where: str = "policy spec") -> PolicySpec:
        """Rebuilds a spec from :meth:`to_plain`'s data (errors name ``where`` and the key)."""
        from tentarl.config import from_plain

        return from_plain(cls, data, where=where)
