"""Feature networks and actor-critic builders for the seven variants.

Examples:
    >>> from tentarl.models import ModelConfig
    >>> ModelConfig(kind="fc").frame_ndim
    1
"""

from tentarl.models.actor_critic import (
    MODEL_KINDS,
    ModelConfig,
    PolicyNet,
    ValueNet,
    build_actor_critic,
    build_feature_net,
)
from tentarl.models.networks import ACTIVATIONS, Conv1dNet, Conv2dNet, FCNet, orthogonal_init

__all__ = [
    "ACTIVATIONS",
    "FCNet",
    "Conv1dNet",
    "Conv2dNet",
    "orthogonal_init",
    "MODEL_KINDS",
    "ModelConfig",
    "PolicyNet",
    "ValueNet",
    "build_actor_critic",
    "build_feature_net",
]
