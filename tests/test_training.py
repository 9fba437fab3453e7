"""Training: a two-iteration smoke run per recipe, resume, export, and bad overrides."""

from __future__ import annotations

import csv
import os

import pytest
import torch

from tentarl.training import list_recipes, load_checkpoint, load_config, train
from tentarl.training.cli import export as export_cli
from tentarl.training.cli import train as train_cli

TINY = ["ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8", "ppo.epochs=1",
        "progress=false", "checkpoint_interval=1"]


def _rows(folder):
    with open(os.path.join(folder, "log.csv"), newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("recipe", list_recipes())
def test_two_iterations_per_recipe(recipe, tmp_path):
    cfg = load_config([f"recipe={recipe}", "total_frames=32", *TINY])
    summary = train(cfg, output_dir=tmp_path)
    assert summary["frames"] == 32
    rows = _rows(tmp_path)
    assert [int(r["frames"]) for r in rows] == [16, 32]
    for key in ("episode_return", "success_rate", "failure_rate", "timeout_rate", "contact_rate", "too_close_rate",
                "pedestrian_rate", "reward_progress", "reward_goal", "fps",
                "loss_objective", "loss_critic", "loss_entropy"):
        assert key in rows[0]
    assert float(rows[-1]["fps"]) > 0
    assert os.path.isfile(tmp_path / "config.yaml") and os.path.isfile(tmp_path / "checkpoint.pt")


def test_resume_from_checkpoint_and_export(tmp_path):
    first = train(load_config(["recipe=laser_fc", "total_frames=32", *TINY]), output_dir=tmp_path)
    assert not first["resumed"]
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    assert state["frames"] == 32 and state["iteration"] == 2
    before = {k: v.clone() for k, v in state["policy"].items()}
    second = train(load_config(["recipe=laser_fc", "total_frames=48", *TINY]), output_dir=tmp_path)
    assert second["resumed"] and second["frames"] == 48
    assert [int(r["iteration"]) for r in _rows(tmp_path)] == [1, 2, 3]
    after = load_checkpoint(tmp_path / "checkpoint.pt")
    assert after["iteration"] == 3
    assert any(not torch.equal(before[k], after["policy"][k]) for k in before)
    # a run folder of another network refuses to resume (its observation and model settings
    # differ), naming the recipe
    with pytest.raises(ValueError, match="laser_fc"):
        train(load_config(["recipe=laser_1dcnn_fc", "total_frames=64", *TINY]), output_dir=tmp_path)
    # so does the same network with another learning problem, naming each changed setting; the
    # checkpoint stays as it was, and the CLI exits 2
    with pytest.raises(ValueError, match=r"ppo\.lr: 0\.0002 -> 0\.001; curriculum\.worlds: None -> \{\.\.\.\}"):
        train(load_config(["recipe=laser_fc", "total_frames=64", "ppo.lr=0.001", "curriculum=worlds", *TINY]),
              output_dir=tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        train_cli(["recipe=laser_fc", "total_frames=64", "seed=1", *TINY, f"output_dir={tmp_path}"])
    assert exit_info.value.code == 2
    assert load_checkpoint(tmp_path / "checkpoint.pt")["iteration"] == 3
    # export: TorchScript always; ONNX only with the onnx package
    written = export_cli([str(tmp_path), f"output_dir={tmp_path / 'export'}"])
    policy = torch.jit.load(written["torchscript"])
    # the exported module gives the trained weights' logits (the checkpoint's own network)
    from tentarl.models import PolicySpec

    net = PolicySpec.from_plain(after["policy_spec"]).make_policy_net()
    net.load_state_dict(after["policy"])
    g = torch.Generator().manual_seed(0)
    inputs = (torch.rand(3, 450, generator=g), torch.rand(3, 2, generator=g) * 4, torch.rand(3, 2, generator=g) - 0.5)
    action, logits = policy(*inputs)
    with torch.no_grad():
        expected = net(*inputs)
    torch.testing.assert_close(logits, expected, rtol=1e-5, atol=1e-5)
    assert torch.equal(action, expected.argmax(-1)) and logits.shape == (3, 105)
    assert ("onnx" in written) or ("onnx_skipped" in written)
    # resume=false starts over, moving the previous run aside instead of overwriting it
    fresh = train(load_config(["recipe=laser_fc", "total_frames=16", "resume=false", "seed=1", *TINY]),
                  output_dir=tmp_path)
    assert not fresh["resumed"] and fresh["frames"] == 16
    previous = fresh["previous_run"]
    assert os.path.dirname(previous) == str(tmp_path / "previous")
    assert load_checkpoint(os.path.join(previous, "checkpoint.pt"))["iteration"] == 3
    assert [int(r["iteration"]) for r in _rows(previous)] == [1, 2, 3]
    assert [int(r["iteration"]) for r in _rows(tmp_path)] == [1]
    assert load_checkpoint(tmp_path / "checkpoint.pt")["config"]["seed"] == 1


@pytest.mark.parametrize(
    "overrides,match",
    [
        (["recipe=no_such_recipe"], "no_such_recipe"),
        (["total_frames=-10"], "total_frames"),
        (["recipe=tentabot_fc", "observation=tentabot_image"], "fc.*image"),
        (["recipe=tentabot_2dcnn_fc", "model=conv1d"], "conv1d"),
        (["ppo.lrr=0.1"], "lrr"),
        (["ppo.num_envs=3"], "num_envs"),
        (["curriculum.stages=[t0s,nowhere]"], "nowhere"),
        (["ppo=slow"], "slow"),
    ],
)
def test_bad_overrides_fail_at_start_naming_them(overrides, match, capsys):
    with pytest.raises(ValueError, match=match):
        load_config(overrides)
    with pytest.raises(SystemExit):
        train_cli(overrides)
    assert "error" in capsys.readouterr().err


def test_two_collector_processes(tmp_path):
    cfg = load_config(["recipe=laser_fc", "total_frames=64", *TINY, "ppo.num_envs=4", "ppo.frames_per_batch=32",
                       "ppo.num_workers=2"])
    assert cfg.use_multi_collector
    summary = train(cfg, output_dir=tmp_path)
    assert summary["frames"] == 64 and len(_rows(tmp_path)) == 2


def test_curriculum_moves_to_the_next_map(tmp_path):
    cfg = load_config(["recipe=laser_fc", "total_frames=48", *TINY, "curriculum.stages=[t0s,t1s]",
                       "curriculum.stage_frames=16"])
    summary = train(cfg, output_dir=tmp_path)
    rows = _rows(tmp_path)
    assert [r["map"] for r in rows] == ["t0s", "t1s", "t1s"]
    assert summary["map"] == "t1s" and summary["curriculum"][0]["map"] == "t0s"
