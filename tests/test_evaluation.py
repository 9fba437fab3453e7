"""Evaluation: metrics on hand-made episode logs, policy resolution and checkpoint errors, smoke run."""

from __future__ import annotations

import json
import math

import pytest
import torch

from tentarl.evaluation import (
    CheckpointError,
    EpisodeLog,
    EvalConfig,
    load_eval_checkpoint,
    load_eval_config,
    rate,
    resolve_policy,
    spl,
    summarize,
    time_in_band,
    wilson_interval,
)
from tentarl.evaluation.cli import evaluate, run_evaluation
from tentarl.evaluation.report import format_table, markdown_table, read_csv

Z = 1.959963984540054


def _log(outcome, *, steps=10, path=2.0, shortest=2.0, peds=(), dt=0.15):
    return EpisodeLog(outcome=outcome, steps=steps, dt=dt, path_length=path, shortest_path=shortest,
                      pedestrian_distance=peds)


def _wilson_by_hand(k, n):
    p = k / n
    center = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return center - half, center + half


# ------------------------------------------------------------------------------------ metrics
@pytest.mark.parametrize(("k", "n", "expected"), [
    (0, 10, (0.0, 0.2775)),     # hi = z^2/n / (1 + z^2/n) = 0.38415 / 1.38415
    (5, 10, (0.2366, 0.7634)),
    (9, 10, (0.5958, 0.9821)),
    (10, 10, (0.7225, 1.0)),
    (1, 50, (0.0035, 0.1050)),
    (45, 50, (0.7864, 0.9565)),
])
def test_wilson_interval_matches_hand_computation(k, n, expected):
    lo, hi = wilson_interval(k, n)
    assert (round(lo, 4), round(hi, 4)) == expected
    by_hand = _wilson_by_hand(k, n)
    assert lo == pytest.approx(max(by_hand[0], 0.0), abs=1e-12) and hi == pytest.approx(min(by_hand[1], 1.0), abs=1e-12)


def test_wilson_interval_edge_cases():
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    assert wilson_interval(0, 7)[0] == 0.0 and wilson_interval(7, 7)[1] == 1.0  # exact ends
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(4, 3)
    with pytest.raises(ValueError, match="trials"):
        wilson_interval(0, -1)


def test_summary_of_mixed_episodes():
    logs = [
        _log("success", steps=100, path=6.0, shortest=5.0, peds=(3.0, 1.0, 0.8, 2.0)),
        _log("success", steps=200, path=10.0, shortest=5.0, peds=(0.4, 0.3, 1.5)),
        _log("failure", steps=30, path=1.0, shortest=5.0, peds=(2.5, 0.2)),
        _log("timeout", steps=400, path=3.0, shortest=5.0),
    ]
    s = summarize(logs)
    assert s["episodes"] == 4
    assert (s["success_rate"], s["failure_rate"], s["timeout_rate"]) == (0.5, 0.25, 0.25)
    assert (s["success_rate_lo"], s["success_rate_hi"]) == pytest.approx(_wilson_by_hand(2, 4))
    assert s["time_to_goal"] == pytest.approx((15.0 + 30.0) / 2)  # 0.15 s per step
    assert s["time_to_goal_std"] == pytest.approx(math.sqrt(((15 - 22.5) ** 2 + (30 - 22.5) ** 2) / 1))
    assert s["path_length"] == pytest.approx(8.0)
    assert s["spl"] == pytest.approx((5 / 6 + 5 / 10) / 4)
    assert s["closest_pedestrian"] == pytest.approx((0.8 + 0.3 + 0.2) / 3)  # the 4th had none
    assert s["min_closest_pedestrian"] == pytest.approx(0.2)
    # personal space [0.45, 1.2): 1.0, 0.8 (ep 1) -> 2 steps; intimate < 0.45: 0.4, 0.3, 0.2 -> 3 steps
    assert s["personal_space_time"] == pytest.approx(2 * 0.15 / 4)
    assert s["intimate_space_time"] == pytest.approx(3 * 0.15 / 4)


def test_summary_when_every_episode_fails():
    logs = [_log("failure", steps=5, path=0.5)] * 3 + [_log("timeout", steps=2000, path=1.0)] * 2
    s = summarize(logs)
    assert s["success_rate"] == 0.0 and s["success_rate_lo"] == 0.0
    assert s["success_rate_hi"] == pytest.approx(Z * Z / 5 / (1 + Z * Z / 5))
    assert (s["failure_rate"], s["timeout_rate"]) == (0.6, 0.4)
    assert s["spl"] == 0.0
    for key in ("time_to_goal", "time_to_goal_std", "path_length", "closest_pedestrian"):
        assert math.isnan(s[key]), key
    assert s["personal_space_time"] == 0.0
    row = {"policy": "x", "map": "m1", **s}
    assert "0.00 [0.00, 0.43]" in format_table([row]) and "| x | m1 | 5 |" in markdown_table([row])


def test_summary_of_no_episodes_is_nan():
    s = summarize([])
    assert s["episodes"] == 0 and math.isnan(s["success_rate"]) and math.isnan(s["spl"])


def test_spl_and_bands_by_hand():
    assert spl([_log("success", path=2.0, shortest=2.0), _log("success", path=4.0, shortest=2.0)]) == 0.75
    assert spl([_log("success", path=1.0, shortest=2.0)]) == 1.0  # the path never counts below l
    assert time_in_band([0.2, 0.45, 1.19, 1.2, math.inf], 0.5, lower=0.45, upper=1.2) == 1.0
    assert rate([_log("timeout")] * 2, "timeout")[0] == 1.0
    with pytest.raises(ValueError, match="outcome"):
        rate([], "crash")


def test_episode_log_validation():
    with pytest.raises(ValueError, match="outcome"):
        _log("lost")
    with pytest.raises(ValueError, match="path_length"):
        _log("success", path=-1.0)
    with pytest.raises(ValueError, match="pedestrian_distance"):
        _log("success", peds=(float("nan"),))
    assert _log("success", steps=4).time == pytest.approx(0.6)


# --------------------------------------------------------------------------- policies and config
def test_missing_checkpoint_is_named(tmp_path):
    path = tmp_path / "nowhere" / "checkpoint.pt"
    with pytest.raises(CheckpointError, match=str(path)):
        resolve_policy(str(path))
    with pytest.raises(CheckpointError, match="checkpoint.pt"):
        resolve_policy(str(tmp_path))  # a folder without a checkpoint


def test_corrupt_checkpoint_is_named(tmp_path):
    path = tmp_path / "checkpoint.pt"
    path.write_bytes(b"\x00garbage, not a torch file")
    with pytest.raises(CheckpointError, match=r"could not be read.*|corrupt") as info:
        load_eval_checkpoint(path)
    assert str(path) in str(info.value)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(CheckpointError, match=r"lacks \['policy', 'policy_spec'\]") as info:
        load_eval_checkpoint(other)
    assert str(other) in str(info.value)
    torch.save([1, 2, 3], other)
    with pytest.raises(CheckpointError, match="not a tentarl-train state dict"):
        load_eval_checkpoint(other)


def test_cli_reports_a_missing_checkpoint(tmp_path, capsys):
    path = tmp_path / "missing.pt"
    with pytest.raises(SystemExit) as info:
        evaluate([f"policy={path}", "maps=[m1]", "episodes=2"])
    assert info.value.code == 2
    assert str(path) in capsys.readouterr().err


def test_unknown_pretrained_name():
    with pytest.raises(ValueError, match="unknown pretrained policy 'no_such_variant'"):
        resolve_policy("pretrained:no_such_variant")


def test_eval_config_overrides_and_errors():
    cfg = load_eval_config(["policy=teb", "planner.iterations=7", "maps=[m2]", "episodes=3"])
    assert cfg.planner.iterations == 7 and cfg.maps == ("m2",) and cfg.episodes == 3
    assert resolve_policy(cfg.policy, planner_overrides=cfg.planner).planner_config.iterations == 7
    with pytest.raises(ValueError, match="planner.iteratons"):
        load_eval_config(["policy=teb", "planner.iteratons=7"])
    with pytest.raises(ValueError, match="unknown map 'm0'"):
        load_eval_config(["maps=[m0]"])
    with pytest.raises(ValueError, match="policy=dwa but planner=teb"):
        load_eval_config(["policy=dwa", "planner=teb"])
    with pytest.raises(ValueError, match="episodes"):
        EvalConfig(episodes=-2)


# ---------------------------------------------------------------------------------- smoke runs
def test_evaluation_smoke_run_on_one_map(tmp_path):
    cfg = EvalConfig(policy="dwa", maps=("m3",), episodes=2, max_steps=25, output_dir=str(tmp_path), plots=True,
                     label="dwa-smoke")
    out = run_evaluation(cfg, echo=lambda *a: None)
    rows = read_csv(tmp_path / "results.csv")
    assert [(r["policy"], r["map"], r["episodes"]) for r in rows] == [("dwa-smoke", "m3", 2)]
    r = rows[0]
    episodes = json.loads((tmp_path / "episodes.json").read_text())["m3"]
    assert len(episodes) == 2 and all(1 <= e["steps"] <= 25 for e in episodes)
    # the table's rates are the episodes' own outcomes (a sum of rates equal to 1 proves nothing)
    for outcome in ("success", "failure", "timeout"):
        assert r[f"{outcome}_rate"] == pytest.approx(sum(e["outcome"] == outcome for e in episodes) / 2)
    assert all(e["steps"] == 25 for e in episodes if e["outcome"] == "timeout")
    assert all(len(e["positions"]) == e["steps"] + 1 for e in episodes)
    assert json.loads((tmp_path / "results.json").read_text())["rows"][0]["map"] == "m3"
    for name in ("rates.png", "episodes_m3.png"):
        assert (tmp_path / name).stat().st_size > 5000
    assert out["rows"][0]["episodes"] == 2


def test_checkpoint_of_the_training_format_evaluates(tmp_path):
    """A checkpoint in tentarl-train's format ({"policy", "policy_spec", ...}) loads and drives."""
    from tentarl.envs import make_env
    from tentarl.models import PolicySpec
    from tentarl.training import load_config

    cfg = load_config(["recipe=laser_fc"])
    probe = make_env("m3", num_envs=1, seed=0, recipe=cfg)
    spec = PolicySpec.from_env(probe, cfg)
    probe.close()
    ckpt = tmp_path / "run" / "checkpoint.pt"
    ckpt.parent.mkdir()
    torch.save({"policy": spec.make_policy_net().state_dict(), "policy_spec": spec.to_plain(),
                "config": cfg.to_dict(), "frames": 0}, ckpt)
    out = run_evaluation(EvalConfig(policy=str(ckpt.parent), maps=("m3",), episodes=2, max_steps=4, plots=False,
                                    output_dir=str(tmp_path / "eval")), echo=lambda *a: None)
    assert out["rows"][0]["policy"] == "laser_fc" and out["rows"][0]["episodes"] == 2
    # weights of another network are refused, naming the file
    bad = dict(torch.load(ckpt, weights_only=True))
    other = load_config(["recipe=laser_1dcnn_fc"])
    bad["policy_spec"] = {**spec.to_plain(), "model": other.to_dict()["model"],
                          "observation": other.to_dict()["observation"], "input_shapes": {
                              "observation": [5, 90], "target": [2], "previous_action": [2]}}
    torch.save(bad, ckpt)
    with pytest.raises(CheckpointError, match=str(ckpt)):
        source = resolve_policy(str(ckpt))
        env = source.make_env("m3", num_envs=1, seed=0)
        try:
            source.make_policy(env)
        finally:
            env.close()


def test_geodesic_shortest_path_goes_around_a_wall():
    from tentarl.evaluation.geodesic import shortest_path_lengths
    from tentarl.sim.maps import BoxObstacle, MapSpec, Region

    wall = BoxObstacle(name="w", center=(0.0, -0.5), size=(0.2, 3.0, 1.0))  # y in [-2, 1]
    spec = MapSpec(name="gap", bounds=((-2, 2), (-2, 2)), obstacles=(wall,),
                   start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))))
    # by hand: (-1, 0) -> (-0.3, 1.2) -> (0.3, 1.2) -> (1, 0), 0.2 m inflation around the wall
    by_hand = 2 * math.hypot(0.7, 1.2) + 0.6
    lengths = shortest_path_lengths(spec, [(-1, 0), (-1, -1.5)], [(1, 0), (-1, 1.5)])
    assert lengths[0] == pytest.approx(by_hand, rel=0.03)
    assert lengths[1] == pytest.approx(3.0, rel=0.03)  # free straight line: (about) the distance
    assert lengths[1] >= 3.0


def test_a_planner_drives_the_robot_it_is_given(tmp_path, capsys):
    from tentarl.evaluation.config import EvalConfig
    from tentarl.evaluation.policies import resolve_policy

    source = resolve_policy("dwa", robot="turtlebot3_reverse")
    env = source.make_env("t0s", num_envs=2, seed=0)
    assert env.primitives.actions.shape[0] == 147 and bool((env.primitives.actions[:, 0] < 0).any())
    actions = source.make_policy(env)(env.reset())["action"]
    assert actions.shape[0] == 2 and int(actions.max()) < 147
    assert resolve_policy("oracle", robot="turtlebot3_reverse").robot == "turtlebot3_reverse"
    assert EvalConfig(policy="dwa", robot="turtlebot3_reverse").robot == "turtlebot3_reverse"
    # a learned policy drives its checkpoint's robot; a robot that does not exist is named
    with pytest.raises(ValueError, match="robot='turtlebot3_reverse' is for planners"):
        EvalConfig(policy="pretrained:tentabot_fc", robot="turtlebot3_reverse")
    with pytest.raises(CheckpointError, match="drives 'turtlebot3', not robot='stretch'"):
        resolve_policy("pretrained:tentabot_fc", robot="stretch")
    with pytest.raises(SystemExit) as info:
        evaluate(["policy=dwa", "robot=r2d2", "maps=[t0s]", "episodes=1", f"output_dir={tmp_path}"])
    assert info.value.code == 2
    assert "robot: unknown robot 'r2d2'" in capsys.readouterr().err


def test_eval_help_lists_its_own_groups(capsys):
    assert evaluate(["--help"]) is None
    groups = capsys.readouterr().out.split("Defaults")[0]  # the config dump below has keys of these names
    lines = {ln.split(":")[0]: ln for ln in groups.splitlines() if ":" in ln}
    assert "paper_random" in lines["suite"] and "teb" in lines["planner"] and "turtlebot3_reverse" in lines["robots"]
    assert not {"recipe", "protocol", "ppo", "map"} & set(lines)


def test_config_json_records_the_planner_group_only_for_a_planner(tmp_path):
    # for the others it is null: tests/test_foresight.py
    evaluate(["policy=tentabot_heuristic", "planner.w_occupancy=2.0", "maps=[t0s]", "episodes=1", "max_steps=3",
              "plots=false", f"output_dir={tmp_path / 'planner'}"])
    config = json.loads((tmp_path / "planner" / "config.json").read_text())
    assert config["planner"]["w_occupancy"] == 2.0 and config["planner_config"]["w_occupancy"] == 2.0
