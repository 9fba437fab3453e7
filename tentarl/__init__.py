"""tentarl: TorchRL navigation among static and moving obstacles from occupancy values of
motion primitives (after Akmandor et al., Tentabot DRL).

Examples:
    >>> import tentarl
    >>> isinstance(tentarl.__version__, str)
    True
"""

__version__ = "0.1.0"
