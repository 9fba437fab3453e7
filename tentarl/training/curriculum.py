"""Curriculum over maps: move on when the recent success rate is high or the budget is spent."""

from __future__ import annotations

from collections import deque
from typing import Any

import torch

from tentarl.training.config import CurriculumConfig

__all__ = ["Curriculum"]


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

    def record(self, *, frames: int, successes: torch.Tensor | list[bool] = ()) -> None:
        """Adds ``frames`` collected frames and the success flags of the episodes that ended."""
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
