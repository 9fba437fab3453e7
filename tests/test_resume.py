"""Resume equivalence: 2 iterations + kill + resume for 1 equals 3 uninterrupted iterations.

Compared bit for bit (CPU, one collector process): actor, critic and optimizer state, torch's
RNG and the minibatch generator, the curriculum's state, the counters and the log rows (all
columns but the wall-clock ones).

What a checkpoint cannot hold is the simulator's state of the episodes in flight: a resumed run
restarts them (docs/recipes.md). So that the rest can be compared exactly, the run changes
curriculum stage after every iteration (``stage_frames`` = one batch): the trainer builds a
new collector, with fresh episodes and a seed of (stage, iteration), at every boundary, with or
without an interruption. The kill is emulated by an exception raised inside the third update
while saving is disabled (a SIGKILL runs no ``finally``); the plain stop-and-continue (a
``total_frames`` reached exactly at a stage boundary, then a larger ``total_frames``) must give
the same result too.
"""

from __future__ import annotations

import csv
import math
import os

import pytest
import torch

from tentarl.training import PPOTrainer, load_checkpoint, load_config, train

FPB = 16
BASE = ["recipe=laser_fc", "ppo.num_envs=2", f"ppo.frames_per_batch={FPB}", "ppo.minibatch_size=8",
        "ppo.epochs=2", "progress=false", "checkpoint_interval=1", "seed=5",
        "curriculum.stages=[t0s,t1s,t0s,t1s]", f"curriculum.stage_frames={FPB}"]
WALL_CLOCK = {"time", "fps", "collect_fps", "update_seconds"}


class _Killed(Exception):
    pass


def _config(iterations):
    return load_config([*BASE, f"total_frames={iterations * FPB}"])


def _rows(folder):
    with open(os.path.join(folder, "log.csv"), newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK} for row in csv.DictReader(f)]


def _assert_same(a, b, path="state"):
    if isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), path
    elif isinstance(a, dict):
        assert set(a) == set(b), (path, sorted(set(a) ^ set(b)))
        for k in a:
            _assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), (path, a, b)
    else:
        assert a == b, (path, a, b)


def _compare_runs(uninterrupted, resumed):
    rows = _rows(uninterrupted)
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    assert [r["map"] for r in rows] == ["t0s", "t1s", "t0s"]
    assert [r["map"] for r in _rows(resumed)] == ["t0s", "t1s", "t0s"]
    a, b = load_checkpoint(uninterrupted / "checkpoint.pt"), load_checkpoint(resumed / "checkpoint.pt")
    assert a["iteration"] == b["iteration"] == 3 and a["frames"] == b["frames"] == 3 * FPB
    for key in ("actor", "critic", "optim", "torch_rng", "generator", "curriculum"):
        _assert_same(a[key], b[key], key)
    # stages 0 -> 1 -> 2 after iterations 1 and 2; the run ends with iteration 3 (no check after it)
    assert a["curriculum"]["stage"] == 2 and len(a["curriculum"]["history"]) == 2
    assert _rows(resumed) == rows


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("uninterrupted")
    summary = train(_config(3), output_dir=folder)
    assert not summary["resumed"] and summary["frames"] == 3 * FPB
    return folder


def test_kill_during_the_third_iteration_then_resume(uninterrupted, tmp_path, monkeypatch):
    calls = {"update": 0, "killed": False}
    real_update, real_save = PPOTrainer.update, PPOTrainer.save

    def update(self, batch):
        calls["update"] += 1
        if calls["update"] == 3:
            calls["killed"] = True
            raise _Killed
        return real_update(self, batch)

    def save(self):
        if not calls["killed"]:  # a killed process writes nothing more
            real_save(self)

    monkeypatch.setattr(PPOTrainer, "update", update)
    monkeypatch.setattr(PPOTrainer, "save", save)
    with pytest.raises(_Killed):
        train(_config(3), output_dir=tmp_path)
    monkeypatch.undo()
    assert load_checkpoint(tmp_path / "checkpoint.pt")["iteration"] == 2
    summary = train(_config(3), output_dir=tmp_path)
    assert summary["resumed"] and summary["frames"] == 3 * FPB
    _compare_runs(uninterrupted, tmp_path)


def test_stop_at_a_stage_boundary_then_continue(uninterrupted, tmp_path):
    first = train(_config(2), output_dir=tmp_path)
    assert first["frames"] == 2 * FPB
    second = train(_config(3), output_dir=tmp_path)
    assert second["resumed"] and second["frames"] == 3 * FPB
    _compare_runs(uninterrupted, tmp_path)


def test_snapshots_hold_the_policy_at_each_multiple_of_their_frames(uninterrupted, tmp_path):
    """A 3-iteration run that keeps a snapshot every 2 batches: the one at 2 batches is the final
    policy of a 2-iteration run (same seed, bit for bit), stripped like a shipped policy, and
    evaluation loads it."""
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.training.pretrained import KEEP_KEYS

    folder = tmp_path / "snap"
    train(load_config([*BASE, f"total_frames={3 * FPB}", f"snapshot_every_frames={2 * FPB}"]), output_dir=folder)
    snaps = sorted(p.name for p in (folder / "snapshots").iterdir())
    assert snaps == [f"frames_{2 * FPB:010d}.pt"]
    snap = load_checkpoint(folder / "snapshots" / snaps[0])
    assert set(snap) <= set(KEEP_KEYS) and "optim" not in snap and snap["frames"] == 2 * FPB
    two = tmp_path / "two"
    train(_config(2), output_dir=two)
    _assert_same(snap["policy"], load_checkpoint(two / "checkpoint.pt")["policy"], "policy")
    source = resolve_policy(str(folder / "snapshots" / snaps[0]))
    assert source.kind == "checkpoint" and source.spec is not None
    with pytest.raises(Exception, match="snapshot_every_frames must be an int >= 1"):
        load_config([*BASE, "snapshot_every_frames=0"])
