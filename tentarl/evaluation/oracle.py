"""Could any robot have made it? An upper bound on success from the walkers' known future.

The paper's walkers do not react to the robot, so their paths in an evaluation episode are fixed
by the env's seed alone. :func:`oracle_episodes` steps the env exactly as an evaluation does (the
same starts, goals, walkers and random draws) and, alongside, grows the set of grid cells a
*relaxed* robot could be in at each action boundary (:class:`SpaceTimeReach`): a cell is
reachable at step ``t + 1`` when some point of it lies within one action's travel of some point
of a cell reachable at ``t`` and not all of it is too close to a wall, an obstacle or a walker
at its step ``t + 1`` position. An episode is *feasible* when a reachable cell touches the goal
tolerance before ``max_steps``. The relaxed robot (:class:`OracleRobot`) can do everything the
real one can and more:

- it moves in any direction at the robot's top speed (``max`` of the action table's ``v``), may
  stop and reverse and has no acceleration limit (the Turtlebot3 drives forward only, at
  ``v >= 0.01`` m/s, and turns at up to 2 rad/s);
- it is a point that fails only within ``failure_distance - slack`` of a wall or obstacle
  surface, or within ``failure_distance - slack + min(pedestrian footprint) / 2`` of a walker's
  centre (the walker as the disc inscribed in its box); the env fails the real robot when its
  LiDAR, 0.032 m behind the base (``slack`` is 0.05 m), sees anything within ``failure_distance``,
  or its body touches;
- collisions are checked at the action boundaries only, as the env checks them;
- the cells are sets of positions, so rounding never loses a way through: every move of a real
  robot from a point of one cell ends in a cell counted as reachable. The price is speed: a
  cell's worth more per action in some directions (cells of ``v_max * dt / cells_per_step``,
  1.9 cm for the Turtlebot3 at the default 4, so up to 25% faster than ``v_max``).

So an episode the oracle finds infeasible cannot be won by any policy driving this robot, and
the oracle's success rate bounds what a policy can reach on the same episodes. Its failures are
all walker failures: waiting in place is always allowed, so only walkers can empty the
reachable set. The bound is loose where the real robot's kinematics bind (a forward-only robot
met head-on by a walker in a corridor, turning in a narrow passage), and the oracle's time to
the goal is a lower bound of any policy's.

Run it as a policy: ``tentarl-eval policy=oracle suite=procedural max_steps=800`` writes the same
files as any policy (``families.md``, ``suite.json``), which ``compare`` puts beside the
policies'. Walkers that react to the robot (``env.pedestrians_react_to_robot=true``) make the
future depend on the robot, and are refused.

Examples:
    >>> from tentarl.envs import make_env
    >>> from tentarl.evaluation.oracle import oracle_episodes
    >>> env = make_env(map="t0s", num_envs=2, seed=0, max_steps=200, use_depth_camera=False)
    >>> [(e.outcome, e.steps > 0) for e in oracle_episodes(env)]
    [('success', True), ('success', True)]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from torchrl.envs.utils import step_mdp

from tentarl.evaluation.metrics import EpisodeLog

__all__ = ["ORACLE", "OracleRobot", "SpaceTimeReach", "check_oracle_env_config", "grow", "oracle_episodes",
           "step_half_widths"]

#: the ``policy=`` name of the oracle
ORACLE = "oracle"


def check_oracle_env_config(config: Any) -> None:
    """Refuses test conditions under which the walkers' future depends on the robot.

    Args:
        config: an :class:`tentarl.envs.EnvConfig` (``None``: the defaults, accepted).

    Raises:
        ValueError: ``pedestrians_react_to_robot`` is true (named).

    Examples:
        >>> from tentarl.envs import EnvConfig
        >>> from tentarl.evaluation.oracle import check_oracle_env_config
        >>> check_oracle_env_config(EnvConfig(pedestrians_react_to_robot=True))
        Traceback (most recent call last):
        ...
        ValueError: policy=oracle needs walkers that do not react to the robot (their future is then fixed by the seed); got env.pedestrians_react_to_robot=true
    """
    if config is not None and config.pedestrians_react_to_robot:
        raise ValueError("policy=oracle needs walkers that do not react to the robot (their future is then fixed by "
                         "the seed); got env.pedestrians_react_to_robot=true")


@dataclass(frozen=True, kw_only=True)
class OracleRobot:
    """The relaxed robot of the oracle (see the module docstring).

    Args:
        speed: top speed in any direction (m/s).
        dt: simulated seconds per action.
        clearance: distance it keeps from walls and obstacles (m, to their surface).
        pedestrian_clearance: distance it keeps from a walker's surface (m; the walker's
            half-width is added per map).
        goal_tolerance: the goal is reached within this distance (m).
        cells_per_step: grid cells travelled per action at ``speed`` (sets the resolution).

    Examples:
        >>> from tentarl.evaluation.oracle import OracleRobot
        >>> robot = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25)
        >>> round(robot.resolution, 5)     # 0.075 m per action in 4 cells
        0.01875
    """

    speed: float
    dt: float
    clearance: float
    pedestrian_clearance: float
    goal_tolerance: float
    cells_per_step: int = 4

    def __post_init__(self) -> None:
        for name in ("speed", "dt", "goal_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"OracleRobot.{name} must be a finite number > 0, got {v!r}")
        for name in ("clearance", "pedestrian_clearance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"OracleRobot.{name} must be a finite number >= 0, got {v!r}")
        if isinstance(self.cells_per_step, bool) or not isinstance(self.cells_per_step, int) or self.cells_per_step < 1:
            raise ValueError(f"OracleRobot.cells_per_step must be an int >= 1, got {self.cells_per_step!r}")

    @property
    def resolution(self) -> float:
        """Grid cell size (m): one action's travel is ``cells_per_step`` cells."""
        return self.speed * self.dt / self.cells_per_step

    @classmethod
    def of_env(cls, env: Any, *, slack: float = 0.05, cells_per_step: int = 4) -> OracleRobot:
        """The relaxed version of ``env``'s robot: its top speed, action duration, failure distance
        less ``slack`` and goal tolerance.

        Examples:
            >>> from tentarl.envs import make_env
            >>> from tentarl.evaluation.oracle import OracleRobot
            >>> r = OracleRobot.of_env(make_env(map="t0s", num_envs=1, use_depth_camera=False))
            >>> round(r.speed, 3), r.dt, round(r.clearance, 3), r.goal_tolerance
            (0.5, 0.15, 0.2, 0.25)
        """
        base = getattr(env, "base_env", env)
        cfg = base.config
        near = float(cfg.failure_distance) - float(slack)
        if near < 0:
            raise ValueError(f"slack ({slack!r}) exceeds env.failure_distance ({cfg.failure_distance!r})")
        return cls(speed=float(base.primitives.actions[:, 0].abs().max()), dt=float(cfg.action_duration), clearance=near,
                   pedestrian_clearance=near, goal_tolerance=float(cfg.goal_tolerance), cells_per_step=cells_per_step)


def step_half_widths(cells_per_step: int) -> list[int]:
    """The cells one action can reach, as half-widths: from anywhere in cell ``(0, 0)``, a move
    of at most ``cells_per_step`` cell sizes can end in cell ``(i, j)`` exactly when the two
    squares are that close, ``max(|i| - 1, 0)^2 + max(|j| - 1, 0)^2 <= cells_per_step^2``;
    entry ``j`` is the largest such ``|i|`` for row ``|j|``.

    Examples:
        >>> from tentarl.evaluation.oracle import step_half_widths
        >>> step_half_widths(3)
        [4, 4, 3, 3, 1]
    """
    r = int(cells_per_step)
    return [1 + int(math.floor(math.sqrt(r * r - max(j - 1, 0) ** 2) + 1e-9)) for j in range(r + 2)]


def _shift_or(a: torch.Tensor, r: int, dim: int) -> torch.Tensor:
    """``a`` (bool) grown by up to ``r`` cells both ways along ``dim``."""
    out, n = a.clone(), a.shape[dim]
    for s in range(1, min(r, n - 1) + 1):
        out.narrow(dim, s, n - s).logical_or_(a.narrow(dim, 0, n - s))
        out.narrow(dim, 0, n - s).logical_or_(a.narrow(dim, s, n - s))
    return out


def grow(cells: torch.Tensor, half_widths: list[int]) -> torch.Tensor:
    """``cells`` ``[N, nx, ny]`` (bool) grown by the symmetric shape whose row ``j`` (``|j|`` from 0)
    spans ``-half_widths[j] .. half_widths[j]`` (non-increasing). The shape is the union of the
    rectangles under its corners, each grown row-wise then column-wise (slice ORs).

    Examples:
        >>> import torch
        >>> from tentarl.evaluation.oracle import grow
        >>> one = torch.zeros(1, 9, 9, dtype=torch.bool); one[0, 4, 4] = True
        >>> int(grow(one, [3, 2, 2, 0]).sum())   # the integer points of a disc of radius 3
        29
    """
    if any(b > a for a, b in zip(half_widths, half_widths[1:])):
        raise ValueError(f"half_widths must not increase, got {half_widths}")
    out = torch.zeros_like(cells)
    last = len(half_widths) - 1
    for j, w in enumerate(half_widths):
        if j == last or w > half_widths[j + 1]:  # a corner of the shape's outline
            out |= _shift_or(_shift_or(cells, w, 1), j, 2)
    return out


class SpaceTimeReach:
    """The cells a relaxed robot could occupy, in ``N`` episodes on one map, one action at a time.

    Args:
        spec: the map (:class:`tentarl.sim.maps.MapSpec`).
        starts: ``[N, 2]`` start positions.
        goals: ``[N, 2]`` goal positions.
        robot: the relaxed robot.

    Attributes:
        arrival: ``[N]`` the step at which a reachable cell first lay within the goal tolerance
            (``-1``: not yet).
        emptied: ``[N]`` the step at which walkers left no reachable cell (``-1``: not yet).
        steps: actions advanced so far.

    Examples:
        >>> import torch
        >>> from tentarl.evaluation.oracle import OracleRobot, SpaceTimeReach
        >>> from tentarl.sim.maps import load_map
        >>> robot = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25)
        >>> reach = SpaceTimeReach(load_map("t0s"), torch.tensor([[-2.5, -1.5]]), torch.tensor([[-1.5, -1.5]]),
        ...                        robot=robot)
        >>> for _ in range(20):   # no walkers
        ...     reach.advance(torch.zeros(1, 0, 2), torch.zeros(1, 0, dtype=torch.bool))
        >>> reach.arrival.tolist()   # 0.75 m (1 m less the tolerance): 10 actions at top speed, 8 on the grid
        [8]
    """

    def __init__(self, spec: Any, starts: torch.Tensor, goals: torch.Tensor, *, robot: OracleRobot) -> None:
        from tentarl.sim.geodesic import occupancy_raster

        starts = torch.as_tensor(starts, dtype=torch.float64)
        goals = torch.as_tensor(goals, dtype=torch.float64)
        if starts.ndim != 2 or starts.shape[-1] != 2 or goals.shape != starts.shape:
            raise ValueError(f"starts and goals must both be [N, 2], got {tuple(starts.shape)} and {tuple(goals.shape)}")
        self.robot, self.spec = robot, spec
        res = robot.resolution
        corner = res * math.sqrt(0.5)  # centre to corner of a cell
        # a cell is left out only when all of it is too close (its centre within clearance - corner)
        blocked, origin = occupancy_raster(spec, resolution=res, inflation=max(robot.clearance - corner, 0.0), margin=0.0)
        self.origin = torch.tensor(origin, dtype=torch.float64)
        n = starts.shape[0]
        nx, ny = blocked.shape
        self.shape = (nx, ny)
        centres = self.origin + torch.stack(torch.meshgrid(torch.arange(nx), torch.arange(ny), indexing="ij"), -1) * res
        start_cells = self._cells(starts)
        start = torch.zeros(n, nx, ny, dtype=torch.bool)
        start[torch.arange(n), start_cells[:, 0], start_cells[:, 1]] = True
        # the start cell counts as free: a start region validated for the real robot is never
        # refused by the raster's rounding
        self.free = ~torch.from_numpy(blocked)[None] | start
        self.goal = (centres[None] - goals[:, None, None]).norm(dim=-1) <= robot.goal_tolerance + corner  # some of it
        self.reach = start
        self.walker_reach = robot.pedestrian_clearance + min(spec.pedestrian_size[:2]) / 2
        self._walker_reach_cells = max(self.walker_reach - corner, 0.0)  # all of a cell within reach
        m = int(math.ceil(self.walker_reach / res)) + 1
        r = torch.arange(-m, m + 1)
        self._walker_offsets = torch.stack(torch.meshgrid(r, r, indexing="ij"), -1).reshape(-1, 2)
        self._half_widths = step_half_widths(robot.cells_per_step)
        self.arrival = torch.full((n,), -1, dtype=torch.int64)
        self.emptied = torch.full((n,), -1, dtype=torch.int64)
        self.arrival[(self.reach & self.goal).flatten(1).any(1)] = 0
        self.steps = 0
        self._box = (0, nx, 0, ny)  # where reachable cells may lie (the whole grid until the first action)

    def _cells(self, xy: torch.Tensor) -> torch.Tensor:
        """The cell index ``[..., 2]`` of positions ``xy`` (clamped into the grid)."""
        ij = torch.round((xy - self.origin) / self.robot.resolution).long()
        return torch.stack([ij[..., 0].clamp(0, self.shape[0] - 1), ij[..., 1].clamp(0, self.shape[1] - 1)], -1)

    @property
    def undecided(self) -> torch.Tensor:
        """``[N]`` the episodes neither reached nor emptied yet."""
        return (self.arrival < 0) & (self.emptied < 0)

    def walker_cells(self, walkers: torch.Tensor, active: torch.Tensor,
                     window: tuple[int, int, int, int] | None = None) -> torch.Tensor:
        """``[N, nx, ny]`` the cells all of whose points are within the walker reach of an active walker's centre.

        With ``window = (x0, x1, y0, y1)`` only the cells ``[x0:x1, y0:y1]`` of the grid, as
        ``[N, x1 - x0, y1 - y0]``.
        """
        x0, x1, y0, y1 = (0, self.shape[0], 0, self.shape[1]) if window is None else window
        n, nx, ny = walkers.shape[0], x1 - x0, y1 - y0
        out = torch.zeros(n, nx * ny + 1, dtype=torch.bool)  # the last entry takes what falls outside
        if walkers.shape[1] == 0 or not bool(active.any()):
            return out[:, :-1].reshape(n, nx, ny)
        res = self.robot.resolution
        xy = walkers.to(torch.float64)
        centre = torch.round((xy - self.origin) / res).long()  # [N, P, 2]
        cells = centre[:, :, None, :] + self._walker_offsets  # [N, P, K, 2]
        pos = self.origin + cells.to(torch.float64) * res
        near = (pos - xy[:, :, None, :]).norm(dim=-1) < self._walker_reach_cells
        i, j = cells[..., 0] - x0, cells[..., 1] - y0
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        flat = torch.where(near & inside & active[:, :, None], i * ny + j, nx * ny)
        out.scatter_(1, flat.reshape(n, -1), True)
        return out[:, :-1].reshape(n, nx, ny)

    def advance(self, walkers: torch.Tensor, active: torch.Tensor, *, window: bool = True) -> None:
        """One action: grow the reachable cells by one action's travel and remove those the walkers
        (``[N, P, 2]`` positions at the end of the action, ``[N, P]`` active) take.

        ``window=False`` works on the whole grid instead of the box one action can reach around
        the undecided episodes' cells: the same cells, at the cost of every cell of the map (the
        reference the tests and ``benchmarks/bench_oracle.py`` compare the window with).

        Raises:
            ValueError: walker tensors of the wrong shape.
        """
        n = self.reach.shape[0]
        if walkers.ndim != 3 or walkers.shape[0] != n or walkers.shape[-1] != 2 or active.shape != walkers.shape[:2]:
            raise ValueError(f"walkers must be [{n}, P, 2] with active [{n}, P], got {tuple(walkers.shape)} "
                             f"and {tuple(active.shape)}")
        self.steps += 1
        undecided = self.undecided
        rows, done = undecided.nonzero().squeeze(1), (~undecided).nonzero().squeeze(1)
        bx0, bx1, by0, by1 = self._box
        self.reach[done, bx0:bx1, by0:by1] = False  # decided: their cells are dropped
        if rows.numel() == 0:
            return
        # only the box around the undecided episodes' reachable cells that one action can reach:
        # outside it the growth is empty, so the result is that of the whole grid
        x0, x1, y0, y1 = self._box = (self._window(self.reach[rows, bx0:bx1, by0:by1], bx0, by0) if window
                                      else (0, self.shape[0], 0, self.shape[1]))
        grown = grow(self.reach[rows, x0:x1, y0:y1], self._half_widths)
        taken = self.walker_cells(walkers[rows], active[rows], (x0, x1, y0, y1))
        new = grown & self.free[rows, x0:x1, y0:y1] & ~taken
        self.reach[rows, x0:x1, y0:y1] = new
        reached = (new & self.goal[rows, x0:x1, y0:y1]).flatten(1).any(1)
        empty = ~new.flatten(1).any(1)
        self.arrival[rows[reached]] = self.steps
        self.emptied[rows[empty]] = self.steps

    def _window(self, reach: torch.Tensor, x0: int, y0: int) -> tuple[int, int, int, int]:
        """``(x0, x1, y0, y1)``: the cells of ``reach`` ``[M, w, h]`` (the grid from ``(x0, y0)`` on)
        and one action's growth around them."""
        rows, cols = reach.any(2).any(0).nonzero(), reach.any(1).any(0).nonzero()
        if rows.numel() == 0:
            return x0, x0, y0, y0
        m = self._half_widths[0]
        return (max(x0 + int(rows.min()) - m, 0), min(x0 + int(rows.max()) + m + 1, self.shape[0]),
                max(y0 + int(cols.min()) - m, 0), min(y0 + int(cols.max()) + m + 1, self.shape[1]))


def oracle_episodes(env: Any, *, map_name: str = "", max_steps: int | None = None, spl_reference: str = "geodesic",
                    spl_inflation: float = 0.2, robot: OracleRobot | None = None) -> list[EpisodeLog]:
    """The oracle's episode on every world of ``env``, the episodes an evaluation of ``env`` runs.

    The env is reset once and stepped (the robot's actions do not matter: the walkers do not
    react to it) until every world's episode is decided or the step limit is reached. Each log:
    ``"success"`` after ``arrival`` steps (the earliest the relaxed robot reaches the goal),
    ``"failure"`` with cause ``"pedestrian"`` when walkers left it nowhere to be, ``"timeout"``
    otherwise. ``path_length`` is what the relaxed robot covers at top speed in that time (an
    upper bound of its path), so SPL is a lower bound of the oracle's.

    Args:
        env: a :class:`tentarl.envs.NavigationEnv` (or a ``TransformedEnv`` around one).
        map_name: recorded in the logs.
        max_steps: the step limit (default and at most: the env's ``max_steps``).
        spl_reference, spl_inflation: as in :func:`tentarl.evaluation.run_episodes`.
        robot: the relaxed robot (default :meth:`OracleRobot.of_env`).

    Raises:
        ValueError: walkers that react to the robot (``env.pedestrians_react_to_robot``).
    """
    from tentarl.evaluation.runner import reference_lengths

    base = getattr(env, "base_env", env)
    cfg = base.config
    check_oracle_env_config(cfg)
    robot = robot or OracleRobot.of_env(base)
    limit = cfg.max_steps if max_steps is None else min(int(max_steps), cfg.max_steps)
    td = env.reset()
    n = base.num_envs
    starts, goals = td.get("robot_pose")[:, :2].to(torch.float64).cpu(), td.get("goal").to(torch.float64).cpu()
    groups = [(torch.tensor([i for i in range(n) if base.maps[i] is spec]), spec)
              for spec in {id(m): m for m in base.maps}.values()]
    reaches = [(w, SpaceTimeReach(spec, starts[w], goals[w], robot=robot)) for w, spec in groups]
    action = torch.zeros(n, dtype=torch.int64)
    for _ in range(limit):
        if not any(bool(r.undecided.any()) for _, r in reaches):
            break
        out = env.step(td.set("action", action))
        walkers = out.get(("next", "pedestrians"))[..., :2].cpu()
        active = out.get(("next", "pedestrians_active")).cpu()
        for w, r in reaches:
            r.advance(walkers[w], active[w])
        td = step_mdp(out)
    arrival = torch.full((n,), -1, dtype=torch.int64)
    emptied = torch.full((n,), -1, dtype=torch.int64)
    for w, r in reaches:
        arrival[w], emptied[w] = r.arrival, r.emptied
    reference = reference_lengths(base.maps, starts, goals, spl_reference=spl_reference, spl_inflation=spl_inflation)
    logs = []
    for i in range(n):
        if arrival[i] >= 0:
            outcome, causes, steps = "success", (), int(arrival[i])
        elif emptied[i] >= 0:
            outcome, causes, steps = "failure", ("pedestrian",), int(emptied[i])
        else:
            outcome, causes, steps = "timeout", (), limit
        logs.append(EpisodeLog(
            outcome=outcome, causes=causes, steps=steps, dt=robot.dt, path_length=robot.speed * robot.dt * steps,
            shortest_path=max(reference[i] - robot.goal_tolerance, 0.0), map=map_name,
            episode=i, positions=((float(starts[i, 0]), float(starts[i, 1])),),
            goal=(float(goals[i, 0]), float(goals[i, 1]))))
    return logs
