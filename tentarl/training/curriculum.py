"""Curricula: which worlds the training envs hold, and when they change.

Two curricula share one small interface, read by the trainer:

- ``worlds(num_envs=..., rng=...)``: one map or world name per training world (names, not map
  objects, so they travel to collector worker processes);
- ``record(frames=..., successes=..., families=...)``: frames collected, the success flags of
  the episodes that ended (from :func:`tentarl.training.stats.episode_stats`) and, optionally,
  the family of each one's world (from :func:`tentarl.training.stats.episode_worlds`);
- ``should_advance()`` / ``advance()``: the current stage is over; the trainer then rebuilds its
  collector with ``worlds(...)`` (the next map stage, or freshly drawn worlds);
- ``stage``, ``map_name`` (a label for the logs), ``success_rate``, ``family_success_rates``
  (the success rate of the last ``window`` episodes of each family, for the log; empty for the
  map curriculum), ``family_levels`` (each family's level with ``per_family``, else empty),
  ``level_columns`` (the level(s) as log columns: ``level``, or ``level_<family>`` with
  ``per_family``; empty for the map curriculum), ``stage_episodes``, ``history``; ``state_dict()`` / ``load_state_dict()`` to resume.

:class:`Curriculum` walks the fixed map stages of a
:class:`~tentarl.training.config.CurriculumConfig` (the paper's five-map preset,
``curriculum=paper``). :class:`WorldCurriculum` samples generated worlds
(:mod:`tentarl.sim.worlds`) from the families of a :class:`WorldCurriculumConfig`: every world of
a batch is drawn on its own (family, training seed, difficulty), fresh worlds are drawn every
``refresh_every`` iterations, and the difficulty rises automatically with the success rate.
Training seeds come from :data:`tentarl.sim.worlds.TRAIN_SEEDS`, disjoint from the test suites'.
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import torch

from tentarl.config import stored_path

if TYPE_CHECKING:  # the config module imports this one (WorldCurriculumConfig)
    from tentarl.training.config import CurriculumConfig

__all__ = ["Curriculum", "WorldCurriculumConfig", "WorldCurriculum", "make_curriculum", "world_family",
           "draw_label", "draw_label_level"]

#: The prefix of a world curriculum's draw label in the logs (``worlds@0.30``).
DRAW_PREFIX = "worlds@"


def draw_label(level: float) -> str:
    """The log label of a draw of worlds at ``level`` (the ``map`` column of ``log.csv``).

    Examples:
        >>> from tentarl.training.curriculum import draw_label, draw_label_level
        >>> draw_label(0.3), draw_label_level("worlds@0.30"), draw_label_level("t0s")
        ('worlds@0.30', 0.3, None)
    """
    return f"{DRAW_PREFIX}{level:.2f}"


def draw_label_level(label: object) -> float | None:
    """The level in a :func:`draw_label` (``None`` for a map name or anything else)."""
    text = str(label)
    if not text.startswith(DRAW_PREFIX):
        return None
    try:
        return float(text[len(DRAW_PREFIX):])
    except ValueError:
        return None


def world_family(name: str) -> str:
    """The family of a generated world's name (``"crowd/12@0.5"`` -> ``"crowd"``); a map's own name.

    Examples:
        >>> from tentarl.training.curriculum import world_family
        >>> world_family("crowd/12@0.5"), world_family("m4")
        ('crowd', 'm4')
    """
    from tentarl.sim.worlds import is_world_name, parse_world_name

    return parse_world_name(name).family if is_world_name(name) else name


class Curriculum:
    """Tracks the current stage of a :class:`CurriculumConfig` and decides when to advance.

    Episodes are recorded as they finish (success flags); frames as they are collected. A stage
    ends when ``stage_frames`` frames were spent in it, or, if ``success_threshold`` is set,
    once at least ``window`` episodes finished in it and the success rate of the last
    ``window`` reaches the threshold. The last stage ends only with the run.

    Examples:
        >>> import torch
        >>> from tentarl.training import Curriculum, CurriculumConfig
        >>> cur = Curriculum(CurriculumConfig(stages=["t0s", "t1s"], stage_frames=1000,
        ...                                   success_threshold=0.8, window=4))
        >>> cur.record(frames=100, successes=torch.tensor([True, True, True]))
        >>> cur.should_advance(), cur.success_rate
        (False, 1.0)
        >>> cur.record(frames=100, successes=torch.tensor([False, True]))
        >>> cur.should_advance()     # last 4 episodes: 3 of 4 = 0.75 < 0.8
        False
        >>> cur.record(frames=100, successes=torch.tensor([True, True, True]))
        >>> cur.should_advance(), cur.advance(), cur.map_name, cur.stage_frames_done
        (True, True, 't1s', 0)
    """

    def __init__(self, config: CurriculumConfig) -> None:
        self.config = config
        self.stage = 0
        self.stage_frames_done = 0
        self.stage_episodes = 0
        self.history: list[dict[str, Any]] = []
        self._recent: deque[bool] = deque(maxlen=config.window)

    @property
    def map_name(self) -> str:
        """Map of the current stage."""
        return self.config.stages[self.stage]

    @property
    def is_last(self) -> bool:
        """Whether the current stage is the last."""
        return self.stage == len(self.config.stages) - 1

    @property
    def success_rate(self) -> float:
        """Success rate over the last ``window`` episodes of the stage (nan if none)."""
        return sum(self._recent) / len(self._recent) if self._recent else float("nan")

    @property
    def frames_left_in_stage(self) -> int:
        """Frames left of the current stage's budget."""
        return max(self.config.stage_frames - self.stage_frames_done, 0)

    @property
    def family_success_rates(self) -> dict[str, float]:
        """Empty: a stage is one map, whose rate is :attr:`success_rate`."""
        return {}

    @property
    def family_levels(self) -> dict[str, float]:
        """Empty: the map stages have no difficulty levels."""
        return {}

    @property
    def level_columns(self) -> dict[str, float]:
        """Empty: the map stages have no difficulty levels."""
        return {}

    def record(self, *, frames: int, successes: torch.Tensor | list[bool] = (),
               families: Sequence[str] | None = None) -> None:
        """Adds ``frames`` collected frames and the success flags of the episodes that ended
        (``families`` is accepted for the common interface and not needed: a stage is one map)."""
        self.stage_frames_done += int(frames)
        flags = successes.tolist() if isinstance(successes, torch.Tensor) else list(successes)
        self._recent.extend(bool(f) for f in flags)
        self.stage_episodes += len(flags)

    def should_advance(self) -> bool:
        """Whether the current stage is over (budget spent or success threshold reached)."""
        if self.is_last:
            return False
        if self.stage_frames_done >= self.config.stage_frames:
            return True
        thr = self.config.success_threshold
        return (thr is not None and self.stage_episodes >= self.config.window
                and len(self._recent) == self.config.window and self.success_rate >= thr)

    def advance(self) -> bool:
        """Moves to the next stage (returns False at the last one)."""
        if self.is_last:
            return False
        self.history.append({"stage": self.stage, "map": self.map_name, "frames": self.stage_frames_done,
                             "episodes": self.stage_episodes, "success_rate": self.success_rate})
        self.stage += 1
        self.stage_frames_done = 0
        self.stage_episodes = 0
        self._recent.clear()
        return True

    def worlds(self, *, num_envs: int, rng: random.Random | None = None) -> list[str]:
        """The current stage's map for each of ``num_envs`` worlds (``rng`` is unused)."""
        return [self.map_name] * int(num_envs)

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume."""
        return {"stage": self.stage, "stage_frames_done": self.stage_frames_done,
                "stage_episodes": self.stage_episodes, "recent": list(self._recent),
                "history": list(self.history)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores :meth:`state_dict`."""
        if not 0 <= state["stage"] < len(self.config.stages):
            raise ValueError(f"checkpoint stage {state['stage']} outside the curriculum's {len(self.config.stages)} stages")
        self.stage = int(state["stage"])
        self.stage_frames_done = int(state["stage_frames_done"])
        self.stage_episodes = int(state["stage_episodes"])
        self._recent = deque((bool(x) for x in state["recent"]), maxlen=self.config.window)
        self.history = list(state["history"])


@dataclass(kw_only=True)
class WorldCurriculumConfig:
    """Training on the world distribution: families, difficulty schedule, refresh period.

    Each training world is drawn on its own: a family (uniform, or by ``weights``), a training
    seed (uniform in :data:`tentarl.sim.worlds.TRAIN_SEEDS`) and a difficulty uniform in
    ``[level - spread, level]`` (clipped to ``[0, 1]``), or one of the fixed ``maps`` (drawn like
    a family, used as it is at every level), where ``level`` starts at
    ``start_difficulty``. After each window of ``window`` finished episodes, the level rises by
    ``step`` when their success rate is at least ``raise_at`` and falls by ``step`` when it is
    below ``lower_at`` (never below 0 nor above ``max_difficulty``). Every ``refresh_every``
    iterations the stage ends and the trainer rebuilds its envs with newly drawn worlds.

    With ``per_family`` every family has its own level, moved the same way by the window of
    its own last ``window`` episodes (the trainer tells each episode's family): a family the
    policy masters goes on to harder worlds while a hard one (crowds) stays where the policy
    can still learn, instead of one level that the hardest family holds back.

    Args:
        families: World families to draw from (:func:`tentarl.sim.worlds.list_families`).
        maps: Fixed maps drawn beside the families (names or YAML paths, e.g. the paper's
            training map ``t2d``). The shipped suites' maps (M1-M5, testing_lvl_1..10) are test
            maps and refused (:func:`tentarl.evaluation.suites.suite_map_names`).
        weights: Relative sampling weights of ``families`` then ``maps`` (``None``: uniform).
        start_difficulty: Initial level in ``[0, 1]``.
        max_difficulty: Highest level.
        step: Level change per window.
        raise_at: Window success rate at which the level rises.
        lower_at: Window success rate below which it falls (``None``: never).
        spread: Width of the difficulty interval below the level.
        window: Episodes per decision (per family with ``per_family``).
        per_family: One level per family instead of one for all.
        refresh_every: Iterations (collector batches) between fresh draws of worlds.
        total_frames: Frame budget of the run.

    Examples:
        >>> from tentarl.training.curriculum import WorldCurriculumConfig
        >>> WorldCurriculumConfig(families=["corridor", "maze"])
        Traceback (most recent call last):
        ...
        ValueError: curriculum.worlds.families: unknown family 'maze' (known: clutter, corridor, crowd, dead_end, museum, office, patrol, rooms)
    """

    families: tuple[str, ...] = ("clutter", "corridor", "rooms", "office", "dead_end", "crowd", "museum")
    maps: tuple[str, ...] = ()
    weights: tuple[float, ...] | None = None
    start_difficulty: float = 0.0
    max_difficulty: float = 1.0
    step: float = 0.1
    raise_at: float = 0.8
    lower_at: float | None = 0.4
    spread: float = 0.3
    window: int = 200
    per_family: bool = False
    refresh_every: int = 20
    total_frames: int = 5_000_000

    def __post_init__(self) -> None:
        from tentarl.sim.worlds import list_families

        self.families = tuple(self.families)
        known = list_families()
        if not self.families:
            raise ValueError("curriculum.worlds.families: at least one family is needed")
        for f in self.families:
            if f not in known:
                raise ValueError(f"curriculum.worlds.families: unknown family {f!r} (known: {', '.join(known)})")
        self.maps = tuple(self.maps)
        if self.maps:
            from tentarl.evaluation.suites import suite_map_names
            from tentarl.sim.maps import load_map

            tests = suite_map_names()
            for i, m in enumerate(self.maps):
                if not isinstance(m, str) or not m:
                    raise ValueError(f"curriculum.worlds.maps[{i}]: expected a map name or YAML path, got {m!r}")
                if m in tests:
                    raise ValueError(f"curriculum.worlds.maps[{i}]: {m!r} is a test map (suite {tests[m]!r}); "
                                     "train on maps no shipped suite evaluates on, or on generated worlds")
                try:
                    load_map(m)
                except ValueError as e:
                    raise ValueError(f"curriculum.worlds.maps[{i}]: {e}") from None
            self.maps = tuple(stored_path(m) for m in self.maps)  # the run resumes from any directory
        if self.weights is not None:
            self.weights = tuple(float(w) for w in self.weights)
            if len(self.weights) != len(self.families) + len(self.maps) or any(not (w >= 0 and math.isfinite(w)) for w in self.weights) \
                    or sum(self.weights) <= 0:
                raise ValueError(f"curriculum.worlds.weights: expected {len(self.families) + len(self.maps)} "
                                 "non-negative weights (families, then maps) "
                                 f"with a positive sum, got {self.weights!r}")
        for name in ("start_difficulty", "max_difficulty", "step", "raise_at", "spread"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0:
                raise ValueError(f"curriculum.worlds.{name} must be a number in [0, 1], got {v!r}")
        if self.lower_at is not None and not (0.0 <= self.lower_at < self.raise_at):
            raise ValueError(f"curriculum.worlds.lower_at must be in [0, raise_at) or null, got {self.lower_at!r}")
        if self.start_difficulty > self.max_difficulty:
            raise ValueError(f"curriculum.worlds.start_difficulty ({self.start_difficulty}) exceeds "
                             f"max_difficulty ({self.max_difficulty})")
        if not isinstance(self.per_family, bool):
            raise ValueError(f"curriculum.worlds.per_family must be true or false, got {self.per_family!r}")
        for name in ("window", "refresh_every", "total_frames"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"curriculum.worlds.{name} must be an int >= 1, got {v!r}")


class WorldCurriculum:
    """Draws generated training worlds and raises their difficulty with the success rate.

    Examples:
        >>> import random
        >>> from tentarl.training.curriculum import WorldCurriculum, WorldCurriculumConfig
        >>> cur = WorldCurriculum(WorldCurriculumConfig(families=["corridor", "crowd"], window=4, step=0.25))
        >>> names = cur.worlds(num_envs=3, rng=random.Random(0))
        >>> len(names), all(n.split("/")[0] in ("corridor", "crowd") for n in names)
        (3, True)
        >>> cur.record(frames=100, successes=[True, True, True, False])
        >>> cur.level                     # 3 of 4 = 0.75 < 0.8: stays
        0.0
        >>> cur.record(frames=100, successes=[True] * 4)
        >>> cur.level
        0.25
    """

    def __init__(self, config: WorldCurriculumConfig) -> None:
        self.config = config
        self.level = float(config.start_difficulty)
        self.frames = 0
        self.episodes = 0
        self.stage = 0  # draws of worlds so far
        self.stage_episodes = 0
        self.iterations_in_stage = 0
        self.history: list[dict[str, Any]] = []
        self._window: list[bool] = []
        self._recent: deque[bool] = deque(maxlen=config.window)
        self._by_family: dict[str, deque[bool]] = {f: deque(maxlen=config.window)
                                                   for f in (*config.families, *config.maps)}
        #: with ``per_family``: each family's level and the flags of its window so far
        self.family_levels: dict[str, float] = ({f: self.level for f in config.families}
                                                if config.per_family else {})
        self._family_window: dict[str, list[bool]] = {f: [] for f in self.family_levels}

    @property
    def map_name(self) -> str:
        """A label of the current draw for the logs (``worlds@<level>``; with ``per_family``
        the mean of the families' levels, which the log has one by one)."""
        level = sum(self.family_levels.values()) / len(self.family_levels) if self.family_levels else self.level
        return draw_label(level)

    @property
    def level_columns(self) -> dict[str, float]:
        """The level(s) now, as ``log.csv`` columns: ``{"level": ...}``, or with ``per_family``
        ``{"level_<family>": ...}`` for every family."""
        if self.family_levels:
            return {f"level_{f}": level for f, level in self.family_levels.items()}
        return {"level": self.level}

    @property
    def success_rate(self) -> float:
        """Success rate over the last ``window`` episodes (nan if none)."""
        return sum(self._recent) / len(self._recent) if self._recent else float("nan")

    @property
    def family_success_rates(self) -> dict[str, float]:
        """Success rate of the last ``window`` episodes of each family (and extra map) that had
        episodes recorded with ``families``, NaN for a family without: which families hold the
        level back. Diagnostics only: the levels follow their own windows (one of all
        episodes, or with ``per_family`` one per family, of ``window`` episodes each).

        Examples:
            >>> from tentarl.training.curriculum import WorldCurriculum, WorldCurriculumConfig
            >>> cur = WorldCurriculum(WorldCurriculumConfig(families=["corridor", "crowd", "rooms"], window=4))
            >>> cur.record(frames=10, successes=[True, False, True], families=["crowd", "crowd", "corridor"])
            >>> cur.family_success_rates
            {'corridor': 1.0, 'crowd': 0.5, 'rooms': nan}
        """
        return {f: (sum(d) / len(d) if d else float("nan")) for f, d in self._by_family.items()}

    def worlds(self, *, num_envs: int, rng: random.Random) -> list[str]:
        """``num_envs`` world names, each drawn on its own (family, training seed, difficulty)."""
        from tentarl.sim.worlds import TRAIN_SEEDS, world_name

        cfg = self.config
        picks = rng.choices(range(len(cfg.families) + len(cfg.maps)), weights=cfg.weights, k=int(num_envs))
        nfam = len(cfg.families)

        def draw(family: str) -> str:
            level = self.family_levels.get(family, self.level)
            return world_name(family, rng.randrange(TRAIN_SEEDS.start, TRAIN_SEEDS.stop),
                              round(rng.uniform(max(level - cfg.spread, 0.0), level), 2))

        return [cfg.maps[k - nfam] if k >= nfam else draw(cfg.families[k]) for k in picks]

    def record(self, *, frames: int, successes: torch.Tensor | Sequence[bool] = (),
               families: Sequence[str] | None = None) -> None:
        """Adds frames and finished episodes' success flags; moves the level after each full window.

        Args:
            frames: frames collected.
            successes: one flag per episode that ended.
            families: the family (or map name) of each of those episodes' worlds, for
                :attr:`family_success_rates`; ``None``: not known.

        Raises:
            ValueError: ``families`` of another length than ``successes``.
        """
        self.frames += int(frames)
        self.iterations_in_stage += 1
        flags = successes.tolist() if isinstance(successes, torch.Tensor) else list(successes)
        if families is not None:
            if len(families) != len(flags):
                raise ValueError(f"record: {len(families)} families for {len(flags)} episodes")
            for fam, f in zip(families, flags):
                self._by_family.setdefault(fam, deque(maxlen=self.config.window)).append(bool(f))
        for k, f in enumerate(flags):
            self._recent.append(bool(f))
            self.episodes += 1
            self.stage_episodes += 1
            if not self.family_levels:
                self._window.append(bool(f))
                if len(self._window) == self.config.window:
                    self.level = self._decide(self._window, self.level)
                    self._window = []
            elif families is not None and families[k] in self._family_window:  # a fixed map has no level
                window = self._family_window[families[k]]
                window.append(bool(f))
                if len(window) == self.config.window:
                    self.family_levels[families[k]] = self._decide(window, self.family_levels[families[k]],
                                                                   family=families[k])
                    window.clear()

    def _decide(self, window: list[bool], level: float, *, family: str | None = None) -> float:
        """The level after a full window (and its entry in :attr:`history`)."""
        cfg = self.config
        rate = sum(window) / len(window)
        new = level
        if rate >= cfg.raise_at:
            new = min(level + cfg.step, cfg.max_difficulty)
        elif cfg.lower_at is not None and rate < cfg.lower_at:
            new = max(level - cfg.step, 0.0)
        new = round(new, 6)
        entry = {"episodes": self.episodes, "frames": self.frames, "success_rate": rate, "level_before": level,
                 "level": new}
        self.history.append(entry if family is None else {"family": family, **entry})
        return new

    def should_advance(self) -> bool:
        """True once ``refresh_every`` iterations were recorded since the worlds were drawn."""
        return self.iterations_in_stage >= self.config.refresh_every

    def advance(self) -> bool:
        """Ends the current draw: the trainer draws fresh worlds with :meth:`worlds`."""
        self.stage += 1
        self.iterations_in_stage = 0
        self.stage_episodes = 0
        return True

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume."""
        return {"level": self.level, "frames": self.frames, "episodes": self.episodes, "stage": self.stage,
                "stage_episodes": self.stage_episodes, "iterations_in_stage": self.iterations_in_stage,
                "window": list(self._window), "recent": list(self._recent), "history": list(self.history),
                "by_family": {f: list(d) for f, d in self._by_family.items()},
                "family_levels": dict(self.family_levels),
                "family_window": {f: list(w) for f, w in self._family_window.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores :meth:`state_dict`."""
        level = state["level"]
        if not 0.0 <= level <= 1.0:
            raise ValueError(f"checkpoint curriculum level {level!r} outside [0, 1]")
        self.level = float(level)
        self.frames, self.episodes = int(state["frames"]), int(state["episodes"])
        self.stage, self.stage_episodes = int(state["stage"]), int(state["stage_episodes"])
        self.iterations_in_stage = int(state["iterations_in_stage"])
        self._window = [bool(x) for x in state["window"]]
        self._recent = deque((bool(x) for x in state["recent"]), maxlen=self.config.window)
        self.history = list(state["history"])
        # checkpoints written before the per-family windows have none: they start empty
        for fam, flags in dict(state.get("by_family", {})).items():
            self._by_family[str(fam)] = deque((bool(x) for x in flags), maxlen=self.config.window)
        levels = dict(state.get("family_levels", {}))
        if set(levels) != set(self.family_levels):  # per_family is not a setting a resume may change
            raise ValueError(f"checkpoint per-family levels {sorted(levels)} do not match the curriculum's "
                             f"{sorted(self.family_levels)} (curriculum.worlds.per_family)")
        for fam, lv in levels.items():
            if not 0.0 <= lv <= 1.0:
                raise ValueError(f"checkpoint curriculum level {lv!r} of {fam!r} outside [0, 1]")
            self.family_levels[fam] = float(lv)
            self._family_window[fam] = [bool(x) for x in dict(state.get("family_window", {})).get(fam, [])]


def make_curriculum(config: CurriculumConfig) -> Curriculum | WorldCurriculum:
    """The curriculum of a run: :class:`WorldCurriculum` when ``config.worlds`` is set, else the map stages.

    Examples:
        >>> from tentarl.training.curriculum import Curriculum, make_curriculum
        >>> from tentarl.training import CurriculumConfig
        >>> type(make_curriculum(CurriculumConfig())).__name__
        'Curriculum'
    """
    worlds = getattr(config, "worlds", None)
    return WorldCurriculum(worlds) if worlds is not None else Curriculum(config)
