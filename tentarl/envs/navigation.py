"""NavigationEnv: N worlds of robot navigation as one batched TorchRL env.

One step of all ``N`` worlds (``batch_size = [N]``):

1. the action index picks a row ``(v, w)`` of ``env.primitives.actions``; the body-frame drive
   actuators get it as their velocity targets, once;
2. physics: the backend (:mod:`tentarl.envs.backends`; MuJoCo C by default: one
   ``mj_step(model, data, nstep)`` for all worlds, 0.15 s = 15 steps of 0.01 s) advances every
   world; meanwhile (in a worker thread) the pedestrians advance by ``action_duration``
   (:class:`tentarl.sim.pedestrians.PedestrianSimulator`); their bodies hold their
   start-of-action poses during the action and then move to the new ones;
3. sensing: geom poses and contacts at the final state, then the LiDAR and depth rays (cast by
   the backend); hits become points in the sensor frame and then in R through the transforms of
   the robot's kinematic chain (pytorch-kinematics, :class:`tentarl.sensors.mount.SensorMounts`);
4. outcome (:mod:`tentarl.envs.terminations`): success, failure (contact or too close) or
   timeout, with the precedence documented there;
5. reward (:mod:`tentarl.envs.rewards`): the named terms progress, step, goal, failure,
   timeout, and ``reward`` their sum.

Devices: with the default MuJoCo C backend the env's state and computation live on the CPU in
float64 and the outputs move to ``device`` at the end (bit for bit what they always were). With
a device-resident backend (``backend="warp"``: ``env.device_resident``) all of the above runs in
torch on the backend's device, which is ``device``: the episode state, the generator of the
start/goal draws, pedestrians and sensor noise, the pedestrians, the sensor processing, the
outcomes, the reward terms and the action table; the backend takes and returns torch tensors
there and nothing is read back to the host in a step (tests/test_device_resident.py). The
state stays float64 as on the C path; what MJWarp computes (poses, contacts, ray distances) is
float32. ``sync_free`` (the default on CUDA) also keeps partial resets from waiting for the
device, at the price of drawing starts/goals for every world of a map (see :class:`NavigationEnv`).

Output keys (all float32 unless said; positions in each map's own frame unless "R"):

- ``("sensors", "lidar_ranges")`` [N, B] m (+inf no return, nan dropped or closer than
  ``range_min``); ``("sensors", "lidar_points")`` [N, B, 3] in R; ``("sensors", "lidar_valid")``
  [N, B] bool; ``("sensors", "lidar_pedestrian")`` [N, B] bool (a valid return off a walker, as a
  perfect people classifier would mark it); ``("sensors", "depth_points")`` [N, D, 3] in R; ``("sensors", "depth_valid")``
  [N, D] bool (floor points z <= 0.05 m are not valid). Invalid points are zeros.
- ``"robot_pose"`` [N, 3] (x, y, yaw in [-pi, pi)); ``"robot_velocity"`` [N, 2] measured (v, w);
  ``"goal"`` [N, 2]; ``"pedestrians"`` [N, P, 4] (x, y, vx, vy; inactive rows zero);
  ``"pedestrians_active"`` [N, P] bool.
- ``("metrics", ...)``: the outcome ``success``, ``failure``, ``timeout`` [N, 1] bool (exactly
  one true at the step an episode ends) and the failure's causes ``contact``, ``too_close``,
  ``pedestrian`` [N, 1] bool; ``closest_obstacle`` [N, 1] (noise-free LiDAR distance to
  walls/obstacles, inf if none within range); ``closest_pedestrian`` [N, 1] (robot origin to
  nearest pedestrian centre, inf if none); ``path_length`` [N, 1] (m travelled this episode);
  ``step_count`` [N, 1] int64.
- ``("reward_terms", name)`` [N, 1] for ``progress``, ``step``, ``goal``, ``failure``,
  ``timeout``, ``personal_space``; ``"reward"`` [N, 1], their sum; ``"done"``, ``"terminated"``, ``"truncated"``
  [N, 1] bool.

Examples:
    >>> import torch
    >>> from tentarl.envs import make_env
    >>> env = make_env(map="t0s", num_envs=2, seed=0)
    >>> td = env.reset()
    >>> td["sensors", "lidar_ranges"].shape, td["sensors", "depth_points"].shape
    (torch.Size([2, 360]), torch.Size([2, 768, 3]))
    >>> td["action"] = torch.full((2,), env.primitives.rest_action_index)
    >>> out = env.step(td)["next"]
    >>> out["reward"].shape, out["metrics", "step_count"].view(-1).tolist()
    (torch.Size([2, 1]), [1, 1])
    >>> torch.allclose(out["reward"], sum(out["reward_terms"].values()))
    True
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from tentarl.envs.backends import RaySet, make_backend
from tentarl.envs.config import EnvConfig, load_env_config
from tentarl.envs.rewards import REWARD_TERMS, RewardInputs, reward_terms, total_reward
from tentarl.envs.terminations import OUTCOME_KEYS, StepOutcome, step_outcome
from tentarl.primitives import MotionPrimitives
from tentarl.sensors.depth import castable_pixels, depth_directions, process_depth, scatter_pixels
from tentarl.sensors.lidar import lidar_directions, process_lidar
from tentarl.sim.maps import MapSpec, check_map_list
from tentarl.sim.pedestrians import walker_heading
from tentarl.sim.robots import Robot, load_robot

__all__ = ["NavigationEnv"]


@functools.lru_cache(maxsize=None)
def _primitives(preset: str) -> MotionPrimitives:
    # integrating the table takes ~0.1-1 s; the (frozen) result is shared by all envs
    return MotionPrimitives.from_preset(preset)


def _bool_spec(shape, device) -> Categorical:
    return Categorical(2, shape=torch.Size(shape), dtype=torch.bool, device=device)


class NavigationEnv(EnvBase):
    """Batched robot navigation among static obstacles and pedestrians (TorchRL ``EnvBase``).

    Args:
        maps: one :class:`tentarl.sim.maps.MapSpec` per world (worlds may hold different maps).
        robot: robot name (``"turtlebot3"``, ``"turtlebot3_reverse"``, ``"stretch"``), config path or
            :class:`tentarl.sim.robots.Robot`.
        config: an :class:`tentarl.envs.config.EnvConfig` (default: ``configs/env/default.yaml``).
        seed: seed of the env's generator (starts, goals, pedestrians, sensor noise).
        device: device of the output tensors (with ``backend="warp"`` also of the backend and of
            the env's own state and computation).
        backend: the physics backend's name (:data:`tentarl.envs.backends.BACKENDS`).
        sync_free: (device-resident backends only) never wait for the device in a step or a
            reset: a partial reset draws starts and goals for every world of a map and keeps
            those of the reset worlds, and the pedestrians draw random goals at every sub-step
            (:class:`tentarl.sim.pedestrians.PedestrianSimulator`). The same distributions,
            another use of the generator. ``None``: on for a CUDA device, off elsewhere (where
            the draws are then those of the C backend).

    Attributes:
        maps: the maps, one per world.
        num_envs: ``N``.
        robot: the :class:`tentarl.primitives.RobotPreset` of the robot.
        robot_model: the :class:`tentarl.sim.robots.Robot` (MJCF, drive, sensors, mounts).
        primitives: the :class:`tentarl.primitives.MotionPrimitives` (action table).
        lidar: the :class:`tentarl.sensors.lidar.LidarConfig` (``.num_beams``, ``.angles``...).
        depth_camera: the :class:`tentarl.sensors.depth.DepthCameraConfig` or None.
        lidar_origin: ``(x, y)`` of the LiDAR in R (m), from the robot's kinematic chain.
        physics: the backend object (:mod:`tentarl.envs.backends`).
        device_resident: the env's state and computation live on the backend's device.
        sync_free: no step or reset waits for the device (``sync_free`` above).

    Examples:
        >>> import torch
        >>> from tentarl.envs import NavigationEnv
        >>> from tentarl.sim.maps import load_map
        >>> env = NavigationEnv([load_map("t0s"), load_map("t0d")], robot="turtlebot3", seed=1)
        >>> env.batch_size, env.action_spec.space.n
        (torch.Size([2]), 105)
        >>> r = env.rollout(3, break_when_any_done=False)
        >>> r["next", "robot_pose"].shape
        torch.Size([2, 3, 3])
    """

    def __init__(
        self,
        maps: Sequence[MapSpec],
        *,
        robot: str | Robot = "turtlebot3",
        config: EnvConfig | None = None,
        seed: int = 0,
        device: torch.device | str = "cpu",
        backend: str = "mujoco",
        sync_free: bool | None = None,
    ) -> None:
        maps = check_map_list(maps)
        self.config = config if config is not None else load_env_config("default")
        if not isinstance(self.config, EnvConfig):
            raise ValueError(f"config: expected an EnvConfig, got {type(self.config).__name__}")
        super().__init__(device=device, batch_size=torch.Size([len(maps)]))
        self.maps = maps
        self.num_envs = len(maps)
        self._build_robot(robot)
        self.physics = make_backend(backend, maps, self.robot_model, self.config, device=device)
        #: the env's own state lives on the backend's device (``backend="warp"``), see the module docstring
        self.device_resident = bool(getattr(self.physics, "device_resident", False))
        self._sim_device = torch.device(self.physics.device) if self.device_resident else torch.device("cpu")
        if sync_free is not None and not isinstance(sync_free, bool):
            raise ValueError(f"sync_free: expected a bool or None, got {sync_free!r}")
        if sync_free and not self.device_resident:
            raise ValueError(f"sync_free=True needs a device-resident backend ('warp'), got backend={backend!r}")
        #: no step or reset waits for the device (see ``sync_free`` above)
        self.sync_free = self._sim_device.type == "cuda" if sync_free is None else sync_free
        if self.device_resident:
            self._actions_t = self.primitives.actions.to(self._sim_device, torch.float64)
        self._build_sensors()
        self._build_pedestrians()
        self._build_episode_state(seed)
        #: the seed the env was built with (transforms with draws of their own derive theirs from it)
        self.initial_seed = int(seed)
        #: seconds spent per stage when profiling (set to ``{}`` to start; see benchmarks/bench_env.py)
        self.timings: dict[str, float] | None = None
        self._make_specs()

    # ------------------------------------------------------------------ builders
    def _build_robot(self, robot: str | Robot) -> None:
        self.robot_model = load_robot(robot)
        self.robot = self.robot_model.preset
        self.primitives = _primitives(self.robot.name)
        self._actions = self.primitives.actions.to(torch.float64).numpy()

    def _build_sensors(self) -> None:
        """Ray directions in the sensor frames and the sensor -> R transforms."""
        self.lidar = self.robot_model.config.lidar
        self.depth_camera = self.robot_model.config.depth_camera
        self._use_depth = self.depth_camera is not None and self.config.use_depth_camera
        self._lidar_dirs = lidar_directions(self.lidar)  # [B, 3] float64
        self._lidar_rays = RaySet(site=self.lidar.site, directions=self._lidar_dirs.numpy(),
                                  cutoff=self.lidar.range_max)
        self._mounts = self.robot_model.mounts
        self._static_T = self._mounts.transforms() if self._mounts.is_static else None
        initial = self.robot_model.initial_joint_positions()
        rest = self._static_T or self._mounts.transforms(
            {j: torch.tensor([float(initial[j])]) for j in self._mounts.joint_names if j in initial})
        #: ``(x, y)`` of the LiDAR in R (m), at the robot's initial joint positions
        self.lidar_origin = tuple(float(v) for v in rest[self.lidar.site][0, :2, 3])
        self._depth_pixels = None  # cast only these pixels (None: all)
        if self.depth_camera is not None:
            self._depth_dirs = depth_directions(self.depth_camera)
            if self._static_T is not None:
                cam = self._static_T[self.depth_camera.site][0]
                self._depth_pixels = castable_pixels(self.depth_camera, self._depth_dirs, cam)
            cast = self._depth_dirs if self._depth_pixels is None else self._depth_dirs[self._depth_pixels]
            self._depth_rays = RaySet(site=self.depth_camera.site, directions=np.ascontiguousarray(cast.numpy()),
                                      cutoff=self.depth_camera.cutoff)
        if self.device_resident:  # the constants of the sensor processing on the device, once
            dev = self._sim_device
            self._lidar_dirs = self._lidar_dirs.to(dev)
            if self._static_T is not None:
                self._static_T = {k: v.to(dev) for k, v in self._static_T.items()}
            if self.depth_camera is not None:
                self._depth_dirs = self._depth_dirs.to(dev)
                if self._depth_pixels is not None:
                    self._depth_pixels = self._depth_pixels.to(dev)

    def _build_pedestrians(self) -> None:
        from tentarl.sim.pedestrians import PedestrianSimulator

        self.pedestrian_sim = PedestrianSimulator(
            self.maps,
            avoid_walls=self.config.pedestrians_avoid_walls,
            react_to_robot=self.config.pedestrians_react_to_robot,
            react_probability=self.config.pedestrians_react_probability,
            device=self._sim_device,
            sync_free=self.sync_free,
        )
        self._num_ped = self.pedestrian_sim.num_pedestrians
        # a worker thread overlaps the CPU's physics and pedestrians; CUDA work is queued anyway
        threaded = self.config.num_threads > 1 and self._sim_device.type == "cpu"
        self._ped_pool = ThreadPoolExecutor(max_workers=1) if threaded else None
        if self.device_resident:
            self._ped_yaw = torch.zeros(self.num_envs, self._num_ped, dtype=torch.float64, device=self._sim_device)
        else:
            self._ped_yaw = np.zeros((self.num_envs, self._num_ped))

    def _build_episode_state(self, seed: int) -> None:
        n, dev = self.num_envs, self._sim_device
        # on the device of the state: CPU draws for the C backend; a CUDA generator on CUDA
        self._generator = torch.Generator(device=dev).manual_seed(int(seed))
        self._goal = torch.zeros(n, 2, dtype=torch.float64, device=dev)
        self._prev_dist = torch.zeros(n, dtype=torch.float64, device=dev)
        self._path_length = torch.zeros(n, dtype=torch.float64, device=dev)
        self._steps = torch.zeros(n, dtype=torch.int64, device=dev)
        self._prev_xy = torch.zeros(n, 2, dtype=torch.float64, device=dev)
        self._map_groups = self._group_maps(self.maps)
        if self.device_resident:
            self._map_groups_t = [(m, torch.as_tensor(w, device=dev)) for m, w in self._map_groups]

    # ------------------------------------------------------------------ MuJoCo C views (tests, tools)
    @property
    def mj_model(self):
        """The batched ``MjModel`` of the MuJoCo C backend."""
        return self.physics.mj_model

    @property
    def mj_data(self):
        """The batched ``MjData`` of the MuJoCo C backend."""
        return self.physics.mj_data

    @property
    def layout(self):
        """The :class:`tentarl.sim.mjcf.WorldLayout` of the MuJoCo C backend."""
        return self.physics.layout

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        n, b, dev = self.num_envs, self.lidar.num_beams, self.device
        d = self.depth_camera.num_rays if self.depth_camera is not None else 0
        p = self._num_ped
        sensors = Composite(
            lidar_ranges=Unbounded(shape=(n, b), device=dev),
            lidar_points=Unbounded(shape=(n, b, 3), device=dev),
            lidar_valid=_bool_spec((n, b), dev),
            lidar_pedestrian=_bool_spec((n, b), dev),
            depth_points=Unbounded(shape=(n, d, 3), device=dev),
            depth_valid=_bool_spec((n, d), dev),
            shape=(n,),
            device=dev,
        )
        metrics = Composite(
            **{k: _bool_spec((n, 1), dev) for k in OUTCOME_KEYS},
            closest_obstacle=Unbounded(shape=(n, 1), device=dev),
            closest_pedestrian=Unbounded(shape=(n, 1), device=dev),
            path_length=Unbounded(shape=(n, 1), device=dev),
            step_count=Unbounded(shape=(n, 1), dtype=torch.int64, device=dev),
            shape=(n,),
            device=dev,
        )
        terms = Composite({k: Unbounded(shape=(n, 1), device=dev) for k in REWARD_TERMS}, shape=(n,), device=dev)
        self.observation_spec = Composite(
            sensors=sensors,
            robot_pose=Unbounded(shape=(n, 3), device=dev),
            robot_velocity=Unbounded(shape=(n, 2), device=dev),
            goal=Unbounded(shape=(n, 2), device=dev),
            pedestrians=Unbounded(shape=(n, p, 4), device=dev),
            pedestrians_active=_bool_spec((n, p), dev),
            metrics=metrics,
            reward_terms=terms,
            shape=(n,),
            device=dev,
        )
        self.action_spec = Categorical(
            self.primitives.num_trajectories, shape=(n,), dtype=torch.int64, device=dev
        )
        self.reward_spec = Unbounded(shape=(n, 1), device=dev)
        self.done_spec = Composite(
            done=_bool_spec((n, 1), dev),
            terminated=_bool_spec((n, 1), dev),
            truncated=_bool_spec((n, 1), dev),
            shape=(n,),
            device=dev,
        )

    @staticmethod
    def _group_maps(maps: Sequence[MapSpec]) -> list[tuple[MapSpec, np.ndarray]]:
        groups: dict[int, list[int]] = {}
        first: dict[int, MapSpec] = {}
        for i, m in enumerate(maps):
            groups.setdefault(id(m), []).append(i)
            first.setdefault(id(m), m)
        return [(first[k], np.array(v)) for k, v in groups.items()]

    # ------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = int(torch.empty((), dtype=torch.int64).random_().item())
        self._generator.manual_seed(int(seed))

    # ------------------------------------------------------------------ simulation pieces
    def _place_pedestrians(self) -> None:
        if not self._num_ped:
            return
        sim = self.pedestrian_sim
        if self.device_resident:  # the same in torch on the device
            self._ped_yaw = walker_heading(sim.velocities, self._ped_yaw)
            self.physics.place_pedestrians(sim.positions, self._ped_yaw, sim.active)
            return
        self._ped_yaw = walker_heading(sim.velocities.numpy(), self._ped_yaw)
        self.physics.place_pedestrians(sim.positions.numpy(), self._ped_yaw, sim.active.numpy())

    def _sense(self, worlds: np.ndarray | torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        # worlds: cast only there (a partial reset: the other rows are discarded by EnvBase);
        # numpy indices for the C backend, an int64 tensor on the device when device-resident
        n, sdev = self.num_envs, self._sim_device
        rays = [self._lidar_rays] + ([self._depth_rays] if self._use_depth else [])
        tic = time.perf_counter()
        hits = self.physics.cast(rays, worlds=worlds)
        self._tick("ray_casts", tic)

        # only the sensed rows are post-processed; the others stay zero / no return
        if worlds is None:
            rows = slice(None)
        elif self.device_resident:
            rows = worlds
        else:
            rows = torch.from_numpy(np.asarray(worlds, dtype=np.int64))

        # sensor -> R transforms from the kinematic chain
        if self._static_T is not None:
            transforms = self._static_T
        else:
            transforms = self._mounts.transforms(self.physics.joint_positions(self._mounts.joint_names)[rows])
        gen = self._generator
        reading = process_lidar(
            torch.as_tensor(hits[0].dist)[rows], self._lidar_dirs, self.lidar, generator=gen,
            transform=transforms[self.lidar.site], dtype=torch.float32,
        )
        on_pedestrian = torch.as_tensor(hits[0].pedestrian)[rows]
        out = {
            "lidar_ranges": reading.ranges,
            "lidar_points": reading.points,
            "lidar_valid": reading.valid,
            "lidar_pedestrian": on_pedestrian.to(reading.valid.device) & reading.valid,
            "closest_any": reading.true_ranges.amin(dim=-1),
            "closest_obstacle": torch.where(on_pedestrian, math.inf, reading.true_ranges).amin(dim=-1),
            "closest_pedestrian_range": torch.where(on_pedestrian, reading.true_ranges, math.inf).amin(dim=-1),
        }
        dcount = self.depth_camera.num_rays if self.depth_camera is not None else 0
        m = n if worlds is None else len(worlds)
        if self._use_depth:
            dist = scatter_pixels(torch.as_tensor(hits[1].dist), self._depth_pixels, dcount)
            dr = process_depth(
                dist[rows], self._depth_dirs, self.depth_camera,
                generator=gen, transform=transforms[self.depth_camera.site],
                floor_z=self.depth_camera.floor_z, dtype=torch.float32,
            )
            out["depth_points"], out["depth_valid"] = dr.points, dr.valid
        else:
            out["depth_points"] = torch.zeros(m, dcount, 3, dtype=torch.float32, device=sdev)
            out["depth_valid"] = torch.zeros(m, dcount, dtype=torch.bool, device=sdev)
        if worlds is not None:
            for key, val in out.items():
                fill = math.inf if key in _INF_WHEN_UNSENSED else 0
                full = torch.full((n,) + val.shape[1:], fill, dtype=val.dtype, device=sdev)
                full[rows] = val
                out[key] = full
        return out

    def _closest_pedestrian(self, pose: torch.Tensor) -> torch.Tensor:
        """``[N]`` robot-centre to nearest-active-pedestrian-centre distance (m; ``inf``: none)."""
        sim = self.pedestrian_sim
        if not sim.active.shape[1]:
            return torch.full((self.num_envs,), math.inf, dtype=torch.float64, device=self._sim_device)
        gap = (sim.positions - pose[:, None, :2]).norm(dim=-1)
        return torch.where(sim.active, gap, math.inf).amin(dim=-1)

    def _observe(self, sensed: dict[str, torch.Tensor], pose: torch.Tensor, vel: torch.Tensor,
                 outcome: StepOutcome, terms: dict[str, torch.Tensor] | None,
                 closest_ped: torch.Tensor | None = None) -> TensorDict:
        n, dev = self.num_envs, self.device
        sim = self.pedestrian_sim
        peds = sim.state.to(torch.float64)
        active = sim.active
        sdev = self._sim_device
        if closest_ped is None:
            closest_ped = self._closest_pedestrian(pose)
        f32 = torch.float32
        if terms is None:
            terms = {k: torch.zeros(n, dtype=torch.float64, device=sdev) for k in REWARD_TERMS}
        td = TensorDict(
            {
                "sensors": TensorDict(
                    {
                        "lidar_ranges": sensed["lidar_ranges"].to(f32),
                        "lidar_points": sensed["lidar_points"].to(f32),
                        "lidar_valid": sensed["lidar_valid"],
                        "lidar_pedestrian": sensed["lidar_pedestrian"],
                        "depth_points": sensed["depth_points"].to(f32),
                        "depth_valid": sensed["depth_valid"],
                    },
                    batch_size=[n],
                ),
                "robot_pose": pose.to(f32),
                "robot_velocity": vel.to(f32),
                "goal": self._goal.to(f32),
                "pedestrians": peds.to(f32),
                "pedestrians_active": active.clone(),
                "metrics": TensorDict(
                    {
                        **outcome.as_metrics(),
                        "closest_obstacle": sensed["closest_obstacle"].to(f32)[:, None],
                        "closest_pedestrian": closest_ped.to(f32)[:, None],
                        "path_length": self._path_length.to(f32)[:, None],
                        "step_count": self._steps.clone()[:, None],
                    },
                    batch_size=[n],
                ),
                "reward_terms": TensorDict({k: v.to(f32)[:, None] for k, v in terms.items()}, batch_size=[n]),
            },
            batch_size=[n],
        )
        return td.to(dev) if dev is not None and dev != sdev else td

    def _pedestrian_step(self, num_threads: int, robot_xy: torch.Tensor | None) -> None:
        # OpenMP thread counts are per calling thread: keep the worker at the caller's setting
        if torch.get_num_threads() != num_threads:
            torch.set_num_threads(num_threads)
        self.pedestrian_sim.step(self.config.action_duration, robot_xy=robot_xy)

    def _tick(self, key: str, tic: float) -> float:
        now = time.perf_counter()
        if self.timings is not None:
            self.timings[key] = self.timings.get(key, 0.0) + now - tic
        return now

    def _advance(self, robot_xy: torch.Tensor | None) -> None:
        """Physics of one action, with the pedestrians advancing alongside in a worker thread."""
        # pedestrians (torch) advance in a worker thread while the physics steps the robots (the
        # GIL is released by both); during the action the pedestrian bodies hold their
        # start-of-action poses, the contact check and the sensors see them at their end poses
        tic = time.perf_counter()
        if self._ped_pool is not None and self._num_ped:
            job = self._ped_pool.submit(self._pedestrian_step, torch.get_num_threads(), robot_xy)
            self.physics.step()
            tic = self._tick("physics", tic)
            job.result()
            tic = self._tick("pedestrians", tic)
        else:
            self.physics.step()
            tic = self._tick("physics", tic)
            self.pedestrian_sim.step(self.config.action_duration, robot_xy=robot_xy)
            tic = self._tick("pedestrians", tic)
        self._place_pedestrians()
        self.physics.refresh()
        self._tick("physics", tic)

    # ------------------------------------------------------------------ EnvBase API
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        if self.device_resident:
            return self._reset_resident(tensordict)
        n = self.num_envs
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(n).to("cpu", torch.bool)
        if mask is None:
            mask = torch.ones(n, dtype=torch.bool)
        idx = torch.nonzero(mask).view(-1).numpy()
        gen = self._generator
        starts = torch.zeros(n, 3, dtype=torch.float64)
        for m, worlds in self._map_groups:
            sel = worlds[mask.numpy()[worlds]]
            if sel.size:
                s, g = m.sample_start_goal(gen, int(sel.size), dtype=torch.float64)
                starts[sel] = s
                self._goal[sel] = g
        self.physics.reset_robots(idx, starts[idx].numpy())
        self.pedestrian_sim.reset(mask, generator=gen)
        self._place_pedestrians()
        self.physics.refresh()
        pose, vel = self.physics.robot_state()
        self._restart_episodes(mask, pose)
        sensed = self._sense(None if idx.size == n else idx)
        td = self._observe(sensed, pose, vel, StepOutcome.none(n), None)
        false = torch.zeros(n, 1, dtype=torch.bool, device=self.device)
        td.set("done", false.clone())
        td.set("terminated", false.clone())
        td.set("truncated", false.clone())
        return td

    def _restart_episodes(self, mask: torch.Tensor, pose: torch.Tensor) -> None:
        """The episode state of the worlds in ``mask`` starts again at ``pose`` (the others keep theirs)."""
        dist = (pose[:, :2] - self._goal).norm(dim=-1)
        self._prev_dist = torch.where(mask, dist, self._prev_dist)
        self._path_length = torch.where(mask, torch.zeros_like(self._path_length), self._path_length)
        self._steps = torch.where(mask, torch.zeros_like(self._steps), self._steps)
        self._prev_xy = torch.where(mask[:, None], pose[:, :2], self._prev_xy)

    def _reset_resident(self, tensordict: TensorDictBase | None) -> TensorDictBase:
        """:meth:`_reset` on the device (``device_resident``): the same draws, in the same order.

        A full reset reads nothing back from the device. A partial one (``"_reset"``) selects
        the reset worlds of each map by a bool mask: the number of draws depends on how many
        there are, so on CUDA that selection would wait for the device; with :attr:`sync_free`
        (the CUDA default) every world of a map draws and only the reset ones keep their draw,
        and every world is sensed (EnvBase keeps the reset rows only).
        """
        n, dev = self.num_envs, self._sim_device
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(n).to(dev, torch.bool)
        full = mask is None
        if full:
            mask = torch.ones(n, dtype=torch.bool, device=dev)
        gen = self._generator
        starts = torch.zeros(n, 3, dtype=torch.float64, device=dev)
        for m, worlds in self._map_groups_t:
            if self.sync_free and not full:
                s, g = m.sample_start_goal(gen, int(worlds.numel()), dtype=torch.float64, device=dev)
                starts[worlds] = s  # reset_robots reads the rows of the mask only
                self._goal[worlds] = torch.where(mask[worlds][:, None], g, self._goal[worlds])
                continue
            sel = worlds if full else worlds[mask[worlds]]
            if sel.numel():
                s, g = m.sample_start_goal(gen, int(sel.numel()), dtype=torch.float64, device=dev)
                starts[sel] = s
                self._goal[sel] = g
        self.physics.reset_robots(mask, starts)
        self.pedestrian_sim.reset(mask, generator=gen)
        self._place_pedestrians()
        self.physics.refresh()
        pose, vel = self.physics.robot_state()
        self._restart_episodes(mask, pose)
        idx = None if full or self.sync_free else mask.nonzero().view(-1)
        sensed = self._sense(None if idx is None or idx.numel() == n else idx)
        td = self._observe(sensed, pose, vel, StepOutcome.none(n, device=dev), None)
        false = torch.zeros(n, 1, dtype=torch.bool, device=self.device)
        td.set("done", false.clone())
        td.set("terminated", false.clone())
        td.set("truncated", false.clone())
        return td

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        cfg = self.config
        if self.device_resident:  # the action table on the device: no host round trip
            vw = self._actions_t[tensordict.get("action").reshape(self.num_envs).to(self._sim_device)]
        else:
            action = tensordict.get("action").reshape(self.num_envs).to("cpu").numpy()
            vw = self._actions[action]  # [N, 2]
        self.physics.set_drive(vw[:, 0], vw[:, 1])
        self._advance(self._prev_xy if cfg.pedestrians_react_to_robot else None)

        pose, vel = self.physics.robot_state()
        sensed = self._sense()
        contact, pedestrian_contact = (torch.as_tensor(c) for c in self.physics.contacts())
        self._steps = self._steps + 1
        self._path_length = self._path_length + (pose[:, :2] - self._prev_xy).norm(dim=-1)
        self._prev_xy = pose[:, :2].clone()
        dist = (pose[:, :2] - self._goal).norm(dim=-1)
        outcome = step_outcome(
            goal_distance=dist, closest_range=sensed["closest_any"],
            closest_pedestrian_range=sensed["closest_pedestrian_range"], contact=contact,
            pedestrian_contact=pedestrian_contact, steps=self._steps, config=cfg,
        )
        closest_ped = self._closest_pedestrian(pose)
        terms = reward_terms(RewardInputs(previous_distance=self._prev_dist, distance=dist, outcome=outcome,
                                          closest_pedestrian=closest_ped), cfg)
        self._prev_dist = dist
        td = self._observe(sensed, pose, vel, outcome, terms, closest_ped)
        dev = self.device
        td.set("reward", total_reward(terms).to(torch.float32)[:, None].to(dev))
        td.set("terminated", outcome.terminated[:, None].to(dev))
        td.set("truncated", outcome.truncated[:, None].to(dev))
        td.set("done", (outcome.terminated | outcome.truncated)[:, None].to(dev))
        return td

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Stops the ray-cast and pedestrian threads and closes the env."""
        physics = getattr(self, "physics", None)
        if physics is not None:
            physics.close()
        pool = getattr(self, "_ped_pool", None)
        if pool is not None:
            pool.shutdown(wait=True)
            self._ped_pool = None
        try:
            super().close(raise_if_closed=raise_if_closed)
        except TypeError:  # pragma: no cover - older signature
            super().close()


# sensed entries that read "nothing within range" in worlds that were not cast
_INF_WHEN_UNSENSED = ("lidar_ranges", "closest_any", "closest_obstacle", "closest_pedestrian_range")
