"""Evaluation suites and aggregation over training seeds."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.stats import trim_mean

from tentarl.evaluation.aggregate import aggregate_runs, iqm, main as aggregate_main, stratified_bootstrap_ci
from tentarl.evaluation.metrics import EpisodeLog
from tentarl.evaluation.suites import family_rows, list_suites, load_suite, widen_regions, write_suite_results
from tentarl.sim.maps import PedestrianGroup, load_map, rect_gap
from tentarl.sim.worlds.builder import WALKER_START_GAP
from tentarl.sim.worlds import TEST_SEEDS, TRAIN_SEEDS, parse_world_name


def test_shipped_suites():
    assert {"paper", "paper_random", "procedural", "patrol", "testing"} <= set(list_suites())
    patrol = load_suite("patrol")
    assert patrol.family_names == ["patrol"] and len(patrol.maps) == 20 and patrol.episodes == 5
    assert all(parse_world_name(m.name).seed in TEST_SEEDS for m in patrol.maps)
    paper = load_suite("paper")
    assert [m.name for m in paper.maps] == ["m1", "m2", "m3", "m4", "m5"] and paper.episodes == 50
    assert all(r.is_point for m in paper.maps for r in m.start_regions + m.goal_regions)


def test_paper_random_widens_the_points_to_regions_around_them():
    suite = load_suite("paper_random")
    for spec, orig in zip(suite.maps, (load_map(f"m{k}") for k in range(1, 6))):
        for new, old in zip(spec.start_regions + spec.goal_regions, orig.start_regions + orig.goal_regions):
            assert new.contains((old.x[0], old.y[0]))  # around the authors' point
            assert new.x[1] - new.x[0] <= 2.0 + 1e-9 and new.y[1] - new.y[0] <= 2.0 + 1e-9
        assert spec.start_yaw == orig.start_yaw
    areas = [(r.x[1] - r.x[0]) * (r.y[1] - r.y[0]) for m in suite.maps for r in m.start_regions + m.goal_regions]
    assert np.median(areas) >= 2.0  # most are close to 2 x 2 m
    m3 = widen_regions(load_map("m3"), 2.0).goal_regions[0]
    assert (m3.x, m3.y) == ((-10.5, -8.5), (-1.0, 1.0))


def _spawn_gap(region, group):
    return rect_gap((region.x, region.y), group.spawn_area)


def test_paper_random_start_regions_keep_clear_of_the_walkers_spawn():
    suite = load_suite("paper_random")
    for spec, orig in zip(suite.maps, (load_map(f"m{k}") for k in range(1, 6))):
        for new, old in zip(spec.start_regions, orig.start_regions):
            for g in spec.pedestrians:
                # never nearer a walker than the authors' point, nor nearer than the worlds' gap
                assert _spawn_gap(new, g) >= min(_spawn_gap(old, g), WALKER_START_GAP) - 1e-9, (spec.name, g.name)
    # M1: the authors' point (-0.25, 0) is 0.99 m behind the two walkers' spawn at (0.75, 0), so
    # the region may not grow towards them (it grew to x = 0.75 before); it still widens back and sideways
    m1 = suite.maps[0].start_regions[0]
    assert (m1.x, m1.y) == ((-0.65, -0.25), (-1.0, 1.0))
    # a walker 2 m ahead of the point stops the region's growth 1.5 m from its spawn
    m4 = load_map("m4")
    (sx, sy) = (m4.start_regions[0].x[0], m4.start_regions[0].y[0])
    walker = PedestrianGroup(name="w", start=(sx + 2.0, sy), spread=(0.0, 0.0),
                             waypoints=((sx + 2.0, sy - 1.0),), speed_mean=0.2, speed_std=0.0)
    free = widen_regions(m4, 2.0).start_regions[0]
    near = widen_regions(dataclasses.replace(m4, pedestrians=(walker,)), 2.0).start_regions[0]
    assert free.x[1] > sx + 0.5 and near.x[1] == pytest.approx(sx + 0.5)
    assert (near.x[0], near.y) == (free.x[0], free.y)


def test_procedural_has_20_test_seed_worlds_per_family():
    suite = load_suite("procedural")
    for fam in suite.family_names:
        names = [m.name for m, f in zip(suite.maps, suite.families) if f == fam]
        assert len(names) >= 20
        seeds = [parse_world_name(n).seed for n in names]
        assert all(s in TEST_SEEDS and s not in TRAIN_SEEDS for s in seeds)
    assert len(suite.family_names) == 7


def test_bad_suites_fail_at_load_naming_the_problem(tmp_path):
    with pytest.raises(ValueError, match="suite 'nope': no such suite"):
        load_suite("nope")
    cases = {
        "groups: {paper: [m1, m9]}": r"groups.paper\[1\].*m9",
        "groups: {x: [maze/3]}": "unknown family 'maze'",
        "worlds: {families: [corridor], first_seed: 5, seeds: 2}": "not test seeds",
        "worlds: {families: [cave]}": "unknown family 'cave'",
        "episodes: 0\ngroups: {p: [m1]}": "episodes must be an int >= 1",
        "colour: red": r"Key 'colour' not in 'SuiteConfig'",
        "worlds: {families: [corridor], seed: 3}": r"Key 'seed' not in 'WorldsConfig'",
        "episodes: many\ngroups: {p: [m1]}": r"episodes",
        "description: empty": "no maps",
    }
    for k, (text, message) in enumerate(cases.items()):
        path = tmp_path / f"bad{k}.yaml"
        path.write_text(text)
        with pytest.raises(ValueError, match=message):
            load_suite(path)


def _log(outcome, causes=()):
    return EpisodeLog(outcome=outcome, causes=causes, steps=10, dt=0.15, path_length=4.0, shortest_path=4.0)


def test_family_rows_split_pedestrian_and_static_failures(tmp_path, monkeypatch):
    path = tmp_path / "s.yaml"
    path.write_text("episodes: 4\ngroups: {corridor: [corridor/1000001, corridor/1000002], office: [office/1000001]}")
    suite = load_suite(path)
    logs = {"corridor/1000001": [_log("success"), _log("failure", ("contact", "pedestrian"))],
            "corridor/1000002": [_log("failure", ("too_close",)), _log("timeout")],
            "office/1000001": [_log("success")] * 2}
    rows = {r["family"]: r for r in family_rows(suite, logs, policy="p")}
    c = rows["corridor"]
    assert (c["worlds"], c["episodes"]) == (2, 4)
    assert (c["success_rate"], c["pedestrian_rate"], c["static_failure_rate"], c["timeout_rate"]) == (0.25, 0.25, 0.25, 0.25)
    assert rows["office"]["success_rate"] == 1.0
    out = write_suite_results(suite, logs, tmp_path / "run", policy="p")
    doc = json.loads((tmp_path / "run" / "suite.json").read_text())
    assert [r["family"] for r in doc["maps"]] == ["corridor", "corridor", "office"]
    assert [r["static_failure_rate"] for r in doc["maps"]] == [0.0, 0.5, 0.0]  # per world too (aggregate reads it)
    assert "| corridor | 2 | 4 |" in (tmp_path / "run" / "families.md").read_text()
    assert out["families"][0]["family"] == "corridor"
    # the files are replaced whole: a rewrite whose move fails (a full disk, a kill) leaves the
    # previous files as they were, and no temporary file
    before = (tmp_path / "run" / "suite.json").read_text()

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr("tentarl.files.os.replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        write_suite_results(suite, {"office/1000001": logs["office/1000001"]}, tmp_path / "run", policy="p")
    monkeypatch.undo()
    assert (tmp_path / "run" / "suite.json").read_text() == before
    assert sorted(f.name for f in (tmp_path / "run").iterdir()) == ["families.md", "suite.json"]


def test_iqm_and_stratified_bootstrap():
    rng = np.random.default_rng(0)
    x = rng.random((5, 12))
    assert iqm(x) == pytest.approx(trim_mean(x.ravel(), 0.25))
    lo, hi = stratified_bootstrap_ci(x, reps=500, seed=1)
    assert lo < iqm(x) < hi
    # identical runs within each task: resampling runs changes nothing, the interval is a point
    same = np.tile(rng.random((1, 6)), (4, 1))
    lo, hi = stratified_bootstrap_ci(same, reps=200)
    assert lo == pytest.approx(iqm(same)) and hi == pytest.approx(iqm(same))
    # more runs: a narrower interval
    wide = stratified_bootstrap_ci(rng.random((3, 6)), reps=1000)
    narrow = stratified_bootstrap_ci(rng.random((30, 6)), reps=1000)
    assert narrow[1] - narrow[0] < wide[1] - wide[0]
    # a custom statistic goes through the generic path
    lo, hi = stratified_bootstrap_ci(x, np.mean, reps=300)
    assert lo < x.mean() < hi


def _run(tmp_path, name, rates, suite="procedural"):
    d = tmp_path / name
    d.mkdir()
    rows = [{"map": f"crowd/{1000000 + i}", "family": "crowd", "success_rate": r, "spl": r / 2} for i, r in enumerate(rates)]
    (d / "suite.json").write_text(json.dumps({"suite": suite, "policy": "x", "maps": rows}))
    return d


def test_aggregate_runs_and_cli(tmp_path, capsys):
    dirs = [_run(tmp_path, f"s{k}", rates) for k, rates in enumerate([[1, 1, 0.8], [0.6, 1, 1], [1, 0.9, 1]])]
    rows = aggregate_runs(dirs, metrics=["success_rate", "spl"], reps=300)
    assert [(r["family"], r["metric"]) for r in rows] == [("crowd", "success_rate"), ("crowd", "spl")]
    all_scores = np.array([[1, 1, 0.8], [0.6, 1, 1], [1, 0.9, 1]])
    assert rows[0]["iqm"] == pytest.approx(iqm(all_scores)) and rows[0]["runs"] == 3 and rows[0]["tasks"] == 3
    assert rows[0]["iqm_lo"] <= rows[0]["iqm"] <= rows[0]["iqm_hi"]
    assert aggregate_main([str(d) for d in dirs] + ["--metrics", "success_rate", "--out", str(tmp_path / "agg")]) == 0
    assert (tmp_path / "agg" / "aggregate.md").read_text().startswith("| family |")
    other = _run(tmp_path, "other", [1, 1, 1], suite="paper")
    assert aggregate_main([str(dirs[0]), str(other)]) == 2
    assert aggregate_main([str(tmp_path / "missing")]) == 2
    assert aggregate_main([str(dirs[0]), "--metrics", "bogus"]) == 2
    assert "unknown metric 'bogus'" in capsys.readouterr().err


def test_aggregate_by_difficulty_splits_each_family_by_the_worlds_names(tmp_path, capsys):
    rates = [[1, 0, 1, 0], [1, 0.2, 0.8, 0.2]]  # worlds 0, 2 at difficulty 0.25; 1, 3 at 1
    dirs = []
    for k, r in enumerate(rates):
        d = tmp_path / f"s{k}"
        d.mkdir()
        rows = [{"map": f"crowd/{1000000 + i}@{0.25 if i % 2 == 0 else 1}", "family": "crowd", "success_rate": x}
                for i, x in enumerate(r)] + [{"map": "m1", "family": "paper", "success_rate": 1.0}]
        (d / "suite.json").write_text(json.dumps({"suite": "s", "policy": "x", "maps": rows}))
        dirs.append(d)
    rows = aggregate_runs(dirs, metrics=["success_rate"], reps=100, by_difficulty=True)
    assert [(r["family"], r["difficulty"], r["tasks"]) for r in rows] == [("crowd", 0.25, 2), ("crowd", 1.0, 2)]
    assert rows[0]["mean"] == pytest.approx(0.95) and rows[1]["mean"] == pytest.approx(0.1)  # m1 has no difficulty: left out
    assert [r["family"] for r in aggregate_runs(dirs, metrics=["success_rate"], reps=100)] == ["crowd", "paper"]
    assert aggregate_main([str(d) for d in dirs] + ["--metrics", "success_rate", "--by-difficulty"]) == 0
    assert "| crowd @0.25 | success_rate |" in capsys.readouterr().out
    paper = tmp_path / "paper"
    paper.mkdir()
    (paper / "suite.json").write_text(json.dumps({"suite": "paper", "maps": [{"map": "m1", "family": "paper",
                                                                               "success_rate": 1.0}]}))
    assert aggregate_main([str(paper), "--metrics", "success_rate", "--by-difficulty"]) == 2
    assert capsys.readouterr().err.startswith(f"error: aggregate: {paper} holds no generated world")


def test_families_md_shows_success_by_difficulty(tmp_path):
    from tentarl.evaluation.metrics import EpisodeLog
    from tentarl.evaluation.suites import Suite
    from tentarl.sim.maps import load_map
    from tentarl.sim.worlds import resolve_world

    names = ["corridor/1000000@0.25", "corridor/1000001@1"]
    suite = Suite("s", "", 1, (*(resolve_world(n) for n in names), load_map("m1")), ("corridor", "corridor", "paper"))
    ok = EpisodeLog(outcome="success", steps=10, dt=0.15, path_length=5.0, shortest_path=5.0)
    hit = EpisodeLog(outcome="failure", causes=("contact", "pedestrian"), steps=3, dt=0.15, path_length=1.0,
                     shortest_path=5.0)
    out = write_suite_results(suite, {names[0]: [ok, ok], names[1]: [ok, hit], "m1": [ok]}, tmp_path, policy="p")
    assert [(r["family"], r["difficulty"], r["success_rate"]) for r in out["difficulties"]] == [
        ("corridor", 0.25, 1.0), ("corridor", 1.0, 0.5)]
    text = (tmp_path / "families.md").read_text()
    assert "| family | 0.25 | 1 |" in text and "| corridor | 1.000 (0.000) | 0.500 (0.500) |" in text
    assert json.loads((tmp_path / "suite.json").read_text())["difficulties"][1]["pedestrian_rate"] == 0.5


def test_tentarl_eval_runs_a_suite_and_names_bad_ones(tmp_path):
    from tentarl.evaluation.cli import evaluate

    out = evaluate(["policy=dwa", "suite=paper_random", "episodes=1", "max_steps=2", "plots=false",
                    f"output_dir={tmp_path / 'run'}"])
    assert [r["map"] for r in out["rows"]] == [f"m{k}_random" for k in range(1, 6)]
    doc = json.loads((tmp_path / "run" / "suite.json").read_text())
    assert doc["suite"] == "paper_random" and doc["families"][0]["family"] == "paper_random"
    assert doc["families"][0]["episodes"] == 5
    out = evaluate(["policy=dwa", "maps=[corridor/1000000@0.3]", "episodes=1", "max_steps=2",
                    f"output_dir={tmp_path / 'world'}"])
    assert out["rows"][0]["map"] == "corridor/1000000@0.3"
    for bad in (["suite=nope"], ["maps=[maze/1]"], ["maps=[corridor/1@2]"]):
        with pytest.raises(SystemExit) as e:
            evaluate(["policy=dwa", *bad])
        assert e.value.code == 2


def test_aggregate_derives_static_failures_of_older_suite_files(tmp_path):
    d = tmp_path / "old"
    d.mkdir()
    rows = [{"map": f"crowd/{1000000 + i}", "family": "crowd", "failure_rate": f, "pedestrian_rate": p}
            for i, (f, p) in enumerate([(0.4, 0.2), (0.2, 0.2), (0.6, 0.0)])]
    (d / "suite.json").write_text(json.dumps({"suite": "procedural", "policy": "x", "maps": rows}))
    row = aggregate_runs([d], metrics=["static_failure_rate"], reps=50)[0]
    assert row["mean"] == pytest.approx((0.2 + 0.0 + 0.6) / 3)
