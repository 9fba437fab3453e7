"""The Python snippets of the docs run as written (each page's blocks in order, one namespace)."""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = ["method.md", "environment.md", "maps.md", "transforms.md", "recipes.md", "evaluation.md"]


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.parametrize("page", PAGES)
def test_doc_snippets_run(page):
    blocks = python_blocks((DOCS / page).read_text())
    assert blocks, f"{page} has no python snippet"
    namespace: dict = {}
    for i, block in enumerate(blocks):
        code = compile(block, f"{page}[block {i}]", "exec")
        exec(code, namespace)  # noqa: S102 - the docs' own examples
    if page == "recipes.md":  # the training snippet trains in a fresh folder (a used one would resume)
        summary = namespace["summary"]
        assert not summary["resumed"] and summary["frames"] >= 4096


def test_the_protocol_table_states_the_protocol_files_numbers():
    from tentarl.training import load_config

    table = (DOCS / "recipes.md").read_text().split("## Protocols", 1)[1].split("##", 1)[0]
    rows = {line.split("|")[1].strip(): line for line in table.splitlines() if line.startswith("| ")}
    worlds, social = (load_config(["protocol=worlds"]), load_config(["protocol=worlds_social"]))
    assert f"observation.subgoal={worlds.observation.subgoal}" in rows["target"]
    assert f"{worlds.total_frames:,}" in rows["frames"]
    assert f"`{worlds.ppo.name}` / `worlds`" in rows["PPO set / curriculum"]
    assert len(worlds.curriculum.worlds.families) == 7 and "seven families" in rows["PPO set / curriculum"]
    env = social.env
    assert env.pedestrians_react_to_robot and env.pedestrians_react_probability == 0.5
    assert "half of the episodes" in rows["walkers"]
    assert f"{env.personal_space_weight} per step at contact, linear to 0 at {env.personal_space_distance} m" in rows["reward"]
    draws = len(social.curriculum.worlds.families) + len(social.curriculum.worlds.maps)
    assert social.curriculum.worlds.weights is None  # uniform over the families and maps
    assert social.curriculum.worlds.maps == ("t2d",) and draws == 8 and "one draw in eight" in rows["training maps"]
