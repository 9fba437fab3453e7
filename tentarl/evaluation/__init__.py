"""Evaluation: batched episodes of a policy or planner on maps, metrics, tables and figures.

* :mod:`tentarl.evaluation.metrics`: pure functions of episode logs (rates with Wilson
  intervals, time to goal, path length, SPL, pedestrian distances);
* :mod:`tentarl.evaluation.policies`: ``policy=`` strings -> planners or checkpoints;
* :mod:`tentarl.evaluation.runner`: the episodes of one map as the parallel worlds of one env;
* :mod:`tentarl.evaluation.oracle`: an upper bound on success from the walkers' known future
  (``policy=oracle``);
* :mod:`tentarl.evaluation.report`: text/Markdown tables, CSV/JSON, bar chart, episode plots;
* :mod:`tentarl.evaluation.cli`: the ``tentarl-eval`` console script (:func:`~tentarl.evaluation.cli.evaluate`).

Examples:
    >>> from tentarl.evaluation import EpisodeLog, summarize, wilson_interval
    >>> [round(x, 3) for x in wilson_interval(9, 10)]
    [0.596, 0.982]
"""

from tentarl.evaluation.config import EvalConfig, load_eval_config
from tentarl.evaluation.metrics import PERSONAL_SPACE, EpisodeLog, rate, spl, summarize, time_in_band, wilson_interval
from tentarl.evaluation.policies import CheckpointError, PolicySource, list_pretrained, load_eval_checkpoint, resolve_policy
from tentarl.evaluation.runner import evaluate_maps, run_episodes, run_episodes_together

__all__ = [
    "EvalConfig",
    "load_eval_config",
    "EpisodeLog",
    "PERSONAL_SPACE",
    "rate",
    "spl",
    "summarize",
    "time_in_band",
    "wilson_interval",
    "CheckpointError",
    "PolicySource",
    "list_pretrained",
    "load_eval_checkpoint",
    "resolve_policy",
    "evaluate_maps",
    "run_episodes",
    "run_episodes_together",
]
