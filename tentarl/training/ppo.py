"""PPO over TorchRL collectors, GAE and ClipPPOLoss, with a map curriculum.

Reads top to bottom like the pytorch/rl ``sota-implementations/ppo`` scripts: build the env
(``tentarl.make_env(recipe=config)``: raw navigation env + the variant's observation
transforms), the actor and critic from its specs, the loss and the collector; then per batch:
advantages (GAE), a few epochs of minibatch updates, logging, checkpoints and the curriculum
check.
"""

from __future__ import annotations

import functools
import inspect
import multiprocessing
import os
import random
import signal
import threading
import time
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from tentarl.files import atomic_write, atomic_write_json
from tentarl.models import PolicySpec, build_actor_critic
from tentarl.training.checkpoint import CHECKPOINT_NAME, load_checkpoint, save_checkpoint
from tentarl.training.pretrained import strip_checkpoint
from tentarl.config import ConfigError
from tentarl.training.config import TrainConfig, resume_conflicts
from tentarl.training.curriculum import make_curriculum, world_family
from tentarl.training.logging import ProgressBar, RunLogger
from tentarl.training.run_folder import CONFIG_NAME, SUMMARY_NAME, set_aside_previous_run
from tentarl.training.stats import episode_stats, episode_worlds
from tentarl.transforms import FRAMES_KEY

__all__ = ["make_training_env", "episode_stats", "PPOTrainer", "train", "use_start_method", "SNAPSHOT_DIR"]


def make_training_env(config: TrainConfig, map_name: str, *, num_envs: int, seed: int) -> TransformedEnv:
    """``tentarl.make_env`` of ``map_name`` with the run's recipe (observation transforms,
    ``"is_init"``, ``"episode_reward"``) on ``config.env_device``.

    Examples:
        >>> from tentarl.training import load_config, make_training_env
        >>> env = make_training_env(load_config(["recipe=laser_fc"]), "t0s", num_envs=2, seed=0)
        >>> env.observation_spec["observation"].shape
        torch.Size([2, 450])
    """
    from tentarl.envs import make_env

    env = make_env(map=map_name, num_envs=num_envs, seed=seed, device=config.env_device, recipe=config,
                   backend=config.backend, sync_free=config.sync_free)
    if config.curriculum.worlds is not None:
        # generated worlds hold different numbers of pedestrians: drop the [N, P] ground truth
        # (the policy does not read it) so that the workers' batches stack
        from torchrl.envs.transforms import ExcludeTransform

        env.append_transform(ExcludeTransform("pedestrians", "pedestrians_active"))
    return env


def _env_factory(config: TrainConfig, map_name: str, num_envs: int, seed: int):
    return make_training_env(config, map_name, num_envs=num_envs, seed=seed)


def _collector_worker_env_factory(config: TrainConfig, map_name: str, num_envs: int, seed: int):
    # Ctrl-C or a SIGTERM to the whole process group (a cluster cancelling the job) must not
    # kill the collector's workers in mid-batch: the trainer ends the run after the iteration
    # and shuts them down. Only in a child process; the trainer's own process keeps its handlers.
    if multiprocessing.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    return _env_factory(config, map_name, num_envs, seed)


#: The run folder's sub-folder of policy snapshots (``TrainConfig.snapshot_every_frames``).
SNAPSHOT_DIR = "snapshots"

#: What a forkserver imports once, before it forks the collector's workers.
FORKSERVER_PRELOAD = ("torch", "torchrl.envs", "tentarl.envs", "tentarl.transforms", "tentarl.training.ppo")


def use_start_method(method: str) -> str:
    """Sets the ``multiprocessing`` start method of the collector's workers (TorchRL's collectors
    follow the global one; importing torchrl sets ``spawn``); returns the method in force.

    ``forkserver`` preloads :data:`FORKSERVER_PRELOAD`; where a method is not available ``spawn``
    is used.

    Examples:
        >>> import multiprocessing as mp
        >>> from tentarl.training.ppo import use_start_method
        >>> use_start_method("spawn"), mp.get_start_method()
        ('spawn', 'spawn')
    """
    import multiprocessing as mp

    if method not in mp.get_all_start_methods():
        method = "spawn"
    if mp.get_start_method(allow_none=True) != method:
        if method == "forkserver":
            mp.set_forkserver_preload(list(FORKSERVER_PRELOAD))
        mp.set_start_method(method, force=True)
    return method


def worker_weight_schemes() -> dict | None:
    """How the collector processes get the policy's weights: private copies, refreshed by
    ``update_policy_weights_()``.

    The trainer calls ``update_policy_weights_()`` after every update, so the workers need
    no view of the optimizer's in-place steps. torchrl 0.15 says so with
    ``SharedMemWeightSyncScheme(atomic=True)`` (its default from 0.16; without it every run
    warns); torchrl 0.14 has no ``atomic`` and its default scheme is used. The two give the
    same batches: ``MultiSyncCollector`` workers wait while the trainer updates.

    Returns:
        ``{"policy": scheme}`` for ``MultiSyncCollector(weight_sync_schemes=...)``, or ``None``
        (torchrl's default) where the installed torchrl has no ``atomic`` option.

    Example:
        >>> schemes = worker_weight_schemes()
        >>> schemes is None or sorted(schemes) == ["policy"]
        True
    """
    from torchrl.weight_update import SharedMemWeightSyncScheme

    if "atomic" not in inspect.signature(SharedMemWeightSyncScheme).parameters:
        return None
    return {"policy": SharedMemWeightSyncScheme(atomic=True)}


class PPOTrainer:
    """One PPO run: networks, optimiser, curriculum, logs and checkpoints in ``output_dir``.

    Args:
        config: the validated training config.
        output_dir: run folder (config.yaml, log.csv, tensorboard/, checkpoint.pt). An existing
            checkpoint there is resumed when ``config.resume`` is true (and refused, naming the
            settings, when it was written with other settings than ``config``'s:
            :func:`~tentarl.training.config.resume_conflicts`); with ``resume`` false a previous
            run's files are moved to ``previous/<UTC time>/`` there
            (:func:`~tentarl.training.run_folder.set_aside_previous_run`) before the new run starts.
        stop: an event that, once set (by a signal handler, another thread), ends the run after
            the iteration in progress, with its checkpoint, as the time limit does; ``tentarl-train``
            sets it on Ctrl-C and SIGTERM. Default: a fresh event, :attr:`stop`.

    Examples:
        >>> from tentarl.training import PPOTrainer, load_config
        >>> cfg = load_config(["recipe=tentabot_fc", "total_frames=64", "ppo.frames_per_batch=32",
        ...                    "ppo.num_envs=2", "ppo.minibatch_size=16", "progress=false"])
        >>> summary = PPOTrainer(cfg, output_dir="/tmp/tentarl-doc-run").run()  # doctest: +SKIP
    """

    def __init__(self, config: TrainConfig, *, output_dir: str | os.PathLike,
                 stop: threading.Event | None = None) -> None:
        #: set it to end the run after the current iteration (checkpoint written)
        self.stop = stop if stop is not None else threading.Event()
        if config.collector == "ray":  # an address that does not answer fails here, before any work
            from tentarl.training.distributed import check_ray_address, import_ray

            check_ray_address(config.ray_address)
            import_ray()
        self.config = config
        self.output_dir = os.fspath(output_dir)
        os.makedirs(self.output_dir, exist_ok=True)
        #: where a previous run of this folder went (``resume=false``), else ``None``
        self.previous_run = None if config.resume else set_aside_previous_run(self.output_dir)
        if config.threads is not None:
            torch.set_num_threads(config.threads)
        if config.use_multi_collector:
            use_start_method(config.start_method)
        torch.manual_seed(config.seed)
        self.device = torch.device(config.device)
        self.curriculum = make_curriculum(config.curriculum)
        self.frames = 0
        self.iteration = 0
        self.elapsed = 0.0
        self.resumed = False
        self._world_families: list[str] = []  # the family of each env's world in the current collector
        ckpt_path = os.path.join(self.output_dir, CHECKPOINT_NAME)
        state = load_checkpoint(ckpt_path) if (config.resume and os.path.isfile(ckpt_path)) else None
        if state is not None:
            saved = state.get("config", {})
            conflicts = resume_conflicts(saved, config.to_dict())
            if conflicts:
                raise ConfigError(
                    f"{ckpt_path!r} holds a run of recipe {saved.get('recipe_name')!r} with other settings "
                    f"than these ({'; '.join(conflicts)}): "
                    "resuming would continue it as a different experiment. Resume it with its own settings "
                    f"(its config.yaml), train into another output_dir, or pass resume=false to start over there "
                    "(the previous run is moved to previous/<UTC time>/ in that folder)"
                )
            self.curriculum.load_state_dict(state["curriculum"])
        # the networks need the specs: build one small env of the current stage
        probe = make_training_env(config, self.curriculum.worlds(num_envs=1, rng=random.Random(config.seed))[0],
                                  num_envs=1, seed=config.seed)
        self.policy_spec = PolicySpec.from_env(probe, config)
        self.actor, self.critic = build_actor_critic(
            config.model, observation_spec=probe.observation_spec, action_spec=probe.action_spec_unbatched,
            frames_key=FRAMES_KEY, vector_keys=config.observation.vector_keys,
            critic_vector_keys=config.observation.critic_keys, device=self.device)
        probe.close()
        ppo = config.ppo
        self.loss = ClipPPOLoss(self.actor, self.critic, clip_epsilon=ppo.clip_epsilon,
                                entropy_coeff=ppo.entropy_coeff, critic_coeff=ppo.critic_coeff,
                                normalize_advantage=ppo.normalize_advantage, loss_critic_type="l2")
        self.advantage = GAE(gamma=ppo.gamma, lmbda=ppo.lmbda, value_network=self.critic, average_gae=False)
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=ppo.lr, eps=1e-5)
        self._generator = torch.Generator().manual_seed(config.seed + 1)
        if state is not None:
            self._load(state)
        self.logger = RunLogger(self.output_dir, logger=config.logger,
                                exp_name=os.path.basename(os.path.normpath(self.output_dir)))
        self.logger.log_hparams(config.to_dict())
        self._write_config()

    # -- state ---------------------------------------------------------------------------
    @property
    def policy_net(self) -> torch.nn.Module:
        """The plain ``nn.Module`` mapping (frames, target, previous_action) to logits."""
        return self.actor.module[0].module

    def state_dict(self) -> dict[str, Any]:
        """Everything a resume needs, plus the policy weights and :class:`~tentarl.models.PolicySpec`
        that evaluation and export rebuild the actor from (plain data and tensors only)."""
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "optim": self.optim.state_dict(),
            "curriculum": self.curriculum.state_dict(),
            "frames": self.frames,
            "iteration": self.iteration,
            "elapsed": self.elapsed,
            "torch_rng": torch.get_rng_state(),
            "generator": self._generator.get_state(),
            "config": self.config.to_dict(),
            "policy": self.policy_net.state_dict(),
            "policy_spec": self.policy_spec.to_plain(),
        }

    def _load(self, state: dict[str, Any]) -> None:
        try:
            self.actor.load_state_dict(state["actor"])
            self.critic.load_state_dict(state["critic"])
        except RuntimeError as err:
            raise ValueError(
                f"the checkpoint in {self.output_dir!r} was written by a different network or observation "
                f"(recipe {state.get('config', {}).get('recipe_name')!r}); use another output_dir or resume=false"
                f": {str(err).splitlines()[0]}"
            ) from None
        self.optim.load_state_dict(state["optim"])
        self.frames = int(state["frames"])
        self.iteration = int(state["iteration"])
        self.elapsed = float(state["elapsed"])
        torch.set_rng_state(state["torch_rng"])
        self._generator.set_state(state["generator"])
        self.resumed = True

    def save(self) -> None:
        """Writes ``checkpoint.pt`` atomically."""
        save_checkpoint(self.state_dict(), os.path.join(self.output_dir, CHECKPOINT_NAME))

    def snapshot_path(self, frames: int) -> str:
        """Where the policy snapshot at ``frames`` frames goes (``config.snapshot_every_frames``)."""
        return os.path.join(self.output_dir, SNAPSHOT_DIR, f"frames_{frames:010d}.pt")

    def _keep_snapshot(self, frames_before: int) -> None:
        """Writes a snapshot when the last iteration passed a multiple of ``snapshot_every_frames``."""
        every = self.config.snapshot_every_frames
        if every is None or self.frames // every == frames_before // every:
            return
        os.makedirs(os.path.join(self.output_dir, SNAPSHOT_DIR), exist_ok=True)
        save_checkpoint(strip_checkpoint(self.state_dict()), self.snapshot_path(self.frames))

    def _write_config(self) -> None:
        import yaml

        text = yaml.safe_dump(self.config.to_dict(), sort_keys=False)
        atomic_write(os.path.join(self.output_dir, CONFIG_NAME), lambda f: f.write(text.encode()))

    # -- collection ----------------------------------------------------------------------
    def make_collector(self, map_name: str):
        """A ``Collector`` (one process), ``MultiSyncCollector`` (``ppo.num_workers`` processes) or,
        with ``collector=ray``, a ``RayCollector`` (``ppo.num_workers`` remote Ray workers)."""
        cfg = self.config
        ppo = cfg.ppo
        seed = cfg.seed * 1000 + 10 * self.curriculum.stage + self.iteration % 7919
        # the curriculum's world names, one per env (generated worlds differ; a map stage repeats one)
        names = (self.curriculum.worlds(num_envs=ppo.num_envs, rng=random.Random(seed))
                 if map_name == self.curriculum.map_name else [map_name] * ppo.num_envs)
        self._world_families = [world_family(n) for n in names]  # env i's family, for the per-family log

        def worlds(w: int, per: int):  # worker w's names; passed as names, resolved in the worker
            part = names[w * per:(w + 1) * per]
            return part[0] if len(set(part)) == 1 else part

        common = dict(frames_per_batch=ppo.frames_per_batch, total_frames=-1, policy_device=cfg.device,
                      env_device=cfg.env_device, storing_device=cfg.device)
        if cfg.collector == "ray":
            from tentarl.training.distributed import make_ray_collector

            per = ppo.num_envs // ppo.num_workers
            fns = [functools.partial(_env_factory, cfg, worlds(w, per), per, seed + 101 * w) for w in range(ppo.num_workers)]
            return make_ray_collector(fns, self.actor, frames_per_batch=ppo.frames_per_batch, address=cfg.ray_address,
                                      env_device=cfg.env_device, policy_device=cfg.device, storing_device=cfg.device,
                                      num_gpus_per_worker=1.0 if cfg.env_device.startswith("cuda") else 0.0)
        if cfg.use_multi_collector:
            per = ppo.num_envs // ppo.num_workers
            fns = [functools.partial(_collector_worker_env_factory, cfg, worlds(w, per), per, seed + 101 * w)
                   for w in range(ppo.num_workers)]
            collector = MultiSyncCollector(fns, self.actor, cat_results="stack",
                                           weight_sync_schemes=worker_weight_schemes(), **common)
            # The workers sample the actions with their own torch RNG, which a spawned process
            # seeds from the OS: seed it (and re-seed their envs, one seed each) from the run's seed.
            collector.set_seed(seed)
            return collector
        env = make_training_env(cfg, worlds(0, ppo.num_envs), num_envs=ppo.num_envs, seed=seed)
        # no trajectory ids: nothing reads them, and tracking them reads done.any() every step
        return Collector(env, self.actor, track_traj_ids=False, **common)

    # -- update --------------------------------------------------------------------------
    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """GAE on the batch ``[N, T]``, then ``epochs`` passes of shuffled minibatches."""
        ppo = self.config.ppo
        if ppo.anneal_lr:
            frac = max(1.0 - self.frames / self.config.frames, 0.0)
            for g in self.optim.param_groups:
                g["lr"] = ppo.lr * frac
        threads = torch.get_num_threads()
        torch.set_num_threads(self.config.update_threads or os.cpu_count() or threads)
        try:
            return self._update(batch)
        finally:
            torch.set_num_threads(threads)

    def _update(self, batch: TensorDictBase) -> dict[str, float]:
        ppo = self.config.ppo
        with torch.no_grad():
            self.advantage(batch)
        data = batch.reshape(-1)
        n = data.shape[0]
        mb = min(ppo.minibatch_size, n)
        totals: dict[str, float] = {}
        count = 0
        params = list(self.loss.parameters())
        for _ in range(ppo.epochs):
            perm = torch.randperm(n, generator=self._generator).to(data.device)
            for start in range(0, n - mb + 1, mb):
                sub = data[perm[start:start + mb]]
                out = self.loss(sub)
                loss = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                self.optim.zero_grad(set_to_none=True)
                loss.backward()
                gn = torch.nn.utils.clip_grad_norm_(params, ppo.max_grad_norm)
                self.optim.step()
                for k, v in out.items():
                    if isinstance(v, torch.Tensor) and v.numel() == 1:
                        totals[k] = totals.get(k, 0.0) + float(v.detach())
                totals["grad_norm"] = totals.get("grad_norm", 0.0) + float(gn)
                count += 1
        return {k: v / max(count, 1) for k, v in totals.items()}

    # -- loop ----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        """Trains until ``config.frames``; returns a summary (frames, seconds, frames/s, ...).

        The summary is also written to ``summary.json`` in the run folder (atomically) whenever
        the run ends: finished, stopped (``stop``, a signal) or out of time. ``seconds`` and
        ``frames_per_second`` are this call's; ``frames`` counts the resumed run's too.
        """
        cfg = self.config
        total = cfg.frames
        bar = ProgressBar(total, initial=self.frames, enabled=cfg.progress)
        start_frames, start_time = self.frames, time.monotonic()
        last = {}
        try:
            while self.frames < total and not self._should_stop(start_time):
                if self.curriculum.should_advance():  # a run that stopped (or was resumed) at a stage's end
                    self.curriculum.advance()
                map_name = self.curriculum.map_name
                collector = self.make_collector(map_name)
                try:
                    t_iter = time.monotonic()
                    for batch in collector:
                        t_collected = time.monotonic()
                        frames = int(batch.numel())
                        stats = episode_stats(batch)
                        losses = self.update(batch)
                        collector.update_policy_weights_()
                        t_done = time.monotonic()
                        self.frames += frames
                        self.iteration += 1
                        self.elapsed += t_done - t_iter
                        self.curriculum.record(frames=frames, successes=stats["success"],
                                               families=self._episode_families(batch))
                        self._keep_snapshot(self.frames - frames)
                        last = self._log_row(stats, losses, frames, t_iter, t_collected, t_done, map_name)
                        bar.update(self.frames, success=self.curriculum.success_rate
                                   if self.curriculum.stage_episodes else float("nan"))
                        if self.iteration % cfg.checkpoint_interval == 0:
                            self.save()
                        t_iter = time.monotonic()
                        if self.frames >= total or self._should_stop(start_time):
                            break
                        if self.curriculum.should_advance():
                            self.curriculum.advance()
                            self.save()
                            break
                finally:
                    collector.shutdown()
        finally:
            bar.close()
            self.save()
            self.logger.close()
        wall = time.monotonic() - start_time
        summary = {
            "frames": self.frames,
            "seconds": wall,
            "frames_per_second": (self.frames - start_frames) / wall if wall > 0 else float("nan"),
            "stage": self.curriculum.stage,
            "map": self.curriculum.map_name,
            "success_rate_window": self.curriculum.success_rate,
            "success_window_by_family": self.curriculum.family_success_rates,
            "level_by_family": self.curriculum.family_levels,
            "curriculum": self.curriculum.history,
            "last": last,
            "resumed": self.resumed,
            "previous_run": self.previous_run,
            "output_dir": self.output_dir,
            # asked to stop and ended before total_frames (a stop set in the last iteration is not one)
            "stopped": self.stop.is_set() and self.frames < total,
        }
        atomic_write_json(summary, os.path.join(self.output_dir, SUMMARY_NAME), indent=2)
        return summary

    def _should_stop(self, start_time: float) -> bool:
        limit = self.config.time_limit_minutes
        return self.stop.is_set() or (limit is not None and time.monotonic() - start_time >= 60 * limit)

    def _episode_families(self, batch: TensorDictBase) -> list[str] | None:
        """The family of each ended episode's world; ``None`` when the batch's worlds are not the
        collector's ``num_envs`` in order (a Ray batch from some of the workers)."""
        if batch.batch_size[:-1].numel() != len(self._world_families):
            return None
        return [self._world_families[i] for i in episode_worlds(batch).tolist()]

    def _log_row(self, stats, losses, frames, t0, t1, t2, map_name) -> dict[str, Any]:
        n_ep = stats["episodes"]
        row = {
            "frames": self.frames,
            "iteration": self.iteration,
            "time": round(self.elapsed, 3),
            "stage": self.curriculum.stage,
            "map": map_name,
            "fps": frames / max(t2 - t0, 1e-9),
            "collect_fps": frames / max(t1 - t0, 1e-9),
            "update_seconds": t2 - t1,
            "episodes": n_ep,
            "episode_return": float(stats["returns"].mean()) if n_ep else float("nan"),
            **{f"{k}_rate": stats[f"{k}_rate"] for k in ("success", "failure", "timeout", "contact", "too_close", "pedestrian")},
            **{f"reward_{k}": v for k, v in stats["reward_terms"].items()},
            "success_rate_window": self.curriculum.success_rate,
            **{f"success_window_{f}": r for f, r in self.curriculum.family_success_rates.items()},
            **self.curriculum.level_columns,
            "lr": self.optim.param_groups[0]["lr"],
            **losses,
        }
        if self.iteration % self.config.log_interval == 0:
            self.logger.log(row)
        return row


def train(config: TrainConfig, *, output_dir: str | os.PathLike | None = None,
          stop: threading.Event | None = None) -> dict[str, Any]:
    """Runs (or resumes) one training run; see :class:`PPOTrainer` (``stop``: its ``stop`` event).

    Raises:
        TrainingInterrupted: on Ctrl-C (``KeyboardInterrupt``), after the checkpoint is written.

    Examples:
        >>> from tentarl.training import load_config, train
        >>> summary = train(load_config(["total_frames=2000"]), output_dir="/tmp/run")  # doctest: +SKIP
    """
    trainer = PPOTrainer(config, output_dir=output_dir or config.run_dir, stop=stop)
    try:
        return trainer.run()
    except KeyboardInterrupt as err:  # run() saved the checkpoint on its way out
        raise TrainingInterrupted(output_dir=trainer.output_dir, frames=trainer.frames) from err


class TrainingInterrupted(KeyboardInterrupt):
    """A run stopped by ``KeyboardInterrupt`` (Ctrl-C) after writing its checkpoint.

    A ``KeyboardInterrupt``, so code that catches that still does; it adds where the run is
    and how far it got, for the message that tells how to resume.

    Attributes:
        output_dir: The run folder (``checkpoint.pt`` in it holds ``frames`` frames).
        frames: Frames trained when the run stopped.

    Example:
        >>> err = TrainingInterrupted(output_dir="runs/r", frames=4096)
        >>> isinstance(err, KeyboardInterrupt), err.frames
        (True, 4096)
    """

    def __init__(self, *, output_dir: str, frames: int) -> None:
        super().__init__(f"training interrupted at {frames:,} frames; checkpoint in {output_dir!r}")
        self.output_dir = output_dir
        self.frames = frames
