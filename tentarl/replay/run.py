"""Run a policy on every scan of a recorded bag: actions.csv, summary.json and a top-down plot.

:func:`replay` resolves ``policy`` exactly as ``tentarl-eval`` does
(:func:`tentarl.evaluation.policies.resolve_policy`: a run folder, a checkpoint,
``pretrained:NAME`` or a planner), builds the policy's observation transforms
(:func:`tentarl.transforms.build_observation_transforms`) on a :class:`tentarl.replay.env.ReplayEnv`
of the recording, and runs the same encoder and policy on each scan in order (the frame stack
and the previous action carry over from scan to scan as on the robot).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
from collections.abc import Sequence
from typing import Any

import torch

from tentarl.files import atomic_write, atomic_write_json
from tentarl.replay.bag import RecordedScans, read_bag

__all__ = ["replay", "ReplayResult", "check_goal"]


@dataclasses.dataclass
class ReplayResult:
    """What :func:`replay` computed (also written to ``output_dir``).

    Attributes:
        times: ``[T]`` seconds since the first scan.
        actions: ``[T]`` the chosen primitive per scan.
        velocities: ``[T, 2]`` its ``(v, w)``.
        occupancy: ``[T, K]`` the occupancy values of the primitives at each scan.
        files: the files written (``actions_csv``, ``summary``, ``plot``).
    """

    times: torch.Tensor
    actions: torch.Tensor
    velocities: torch.Tensor
    occupancy: torch.Tensor
    files: dict[str, str]


def check_goal(goal: Sequence[float], scans: RecordedScans, *, margin: float) -> tuple[float, float]:
    """The goal as ``(x, y)``, checked against the odometry's range.

    The goal is in the odometry frame; it must lie within ``margin`` (the LiDAR's range) of the
    box the recorded positions span, else the recording says nothing about the way there.

    Raises:
        ValueError: naming the goal, the odometry frame and its range.
    """
    if len(goal) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in goal):
        raise ValueError(f"goal must be [x, y] (two finite numbers in the odometry frame), got {list(goal)!r}")
    x0, x1, y0, y1 = scans.odom_box
    x, y = float(goal[0]), float(goal[1])
    if not (x0 - margin <= x <= x1 + margin and y0 - margin <= y <= y1 + margin):
        raise ValueError(
            f"goal [{x}, {y}] is outside the range of the odometry frame {scans.odom_frame!r}: the recorded "
            f"positions span x [{x0:.2f}, {x1:.2f}], y [{y0:.2f}, {y1:.2f}], so goals must lie within "
            f"x [{x0 - margin:.2f}, {x1 + margin:.2f}], y [{y0 - margin:.2f}, {y1 + margin:.2f}] "
            f"(LiDAR range {margin} m around them)"
        )
    return x, y


def _policy_parts(source):
    """LiDAR, primitives and robot preset of the env the policy was made for (one probe world)."""
    from tentarl.envs import make_env

    probe = make_env(map="t0s", robot=source.robot, num_envs=1, seed=0, config=source.env_config,
                     use_depth_camera=False)
    parts = (probe.lidar, probe.primitives, probe.robot)
    probe.close()
    return parts


def replay(
    bag: str | os.PathLike,
    *,
    policy: str,
    goal: Sequence[float],
    output_dir: str | os.PathLike,
    plot: bool = True,
    **read_options: Any,
) -> ReplayResult:
    """Runs ``policy`` on every scan of ``bag``; writes ``actions.csv``, ``summary.json``, ``replay.png``.

    ``actions.csv`` has one row per scan: ``time`` (s since the first scan), ``stamp`` (the
    bag's clock), ``action`` (primitive index), ``v``, ``w`` (its velocities) and ``H_0`` ...
    ``H_{K-1}``, the occupancy values of the primitives (the Tentabot encoder of the policy's
    robot on the same points; for a Tentabot policy exactly what it observed).

    Args:
        bag: a ROS 1 ``.bag`` file or a ROS 2 bag folder.
        policy: anything ``tentarl-eval policy=`` takes.
        goal: ``(x, y)`` in the odometry frame.
        output_dir: where the files go (created).
        plot: write the top-down ``replay.png``.
        **read_options: keyword options of :func:`tentarl.replay.bag.read_bag` (``scan_topic``,
            ``odom_topic``, ``cloud_topic``, ``mount``, ``cloud_mount``, ``camera_info_topic``,
            ``depth_stride``), whose defaults are the one place of their defaults.

    Raises:
        tentarl.replay.bag.BagError: the bag lacks a topic, a message or a transform.
        ValueError: the goal is outside the odometry's range; the policy cannot be resolved.
    """
    from torchrl.envs import Compose, InitTracker, TransformedEnv
    from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

    from tentarl.evaluation.policies import resolve_policy
    from tentarl.replay.env import ReplayEnv
    from tentarl.transforms import OccupancyEncoder, build_observation_transforms

    source = resolve_policy(policy)
    lidar, primitives, preset = _policy_parts(source)
    scans = read_bag(bag, **read_options)
    goal_xy = check_goal(goal, scans, margin=float(lidar.range_max))
    base = ReplayEnv(scans, goal=goal_xy, lidar=lidar, primitives=primitives, robot=preset)
    notes: list[str] = []
    observation = None  # the policy's own transforms, kept as built (one Compose)
    if source.kind == "checkpoint":
        obs = source.spec.observation  # the checkpoint's PolicySpec
        if obs.kind == "tentabot" and "depth" in obs.sensors and not base.has_cloud:
            notes.append("the policy was trained with depth-camera points; the bag gives none (cloud_topic "
                         "not set), so its occupancy values come from the scan alone")
        if obs.subgoal is not None:  # the geodesic subgoal needs a map, which a bag does not carry
            notes.append(f"the policy was trained to steer to a subgoal {obs.subgoal:g} m along the geodesic path "
                         "to the goal; a bag has no map, so its target is the goal itself (give a goal a few "
                         "metres ahead, as a global planner's waypoint would be)")
            obs = dataclasses.replace(obs, subgoal=None)
        obs = dataclasses.replace(obs, drop_raw=False)
        observation = build_observation_transforms(obs, base, robot=source.robot)
    report = next((t for t in (observation or ()) if isinstance(t, OccupancyEncoder)), None)
    parts = [InitTracker()]
    if report is None:  # laser policies and planners: the occupancy values for actions.csv only
        report = OccupancyEncoder.from_preset(source.robot, sensors=("lidar", "depth"), out_key="occupancy")
        parts.append(report)
    if observation is not None:
        parts.append(observation)
    env = TransformedEnv(base, Compose(*parts))
    module = source.make_policy(env)

    times, actions, occupancy = [], [], []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.reset()
        for t in range(base.num_scans):
            td = module(td)
            actions.append(int(td["action"].reshape(-1)[0]))
            occupancy.append(td[report.out_keys[0]].reshape(-1).clone())
            times.append(float(scans.times[t]))
            if t < base.num_scans - 1:
                td = step_mdp(env.step(td), keep_other=True)
    action_t = torch.tensor(actions, dtype=torch.int64)
    vel = primitives.actions[action_t].to(torch.float32)
    H = torch.stack(occupancy)

    out = os.fspath(output_dir)
    os.makedirs(out, exist_ok=True)
    files = {"actions_csv": os.path.join(out, "actions.csv"), "summary": os.path.join(out, "summary.json")}
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(["time", "stamp", "action", "v", "w", *(f"H_{k}" for k in range(H.shape[1]))])
    for t in range(len(actions)):
        w.writerow([f"{times[t]:.6f}", f"{float(scans.stamps[t]):.9f}", actions[t],
                    f"{float(vel[t, 0]):.6g}", f"{float(vel[t, 1]):.6g}", *(f"{float(h):.6g}" for h in H[t])])
    atomic_write(files["actions_csv"], lambda f: f.write(text.getvalue().encode()))
    if plot:
        from tentarl.replay.plot import plot_replay

        files["plot"] = plot_replay(scans, actions=action_t, primitives=primitives, goal=goal_xy,
                                    path=os.path.join(out, "replay.png"), title=f"{source.name} on {os.fspath(bag)}")
    summary: dict[str, Any] = {
        "bag": os.fspath(bag), "policy": source.name, "goal": list(goal_xy), "scans": len(actions),
        "duration_s": times[-1] if times else 0.0, "read_options": read_options, "odom_frame": scans.odom_frame, "base_frame": scans.base_frame,
        "scan_frame": scans.scan_frame, "recorded_beams": int(scans.ranges.shape[1]),
        "policy_beams": int(base.ranges.shape[1]), "notes": notes, "files": files,
    }
    atomic_write_json(summary, files["summary"], indent=2)
    env.close()
    return ReplayResult(times=torch.tensor(times, dtype=torch.float64), actions=action_t, velocities=vel,
                        occupancy=H, files=files)


# re-exported for the CLI's error handling
__all__.append("BagError")
