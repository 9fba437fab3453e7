"""The warp env's step and reset stay on the backend's device: no host round trip (issue 11).

On Warp's CPU device a device -> host copy cannot be seen, so the check is structural: inside
the env's ``_step`` / ``_reset`` every way of reading a tensor back into Python or numpy
(``.numpy``, ``.item``, ``.tolist``, ``.cpu``, ``__array__``, ``bool()/int()/float()`` of a
tensor) and, in ``_step``, every host -> device tensor construction from numpy or Python data
raises. The guard is shown to bite on the MuJoCo C env, which does read its actions with
``.numpy()``. With CUDA the same rollout runs under ``torch.cuda.set_sync_debug_mode("error")``
(marked ``cuda``, skipped without a GPU).

The warp env of a module-scoped fixture loads Warp's cached kernels (about 10 s on 2 cores once
``~/.cache/warp`` holds them; minutes on a fresh machine).
"""

from __future__ import annotations

import contextlib
import functools

import numpy as np
import pytest
import torch

from tentarl.sim.maps import load_map
from tentarl.sim.pedestrians import PedestrianSimulator
from tentarl.sim.procedural import random_room

_READS = ("numpy", "item", "tolist", "cpu", "__array__", "__bool__", "__int__", "__float__")


class HostRoundTrip(AssertionError):
    """A tensor was read back to the host (or host data sent to the device) inside the guard."""


def _has_mask(index) -> bool:
    items = index if isinstance(index, tuple) else (index,)
    return any(isinstance(i, torch.Tensor) and i.dtype == torch.bool for i in items)


@contextlib.contextmanager
def _no_host_round_trip(monkeypatch, *, constructions: bool, waits: bool = False):
    """Makes every host read of a tensor raise :class:`HostRoundTrip` while active.

    With ``waits`` also every op whose output size depends on the data (``nonzero``, bool-mask
    indexing, ``masked_select``, ``unique``): on CUDA each of them waits for the device.
    """
    with monkeypatch.context() as mp:
        if waits:
            def refuse(*args, _name="", **kwargs):
                raise HostRoundTrip(f"{_name}: its output size depends on the data")

            for name in ("nonzero", "masked_select", "unique"):
                mp.setattr(torch.Tensor, name, functools.partial(refuse, _name=f"Tensor.{name}"))
                mp.setattr(torch, name, functools.partial(refuse, _name=f"torch.{name}"))
            get, put = torch.Tensor.__getitem__, torch.Tensor.__setitem__

            def getitem(self, index):
                if _has_mask(index):
                    raise HostRoundTrip("indexing by a bool mask")
                return get(self, index)

            def setitem(self, index, value):
                if _has_mask(index):
                    raise HostRoundTrip("assigning through a bool mask")
                return put(self, index, value)

            mp.setattr(torch.Tensor, "__getitem__", getitem)
            mp.setattr(torch.Tensor, "__setitem__", setitem)
        for name in _READS:
            def read(self, *args, _name=name, **kwargs):
                raise HostRoundTrip(f"Tensor.{_name} called on a {tuple(self.shape)} {self.dtype} tensor")

            mp.setattr(torch.Tensor, name, read)

        def from_numpy(*args, **kwargs):
            raise HostRoundTrip("torch.from_numpy")

        mp.setattr(torch, "from_numpy", from_numpy)
        if constructions:
            for fn in ("as_tensor", "tensor"):
                orig = getattr(torch, fn)

                def build(data, *args, _orig=orig, _fn=fn, **kwargs):
                    if not isinstance(data, torch.Tensor):
                        raise HostRoundTrip(f"torch.{_fn} of a {type(data).__name__}")
                    return _orig(data, *args, **kwargs)

                mp.setattr(torch, fn, build)
        yield


def _guard(monkeypatch, env, *, waits: bool = False) -> dict[str, int]:
    """Wraps ``env._step`` and ``env._reset`` in the guard; returns their call counts."""
    calls = {"_step": 0, "_reset": 0}
    for name in calls:
        inner = getattr(env, name)

        @functools.wraps(inner)
        def guarded(*args, _inner=inner, _name=name, **kwargs):
            calls[_name] += 1
            with _no_host_round_trip(monkeypatch, constructions=_name == "_step", waits=waits):
                return _inner(*args, **kwargs)

        monkeypatch.setattr(env, name, guarded)
    return calls


@pytest.fixture(scope="module")
def warp_env():
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.envs import NavigationEnv

    env = NavigationEnv([load_map("t2d"), load_map("t2d"), load_map("t0s")], backend="warp", seed=5)
    yield env
    env.close()


def test_the_guard_catches_the_c_backends_host_reads(monkeypatch):
    from tentarl.envs import make_env

    env = make_env(map="t0s", num_envs=2, seed=0)
    assert not env.device_resident
    td = env.reset()
    _guard(monkeypatch, env)
    td["action"] = torch.zeros(2, dtype=torch.int64)
    with pytest.raises(HostRoundTrip, match=r"Tensor\.numpy"):
        env.step(td)
    env.close()


def test_warp_env_state_lives_on_the_backend_device(warp_env):
    env, dev = warp_env, warp_env.physics.device
    assert env.device_resident
    assert env._generator.device == dev
    for t in (env._goal, env._prev_dist, env._path_length, env._steps, env._prev_xy, env._actions_t,
              env._ped_yaw, env._lidar_dirs, env.pedestrian_sim.positions, env.pedestrian_sim.active):
        assert t.device == dev
    assert env._goal.dtype == env._prev_dist.dtype == env._actions_t.dtype == torch.float64
    assert all(w.device == dev for _, w in env._map_groups_t)


def test_warp_step_and_reset_read_nothing_back_to_the_host(monkeypatch, warp_env):
    env = warp_env
    calls = _guard(monkeypatch, env)
    r = env.rollout(6, break_when_any_done=False)  # a full reset, then 6 steps
    assert calls == {"_step": 6, "_reset": 1}
    assert r["next", "robot_pose"].shape == (3, 6, 3)
    assert r["next", "robot_pose"].device == env.device
    # a partial reset (as a collector issues after an episode ends) in worlds 0 and 2 only
    td = r[:, -1]["next"].clone()
    before = env._goal.clone()
    td["_reset"] = torch.tensor([[True], [False], [True]])
    out = env.reset(td)
    assert calls["_reset"] == 2
    assert torch.equal(env._goal[1], before[1])
    assert out["metrics", "step_count"].view(-1)[[0, 2]].eq(0).all()
    assert torch.isfinite(out["sensors", "lidar_ranges"][[0, 2]]).any()
    # and it goes on stepping from there
    td = out.clone()
    td["action"] = torch.full((3,), env.primitives.rest_action_index)
    env.step(td)
    assert calls["_step"] == 7


def test_moving_sensor_mounts_stay_on_the_device(monkeypatch):
    """stretch: the head camera's transform comes from the joints at every step (forward
    kinematics in torch on the device; pytorch-kinematics' dict form would read indices back)."""
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.envs import NavigationEnv

    env = NavigationEnv([load_map("t2d")] * 2, robot="stretch", backend="warp", seed=1)
    assert not env._mounts.is_static
    calls = _guard(monkeypatch, env)
    r = env.rollout(3, break_when_any_done=False)
    assert calls == {"_step": 3, "_reset": 1}
    assert r["next", "sensors", "depth_valid"].any()
    env.close()


def test_sync_free_warp_env_never_waits_for_the_device(monkeypatch, warp_env):
    """``sync_free`` (the CUDA default): no data-dependent sizes in a step or a partial reset,
    no host -> device copy in either; the reset worlds get new starts, the others keep theirs."""
    env = warp_env
    td = env.reset()
    assert not env.sync_free  # the CPU default: the C backend's draws, a partial reset selects by mask
    td["_reset"] = torch.tensor([[False], [True], [False]])
    with monkeypatch.context() as mp:
        _guard(mp, env, waits=True)
        with pytest.raises(HostRoundTrip, match=r"bool mask"):
            env.reset(td)
    env.reset()
    monkeypatch.setattr(env, "sync_free", True)
    monkeypatch.setattr(env.pedestrian_sim, "sync_free", True)
    td = env.reset()
    td["action"] = torch.full((3,), env.primitives.rest_action_index)
    td = env.step_mdp(env.step(td))
    calls = _guard(monkeypatch, env, waits=True)
    # the same guard, here with the host -> device constructions refused in _reset too
    inner = env._reset.__wrapped__

    def strict_reset(*args, **kwargs):
        calls["_reset"] += 1
        with _no_host_round_trip(monkeypatch, constructions=True, waits=True):
            return inner(*args, **kwargs)

    monkeypatch.setattr(env, "_reset", strict_reset)
    goal, steps = env._goal.clone(), env._steps.clone()
    td["_reset"] = torch.tensor([[False], [True], [False]])
    out = env.reset(td)
    assert calls == {"_step": 0, "_reset": 1}
    assert torch.equal(env._goal[[0, 2]], goal[[0, 2]]) and torch.equal(env._steps[[0, 2]], steps[[0, 2]])
    assert int(env._steps[1]) == 0 and bool(torch.isfinite(out["sensors", "lidar_ranges"][1]).any())
    out["action"] = torch.full((3,), env.primitives.rest_action_index)
    env.rollout(3, break_when_any_done=False, tensordict=out, auto_reset=False)
    assert calls["_step"] == 3


def test_sync_free_needs_a_device_resident_backend():
    from tentarl.envs import NavigationEnv

    with pytest.raises(ValueError, match=r"sync_free=True needs a device-resident backend.*'mujoco'"):
        NavigationEnv([load_map("t0s")], sync_free=True)


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_warp_step_does_not_synchronise_on_cuda(monkeypatch):
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.envs import NavigationEnv

    env = NavigationEnv([load_map("t2d")] * 4, backend="warp", device="cuda", seed=5)
    assert env.device_resident and env._sim_device.type == "cuda" and env.sync_free
    env.rollout(3, break_when_any_done=False)  # warm-up: CUDA graph capture, ray buffers
    inner = env._step

    def strict(td):
        torch.cuda.set_sync_debug_mode("error")
        try:
            return inner(td)
        finally:
            torch.cuda.set_sync_debug_mode("default")

    monkeypatch.setattr(env, "_step", strict)
    r = env.rollout(10, break_when_any_done=False)
    torch.cuda.synchronize()
    inner_reset = env._reset

    def strict_reset(td=None, **kwargs):
        torch.cuda.set_sync_debug_mode("error")
        try:
            return inner_reset(td, **kwargs)
        finally:
            torch.cuda.set_sync_debug_mode("default")

    monkeypatch.setattr(env, "_reset", strict_reset)
    td = r[:, -1]["next"].clone()
    td["_reset"] = torch.tensor([[True], [False], [True], [False]], device=env.device)
    env.reset(td)  # a partial reset: sync_free draws, no mask selection
    torch.cuda.synchronize()
    assert r["next", "reward"].device.type == "cuda"
    assert torch.isfinite(r["next", "robot_pose"]).all()
    env.close()


def test_sync_free_pedestrians_never_read_the_device(monkeypatch):
    """``sync_free`` (the CUDA default) draws random goals without ``bool(reached.any())``;
    agents still get new goals on arrival and the fixed routes are unchanged."""
    spec = random_room(seed=2, size=(8.0, 6.0), num_obstacles=4, num_pedestrians=3, pedestrian_route="random_goals",
                       speed_mean=0.6, speed_std=0.0)
    sim = PedestrianSimulator([spec], sync_free=True)
    assert sim.sync_free and not PedestrianSimulator([spec]).sync_free  # CPU default: off
    sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
    targets = {tuple(sim.targets[0, 0].tolist())}
    for _ in range(600):
        with _no_host_round_trip(monkeypatch, constructions=True):
            sim.step(0.15)
        targets.add(tuple(sim.targets[0, 0].tolist()))
    assert len(targets) >= 3
    assert torch.isfinite(sim.positions).all()
    with pytest.raises(HostRoundTrip, match=r"__bool__"):  # the CPU default reads reached.any()
        off = PedestrianSimulator([spec])
        off.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
        with _no_host_round_trip(monkeypatch, constructions=True):
            off.step(0.15)
    # no random goals: the flag changes nothing
    fixed = [PedestrianSimulator([load_map("t2d")], sync_free=f) for f in (False, True)]
    for s in fixed:
        s.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(3))
        for _ in range(20):
            s.step(0.15)
    assert torch.equal(fixed[0].state, fixed[1].state)


def test_sync_free_in_the_training_config_needs_the_warp_backend():
    from tentarl.training import load_config

    with pytest.raises(ValueError, match=r"sync_free=true needs backend=warp.*'mujoco'"):
        load_config(["sync_free=true"])
    assert load_config(["backend=warp", "sync_free=false"]).sync_free is False


def test_sync_free_must_be_a_bool():
    with pytest.raises(ValueError, match=r"sync_free: expected a bool or None, got 'yes'"):
        PedestrianSimulator([load_map("t0s")], sync_free="yes")


def test_numpy_is_still_what_the_c_backend_uses():
    # the default path is untouched: its action table stays a float64 numpy array
    from tentarl.envs import make_env

    env = make_env(map="t0s", num_envs=1, seed=0)
    assert isinstance(env._actions, np.ndarray) and env._actions.dtype == np.float64
    assert env._generator.device.type == "cpu"
    env.close()


def test_training_env_on_the_warp_backend_is_device_resident(monkeypatch):
    """``tentarl-train backend=warp env_device=D``: the recipe's env is the device path, and its
    transformed step (``laser_fc``'s observation transforms included) reads nothing back."""
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.training import load_config, make_training_env

    cfg = load_config(["recipe=laser_fc", "backend=warp", "env_device=cpu"])
    env = make_training_env(cfg, "t0s", num_envs=2, seed=0)
    base = env.base_env
    assert base.device_resident and base.physics.device == torch.device(cfg.env_device)
    td = env.reset()
    td["action"] = torch.zeros(2, dtype=torch.int64)
    with _no_host_round_trip(monkeypatch, constructions=True):
        out = env._step(td)
    assert out["observation"].shape == (2, 450)
    env.close()


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the error on a machine without CUDA")
def test_env_device_cuda_without_cuda_is_named_before_anything_is_built():
    from tentarl.training import load_config

    with pytest.raises(ValueError, match=r"env_device='cuda' but CUDA is not available"):
        load_config(["backend=warp", "env_device=cuda"])


def test_the_dense_occupancy_path_never_waits_for_the_device(monkeypatch):
    """The points -> voxels -> H encoder on its dense path (``method="dense"``, the CUDA choice of
    ``"auto"``) has fixed shapes and per-device constants: no data-dependent op, no tensor built
    from Python data per call."""
    from tentarl.occupancy import TrajectoryOccupancy

    occ = TrajectoryOccupancy.from_preset("turtlebot3", method="dense")
    gen = torch.Generator().manual_seed(0)
    pts = torch.rand(3, 200, 3, generator=gen) * torch.tensor([4.0, 4.0, 0.5]) - torch.tensor([0.5, 2.0, 0.0])
    valid = torch.rand(3, 200, generator=gen) > 0.2
    box = ((-0.2, 0.2), (-0.2, 0.2), (0.0, 0.3))
    expected = occ.encode_points(pts, valid=valid, footprint=box)  # first call builds the constants
    with _no_host_round_trip(monkeypatch, constructions=True, waits=True):
        got = occ.encode_points(pts, valid=valid, footprint=box)
    assert torch.equal(got, expected)
    sparse = TrajectoryOccupancy.from_preset("turtlebot3", method="sparse")
    torch.testing.assert_close(sparse.encode_points(pts, valid=valid, footprint=box), expected)  # another sum order
    with pytest.raises(HostRoundTrip, match="masked_select|unique"):  # the CPU path's sort is data-dependent
        with _no_host_round_trip(monkeypatch, constructions=True, waits=True):
            sparse.encode_points(pts, valid=valid, footprint=box)


def test_tentabot_training_env_on_the_warp_backend_is_device_resident(monkeypatch):
    """``tentabot_1dcnn_fc`` (occupancy transform, frame stack, subgoal-free target) on the warp
    backend with the dense encoder: its transformed step reads nothing back to the host."""
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.training import load_config, make_training_env

    cfg = load_config(["recipe=tentabot_1dcnn_fc", "backend=warp", "env_device=cpu",
                       "observation.occupancy_method=dense"])
    env = make_training_env(cfg, "t0s", num_envs=2, seed=0)
    td = env.reset()
    td["action"] = torch.zeros(2, dtype=torch.int64)
    env._step(td)  # constants built once
    with _no_host_round_trip(monkeypatch, constructions=True):
        out = env._step(td)
    assert out["observation"].shape[0] == 2
    env.close()


def test_a_collector_on_a_sync_free_env_never_reads_the_device(monkeypatch, tmp_path):
    """The whole collector path (policy, ``step_and_maybe_reset``, the transforms' resets,
    the collector's bookkeeping) of the trainer's collector on a sync-free warp env: no host read,
    no data-dependent size, no tensor built from host data, while episodes end and restart."""
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.envs import SyncFreeTransformedEnv
    from tentarl.training import PPOTrainer, load_config

    # sync_free=true: the CUDA default, on Warp's CPU device
    cfg = load_config(["recipe=tentabot_1dcnn_fc", "backend=warp", "env_device=cpu", "sync_free=true", "progress=false",
                       "observation.occupancy_method=dense", "env.max_steps=4", "ppo.num_envs=3",
                       "ppo.frames_per_batch=24", "ppo.minibatch_size=12"])
    collector = PPOTrainer(cfg, output_dir=tmp_path).make_collector("t2d")
    env = collector.env
    assert isinstance(env, SyncFreeTransformedEnv) and env.sync_free
    batches = iter(collector)
    next(batches)  # the first batch: the full reset, the policy's lazy modules, the encoder's constants
    with _no_host_round_trip(monkeypatch, constructions=True, waits=True):
        batch = next(batches)
    collector.shutdown()
    done = batch["next", "done"].squeeze(-1)  # [N, T]; max_steps=4: every world ends every 4 steps
    assert done.sum(-1).tolist() == [2, 2, 2]
    steps = batch["metrics", "step_count"].squeeze(-1)
    after = done[:, :-1]  # the step after an end starts a new episode, the others go on
    assert steps[:, 1:][after].eq(0).all() and batch["is_init"].squeeze(-1)[:, 1:][after].all()
    assert steps[:, 1:][~after].gt(0).all() and not batch["is_init"].squeeze(-1)[:, 1:][~after].any()
    assert batch["next", "episode_reward"].isfinite().all()


def test_sync_free_transformed_env_is_torchrls_own_on_the_c_backend():
    from torchrl.envs import InitTracker, TransformedEnv

    from tentarl.envs import NavigationEnv, SyncFreeTransformedEnv

    from tentarl.envs.config import load_env_config

    config = load_env_config("default").replace(max_steps=3, use_depth_camera=False)
    ours = SyncFreeTransformedEnv(NavigationEnv([load_map("t0s")] * 2, seed=3, config=config), InitTracker())
    theirs = TransformedEnv(NavigationEnv([load_map("t0s")] * 2, seed=3, config=config), InitTracker())
    assert not ours.sync_free
    a, b = (torch.manual_seed(0) and e.rollout(7, break_when_any_done=False) for e in (ours, theirs))
    assert torch.equal(a["next", "robot_pose"], b["next", "robot_pose"])
    assert torch.equal(a["is_init"], b["is_init"]) and a["next", "done"].any()


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_a_collector_batch_does_not_synchronise_on_cuda(tmp_path):
    """The trainer's collector on the warp env on CUDA (``sync_free`` by default): one whole batch,
    episodes ending and restarting, under ``torch.cuda.set_sync_debug_mode("error")``."""
    pytest.importorskip("mujoco_warp", reason="the 'warp' extra (mujoco-warp) is not installed")
    from tentarl.training import PPOTrainer, load_config

    cfg = load_config(["recipe=tentabot_1dcnn_fc", "backend=warp", "env_device=cuda", "device=cuda",
                       "progress=false", "env.max_steps=4", "ppo.num_envs=8", "ppo.frames_per_batch=64",
                       "ppo.minibatch_size=32"])
    collector = PPOTrainer(cfg, output_dir=tmp_path).make_collector("t2d")
    assert collector.env.sync_free
    batches = iter(collector)
    next(batches)  # warm-up: CUDA graph capture, lazy modules, the encoder's constants
    torch.cuda.synchronize()
    torch.cuda.set_sync_debug_mode("error")
    try:
        batch = next(batches)
    finally:
        torch.cuda.set_sync_debug_mode("default")
    torch.cuda.synchronize()
    collector.shutdown()
    assert batch["next", "done"].any() and batch["next", "reward"].device.type == "cuda"
