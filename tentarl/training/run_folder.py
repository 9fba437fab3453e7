"""The run folder's files, and setting a previous run aside instead of overwriting it.

A run folder holds what :class:`~tentarl.training.PPOTrainer` writes: ``checkpoint.pt``,
``config.yaml``, ``log.csv``, the torchrl logger's folder and, when a run ends (finished,
stopped or out of time), ``summary.json`` (:data:`RUN_OUTPUTS`). Starting
over in a used folder (``resume=false``) moves those into ``previous/<UTC time>/`` first, so
that nothing a user trained is lost and the new ``log.csv`` holds only the new run.
"""

from __future__ import annotations

import os
import time

from tentarl.training.checkpoint import CHECKPOINT_NAME

__all__ = ["CONFIG_NAME", "LOG_NAME", "SUMMARY_NAME", "LOGGER_FOLDERS", "RUN_OUTPUTS", "set_aside_previous_run"]

#: The resolved config of the run (YAML).
CONFIG_NAME = "config.yaml"
#: The scalars of every logged iteration (CSV).
LOG_NAME = "log.csv"
#: What :meth:`~tentarl.training.PPOTrainer.run` returned when the run last ended (JSON).
SUMMARY_NAME = "summary.json"
#: The folder each ``logger=`` option writes into (``none`` writes none).
LOGGER_FOLDERS: dict[str, str] = {"tensorboard": "tensorboard", "csv": "csv", "wandb": "wandb", "mlflow": "mlruns"}
#: What a training run writes into its folder (files and the loggers' folders).
RUN_OUTPUTS: tuple[str, ...] = (CHECKPOINT_NAME, CONFIG_NAME, LOG_NAME, SUMMARY_NAME, *LOGGER_FOLDERS.values())


def set_aside_previous_run(folder: str | os.PathLike) -> str | None:
    """Moves a previous run's :data:`RUN_OUTPUTS` into ``<folder>/previous/<UTC time>/``.

    Returns:
        The folder they went to, or ``None`` when ``folder`` holds none of them.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.training.run_folder import set_aside_previous_run
        >>> run = tempfile.mkdtemp()
        >>> open(os.path.join(run, "log.csv"), "w").close()
        >>> moved = set_aside_previous_run(run)
        >>> sorted(os.listdir(moved)), os.listdir(run)
        (['log.csv'], ['previous'])
        >>> set_aside_previous_run(run) is None
        True
    """
    folder = os.fspath(folder)
    present = [name for name in RUN_OUTPUTS if os.path.lexists(os.path.join(folder, name))]
    if not present:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    target = os.path.join(folder, "previous", stamp)
    n = 1
    while os.path.lexists(target):
        n += 1
        target = os.path.join(folder, "previous", f"{stamp}-{n}")
    os.makedirs(target)
    for name in present:
        os.replace(os.path.join(folder, name), os.path.join(target, name))
    return target
