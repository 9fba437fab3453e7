"""The full observation pipeline of one variant, built from an :class:`ObservationConfig`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from torchrl.envs.transforms import Compose, ExcludeTransform, Transform

from tentarl.primitives import ROBOT_PRESETS
from tentarl.transforms.frame_stack import LAYOUTS, SkipFrameStack
from tentarl.transforms.laser import LaserImage, LaserRings, LaserScan, LaserSectors
from tentarl.transforms.occupancy import OccupancyEncoder
from tentarl.transforms.privileged import WalkersInRobotFrame
from tentarl.transforms.robot_state import PreviousAction, TargetObservation
from tentarl.transforms.tracking import TrackedWalkers, TrackerConfig

__all__ = ["ObservationConfig", "OBSERVATION_KINDS", "build_observation_transforms", "lidar_walkers", "FRAMES_KEY", "VECTOR_KEYS",
           "SURROUND_KEY", "CRITIC_WALKERS_KEY", "WALKERS_KEY", "WALKERS_FORECAST_KEY", "WALKER_SOURCES"]

OBSERVATION_KINDS = ("tentabot", "laser", "laser_image", "laser_rings")
#: the key of the stacked observation every network reads
FRAMES_KEY = "observation"
#: the current-value vectors every network reads after the frames (the paper's observation)
VECTOR_KEYS = ("target", "previous_action")
#: the stacked nearest-return-per-sector vector, read after them when ``surround_sectors > 0``
SURROUND_KEY = "surround"
#: the nearest walkers in the robot frame, read by the critic only when ``critic_walkers > 0``
CRITIC_WALKERS_KEY = "critic_walkers"
#: the nearest walkers in the robot frame, read by the policy when ``walkers > 0``
WALKERS_KEY = "walkers"
#: the walkers' forecast positions, read by the policy when ``walkers_forecast`` is set
WALKERS_FORECAST_KEY = "walkers_forecast"
#: where the policy's walkers come from: the env's ground truth, or a tracker over the LiDAR
WALKER_SOURCES = ("truth", "lidar", "lidar_map")


@dataclass(kw_only=True)
class ObservationConfig:
    """What the policy sees (METHOD section 5); the defaults are ``observation=tentabot_flat``.

    Attributes:
        kind: ``"tentabot"`` (occupancy values H), ``"laser"`` (down-sampled scan),
            ``"laser_image"`` or ``"laser_rings"``.
        n_stack, n_skip: frames kept and the steps between them (laser image / rings: 1, 1).
        layout: ``"flat"`` (FC), ``"channels"`` (Conv1d, or images) or ``"image"`` (Conv2d).
        sensors: point sources of the occupancy encoder (``"lidar"``, ``"depth"``).
        occupancy_mode: ``"radius"`` (the paper) or ``"box"`` (the authors' code).
        sigma_max: voxel saturation count.
        min_height: sensor points at or below this height are dropped as floor (metres).
        occupancy_method: ``"auto"``, ``"dense"`` or ``"sparse"``.
        scan_downsample: keep every n-th beam for ``"laser"``.
        image_size, image_resolution: the laser image's cells per side and cell edge.
        rings_angle_levels, rings_range_levels, rings_convention: the rings' grid.
        drop_raw: remove the env's raw ``"sensors"`` entries after encoding (keeps rollouts small).
        subgoal: global guidance: the target input is a subgoal this many metres (2-3) along the
            geodesic path to the goal (:class:`~tentarl.transforms.subgoal.GeodesicSubgoal`);
            ``None``: the goal itself (the paper).
        surround_sectors: if > 0, the policy also reads ``"surround"``: the nearest LiDAR return
            in each of this many slices of the full circle (:class:`~tentarl.transforms.laser.LaserSectors`),
            stacked like the frames (``n_stack`` x ``surround_sectors`` values); it covers what
            comes from behind, outside every motion primitive. ``0``: not read (the paper).
        critic_walkers: if > 0, the critic (never the actor) also reads the env's ground truth
            on this many nearest walkers within 6 m, in the robot frame
            (:class:`~tentarl.transforms.privileged.WalkersInRobotFrame`): an asymmetric
            actor-critic. The trained policy's inputs do not change. ``0``: not read (the paper).
        walkers: if > 0, the policy (and so the critic) reads the same ground truth as its last
            vector input, ``"walkers"``, as a perfect people tracker would give it: not the
            paper's observation, and a robot running such a policy needs a tracker. It bounds
            what knowing the walkers' motion buys. ``0``: not read (the paper).
        walkers_source: where ``walkers`` comes from: ``"truth"`` (the env's ground truth),
            ``"lidar"`` (:class:`~tentarl.transforms.tracking.TrackedWalkers`: estimated from the
            robot's LiDAR returns, seen only where its beams reach, velocities from successive
            positions; given which returns are walkers and whose) or ``"lidar_map"``
            (:class:`~tentarl.transforms.people_detector.DetectedWalkers`: the same tracking on
            walkers it finds itself, as clusters of returns off the static map, associated by
            nearest neighbour; given nothing about the walkers).
        walkers_stack, walkers_skip: with ``walkers``: the policy reads the walkers of this many
            steps ``walkers_skip`` apart (:class:`~tentarl.transforms.frame_stack.SkipFrameStack`,
            present last), so it sees how they move, not only their present velocity. ``1``: the
            present only.
        walkers_forecast: with ``walkers``: steps ahead (increasing) at which the policy also
            reads where each walker slot's walker will be, forecast by the walkers' social force
            model among the map's walls (:class:`~tentarl.transforms.forecast.ForecastWalkers`,
            ``"walkers_forecast"``, ``walkers * len(walkers_forecast) * 2`` values). ``()``: none.
        tracker: the LiDAR tracker's settings (:class:`~tentarl.transforms.tracking.TrackerConfig`),
            read by the ``"lidar"`` and ``"lidar_map"`` sources.

    Examples:
        >>> from tentarl.transforms import ObservationConfig
        >>> ObservationConfig(kind="laser", layout="channels").n_stack
        5
        >>> ObservationConfig(kind="laser").uses_depth, ObservationConfig(kind="tentabot").uses_depth
        (False, True)
    """

    kind: str = "tentabot"
    n_stack: int = 5
    n_skip: int = 5
    layout: str = "flat"
    sensors: tuple[str, ...] = ("lidar", "depth")
    occupancy_mode: str = "radius"
    sigma_max: float = 1.0
    min_height: float | None = 0.05
    occupancy_method: str = "auto"
    scan_downsample: int = 4
    image_size: int = 64
    image_resolution: float = 0.1
    rings_angle_levels: int = 64
    rings_range_levels: int = 64
    rings_convention: str = "paper"
    drop_raw: bool = True
    subgoal: float | None = None
    surround_sectors: int = 0
    critic_walkers: int = 0
    walkers: int = 0
    walkers_source: str = "truth"
    walkers_stack: int = 1
    walkers_skip: int = 1
    walkers_forecast: tuple[int, ...] = ()
    tracker: TrackerConfig = field(default_factory=TrackerConfig)

    def __post_init__(self) -> None:
        if self.kind not in OBSERVATION_KINDS:
            raise ValueError(f"observation.kind: unknown {self.kind!r}; known: {list(OBSERVATION_KINDS)}")
        if self.layout not in LAYOUTS:
            raise ValueError(f"observation.layout: unknown {self.layout!r}; known: {list(LAYOUTS)}")
        for name in ("n_stack", "n_skip", "scan_downsample", "image_size", "rings_angle_levels", "rings_range_levels"):
            v = getattr(self, name)
            if v < 1:
                raise ValueError(f"observation.{name}: must be an int >= 1, got {v!r}")
        if self.kind in ("laser_image", "laser_rings") and self.layout == "image":
            raise ValueError(
                f"observation.layout: {self.kind!r} frames are already images [1, H, W]; use layout 'channels'"
            )
        if self.occupancy_mode not in ("radius", "box"):
            raise ValueError(f"observation.occupancy_mode: unknown {self.occupancy_mode!r}; known: ['radius', 'box']")
        self.sensors = tuple(self.sensors)
        if self.subgoal is not None and not self.subgoal > 0:
            raise ValueError(f"observation.subgoal: must be a positive distance (m) or null, got {self.subgoal!r}")
        for name in ("surround_sectors", "critic_walkers", "walkers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"observation.{name}: must be an int >= 0 (0: none), got {v!r}")
        for name in ("walkers_stack", "walkers_skip"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"observation.{name}: must be an int >= 1, got {v!r}")
        self.walkers_forecast = tuple(self.walkers_forecast)
        steps = self.walkers_forecast
        if any(isinstance(k, bool) or not isinstance(k, int) or k < 1 for k in steps) or list(steps) != sorted(set(steps)):
            raise ValueError(f"observation.walkers_forecast: must be increasing ints >= 1 (steps ahead), got {list(steps)}")
        if steps and not self.walkers:
            raise ValueError(f"observation.walkers_forecast={list(steps)} with observation.walkers=0: "
                             "set the walkers the policy reads (observation.walkers > 0)")
        if self.walkers_stack > 1 and not self.walkers:
            raise ValueError(f"observation.walkers_stack={self.walkers_stack} with observation.walkers=0: "
                             "set the walkers the policy reads (observation.walkers > 0)")
        if self.walkers_source not in WALKER_SOURCES:
            raise ValueError(f"observation.walkers_source: unknown {self.walkers_source!r}; known: {list(WALKER_SOURCES)}")
        if self.walkers_source != "truth" and not self.walkers:
            raise ValueError(f"observation.walkers_source={self.walkers_source!r} with observation.walkers=0: "
                             "set the walkers the policy reads (observation.walkers > 0)")
        if self.critic_walkers and self.walkers:
            raise ValueError(f"observation.critic_walkers={self.critic_walkers} with observation.walkers={self.walkers}: "
                             "a policy that reads the walkers already gives them to the critic; set one of the two")

    @property
    def vector_keys(self) -> tuple[str, ...]:
        """The vector inputs the networks read after the frames, in order.

        Examples:
            >>> from tentarl.transforms import ObservationConfig
            >>> ObservationConfig().vector_keys, ObservationConfig(surround_sectors=8).vector_keys
            (('target', 'previous_action'), ('target', 'previous_action', 'surround'))
            >>> ObservationConfig(walkers=4).vector_keys
            ('target', 'previous_action', 'walkers')
            >>> ObservationConfig(walkers=4, walkers_forecast=(10, 20)).vector_keys
            ('target', 'previous_action', 'walkers', 'walkers_forecast')
        """
        return (VECTOR_KEYS + ((SURROUND_KEY,) if self.surround_sectors else ()) + ((WALKERS_KEY,) if self.walkers else ())
                + ((WALKERS_FORECAST_KEY,) if self.walkers_forecast else ()))

    @property
    def critic_keys(self) -> tuple[str, ...]:
        """The vectors only the critic reads, after the policy's (privileged, training only).

        Examples:
            >>> from tentarl.transforms import ObservationConfig
            >>> ObservationConfig().critic_keys, ObservationConfig(critic_walkers=6).critic_keys
            ((), ('critic_walkers',))
        """
        return (CRITIC_WALKERS_KEY,) if self.critic_walkers else ()

    @property
    def uses_depth(self) -> bool:
        """Whether the observation reads the depth camera (only the occupancy encoder can)."""
        return self.kind == "tentabot" and "depth" in self.sensors


def _lidar_info(env) -> tuple[Any, float, float]:
    lidar = getattr(env, "lidar", None)
    if lidar is None:
        raise ValueError("the laser observations need env.lidar (angles, range_min, range_max)")
    return lidar.angles, float(lidar.range_min), float(lidar.range_max)


def lidar_walkers(env, *, source: str, slots: int, tracker: TrackerConfig | None = None,
                  out_key: str = WALKERS_KEY) -> Transform:
    """The people tracker over ``env``'s LiDAR that fills ``slots`` walker slots at ``out_key``:
    ``source="lidar"`` (:class:`~tentarl.transforms.tracking.TrackedWalkers`) or ``"lidar_map"``
    (:class:`~tentarl.transforms.people_detector.DetectedWalkers`), as ``observation.walkers_source``.

    Raises:
        ValueError: another source, or an env that is not the navigation env (it needs the
            walkers' body radius, the step time and, for ``"lidar_map"``, the static maps).

    Examples:
        >>> from tentarl.envs import make_env
        >>> from tentarl.transforms.pipeline import lidar_walkers
        >>> env = make_env(map="t0d", num_envs=2, seed=0, use_depth_camera=False)
        >>> type(lidar_walkers(env, source="lidar_map", slots=4)).__name__
        'DetectedWalkers'
    """
    if source not in ("lidar", "lidar_map"):
        raise ValueError(f"walkers from the LiDAR: source must be 'lidar' or 'lidar_map', got {source!r}")
    pedestrians = getattr(env, "pedestrian_sim", None)
    needs_maps = source == "lidar_map"
    missing_maps = needs_maps and getattr(env, "maps", None) is None
    if pedestrians is None or getattr(env, "config", None) is None or missing_maps:
        raise ValueError(f"observation.walkers_source={source!r} needs the navigation env "
                         "(env.pedestrian_sim for the walkers' body radius, env.config.action_duration for the "
                         f"step time{', env.maps for the static map' if needs_maps else ''})")
    common = dict(slots=slots, lidar_origin=_lidar_origin(env), body_radius=pedestrians.radius,
                  step_time=env.config.action_duration, tracker=tracker or TrackerConfig(), out_key=out_key)
    if needs_maps:
        from tentarl.transforms.people_detector import DetectedWalkers

        return DetectedWalkers(env.maps, full_circle=env.lidar.full_circle, seed=getattr(env, "initial_seed", 0),
                               **common)
    return TrackedWalkers(**common)


def _lidar_origin(env) -> tuple[float, float]:
    """The LiDAR's ``(x, y)`` in R, as the env knows it from the robot's kinematic chain."""
    origin = getattr(env, "lidar_origin", None)
    if origin is None:
        raise ValueError("the laser image needs env.lidar_origin (the LiDAR's (x, y) in the robot frame R)")
    if len(origin) != 2:
        raise ValueError(f"env.lidar_origin must be (x, y), got {origin!r}")
    return (float(origin[0]), float(origin[1]))


def _raw_sensor_keys(env) -> list:
    """The leaf keys under ``"sensors"`` of ``env``'s observation spec (ExcludeTransform takes leaves)."""
    spec = getattr(env, "observation_spec", None)
    if spec is None or "sensors" not in spec.keys():
        return [("sensors", "lidar_ranges"), ("sensors", "lidar_points"), ("sensors", "lidar_valid"),
                ("sensors", "lidar_pedestrian"), ("sensors", "depth_points"), ("sensors", "depth_valid")]
    return [("sensors", *((k,) if isinstance(k, str) else k)) for k in spec["sensors"].keys(True, True)]


def build_observation_transforms(config: ObservationConfig, env, *, robot: str | None = None) -> Compose:
    """The transforms that turn ``env``'s raw output into the variant's policy inputs.

    The result writes ``"observation"`` (the stacked frames in the configured layout),
    ``"target"`` ``[*batch, 2]`` and ``"previous_action"`` ``[*batch, 2]``; with
    ``surround_sectors`` also ``"surround"`` ``[*batch, n_stack * surround_sectors]``
    (``config.vector_keys`` lists the vectors); with ``critic_walkers`` also
    ``"critic_walkers"`` ``[*batch, critic_walkers * 5]`` (``config.critic_keys``); with
    ``walkers`` ``"walkers"`` ``[*batch, walkers_stack * walkers * 5]`` (a policy input).

    Args:
        config: the observation variant.
        env: the navigation env (for ``env.primitives``, the action table the occupancy encoder
            encodes, ``env.robot``, ``env.lidar`` and ``env.lidar_origin``).
        robot: robot preset name if ``env.robot`` is not a :class:`RobotPreset`.

    Examples:
        >>> from types import SimpleNamespace
        >>> from tentarl.primitives import MotionPrimitives
        >>> from tentarl.transforms import ObservationConfig, build_observation_transforms
        >>> env = SimpleNamespace(primitives=MotionPrimitives.from_preset("turtlebot3"), robot=None)
        >>> t = build_observation_transforms(ObservationConfig(kind="tentabot"), env, robot="turtlebot3")
        >>> [type(x).__name__ for x in t]
        ['OccupancyEncoder', 'SkipFrameStack', 'TargetObservation', 'PreviousAction', 'ExcludeTransform']
    """
    transforms: list[Transform] = []
    if config.kind == "tentabot":
        preset = getattr(env, "robot", None)
        name = robot or getattr(preset, "name", None)
        if name not in ROBOT_PRESETS:
            raise ValueError(f"the occupancy encoder needs a robot preset, got {name!r}; known: {sorted(ROBOT_PRESETS)}")
        transforms.append(OccupancyEncoder.from_preset(
            name, primitives=env.primitives, mode=config.occupancy_mode, sensors=config.sensors, min_height=config.min_height,
            sigma_max=config.sigma_max, method=config.occupancy_method, out_key="occupancy"))
        source = "occupancy"
    elif config.kind == "laser":
        _, rmin, rmax = _lidar_info(env)
        transforms.append(LaserScan(range_min=rmin, range_max=rmax, downsample=config.scan_downsample, out_key="scan"))
        source = "scan"
    elif config.kind == "laser_image":
        angles, rmin, rmax = _lidar_info(env)
        transforms.append(LaserImage(angles, range_min=rmin, range_max=rmax, size=config.image_size,
                                     resolution=config.image_resolution, origin=_lidar_origin(env),
                                     out_key="laser_image"))
        source = "laser_image"
    else:
        _, rmin, rmax = _lidar_info(env)
        transforms.append(LaserRings(range_min=rmin, range_max=rmax, angle_levels=config.rings_angle_levels,
                                     range_levels=config.rings_range_levels, convention=config.rings_convention,
                                     out_key="laser_rings"))
        source = "laser_rings"
    transforms.append(SkipFrameStack(config.n_stack, config.n_skip, layout=config.layout, in_key=source,
                                     out_key=FRAMES_KEY))
    dropped = [source]
    if config.surround_sectors:
        angles, rmin, rmax = _lidar_info(env)
        transforms.append(LaserSectors(angles, sectors=config.surround_sectors, range_min=rmin, range_max=rmax,
                                       out_key="surround_now"))
        transforms.append(SkipFrameStack(config.n_stack, config.n_skip, layout="flat", in_key="surround_now",
                                         out_key=SURROUND_KEY))
        dropped.append("surround_now")
    if config.subgoal is not None:  # the target is a subgoal along the geodesic path to the goal
        from tentarl.transforms.subgoal import GeodesicSubgoal

        if getattr(env, "maps", None) is None:
            raise ValueError("observation.subgoal needs the env's maps (env.maps) for the geodesic paths")
        transforms.append(GeodesicSubgoal(env.maps, lookahead=config.subgoal))
        transforms.append(TargetObservation(goal_key="subgoal"))
    else:
        transforms.append(TargetObservation())
    if config.critic_walkers:
        transforms.append(WalkersInRobotFrame(slots=config.critic_walkers, out_key=CRITIC_WALKERS_KEY))
    # the walkers of the present step; stacked over steps below when walkers_stack > 1
    walkers_key = WALKERS_KEY if config.walkers_stack == 1 else "walkers_now"
    if config.walkers and config.walkers_source in ("lidar", "lidar_map"):
        transforms.append(lidar_walkers(env, source=config.walkers_source, slots=config.walkers,
                                        tracker=config.tracker, out_key=walkers_key))
    elif config.walkers:
        transforms.append(WalkersInRobotFrame(slots=config.walkers, out_key=walkers_key))
    if config.walkers_forecast:
        from tentarl.transforms.forecast import ForecastWalkers

        if any(getattr(env, name, None) is None for name in ("maps", "config", "pedestrian_sim")):
            raise ValueError("observation.walkers_forecast needs the navigation env (env.maps for the walls, "
                             "env.config.action_duration for the step time, env.pedestrian_sim for the device)")
        transforms.append(ForecastWalkers(env.maps, slots=config.walkers, step_time=env.config.action_duration,
                                          horizons=config.walkers_forecast, in_key=walkers_key,
                                          out_key=WALKERS_FORECAST_KEY, device=env.pedestrian_sim.device))
    if config.walkers and config.walkers_stack > 1:
        transforms.append(SkipFrameStack(config.walkers_stack, config.walkers_skip, layout="flat", in_key=walkers_key,
                                         out_key=WALKERS_KEY))
        dropped.append(walkers_key)
    prims = env.primitives
    transforms.append(PreviousAction(prims.actions, rest_index=prims.rest_action_index))
    if config.drop_raw:
        transforms.append(ExcludeTransform(*_raw_sensor_keys(env), *dropped))
    return Compose(*transforms)
