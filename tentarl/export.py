"""Export a trained actor for a robot: TorchScript (always) and ONNX (when ``onnx`` is installed).

The exported module takes the policy inputs of one or more worlds -- ``frames`` (the stacked
observation in the variant's layout), ``target`` ``[B, 2]`` and ``previous_action`` ``[B, 2]``
-- and returns ``(action_index [B] int64, logits [B, K])``; the action is the most likely one
(greedy). Observations must be built exactly as in training: ``tentarl.make_env(recipe=...)``
with the checkpoint's :class:`~tentarl.models.PolicySpec` builds them.

``policy.onnx`` is one self-contained file (the weights inside it, no ``policy.onnx.data``
beside it); ``tests/test_onnx.py`` runs it in onnxruntime against the torch policy (same
greedy action, logits within 1e-4).

Examples:
    >>> import tempfile
    >>> from tentarl.export import export_policy
    >>> written = export_policy("pretrained:laser_fc", output_dir=tempfile.mkdtemp(), onnx=False)
    >>> sorted(written)
    ['onnx_skipped', 'torchscript']
"""

from __future__ import annotations

import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from tentarl.files import atomic_write
from tentarl.models import PolicyNet
from tentarl.training.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint

__all__ = ["ExportConfig", "DeployedPolicy", "load_policy", "export_policy", "onnx_available", "resolve_checkpoint",
           "PRETRAINED_PREFIX"]

PRETRAINED_PREFIX = "pretrained:"


@dataclass(kw_only=True)
class ExportConfig:
    """``tentarl-export``'s options (``export_schema``).

    Args:
        policy: a ``tentarl-train`` run folder, a checkpoint file or ``pretrained:NAME``.
        output_dir: where to write; default ``<run folder>/export``, or ``./export/<NAME>``
            for ``pretrained:NAME`` (never inside the installed package).
        onnx: ``True`` requires the ONNX export, ``False`` skips it, ``None`` exports ONNX when
            the ``onnx`` package is installed.
    """

    policy: str = "???"
    output_dir: str | None = None
    onnx: bool | None = None


def onnx_available() -> bool:
    """Whether the ``onnx`` package can be imported (needed for the ONNX export)."""
    return importlib.util.find_spec("onnx") is not None


class DeployedPolicy(nn.Module):
    """Greedy policy: ``(frames, target, previous_action[, vector_3[, vector_4]]) -> (action index, logits)``.

    The inputs after the frames are the spec's ``vector_keys`` in order: ``target`` and
    ``previous_action``, then the optional ones (``surround`` with ``surround_sectors``, then
    ``walkers`` with ``walkers``), passed as ``vector_3`` and ``vector_4`` (the ONNX export names
    them by their keys).

    Examples:
        >>> import torch
        >>> from tentarl.models import FCNet, PolicyNet
        >>> from tentarl.export import DeployedPolicy
        >>> pol = DeployedPolicy(PolicyNet(FCNet([10], vector_dim=4), 3))
        >>> a, logits = pol(torch.zeros(2, 10), torch.zeros(2, 2), torch.zeros(2, 2))
        >>> a.shape, logits.shape
        (torch.Size([2]), torch.Size([2, 3]))
    """

    def __init__(self, policy: PolicyNet) -> None:
        super().__init__()
        self.policy = policy

    def forward(self, frames: torch.Tensor, target: torch.Tensor, previous_action: torch.Tensor,
                vector_3: torch.Tensor | None = None, vector_4: torch.Tensor | None = None):
        # named inputs, not *vectors: the ONNX exporter maps dynamic axes onto argument names
        if vector_3 is None:
            logits = self.policy(frames, target, previous_action)
        elif vector_4 is None:
            logits = self.policy(frames, target, previous_action, vector_3)
        else:
            logits = self.policy(frames, target, previous_action, vector_3, vector_4)
        return logits.argmax(dim=-1), logits


def resolve_checkpoint(policy: str | os.PathLike) -> tuple[str, str | None]:
    """The checkpoint file of a run folder, a file or ``pretrained:NAME``; and the NAME (or ``None``).

    Raises:
        CheckpointError: for a missing file or an unknown shipped policy (listing the shipped ones).

    Examples:
        >>> from tentarl.export import resolve_checkpoint
        >>> resolve_checkpoint("pretrained:laser_fc")[1]
        'laser_fc'
        >>> resolve_checkpoint("pretrained:nope")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.training.checkpoint.CheckpointError: unknown pretrained policy 'nope' (looked for .../pretrained/nope/checkpoint.pt); shipped: [...]
    """
    text = os.fspath(policy)
    if text.startswith(PRETRAINED_PREFIX):
        from tentarl.training.pretrained import list_pretrained, pretrained_root

        name = text[len(PRETRAINED_PREFIX):]
        file = pretrained_root() / name / CHECKPOINT_NAME
        if not name or "/" in name or not file.is_file():
            raise CheckpointError(f"unknown pretrained policy {name!r} (looked for {file}); shipped: {list_pretrained()}")
        return str(file), name
    file = os.path.join(text, CHECKPOINT_NAME) if os.path.isdir(text) else text
    if not os.path.isfile(file):
        raise CheckpointError(f"no checkpoint at {file!r} (give a run folder, a checkpoint file or pretrained:NAME)")
    return file, None


def load_policy(policy: str | os.PathLike) -> tuple[DeployedPolicy, dict[str, Any]]:
    """Rebuilds the greedy policy of a checkpoint from its :class:`~tentarl.models.PolicySpec`.

    Returns:
        ``(policy, state)``; ``state["policy_spec"]`` is the rebuilt spec.

    Raises:
        CheckpointError: naming the file when it is unreadable or lacks the spec or weights.
    """
    from tentarl.models import PolicySpec

    file, _ = resolve_checkpoint(policy)
    state = load_checkpoint(file)
    missing = [k for k in ("policy", "policy_spec") if k not in state]
    if missing:
        raise CheckpointError(f"checkpoint {file!r} lacks {missing}; was it written by tentarl-train?")
    try:
        spec = PolicySpec.from_plain(state["policy_spec"], where=f"checkpoint {file!r}: policy_spec")
        net = spec.make_policy_net()
        net.load_state_dict(state["policy"])
    except (ValueError, RuntimeError) as err:
        raise CheckpointError(f"checkpoint {file!r}: {str(err).splitlines()[0]}") from None
    state["policy_spec"] = spec
    return DeployedPolicy(net).eval(), state


def export_policy(
    policy: str | os.PathLike,
    *,
    output_dir: str | os.PathLike | None = None,
    onnx: bool | None = None,
) -> dict[str, str]:
    """Writes ``policy.pt`` (TorchScript) and, if possible, ``policy.onnx`` for a trained policy.

    Args:
        policy: run folder, checkpoint file or ``pretrained:NAME``.
        output_dir: where to write (default: ``<run folder>/export``; ``./export/<NAME>`` for a
            shipped policy).
        onnx: ``True`` requires the ONNX export, ``False`` skips it, ``None`` exports ONNX when
            the ``onnx`` package is installed.

    Returns:
        ``{"torchscript": path, "onnx": path}`` for what was written (and ``"onnx_skipped"``
        with the reason when ONNX was not written).
    """
    file, name = resolve_checkpoint(policy)
    module, state = load_policy(file)
    spec = state["policy_spec"]
    if output_dir is not None:
        out = os.fspath(output_dir)
    elif name is not None:
        out = str(Path("export") / name)
    else:
        out = os.path.join(os.path.dirname(file), "export")
    os.makedirs(out, exist_ok=True)
    example = tuple(torch.zeros(1, *spec.input_shapes[k]) for k in spec.in_keys)
    written: dict[str, str] = {}
    with torch.no_grad():
        scripted = torch.jit.trace(module, example)
    ts_path = os.path.join(out, "policy.pt")
    atomic_write(ts_path, lambda f: torch.jit.save(scripted, f))
    written["torchscript"] = ts_path
    want_onnx = onnx_available() if onnx is None else onnx
    if want_onnx:
        if not onnx_available():
            raise ValueError("onnx=True but the 'onnx' package is not installed (pip install onnx onnxscript)")
        onnx_path = os.path.join(out, "policy.onnx")
        inputs = ["frames", *spec.vector_keys]
        torch.onnx.export(module, example, onnx_path, input_names=inputs, output_names=["action", "logits"],
                          dynamic_axes={name: {0: "batch"} for name in (*inputs, "action", "logits")},
                          external_data=False)  # one self-contained file: no policy.onnx.data beside it
        written["onnx"] = onnx_path
    else:
        written["onnx_skipped"] = "the 'onnx' package is not installed" if onnx is None else "onnx=False"
    return written
