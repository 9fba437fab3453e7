"""Host reads per collector step: where a collector batch reads device values back to Python.

Counts, by call site, every ``bool()`` / ``int()`` / ``float()`` / ``.item()`` / ``.tolist()`` /
``.numpy()`` / ``.cpu()`` of a tensor and every data-dependent-size op (``nonzero``,
``masked_select``, ``unique``) during one batch of the trainer's own collector (after a warm-up
batch). On CUDA each of them is a wait for the GPU; on the CPU they cost nothing, but they are
the same calls, so the count made here is the count a GPU run would pay.

    python benchmarks/host_reads.py                                   # warp backend, sync_free forced on
    python benchmarks/host_reads.py --no-sync-free                    # the CPU default: TorchRL's own branch
    python benchmarks/host_reads.py --backend mujoco --recipe laser_fc

Prints one row per call site (the innermost 3 frames) with its count per step.
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import traceback

import torch

_READS = ("__bool__", "__int__", "__float__", "item", "tolist", "numpy", "cpu", "nonzero", "masked_select", "unique")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--recipe", default="tentabot_1dcnn_fc")
    p.add_argument("--backend", default="warp", choices=("warp", "mujoco"))
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--steps", type=int, default=16, help="steps per world in the counted batch")
    p.add_argument("--max-steps", type=int, default=4, help="episode length (short: resets in every batch)")
    p.add_argument("--no-sync-free", action="store_true", help="warp: keep the CPU default sync_free=False")
    a = p.parse_args()

    from tentarl.training import PPOTrainer, load_config

    overrides = [f"recipe={a.recipe}", f"backend={a.backend}", "progress=false", f"env.max_steps={a.max_steps}",
                 f"ppo.num_envs={a.num_envs}", f"ppo.frames_per_batch={a.num_envs * a.steps}",
                 f"ppo.minibatch_size={a.num_envs * a.steps // 2}"]
    if a.backend == "warp":  # sync_free=true: the CUDA default, on Warp's CPU device
        overrides += ["env_device=cpu", "observation.occupancy_method=dense", f"sync_free={str(not a.no_sync_free).lower()}"]
    cfg = load_config(overrides)
    collector = PPOTrainer(cfg, output_dir=tempfile.mkdtemp()).make_collector("t2d")
    batches = iter(collector)
    next(batches)  # warm-up: the first reset, lazy modules, the encoder's constants

    hits: collections.Counter = collections.Counter()
    active = [True]
    originals = {name: getattr(torch.Tensor, name) for name in _READS}

    def counting(name):
        orig = originals[name]

        def read(self, *args, **kwargs):
            if active[0]:
                active[0] = False
                frames = traceback.extract_stack()[-4:-1]
                site = " <- ".join(f"{f.filename.split('site-packages/')[-1].split('/tentarl/')[-1]}:{f.lineno}"
                                   for f in reversed(frames))
                hits[(name, site)] += 1
                active[0] = True
            return orig(self, *args, **kwargs)

        return read

    for name in _READS:
        setattr(torch.Tensor, name, counting(name))
    try:
        batch = next(batches)
    finally:
        active[0] = False
        for name, orig in originals.items():
            setattr(torch.Tensor, name, orig)
    sync_free = getattr(collector.env, "sync_free", False)
    collector.shutdown()
    ended = int(batch["next", "done"].sum())
    print(f"recipe={a.recipe} backend={a.backend} sync_free={sync_free} N={a.num_envs} steps={a.steps} "
          f"episodes ended in the batch: {ended}")
    print(f"{'per step':>9}  {'read':<14} call site (innermost first)")
    for (name, site), count in sorted(hits.items(), key=lambda kv: -kv[1]):
        print(f"{count / a.steps:>9.2f}  {name:<14} {site}")
    print(f"{sum(hits.values()) / a.steps:>9.2f}  total")


if __name__ == "__main__":
    main()
