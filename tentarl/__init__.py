"""tentarl: TorchRL navigation among static and moving obstacles from occupancy values of
motion primitives (after Akmandor et al., Tentabot DRL).

The functional core (``tentarl.primitives``, ``tentarl.grid``, ``tentarl.occupancy``) imports
only torch; ``tentarl.make_env`` (the batched MuJoCo environment) is imported on first use.

Examples:
    >>> import tentarl
    >>> isinstance(tentarl.__version__, str)
    True
    >>> env = tentarl.make_env(map="t0s", num_envs=2, seed=0)
    >>> env.batch_size
    torch.Size([2])
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"
__all__ = ["make_env", "__version__"]


def __getattr__(name: str) -> Any:
    if name == "make_env":
        from tentarl.envs import make_env

        return make_env
    raise AttributeError(f"module 'tentarl' has no attribute {name!r}")
