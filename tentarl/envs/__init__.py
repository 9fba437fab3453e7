"""Environments: the batched MuJoCo :class:`NavigationEnv` and its factory :func:`make_env`.

:func:`make_env` is the one builder of a policy's environment: with ``recipe=`` it returns the
raw env wrapped in the recipe's observation transforms, as training, evaluation, export and
the gymnasium adapter use it; without, the raw :class:`NavigationEnv` (planners read that).

Importing this package also registers the one-world gymnasium environment
``tentarl/Navigation-v0`` (:mod:`tentarl.envs.gym_env`).

Examples:
    >>> from tentarl.envs import make_env
    >>> env = make_env(map="t0s", robot="turtlebot3", num_envs=2, seed=0)
    >>> env.num_envs, env.lidar.num_beams
    (2, 360)
    >>> policy_env = make_env(map="t0s", num_envs=2, seed=0, recipe="laser_fc")
    >>> policy_env.observation_spec["observation"].shape, policy_env.base_env.config.use_depth_camera
    (torch.Size([2, 450]), False)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from tentarl.envs.config import EnvConfig, load_env_config
from tentarl.envs.navigation import NavigationEnv
from tentarl.envs.sync_free import SyncFreeTransformedEnv
from tentarl.sim.maps import MapSpec

__all__ = ["NavigationEnv", "EnvConfig", "SyncFreeTransformedEnv", "load_env_config", "make_env"]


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
    robot: str | None = None,
    num_envs: int | None = 1,
    seed: int = 0,
    device: torch.device | str = "cpu",
    *,
    recipe: Any = None,
    config: EnvConfig | str | Path | None = None,
    backend: str = "mujoco",
    sync_free: bool | None = None,
    **options: Any,
):
    """Builds a :class:`NavigationEnv`, or with ``recipe`` the recipe's policy environment.

    With ``recipe`` the result is ``SyncFreeTransformedEnv(NavigationEnv, Compose(InitTracker(),
    *observation transforms, RewardSum()))`` (a ``TransformedEnv`` whose step-and-reset reads
    nothing back from a ``sync_free`` env, :mod:`tentarl.envs.sync_free`): it writes the policy inputs (``"observation"``,
    ``"target"``, ``"previous_action"``), ``"is_init"`` and ``"episode_reward"``. The sensors
    follow the observation: the depth camera is cast only when the observation reads it
    (the Tentabot occupancy values with ``"depth"`` in ``observation.sensors``), in training
    and evaluation alike.

    Args:
        map: a map name (``"t0s"``...), a YAML path, a :class:`tentarl.sim.maps.MapSpec`, or a
            list of them (one per world, or cycled to ``num_envs``).
        robot: robot name (``"turtlebot3"``, ``"turtlebot3_reverse"`` or ``"stretch"``) or config path; default: the
            recipe's, else ``"turtlebot3"``.
        num_envs: number of worlds ``N`` (``None`` with a list: one world per entry).
        seed: seed of the env's generator.
        device: device of the output tensors.
        recipe: a recipe name (``configs/recipe``), a :class:`tentarl.training.TrainConfig` or a
            :class:`tentarl.models.PolicySpec` (what a checkpoint carries).
        config: the env settings: an :class:`EnvConfig`, ``"default"`` or a YAML path; default:
            a TrainConfig recipe's ``env``, else the defaults.
        backend: the physics backend: ``"mujoco"`` (MuJoCo C on the CPU) or ``"warp"`` (MuJoCo
            Warp on ``device``; the ``warp`` extra), see :mod:`tentarl.envs.backends`.
        sync_free: no step or reset waits for the device (:class:`NavigationEnv`'s
            ``sync_free``; ``None``: on with a CUDA device-resident backend).
        **options: overrides of :class:`EnvConfig` fields (e.g. ``max_steps=500``,
            ``use_depth_camera=False``, ``num_threads=1``).

    Raises:
        ValueError: for an unknown option, recipe or map, a robot other than the recipe's, or
            ``use_depth_camera`` contradicting the recipe's observation.

    Examples:
        >>> from tentarl.envs import make_env
        >>> env = make_env(map=["t0s", "t1s"], num_envs=4, max_steps=100, use_depth_camera=False)
        >>> [m.name for m in env.maps], env.config.max_steps
        (['t0s', 't1s', 't0s', 't1s'], 100)
    """
    if recipe is not None:
        recipe = _resolve_recipe(recipe)
        if robot is not None and robot != recipe.robot:
            raise ValueError(f"robot={robot!r} but recipe {_recipe_name(recipe)!r} drives {recipe.robot!r}")
        robot = recipe.robot
        if config is None:
            config = getattr(recipe, "env", None)
    if config is None or isinstance(config, (str, Path)):
        config = load_env_config(config or "default")
    if not isinstance(config, EnvConfig):
        raise ValueError(f"config: expected an EnvConfig, a name or a path, got {config!r}")
    if recipe is not None:
        wants = recipe.observation.uses_depth
        if options.get("use_depth_camera", wants) != wants:
            raise ValueError(
                f"use_depth_camera={options['use_depth_camera']} contradicts recipe {_recipe_name(recipe)!r}, "
                f"whose observation {'reads' if wants else 'does not read'} the depth camera"
            )
        options["use_depth_camera"] = wants
    if options:
        config = config.replace(**options)
    maps = _resolve_maps(map, num_envs)
    env = NavigationEnv(maps, robot=robot or "turtlebot3", config=config, seed=seed, device=device, backend=backend,
                        sync_free=sync_free)
    env.set_seed(seed)
    if recipe is None:
        return env
    from torchrl.envs import Compose, InitTracker, RewardSum

    from tentarl.transforms import build_observation_transforms

    observation = build_observation_transforms(recipe.observation, env, robot=recipe.robot)
    return SyncFreeTransformedEnv(env, Compose(InitTracker(), *observation,
                                       RewardSum(in_keys=["reward"], out_keys=["episode_reward"])))


def _recipe_name(recipe: Any) -> str:
    """The name of a resolved recipe (a TrainConfig's ``recipe_name`` or a PolicySpec's ``recipe``)."""
    return getattr(recipe, "recipe_name", None) or getattr(recipe, "recipe", "custom")


def _resolve_recipe(recipe: Any) -> Any:
    if isinstance(recipe, str):
        from tentarl.training.config import recipe_config

        return recipe_config(recipe)
    if not (hasattr(recipe, "observation") and hasattr(recipe, "robot")):
        raise ValueError(f"recipe: expected a recipe name, a TrainConfig or a PolicySpec, got {recipe!r}")
    return recipe


from tentarl.envs import gym_env as _gym_env  # noqa: E402  (registers tentarl/Navigation-v0)

_gym_env.register()
