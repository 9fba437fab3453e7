"""Outcomes owned by the env (issue 9): named terminations and reward terms, exactly one outcome
per ended episode, episode statistics and evaluation read the same keys."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import RewardSum, TransformedEnv

from tentarl.envs import make_env
from tentarl.envs.config import EnvConfig
from tentarl.envs.rewards import REWARD_TERMS, RewardInputs, reward_terms, total_reward
from tentarl.envs.terminations import OUTCOME_KEYS, StepOutcome, step_outcome
from tentarl.training.stats import episode_stats

CFG = EnvConfig(max_steps=10)


def _outcome(*, dist=3.0, closest=1.0, closest_ped=math.inf, contact=False, ped_contact=False, steps=5, config=CFG):
    t = torch.tensor
    return step_outcome(goal_distance=t([dist]), closest_range=t([closest]), closest_pedestrian_range=t([closest_ped]),
                        contact=t([contact]), pedestrian_contact=t([ped_contact]), steps=t([steps]), config=config)


def _flags(o: StepOutcome) -> dict[str, bool]:
    return {k: bool(getattr(o, k)[0]) for k in OUTCOME_KEYS}


def test_precedence_success_over_failure_over_timeout():
    # goal reached while touching a wall, on the last step: success
    assert _flags(_outcome(dist=0.1, closest=0.1, contact=True, steps=10)) == {
        "success": True, "failure": False, "timeout": False, "contact": False, "too_close": False, "pedestrian": False}
    # failure on the last step: failure (terminated), not timeout
    o = _outcome(contact=True, steps=10)
    assert _flags(o)["failure"] and not _flags(o)["timeout"] and bool(o.terminated[0]) and not bool(o.truncated[0])
    assert _flags(_outcome(steps=10))["timeout"]
    assert not any(_flags(_outcome(steps=9)).values())


def test_failure_causes():
    both = _flags(_outcome(closest=0.1, contact=True))
    assert both["failure"] and both["contact"] and both["too_close"] and not both["pedestrian"]
    ped = _flags(_outcome(closest=0.1, closest_ped=0.1))
    assert ped["too_close"] and ped["pedestrian"] and not ped["contact"]
    bump = _flags(_outcome(contact=True, ped_contact=True))
    assert bump["contact"] and bump["pedestrian"] and not bump["too_close"]
    # a pedestrian far enough and no contact with it: static failure
    assert not _flags(_outcome(closest=0.1, closest_ped=0.5))["pedestrian"]
    # contact_failure off: a contact alone ends nothing
    off = EnvConfig(max_steps=10, contact_failure=False)
    assert not any(_flags(_outcome(contact=True, ped_contact=True, config=off)).values())


def test_reward_terms_sum_to_the_reward_and_end_steps_earn_the_outcome_reward():
    none = StepOutcome.none(1)
    for outcome, name, value in ((_outcome(dist=0.1), "goal", 8.0), (_outcome(contact=True), "failure", -5.0),
                                 (_outcome(steps=10), "timeout", -5.0)):
        terms = reward_terms(RewardInputs(previous_distance=torch.tensor([2.0]), distance=torch.tensor([1.0]),
                                          outcome=outcome), CFG)
        assert set(terms) == set(REWARD_TERMS)
        assert {k: float(v) for k, v in terms.items() if float(v) != 0.0} == {name: value}
        assert float(total_reward(terms)) == value
    terms = reward_terms(RewardInputs(previous_distance=torch.tensor([2.0]), distance=torch.tensor([1.8]),
                                      outcome=none), CFG)
    assert float(terms["progress"]) == pytest.approx(0.5 * 0.2) and float(terms["step"]) == pytest.approx(-5 / 10)
    assert float(total_reward(terms)) == pytest.approx(0.1 - 0.5)


def test_env_emits_exactly_one_outcome_per_ended_episode_and_stats_read_it():
    env = TransformedEnv(make_env(map="t2d", num_envs=6, seed=2, max_steps=25, use_depth_camera=False),
                         RewardSum(in_keys=["reward"], out_keys=["episode_reward"]))
    torch.manual_seed(0)
    batch = env.rollout(60, break_when_any_done=False)  # random actions: failures, timeouts
    nxt = batch["next"]
    count = sum(nxt["metrics", k].long() for k in ("success", "failure", "timeout"))
    assert torch.equal(count.bool(), nxt["done"]) and int(count.max()) == 1
    causes = nxt["metrics", "contact"] | nxt["metrics", "too_close"]
    assert torch.equal(causes, nxt["metrics", "failure"])  # every failure has a cause, nothing else has one
    assert not (nxt["metrics", "pedestrian"] & ~nxt["metrics", "failure"]).any()
    assert torch.allclose(nxt["reward"], sum(nxt["reward_terms", k] for k in REWARD_TERMS), atol=1e-6)
    stats = episode_stats(batch)
    n = stats["episodes"]
    assert n == int(nxt["done"].sum()) and n > 0
    assert stats["success_rate"] + stats["failure_rate"] + stats["timeout_rate"] == pytest.approx(1.0)
    assert stats["timeout_rate"] > 0 and stats["failure_rate"] > 0
    assert stats["contact_rate"] <= stats["failure_rate"] and stats["returns"].shape == (n,)
    assert set(stats["reward_terms"]) == set(REWARD_TERMS)
    assert stats["reward_terms"]["timeout"] == pytest.approx(-5.0 * stats["timeout"].sum().item() / nxt.numel())


def test_stats_refuse_an_episode_without_exactly_one_outcome():
    f = torch.tensor([[False]])
    t = torch.tensor([[True]])
    nxt = TensorDict({"done": t, "metrics": {k: f for k in OUTCOME_KEYS}}, [1])
    with pytest.raises(ValueError, match="exactly one outcome"):
        episode_stats(TensorDict({"next": nxt}, [1]))
    nxt["metrics", "success"] = t
    nxt["metrics", "failure"] = t
    with pytest.raises(ValueError, match="exactly one outcome"):
        episode_stats(TensorDict({"next": nxt}, [1]))
    empty = episode_stats(TensorDict({"next": TensorDict({"done": f, "metrics": {k: f for k in OUTCOME_KEYS}}, [1])}, [1]))
    assert empty["episodes"] == 0 and math.isnan(empty["success_rate"])


def test_evaluation_reads_the_env_outcome_and_causes():
    from tentarl.evaluation import run_episodes
    from tentarl.evaluation.metrics import summarize
    from tentarl.sim.maps import BoxObstacle, MapSpec, Region

    # a box 0.22 m beside the start: the LiDAR rule ends the episode at once (too close, no contact)
    side = BoxObstacle(name="side", center=(0.0, 0.47), size=(1.0, 0.5, 1.0))
    spec = MapSpec(name="side", bounds=((-2, 4), (-2, 2)), obstacles=(side,), clearance=0.0, start_yaw=0.0,
                   start_regions=(Region(x=(0, 0), y=(0, 0)),), goal_regions=(Region(x=(3, 3), y=(0, 0)),))
    env = make_env(map=spec, num_envs=2, seed=0, use_depth_camera=False)

    def rest(td):
        td["action"] = torch.full((2,), env.primitives.rest_action_index)
        return td

    logs = run_episodes(env, rest, map_name="side", spl_reference="straight")
    assert [(e.outcome, e.causes, e.steps) for e in logs] == [("failure", ("too_close",), 1)] * 2
    s = summarize(logs)
    assert (s["failure_rate"], s["too_close_rate"], s["contact_rate"], s["pedestrian_rate"]) == (1.0, 1.0, 0.0, 0.0)


def test_files_written_before_the_outcome_keys_still_load(tmp_path):
    import json

    from tentarl.evaluation.report import load_episode_logs, read_csv

    episode = {"map": "m1", "episode": 0, "outcome": "collision", "steps": 3, "dt": 0.15, "path_length": 0.2,
               "shortest_path": 5.0}
    (tmp_path / "episodes.json").write_text(json.dumps({"m1": [episode]}))
    log = load_episode_logs(tmp_path / "episodes.json")["m1"][0]
    assert log.outcome == "failure" and log.causes == ()
    (tmp_path / "results.csv").write_text("policy,map,episodes,success_rate,collision_rate,collision_rate_lo\n"
                                          "dwa,m1,2,0.5,0.5,0.1\n")
    row = read_csv(tmp_path / "results.csv")[0]
    assert (row["failure_rate"], row["failure_rate_lo"]) == (0.5, 0.1) and "collision_rate" not in row


def test_personal_space_term_penalises_closeness_to_walkers_only_when_weighted():
    """``personal_space``: 0 by default; with a weight, ``-w * max(0, 1 - d / D)`` of the env's own
    closest-pedestrian distance on the steps that go on, 0 on the steps that end an episode."""
    rollouts = {}
    for weight in (0.0, 2.0):
        env = make_env(map="t2d", num_envs=6, seed=2, max_steps=25, use_depth_camera=False,
                       personal_space_weight=weight, personal_space_distance=1.5)
        torch.manual_seed(0)
        rollouts[weight] = env.rollout(60, break_when_any_done=False)["next"]
        env.close()
    off, on = rollouts[0.0], rollouts[2.0]
    assert (off["reward_terms", "personal_space"] == 0).all()
    d = on["metrics", "closest_pedestrian"]
    expected = -2.0 * (1.0 - d / 1.5).clamp(min=0.0) * (~on["done"])
    torch.testing.assert_close(on["reward_terms", "personal_space"], expected)
    assert (on["reward_terms", "personal_space"] < 0).any()  # random driving comes within 1.5 m of a walker
    # the rest of the reward is the same episode for episode (the term only adds)
    torch.testing.assert_close(on["reward"] - on["reward_terms", "personal_space"], off["reward"])


def test_personal_space_settings_are_checked():
    from tentarl.envs.config import EnvConfig

    with pytest.raises(ValueError, match=r"env.personal_space_weight must be a finite number >= 0, got -1.0"):
        EnvConfig(personal_space_weight=-1.0)
    with pytest.raises(ValueError, match=r"env.personal_space_distance must be a finite positive number, got 0.0"):
        EnvConfig(personal_space_distance=0.0)
