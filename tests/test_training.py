"""Training: a two-iteration smoke run per recipe, resume, export, and bad overrides."""

from __future__ import annotations

import contextlib
import csv
import json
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
    # the run folder keeps the summary of the run's last end, the one train() returned
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["resumed"] and written["frames"] == 48 and written["last"]["iteration"] == 3
    assert written["output_dir"] == second["output_dir"] and written["stopped"] is False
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
    assert json.loads(open(os.path.join(previous, "summary.json")).read())["frames"] == 48
    assert [int(r["iteration"]) for r in _rows(tmp_path)] == [1]
    assert json.loads((tmp_path / "summary.json").read_text())["frames"] == 16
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


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_signalled_run_writes_its_checkpoint_and_resumes(sig, tmp_path):
    # A preempted run (SIGTERM from a scheduler or kill; SIGINT is Ctrl-C; both to the whole
    # process group, its two collector workers too) ends after the iteration in progress: no
    # periodic checkpoint here (interval 1,000), so the one on disk is written on the way out, at
    # the last logged row. The exit code is 128 + the signal; the same command then resumes it.
    import signal
    import subprocess
    import sys
    import time

    args = [sys.executable, "-c", "from tentarl.training.cli import train_main; train_main()",
            "recipe=laser_fc", "total_frames=10000000", *TINY, "ppo.num_envs=4", "ppo.frames_per_batch=32",
            "ppo.num_workers=2", "checkpoint_interval=1000", "logger=csv", f"output_dir={tmp_path}"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while len(_rows(tmp_path) if os.path.isfile(tmp_path / "log.csv") else []) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.2)
        os.killpg(proc.pid, getattr(signal, sig))
        _, err = proc.communicate(timeout=120)
    finally:
        with contextlib.suppress(ProcessLookupError):  # the trainer and its workers, if the test failed early
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 128 + getattr(signal, sig), err
    state = load_checkpoint(tmp_path / "checkpoint.pt")
    rows = _rows(tmp_path)
    assert state["frames"] == int(rows[-1]["frames"]) >= 32
    assert f"stopped by {sig} at {state['frames']:,} frames" in err and "the same command resumes it" in err
    stopped = json.loads((tmp_path / "summary.json").read_text())
    assert stopped["stopped"] is True and stopped["frames"] == state["frames"]
    resumed = train(load_config(["recipe=laser_fc", f"total_frames={state['frames'] + 32}", *TINY,
                                 "ppo.num_envs=4", "ppo.frames_per_batch=32", "ppo.num_workers=2"]),
                    output_dir=tmp_path)
    assert resumed["resumed"] and resumed["frames"] == state["frames"] + 32


def test_a_keyboard_interrupt_keeps_the_last_iteration(tmp_path, monkeypatch):
    # Ctrl-C in the middle of an update (a second Ctrl-C under tentarl-train; the first one under
    # train()): the checkpoint holds the iterations before it, and the error says where.
    from tentarl.training import PPOTrainer, TrainingInterrupted

    update = PPOTrainer.update

    def interrupted_third_update(self, batch):
        if self.iteration == 2:
            raise KeyboardInterrupt
        return update(self, batch)

    monkeypatch.setattr(PPOTrainer, "update", interrupted_third_update)
    with pytest.raises(TrainingInterrupted, match="interrupted at 32 frames") as info:
        train(load_config(["recipe=laser_fc", "total_frames=160", *TINY, "checkpoint_interval=1000"]),
              output_dir=tmp_path)
    assert isinstance(info.value, KeyboardInterrupt) and info.value.output_dir == str(tmp_path)
    assert load_checkpoint(tmp_path / "checkpoint.pt")["frames"] == 32


def test_two_collector_processes(tmp_path):
    cfg = load_config(["recipe=laser_fc", "total_frames=64", *TINY, "ppo.num_envs=4", "ppo.frames_per_batch=32",
                       "ppo.num_workers=2"])
    assert cfg.use_multi_collector
    summary = train(cfg, output_dir=tmp_path)
    assert summary["frames"] == 64 and len(_rows(tmp_path)) == 2


def test_collector_processes_act_with_the_weights_of_the_last_update(tmp_path):
    # Each batch must come from the policy as it is after the previous update: the workers'
    # log-probabilities of their own actions equal the trainer's actor's on the same inputs.
    # A worker left with the weights of before the update (a stale private copy) fails it.
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from tentarl.training import PPOTrainer

    cfg = load_config(["recipe=laser_fc", *TINY, "ppo.num_envs=4", "ppo.frames_per_batch=32",
                       "ppo.num_workers=2", "ppo.lr=1e-2"])
    trainer = PPOTrainer(cfg, output_dir=tmp_path)
    collector = trainer.make_collector("t0s")
    before = [p.detach().clone() for p in trainer.actor.parameters()]
    try:
        for iteration, batch in enumerate(collector):
            with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
                log_prob = trainer.actor.get_dist(batch.clone()).log_prob(batch["action"])
            torch.testing.assert_close(log_prob, batch["action_log_prob"], rtol=1e-4, atol=1e-4)
            if iteration == 2:
                break
            trainer.update(batch)
            collector.update_policy_weights_()
    finally:
        collector.shutdown()
    moved = max(float((a.detach() - b).abs().max()) for a, b in zip(trainer.actor.parameters(), before))
    assert moved > 1e-4  # the updates changed the weights, so a stale worker would be seen


def test_curriculum_moves_to_the_next_map(tmp_path):
    cfg = load_config(["recipe=laser_fc", "total_frames=48", *TINY, "curriculum.stages=[t0s,t1s]",
                       "curriculum.stage_frames=16"])
    summary = train(cfg, output_dir=tmp_path)
    rows = _rows(tmp_path)
    assert [r["map"] for r in rows] == ["t0s", "t1s", "t1s"]
    assert summary["map"] == "t1s" and summary["curriculum"][0]["map"] == "t0s"
