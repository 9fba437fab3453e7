"""Batched social force pedestrians (pedsim-style), all worlds and agents at once in torch.

The model follows libpedsim as configured by the authors (pedsim_ros noetic-akmandor, see
MAPS.md): an agent of mass 1 accelerates by

``a = f_des * (v0 e - v) / tau + f_soc * sum_j F_soc(i, j) + f_obs * F_obs(i) [+ f_rob * F_soc(i, robot)]``

- goal attraction towards the current waypoint with relaxation time ``tau`` (pedsim 0.5 s);
- agent-agent repulsion: pedsim's social force (Moussaid et al. 2009: ``lambda = 2``,
  ``gamma = 0.35``, ``n = 2``, ``n' = 3``, factor 5.1) plus a short-range body-contact term that
  keeps the 0.3 m bodies from overlapping (pedsim has none; ``contact_stiffness=0`` turns it off);
- agent-obstacle repulsion from the nearest wall or obstacle (pedsim: ``exp(-(d - r) / sigma)`` with
  agent radius ``r = 0.35`` along the outward normal of the closest point, factor 10). Boxes use the
  closest point of the rotated box, cylinders that of the disc. pedsim's ``sigma = 0.8`` m was never
  active in the authors' worlds; with it pedestrians stall a metre from walls before reaching
  waypoints close to them, so the default here is ``sigma = 0.2``;
- optional reaction to the robot (a social force from an agent at ``robot_xy``), off by default;
- group forces (pedsim after Moussaid et al. 2010) between the agents of a group with
  ``walk_together``: gaze (an agent ahead of its group's centre of mass slows down, so that the
  group walks abreast), coherence (pulled back to the centre once farther than ``(n - 1) / 2``
  m, softened by ``tanh``) and repulsion between members closer than
  ``group_repulsion_distance``; pedsim_ros's factors 3, 2 and 1.

Velocities are integrated semi-implicitly (``v += a h``, capped at ``v0``, ``x += v h``) over internal
sub-steps of at most ``dt_internal``. Time: each map's ``pedestrian_time_factor`` ``k`` (pedsim's
``simulation_factor``) runs the model on a clock ``k`` times slower than the simulation, exactly as
pedsim_ros did, so cruise speeds (``speed_mean``, given in simulation time) and relaxation times
(also given in simulation time, ``0.5 / k``) match MAPS.md.

Waypoints are discs: an agent heads to the centre (the direction to the nearest point of the disc)
and switches to the next entry of its cycle as soon as it is within the radius; ``random_goals``
agents draw a new free point of the map instead. With ``route_around_obstacles`` (default) a
``random_goals`` agent draws its goal among ``goal_candidates`` fixed free points of its map and
walks along the geodesic descent direction to it (:meth:`tentarl.sim.geodesic.FreeSpace.descent_directions`,
tabulated once per map, one gather per sub-step), so it goes around furniture instead of
pressing against it; other routes are expected to list waypoints through free space
(:func:`tentarl.sim.worlds.validate.route_waypoints` does that for generated worlds).

Examples:
    >>> import torch
    >>> from tentarl.sim.maps import load_map
    >>> from tentarl.sim.pedestrians import PedestrianSimulator
    >>> sim = PedestrianSimulator([load_map("t2d"), load_map("t0d")])
    >>> sim.reset(torch.ones(2, dtype=torch.bool), generator=torch.Generator().manual_seed(0))
    >>> sim.positions.shape, sim.active.sum(-1).tolist()
    (torch.Size([2, 6, 2]), [6, 2])
    >>> sim.step(0.15)
    >>> bool((sim.velocities.norm(dim=-1)[sim.active] > 0).all())
    True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from tentarl.sim.map_model import MAX_PEDESTRIAN_SPEED
from tentarl.sim.maps import BoxObstacle, MapSpec, check_map_list

__all__ = ["PedestrianSimulator", "STANDING_SPEED", "walker_heading"]

#: a walker slower than this (m/s) keeps the heading it had (:func:`walker_heading`)
STANDING_SPEED = 1e-3


def walker_heading(velocity, previous):
    """The heading of each walker's box (rad): along its velocity, kept while it stands.

    Args:
        velocity: ``[..., 2]`` velocities, a torch tensor or a NumPy array.
        previous: ``[...]`` the headings before, of the same kind.

    Examples:
        >>> import torch
        >>> from tentarl.sim.pedestrians import walker_heading
        >>> walker_heading(torch.tensor([[0.0, 1.0], [0.0, 0.0]]), torch.tensor([0.5, 0.5])).tolist()
        [1.5707963705062866, 0.5]
    """
    if isinstance(velocity, torch.Tensor):
        moving = velocity.norm(dim=-1) > STANDING_SPEED
        return torch.where(moving, torch.atan2(velocity[..., 1], velocity[..., 0]), previous)
    import numpy as np

    moving = np.linalg.norm(velocity, axis=-1) > STANDING_SPEED
    return np.where(moving, np.arctan2(velocity[..., 1], velocity[..., 0]), previous)

_FAR = 1.0e6


# Obstacle-field tables per (map geometry, resolution, dtype, device, agent radius, sigma): a map's
# table costs seconds to tabulate and is the same for every environment (and every simulator of
# tracked walkers) built on it.
_FIELD_CACHE: dict[tuple, tuple[float, float, int, int, torch.Tensor]] = {}
# Routing tables per (map, resolution, number of candidates, dtype, device): goal candidates and
# their descent directions.
_ROUTE_CACHE: dict[tuple, tuple[torch.Tensor, torch.Tensor, tuple[float, float, int, int]]] = {}
#: Body radius (m) the pedestrian routes keep from walls and obstacles.
_ROUTE_INFLATION = 0.3


class PedestrianSimulator:
    """Pedestrians of ``N`` worlds, padded to ``P = max`` pedestrians per world.

    Args:
        maps: One map per world.
        dtype: Floating dtype of the state.
        device: Device of the state.
        avoid_walls: Repel pedestrians from walls and obstacles; ``None``: each map's
            ``pedestrians_avoid_walls``. ``False`` reproduces the authors' pedestrians.
        react_to_robot: Add the social force of the robot (needs ``robot_xy`` in :meth:`step`).
        react_probability: With ``react_to_robot``: the probability that a world's walkers react
            in an episode, drawn for every world at each :meth:`reset` (``1``: always; then
            nothing is drawn and the random stream is that of earlier versions).
        dt_internal: Longest internal integration sub-step (s of simulation time).
        agent_radius: pedsim's agent radius in the obstacle force (m).
        desired_factor: Weight of the goal attraction.
        social_factor: Weight of the pedsim social force.
        obstacle_factor: Weight of the obstacle force.
        obstacle_sigma: Range of the obstacle force (m).
        robot_factor: Weight of the robot's social force when ``react_to_robot``.
        contact_distance: Centre distance below which the body-contact repulsion acts (m).
        contact_stiffness: Body-contact acceleration per metre of overlap (pedsim time, 1/s^2).
        field_resolution: Grid step (m) of the tabulated obstacle field, interpolated bilinearly
            (built once per distinct map; the cost of a step then does not grow with the number of
            obstacles). ``None``: the exact closest-point field over all obstacles at every step.
        route_around_obstacles: ``random_goals`` agents walk geodesic routes to goals drawn among
            ``goal_candidates`` free points of their map (``False``: straight to uniform points).
        goal_candidates: Number of goal points per map for routed ``random_goals`` agents.
        route_resolution: Grid step (m) of the routing tables.
        group_gaze_factor: Weight of the group gaze force (pedsim 3).
        group_coherence_factor: Weight of the group coherence force (pedsim 2).
        group_repulsion_factor: Weight of the repulsion between group members (pedsim 1).
        group_repulsion_distance: Centre distance below which group members repel (m).
        sync_free: Never read a device value back to the host in :meth:`step` (random goals are
            then drawn at every sub-step and kept where an agent reached its goal: the same
            model, another use of the generator). ``None``: on for a CUDA ``device``.

    Attributes:
        positions: ``[N, P, 2]`` world-frame positions (inactive rows are zero).
        velocities: ``[N, P, 2]`` velocities in m/s of simulation time (inactive rows zero).
        active: ``[N, P]`` bool, real agents (padding is False).
        radius: Body half-size (m), half of the map's pedestrian box width.

    Examples:
        >>> import torch
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.sim.pedestrians import PedestrianSimulator
        >>> sim = PedestrianSimulator([load_map("m2")], avoid_walls=True)
        >>> sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
        >>> for _ in range(20):
        ...     sim.step(0.15)
        >>> bool(sim.positions[0, 0, 0] < 5.75)  # walking towards x = 0
        True
    """

    def __init__(
        self,
        maps: Sequence[MapSpec],
        *,
        dtype: torch.dtype = torch.float64,
        device: torch.device | str = "cpu",
        avoid_walls: bool | None = None,
        react_to_robot: bool = False,
        react_probability: float = 1.0,
        dt_internal: float = 0.05,
        agent_radius: float = 0.35,
        desired_factor: float = 1.0,
        social_factor: float = 5.1,
        obstacle_factor: float = 10.0,
        obstacle_sigma: float = 0.2,
        robot_factor: float = 5.1,
        contact_distance: float = 0.45,
        contact_stiffness: float = 150.0,
        field_resolution: float | None = 0.05,
        route_around_obstacles: bool = True,
        goal_candidates: int = 16,
        route_resolution: float = 0.2,
        group_gaze_factor: float = 3.0,
        group_coherence_factor: float = 2.0,
        group_repulsion_factor: float = 1.0,
        group_repulsion_distance: float = 0.6,
        sync_free: bool | None = None,
    ) -> None:
        maps = check_map_list(maps)
        if not (dt_internal > 0 and math.isfinite(dt_internal)):
            raise ValueError(f"dt_internal: expected a positive number, got {dt_internal!r}")
        if avoid_walls is not None and not isinstance(avoid_walls, bool):
            raise ValueError(f"avoid_walls: expected a bool or None, got {avoid_walls!r}")
        self.maps = maps
        self.num_worlds = n = len(maps)
        self.dtype, self.device = dtype, torch.device(device)
        if sync_free is not None and not isinstance(sync_free, bool):
            raise ValueError(f"sync_free: expected a bool or None, got {sync_free!r}")
        self.sync_free = self.device.type == "cuda" if sync_free is None else sync_free
        self.react_to_robot = bool(react_to_robot)
        if isinstance(react_probability, bool) or not 0.0 <= float(react_probability) <= 1.0:
            raise ValueError(f"react_probability: expected a number in [0, 1], got {react_probability!r}")
        self.react_probability = float(react_probability)
        #: [N, 1] 1.0 where this episode's walkers react to the robot (with react_probability < 1)
        self.reacting = torch.ones(n, 1, dtype=dtype, device=self.device)
        self.dt_internal = float(dt_internal)
        self.agent_radius = float(agent_radius)
        self.desired_factor, self.social_factor = float(desired_factor), float(social_factor)
        self.obstacle_factor, self.obstacle_sigma = float(obstacle_factor), float(obstacle_sigma)
        self.robot_factor = float(robot_factor)
        self.contact_distance, self.contact_stiffness = float(contact_distance), float(contact_stiffness)
        if field_resolution is not None and not (field_resolution > 0 and math.isfinite(field_resolution)):
            raise ValueError(f"field_resolution: expected a positive number or None, got {field_resolution!r}")
        self.field_resolution = field_resolution
        if not isinstance(goal_candidates, int) or isinstance(goal_candidates, bool) or goal_candidates < 1:
            raise ValueError(f"goal_candidates: expected a positive int, got {goal_candidates!r}")
        if not (route_resolution > 0 and math.isfinite(route_resolution)):
            raise ValueError(f"route_resolution: expected a positive number, got {route_resolution!r}")
        self.gaze_factor, self.coherence_factor = float(group_gaze_factor), float(group_coherence_factor)
        self.group_repulsion_factor = float(group_repulsion_factor)
        self.group_repulsion_distance = float(group_repulsion_distance)
        self.radius = float(maps[0].pedestrian_size[0]) / 2
        self.num_pedestrians = p = max(1, max(m.num_pedestrians for m in maps))
        self.max_pedestrians = max(m.num_pedestrians for m in maps)

        # ---- per-agent parameters (Python loop at construction only)
        w_max = 1
        for m in maps:
            for g in m.pedestrians:
                w_max = max(w_max, len(g.route_waypoints()))
        kw = {"dtype": dtype, "device": self.device}
        start = torch.zeros(n, p, 2, **kw)
        spread = torch.zeros(n, p, 2, **kw)
        speed_mean = torch.ones(n, p, **kw)
        speed_std = torch.zeros(n, p, **kw)
        tau = torch.ones(n, p, **kw)
        wp = torch.zeros(n, p, w_max, 2, **kw)
        wp_radius = torch.ones(n, p, **kw)
        route_len = torch.ones(n, p, dtype=torch.long, device=self.device)
        random_goal = torch.zeros(n, p, dtype=torch.bool, device=self.device)
        active = torch.zeros(n, p, dtype=torch.bool, device=self.device)
        group_id = torch.full((n, p), -1, dtype=torch.long, device=self.device)
        factor = torch.ones(n, **kw)
        avoid = torch.zeros(n, **kw)
        bounds = torch.zeros(n, 4, **kw)
        for i, m in enumerate(maps):
            factor[i] = m.pedestrian_time_factor
            avoid[i] = float(m.pedestrians_avoid_walls if avoid_walls is None else avoid_walls)
            bounds[i] = torch.tensor([m.bounds[0][0], m.bounds[0][1], m.bounds[1][0], m.bounds[1][1]], **kw)
            j = 0
            for gi, g in enumerate(m.pedestrians):
                route = g.route_waypoints()
                if g.walk_together and g.count > 1:
                    group_id[i, j:j + g.count] = gi
                for _ in range(g.count):
                    start[i, j] = torch.tensor(g.start, **kw)
                    spread[i, j] = torch.tensor(g.spread, **kw)
                    speed_mean[i, j], speed_std[i, j] = g.speed_mean, g.speed_std
                    tau[i, j] = g.relaxation_time
                    wp_radius[i, j] = g.waypoint_radius
                    if g.route == "random_goals":
                        random_goal[i, j] = True
                    else:
                        wp[i, j, : len(route)] = torch.tensor(route, **kw)
                        route_len[i, j] = len(route)
                    active[i, j] = True
                    j += 1
        self._start, self._spread = start, spread
        self._speed_mean, self._speed_std = speed_mean, speed_std
        self._tau_p = tau * factor[:, None]  # relaxation time on the pedsim clock
        self._wpx, self._wpy = wp[..., 0].contiguous(), wp[..., 1].contiguous()
        self._wp_r2 = wp_radius**2
        self._route_len, self._random_goal = route_len, random_goal
        self._any_random = bool(random_goal.any())
        self.active = active
        self._amask = active.to(dtype)
        self._factor = factor[:, None]  # [N, 1]
        self._factor_max = float(factor.max())
        self._bounds = bounds

        # ---- social groups: [N, P, P] membership without self-pairs
        same = (group_id[:, :, None] == group_id[:, None, :]) & (group_id[:, :, None] >= 0)
        same &= ~torch.eye(p, dtype=torch.bool, device=self.device)
        self._has_groups = bool(same.any())
        self._same = same.to(dtype)
        others = self._same.sum(-1)
        self._in_group = (others > 0).to(dtype)
        self._inv_others = 1.0 / others.clamp(min=1.0)
        self._group_max_dist = others / 2  # pedsim: (members - 1) / 2

        # ---- routes of random-goal agents
        self._routed = self.route_around_obstacles = bool(route_around_obstacles) and self._any_random
        if self._routed:
            self._build_routes(maps, float(route_resolution), int(goal_candidates))

        # ---- obstacles as rounded boxes (box: radius 0; cylinder: zero half-size, radius r)
        o_max = max(1, max(len(m.walls) + len(m.obstacles) for m in maps))
        oc = torch.full((n, o_max, 2), _FAR, **kw)
        oh = torch.zeros(n, o_max, 2, **kw)
        orad = torch.zeros(n, o_max, **kw)
        ocs = torch.zeros(n, o_max, 2, **kw)
        ocs[..., 0] = 1.0
        for i, m in enumerate(maps):
            for k, o in enumerate(m.walls + m.obstacles):
                oc[i, k] = torch.tensor(o.center, **kw)
                if isinstance(o, BoxObstacle):
                    oh[i, k] = torch.tensor(o.size[:2], **kw) / 2
                    ocs[i, k] = torch.tensor([math.cos(o.yaw), math.sin(o.yaw)], **kw)
                else:
                    orad[i, k] = o.radius
        self._ocx, self._ocy = oc[:, None, :, 0], oc[:, None, :, 1]  # [N, 1, O]
        self._ohx, self._ohy = oh[:, None, :, 0], oh[:, None, :, 1]
        self._nhx, self._nhy = -self._ohx, -self._ohy
        self._orad = orad[:, None]
        self._ocos, self._osin = ocs[:, None, :, 0], ocs[:, None, :, 1]
        self._zero = torch.zeros((), **kw)
        self._obs_gain = (self.obstacle_factor * avoid)[:, None]  # [N, 1]; 0 where walls are ignored
        self._has_obstacles = bool(avoid.any())
        self._grid = None
        if self._has_obstacles and field_resolution is not None:
            self._build_grid(maps, float(field_resolution))

        eye = torch.eye(p, dtype=dtype, device=self.device)
        self._self_off = eye * _FAR  # self-pairs pushed far away: no force, no NaN
        self._off_x = self._far_offsets(active)

        # ---- state (separate x / y tensors, see the helpers)
        z = torch.zeros(n, p, **kw)
        self._px, self._py, self._vx, self._vy = z.clone(), z.clone(), z.clone(), z.clone()
        self._tx, self._ty = z.clone(), z.clone()
        self._vmax = torch.ones(n, p, **kw)  # sim-time cruise speed
        self._wp_idx = torch.zeros(n, p, dtype=torch.long, device=self.device)
        self._generator: torch.Generator | None = None
        self._robot_prev: torch.Tensor | None = None

    # ------------------------------------------------------------------ helpers
    # Vectors are kept as separate x and y tensors: elementwise ops on [N, P, P] or [N, P, O] are a
    # few microseconds each, far cheaper than norms over a trailing dimension of 2 or complex abs.
    def _build_routes(self, maps: list[MapSpec], res: float, k: int) -> None:
        """Goal candidates ``[N, K, 2]`` and the concatenated descent-direction tables of each
        distinct map with ``random_goals`` agents (others get one dummy candidate)."""
        import numpy as np

        from tentarl.sim.geodesic import free_space

        kw = {"dtype": self.dtype, "device": self.device}
        n = self.num_worlds
        cands = torch.zeros(n, k, 2, **kw)
        count = torch.ones(n, dtype=torch.long, device=self.device)
        meta = torch.zeros(n, 5, **kw)  # x0, y0, nx, ny, offset
        tables, offsets, offset = [], {}, 0
        for i, m in enumerate(maps):
            if not any(g.route == "random_goals" for g in m.pedestrians):
                continue
            key = (m, res, k, self.dtype, str(self.device))
            if key not in _ROUTE_CACHE:
                fs = free_space(m, resolution=res, inflation=_ROUTE_INFLATION)
                wide = free_space(m, resolution=res, inflation=0.6)
                cells = np.argwhere(wide.free) if wide.free.any() else np.argwhere(fs.free)
                if len(cells) == 0:
                    raise ValueError(f"map {m.name!r}: no free point for random-goal pedestrians")
                pick = np.random.default_rng(0).choice(len(cells), size=min(k, len(cells)), replace=False)
                pts = wide.centres(cells[pick, 0], cells[pick, 1])
                dirs = fs.descent_directions(pts)  # [K, nx, ny, 2]
                _ROUTE_CACHE[key] = (torch.as_tensor(pts, **kw), torch.as_tensor(dirs.reshape(-1, 2), **kw),
                                     (fs.origin[0], fs.origin[1], fs.shape[0], fs.shape[1]))
            pts, table, (ox, oy, nx, ny) = _ROUTE_CACHE[key]
            if key not in offsets:
                offsets[key] = offset
                tables.append(table)
                offset += table.shape[0]
            cands[i, : len(pts)] = pts
            count[i] = len(pts)
            meta[i] = torch.tensor([ox, oy, nx, ny, offsets[key]], **kw)
        self._cands, self._cand_count = cands, count
        self._route_table = torch.cat(tables)
        self._r_x0, self._r_y0 = meta[:, 0:1], meta[:, 1:2]
        self._r_nx, self._r_ny = meta[:, 2:3].long(), meta[:, 3:4].long()
        self._r_off = meta[:, 4:5].long()
        self._r_inv = 1.0 / res
        self._goal_k = torch.zeros(n, self.num_pedestrians, dtype=torch.long, device=self.device)

    def _route_direction(self, px: torch.Tensor, py: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Descent direction ``[N, P]`` (x, y) towards each routed agent's goal (zero: none)."""
        ix = torch.minimum(((px - self._r_x0) * self._r_inv).round().clamp(min=0).long(), self._r_nx - 1)
        iy = torch.minimum(((py - self._r_y0) * self._r_inv).round().clamp(min=0).long(), self._r_ny - 1)
        flat = self._r_off + (self._goal_k * self._r_nx + ix) * self._r_ny + iy
        d = self._route_table[flat]
        return d[..., 0], d[..., 1]

    def _build_grid(self, maps: list[MapSpec], res: float) -> None:
        """Tabulate the exact field (signed distance, normal) of each distinct map on a grid of
        ``res`` over its bounds plus 0.5 m; :meth:`_grid_field` interpolates it bilinearly, at a cost
        independent of the number of obstacles."""
        kw = {"dtype": self.dtype, "device": self.device}
        first: dict[MapSpec, int] = {}
        for i, m in enumerate(maps):
            first.setdefault(m, i)
        tables, base = [], {}
        meta = torch.zeros(len(maps), 5, **kw)  # x0, y0, W, H, offset
        offset = 0
        for m, i in first.items():
            # the field depends on the map's geometry only (a simulator of tracked walkers shares it)
            key = (m.bounds, m.walls, m.obstacles, m.num_pedestrians > 0, res, self.dtype, str(self.device),
                   self.agent_radius, self.obstacle_sigma)
            if key not in _FIELD_CACHE:
                _FIELD_CACHE[key] = self._field_table(m, i, res)
            x0, y0, w, h, table = _FIELD_CACHE[key]
            tables.append(table)
            base[m] = (x0, y0, w, h, offset)
            offset += w * h
        for i, m in enumerate(maps):
            meta[i] = torch.tensor(base[m], **kw)
        self._grid = torch.cat(tables)  # [L, 3]
        self._g_x0, self._g_y0 = meta[:, 0:1], meta[:, 1:2]
        self._g_w = meta[:, 2:3].long()
        self._g_wmax, self._g_hmax = meta[:, 2:3] - 1.0001, meta[:, 3:4] - 1.0001
        self._g_off = meta[:, 4:5].long()
        self._g_inv = 1.0 / res

    def _field_table(self, m: MapSpec, i: int, res: float) -> tuple[float, float, int, int, torch.Tensor]:
        """(x0, y0, W, H, table [H * W, 3]) of map ``m`` (world ``i``'s obstacle tensors).

        A map without pedestrians never queries its field: it gets a 2 x 2 table of "far".
        """
        kw = {"dtype": self.dtype, "device": self.device}
        (xlo, xhi), (ylo, yhi) = m.bounds
        x0, y0 = xlo - 0.5, ylo - 0.5
        reach = self.agent_radius + 12.0 * self.obstacle_sigma
        if m.num_pedestrians == 0:
            table = torch.zeros(2, 2, 3, **kw)
            table[..., 0] = reach
            return x0, y0, 2, 2, table.reshape(-1, 3)
        w = int(math.ceil((xhi - xlo + 1.0) / res)) + 1
        h = int(math.ceil((yhi - ylo + 1.0) / res)) + 1
        # the nearest obstacle only matters within reach of the force: each obstacle is
        # evaluated on the cells within its footprint plus `reach` and merged by a running min
        table = torch.empty(h, w, 3, **kw)
        table[..., 0] = reach
        table[..., 1:] = 0.0
        obs_all = self._obs_params()
        for k, o in enumerate(m.walls + m.obstacles):
            (bx0, bx1), (by0, by1) = o.footprint_bounds()
            i0 = max(int(math.floor((bx0 - reach - x0) / res)), 0)
            i1 = min(int(math.ceil((bx1 + reach - x0) / res)) + 1, w)
            j0 = max(int(math.floor((by0 - reach - y0) / res)), 0)
            j1 = min(int(math.ceil((by1 + reach - y0) / res)) + 1, h)
            if i0 >= i1 or j0 >= j1:
                continue
            gx = x0 + res * torch.arange(i0, i1, **kw)
            gy = y0 + res * torch.arange(j0, j1, **kw)
            yy, xx = torch.meshgrid(gy, gx, indexing="ij")
            obs = tuple(t[i : i + 1, :, k : k + 1] for t in obs_all)
            sd, nx, ny = self._obstacle_field(xx.reshape(1, -1), yy.reshape(1, -1), obs)
            new = torch.stack([sd[0], nx[0], ny[0]], dim=-1).reshape(j1 - j0, i1 - i0, 3)
            cur = table[j0:j1, i0:i1]
            table[j0:j1, i0:i1] = torch.where((new[..., 0] < cur[..., 0])[..., None], new, cur)
        return x0, y0, w, h, table.reshape(-1, 3)

    def _grid_field(self, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Bilinear lookup of the tabulated field at ``[N, M]`` points."""
        fx = torch.minimum(((x - self._g_x0) * self._g_inv).clamp(min=0.0), self._g_wmax)
        fy = torch.minimum(((y - self._g_y0) * self._g_inv).clamp(min=0.0), self._g_hmax)
        ix, iy = fx.floor(), fy.floor()
        tx, ty = (fx - ix)[..., None], (fy - iy)[..., None]
        i00 = self._g_off + iy.long() * self._g_w + ix.long()
        i10 = i00 + self._g_w
        g = self._grid
        lo = torch.lerp(g[i00], g[i00 + 1], tx)
        hi = torch.lerp(g[i10], g[i10 + 1], tx)
        v = torch.lerp(lo, hi, ty)
        return v[..., 0], v[..., 1], v[..., 2]

    def _obs_params(self) -> tuple[torch.Tensor, ...]:
        return (self._ocx, self._ocy, self._ocos, self._osin, self._ohx, self._ohy, self._nhx, self._nhy, self._orad)

    def _obstacle_field(
        self, x: torch.Tensor, y: torch.Tensor, obs: tuple[torch.Tensor, ...] | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Exact signed distance ``[N, M]`` to the nearest obstacle and its outward unit normal."""
        ocx, ocy, ocos, osin, ohx, ohy, nhx, nhy, orad = obs if obs is not None else self._obs_params()
        dx = x[:, :, None] - ocx  # [N, M, O]
        dy = y[:, :, None] - ocy
        lx = ocos * dx + osin * dy
        ly = ocos * dy - osin * dx
        ex = lx - torch.maximum(torch.minimum(lx, ohx), nhx)  # local offset from the box
        ey = ly - torch.maximum(torch.minimum(ly, ohy), nhy)
        dist = torch.sqrt(torch.addcmul(ex * ex, ey, ey))
        # inside a box: distance to the nearest face (negative), so the force pushes outwards
        qx, qy = lx.abs() - ohx, ly.abs() - ohy
        inside = torch.minimum(torch.maximum(qx, qy), self._zero)
        sd = dist + inside - orad
        sd_min, k = sd.min(dim=-1, keepdim=True)
        gx = ex.gather(2, k)
        gy = ey.gather(2, k)
        gd = dist.gather(2, k)
        c = ocos.expand_as(sd).gather(2, k)
        s = osin.expand_as(sd).gather(2, k)
        # inside a box the closest-point offset vanishes: no normal, the agent walks out unpushed
        inv = torch.where(gd > 1e-9, 1.0 / gd.clamp(min=1e-9), self._zero)
        nlx, nly = gx * inv, gy * inv
        nx = c * nlx - s * nly
        ny = s * nlx + c * nly
        return sd_min.squeeze(-1), nx.squeeze(-1), ny.squeeze(-1)

    def _pushes(self, px, py, vx, vy, ex, ey, robot):
        """The accelerations ``[N, P]`` (x, y pairs, pedsim clock) on each agent besides its goal's
        pull, in the order :meth:`step` adds them: walkers (social force and body contact), its
        group (walking direction ``e``), walls and obstacles, and the robot (``robot``: its
        position and velocity ``(rx, ry, rvx, rvy)`` on the pedsim clock, or ``None``)."""
        sx, sy = px + self._off_x, py  # inactive agents moved far away
        zx = sx[:, None, :] - sx[:, :, None] + self._self_off  # [N, i, j] p_j - p_i
        zy = sy[:, None, :] - sy[:, :, None]
        wx = vx[:, :, None] - vx[:, None, :]
        wy = vy[:, :, None] - vy[:, None, :]
        dist, ux, uy, fx, fy = self._social(zx, zy, wx, wy, self.social_factor)
        if self.contact_stiffness > 0:
            push = (self.contact_distance - dist).clamp_(min=0.0)
            fx = torch.addcmul(fx, push, ux, value=-self.contact_stiffness)
            fy = torch.addcmul(fy, push, uy, value=-self.contact_stiffness)
        yield fx.sum(dim=2), fy.sum(dim=2)
        if self._has_groups:
            gax, gay = self._group_force(px, py, ex, ey, zx, zy, dist)
            yield gax, gay
        if self._has_obstacles:
            if self._grid is not None:
                sd, nx, ny = self._grid_field(px, py)
            else:
                sd, nx, ny = self._obstacle_field(px, py)
            mag = torch.exp((self.agent_radius - sd) / self.obstacle_sigma).clamp(max=1e3) * self._obs_gain
            yield mag * nx, mag * ny
        if robot is not None:
            rx, ry, rvx, rvy = robot
            _, _, _, rfx, rfy = self._social(rx - px, ry - py, vx - rvx, vy - rvy, self.robot_factor)
            if self.react_probability < 1.0:  # the worlds whose walkers do not react this episode
                rfx, rfy = rfx * self.reacting, rfy * self.reacting
            yield rfx, rfy

    def _group_force(self, px, py, ex, ey, zx, zy, dist) -> tuple[torch.Tensor, torch.Tensor]:
        """pedsim's group forces ``[N, P]`` (gaze + coherence + repulsion) on the pedsim clock;
        ``z = p_j - p_i`` and ``dist`` are the ``[N, P, P]`` pair offsets of the social force."""
        same = self._same
        comx = torch.bmm(same, px[..., None]).squeeze(-1) * self._inv_others - px  # centre of mass - p
        comy = torch.bmm(same, py[..., None]).squeeze(-1) * self._inv_others - py
        d = torch.sqrt(comx * comx + comy * comy).clamp(min=1e-9)
        excess = d - self._group_max_dist
        coh = torch.where(excess > 0, self.coherence_factor * (torch.tanh(excess) + 1) / 2 / d, self._zero)
        proj = comx * ex + comy * ey  # < 0: the centre of mass is behind, outside the field of view
        gaze = torch.where(proj < 0, self.gaze_factor * proj, self._zero)
        close = same * (dist < self.group_repulsion_distance).to(same.dtype)
        rx = -(close * zx).sum(-1) * self.group_repulsion_factor
        ry = -(close * zy).sum(-1) * self.group_repulsion_factor
        g = self._in_group
        return (coh * comx + gaze * ex + rx) * g, (coh * comy + gaze * ey + ry) * g

    @staticmethod
    def _social(zx, zy, wx, wy, factor: float = 1.0):
        """pedsim's social force on i from j times ``factor``; ``z = p_j - p_i``, ``w = v_i - v_j``
        (pedsim clock). Returns ``(dist, ux, uy, fx, fy)`` with ``u`` the unit vector i -> j."""
        dist = torch.sqrt(torch.addcmul(zx * zx, zy, zy))
        inv = 1.0 / dist
        ux, uy = zx * inv, zy * inv  # diffDirection
        ix, iy = torch.add(ux, wx, alpha=2.0), torch.add(uy, wy, alpha=2.0)  # lambda_importance = 2
        ilen = torch.sqrt(torch.addcmul(ix * ix, iy, iy)) + 1e-12
        iinv = 1.0 / ilen
        ix, iy = ix * iinv, iy * iinv  # interactionDirection
        theta = torch.atan2(torch.addcmul(ix * uy, iy, ux, value=-1.0), torch.addcmul(ix * ux, iy, uy))
        bt2 = (ilen * theta).square_().mul_(0.35 * 0.35)  # (B theta)^2 with B = gamma |interaction|
        e = dist * iinv * (-1.0 / 0.35) + (math.log(factor) if factor > 0 else -math.inf)  # -dist / B + log w
        f_vel = torch.add(e, bt2, alpha=-9.0).exp_()  # n' = 3
        f_ang = torch.add(e, bt2, alpha=-4.0).exp_().mul_(torch.sign(theta))  # n = 2
        # force = -f_vel * idir - f_ang * leftNormal(idir), leftNormal(x, y) = (-y, x)
        fx = torch.addcmul(f_ang * iy, f_vel, ix, value=-1.0)
        fy = torch.addcmul(f_ang * ix, f_vel, iy, value=1.0).neg_()
        return dist, ux, uy, fx, fy

    def _draw_goals(self, reached: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """New goals ``[N, P]`` of random-goal agents: routed, a uniform pick among the map's
        candidates (kept for agents not in ``reached``); else uniform free points of each world's
        bounds (best of 8 candidates each)."""
        n, p = self.num_worlds, self.num_pedestrians
        if self._routed:
            u = torch.rand(n, p, generator=self._generator, dtype=self.dtype, device=self.device)
            k = (u * self._cand_count[:, None]).long().clamp(max=self._cands.shape[1] - 1)
            if reached is not None:
                k = torch.where(reached, k, self._goal_k)
            self._goal_k = k
            g = self._cands.gather(1, k[..., None].expand(n, p, 2))
            return g[..., 0], g[..., 1]
        u = torch.rand(n, p * 8, 2, generator=self._generator, dtype=self.dtype, device=self.device)
        b = self._bounds
        cx = b[:, 0:1] + 0.5 + u[..., 0] * (b[:, 1:2] - b[:, 0:1] - 1.0).clamp(min=0.0)
        cy = b[:, 2:3] + 0.5 + u[..., 1] * (b[:, 3:4] - b[:, 2:3] - 1.0).clamp(min=0.0)
        sd, _, _ = self._obstacle_field(cx, cy)
        best = sd.reshape(n, p, 8).argmax(dim=-1, keepdim=True)
        return cx.reshape(n, p, 8).gather(2, best).squeeze(2), cy.reshape(n, p, 8).gather(2, best).squeeze(2)

    def _advance_waypoints(self) -> None:
        dx, dy = self._px - self._tx, self._py - self._ty
        reached = (dx * dx + dy * dy < self._wp_r2) & self.active
        if self._any_random:
            rg = reached & self._random_goal
            # on CUDA (``sync_free``) new goals are drawn at every sub-step and kept only where
            # reached: the same distribution without reading ``rg.any()`` back to the host
            if self.sync_free or bool(rg.any()):
                gx, gy = self._draw_goals(rg)
                self._tx = torch.where(rg, gx, self._tx)
                self._ty = torch.where(rg, gy, self._ty)
            reached = reached & ~self._random_goal
        self._wp_idx = torch.where(reached, (self._wp_idx + 1) % self._route_len, self._wp_idx)
        k = self._wp_idx[..., None]
        self._tx = torch.where(reached, self._wpx.gather(2, k).squeeze(2), self._tx)
        self._ty = torch.where(reached, self._wpy.gather(2, k).squeeze(2), self._ty)

    # ------------------------------------------------------------------ API
    @property
    def positions(self) -> torch.Tensor:
        """``[N, P, 2]`` world-frame positions (inactive rows zero)."""
        return torch.stack([self._px, self._py], dim=-1)

    @property
    def velocities(self) -> torch.Tensor:
        """``[N, P, 2]`` velocities in m/s of simulation time (inactive rows zero)."""
        return torch.stack([self._vx, self._vy], dim=-1)

    def reset(self, mask: torch.Tensor, *, generator: torch.Generator) -> None:
        """Re-place the pedestrians of the worlds where ``mask`` [N] is True.

        Agents are placed uniformly in ``start +- spread / 2``, at rest, heading to their first
        waypoint (or a random goal); speeds are drawn from ``N(speed_mean, speed_std)`` clipped to at
        least 10 % of the mean. Random numbers are drawn for every world, so the result does not
        depend on which others are reset. The generator is kept for later random goals.

        Args:
            mask: ``[N]`` bool.
            generator: Source of randomness (on the simulator's device).
        """
        mask = torch.as_tensor(mask, device=self.device)
        if mask.shape != (self.num_worlds,) or mask.dtype != torch.bool:
            raise ValueError(
                f"mask: expected a bool tensor of shape [{self.num_worlds}], got {tuple(mask.shape)} {mask.dtype}"
            )
        self._generator = generator
        n, p = self.num_worlds, self.num_pedestrians
        u = torch.rand(n, p, 2, generator=generator, dtype=self.dtype, device=self.device)
        z = torch.randn(n, p, generator=generator, dtype=self.dtype, device=self.device)
        x = (self._start[..., 0] + (u[..., 0] - 0.5) * self._spread[..., 0]) * self._amask
        y = (self._start[..., 1] + (u[..., 1] - 0.5) * self._spread[..., 1]) * self._amask
        vmax = torch.maximum(self._speed_mean + self._speed_std * z, 0.1 * self._speed_mean)
        tx, ty = self._wpx[:, :, 0], self._wpy[:, :, 0]
        if self._any_random:
            gx, gy = self._draw_goals(mask[:, None] & self._random_goal if self._routed else None)
            tx = torch.where(self._random_goal, gx, tx)
            ty = torch.where(self._random_goal, gy, ty)
        m = mask[:, None]
        zero = torch.zeros_like(x)
        self._px, self._py = torch.where(m, x, self._px), torch.where(m, y, self._py)
        self._vx, self._vy = torch.where(m, zero, self._vx), torch.where(m, zero, self._vy)
        self._vmax = torch.where(m, vmax, self._vmax)
        self._wp_idx = torch.where(m, torch.zeros_like(self._wp_idx), self._wp_idx)
        self._tx, self._ty = torch.where(m, tx, self._tx), torch.where(m, ty, self._ty)
        self._robot_prev = None
        if self.react_to_robot and self.react_probability < 1.0:
            draw = torch.rand(n, 1, generator=generator, dtype=self.dtype, device=self.device)
            self.reacting = torch.where(m[:, :1], (draw < self.react_probability).to(self.dtype), self.reacting)
        self._advance_waypoints()  # an agent starting inside its first disc moves on to the second

    def step(self, dt: float, *, robot_xy: torch.Tensor | None = None) -> None:
        """Advance every world by ``dt`` seconds of simulation time.

        The model is integrated in ``ceil(dt * k_max / dt_internal)`` equal sub-steps, where
        ``k_max`` is the largest ``pedestrian_time_factor`` of the batch: ``dt_internal`` bounds the
        step on the pedestrian model's (pedsim) clock, where its stiffness is defined.

        Args:
            dt: Duration (s of simulation time).
            robot_xy: ``[N, 2]`` robot positions; used only with ``react_to_robot`` (its velocity is
                estimated from the previous call).
        """
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt: expected a positive number, got {dt!r}")
        if self.max_pedestrians == 0:
            return
        n_sub = max(1, math.ceil(dt * self._factor_max / self.dt_internal - 1e-9))
        h = dt / n_sub
        f = self._factor  # [N, 1]
        hp = h * f  # pedsim-clock step
        inv_f = 1.0 / f
        v0p = self._vmax * inv_f
        inv_tau = self.desired_factor / self._tau_p
        robot = None
        if self.react_to_robot and robot_xy is not None:
            here = robot_xy.to(dtype=self.dtype, device=self.device)
            prev = self._robot_prev if self._robot_prev is not None else here
            rvx = (here[:, 0:1] - prev[:, 0:1]) / dt * inv_f
            rvy = (here[:, 1:2] - prev[:, 1:2]) / dt * inv_f
            self._robot_prev = here
            robot = (here[:, 0:1], here[:, 1:2], rvx, rvy)
        am = self._amask
        for _ in range(n_sub):
            px, py = self._px, self._py
            vx, vy = self._vx * inv_f, self._vy * inv_f
            gx, gy = self._tx - px, self._ty - py
            ginv = 1.0 / torch.sqrt(gx * gx + gy * gy).clamp(min=1e-9)
            ex, ey = gx * ginv, gy * ginv  # walking direction
            if self._routed:
                rdx, rdy = self._route_direction(px, py)
                use = self._random_goal & ((rdx != 0) | (rdy != 0))
                ex, ey = torch.where(use, rdx, ex), torch.where(use, rdy, ey)
            ax = (v0p * ex - vx) * inv_tau
            ay = (v0p * ey - vy) * inv_tau
            for push_x, push_y in self._pushes(px, py, vx, vy, ex, ey, robot):
                ax = ax + push_x
                ay = ay + push_y
            vx = vx + ax * hp
            vy = vy + ay * hp
            scale = (v0p / torch.sqrt(vx * vx + vy * vy).clamp(min=1e-12)).clamp(max=1.0) * am
            vx, vy = vx * scale, vy * scale
            self._px = px + vx * hp
            self._py = py + vy * hp
            self._vx, self._vy = vx * f, vy * f
            self._advance_waypoints()

    @classmethod
    def for_tracks(cls, maps: Sequence[MapSpec], slots: int, **options) -> PedestrianSimulator:
        """A simulator of ``slots`` walkers per world of its own, to :meth:`forecast` walkers that
        a tracker reports (``positions=``, ``velocities=``, ``active=``) among the walls and
        obstacles of ``maps``.

        Its walkers have no route, group or cruise speed of their own (a forecast reads them back
        from the given motion); they avoid the walls, and the robot is left out. ``options`` go
        to the constructor (``dtype``, ``device``, ``field_resolution``, the force factors).

        Examples:
            >>> import torch
            >>> from tentarl.sim.maps import load_map
            >>> from tentarl.sim.pedestrians import PedestrianSimulator
            >>> sim = PedestrianSimulator.for_tracks([load_map("t1d")], 2)
            >>> seen = torch.tensor([[[-3.5, -2.1], [0.0, 0.0]]], dtype=torch.float64)  # 2.7 m from any wall
            >>> walking = torch.tensor([[[0.5, 0.0], [0.0, 0.0]]], dtype=torch.float64)
            >>> ahead, _ = sim.forecast(4, 0.25, positions=seen, velocities=walking,
            ...                         active=torch.tensor([[True, False]]))
            >>> [round(float(x), 2) for x in ahead[0, :, 0, 0]]  # 0.5 m/s along x, nothing in the way
            [-3.38, -3.25, -3.12, -3.0]
        """
        import dataclasses

        from tentarl.sim.maps import PedestrianGroup

        if isinstance(slots, bool) or not isinstance(slots, int) or slots < 1:
            raise ValueError(f"slots: expected an int >= 1, got {slots!r}")
        tracks = []
        for m in maps:
            region = m.start_regions[0]
            here = ((region.x[0] + region.x[1]) / 2, (region.y[0] + region.y[1]) / 2)
            tracks.append(dataclasses.replace(m, pedestrians=tuple(
                PedestrianGroup(name=f"track{i}", start=here, waypoints=(here,), speed_mean=1.0, speed_std=0.0)
                for i in range(slots)), pedestrians_avoid_walls=True))
        return cls(tracks, avoid_walls=True, react_to_robot=False, **options)

    # what :meth:`forecast` changes and puts back
    _FORECAST_STATE = ("_px", "_py", "_vx", "_vy", "_tx", "_ty", "_vmax", "_wp_idx", "_wp_r2", "_random_goal",
                       "_any_random", "_routed", "_robot_prev", "react_to_robot", "active", "_amask", "_off_x")

    def forecast(self, steps: int, dt: float, *, acceleration: torch.Tensor | None = None,
                 positions: torch.Tensor | None = None, velocities: torch.Tensor | None = None,
                 active: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Where the model expects the walkers over the next ``steps`` steps of ``dt``, from their
        present state alone: not knowing where they are going.

        Each walker's intention (the velocity its goal pulls it to, ``v0 e``) is read back from its
        present motion by inverting the model: ``v0 e = v + tau (a - F)``, with ``F`` every push but
        the goal's (walkers, group, walls and obstacles) at the present state and ``a`` its
        measured ``acceleration`` (``None``: zero, a walker in steady motion). It is then held
        over the horizon while the model runs on with every force, so walkers are predicted to
        swerve around each other and the walls; their waypoints and goals are not used, nor the
        robot's force (its future is what a planner chooses). The simulator's state is put back
        afterwards: stepping on is unchanged.

        Args:
            steps: Steps ahead (>= 1).
            dt: Duration of each (s of simulation time).
            acceleration: ``[N, P, 2]`` the walkers' present accelerations (m/s^2 of simulation
                time), e.g. the change of their velocities over the last step.
            positions, velocities, active: ``[N, P, 2]``, ``[N, P, 2]`` and ``[N, P]`` bool: walkers
                to forecast in place of the simulator's own (all three together; e.g. a
                tracker's, on a simulator made by :meth:`for_tracks`). Groups are the
                simulator's.

        Returns:
            ``[N, steps, P, 2]`` positions and velocities after each step (inactive rows zero).

        Examples:
            >>> import torch
            >>> from tentarl.sim.maps import load_map
            >>> from tentarl.sim.pedestrians import PedestrianSimulator
            >>> sim = PedestrianSimulator([load_map("t2d")])
            >>> sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
            >>> sim.step(0.15)
            >>> before = sim.state.clone()
            >>> positions, velocities = sim.forecast(20, 0.15)  # 3 s ahead
            >>> tuple(positions.shape), bool(torch.equal(sim.state, before))
            ((1, 20, 6, 2), True)
        """
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"steps: expected an int >= 1, got {steps!r}")
        shape = (self.num_worlds, self.num_pedestrians, 2)
        given = [x is not None for x in (positions, velocities, active)]
        if any(given) and not all(given):
            raise ValueError("forecast: give positions, velocities and active together (or none of them)")
        for name, value, want in (("acceleration", acceleration, shape), ("positions", positions, shape),
                                  ("velocities", velocities, shape), ("active", active, shape[:2])):
            if value is not None and tuple(value.shape) != want:
                raise ValueError(f"{name}: expected shape {list(want)}, got {list(value.shape)}")
        saved = {name: getattr(self, name) for name in self._FORECAST_STATE}
        try:
            if positions is not None:
                self._set_walkers(positions, velocities, active)
            f = self._factor
            vx, vy = self._vx / f, self._vy / f  # pedsim clock
            speed = torch.sqrt(vx * vx + vy * vy)
            moving = speed > STANDING_SPEED / f
            ex = torch.where(moving, vx / speed.clamp(min=1e-12), torch.zeros_like(vx))
            ey = torch.where(moving, vy / speed.clamp(min=1e-12), torch.zeros_like(vy))
            push_x, push_y = torch.zeros_like(vx), torch.zeros_like(vy)
            for px, py in self._pushes(self._px, self._py, vx, vy, ex, ey, None):
                push_x, push_y = push_x + px, push_y + py
            if acceleration is not None:
                a = acceleration.to(dtype=self.dtype, device=self.device)
                push_x, push_y = push_x - a[..., 0] / (f * f), push_y - a[..., 1] / (f * f)
            tau = self._tau_p / self.desired_factor
            wx, wy = (vx - tau * push_x) * self._amask, (vy - tau * push_y) * self._amask
            # no cruise speed beyond a walker's (a walker pressed against a wall reads a huge push)
            want = torch.sqrt(wx * wx + wy * wy)
            cap = (MAX_PEDESTRIAN_SPEED / f / want.clamp(min=1e-12)).clamp(max=1.0)
            wx, wy = wx * cap, wy * cap
            want = want * cap
            walks = want > STANDING_SPEED / f
            reach = torch.where(walks, _FAR / want.clamp(min=1e-12), torch.zeros_like(want))
            self._tx, self._ty = self._px + wx * reach, self._py + wy * reach
            # a walker is never faster than its cruise speed: at least as fast as it walks now
            self._vmax = torch.where(walks, torch.maximum(want, speed) * f, torch.full_like(want, STANDING_SPEED))
            self._wp_r2 = -1.0  # no waypoint is ever reached
            self._random_goal = torch.zeros_like(self._random_goal)
            self._any_random = self._routed = self.react_to_robot = False
            positions, velocities = [], []
            for _ in range(steps):
                self.step(dt)
                positions.append(self.positions)
                velocities.append(self.velocities)
        finally:
            for name, value in saved.items():
                setattr(self, name, value)
        return torch.stack(positions, dim=1), torch.stack(velocities, dim=1)

    def _far_offsets(self, active: torch.Tensor) -> torch.Tensor:
        """``[N, P]`` x offsets that move absent walkers far apart and away (no force, no NaN)."""
        p = self.num_pedestrians
        return (~active).to(self.dtype) * (_FAR * 10) * (1 + torch.arange(p, device=self.device, dtype=self.dtype))

    def _set_walkers(self, positions: torch.Tensor, velocities: torch.Tensor, active: torch.Tensor) -> None:
        """Replace the walkers' positions, velocities and which are there (for :meth:`forecast`)."""
        kw = dict(dtype=self.dtype, device=self.device)
        self.active = active.to(device=self.device, dtype=torch.bool)
        self._amask = self.active.to(self.dtype)
        self._off_x = self._far_offsets(self.active)
        positions, velocities = positions.to(**kw) * self._amask[..., None], velocities.to(**kw) * self._amask[..., None]
        self._px, self._py = positions[..., 0], positions[..., 1]
        self._vx, self._vy = velocities[..., 0], velocities[..., 1]

    @property
    def state(self) -> torch.Tensor:
        """``[N, P, 4]`` ``(x, y, vx, vy)``, inactive rows zero (the env's ``"pedestrians"`` key)."""
        return torch.cat([self.positions, self.velocities], dim=-1)

    @property
    def targets(self) -> torch.Tensor:
        """``[N, P, 2]`` the waypoint (or random goal) each agent is heading to."""
        return torch.stack([self._tx, self._ty], dim=-1)

    @property
    def waypoint_index(self) -> torch.Tensor:
        """``[N, P]`` index of the current waypoint in each agent's route cycle."""
        return self._wp_idx
