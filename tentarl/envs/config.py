"""Environment configuration: :class:`EnvConfig` is the schema and the defaults (no YAML copy).

Defaults are the authors' numbers (REFERENCE-SETUP "Control and episodes", METHOD section 6).
On the command lines the fields are ``env.<field>=value`` (``tentarl-train``, ``tentarl-eval``).

Examples:
    >>> from tentarl.envs.config import EnvConfig
    >>> cfg = EnvConfig()
    >>> cfg.action_duration, cfg.max_steps, cfg.goal_reward, cfg.failure_reward
    (0.15, 2000, 8.0, -5.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tentarl.config import is_yaml_path, load_yaml, replace

__all__ = ["EnvConfig", "load_env_config"]


@dataclass(kw_only=True)
class EnvConfig:
    """Physics, episode and reward settings of :class:`tentarl.envs.NavigationEnv`.

    Args:
        action_duration: simulated time one action is held (s).
        timestep: MuJoCo time step (s); ``action_duration / timestep`` physics steps per env
            step (rounded).
        max_steps: ``n_max``: steps after which an episode is truncated.
        goal_tolerance: ``tau_target``: the goal is reached within this distance (m).
        failure_distance: ``tau_fail``: failure when any noise-free LiDAR range is below it (m).
        contact_failure: a real contact of the robot with anything also ends the episode.
        goal_reward: ``mu_goal``.
        failure_reward: ``mu_fail`` (collision or near-collision; terminated).
        timeout_reward: reward of the truncating step (the authors used ``mu_fail``).
        progress_weight: ``alpha_target`` of the progress term ``d(t-1) - d(t)``.
        step_penalty: ``alpha_step_pen``, added every step divided by ``max_steps``.
        personal_space_weight: weight of the ``personal_space`` reward term (not in the paper;
            0: off), the largest penalty per step, with the robot's centre on a walker's.
        personal_space_distance: centre distance to the nearest walker (m) below which the
            ``personal_space`` term penalises, linearly in the intrusion.
        use_depth_camera: cast the depth camera (``False``: LiDAR only; depth keys stay in the
            specs and hold no valid points).
        num_threads: threads for the ray casts.
        world_margin: extra gap between the worlds of the batched model (m).
        pedestrians_avoid_walls: ``None``: each map's setting; ``False`` reproduces the authors'.
        pedestrians_react_to_robot: pedestrians feel the robot's social force (off in the paper).
        pedestrians_react_probability: with ``pedestrians_react_to_robot``, the probability that
            the walkers of an episode react (drawn per world at every reset; 1: every episode).
            Training on a mix teaches a policy both kinds of walker.

    Examples:
        >>> from tentarl.envs.config import EnvConfig
        >>> EnvConfig(max_steps=500).physics_steps
        15
    """

    action_duration: float = 0.15
    timestep: float = 0.01
    max_steps: int = 2000
    goal_tolerance: float = 0.25
    failure_distance: float = 0.25
    contact_failure: bool = True
    goal_reward: float = 8.0
    failure_reward: float = -5.0
    timeout_reward: float = -5.0
    progress_weight: float = 0.5
    step_penalty: float = -5.0
    personal_space_weight: float = 0.0
    personal_space_distance: float = 0.9
    use_depth_camera: bool = True
    num_threads: int = 2
    world_margin: float = 1.0
    pedestrians_avoid_walls: bool | None = None
    pedestrians_react_to_robot: bool = False
    pedestrians_react_probability: float = 1.0

    def __post_init__(self) -> None:
        for name in ("action_duration", "timestep", "goal_tolerance", "world_margin", "personal_space_distance"):
            val = getattr(self, name)
            if not math.isfinite(val) or val <= 0:
                raise ValueError(f"env.{name} must be a finite positive number, got {val!r}")
        if self.failure_distance < 0:
            raise ValueError(f"env.failure_distance must be >= 0, got {self.failure_distance!r}")
        if not (math.isfinite(self.personal_space_weight) and self.personal_space_weight >= 0):
            raise ValueError(f"env.personal_space_weight must be a finite number >= 0, got {self.personal_space_weight!r}")
        for name in ("goal_reward", "failure_reward", "timeout_reward", "progress_weight", "step_penalty"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"env.{name} must be a finite number, got {getattr(self, name)!r}")
        for name in ("max_steps", "num_threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"env.{name} must be a positive int, got {getattr(self, name)!r}")
        p = self.pedestrians_react_probability
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p <= 1.0:
            raise ValueError(f"env.pedestrians_react_probability must be a number in [0, 1], got {p!r}")
        if self.timestep > self.action_duration:
            raise ValueError(f"env.timestep ({self.timestep}) must not exceed env.action_duration ({self.action_duration})")

    @property
    def physics_steps(self) -> int:
        """MuJoCo steps per env step."""
        return max(1, int(round(self.action_duration / self.timestep)))

    def replace(self, **changes: Any) -> EnvConfig:
        """A validated copy with some fields changed (unknown names raise ValueError).

        Examples:
            >>> from tentarl.envs.config import EnvConfig
            >>> EnvConfig().replace(max_steps=10).max_steps
            10
        """
        return replace(self, **changes)


def load_env_config(name_or_path: str | Path = "default") -> EnvConfig:
    """``"default"``: :class:`EnvConfig` (the defaults); a path: that YAML file merged into the schema.

    Examples:
        >>> from tentarl.envs.config import load_env_config
        >>> load_env_config().timestep
        0.01
        >>> load_env_config("fast")
        Traceback (most recent call last):
        ...
        tentarl.config.ConfigError: env config: give 'default' or a YAML file path, got 'fast'
    """
    if str(name_or_path) == "default":
        return EnvConfig()
    if not is_yaml_path(name_or_path):
        from tentarl.config import ConfigError

        raise ConfigError(f"env config: give 'default' or a YAML file path, got {str(name_or_path)!r}")
    return load_yaml(EnvConfig, name_or_path)
