"""Run logs: CSV (always), TensorBoard (when the ``tensorboard`` package is installed), and a
progress bar on stderr (``tqdm`` when installed, else a one-line bar of our own)."""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from collections.abc import Mapping
from typing import Any, TextIO

__all__ = ["RunLogger", "ProgressBar", "tensorboard_available"]


def tensorboard_available() -> bool:
    """Whether ``torch.utils.tensorboard`` can be used (needs the ``tensorboard`` package)."""
    try:
        import torch.utils.tensorboard  # noqa: F401
    except Exception:
        return False
    return True


class RunLogger:
    """Appends one row of scalars per call to ``<folder>/log.csv`` (and TensorBoard events).

    The CSV header is fixed by the first row written to a new file; later rows with new keys
    are widened by rewriting the file. Reopening an existing folder appends (resume).

    Examples:
        >>> import tempfile, pathlib
        >>> from tentarl.training import RunLogger
        >>> d = tempfile.mkdtemp()
        >>> log = RunLogger(d, tensorboard=False)
        >>> log.log({"frames": 10, "loss": 0.5}); log.log({"frames": 20, "loss": 0.25}); log.close()
        >>> pathlib.Path(d, "log.csv").read_text().splitlines()
        ['frames,loss', '10,0.5', '20,0.25']
    """

    def __init__(self, folder: str | os.PathLike, *, tensorboard: bool | None = None, step_key: str = "frames") -> None:
        self.folder = os.fspath(folder)
        os.makedirs(self.folder, exist_ok=True)
        self.path = os.path.join(self.folder, "log.csv")
        self.step_key = step_key
        self._fields: list[str] | None = None
        if os.path.exists(self.path):
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), None)
            self._fields = header or None
        use_tb = tensorboard_available() if tensorboard is None else tensorboard
        self.tensorboard = False
        self._tb = None
        if use_tb:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self._tb = SummaryWriter(os.path.join(self.folder, "tensorboard"))
                self.tensorboard = True
            except Exception:
                self._tb = None

    def log(self, row: Mapping[str, Any]) -> None:
        """Writes one row (numbers or strings)."""
        row = dict(row)
        if self._fields is None:
            self._fields = list(row)
            with open(self.path, "w", newline="") as f:
                csv.writer(f).writerow(self._fields)
        elif any(k not in self._fields for k in row):
            self._widen([k for k in row if k not in self._fields])
        with open(self.path, "a", newline="") as f:
            csv.DictWriter(f, fieldnames=self._fields).writerow({k: row.get(k, "") for k in self._fields})
        if self._tb is not None:
            step = int(row.get(self.step_key, 0))
            for k, v in row.items():
                if k != self.step_key and isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                    self._tb.add_scalar(k, v, step)

    def _widen(self, new: list[str]) -> None:
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))
        self._fields = [*self._fields, *new]
        tmp = self.path + ".tmp"
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self._fields)
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, self.path)

    def close(self) -> None:
        """Flushes TensorBoard."""
        if self._tb is not None:
            self._tb.close()


class ProgressBar:
    """Frames done / total, success rate, frames/s and time left, redrawn in place on stderr.

    Examples:
        >>> import io
        >>> from tentarl.training import ProgressBar
        >>> out = io.StringIO()
        >>> bar = ProgressBar(1000, stream=out, use_tqdm=False)
        >>> bar.update(500, success=0.5)
        >>> "500/1000" in out.getvalue() and "success 0.50" in out.getvalue()
        True
    """

    def __init__(self, total: int, *, initial: int = 0, stream: TextIO | None = None,
                 use_tqdm: bool | None = None, enabled: bool = True) -> None:
        self.total = int(total)
        self.done = int(initial)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self._start = time.monotonic()
        self._start_frames = self.done
        self._tqdm = None
        if enabled and use_tqdm is not False:
            try:
                from tqdm import tqdm

                self._tqdm = tqdm(total=self.total, initial=self.done, unit="frame", file=self.stream,
                                  dynamic_ncols=True)
            except ImportError:
                self._tqdm = None

    def update(self, frames: int, **info: float) -> None:
        """Sets the frames done to ``frames`` and shows ``info`` (e.g. ``success=0.9``)."""
        frames = int(frames)
        if not self.enabled:
            self.done = frames
            return
        if self._tqdm is not None:
            self._tqdm.update(frames - self.done)
            self._tqdm.set_postfix({k: f"{v:.2f}" for k, v in info.items()}, refresh=False)
            self.done = frames
            return
        self.done = frames
        elapsed = max(time.monotonic() - self._start, 1e-9)
        fps = (frames - self._start_frames) / elapsed
        left = (self.total - frames) / fps if fps > 0 else float("inf")
        frac = min(frames / max(self.total, 1), 1.0)
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        extra = " ".join(f"{k} {v:.2f}" for k, v in info.items())
        eta = time.strftime("%H:%M:%S", time.gmtime(left)) if math.isfinite(left) else "--:--:--"
        self.stream.write(f"\r[{bar}] {frames}/{self.total} frames  {fps:,.0f} f/s  {extra}  left {eta}")
        self.stream.flush()

    def close(self) -> None:
        """Ends the bar's line."""
        if self._tqdm is not None:
            self._tqdm.close()
        elif self.enabled:
            self.stream.write("\n")
            self.stream.flush()
