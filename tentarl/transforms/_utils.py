"""Small helpers shared by the observation transforms (not public API)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, TensorSpec, Unbounded


def reset_mask(tensordict: TensorDictBase | None, batch_shape: torch.Size, device) -> torch.Tensor:
    """The worlds being reset, as a bool tensor of shape ``batch_shape``.

    Reads ``"_reset"`` (shape ``[*batch, 1]`` or ``[*batch]``); a missing key means every world.
    """
    reset = None if tensordict is None else tensordict.get("_reset", None)
    if reset is None:
        return torch.ones(batch_shape, dtype=torch.bool, device=device)
    reset = reset.to(device)
    if reset.shape != batch_shape:
        reset = reset.reshape(*batch_shape, -1).any(-1)
    return reset


def leaf_spec(observation_spec: Composite, key) -> TensorSpec:
    """The spec of ``key`` in ``observation_spec``, with a message naming the key if absent."""
    try:
        return observation_spec[key]
    except KeyError:
        known = sorted(str(k) for k in observation_spec.keys(True, True))
        raise KeyError(f"observation spec has no entry {key!r}; it has {known}") from None


def unbounded_like(spec: TensorSpec, shape, *, dtype=None) -> Unbounded:
    """An :class:`Unbounded` spec with the device (and by default the dtype) of ``spec``."""
    return Unbounded(shape=torch.Size(shape), dtype=dtype or spec.dtype, device=spec.device)
