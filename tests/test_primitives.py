"""Motion primitives: index convention, kinematics against closed forms, presets, errors."""

import math

import pytest
import torch

from tentarl.primitives import (
    ROBOT_PRESETS,
    DifferentialDrive,
    Holonomic,
    MotionPrimitives,
    PrimitiveConfig,
    velocity_action_table,
)


def test_index_convention_v_major_ascending():
    t = velocity_action_table(v_min=0.01, v_max=0.5, n_v=5, w_max=2.0, n_w=21, dtype=torch.float64)
    assert t.shape == (105, 2)
    v = torch.linspace(0.01, 0.5, 5, dtype=torch.float64)
    w = torch.linspace(-2.0, 2.0, 21, dtype=torch.float64)
    for i_v in range(5):
        for i_w in range(21):
            j = i_v * 21 + i_w
            assert t[j, 0] == pytest.approx(float(v[i_v]))
            assert t[j, 1] == pytest.approx(float(w[i_w]), abs=1e-12)
    assert float(t[10, 1]) == 0.0  # the middle column is exactly straight


def test_unicycle_matches_closed_form_arc():
    v, w, t_h = 0.4, 0.8, 5.0
    s = DifferentialDrive(sample_height=0.17).rollout(
        torch.tensor([[v, w]], dtype=torch.float64), horizon=t_h, dt=0.0005, num_samples=10
    )
    times = torch.arange(1, 11, dtype=torch.float64) * t_h / 10
    r = v / w
    x = r * torch.sin(w * times)
    y = r * (1 - torch.cos(w * times))
    assert torch.allclose(s[0, :, 0], x, atol=2e-3) and torch.allclose(s[0, :, 1], y, atol=2e-3)
    assert torch.all(s[0, :, 2] == 0.17)
    assert s[0, -1, 0] == pytest.approx(float(x[-1]), abs=2e-3)  # the last sample is at t_h


def test_holonomic_and_action_dim_checks():
    s = Holonomic().rollout(torch.tensor([[0.3, -0.2, 0.0]]), horizon=1.0, dt=0.01, num_samples=5)
    assert torch.allclose(s[0, -1], torch.tensor([0.3, -0.2, 0.0]), atol=1e-5)
    with pytest.raises(ValueError, match=r"shape \[K, 2\]"):
        DifferentialDrive().rollout(torch.zeros(3, 3), horizon=1.0, dt=0.1, num_samples=2)
    with pytest.raises(ValueError, match="horizon must be a finite positive"):
        DifferentialDrive().rollout(torch.zeros(3, 2), horizon=-1.0, dt=0.1, num_samples=2)
    with pytest.raises(ValueError, match="num_samples must be a positive int"):
        DifferentialDrive().rollout(torch.zeros(3, 2), horizon=1.0, dt=0.1, num_samples=0)


def test_max_path_length_caps_travel():
    s = DifferentialDrive().rollout(torch.tensor([[1.0, 0.0]]), horizon=10.0, dt=0.01, num_samples=10, max_path_length=3.0)
    assert float(s[0, :, 0].max()) <= 3.0 + 1e-9
    assert float(s[0, -1, 0]) == pytest.approx(3.0, abs=0.011)


def test_presets():
    tb = MotionPrimitives.from_preset("turtlebot3")
    assert (tb.num_trajectories, tb.num_samples) == (105, 20)
    assert tb.rest_action_index == tb.action_index(i_v=0, i_w=10)
    assert tb.actions[tb.rest_action_index].tolist() == pytest.approx([0.01, 0.0])
    # 8 s horizon at 0.5 m/s: the fastest straight primitive ends 4 m ahead
    assert tb.samples[tb.action_index(i_v=4, i_w=10), -1, 0] == pytest.approx(4.0, abs=1e-4)
    assert tb.path_lengths.max() == pytest.approx(4.0, abs=1e-3)
    st = MotionPrimitives.from_preset("stretch")
    assert st.num_trajectories == 189
    assert set(ROBOT_PRESETS) == {"turtlebot3", "turtlebot3_reverse", "stretch"}
    # the reversing turtlebot: the paper's five forward speeds and two backward ones, the same rest action
    rv = MotionPrimitives.from_preset("turtlebot3_reverse")
    speeds = sorted(set(rv.actions[:, 0].tolist()))
    assert speeds == pytest.approx([-0.235, -0.1125] + sorted(set(tb.actions[:, 0].tolist())), abs=1e-6)
    assert rv.num_trajectories == 147 and rv.actions[rv.rest_action_index].tolist() == pytest.approx([0.01, 0.0])
    back = rv.samples[rv.action_index(i_v=0, i_w=10), -1]
    assert back[0] == pytest.approx(-0.235 * 8.0, abs=1e-4) and back[1] == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError, match="unknown robot preset 'roomba'"):
        MotionPrimitives.from_preset("roomba")
    with pytest.raises(ValueError, match="outside"):
        tb.action_index(i_v=5, i_w=0)


def test_table_errors():
    with pytest.raises(ValueError, match="n_v must be a positive int"):
        velocity_action_table(v_min=0, v_max=1, n_v=0, w_max=1, n_w=3)
    with pytest.raises(ValueError, match=r"v_max \(0.1\) must be >= v_min \(0.5\)"):
        velocity_action_table(v_min=0.5, v_max=0.1, n_v=2, w_max=1, n_w=3)
    with pytest.raises(ValueError, match="n_v \\* n_w = 6 but the table has 5 rows"):
        MotionPrimitives(torch.zeros(5, 2), torch.zeros(5, 3, 3), 2, 3)
    cfg = PrimitiveConfig(n_v=2, v_min=0.1, v_max=0.2, n_w=1, w_max=0.0, horizon=1.0, num_samples=3)
    p = MotionPrimitives.build(cfg)
    assert p.samples.shape == (2, 3, 3) and math.isclose(float(p.actions[0, 1]), 0.0)
