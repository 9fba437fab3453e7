"""Generated worlds: seeded families of validated maps, named ``family/seed`` or ``family/seed@difficulty``.

A world name is usable wherever a map name is (``tentarl.make_env(map=...)``, training,
``tentarl-eval maps=[...]``): :func:`tentarl.sim.maps.load_map` hands names of the form
``<family>/<seed>[@<difficulty>]`` to :func:`resolve_world`.

Naming:

- ``corridor/17``: family ``corridor``, seed 17, difficulty :data:`DEFAULT_DIFFICULTY` (0.5);
- ``corridor/17@0.8``: the same seed at difficulty 0.8 (``0`` easiest, ``1`` hardest; the
  family's ``Params.at(difficulty)`` says what it changes). The same name always gives the same
  map; the seed draws the geometry, the difficulty sets the ranges it is drawn from.
- Other parameters are given in Python: ``generate_world("corridor", seed=17, width=(2.0, 2.0))``.

Seeds: training draws seeds from :data:`TRAIN_SEEDS` (``0 .. 999_999``), test suites use
:data:`TEST_SEEDS` (``1_000_000 ..``): disjoint by construction. :func:`check_train_seed`
refuses a test seed.

Examples:
    >>> from tentarl.sim.worlds import resolve_world, list_families, parse_world_name
    >>> list_families()
    ['clutter', 'corridor', 'crowd', 'dead_end', 'museum', 'office', 'patrol', 'rooms']
    >>> spec = resolve_world("corridor/17")
    >>> spec.name, spec is resolve_world("corridor/17")
    ('corridor/17', True)
    >>> parse_world_name("crowd/3@0.9")
    WorldName(family='crowd', seed=3, difficulty=0.9)
    >>> resolve_world("maze/1")
    Traceback (most recent call last):
    ...
    ValueError: world 'maze/1': unknown family 'maze' (known: clutter, corridor, crowd, dead_end, museum, office, patrol, rooms)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import random
import re
from typing import Any, NamedTuple

from tentarl.config import is_yaml_path
from tentarl.sim.maps import MapSpec
from tentarl.sim.worlds.families import FAMILIES, Family

__all__ = ["FAMILIES", "Family", "WorldName", "DEFAULT_DIFFICULTY", "TRAIN_SEEDS", "TEST_SEEDS",
           "list_families", "parse_world_name", "is_world_name", "world_name", "resolve_world",
           "generate_world", "family_params", "check_train_seed"]

#: Difficulty of a name without ``@``.
DEFAULT_DIFFICULTY = 0.5
#: Seeds the training curriculum draws worlds from.
TRAIN_SEEDS = range(0, 1_000_000)
#: Seeds of the test suites (disjoint from :data:`TRAIN_SEEDS`).
TEST_SEEDS = range(1_000_000, 2_000_000)
#: Attempts per world: a draw that fails validation is redrawn from the next sub-seed.
_ATTEMPTS = 25

_NAME = re.compile(r"^(?P<family>[A-Za-z_][A-Za-z0-9_]*)/(?P<seed>[^@/]*)(?:@(?P<difficulty>[^@/]*))?$")


class WorldName(NamedTuple):
    """A parsed world name."""

    family: str
    seed: int
    difficulty: float


def list_families() -> list[str]:
    """Names of the world families, sorted."""
    return sorted(FAMILIES)


def is_world_name(name: Any) -> bool:
    """Whether ``name`` has the form of a world name (``family/seed[@difficulty]``, no file suffix).

    Examples:
        >>> from tentarl.sim.worlds import is_world_name
        >>> is_world_name("corridor/3"), is_world_name("maps/m1.yaml"), is_world_name("m1")
        (True, False, False)
    """
    return isinstance(name, str) and not is_yaml_path(name) and _NAME.match(name) is not None


def parse_world_name(name: str) -> WorldName:
    """``"family/seed[@difficulty]"`` -> :class:`WorldName`; ``ValueError`` naming the bad part."""
    m = _NAME.match(name) if isinstance(name, str) else None
    if m is None:
        raise ValueError(f"world {name!r}: expected 'family/seed' or 'family/seed@difficulty', "
                         f"e.g. 'corridor/17@0.5'")
    family, seed_s, diff_s = m.group("family"), m.group("seed"), m.group("difficulty")
    if family not in FAMILIES:
        raise ValueError(f"world {name!r}: unknown family {family!r} (known: {', '.join(list_families())})")
    if not seed_s.isdigit():
        raise ValueError(f"world {name!r}: seed {seed_s!r} is not a non-negative integer")
    difficulty = DEFAULT_DIFFICULTY
    if diff_s is not None:
        try:
            difficulty = float(diff_s)
        except ValueError:
            difficulty = math.nan
        if not 0.0 <= difficulty <= 1.0:
            raise ValueError(f"world {name!r}: difficulty {diff_s!r} is not a number in [0, 1]")
    return WorldName(family, int(seed_s), difficulty)


def world_name(family: str, seed: int, difficulty: float | None = None) -> str:
    """The name of a world (difficulty rounded to 3 decimals; omitted when ``None``).

    Examples:
        >>> from tentarl.sim.worlds import world_name
        >>> world_name("crowd", 5, 0.25), world_name("crowd", 5)
        ('crowd/5@0.25', 'crowd/5')
    """
    name = f"{family}/{int(seed)}" if difficulty is None else f"{family}/{int(seed)}@{round(float(difficulty), 3):g}"
    parse_world_name(name)
    return name


def family_params(family: str, difficulty: float = DEFAULT_DIFFICULTY, **overrides: Any):
    """The parameter dataclass of ``family`` at ``difficulty`` with ``overrides`` applied.

    Examples:
        >>> from tentarl.sim.worlds import family_params
        >>> family_params("corridor", 0.0).width
        (2.6, 3.0)
        >>> family_params("corridor", width=(2.0, 2.0)).width
        (2.0, 2.0)
        >>> family_params("corridor", colour="red")
        Traceback (most recent call last):
        ...
        ValueError: corridor: unknown parameter 'colour' (known: length, oncoming, slow_speed, slow_walkers, speed, width)
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown world family {family!r} (known: {', '.join(list_families())})")
    if isinstance(difficulty, bool) or not isinstance(difficulty, (int, float)) or not 0.0 <= difficulty <= 1.0:
        raise ValueError(f"{family}: difficulty must be a number in [0, 1], got {difficulty!r}")
    cls = FAMILIES[family].params
    known = sorted(f.name for f in dataclasses.fields(cls))
    for k in overrides:
        if k not in known:
            raise ValueError(f"{family}: unknown parameter {k!r} (known: {', '.join(known)})")
    overrides = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return dataclasses.replace(cls.at(float(difficulty)), **overrides)


def generate_world(family: str, *, seed: int, difficulty: float = DEFAULT_DIFFICULTY, name: str | None = None,
                   **overrides: Any) -> MapSpec:
    """A validated world of ``family`` (same arguments, same map).

    A draw that fails validation (e.g. furniture closing a passage) is redrawn with the next
    sub-seed of ``seed`` (up to 25 times, deterministically).

    Raises:
        ValueError: unknown family or parameter, bad seed or difficulty, or no valid draw
            (the last validation error is named).

    Examples:
        >>> from tentarl.sim.worlds import generate_world
        >>> spec = generate_world("rooms", seed=4, difficulty=1.0)
        >>> spec.name, len(spec.start_regions) >= 2
        ('rooms/4@1', True)
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"{family}: seed must be an int >= 0, got {seed!r}")
    params = family_params(family, difficulty, **overrides)
    name = name or world_name(family, seed, difficulty if difficulty != DEFAULT_DIFFICULTY else None)
    error = None
    for attempt in range(_ATTEMPTS):
        rng = random.Random(f"{family}/{seed}/{attempt}")
        try:
            return FAMILIES[family].generate(params, rng, name)
        except ValueError as e:
            error = e
    raise ValueError(f"world {name!r}: no valid draw in {_ATTEMPTS} attempts; last: {error}")


@functools.lru_cache(maxsize=512)
def resolve_world(name: str) -> MapSpec:
    """The world of a name ``family/seed[@difficulty]`` (cached: the same object per name)."""
    w = parse_world_name(name)
    return generate_world(w.family, seed=w.seed, difficulty=w.difficulty, name=name)


def check_train_seed(seed: int) -> int:
    """``seed`` if it is a training seed, else ``ValueError`` (test seeds are for the suites only).

    Examples:
        >>> from tentarl.sim.worlds import check_train_seed
        >>> check_train_seed(1_000_003)
        Traceback (most recent call last):
        ...
        ValueError: seed 1000003 is a test seed (test seeds: 1000000..1999999); training uses 0..999999
    """
    if seed not in TRAIN_SEEDS:
        raise ValueError(f"seed {seed} is a test seed (test seeds: {TEST_SEEDS.start}..{TEST_SEEDS.stop - 1}); "
                         f"training uses {TRAIN_SEEDS.start}..{TRAIN_SEEDS.stop - 1}")
    return seed
