"""Every shipped policy (tentarl/pretrained/*) loads, drives its recipe's env, and exports faithfully.

For each ``pretrained:NAME``: the checkpoint loads through evaluation's own resolver, builds
its recipe's env (the spec's input shapes must match it), and its actor drives that env for a
few steps; the exported TorchScript module (and the ONNX file, in onnxruntime, when the onnx
extra is installed) gives the eager actor's logits on random inputs and on the env's real
observations, and the greedy action is their argmax.
"""

from __future__ import annotations

import functools
import importlib.util

import pytest
import torch
from tensordict import TensorDict

from tentarl.evaluation.policies import resolve_policy
from tentarl.export import export_policy
from tentarl.training.pretrained import list_pretrained

#: the seven recipes, the earlier policies kept beside their world-trained successors, one
#: trained with the eighth family (protocol worlds_patrol) and one with a costlier failure
#: (protocol worlds_patrol_surround_caution), one that reads the walkers from its LiDAR (protocol
#: worlds_patrol_surround_caution_tracked) and one that finds them itself in its scan and map (protocol
#: worlds_patrol_surround_caution_detected)
SHIPPED = ["laser_1dcnn_fc", "laser_1dcnn_fc_t0s", "laser_fc", "laser_fc_t0s", "laser_image_2dcnn_fc",
           "laser_image_2dcnn_fc_t0s", "laser_rings_2dcnn_fc", "laser_rings_2dcnn_fc_t0s", "tentabot_1dcnn_fc",
           "tentabot_1dcnn_fc_caution", "tentabot_1dcnn_fc_detected", "tentabot_1dcnn_fc_paper_maps", "tentabot_1dcnn_fc_tracked", "tentabot_2dcnn_fc", "tentabot_2dcnn_fc_t0s",
           "tentabot_fc", "tentabot_fc_paper_maps", "tentabot_fc_worlds_patrol"]
HAS_ORT = importlib.util.find_spec("onnxruntime") is not None and importlib.util.find_spec("onnx") is not None


def test_the_seven_recipes_are_shipped():
    assert list_pretrained() == SHIPPED


def _random_inputs(spec, batch, seed):
    g = torch.Generator().manual_seed(seed)
    return {k: torch.rand(batch, *spec.input_shapes[k], generator=g) * (4.0 if k == "target" else 1.0)
            for k in spec.in_keys}


@functools.lru_cache(maxsize=None)  # shared by the TorchScript and the ONNX test of a policy
def _drive(name, steps=4):
    """(spec, eager actor, rollout) of a shipped policy on its recipe's env."""
    source = resolve_policy(f"pretrained:{name}")
    spec = source.spec
    assert (name == spec.recipe or name.startswith(spec.recipe + "_")) and spec.num_actions == 105
    env = source.make_env("t0s", num_envs=2, seed=0)
    try:
        actor = source.make_policy(env)
        torch.manual_seed(0)
        rollout = env.rollout(steps, actor, break_when_any_done=False)
    finally:
        env.close()
    return spec, actor, rollout


def _input_sets(spec, rollout):
    observed = {k: rollout[k].reshape(-1, *spec.input_shapes[k]) for k in spec.in_keys}
    return [_random_inputs(spec, 3, seed=1), _random_inputs(spec, 1, seed=2), observed]


def _eager_logits(actor, inputs):
    n = next(iter(inputs.values())).shape[0]
    with torch.no_grad():
        return actor(TensorDict(dict(inputs), batch_size=[n]))["logits"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_policy_drives_its_env_and_its_torchscript_gives_its_logits(name, tmp_path):
    spec, actor, rollout = _drive(name)
    assert rollout.shape == (2, 4)
    logits = rollout["logits"]
    assert logits.shape == (2, 4, 105) and bool(torch.isfinite(logits).all())
    assert bool(((rollout["action"] >= 0) & (rollout["action"] < 105)).all())
    written = export_policy(f"pretrained:{name}", output_dir=tmp_path, onnx=False)
    scripted = torch.jit.load(written["torchscript"])
    for inputs in _input_sets(spec, rollout):
        eager = _eager_logits(actor, inputs)
        action, ts_logits = scripted(*(inputs[k] for k in spec.in_keys))
        torch.testing.assert_close(ts_logits, eager, rtol=1e-5, atol=1e-5)
        assert torch.equal(action, ts_logits.argmax(-1))


#: the ONNX export takes seconds each: the default suite exports a Conv2d policy here (tests/test_onnx.py
#: exports laser_fc and tentabot_1dcnn_fc, an FC and a Conv1d one); all seven under -m slow
_ONNX_DEFAULT = {"laser_rings_2dcnn_fc"}


@pytest.mark.skipif(not HAS_ORT, reason="the onnx extra (onnx, onnxscript, onnxruntime) is not installed")
@pytest.mark.parametrize("name", [n if n in _ONNX_DEFAULT else pytest.param(n, marks=pytest.mark.slow) for n in SHIPPED])
def test_onnx_export_gives_the_eager_logits_in_onnxruntime(name, tmp_path):
    import onnxruntime as ort

    spec, actor, rollout = _drive(name)
    written = export_policy(f"pretrained:{name}", output_dir=tmp_path, onnx=True)
    session = ort.InferenceSession(written["onnx"], providers=["CPUExecutionProvider"])
    for inputs in _input_sets(spec, rollout):
        eager = _eager_logits(actor, inputs)
        feeds = dict(zip(("frames", *spec.vector_keys), (inputs[k].numpy() for k in spec.in_keys)))
        onnx_action, onnx_logits = session.run(["action", "logits"], feeds)
        torch.testing.assert_close(torch.from_numpy(onnx_logits), eager, rtol=1e-4, atol=1e-4)
        assert torch.equal(torch.from_numpy(onnx_action), eager.argmax(-1))
