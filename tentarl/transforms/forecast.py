"""Where the walkers a policy reads will be: their slots forecast by the walkers' social force model.

:class:`ForecastWalkers` reads walker slots (``"walkers"``: the ground truth or a LiDAR tracker's,
:func:`~tentarl.transforms.privileged.walkers_in_robot_frame` rows), turns them back into the
world frame, forecasts them among the map's walls and obstacles with
:meth:`tentarl.sim.pedestrians.PedestrianSimulator.forecast` on a simulator of tracked walkers
(:meth:`~tentarl.sim.pedestrians.PedestrianSimulator.for_tracks`: the intentions read back from
the slots' motion, no groups or routes, the robot left out), and writes each slot's forecast
position at ``horizons`` steps ahead, relative to the robot now, in its frame. A slot without a
walker stays zero. The slots' order (nearest first) is kept, so slot ``k`` of the forecast is the
walker of slot ``k`` of the input.

It runs in the env, step by step, after the transform that writes the slots; stored rollouts
already hold its output.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

from tentarl.transforms.privileged import WALKER_FEATURES, walkers_in_world_frame

__all__ = ["ForecastWalkers"]


class ForecastWalkers(Transform):
    """Writes the walker slots' forecast positions, flat ``[N, slots * len(horizons) * 2]`` (one world per map).

    Per slot, per horizon (in the order given): ``(x, y)`` of the walker's forecast position
    relative to the robot's present pose, in its frame (x ahead, y to the left).

    Args:
        maps: one map per world (the env's ``maps``), for the walls and obstacles.
        slots: the walker slots of ``in_key`` (>= 1).
        step_time: time between two env steps (s; ``env.config.action_duration``).
        horizons: steps ahead to write (each >= 1, increasing).
        in_key: the walker slots read (after the transform that writes them).
        out_key: output key.
        device: where the model runs (the env's pedestrian simulator's device, so that a CUDA env
            is not copied to the host every step).
        model_step: the model's longest integration step (s; its ``dt_internal``). ``None``: one
            step per env step: a third of the cost of the simulator's own 0.05 s, keeping most
            of the gain over constant velocity 3 s ahead (``benchmarks/bench_walker_forecast.py``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.transforms.forecast import ForecastWalkers
        >>> t = ForecastWalkers([load_map("t1d")], slots=2, step_time=0.25, horizons=(2, 4))
        >>> walkers = torch.tensor([[1.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])  # 1 m ahead, walking away
        >>> td = TensorDict({"robot_pose": torch.tensor([[-4.5, -2.1, 0.0]]), "robot_velocity": torch.zeros(1, 2),
        ...                  "walkers": walkers}, batch_size=[1])
        >>> [round(v, 2) for v in t._call(td)["walkers_forecast"][0].tolist()]  # 0.5 s and 1 s ahead; slot 2 empty
        [1.25, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, maps: Sequence, *, slots: int, step_time: float, horizons: Sequence[int] = (10, 20),
                 in_key: str = "walkers", out_key: str = "walkers_forecast", device: str | torch.device = "cpu",
                 model_step: float | None = None) -> None:
        from tentarl.sim.pedestrians import PedestrianSimulator

        if isinstance(slots, bool) or not isinstance(slots, int) or slots < 1:
            raise ValueError(f"ForecastWalkers: slots must be an int >= 1, got {slots!r}")
        if not (isinstance(step_time, (int, float)) and math.isfinite(step_time) and step_time > 0):
            raise ValueError(f"ForecastWalkers: step_time must be a finite number > 0, got {step_time!r}")
        horizons = tuple(horizons)
        if (not horizons or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in horizons)
                or list(horizons) != sorted(set(horizons))):
            raise ValueError(f"ForecastWalkers: horizons must be increasing ints >= 1 (steps ahead), got {list(horizons)}")
        super().__init__(in_keys=["robot_pose", "robot_velocity", in_key], out_keys=[out_key])
        self.slots, self.step_time, self.horizons = slots, float(step_time), horizons
        step = self.step_time if model_step is None else model_step
        if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
            raise ValueError(f"ForecastWalkers: model_step must be a finite number > 0 or None, got {model_step!r}")
        self.tracks = PedestrianSimulator.for_tracks(list(maps), slots, dt_internal=float(step), device=device)

    def _forecast(self, td: TensorDictBase) -> TensorDictBase:
        missing = [k for k in self.in_keys if k not in td.keys(True, True)]
        if missing:
            raise KeyError(f"ForecastWalkers: the env gives no {missing}; it reads {self.in_keys} (put it after the "
                           "transform that writes the walker slots)")
        pose, velocity, slots = (td.get(k) for k in self.in_keys)
        width, worlds = self.slots * len(WALKER_FEATURES), self.tracks.num_worlds
        if tuple(pose.shape[:-1]) != (worlds,):
            raise ValueError(f"ForecastWalkers: {self.in_keys[0]!r} of shape {list(pose.shape)} for {worlds} maps; "
                             f"it forecasts a batch of one world per map, [{worlds}, 3]")
        if tuple(slots.shape) != (worlds, width):
            raise ValueError(f"ForecastWalkers: {self.in_keys[2]!r} must be [{worlds}, {width}] ({self.slots} slots), "
                             f"got {list(slots.shape)}")
        for key, value in zip(self.in_keys, (pose, velocity, slots)):
            if not bool(torch.isfinite(value).all()):
                raise ValueError(f"ForecastWalkers: {key!r} holds non-finite values (nan or inf)")
        kw = dict(dtype=self.tracks.dtype, device=self.tracks.device)
        pose64, velocity64 = pose.to(**kw), velocity.to(**kw)
        rows = slots.to(**kw).unflatten(-1, (self.slots, len(WALKER_FEATURES)))
        xy, v, present = walkers_in_world_frame(pose64, velocity64, rows)
        ahead, _ = self.tracks.forecast(self.horizons[-1], self.step_time, positions=xy, velocities=v, active=present)
        at = ahead[:, [h - 1 for h in self.horizons]]  # [N, H, S, 2]
        d = at - pose64[:, None, None, :2]
        cos, sin = torch.cos(pose64[:, None, None, 2]), torch.sin(pose64[:, None, None, 2])
        local = torch.stack([cos * d[..., 0] + sin * d[..., 1], -sin * d[..., 0] + cos * d[..., 1]], -1)
        local = torch.where(present[:, None, :, None], local, 0.0)  # [N, H, S, 2]
        out = local.permute(0, 2, 1, 3).reshape(worlds, -1)  # per slot, per horizon
        td.set(self.out_keys[0], out.to(device=slots.device, dtype=slots.dtype))
        return td

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._forecast(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._forecast(tensordict_reset)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError("ForecastWalkers forecasts walkers step by step in an env; it does not run on stored data "
                           "(stored rollouts already hold its output)")

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        slots = observation_spec[self.in_keys[2]]
        observation_spec[self.out_keys[0]] = Unbounded(
            shape=(*slots.shape[:-1], self.slots * len(self.horizons) * 2), dtype=slots.dtype, device=slots.device)
        return observation_spec

    def __repr__(self) -> str:
        return f"ForecastWalkers(slots={self.slots}, horizons={list(self.horizons)}, out_key={self.out_keys[0]!r})"
