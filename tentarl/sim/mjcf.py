"""Map specs (+ a robot) -> MuJoCo models; many worlds side by side in one model.

:func:`build_world_model` lays ``N`` worlds out on a grid in ONE ``MjModel``, far enough apart
that no ray (the cut-off is the longest sensor range) and no contact crosses between worlds, so
that physics is one ``mj_step`` call for all worlds. :func:`map_to_mjcf` writes one world as an
MJCF string (to look at in MuJoCo's viewer or to use elsewhere).

Geometry of a world (names prefixed ``w<i>_``):

- walls and obstacles: static geoms of the world body (boxes with yaw, vertical cylinders) in
  geom group 0; ``contype 0, conaffinity 1`` (they collide with the robot, not with each other).
  Movable obstacles are static here too: any contact ends the episode (METHOD section 6).
- pedestrians: mocap bodies ``w<i>_ped<k>`` with a ``pedestrian_size`` box (0.3 x 0.3 x 1.5),
  geom group 1, same collision bits; the env moves them each step (their velocity turns them).
- the robot: the asset's bodies under a frame at the world's offset, geom group 3.
- one shared floor plane (group 2, no collisions, not ray-cast).

Examples:
    >>> from tentarl.sim.maps import MapSpec, Region, BoxObstacle
    >>> from tentarl.sim.mjcf import build_world_model
    >>> room = MapSpec(name="room", bounds=((-2, 2), (-2, 2)),
    ...                start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))),
    ...                obstacles=(BoxObstacle(name="box", center=(0, 1.5), size=(0.4, 0.4, 1)),))
    >>> model, layout = build_world_model([room, room], "turtlebot3")
    >>> layout.num_worlds, model.nu
    (2, 6)
    >>> float(layout.offsets[1, 0] - layout.offsets[0, 0]) > 2 * 4.0 + 3.5
    True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tentarl.sim.maps import BoxObstacle, CylinderObstacle, MapSpec, check_map_list
from tentarl.sim.robots import BASE_JOINTS, DRIVE_ACTUATORS, Robot, load_robot

__all__ = ["WorldLayout", "build_world_model", "build_ray_scene", "map_to_mjcf", "map_extent", "GEOM_GROUPS"]

#: geom groups of the generated models
GEOM_GROUPS = {"static": 0, "pedestrian": 1, "floor": 2, "robot": 3}
_PARK_Z = -50.0  # where unused pedestrian bodies wait (below any ray's reach)


def map_extent(spec: MapSpec) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis-aligned xy extent of a map's walls, obstacles and free area.

    Examples:
        >>> from tentarl.sim.maps import MapSpec, Region
        >>> from tentarl.sim.mjcf import map_extent
        >>> m = MapSpec(name="m", bounds=((0, 4), (0, 2)),
        ...             start_regions=(Region(x=(1, 1), y=(1, 1)), Region(x=(3, 3), y=(1, 1))))
        >>> map_extent(m)
        ((0.0, 4.0), (0.0, 2.0))
    """
    (xlo, xhi), (ylo, yhi) = spec.bounds
    for obs in spec.walls + spec.obstacles:
        (ox0, ox1), (oy0, oy1) = obs.footprint_bounds()
        xlo, xhi, ylo, yhi = min(xlo, ox0), max(xhi, ox1), min(ylo, oy0), max(yhi, oy1)
    return (float(xlo), float(xhi)), (float(ylo), float(yhi))


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


_RGBA = {
    "wall": [0.72, 0.45, 0.35, 1.0],
    "obstacle": [0.35, 0.5, 0.75, 1.0],
    "pedestrian": [0.9, 0.65, 0.2, 1.0],
}


def _add_obstacles(spec, map_spec: MapSpec, *, prefix: str, offset: tuple[float, float]) -> None:
    import mujoco

    ox, oy = offset
    group = GEOM_GROUPS["static"]
    for kind, items in (("wall", map_spec.walls), ("obstacle", map_spec.obstacles)):
        for obs in items:
            common = dict(name=f"{prefix}{obs.name}", group=group, contype=0, conaffinity=1, rgba=_RGBA[kind])
            if isinstance(obs, BoxObstacle):
                sx, sy, sz = obs.size
                spec.worldbody.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=[sx / 2, sy / 2, sz / 2],
                    pos=[obs.center[0] + ox, obs.center[1] + oy, obs.elevation + sz / 2],
                    quat=_yaw_quat(obs.yaw),
                    **common,
                )
            elif isinstance(obs, CylinderObstacle):
                spec.worldbody.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[obs.radius, obs.height / 2, 0.0],
                    pos=[obs.center[0] + ox, obs.center[1] + oy, obs.elevation + obs.height / 2],
                    **common,
                )
            else:  # pragma: no cover - MapSpec validates the types
                raise ValueError(f"{map_spec.name}: unsupported obstacle {obs!r}")


def _add_pedestrians(spec, map_spec: MapSpec, *, prefix: str, offset: tuple[float, float]) -> None:
    import mujoco

    sx, sy, sz = map_spec.pedestrian_size
    for k in range(map_spec.num_pedestrians):
        body = spec.worldbody.add_body(name=f"{prefix}ped{k}", mocap=True, pos=[offset[0], offset[1], _PARK_Z])
        body.add_geom(
            name=f"{prefix}ped{k}_box",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[sx / 2, sy / 2, sz / 2],
            pos=[0.0, 0.0, sz / 2],
            group=GEOM_GROUPS["pedestrian"],
            contype=0,
            conaffinity=1,
            rgba=_RGBA["pedestrian"],
        )


def _add_robot(spec, robot: Robot, *, prefix: str, offset: tuple[float, float]) -> None:
    frame = spec.worldbody.add_frame(pos=[offset[0], offset[1], 0.0])
    frame.attach_body(robot.spec().body("planar_x"), prefix, "")


def _new_spec(*, timestep: float):
    import mujoco

    spec = mujoco.MjSpec()
    spec.modelname = "tentarl_worlds"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0],
        group=GEOM_GROUPS["floor"],
        contype=0,
        conaffinity=0,
        rgba=[0.85, 0.85, 0.8, 1.0],
    )
    return spec


def map_to_mjcf(map_spec: MapSpec, robot: str | Robot | None = "turtlebot3", *, timestep: float = 0.01) -> str:
    """One world (map + optional robot at the map origin, names prefixed ``robot_``) as MJCF.

    Pedestrian bodies are parked below the floor until a simulator moves them.

    Examples:
        >>> import mujoco
        >>> from tentarl.sim.maps import MapSpec, Region
        >>> from tentarl.sim.mjcf import map_to_mjcf
        >>> m = MapSpec(name="m", bounds=((0, 4), (0, 2)),
        ...             start_regions=(Region(x=(1, 1), y=(1, 1)), Region(x=(3, 3), y=(1, 1))))
        >>> mujoco.MjModel.from_xml_string(map_to_mjcf(m)).njnt
        3
    """
    spec = _new_spec(timestep=timestep)
    _add_obstacles(spec, map_spec, prefix="", offset=(0.0, 0.0))
    _add_pedestrians(spec, map_spec, prefix="", offset=(0.0, 0.0))
    if robot is not None:
        _add_robot(spec, load_robot(robot), prefix="robot_", offset=(0.0, 0.0))
    spec.compile()
    return spec.to_xml()


def build_ray_scene(map_spec: MapSpec):
    """The ray-casting scene of one map: its walls, obstacles and pedestrian mocap bodies.

    No robot and no floor, in the map's own frame (``nmocap = map_spec.num_pedestrians``, the
    pedestrians parked below the floor). The sensors cast here rather than in the batched physics
    model, whose thousands of geoms would slow every ray (see
    :class:`tentarl.sensors.raycast.RayCaster`).

    Examples:
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.sim.mjcf import build_ray_scene
        >>> scene = build_ray_scene(load_map("t2d"))
        >>> scene.nmocap, scene.nbody
        (6, 7)
    """
    spec = _new_spec(timestep=0.01)
    spec.delete(spec.geom("floor"))
    _add_obstacles(spec, map_spec, prefix="", offset=(0.0, 0.0))
    _add_pedestrians(spec, map_spec, prefix="", offset=(0.0, 0.0))
    return spec.compile()


@dataclass(frozen=True)
class WorldLayout:
    """Where each world's pieces sit in the batched model (numpy index arrays).

    Attributes:
        offsets: ``[N, 2]`` world-frame position of each map's origin.
        qpos_base: ``[N, 3]`` qpos addresses of ``slide_x, slide_y, yaw``.
        dof_base: ``[N, 3]`` dof addresses of the same joints.
        qpos_joints: ``[N, J]`` qpos addresses of the robot's other joints.
        dof_joints: ``[N, J]`` dof addresses of the same joints.
        ctrl_drive: ``[N, 3]`` actuator ids of ``drive_forward, drive_lateral, drive_yaw``.
        ctrl_joints: ``[N, J]`` actuator ids of the position actuators named like the joints
            (-1 where a joint has none).
        sites: ``{site name: [N] site ids}`` of the sensor sites.
        mocap: ``[N, P]`` mocap ids of the pedestrian bodies (-1 past a world's count).
        geom_world: ``[ngeom]`` world of each geom (-1 for the shared floor).
        robot_geom: ``[ngeom]`` bool, geoms of a robot.
        joint_names: the robot's non-base joints (columns of ``qpos_joints``).
    """

    offsets: np.ndarray
    qpos_base: np.ndarray
    dof_base: np.ndarray
    qpos_joints: np.ndarray
    dof_joints: np.ndarray
    ctrl_drive: np.ndarray
    ctrl_joints: np.ndarray
    sites: dict[str, np.ndarray]
    mocap: np.ndarray
    geom_world: np.ndarray
    robot_geom: np.ndarray
    joint_names: tuple[str, ...]

    @property
    def num_worlds(self) -> int:
        """``N``."""
        return int(self.offsets.shape[0])


def build_world_model(
    maps: Sequence[MapSpec],
    robot: str | Robot,
    *,
    ray_cutoff: float | None = None,
    margin: float = 1.0,
    timestep: float = 0.01,
):
    """One ``MjModel`` holding ``len(maps)`` worlds side by side, and its :class:`WorldLayout`.

    Args:
        maps: one map per world (worlds may hold different maps).
        robot: the robot of every world (name or :class:`tentarl.sim.robots.Robot`).
        ray_cutoff: longest sensor ray (m); worlds are placed so that the gap between their
            extents exceeds it (default: the robot's longest configured sensor cut-off).
        margin: extra gap between worlds (m).
        timestep: physics time step (s).

    Returns:
        ``(model, layout)``.

    Examples:
        >>> from tentarl.sim.maps import MapSpec, Region
        >>> from tentarl.sim.mjcf import build_world_model
        >>> m = MapSpec(name="m", bounds=((0, 4), (0, 2)),
        ...             start_regions=(Region(x=(1, 1), y=(1, 1)), Region(x=(3, 3), y=(1, 1))))
        >>> model, layout = build_world_model([m] * 3, "stretch")
        >>> layout.qpos_joints.shape, layout.mocap.shape
        ((3, 2), (3, 0))
    """

    maps = check_map_list(maps)
    robot = load_robot(robot)
    if ray_cutoff is None:
        ray_cutoff = robot.config.lidar.range_max
        if robot.config.depth_camera is not None:
            ray_cutoff = max(ray_cutoff, robot.config.depth_camera.cutoff)
    n = len(maps)
    extents = [map_extent(m) for m in maps]
    size = max(max(ex[1] - ex[0], ey[1] - ey[0]) for ex, ey in extents)
    spacing = size + ray_cutoff + margin
    cols = int(math.ceil(math.sqrt(n)))
    offsets = np.zeros((n, 2))
    spec = _new_spec(timestep=timestep)
    for i, (m, (ex, ey)) in enumerate(zip(maps, extents)):
        cx, cy = (ex[0] + ex[1]) / 2, (ey[0] + ey[1]) / 2
        offsets[i] = ((i % cols) * spacing - cx, (i // cols) * spacing - cy)
        prefix = f"w{i}_"
        off = (float(offsets[i, 0]), float(offsets[i, 1]))
        _add_obstacles(spec, m, prefix=prefix, offset=off)
        _add_pedestrians(spec, m, prefix=prefix, offset=off)
        _add_robot(spec, robot, prefix=prefix, offset=off)
    model = spec.compile()

    joints = tuple(robot.joint_names)
    act_names = {model.actuator(a).name: a for a in range(model.nu)}
    qpos_base = np.array([[model.joint(f"w{i}_{j}").qposadr[0] for j in BASE_JOINTS] for i in range(n)])
    dof_base = np.array([[model.joint(f"w{i}_{j}").dofadr[0] for j in BASE_JOINTS] for i in range(n)])
    qpos_joints = np.array(
        [[model.joint(f"w{i}_{j}").qposadr[0] for j in joints] for i in range(n)], dtype=np.int64
    ).reshape(n, len(joints))
    dof_joints = np.array(
        [[model.joint(f"w{i}_{j}").dofadr[0] for j in joints] for i in range(n)], dtype=np.int64
    ).reshape(n, len(joints))
    ctrl_drive = np.array([[act_names[f"w{i}_{a}"] for a in DRIVE_ACTUATORS] for i in range(n)])
    ctrl_joints = np.array(
        [[act_names.get(f"w{i}_{j}", -1) for j in joints] for i in range(n)], dtype=np.int64
    ).reshape(n, len(joints))
    sites = {s: np.array([model.site(f"w{i}_{s}").id for i in range(n)]) for s in robot.sensor_sites}
    p_max = max(m.num_pedestrians for m in maps)
    mocap = -np.ones((n, p_max), dtype=np.int64)
    for i, m in enumerate(maps):
        for k in range(m.num_pedestrians):
            mocap[i, k] = model.body_mocapid[model.body(f"w{i}_ped{k}").id]
    geom_world = -np.ones(model.ngeom, dtype=np.int64)
    for g in range(model.ngeom):
        name = model.geom(g).name
        body = model.geom_bodyid[g]
        label = name if name else model.body(body).name
        if label.startswith("w") and "_" in label:
            head = label.split("_", 1)[0][1:]
            if head.isdigit():
                geom_world[g] = int(head)
    robot_bodies = set()
    for i in range(n):
        root = model.body(f"w{i}_planar_x").id
        robot_bodies.update(b for b in range(model.nbody) if _has_ancestor(model, b, root))
    robot_geom = np.array([model.geom_bodyid[g] in robot_bodies for g in range(model.ngeom)])
    # unnamed robot geoms inherit their world from the body name
    for g in np.flatnonzero(robot_geom & (geom_world < 0)):
        geom_world[g] = int(model.body(model.geom_bodyid[g]).name.split("_", 1)[0][1:])
    layout = WorldLayout(
        offsets=offsets,
        qpos_base=qpos_base,
        dof_base=dof_base,
        qpos_joints=qpos_joints,
        dof_joints=dof_joints,
        ctrl_drive=ctrl_drive,
        ctrl_joints=ctrl_joints,
        sites=sites,
        mocap=mocap,
        geom_world=geom_world,
        robot_geom=robot_geom,
        joint_names=joints,
    )
    return model, layout


def _has_ancestor(model, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False
