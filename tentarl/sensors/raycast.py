"""Batched ray casting for many worlds of one MuJoCo model (``mj_multiRay``, no OpenGL).

``mj_multiRay(m, d, pnt, vec, geomgroup, flg_static, bodyexclude, geomid, dist, normal, nray,
cutoff)`` casts ``nray`` rays from one point; a miss gives ``dist = -1``. :class:`RayCaster`
makes one such call per world and per sensor, in a small per-world *ray scene* (the world's
static geometry and its pedestrians; the robot is not in it, so no ``bodyexclude`` is needed),
spread over a small thread pool (MuJoCo releases the GIL).

Examples:
    >>> import mujoco, numpy as np
    >>> from tentarl.sensors.raycast import RayCaster, RayBatch
    >>> m = mujoco.MjModel.from_xml_string(
    ...     '<mujoco><worldbody><geom type="box" size="0.1 1 1" pos="2 0 1"/></worldbody></mujoco>')
    >>> d = mujoco.MjData(m); mujoco.mj_forward(m, d)
    >>> batch = RayBatch(origins=np.array([[0.0, 0, 0.5]]), directions=np.array([[[1.0, 0, 0], [-1, 0, 0]]]),
    ...                  cutoff=5.0)
    >>> RayCaster([(m, d)], num_threads=1, geomgroup=(0,)).cast([batch])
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
    """Casts :class:`RayBatch` es in many worlds, one ``mj_multiRay`` per world and batch.

    Each world has its own small *ray scene* (``MjModel`` + ``MjData``: the static geometry of
    its map and mocap pedestrian bodies, see :func:`tentarl.sim.mjcf.build_ray_scene`).
    ``mj_multiRay``'s cost grows with the number of geoms in the model, whatever the cut-off
    (measured: 360 rays cost 78 us in a one-world model of 55 geoms, 2.3 ms in a 64-world model
    of 3,457 geoms), so rays are not cast in the batched physics model. Worlds are spread over
    a thread pool; every world owns its ``MjData``, so threads share nothing.

    Args:
        scenes: ``[(model, data)]``, one per world (models may be shared, data may not).
        num_threads: threads to spread the worlds over (1 = the calling thread only).
        geomgroup: geom groups the rays can hit.

    Examples:
        >>> import mujoco
        >>> from tentarl.sensors.raycast import RayCaster
        >>> m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1"/></worldbody></mujoco>')
        >>> RayCaster([(m, mujoco.MjData(m))], num_threads=2).num_threads
        2
    """

    def __init__(self, scenes, *, num_threads: int = 2, geomgroup: Sequence[int] = (0, 1)) -> None:
        import mujoco

        if not isinstance(num_threads, int) or num_threads < 1:
            raise ValueError(f"num_threads must be a positive int, got {num_threads!r}")
        bad = [g for g in geomgroup if not (0 <= int(g) < 6)]
        if bad:
            raise ValueError(f"geomgroup entries must lie in 0..5, got {bad}")
        self.scenes = list(scenes)
        if not self.scenes:
            raise ValueError("scenes: at least one (model, data) pair is needed")
        datas = [id(d) for _, d in self.scenes]
        if len(set(datas)) != len(datas):
            raise ValueError("scenes: every world needs its own MjData")
        self.num_threads = num_threads
        self.geomgroup = np.zeros(6, dtype=np.uint8)
        self.geomgroup[list(geomgroup)] = 1
        self._nmocap = [m.nmocap for m, _ in self.scenes]
        self._kin = mujoco.mj_kinematics
        for m, d in self.scenes:
            mujoco.mj_kinematics(m, d)  # static geom poses
        self._pool = ThreadPoolExecutor(max_workers=num_threads - 1) if num_threads > 1 else None
        self._ray = mujoco.mj_multiRay

    @property
    def num_worlds(self) -> int:
        """``N``."""
        return len(self.scenes)

    def _run(self, batches: Sequence[RayBatch], worlds: Sequence[int]) -> None:
        ray, group = self._ray, self.geomgroup
        for i in worlds:
            m, d = self.scenes[i]
            for b in batches:
                ray(m, d, b.origins[i], b._flat[i], group, 1, -1, b.geomid[i], b.dist[i], None,
                    b.dist.shape[1], b.cutoff)

    def move_mocap(self, mocap_pos: np.ndarray, mocap_quat: np.ndarray | None = None) -> None:
        """Moves each scene's mocap bodies (pedestrians) and updates its geom poses.

        Runs in the calling thread before any ray is cast: ``mj_kinematics`` of a ray scene
        takes about a microsecond, and running it here keeps the pool threads from handing the
        GIL back and forth for it.

        Args:
            mocap_pos: ``[N, M, 3]`` positions (world ``i`` uses its first ``nmocap`` rows).
            mocap_quat: ``[N, M, 4]`` orientations, or ``None`` to keep them.
        """
        kin = self._kin
        for i, (m, d) in enumerate(self.scenes):
            k = self._nmocap[i]
            if k:
                d.mocap_pos[:] = mocap_pos[i, :k]
                if mocap_quat is not None:
                    d.mocap_quat[:] = mocap_quat[i, :k]
                kin(m, d)

    def cast(self, batches: Sequence[RayBatch], *, worlds: Sequence[int] | None = None) -> None:
        """Casts every batch in every world (results land in the batches' buffers).

        Args:
            batches: ray batches (origins and directions in each scene's own frame).
            worlds: cast only in these worlds (the other rows of the buffers read as misses:
                ``dist = -1``, ``geomid = -1``); ``None``: all.
        """
        if not batches:
            return
        n = self.num_worlds
        if any(b.origins.shape[0] != n for b in batches):
            raise ValueError(f"every ray batch must cover the {n} worlds of the caster")
        if worlds is None:
            todo = list(range(n))
        else:
            todo = [int(i) for i in worlds]
            for b in batches:
                b.dist.fill(-1.0)
                b.geomid.fill(-1)
        t = min(self.num_threads, len(todo))
        if t <= 1 or self._pool is None:
            self._run(batches, todo)
            return
        bounds = np.linspace(0, len(todo), t + 1).round().astype(int)
        futures = [
            self._pool.submit(self._run, batches, todo[bounds[k] : bounds[k + 1]]) for k in range(1, t)
        ]
        self._run(batches, todo[bounds[0] : bounds[1]])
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
