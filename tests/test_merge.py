"""Joining suite results of disjoint families (tentarl.evaluation.merge)."""

from __future__ import annotations

import json

import pytest

from tentarl.evaluation.aggregate import aggregate_runs
from tentarl.evaluation.merge import main as merge_main, merge_suite_results
from tentarl.evaluation.metrics import EpisodeLog
from tentarl.evaluation.suites import Suite, write_suite_results
from tentarl.sim.worlds import resolve_world

NAMES = ["corridor/1000000@0.25", "corridor/1000001@1", "office/1000000@0.5", "crowd/1000000@0.25", "crowd/1000001@1"]
SUITE_CONFIG = {"name": "s", "episodes": 2, "worlds": {"families": ["corridor", "office", "crowd"]}}


def _log(outcome, causes=()):
    return EpisodeLog(outcome=outcome, causes=causes, steps=10, dt=0.15, path_length=4.0, shortest_path=4.0)


@pytest.fixture(scope="module")
def suite():
    maps = tuple(resolve_world(n) for n in NAMES)
    return Suite("s", "", 2, maps, tuple(m.name.split("/")[0] for m in maps))


@pytest.fixture(scope="module")
def logs():
    hit = _log("failure", ("contact", "pedestrian"))
    outcomes = [[_log("success"), hit], [hit, hit], [_log("success")] * 2, [_log("timeout"), hit],
                [_log("success"), _log("failure", ("contact",))]]
    return dict(zip(NAMES, outcomes))


def _part(tmp_path, suite, logs, families, name, **settings):
    part, _ = suite.only(families)
    folder = tmp_path / name
    write_suite_results(part, {m.name: logs[m.name] for m in part.maps}, folder, policy="teb")
    config = {"policy": "teb", "seed": 0, "max_steps": 800, "episodes": None, "threads": 1, "maps_at_once": 1,
              "families": list(families), "output_dir": str(folder), "suite": SUITE_CONFIG,
              "env": {"num_threads": 2, "pedestrians_react_to_robot": False}, **settings}
    (folder / "config.json").write_text(json.dumps(config))
    return folder


def test_merged_parts_equal_the_whole_run(tmp_path, suite, logs):
    whole = tmp_path / "whole"
    write_suite_results(suite, logs, whole, policy="teb")
    # parts given out of order, with settings that do not change an episode set differently
    static = _part(tmp_path, suite, logs, ["office"], "office", threads=2, maps_at_once=20,
                   env={"num_threads": 1, "pedestrians_react_to_robot": False})
    dynamic = _part(tmp_path, suite, logs, ["corridor", "crowd"], "dynamic")
    doc = merge_suite_results([static, dynamic], out=tmp_path / "merged")
    assert doc["missing_families"] == []
    assert json.loads((tmp_path / "merged" / "suite.json").read_text()) == json.loads((whole / "suite.json").read_text())
    assert (tmp_path / "merged" / "families.md").read_text() == (whole / "families.md").read_text()
    csv_lines = (tmp_path / "merged" / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + len(NAMES) and csv_lines[1].startswith("teb,corridor/1000000@0.25,")
    config = json.loads((tmp_path / "merged" / "config.json").read_text())
    assert config["families"] == ["corridor", "office", "crowd"]
    assert [p["families"] for p in config["merged_from"]] == [["office"], ["corridor", "crowd"]]
    rows = aggregate_runs([tmp_path / "merged"], metrics=["success_rate"])
    assert rows == aggregate_runs([whole], metrics=["success_rate"])


def test_a_partial_merge_names_the_missing_families(tmp_path, suite, logs, capsys):
    a = _part(tmp_path, suite, logs, ["corridor"], "a")
    b = _part(tmp_path, suite, logs, ["crowd"], "b")
    assert merge_main([str(a), str(b), "--out", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "| corridor | 2 | 4 |" in out and "| crowd | 2 | 4 |" in out
    assert "['office'] are in none of the parts" in out and "no per-difficulty rows" not in out
    # a part written before suite.json had per-difficulty rows: joined, and said
    doc = json.loads((b / "suite.json").read_text())
    del doc["difficulties"]
    (b / "suite.json").write_text(json.dumps(doc))
    assert merge_main([str(a), str(b), "--out", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert f"note: {b} has no per-difficulty rows" in out
    assert {r["family"] for r in json.loads((tmp_path / "m" / "suite.json").read_text())["difficulties"]} == {"corridor"}


@pytest.mark.parametrize("change, message", [
    ({"seed": 1}, r"setting 'seed' differs: 1 in .*b, 0 in .*a"),
    ({"max_steps": 1000}, r"setting 'max_steps' differs"),
    ({"env": {"num_threads": 2, "pedestrians_react_to_robot": True}}, r"setting 'env.pedestrians_react_to_robot' differs"),
    ({"subgoal": 2.5}, r"setting 'subgoal' differs: 2.5 in .*b, None in .*a"),
])
def test_parts_run_with_other_settings_are_refused(tmp_path, suite, logs, change, message):
    a = _part(tmp_path, suite, logs, ["corridor"], "a")
    b = _part(tmp_path, suite, logs, ["crowd"], "b", **change)
    with pytest.raises(ValueError, match=message):
        merge_suite_results([a, b], out=tmp_path / "m")
    assert not (tmp_path / "m").exists()


def test_bad_parts_are_refused_naming_them(tmp_path, suite, logs, capsys):
    a = _part(tmp_path, suite, logs, ["corridor"], "a")
    again = _part(tmp_path, suite, logs, ["corridor", "office"], "again")
    with pytest.raises(ValueError, match=r"family 'corridor' is in both .*a and .*again"):
        merge_suite_results([a, again], out=tmp_path / "m")
    with pytest.raises(ValueError, match="at least two folders"):
        merge_suite_results([a], out=tmp_path / "m")
    bare = tmp_path / "bare"
    write_suite_results(suite.only(["crowd"])[0], {n: logs[n] for n in NAMES[3:]}, bare, policy="teb")
    with pytest.raises(ValueError, match=r"bare: no config.json"):
        merge_suite_results([a, bare], out=tmp_path / "m")
    other = tmp_path / "other"
    write_suite_results(suite.only(["crowd"])[0], {n: logs[n] for n in NAMES[3:]}, other, policy="dwa")
    (other / "config.json").write_text((a / "config.json").read_text())
    with pytest.raises(ValueError, match=r"holds policy 'dwa', .*a 'teb'"):
        merge_suite_results([a, other], out=tmp_path / "m")
    broken = _part(tmp_path, suite, logs, ["crowd"], "broken")
    doc = json.loads((broken / "suite.json").read_text())
    del doc["families"][0]["family"]
    (broken / "suite.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"broken: suite.json has a families row without 'family'"):
        merge_suite_results([a, broken], out=tmp_path / "m")
    assert merge_main([str(a), str(tmp_path / "nowhere"), "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "nowhere: no suite.json" in err
