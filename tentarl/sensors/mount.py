"""Sensor extrinsics from the robot's kinematic chain (pytorch-kinematics).

A sensor pose is a site in the robot's MJCF. :class:`SensorMounts` builds the kinematic chain
of the robot below its base body with ``pytorch_kinematics.build_chain_from_mjcf`` (sites become
frames) and returns the sensor -> R transforms for given joint positions, batched. The same
object transforms data logged from a real robot: pass its joint states (e.g. Stretch's
``head_pan`` / ``head_tilt``) and the points of each sensor frame.

MuJoCo 4 returns numpy integers for joint types, which pytorch-kinematics 0.10 does not map;
:func:`build_chain` applies the documented work-around (``JOINT_TYPE_MAP`` keyed by ``int``).

Examples:
    >>> import torch
    >>> from tentarl.sensors.mount import SensorMounts
    >>> from tentarl.sim.robots import robot_asset_xml
    >>> mounts = SensorMounts(robot_asset_xml("stretch"), sites=("lidar", "depth_camera"))
    >>> mounts.joint_names
    ['head_pan', 'head_tilt']
    >>> T = mounts.transforms(torch.zeros(1, 2))
    >>> [round(v, 6) for v in T["lidar"][0, :3, 3].tolist()]
    [0.0, 0.0, 0.19]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch

__all__ = ["build_chain", "SensorMounts", "transform_points"]


def build_chain(xml: str, *, root_body: str = "base"):
    """A pytorch-kinematics chain of an MJCF string from ``root_body`` down.

    Examples:
        >>> from tentarl.sensors.mount import build_chain
        >>> from tentarl.sim.robots import robot_asset_xml
        >>> build_chain(robot_asset_xml("turtlebot3")).get_joint_parameter_names()
        []
    """
    import pytorch_kinematics as pk
    import pytorch_kinematics.mjcf as pk_mjcf

    pk_mjcf.JOINT_TYPE_MAP = {int(k): v for k, v in pk_mjcf.JOINT_TYPE_MAP.items()}
    try:
        return pk.build_chain_from_mjcf(xml, body=root_body)
    except KeyError as err:  # pragma: no cover - message depends on pk internals
        raise ValueError(f"cannot build a kinematic chain from body {root_body!r}: {err}") from err


def transform_points(points: torch.Tensor, transform: torch.Tensor) -> torch.Tensor:
    """Applies homogeneous transforms ``[..., 4, 4]`` to points ``[..., P, 3]``.

    Examples:
        >>> import torch
        >>> from tentarl.sensors.mount import transform_points
        >>> T = torch.eye(4); T[:3, 3] = torch.tensor([1.0, 0.0, 0.5])
        >>> transform_points(torch.zeros(2, 3), T).tolist()
        [[1.0, 0.0, 0.5], [1.0, 0.0, 0.5]]
    """
    rot = transform[..., :3, :3]
    trans = transform[..., :3, 3]
    return points @ rot.transpose(-1, -2) + trans[..., None, :]


class SensorMounts:
    """Sensor-site -> robot-frame (R) transforms from a kinematic chain.

    Args:
        xml: the robot's MJCF (a string).
        sites: names of the sensor sites.
        root_body: the body whose frame is R (its own joints, the planar base, are not part of
            the chain).
        dtype: dtype of the returned transforms.

    Attributes:
        joint_names: the chain's joints below ``root_body``, in the column order of
            ``joint_positions``; empty for a robot whose sensors are rigidly mounted.

    Examples:
        >>> import math, torch
        >>> from tentarl.sensors.mount import SensorMounts
        >>> from tentarl.sim.robots import robot_asset_xml
        >>> m = SensorMounts(robot_asset_xml("turtlebot3"), sites=("depth_camera",))
        >>> [round(v, 3) for v in m.transforms()["depth_camera"][0, :3, 3].tolist()]
        [-0.05, 0.0, 0.18]
    """

    def __init__(
        self,
        xml: str,
        *,
        sites: Sequence[str],
        root_body: str = "base",
        dtype: torch.dtype = torch.float64,
    ) -> None:
        self.chain = build_chain(xml, root_body=root_body)
        self.sites = tuple(sites)
        fk0 = self.chain.forward_kinematics(torch.zeros(1, len(self.chain.get_joint_parameter_names())))
        missing = [s for s in self.sites if s not in fk0]
        if missing:
            raise ValueError(f"sensor sites {missing} not found below body {root_body!r} (frames: {sorted(fk0)})")
        self.joint_names: list[str] = list(self.chain.get_joint_parameter_names())
        self.dtype = dtype
        self._static = {s: fk0[s].get_matrix().to(dtype) for s in self.sites} if not self.joint_names else None
        self._chain64 = self.chain.to(dtype=torch.float64)
        self._site_frames = [int(self._chain64.frame_to_idx[s]) for s in self.sites]

    @property
    def is_static(self) -> bool:
        """True when no joint moves a sensor (the transforms are constants)."""
        return not self.joint_names

    def transforms(
        self, joint_positions: torch.Tensor | Mapping[str, torch.Tensor] | None = None
    ) -> dict[str, torch.Tensor]:
        """Sensor -> R transforms ``{site: [B, 4, 4]}``.

        Args:
            joint_positions: ``[B, J]`` in the order of :attr:`joint_names`, or a mapping from
                joint name to ``[B]`` values (missing joints are 0); ``None`` for zeros (B = 1).

        Examples:
            >>> import torch
            >>> from tentarl.sensors.mount import SensorMounts
            >>> from tentarl.sim.robots import robot_asset_xml
            >>> m = SensorMounts(robot_asset_xml("stretch"), sites=("depth_camera",))
            >>> T = m.transforms({"head_tilt": torch.tensor([0.0, 0.5])})["depth_camera"]
            >>> bool(T[1, 2, 0] < 0)  # tilted down: the optical axis points below the horizon
            True
        """
        if isinstance(joint_positions, Mapping):
            unknown = sorted(set(joint_positions) - set(self.joint_names))
            if unknown:
                raise ValueError(f"unknown joints {unknown}; the chain has {self.joint_names}")
            batch = max((torch.as_tensor(v).reshape(-1).shape[0] for v in joint_positions.values()), default=1)
            q = torch.zeros(batch, len(self.joint_names), dtype=torch.float64)
            for j, name in enumerate(self.joint_names):
                if name in joint_positions:
                    q[:, j] = torch.as_tensor(joint_positions[name], dtype=torch.float64).reshape(-1)
        elif joint_positions is None:
            q = torch.zeros(1, len(self.joint_names), dtype=torch.float64)
        else:
            q = torch.as_tensor(joint_positions)
            if q.ndim != 2 or q.shape[1] != len(self.joint_names):
                raise ValueError(
                    f"joint_positions must have shape [B, {len(self.joint_names)}] ({self.joint_names}), "
                    f"got {tuple(q.shape)}"
                )
        if self._static is not None:
            return {s: t.to(q.device).expand(q.shape[0], 4, 4) for s, t in self._static.items()}
        # the tensor form of pytorch-kinematics' forward kinematics: its dict form reads every
        # frame index back with ``.item()`` (a device -> host sync per frame on CUDA)
        fk = self._chain_on(q.device).forward_kinematics_tensor(q.to(torch.float64))  # [F, B, 4, 4]
        return {s: fk[i].to(self.dtype) for s, i in zip(self.sites, self._site_frames)}

    def _chain_on(self, device: torch.device) -> object:
        """The float64 chain on ``device`` (a copy per device, made once): no host round trip."""
        if device.type == "cpu":
            return self._chain64
        chains = self.__dict__.setdefault("_chains", {})
        if device not in chains:
            import copy

            chains[device] = copy.deepcopy(self._chain64).to(dtype=torch.float64, device=device)
        return chains[device]
