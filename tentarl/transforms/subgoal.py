"""Global guidance: the goal replaced by a subgoal a few metres along the geodesic path on the map.

The policy sees a local window of the world (LiDAR, occupancy of motion primitives); a goal behind
a U-shaped pocket pulls it into the pocket. :class:`GeodesicSubgoal` writes ``"subgoal"``
``[N, 2]``: the farthest point of the shortest free path from the robot to the goal that lies at
most ``lookahead`` metres (2-3 m) along the path beyond the path point nearest to the robot and
can be seen from the robot (the straight segment to it is free on the grid; the goal itself
once within reach). Paths come from :class:`tentarl.sim.geodesic.FreeSpace` (the evaluation's geodesic
grid) of each world's map, computed when a world's goal changes (reset) or when the robot
strays more than ``replan_distance`` from its path, and kept as padded polylines, so that a
step is a few tensor ops over all worlds. ``TargetObservation(goal_key="subgoal")`` then feeds
it to the policy; the env's reward and termination still use the real goal.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from tentarl.sim.maps import BoxObstacle, MapSpec, Region
    >>> from tentarl.transforms.subgoal import GeodesicSubgoal
    >>> wall = BoxObstacle(name="w", center=(0.0, -0.5), size=(0.2, 3.0, 1.0))   # open above y = 1
    >>> spec = MapSpec(name="gap", bounds=((-2, 2), (-2, 2)), obstacles=(wall,),
    ...                start_regions=(Region(x=(-1, -1), y=(0, 0)), Region(x=(1, 1), y=(0, 0))))
    >>> t = GeodesicSubgoal([spec], lookahead=1.0)
    >>> td = TensorDict({"robot_pose": torch.tensor([[-1.0, 0.0, 0.0]]), "goal": torch.tensor([[1.0, 0.0]])}, [1])
    >>> sub = t._call(td)["subgoal"][0]
    >>> bool(sub[1] > 0.5), bool(sub[0] < 0.0)     # up towards the gap, not through the wall
    (True, True)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Transform

from tentarl.sim.geodesic import BlockedCells
from tentarl.sim.maps import MapSpec

__all__ = ["GeodesicSubgoal"]


class GeodesicSubgoal(Transform):
    """Writes ``out_key`` ``[N, 2]``: a subgoal ``lookahead`` m along the geodesic path to the goal.

    Args:
        maps: One map per world (the base env's ``maps``).
        lookahead: Distance (m) along the path beyond the nearest path point (2-3 m for the
            Turtlebot3's 2.5 m primitives).
        replan_distance: Re-plan a world's path when the robot is farther than this from it (m).
        resolution: Grid step (m) of the paths.
        inflation: Body radius (m) the paths keep from walls and obstacles.
        spacing: Spacing (m) of the polyline points.
        pose_key: Robot pose ``(x, y, yaw)`` key. goal_key: Goal ``(x, y)`` key. out_key: Output key.
    """

    def __init__(self, maps: Sequence[MapSpec], *, lookahead: float = 2.5, replan_distance: float = 1.0,
                 resolution: float = 0.1, inflation: float = 0.25, spacing: float = 0.1,
                 pose_key: str = "robot_pose", goal_key: str = "goal", out_key: str = "subgoal") -> None:
        super().__init__(in_keys=[pose_key, goal_key], out_keys=[out_key])
        for name, v in (("lookahead", lookahead), ("replan_distance", replan_distance), ("resolution", resolution),
                        ("spacing", spacing)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ValueError(f"subgoal.{name} must be a positive number, got {v!r}")
        self.maps = list(maps)
        self.lookahead, self.replan_distance = float(lookahead), float(replan_distance)
        self.resolution, self.inflation, self.spacing = float(resolution), float(inflation), float(spacing)
        n = len(self.maps)
        self._points = torch.zeros(n, 1, 2, dtype=torch.float64)  # [N, L, 2] padded with the goal
        self._arc = torch.zeros(n, 1, dtype=torch.float64)  # [N, L] arc length from the path's start
        self._goal = torch.full((n, 2), float("nan"), dtype=torch.float64)
        self._window = int(round(self.lookahead / self.spacing)) + 1  # path points ahead to test
        self._samples = torch.linspace(0.0, 1.0, 12, dtype=torch.float64)[1:]  # along each sight line
        self._blocked = BlockedCells(self.maps, resolution=self.resolution, inflation=self.inflation)

    def _visible(self, origin: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """``[N, K]``: the segment from ``origin`` [N, 2] to each of ``points`` [N, K, 2] is free
        (samples within 0.1 m of the robot are not tested: it may stand in the inflated zone)."""
        seg = points - origin[:, None]  # [N, K, 2]
        q = origin[:, None, None] + seg[:, :, None] * self._samples[:, None]  # [N, K, S, 2]
        blocked = self._blocked(q)
        near = (seg.norm(dim=-1)[..., None] * self._samples) < 0.1
        return ~(blocked & ~near).any(-1)

    def _plan(self, worlds: np.ndarray, pose: torch.Tensor, goal: torch.Tensor) -> None:
        """New polylines for ``worlds`` (a Python loop over the worlds that re-plan only)."""
        from tentarl.sim.geodesic import free_space

        paths = {}
        for i in worlds.tolist():
            fs = free_space(self.maps[i], resolution=self.resolution, inflation=self.inflation)
            start, end = pose[i, :2].tolist(), goal[i].tolist()
            corners = fs.path(start, end)
            if corners is None:  # no free path on the grid: head for the goal
                corners = np.array([start, end])
            seg = np.diff(corners, axis=0)
            lengths = np.hypot(seg[:, 0], seg[:, 1])
            arc = np.concatenate([[0.0], np.cumsum(lengths)])
            s = np.arange(0.0, arc[-1], self.spacing)
            s = np.append(s, arc[-1])
            pts = np.stack([np.interp(s, arc, corners[:, 0]), np.interp(s, arc, corners[:, 1])], -1)
            paths[i] = (torch.as_tensor(pts), torch.as_tensor(s))
        width = max([self._points.shape[1], *(p.shape[0] for p, _ in paths.values())])
        if width > self._points.shape[1]:  # pad every polyline with its last point
            extra = width - self._points.shape[1]
            self._points = torch.cat([self._points, self._points[:, -1:].expand(-1, extra, -1)], 1)
            self._arc = torch.cat([self._arc, self._arc[:, -1:].expand(-1, extra)], 1)
        for i, (pts, s) in paths.items():
            k = pts.shape[0]
            self._points[i, :k], self._points[i, k:] = pts, pts[-1]
            self._arc[i, :k], self._arc[i, k:] = s, s[-1]
        self._goal[worlds] = goal[worlds]

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        pose = next_tensordict.get(self.in_keys[0])
        goal = next_tensordict.get(self.in_keys[1])
        if pose.shape[:-1] != (len(self.maps),):
            raise ValueError(f"subgoal: expected poses of {len(self.maps)} worlds, got shape {tuple(pose.shape)}")
        p64, g64 = pose.detach().to("cpu", torch.float64), goal.detach().to("cpu", torch.float64)
        changed = ~(self._goal == g64).all(-1)
        if bool(changed.any()):
            self._plan(changed.nonzero().squeeze(-1).numpy(), p64, g64)
        d = (self._points - p64[:, None, :2]).norm(dim=-1)  # [N, L]
        near, idx = d.min(dim=-1)
        stray = near > self.replan_distance
        if bool(stray.any()):
            self._plan(stray.nonzero().squeeze(-1).numpy(), p64, g64)
            d = (self._points - p64[:, None, :2]).norm(dim=-1)
            near, idx = d.min(dim=-1)
        last = self._arc.shape[1] - 1
        ahead = (idx[:, None] + torch.arange(self._window)).clamp(max=last)  # [N, K] path points ahead
        within = self._arc.gather(1, ahead) <= self._arc.gather(1, idx[:, None]) + self.lookahead + 1e-9
        cand = self._points.gather(1, ahead[..., None].expand(-1, -1, 2))  # [N, K, 2]
        ok = within & self._visible(p64[:, :2], cand)
        ok[:, 0] = True  # the nearest path point, when nothing farther can be seen
        k = (ok * torch.arange(1, self._window + 1)).argmax(dim=1, keepdim=True)  # farthest ok point
        sub = cand.gather(1, k[..., None].expand(-1, -1, 2)).squeeze(1)
        next_tensordict.set(self.out_keys[0], sub.to(goal.dtype).to(goal.device))
        return next_tensordict

    forward = _call

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        observation_spec[self.out_keys[0]] = observation_spec[self.in_keys[1]].clone()
        return observation_spec
