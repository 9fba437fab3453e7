"""How often a policy drives backwards: the share of its actions with ``v < 0`` on procedural worlds.

For a robot whose action table has backward rows (``robot=turtlebot3_reverse``). The policy runs
deterministically on the first ``--worlds`` of every fourth world of each family of ``suite=procedural``
(test seeds), ``--episodes`` worlds of the env per map, up to ``--max-steps`` steps, and the table
counts the actions of worlds whose first episode has not ended.

    python tools/backward_share.py runs/tentabot_1dcnn_fc-worlds_patrol_surround_reverse-seed0
    python tools/backward_share.py RUN --families corridor office crowd --worlds 5 --episodes 4
"""

from __future__ import annotations

import argparse
import sys

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp


def backward_share(policy: str, family: str, *, worlds: int, episodes: int, max_steps: int) -> tuple[int, int]:
    """(backward actions, all actions) of ``policy`` on ``family``'s worlds."""
    from tentarl.evaluation import resolve_policy
    from tentarl.evaluation.suites import load_suite

    source = resolve_policy(policy)
    part, _ = load_suite("procedural").only([family])  # an unknown family is named here
    names = [m.name for m in part.maps][::4][:worlds]
    env = source.make_env(names, num_envs=len(names) * episodes, seed=0, max_steps=max_steps)
    actor = source.make_policy(env)
    speeds = env.base_env.primitives.actions[:, 0]
    td = env.reset()
    alive = torch.ones(env.batch_size[0], dtype=torch.bool)
    back = total = 0
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(max_steps):
            td = actor(td)
            action = td["action"]
            index = action.argmax(-1) if action.ndim > 1 else action  # one-hot or index
            back += int(((speeds[index] < 0) & alive).sum())
            total += int(alive.sum())
            out = env.step(td)
            alive &= ~out["next", "done"].reshape(-1)
            if not alive.any():
                break
            td = step_mdp(out)
    return back, total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy", help="a run folder, checkpoint or pretrained:<name>")
    parser.add_argument("--families", nargs="+", default=["corridor", "office", "crowd"])
    parser.add_argument("--worlds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--max-steps", type=int, default=400)
    args = parser.parse_args(argv)
    try:
        rows = [(f, *backward_share(args.policy, f, worlds=args.worlds, episodes=args.episodes,
                                    max_steps=args.max_steps)) for f in args.families]
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print("| family | backward actions | actions | share |\n|---|---|---|---|")
    for family, back, total in rows:
        print(f"| {family} | {back} | {total} | {back / max(total, 1):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
