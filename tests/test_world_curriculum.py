"""Training on the world distribution: WorldCurriculum and the shared curriculum interface."""

from __future__ import annotations

import math
import random

import pytest
import torch

from tentarl.sim.worlds import TRAIN_SEEDS, parse_world_name
from tentarl.training.curriculum import Curriculum, WorldCurriculum, WorldCurriculumConfig, make_curriculum


def test_worlds_are_drawn_per_env_from_the_families_at_training_seeds():
    cur = WorldCurriculum(WorldCurriculumConfig(families=["corridor", "crowd", "museum"], start_difficulty=0.6,
                                                spread=0.2))
    names = cur.worlds(num_envs=64, rng=random.Random(0))
    parsed = [parse_world_name(n) for n in names]
    assert {p.family for p in parsed} == {"corridor", "crowd", "museum"}
    assert all(p.seed in TRAIN_SEEDS for p in parsed)
    assert all(0.4 - 1e-9 <= p.difficulty <= 0.6 + 1e-9 for p in parsed)
    assert len(set(names)) == 64  # every world of the batch different
    assert cur.worlds(num_envs=64, rng=random.Random(0)) == names  # reproducible from the rng
    assert cur.worlds(num_envs=64, rng=random.Random(1)) != names


def test_weights_pick_families():
    cur = WorldCurriculum(WorldCurriculumConfig(families=["corridor", "crowd"], weights=[1.0, 0.0]))
    assert {parse_world_name(n).family for n in cur.worlds(num_envs=20, rng=random.Random(0))} == {"corridor"}


def test_fixed_maps_are_drawn_beside_the_families():
    cur = WorldCurriculum(WorldCurriculumConfig(families=["corridor"], maps=["t2d", "t1d"], weights=[1.0, 2.0, 1.0],
                                                start_difficulty=0.5))
    names = cur.worlds(num_envs=400, rng=random.Random(0))
    counts = {n: names.count(n) for n in ("t2d", "t1d")}
    worlds = [parse_world_name(n) for n in names if n not in counts]
    assert {w.family for w in worlds} == {"corridor"} and 70 < len(worlds) < 130  # weight 1 of 4
    assert 160 < counts["t2d"] < 240 and 70 < counts["t1d"] < 130
    # without maps the draws are the families' alone, as before maps existed
    # (the family of each world is the one `choices` over the family names picks: runs from
    # before `maps` existed draw the same worlds)
    plain = WorldCurriculum(WorldCurriculumConfig(families=["corridor", "crowd"]))
    drawn = [parse_world_name(n).family for n in plain.worlds(num_envs=16, rng=random.Random(3))]
    assert drawn == random.Random(3).choices(["corridor", "crowd"], k=16) and len(set(drawn)) == 2


def test_the_test_maps_and_unknown_maps_are_refused_in_training():
    with pytest.raises(ValueError, match=r"maps\[1\]: 'm5' is a test map \(suite 'paper'"):
        WorldCurriculumConfig(maps=["t2d", "m5"])
    with pytest.raises(ValueError, match=r"'testing_lvl_3' is a test map \(suite 'testing'"):
        WorldCurriculumConfig(maps=["testing_lvl_3"])
    with pytest.raises(ValueError, match=r"maps\[0\].*'nowhere'"):
        WorldCurriculumConfig(maps=["nowhere"])
    with pytest.raises(ValueError, match=r"expected 8 non-negative weights \(families, then maps\)"):
        WorldCurriculumConfig(maps=["t2d"], weights=[1.0] * 7)


def test_difficulty_rises_with_success_and_falls_with_failure():
    cfg = WorldCurriculumConfig(families=["corridor"], window=10, step=0.2, raise_at=0.8, lower_at=0.3,
                                max_difficulty=0.6)
    cur = WorldCurriculum(cfg)
    cur.record(frames=10, successes=[True] * 9)
    assert cur.level == 0.0  # window not full yet
    cur.record(frames=10, successes=[True])
    assert cur.level == pytest.approx(0.2)
    for _ in range(5):
        cur.record(frames=10, successes=[True] * 10)
    assert cur.level == pytest.approx(0.6)  # capped
    cur.record(frames=10, successes=[False] * 10)
    assert cur.level == pytest.approx(0.4)
    cur.record(frames=10, successes=[True] * 5 + [False] * 5)
    assert cur.level == pytest.approx(0.4)  # 0.5: between the thresholds
    assert [h["level"] for h in cur.history][-2:] == [pytest.approx(0.4), pytest.approx(0.4)]


def test_fresh_worlds_every_refresh_every_iterations_and_resume():
    cur = WorldCurriculum(WorldCurriculumConfig(families=["rooms"], refresh_every=3, window=2))
    assert cur.stage == 0 and cur.map_name == "worlds@0.00"
    for k in range(3):
        assert not cur.should_advance()
        cur.record(frames=5, successes=[True])
    assert cur.should_advance() and cur.stage_episodes == 3
    assert cur.advance() and cur.stage == 1 and not cur.should_advance() and cur.stage_episodes == 0
    cur.record(frames=5, successes=[True, False])
    state = cur.state_dict()
    other = WorldCurriculum(cur.config)
    other.load_state_dict(state)
    assert other.state_dict() == state
    assert (other.level, other.episodes, other.stage, other.iterations_in_stage) == (cur.level, 5, 1, 1)
    with pytest.raises(ValueError, match="outside"):
        other.load_state_dict({**state, "level": 2.0})


def test_success_windows_per_family_resume_and_name_bad_input():
    cur = WorldCurriculum(WorldCurriculumConfig(families=["corridor", "crowd"], maps=["t0s"], window=3))
    assert list(cur.family_success_rates) == ["corridor", "crowd", "t0s"]  # a stable set of log columns
    cur.record(frames=5, successes=[True, False, False, True, True],
               families=["crowd", "crowd", "crowd", "crowd", "t0s"])
    rates = cur.family_success_rates
    assert rates["crowd"] == pytest.approx(1 / 3) and rates["t0s"] == 1.0 and math.isnan(rates["corridor"])
    assert cur.success_rate == pytest.approx(2 / 3)  # the level's window is all episodes together
    cur.record(frames=5, successes=[False])  # families unknown: only the common window
    assert cur.family_success_rates["crowd"] == pytest.approx(1 / 3)
    other = WorldCurriculum(cur.config)
    other.load_state_dict(cur.state_dict())
    assert other.state_dict() == cur.state_dict()
    old = {k: v for k, v in cur.state_dict().items() if k != "by_family"}  # a checkpoint from before
    other = WorldCurriculum(cur.config)
    other.load_state_dict(old)
    assert all(math.isnan(r) for r in other.family_success_rates.values())
    with pytest.raises(ValueError, match="record: 1 families for 2 episodes"):
        cur.record(frames=1, successes=[True, False], families=["crowd"])


def test_per_family_levels_move_on_their_own_windows_and_draw_their_own_difficulties():
    cfg = WorldCurriculumConfig(families=["rooms", "crowd"], maps=["t0s"], window=4, step=0.25, spread=0.0,
                                per_family=True)
    cur = WorldCurriculum(cfg)
    assert cur.family_levels == {"rooms": 0.0, "crowd": 0.0}
    # rooms succeeds, crowd fails; a fixed map's episodes move no level
    cur.record(frames=10, successes=[True] * 4 + [False] * 3 + [True] * 5,
               families=["rooms"] * 4 + ["crowd"] * 3 + ["t0s"] * 5)
    assert cur.family_levels == {"rooms": 0.25, "crowd": 0.0}
    assert [h["family"] for h in cur.history] == ["rooms"] and cur.map_name == "worlds@0.12"
    cur.record(frames=10, successes=[False], families=["crowd"])  # crowd's window full: 0/4 < lower_at, at 0 already
    assert cur.family_levels["crowd"] == 0.0 and cur.history[-1] == {
        "family": "crowd", "episodes": 13, "frames": 20, "success_rate": 0.0, "level_before": 0.0, "level": 0.0}
    cur.record(frames=10, successes=[True] * 8, families=["rooms"] * 8)
    assert cur.family_levels["rooms"] == 0.75
    names = cur.worlds(num_envs=60, rng=random.Random(1))
    drawn = {parse_world_name(n).family: parse_world_name(n).difficulty for n in names if n != "t0s"}
    assert drawn == {"rooms": 0.75, "crowd": 0.0}  # spread 0: each family at its own level
    # resume keeps the levels and the partial windows; a checkpoint of the other kind is refused
    cur.record(frames=1, successes=[True, True], families=["crowd", "rooms"])
    other = WorldCurriculum(cfg)
    other.load_state_dict(cur.state_dict())
    assert other.state_dict() == cur.state_dict()
    with pytest.raises(ValueError, match="per-family levels"):
        WorldCurriculum(WorldCurriculumConfig(families=["rooms", "crowd"], window=4)).load_state_dict(cur.state_dict())
    with pytest.raises(ValueError, match="of 'rooms' outside"):
        other.load_state_dict({**cur.state_dict(), "family_levels": {"rooms": 1.5, "crowd": 0.0}})
    with pytest.raises(ValueError, match="per_family must be true or false"):
        WorldCurriculumConfig(per_family="yes")


def test_bad_world_curriculum_settings_are_named():
    with pytest.raises(ValueError, match="unknown family 'maze'"):
        WorldCurriculumConfig(families=["maze"])
    with pytest.raises(ValueError, match="weights"):
        WorldCurriculumConfig(families=["corridor"], weights=[1.0, 2.0])
    with pytest.raises(ValueError, match="raise_at"):
        WorldCurriculumConfig(raise_at=1.5)
    with pytest.raises(ValueError, match="lower_at"):
        WorldCurriculumConfig(raise_at=0.5, lower_at=0.6)
    with pytest.raises(ValueError, match="refresh_every"):
        WorldCurriculumConfig(refresh_every=0)


def test_the_paper_curriculum_speaks_the_same_interface():
    from tentarl.training import CurriculumConfig

    cur = make_curriculum(CurriculumConfig(stages=["t0s", "t1s"], stage_frames=10))
    assert isinstance(cur, Curriculum)
    assert cur.worlds(num_envs=3) == ["t0s"] * 3
    cur.record(frames=10, successes=[])
    assert cur.should_advance()
    cur.advance()
    assert cur.worlds(num_envs=2) == ["t1s", "t1s"] and cur.stage == 1


def test_a_ppo_run_on_the_world_distribution_draws_fresh_worlds_and_resumes(tmp_path):
    import csv

    from tentarl.training import PPOTrainer, load_config

    overrides = ["recipe=laser_fc", "ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8",
                 "ppo.epochs=1", "progress=false", "curriculum=worlds", "curriculum.worlds.refresh_every=1",
                 "curriculum.worlds.families=[corridor,crowd]", "total_frames=48", "env.max_steps=20"]
    trainer = PPOTrainer(load_config(overrides), output_dir=tmp_path)
    drawn = []
    make = trainer.make_collector

    def spy(map_name):
        collector = make(map_name)
        drawn.append([m.name for m in collector.env.base_env.maps])
        return collector

    trainer.make_collector = spy
    summary = trainer.run()
    assert summary["frames"] == 48 and summary["stage"] == 2  # draws 0, 1, 2
    assert len(drawn) == 3 and all(len(d) == 2 for d in drawn)
    assert len({tuple(d) for d in drawn}) == 3  # fresh worlds at every draw
    assert all(parse_world_name(n).family in ("corridor", "crowd") for d in drawn for n in d)
    rows = list(csv.DictReader(open(tmp_path / "log.csv")))
    assert [r["map"] for r in rows] == ["worlds@0.00"] * 3
    assert [float(r["level"]) for r in rows] == [trainer.curriculum.level] * 3 == [0.0] * 3  # the one level, logged
    # the per-family success windows: a column each, and the episodes go to their world's family
    assert {"success_window_corridor", "success_window_crowd"} <= set(rows[0])
    assert set(summary["success_window_by_family"]) == {"corridor", "crowd"}
    last = [parse_world_name(n).family for n in drawn[-1]]
    assert trainer._world_families == last
    from tensordict import TensorDict

    done = torch.zeros(2, 8, 1, dtype=torch.bool)
    done[1, 3] = done[0, 6] = done[1, 7] = True
    assert trainer._episode_families(TensorDict({"next": {"done": done}}, batch_size=[2, 8])) == [last[0], last[1], last[1]]
    assert trainer._episode_families(TensorDict({"next": {"done": done[:1]}}, batch_size=[1, 8])) is None
    resumed = PPOTrainer(load_config([*overrides, "total_frames=64"]), output_dir=tmp_path)
    assert resumed.resumed and resumed.curriculum.stage == 2 and resumed.frames == 48
    assert resumed.curriculum.should_advance()  # the next draw comes first


def test_a_ppo_run_with_per_family_levels_hands_each_episode_to_its_family(tmp_path):
    import csv

    from tentarl.training import PPOTrainer, load_config

    overrides = ["recipe=laser_fc", "ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8",
                 "ppo.epochs=1", "progress=false", "curriculum=worlds", "curriculum.worlds.families=[corridor,crowd]",
                 "curriculum.worlds.per_family=true", "curriculum.worlds.window=1", "total_frames=32",
                 "env.max_steps=4"]
    trainer = PPOTrainer(load_config(overrides), output_dir=tmp_path)
    summary = trainer.run()
    decided = [h for h in trainer.curriculum.history if "family" in h]
    assert len(decided) == trainer.curriculum.episodes >= 4  # window 1: one decision per episode, by its family
    assert {h["family"] for h in decided} <= {"corridor", "crowd"}
    assert set(summary["level_by_family"]) == {"corridor", "crowd"}
    rows = list(csv.DictReader(open(tmp_path / "log.csv")))
    assert {"level_corridor", "level_crowd", "success_window_corridor"} <= set(rows[0])
    assert "level" not in rows[0]  # a level per family: no shared one


def test_paper_style_stages_take_generated_world_names_and_name_bad_ones():
    from tentarl.training.config import CurriculumConfig

    assert CurriculumConfig(stages=["t0s", "corridor/17@0.2"]).stages == ("t0s", "corridor/17@0.2")
    with pytest.raises(ValueError, match="curriculum.stages: world 'maze/1': unknown family 'maze'"):
        CurriculumConfig(stages=["maze/1"])
    with pytest.raises(ValueError, match="curriculum.stages: unknown map 't9x'"):
        CurriculumConfig(stages=["t9x"])
