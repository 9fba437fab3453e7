"""Named evaluation suites (``configs/suite/*.yaml``): which maps, grouped by family, how many episodes.

A suite file lists map groups and/or a rule for generated test worlds::

    name: paper
    description: M1-M5 as the authors ran them (fixed start and goal points).
    episodes: 50                 # per map (the parallel worlds of one env)
    groups:                      # family label -> maps (names, YAML paths or world names)
      paper: [m1, m2, m3, m4, m5]
    region_size: null            # metres: widen each start/goal point to a square region
    worlds:                      # generated test worlds (optional)
      families: [corridor, crowd]
      first_seed: 1000000        # >= 1,000,000: test seeds, disjoint from training seeds
      seeds: 20                  # worlds per family
      difficulties: [0.25, 0.5, 0.75, 1.0]   # world k gets difficulties[k % len]

Shipped suites: ``paper`` (M1-M5 as the authors ran them), ``paper_random`` (M1-M5 with start
and goal regions of about 2 x 2 m around the authors' points, see :func:`widen_regions`) and
``procedural`` (20 worlds per family at test seeds), ``patrol`` (20 test worlds of the
``patrol`` family, which the ``worlds`` training protocol does not draw: a held-out kind of
world), ``testing`` (the ICRA22 test worlds testing_lvl_1..10). Every map a shipped suite names is a test map (:func:`suite_map_names`),
which training refuses. :func:`load_suite` resolves and validates
every map at load time (an unknown map or family, a test world that fails validation: a
``ValueError`` naming it). :func:`run_suite` evaluates a policy on all maps and
:func:`family_rows` summarises the episodes by family: success, failures with pedestrians
and with static obstacles apart, timeouts, SPL, personal-space times.

Examples:
    >>> from tentarl.evaluation.suites import list_suites, load_suite
    >>> list_suites()
    ['paper', 'paper_random', 'patrol', 'procedural', 'testing']
    >>> suite = load_suite("paper_random")
    >>> [m.name for m in suite.maps][:2], suite.episodes
    (['m1_random', 'm2_random'], 50)
    >>> r = suite.maps[3].start_regions[0]        # M4's start point (8, 5), widened
    >>> r.x, r.y                                  # a table on the -x side, the wall at y = 5.49
    ((7.3, 9.0), (4.0, 5.1))
    >>> len(load_suite("procedural").maps)
    140
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from tentarl.config import is_yaml_path
from tentarl.files import atomic_write_text
from tentarl.sim.maps import MapSpec, Region, rect_gap

__all__ = ["Suite", "SuiteConfig", "WorldsConfig", "list_suites", "suite_path", "load_suite", "widen_regions", "run_suite", "family_rows", "difficulty_rows", "world_difficulty",
           "read_suite_results", "write_suite_results", "write_suite_doc"]



@dataclass(kw_only=True)
class WorldsConfig:
    """Generated test worlds of a suite (schema of a suite file's ``worlds`` entry).

    Args:
        families: families to draw from (``None``: all of :func:`tentarl.sim.worlds.list_families`).
        first_seed: first world seed; the seeds must be test seeds (>= 1,000,000).
        seeds: worlds per family.
        difficulties: world ``k`` of a family gets ``difficulties[k % len(difficulties)]``.
    """

    families: list[str] | None = None
    first_seed: int = 1_000_000
    seeds: int = 20
    difficulties: list[float] = dataclasses.field(default_factory=lambda: [0.5])

    def __post_init__(self) -> None:
        from tentarl.sim.worlds import TEST_SEEDS, list_families

        for f in self.families or ():
            if f not in list_families():
                raise ValueError(f"worlds.families: unknown family {f!r} (known: {', '.join(list_families())})")
        if self.seeds < 1:
            raise ValueError(f"worlds.seeds must be a positive int, got {self.seeds!r}")
        last = self.first_seed + self.seeds - 1
        if self.first_seed not in TEST_SEEDS or last not in TEST_SEEDS:
            raise ValueError(f"worlds seeds {self.first_seed}..{last} are not test seeds "
                             f"({TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}; training uses the seeds below)")
        if not self.difficulties:
            raise ValueError("worlds.difficulties must be a non-empty list")


@dataclass(kw_only=True)
class SuiteConfig:
    """Schema of a suite file (``configs/suite/*.yaml``); :func:`load_suite` resolves it to a :class:`Suite`.

    Args:
        name: suite name (default: the file's stem).
        description: one line.
        episodes: episodes per map.
        groups: family label -> maps (names, YAML paths or world names).
        region_size: metres: widen each start/goal point to a square region (``None``: keep).
        worlds: generated test worlds (optional).
    """

    name: str | None = None
    description: str = ""
    episodes: int = 50
    groups: dict[str, list[str]] = dataclasses.field(default_factory=dict)
    region_size: float | None = None
    worlds: WorldsConfig | None = None

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"episodes must be an int >= 1, got {self.episodes!r}")
        for label, names in self.groups.items():
            if not names:
                raise ValueError(f"groups.{label} must be a non-empty list of maps")


@dataclass(frozen=True)
class Suite:
    """A resolved suite: maps (validated :class:`MapSpec` objects) and their family labels.

    Args:
        name: Suite name.
        description: One line.
        episodes: Default episodes per map.
        maps: The maps, in order.
        families: Family label of each map.
    """

    name: str
    description: str
    episodes: int
    maps: tuple[MapSpec, ...]
    families: tuple[str, ...]

    @property
    def family_names(self) -> list[str]:
        """Family labels in order of first appearance."""
        return list(dict.fromkeys(self.families))

    def only(self, families: Sequence[str]) -> tuple[Suite, list[int]]:
        """The maps of ``families`` as a suite of their own, and their indices in this one.

        The indices give each map the seed it has in a run of the whole suite (``seed + index``).

        Raises:
            ValueError: a family the suite does not have (naming it).

        Examples:
            >>> from tentarl.evaluation.suites import load_suite
            >>> part, index = load_suite("procedural").only(["crowd"])
            >>> len(part.maps), index[:2], part.family_names
            (20, [100, 101], ['crowd'])
        """
        unknown = [f for f in families if f not in self.families]
        if unknown:
            raise ValueError(f"families: {unknown!r} not in suite {self.name!r} (its families: {self.family_names})")
        index = [k for k, f in enumerate(self.families) if f in families]
        part = dataclasses.replace(self, maps=tuple(self.maps[k] for k in index),
                                   families=tuple(self.families[k] for k in index))
        return part, index


def _suite_dir() -> Path:
    try:
        return Path(str(resources.files("tentarl.configs").joinpath("suite")))
    except ModuleNotFoundError:  # a source tree without an install
        return Path(__file__).resolve().parents[2] / "configs" / "suite"


def list_suites() -> list[str]:
    """Names of the shipped suites (``configs/suite/*.yaml``)."""
    return sorted(p.stem for p in _suite_dir().glob("*.yaml"))


def suite_map_names() -> dict[str, str]:
    """The named maps the shipped suites evaluate on, each with its (first) suite: the test maps,
    which training must not see (:class:`tentarl.training.curriculum.WorldCurriculumConfig` refuses them).

    Examples:
        >>> from tentarl.evaluation.suites import suite_map_names
        >>> suite_map_names()["m5"]
        'paper'
    """
    from tentarl.config import load_yaml

    names: dict[str, str] = {}
    for suite in list_suites():
        for group in load_yaml(SuiteConfig, suite_path(suite)).groups.values():
            for n in group:
                names.setdefault(str(n), suite)
    return names


def suite_path(name: str) -> Path:
    """File of a shipped suite; ``ValueError`` naming an unknown one."""
    path = _suite_dir() / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"suite {name!r}: no such suite (available: {list_suites()})")
    return path


def widen_regions(spec: MapSpec, size: float, *, step: float = 0.1) -> MapSpec:
    """``spec`` with every start and goal region grown towards a ``size`` x ``size`` square around it.

    Each side grows by ``step`` in turn while the region stays inside the bounds and at least
    the map's clearance from every wall and obstacle, up to ``size / 2`` beyond the original
    point (so a region next to a wall is narrower on that side). A start region also keeps
    :data:`~tentarl.sim.worlds.builder.WALKER_START_GAP` (1.5 m, the generated worlds' rule)
    from every pedestrian group's spawn area (``PedestrianGroup.spawn_area``), or, where the authors'
    point is nearer, comes no closer than their point: a randomised start never puts the robot
    nearer a walker than the authors did (M1's point is 1.0 m behind its two walkers' spawn;
    growing towards them, 3 of 50 draws started within a walker's reach, episodes no robot
    can win). The result is named ``<name>_random``, keeps the fixed start yaw, and is
    validated (goal reachable).

    Examples:
        >>> from tentarl.sim.maps import load_map
        >>> from tentarl.evaluation.suites import widen_regions
        >>> g = widen_regions(load_map("m3"), 2.0).goal_regions[0]      # around (-9.5, 0)
        >>> g.x, g.y
        ((-10.5, -8.5), (-1.0, 1.0))
    """
    from tentarl.sim.worlds.builder import WALKER_START_GAP
    from tentarl.sim.worlds.validate import validate_world

    if not (isinstance(size, (int, float)) and size > 0 and math.isfinite(size)):
        raise ValueError(f"region_size must be a positive number, got {size!r}")
    obstacles = spec.walls + spec.obstacles
    (bx0, bx1), (by0, by1) = spec.bounds

    spawns = [g.spawn_area for g in spec.pedestrians]

    def spawn_gaps(r: Region) -> list[float]:
        return [rect_gap((r.x, r.y), a) for a in spawns]

    def ok(r: Region, keep: list[float] | None) -> bool:
        if r.x[0] < bx0 or r.x[1] > bx1 or r.y[0] < by0 or r.y[1] > by1:
            return False
        if keep is not None and any(g < k - 1e-9 for g, k in zip(spawn_gaps(r), keep)):
            return False
        return all(r.distance_to(o) >= spec.clearance for o in obstacles)

    def widen(reg: Region, *, start: bool = False) -> Region:
        keep = [min(g, WALKER_START_GAP) for g in spawn_gaps(reg)] if start else None
        ext = [0.0, 0.0, 0.0, 0.0]  # -x, +x, -y, +y
        limit = size / 2 - (reg.x[1] - reg.x[0]) / 2
        grown = True
        while grown:
            grown = False
            for k in range(4):
                if ext[k] + step > limit + 1e-9:
                    continue
                trial = list(ext)
                trial[k] += step
                cand = Region(x=(round(reg.x[0] - trial[0], 4), round(reg.x[1] + trial[1], 4)),
                              y=(round(reg.y[0] - trial[2], 4), round(reg.y[1] + trial[3], 4)))
                if ok(cand, keep):
                    ext, grown = trial, True
        return Region(x=(round(reg.x[0] - ext[0], 4), round(reg.x[1] + ext[1], 4)),
                      y=(round(reg.y[0] - ext[2], 4), round(reg.y[1] + ext[3], 4)))

    out = dataclasses.replace(
        spec, name=f"{spec.name}_random",
        description=f"{spec.name} with start/goal regions of up to {size:g} x {size:g} m around its points. "
                    + spec.description,
        start_regions=tuple(widen(r, start=True) for r in spec.start_regions),
        goal_regions=None if spec.goal_regions is None else tuple(widen(r) for r in spec.goal_regions))
    validate_world(out, pedestrians=False)  # the shipped maps' pedestrians are the authors'
    return out


def _load_map(name: str, where: str) -> MapSpec:
    from tentarl.sim.maps import load_map
    from tentarl.sim.worlds import is_world_name, resolve_world

    if not isinstance(name, str) or not name:
        raise ValueError(f"{where}: expected a map name, got {name!r}")
    try:
        return resolve_world(name) if is_world_name(name) else load_map(name)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None


def load_suite(source: str | Path | Mapping[str, Any]) -> Suite:
    """Read, resolve and validate a suite: a name (``configs/suite/<name>.yaml``), a YAML path, or
    the suite's mapping (what hydra composes for ``tentarl-eval suite=NAME``).

    Raises:
        ValueError: unknown suite, unknown key, unknown map or family, a bad seed range (test
            seeds start at 1,000,000), a world that fails validation; the message names it.
    """
    from tentarl.config import from_plain, load_yaml
    from tentarl.sim.worlds import list_families, world_name

    if isinstance(source, Mapping):
        data = dict(source)
        cfg = from_plain(SuiteConfig, data, where=f"suite {str(data.get('name') or 'suite')!r}")
        stem = cfg.name or "suite"
        src = f"suite {stem!r}"
    else:
        text = str(source)
        path = Path(text) if is_yaml_path(text) else suite_path(text)
        if not path.is_file():
            raise ValueError(f"suite file {text!r}: no such file")
        cfg = load_yaml(SuiteConfig, path)
        stem = cfg.name or path.stem
        src = f"suite {stem!r} ({path})"
    maps: list[MapSpec] = []
    families: list[str] = []
    for label, names in cfg.groups.items():
        for i, n in enumerate(names):
            spec = _load_map(n, f"{src}: groups.{label}[{i}]")
            if cfg.region_size is not None:
                try:
                    spec = widen_regions(spec, cfg.region_size)
                except ValueError as e:
                    raise ValueError(f"{src}: groups.{label}[{i}] ({n}): {e}") from None
            maps.append(spec)
            families.append(str(label))
    if cfg.worlds is not None:
        w = cfg.worlds
        diffs = w.difficulties
        for f in w.families or list_families():
            for k in range(w.seeds):
                maps.append(_load_map(world_name(f, w.first_seed + k, diffs[k % len(diffs)]), f"{src}: worlds"))
                families.append(f)
    if not maps:
        raise ValueError(f"{src}: no maps (give groups and/or worlds)")
    return Suite(name=str(stem), description=cfg.description, episodes=cfg.episodes,
                 maps=tuple(maps), families=tuple(families))


def run_suite(source: Any, suite: Suite, *, episodes: int | None = None, seed: int = 0, max_steps: int | None = None,
              env_options: Mapping[str, Any] | None = None, log: Callable[[str], None] | None = None):
    """Episodes of ``source`` on every map of ``suite`` (``episodes`` per map, default the suite's).

    Map ``k`` is seeded with ``seed + k`` (as :func:`~tentarl.evaluation.runner.evaluate_maps`).

    Returns:
        ``{map name: [EpisodeLog]}`` in suite order.

    Examples:
        >>> from tentarl.evaluation import resolve_policy
        >>> from tentarl.evaluation.suites import Suite, run_suite
        >>> from tentarl.sim.worlds import resolve_world
        >>> suite = Suite("tiny", "", 1, (resolve_world("corridor/1000000"),), ("corridor",))
        >>> logs = run_suite(resolve_policy("dwa"), suite, max_steps=3)
        >>> list(logs), len(logs["corridor/1000000"])
        (['corridor/1000000'], 1)
    """
    from tentarl.evaluation.runner import evaluate_maps

    return evaluate_maps(source, list(suite.maps), episodes=episodes or suite.episodes, seed=seed,
                         max_steps=max_steps, env_options=dict(env_options or {}), log=log)


def family_rows(suite: Suite, logs: Mapping[str, Sequence[Any]], *, policy: str = "") -> list[dict[str, Any]]:
    """One summary row per family: :func:`~tentarl.evaluation.metrics.summarize` of all its episodes,
    plus ``worlds``.

    Examples:
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> from tentarl.evaluation.suites import Suite, family_rows
        >>> from tentarl.sim.maps import load_map
        >>> suite = Suite("s", "", 2, (load_map("m1"), load_map("m2")), ("paper", "paper"))
        >>> ok = EpisodeLog(outcome="success", steps=10, dt=0.15, path_length=5.0, shortest_path=5.0)
        >>> hit = EpisodeLog(outcome="failure", causes=("contact", "pedestrian"), steps=3, dt=0.15,
        ...                  path_length=1.0, shortest_path=5.0)
        >>> row = family_rows(suite, {"m1": [ok, ok], "m2": [ok, hit]})[0]
        >>> row["family"], row["worlds"], row["success_rate"], row["pedestrian_rate"], row["static_failure_rate"]
        ('paper', 2, 0.75, 0.25, 0.0)
    """
    from tentarl.evaluation.metrics import summarize

    rows = []
    for fam in suite.family_names:
        names = [m.name for m, f in zip(suite.maps, suite.families) if f == fam]
        eps = [e for n in names for e in logs.get(n, ())]
        rows.append({"policy": policy, "family": fam, "worlds": len(names), **summarize(eps)})
    return rows


def world_difficulty(name: str) -> float | None:
    """The difficulty of a generated world from its name (``None``: a map that is not one).

    Examples:
        >>> from tentarl.evaluation.suites import world_difficulty
        >>> world_difficulty("crowd/1000003@0.75"), world_difficulty("m4")
        (0.75, None)
    """
    from tentarl.sim.worlds import is_world_name, parse_world_name

    return parse_world_name(name).difficulty if is_world_name(name) else None


def difficulty_rows(suite: Suite, logs: Mapping[str, Sequence[Any]], *, policy: str = "") -> list[dict[str, Any]]:
    """One summary row per family and difficulty of its generated worlds (``family/seed@d``):
    where along the difficulty axis a policy breaks. Maps that are not generated worlds (M1-M5,
    YAML files) have no difficulty and no row.

    Examples:
        >>> from tentarl.evaluation.metrics import EpisodeLog
        >>> from tentarl.evaluation.suites import Suite, difficulty_rows
        >>> from tentarl.sim.worlds import resolve_world
        >>> names = ["corridor/1000000@0.25", "corridor/1000001@1", "corridor/1000002@0.25"]
        >>> suite = Suite("s", "", 1, tuple(resolve_world(n) for n in names), ("corridor",) * 3)
        >>> ok = EpisodeLog(outcome="success", steps=10, dt=0.15, path_length=5.0, shortest_path=5.0)
        >>> out = EpisodeLog(outcome="timeout", steps=10, dt=0.15, path_length=1.0, shortest_path=5.0)
        >>> rows = difficulty_rows(suite, dict(zip(names, [[ok], [out], [out]])))
        >>> [(r["family"], r["difficulty"], r["worlds"], r["success_rate"]) for r in rows]
        [('corridor', 0.25, 2, 0.5), ('corridor', 1.0, 1, 0.0)]
    """
    from tentarl.evaluation.metrics import summarize

    groups: dict[tuple[str, float], list[str]] = {}
    for m, fam in zip(suite.maps, suite.families):
        d = world_difficulty(m.name)
        if d is not None:
            groups.setdefault((fam, d), []).append(m.name)
    order = {f: i for i, f in enumerate(suite.family_names)}
    return [{"policy": policy, "family": fam, "difficulty": d, "worlds": len(names),
             **summarize([e for n in names for e in logs.get(n, ())])}
            for (fam, d), names in sorted(groups.items(), key=lambda kv: (order[kv[0][0]], kv[0][1]))]


def _difficulty_table(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Family x difficulty: success (pedestrian failure), markdown lines; none without rows."""
    if not rows:
        return []
    diffs = sorted({r["difficulty"] for r in rows})
    cell = {(r["family"], r["difficulty"]): r for r in rows}
    lines = ["", "Success (pedestrian failure) by difficulty:", "",
             "| family | " + " | ".join(f"{d:g}" for d in diffs) + " |", "|---" * (1 + len(diffs)) + "|"]
    for fam in dict.fromkeys(r["family"] for r in rows):
        cells = [f"{_fmt(c['success_rate'])} ({_fmt(c['pedestrian_rate'])})" if (c := cell.get((fam, d))) else "-"
                 for d in diffs]
        lines.append(f"| {fam} | " + " | ".join(cells) + " |")
    return lines


_TABLE = (("success_rate", "success"), ("pedestrian_rate", "ped. failure"),
          ("walked_into_rate", "walked into"), ("from_behind_rate", "from behind"), ("static_failure_rate", "static failure"),
          ("timeout_rate", "timeout"), ("spl", "SPL"), ("personal_space_time", "personal space s"),
          ("intimate_space_time", "intimate space s"))


def _fmt(v: Any) -> str:
    return f"{v:.3f}" if isinstance(v, float) and math.isfinite(v) else ("-" if isinstance(v, float) else str(v))


def read_suite_results(folder: str | Path) -> dict[str, Any]:
    """The ``suite.json`` of a ``tentarl-eval suite=...`` folder (or the file itself), checked.

    World rows of files written before they carried ``static_failure_rate`` get it derived
    (failures without a pedestrian: ``failure_rate - pedestrian_rate``).

    Raises:
        ValueError: no ``suite.json``, invalid JSON, or no ``maps`` list (the file named).
    """
    path = Path(folder)
    path = path / "suite.json" if path.is_dir() else path
    if not path.is_file():
        raise ValueError(f"{folder}: no suite.json (write one with tentarl-eval suite=NAME)")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("maps"), list):
        raise ValueError(f"{path}: expected a suite.json with a 'maps' list")
    for row in doc["maps"]:
        if "static_failure_rate" not in row and "failure_rate" in row and "pedestrian_rate" in row:
            row["static_failure_rate"] = row["failure_rate"] - row["pedestrian_rate"]
    return doc


def write_suite_results(suite: Suite, logs: Mapping[str, Sequence[Any]], output_dir: str | Path, *,
                        policy: str) -> dict[str, Any]:
    """Write ``suite.json`` (per-map, per-family and per-family-and-difficulty rows; the maps are
    the input of :mod:`tentarl.evaluation.aggregate`) and ``families.md`` (the family table, and
    success by difficulty where the suite has generated worlds) to ``output_dir``.

    Returns:
        ``{"maps": rows, "families": rows, "difficulties": rows, "files": {name: path}}``.
    """
    from tentarl.evaluation.metrics import summarize

    fam_of = {m.name: f for m, f in zip(suite.maps, suite.families)}
    map_rows = [{"policy": policy, "map": n, "family": fam_of.get(n, ""), **summarize(eps)} for n, eps in logs.items()]
    doc = {"suite": suite.name, "policy": policy, "maps": map_rows, "families": family_rows(suite, logs, policy=policy),
           "difficulties": difficulty_rows(suite, logs, policy=policy)}
    files = write_suite_doc(doc, output_dir)
    return {"maps": doc["maps"], "families": doc["families"], "difficulties": doc["difficulties"], "files": files}


def write_suite_doc(doc: Mapping[str, Any], output_dir: str | Path) -> dict[str, str]:
    """Write a suite document (``suite``, ``policy``, ``maps``, ``families``, ``difficulties`` rows)
    as ``suite.json`` and ``families.md`` in ``output_dir``, each file replaced whole. A metric a
    row lacks (files of older versions) is written as ``-``.

    Returns:
        ``{file name: path}``.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.evaluation.suites import write_suite_doc
        >>> row = {"family": "corridor", "worlds": 1, "episodes": 5, "success_rate": 0.4}
        >>> d = tempfile.mkdtemp()
        >>> files = write_suite_doc({"suite": "s", "policy": "dwa", "maps": [], "families": [row]}, d)
        >>> pathlib.Path(files["families.md"]).read_text().splitlines()[4].split(" | ")[:5]
        ['| corridor', '1', '5', '0.400', '-']
    """
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(json.dumps(dict(doc), indent=1, default=float), out / "suite.json")
    fam_rows = doc["families"]
    lines = [f"Suite `{doc['suite']}`, policy `{doc['policy']}` ({sum(r['episodes'] for r in fam_rows)} episodes)", "",
             "| family | worlds | episodes | " + " | ".join(h for _, h in _TABLE) + " |",
             "|---" * (3 + len(_TABLE)) + "|"]
    for r in fam_rows:
        lines.append(f"| {r['family']} | {r['worlds']} | {r['episodes']} | "
                     + " | ".join(_fmt(r.get(k, math.nan)) for k, _ in _TABLE) + " |")
    lines += _difficulty_table(doc.get("difficulties") or [])
    atomic_write_text("\n".join(lines) + "\n", out / "families.md")
    return {"suite.json": str(out / "suite.json"), "families.md": str(out / "families.md")}
