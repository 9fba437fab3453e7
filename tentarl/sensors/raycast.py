"""Batched ray casting for many worlds of one MuJoCo model (``mj_multiRay``, no OpenGL).

``mj_multiRay(m, d, pnt, vec, geomgroup, flg_static, bodyexclude, geomid, dist, normal, nray,
cutoff)`` casts ``nray`` rays from one point; a miss gives ``dist = -1``. :class:`RayCaster`
makes one such call per world and per sensor, spread over a small thread pool (MuJoCo releases
the GIL). ``mj_multiRay`` uses the ``MjData`` stack for scratch memory, so each extra thread
casts on its own ``MjData`` into which the geom poses are copied first.

The robot's own geoms are excluded by geom group (only the static and pedestrian groups are
cast against), so no ``bodyexclude`` is needed, even for robots of several bodies.

Examples:
    >>> import mujoco, numpy as np
    >>> from tentarl.sensors.raycast import RayCaster, RayBatch
    >>> m = mujoco.MjModel.from_xml_string(
    ...     '<mujoco><worldbody><geom type="box" size="0.1 1 1" pos="2 0 1"/></worldbody></mujoco>')
    >>> d = mujoco.MjData(m); mujoco.mj_forward(m, d)
    >>> batch = RayBatch(origins=np.array([[0.0, 0, 0.5]]), directions=np.array([[[1.0, 0, 0], [-1, 0, 0]]]),
    ...                  cutoff=5.0)
    >>> RayCaster(m, num_threads=1, geomgroup=(0,)).cast(d, [batch])
    >>> batch.dist.round(6).tolist()
    [[1.9, -1.0]]
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RayBatch", "RayCaster"]


@dataclass
class RayBatch:
    """The rays of one sensor in ``N`` worlds, and the buffers the results land in.

    Args:
        origins: ``[N, 3]`` ray origins (world frame).
        directions: ``[N, R, 3]`` unit directions (world frame).
        cutoff: geoms farther than this are ignored (m): the sensor's longest range.

    Attributes:
        dist: ``[N, R]`` hit distance (-1 for no hit), filled by :meth:`RayCaster.cast`.
        geomid: ``[N, R]`` id of the geom hit (-1 for no hit).
    """

    origins: np.ndarray
    directions: np.ndarray
    cutoff: float
    dist: np.ndarray = field(init=False)
    geomid: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.origins = np.ascontiguousarray(self.origins, dtype=np.float64)
        self.directions = np.ascontiguousarray(self.directions, dtype=np.float64)
        if self.origins.ndim != 2 or self.origins.shape[1] != 3:
            raise ValueError(f"origins must have shape [N, 3], got {self.origins.shape}")
        if self.directions.ndim != 3 or self.directions.shape[0] != self.origins.shape[0] or self.directions.shape[2] != 3:
            raise ValueError(f"directions must have shape [N, R, 3] with N = {self.origins.shape[0]}, got {self.directions.shape}")
        n, r = self.directions.shape[:2]
        self.dist = np.empty((n, r), dtype=np.float64)
        self.geomid = np.empty((n, r), dtype=np.int32)
        self._flat = self.directions.reshape(n, r * 3)


class RayCaster:
    """Casts :class:`RayBatch` es of many worlds, one ``mj_multiRay`` per world and batch.

    Args:
        model: the ``MjModel``.
        num_threads: threads to spread the worlds over (1 = the calling thread only).
        geomgroup: geom groups the rays can hit.

    Examples:
        >>> import mujoco
        >>> from tentarl.sensors.raycast import RayCaster
        >>> m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1"/></worldbody></mujoco>')
        >>> RayCaster(m, num_threads=2).num_threads
        2
    """

    def __init__(self, model, *, num_threads: int = 2, geomgroup: Sequence[int] = (0, 1)) -> None:
        import mujoco

        if not isinstance(num_threads, int) or num_threads < 1:
            raise ValueError(f"num_threads must be a positive int, got {num_threads!r}")
        bad = [g for g in geomgroup if not (0 <= int(g) < 6)]
        if bad:
            raise ValueError(f"geomgroup entries must lie in 0..5, got {bad}")
        self.model = model
        self.num_threads = num_threads
        self.geomgroup = np.zeros(6, dtype=np.uint8)
        self.geomgroup[list(geomgroup)] = 1
        self._scratch = [mujoco.MjData(model) for _ in range(num_threads - 1)]
        self._pool = ThreadPoolExecutor(max_workers=num_threads - 1) if num_threads > 1 else None
        self._ray = mujoco.mj_multiRay

    def _run(self, data, batches: Sequence[RayBatch], worlds: range) -> None:
        ray, m, group = self._ray, self.model, self.geomgroup
        for b in batches:
            nray = b.dist.shape[1]
            for i in worlds:
                ray(m, data, b.origins[i], b._flat[i], group, 1, -1, b.geomid[i], b.dist[i], None, nray, b.cutoff)

    def _run_scratch(self, k: int, data, batches: Sequence[RayBatch], worlds: range) -> None:
        scratch = self._scratch[k]
        np.copyto(scratch.geom_xpos, data.geom_xpos)
        np.copyto(scratch.geom_xmat, data.geom_xmat)
        self._run(scratch, batches, worlds)

    def cast(self, data, batches: Sequence[RayBatch]) -> None:
        """Casts every batch in every world against the geom poses of ``data`` (in place).

        ``data`` must hold current geom poses (after ``mj_kinematics`` or a step).
        """
        if not batches:
            return
        n = batches[0].origins.shape[0]
        if any(b.origins.shape[0] != n for b in batches):
            raise ValueError("all ray batches must cover the same number of worlds")
        t = min(self.num_threads, n)
        if t <= 1 or self._pool is None:
            self._run(data, batches, range(n))
            return
        bounds = np.linspace(0, n, t + 1).round().astype(int)
        futures = [
            self._pool.submit(self._run_scratch, k - 1, data, batches, range(bounds[k], bounds[k + 1]))
            for k in range(1, t)
        ]
        self._run(data, batches, range(bounds[0], bounds[1]))
        for f in futures:
            f.result()

    def close(self) -> None:
        """Shuts the thread pool down."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
