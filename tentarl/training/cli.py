"""Console entry points ``tentarl-train`` and ``tentarl-export`` (``@hydra.main`` apps).

::

    tentarl-train recipe=tentabot_1dcnn_fc ppo=fast ppo.num_envs=64 total_frames=200000 seed=1
    tentarl-train -m seed=0,1,2 recipe=laser_fc ppo=fast     # a sweep: one run folder per seed
    tentarl-train recipe=laser_fc --cfg job                  # the resolved config
    tentarl-export runs/tentabot_fc-fast-seed0               # -> runs/tentabot_fc-fast-seed0/export/
    tentarl-export pretrained:tentabot_fc                    # -> ./export/tentabot_fc/

The configs are read from the installed package (``pkg://tentarl.configs``), so this works
after a regular ``pip install``; bad input exits with code 2 and a message naming it. Ctrl-C
or SIGTERM stops a training run after writing its checkpoint (exit code 130 or 143); the same
command resumes it.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from tentarl.files import json_safe

__all__ = ["train", "export"]


def _train_task(cfg: Any) -> dict[str, Any]:
    from tentarl.training.logging import check_logger
    from tentarl.training.ppo import TrainingInterrupted
    from tentarl.training.ppo import train as run

    check_logger(cfg.logger)  # a LoggerUnavailableError (ValueError) exits 2
    # Ctrl-C or SIGTERM (a cluster's preemption notice, `kill`) ends the run after the iteration
    # in progress, with its checkpoint; a second Ctrl-C at once, with the last iteration's. The
    # exit code is then 128 + the signal's number (130, 143), and the same command resumes.
    stop = threading.Event()
    received: list[int] = []

    def on_signal(signum: int, frame: Any) -> None:
        if received and signum == signal.SIGINT:
            raise KeyboardInterrupt
        received.append(signum)
        stop.set()
        print(f"tentarl-train: {signal.Signals(signum).name}: stopping after this iteration"
              " (Ctrl-C again: now)", file=sys.stderr)

    handled = (signal.SIGINT, signal.SIGTERM)
    main_thread = threading.current_thread() is threading.main_thread()  # signal.signal's condition
    previous = {s: signal.signal(s, on_signal) for s in handled} if main_thread else {}

    def stopped(how: str, frames: int, output_dir: str, signum: int) -> SystemExit:
        print(f"tentarl-train: {how} at {frames:,} frames; checkpoint in {output_dir!r}; the same "
              "command resumes it", file=sys.stderr)
        return SystemExit(128 + signum)

    try:
        summary = run(cfg, stop=stop)
    except TrainingInterrupted as err:
        raise stopped("interrupted", err.frames, err.output_dir, signal.SIGINT) from None
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if summary["stopped"]:
        signum = received[0]
        raise stopped(f"stopped by {signal.Signals(signum).name}", summary["frames"], summary["output_dir"], signum)
    # the run folder's summary.json less the last logged row, as strict JSON like the file
    print(json.dumps(json_safe({k: v for k, v in summary.items() if k != "last"}), default=str, allow_nan=False))
    return summary


def train(argv: Sequence[str] | None = None) -> dict[str, Any] | None:
    """``tentarl-train``: hydra composes :class:`~tentarl.training.TrainConfig` from ``argv``, then trains.

    Bad overrides (unknown recipe or key, wrong type, negative frames, a network that cannot
    take the observation, ...) stop with exit code 2 and a message naming the offending value.

    Returns:
        The run's summary (of the last run of a ``-m`` sweep); ``None`` for ``--help`` / ``--cfg``.

    Examples:
        >>> from tentarl.training.cli import train
        >>> train(["recipe=no_such_recipe"])
        Traceback (most recent call last):
        ...
        SystemExit: 2
    """
    from tentarl.cli import run_app

    return run_app(_train_task, prog="tentarl-train", config_name="train", argv=argv)


def _export_task(cfg: Any) -> dict[str, str]:
    from tentarl.export import export_policy

    try:
        written = export_policy(cfg.policy, output_dir=cfg.output_dir, onnx=cfg.onnx)
    except FileNotFoundError as err:
        raise ValueError(str(err)) from None
    for k, v in written.items():
        print(f"{k}: {v}")
    return written


def export(argv: Sequence[str] | None = None) -> dict[str, str] | None:
    """``tentarl-export POLICY [output_dir=PATH] [onnx=true|false]``: TorchScript (+ ONNX).

    ``POLICY`` (or ``policy=``) is a run folder, a checkpoint file or ``pretrained:NAME``; see
    :class:`tentarl.export.ExportConfig`.

    Examples:
        >>> from tentarl.training.cli import export
        >>> export(["/no/such/run"])
        Traceback (most recent call last):
        ...
        SystemExit: 2
    """
    from tentarl.cli import run_app

    return run_app(_export_task, prog="tentarl-export", config_name="export", argv=argv, positional="policy")


def train_main() -> int:
    """Console script ``tentarl-train``: runs :func:`train` and exits 0 on success."""
    train()
    return 0


def export_main() -> int:
    """Console script ``tentarl-export``: runs :func:`export` and exits 0 on success."""
    export()
    return 0
