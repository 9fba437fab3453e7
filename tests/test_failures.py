"""Failure pictures of a suite run (tentarl.evaluation.failures)."""

import json

import pytest

from tentarl.evaluation.failures import failure_gallery, main


def _fake_suite_run(folder, *, world="corridor/1000001@0.5", episodes=2):
    # what tentarl-eval suite=... writes, reduced to what the gallery reads: with max_steps=3 the
    # planner cannot reach the goal, so every episode is a timeout
    folder.mkdir()
    row = {"map": world, "family": "corridor", "episodes": episodes, "failure_rate": 0.0,
           "pedestrian_rate": 0.0, "timeout_rate": 1.0}
    (folder / "suite.json").write_text(json.dumps({"suite": "tiny", "policy": "dwa", "maps": [row]}))
    (folder / "config.json").write_text(json.dumps({"policy": "dwa", "seed": 0, "max_steps": 3}))
    return folder


def test_the_gallery_replays_the_world_and_draws_its_failure(tmp_path):
    run = _fake_suite_run(tmp_path / "run")
    made = failure_gallery(run, out_dir=tmp_path / "out")
    assert [(m["family"], m["kind"], m["world"]) for m in made] == [("corridor", "timeout", "corridor/1000001@0.5")]
    png = tmp_path / "out" / "corridor_timeout.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "corridor_timeout.png" in (tmp_path / "out" / "failures.md").read_text()


def test_maps_picks_one_picture_per_map(tmp_path):
    run = _fake_suite_run(tmp_path / "run")
    made = failure_gallery(run, out_dir=tmp_path / "out", maps=["corridor/1000001@0.5"])
    assert [(m["family"], m["file"]) for m in made] == [("corridor", "corridor-1000001@0.5_timeout.png")]
    with pytest.raises(ValueError, match=r"maps: \['m5'\] not in the suite run"):
        failure_gallery(run, out_dir=tmp_path / "out", maps=["m5"])


def test_a_kind_the_run_does_not_have_draws_nothing(tmp_path):
    run = _fake_suite_run(tmp_path / "run")
    assert failure_gallery(run, out_dir=tmp_path / "out", kinds=["pedestrian", "static"]) == []


def test_bad_input_is_named_and_exits_2(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="suite.json"):
        failure_gallery(tmp_path, out_dir=tmp_path / "out")
    run = _fake_suite_run(tmp_path / "run")
    with pytest.raises(ValueError, match="unknown \\['crash'\\]"):
        failure_gallery(run, out_dir=tmp_path / "out", kinds=["crash"])
    assert main([str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
    assert "nowhere" in capsys.readouterr().err
