"""A one-world gymnasium adapter of the navigation env (``tentarl/Navigation-v0``), ready for SB3.

Two kinds of observation:

* ``recipe=NAME`` (a recipe name, a :class:`tentarl.training.TrainConfig` or a checkpoint's
  :class:`tentarl.models.PolicySpec`): the recipe's policy inputs, built by
  :func:`tentarl.envs.make_env` with the recipe's observation transforms (the same env training
  uses). By default one flat, finite-bounded ``Box`` (``observation="flat"``): the stacked frames,
  then ``target`` (distance, bearing of the goal) and ``previous_action`` (v, w), so
  stable-baselines3's ``PPO("MlpPolicy", env)`` takes it as it is; ``observation="dict"`` gives
  a ``Dict`` of the three Boxes (``MultiInputPolicy``). Bounds are the env's specs where they
  have them (the occupancy values: [0, 1]); else the frames' documented [0, 1] (every variant is
  normalised), the goal's distance up to the map's diagonal and the bearing in [-pi, pi], the
  previous action within the action table.
* no recipe: the raw sensors as a ``Dict`` (float32 unless said): ``lidar_ranges`` [B] in
  ``[0, range_max]`` (no return, ``+inf`` in the TorchRL env, reads ``range_max`` here; no
  reading below ``range_min`` reads 0; ``lidar_valid`` [B] (MultiBinary) marks the real
  returns), ``lidar_points`` [B, 3], ``depth_points`` [D, 3], ``depth_valid`` [D],
  ``robot_pose`` [3], ``robot_velocity`` [2], ``goal`` [2], ``pedestrians`` [P, 4],
  ``pedestrians_active`` [P]. Every value is finite.

Actions: ``Discrete(K)``, rows of the primitives' (v, w) table. ``info`` holds the env's
``metrics`` (outcome flags, distances) and, at the end of an episode, ``is_success``.

Examples:
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> import tentarl.envs
    >>> env = gym.make("tentarl/Navigation-v0", map="t0s", recipe="tentabot_fc")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, int(env.action_space.n), bool(np.isfinite(env.observation_space.high).all())
    ((529,), 105, True)
    >>> raw = gym.make("tentarl/Navigation-v0", map="t0s")
    >>> obs, _ = raw.reset(seed=0)
    >>> obs["lidar_ranges"].shape, bool(np.isfinite(obs["lidar_ranges"]).all())
    ((360,), True)
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces

__all__ = ["NavigationGymEnv", "register", "ENV_ID", "OBSERVATION_MODES"]

ENV_ID = "tentarl/Navigation-v0"
#: ``observation=`` values of a recipe env
OBSERVATION_MODES = ("flat", "dict")


def _box(low: np.ndarray, high: np.ndarray) -> spaces.Box:
    return spaces.Box(low=low.astype(np.float32), high=high.astype(np.float32), dtype=np.float32)


def _spec_bounds(spec) -> tuple[np.ndarray, np.ndarray] | None:
    """Finite per-element bounds of a TorchRL spec (batch dim dropped), or ``None``."""
    space = getattr(spec, "space", None)
    low, high = getattr(space, "low", None), getattr(space, "high", None)
    if low is None or high is None:
        return None
    low, high = low[0].cpu().numpy().astype(np.float64), high[0].cpu().numpy().astype(np.float64)
    big = np.finfo(np.float32).max / 2
    if not (np.isfinite(low).all() and np.isfinite(high).all()) or (np.abs(low) > big).any() or (np.abs(high) > big).any():
        return None
    return low, high


class NavigationGymEnv(gym.Env):
    """One world of the navigation env behind the gymnasium API (see the module docstring).

    Args:
        map: a map name, path, :class:`tentarl.sim.maps.MapSpec`, a generated world name, or a
            list of them (one is drawn per episode by the env).
        recipe: the policy inputs of this recipe (name, TrainConfig or PolicySpec); ``None``
            for the raw sensors.
        observation: ``"flat"`` (one Box) or ``"dict"`` (a Dict of Boxes); recipes only.
        robot: robot name (default: the recipe's, else ``"turtlebot3"``).
        seed: the env's initial seed (``reset(seed=...)`` reseeds).
        render_mode: only ``None`` is supported (use :mod:`tentarl.render` for pictures).
        **options: :class:`tentarl.envs.config.EnvConfig` overrides (e.g. ``max_steps=200``;
            ``num_threads`` defaults to 1 here: one world).

    Examples:
        >>> from tentarl.envs.gym_env import NavigationGymEnv
        >>> env = NavigationGymEnv(map="t0s", recipe="laser_fc", observation="dict", max_steps=5)
        >>> obs, _ = env.reset(seed=3)
        >>> {k: v.shape for k, v in obs.items()}
        {'observation': (450,), 'target': (2,), 'previous_action': (2,)}
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> sorted(info)[:3]
        ['closest_obstacle', 'closest_pedestrian', 'contact']
    """

    metadata = {"render_modes": []}

    def __init__(self, map: Any = "t0s", recipe: Any = None, *, observation: str = "flat", robot: str | None = None,
                 seed: int = 0, render_mode: str | None = None, **options: Any) -> None:
        from tentarl.envs import _resolve_recipe, make_env

        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported (only None)")
        if observation not in OBSERVATION_MODES:
            raise ValueError(f"observation must be one of {list(OBSERVATION_MODES)}, got {observation!r}")
        if recipe is None and observation != "flat":
            raise ValueError("observation='dict' needs a recipe (the raw sensors are always a Dict)")
        self.render_mode = None
        if recipe is not None:
            recipe = _resolve_recipe(recipe)  # once: make_env and the policy keys read the same one
        self.recipe = recipe
        self.observation_mode = observation
        options.setdefault("num_threads", 1)  # one world: a thread pool only adds hand-over cost
        self._env = make_env(map=map, robot=robot, num_envs=1, seed=seed, recipe=recipe, **options)
        self._base = getattr(self._env, "base_env", self._env)
        if recipe is None:
            self.observation_space = self._raw_space()
        else:
            self._keys = self._policy_keys()
            boxes = self._policy_boxes()
            if observation == "dict":
                self.observation_space = spaces.Dict(boxes)
            else:
                self.observation_space = _box(np.concatenate([b.low.reshape(-1) for b in boxes.values()]),
                                              np.concatenate([b.high.reshape(-1) for b in boxes.values()]))
        self.action_space = spaces.Discrete(int(self._base.primitives.num_trajectories))
        self._td = None

    @property
    def unwrapped_env(self):
        """The underlying TorchRL env (the recipe's TransformedEnv, or the raw NavigationEnv)."""
        return self._env

    # -- spaces ------------------------------------------------------------------------
    def _policy_keys(self) -> list[str]:
        from tentarl.transforms import FRAMES_KEY

        return [FRAMES_KEY, *self.recipe.observation.vector_keys]

    def _map_diagonal(self) -> float:
        diag = 0.0
        for m in self._base.maps:
            (x0, x1), (y0, y1) = m.bounds
            diag = max(diag, math.hypot(x1 - x0, y1 - y0))
        return diag

    def _policy_boxes(self) -> dict[str, spaces.Box]:
        from tentarl.transforms import (FRAMES_KEY, SURROUND_KEY, WALKER_FEATURES, WALKERS_FORECAST_KEY, WALKERS_KEY,
                                        walker_bounds)

        spec = self._env.observation_spec
        boxes = {}
        for key in self._keys:
            shape = tuple(spec[key].shape[1:])
            bounds = _spec_bounds(spec[key])
            if bounds is None:
                if key in (FRAMES_KEY, SURROUND_KEY):  # every observation variant is normalised to [0, 1]
                    bounds = np.zeros(shape), np.ones(shape)
                elif key == "target":  # (distance, bearing)
                    bounds = np.array([0.0, -math.pi]), np.array([self._map_diagonal(), math.pi])
                elif key == WALKERS_KEY:  # per slot (x, y) within the range, (vx, vy) unbounded, present 0/1
                    bounds = tuple(b.numpy() for b in walker_bounds(shape[0] // len(WALKER_FEATURES)))
                elif key == WALKERS_FORECAST_KEY:  # positions ahead relative to the robot: unbounded
                    bounds = np.full(shape, -np.inf), np.full(shape, np.inf)
                elif key == "previous_action":  # a row of the action table
                    table = self._base.primitives.actions.double().numpy()
                    bounds = table.min(axis=0), table.max(axis=0)
                else:
                    raise ValueError(f"no finite bounds known for the policy input {key!r}")
            boxes[key] = _box(np.broadcast_to(bounds[0], shape).copy(), np.broadcast_to(bounds[1], shape).copy())
        return boxes

    def _raw_space(self) -> spaces.Dict:
        base = self._base
        b = base.lidar.num_beams
        d = base.depth_camera.num_rays if base.depth_camera is not None else 0
        p = base.pedestrian_sim.num_pedestrians
        inf = np.float32(np.inf)

        def box(*shape, low=-inf, high=inf):
            return spaces.Box(low=low, high=high, shape=shape, dtype=np.float32)

        return spaces.Dict(
            {
                "lidar_ranges": box(b, low=0.0, high=np.float32(base.lidar.range_max)),
                "lidar_points": box(b, 3),
                "lidar_valid": spaces.MultiBinary(b),
                "depth_points": box(d, 3),
                "depth_valid": spaces.MultiBinary(d),
                "robot_pose": box(3),
                "robot_velocity": box(2),
                "goal": box(2),
                "pedestrians": box(p, 4),
                "pedestrians_active": spaces.MultiBinary(p),
            }
        )

    # -- observations ------------------------------------------------------------------
    def _obs(self, td) -> Any:
        if self.recipe is None:
            return self._raw_obs(td)
        parts = {k: td[k][0].detach().cpu().numpy().astype(np.float32) for k in self._keys}
        if self.observation_mode == "dict":
            return {k: np.clip(v, self.observation_space[k].low, self.observation_space[k].high) for k, v in parts.items()}
        flat = np.concatenate([v.reshape(-1) for v in parts.values()])
        return np.clip(flat, self.observation_space.low, self.observation_space.high)

    def _raw_obs(self, td) -> dict[str, np.ndarray]:
        s = td["sensors"]
        ranges = s["lidar_ranges"][0].numpy().astype(np.float32).copy()
        ranges[np.isposinf(ranges)] = self._base.lidar.range_max  # no return: the range limit
        ranges[np.isnan(ranges)] = 0.0  # no reading (below range_min or dropped)
        return {
            "lidar_ranges": ranges,
            "lidar_points": np.nan_to_num(s["lidar_points"][0].numpy().astype(np.float32), posinf=0.0, neginf=0.0),
            "lidar_valid": s["lidar_valid"][0].numpy().astype(np.int8),
            "depth_points": np.nan_to_num(s["depth_points"][0].numpy().astype(np.float32), posinf=0.0, neginf=0.0),
            "depth_valid": s["depth_valid"][0].numpy().astype(np.int8),
            "robot_pose": td["robot_pose"][0].numpy().astype(np.float32),
            "robot_velocity": td["robot_velocity"][0].numpy().astype(np.float32),
            "goal": td["goal"][0].numpy().astype(np.float32),
            "pedestrians": td["pedestrians"][0].numpy().astype(np.float32),
            "pedestrians_active": td["pedestrians_active"][0].numpy().astype(np.int8),
        }

    @staticmethod
    def _info(td) -> dict[str, Any]:
        m = td["metrics"]
        return {k: m[k][0, 0].item() for k in m.keys()}

    # -- gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Starts an episode (``seed`` reseeds the env's generator)."""
        super().reset(seed=seed)
        if seed is not None:
            self._env.set_seed(int(seed))
        td = self._env.reset()
        self._td = td
        return self._obs(td), self._info(td)

    def step(self, action):
        """Holds action ``action`` (a row of the (v, w) table) for ``action_duration``."""
        if self._td is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        td = self._td.clone(False)
        td.set("action", torch.tensor([int(action)], dtype=torch.int64))
        out = self._env.step(td)["next"]
        self._td = out
        terminated, truncated = bool(out["terminated"][0, 0]), bool(out["truncated"][0, 0])
        info = self._info(out)
        if terminated or truncated:
            info["is_success"] = bool(info.get("success", False))
        return self._obs(out), float(out["reward"][0, 0]), terminated, truncated, info

    def close(self) -> None:
        """Closes the underlying env."""
        if not self._env.is_closed:
            self._env.close()


def register() -> None:
    """Registers ``tentarl/Navigation-v0`` with gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="tentarl.envs.gym_env:NavigationGymEnv")
