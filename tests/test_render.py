"""Renderer: every map renders to a PNG; frames with all overlays; an episode GIF is written."""

from __future__ import annotations

import pytest
import torch
from PIL import Image

from tentarl.render import figure_to_array, main, render_frame, render_map, save_episode_gif, save_png, scenario_view
from tentarl.sim.maps import list_maps, load_map
from tentarl.sim.pedestrians import PedestrianSimulator


@pytest.mark.parametrize("name", list_maps())
def test_every_map_renders_to_png(tmp_path, name):
    spec = load_map(name)
    path = save_png(render_map(spec, dpi=50), tmp_path / f"{name}.png")
    assert path.stat().st_size > 5_000
    img = Image.open(path)
    assert img.format == "PNG" and min(img.size) > 100


def test_map_image_shows_walls_and_regions():
    spec = load_map("t0s")
    img = figure_to_array(render_map(spec, figsize=(6, 5), dpi=60)).astype(int)
    wall = (abs(img - [0x4D, 0x4D, 0x4D]).sum(-1) < 20).mean()
    assert 0.05 < wall < 0.6  # wall blocks cover a visible part of the image
    assert len({tuple(p) for p in img.reshape(-1, 3)[::97].tolist()}) > 5


def test_frame_with_overlays_and_gif(tmp_path):
    spec = load_map("t2d")
    sim = PedestrianSimulator([spec])
    sim.reset(torch.tensor([True]), generator=torch.Generator().manual_seed(0))
    start, goal = spec.sample_start_goal(torch.Generator().manual_seed(0), 1)
    angles = torch.linspace(-3.1, 3.1, 36)
    frames = []
    path = [start[0, :2].tolist()]
    for k in range(4):
        sim.step(0.15)
        pose = start[0] + torch.tensor([0.1 * k, 0.0, 0.0])
        path.append(pose[:2].tolist())
        hits = torch.stack([pose[0] + 2 * angles.cos(), pose[1] + 2 * angles.sin()], -1)
        hits[0] = float("inf")  # a beam without return is skipped
        frames.append(dict(robot_pose=pose, goal=goal[0], pedestrians=sim.state[0], pedestrians_active=sim.active[0],
                           lidar_points=hits, path=list(path)))
    ax = render_frame(spec, **frames[-1])
    assert save_png(ax, tmp_path / "frame.png").stat().st_size > 10_000
    gif = save_episode_gif(spec, frames, tmp_path / "episode.gif", dpi=40)
    img = Image.open(gif)
    assert img.format == "GIF" and img.n_frames == 4
    with pytest.raises(ValueError, match="frames"):
        save_episode_gif(spec, [], tmp_path / "empty.gif")


def test_cli_and_view(tmp_path):
    assert main(["--map", "m3", "--out", str(tmp_path / "m3.png")]) == 0
    assert (tmp_path / "m3.png").stat().st_size > 5_000
    (x0, x1), (y0, y1) = scenario_view(load_map("m3"))
    assert x0 < -9.5 and x1 > -4.0 and x1 < 5.0


def test_lidar_points_in_the_robot_frame_land_where_world_points_do():
    spec = load_map("t0s")
    pose = torch.tensor([0.0, 0.0, 1.5707963])
    local = torch.tensor([[1.0, 0.0, 0.17], [2.0, 0.0, 0.17], [float("nan"), 0.0, 0.17]])
    valid = torch.tensor([True, False, False])
    world = torch.tensor([[0.0, 1.0], [0.0, 2.0], [0.0, 0.0]])
    a = render_frame(spec, robot_pose=pose, lidar_points=local, lidar_valid=valid, lidar_frame="robot")
    b = render_frame(spec, robot_pose=pose, lidar_points=world[:1])
    pa, pb = a.collections[-1].get_offsets(), b.collections[-1].get_offsets()
    assert pa.shape == (1, 2) and abs(pa - pb).max() < 1e-6
    with pytest.raises(ValueError, match="lidar_frame"):
        render_frame(spec, lidar_points=local, lidar_frame="sensor")
