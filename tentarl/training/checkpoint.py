"""Checkpoints: atomic writes (a temporary file in the same folder, then ``os.replace``) and safe reads.

A checkpoint holds only plain data -- tensors, dicts, lists, numbers, strings (configs are
stored with :func:`tentarl.config.to_plain`) -- so it loads with ``torch.load(...,
weights_only=True)``: a file that tries to run code when unpickled is refused.
"""

from __future__ import annotations

import os
import pickle
from typing import Any

import torch

from tentarl.files import atomic_write

__all__ = ["save_checkpoint", "load_checkpoint", "CheckpointError", "CHECKPOINT_NAME"]

CHECKPOINT_NAME = "checkpoint.pt"


class CheckpointError(ValueError):
    """A checkpoint that is missing, unreadable, unsafe or not written by ``tentarl-train`` (names the file)."""


def save_checkpoint(state: dict[str, Any], path: str | os.PathLike) -> None:
    """Saves ``state`` with :func:`torch.save` so that ``path`` is always a complete file.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.training import load_checkpoint, save_checkpoint
        >>> p = os.path.join(tempfile.mkdtemp(), "ckpt.pt")
        >>> save_checkpoint({"frames": 3}, p); load_checkpoint(p)["frames"]
        3
    """
    atomic_write(path, lambda f: torch.save(state, f))


def load_checkpoint(path: str | os.PathLike, *, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Loads a checkpoint with ``weights_only=True`` (a run folder or a file; no code runs).

    Raises:
        CheckpointError: naming the file when it does not exist, is not a torch file, holds
            anything but plain data and tensors (e.g. a pickle that would run code), or is not
            a dict.

    Examples:
        >>> import os, pickle, tempfile
        >>> from tentarl.training.checkpoint import load_checkpoint
        >>> bad = os.path.join(tempfile.mkdtemp(), "checkpoint.pt")
        >>> class Evil:
        ...     def __reduce__(self):
        ...         return (print, ("this must not run",))
        >>> with open(bad, "wb") as f:
        ...     pickle.dump({"actor": Evil()}, f)
        >>> load_checkpoint(bad)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.training.checkpoint.CheckpointError: checkpoint '...checkpoint.pt' could not be read safely: not a torch file of tensors and plain data (torch.load with weights_only=True refused it; nothing in it was run)
    """
    file = os.fspath(path)
    if os.path.isdir(file):
        file = os.path.join(file, CHECKPOINT_NAME)
    if not os.path.isfile(file):
        raise CheckpointError(f"no checkpoint at {file!r}")
    try:
        state = torch.load(file, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError:
        raise CheckpointError(
            f"checkpoint {file!r} could not be read safely: not a torch file of tensors and plain data "
            "(torch.load with weights_only=True refused it; nothing in it was run)"
        ) from None
    except Exception as err:  # noqa: BLE001 - any other failure to read means a bad file
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CheckpointError(f"checkpoint {file!r} could not be read (corrupt or not a torch file): {first}") from None
    if not isinstance(state, dict):
        raise CheckpointError(f"checkpoint {file!r} holds a {type(state).__name__}, not a tentarl-train state dict")
    return state
