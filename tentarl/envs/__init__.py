"""Environments: the batched MuJoCo :class:`NavigationEnv` and its factory :func:`make_env`.

Importing this package also registers the one-world gymnasium environment
``tentarl/Navigation-v0`` (:mod:`tentarl.envs.gym_env`).

Examples:
    >>> from tentarl.envs import make_env
    >>> env = make_env(map="t0s", robot="turtlebot3", num_envs=2, seed=0)
    >>> env.num_envs, env.lidar.num_beams
    (2, 360)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from tentarl.envs.config import EnvConfig, load_env_config
from tentarl.envs.navigation import NavigationEnv
from tentarl.sim.maps import MapSpec

__all__ = ["NavigationEnv", "EnvConfig", "load_env_config", "make_env"]


def _resolve_maps(map: Any, num_envs: int | None) -> list[MapSpec]:
    from tentarl.sim.maps import load_map

    def one(m: Any) -> MapSpec:
        if isinstance(m, MapSpec):
            return m
        if isinstance(m, (str, Path)):
            return load_map(m)
        raise ValueError(f"map: expected a name, path or MapSpec, got {m!r}")

    if isinstance(map, (str, Path, MapSpec)):
        spec = one(map)
        n = 1 if num_envs is None else num_envs
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        return [spec] * n
    if isinstance(map, Sequence):
        specs: list[MapSpec] = []
        cache: dict[Any, MapSpec] = {}
        for m in map:
            key = m if isinstance(m, (str, Path)) else id(m)
            if key not in cache:
                cache[key] = one(m)
            specs.append(cache[key])
        if not specs:
            raise ValueError("map: empty list")
        if num_envs is not None and num_envs != len(specs):
            if num_envs % len(specs):
                raise ValueError(
                    f"num_envs ({num_envs}) must equal or be a multiple of the number of maps ({len(specs)})"
                )
            specs = specs * (num_envs // len(specs))
        return specs
    raise ValueError(f"map: expected a name, path, MapSpec or a list of them, got {map!r}")


def make_env(
    map: str | Path | MapSpec | Sequence[str | Path | MapSpec] = "t0s",
    robot: str = "turtlebot3",
    num_envs: int | None = 1,
    seed: int = 0,
    device: torch.device | str = "cpu",
    *,
    config: EnvConfig | str | Path | None = None,
    **options: Any,
) -> NavigationEnv:
    """Builds a :class:`NavigationEnv`.

    Args:
        map: a map name (``"t0s"``...), a YAML path, a :class:`tentarl.sim.maps.MapSpec`, or a
            list of them (one per world, or cycled to ``num_envs``).
        robot: robot name (``"turtlebot3"`` or ``"stretch"``) or config path.
        num_envs: number of worlds ``N`` (``None`` with a list: one world per entry).
        seed: seed of the env's generator.
        device: device of the output tensors.
        config: an :class:`EnvConfig`, or the name/path of an env YAML (default ``"default"``).
        **options: overrides of :class:`EnvConfig` fields (e.g. ``max_steps=500``,
            ``use_depth_camera=False``, ``num_threads=1``).

    Examples:
        >>> from tentarl.envs import make_env
        >>> env = make_env(map=["t0s", "t1s"], num_envs=4, max_steps=100, use_depth_camera=False)
        >>> [m.name for m in env.maps], env.config.max_steps
        (['t0s', 't1s', 't0s', 't1s'], 100)
    """
    if config is None or isinstance(config, (str, Path)):
        config = load_env_config(config or "default")
    if not isinstance(config, EnvConfig):
        raise ValueError(f"config: expected an EnvConfig, a name or a path, got {config!r}")
    if options:
        config = config.replace(**options)
    maps = _resolve_maps(map, num_envs)
    env = NavigationEnv(maps, robot=robot, config=config, seed=seed, device=device)
    env.set_seed(seed)
    return env


from tentarl.envs import gym_env as _gym_env  # noqa: E402  (registers tentarl/Navigation-v0)

_gym_env.register()
