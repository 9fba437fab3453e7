"""Run logs: the wide ``log.csv`` (always), one of torchrl's loggers, and a tqdm progress bar.

``logger=`` picks the torchrl logger (:mod:`torchrl.record.loggers`) that receives every
numeric column of ``log.csv`` as a scalar (step: the frames collected) and the resolved config
as hyper-parameters:

=============== ==================================== ===================================
``logger=``     torchrl class                        where it writes
=============== ==================================== ===================================
``tensorboard`` ``TensorboardLogger`` (the default)  ``<run>/tensorboard/<exp_name>/``
``csv``         ``CSVLogger``                        ``<run>/csv/<exp_name>/scalars/``
``wandb``       ``WandbLogger``                      ``<run>/wandb/`` (offline unless
                                                     ``WANDB_MODE=online``)
``mlflow``      ``MLFlowLogger``                     ``<run>/mlruns`` (a local file store
                                                     unless ``MLFLOW_TRACKING_URI`` is set)
``none``        --                                   ``log.csv`` only
=============== ==================================== ===================================

``log.csv`` (one row per logged iteration, the columns the plots read) is written whatever the
logger. A logger whose package is missing raises :class:`LoggerUnavailableError` naming the
package and the extra that installs it.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import math
import os
import sys
from collections.abc import Mapping
from typing import Any, TextIO

from tentarl.files import atomic_write
from tentarl.training.run_folder import LOG_NAME, LOGGER_FOLDERS

__all__ = ["RunLogger", "ProgressBar", "LOGGERS", "LoggerUnavailableError", "check_logger", "make_torchrl_logger"]

#: ``logger=`` values and the package each needs (with the extra that installs it)
LOGGERS: dict[str, tuple[str, str] | None] = {
    "tensorboard": ("tensorboard", "tensorboard"),
    "csv": None,
    "wandb": ("wandb", "wandb"),
    "mlflow": ("mlflow", "mlflow"),
    "none": None,
}


class LoggerUnavailableError(ValueError):
    """``logger=`` names an unknown logger, or one whose package is not installed."""


def check_logger(name: str) -> str:
    """Checks a ``logger=`` value: known, and its package importable; returns it.

    Raises:
        LoggerUnavailableError: for an unknown name (listing the known ones) or a missing
            package (naming it and the ``pip install`` that adds it).

    Examples:
        >>> from tentarl.training.logging import check_logger
        >>> check_logger("csv")
        'csv'
        >>> check_logger("neptune")
        Traceback (most recent call last):
        ...
        tentarl.training.logging.LoggerUnavailableError: logger: unknown 'neptune'; known: ['csv', 'mlflow', 'none', 'tensorboard', 'wandb']
    """
    if name not in LOGGERS:
        raise LoggerUnavailableError(f"logger: unknown {name!r}; known: {sorted(LOGGERS)}")
    need = LOGGERS[name]
    if need is not None and importlib.util.find_spec(need[0]) is None:
        package, extra = need
        raise LoggerUnavailableError(
            f"logger={name} needs the {package!r} package, which is not installed "
            f"(pip install 'tentarl[{extra}]'" + (", or pick logger=csv)" if extra != "tensorboard" else ")")
        )
    return name


def make_torchrl_logger(name: str, folder: str | os.PathLike, *, exp_name: str):
    """The torchrl logger ``name`` writing under ``folder`` (``None`` for ``"none"``).

    Offline by default: wandb runs in offline mode unless the ``WANDB_MODE`` environment
    variable says otherwise; MLflow writes a file store in ``<folder>/mlruns`` unless
    ``MLFLOW_TRACKING_URI`` is set.

    Examples:
        >>> import tempfile
        >>> from tentarl.training.logging import make_torchrl_logger
        >>> type(make_torchrl_logger("csv", tempfile.mkdtemp(), exp_name="demo")).__name__
        'CSVLogger'
    """
    check_logger(name)
    folder = os.path.abspath(os.fspath(folder))
    if name == "none":
        return None
    if name == "tensorboard":
        from torchrl.record.loggers import TensorboardLogger

        return TensorboardLogger(exp_name, log_dir=os.path.join(folder, LOGGER_FOLDERS["tensorboard"]))
    if name == "csv":
        from torchrl.record.loggers import CSVLogger

        return CSVLogger(exp_name, log_dir=os.path.join(folder, LOGGER_FOLDERS["csv"]))
    if name == "wandb":
        from torchrl.record.loggers import WandbLogger

        save_dir = os.path.join(folder, LOGGER_FOLDERS["wandb"])
        os.makedirs(save_dir, exist_ok=True)
        offline = os.environ.get("WANDB_MODE", "offline") != "online"
        return WandbLogger(exp_name, offline=offline, save_dir=save_dir, project="tentarl")
    from torchrl.record.loggers import MLFlowLogger

    uri = os.environ.get("MLFLOW_TRACKING_URI")
    if not uri:
        # MLflow 3 refuses its file store unless asked for it; a local file store is the
        # offline mode (no server, no database package).
        os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
        uri = "file://" + os.path.join(folder, LOGGER_FOLDERS["mlflow"])
    return MLFlowLogger(exp_name, tracking_uri=uri)


def _finite_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


class RunLogger:
    """Appends one row of scalars per call to ``<folder>/log.csv`` and to a torchrl logger.

    The CSV header is fixed by the first row written to a new file; later rows with new keys
    are widened by rewriting the file. Reopening an existing folder appends (resume).

    Args:
        folder: the run folder.
        logger: a ``logger=`` value (see the module docstring); ``"none"`` writes ``log.csv`` only.
        exp_name: the experiment name the torchrl logger files the run under.
        step_key: the column used as the step of every scalar.

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.training import RunLogger
        >>> d = tempfile.mkdtemp()
        >>> log = RunLogger(d, logger="csv", exp_name="demo")
        >>> log.log({"frames": 10, "loss": 0.5}); log.log({"frames": 20, "loss": 0.25}); log.close()
        >>> pathlib.Path(d, "log.csv").read_text().splitlines()
        ['frames,loss', '10,0.5', '20,0.25']
        >>> pathlib.Path(d, "csv", "demo", "scalars", "loss.csv").read_text().splitlines()
        ['10,0.5', '20,0.25']
    """

    def __init__(self, folder: str | os.PathLike, *, logger: str = "tensorboard", exp_name: str = "run",
                 step_key: str = "frames") -> None:
        self.folder = os.fspath(folder)
        os.makedirs(self.folder, exist_ok=True)
        self.path = os.path.join(self.folder, LOG_NAME)
        self.step_key = step_key
        self.logger_name = check_logger(logger)
        self._fields: list[str] | None = None
        if os.path.exists(self.path):
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), None)
            self._fields = header or None
        self.backend = make_torchrl_logger(logger, self.folder, exp_name=exp_name)

    def log_hparams(self, config: Mapping[str, Any]) -> None:
        """Hands the (nested) run config to the torchrl logger as hyper-parameters."""
        if self.backend is None:
            return
        flat: dict[str, Any] = {}

        def walk(prefix: str, node: Any) -> None:
            if isinstance(node, Mapping):
                for k, v in node.items():
                    walk(f"{prefix}.{k}" if prefix else str(k), v)
            else:
                flat[prefix] = node if isinstance(node, (int, float, str, bool)) else str(node)

        walk("", config)
        self.backend.log_hparams(flat)

    def log(self, row: Mapping[str, Any]) -> None:
        """Writes one row (numbers or strings); the finite numbers go to the torchrl logger too."""
        row = dict(row)
        if self._fields is None:
            self._fields = list(row)
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(self._fields)
        elif any(k not in self._fields for k in row):
            self._widen([k for k in row if k not in self._fields])
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self._fields).writerow({k: row.get(k, "") for k in self._fields})
        if self.backend is not None:
            step = int(row.get(self.step_key, 0))
            for k, v in row.items():
                if k != self.step_key and _finite_number(v):
                    self.backend.log_scalar(k, float(v), step=step)

    def _widen(self, new: list[str]) -> None:
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))
        self._fields = [*self._fields, *new]
        text = io.StringIO(newline="")
        w = csv.DictWriter(text, fieldnames=self._fields)
        w.writeheader()
        w.writerows(rows)
        atomic_write(self.path, lambda f: f.write(text.getvalue().encode()))

    def close(self) -> None:
        """Flushes and closes the torchrl logger (TensorBoard writer, wandb or MLflow run)."""
        backend, self.backend = self.backend, None
        if backend is None:
            return
        if self.logger_name == "tensorboard":
            backend.experiment.close()
        elif self.logger_name == "wandb":
            backend.experiment.finish()
        elif self.logger_name == "mlflow":
            import mlflow

            mlflow.end_run()


class ProgressBar:
    """Frames done / total with the success rate, on a tqdm bar (stderr by default).

    Examples:
        >>> import io
        >>> from tentarl.training import ProgressBar
        >>> out = io.StringIO()
        >>> bar = ProgressBar(1000, stream=out)
        >>> bar.update(500, success=0.5); bar.close()
        >>> "500/1000" in out.getvalue() and "success=0.50" in out.getvalue()
        True
    """

    def __init__(self, total: int, *, initial: int = 0, stream: TextIO | None = None, enabled: bool = True) -> None:
        from tqdm import tqdm

        self.total = int(total)
        self.done = int(initial)
        self._tqdm = tqdm(total=self.total, initial=self.done, unit="frame", unit_scale=False,
                          file=stream if stream is not None else sys.stderr, dynamic_ncols=True,
                          disable=not enabled)

    def update(self, frames: int, **info: float) -> None:
        """Sets the frames done to ``frames`` and shows ``info`` (e.g. ``success=0.9``)."""
        frames = int(frames)
        self._tqdm.set_postfix({k: f"{v:.2f}" for k, v in info.items()}, refresh=False)
        self._tqdm.update(frames - self.done)
        self.done = frames

    def close(self) -> None:
        """Ends the bar."""
        self._tqdm.close()
