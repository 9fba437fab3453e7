"""``tentarl-eval``'s configuration: :class:`EvalConfig` is the schema and the defaults.

``configs/eval.yaml`` composes it with the ``planner`` group (the planner dataclasses of
:mod:`tentarl.planners`, registered by :mod:`tentarl.config`).

Examples:
    >>> from tentarl.evaluation.config import load_eval_config
    >>> cfg = load_eval_config(["policy=dwa", "maps=[m1,m4]", "episodes=4", "planner.horizon=1.5"])
    >>> cfg.policy, cfg.maps, cfg.episodes, cfg.planner.horizon
    ('dwa', ('m1', 'm4'), 4, 1.5)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from tentarl.config import DEFAULT_THREADS, compose, is_yaml_path, to_dataclass, to_plain
from tentarl.envs.config import EnvConfig

__all__ = ["EvalConfig", "compose_eval_config", "eval_overrides", "load_eval_config", "planner_overrides",
           "tracker_with"]


@dataclass(kw_only=True)
class EvalConfig:
    """One evaluation run (``eval_schema``).

    Args:
        policy: a checkpoint (run folder or file), ``pretrained:NAME``, a planner name, or
            ``oracle`` (an upper bound on success from the walkers' known future,
            :mod:`tentarl.evaluation.oracle`; non-reacting walkers only) or ``oracle_unicycle``
            (a tighter one that keeps the robot's heading: forward only, at its top turn rate), or
            ``foresight`` (a lower bound: the real robot driven by a planner that knows the
            walkers' future, :mod:`tentarl.evaluation.foresight`), or ``foresight_cv`` (the same
            planner on the walkers' exact present state, carried on at constant velocity), or
            ``foresight_social`` (that state run on by the walkers' social force model), or
            ``foresight_detected`` (the walkers a LiDAR-map detector finds, run on by that model).
        maps: map names, YAML paths or generated world names (``corridor/17@0.8``).
        suite: a test suite that replaces ``maps`` (:mod:`tentarl.evaluation.suites`): on the
            command line the config group ``suite=paper|paper_random|procedural|testing``
            (``configs/suite``, composed as a mapping); in Python also a name or a YAML path.
            Resolved and validated here (an unknown map or family is named).
        episodes: episodes per map (the parallel worlds of one env; ``None``: the suite's, else 50).
        seed: base seed (map ``k`` uses ``seed + k``).
        max_steps: episode step limit (``None``: ``env.max_steps``).
        output_dir: where the table, CSV/JSON and figures go (``None``: ``eval/<policy>-seed<seed>``).
        plots: write the bar chart and the per-map episode plots.
        threads: torch threads (``None``: leave as is).
        env: the test conditions (the navigation env's settings; a learned policy's sensors
            follow its recipe).
        planner: the planner's parameters (a planner config dataclass; used when ``policy``
            is a planner, and then of that planner).
        label: the policy's name in tables, files and charts (``None``: the planner name, the
            recipe name or ``pretrained:NAME``).
        subgoal: planners only: the planner steers to a subgoal this many metres (2-3) along the
            geodesic path to the goal (:class:`~tentarl.transforms.subgoal.GeodesicSubgoal`), the
            global guidance a recipe's ``observation.subgoal`` gives a learned policy (which takes
            its own from its checkpoint); ``None``: straight to the goal.
        families: evaluate only these families of the suite (``None``: all). Each map keeps
            the seed it has in the whole suite (``seed + its index there``), so the episodes
            are those of a full run: a planner too slow for the whole suite can be measured on
            the families that matter and compared world by world.
        maps_at_once: run this many maps side by side with one policy call per step for all
            of them (:func:`~tentarl.evaluation.runner.run_episodes_together`; the same
            starts, goals and walkers, the same actions up to floating-point rounding, fewer
            and larger policy calls: TEB's evaluation is then about 3x faster on the 2-core
            machine, docs/benchmarks.md). Published figures use 1 unless said otherwise.
        robot: planners and the oracle: the robot they drive (a shipped name such as
            ``turtlebot3_reverse``, or a robot YAML path; ``None``: ``turtlebot3``). A learned
            policy drives the robot of its checkpoint, so ``robot=`` is refused for one.
        walkers_source: learned policies that read walkers (``observation.walkers``): where their
            walkers come from in this evaluation, ``"truth"`` or ``"lidar"`` (the tracker,
            :class:`~tentarl.transforms.tracking.TrackedWalkers`), whatever they trained with;
            ``None``: as trained.
        tracker: learned policies on a LiDAR walker source (``"lidar"``, ``"lidar_map"``): the
            people tracker's settings to change in this evaluation
            (:class:`~tentarl.transforms.tracking.TrackerConfig` fields, ``tracker.splits=1`` on the
            command line); the others stay as the checkpoint trained with. Empty: as trained.
        foresight: ``policy=foresight`` and its variants: the planner's settings to change
            (:class:`~tentarl.evaluation.foresight.ForesightConfig` fields but ``prediction``,
            ``foresight.horizon=30`` on the command line). Empty: its defaults.

    Examples:
        >>> from tentarl.evaluation.config import EvalConfig
        >>> EvalConfig(policy="dwa", maps=["m1"]).maps
        ('m1',)
        >>> EvalConfig(policy="dwa", episodes=0)
        Traceback (most recent call last):
        ...
        ValueError: episodes must be an int >= 1, got 0
    """

    policy: str = "tentabot_heuristic"
    maps: tuple[str, ...] = ("m1", "m2", "m3", "m4", "m5")
    suite: Any = None
    episodes: int | None = None
    seed: int = 0
    max_steps: int | None = None
    output_dir: str | None = None
    plots: bool = True
    threads: int | None = DEFAULT_THREADS
    env: EnvConfig = field(default_factory=EnvConfig)
    planner: Any = None
    label: str | None = None
    subgoal: float | None = None
    families: tuple[str, ...] | None = None
    maps_at_once: int = 1
    robot: str | None = None
    walkers_source: str | None = None
    tracker: dict[str, Any] = field(default_factory=dict)
    foresight: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.policy:
            raise ValueError(f"policy must be a non-empty string, got {self.policy!r}")
        maps = (self.maps,) if isinstance(self.maps, str) else tuple(self.maps or ())
        if not maps or not all(maps):
            raise ValueError(f"maps must be a non-empty list of map names or paths, got {self.maps!r}")
        self.maps = maps
        from tentarl.sim.maps import list_maps
        from tentarl.sim.worlds import is_world_name, parse_world_name

        known = list_maps()
        for m in maps:
            if is_world_name(m):
                parse_world_name(m)  # unknown family, bad seed or difficulty: named here
            elif not is_yaml_path(m) and m not in known:
                raise ValueError(f"maps: unknown map {m!r}; known: {known}")
        if self.suite is not None:
            from tentarl.evaluation.suites import load_suite

            if not isinstance(self.suite, (str, dict)):  # an omegaconf mapping
                from omegaconf import OmegaConf

                self.suite = OmegaConf.to_container(self.suite, resolve=True)
            load_suite(self.suite)  # resolves every map once (cached): errors at load time
        if self.families is not None:
            families = (self.families,) if isinstance(self.families, str) else tuple(self.families)
            if self.suite is None:
                raise ValueError(f"families={list(families)!r} selects families of a suite: give suite=...")
            if not families:
                raise ValueError("families must name at least one family of the suite, or be null")
            load_suite(self.suite).only(families)  # an unknown family: named here
            self.families = families
        if isinstance(self.maps_at_once, bool) or not isinstance(self.maps_at_once, int) or self.maps_at_once < 1:
            raise ValueError(f"maps_at_once must be an int >= 1, got {self.maps_at_once!r}")
        if self.episodes is not None and self.episodes < 1:
            raise ValueError(f"episodes must be an int >= 1, got {self.episodes!r}")
        for name, lo in (("seed", 0),):
            v = getattr(self, name)
            if v < lo:
                raise ValueError(f"{name} must be an int >= {lo}, got {v!r}")
        for name in ("max_steps", "threads"):
            v = getattr(self, name)
            if v is not None and v < 1:
                raise ValueError(f"{name} must be an int >= 1 or null, got {v!r}")
        if self.label is not None and not self.label:
            raise ValueError(f"label must be a non-empty string or null, got {self.label!r}")
        from tentarl.planners import PLANNERS

        from tentarl.evaluation.oracle import (
            NEED_FIXED_FUTURE,
            ORACLE_UNICYCLE,
            ORACLES,
            check_forward_only,
            check_oracle_env_config,
        )

        if self.walkers_source is not None:
            from tentarl.transforms import WALKER_SOURCES

            if self.walkers_source not in WALKER_SOURCES:
                raise ValueError(f"walkers_source: unknown {self.walkers_source!r}; known: {list(WALKER_SOURCES)}")
            if self.policy in PLANNERS or self.policy in ORACLES:
                raise ValueError(f"walkers_source={self.walkers_source!r} is for learned policies that read walkers; "
                                 f"policy={self.policy!r} is not one")
        if self.tracker:
            from omegaconf import DictConfig, OmegaConf

            if isinstance(self.tracker, DictConfig):
                self.tracker = OmegaConf.to_container(self.tracker, resolve=True)
            if self.policy in PLANNERS or self.policy in ORACLES:
                raise ValueError(f"tracker: {self.tracker!r} is for learned policies on a LiDAR walker source; "
                                 f"policy={self.policy!r} is not one")
            self.tracker = dict(self.tracker)
            tracker_with(self.tracker)  # an unknown setting or a bad value: named here
        if self.foresight:
            from omegaconf import DictConfig, OmegaConf

            from tentarl.evaluation.foresight import ForesightConfig

            if isinstance(self.foresight, DictConfig):
                self.foresight = OmegaConf.to_container(self.foresight, resolve=True)
            self.foresight = dict(self.foresight)
            ForesightConfig.for_policy(self.policy, self.foresight)  # another policy, an unknown setting: named here
        if self.policy in NEED_FIXED_FUTURE:
            check_oracle_env_config(self.env)
        if self.robot is not None:
            if self.policy not in PLANNERS and self.policy not in ORACLES:
                raise ValueError(f"robot={self.robot!r} is for planners ({sorted(PLANNERS)}) and oracles ({sorted(ORACLES)}); "
                                 f"policy={self.policy!r} drives the robot of its checkpoint")
            from tentarl.sim.robots import load_robot_config

            try:
                robot = load_robot_config(self.robot)  # a shipped name or a YAML path
            except ValueError as err:
                raise ValueError(f"robot: {err}") from None
            if self.policy == ORACLE_UNICYCLE:
                from tentarl.primitives import ROBOT_PRESETS

                try:
                    check_forward_only(ROBOT_PRESETS[robot.preset].primitives.v_min)
                except ValueError as err:
                    raise ValueError(f"robot={self.robot!r}: {err}") from None
        if self.subgoal is not None:
            if self.policy not in PLANNERS:
                raise ValueError(f"subgoal={self.subgoal!r} is for planners ({sorted(PLANNERS)}), and policy="
                                 f"{self.policy!r} is not one: a learned policy takes its guidance from its "
                                 "recipe (observation.subgoal)")
            if not self.subgoal > 0:
                raise ValueError(f"subgoal must be a positive distance (m) or null, got {self.subgoal!r}")
        if self.policy in PLANNERS and self.planner is not None:
            want = PLANNERS[self.policy][0]
            if not isinstance(self.planner, want):
                raise ValueError(f"policy={self.policy} but the planner parameters are a "
                                 f"{type(self.planner).__name__}: give planner={self.policy} (or leave planner out)")

    @property
    def env_config(self) -> EnvConfig:
        """The test conditions: ``env`` with ``max_steps`` applied."""
        return self.env if self.max_steps is None else self.env.replace(max_steps=self.max_steps)

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready data."""
        return to_plain(self)


def planner_overrides(overrides: Sequence[str]) -> list[str]:
    """``overrides`` with ``planner=<policy>`` added when the policy is a planner and none is given.

    That is what lets ``planner.<field>=value`` reach that planner's parameters.

    Raises:
        ValueError: for ``policy=<a planner>`` with a different ``planner=``.

    Examples:
        >>> from tentarl.evaluation.config import planner_overrides
        >>> planner_overrides(["policy=teb", "planner.iterations=5"])
        ['planner=teb', 'policy=teb', 'planner.iterations=5']
    """
    from tentarl.planners import PLANNERS

    overrides = list(overrides)
    values = dict(o.lstrip("+~").partition("=")[::2] for o in overrides if "=" in o)
    policy = values.get("policy")
    if "planner" in values:
        if policy in PLANNERS and values["planner"] != policy:
            raise ValueError(f"policy={policy} but planner={values['planner']}: give one planner")
    elif policy in PLANNERS:
        overrides = [f"planner={policy}", *overrides]
    return overrides


def tracker_with(changes: dict[str, Any], base: Any = None):
    """``base`` (a :class:`~tentarl.transforms.tracking.TrackerConfig`; ``None``: the defaults) with
    ``changes`` applied, checked.

    Raises:
        ValueError: an unknown setting (naming it and the known ones) or a bad value.

    Examples:
        >>> from tentarl.evaluation.config import tracker_with
        >>> tracker_with({"splits": 1}).splits
        1
        >>> tracker_with({"split": 1})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: tracker: unknown setting 'split'; known: ['min_points', 'hold_steps', ...]
    """
    from dataclasses import fields, replace

    from tentarl.transforms.tracking import TrackerConfig

    known = [f.name for f in fields(TrackerConfig)]
    for key in changes:
        if key not in known:
            raise ValueError(f"tracker: unknown setting {key!r}; known: {known}")
    return replace(base if base is not None else TrackerConfig(), **changes)


def eval_overrides(overrides: Sequence[str]) -> list[str]:
    """``tentarl-eval``'s command line as hydra composes it: :func:`planner_overrides`, and
    ``tracker.<field>=value`` and ``foresight.<field>=value`` as the additions to the (empty)
    ``tracker`` and ``foresight`` mappings they are.

    Examples:
        >>> from tentarl.evaluation.config import eval_overrides
        >>> eval_overrides(["policy=RUN", "tracker.splits=1"])
        ['policy=RUN', '+tracker.splits=1']
    """
    return [f"+{o}" if o.startswith(("tracker.", "foresight.")) else o for o in planner_overrides(overrides)]


def compose_eval_config(overrides: Sequence[str] = ()):
    """The hydra config (``omegaconf.DictConfig``) of ``tentarl-eval`` for ``overrides``.

    Raises:
        ValueError: for a bad override (unknown key, unknown planner, wrong type), naming it.

    Examples:
        >>> from tentarl.evaluation.config import compose_eval_config
        >>> compose_eval_config(["policy=teb", "planner.iterations=5"]).planner.iterations
        5
    """
    return compose("eval", eval_overrides(overrides))


def load_eval_config(overrides: Sequence[str] = ()) -> EvalConfig:
    """Composes and validates the ``tentarl-eval`` config for command-line style ``overrides``.

    Examples:
        >>> from tentarl.evaluation.config import load_eval_config
        >>> load_eval_config(["maps=[m9]"])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: maps: unknown map 'm9'; known: [...]
    """
    return to_dataclass(compose_eval_config(overrides))
