"""Writing result files safely: a file is replaced whole or not at all, and JSON is strict.

:func:`atomic_write` writes into a temporary file in the target's folder, flushes it to disk
and moves it over the target with ``os.replace``, so a reader (or a run killed half-way) never
sees a half-written file. :func:`json_safe` turns NaN and infinities into ``null``, which
Python's ``json`` would otherwise write as the non-standard ``NaN``. Checkpoints, training
summaries and evaluation results are written through them.

Examples:
    >>> import json, os, tempfile
    >>> from tentarl.files import atomic_write_json
    >>> path = atomic_write_json({"success": float("nan"), "frames": 3}, os.path.join(tempfile.mkdtemp(), "s.json"))
    >>> json.loads(open(path).read())
    {'success': None, 'frames': 3}
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "atomic_write_json", "atomic_write_text", "json_safe"]


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], None]) -> Path:
    """Calls ``write`` on a temporary binary file beside ``path``, then moves it to ``path``.

    The file gets the permissions a plain ``open`` would give (``0666`` less the umask, not
    ``mkstemp``'s ``0600``). When ``write`` raises, ``path`` is left as it was.

    Args:
        path: the file to (re)place; its folder is created.
        write: writes the content into the open file it is given.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Examples:
        >>> import contextlib, os, tempfile
        >>> from tentarl.files import atomic_write
        >>> p = os.path.join(tempfile.mkdtemp(), "a.txt")
        >>> _ = atomic_write(p, lambda f: f.write(b"first"))
        >>> def broken(f):
        ...     f.write(b"half")
        ...     raise RuntimeError("disk full")
        >>> with contextlib.suppress(RuntimeError):
        ...     atomic_write(p, broken)
        >>> open(p).read(), sorted(os.listdir(os.path.dirname(p)))
        ('first', ['a.txt'])
    """
    path = Path(path)
    folder = path.absolute().parent
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}-", suffix=".tmp", dir=folder)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path


def atomic_write_text(text: str, path: str | os.PathLike) -> Path:
    """Writes ``text`` (UTF-8) to ``path`` with :func:`atomic_write`: the whole text or the old file.

    Examples:
        >>> import os, tempfile
        >>> from tentarl.files import atomic_write_text
        >>> atomic_write_text("| a |\\n", os.path.join(tempfile.mkdtemp(), "t.md")).read_text()
        '| a |\\n'
    """
    data = text.encode("utf-8")
    return atomic_write(path, lambda f: f.write(data))


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, inf) replaced by ``None``, tuples as lists.

    Examples:
        >>> from tentarl.files import json_safe
        >>> json_safe({"a": [1.0, float("inf")], "b": (float("nan"), "x")})
        {'a': [1.0, None], 'b': [None, 'x']}
    """
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def atomic_write_json(data: Any, path: str | os.PathLike, *, indent: int = 1) -> Path:
    """Writes ``data`` as strict JSON (see :func:`json_safe`) to ``path`` with :func:`atomic_write`.

    Values JSON has no type for (paths, numpy scalars...) are written as their ``str``.

    Examples:
        >>> import os, tempfile
        >>> from pathlib import Path
        >>> from tentarl.files import atomic_write_json
        >>> p = atomic_write_json({"dir": Path("/tmp/run")}, os.path.join(tempfile.mkdtemp(), "x.json"), indent=0)
        >>> p.read_text()
        '{\\n"dir": "/tmp/run"\\n}'
    """
    text = json.dumps(json_safe(data), indent=indent, default=str, allow_nan=False)
    return atomic_write(path, lambda f: f.write(text.encode()))
