"""Maps side by side (``maps_at_once``) and a suite's families on their own (``families``)."""

from __future__ import annotations

import json

import pytest

from tentarl.evaluation import EvalConfig, evaluate_maps, resolve_policy, run_episodes_together
from tentarl.evaluation.cli import run_evaluation

MAPS = ["corridor/1000001@0.5", "t0s", "crowd/1000002@0.75"]


@pytest.mark.parametrize("policy, overrides", [("dwa", None), ("teb", {"iterations": 3})])
def test_maps_side_by_side_record_the_same_episodes_as_one_at_a_time(policy, overrides):
    """One policy call for the worlds of three envs gives each env the actions it gets alone.

    Exactly, over these 12 steps; over long TEB episodes a batch of another size can round
    differently (docs/benchmarks.md), which a test of a few steps does not reach.
    """
    source = resolve_policy(policy, planner_overrides=overrides)
    alone = evaluate_maps(source, MAPS, episodes=2, seed=5, max_steps=12)
    together = evaluate_maps(source, MAPS, episodes=2, seed=5, max_steps=12, maps_at_once=2)
    assert list(together) == MAPS
    for name in MAPS:
        assert [e.to_dict() for e in together[name]] == [e.to_dict() for e in alone[name]], name
    # the maps' own episodes differ (a mixed-up assignment of actions would show)
    assert together[MAPS[0]][0].positions != together[MAPS[2]][0].positions


def test_explicit_seeds_replace_seed_plus_index():
    source = resolve_policy("dwa")
    by_index = evaluate_maps(source, ["t0s", "m1"], episodes=1, seed=7, max_steps=3)
    by_seed = evaluate_maps(source, ["m1"], episodes=1, seeds=[8], max_steps=3)
    assert by_seed["m1"][0].to_dict() == by_index["m1"][0].to_dict()
    with pytest.raises(ValueError, match="seeds: 2 seeds for 1 maps"):
        evaluate_maps(source, ["m1"], episodes=1, seeds=[1, 2])
    with pytest.raises(ValueError, match="maps_at_once must be an int >= 1, got 0"):
        evaluate_maps(source, ["m1"], episodes=1, maps_at_once=0)


def test_run_episodes_together_names_its_bad_input():
    from tentarl.envs import make_env
    from tentarl.planners import make_planner

    env = make_env(map="t0s", num_envs=1, seed=0, max_steps=2, use_depth_camera=False)
    try:
        with pytest.raises(ValueError, match="give at least one env"):
            run_episodes_together([], make_planner("dwa", env))
        with pytest.raises(ValueError, match="map_names: 2 names for 1 envs"):
            run_episodes_together([env], make_planner("dwa", env), map_names=["a", "b"])
        with pytest.raises(ValueError, match="spl_reference must be 'geodesic' or 'straight', got 'euclid'"):
            run_episodes_together([env], make_planner("dwa", env), spl_reference="euclid")
    finally:
        env.close()


def test_a_policy_reset_that_fails_is_not_swallowed():
    from tentarl.envs import make_env
    from tentarl.planners import make_planner

    class NeedsArgument:
        def __init__(self, planner):
            self.planner = planner

        def reset(self, worlds):  # a reset the runner cannot call: the error must reach the user
            self.planner.reset()

        def __call__(self, td):
            return self.planner(td)

    env = make_env(map="t0s", num_envs=1, seed=0, max_steps=2, use_depth_camera=False)
    try:
        with pytest.raises(TypeError, match="worlds"):
            run_episodes_together([env], NeedsArgument(make_planner("dwa", env)))
    finally:
        env.close()


SUITE = {"name": "tiny", "episodes": 1,
         "worlds": {"families": ["corridor", "rooms"], "first_seed": 1000000, "seeds": 2, "difficulties": [0.5]}}


def test_a_suite_family_alone_meets_the_episodes_of_the_whole_suite(tmp_path):
    def run(name, **kw):
        cfg = EvalConfig(policy="dwa", suite=SUITE, max_steps=6, plots=False, seed=3,
                         output_dir=str(tmp_path / name), **kw)
        run_evaluation(cfg, echo=lambda *a: None)
        return (json.loads((tmp_path / name / "episodes.json").read_text()),
                json.loads((tmp_path / name / "suite.json").read_text()))

    full, _ = run("full")
    part, suite = run("rooms", families=("rooms",), maps_at_once=2)
    assert list(part) == ["rooms/1000000@0.5", "rooms/1000001@0.5"]
    assert [f["family"] for f in suite["families"]] == ["rooms"]
    for name in part:  # the seed of each map is its seed in the whole suite
        assert part[name] == full[name]


def test_families_and_maps_at_once_are_checked_where_they_enter():
    with pytest.raises(ValueError, match=r"families: \['museum'\] not in suite 'tiny'"):
        EvalConfig(policy="dwa", suite=SUITE, families=("museum",))
    with pytest.raises(ValueError, match="selects families of a suite: give suite="):
        EvalConfig(policy="dwa", maps=("m1",), families=("rooms",))
    with pytest.raises(ValueError, match="maps_at_once must be an int >= 1, got 0"):
        EvalConfig(policy="dwa", maps=("m1",), maps_at_once=0)
