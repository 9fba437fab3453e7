"""SyncFreeTransformedEnv: a TransformedEnv whose step-and-reset never waits for the device.

TorchRL's ``EnvBase.step_and_maybe_reset`` (what every collector and ``rollout`` call per
step) decides whether to reset with ``if done.any():``, and its reset checks
``done_after_reset.any()`` and merges the reset worlds only after ``if _reset.all():``. Each of
these reads a device value back to the host: on CUDA, three waits for the GPU per step, which
serialise the Python that launches the next step with the kernels of this one.

On a device-resident env at scale the branch buys nothing: with ``N`` in the thousands and
episodes of a few hundred steps, some world ends at nearly every step, so the reset path runs
every step anyway. This env therefore, when its base env is ``sync_free``
(:attr:`tentarl.envs.NavigationEnv.sync_free`, the CUDA default of the warp backend):

- resets at every step with ``"_reset" = "done"`` (all false is a reset of no world: the
  warp env's sync-free reset draws for every world and keeps the reset rows only);
- skips the done-after-reset check (the env writes ``done = False`` for every world it
  returns from a reset, by construction);
- merges the reset rows with one ``torch.where`` per entry the reset writes, whatever the mask
  holds (entries it does not write, such as the policy's, are left as they are; TorchRL's
  merge zeroes them in the reset rows, and the policy overwrites them either way).

With any other base env (the MuJoCo C backend, a ``sync_free=False`` warp env) every method
is TorchRL's own. :func:`tentarl.envs.make_env` builds this class for every recipe; a pipeline
composed by hand gets the same by using it in place of ``TransformedEnv``.

Examples:
    >>> from torchrl.envs import Compose, InitTracker
    >>> from tentarl.envs import NavigationEnv, SyncFreeTransformedEnv
    >>> from tentarl.sim.maps import load_map
    >>> env = SyncFreeTransformedEnv(NavigationEnv([load_map("t0s")] * 2, seed=0), InitTracker())
    >>> env.sync_free  # the MuJoCo C backend: TorchRL's own reset logic
    False
    >>> env.rollout(3, break_when_any_done=False)["next", "reward"].shape
    torch.Size([2, 3, 1])
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import expand_as_right
from torchrl.envs import TransformedEnv

__all__ = ["SyncFreeTransformedEnv"]

_RESET = "_reset"


class SyncFreeTransformedEnv(TransformedEnv):
    """``TransformedEnv`` with a step-and-reset that reads nothing back when the base env is ``sync_free``.

    See the module docstring for what changes and why. Only envs with one root reset key
    (``"_reset"``) and root ``"done"`` take the sync-free path; it is refused for others.
    """

    @property
    def sync_free(self) -> bool:
        """Whether the base env is sync-free (then no step or reset of this env waits for the device)."""
        return bool(getattr(self.base_env, "sync_free", False))

    def _check_layout(self) -> None:
        if self._cache.get("sync_free_layout"):  # checked once (the cache empties when transforms change)
            return
        if list(self.reset_keys) != [_RESET] or "done" not in self.done_keys:
            raise ValueError(
                f"SyncFreeTransformedEnv: a sync-free base env must have the one reset key '_reset' and a "
                f"root 'done'; got reset_keys={list(self.reset_keys)}, done_keys={list(self.done_keys)}"
            )
        self._cache["sync_free_layout"] = True

    def any_done(self, tensordict: TensorDictBase) -> bool:
        """Sync-free: writes ``"_reset" = "done"`` and answers ``True`` without reading ``done``."""
        if not self.sync_free:
            return super().any_done(tensordict)
        self._check_layout()
        tensordict.set(_RESET, tensordict.get("done").clone())
        return True

    def _reset_proc_data(self, tensordict: TensorDictBase | None, tensordict_reset: TensorDictBase) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get(_RESET, None)
        if not self.sync_free or reset is None:
            return super()._reset_proc_data(tensordict, tensordict_reset)
        self._check_layout()
        tensordict.pop(_RESET)
        mask = reset.reshape(tensordict.batch_size)
        # one masked write per entry of the reset, also when the mask is all true or all false
        # (no host read to tell); entries the reset does not write (the policy's) stay as they are
        for key, fresh in tensordict_reset.items(include_nested=True, leaves_only=True):
            if key == _RESET:
                continue
            old = tensordict.get(key, None)
            tensordict.set(key, fresh if old is None else torch.where(expand_as_right(mask, fresh), fresh, old))
        return tensordict
