"""Evaluation metrics as pure functions of episode logs.

An :class:`EpisodeLog` holds what one episode left behind: its outcome (``"success"``,
``"failure"`` or ``"timeout"``, as the env's ``("metrics", ...)`` outcome keys say; see
:mod:`tentarl.envs.terminations`), the causes of a failure (``"contact"``, ``"too_close"``,
``"pedestrian"``), its duration, the path the robot drove, the straight-line
start-goal distance (for SPL) and the distance to the closest pedestrian at every step.
:func:`summarize` turns a list of logs (one policy on one map) into the numbers of the
evaluation table:

* success, failure and timeout rates with 95% Wilson score intervals (they sum to 1), and the
  rates of the failure causes (contact, too close, pedestrian involved) among all episodes;
* time to goal and path length, mean and standard deviation over the successful episodes;
* SPL (Anderson et al., 2018): ``mean_i S_i l_i / max(p_i, l_i)``, ``l_i`` the shortest path
  length (here: the straight start-goal distance, a lower bound), ``p_i`` the driven path;
* the closest distance to any pedestrian (mean over episodes of each episode's minimum), and the
  time spent inside the pedestrians' personal space (Hall's proxemics: distance in
  ``[0.45, 1.2)`` m) and intimate space (below 0.45 m), mean seconds per episode.

Distances to pedestrians are the env's ``("metrics", "closest_pedestrian")``: robot origin to
the nearest pedestrian centre.

Examples:
    >>> from tentarl.evaluation.metrics import EpisodeLog, summarize
    >>> logs = [EpisodeLog(outcome="success", steps=20, dt=0.15, path_length=3.3, shortest_path=3.0),
    ...         EpisodeLog(outcome="failure", causes=("contact",), steps=5, dt=0.15, path_length=0.7,
    ...                    shortest_path=3.0)]
    >>> s = summarize(logs)
    >>> s["episodes"], s["success_rate"], round(s["spl"], 4), round(s["time_to_goal"], 2)
    (2, 0.5, 0.4545, 3.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "OUTCOMES",
    "FAILURE_CAUSES",
    "PERSONAL_SPACE",
    "ROBOT_CLOSING_MAX",
    "EpisodeLog",
    "wilson_interval",
    "rate",
    "spl",
    "time_in_band",
    "summarize",
]

OUTCOMES = ("success", "failure", "timeout")
#: what a failure can involve (env keys ``("metrics", cause)``)
FAILURE_CAUSES = ("contact", "too_close", "pedestrian")
#: Hall's personal space band around a person (m): intimate below 0.45, personal up to 1.2
PERSONAL_SPACE = (0.45, 1.2)
#: a pedestrian failure is a walker walking into the robot when the robot's commanded speed
#: toward that walker was at most this (m/s) and the walker's toward the robot was larger
ROBOT_CLOSING_MAX = 0.1
_Z95 = 1.959963984540054  # two-sided 95% normal quantile


@dataclass(frozen=True, kw_only=True)
class EpisodeLog:
    """What one evaluation episode left behind.

    Args:
        outcome: ``"success"`` (goal reached), ``"failure"`` (a contact or a LiDAR range under
            the failure distance) or ``"timeout"`` (``max_steps`` elapsed).
        causes: what a failure involved, a subset of :data:`FAILURE_CAUSES` (``"contact"``,
            ``"too_close"``, ``"pedestrian"``); empty unless the outcome is a failure.
        steps: env steps taken.
        dt: simulated seconds per step (the env's ``action_duration``).
        path_length: metres driven.
        shortest_path: a reference shortest start-goal path length (m) for SPL.
        pedestrian_distance: closest-pedestrian distance after every step (m; ``inf``: none).
        map: the map's name.
        episode: the episode's index on its map.
        positions: ``(x, y)`` of the robot at reset and after every step (for plots).
        goal: ``(x, y)`` of the goal.
        pedestrian_tracks: ``(x, y)`` of every pedestrian at reset and after every step
            (``((x, y), ...)`` per step; NaN for an inactive one), recorded only when asked
            (:func:`tentarl.evaluation.run_episodes` ``record_pedestrians=True``: failure pictures).
        pedestrian_closing: for a failure involving a pedestrian, ``(robot, pedestrian)``: how fast
            each was closing in on the other when the action that ended the episode began (m/s
            along the line between them, the nearest pedestrian; robot: its commanded forward
            speed, pedestrian: its velocity); ``None`` otherwise. See :attr:`walked_into`.
        pedestrian_bearing: for the same failures, where that nearest pedestrian was seen from
            the robot at that moment: its yaw in the robot frame R (radians in ``[-pi, pi]``, 0
            ahead, positive to the left); ``None`` otherwise. See :attr:`hit_from_behind`.

    Examples:
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> EpisodeLog(outcome="success", steps=10, dt=0.15, path_length=1.0, shortest_path=1.0).time
        1.5
        >>> EpisodeLog(outcome="crash", steps=10, dt=0.15, path_length=1.0, shortest_path=1.0)
        Traceback (most recent call last):
        ...
        ValueError: outcome must be one of ('success', 'failure', 'timeout'), got 'crash'
    """

    outcome: str
    steps: int
    dt: float
    path_length: float
    shortest_path: float
    pedestrian_distance: tuple[float, ...] = ()
    map: str = ""
    episode: int = 0
    positions: tuple[tuple[float, float], ...] = field(default=(), repr=False)
    goal: tuple[float, float] | None = None
    causes: tuple[str, ...] = ()
    pedestrian_tracks: tuple[tuple[tuple[float, float], ...], ...] = field(default=(), repr=False)
    pedestrian_closing: tuple[float, float] | None = None
    pedestrian_bearing: float | None = None

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"outcome must be one of {OUTCOMES}, got {self.outcome!r}")
        object.__setattr__(self, "causes", tuple(self.causes))
        unknown = [c for c in self.causes if c not in FAILURE_CAUSES]
        if unknown:
            raise ValueError(f"causes must be among {FAILURE_CAUSES}, got {unknown}")
        if self.causes and self.outcome != "failure":
            raise ValueError(f"causes {self.causes} given for outcome {self.outcome!r} (only a failure has causes)")
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 0:
            raise ValueError(f"steps must be an int >= 0, got {self.steps!r}")
        for name in ("dt", "path_length", "shortest_path"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.dt <= 0:
            raise ValueError(f"dt must be > 0, got {self.dt!r}")
        object.__setattr__(self, "pedestrian_distance", tuple(float(d) for d in self.pedestrian_distance))
        if any(math.isnan(d) or d < 0 for d in self.pedestrian_distance):
            raise ValueError("pedestrian_distance must hold numbers >= 0 (inf for no pedestrian)")
        if self.pedestrian_closing is not None:
            closing = tuple(float(v) for v in self.pedestrian_closing)
            if len(closing) != 2 or not all(math.isfinite(v) for v in closing):
                raise ValueError(f"pedestrian_closing must be two finite speeds (robot, pedestrian), "
                                 f"got {self.pedestrian_closing!r}")
            if "pedestrian" not in self.causes:
                raise ValueError("pedestrian_closing given for an episode whose failure involved no pedestrian")
            object.__setattr__(self, "pedestrian_closing", closing)
        if self.pedestrian_bearing is not None:
            bearing = self.pedestrian_bearing
            if isinstance(bearing, bool) or not isinstance(bearing, (int, float)) or not math.isfinite(bearing) \
                    or abs(bearing) > math.pi + 1e-6:
                raise ValueError(f"pedestrian_bearing must be a yaw in [-pi, pi] (radians), got {bearing!r}")
            if "pedestrian" not in self.causes:
                raise ValueError("pedestrian_bearing given for an episode whose failure involved no pedestrian")
            object.__setattr__(self, "pedestrian_bearing", float(bearing))

    @property
    def time(self) -> float:
        """Episode duration in simulated seconds (``steps * dt``)."""
        return self.steps * self.dt

    @property
    def success(self) -> bool:
        """Whether the goal was reached."""
        return self.outcome == "success"

    @property
    def walked_into(self) -> bool:
        """A pedestrian failure in which the walker closed in and the robot did not: its commanded
        speed toward the walker was at most :data:`ROBOT_CLOSING_MAX` and below the walker's.

        Examples:
            >>> from tentarl.evaluation.metrics import EpisodeLog
            >>> hit = dict(outcome="failure", causes=("pedestrian",), steps=9, dt=0.15, path_length=1.0,
            ...            shortest_path=4.0)
            >>> EpisodeLog(**hit, pedestrian_closing=(0.02, 0.8)).walked_into
            True
            >>> EpisodeLog(**hit, pedestrian_closing=(0.45, 0.8)).walked_into
            False
        """
        if self.pedestrian_closing is None:
            return False
        robot, walker = self.pedestrian_closing
        return robot <= ROBOT_CLOSING_MAX and walker > robot

    @property
    def hit_from_behind(self) -> bool:
        """A pedestrian failure whose walker was behind the robot's side line (``|bearing| > pi / 2``)
        when the last action began: outside the half-plane ahead that the forward-driving robot's
        motion primitives cover.

        Examples:
            >>> from tentarl.evaluation.metrics import EpisodeLog
            >>> hit = dict(outcome="failure", causes=("pedestrian",), steps=9, dt=0.15, path_length=1.0,
            ...            shortest_path=4.0)
            >>> EpisodeLog(**hit, pedestrian_bearing=2.8).hit_from_behind
            True
            >>> EpisodeLog(**hit, pedestrian_bearing=-0.4).hit_from_behind
            False
        """
        return self.pedestrian_bearing is not None and abs(self.pedestrian_bearing) > math.pi / 2

    @property
    def closest_pedestrian(self) -> float:
        """The smallest distance to any pedestrian during the episode (``inf`` if none)."""
        return min(self.pedestrian_distance, default=math.inf)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (positions and per-step distances included)."""
        return {
            "map": self.map, "episode": self.episode, "outcome": self.outcome, "causes": list(self.causes),
            "steps": self.steps,
            "dt": self.dt, "time": self.time, "path_length": self.path_length,
            "shortest_path": self.shortest_path, "closest_pedestrian": _finite_or_none(self.closest_pedestrian),
            "goal": list(self.goal) if self.goal is not None else None,
            "positions": [list(p) for p in self.positions],
            "pedestrian_distance": [_finite_or_none(d) for d in self.pedestrian_distance],
            "pedestrian_closing": list(self.pedestrian_closing) if self.pedestrian_closing is not None else None,
            "pedestrian_bearing": self.pedestrian_bearing,
        }


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def wilson_interval(successes: int, trials: int, *, z: float = _Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95% by default).

    ``(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``p = successes / n``;
    ``(nan, nan)`` for ``n = 0``.

    Examples:
        >>> from tentarl.evaluation.metrics import wilson_interval
        >>> [round(x, 4) for x in wilson_interval(0, 10)]
        [0.0, 0.2775]
        >>> [round(x, 4) for x in wilson_interval(5, 10)]
        [0.2366, 0.7634]
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 0:
        raise ValueError(f"trials must be an int >= 0, got {trials!r}")
    if isinstance(successes, bool) or not isinstance(successes, int) or not 0 <= successes <= trials:
        raise ValueError(f"successes must be an int in [0, trials={trials}], got {successes!r}")
    if trials == 0:
        return (math.nan, math.nan)
    n = trials
    p = successes / n
    z2 = z * z
    denom = 1 + z2 / n
    center = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, center - half)  # exact ends (no rounding residue)
    hi = 1.0 if successes == trials else min(1.0, center + half)
    return (lo, hi)


def rate(logs: Sequence[EpisodeLog], outcome: str) -> tuple[float, float, float]:
    """Fraction of ``logs`` with ``outcome`` and its 95% Wilson interval: ``(rate, lo, hi)``.

    Examples:
        >>> from tentarl.evaluation.metrics import EpisodeLog, rate
        >>> logs = [EpisodeLog(outcome=o, steps=1, dt=0.1, path_length=0, shortest_path=1)
        ...         for o in ("success", "timeout", "timeout", "timeout")]
        >>> [round(x, 4) for x in rate(logs, "timeout")]
        [0.75, 0.3006, 0.9544]
    """
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome must be one of {OUTCOMES}, got {outcome!r}")
    k = sum(1 for e in logs if e.outcome == outcome)
    n = len(logs)
    lo, hi = wilson_interval(k, n)
    return (k / n if n else math.nan, lo, hi)


def spl(logs: Sequence[EpisodeLog]) -> float:
    """Success weighted by path length: ``mean_i S_i l_i / max(p_i, l_i)``.

    Examples:
        >>> from tentarl.evaluation.metrics import EpisodeLog, spl
        >>> spl([EpisodeLog(outcome="success", steps=1, dt=0.1, path_length=4.0, shortest_path=2.0),
        ...      EpisodeLog(outcome="timeout", steps=1, dt=0.1, path_length=1.0, shortest_path=2.0)])
        0.25
    """
    if not logs:
        return math.nan
    total = 0.0
    for e in logs:
        if e.success:
            ref = e.shortest_path
            total += 1.0 if max(e.path_length, ref) == 0 else ref / max(e.path_length, ref)
    return total / len(logs)


def time_in_band(distances: Sequence[float], dt: float, *, lower: float = 0.0, upper: float = math.inf) -> float:
    """Seconds with a distance in ``[lower, upper)`` (each entry stands for one step of ``dt``).

    Examples:
        >>> from tentarl.evaluation.metrics import time_in_band
        >>> time_in_band([2.0, 1.0, 0.5, 0.3, float("inf")], 0.15, lower=0.45, upper=1.2)
        0.3
    """
    return sum(1 for d in distances if lower <= d < upper) * dt


def _mean_std(xs: Sequence[float]) -> tuple[float, float]:
    if not xs:
        return (math.nan, math.nan)
    m = sum(xs) / len(xs)
    var = sum((x - m) ** 2 for x in xs) / (len(xs) - 1) if len(xs) > 1 else 0.0
    return (m, math.sqrt(var))


def summarize(logs: Sequence[EpisodeLog], *, personal_space: tuple[float, float] = PERSONAL_SPACE) -> dict[str, Any]:
    """The evaluation numbers of a group of episodes (one policy on one map).

    Returns a dict with ``episodes``; ``success_rate`` / ``failure_rate`` / ``timeout_rate``
    (summing to 1) and the failure causes' ``contact_rate`` / ``too_close_rate`` /
    ``pedestrian_rate`` (fractions of all episodes), each with its ``*_lo`` / ``*_hi`` 95%
    Wilson bounds, as are ``static_failure_rate`` (failures involving no pedestrian: walls,
    furniture) and ``walked_into_rate`` (the part of ``pedestrian_rate`` in which a walker
    walked into a robot that was not closing in, :attr:`EpisodeLog.walked_into`) and
    ``from_behind_rate`` (the part of ``pedestrian_rate`` with the walker behind the robot's side
    line, :attr:`EpisodeLog.hit_from_behind`); ``time_to_goal`` and ``path_length``
    (mean over successes, with ``*_std``; NaN without successes); ``spl``;
    ``closest_pedestrian`` (mean of the per-episode minima over episodes that had a pedestrian;
    NaN if none) and ``min_closest_pedestrian``; ``personal_space_time`` and
    ``intimate_space_time`` (mean seconds per episode with the closest pedestrian in
    ``[0.45, 1.2)`` m and below 0.45 m).

    Examples:
        >>> from tentarl.evaluation.metrics import EpisodeLog, summarize
        >>> fails = [EpisodeLog(outcome="failure", causes=("too_close", "pedestrian"), steps=3, dt=0.15,
        ...                     path_length=0.2, shortest_path=5.0, pedestrian_distance=(2.0, 1.0, 0.4))] * 4
        >>> s = summarize(fails)
        >>> s["success_rate"], round(s["success_rate_hi"], 4), s["spl"], s["time_to_goal"]
        (0.0, 0.4899, 0.0, nan)
        >>> s["failure_rate"], s["closest_pedestrian"], s["personal_space_time"], s["intimate_space_time"]
        (1.0, 0.4, 0.15, 0.15)
        >>> s["contact_rate"], s["too_close_rate"], s["pedestrian_rate"]
        (0.0, 1.0, 1.0)
    """
    lo_ps, hi_ps = personal_space
    out: dict[str, Any] = {"episodes": len(logs)}
    for outcome in OUTCOMES:
        r, lo, hi = rate(logs, outcome)
        out[f"{outcome}_rate"], out[f"{outcome}_rate_lo"], out[f"{outcome}_rate_hi"] = r, lo, hi
    shares = {f"{cause}_rate": (lambda e, c=cause: c in e.causes) for cause in FAILURE_CAUSES}
    shares["static_failure_rate"] = lambda e: e.outcome == "failure" and "pedestrian" not in e.causes
    shares["walked_into_rate"] = lambda e: e.walked_into
    shares["from_behind_rate"] = lambda e: e.hit_from_behind
    for key, counts in shares.items():
        k = sum(1 for e in logs if counts(e))
        lo, hi = wilson_interval(k, len(logs))
        out[key], out[f"{key}_lo"], out[f"{key}_hi"] = (k / len(logs) if logs else math.nan, lo, hi)
    wins = [e for e in logs if e.success]
    out["time_to_goal"], out["time_to_goal_std"] = _mean_std([e.time for e in wins])
    out["path_length"], out["path_length_std"] = _mean_std([e.path_length for e in wins])
    out["spl"] = spl(logs)
    closest = [e.closest_pedestrian for e in logs if math.isfinite(e.closest_pedestrian)]
    out["closest_pedestrian"] = sum(closest) / len(closest) if closest else math.nan
    out["min_closest_pedestrian"] = min(closest) if closest else math.nan
    n = len(logs)
    out["personal_space_time"] = (
        sum(time_in_band(e.pedestrian_distance, e.dt, lower=lo_ps, upper=hi_ps) for e in logs) / n if n else math.nan
    )
    out["intimate_space_time"] = (
        sum(time_in_band(e.pedestrian_distance, e.dt, lower=0.0, upper=lo_ps) for e in logs) / n if n else math.nan
    )
    return out
