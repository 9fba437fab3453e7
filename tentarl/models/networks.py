"""Feature networks of the seven variants: FC, Conv1d + FC and Conv2d + FC (METHOD 7).

Every network maps a stacked observation ``frames [*batch, *frame_shape]`` and zero or more
vectors (the goal ``[*batch, 2]`` and the previous action ``[*batch, 2]``) to features
``[*batch, hidden[-1]]``: the convolutions (if any) see the frames only, their flattened output
is concatenated with the vectors, then the fully connected layers follow. Leading batch
dimensions of any number are allowed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["FCNet", "Conv1dNet", "Conv2dNet", "ACTIVATIONS", "orthogonal_init"]

ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "silu": nn.SiLU}


def _activation(name: str) -> type[nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(f"unknown activation {name!r}; known: {sorted(ACTIVATIONS)}")
    return ACTIVATIONS[name]


def _mlp(in_dim: int, hidden: Sequence[int], activation: str) -> nn.Sequential:
    act = _activation(activation)
    layers: list[nn.Module] = []
    for h in hidden:
        if not isinstance(h, int) or h < 1:
            raise ValueError(f"hidden layer sizes must be positive ints, got {list(hidden)}")
        layers += [nn.Linear(in_dim, h), act()]
        in_dim = h
    return nn.Sequential(*layers)


def orthogonal_init(module: nn.Module, gain: float = math.sqrt(2)) -> nn.Module:
    """Orthogonal weights (``gain``) and zero biases for every Linear / Conv layer (SB3's default).

    Examples:
        >>> from torch import nn
        >>> from tentarl.models import orthogonal_init
        >>> layer = orthogonal_init(nn.Linear(4, 4), gain=1.0)
        >>> float(layer.bias.detach().abs().sum())
        0.0
    """
    for m in module.modules():
        if isinstance(m, (nn.Linear, nn.Conv1d, nn.Conv2d)):
            nn.init.orthogonal_(m.weight, gain=gain)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
    return module


class _FeatureNet(nn.Module):
    """Common forward: flatten batch dims, encode frames, concatenate vectors, run the MLP."""

    frame_ndim: int = 1

    def __init__(self, frame_shape: Sequence[int], vector_dim: int) -> None:
        super().__init__()
        self.frame_shape = tuple(int(s) for s in frame_shape)
        if len(self.frame_shape) != self.frame_ndim:
            raise ValueError(
                f"{type(self).__name__} takes frames with {self.frame_ndim} dimension(s) "
                f"({self._frame_doc}), got frames of shape {list(self.frame_shape)}"
            )
        if vector_dim < 0:
            raise ValueError(f"vector_dim must be >= 0, got {vector_dim}")
        self.vector_dim = int(vector_dim)

    _frame_doc = "[F]"

    def encode_frames(self, frames: torch.Tensor) -> torch.Tensor:
        return frames.flatten(1)

    def forward(self, frames: torch.Tensor, *vectors: torch.Tensor) -> torch.Tensor:
        nd = len(self.frame_shape)
        batch = frames.shape[: frames.ndim - nd]
        x = self.encode_frames(frames.reshape(-1, *self.frame_shape))
        if vectors:
            v = torch.cat([vec.reshape(-1, vec.shape[-1]).to(x.dtype) for vec in vectors], dim=-1)
            x = torch.cat([x, v], dim=-1)
        return self.mlp(x).reshape(*batch, -1)

    @property
    def out_features(self) -> int:
        """Size of the feature vector."""
        return self._out_features

    def _build_mlp(self, encoded: int, hidden: Sequence[int], activation: str) -> None:
        if not hidden:
            raise ValueError("at least one hidden layer is needed")
        self.mlp = _mlp(encoded + self.vector_dim, hidden, activation)
        self._out_features = int(hidden[-1])


class FCNet(_FeatureNet):
    """Fully connected: ``[flat frames, vectors] -> hidden layers`` (the paper's FC variants).

    Args:
        frame_shape: ``[F]``, e.g. ``[n_stack * K]`` from the flat frame stack.
        vector_dim: total size of the vectors concatenated after the frames.
        hidden: hidden layer sizes (REFERENCE-SETUP: ``[400, 300]``).
        activation: ``"relu"`` (default), ``"tanh"``, ``"elu"`` or ``"silu"``.

    Examples:
        >>> import torch
        >>> from tentarl.models import FCNet
        >>> net = FCNet([525], vector_dim=4)
        >>> net(torch.zeros(8, 525), torch.zeros(8, 2), torch.zeros(8, 2)).shape
        torch.Size([8, 300])
    """

    def __init__(self, frame_shape: Sequence[int], *, vector_dim: int = 4,
                 hidden: Sequence[int] = (400, 300), activation: str = "relu") -> None:
        super().__init__(frame_shape, vector_dim)
        self._build_mlp(self.frame_shape[0], hidden, activation)


class _ConvNet(_FeatureNet):
    conv_cls: type[nn.Module] = nn.Conv1d

    def __init__(self, frame_shape, *, vector_dim, channels, kernels, strides, hidden, activation) -> None:
        super().__init__(frame_shape, vector_dim)
        channels, kernels, strides = list(channels), list(kernels), list(strides)
        if not channels or not (len(channels) == len(kernels) == len(strides)):
            raise ValueError(
                f"channels, kernels and strides must be non-empty and of one length, got "
                f"{channels}, {kernels}, {strides}"
            )
        act = _activation(activation)
        layers: list[nn.Module] = []
        c_in = self.frame_shape[0]
        for c, k, s in zip(channels, kernels, strides):
            layers += [self.conv_cls(c_in, c, kernel_size=k, stride=s), act()]
            c_in = c
        self.conv = nn.Sequential(*layers)
        try:
            with torch.no_grad():
                encoded = self.conv(torch.zeros(1, *self.frame_shape)).numel()
        except RuntimeError as err:
            raise ValueError(
                f"{type(self).__name__}: frames of shape {list(self.frame_shape)} are too small for "
                f"kernels {kernels} / strides {strides}: {err}"
            ) from None
        self._build_mlp(encoded, hidden, activation)

    def encode_frames(self, frames: torch.Tensor) -> torch.Tensor:
        return self.conv(frames).flatten(1)


class Conv1dNet(_ConvNet):
    """Conv1d over ``[C, L]`` frames (stacked frames as channels), then FC layers.

    Args:
        frame_shape: ``[n_stack, K]`` (the ``channels`` layout of the frame stack).
        vector_dim: total size of the vectors concatenated after the convolutions.
        channels, kernels, strides: one entry per Conv1d layer (REFERENCE-SETUP: 3 x (32, 2, 2)).
        hidden: FC sizes (``[400, 300]``).
        activation: activation after every layer.

    Examples:
        >>> import torch
        >>> from tentarl.models import Conv1dNet
        >>> net = Conv1dNet([5, 105], vector_dim=4)
        >>> net(torch.zeros(3, 7, 5, 105), torch.zeros(3, 7, 4)).shape
        torch.Size([3, 7, 300])
    """

    conv_cls = nn.Conv1d
    frame_ndim = 2
    _frame_doc = "[C, L]"

    def __init__(self, frame_shape: Sequence[int], *, vector_dim: int = 4,
                 channels: Sequence[int] = (32, 32, 32), kernels: Sequence[int] = (2, 2, 2),
                 strides: Sequence[int] = (2, 2, 2), hidden: Sequence[int] = (400, 300),
                 activation: str = "relu") -> None:
        super().__init__(frame_shape, vector_dim=vector_dim, channels=channels, kernels=kernels,
                         strides=strides, hidden=hidden, activation=activation)


class Conv2dNet(_ConvNet):
    """Conv2d over ``[C, H, W]`` frames (``[1, n_stack, K]`` or a 64 x 64 image), then FC layers.

    Args:
        frame_shape: ``[C, H, W]``.
        vector_dim: total size of the vectors concatenated after the convolutions.
        channels, kernels, strides: one entry per Conv2d layer (Tentabot: 32-16-8, kernel 2,
            stride 1; laser image / rings: the Nature CNN 32 k8 s4, 64 k4 s2, 64 k3 s1).
        hidden: FC sizes (REFERENCE-SETUP: ``[600, 400]``).
        activation: activation after every layer.

    Examples:
        >>> import torch
        >>> from tentarl.models import Conv2dNet
        >>> net = Conv2dNet([1, 64, 64], vector_dim=4, channels=(32, 64, 64), kernels=(8, 4, 3),
        ...                 strides=(4, 2, 1))
        >>> net(torch.zeros(2, 1, 64, 64), torch.zeros(2, 4)).shape
        torch.Size([2, 400])
    """

    conv_cls = nn.Conv2d
    frame_ndim = 3
    _frame_doc = "[C, H, W]"

    def __init__(self, frame_shape: Sequence[int], *, vector_dim: int = 4,
                 channels: Sequence[int] = (32, 16, 8), kernels: Sequence[int] = (2, 2, 2),
                 strides: Sequence[int] = (1, 1, 1), hidden: Sequence[int] = (600, 400),
                 activation: str = "relu") -> None:
        super().__init__(frame_shape, vector_dim=vector_dim, channels=channels, kernels=kernels,
                         strides=strides, hidden=hidden, activation=activation)
