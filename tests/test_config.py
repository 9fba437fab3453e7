"""Structured configs, the hydra CLIs, the one policy-env builder and PolicySpec checkpoints (issue 9)."""

from __future__ import annotations

import dataclasses
import importlib.resources
import os
import pickle

import pytest
import torch
import yaml

from tentarl.config import DEFAULT_THREADS, ConfigError, from_plain, replace
from tentarl.envs import EnvConfig, make_env
from tentarl.evaluation import EvalConfig
from tentarl.evaluation.cli import evaluate
from tentarl.models import ModelConfig, PolicySpec
from tentarl.training import CurriculumConfig, PPOConfig, TrainConfig, load_config, load_checkpoint, train
from tentarl.training.config import list_recipes
from tentarl.training.cli import export as export_cli
from tentarl.training.cli import train as train_cli
from tentarl.training.pretrained import list_pretrained
from tentarl.transforms import ObservationConfig

TINY = ["recipe=laser_fc", "ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8", "ppo.epochs=1",
        "progress=false", "total_frames=16"]


# ------------------------------------------------------------------------------ one schema
@pytest.mark.parametrize(("group", "schema"), [("ppo", PPOConfig), ("curriculum", CurriculumConfig),
                                               ("observation", ObservationConfig), ("model", ModelConfig)])
def test_yaml_options_hold_only_alternatives(group, schema):
    """Every value in a group's YAML option differs from the dataclass default (no copies)."""
    defaults = from_plain(schema, {}, where=group)
    root = importlib.resources.files("tentarl.configs") / group
    files = [p for p in root.iterdir() if p.name.endswith(".yaml")]
    assert files
    for path in files:
        data = yaml.safe_load(path.read_text())
        assert data, f"{group}/{path.name} is empty"
        option = from_plain(schema, data, where=path.name)  # and it fits the schema
        for key, value in data.items():
            assert getattr(option, key) != getattr(defaults, key), f"{group}/{path.name}: {key} repeats the default"


def test_no_yaml_copy_of_the_defaults():
    root = importlib.resources.files("tentarl.configs")
    for gone in ("env/default.yaml", "train/default.yaml", "ppo/paper.yaml", "curriculum/paper.yaml",
                 "observation/tentabot_flat.yaml", "model/fc.yaml", "planner/dwa.yaml"):
        assert not (root / gone).is_file(), gone
    # the defaults are still options (from the ConfigStore)
    cfg = load_config(["ppo=paper", "curriculum=paper", "observation=tentabot_flat", "model=fc"])
    assert cfg.ppo == PPOConfig() and cfg.curriculum == CurriculumConfig() and cfg.model == ModelConfig()
    assert TrainConfig().threads == EvalConfig().threads == DEFAULT_THREADS


@pytest.mark.parametrize(("overrides", "match"), [
    (["seed=abc"], r"'abc'.*Integer.*full key: seed"),
    (["ppo.lrr=0.1"], r"'lrr' not in 'PPOConfig'"),
    (["env.max_stepz=3"], r"'max_stepz' not in 'EnvConfig'"),
    (["model.hidden=[a]"], r"model.hidden"),
    (["env.max_steps=0"], r"env.max_steps must be a positive int"),
    (["ppo=turbo"], r"ppo/turbo"),
    (["recipe=nope"], r"recipe/nope"),
    (["robot=r2d2"], r"robot: unknown robot 'r2d2'; shipped: \[.*'turtlebot3', 'turtlebot3_reverse'\]"),
    (["protocol=nope"], r"protocol/nope.*Available options in 'protocol': " + " ".join(
        sorted(p.name[:-len(".yaml")] for p in importlib.resources.files("tentarl.configs").joinpath("protocol").iterdir()
               if p.name.endswith(".yaml")))),
])
def test_type_key_and_range_errors_name_the_value(overrides, match):
    with pytest.raises(ConfigError, match=match):
        load_config(overrides)


def test_stored_configs_load_through_the_schema():
    cfg = load_config(["recipe=tentabot_2dcnn_fc", "ppo=fast", "env.max_steps=300"])
    assert from_plain(TrainConfig, cfg.to_dict(), where="x") == cfg
    with pytest.raises(ConfigError, match=r"ckpt: Key 'speed' not in 'EnvConfig'"):
        from_plain(TrainConfig, {"env": {"speed": 1}}, where="ckpt")
    with pytest.raises(ConfigError, match="empty.yaml: expected a mapping, got NoneType"):
        from_plain(EnvConfig, None, where="empty.yaml")


# ------------------------------------------------------------------------------ protocols
@pytest.mark.parametrize("recipe", list_recipes())
def test_protocol_worlds_is_the_equal_budget_command(recipe):
    """``protocol=worlds`` is exactly the command the generalization results were trained with."""
    explicit = ["ppo=fast", "curriculum=worlds", "observation.subgoal=2.5", "total_frames=2000000"]
    assert load_config([f"recipe={recipe}", "protocol=worlds"]) == load_config(
        [f"recipe={recipe}", *explicit, "protocol_name=worlds"])
    assert load_config([f"recipe={recipe}"]).total_frames is None  # no protocol: the recipe alone


def test_protocol_worlds_social_changes_only_the_walkers_the_reward_and_the_maps():
    worlds = load_config(["recipe=tentabot_fc", "protocol=worlds"])
    social = load_config(["recipe=tentabot_fc", "protocol=worlds_social"])
    assert social.env.pedestrians_react_to_robot and social.env.pedestrians_react_probability == 0.5
    assert social.env.personal_space_weight > 0 and tuple(social.curriculum.worlds.maps) == ("t2d",)
    undo_env = dict(pedestrians_react_to_robot=False, pedestrians_react_probability=1.0,
                    personal_space_weight=0.0, personal_space_distance=worlds.env.personal_space_distance)
    assert social.env.replace(**undo_env) == worlds.env
    assert replace(social.curriculum.worlds, maps=()) == worlds.curriculum.worlds
    assert (social.ppo, social.observation, social.model, social.total_frames) == (
        worlds.ppo, worlds.observation, worlds.model, worlds.total_frames)
    # each protocol has its own default run folder, apart from the PPO set's
    assert (worlds.run_dir, social.run_dir, load_config(["recipe=tentabot_fc", "ppo=fast"]).run_dir) == (
        "runs/tentabot_fc-worlds-seed0", "runs/tentabot_fc-worlds_social-seed0", "runs/tentabot_fc-fast-seed0")
    # a later override still wins over the protocol
    assert load_config(["recipe=tentabot_fc", "protocol=worlds_social", "env.personal_space_weight=0.3"]
                       ).env.personal_space_weight == 0.3


def test_protocol_worlds_patrol_only_adds_the_patrol_family():
    """``protocol=worlds_patrol`` is the command its run was trained with (the eighth family added)."""
    from tentarl.sim.worlds import FAMILIES

    worlds = load_config(["recipe=tentabot_fc", "protocol=worlds"])
    patrol = load_config(["recipe=tentabot_fc", "protocol=worlds_patrol"])
    assert patrol.curriculum.worlds.families == (*worlds.curriculum.worlds.families, "patrol")
    assert set(patrol.curriculum.worlds.families) == set(FAMILIES)
    assert patrol == load_config(["recipe=tentabot_fc", "protocol=worlds", "protocol_name=worlds_patrol",
                                  "curriculum.worlds.families=[clutter,corridor,rooms,office,dead_end,crowd,museum,patrol]"])
    assert patrol.run_dir == "runs/tentabot_fc-worlds_patrol-seed0"


def test_protocol_worlds_patrol_levels_only_adds_a_level_per_family():
    patrol = load_config(["recipe=tentabot_fc", "protocol=worlds_patrol"])
    levels = load_config(["recipe=tentabot_fc", "protocol=worlds_patrol_levels"])
    assert levels.curriculum.worlds.per_family and levels.curriculum.worlds.window == 50
    assert levels == load_config(["recipe=tentabot_fc", "protocol=worlds_patrol", "protocol_name=worlds_patrol_levels",
                                  "curriculum.worlds.per_family=true", "curriculum.worlds.window=50"])
    assert patrol.curriculum.worlds.per_family is False


def test_protocol_worlds_patrol_uniform_draws_every_difficulty_from_the_first_frame():
    import random

    from tentarl.training.curriculum import WorldCurriculum

    uniform = load_config(["recipe=tentabot_fc", "protocol=worlds_patrol_uniform"])
    assert uniform == load_config(["recipe=tentabot_fc", "protocol=worlds_patrol", "protocol_name=worlds_patrol_uniform",
                                   "curriculum.worlds.start_difficulty=1.0", "curriculum.worlds.spread=1.0",
                                   "curriculum.worlds.lower_at=null"])
    cur = WorldCurriculum(uniform.curriculum.worlds)
    names = cur.worlds(num_envs=400, rng=random.Random(0))
    difficulties = [float(n.rsplit("@", 1)[1]) for n in names]
    assert min(difficulties) < 0.05 and max(difficulties) > 0.95
    cur.record(frames=1, successes=[False] * uniform.curriculum.worlds.window)  # a failed window lowers nothing
    assert cur.level == 1.0


def test_protocol_worlds_patrol_surround_adds_the_sectors_to_the_observation():
    surround = load_config(["recipe=tentabot_fc", "protocol=worlds_patrol_surround"])
    assert surround == load_config(["recipe=tentabot_fc", "protocol=worlds_patrol",
                                    "protocol_name=worlds_patrol_surround", "observation.surround_sectors=16"])
    assert surround.observation.vector_keys[-1] == "surround"
    # a recipe other than tentabot_fc keeps its own observation and gains the sectors
    laser = load_config(["recipe=laser_1dcnn_fc", "protocol=worlds_patrol_surround"])
    assert laser.observation.kind == "laser" and laser.observation.surround_sectors == 16


def test_protocol_worlds_patrol_surround_space_adds_the_personal_space_term():
    space = load_config(["recipe=tentabot_fc", "protocol=worlds_patrol_surround_space"])
    assert space == load_config(["recipe=tentabot_fc", "protocol=worlds_patrol_surround",
                                 "protocol_name=worlds_patrol_surround_space", "env.personal_space_weight=0.1",
                                 "env.personal_space_distance=1.2"])
    # the same term as worlds_social's
    social = load_config(["recipe=tentabot_fc", "protocol=worlds_social"]).env
    assert (space.env.personal_space_weight, space.env.personal_space_distance) == (
        social.personal_space_weight, social.personal_space_distance)


def test_protocol_worlds_patrol_surround_caution_charges_a_failure_more_than_a_timeout():
    caution = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_caution"])
    surround = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround"])
    assert caution == dataclasses.replace(surround, protocol_name="worlds_patrol_surround_caution",
                                          env=surround.env.replace(failure_reward=-15.0))
    # the timeout keeps the paper's reward, so a failure now costs more than running out of time
    assert caution.env.timeout_reward == surround.env.timeout_reward == -5.0
    assert caution.env.failure_reward == 3 * surround.env.failure_reward


def test_protocol_worlds_patrol_surround_reverse_drives_the_reversing_turtlebot():
    rev = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround_reverse"])
    surround = load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround"])
    assert rev.robot == "turtlebot3_reverse" and surround.robot == "turtlebot3"
    assert rev == dataclasses.replace(surround, protocol_name="worlds_patrol_surround_reverse",
                                      robot="turtlebot3_reverse")
    # the robot is a plain key on the command line too (its YAMLs live in configs/robots, no group)
    assert load_config(["recipe=tentabot_1dcnn_fc", "protocol=worlds_patrol_surround",
                        "protocol_name=worlds_patrol_surround_reverse", "robot=turtlebot3_reverse"]) == rev


def test_a_robot_yaml_path_is_kept_absolute(tmp_path, monkeypatch):
    (tmp_path / "mine.yaml").write_text("base: turtlebot3\nname: mine\n")
    monkeypatch.chdir(tmp_path)
    cfg = load_config(["recipe=tentabot_fc", "robot=mine.yaml"])
    assert cfg.robot == str(tmp_path / "mine.yaml")
    monkeypatch.chdir(os.path.dirname(__file__))  # the run folder's value still finds it from elsewhere
    assert load_config(["recipe=tentabot_fc", f"robot={cfg.robot}"]) == cfg


def test_a_training_map_yaml_path_is_kept_absolute(tmp_path, monkeypatch):
    from tentarl.sim.maps import load_map, save_map

    save_map(load_map("t2d"), tmp_path / "my_t2d.yaml")
    monkeypatch.chdir(tmp_path)
    cfg = load_config(["recipe=tentabot_fc", "protocol=worlds", "curriculum.worlds.maps=[my_t2d.yaml,t1d]"])
    assert cfg.curriculum.worlds.maps == (str(tmp_path / "my_t2d.yaml"), "t1d")  # a shipped name stays a name
    monkeypatch.chdir(os.path.dirname(__file__))  # the stored value still names the file from elsewhere
    maps = ",".join(cfg.curriculum.worlds.maps)
    assert load_config(["recipe=tentabot_fc", "protocol=worlds", f"curriculum.worlds.maps=[{maps}]"]) == cfg


# ------------------------------------------------------------------------------ run folders
def test_run_folder_is_distinct_per_ppo_set(tmp_path, monkeypatch):
    assert load_config(["recipe=laser_fc"]).run_dir == os.path.join("runs", "laser_fc-paper-seed0")
    assert load_config(["recipe=laser_fc", "ppo=fast", "seed=2"]).run_dir == os.path.join("runs", "laser_fc-fast-seed2")
    monkeypatch.chdir(tmp_path)
    summary = train(load_config(TINY))
    assert summary["output_dir"] == os.path.join("runs", "laser_fc-paper-seed0")
    # another PPO set with the same recipe and seed does not resume that run
    fast = load_config([*TINY, "ppo.name=fast"])
    assert not train(fast)["resumed"]
    assert sorted(os.listdir("runs")) == ["laser_fc-fast-seed0", "laser_fc-paper-seed0"]


# ------------------------------------------------------------------------------ the CLIs
def test_cfg_job_prints_the_resolved_config_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert train_cli(["recipe=laser_fc", "ppo=fast", "--cfg", "job"]) is None
    out = yaml.safe_load(capsys.readouterr().out)
    assert out["recipe_name"] == "laser_fc" and out["ppo"]["name"] == "fast" and out["ppo"]["num_envs"] == 32
    assert train_cli(["--help"]) is None
    text = capsys.readouterr().out.split("Defaults of this command line")[0]  # above the config dump
    assert "tentarl-train" in text
    # its own groups with their options, the robots as a key, and not the other commands' groups
    lines = {ln.split(":")[0]: ln for ln in text.splitlines() if ":" in ln}
    assert "worlds_patrol_surround" in lines["protocol"] and "tentabot_1dcnn_fc" in lines["recipe"]
    assert "turtlebot3_reverse" in lines["robots"]
    assert not {"map", "suite", "planner"} & set(lines)
    assert os.listdir(tmp_path) == []  # no outputs/ or .hydra/ folders


def test_multirun_sweeps_seeds(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    train_cli(["-m", "seed=0,1", *TINY])
    assert sorted(os.listdir(tmp_path)) == ["runs"]
    assert sorted(os.listdir(tmp_path / "runs")) == ["laser_fc-paper-seed0", "laser_fc-paper-seed1", "multirun.yaml"]


@pytest.mark.parametrize("args", [["seed=abc"], ["ppo.lrr=1"], ["recipe=nope"], ["total_frames=-3"],
                                  ["recipe=tentabot_fc", "observation=tentabot_image"]])
def test_bad_train_input_exits_2(args, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        train_cli(args)
    assert info.value.code == 2
    assert "tentarl-train: error" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_eval_planner_group_follows_the_policy(capsys):
    assert evaluate(["policy=teb", "planner.iterations=3", "--cfg", "job"]) is None
    assert yaml.safe_load(capsys.readouterr().out)["planner"]["iterations"] == 3
    for args in (["policy=teb", "planner.iteratons=3"], ["policy=teb", "planner=dwa"], ["episodes=0"]):
        with pytest.raises(SystemExit) as info:
            evaluate(args)
        assert info.value.code == 2


# ------------------------------------------------------------------------------ safe checkpoints
class _RunsCode:
    """Unpickling this would create the file ``marker`` (a stand-in for arbitrary code)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_checkpoint_that_runs_code_is_refused(tmp_path, capsys):
    marker = tmp_path / "code-ran"
    evil = tmp_path / "run" / "checkpoint.pt"
    evil.parent.mkdir()
    with open(evil, "wb") as f:
        pickle.dump({"policy": _RunsCode(str(marker)), "policy_spec": {}}, f)
    torch.save({"policy": _RunsCode(str(marker))}, tmp_path / "evil_torch.pt")
    marker.unlink(missing_ok=True)  # torch.save pickles; nothing was unpickled yet
    for run in (lambda: evaluate([f"policy={evil.parent}", "maps=[t0s]", "episodes=1"]),
                lambda: export_cli([str(evil)]),
                lambda: export_cli([str(tmp_path / "evil_torch.pt")]),
                lambda: train_cli([*TINY, f"output_dir={evil.parent}"])):
        with pytest.raises(SystemExit) as info:
            run()
        assert info.value.code == 2
        assert "weights_only=True" in capsys.readouterr().err
    assert not marker.exists()


# ------------------------------------------------------------------------------ one policy env
def test_make_env_recipe_decides_the_sensors():
    laser = make_env(map="t0s", num_envs=2, seed=0, recipe="laser_fc")
    assert laser.base_env.config.use_depth_camera is False
    assert laser.observation_spec["observation"].shape == (2, 450)
    assert {"is_init", "episode_reward", "target", "previous_action"} <= set(laser.reset().keys())
    tentabot = make_env(map="t0s", num_envs=1, seed=0, recipe=load_config(["recipe=tentabot_1dcnn_fc"]))
    assert tentabot.base_env.config.use_depth_camera is True
    assert tentabot.observation_spec["observation"].shape == (1, 5, 105)
    with pytest.raises(ValueError, match="use_depth_camera=True contradicts recipe 'laser_fc'"):
        make_env(map="t0s", recipe="laser_fc", use_depth_camera=True)
    with pytest.raises(ValueError, match="robot='stretch' but recipe 'laser_fc' drives 'turtlebot3'"):
        make_env(map="t0s", robot="stretch", recipe="laser_fc")
    with pytest.raises(ValueError, match="unknown recipe 'nope'"):
        make_env(map="t0s", recipe="nope")
    assert type(make_env(map="t0s")).__name__ == "NavigationEnv"


# ------------------------------------------------------------------------------ PolicySpec
def test_checkpoint_carries_the_policy_spec_and_eval_and_export_agree(tmp_path):
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.export import load_policy

    train(load_config([*TINY, "recipe=tentabot_1dcnn_fc"]), output_dir=tmp_path)
    state = load_checkpoint(tmp_path)  # weights_only=True
    spec = PolicySpec.from_plain(state["policy_spec"])
    assert spec.recipe == "tentabot_1dcnn_fc" and spec.input_shapes["observation"] == [5, 105]
    assert spec.num_actions == 105 and spec.model.kind == "conv1d"
    source = resolve_policy(str(tmp_path))
    env = source.make_env("t0s", num_envs=3, seed=1)
    td = env.reset()
    actor = source.make_policy(env)
    deployed, _ = load_policy(tmp_path)
    with torch.no_grad():
        logits = actor(td.clone())["logits"]
        action, exported = deployed(td["observation"], td["target"], td["previous_action"])
    assert torch.equal(logits, exported) and torch.equal(action, logits.argmax(-1))
    env.close()


@pytest.mark.parametrize("name", list_pretrained())
def test_shipped_policies_carry_a_policy_spec(name):
    from tentarl.export import resolve_checkpoint

    file, _ = resolve_checkpoint(f"pretrained:{name}")
    state = load_checkpoint(file)
    assert sorted(state) == ["config", "curriculum_history", "frames", "policy", "policy_spec"]
    spec = PolicySpec.from_plain(state["policy_spec"])
    assert name == spec.recipe or name.startswith(spec.recipe + "_")  # <recipe> or <recipe>_<variant>
    spec.make_policy_net().load_state_dict(state["policy"])  # the weights fit the spec's network


def test_export_of_a_shipped_policy_goes_outside_the_package(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    written = export_cli(["pretrained:laser_fc", "onnx=false"])
    assert written["torchscript"] == os.path.join("export", "laser_fc", "policy.pt")
    scripted = torch.jit.load(tmp_path / written["torchscript"])
    action, logits = scripted(torch.zeros(2, 450), torch.zeros(2, 2), torch.zeros(2, 2))
    assert action.shape == (2,) and logits.shape == (2, 105)
