"""Frame stacking with a skip: ``n_stack`` frames taken every ``n_skip`` steps (METHOD 5)."""

from __future__ import annotations

from typing import Literal

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite
from torchrl.envs.transforms import Transform

from tentarl.transforms._utils import leaf_spec, reset_mask, unbounded_like

__all__ = ["SkipFrameStack", "LAYOUTS"]

Layout = Literal["flat", "channels", "image"]
LAYOUTS: tuple[str, ...] = ("flat", "channels", "image")


class SkipFrameStack(Transform):
    """Stacks the frames ``t - (n_stack - 1) n_skip, ..., t - n_skip, t`` of one observation.

    The transform holds, per world, a history of the last ``(n_stack - 1) * n_skip + 1``
    frames (oldest first) in a registered buffer, so ``.to(device)`` and ``state_dict()`` carry
    it. At a (partial) reset the history of every world named by the ``"_reset"`` mask is
    filled with its first frame; other worlds keep theirs. The stacked frames are written in
    one of three layouts:

    - ``"flat"``: ``[*batch, n_stack * F]`` (for fully connected networks);
    - ``"channels"``: ``[*batch, n_stack, F]`` (Conv1d; frames are channels). A frame with
      several dimensions ``[C, ...]`` gives ``[*batch, n_stack * C, ...]``;
    - ``"image"``: ``[*batch, 1, n_stack, F]`` (Conv2d over a one-channel image; 1-D frames only).

    The output spec keeps the input's bounds (a ``Bounded`` input in ``[0, 1]`` gives a
    ``Bounded`` stack in ``[0, 1]``).

    On stored data (a replay-buffer sample or a collector batch ``[..., T]``, time the last
    batch dimension), calling the transform stacks along time without touching the env history,
    as TorchRL's ``CatFrames`` does: an episode starts at the first step of the sample, after
    every ``("next", done_key)`` and wherever ``"is_init"`` is set, and frames before the start
    of an episode are its first frame (what the env-side history holds after a reset). Both
    ``in_key`` and ``("next", in_key)`` are stacked when present.

    Args:
        n_stack: number of frames kept in the output (>= 1).
        n_skip: steps between two kept frames (>= 1); ``n_skip = 1`` is a plain frame stack.
        layout: ``"flat"``, ``"channels"`` or ``"image"``.
        in_key: the observation to stack.
        out_key: where the stack goes (defaults to ``f"{in_key}_stack"``).
        done_key: the end-of-episode flag that delimits episodes on stored data.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from tentarl.transforms import SkipFrameStack
        >>> t = SkipFrameStack(3, 2, layout="channels", in_key="obs", out_key="stack")
        >>> td = TensorDict({"obs": torch.zeros(2, 4)}, batch_size=[2])
        >>> out = t._reset(td, td.clone())           # both worlds start from frame 0
        >>> for step in range(1, 5):
        ...     out = t._call(TensorDict({"obs": torch.full((2, 4), float(step))}, [2]))
        >>> out["stack"][0, :, 0].tolist()             # frames t-4, t-2, t
        [0.0, 2.0, 4.0]
        >>> reset = TensorDict({"_reset": torch.tensor([[True], [False]])}, [2])
        >>> out = t._reset(reset, TensorDict({"obs": torch.full((2, 4), 9.0)}, [2]))
        >>> out["stack"][0, :, 0].tolist(), t.history[1, :, 0].tolist()
        ([9.0, 9.0, 9.0], [0.0, 1.0, 2.0, 3.0, 4.0])

        On stored data, a trajectory ``[T = 5]`` whose first episode ends at step 2:

        >>> frames = torch.arange(5.0)[:, None]
        >>> done = torch.tensor([False, False, True, False, False])[:, None]
        >>> data = TensorDict({"obs": frames, ("next", "obs"): frames + 1, ("next", "done"): done}, [5])
        >>> t(data)["stack"][:, :, 0].tolist()        # frames t-4, t-2, t within each episode
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [3.0, 3.0, 3.0], [3.0, 3.0, 4.0]]
    """

    def __init__(
        self,
        n_stack: int,
        n_skip: int = 1,
        *,
        layout: Layout = "flat",
        in_key: str | tuple[str, ...] = "occupancy",
        out_key: str | tuple[str, ...] | None = None,
        done_key: str | tuple[str, ...] = "done",
    ) -> None:
        for name, value in (("n_stack", n_stack), ("n_skip", n_skip)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"SkipFrameStack: {name} must be an int >= 1, got {value!r}")
        if layout not in LAYOUTS:
            raise ValueError(f"SkipFrameStack: unknown layout {layout!r}; known: {list(LAYOUTS)}")
        if out_key is None:
            out_key = f"{in_key}_stack" if isinstance(in_key, str) else (*in_key[:-1], f"{in_key[-1]}_stack")
        super().__init__(in_keys=[in_key], out_keys=[out_key])
        self.n_stack = n_stack
        self.n_skip = n_skip
        self.layout = layout
        self.done_key = done_key
        self.register_buffer("history", None)

    @property
    def history_length(self) -> int:
        """Frames held per world: ``(n_stack - 1) * n_skip + 1``."""
        return (self.n_stack - 1) * self.n_skip + 1

    # -- shapes --------------------------------------------------------------------------
    def _out_shape(self, frame_shape: torch.Size) -> torch.Size:
        n = self.n_stack
        if self.layout == "flat":
            numel = 1
            for s in frame_shape:
                numel *= s
            return torch.Size([n * numel])
        if self.layout == "channels":
            if len(frame_shape) == 1:
                return torch.Size([n, frame_shape[0]])
            return torch.Size([n * frame_shape[0], *frame_shape[1:]])
        if len(frame_shape) != 1:
            raise ValueError(
                f"SkipFrameStack: layout 'image' needs 1-D frames, {self.in_keys[0]!r} has frames "
                f"of shape {tuple(frame_shape)}; use layout 'channels'"
            )
        return torch.Size([1, n, frame_shape[0]])

    def _arrange(self, stacked: torch.Tensor, nbatch: int) -> torch.Tensor:
        batch = stacked.shape[:nbatch]
        return stacked.reshape(*batch, *self._out_shape(stacked.shape[nbatch + 1 :]))

    def _output(self, nbatch: int) -> torch.Tensor:
        stacked = self.history[(slice(None),) * nbatch + (slice(None, None, self.n_skip),)]
        return self._arrange(stacked, nbatch)

    # -- TorchRL hooks -------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        frame = tensordict_reset.get(self.in_keys[0])
        batch = tensordict_reset.batch_size
        nb = len(batch)
        mask = reset_mask(tensordict, batch, frame.device)
        fresh = frame.unsqueeze(nb).expand(*batch, self.history_length, *frame.shape[nb:])
        if (
            self.history is None
            or self.history.shape[:nb] != batch
            or self.history.shape[nb + 1 :] != frame.shape[nb:]
            or self.history.device != frame.device
        ):
            self.history = fresh.clone()
        else:  # one masked write, whatever the mask holds (reading mask.all() would wait for the device)
            m = mask.reshape(*batch, *([1] * (self.history.ndim - nb)))
            self.history = torch.where(m, fresh, self.history)
        tensordict_reset.set(self.out_keys[0], self._output(nb))
        return tensordict_reset

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        frame = next_tensordict.get(self.in_keys[0])
        nb = next_tensordict.batch_dims
        if self.history is None:
            raise RuntimeError("SkipFrameStack: step before the first reset (no history yet)")
        if self.history.shape[:nb] != frame.shape[:nb] or self.history.shape[nb + 1 :] != frame.shape[nb:]:
            raise RuntimeError(
                f"SkipFrameStack: frame of shape {tuple(frame.shape)} does not match the history "
                f"{tuple(self.history.shape)}; reset the environment first"
            )
        self.history = torch.cat([self.history.narrow(nb, 1, self.history_length - 1), frame.unsqueeze(nb)], nb)
        next_tensordict.set(self.out_keys[0], self._output(nb))
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Stacks stored data ``[..., T]`` along time (see the class docstring); no env history."""
        if not tensordict.batch_dims:
            raise ValueError("SkipFrameStack on stored data needs a time dimension: a batch [..., T]")
        nb = tensordict.batch_dims
        T = tensordict.batch_size[-1]
        done_key = ("next", *((self.done_key,) if isinstance(self.done_key, str) else self.done_key))
        done = tensordict.get(done_key, None)
        if done is None:
            raise KeyError(f"SkipFrameStack on stored data needs {done_key!r} to delimit episodes")
        done = done.reshape(*tensordict.batch_size, -1).any(-1).to(torch.bool)
        start = torch.zeros_like(done)
        start[..., 0] = True
        start[..., 1:] |= done[..., :-1]
        is_init = tensordict.get("is_init", None)
        if is_init is not None:
            start |= is_init.reshape(*tensordict.batch_size, -1).any(-1).to(torch.bool)
        steps = torch.arange(T, device=done.device).expand_as(done)
        first = torch.where(start, steps, torch.zeros_like(steps)).cummax(dim=-1).values  # episode start of t
        lags = torch.arange(self.n_stack - 1, -1, -1, device=done.device) * self.n_skip  # oldest first
        in_key, out_key = self.in_keys[0], self.out_keys[0]
        frames = tensordict.get(in_key, None)
        if frames is not None:
            index = torch.maximum(steps[..., None] - lags, first[..., None])  # [..., T, n_stack]
            tensordict.set(out_key, self._gather(frames, index, nb))
        nkey = ("next", *((in_key,) if isinstance(in_key, str) else in_key))
        nxt = tensordict.get(nkey, None)
        if nxt is not None:
            if frames is None:
                raise KeyError(f"SkipFrameStack on stored data: {nkey!r} needs {in_key!r} for its older frames")
            # the stack after step t: frame t+1 is the next observation, older ones are stored frames
            index = torch.maximum(steps[..., None] + 1 - lags, first[..., None]).clamp(max=T - 1)
            older = self._gather(frames, index, nb, arrange=False)
            latest = nxt.unsqueeze(nb)
            stacked = torch.cat([older.narrow(nb, 0, self.n_stack - 1), latest], nb)
            nout = ("next", *((out_key,) if isinstance(out_key, str) else out_key))
            tensordict.set(nout, self._arrange(stacked, nb))
        return tensordict

    def _gather(self, frames: torch.Tensor, index: torch.Tensor, nb: int, *, arrange: bool = True) -> torch.Tensor:
        """``frames[..., index[..., t, k], ...]`` along the time dimension ``nb - 1``: ``[..., T, n_stack, *F]``."""
        fshape = frames.shape[nb:]
        flat = index.reshape(*index.shape[:-2], -1)  # [..., T * n_stack]
        idx = flat.reshape(*flat.shape, *([1] * len(fshape))).expand(*flat.shape, *fshape)
        out = frames.gather(nb - 1, idx).reshape(*index.shape, *fshape)
        return self._arrange(out, nb) if arrange else out

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        spec = leaf_spec(observation_spec, self.in_keys[0])
        nb = len(observation_spec.shape)
        frame_shape = spec.shape[nb:]
        out_shape = (*observation_spec.shape, *self._out_shape(frame_shape))
        if isinstance(spec, Bounded):  # the bounds of every frame, stacked like the frames
            def stack(bound: torch.Tensor) -> torch.Tensor:
                full = bound.expand(spec.shape).unsqueeze(nb)
                return self._arrange(full.expand(*spec.shape[:nb], self.n_stack, *frame_shape), nb).clone()

            observation_spec[self.out_keys[0]] = Bounded(
                low=stack(spec.space.low), high=stack(spec.space.high), shape=out_shape, dtype=spec.dtype,
                device=spec.device,
            )
        else:
            observation_spec[self.out_keys[0]] = unbounded_like(spec, out_shape)
        return observation_spec

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(n_stack={self.n_stack}, n_skip={self.n_skip}, "
            f"layout={self.layout!r}, in_key={self.in_keys[0]!r}, out_key={self.out_keys[0]!r})"
        )
