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

A tighter bound keeps the robot's heading (``policy=oracle_unicycle``, :class:`UnicycleReach`):
the reachable set is one grid per heading bin (16 of 22.5 degrees). In one action the relaxed
robot moves at most ``speed * dt`` in a direction within half a bin plus one action's turn
(``turn_rate * dt``: 0.3 rad for the Turtlebot3) of its bin's heading, never backwards, and ends
in any bin that turn can reach (:func:`heading_kernels`). It may still stop, turn in place and
skip the acceleration limits, and the same rounding of sets of positions applies: a cell is
reached from any point of the one before, so over many actions the set can gain up to a cell
per action beyond the moves, sideways too (2 cm per action at the default 4 cells, about
0.12 m/s), and a heading bin per action (0.39 rad against the robot's 0.3). So it, too, wins
every episode the robot can; what it does not allow is stepping straight back from a walker
met head-on, or turning round faster than about 8 actions (1.2 s). A robot whose action table
reverses is refused by it (use ``policy=oracle``).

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

__all__ = ["FORESIGHT", "FORESIGHT_CV", "FORESIGHT_DETECTED", "FORESIGHT_PREDICTIONS", "FORESIGHT_SOCIAL", "NEED_FIXED_FUTURE", "ORACLE", "ORACLES", "ORACLE_UNICYCLE", "OracleRobot", "SpaceTimeReach", "UnicycleReach",
           "check_forward_only", "check_oracle_env_config", "grow", "heading_kernels", "oracle_episodes", "step_half_widths"]

#: the ``policy=`` name of the oracle (the relaxed robot moves in any direction)
ORACLE = "oracle"
#: the ``policy=`` name of the oracle that keeps the robot's heading (forward only, bounded turn rate)
ORACLE_UNICYCLE = "oracle_unicycle"
#: the ``policy=`` name of the lower bound of :mod:`tentarl.evaluation.foresight`: the real robot in
#: the real env, driven by a planner that knows the walkers' future
FORESIGHT = "foresight"
#: the ``policy=`` name of the same planner on the walkers' present state, carried on at constant
#: velocity (the env's ground truth, no foresight: what perfect sensing without prediction gives)
FORESIGHT_CV = "foresight_cv"
#: the ``policy=`` name of the same planner on the walkers' present state run on by their social
#: force model with intentions read from their velocities
#: (:meth:`tentarl.sim.pedestrians.PedestrianSimulator.forecast`: the env's ground truth and its
#: pedestrian model, not their waypoints or goals)
FORESIGHT_SOCIAL = "foresight_social"
#: the ``policy=`` name of the same planner on the walkers a people detector finds in the robot's
#: LiDAR scan and its map (:class:`tentarl.transforms.DetectedWalkers`, as the detected protocol's
#: policies see them), forecast by the walkers' social force model: no ground truth about the
#: walkers, but the map, the robot's pose on it and the pedestrian model's parameters
FORESIGHT_DETECTED = "foresight_detected"
#: how each planner of :mod:`tentarl.evaluation.foresight` expects the walkers
#: (:attr:`tentarl.evaluation.foresight.ForesightConfig.prediction`), by ``policy=`` name
FORESIGHT_PREDICTIONS = {FORESIGHT: "recorded", FORESIGHT_CV: "constant_velocity", FORESIGHT_SOCIAL: "social_force",
                         FORESIGHT_DETECTED: "detected_social_force"}
#: every ``policy=`` name that runs no checkpoint and no planner config (the bounds, which read what
#: no sensor gives: the walkers' future or their exact state; and ``foresight_detected``, which
#: reads the detector's walkers), with the kinematics of the robot it moves:
#: :meth:`OracleRobot.of_env`'s for the two upper bounds, ``"real"`` for the planners of
#: :mod:`tentarl.evaluation.foresight`
ORACLES = {ORACLE: "any", ORACLE_UNICYCLE: "unicycle", **{name: "real" for name in FORESIGHT_PREDICTIONS}}
#: the names of :data:`ORACLES` that read the walkers' future, fixed by the seed only when the
#: walkers do not react to the robot
NEED_FIXED_FUTURE = (ORACLE, ORACLE_UNICYCLE, FORESIGHT)


def check_forward_only(slowest: float) -> None:
    """Refuses ``policy=oracle_unicycle`` for a robot whose slowest linear velocity is negative.

    Examples:
        >>> from tentarl.evaluation.oracle import check_forward_only
        >>> check_forward_only(0.01)
        >>> check_forward_only(-0.235)
        Traceback (most recent call last):
        ...
        ValueError: policy='oracle_unicycle' bounds a robot that drives forward only, but this robot reverses (v = -0.235 m/s in its action table); use policy='oracle'
    """
    if slowest < 0:
        raise ValueError(f"policy={ORACLE_UNICYCLE!r} bounds a robot that drives forward only, but this robot reverses "
                         f"(v = {slowest:g} m/s in its action table); use policy={ORACLE!r}")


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
        ValueError: policy=oracle, oracle_unicycle and foresight need walkers that do not react to the robot (their future is then fixed by the seed); got env.pedestrians_react_to_robot=true
    """
    if config is not None and config.pedestrians_react_to_robot:
        names = list(NEED_FIXED_FUTURE)
        raise ValueError(f"policy={', '.join(names[:-1])} and {names[-1]} need walkers that do not "
                         "react to the robot (their future is then fixed by the seed); got "
                         "env.pedestrians_react_to_robot=true")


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
        turn_rate: ``None``: it moves in any direction (:class:`SpaceTimeReach`); a number (rad/s):
            it moves forward along its heading and turns at most this fast
            (:class:`UnicycleReach`).
        heading_bins: heading bins of :class:`UnicycleReach` (unused without ``turn_rate``).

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
    turn_rate: float | None = None
    heading_bins: int = 16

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
        if self.turn_rate is not None and not (isinstance(self.turn_rate, (int, float)) and math.isfinite(self.turn_rate)
                                               and self.turn_rate >= 0):
            raise ValueError(f"OracleRobot.turn_rate must be a finite number >= 0 or None, got {self.turn_rate!r}")
        if isinstance(self.heading_bins, bool) or not isinstance(self.heading_bins, int) or self.heading_bins < 4:
            raise ValueError(f"OracleRobot.heading_bins must be an int >= 4, got {self.heading_bins!r}")
        if self.turn_rate is not None and self.half_cone >= math.pi / 2:
            raise ValueError(f"OracleRobot: half a heading bin plus one action's turn ({self.half_cone:.3f} rad) must be "
                             f"< pi/2; use more heading_bins ({self.heading_bins}) or a shorter dt ({self.dt})")

    @property
    def resolution(self) -> float:
        """Grid cell size (m): one action's travel is ``cells_per_step`` cells."""
        return self.speed * self.dt / self.cells_per_step

    @property
    def heading_step(self) -> float:
        """Width of a heading bin (rad)."""
        return 2 * math.pi / self.heading_bins

    @property
    def half_cone(self) -> float:
        """Half the angle of the directions one action can move in from a heading bin (rad):
        half a bin plus the most it turns in one action."""
        return self.heading_step / 2 + (self.turn_rate or 0.0) * self.dt

    @property
    def turn_bins(self) -> int:
        """How many heading bins one action's turn can cross, each way."""
        return int(math.ceil((self.turn_rate or 0.0) * self.dt / self.heading_step - 1e-9))

    @classmethod
    def of_env(cls, env: Any, *, slack: float = 0.05, cells_per_step: int = 4, kinematics: str = "any") -> OracleRobot:
        """The relaxed version of ``env``'s robot: its top speed, action duration, failure distance
        less ``slack`` and goal tolerance; with ``kinematics="unicycle"`` also its top turn rate
        (the action table's largest ``|w|``).

        Raises:
            ValueError: ``kinematics`` neither ``"any"`` nor ``"unicycle"``; ``"unicycle"`` for a
                robot whose action table drives backwards (named).

        Examples:
            >>> from tentarl.envs import make_env
            >>> from tentarl.evaluation.oracle import OracleRobot
            >>> r = OracleRobot.of_env(make_env(map="t0s", num_envs=1, use_depth_camera=False))
            >>> round(r.speed, 3), r.dt, round(r.clearance, 3), r.goal_tolerance, r.turn_rate
            (0.5, 0.15, 0.2, 0.25, None)
            >>> OracleRobot.of_env(make_env(map="t0s", num_envs=1, use_depth_camera=False), kinematics="unicycle").turn_rate
            2.0
        """
        if kinematics not in ("any", "unicycle"):
            raise ValueError(f"kinematics must be 'any' or 'unicycle', got {kinematics!r}")
        base = getattr(env, "base_env", env)
        cfg = base.config
        near = float(cfg.failure_distance) - float(slack)
        if near < 0:
            raise ValueError(f"slack ({slack!r}) exceeds env.failure_distance ({cfg.failure_distance!r})")
        actions = base.primitives.actions
        turn_rate = None
        if kinematics == "unicycle":
            check_forward_only(float(actions[:, 0].min()))
            turn_rate = float(actions[:, 1].abs().max())
        return cls(speed=float(actions[:, 0].abs().max()), dt=float(cfg.action_duration), clearance=near,
                   pedestrian_clearance=near, goal_tolerance=float(cfg.goal_tolerance), cells_per_step=cells_per_step,
                   turn_rate=turn_rate)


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


def heading_kernels(robot: OracleRobot, *, arc_pieces: int = 255) -> torch.Tensor:
    """``[H, 1, k, k]`` the cells one action can reach from each heading bin, as conv2d weights.

    Entry ``[b, 0, m + di, m + dj]`` is 1 when a move from some point of cell ``(0, 0)`` to some
    point of cell ``(-di, -dj)`` lies in the sector of bin ``b``: directions within
    :attr:`OracleRobot.half_cone` of its heading ``b * 2 pi / H``, lengths up to
    ``cells_per_step`` cells (flipped, because ``conv2d`` correlates: an output cell gathers from
    the cells it can be reached from). The moves between two half-open cells ``(i, j)`` apart
    form the open square ``(i - 1, i + 1) x (j - 1, j + 1)`` (in cells); it is tested against a
    convex polygon around the sector (its arc replaced by ``arc_pieces`` tangents, an odd number,
    so that a heading along a grid axis touches the arc there) with the separating-axis test,
    and a square that only touches it, or overlaps it by less than the polygon's overshoot of
    the arc (about ``4e-6`` cells, under a micrometre), is not reached. So the cells behind the
    robot, which only the zero move touches, are left out (standing still keeps a point in its
    cell), and so are the cells just beyond one action's reach along an axis.

    Examples:
        >>> from tentarl.evaluation.oracle import OracleRobot, heading_kernels
        >>> robot = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25,
        ...                     cells_per_step=2, turn_rate=2.0)
        >>> k = heading_kernels(robot)
        >>> k.shape, int(k[0, 0, 2, 3])   # bin 0 looks along +x: cell (+1, 0) is reached, its weight sits at (-1, 0)
        (torch.Size([16, 1, 7, 7]), 1)
        >>> int(k[0, 0, 4, 3]), int(k[0, 0, 0, 3])   # cell (-1, 0) behind it is not, nor (+3, 0), 2 cells on
        (0, 0)
    """
    if robot.turn_rate is None:
        raise ValueError("heading_kernels needs a robot with a turn_rate (OracleRobot(turn_rate=...))")
    if isinstance(arc_pieces, bool) or not isinstance(arc_pieces, int) or arc_pieces < 1 or arc_pieces % 2 == 0:
        raise ValueError(f"arc_pieces must be an odd int >= 1, got {arc_pieces!r}")
    length, half, n = float(robot.cells_per_step), robot.half_cone, arc_pieces
    m = robot.cells_per_step + 1
    centres = torch.arange(robot.heading_bins, dtype=torch.float64) * robot.heading_step
    # the polygon: the origin, then the tangents' corners along the arc (radius L / cos(piece / 2))
    angles = centres[:, None] + torch.linspace(-half, half, n + 1, dtype=torch.float64)[None]  # [H, n+1]
    radius = length / math.cos(half / n)
    corners = torch.stack([radius * torch.cos(angles), radius * torch.sin(angles)], -1)
    poly = torch.cat([torch.zeros(robot.heading_bins, 1, 2, dtype=torch.float64), corners], 1)  # [H, V, 2]
    edges = poly.roll(-1, dims=1) - poly
    normals = torch.stack([-edges[..., 1], edges[..., 0]], -1)
    normals = normals / normals.norm(dim=-1, keepdim=True)  # unit axes: projections (and the tolerance) in cells
    square_axes = torch.eye(2, dtype=torch.float64).expand(robot.heading_bins, 2, 2)
    axes = torch.cat([normals, square_axes], 1)  # [H, A, 2]
    proj = axes @ poly.transpose(1, 2)  # [H, A, V]
    pmin, pmax = proj.min(-1).values, proj.max(-1).values  # [H, A]
    r = torch.arange(-m, m + 1, dtype=torch.float64)
    offsets = torch.stack(torch.meshgrid(r, r, indexing="ij"), -1).reshape(-1, 2)  # [O, 2]
    centre = torch.einsum("hac,oc->hoa", axes, offsets)  # [H, O, A]
    extent = axes.abs().sum(-1)[:, None, :]  # the open square's half-width along each axis
    touch = radius - length + 1e-9  # the polygon's overshoot: within it a square only touches the sector
    separated = (centre + extent <= pmin[:, None] + touch) | (centre - extent >= pmax[:, None] - touch)
    reached = ~separated.any(-1)  # [H, O]: no axis separates the polygon from the open square
    side = 2 * m + 1
    return reached.reshape(-1, side, side).flip(1, 2).to(torch.float32)[:, None]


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
        self._margin = self._half_widths[0]  # the cells one action can move, the window's margin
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
        self._drop(done, self._box)  # decided: their cells are dropped
        if rows.numel() == 0:
            return
        # only the box around the undecided episodes' reachable cells that one action can reach:
        # outside it the growth is empty, so the result is that of the whole grid
        bx0, bx1, by0, by1 = self._box
        x0, x1, y0, y1 = self._box = (self._window(self.reach[rows, bx0:bx1, by0:by1], bx0, by0) if window
                                      else (0, self.shape[0], 0, self.shape[1]))
        taken = self.walker_cells(walkers[rows], active[rows], (x0, x1, y0, y1))
        new = self._grow(rows, (x0, x1, y0, y1), self.free[rows, x0:x1, y0:y1] & ~taken)
        self.reach[rows, x0:x1, y0:y1] = new
        reached = (new & self.goal[rows, x0:x1, y0:y1]).flatten(1).any(1)
        empty = ~new.flatten(1).any(1)
        self.arrival[rows[reached]] = self.steps
        self.emptied[rows[empty]] = self.steps

    def _drop(self, done: torch.Tensor, box: tuple[int, int, int, int]) -> None:
        """Forget the cells of the decided episodes ``done`` (they lie in ``box``)."""
        x0, x1, y0, y1 = box
        self.reach[done, x0:x1, y0:y1] = False

    def _grow(self, rows: torch.Tensor, box: tuple[int, int, int, int], allowed: torch.Tensor) -> torch.Tensor:
        """``[M, w, h]`` the cells of ``box`` reachable after one more action in episodes ``rows``,
        of those ``allowed`` (free of walls and walkers)."""
        x0, x1, y0, y1 = box
        return grow(self.reach[rows, x0:x1, y0:y1], self._half_widths) & allowed

    def _window(self, reach: torch.Tensor, x0: int, y0: int) -> tuple[int, int, int, int]:
        """``(x0, x1, y0, y1)``: the cells of ``reach`` ``[M, w, h]`` (the grid from ``(x0, y0)`` on)
        and one action's growth around them."""
        rows, cols = reach.any(2).any(0).nonzero(), reach.any(1).any(0).nonzero()
        if rows.numel() == 0:
            return x0, x0, y0, y0
        m = self._margin
        return (max(x0 + int(rows.min()) - m, 0), min(x0 + int(rows.max()) + m + 1, self.shape[0]),
                max(y0 + int(cols.min()) - m, 0), min(y0 + int(cols.max()) + m + 1, self.shape[1]))


class UnicycleReach(SpaceTimeReach):
    """The cells and headings a relaxed forward-only robot could occupy (see the module docstring).

    The same as :class:`SpaceTimeReach` (walls, walkers, goal, the window), with the reachable
    set ``[N, H, nx, ny]`` over :attr:`OracleRobot.heading_bins` heading bins: one action grows
    each bin's cells by :func:`heading_kernels` (forward, within the bin's cone) and spreads them
    to the bins one action's turn can reach. :attr:`reach` is ``[N, nx, ny]`` (any heading), so
    code that reads the cells reads either class.

    Args:
        spec, starts, goals: as :class:`SpaceTimeReach`.
        headings: ``[N]`` start headings (rad, the robot's yaw).
        robot: the relaxed robot; it needs a ``turn_rate``.

    Examples:
        >>> import torch
        >>> from tentarl.evaluation.oracle import OracleRobot, UnicycleReach
        >>> from tentarl.sim.maps import load_map
        >>> robot = OracleRobot(speed=0.5, dt=0.15, clearance=0.2, pedestrian_clearance=0.2, goal_tolerance=0.25,
        ...                     turn_rate=2.0)
        >>> start, goal = torch.tensor([[-2.5, -1.5]]), torch.tensor([[-1.5, -1.5]])
        >>> ahead = UnicycleReach(load_map("t0s"), start, goal, headings=torch.tensor([0.0]), robot=robot)
        >>> behind = UnicycleReach(load_map("t0s"), start, goal, headings=torch.tensor([3.1416]), robot=robot)
        >>> for _ in range(30):   # no walkers
        ...     for r in (ahead, behind):
        ...         r.advance(torch.zeros(1, 0, 2), torch.zeros(1, 0, dtype=torch.bool))
        >>> ahead.arrival.tolist(), behind.arrival.tolist()   # 0.75 m: 10 actions at top speed, as the robot
        ([10], [15])
    """

    def __init__(self, spec: Any, starts: torch.Tensor, goals: torch.Tensor, *, headings: torch.Tensor,
                 robot: OracleRobot) -> None:
        if robot.turn_rate is None:
            raise ValueError("UnicycleReach needs a robot with a turn_rate (OracleRobot.of_env(env, kinematics='unicycle'))")
        super().__init__(spec, starts, goals, robot=robot)
        headings = torch.as_tensor(headings, dtype=torch.float64).reshape(-1)
        n = self.reach.shape[0]
        if headings.shape[0] != n:
            raise ValueError(f"headings must be [{n}], got {tuple(headings.shape)}")
        bins = torch.round(headings / robot.heading_step).long() % robot.heading_bins
        self.headed = torch.zeros(n, robot.heading_bins, *self.shape, dtype=torch.bool)
        self.headed[torch.arange(n), bins] = self.reach
        self._kernels = heading_kernels(robot)
        self._margin = self._kernels.shape[-1] // 2  # the kernels' reach, the window's margin

    def _drop(self, done: torch.Tensor, box: tuple[int, int, int, int]) -> None:
        x0, x1, y0, y1 = box
        self.headed[done, :, x0:x1, y0:y1] = False
        super()._drop(done, box)

    def _grow(self, rows: torch.Tensor, box: tuple[int, int, int, int], allowed: torch.Tensor) -> torch.Tensor:
        """Each heading bin's cells moved by its kernel, then spread to the bins one turn reaches."""
        x0, x1, y0, y1 = box
        cells = self.headed[rows, :, x0:x1, y0:y1].to(torch.float32)
        moved = torch.nn.functional.conv2d(cells, self._kernels, padding=self._margin,
                                           groups=self.robot.heading_bins) > 0.5
        turned = moved.clone()
        for s in range(1, self.robot.turn_bins + 1):  # any bin the turn reaches, either way round
            turned |= moved.roll(s, dims=1) | moved.roll(-s, dims=1)
        new = turned & allowed[:, None]
        self.headed[rows, :, x0:x1, y0:y1] = new
        return new.any(1)


def oracle_episodes(env: Any, *, map_name: str = "", max_steps: int | None = None, spl_reference: str = "geodesic",
                    spl_inflation: float = 0.2, robot: OracleRobot | None = None,
                    kinematics: str = "any") -> list[EpisodeLog]:
    """The oracle's episode on every world of ``env``, the episodes an evaluation of ``env`` runs.

    The env is reset once and stepped (the robot's actions do not matter: the walkers do not
    react to it) until every world's episode is decided or the step limit is reached. A world
    whose env episode ends first (the real robot, standing still, is run into) keeps being
    stepped without a reset: ``NavigationEnv._step`` never resets a world on its own, so its
    walkers walk on as in an unbroken episode. Each log:
    ``"success"`` after ``arrival`` steps (the earliest the relaxed robot reaches the goal),
    ``"failure"`` with cause ``"pedestrian"`` when walkers left it nowhere to be, ``"timeout"``
    otherwise. ``path_length`` is what the relaxed robot covers at top speed in that time (an
    upper bound of its path), so SPL is a lower bound of the oracle's.

    Args:
        env: a :class:`tentarl.envs.NavigationEnv` (or a ``TransformedEnv`` around one).
        map_name: recorded in the logs.
        max_steps: the step limit (default and at most: the env's ``max_steps``).
        spl_reference, spl_inflation: as in :func:`tentarl.evaluation.run_episodes`.
        robot: the relaxed robot (default :meth:`OracleRobot.of_env` with ``kinematics``).
        kinematics: ``"any"`` (:class:`SpaceTimeReach`) or ``"unicycle"`` (:class:`UnicycleReach`,
            from each world's start heading); a given ``robot`` with a ``turn_rate`` is a unicycle.

    Raises:
        ValueError: walkers that react to the robot (``env.pedestrians_react_to_robot``).
    """
    from tentarl.evaluation.runner import reference_lengths

    base = getattr(env, "base_env", env)
    cfg = base.config
    check_oracle_env_config(cfg)
    robot = robot or OracleRobot.of_env(base, kinematics=kinematics)
    limit = cfg.max_steps if max_steps is None else min(int(max_steps), cfg.max_steps)
    td = env.reset()
    n = base.num_envs
    pose = td.get("robot_pose").to(torch.float64).cpu()
    starts, goals = pose[:, :2], td.get("goal").to(torch.float64).cpu()
    groups = [(torch.tensor([i for i in range(n) if base.maps[i] is spec]), spec)
              for spec in {id(m): m for m in base.maps}.values()]
    if robot.turn_rate is None:
        reaches = [(w, SpaceTimeReach(spec, starts[w], goals[w], robot=robot)) for w, spec in groups]
    else:
        reaches = [(w, UnicycleReach(spec, starts[w], goals[w], headings=pose[w, 2], robot=robot)) for w, spec in groups]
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
