"""The MuJoCo Warp backend of :class:`tentarl.envs.NavigationEnv` (``backend="warp"``).

The physics (one world model with ``nworld = N``, mocap pools for the maps and pedestrians,
device rays and contacts) is :class:`tentarl.sim.warp_worlds.WarpWorlds`; this module adapts it
to the backend interface of :mod:`tentarl.envs.backends.mujoco_c`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from tentarl.sim.maps import MapSpec
from tentarl.sim.robots import Robot
from tentarl.sim.warp_worlds import (
    _GROUP_PEDESTRIAN,
    WarpUnavailableError,
    WarpWorlds,
    import_warp,
    pool_sizes,
    resolve_warp_device,
)

__all__ = ["WarpBackend", "WarpUnavailableError", "import_warp", "pool_sizes", "resolve_warp_device"]


class WarpBackend:
    """The MuJoCo Warp backend of :class:`tentarl.envs.NavigationEnv` (the interface of
    :mod:`tentarl.envs.backends.mujoco_c`, over :class:`WarpWorlds`).

    Inputs may be numpy arrays or torch tensors; outputs are torch tensors on ``device``
    (float64 poses and distances, as the C backend's), computed on the device without a host
    round trip. Given torch tensors on ``device`` (as :class:`tentarl.envs.NavigationEnv` passes
    them: :attr:`device_resident`), no method copies anything to or from the host: world
    selections may be bool masks ``[N]`` on the device instead of index arrays.

    Args:
        maps: one map per world.
        robot: the robot of every world.
        timestep: physics time step (s).
        physics_steps: physics steps per :meth:`step` (one action).
        device: ``"cpu"`` (Warp's CPU device) or a CUDA device.

    Examples:
        >>> import numpy as np
        >>> from tentarl.envs.backends.warp import WarpBackend
        >>> from tentarl.envs.backends.mujoco_c import RaySet
        >>> from tentarl.sim.maps import load_map
        >>> sim = WarpBackend([load_map("t0s")] * 2, "turtlebot3", device="cpu")  # doctest: +SKIP
        >>> sim.reset_robots(np.array([0, 1]), np.zeros((2, 3)))  # doctest: +SKIP
        >>> sim.set_drive(np.array([0.2, 0.0]), np.zeros(2)); sim.step(); sim.refresh()  # doctest: +SKIP
        >>> hits = sim.cast([RaySet(site="lidar", directions=np.eye(3)[:1], cutoff=10.0)])[0]  # doctest: +SKIP
        >>> tuple(hits.dist.shape)  # doctest: +SKIP
        (2, 1)
    """

    #: the env keeps its episode state, pedestrians and sensor processing on :attr:`device` and
    #: hands over torch tensors there (see :class:`tentarl.envs.NavigationEnv`)
    device_resident = True

    def __init__(
        self,
        maps: Sequence[MapSpec],
        robot: str | Robot,
        *,
        timestep: float = 0.01,
        physics_steps: int = 15,
        device: torch.device | str = "cpu",
    ) -> None:
        self.worlds = WarpWorlds(maps, robot=robot, timestep=timestep, device=device)
        self.device = self.worlds.device
        self.robot = self.worlds.robot_model
        self.num_worlds = self.worlds.num_envs
        self.offsets = np.zeros((self.num_worlds, 2))  # every world is at its map's origin
        self._nstep = int(physics_steps)
        m = self.worlds.mjm
        ped = torch.zeros(m.ngeom, dtype=torch.bool)
        ped[torch.as_tensor(m.geom_group == _GROUP_PEDESTRIAN)] = True
        self._pedestrian_geom = ped.to(self.device)
        self._directions: dict[int, tuple[object, torch.Tensor]] = {}
        self._joint_cols: dict[tuple[str, ...], torch.Tensor] = {}

    def _t(self, x, dtype=torch.float32) -> torch.Tensor:
        return torch.as_tensor(x).to(self.device, dtype)

    def _mask(self, worlds) -> torch.Tensor:
        """Bool ``[N]`` on the device from a bool mask or an index array of worlds."""
        worlds = torch.as_tensor(worlds).to(self.device)
        if worlds.dtype == torch.bool:
            if worlds.shape != (self.num_worlds,):
                raise ValueError(f"worlds: a bool mask must have shape [{self.num_worlds}], got {tuple(worlds.shape)}")
            return worlds
        mask = torch.zeros(self.num_worlds, dtype=torch.bool, device=self.device)
        mask[worlds.long()] = True
        return mask

    def reset_robots(self, worlds, poses) -> None:
        """Robots of ``worlds`` to ``poses`` (map frame), at rest, joints at their targets.

        ``worlds``: indices ``[W]`` with ``poses [W, 3]``, or a bool mask ``[N]`` with ``poses
        [N, 3]`` (rows outside the mask are ignored; no host sync).
        """
        worlds = torch.as_tensor(worlds).to(self.device)
        if worlds.dtype == torch.bool:
            self.worlds.set_robot_poses(self._mask(worlds), self._t(poses))
            return
        worlds = worlds.long()
        if not worlds.numel():
            return
        full = torch.zeros(self.num_worlds, 3, dtype=torch.float32, device=self.device)
        full[worlds] = self._t(poses)
        self.worlds.set_robot_poses(self._mask(worlds), full)

    def set_drive(self, forward, yaw_rate) -> None:
        """Velocity targets ``[N]`` of the body-frame drive (the lateral one is 0)."""
        self.worlds.set_drive(torch.stack([self._t(forward), self._t(yaw_rate)], dim=-1))

    def step(self) -> None:
        """One action: ``physics_steps`` MJWarp steps of every world (then poses and contacts)."""
        self.worlds.step(self._nstep)

    def refresh(self) -> None:
        """Geom poses and contacts of the current state."""
        self.worlds.refresh()

    def place_pedestrians(self, positions, yaw, active) -> None:
        """Pedestrian bodies to ``positions`` ``[N, P, 2]``, ``yaw`` and ``active`` ``[N, P]`` (map frame)."""
        p = min(int(positions.shape[1]), self.worlds.num_pedestrian_slots)
        self.worlds.set_pedestrians(self._t(positions)[:, :p], self._t(yaw)[:, :p],
                                    torch.as_tensor(active).to(self.device, torch.bool)[:, :p])

    def robot_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(pose [N, 3], velocity [N, 2])`` float64 in the map frame (yaw in ``[-pi, pi)``)."""
        pose, vel = self.worlds.robot_state()
        return pose.double(), vel.double()

    def joint_positions(self, names: Sequence[str]) -> torch.Tensor:
        """``[N, J]`` float64 positions of the robot joints ``names``."""
        key = tuple(names)
        cols = self._joint_cols.get(key)
        if cols is None:  # the column indices on the device, once per list of names
            cols = self._joint_cols[key] = torch.tensor([self.worlds.joint_names.index(j) for j in key],
                                                        dtype=torch.long, device=self.device)
        return self.worlds.joint_positions()[:, cols].double()

    def contacts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(any [N], pedestrian [N])``: the robot touches anything / a pedestrian."""
        return self.worlds.contacts(pedestrian_geoms=self._pedestrian_geom)

    def site_poses(self, site: str) -> tuple[torch.Tensor, torch.Tensor]:
        """``(pos [N, 3], rot [N, 3, 3])`` float64 of a sensor site (map frame)."""
        pos, rot = self.worlds.site_pose(site)
        return pos.double(), rot.double()

    def _sensor_directions(self, rays) -> torch.Tensor:
        """A ray set's directions as float32 on the device (converted once per :class:`RaySet`)."""
        hit = self._directions.get(id(rays))
        if hit is None or hit[0] is not rays:
            hit = self._directions[id(rays)] = (rays, self._t(rays.directions).contiguous())
        return hit[1]

    def cast(self, rays, *, worlds=None) -> list:
        """Casts every ray set from its site (all worlds; with ``worlds``, indices or a bool mask
        ``[N]``, the others read -1)."""
        from tentarl.envs.backends.mujoco_c import RayHits

        keep = None if worlds is None else self._mask(worlds)[:, None]
        out = []
        for r in rays:
            pos, rot = self.worlds.site_pose(r.site)
            dirs = self._sensor_directions(r) @ rot.transpose(1, 2)  # [N, R, 3] map frame
            dist, geomid = self.worlds.cast(pos, dirs, cutoff=float(r.cutoff))
            hit_ped = (geomid >= 0) & self._pedestrian_geom[geomid.long().clamp(min=0)]
            dist = dist.double()
            if keep is not None:
                dist = dist.masked_fill(~keep, -1.0)
                hit_ped = hit_ped & keep
            out.append(RayHits(dist=dist, pedestrian=hit_ped))
        return out

    def close(self) -> None:
        """Nothing to release (the device arrays go with the object)."""
