"""NavigationEnv: N worlds of robot navigation in ONE MuJoCo model, as a batched TorchRL env.

One step of all ``N`` worlds (``batch_size = [N]``):

1. the action index picks a row ``(v, w)`` of ``env.primitives.actions``; the body-frame drive
   actuators get it as their velocity targets, once (``drive_forward = v``, ``drive_yaw = w``,
   ``drive_lateral = 0``);
2. physics: one ``mj_step(model, data, nstep)`` for all worlds (0.15 s = 15 steps of 0.01 s);
   the actuators' force limits bound the accelerations, contacts are MuJoCo's; meanwhile (in a
   worker thread) the pedestrians advance by ``action_duration``
   (:class:`tentarl.sim.pedestrians.PedestrianSimulator`); their mocap bodies hold their
   start-of-action poses during the action and then move to the new ones;
4. sensing: ``mj_kinematics`` + ``mj_collision`` at the final state, then one ``mj_multiRay``
   per world and sensor (LiDAR, depth camera) over a small thread pool; hits become points in the
   sensor frame and then in R through the transforms of the robot's kinematic chain
   (pytorch-kinematics, :class:`tentarl.sensors.mount.SensorMounts`);
5. reward and episode end (METHOD section 6): goal within ``goal_tolerance`` -> ``goal_reward``,
   terminated; any noise-free LiDAR range below ``failure_distance`` or a real contact ->
   ``failure_reward``, terminated; ``max_steps`` -> ``timeout_reward``, truncated; otherwise
   ``progress_weight * (d_prev - d) + step_penalty / max_steps``.

Output keys (all float32 unless said; positions in each map's own frame unless "R"):

- ``("sensors", "lidar_ranges")`` [N, B] m (+inf no return, nan dropped or closer than
  ``range_min``); ``("sensors", "lidar_points")`` [N, B, 3] in R; ``("sensors", "lidar_valid")``
  [N, B] bool; ``("sensors", "depth_points")`` [N, D, 3] in R; ``("sensors", "depth_valid")``
  [N, D] bool (floor points z <= 0.05 m are not valid). Invalid points are zeros.
- ``"robot_pose"`` [N, 3] (x, y, yaw in [-pi, pi)); ``"robot_velocity"`` [N, 2] measured (v, w);
  ``"goal"`` [N, 2]; ``"pedestrians"`` [N, P, 4] (x, y, vx, vy; inactive rows zero);
  ``"pedestrians_active"`` [N, P] bool.
- ``("metrics", ...)``: ``collision``, ``goal_reached`` [N, 1] bool; ``closest_obstacle``
  [N, 1] (noise-free LiDAR distance to walls/obstacles, inf if none within range);
  ``closest_pedestrian`` [N, 1] (robot origin to nearest pedestrian centre, inf if none);
  ``path_length`` [N, 1] (m travelled this episode); ``step_count`` [N, 1] int64.
- ``"reward"`` [N, 1]; ``"done"``, ``"terminated"``, ``"truncated"`` [N, 1] bool.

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
"""

from __future__ import annotations

import functools
import math
import time
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from tentarl.envs.config import EnvConfig, load_env_config
from tentarl.primitives import MotionPrimitives
from tentarl.sensors.depth import depth_directions, process_depth
from tentarl.sensors.lidar import lidar_directions, process_lidar
from tentarl.sensors.raycast import RayBatch, RayCaster
from tentarl.sim.maps import MapSpec, check_map_list
from tentarl.sim.mjcf import GEOM_GROUPS, build_ray_scene, build_world_model
from tentarl.sim.robots import Robot, load_robot

__all__ = ["NavigationEnv"]

_PED_Z = 0.0  # pedestrian body origin height (its box sits on the floor)
_PARK_Z = -50.0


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
        robot: robot name (``"turtlebot3"``, ``"stretch"``), config path or
            :class:`tentarl.sim.robots.Robot`.
        config: an :class:`tentarl.envs.config.EnvConfig` (default: ``configs/env/default.yaml``).
        seed: seed of the env's generator (starts, goals, pedestrians, sensor noise).
        device: device of the output tensors (simulation runs on the CPU).

    Attributes:
        maps: the maps, one per world.
        num_envs: ``N``.
        robot: the :class:`tentarl.primitives.RobotPreset` of the robot.
        robot_model: the :class:`tentarl.sim.robots.Robot` (MJCF, drive, sensors, mounts).
        primitives: the :class:`tentarl.primitives.MotionPrimitives` (action table).
        lidar: the :class:`tentarl.sensors.lidar.LidarConfig` (``.num_beams``, ``.angles``...).
        depth_camera: the :class:`tentarl.sensors.depth.DepthCameraConfig` or None.
        mj_model, mj_data: the batched MuJoCo model and data.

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
    ) -> None:
        import mujoco

        from tentarl.sim.pedestrians import PedestrianSimulator

        maps = check_map_list(maps)
        self.config = config if config is not None else load_env_config("default")
        if not isinstance(self.config, EnvConfig):
            raise ValueError(f"config: expected an EnvConfig, got {type(self.config).__name__}")
        n = len(maps)
        super().__init__(device=device, batch_size=torch.Size([n]))
        self.maps = maps
        self.num_envs = n
        self.robot_model = load_robot(robot)
        self.robot = self.robot_model.preset
        self.primitives = _primitives(self.robot.name)
        self.lidar = self.robot_model.config.lidar
        self.depth_camera = self.robot_model.config.depth_camera
        self._use_depth = self.depth_camera is not None and self.config.use_depth_camera

        # ---- MuJoCo: all worlds in one model
        self.mj_model, self.layout = build_world_model(
            maps, self.robot_model, margin=self.config.world_margin, timestep=self.config.timestep
        )
        self.mj_data = mujoco.MjData(self.mj_model)
        self._mj = mujoco
        self._nstep = self.config.physics_steps
        # ray scenes: one small model per distinct map, one MjData per world
        scene_models: dict[int, object] = {}
        scenes = []
        for m in maps:
            if id(m) not in scene_models:
                scene_models[id(m)] = build_ray_scene(m)
            sm = scene_models[id(m)]
            scenes.append((sm, mujoco.MjData(sm)))
        self._caster = RayCaster(
            scenes,
            num_threads=self.config.num_threads,
            geomgroup=(GEOM_GROUPS["static"], GEOM_GROUPS["pedestrian"]),
        )
        # static geoms come first in a ray scene, pedestrians after
        self._num_static = torch.tensor(
            [int((sm.geom_group == GEOM_GROUPS["static"]).sum()) for sm, _ in scenes]
        )
        self._origin_shift = np.concatenate([self.layout.offsets, np.zeros((n, 1))], axis=1)
        lay = self.layout
        self._qx, self._qy, self._qyaw = (lay.qpos_base[:, k] for k in range(3))
        self._dx, self._dy, self._dyaw = (lay.dof_base[:, k] for k in range(3))
        self._joint_targets = np.array(
            [self.robot_model.initial_joint_positions()[j] for j in lay.joint_names], dtype=np.float64
        )
        if lay.ctrl_joints.size:
            has = lay.ctrl_joints >= 0
            self.mj_data.ctrl[lay.ctrl_joints[has]] = np.broadcast_to(self._joint_targets, has.shape)[has]
        if lay.qpos_joints.size:
            self.mj_data.qpos[lay.qpos_joints.reshape(-1)] = np.tile(self._joint_targets, n)

        # ---- sensors (directions in the sensor frames; transforms to R)
        self._lidar_dirs = lidar_directions(self.lidar)  # [B, 3] float64
        self._lidar_dirs_np = self._lidar_dirs.numpy()
        self._lidar_site = lay.sites[self.lidar.site]
        if self.depth_camera is not None:
            self._depth_dirs = depth_directions(self.depth_camera)
            self._depth_dirs_np = self._depth_dirs.numpy()
            self._depth_site = lay.sites[self.depth_camera.site]
        mounts = self.robot_model.mounts
        self._mounts = mounts
        self._static_T = mounts.transforms() if mounts.is_static else None
        # Depth pixels that cannot give a valid point (their ray crosses the floor height before
        # range_min, so any hit is dropped as floor or as too close) are not cast at all. Only for
        # a rigid mount, where this set is fixed; on a flat floor the base does not tilt.
        self._depth_cast = None
        if self.depth_camera is not None and self._static_T is not None:
            cam = self._static_T[self.depth_camera.site][0].to(torch.float64)
            dirs_r = self._depth_dirs @ cam[:3, :3].T
            h = float(cam[2, 3]) - self.depth_camera.floor_z
            # depth (along the optical axis) at which the ray reaches the floor height
            falls = dirs_r[:, 2] < 0
            reach = torch.where(falls, h / (-dirs_r[:, 2]).clamp(min=1e-12), torch.inf) * self._depth_dirs[:, 0]
            keep = reach >= self.depth_camera.range_min
            if not bool(keep.all()):
                self._depth_cast = keep.nonzero().view(-1).numpy()
        self._depth_cast_dirs_np = (
            self._depth_dirs_np if self._depth_cast is None else np.ascontiguousarray(self._depth_dirs_np[self._depth_cast])
        )
        self._mount_joint_cols = [lay.joint_names.index(j) for j in mounts.joint_names]

        # ---- pedestrians
        self.pedestrian_sim = PedestrianSimulator(
            maps,
            avoid_walls=self.config.pedestrians_avoid_walls,
            react_to_robot=self.config.pedestrians_react_to_robot,
        )
        self._num_ped = self.pedestrian_sim.num_pedestrians
        self._ped_pool = ThreadPoolExecutor(max_workers=1) if self.config.num_threads > 1 else None
        mocap = lay.mocap
        self._ped_valid = mocap >= 0  # [N, Pm]
        self._ped_mocap = mocap[self._ped_valid]
        self._ped_yaw = np.zeros(mocap.shape)

        # ---- episode state
        self._generator = torch.Generator().manual_seed(int(seed))
        self._goal = torch.zeros(n, 2, dtype=torch.float64)
        self._prev_dist = torch.zeros(n, dtype=torch.float64)
        self._path_length = torch.zeros(n, dtype=torch.float64)
        self._steps = torch.zeros(n, dtype=torch.int64)
        self._prev_xy = torch.zeros(n, 2, dtype=torch.float64)
        self._actions = self.primitives.actions.to(torch.float64).numpy()
        self._map_groups = self._group_maps(maps)
        #: seconds spent per stage when profiling (set to ``{}`` to start; see benchmarks/bench_env.py)
        self.timings: dict[str, float] | None = None
        self._make_specs()

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        n, b, dev = self.num_envs, self.lidar.num_beams, self.device
        d = self.depth_camera.num_rays if self.depth_camera is not None else 0
        p = self._num_ped
        sensors = Composite(
            lidar_ranges=Unbounded(shape=(n, b), device=dev),
            lidar_points=Unbounded(shape=(n, b, 3), device=dev),
            lidar_valid=_bool_spec((n, b), dev),
            depth_points=Unbounded(shape=(n, d, 3), device=dev),
            depth_valid=_bool_spec((n, d), dev),
            shape=(n,),
            device=dev,
        )
        metrics = Composite(
            collision=_bool_spec((n, 1), dev),
            goal_reached=_bool_spec((n, 1), dev),
            closest_obstacle=Unbounded(shape=(n, 1), device=dev),
            closest_pedestrian=Unbounded(shape=(n, 1), device=dev),
            path_length=Unbounded(shape=(n, 1), device=dev),
            step_count=Unbounded(shape=(n, 1), dtype=torch.int64, device=dev),
            shape=(n,),
            device=dev,
        )
        self.observation_spec = Composite(
            sensors=sensors,
            robot_pose=Unbounded(shape=(n, 3), device=dev),
            robot_velocity=Unbounded(shape=(n, 2), device=dev),
            goal=Unbounded(shape=(n, 2), device=dev),
            pedestrians=Unbounded(shape=(n, p, 4), device=dev),
            pedestrians_active=_bool_spec((n, p), dev),
            metrics=metrics,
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
    def _robot_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        d = self.mj_data
        q = torch.from_numpy(d.qpos)
        v = torch.from_numpy(d.qvel)
        # the slides are relative to the world's frame at its offset: qpos is in map coordinates
        x = q[self._qx]
        y = q[self._qy]
        yaw = torch.remainder(q[self._qyaw] + math.pi, 2 * math.pi) - math.pi
        vx, vy, w = v[self._dx], v[self._dy], v[self._dyaw]
        c, s = torch.cos(yaw), torch.sin(yaw)
        pose = torch.stack([x, y, yaw], dim=-1)
        vel = torch.stack([vx * c + vy * s, w], dim=-1)
        return pose, vel

    def _place_pedestrians(self) -> None:
        if not self._ped_mocap.size:
            return
        sim = self.pedestrian_sim
        pm = self._ped_valid.shape[1]
        pos = sim.positions[:, :pm].numpy()
        vel = sim.velocities[:, :pm].numpy()
        active = sim.active[:, :pm].numpy() & self._ped_valid
        speed = np.linalg.norm(vel, axis=-1)
        self._ped_yaw = np.where(speed > 1e-3, np.arctan2(vel[..., 1], vel[..., 0]), self._ped_yaw)
        world = np.empty(pos.shape[:2] + (3,))
        world[..., :2] = pos + self.layout.offsets[:, None, :]
        world[..., 2] = np.where(active, _PED_Z, _PARK_Z)
        quat = np.zeros(pos.shape[:2] + (4,))
        quat[..., 0] = np.cos(self._ped_yaw / 2)
        quat[..., 3] = np.sin(self._ped_yaw / 2)
        d = self.mj_data
        d.mocap_pos[self._ped_mocap] = world[self._ped_valid]
        d.mocap_quat[self._ped_mocap] = quat[self._ped_valid]
        # the same bodies in the ray scenes (map frame)
        local = world.copy()
        local[..., :2] = pos
        self._caster.move_mocap(local, quat)

    def _contacts(self) -> np.ndarray:
        d = self.mj_data
        hit = np.zeros(self.num_envs, dtype=bool)
        if d.ncon:
            g1 = d.contact.geom1
            g2 = d.contact.geom2
            r1 = self.layout.robot_geom[g1]
            r2 = self.layout.robot_geom[g2]
            sel = r1 ^ r2
            if sel.any():
                hit[self.layout.geom_world[np.where(r1, g1, g2)[sel]]] = True
        return hit

    def _sense(self, worlds: np.ndarray | None = None) -> dict[str, torch.Tensor]:
        # worlds: cast only there (a partial reset: the other rows are discarded by EnvBase)
        d = self.mj_data
        n = self.num_envs
        site_pos = d.site_xpos
        site_mat = d.site_xmat.reshape(-1, 3, 3)
        li = self._lidar_site
        lidar = RayBatch(
            origins=site_pos[li] - self._origin_shift,
            directions=np.matmul(self._lidar_dirs_np, site_mat[li].transpose(0, 2, 1)),
            cutoff=self.lidar.range_max,
        )
        batches = [lidar]
        if self._use_depth:
            di = self._depth_site
            depth = RayBatch(
                origins=site_pos[di] - self._origin_shift,
                directions=np.matmul(self._depth_cast_dirs_np, site_mat[di].transpose(0, 2, 1)),
                cutoff=self.depth_camera.cutoff,
            )
            batches.append(depth)
        tic = time.perf_counter()
        self._caster.cast(batches, worlds=worlds)
        self._tick("ray_casts", tic)

        # only the sensed rows are post-processed; the others stay zero / no return
        rows = slice(None) if worlds is None else torch.from_numpy(np.asarray(worlds, dtype=np.int64))

        # sensor -> R transforms from the kinematic chain
        if self._static_T is not None:
            transforms = self._static_T
        else:
            q = torch.from_numpy(d.qpos[self.layout.qpos_joints])[:, self._mount_joint_cols]
            transforms = self._mounts.transforms(q[rows])
        gen = self._generator
        reading = process_lidar(
            torch.from_numpy(lidar.dist)[rows], self._lidar_dirs, self.lidar, generator=gen,
            transform=transforms[self.lidar.site], dtype=torch.float32,
        )
        gid = torch.from_numpy(lidar.geomid)[rows]
        static_hit = (gid >= 0) & (gid < self._num_static[rows, None])
        closest_obs = torch.where(static_hit, reading.true_ranges, math.inf).amin(dim=-1)
        out = {
            "lidar_ranges": reading.ranges,
            "lidar_points": reading.points,
            "lidar_valid": reading.valid,
            "closest_any": reading.true_ranges.amin(dim=-1),
            "closest_obstacle": closest_obs,
        }
        dcount = self.depth_camera.num_rays if self.depth_camera is not None else 0
        m = n if worlds is None else len(worlds)
        if self._use_depth:
            dr = process_depth(
                self._depth_distances(depth.dist)[rows], self._depth_dirs, self.depth_camera,
                generator=gen, transform=transforms[self.depth_camera.site],
                floor_z=self.depth_camera.floor_z, dtype=torch.float32,
            )
            out["depth_points"], out["depth_valid"] = dr.points, dr.valid
        else:
            out["depth_points"] = torch.zeros(m, dcount, 3, dtype=torch.float32)
            out["depth_valid"] = torch.zeros(m, dcount, dtype=torch.bool)
        if worlds is not None:
            for key, val in out.items():
                fill = math.inf if key in ("lidar_ranges", "closest_any", "closest_obstacle") else 0
                full = torch.full((n,) + val.shape[1:], fill, dtype=val.dtype)
                full[rows] = val
                out[key] = full
        return out

    def _depth_distances(self, dist: np.ndarray) -> torch.Tensor:
        # scatter the cast pixels back into the full image (the others read as misses)
        if self._depth_cast is None:
            return torch.from_numpy(dist)
        full = np.full((dist.shape[0], self.depth_camera.num_rays), -1.0)
        full[:, self._depth_cast] = dist
        return torch.from_numpy(full)

    def _observe(self, sensed: dict[str, torch.Tensor], pose: torch.Tensor, vel: torch.Tensor,
                 collision: torch.Tensor, goal_reached: torch.Tensor) -> TensorDict:
        n, dev = self.num_envs, self.device
        sim = self.pedestrian_sim
        peds = sim.state.to(torch.float64)
        active = sim.active
        gap = (sim.positions - pose[:, None, :2]).norm(dim=-1)
        closest_ped = torch.where(active, gap, math.inf).amin(dim=-1) if active.shape[1] else torch.full((n,), math.inf)
        f32 = torch.float32
        td = TensorDict(
            {
                "sensors": TensorDict(
                    {
                        "lidar_ranges": sensed["lidar_ranges"].to(f32),
                        "lidar_points": sensed["lidar_points"].to(f32),
                        "lidar_valid": sensed["lidar_valid"],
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
                        "collision": collision[:, None],
                        "goal_reached": goal_reached[:, None],
                        "closest_obstacle": sensed["closest_obstacle"].to(f32)[:, None],
                        "closest_pedestrian": closest_ped.to(f32)[:, None],
                        "path_length": self._path_length.to(f32)[:, None],
                        "step_count": self._steps.clone()[:, None],
                    },
                    batch_size=[n],
                ),
            },
            batch_size=[n],
        )
        return td.to(dev) if dev is not None and dev != torch.device("cpu") else td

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

    def _refresh(self) -> None:
        # geom poses and contacts of the current state (mj_step leaves them one sub-step behind)
        self._mj.mj_kinematics(self.mj_model, self.mj_data)
        self._mj.mj_collision(self.mj_model, self.mj_data)

    # ------------------------------------------------------------------ EnvBase API
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.num_envs
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(n).to("cpu", torch.bool)
        if mask is None:
            mask = torch.ones(n, dtype=torch.bool)
        idx = torch.nonzero(mask).view(-1).numpy()
        d = self.mj_data
        gen = self._generator
        starts = torch.zeros(n, 3, dtype=torch.float64)
        for m, worlds in self._map_groups:
            sel = worlds[mask.numpy()[worlds]]
            if sel.size:
                s, g = m.sample_start_goal(gen, int(sel.size), dtype=torch.float64)
                starts[sel] = s
                self._goal[sel] = g
        if idx.size:
            st = starts[idx].numpy()
            d.qpos[self._qx[idx]] = st[:, 0]
            d.qpos[self._qy[idx]] = st[:, 1]
            d.qpos[self._qyaw[idx]] = st[:, 2]
            dofs = self.layout.dof_base[idx].reshape(-1)
            d.qvel[dofs] = 0.0
            d.qacc_warmstart[dofs] = 0.0
            d.ctrl[self.layout.ctrl_drive[idx].reshape(-1)] = 0.0
            if self.layout.qpos_joints.size:
                qj = self.layout.qpos_joints[idx]
                d.qpos[qj.reshape(-1)] = np.tile(self._joint_targets, idx.size)
                jd = self.layout.dof_joints[idx].reshape(-1)
                d.qvel[jd] = 0.0
                d.qacc_warmstart[jd] = 0.0
        self.pedestrian_sim.reset(mask, generator=gen)
        self._place_pedestrians()
        self._refresh()
        pose, vel = self._robot_state()
        dist = (pose[:, :2] - self._goal).norm(dim=-1)
        self._prev_dist = torch.where(mask, dist, self._prev_dist)
        self._path_length = torch.where(mask, torch.zeros_like(self._path_length), self._path_length)
        self._steps = torch.where(mask, torch.zeros_like(self._steps), self._steps)
        self._prev_xy = torch.where(mask[:, None], pose[:, :2], self._prev_xy)
        sensed = self._sense(None if idx.size == n else idx)
        collision = torch.from_numpy(self._contacts())
        td = self._observe(sensed, pose, vel, collision, dist < self.config.goal_tolerance)
        false = torch.zeros(n, 1, dtype=torch.bool, device=self.device)
        td.set("done", false.clone())
        td.set("terminated", false.clone())
        td.set("truncated", false.clone())
        return td

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        cfg = self.config
        d = self.mj_data
        action = tensordict.get("action").reshape(self.num_envs).to("cpu").numpy()
        vw = self._actions[action]  # [N, 2]
        ctrl = self.layout.ctrl_drive
        d.ctrl[ctrl[:, 0]] = vw[:, 0]
        d.ctrl[ctrl[:, 1]] = 0.0
        d.ctrl[ctrl[:, 2]] = vw[:, 1]
        robot_xy = self._prev_xy if cfg.pedestrians_react_to_robot else None
        # pedestrians (torch) advance in a worker thread while MuJoCo steps the robots (the GIL is
        # released by both); during the action the pedestrian bodies hold their start-of-action
        # poses, the contact check and the sensors see them at their end-of-action poses
        tic = time.perf_counter()
        if self._ped_pool is not None and self._ped_mocap.size:
            job = self._ped_pool.submit(self._pedestrian_step, torch.get_num_threads(), robot_xy)
            self._mj.mj_step(self.mj_model, d, self._nstep)
            tic = self._tick("physics", tic)
            job.result()
            tic = self._tick("pedestrians", tic)
        else:
            self._mj.mj_step(self.mj_model, d, self._nstep)
            tic = self._tick("physics", tic)
            self.pedestrian_sim.step(cfg.action_duration, robot_xy=robot_xy)
            tic = self._tick("pedestrians", tic)
        self._place_pedestrians()
        self._refresh()
        self._tick("physics", tic)

        pose, vel = self._robot_state()
        sensed = self._sense()
        collision = torch.from_numpy(self._contacts())
        self._steps = self._steps + 1
        self._path_length = self._path_length + (pose[:, :2] - self._prev_xy).norm(dim=-1)
        self._prev_xy = pose[:, :2].clone()
        dist = (pose[:, :2] - self._goal).norm(dim=-1)
        goal = dist < cfg.goal_tolerance
        fail = sensed["closest_any"] < cfg.failure_distance
        if cfg.contact_failure:
            fail = fail | collision
        fail = fail & ~goal
        terminated = goal | fail
        truncated = (self._steps >= cfg.max_steps) & ~terminated
        reward = cfg.progress_weight * (self._prev_dist - dist) + cfg.step_penalty / cfg.max_steps
        reward = torch.where(truncated, torch.full_like(reward, cfg.timeout_reward), reward)
        reward = torch.where(fail, torch.full_like(reward, cfg.failure_reward), reward)
        reward = torch.where(goal, torch.full_like(reward, cfg.goal_reward), reward)
        self._prev_dist = dist
        td = self._observe(sensed, pose, vel, collision, goal)
        dev = self.device
        td.set("reward", reward.to(torch.float32)[:, None].to(dev))
        td.set("terminated", terminated[:, None].to(dev))
        td.set("truncated", truncated[:, None].to(dev))
        td.set("done", (terminated | truncated)[:, None].to(dev))
        return td

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Stops the ray-cast threads and closes the env."""
        caster = getattr(self, "_caster", None)
        if caster is not None:
            caster.close()
        pool = getattr(self, "_ped_pool", None)
        if pool is not None:
            pool.shutdown(wait=True)
            self._ped_pool = None
        try:
            super().close(raise_if_closed=raise_if_closed)
        except TypeError:  # pragma: no cover - older signature
            super().close()
