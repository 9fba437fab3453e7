"""The one schema of every setting: structured configs in hydra's ConfigStore.

The config dataclasses (:class:`~tentarl.training.TrainConfig` and its parts,
:class:`~tentarl.evaluation.EvalConfig`, :class:`~tentarl.envs.EnvConfig`, the planner configs)
hold the defaults, and :func:`register_configs` stores them in hydra's ConfigStore: the
schemas ``train_schema`` and ``eval_schema``, and for each config group the option that *is*
the defaults (``ppo=paper``, ``curriculum=paper``, ``observation=tentabot_flat``, ``model=fc``,
``planner=<name>``). The YAML files under ``configs/`` (``pkg://tentarl.configs``) hold only the
alternatives. Merging them into the schema is what checks types and unknown keys (OmegaConf);
``OmegaConf.to_object`` then builds the dataclasses, whose ``__post_init__`` checks ranges.

Examples:
    >>> from tentarl.config import compose, to_dataclass
    >>> cfg = to_dataclass(compose("train", ["recipe=laser_fc", "ppo=fast", "seed=2"]))
    >>> cfg.recipe_name, cfg.ppo.name, cfg.ppo.num_envs, cfg.seed
    ('laser_fc', 'fast', 32, 2)
    >>> compose("train", ["ppo.lrr=0.1"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tentarl.config.ConfigError: bad override in ['ppo.lrr=0.1']: Could not override 'ppo.lrr'. ... Key 'lrr' not in 'PPOConfig' (full key: ppo.lrr)
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

__all__ = [
    "ConfigError",
    "DEFAULT_THREADS",
    "register_configs",
    "compose",
    "to_dataclass",
    "to_plain",
    "from_plain",
    "load_yaml",
    "group_options",
    "replace",
    "is_yaml_path",
    "stored_path",
]

#: torch threads per process of the CLIs (1 is fastest on a few shared cores); ``None``: torch's default
DEFAULT_THREADS: int | None = 1

C = TypeVar("C")


class ConfigError(ValueError):
    """A bad config value, key, type or group option (the message names it)."""


_registered = False


def register_configs() -> None:
    """Stores the schemas and the default group options in hydra's ConfigStore (idempotent).

    Examples:
        >>> from hydra.core.config_store import ConfigStore
        >>> from tentarl.config import register_configs
        >>> register_configs()
        >>> sorted(ConfigStore.instance().list("ppo"))
        ['paper.yaml']
    """
    global _registered
    if _registered:
        return
    from hydra.core.config_store import ConfigStore

    from tentarl.evaluation.config import EvalConfig
    from tentarl.export import ExportConfig
    from tentarl.models import ModelConfig
    from tentarl.planners import PLANNERS
    from tentarl.training.config import CurriculumConfig, PPOConfig, TrainConfig
    from tentarl.transforms import ObservationConfig

    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="eval_schema", node=EvalConfig)
    cs.store(name="export_schema", node=ExportConfig)
    cs.store(group="ppo", name="paper", node=PPOConfig)
    cs.store(group="curriculum", name="paper", node=CurriculumConfig)
    cs.store(group="observation", name="tentabot_flat", node=ObservationConfig)
    cs.store(group="model", name="fc", node=ModelConfig)
    for name, (cls, _) in PLANNERS.items():
        cs.store(group="planner", name=name, node=cls)
    from omegaconf import OmegaConf

    # the --help texts list the groups of their own command (every folder of configs/ is a
    # group on hydra's search path, so hydra's $APP_CONFIG_GROUPS lists those of all commands)
    OmegaConf.register_new_resolver("tentarl_groups", _group_lines, replace=True)
    _registered = True


def _group_lines(*groups: str) -> str:
    """``"group: option, option"`` lines for ``--help`` (the OmegaConf resolver ``tentarl_groups``).

    Examples:
        >>> from tentarl.config import _group_lines
        >>> _group_lines("ppo")
        'ppo: fast, gpu, paper'
    """
    return "\n".join(f"{g}: {', '.join(group_options(g))}" for g in groups)


def _message(err: BaseException) -> str:
    """OmegaConf's message in one line: what is wrong and the full key."""
    text = str(err).strip()
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    main = [ln for ln in lines if not ln.startswith(("full_key:", "object_type=", "reference_type="))]
    key = getattr(err, "full_key", None)
    out = " ".join(main) if main else type(err).__name__
    out = out.split(" Config search path:")[0]
    return f"{out} (full key: {key})" if key else out


def compose(primary: str, overrides: Sequence[str] = ()) -> Any:
    """Composes the packaged config ``primary`` (``"train"`` or ``"eval"``) with ``overrides``.

    This is what the ``@hydra.main`` CLIs do, for use from Python and tests.

    Raises:
        ConfigError: for an unknown group option, key or a value of the wrong type, naming it.

    Examples:
        >>> from tentarl.config import compose
        >>> compose("train", ["seed=3"]).seed
        3
        >>> compose("train", ["ppo=turbo"])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: bad override in ['ppo=turbo']: In 'recipe/tentabot_fc': Could not find 'ppo/turbo' ...
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    register_configs()
    overrides = list(overrides)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module("tentarl.configs", version_base="1.3"):
            return hydra_compose(primary, overrides=overrides)
    except HydraException as err:
        cause = err.__cause__
        text = _message(err)
        if cause is not None and _message(cause) not in text:
            text = f"{text} {_message(cause)}"
        raise ConfigError(f"bad override in {overrides}: {text}") from None
    finally:
        GlobalHydra.instance().clear()


def to_dataclass(cfg: Any, *, where: str = "") -> Any:
    """``OmegaConf.to_object`` of a composed config, range errors raised as :class:`ConfigError`.

    Examples:
        >>> from tentarl.config import compose, to_dataclass
        >>> to_dataclass(compose("train", ["total_frames=-5"]))
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: total_frames must be a positive int (or null for the curriculum's total), got -5
    """
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    prefix = f"{where}: " if where else ""
    try:
        return OmegaConf.to_object(cfg)
    except OmegaConfBaseException as err:
        cause = err.__cause__ if isinstance(err.__cause__, ValueError) else None
        raise ConfigError(prefix + (str(cause) if cause is not None else _message(err))) from None
    except ValueError as err:
        raise ConfigError(prefix + str(err)) from None


def to_plain(obj: Any) -> Any:
    """A config dataclass as plain data (dicts, lists, numbers, strings): YAML- and weights_only-safe.

    Examples:
        >>> from tentarl.config import to_plain
        >>> from tentarl.models import ModelConfig
        >>> to_plain(ModelConfig())["hidden"]
        [400, 300]
    """
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.structured(obj), resolve=True)


def from_plain(cls: type[C], data: Any, *, where: str) -> C:
    """Builds the config dataclass ``cls`` from a mapping through its schema (unknown keys fail).

    Args:
        cls: the dataclass.
        data: a mapping (a YAML file's content, a checkpoint's stored config).
        where: names the source in errors (a file, ``"checkpoint x.pt: config"``).

    Raises:
        ConfigError: naming ``where`` and the key.

    Examples:
        >>> from tentarl.config import from_plain
        >>> from tentarl.envs import EnvConfig
        >>> from_plain(EnvConfig, {"max_steps": 100}, where="x.yaml").max_steps
        100
        >>> from_plain(EnvConfig, {"max_step": 100}, where="x.yaml")
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: x.yaml: Key 'max_step' not in 'EnvConfig' (full key: max_step)
        >>> from_plain(EnvConfig, None, where="empty.yaml")
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: empty.yaml: expected a mapping, got NoneType
    """
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    try:
        merged = OmegaConf.merge(_writable(OmegaConf.structured(cls)), dict(data))
    except OmegaConfBaseException as err:
        raise ConfigError(f"{where}: {_message(err)}") from None
    return to_dataclass(merged, where=where)


def _writable(node: Any) -> Any:
    """Clears the read-only flag that frozen dataclasses set (they are still built frozen)."""
    from omegaconf import DictConfig, OmegaConf

    OmegaConf.set_readonly(node, None)
    if isinstance(node, DictConfig):
        for key in node.keys():
            child = node._get_node(key)
            if isinstance(child, DictConfig):
                _writable(child)
    return node


def load_yaml(cls: type[C], path: str | Path) -> C:
    """Reads a YAML file (safely: no code runs) into the config dataclass ``cls``.

    Raises:
        ConfigError: for a missing file, invalid YAML, an unknown key or a bad value, naming the file.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.config import load_yaml
        >>> from tentarl.envs import EnvConfig
        >>> p = os.path.join(tempfile.mkdtemp(), "env.yaml")
        >>> _ = open(p, "w").write("max_steps: 300\\n")
        >>> load_yaml(EnvConfig, p).max_steps
        300
    """
    return from_plain(cls, read_yaml(path), where=str(path))


def read_yaml(path: str | Path) -> Any:
    """The plain data of a YAML file, read safely (no code runs).

    Raises:
        ConfigError: for a missing file or invalid YAML, naming the file.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.config import read_yaml
        >>> p = os.path.join(tempfile.mkdtemp(), "x.yaml")
        >>> _ = open(p, "w").write("a: {b: 1}\\n")
        >>> read_yaml(p)
        {'a': {'b': 1}}
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from None


#: the file suffixes that make a config value a YAML path rather than a shipped name
YAML_SUFFIXES: tuple[str, ...] = (".yaml", ".yml")


def is_yaml_path(value: str | os.PathLike) -> bool:
    """Whether a config value (a map, robot, suite or env reference) names a YAML file.

    A value ending in ``.yaml`` or ``.yml`` is a file path; anything else is a shipped name
    (``m1``, ``turtlebot3``) or, for maps, a generated world's name (``corridor/17``).

    Examples:
        >>> from tentarl.config import is_yaml_path
        >>> is_yaml_path("maps/my_room.yaml"), is_yaml_path("m1"), is_yaml_path("corridor/17")
        (True, False, False)
    """
    return str(value).endswith(YAML_SUFFIXES)


def stored_path(value: str) -> str:
    """A config reference as a run folder keeps it: a YAML path made absolute, a name as given.

    A run stores its config and resumes (or is evaluated) from whatever working directory the
    user is in then; a relative YAML path would name another file, or none, from there.

    Examples:
        >>> import os
        >>> from tentarl.config import stored_path
        >>> stored_path("t2d"), stored_path("a/room.yaml") == os.path.join(os.getcwd(), "a", "room.yaml")
        ('t2d', True)
    """
    return os.path.abspath(value) if is_yaml_path(value) else value


def group_options(group: str) -> list[str]:
    """The options of a config group: the packaged YAML files and the ConfigStore entries.

    Examples:
        >>> from tentarl.config import group_options
        >>> {"paper", "fast"} <= set(group_options("ppo")), "tentabot_fc" in group_options("recipe")
        (True, True)
    """
    from hydra.core.config_store import ConfigStore

    register_configs()
    names = {n.removesuffix(".yaml") for n in ConfigStore.instance().list(group)} if _in_store(group) else set()
    root = importlib.resources.files("tentarl.configs") / group
    if root.is_dir():
        names |= {p.name[:-5] for p in root.iterdir() if p.name.endswith(".yaml")}
    return sorted(names)


def _in_store(group: str) -> bool:
    from hydra.core.config_store import ConfigStore

    try:
        ConfigStore.instance().list(group)
    except OSError:
        return False
    return True


def replace(config: C, **changes: Any) -> C:
    """A validated copy of a config dataclass with some fields changed (unknown names fail).

    Examples:
        >>> from tentarl.config import replace
        >>> from tentarl.envs import EnvConfig
        >>> replace(EnvConfig(), max_steps=10).max_steps
        10
        >>> replace(EnvConfig(), max_step=10)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: EnvConfig has no option(s) ['max_step']; known: [...]
    """
    names = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ConfigError(f"{type(config).__name__} has no option(s) {unknown}; known: {sorted(names)}")
    try:
        return dataclasses.replace(config, **changes)
    except ValueError as err:
        raise ConfigError(str(err)) from None
