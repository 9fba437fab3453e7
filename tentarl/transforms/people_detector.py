"""The nearest walkers as a people tracker on the raw LiDAR scan finds them: no labels, no identities.

:class:`~tentarl.transforms.tracking.TrackedWalkers` (``walkers_source="lidar"``) is told which
returns come off a walker and which walker each is. :class:`DetectedWalkers`
(``walkers_source="lidar_map"``) is told neither; it reads the scan and the static map, as a
robot localised on its map would, and does what a 2D LiDAR people tracker does:

1. **background subtraction** (:func:`moving_returns`): a valid return within
   ``tracker.static_margin`` of a wall or a ground obstacle of the world's map is the map's;
   the rest are candidates (walkers, and anything the map does not hold);
2. **clustering** (:func:`cluster_returns`): candidates in beam order, a new cluster where two
   successive candidates lie more than ``tracker.cluster_gap`` apart (across the scan's seam for a
   full circle); a cluster with at least ``tracker.min_points`` returns and at most
   ``tracker.max_width`` across is a detection, its centre the returns' mean moved back by the
   body radius along the line of sight;
3. **association** (:func:`associate_nearest`): greedy nearest neighbour between the tracks'
   constant-velocity predictions and the detections, within ``tracker.gate``; a detection left
   over starts a track (nearest first, ``tracker.capacity`` tracks per world);
4. **tracks** (:class:`~tentarl.transforms.tracking.WalkerTracks`): velocities from successive
   positions, smoothed; a lost track extrapolated for ``tracker.hold_steps`` steps, then dropped.

Walkers abreast make one cluster; ``tracker.splits`` rounds cut a cluster wider than
``max_width`` at its widest gap before it is dropped. The robot's pose is exact unless
``tracker.pose_error`` / ``pose_jitter`` (and their ``_yaw``) give it a localisation error: the
map is then subtracted, and the tracks kept, where the robot believes it is.

So what it gets wrong is what such trackers get wrong: returns within the margin of a wall are
lost (a walker brushing a wall keeps only the side facing away from it), two walkers side by side
merge into one cluster (one detection between them, or none when wider than ``max_width``), a
walker hidden and seen again may take a new track (it starts at rest), a cluster on something
the map does not hold is a walker.

Examples:
    >>> import torch
    >>> from tentarl.transforms.people_detector import cluster_returns
    >>> pts = torch.tensor([[[2.0, -0.1], [2.0, 0.0], [2.0, 0.1], [0.0, 3.0], [0.1, 3.0]]])
    >>> found, mean, _ = cluster_returns(pts, torch.ones(1, 5, dtype=torch.bool), cluster_gap=0.3, min_points=2,
    ...                                  max_width=0.8, full_circle=False)
    >>> found[0, :3].tolist(), [[round(v, 2) for v in c] for c in mean[0, :2].tolist()]
    ([True, True, False], [[2.0, 0.0], [0.05, 3.0]])
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from tentarl.sim.geodesic import BlockedCells
from tentarl.sim.maps import MapSpec
from tentarl.transforms.privileged import WALKER_RANGE
from tentarl.transforms.tracking import TrackerConfig, WalkerTracks, centre_behind_returns, to_world_frame

__all__ = ["DetectedWalkers", "associate_nearest", "cluster_returns", "moving_returns"]

#: cell edge (m) of the static map's raster the background subtraction reads
MAP_RESOLUTION = 0.05


def moving_returns(points: torch.Tensor, valid: torch.Tensor, robot_pose: torch.Tensor, static: BlockedCells) -> torch.Tensor:
    """``[N, B]`` bool: valid returns that the static map does not explain.

    Args:
        points: ``[N, B, 2+]`` LiDAR returns in the robot frame R.
        valid: ``[N, B]`` bool, the beam returned.
        robot_pose: ``[N, 3]`` ``(x, y, yaw)`` in the world frame.
        static: the blocked cells of each world's map, inflated by the static margin.
    """
    world = to_world_frame(robot_pose.to(torch.float64), points[..., :2].to(torch.float64))
    valid = valid & torch.isfinite(world).all(-1)  # a return without a finite point is no candidate
    world = torch.where(valid[..., None], world, 0.0)  # nan/inf of invalid beams stay out of the lookup
    return valid & ~static(world)


def cluster_returns(points: torch.Tensor, candidate: torch.Tensor, *, cluster_gap: float, min_points: int,
                    max_width: float, full_circle: bool, splits: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Clusters of candidate returns in beam order, as detections.

    Args:
        points: ``[N, B, 2+]`` returns in R, in beam (angle) order.
        candidate: ``[N, B]`` bool, the returns to cluster.
        cluster_gap: successive candidates farther apart than this (m) start a new cluster.
        min_points: returns a cluster needs to count.
        max_width: clusters wider than this (m; twice their largest distance from their mean) do not count.
        full_circle: the last beam neighbours the first (a 360 degree scan): a cluster across
            the seam is one cluster.
        splits: rounds of cutting each cluster wider than ``max_width`` in two at its widest gap
            between successive returns (two walkers abreast are one cluster until cut); ``0``: a wide
            cluster is dropped. A cluster still too wide after the rounds is dropped.

    Returns:
        ``found`` ``[N, B]`` bool, ``mean`` ``[N, B, 2]`` (the returns' mean in R) and ``count``
        ``[N, B]``, indexed by cluster (at most one cluster per beam; slots past the last cluster are
        not found).

    Examples:
        >>> import torch
        >>> from tentarl.transforms.people_detector import cluster_returns
        >>> y = torch.tensor([-0.55, -0.45, -0.35, -0.25, 0.25, 0.35, 0.45, 0.55])   # two walkers abreast
        >>> pts = torch.stack([torch.full_like(y, 2.0), y], -1)[None]
        >>> kw = dict(cluster_gap=0.6, min_points=2, max_width=0.8, full_circle=False)
        >>> int(cluster_returns(pts, torch.ones(1, 8, dtype=torch.bool), **kw)[0].sum())   # one cluster, too wide
        0
        >>> found, mean, _ = cluster_returns(pts, torch.ones(1, 8, dtype=torch.bool), splits=1, **kw)
        >>> [[round(v, 2) for v in c] for c in mean[0][found[0]].tolist()]
        [[2.0, -0.4], [2.0, 0.4]]
    """
    if candidate.shape != points.shape[:-1] or points.dim() != 3:
        raise ValueError(f"cluster_returns: points [N, B, 2+] with candidate [N, B], got {tuple(points.shape)} and "
                         f"{tuple(candidate.shape)}")
    if isinstance(splits, bool) or not isinstance(splits, int) or splits < 0:
        raise ValueError(f"cluster_returns: splits must be an int >= 0, got {splits!r}")
    n, b = candidate.shape
    xy = points[..., :2].to(torch.float64)
    xy = torch.where(candidate[..., None], xy, 0.0)
    beam = torch.arange(b, device=xy.device).expand(n, b)
    last = torch.where(candidate, beam, -1).cummax(dim=-1).values  # latest candidate at or before each beam
    before = torch.cat([last.new_full((n, 1), -1), last[:, :-1]], 1)  # latest candidate before each beam
    if full_circle:  # the first candidate's predecessor is the scan's last one
        before = torch.where(before < 0, last[:, -1:], before)
    gap = (xy - xy.gather(1, before.clamp(min=0)[..., None].expand(n, b, 2))).norm(dim=-1)
    start = candidate & ((before < 0) | (gap > cluster_gap))
    weight = candidate.to(xy.dtype)
    for round_ in range(splits + 1):
        slot = _cluster_ids(candidate, start)
        count = torch.zeros(n, b, dtype=xy.dtype, device=xy.device).scatter_add_(1, slot, weight)
        sums = torch.zeros(n, b, 2, dtype=xy.dtype, device=xy.device).scatter_add_(
            1, slot[..., None].expand(n, b, 2), xy * weight[..., None])
        mean = sums / count.clamp(min=1)[..., None]
        spread = torch.where(candidate, (xy - mean.gather(1, slot[..., None].expand(n, b, 2))).norm(dim=-1), 0.0)
        radius = torch.zeros(n, b, dtype=xy.dtype, device=xy.device).scatter_reduce_(1, slot, spread, "amax")
        wide = (2 * radius > max_width) & (count >= 2)
        if round_ == splits or not bool(wide.any()):
            break
        # cut each wide cluster at its widest gap (the first such beam): that beam starts a new cluster
        inner = candidate & ~start & wide.gather(1, slot)
        inner_gap = torch.where(inner, gap, -1.0)
        widest = torch.full((n, b), -1.0, dtype=xy.dtype, device=xy.device).scatter_reduce_(1, slot, inner_gap, "amax")
        at_widest = inner & (inner_gap == widest.gather(1, slot))
        first = torch.full((n, b), b, dtype=torch.long, device=xy.device).scatter_reduce_(
            1, slot, torch.where(at_widest, beam, b), "amin")
        start = start | (at_widest & (beam == first.gather(1, slot)))
    found = (count >= min_points) & (2 * radius <= max_width)
    return found, mean, count


def _cluster_ids(candidate: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """``[N, B]`` long: each candidate's cluster (0, 1, ... in the order their first beams start;
    0 for the other beams). Candidates before the first start continue the scan's last cluster (a
    full circle's seam); a scan without any start is one cluster."""
    ids = start.long().cumsum(-1) - 1
    last_id = ids[:, -1:].clamp(min=0)
    return torch.where(candidate & (ids >= 0), ids, torch.where(candidate, last_id, 0))


def associate_nearest(predicted: torch.Tensor, alive: torch.Tensor, detections: torch.Tensor, found: torch.Tensor, *,
                      gate: float) -> torch.Tensor:
    """Greedy nearest-neighbour association: the closest (track, detection) pair within ``gate``
    first, then the closest of the rest, each track and detection used once.

    Args:
        predicted: ``[N, T, 2]`` the tracks' predicted positions.
        alive: ``[N, T]`` bool, the track exists.
        detections: ``[N, K, 2]`` detected centres (same frame).
        found: ``[N, K]`` bool, the detection exists.
        gate: pairs farther apart than this (m) are never associated.

    Returns:
        ``[N, T]`` long: the detection each track takes, ``-1`` for none.

    Examples:
        >>> import torch
        >>> from tentarl.transforms.people_detector import associate_nearest
        >>> tracks = torch.tensor([[[0.0, 0.0], [1.0, 0.0]]])
        >>> dets = torch.tensor([[[1.1, 0.0], [0.3, 0.0], [5.0, 5.0]]])
        >>> associate_nearest(tracks, torch.ones(1, 2, dtype=torch.bool), dets, torch.ones(1, 3, dtype=torch.bool),
        ...                   gate=0.5).tolist()
        [[1, 0]]
    """
    n, t = alive.shape
    k = found.shape[1]
    match = torch.full((n, t), -1, dtype=torch.long, device=alive.device)
    if t == 0 or k == 0:
        return match
    cost = torch.cdist(predicted.to(torch.float64), detections.to(torch.float64))  # [N, T, K]
    cost = torch.where(alive[..., :, None] & found[..., None, :] & (cost <= gate), cost, math.inf)
    worlds = torch.arange(n, device=alive.device)
    for _ in range(min(t, k)):  # rounds of assignment (each world takes its best remaining pair)
        best, flat = cost.flatten(1).min(-1)
        ok = torch.isfinite(best)
        if not bool(ok.any()):
            break
        track, det = flat // k, flat % k
        w, track, det = worlds[ok], track[ok], det[ok]
        match[w, track] = det
        cost[w, track, :] = math.inf
        cost[w, :, det] = math.inf
    return match


class DetectedWalkers(WalkerTracks):
    """Writes the nearest walkers as a people tracker on the raw scan and the static map finds them.

    The slots are those of :class:`~tentarl.transforms.privileged.WalkersInRobotFrame`; the module
    docstring says how they are found. It reads the LiDAR (``("sensors", "lidar_points")``,
    ``("sensors", "lidar_valid")``), the robot's pose and velocity and, given once, each world's
    map: nothing about the walkers.

    Args:
        maps: one map per world (the base env's ``maps``).
        slots: walkers kept, nearest first (>= 1).
        lidar_origin: the LiDAR's ``(x, y)`` in the robot frame (``env.lidar_origin``).
        body_radius: the walkers' body radius the tracker assumes (m).
        step_time: time between two env steps (s; ``env.config.action_duration``).
        full_circle: the scan is a full circle (its last beam neighbours the first).
        tracker: the tracker's settings (:class:`~tentarl.transforms.tracking.TrackerConfig`).
        max_distance: tracks farther than this from the robot (m) leave their slot empty.
        out_key: output key.
        seed: seed of the localisation errors' draws (``tracker.pose_error`` and the rest; the
            pipeline gives the env's ``initial_seed``). Nothing is drawn while they are all 0.

    Examples:
        >>> import math, torch
        >>> from tensordict import TensorDict
        >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region
        >>> from tentarl.transforms.people_detector import DetectedWalkers
        >>> room = MapSpec(name="room", bounds=((-5, 5), (-5, 5)), obstacles=(BoxObstacle(name="b", center=(0.0, 3.0),
        ...                size=(1.0, 1.0, 0.5)),), start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))))
        >>> t = DetectedWalkers([room], slots=1, lidar_origin=(0.0, 0.0), body_radius=0.2, step_time=0.5,
        ...                     full_circle=False)
        >>> def frame(x):   # returns on a walker at (x, 0) and on the box
        ...     pts = torch.tensor([[[x - 0.2, -0.05, 0.2], [x - 0.2, 0.05, 0.2], [0.0, 2.5, 0.2], [0.1, 2.5, 0.2]]])
        ...     return TensorDict({("sensors", "lidar_points"): pts, ("sensors", "lidar_valid"): torch.ones(1, 4, dtype=torch.bool),
        ...                        "robot_pose": torch.zeros(1, 3), "robot_velocity": torch.zeros(1, 2)}, [1])
        >>> [round(v, 2) for v in t._reset(TensorDict({}, [1]), frame(2.0))["walkers"][0].tolist()]
        [2.0, 0.0, 0.0, 0.0, 1.0]
        >>> [round(v, 2) for v in t._call(frame(1.5))["walkers"][0].tolist()]   # 0.5 m closer in 0.5 s
        [1.5, 0.0, -0.5, 0.0, 1.0]
    """

    needs = "the navigation env's LiDAR returns and the robot's pose and velocity"

    def __init__(self, maps: Sequence[MapSpec], *, slots: int, lidar_origin: tuple[float, float], body_radius: float,
                 step_time: float, full_circle: bool, tracker: TrackerConfig | None = None,
                 max_distance: float = WALKER_RANGE, out_key: str = "walkers", seed: int = 0) -> None:
        super().__init__(in_keys=[("sensors", "lidar_points"), ("sensors", "lidar_valid"), "robot_pose",
                                  "robot_velocity"], slots=slots, lidar_origin=lidar_origin, body_radius=body_radius,
                         step_time=step_time, tracker=tracker, max_distance=max_distance, out_key=out_key)
        self.maps = list(maps)
        if not self.maps:
            raise ValueError(f"{type(self).__name__}: maps must hold one map per world, got none")
        self.full_circle = bool(full_circle)
        self.static = BlockedCells(self.maps, resolution=MAP_RESOLUTION, inflation=self.tracker.static_margin)
        cfg = self.tracker
        self._bias_std = (cfg.pose_error, cfg.pose_error, cfg.pose_error_yaw)
        self._jitter_std = (cfg.pose_jitter, cfg.pose_jitter, cfg.pose_jitter_yaw)
        self._generator = torch.Generator().manual_seed(int(seed))
        self._bias: torch.Tensor | None = None  # [N, 3] each world's localisation bias (x, y, yaw)

    def _localised(self, inputs: dict, rows: torch.Tensor | None) -> dict:
        """The pose the robot believes: the true one plus this episode's bias and this step's jitter
        (drawn on the CPU from the detector's own generator, so the env's draws do not change)."""
        if not any(self._bias_std) and not any(self._jitter_std):
            return inputs
        pose = inputs["robot_pose"]
        n = pose.shape[0]
        if self._bias is None or self._bias.shape[0] != n:
            self._bias = torch.zeros(n, 3, dtype=torch.float64)
        if rows is not None:  # a reset: its worlds draw a new bias
            fresh = torch.randn(n, 3, generator=self._generator, dtype=torch.float64) * \
                torch.tensor(self._bias_std, dtype=torch.float64)
            self._bias = torch.where(rows.reshape(n, -1)[:, :1].cpu(), fresh, self._bias)
        error = self._bias
        if any(self._jitter_std):
            error = error + torch.randn(n, 3, generator=self._generator, dtype=torch.float64) * \
                torch.tensor(self._jitter_std, dtype=torch.float64)
        return {**inputs, "robot_pose": pose + error.to(device=pose.device, dtype=pose.dtype)}

    def _track_shape(self, inputs: dict) -> tuple[torch.Size, torch.dtype, torch.device]:
        pose = inputs["robot_pose"]
        if pose.shape[:-1] != (len(self.maps),):
            raise ValueError(f"{type(self).__name__}: robot_pose of {len(self.maps)} worlds (one per map) expected, "
                             f"got shape {tuple(pose.shape)}")
        return torch.Size((len(self.maps), self.tracker.capacity)), torch.float64, pose.device

    def detections(self, inputs: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """This step's detections, nearest first: ``found`` ``[N, K]`` and world-frame centres ``[N, K, 2]``."""
        points, valid, pose = inputs[("sensors", "lidar_points")], inputs[("sensors", "lidar_valid")], inputs["robot_pose"]
        cfg = self.tracker
        candidate = moving_returns(points, valid, pose, self.static)
        found, mean, _ = cluster_returns(points, candidate, cluster_gap=cfg.cluster_gap, min_points=cfg.min_points,
                                         max_width=cfg.max_width, full_circle=self.full_circle, splits=cfg.splits)
        width = max(int(found.sum(-1).max()), 1) if found.numel() else 1
        centre = centre_behind_returns(mean, self.lidar_origin, self.body_radius)  # in R
        key = torch.where(found, centre.norm(dim=-1), math.inf)
        order = key.argsort(dim=-1, stable=True)[:, :width]
        found = found.gather(1, order)
        centre = centre.gather(1, order[..., None].expand(-1, -1, 2))
        return found, torch.where(found[..., None], to_world_frame(pose.to(torch.float64), centre), 0.0)

    def _measure(self, inputs, tracked):
        found, centres = self.detections(inputs)
        match = associate_nearest(self._predicted(), tracked, centres, found, gate=self.tracker.gate)
        n, k = found.shape
        t = match.shape[1]
        # detections a track took (column k collects the tracks that took none)
        taken = torch.zeros(n, k + 1, dtype=torch.bool, device=found.device)
        taken = taken.scatter_(1, torch.where(match >= 0, match, k), True)[:, :k]
        # detections left over start tracks in the free slots, nearest first
        new = found & ~taken
        free = ~tracked
        free_slots = (~free).long().argsort(dim=-1, stable=True)  # [N, T]: free slots first, in order
        rank = new.long().cumsum(-1) - 1  # [N, K]: the how-many-th new detection
        starts = new & (rank < free.sum(-1, keepdim=True))
        slot = free_slots.gather(1, rank.clamp(min=0, max=t - 1))
        source = torch.cat([match, match.new_full((n, 1), -1)], 1)  # column t collects the rest
        source = source.scatter_(1, torch.where(starts, slot, t),
                                 torch.arange(k, device=found.device).expand(n, k).contiguous())[:, :t]
        seen = source >= 0
        measured = centres.gather(1, source.clamp(min=0)[..., None].expand(-1, -1, 2))
        return seen, torch.where(seen[..., None], measured, 0.0)
