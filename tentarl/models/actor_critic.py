"""Actor (categorical over the K primitives) and critic builders: a variant is a config."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Composite, TensorSpec
from torchrl.modules import ProbabilisticActor, ValueOperator

from tentarl.models.networks import ACTIVATIONS, Conv1dNet, Conv2dNet, FCNet, orthogonal_init

__all__ = ["ModelConfig", "MODEL_KINDS", "build_feature_net", "PolicyNet", "ValueNet", "build_actor_critic", "wrap_actor"]

#: network kind -> number of dimensions of the frames it takes
MODEL_KINDS: dict[str, int] = {"fc": 1, "conv1d": 2, "conv2d": 3}
_FRAME_DOC = {"fc": "flat [F] (layout 'flat')", "conv1d": "[C, L] (layout 'channels')",
              "conv2d": "[C, H, W] (layout 'image', or a laser image / rings)"}


@dataclass(kw_only=True)
class ModelConfig:
    """One network variant; the defaults are the FC net (``model=fc``), ``configs/model/`` the others.

    Attributes:
        kind: ``"fc"``, ``"conv1d"`` or ``"conv2d"``.
        hidden: sizes of the fully connected layers after the (optional) convolutions.
        channels, kernels, strides: convolution layers (empty for ``"fc"``).
        activation: ``"relu"``, ``"tanh"``, ``"elu"`` or ``"silu"``.
        ortho_init: orthogonal initialisation (gains sqrt(2), 0.01 for the logits, 1 for the
            value), as Stable-Baselines3 (which the authors used) does.

    Examples:
        >>> from tentarl.models import ModelConfig
        >>> ModelConfig(kind="conv1d", channels=[32, 32, 32], kernels=[2, 2, 2], strides=[2, 2, 2]).hidden
        (400, 300)
        >>> ModelConfig(kind="lstm")
        Traceback (most recent call last):
        ...
        ValueError: model.kind: unknown network kind 'lstm'; known: ['conv1d', 'conv2d', 'fc']
    """

    kind: str = "fc"
    hidden: tuple[int, ...] = (400, 300)
    channels: tuple[int, ...] = ()
    kernels: tuple[int, ...] = ()
    strides: tuple[int, ...] = ()
    activation: str = "relu"
    ortho_init: bool = True

    def __post_init__(self) -> None:
        if self.kind not in MODEL_KINDS:
            raise ValueError(f"model.kind: unknown network kind {self.kind!r}; known: {sorted(MODEL_KINDS)}")
        for name in ("hidden", "channels", "kernels", "strides"):
            value = tuple(getattr(self, name))
            if not all(v > 0 for v in value):
                raise ValueError(f"model.{name}: must be positive ints, got {list(value)}")
            setattr(self, name, value)
        if not self.hidden:
            raise ValueError("model.hidden: at least one fully connected layer is needed")
        if self.kind == "fc" and self.channels:
            raise ValueError("model.channels: an 'fc' network has no convolutions; leave channels empty")
        if self.kind != "fc" and not (len(self.channels) == len(self.kernels) == len(self.strides) > 0):
            raise ValueError(
                f"model.channels/kernels/strides: a {self.kind!r} network needs one entry per layer in "
                f"each, got {list(self.channels)}, {list(self.kernels)}, {list(self.strides)}"
            )
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"model.activation: unknown {self.activation!r}; known: {sorted(ACTIVATIONS)}")

    @property
    def frame_ndim(self) -> int:
        """Dimensions of the frames this network takes."""
        return MODEL_KINDS[self.kind]


def build_feature_net(config: ModelConfig, frame_shape: Sequence[int], vector_dim: int) -> nn.Module:
    """The feature network of ``config`` for frames of ``frame_shape`` and ``vector_dim`` extras.

    Raises:
        ValueError: when the frames do not have the dimensions the network takes (naming both).

    Examples:
        >>> from tentarl.models import ModelConfig, build_feature_net
        >>> build_feature_net(ModelConfig(kind="fc"), [525], 4).out_features
        300
        >>> build_feature_net(ModelConfig(kind="conv2d", channels=(8,), kernels=(2,), strides=(1,)),
        ...                   [525], 4)
        Traceback (most recent call last):
        ...
        ValueError: network 'conv2d' takes frames [C, H, W] (layout 'image', or a laser image / rings), but the observation gives frames of shape [525]
    """
    frame_shape = [int(s) for s in frame_shape]
    if len(frame_shape) != config.frame_ndim:
        raise ValueError(
            f"network {config.kind!r} takes frames {_FRAME_DOC[config.kind]}, but the observation "
            f"gives frames of shape {frame_shape}"
        )
    if config.kind == "fc":
        return FCNet(frame_shape, vector_dim=vector_dim, hidden=config.hidden, activation=config.activation)
    cls = Conv1dNet if config.kind == "conv1d" else Conv2dNet
    return cls(frame_shape, vector_dim=vector_dim, channels=config.channels, kernels=config.kernels,
               strides=config.strides, hidden=config.hidden, activation=config.activation)


class PolicyNet(nn.Module):
    """Feature network + linear layer to the ``K`` logits.

    Examples:
        >>> import torch
        >>> from tentarl.models import FCNet, PolicyNet
        >>> PolicyNet(FCNet([10], vector_dim=4), 105)(torch.zeros(2, 10), torch.zeros(2, 4)).shape
        torch.Size([2, 105])
    """

    def __init__(self, features: nn.Module, num_actions: int, *, ortho_init: bool = True) -> None:
        super().__init__()
        self.features = features
        self.head = nn.Linear(features.out_features, num_actions)
        if ortho_init:
            orthogonal_init(self.features, math.sqrt(2))
            orthogonal_init(self.head, 0.01)

    def forward(self, frames: torch.Tensor, *vectors: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(frames, *vectors))


class ValueNet(nn.Module):
    """Feature network + linear layer to the state value ``[*batch, 1]``.

    Examples:
        >>> import torch
        >>> from tentarl.models import FCNet, ValueNet
        >>> ValueNet(FCNet([10], vector_dim=0))(torch.zeros(2, 10)).shape
        torch.Size([2, 1])
    """

    def __init__(self, features: nn.Module, *, ortho_init: bool = True) -> None:
        super().__init__()
        self.features = features
        self.head = nn.Linear(features.out_features, 1)
        if ortho_init:
            orthogonal_init(self.features, math.sqrt(2))
            orthogonal_init(self.head, 1.0)

    def forward(self, frames: torch.Tensor, *vectors: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(frames, *vectors))


def _leaf_shape(observation_spec: Composite, key) -> list[int]:
    try:
        spec = observation_spec[key]
    except KeyError:
        known = sorted(str(k) for k in observation_spec.keys(True, True))
        raise ValueError(f"the observation has no entry {key!r} for the network; it has {known}") from None
    return list(spec.shape[len(observation_spec.shape):])


def _vector_dim(observation_spec: Composite, keys: Sequence) -> int:
    total = 0
    for key in keys:
        shape = _leaf_shape(observation_spec, key)
        if len(shape) != 1:
            raise ValueError(f"vector input {key!r} must be 1-D per world, got shape {shape}")
        total += shape[0]
    return total


def build_actor_critic(
    config: ModelConfig,
    *,
    observation_spec: Composite,
    action_spec: TensorSpec,
    frames_key="observation",
    vector_keys: Sequence = ("target", "previous_action"),
    critic_vector_keys: Sequence = (),
    device: torch.device | str | None = None,
) -> tuple[ProbabilisticActor, ValueOperator]:
    """A categorical actor over the ``K`` actions and a value critic, separate networks.

    With ``critic_vector_keys`` the critic reads more than the actor (an asymmetric
    actor-critic, e.g. the privileged ``"critic_walkers"``); the actor's inputs stay the same.

    Args:
        config: the network variant.
        observation_spec: the (transformed) env's observation spec; shapes after its batch dims
            are the per-world shapes.
        action_spec: the env's action spec (a ``Categorical`` over ``K``).
        frames_key: the stacked observation the convolutions (or the FC input) take.
        vector_keys: vectors concatenated after the frame features.
        critic_vector_keys: vectors only the critic reads, after ``vector_keys``.
        device: where the parameters go.

    Returns:
        ``(actor, critic)``: the actor writes ``"logits"``, ``"action"`` and
        ``"action_log_prob"``; the critic writes ``"state_value"``.

    Examples:
        >>> import torch
        >>> from torchrl.data import Categorical, Composite, Unbounded
        >>> from tensordict import TensorDict
        >>> from tentarl.models import ModelConfig, build_actor_critic
        >>> obs = Composite(observation=Unbounded((4, 5, 105)), target=Unbounded((4, 2)),
        ...                 previous_action=Unbounded((4, 2)), shape=(4,))
        >>> cfg = ModelConfig(kind="conv1d", channels=(32, 32, 32), kernels=(2, 2, 2), strides=(2, 2, 2))
        >>> actor, critic = build_actor_critic(cfg, observation_spec=obs,
        ...                                    action_spec=Categorical(105, shape=(4,)))
        >>> td = critic(actor(obs.zero()))
        >>> td["action"].shape, td["logits"].shape, td["state_value"].shape
        (torch.Size([4]), torch.Size([4, 105]), torch.Size([4, 1]))
    """
    frame_shape = _leaf_shape(observation_spec, frames_key)
    vector_dim, critic_dim = (_vector_dim(observation_spec, keys) for keys in (vector_keys, critic_vector_keys))
    space = getattr(action_spec, "space", None)
    num_actions = getattr(space, "n", None)
    if num_actions is None:
        raise ValueError(f"the action spec must be categorical over the primitives, got {type(action_spec).__name__}")
    in_keys = [frames_key, *vector_keys]
    policy = PolicyNet(build_feature_net(config, frame_shape, vector_dim), int(num_actions),
                       ortho_init=config.ortho_init).to(device)
    value = ValueNet(build_feature_net(config, frame_shape, vector_dim + critic_dim),
                     ortho_init=config.ortho_init).to(device)
    critic = ValueOperator(value, in_keys=[*in_keys, *critic_vector_keys])
    return wrap_actor(policy, in_keys=in_keys, action_spec=action_spec), critic


def wrap_actor(policy: nn.Module, *, in_keys: Sequence, action_spec: TensorSpec) -> ProbabilisticActor:
    """The categorical ``ProbabilisticActor`` over a logits network (``actor.module[0].module`` is ``policy``).

    Examples:
        >>> import torch
        >>> from torchrl.data import Categorical
        >>> from tentarl.models import FCNet, PolicyNet, wrap_actor
        >>> actor = wrap_actor(PolicyNet(FCNet([10], vector_dim=0), 3), in_keys=["observation"],
        ...                    action_spec=Categorical(3))
        >>> from tensordict import TensorDict
        >>> actor(TensorDict(observation=torch.zeros(2, 10), batch_size=[2]))["action"].shape
        torch.Size([2])
    """
    return ProbabilisticActor(
        TensorDictModule(policy, in_keys=list(in_keys), out_keys=["logits"]),
        in_keys=["logits"],
        spec=action_spec,
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
    )
