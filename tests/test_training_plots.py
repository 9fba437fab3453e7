"""python -m tentarl.training.plots: training curves, with per-family panels where logged."""

from __future__ import annotations

from pathlib import Path

import pytest

from tentarl.training.plots import plot_runs, read_log, training_figure

RUNS = Path(__file__).resolve().parents[1] / "docs" / "results" / "worlds"


def test_a_published_log_gives_the_four_panels(tmp_path):
    run = RUNS / "tentabot_fc-seed0"
    fig = training_figure([run])
    assert len(fig.axes) == 4
    assert len(fig.axes[0].lines) >= 1 and fig.axes[0].lines[0].get_ydata()[-1] == read_log(run)["success_rate_window"][-1]
    out = plot_runs([run], str(tmp_path / "c.png"))
    assert Path(out).stat().st_size > 0


def test_per_family_columns_add_a_row_with_a_line_per_family(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    src = (RUNS / "tentabot_fc-seed0" / "log.csv").read_text().splitlines()[:6]
    header, rows = src[0], src[1:]
    (run / "log.csv").write_text("\n".join([header + ",success_window_crowd,success_window_rooms,level_crowd,level_rooms"]
                                           + [r + f",0.{k},0.9,0.0,0.{k}" for k, r in enumerate(rows)]) + "\n")
    fig = training_figure([run, RUNS / "tentabot_fc-seed0"], labels=["levels", "shared"])
    assert len(fig.axes) == 6
    success, levels = ([line for line in ax.lines if line.get_gid() or line.get_label().endswith("(one level)")]
                       for ax in fig.axes[4:])  # not the stage marks or the legend's line-style entries
    assert sorted(line.get_gid() for line in success) == ["levels crowd", "levels rooms"]
    # the legend names each family once (colour) and each run with family columns once (line style)
    legend = [t.get_text() for t in fig.axes[4].get_legend().get_texts()]
    assert legend == ["crowd", "rooms", "levels (line style)"]
    per_family = [line for line in levels if not line.get_label().endswith("(one level)")]
    assert [list(line.get_ydata()) for line in per_family] == [[0.0] * 5, [0.0, 0.1, 0.2, 0.3, 0.4]]
    # the run with one shared level shows it, read from its map column (worlds@0.30)
    (one,) = [line for line in levels if line.get_label() == "shared (one level)"]
    maps = read_log(RUNS / "tentabot_fc-seed0")["map"]
    assert list(one.get_ydata()) == [float(m.split("@")[1]) for m in maps]
    assert max(one.get_ydata()) > 0.0


def test_a_logged_level_column_is_what_the_level_panel_shows(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    src = (RUNS / "tentabot_fc-seed0" / "log.csv").read_text().splitlines()[:6]
    (run / "log.csv").write_text("\n".join([src[0] + ",success_window_crowd,level"]
                                           + [r + f",0.5,0.{k}" for k, r in enumerate(src[1:])]) + "\n")
    fig = training_figure([run], labels=["one"])
    (one,) = [line for line in fig.axes[5].lines if line.get_label() == "one (one level)"]
    assert list(one.get_ydata()) == [0.0, 0.1, 0.2, 0.3, 0.4]  # the column, not the map labels (all worlds@0.00)


def test_curves_against_frames_put_runs_of_other_machines_on_one_axis():
    run = RUNS / "tentabot_fc-seed0"
    fig = training_figure([run], x="frames")
    line = fig.axes[0].lines[0]
    assert list(line.get_xdata()) == [f / 1e6 for f in read_log(run)["frames"]]
    assert fig.axes[0].get_xlabel() == "frames (millions)"
    assert training_figure([run]).axes[0].get_xlabel() == "wall-clock minutes"
    with pytest.raises(ValueError, match="x must be one of \\['frames', 'minutes'\\], got 'hours'"):
        training_figure([run], x="hours")


def test_the_cli_names_a_run_without_a_log(tmp_path, capsys):
    from tentarl.training.plots import main

    assert main([str(tmp_path / "nope"), "--out", str(tmp_path / "c.png")]) == 2
    assert "nope: no log.csv" in capsys.readouterr().err
    run = str(RUNS / "tentabot_fc-seed0")
    assert main([run, "--out", str(tmp_path / "c.png"), "--labels", "a", "b"]) == 2
    assert "2 labels for 1 runs" in capsys.readouterr().err
    assert main([run, "--out", str(tmp_path / "c.png"), "--x", "frames"]) == 0 and (tmp_path / "c.png").is_file()
    thin = tmp_path / "thin"
    thin.mkdir()
    (thin / "log.csv").write_text("frames,time,success_rate_window\n10,1,0.5\n")
    assert main([str(thin), "--out", str(tmp_path / "t.png")]) == 2
    err = capsys.readouterr().err
    assert f"{thin / 'log.csv'} has no column episode_return, timeout_rate, fps, failure_rate" in err
