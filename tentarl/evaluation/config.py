"""``tentarl-eval``'s configuration: ``configs/eval/default.yaml`` (hydra) mirrored by :class:`EvalConfig`.

Examples:
    >>> from tentarl.evaluation.config import load_eval_config
    >>> cfg = load_eval_config(["policy=dwa", "maps=[m1,m4]", "episodes=4", "planner.horizon=1.5"])
    >>> cfg.policy, cfg.maps, cfg.episodes, cfg.planner["horizon"]
    ('dwa', ('m1', 'm4'), 4, 1.5)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["EvalConfig", "compose_eval_config", "load_eval_config"]


@dataclass(frozen=True, kw_only=True)
class EvalConfig:
    """One evaluation run (validated).

    Args:
        policy: a checkpoint (run folder or file), ``pretrained:NAME``, or a planner name.
        maps: map names or YAML paths.
        episodes: episodes per map (the parallel worlds of one env).
        seed: base seed (map ``k`` uses ``seed + k``).
        max_steps: episode step limit (``None``: the env config's).
        output_dir: where the table, CSV/JSON and figures go (``None``: ``eval/<policy>-seed<seed>``).
        plots: write the bar chart and the per-map episode plots.
        threads: torch threads (``None``: leave as is).
        env: extra :func:`tentarl.envs.make_env` options.
        planner: the planner's parameters (used when ``policy`` is a planner).
        label: the policy's name in tables, files and charts (``None``: the planner name, the
            recipe name or ``pretrained:NAME``).

    Examples:
        >>> from tentarl.evaluation.config import EvalConfig
        >>> EvalConfig(policy="dwa", maps=["m1"]).maps
        ('m1',)
        >>> EvalConfig(policy="dwa", episodes=0)
        Traceback (most recent call last):
        ...
        ValueError: episodes must be an int >= 1, got 0
    """

    policy: str = "tentabot_heuristic"
    maps: tuple[str, ...] = ("m1", "m2", "m3", "m4", "m5")
    episodes: int = 50
    seed: int = 0
    max_steps: int | None = None
    output_dir: str | None = None
    plots: bool = True
    threads: int | None = 1
    env: Mapping[str, Any] = field(default_factory=dict)
    planner: Mapping[str, Any] = field(default_factory=dict)
    label: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.policy, str) or not self.policy:
            raise ValueError(f"policy must be a non-empty string, got {self.policy!r}")
        maps = (self.maps,) if isinstance(self.maps, str) else tuple(self.maps or ())
        if not maps or any(not isinstance(m, str) or not m for m in maps):
            raise ValueError(f"maps must be a non-empty list of map names or paths, got {self.maps!r}")
        object.__setattr__(self, "maps", maps)
        from tentarl.sim.maps import list_maps

        known = list_maps()
        for m in maps:
            if not m.endswith((".yaml", ".yml")) and m not in known:
                raise ValueError(f"maps: unknown map {m!r}; known: {known}")
        for name, lo in (("episodes", 1), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"{name} must be an int >= {lo}, got {v!r}")
        for name in ("max_steps", "threads"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{name} must be an int >= 1 or null, got {v!r}")
        if self.label is not None and (not isinstance(self.label, str) or not self.label):
            raise ValueError(f"label must be a non-empty string or null, got {self.label!r}")
        if not isinstance(self.plots, bool):
            raise ValueError(f"plots must be true or false, got {self.plots!r}")
        for name in ("env", "planner"):
            if not isinstance(getattr(self, name), Mapping):
                raise ValueError(f"{name} must be a mapping, got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EvalConfig:
        """Validates a resolved mapping (unknown keys fail, naming them)."""
        data = dict(data)
        known = sorted(f.name for f in fields(cls))
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ValueError(f"unknown option(s) {unknown}; known: {known}")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        """A plain, JSON-ready dict."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else
                         dict(v) if isinstance(v, Mapping) else v) for f in fields(self)}


def compose_eval_config(overrides: Sequence[str] = ()):
    """The hydra config (``omegaconf.DictConfig``) of ``tentarl-eval`` for ``overrides``.

    When ``policy`` is a planner and no ``planner=`` override is given, ``planner=<policy>`` is
    added, so that ``planner.<field>=value`` overrides reach that planner's parameters.

    Raises:
        ValueError: for a bad override (unknown key, unknown planner), naming it.

    Examples:
        >>> from tentarl.evaluation.config import compose_eval_config
        >>> compose_eval_config(["policy=teb", "planner.iterations=5"]).planner.iterations
        5
    """
    from tentarl.planners import PLANNERS
    from tentarl.training.config import compose_packaged

    overrides = list(overrides)
    values = dict(o.lstrip("+~").partition("=")[::2] for o in overrides if "=" in o)
    policy = values.get("policy")
    if "planner" in values:
        if values["planner"] not in PLANNERS:
            raise ValueError(f"unknown planner {values['planner']!r}; known: {sorted(PLANNERS)}")
        if policy in PLANNERS and values["planner"] != policy:
            raise ValueError(f"policy={policy} but planner={values['planner']}: give one planner")
    elif policy in PLANNERS:
        overrides = [f"planner={policy}", *overrides]
    return compose_packaged("eval/default", overrides)


def load_eval_config(overrides: Sequence[str] = ()) -> EvalConfig:
    """Composes and validates the ``tentarl-eval`` config for command-line style ``overrides``.

    Examples:
        >>> from tentarl.evaluation.config import load_eval_config
        >>> load_eval_config(["maps=[m9]"])  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: maps: unknown map 'm9'; known: [...]
    """
    from omegaconf import OmegaConf

    data = OmegaConf.to_container(compose_eval_config(overrides), resolve=True)
    return EvalConfig.from_dict(data)
