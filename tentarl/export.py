"""Export a trained actor for a robot: TorchScript (always) and ONNX (when ``onnx`` is installed).

The exported module takes the policy inputs of one or more worlds -- ``frames`` (the stacked
observation in the variant's layout), ``target`` ``[B, 2]`` and ``previous_action`` ``[B, 2]``
-- and returns ``(action_index [B] int64, logits [B, K])``; the action is the most likely one
(greedy). Observations must be built exactly as in training (see docs/transforms.md).
"""

from __future__ import annotations

import importlib.util
import os
from typing import Any

import torch
from torch import nn

from tentarl.models import ModelConfig, PolicyNet, build_feature_net
from tentarl.training.checkpoint import CHECKPOINT_NAME, load_checkpoint

__all__ = ["DeployedPolicy", "load_policy", "export_policy", "onnx_available"]


def onnx_available() -> bool:
    """Whether the ``onnx`` package can be imported (needed for the ONNX export)."""
    return importlib.util.find_spec("onnx") is not None


class DeployedPolicy(nn.Module):
    """Greedy policy: ``(frames, target, previous_action) -> (action index, logits)``.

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

    def forward(self, frames: torch.Tensor, target: torch.Tensor, previous_action: torch.Tensor):
        logits = self.policy(frames, target, previous_action)
        return logits.argmax(dim=-1), logits


def _checkpoint_path(path: str | os.PathLike) -> str:
    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, CHECKPOINT_NAME)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no checkpoint at {path!r} (give a run folder or a checkpoint file)")
    return path


def load_policy(path: str | os.PathLike) -> tuple[DeployedPolicy, dict[str, Any]]:
    """Rebuilds the greedy policy of a run folder (or checkpoint file); returns it and the state."""
    state = load_checkpoint(_checkpoint_path(path))
    if "policy" not in state and "actor" in state:  # a shipped (stripped) checkpoint: derive it
        prefix = "module.0.module."
        state["policy"] = {k[len(prefix):]: v for k, v in state["actor"].items() if k.startswith(prefix)}
    for key in ("policy", "frame_shape", "vector_dim", "num_actions", "config"):
        if key not in state:
            raise ValueError(f"checkpoint {path!r} lacks {key!r}; was it written by tentarl-train?")
    model = ModelConfig.from_dict({**state["config"]["model"], "ortho_init": False})
    net = PolicyNet(build_feature_net(model, state["frame_shape"], state["vector_dim"]), state["num_actions"],
                    ortho_init=False)
    net.load_state_dict(state["policy"])
    return DeployedPolicy(net).eval(), state


def export_policy(
    path: str | os.PathLike,
    *,
    output_dir: str | os.PathLike | None = None,
    onnx: bool | None = None,
) -> dict[str, str]:
    """Writes ``policy.pt`` (TorchScript) and, if possible, ``policy.onnx`` for a trained run.

    Args:
        path: run folder or checkpoint file.
        output_dir: where to write (default: ``<run folder>/export``).
        onnx: ``True`` requires the ONNX export, ``False`` skips it, ``None`` exports ONNX when
            the ``onnx`` package is installed.

    Returns:
        ``{"torchscript": path, "onnx": path}`` for what was written (and ``"onnx_skipped"``
        with the reason when ONNX was not written).
    """
    ckpt = _checkpoint_path(path)
    policy, state = load_policy(ckpt)
    out = os.fspath(output_dir) if output_dir is not None else os.path.join(os.path.dirname(ckpt), "export")
    os.makedirs(out, exist_ok=True)
    example = (torch.zeros(1, *state["frame_shape"]), torch.zeros(1, 2), torch.zeros(1, state["vector_dim"] - 2))
    written: dict[str, str] = {}
    with torch.no_grad():
        scripted = torch.jit.trace(policy, example)
    ts_path = os.path.join(out, "policy.pt")
    tmp = ts_path + ".tmp"
    scripted.save(tmp)
    os.replace(tmp, ts_path)
    written["torchscript"] = ts_path
    want_onnx = onnx_available() if onnx is None else onnx
    if want_onnx:
        if not onnx_available():
            raise ValueError("onnx=True but the 'onnx' package is not installed (pip install onnx onnxscript)")
        onnx_path = os.path.join(out, "policy.onnx")
        torch.onnx.export(policy, example, onnx_path, input_names=["frames", "target", "previous_action"],
                          output_names=["action", "logits"],
                          dynamic_axes={"frames": {0: "batch"}, "target": {0: "batch"},
                                        "previous_action": {0: "batch"}, "action": {0: "batch"},
                                        "logits": {0: "batch"}})
        written["onnx"] = onnx_path
    else:
        written["onnx_skipped"] = "the 'onnx' package is not installed" if onnx is None else "onnx=False"
    return written
