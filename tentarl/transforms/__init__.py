"""TorchRL transforms that turn the raw sensor data of a navigation env into observations.

Each transform can be used alone in any TorchRL pipeline (see docs/transforms.md);
:func:`build_observation_transforms` composes them for one of the paper's seven variants.

Examples:
    >>> from tentarl.transforms import SkipFrameStack, LaserScan
    >>> SkipFrameStack(5, 5, layout="channels").history_length
    21
"""

from tentarl.transforms.frame_stack import LAYOUTS, SkipFrameStack
from tentarl.transforms.laser import (LaserImage, LaserRings, LaserScan, LaserSectors, beam_sectors, laser_image, laser_rings,
                                      normalize_scan, ring_edges, sector_ranges)
from tentarl.transforms.forecast import ForecastWalkers
from tentarl.transforms.occupancy import OccupancyEncoder, sensor_keys
from tentarl.transforms.pipeline import (CRITIC_WALKERS_KEY, FRAMES_KEY, OBSERVATION_KINDS, SURROUND_KEY, VECTOR_KEYS,
                                         WALKER_SOURCES, WALKERS_FORECAST_KEY, WALKERS_KEY, ObservationConfig,
                                         build_observation_transforms)
from tentarl.transforms.privileged import (WALKER_FEATURES, WALKER_RANGE, WalkersInRobotFrame, walker_bounds,
                                          walkers_in_robot_frame, walkers_in_world_frame)
from tentarl.transforms.robot_state import PreviousAction, TargetObservation, goal_in_robot_frame
from tentarl.transforms.people_detector import DetectedWalkers, associate_nearest, cluster_returns, moving_returns
from tentarl.transforms.tracking import TrackedWalkers, TrackerConfig, WalkerTracks, detect_walkers

__all__ = [
    "LAYOUTS",
    "FRAMES_KEY",
    "VECTOR_KEYS",
    "SURROUND_KEY",
    "CRITIC_WALKERS_KEY",
    "WALKERS_KEY",
    "WALKERS_FORECAST_KEY",
    "ForecastWalkers",
    "OBSERVATION_KINDS",
    "ObservationConfig",
    "build_observation_transforms",
    "OccupancyEncoder",
    "sensor_keys",
    "SkipFrameStack",
    "TargetObservation",
    "PreviousAction",
    "goal_in_robot_frame",
    "LaserScan",
    "LaserImage",
    "LaserRings",
    "LaserSectors",
    "beam_sectors",
    "sector_ranges",
    "normalize_scan",
    "laser_image",
    "laser_rings",
    "ring_edges",
    "WalkersInRobotFrame",
    "walkers_in_robot_frame",
    "walkers_in_world_frame",
    "walker_bounds",
    "WALKER_FEATURES",
    "WALKER_RANGE",
    "WALKER_SOURCES",
    "TrackedWalkers",
    "DetectedWalkers",
    "associate_nearest",
    "cluster_returns",
    "moving_returns",
    "TrackerConfig",
    "WalkerTracks",
    "detect_walkers",
]
