"""MuJoCo Warp physics for ``N`` navigation worlds: one world model, ``nworld = N``, on a device.

This module needs torch, mujoco and mujoco_warp only (no TorchRL): the env's backend is
:class:`tentarl.envs.backends.warp.WarpBackend`, a thin adapter over :class:`WarpWorlds`.

The MuJoCo C backend lays ``N`` worlds side by side in one big model. MuJoCo Warp (MJWarp)
batches worlds instead: every world shares one model structure, and anything that differs
between worlds lives in per-world arrays. :class:`WarpWorlds` therefore builds ONE world:

- the robot (the asset with the configured drive, at the map origin: poses are map coordinates);
- a *pool* of box and cylinder geoms, each on its own mocap body (geom group 0, like the static
  walls and obstacles of the C backend). A map's walls and obstacles are placed per world
  through ``mocap_pos`` / ``mocap_quat``, and sized per world through per-world copies of
  ``geom_size``, ``geom_rbound`` and ``geom_aabb`` (read by the collision broadphase, the
  narrowphase and the rays). Pool geoms a world does not use are parked far below the floor
  with a tiny size;
- ``P`` pedestrian boxes on mocap bodies (geom group 1), ``P`` the largest count of any map.

Pool sizes are rounded up to a multiple of :data:`POOL_BUCKET`, so that maps of similar size
give the same model layout and reuse Warp's compiled kernels (a new layout compiles again).

Physics, contacts and ray casts (:func:`mujoco_warp.rays`) run on the Warp device; results are
handed to torch without a copy (:func:`warp.to_torch`) and every per-step input is written
into preallocated arrays through their torch views, so a step makes no host round trip.

Examples:
    >>> from tentarl.sim.warp_worlds import pool_sizes
    >>> from tentarl.sim.maps import load_map
    >>> pool_sizes([load_map("t0s"), load_map("t2d")])
    (40, 8, 8)
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from tentarl.sim.maps import BoxObstacle, CylinderObstacle, MapSpec, check_map_list
from tentarl.sim.robots import BASE_JOINTS, DRIVE_ACTUATORS, Robot, load_robot

__all__ = [
    "POOL_BUCKET",
    "WarpUnavailableError",
    "WarpWorlds",
    "build_warp_world",
    "place_maps",
    "import_warp",
    "pool_sizes",
    "resolve_warp_device",
]

#: pool sizes (boxes, cylinders, pedestrians) are rounded up to a multiple of this
POOL_BUCKET = 8
_PARK = (0.0, 0.0, -50.0)  # where unused pool geoms wait (below any ray's reach)
_PARK_SIZE = 0.01
_GROUP_STATIC, _GROUP_PEDESTRIAN = 0, 1


class WarpUnavailableError(ImportError):
    """``backend="warp"`` was asked for but ``mujoco_warp`` / ``warp`` cannot be imported."""


def import_warp():
    """Imports ``(warp, mujoco_warp)``, or raises :class:`WarpUnavailableError` saying how to get them.

    Examples:
        >>> from tentarl.sim.warp_worlds import import_warp
        >>> wp, mjw = import_warp()  # doctest: +SKIP
    """
    try:
        import warp as wp
        import mujoco_warp as mjw
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise WarpUnavailableError(
            f"backend='warp' needs the 'warp' extra (mujoco-warp, warp-lang): "
            f"pip install 'tentarl[warp]' ({exc})"
        ) from exc
    wp.config.quiet = True
    wp.init()
    return wp, mjw


def resolve_warp_device(device: torch.device | str) -> torch.device:
    """Checks that Warp can run on ``device`` (``"cpu"``, ``"cuda"``, ``"cuda:K"``); returns it.

    Raises:
        ValueError: naming the device when it is not a CPU or CUDA device, or when Warp does
            not see it (no CUDA driver, or fewer GPUs).

    Examples:
        >>> from tentarl.sim.warp_worlds import resolve_warp_device
        >>> resolve_warp_device("cpu")  # doctest: +SKIP
        device(type='cpu')
        >>> resolve_warp_device("mps")  # doctest: +SKIP
        Traceback (most recent call last):
        ValueError: device='mps': the warp backend runs on 'cpu' or a CUDA device ('cuda', 'cuda:K')
    """
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise ValueError(f"device={device!r}: not a torch device ({exc})") from exc
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"device={str(device)!r}: the warp backend runs on 'cpu' or a CUDA device ('cuda', 'cuda:K')")
    wp, _ = import_warp()
    if dev.type == "cuda":
        count = wp.get_cuda_device_count()
        index = 0 if dev.index is None else dev.index
        if count == 0:
            raise ValueError(f"device={str(device)!r}: Warp sees no CUDA device here (no GPU or no driver)")
        if index >= count:
            raise ValueError(f"device={str(device)!r}: Warp sees {count} CUDA device(s)")
        dev = torch.device("cuda", index)
    return dev


def _bucket(n: int) -> int:
    return max(POOL_BUCKET, int(math.ceil(n / POOL_BUCKET)) * POOL_BUCKET)


def _count(spec: MapSpec) -> tuple[int, int]:
    items = spec.walls + spec.obstacles
    return sum(isinstance(o, BoxObstacle) for o in items), sum(isinstance(o, CylinderObstacle) for o in items)


def pool_sizes(maps: Sequence[MapSpec]) -> tuple[int, int, int]:
    """Pool sizes ``(boxes, cylinders, pedestrians)`` of a world model that can hold every map.

    Each is the largest count over the maps, rounded up to a multiple of :data:`POOL_BUCKET`.

    Examples:
        >>> from tentarl.sim.warp_worlds import pool_sizes
        >>> from tentarl.sim.maps import load_map
        >>> pool_sizes([load_map("t0s")])
        (16, 8, 8)
    """
    maps = check_map_list(maps)
    counts = [_count(m) for m in maps]
    return (
        _bucket(max(c[0] for c in counts)),
        _bucket(max(c[1] for c in counts)),
        _bucket(max(m.num_pedestrians for m in maps)),
    )


@dataclass(frozen=True)
class PoolPlacement:
    """Per-world poses and sizes of the pool geoms (float64 numpy, ``G = boxes + cylinders``).

    Attributes:
        pos: ``[N, G, 3]`` mocap body positions.
        quat: ``[N, G, 4]`` mocap body orientations (w, x, y, z).
        size: ``[N, G, 3]`` MuJoCo geom sizes (box half extents; cylinder radius, half height).
        used: ``[N, G]`` bool, the geom holds a wall or obstacle of the world's map.
    """

    pos: np.ndarray
    quat: np.ndarray
    size: np.ndarray
    used: np.ndarray


def place_maps(maps: Sequence[MapSpec], *, boxes: int, cylinders: int) -> PoolPlacement:
    """Where each world's walls and obstacles go in a pool of ``boxes`` boxes then ``cylinders`` cylinders.

    Examples:
        >>> from tentarl.sim.warp_worlds import place_maps
        >>> from tentarl.sim.maps import load_map
        >>> p = place_maps([load_map("t0s")], boxes=16, cylinders=8)
        >>> p.pos.shape, int(p.used.sum()) == len(load_map("t0s").walls + load_map("t0s").obstacles)
        ((1, 24, 3), True)
    """
    n, g = len(maps), boxes + cylinders
    pos = np.tile(np.array(_PARK), (n, g, 1))
    quat = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (n, g, 1))
    size = np.full((n, g, 3), _PARK_SIZE)
    used = np.zeros((n, g), dtype=bool)
    for i, m in enumerate(maps):
        nb, nc = _count(m)
        if nb > boxes or nc > cylinders:
            raise ValueError(
                f"map {m.name!r} has {nb} boxes and {nc} cylinders; the pool holds {boxes} and {cylinders}"
            )
        kb, kc = 0, boxes
        for obs in m.walls + m.obstacles:
            if isinstance(obs, BoxObstacle):
                k, kb = kb, kb + 1
                sx, sy, sz = obs.size
                size[i, k] = (sx / 2, sy / 2, sz / 2)
                pos[i, k] = (obs.center[0], obs.center[1], obs.elevation + sz / 2)
                quat[i, k] = (math.cos(obs.yaw / 2), 0.0, 0.0, math.sin(obs.yaw / 2))
            else:
                k, kc = kc, kc + 1
                size[i, k] = (obs.radius, obs.height / 2, 0.0)
                pos[i, k] = (obs.center[0], obs.center[1], obs.elevation + obs.height / 2)
            used[i, k] = True
    return PoolPlacement(pos=pos, quat=quat, size=size, used=used)


def build_warp_world(robot: Robot, *, boxes: int, cylinders: int, pedestrians: int, timestep: float):
    """The ``MjModel`` of ONE world: robot at the origin, a mocap pool of obstacles and pedestrians.

    Body / geom names: ``box<k>``, ``cyl<k>``, ``ped<k>`` (geom ``ped<k>_box``); the robot keeps
    its asset's names. Geom sizes here are placeholders (set per world by :class:`WarpWorlds`).

    Examples:
        >>> from tentarl.sim.warp_worlds import build_warp_world
        >>> from tentarl.sim.robots import load_robot
        >>> m = build_warp_world(load_robot("turtlebot3"), boxes=8, cylinders=8, pedestrians=8, timestep=0.01)
        >>> m.nmocap, m.nu
        (24, 3)
    """
    import mujoco

    spec = robot.spec()
    spec.modelname = "tentarl_warp_world"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    common = dict(contype=0, conaffinity=1)
    for k in range(boxes):
        body = spec.worldbody.add_body(name=f"box{k}", mocap=True, pos=list(_PARK))
        body.add_geom(name=f"box{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[_PARK_SIZE] * 3,
                      group=_GROUP_STATIC, **common)
    for k in range(cylinders):
        body = spec.worldbody.add_body(name=f"cyl{k}", mocap=True, pos=list(_PARK))
        body.add_geom(name=f"cyl{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[_PARK_SIZE, _PARK_SIZE, 0],
                      group=_GROUP_STATIC, **common)
    for k in range(pedestrians):
        body = spec.worldbody.add_body(name=f"ped{k}", mocap=True, pos=list(_PARK))
        body.add_geom(name=f"ped{k}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[_PARK_SIZE] * 3,
                      group=_GROUP_PEDESTRIAN, **common)
    return spec.compile()


def _bounds(sizes: np.ndarray, types: np.ndarray, box_type: int) -> tuple[np.ndarray, np.ndarray]:
    # bounding sphere radius and aabb half sizes (geom frame) of boxes and cylinders
    box = types == box_type
    r_box = np.linalg.norm(sizes, axis=-1)
    r_cyl = np.hypot(sizes[..., 0], sizes[..., 1])
    rbound = np.where(box, r_box, r_cyl)
    half = np.where(box[..., None], sizes, np.stack([sizes[..., 0], sizes[..., 0], sizes[..., 1]], axis=-1))
    return rbound, half


class WarpWorlds:
    """``N`` navigation worlds stepped by MuJoCo Warp on one device (the physics backend).

    Args:
        maps: one :class:`tentarl.sim.maps.MapSpec` per world.
        robot: the robot of every world (name, config path or :class:`Robot`).
        timestep: physics time step (s).
        device: ``"cpu"`` (Warp's CPU device: tests) or a CUDA device.
        pool: ``(boxes, cylinders, pedestrians)`` pool sizes (default :func:`pool_sizes`).
        nconmax: contacts allocated per world.
        njmax: constraint rows allocated per world.

    Attributes:
        num_envs: ``N``.
        device: the torch device of every tensor this backend returns.
        mjm: the host ``MjModel`` of one world; ``model``, ``data``: the MJWarp model and data.
        qpos_base, dof_base: qpos / dof addresses of ``slide_x, slide_y, yaw``.
        ctrl_drive: actuator ids of ``drive_forward, drive_lateral, drive_yaw``.

    Examples:
        >>> import torch
        >>> from tentarl.sim.warp_worlds import WarpWorlds
        >>> from tentarl.sim.maps import load_map
        >>> worlds = WarpWorlds([load_map("t0s")] * 2, robot="turtlebot3", device="cpu")  # doctest: +SKIP
        >>> worlds.set_robot_poses(torch.tensor([True, True]), torch.zeros(2, 3))  # doctest: +SKIP
        >>> worlds.set_drive(torch.tensor([[0.2, 0.0], [0.0, 0.5]]))  # doctest: +SKIP
        >>> worlds.step(15)  # doctest: +SKIP
    """

    def __init__(
        self,
        maps: Sequence[MapSpec],
        *,
        robot: str | Robot = "turtlebot3",
        timestep: float = 0.01,
        device: torch.device | str = "cpu",
        pool: tuple[int, int, int] | None = None,
        nconmax: int = 16,
        njmax: int = 64,
    ) -> None:
        import mujoco

        self.device = resolve_warp_device(device)
        wp, mjw = import_warp()
        self._wp, self._mjw = wp, mjw
        maps = check_map_list(maps)
        self.maps = maps
        n = self.num_envs = len(maps)
        self.robot_model = load_robot(robot)
        boxes, cylinders, peds = pool if pool is not None else pool_sizes(maps)
        self.pool = (boxes, cylinders, peds)
        m = self.mjm = build_warp_world(
            self.robot_model, boxes=boxes, cylinders=cylinders, pedestrians=peds, timestep=timestep
        )
        self.qpos_base = [int(m.joint(j).qposadr[0]) for j in BASE_JOINTS]
        self.dof_base = [int(m.joint(j).dofadr[0]) for j in BASE_JOINTS]
        self.ctrl_drive = [int(m.actuator(a).id) for a in DRIVE_ACTUATORS]
        joints = tuple(self.robot_model.joint_names)
        self.joint_names = joints
        self.qpos_joints = [int(m.joint(j).qposadr[0]) for j in joints]
        self.dof_joints = [int(m.joint(j).dofadr[0]) for j in joints]
        acts = {m.actuator(a).name: a for a in range(m.nu)}
        self.ctrl_joints = [acts.get(j, -1) for j in joints]
        self.sites = {s: int(m.site(s).id) for s in self.robot_model.sensor_sites}
        pool_geoms = [m.geom(f"box{k}").id for k in range(boxes)] + [m.geom(f"cyl{k}").id for k in range(cylinders)]
        ped_geoms = [m.geom(f"ped{k}_box").id for k in range(peds)]
        self._pool_mocap = [int(m.body_mocapid[m.body(f"box{k}").id]) for k in range(boxes)] + [
            int(m.body_mocapid[m.body(f"cyl{k}").id]) for k in range(cylinders)
        ]
        self._ped_mocap = torch.tensor([int(m.body_mocapid[m.body(f"ped{k}").id]) for k in range(peds)], dtype=torch.long)
        self.num_pedestrian_slots = peds
        robot_bodies = {b for b in range(m.nbody) if _under(m, b, m.body("planar_x").id)}
        self.robot_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] in robot_bodies])
        # the wall / obstacle pool: one contiguous range of geom ids (see is_static_geom)
        self.static_geom_ids = torch.tensor(pool_geoms, dtype=torch.long)

        # ---- per-world geometry (host, float64), then onto the device
        place = place_maps(maps, boxes=boxes, cylinders=cylinders)
        self.placement = place
        size = np.tile(m.geom_size[None], (n, 1, 1))
        size[:, pool_geoms] = place.size
        for i, mp in enumerate(maps):
            sx, sy, sz = mp.pedestrian_size
            size[i, ped_geoms[: mp.num_pedestrians]] = (sx / 2, sy / 2, sz / 2)
            size[i, ped_geoms[mp.num_pedestrians :]] = _PARK_SIZE
        rbound, half = _bounds(size, m.geom_type[None].repeat(n, 0), int(mujoco.mjtGeom.mjGEOM_BOX))
        robot_like = np.ones(m.ngeom, dtype=bool)
        robot_like[pool_geoms + ped_geoms] = False
        rbound[:, robot_like] = m.geom_rbound[robot_like]
        aabb = np.tile(m.geom_aabb.reshape(1, m.ngeom, 2, 3), (n, 1, 1, 1))
        aabb[:, ~robot_like, 1] = half[:, ~robot_like]
        self.ped_valid = torch.zeros(n, peds, dtype=torch.bool)
        ped_z = torch.zeros(n)
        for i, mp in enumerate(maps):
            self.ped_valid[i, : mp.num_pedestrians] = True
            ped_z[i] = mp.pedestrian_size[2] / 2  # the box's centre height (its body origin here)

        with wp.ScopedDevice(self._wp_device):
            self.model = mjw.put_model(m)
            self.model.geom_size = wp.array(size.astype(np.float32), dtype=wp.vec3)
            self.model.geom_rbound = wp.array(rbound.astype(np.float32), dtype=float)
            self.model.geom_aabb = wp.array(aabb.astype(np.float32), dtype=wp.vec3)
            self.data = mjw.make_data(m, nworld=n, nconmax=nconmax, njmax=njmax)
        d = self.data
        t = wp.to_torch
        self.qpos, self.qvel = t(d.qpos), t(d.qvel)  # [N, nq], [N, nv] float32 views
        self.ctrl, self.mocap_pos, self.mocap_quat = t(d.ctrl), t(d.mocap_pos), t(d.mocap_quat)
        self.qacc_warmstart = t(d.qacc_warmstart)
        self.site_xpos, self.site_xmat = t(d.site_xpos), t(d.site_xmat)  # [N, S, 3], [N, S, 3, 3]
        self._nacon = t(d.nacon)
        self._con_worldid = t(d.contact.worldid)
        self._con_geom = t(d.contact.geom)
        dev = self.device
        pm = torch.tensor(self._pool_mocap, dtype=torch.long)
        self.mocap_pos[:, pm] = torch.as_tensor(place.pos, dtype=torch.float32, device=dev)
        self.mocap_quat[:, pm] = torch.as_tensor(place.quat, dtype=torch.float32, device=dev)
        # index lists and constants used per step, on the device once (a host list indexing a CUDA
        # tensor is a host -> device copy at every call)
        self._ped_mocap = self._ped_mocap.to(dev)
        self._park = torch.tensor(_PARK, dtype=torch.float32, device=dev)
        self._qpos_base_t, self._dof_base_t = (torch.tensor(v, dtype=torch.long, device=dev)
                                               for v in (self.qpos_base, self.dof_base))
        self._ctrl_drive_t = torch.tensor(self.ctrl_drive, dtype=torch.long, device=dev)
        self._qpos_joints_t, self._dof_joints_t = (torch.tensor(v, dtype=torch.long, device=dev)
                                                   for v in (self.qpos_joints, self.dof_joints))
        self.mocap_pos[:, self._ped_mocap] = self._park
        self.ped_valid = self.ped_valid.to(dev)
        self._ped_z = ped_z.to(dev, torch.float32)
        self._is_robot_geom = torch.zeros(m.ngeom + 1, dtype=torch.bool, device=dev)
        self._is_robot_geom[torch.as_tensor(self.robot_geoms, device=dev)] = True
        if joints:
            targets = self.robot_model.initial_joint_positions()
            self._joint_targets = torch.tensor([targets[j] for j in joints], dtype=torch.float32, device=dev)
            has = [c for c in self.ctrl_joints if c >= 0]
            if has:
                self.ctrl[:, has] = self._joint_targets[[k for k, c in enumerate(self.ctrl_joints) if c >= 0]]
            self.qpos[:, self.qpos_joints] = self._joint_targets
        else:
            self._joint_targets = None
        self._rays: dict[tuple[int, float], _RayBuffers] = {}
        self._graph = None
        self._stream = None
        self.refresh()

    # ------------------------------------------------------------------ helpers
    @property
    def _wp_device(self) -> str:
        return "cpu" if self.device.type == "cpu" else f"cuda:{self.device.index or 0}"

    @contextlib.contextmanager
    def _scope(self):
        """Runs Warp work on the device; on CUDA on Warp's own stream, ordered after torch's
        current stream (which writes the inputs: controls, mocap poses, ray origins) and before
        torch's next work (which reads the outputs) through stream waits: no host sync."""
        wp = self._wp
        if self.device.type == "cpu":
            with wp.ScopedDevice("cpu"):
                yield
            return
        if self._stream is None:
            self._stream = wp.Stream(self._wp_device)  # not the legacy default stream: capturable
        torch_stream = wp.stream_from_torch(torch.cuda.current_stream(self.device))
        self._stream.wait_stream(torch_stream)
        with wp.ScopedStream(self._stream):
            yield
        torch_stream.wait_stream(self._stream)

    # ------------------------------------------------------------------ state in / out
    def set_robot_poses(self, mask: torch.Tensor, poses: torch.Tensor) -> None:
        """Puts the robots of the worlds in ``mask`` (bool ``[N]``) at ``poses`` ``[N, 3]`` (x, y, yaw), at rest."""
        mask = mask.to(self.device, torch.bool)
        poses = poses.to(self.device, torch.float32)
        keep = ~mask[:, None]
        qb, db, cd = self._qpos_base_t, self._dof_base_t, self._ctrl_drive_t
        self.qpos[:, qb] = torch.where(keep, self.qpos[:, qb], poses)
        self.qvel[:, db] = self.qvel[:, db].masked_fill(mask[:, None], 0.0)
        self.qacc_warmstart[:, db] = self.qacc_warmstart[:, db].masked_fill(mask[:, None], 0.0)
        self.ctrl[:, cd] = self.ctrl[:, cd].masked_fill(mask[:, None], 0.0)
        if self._joint_targets is not None:
            qj, dj = self._qpos_joints_t, self._dof_joints_t
            self.qpos[:, qj] = torch.where(keep, self.qpos[:, qj], self._joint_targets)
            self.qvel[:, dj] = self.qvel[:, dj].masked_fill(mask[:, None], 0.0)
            self.qacc_warmstart[:, dj] = self.qacc_warmstart[:, dj].masked_fill(mask[:, None], 0.0)

    def set_drive(self, vw: torch.Tensor) -> None:
        """Velocity targets ``[N, 2]`` (v, w) of the drive actuators (the lateral one gets 0)."""
        vw = vw.to(self.device, torch.float32)
        f, lat, yaw = self.ctrl_drive
        self.ctrl[:, f] = vw[:, 0]
        self.ctrl[:, lat] = 0.0
        self.ctrl[:, yaw] = vw[:, 1]

    def set_pedestrians(self, xy: torch.Tensor, yaw: torch.Tensor, active: torch.Tensor) -> None:
        """Moves the pedestrian bodies: ``xy`` ``[N, P, 2]``, ``yaw`` ``[N, P]``, ``active`` ``[N, P]``.

        ``P`` may be at most the pool's pedestrian slots; inactive ones are parked.
        """
        p = xy.shape[1]
        if p > self.num_pedestrian_slots:
            raise ValueError(f"{p} pedestrians per world; the pool holds {self.num_pedestrian_slots}")
        if p == 0:
            return
        dev = self.device
        ids = self._ped_mocap[:p]
        active = active.to(dev) & self.ped_valid[:, :p]
        pos = torch.cat([xy.to(dev, torch.float32), self._ped_z[:, None, None].expand(-1, p, 1)], dim=-1)
        pos = torch.where(active[..., None], pos, self._park)
        half = yaw.to(dev, torch.float32) / 2
        quat = torch.stack([torch.cos(half), torch.zeros_like(half), torch.zeros_like(half), torch.sin(half)], dim=-1)
        self.mocap_pos[:, ids] = pos
        self.mocap_quat[:, ids] = quat

    def robot_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        """``(pose [N, 3], velocity [N, 2])``: x, y, yaw in [-pi, pi); body-frame v and yaw rate w."""
        q, v = self.qpos, self.qvel
        x, y = q[:, self.qpos_base[0]], q[:, self.qpos_base[1]]
        yaw = torch.remainder(q[:, self.qpos_base[2]] + math.pi, 2 * math.pi) - math.pi
        vx, vy, w = v[:, self.dof_base[0]], v[:, self.dof_base[1]], v[:, self.dof_base[2]]
        pose = torch.stack([x, y, yaw], dim=-1)
        vel = torch.stack([vx * torch.cos(yaw) + vy * torch.sin(yaw), w], dim=-1)
        return pose, vel

    def joint_positions(self) -> torch.Tensor:
        """``[N, J]`` positions of the robot's non-base joints."""
        return self.qpos[:, self._qpos_joints_t]

    def site_pose(self, site: str) -> tuple[torch.Tensor, torch.Tensor]:
        """``(position [N, 3], rotation [N, 3, 3])`` of a sensor site (world = map frame)."""
        s = self.sites[site]
        return self.site_xpos[:, s], self.site_xmat[:, s]

    # ------------------------------------------------------------------ simulation
    def _substeps(self, nstep: int) -> None:
        for _ in range(nstep):
            self._mjw.step(self.model, self.data)

    def step(self, nstep: int) -> None:
        """``nstep`` physics steps of every world, then the geom poses and contacts of the final state.

        On CUDA the loop is captured once in a CUDA graph and replayed.
        """
        wp = self._wp
        with self._scope():
            if self.device.type == "cuda":
                if self._graph is None or self._graph[0] != nstep:
                    with wp.ScopedCapture(stream=self._stream) as capture:
                        self._substeps(nstep)
                        self._refresh()
                    self._graph = (nstep, capture.graph)
                wp.capture_launch(self._graph[1])
            else:
                self._substeps(nstep)
                self._refresh()

    def _refresh(self) -> None:
        self._mjw.kinematics(self.model, self.data)
        self._mjw.collision(self.model, self.data)

    def refresh(self) -> None:
        """Geom poses and contacts of the current state (after moving robots or mocap bodies)."""
        with self._scope():
            self._refresh()

    def contacts(self, *, pedestrian_geoms: torch.Tensor | None = None):
        """``[N]`` bool: the robot touches a wall, obstacle or pedestrian (no host sync).

        With ``pedestrian_geoms`` (bool ``[ngeom]``) also ``[N]`` bool: it touches one of those.
        """
        nacon = self._nacon[0]
        count = self._con_worldid.shape[0]
        live = torch.arange(count, device=self.device) < nacon
        g = self._con_geom.long().clamp(min=-1)  # -1 (flex) reads the last row: not a robot geom
        r0, r1 = self._is_robot_geom[g[:, 0]], self._is_robot_geom[g[:, 1]]
        sel = live & (r0 ^ r1)
        world = self._con_worldid.long().clamp(0, self.num_envs - 1)
        hit = torch.zeros(self.num_envs, dtype=torch.int32, device=self.device)
        hit.index_add_(0, world, sel.to(torch.int32))
        if pedestrian_geoms is None:
            return hit > 0
        other = torch.where(r0, g[:, 1], g[:, 0]).clamp(min=0)
        ped = torch.zeros_like(hit).index_add_(0, world, (sel & pedestrian_geoms[other]).to(torch.int32))
        return hit > 0, ped > 0

    def cast(self, origins: torch.Tensor, directions: torch.Tensor, *, cutoff: float) -> tuple[torch.Tensor, torch.Tensor]:
        """Casts rays against walls, obstacles and pedestrians (not the robot, not the floor).

        Args:
            origins: ``[N, 3]`` ray origins (map frame).
            directions: ``[N, R, 3]`` unit directions (map frame).
            cutoff: hits farther than this read as misses (m).

        Returns:
            ``(dist [N, R], geomid [N, R])`` on the device: distance (-1 for a miss) and geom
            id (-1 for a miss) as by ``mj_multiRay``.
        """
        n, r = directions.shape[:2]
        if origins.shape != (n, 3) or directions.shape != (self.num_envs, r, 3):
            raise ValueError(
                f"cast: origins [N, 3] and directions [N, R, 3] with N = {self.num_envs}; got "
                f"{tuple(origins.shape)} and {tuple(directions.shape)}"
            )
        buf = self._rays.get(r)
        if buf is None:
            buf = self._rays[r] = _RayBuffers(self._wp, self.num_envs, r, self._wp_device)
        buf.pnt.copy_(origins[:, None, :].expand(n, r, 3))
        buf.vec.copy_(directions)
        with self._scope():
            self._mjw.rays(self.model, self.data, buf.wp_pnt, buf.wp_vec, buf.group, True, buf.exclude,
                           buf.wp_dist, buf.wp_geomid, buf.wp_normal)
        miss = (buf.dist < 0) | (buf.dist > cutoff)
        dist = buf.dist.masked_fill(miss, -1.0)
        geomid = buf.geomid.masked_fill(miss, -1)
        return dist, geomid

    def is_static_geom(self, geomid: torch.Tensor) -> torch.Tensor:
        """Bool mask of ``geomid`` entries that are walls or obstacles (not pedestrians, not misses)."""
        lo, hi = int(self.static_geom_ids.min()), int(self.static_geom_ids.max())
        return (geomid >= lo) & (geomid <= hi)


class _RayBuffers:
    """Preallocated warp arrays of one ray count, with their torch views (written in place)."""

    def __init__(self, wp, n: int, r: int, device: str) -> None:
        from mujoco_warp._src.types import vec6

        with wp.ScopedDevice(device):
            self.wp_pnt = wp.zeros((n, r), dtype=wp.vec3)
            self.wp_vec = wp.zeros((n, r), dtype=wp.vec3)
            self.wp_dist = wp.zeros((n, r), dtype=float)
            self.wp_geomid = wp.zeros((n, r), dtype=int)
            self.wp_normal = wp.zeros((n, r), dtype=wp.vec3)
            self.exclude = wp.full(r, -1, dtype=int)
        self.group = vec6(1, 1, 0, 0, 0, 0)  # static, pedestrian
        self.pnt, self.vec = wp.to_torch(self.wp_pnt), wp.to_torch(self.wp_vec)
        self.dist, self.geomid = wp.to_torch(self.wp_dist), wp.to_torch(self.wp_geomid)


def _under(model, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False
