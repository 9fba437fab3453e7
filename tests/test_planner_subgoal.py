"""Planners under global guidance: ``tentarl-eval policy=<planner> subgoal=2.5``."""

import pytest
import torch

from tentarl.evaluation.config import EvalConfig
from tentarl.evaluation.policies import resolve_policy


def test_subgoal_is_refused_for_a_learned_policy_and_must_be_positive():
    with pytest.raises(ValueError, match="subgoal=2.5 is for planners"):
        EvalConfig(policy="pretrained:tentabot_1dcnn_fc", subgoal=2.5)
    with pytest.raises(ValueError, match="subgoal must be a positive distance"):
        EvalConfig(policy="dwa", subgoal=0.0)


def test_a_guided_planner_steers_to_the_subgoal_and_the_env_keeps_its_goal():
    source = resolve_policy("dwa")
    source.subgoal = 2.5
    env = source.make_env("dead_end/3@1.0", num_envs=3, seed=0)
    policy = source.make_policy(env)
    td = env.reset()
    assert "subgoal" in td.keys()
    # the subgoal differs from the goal somewhere (the goal lies behind the pocket's wall)
    assert not torch.allclose(td["subgoal"], td["goal"])
    real_goal = td["goal"].clone()
    guided = policy(td.clone())["action"]
    # the same planner, given the subgoal as its goal by hand
    manual = td.clone()
    manual.set("goal", td["subgoal"])
    plain = resolve_policy("dwa").make_policy(env)
    assert torch.equal(guided, plain(manual)["action"])
    assert not torch.equal(guided, plain(td.clone())["action"])  # and not what it does unguided
    td2 = policy(td)
    assert torch.equal(td2["goal"], real_goal)
    assert torch.equal(td2["action"], guided)
    nxt = env.step(td2)["next"]
    assert torch.equal(nxt["goal"], real_goal)  # reward and termination still use the real goal
