"""Ray-cast sensors (no OpenGL): a 2D LiDAR, a depth camera, and their mounts on the robot.

- :mod:`tentarl.sensors.lidar`: :class:`LidarConfig`, beam directions, noise / drops / limits.
- :mod:`tentarl.sensors.depth`: :class:`DepthCameraConfig`, pinhole ray grid, depth validity,
  floor removal.
- :mod:`tentarl.sensors.raycast`: :class:`RayCaster`, one ``mj_multiRay`` per world and sensor
  over a thread pool.
- :mod:`tentarl.sensors.mount`: :class:`SensorMounts`, sensor -> robot-frame transforms from
  the kinematic chain (pytorch-kinematics), usable on logged real-robot joint states.

Examples:
    >>> from tentarl.sensors import LidarConfig, DepthCameraConfig
    >>> LidarConfig().num_beams, DepthCameraConfig().num_rays
    (360, 768)
"""

from tentarl.sensors.depth import DepthCameraConfig, DepthReading, depth_directions, drop_floor, process_depth
from tentarl.sensors.lidar import LidarConfig, LidarReading, lidar_directions, process_lidar
from tentarl.sensors.mount import SensorMounts, build_chain, transform_points
from tentarl.sensors.raycast import RayBatch, RayCaster

__all__ = [
    "DepthCameraConfig",
    "DepthReading",
    "depth_directions",
    "drop_floor",
    "process_depth",
    "LidarConfig",
    "LidarReading",
    "lidar_directions",
    "process_lidar",
    "SensorMounts",
    "build_chain",
    "transform_points",
    "RayBatch",
    "RayCaster",
]
