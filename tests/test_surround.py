"""``observation.surround_sectors``: the nearest LiDAR return per sector around the robot, read by
the policy beside the paper's inputs, from the transform to training, evaluation and export."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from tentarl.transforms import LaserSectors, ObservationConfig, beam_sectors, sector_ranges

ANGLES = torch.linspace(-math.pi, math.pi, 361)[:-1]  # beam k at -pi + k degrees
TINY = ["ppo.num_envs=2", "ppo.frames_per_batch=16", "ppo.minibatch_size=8", "ppo.epochs=1",
        "progress=false", "checkpoint_interval=1"]


def test_sectors_go_round_from_behind_counter_clockwise():
    sector = beam_sectors(ANGLES, 4)
    # behind-right, right-front, front-left, left-behind: 90 beams each
    assert torch.equal(sector, torch.arange(360) // 90)
    yaws = torch.tensor([math.pi - 1e-3, -math.pi / 2 + 0.1, 0.1, math.pi / 2 + 0.1])
    assert beam_sectors(torch.cat([yaws, ANGLES]), 4)[:4].tolist() == [3, 1, 2, 3]


def test_each_sector_holds_its_nearest_return():
    ranges = torch.full((3, 360), float("inf"))
    ranges[0, 0] = 0.7            # straight behind: sector 0 of 8
    ranges[0, 180] = 2.1          # straight ahead: the first beam of sector 4
    ranges[0, 181] = 1.4          # nearer, same sector
    ranges[1, 90] = float("nan")  # a dropped beam counts as range_min
    ranges[1, 300] = 9.0          # beyond range: no return
    ranges[2] = 0.05              # below range_min everywhere
    out = sector_ranges(ranges, beam_sectors(ANGLES, 8), sectors=8, range_min=0.12, range_max=3.5)
    assert out.shape == (3, 8) and out.dtype == torch.float32
    expected = torch.ones(3, 8)
    expected[0, 0], expected[0, 4] = 0.7 / 3.5, 1.4 / 3.5
    expected[1, 2] = 0.12 / 3.5
    expected[2] = 0.12 / 3.5
    torch.testing.assert_close(out, expected)


def test_a_sector_without_beams_is_refused_naming_it():
    front_half = torch.linspace(-math.pi / 2, math.pi / 2 - 0.01, 180)
    with pytest.raises(ValueError, match=r"sectors=4: no LiDAR beam falls into sector\(s\) \[0, 3\]"):
        LaserSectors(front_half, sectors=4, range_min=0.12, range_max=3.5)
    with pytest.raises(ValueError, match="sectors=8"):
        beam_sectors(torch.tensor([0.0, 1.0]), 8)
    with pytest.raises(ValueError, match="sectors must be an int >= 1"):
        beam_sectors(ANGLES, 0)
    with pytest.raises(ValueError, match="observation.surround_sectors: must be an int >= 0"):
        ObservationConfig(surround_sectors=-1)
    t = LaserSectors(ANGLES, sectors=8, range_min=0.12, range_max=3.5)
    with pytest.raises(ValueError, match="built for 360 beams, got 90"):
        t(TensorDict({("sensors", "lidar_ranges"): torch.ones(1, 90)}, [1]))


def test_the_policy_env_stacks_the_sectors_of_its_own_lidar():
    from tentarl.envs import make_env
    from tentarl.training.config import recipe_config

    cfg = recipe_config("tentabot_fc", overrides=["observation.surround_sectors=8", "observation.drop_raw=false"])
    assert cfg.observation.vector_keys == ("target", "previous_action", "surround")
    env = make_env(map="m5", num_envs=2, seed=3, recipe=cfg)
    td = env.reset()
    n_stack = cfg.observation.n_stack
    assert td["surround"].shape == (2, n_stack * 8)
    lidar = env.base_env.lidar
    sector = beam_sectors(lidar.angles, 8)
    for _ in range(6):
        td.set("action", torch.randint(0, int(env.action_spec.space.n), (2,)))
        td = env.step(td)["next"]
    now = sector_ranges(td["sensors", "lidar_ranges"], sector, sectors=8, range_min=float(lidar.range_min),
                        range_max=float(lidar.range_max))
    torch.testing.assert_close(td["surround"].view(2, n_stack, 8)[:, -1], now)  # the newest frame is last
    assert (now < 1).any(), "M5's walls are within the LiDAR's range somewhere around the robot"
    env.close()


# an input beside the paper's: the all-round sectors, and the walkers (observation.walkers, a
# perfect people tracker's output; tests/test_privileged_critic.py has its geometry)
EXTRA_INPUTS = [("observation.surround_sectors=8", "surround", 5 * 8, "t0s"), ("observation.walkers=3", "walkers", 15, "t0d"),
                ("observation.walkers=3 observation.walkers_source=lidar", "walkers", 15, "t0d"),
                ("observation.walkers=3 observation.walkers_source=lidar_map observation.tracker.gate=0.5", "walkers", 15,
                 "t0d"),
                ("observation.walkers=3 observation.walkers_source=lidar_map observation.walkers_stack=3 "
                 "observation.walkers_skip=2", "walkers", 45, "t0d"),
                ("observation.walkers=3 observation.walkers_source=lidar_map observation.walkers_forecast=[10,20]",
                 "walkers_forecast", 12, "t0d")]


@pytest.mark.parametrize(("override", "key", "size", "map_name"), EXTRA_INPUTS,
                         ids=["surround", "walkers", "tracked_walkers", "detected_walkers", "detected_walkers_stacked",
                              "detected_walkers_forecast"])
def test_a_policy_with_an_extra_input_trains_evaluates_and_exports(tmp_path, override, key, size, map_name):
    from tentarl.evaluation.cli import evaluate
    from tentarl.export import export_policy
    from tentarl.models import PolicySpec
    from tentarl.training import load_checkpoint, load_config, train

    run = tmp_path / "run"
    config = load_config(["recipe=tentabot_fc", *override.split(), f"curriculum.stages=[{map_name}]", "total_frames=32",
                          *TINY])
    train(config, output_dir=run)
    state = load_checkpoint(run / "checkpoint.pt")
    spec = PolicySpec.from_plain(state["policy_spec"])
    assert spec.observation == config.observation  # what evaluation and export rebuild the inputs from
    extra = ("walkers",) if key == "walkers_forecast" else ()  # the forecast comes with the slots it forecasts
    assert spec.vector_keys == ("target", "previous_action", *extra, key)
    assert spec.input_shapes[key] == [size]
    assert spec.vector_dim == 2 + 2 + size + sum(spec.input_shapes[k][0] for k in extra)
    out = evaluate([f"policy={run}", f"maps=[{map_name}]", "episodes=1", "max_steps=3", "plots=false",
                    f"output_dir={tmp_path / 'eval'}"])
    assert out is not None
    from tentarl.export import onnx_available

    written = export_policy(str(run), output_dir=tmp_path / "export", onnx=None)
    policy = torch.jit.load(written["torchscript"])
    net = spec.make_policy_net()
    net.load_state_dict(state["policy"])
    inputs = tuple(torch.rand(3, *spec.input_shapes[k], generator=torch.Generator().manual_seed(i))
                   for i, k in enumerate(spec.in_keys))
    _, logits = policy(*inputs)
    with torch.no_grad():
        expected = net(*inputs)
    torch.testing.assert_close(logits, expected)
    if onnx_available():
        ort = pytest.importorskip("onnxruntime")
        session = ort.InferenceSession(written["onnx"], providers=["CPUExecutionProvider"])
        names = [i.name for i in session.get_inputs()]
        assert names == ["frames", "target", "previous_action", *extra, key]
        _, onnx_logits = session.run(None, {n: x.numpy() for n, x in zip(names, inputs)})
        torch.testing.assert_close(torch.from_numpy(onnx_logits), expected, rtol=1e-4, atol=1e-4)
    # a spec whose vectors disagree with its observation is refused
    data = state["policy_spec"] | {"vector_keys": ["target", "previous_action"]}
    with pytest.raises(ValueError, match="differ from those its observation gives"):
        PolicySpec.from_plain(data)
