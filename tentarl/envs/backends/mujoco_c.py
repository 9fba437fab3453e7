"""The MuJoCo C physics backend of :class:`tentarl.envs.NavigationEnv` (CPU, ``mj_step``).

A physics backend owns the simulation of ``N`` worlds and nothing else: no rewards, no
episodes, no sensor noise. The env talks to it through these members only (a MuJoCo Warp
backend implements the same; arrays may be numpy arrays or torch tensors, the env reads them
with ``torch.as_tensor``):

=================================================  ==============================================
``num_worlds``                                     ``N``
``offsets``                                        ``[N, 2]`` world-frame origin of each map
``reset_robots(worlds, poses)``                    put the robots of ``worlds`` at ``poses``
                                                   ``[W, 3]`` (x, y, yaw in the map frame), at rest,
                                                   joints at their initial targets
``set_drive(forward, yaw_rate)``                   ``[N]`` velocity targets of the drive actuators
``step()``                                         advance every world by one action (``nstep``
                                                   physics steps)
``place_pedestrians(positions, yaw, active)``      ``[N, P, 2]`` map-frame positions, ``[N, P]`` yaw
                                                   and active flags of the pedestrian bodies (in the
                                                   physics and in the ray scenes)
``refresh()``                                      geom poses and contacts of the current state
``robot_state()``                                  ``(pose [N, 3], velocity [N, 2])`` float64: x, y,
                                                   yaw in ``[-pi, pi)`` (map frame); v forward, w
``joint_positions(names)``                         ``[N, J]`` float64 positions of robot joints
``contacts()``                                     ``(any [N], pedestrian [N])`` bool: the robot
                                                   touches anything / a pedestrian
``site_poses(site)``                               ``(pos [N, 3] map frame, rot [N, 3, 3])`` of a
                                                   sensor site
``cast(rays, worlds=None)``                        one :class:`RayHits` per :class:`RaySet`
``close()``                                        release threads
``device``, ``device_resident``                    where the backend computes; ``True``: the env
                                                   keeps its own state there too and hands over
                                                   torch tensors on ``device`` (the warp backend;
                                                   ``worlds`` may then be a bool mask ``[N]``)
=================================================  ==============================================

This one puts all worlds side by side in ONE ``MjModel``
(:func:`tentarl.sim.mjcf.build_world_model`) stepped by one ``mj_step`` call, and casts rays
with ``mj_multiRay`` in a small per-map ray scene per world over a thread pool
(:class:`tentarl.sensors.raycast.RayCaster`).

Examples:
    >>> import numpy as np
    >>> from tentarl.envs.backends.mujoco_c import MujocoCBackend, RaySet
    >>> from tentarl.sim.maps import load_map
    >>> from tentarl.sim.robots import load_robot
    >>> sim = MujocoCBackend([load_map("t0s")] * 2, load_robot("turtlebot3"), num_threads=1)
    >>> sim.reset_robots(np.array([0, 1]), np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    >>> sim.set_drive(np.array([0.2, 0.0]), np.zeros(2)); sim.step(); sim.refresh()
    >>> pose, vel = sim.robot_state()
    >>> bool(pose[0, 0] > 0.0), pose[1, :2].tolist()
    (True, [1.0, 0.0])
    >>> hits = sim.cast([RaySet(site="lidar", directions=np.array([[1.0, 0.0, 0.0]]), cutoff=10.0)])[0]
    >>> hits.dist.shape, bool(hits.pedestrian.any())
    ((2, 1), False)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from tentarl.sensors.raycast import RayBatch, RayCaster
from tentarl.sim.maps import MapSpec
from tentarl.sim.mjcf import GEOM_GROUPS, build_ray_scene, build_world_model
from tentarl.sim.robots import Robot

__all__ = ["RaySet", "RayHits", "MujocoCBackend"]

_PED_Z = 0.0  # pedestrian body origin height (its box sits on the floor)
_PARK_Z = -50.0  # inactive pedestrians wait below any ray's reach


@dataclass(frozen=True)
class RaySet:
    """The rays of one sensor: cast from ``site`` along ``directions`` (sensor frame).

    Args:
        site: the sensor site's name in the robot model.
        directions: ``[R, 3]`` unit directions in the site frame (float64).
        cutoff: geoms farther than this are not seen (m).
    """

    site: str
    directions: np.ndarray
    cutoff: float


@dataclass(frozen=True)
class RayHits:
    """What the rays of one :class:`RaySet` hit in ``N`` worlds.

    Attributes:
        dist: ``[N, R]`` hit distance (m), -1 for no hit (and in worlds not cast).
        pedestrian: ``[N, R]`` bool, the ray hit a pedestrian (not static geometry).
    """

    dist: np.ndarray
    pedestrian: np.ndarray


class MujocoCBackend:
    """``N`` worlds in one MuJoCo model, stepped on the CPU (see the module docstring).

    Args:
        maps: one map per world.
        robot: the robot of every world.
        timestep: MuJoCo time step (s).
        physics_steps: ``mj_step`` sub-steps per :meth:`step`.
        world_margin: extra gap between the worlds of the batched model (m).
        num_threads: threads of the ray casts.

    Attributes:
        mj_model, mj_data: the batched MuJoCo model and data.
        layout: the :class:`tentarl.sim.mjcf.WorldLayout` of the worlds in the model.
    """

    #: the physics runs on the CPU; the env keeps its state there and moves its outputs
    device = torch.device("cpu")
    device_resident = False

    def __init__(
        self,
        maps: Sequence[MapSpec],
        robot: Robot,
        *,
        timestep: float = 0.01,
        physics_steps: int = 15,
        world_margin: float = 1.0,
        num_threads: int = 2,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.robot = robot
        self.mj_model, self.layout = build_world_model(maps, robot, margin=world_margin, timestep=timestep)
        self.mj_data = mujoco.MjData(self.mj_model)
        self.num_worlds = len(maps)
        self.offsets = self.layout.offsets
        self._nstep = int(physics_steps)
        self._build_ray_scenes(maps, num_threads)
        self._build_joint_targets()
        lay = self.layout
        self._qx, self._qy, self._qyaw = (lay.qpos_base[:, k] for k in range(3))
        self._dx, self._dy, self._dyaw = (lay.dof_base[:, k] for k in range(3))
        self._ped_valid = lay.mocap >= 0  # [N, Pm]
        self._ped_mocap = lay.mocap[self._ped_valid]
        self._pedestrian_geom = self.mj_model.geom_group == GEOM_GROUPS["pedestrian"]

    # ------------------------------------------------------------------ builders
    def _build_ray_scenes(self, maps: Sequence[MapSpec], num_threads: int) -> None:
        import mujoco

        models: dict[int, object] = {}
        scenes = []
        for m in maps:  # one small model per distinct map, one MjData per world
            if id(m) not in models:
                models[id(m)] = build_ray_scene(m)
            sm = models[id(m)]
            scenes.append((sm, mujoco.MjData(sm)))
        self._caster = RayCaster(
            scenes, num_threads=num_threads, geomgroup=(GEOM_GROUPS["static"], GEOM_GROUPS["pedestrian"])
        )
        # static geoms come first in a ray scene, pedestrians after
        self._num_static = np.array([int((sm.geom_group == GEOM_GROUPS["static"]).sum()) for sm, _ in scenes])
        self._origin_shift = np.concatenate([self.layout.offsets, np.zeros((len(maps), 1))], axis=1)

    def _build_joint_targets(self) -> None:
        lay, d, n = self.layout, self.mj_data, self.num_worlds
        initial = self.robot.initial_joint_positions()
        self._joint_targets = np.array([initial[j] for j in lay.joint_names], dtype=np.float64)
        if lay.ctrl_joints.size:
            has = lay.ctrl_joints >= 0
            d.ctrl[lay.ctrl_joints[has]] = np.broadcast_to(self._joint_targets, has.shape)[has]
        if lay.qpos_joints.size:
            d.qpos[lay.qpos_joints.reshape(-1)] = np.tile(self._joint_targets, n)

    # ------------------------------------------------------------------ state
    def reset_robots(self, worlds: np.ndarray, poses: np.ndarray) -> None:
        """Robots of ``worlds`` to ``poses`` ``[W, 3]`` (map frame), at rest, joints at their targets."""
        if not worlds.size:
            return
        d, lay = self.mj_data, self.layout
        d.qpos[self._qx[worlds]] = poses[:, 0]
        d.qpos[self._qy[worlds]] = poses[:, 1]
        d.qpos[self._qyaw[worlds]] = poses[:, 2]
        dofs = lay.dof_base[worlds].reshape(-1)
        d.qvel[dofs] = 0.0
        d.qacc_warmstart[dofs] = 0.0
        d.ctrl[lay.ctrl_drive[worlds].reshape(-1)] = 0.0
        if lay.qpos_joints.size:
            d.qpos[lay.qpos_joints[worlds].reshape(-1)] = np.tile(self._joint_targets, worlds.size)
            jd = lay.dof_joints[worlds].reshape(-1)
            d.qvel[jd] = 0.0
            d.qacc_warmstart[jd] = 0.0

    def set_drive(self, forward: np.ndarray, yaw_rate: np.ndarray) -> None:
        """Velocity targets ``[N]`` of the body-frame drive (the lateral one is 0)."""
        d, ctrl = self.mj_data, self.layout.ctrl_drive
        d.ctrl[ctrl[:, 0]] = forward
        d.ctrl[ctrl[:, 1]] = 0.0
        d.ctrl[ctrl[:, 2]] = yaw_rate

    def step(self) -> None:
        """One action: ``physics_steps`` MuJoCo steps of every world (releases the GIL)."""
        self._mj.mj_step(self.mj_model, self.mj_data, self._nstep)

    def refresh(self) -> None:
        """Geom poses and contacts of the current state (``mj_step`` leaves them one sub-step behind)."""
        self._mj.mj_kinematics(self.mj_model, self.mj_data)
        self._mj.mj_collision(self.mj_model, self.mj_data)

    def place_pedestrians(self, positions: np.ndarray, yaw: np.ndarray, active: np.ndarray) -> None:
        """Pedestrian bodies to ``positions`` ``[N, P, 2]`` (map frame), ``yaw`` and ``active`` ``[N, P]``.

        Inactive ones are parked below the floor. ``P`` may exceed the bodies a world has.
        """
        if not self._ped_mocap.size:
            return
        pm = self._ped_valid.shape[1]
        pos, yaw = positions[:, :pm], yaw[:, :pm]
        active = active[:, :pm] & self._ped_valid
        world = np.empty(pos.shape[:2] + (3,))
        world[..., :2] = pos + self.offsets[:, None, :]
        world[..., 2] = np.where(active, _PED_Z, _PARK_Z)
        quat = np.zeros(pos.shape[:2] + (4,))
        quat[..., 0] = np.cos(yaw / 2)
        quat[..., 3] = np.sin(yaw / 2)
        d = self.mj_data
        d.mocap_pos[self._ped_mocap] = world[self._ped_valid]
        d.mocap_quat[self._ped_mocap] = quat[self._ped_valid]
        local = world.copy()  # the same bodies in the ray scenes (map frame)
        local[..., :2] = pos
        self._caster.move_mocap(local, quat)

    def robot_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(pose [N, 3], velocity [N, 2])`` float64 in the map frame (yaw in ``[-pi, pi)``)."""
        q = torch.from_numpy(self.mj_data.qpos)
        v = torch.from_numpy(self.mj_data.qvel)
        # the slides are relative to the world's frame at its offset: qpos is in map coordinates
        yaw = torch.remainder(q[self._qyaw] + math.pi, 2 * math.pi) - math.pi
        vx, vy, w = v[self._dx], v[self._dy], v[self._dyaw]
        pose = torch.stack([q[self._qx], q[self._qy], yaw], dim=-1)
        vel = torch.stack([vx * torch.cos(yaw) + vy * torch.sin(yaw), w], dim=-1)
        return pose, vel

    def joint_positions(self, names: Sequence[str]) -> torch.Tensor:
        """``[N, J]`` float64 positions of the robot joints ``names``."""
        cols = [self.layout.joint_names.index(j) for j in names]
        return torch.from_numpy(self.mj_data.qpos[self.layout.qpos_joints])[:, cols]

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """``(any [N], pedestrian [N])``: the robot touches anything / a pedestrian."""
        d, n = self.mj_data, self.num_worlds
        hit = np.zeros(n, dtype=bool)
        ped = np.zeros(n, dtype=bool)
        if d.ncon:
            g1, g2 = d.contact.geom1, d.contact.geom2
            r1, r2 = self.layout.robot_geom[g1], self.layout.robot_geom[g2]
            sel = r1 ^ r2
            if sel.any():
                robot_g = np.where(r1, g1, g2)[sel]
                other_g = np.where(r1, g2, g1)[sel]
                worlds = self.layout.geom_world[robot_g]
                hit[worlds] = True
                ped[worlds[self._pedestrian_geom[other_g]]] = True
        return hit, ped

    def site_poses(self, site: str) -> tuple[np.ndarray, np.ndarray]:
        """``(pos [N, 3], rot [N, 3, 3])`` of a sensor site, positions in the map frame."""
        ids = self.layout.sites[site]
        d = self.mj_data
        return d.site_xpos[ids] - self._origin_shift, d.site_xmat.reshape(-1, 3, 3)[ids]

    # ------------------------------------------------------------------ rays
    def cast(self, rays: Sequence[RaySet], *, worlds: np.ndarray | None = None) -> list[RayHits]:
        """Casts every ray set from its site (in ``worlds`` only when given; others read -1)."""
        batches = []
        for r in rays:
            pos, rot = self.site_poses(r.site)
            batches.append(RayBatch(origins=pos, directions=np.matmul(r.directions, rot.transpose(0, 2, 1)),
                                    cutoff=r.cutoff))
        self._caster.cast(batches, worlds=worlds)
        static = self._num_static[:, None]
        return [RayHits(dist=b.dist, pedestrian=b.geomid >= static) for b in batches]

    def close(self) -> None:
        """Stops the ray-cast threads."""
        self._caster.close()
