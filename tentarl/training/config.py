"""Training configuration: the dataclasses that are the schema and the defaults of ``tentarl-train``.

:class:`TrainConfig` (registered as ``train_schema``, see :mod:`tentarl.config`) is the whole
run; a recipe (``configs/recipe/*.yaml``) composes one ``observation``, ``model``, ``ppo`` and
``curriculum`` option. The YAML options hold only what differs from these defaults. OmegaConf
checks types and keys when they are merged; ``__post_init__`` checks ranges, and a bad value
fails with a ``ValueError`` naming it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

from tentarl.config import DEFAULT_THREADS, compose, group_options, stored_path, to_dataclass, to_plain
from tentarl.envs.config import EnvConfig
from tentarl.models import ModelConfig
from tentarl.training.curriculum import WorldCurriculumConfig
from tentarl.transforms import ObservationConfig

__all__ = [
    "PPOConfig",
    "CurriculumConfig",
    "TrainConfig",
    "list_recipes",
    "compose_config",
    "load_config",
    "recipe_config",
    "frames_ndim",
    "check_compatible",
    "RESUME_MAY_CHANGE",
    "resume_conflicts",
]


def _check_int(prefix: str, name: str, value: int, minimum: int) -> None:
    if value < minimum:
        raise ValueError(f"{prefix}.{name} must be an int >= {minimum}, got {value!r}")


def _check_float(prefix: str, name: str, value: float, lo: float, hi: float, *, lo_open=False) -> None:
    if not ((value > lo if lo_open else value >= lo) and value <= hi):
        bound = "(" if lo_open else "["
        raise ValueError(f"{prefix}.{name} must be a number in {bound}{lo}, {hi}], got {value!r}")


@dataclass(kw_only=True)
class PPOConfig:
    """PPO hyper-parameters; the defaults are the authors' set (``ppo=paper``), ``configs/ppo/`` the others.

    ``name`` labels the set (the run folder is ``runs/<recipe>-<name>-seed<seed>``).
    ``frames_per_batch`` counts the frames of all worlds in one rollout; it must be a multiple
    of ``num_envs`` and of ``minibatch_size``. ``num_workers`` collector processes step
    ``num_envs / num_workers`` worlds each (a ``MultiSyncCollector`` when > 1).

    Examples:
        >>> from tentarl.training import PPOConfig
        >>> PPOConfig().minibatches_per_epoch
        20
        >>> PPOConfig(num_envs=3, frames_per_batch=1000)
        Traceback (most recent call last):
        ...
        ValueError: ppo.frames_per_batch (1000) must be a multiple of ppo.num_envs (3)
    """

    name: str = "paper"
    num_envs: int = 1
    frames_per_batch: int = 1000
    minibatch_size: int = 50
    epochs: int = 10
    lr: float = 2e-4
    anneal_lr: bool = False
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.001
    critic_coeff: float = 0.5
    max_grad_norm: float = 0.5
    normalize_advantage: bool = True
    num_workers: int = 1

    def __post_init__(self) -> None:
        for name in ("num_envs", "frames_per_batch", "minibatch_size", "epochs", "num_workers"):
            _check_int("ppo", name, getattr(self, name), 1)
        if self.frames_per_batch % self.num_envs:
            raise ValueError(
                f"ppo.frames_per_batch ({self.frames_per_batch}) must be a multiple of ppo.num_envs ({self.num_envs})"
            )
        if self.num_envs % self.num_workers:
            raise ValueError(f"ppo.num_envs ({self.num_envs}) must be a multiple of ppo.num_workers ({self.num_workers})")
        if self.frames_per_batch % self.minibatch_size:
            raise ValueError(
                f"ppo.frames_per_batch ({self.frames_per_batch}) must be a multiple of ppo.minibatch_size "
                f"({self.minibatch_size})"
            )
        _check_float("ppo", "lr", self.lr, 0.0, 1.0, lo_open=True)
        _check_float("ppo", "gamma", self.gamma, 0.0, 1.0)
        _check_float("ppo", "lmbda", self.lmbda, 0.0, 1.0)
        _check_float("ppo", "clip_epsilon", self.clip_epsilon, 0.0, 10.0, lo_open=True)
        _check_float("ppo", "entropy_coeff", self.entropy_coeff, 0.0, 10.0)
        _check_float("ppo", "critic_coeff", self.critic_coeff, 0.0, 100.0)
        _check_float("ppo", "max_grad_norm", self.max_grad_norm, 0.0, 1e9, lo_open=True)

    @property
    def minibatches_per_epoch(self) -> int:
        """``frames_per_batch / minibatch_size``."""
        return self.frames_per_batch // self.minibatch_size


@dataclass(kw_only=True)
class CurriculumConfig:
    """The stages (map names) and when to move on; the defaults are the paper's (``curriculum=paper``).

    A stage ends when its ``stage_frames`` are spent or, if ``success_threshold`` is set, as
    soon as the success rate over its last ``window`` episodes reaches the threshold (with at
    least ``window`` episodes seen in the stage). With ``worlds`` set (``curriculum=worlds``)
    the run trains on generated worlds instead
    (:class:`~tentarl.training.curriculum.WorldCurriculum`) and the stage fields are unused.

    Examples:
        >>> from tentarl.training import CurriculumConfig
        >>> CurriculumConfig().total_frames
        1000000
        >>> CurriculumConfig(stages=["t0s", "t9x"])
        Traceback (most recent call last):
        ...
        ValueError: curriculum.stages: unknown map 't9x'; known: ['m1', 'm2', 'm3', 'm4', 'm5', 't0d', 't0s', 't1d', 't1s', 't2d', 'testing_lvl_1', 'testing_lvl_10', 'testing_lvl_2', 'testing_lvl_3', 'testing_lvl_4', 'testing_lvl_5', 'testing_lvl_6', 'testing_lvl_7', 'testing_lvl_8', 'testing_lvl_9']
    """

    stages: tuple[str, ...] = ("t0s", "t1s", "t0d", "t1d", "t2d")
    stage_frames: int = 200_000
    success_threshold: float | None = None
    window: int = 100
    worlds: WorldCurriculumConfig | None = None

    def __post_init__(self) -> None:
        self.stages = tuple(self.stages)
        if not self.stages:
            raise ValueError("curriculum.stages: at least one map is needed")
        from tentarl.sim.maps import list_maps
        from tentarl.sim.worlds import is_world_name, parse_world_name

        known = list_maps()
        for name in self.stages:
            if is_world_name(name):
                try:
                    parse_world_name(name)
                except ValueError as err:
                    raise ValueError(f"curriculum.stages: {err}") from None
            elif name not in known:
                raise ValueError(f"curriculum.stages: unknown map {name!r}; known: {sorted(known)}")
        _check_int("curriculum", "stage_frames", self.stage_frames, 1)
        _check_int("curriculum", "window", self.window, 1)
        if self.success_threshold is not None:
            _check_float("curriculum", "success_threshold", self.success_threshold, 0.0, 1.0)

    @property
    def total_frames(self) -> int:
        """Frames of all stages at their full budget (the world curriculum's ``total_frames``)."""
        if self.worlds is not None:
            return self.worlds.total_frames
        return self.stage_frames * len(self.stages)


def list_recipes() -> list[str]:
    """Names of the shipped recipes (``configs/recipe/*.yaml``).

    Examples:
        >>> from tentarl.training import list_recipes
        >>> "tentabot_1dcnn_fc" in list_recipes(), len(list_recipes())
        (True, 7)
    """
    return group_options("recipe")


def frames_ndim(observation: ObservationConfig) -> int:
    """Dimensions of the per-world frames an observation config produces.

    Examples:
        >>> from tentarl.training.config import frames_ndim
        >>> from tentarl.transforms import ObservationConfig
        >>> frames_ndim(ObservationConfig(layout="image")), frames_ndim(ObservationConfig(kind="laser_rings", layout="channels"))
        (3, 3)
    """
    base = 1 if observation.kind in ("tentabot", "laser") else 3
    if observation.layout == "flat":
        return 1
    if observation.layout == "channels":
        return 2 if base == 1 else base
    return 3


def check_compatible(observation: ObservationConfig, model: ModelConfig, *, observation_name: str = "") -> None:
    """Fails with a message naming both when ``model`` cannot take ``observation``'s frames.

    Examples:
        >>> from tentarl.models import ModelConfig
        >>> from tentarl.training.config import check_compatible
        >>> from tentarl.transforms import ObservationConfig
        >>> check_compatible(ObservationConfig(layout="flat"),
        ...                  ModelConfig(kind="conv1d", channels=(32,), kernels=(2,), strides=(2,)))
        Traceback (most recent call last):
        ...
        ValueError: model 'conv1d' takes frames with 2 dimension(s), but observation kind='tentabot' layout='flat' gives 1-D frames; use a matching observation (e.g. layout='channels') or model
    """
    want = model.frame_ndim
    have = frames_ndim(observation)
    if want != have:
        hint = {1: "flat", 2: "channels", 3: "image"}[want]
        name = f" {observation_name!r}" if observation_name else ""
        raise ValueError(
            f"model {model.kind!r} takes frames with {want} dimension(s), but observation{name} "
            f"kind={observation.kind!r} layout={observation.layout!r} gives {have}-D frames; use a matching "
            f"observation (e.g. layout={hint!r}) or model"
        )


@dataclass(kw_only=True)
class TrainConfig:
    """Everything one training run needs (``train_schema``; the defaults are recipe ``tentabot_fc``).

    Args:
        recipe_name: the recipe (``configs/recipe``) the run was composed from.
        protocol_name: the training protocol (``configs/protocol``, e.g. ``worlds``) the run was
            composed with, if any; it names the default run folder instead of the PPO set.
        observation, model, ppo, curriculum: the recipe's parts.
        robot: robot config name (``configs/robots``) or a robot YAML path, kept absolute (so a
            run folder resumes and its checkpoint evaluates from any working directory).
        env: the navigation env's settings (``env.<field>=value`` on the command line).
        total_frames: frames of the run (``None``: the curriculum's total).
        seed: seed of the networks, the update and the collector's worlds.
        device: where the networks and the update run (``cpu`` / ``cuda[:i]``).
        env_device: where the environments run.
        backend: the env's physics backend: ``mujoco`` (MuJoCo C, CPU) or ``warp`` (MuJoCo Warp on
            ``env_device``; the ``warp`` extra).
        sync_free: (``warp`` only) no env step or reset waits for the device
            (:class:`tentarl.envs.NavigationEnv`'s ``sync_free``); ``None``: the backend's default,
            on when ``env_device`` is CUDA. ``true`` on ``env_device=cpu`` runs the CUDA code path on
            Warp's CPU device (tests, ``benchmarks/host_reads.py``).
        collector: ``single`` | ``multi`` | ``ray`` | ``auto`` (multi when ``ppo.num_workers > 1``);
            ``ray``: ``ppo.num_workers`` remote Ray workers (the ``ray`` extra).
        ray_address: with ``collector=ray``, the Ray cluster to join (``host:port``,
            ``ray://host:port`` or ``auto``); ``None``: start a local Ray instance.
        threads: torch threads per process (``None``: torch's default).
        update_threads: torch threads of the PPO update in the training process (``None``: every
            core, ``os.cpu_count()``): the collector's worker processes wait while it runs, so
            it can use the cores they step the worlds on (``benchmarks/bench_train.py``,
            tentabot_fc ``ppo=fast`` on 2 idle cores: 0.42 s -> 0.28 s per 2,048-frame update). On cores other programs share, use 1:
            OpenMP threads that wait for a descheduled sibling made some updates 10x slower.
        start_method: how the collector's worker processes start (``multiprocessing``):
            ``forkserver`` (forks them from a server that imported torch, torchrl and tentarl
            once: a fresh set of worlds costs about 7 s less of CPU than with ``spawn`` on the
            2-core machine), ``spawn`` or ``fork``. A run with a multi-process collector sets it
            for the whole program (``multiprocessing.set_start_method(..., force=True)``:
            importing torchrl has set ``spawn``).
        output_dir: run folder (``None``: :attr:`run_dir`'s default); an existing one resumes.
        log_interval: iterations between logged rows (``log.csv`` and the logger's).
        logger: the torchrl logger of the scalars besides ``log.csv``: ``tensorboard``, ``csv``,
            ``wandb`` (offline), ``mlflow`` (local store) or ``none``
            (:mod:`tentarl.training.logging`).
        checkpoint_interval: iterations between checkpoints (and one at the end).
        progress: progress bar on stderr.
        resume: resume from ``<output_dir>/checkpoint.pt`` when it exists (only
            :data:`RESUME_MAY_CHANGE` settings may differ from the checkpoint's); ``false``: start
            over, moving a previous run's files to ``<output_dir>/previous/<UTC time>/``.
        time_limit_minutes: stop (and checkpoint) after this much training time in this process.
        snapshot_every_frames: every time the run passes a multiple of this many frames, keep the
            policy as it is then in ``<output_dir>/snapshots/frames_<frames>.pt`` (a stripped
            checkpoint, as a shipped policy: ``tentarl-eval policy=<that file>``), so that one run
            gives the policy at several budgets; ``None``: none kept.

    Examples:
        >>> from tentarl.training import TrainConfig
        >>> cfg = TrainConfig(recipe_name="tentabot_fc")
        >>> cfg.frames, cfg.ppo.num_envs, cfg.run_dir
        (1000000, 1, 'runs/tentabot_fc-paper-seed0')
        >>> TrainConfig(total_frames=-5)
        Traceback (most recent call last):
        ...
        ValueError: total_frames must be a positive int (or null for the curriculum's total), got -5
    """

    recipe_name: str = "tentabot_fc"
    protocol_name: str | None = None
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    robot: str = "turtlebot3"
    env: EnvConfig = field(default_factory=EnvConfig)
    total_frames: int | None = None
    seed: int = 0
    device: str = "cpu"
    env_device: str = "cpu"
    backend: str = "mujoco"
    sync_free: bool | None = None
    collector: str = "auto"
    ray_address: str | None = None
    threads: int | None = DEFAULT_THREADS
    update_threads: int | None = None
    start_method: str = "forkserver"
    output_dir: str | None = None
    log_interval: int = 1
    logger: str = "tensorboard"
    checkpoint_interval: int = 10
    progress: bool = True
    resume: bool = True
    time_limit_minutes: float | None = None
    snapshot_every_frames: int | None = None

    def __post_init__(self) -> None:
        if self.time_limit_minutes is not None and not self.time_limit_minutes > 0:
            raise ValueError(f"time_limit_minutes must be > 0 (or null), got {self.time_limit_minutes!r}")
        if self.total_frames is not None and self.total_frames < 1:
            raise ValueError(
                f"total_frames must be a positive int (or null for the curriculum's total), got {self.total_frames!r}"
            )
        if self.seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {self.seed!r}")
        if self.collector not in ("auto", "single", "multi", "ray"):
            raise ValueError(f"collector must be 'auto', 'single', 'multi' or 'ray', got {self.collector!r}")
        if self.backend not in ("mujoco", "warp"):
            raise ValueError(f"backend must be 'mujoco' or 'warp', got {self.backend!r}")
        if self.sync_free and self.backend != "warp":
            raise ValueError(f"sync_free=true needs backend=warp (a device-resident backend), got backend={self.backend!r}")
        if self.ray_address is not None and self.collector != "ray":
            raise ValueError(f"ray_address={self.ray_address!r} needs collector=ray (got collector={self.collector!r})")
        _check_int("train", "log_interval", self.log_interval, 1)
        from tentarl.training.logging import LOGGERS

        if self.logger not in LOGGERS:
            raise ValueError(f"logger must be one of {sorted(LOGGERS)}, got {self.logger!r}")
        _check_int("train", "checkpoint_interval", self.checkpoint_interval, 1)
        if self.snapshot_every_frames is not None:
            _check_int("train", "snapshot_every_frames", self.snapshot_every_frames, 1)
        if self.start_method not in ("forkserver", "spawn", "fork"):
            raise ValueError(f"start_method must be 'forkserver', 'spawn' or 'fork', got {self.start_method!r}")
        for name in ("threads", "update_threads"):
            if getattr(self, name) is not None:
                _check_int("train", name, getattr(self, name), 1)
        for name in ("device", "env_device"):
            dev = getattr(self, name)
            if not (dev == "cpu" or dev.startswith("cuda")):
                raise ValueError(f"{name} must be 'cpu' or 'cuda[:i]', got {dev!r}")
            if dev.startswith("cuda"):
                import torch

                if not torch.cuda.is_available():
                    raise ValueError(f"{name}={dev!r} but CUDA is not available on this machine")
        from tentarl.sim.robots import load_robot_config

        try:
            load_robot_config(self.robot)  # a shipped name or a YAML path
        except ValueError as err:
            raise ValueError(f"robot: {err}") from None
        self.robot = stored_path(self.robot)
        try:
            check_compatible(self.observation, self.model)
        except ValueError as err:
            raise ValueError(f"recipe {self.recipe_name!r}: {err}") from None

    @property
    def frames(self) -> int:
        """Total frames of the run (``total_frames`` or the curriculum's total)."""
        return self.total_frames if self.total_frames is not None else self.curriculum.total_frames

    @property
    def run_dir(self) -> str:
        """The run folder: ``output_dir``, or ``runs/<recipe>-<protocol or PPO set>-seed<seed>``.

        Examples:
            >>> from tentarl.training import load_config
            >>> load_config(["recipe=laser_fc", "protocol=worlds", "seed=2"]).run_dir
            'runs/laser_fc-worlds-seed2'
        """
        if self.output_dir is not None:
            return self.output_dir
        middle = self.protocol_name or self.ppo.name
        return os.path.join("runs", f"{self.recipe_name}-{middle}-seed{self.seed}")

    @property
    def use_multi_collector(self) -> bool:
        """Whether the run uses a ``MultiSyncCollector`` (``collector`` and ``ppo.num_workers``)."""
        if self.collector == "auto":
            return self.ppo.num_workers > 1
        return self.collector == "multi"

    def to_dict(self) -> dict:
        """Plain data (the resolved config written next to the logs and into checkpoints)."""
        return to_plain(self)


#: Settings a resumed run may change: where and how it runs, how long, how it logs, and the
#: labels (``recipe_name``, ``protocol_name``, ``ppo.name``). Every other setting must equal the
#: checkpoint's, or the run would go on as a different experiment under the same folder.
RESUME_MAY_CHANGE: frozenset[str] = frozenset({
    "recipe_name", "protocol_name", "ppo.name", "ppo.num_workers", "total_frames", "device", "env_device",
    "backend", "sync_free", "collector", "ray_address", "threads", "update_threads", "start_method",
    "output_dir", "log_interval", "logger", "checkpoint_interval", "progress", "resume", "time_limit_minutes",
    "snapshot_every_frames",
})


def _shown(value: object) -> str:
    return "{...}" if isinstance(value, dict) else repr(value)


def resume_conflicts(saved: dict, current: dict) -> list[str]:
    """The settings of ``current`` that differ from a checkpoint's ``saved`` config, as ``key: saved -> current``.

    Both are :meth:`TrainConfig.to_dict` data. Keys in :data:`RESUME_MAY_CHANGE` (or below one)
    and keys only one side has (a setting added or removed by another tentarl version) are not
    compared; a section set on one side and ``None`` on the other (``curriculum.worlds``) is.

    Examples:
        >>> from tentarl.training.config import TrainConfig, resume_conflicts
        >>> saved = TrainConfig(recipe_name="laser_fc").to_dict()
        >>> resume_conflicts(saved, TrainConfig(recipe_name="laser_fc", total_frames=10**6).to_dict())
        []
        >>> resume_conflicts(saved, TrainConfig(recipe_name="laser_fc", seed=3).to_dict())
        ['seed: 0 -> 3']
    """
    out: list[str] = []

    def walk(old: object, new: object, key: str) -> None:
        if any(key == k or key.startswith(k + ".") for k in RESUME_MAY_CHANGE):
            return
        if isinstance(old, dict) and isinstance(new, dict):
            for k in new:
                if k in old:
                    walk(old[k], new[k], f"{key}.{k}" if key else str(k))
        elif old != new:
            out.append(f"{key}: {_shown(old)} -> {_shown(new)}")

    walk(saved, current, "")
    return out


def compose_config(overrides: Sequence[str] = ()):
    """The hydra config (an ``omegaconf.DictConfig``) of ``tentarl-train`` with ``overrides``.

    Raises:
        ValueError: for an unknown recipe (or other group option), key or type, naming it.

    Examples:
        >>> from tentarl.training import compose_config
        >>> compose_config(["recipe=laser_fc", "seed=3"]).model.kind
        'fc'
    """
    return compose("train", overrides)


def load_config(overrides: Sequence[str] = ()) -> TrainConfig:
    """Composes and validates the training config for command-line style ``overrides``.

    Examples:
        >>> from tentarl.training import load_config
        >>> cfg = load_config(["recipe=tentabot_1dcnn_fc", "ppo=fast", "total_frames=4096"])
        >>> cfg.model.kind, cfg.observation.layout, cfg.ppo.num_envs, cfg.frames
        ('conv1d', 'channels', 32, 4096)
        >>> load_config(["recipe=tentabot_2dcnn_fc", "model=fc"])
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: recipe 'tentabot_2dcnn_fc': model 'fc' takes frames with 1 dimension(s), but observation kind='tentabot' layout='image' gives 3-D frames; use a matching observation (e.g. layout='flat') or model
    """
    return to_dataclass(compose_config(overrides))


def recipe_config(name: str, overrides: Sequence[str] = ()) -> TrainConfig:
    """The :class:`TrainConfig` of a shipped recipe (``configs/recipe/<name>.yaml``).

    Raises:
        ValueError: for an unknown recipe, listing the shipped ones.

    Examples:
        >>> from tentarl.training.config import recipe_config
        >>> recipe_config("laser_image_2dcnn_fc").observation.kind
        'laser_image'
        >>> recipe_config("nope")
        Traceback (most recent call last):
        ...
        ValueError: unknown recipe 'nope'; shipped: ['laser_1dcnn_fc', 'laser_fc', 'laser_image_2dcnn_fc', 'laser_rings_2dcnn_fc', 'tentabot_1dcnn_fc', 'tentabot_2dcnn_fc', 'tentabot_fc']
    """
    if name not in list_recipes():
        raise ValueError(f"unknown recipe {name!r}; shipped: {list_recipes()}")
    return load_config([f"recipe={name}", *overrides])
