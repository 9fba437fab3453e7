"""python -m tentarl.evaluation.compare: policies side by side on one suite."""

from __future__ import annotations

import json

import pytest

from tentarl.evaluation.aggregate import aggregate_scores
from tentarl.evaluation.compare import compare_policies, main, markdown, parse_policy_args


def _suite(folder, scores, *, family="corridor", suite="procedural"):
    folder.mkdir(parents=True)
    rows = [{"map": f"{family}/{1000000 + i}", "family": family, "success_rate": s} for i, s in enumerate(scores)]
    (folder / "suite.json").write_text(json.dumps({"suite": suite, "policy": folder.name, "maps": rows}))
    return folder


def test_a_table_with_seeds_and_a_single_run(tmp_path):
    seeds = [_suite(tmp_path / f"a{k}", [1.0, 0.8, 0.6, 0.4]) for k in range(3)]
    planner = _suite(tmp_path / "dwa", [0.0, 0.2, 1.0, 1.0])
    table = compare_policies({"a": seeds, "dwa": [planner]})
    a, d = table["cells"]["a"]["corridor"], table["cells"]["dwa"]["corridor"]
    assert (a["runs"], a["interval"], a["iqm_lo"], a["iqm_hi"]) == (3, "runs", pytest.approx(0.7), pytest.approx(0.7))
    assert (d["runs"], d["interval"]) == (1, "tasks") and d["iqm_lo"] < d["iqm"] < d["iqm_hi"]
    text = markdown(table)
    assert "| family | a (3 runs) | dwa (1 run) |" in text and text.splitlines()[-1].startswith("| mean of IQMs | 0.70 |")
    assert main([f"a={','.join(map(str, seeds))}", f"dwa={planner}", "--out", str(tmp_path / "out"), "--plot"]) == 0
    assert {p.name for p in (tmp_path / "out").iterdir()} == {"compare.md", "compare.json", "compare.png"}


def test_the_dynamic_families_have_their_own_mean_row(tmp_path):
    """The dynamic row averages the families the registry marks dynamic (corridor), not the static ones."""
    def run(name, corridor, rooms):
        folder = tmp_path / name
        folder.mkdir()
        rows = [{"map": f"{fam}/{1000000 + i}", "family": fam, "success_rate": s}
                for fam, s in (("corridor", corridor), ("rooms", rooms)) for i in range(3)]
        (folder / "suite.json").write_text(json.dumps({"suite": "procedural", "policy": name, "maps": rows}))
        return [folder]

    table = compare_policies({"a": run("a", 0.8, 0.2), "dwa": run("dwa", 0.2, 1.0)})
    assert table["dynamic_families"] == ["corridor"]
    lines = markdown(table).splitlines()
    assert lines[-2] == "| mean of IQMs, dynamic (corridor) | 0.80 | 0.20 |"
    assert lines[-1] == "| mean of IQMs | 0.50 | 0.60 |"
    part = compare_policies({"a": run("a2", 0.8, 0.2), "teb": run("teb", 0.4, 0.0)}, families=["corridor"])
    assert part["families"] == ["corridor"] and part["cells"]["teb"]["corridor"]["iqm"] == pytest.approx(0.4)
    assert "dynamic" not in markdown(part)  # only dynamic families: the last row says it already
    with pytest.raises(ValueError, match=r"'c': aggregate: .*c has no results for the families \['rooms'\]"):
        compare_policies({"a": run("a3", 0.8, 0.2), "c": [_suite(tmp_path / "c", [0.5] * 3)]}, families=["rooms"])
    static = compare_policies({"a": [_suite(tmp_path / "static", [1.0, 0.5], family="rooms")]})
    assert static["dynamic_families"] == [] and "dynamic" not in markdown(static)


def test_a_policy_may_join_seeds_evaluated_on_part_of_the_suite(tmp_path):
    """Seed 1 measured on the corridors only stands beside seed 0 measured on all, with --families."""
    full = tmp_path / "seed0"
    full.mkdir()
    rows = [{"map": f"{fam}/{1000000 + i}", "family": fam, "success_rate": s}
            for fam, s in (("corridor", 0.6), ("rooms", 1.0)) for i in range(3)]
    (full / "suite.json").write_text(json.dumps({"suite": "procedural", "policy": "seed0", "maps": rows}))
    part = _suite(tmp_path / "seed1", [0.2, 0.2, 0.2])
    with pytest.raises(ValueError, match=r"'a': aggregate: .*seed1 holds other maps than .*seed0"):
        compare_policies({"a": [full, part]})
    table = compare_policies({"a": [full, part]}, families=["corridor"])
    cell = table["cells"]["a"]["corridor"]
    assert table["families"] == ["corridor"] and (cell["runs"], cell["tasks"]) == (2, 3)
    assert cell["mean"] == pytest.approx(0.4)
    assert main([f"a={full},{part}", "--families", "corridor"]) == 0


def test_bad_input_is_named_with_exit_code_2(tmp_path, capsys):
    a = _suite(tmp_path / "a", [1.0, 0.0])
    other = _suite(tmp_path / "b", [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match=r"expected NAME=FOLDER\[,FOLDER...\], got 'nofolder'"):
        parse_policy_args(["nofolder"])
    with pytest.raises(ValueError, match=r"policy 'a' given twice"):
        parse_policy_args([f"a={a}", f"a={a}"])
    with pytest.raises(ValueError, match=r"'b' was evaluated on other families or worlds than 'a'"):
        compare_policies({"a": [a], "b": [other]})
    assert main([f"a={tmp_path / 'missing'}"]) == 2
    assert "no suite.json" in capsys.readouterr().err
    assert main([f"a={a}", "--plot"]) == 2
    assert "--plot needs --out" in capsys.readouterr().err


def test_one_run_resamples_the_worlds_and_a_constant_has_no_spread():
    assert aggregate_scores([[0.5, 0.5, 0.5]])["iqm_lo"] == aggregate_scores([[0.5, 0.5, 0.5]])["iqm_hi"] == 0.5
    one_task = aggregate_scores([0.2, 0.4, 0.9])  # 1-D: the runs of one task, as stratified_bootstrap_ci
    assert (one_task["runs"], one_task["tasks"], one_task["interval"]) == (3, 1, "runs")


def test_by_difficulty_rows_panels_and_the_dynamic_mean(tmp_path):
    def run(name, corridor):  # corridor worlds 0, 2 at difficulty 0.25; 1, 3 at 1; a static rooms world
        folder = tmp_path / name
        folder.mkdir()
        rows = [{"map": f"corridor/{1000000 + i}@{0.25 if i % 2 == 0 else 1}", "family": "corridor",
                 "success_rate": s} for i, s in enumerate(corridor)]
        rows.append({"map": "rooms/1000000@0.5", "family": "rooms", "success_rate": 1.0})
        (folder / "suite.json").write_text(json.dumps({"suite": "procedural", "policy": name, "maps": rows}))
        return folder

    a, b = run("a", [1.0, 0.0, 1.0, 0.0]), run("b", [0.5, 0.5, 0.5, 0.5])
    table = compare_policies({"a": [a], "b": [b]}, by_difficulty=True, reps=100)
    assert table["families"] == ["corridor @0.25", "corridor @1", "rooms @0.5"]
    assert table["family_of"]["corridor @1"] == "corridor"
    assert table["cells"]["a"]["corridor @1"]["mean"] == 0.0 and table["cells"]["b"]["corridor @1"]["mean"] == 0.5
    text = markdown(table)
    assert "| mean of IQMs, dynamic (corridor) | 0.50 | 0.50 |" in text  # the family's rows, named once
    assert main([f"a={a}", f"b={b}", "--by-difficulty", "--out", str(tmp_path / "out"), "--plot"]) == 0
    assert (tmp_path / "out" / "compare.png").stat().st_size > 0
    from tentarl.evaluation.compare import plot_by_difficulty

    with pytest.raises(ValueError, match="needs a table made with by_difficulty=True"):
        plot_by_difficulty(compare_policies({"a": [a]}, reps=50), tmp_path / "x.png")
