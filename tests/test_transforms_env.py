"""Every recipe's observation pipeline on the real NavigationEnv: specs, reset and steps."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from tentarl.training import list_recipes, load_config, make_training_env


@pytest.mark.parametrize("recipe", list_recipes())
def test_recipe_pipeline_passes_check_env_specs(recipe):
    torch.manual_seed(0)
    cfg = load_config([f"recipe={recipe}"])
    env = make_training_env(cfg, "t0s", num_envs=2, seed=0)
    check_env_specs(env, seed=None)
    td = env.rollout(4, break_when_any_done=False)
    obs = td["next", "observation"]
    assert obs.shape[:2] == (2, 4) and torch.isfinite(obs).all()
    for part in (td, td["next"]):  # raw sensor leaves are dropped (an empty node may remain)
        assert not list(part.get("sensors", td.empty()).keys(True, True))
    # at reset the previous action is the rest action, the target is finite
    first = env.reset()
    rest = env.base_env.primitives.actions[env.base_env.primitives.rest_action_index]
    torch.testing.assert_close(first["previous_action"], rest.expand(2, 2))
    assert torch.isfinite(first["target"]).all()
