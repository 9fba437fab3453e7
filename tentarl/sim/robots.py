"""Robots: MJCF assets, their YAML configuration and the MuJoCo drive set-up.

A robot is an MJCF file in ``tentarl/assets/robots/`` (see the comment at the top of each) plus
a config ``configs/robots/<name>.yaml`` read into the schema :class:`RobotConfig`: which
:data:`tentarl.primitives.ROBOT_PRESETS` entry gives its motion primitives and boxes, the drive's
acceleration limits, the LiDAR and depth camera, and the targets of its other joints (Stretch's
pan-tilt head).

Drive model: the base moves in the plane (slides along world x and y, hinge about z). Three
velocity actuators with a site transmission act in the body frame: forward velocity ``v``,
yaw rate ``w`` and a lateral one held at 0 (the wheels' side grip). Each tracks its command
with time constant ``drive.time_constant`` until its force saturates at
``mass * max_acceleration``: the acceleration limits are real, and so is the robot being
stopped (or pushed) by contacts.

Examples:
    >>> from tentarl.sim.robots import load_robot
    >>> robot = load_robot("turtlebot3")
    >>> robot.config.lidar.num_beams, robot.preset.name
    (360, 'turtlebot3')
    >>> model = robot.spec().compile()
    >>> round(float(model.actuator("drive_forward").forcerange[1]), 3)  # 1 kg at 2.5 m/s^2
    2.505
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

from tentarl.config import is_yaml_path
from tentarl.primitives import ROBOT_PRESETS, RobotPreset
from tentarl.sensors.depth import DepthCameraConfig
from tentarl.sensors.lidar import LidarConfig

__all__ = [
    "DriveConfig",
    "RobotConfig",
    "Robot",
    "config_dir",
    "load_robot_config",
    "load_robot",
    "robot_asset_path",
    "robot_asset_xml",
    "BASE_JOINTS",
    "DRIVE_ACTUATORS",
]

#: the planar base joints every robot asset has, in qpos order
BASE_JOINTS = ("slide_x", "slide_y", "yaw")
#: the body-frame drive actuators every robot asset has, in ctrl order
DRIVE_ACTUATORS = ("drive_forward", "drive_lateral", "drive_yaw")
_GRAVITY = 9.81


def config_dir(group: str) -> Path:
    """The folder of a config group (``configs/<group>``), installed or in the checkout.

    Examples:
        >>> from tentarl.sim.robots import config_dir
        >>> (config_dir("robots") / "turtlebot3.yaml").is_file()
        True
    """
    try:
        root = Path(str(resources.files("tentarl.configs")))
    except ModuleNotFoundError:
        root = Path(__file__).resolve().parents[2] / "configs"
    return root / group


def robot_asset_path(name: str) -> Path:
    """Path of a shipped robot MJCF (``tentarl/assets/robots/<name>.xml``).

    Examples:
        >>> from tentarl.sim.robots import robot_asset_path
        >>> robot_asset_path("stretch").name
        'stretch.xml'
    """
    path = Path(__file__).resolve().parents[1] / "assets" / "robots" / f"{name}.xml"
    if not path.is_file():
        known = sorted(p.stem for p in path.parent.glob("*.xml"))
        raise ValueError(f"unknown robot asset {name!r}; shipped: {known}")
    return path


def robot_asset_xml(name: str) -> str:
    """The MJCF text of a shipped robot asset.

    Examples:
        >>> from tentarl.sim.robots import robot_asset_xml
        >>> robot_asset_xml("turtlebot3").count('<site name="lidar"')
        1
    """
    return robot_asset_path(name).read_text()


@dataclass(frozen=True, kw_only=True)
class DriveConfig:
    """Limits of the differential drive (``drive`` block of a robot config).

    Args:
        max_linear_acceleration: bound on forward acceleration (m/s^2).
        max_angular_acceleration: bound on yaw acceleration (rad/s^2).
        lateral_grip: side-grip friction coefficient of the wheels (lateral force bound is
            ``lateral_grip * mass * 9.81``).
        time_constant: velocity tracking time constant below saturation (s).

    Examples:
        >>> from tentarl.sim.robots import DriveConfig
        >>> DriveConfig().max_linear_acceleration
        2.5
    """

    max_linear_acceleration: float = 2.5
    max_angular_acceleration: float = 10.0
    lateral_grip: float = 0.8
    time_constant: float = 0.02

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if not math.isfinite(val) or val <= 0:
                raise ValueError(f"drive.{f.name} must be a finite positive number, got {val!r}")


@dataclass(frozen=True, kw_only=True)
class RobotConfig:
    """A robot (the schema of ``configs/robots/<name>.yaml``; unknown keys are refused).

    Args:
        name: robot name.
        asset: MJCF file name in ``tentarl/assets/robots`` (without ``.xml``).
        preset: key of :data:`tentarl.primitives.ROBOT_PRESETS` (primitives, boxes, footprint).
        drive: acceleration limits.
        lidar: the 2D LiDAR.
        depth_camera: the depth camera, or ``None`` for a robot without one.
        joints: targets (rad) of the non-base joints, held by the position actuators of the
            same name (and the joints' initial positions).

    Examples:
        >>> from tentarl.sim.robots import load_robot_config
        >>> cfg = load_robot_config("stretch")
        >>> cfg.preset, sorted(cfg.joints)
        ('stretch', ['head_pan', 'head_tilt'])
        >>> load_robot_config("turtlebot3").depth_camera.width
        32
    """

    name: str
    asset: str
    preset: str
    drive: DriveConfig = field(default_factory=DriveConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    depth_camera: DepthCameraConfig | None = field(default_factory=DepthCameraConfig)
    joints: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.preset not in ROBOT_PRESETS:
            raise ValueError(f"preset: unknown robot preset {self.preset!r}; known: {sorted(ROBOT_PRESETS)}")
        for k, v in self.joints.items():
            if not math.isfinite(v):
                raise ValueError(f"joints.{k}: expected a finite number (rad), got {v!r}")


def load_robot_config(name_or_path: str | Path) -> RobotConfig:
    """Loads and validates a robot config by name (``configs/robots/<name>.yaml``) or path.

    A robot YAML may start from another robot, ``base: <name>`` (a shipped name or a path), and
    hold only what differs; mappings merge key by key, everything else replaces the base's value.

    Raises:
        ConfigError: an unknown robot or base (naming it and the shipped ones), a base that leads
            back to itself, or what :func:`tentarl.config.from_plain` refuses (naming the file).

    Examples:
        >>> from tentarl.sim.robots import load_robot_config
        >>> load_robot_config("turtlebot3").depth_camera.width
        32
        >>> rev = load_robot_config("turtlebot3_reverse")     # base: turtlebot3
        >>> rev.preset, rev.lidar == load_robot_config("turtlebot3").lidar
        ('turtlebot3_reverse', True)
    """
    from tentarl.config import from_plain

    path = _robot_path(name_or_path)
    return from_plain(RobotConfig, _robot_data(path, ()), where=str(path))


def _robot_path(name_or_path: str | Path) -> Path:
    from tentarl.config import ConfigError

    path = Path(name_or_path)
    if not is_yaml_path(path):
        path = config_dir("robots") / f"{name_or_path}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in config_dir("robots").glob("*.yaml"))
            raise ConfigError(f"unknown robot {str(name_or_path)!r}; shipped: {known}")
    return path


def _robot_data(path: Path, chain: tuple[Path, ...]) -> Any:
    """The plain data of a robot YAML with its ``base`` chain merged in."""
    from tentarl.config import ConfigError, read_yaml

    data = read_yaml(path)
    if not isinstance(data, dict) or "base" not in data:
        return data
    data = dict(data)
    base = data.pop("base")
    if not isinstance(base, str):
        raise ConfigError(f"{path}: base: expected a robot name or YAML path, got {base!r}")
    base_path = _robot_path(base)
    if base_path.resolve() in {p.resolve() for p in (*chain, path)}:
        raise ConfigError(f"{path}: base: {base!r} leads back to {path.name}")
    from omegaconf import OmegaConf

    merged = OmegaConf.merge(OmegaConf.create(_robot_data(base_path, (*chain, path))), OmegaConf.create(data))
    return OmegaConf.to_container(merged, resolve=False)


class Robot:
    """A configured robot: its MJCF, preset, drive parameters and sensor mounts.

    Args:
        config: the robot config.

    Attributes:
        config: the :class:`RobotConfig`.
        preset: the :class:`tentarl.primitives.RobotPreset` named by ``config.preset``.
        xml: the MJCF text of the asset.

    Examples:
        >>> from tentarl.sim.robots import load_robot
        >>> r = load_robot("stretch")
        >>> r.joint_names
        ['head_pan', 'head_tilt']
        >>> r.sensor_sites
        ('lidar', 'depth_camera')
    """

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.preset: RobotPreset = ROBOT_PRESETS[config.preset]
        self.xml = robot_asset_xml(config.asset)
        model = self._raw_spec().compile()
        for j in BASE_JOINTS:
            if model.joint(j) is None:  # pragma: no cover - mujoco raises KeyError itself
                raise ValueError(f"robot asset {config.asset!r} lacks the base joint {j!r}")
        missing = [a for a in DRIVE_ACTUATORS if a not in {model.actuator(i).name for i in range(model.nu)}]
        if missing:
            raise ValueError(f"robot asset {config.asset!r} lacks the drive actuators {missing}")
        self.mass = float(model.dof_M0[model.joint("slide_x").dofadr[0]])
        self.yaw_inertia = float(model.dof_M0[model.joint("yaw").dofadr[0]])
        base_joint_ids = {model.joint(j).id for j in BASE_JOINTS}
        self.joint_names: list[str] = [
            model.joint(i).name for i in range(model.njnt) if i not in base_joint_ids
        ]
        unknown = sorted(set(config.joints) - set(self.joint_names))
        if unknown:
            raise ValueError(f"joints: {unknown} are not joints of asset {config.asset!r} ({self.joint_names})")
        sites = {model.site(i).name for i in range(model.nsite)}
        for s in self.sensor_sites:
            if s not in sites:
                raise ValueError(f"sensor site {s!r} is not in asset {config.asset!r} (sites: {sorted(sites)})")

    @property
    def name(self) -> str:
        """The robot's name."""
        return self.config.name

    @property
    def sensor_sites(self) -> tuple[str, ...]:
        """Sites of the configured sensors (LiDAR first)."""
        sites = (self.config.lidar.site,)
        if self.config.depth_camera is not None:
            sites += (self.config.depth_camera.site,)
        return sites

    @cached_property
    def mounts(self):
        """The :class:`tentarl.sensors.mount.SensorMounts` of the sensor sites."""
        from tentarl.sensors.mount import SensorMounts

        return SensorMounts(self.xml, sites=self.sensor_sites)

    def _raw_spec(self):
        import mujoco

        return mujoco.MjSpec.from_string(self.xml)

    def spec(self):
        """A fresh ``mujoco.MjSpec`` of the robot with the drive limits of the config applied.

        Examples:
            >>> from tentarl.sim.robots import load_robot
            >>> m = load_robot("stretch").spec().compile()
            >>> m.nu
            5
        """
        spec = self._raw_spec()
        d = self.config.drive
        tau = d.time_constant
        settings = {
            "drive_forward": (self.mass / tau, self.mass * d.max_linear_acceleration),
            "drive_lateral": (self.mass / tau, d.lateral_grip * self.mass * _GRAVITY),
            "drive_yaw": (self.yaw_inertia / tau, self.yaw_inertia * d.max_angular_acceleration),
        }
        for name, (kv, fmax) in settings.items():
            act = spec.actuator(name)
            act.gainprm[0] = kv
            act.biasprm[2] = -kv
            act.forcerange = [-fmax, fmax]
        return spec

    def initial_joint_positions(self) -> dict[str, float]:
        """Initial positions / targets of the non-base joints (0 unless configured)."""
        return {j: float(self.config.joints.get(j, 0.0)) for j in self.joint_names}


def load_robot(name_or_config: str | Path | RobotConfig | Robot) -> Robot:
    """A :class:`Robot` from a name, a config file path, a :class:`RobotConfig` or a Robot.

    Examples:
        >>> from tentarl.sim.robots import load_robot
        >>> round(load_robot("turtlebot3").mass, 3)
        1.002
    """
    if isinstance(name_or_config, Robot):
        return name_or_config
    if isinstance(name_or_config, RobotConfig):
        return Robot(name_or_config)
    if isinstance(name_or_config, (str, Path)):
        return Robot(load_robot_config(name_or_config))
    raise ValueError(f"robot: expected a name, path, RobotConfig or Robot, got {name_or_config!r}")
