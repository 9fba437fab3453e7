"""tentarl-replay: ROS 1 / ROS 2 bags written with rosbags from MuJoCo episodes, read back, and
the policy's actions checked against the policy run directly on the same tensors."""

from __future__ import annotations

import csv
import json
import math

import pytest
import torch

pytest.importorskip("rosbags")

from tentarl.replay import BagError, read_bag, record_bag, replay  # noqa: E402
from tentarl.replay.cli import replay_cli  # noqa: E402

STEPS = 26  # > (n_stack - 1) * n_skip + 1 = 21: the frame stack fills with real history


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return {
        "ros1": record_bag(root / "episode.bag", ros=1, steps=STEPS, seed=3),
        "ros2": record_bag(root / "episode_ros2", ros=2, steps=STEPS, seed=3, cloud=True),
    }


def _goal(scans):
    return [float(scans.pose[-1, 0]) + 0.5, float(scans.pose[-1, 1])]


def test_ros1_and_ros2_bags_read_the_same(bags):
    a = read_bag(bags["ros1"])
    b = read_bag(bags["ros2"], cloud_topic="/camera/depth/points")
    assert a.num_scans == b.num_scans == STEPS
    assert a.topics == {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
                        "/tf_static": "tf2_msgs/msg/TFMessage"}
    torch.testing.assert_close(a.ranges, b.ranges, equal_nan=True)
    torch.testing.assert_close(a.pose, b.pose)
    torch.testing.assert_close(a.points, b.points)
    assert (a.odom_frame, a.base_frame, a.scan_frame) == ("odom", "base_link", "base_scan")
    assert b.cloud_points is not None and bool(b.cloud_valid.any())
    torch.testing.assert_close(a.times[1] - a.times[0], torch.tensor(0.15, dtype=torch.float64))


def test_bag_points_are_the_env_lidar_points(bags):
    """The scan -> points conversion with the /tf_static mount reproduces the env's own points in R."""
    from tentarl.envs import make_env

    scans = read_bag(bags["ros1"])
    from tentarl.planners import make_planner

    env = make_env(map="t0s", num_envs=1, seed=3, use_depth_camera=False)
    planner = make_planner("tentabot_heuristic", env)
    td = env.reset()
    for t in range(4):
        valid = td["sensors", "lidar_valid"][0]
        assert torch.equal(scans.valid[t], valid)
        torch.testing.assert_close(scans.points[t][valid], td["sensors", "lidar_points"][0][valid], atol=2e-5, rtol=0)
        torch.testing.assert_close(scans.pose[t], td["robot_pose"][0], atol=1e-5, rtol=0)
        with torch.no_grad():
            td = env.step(planner(td))["next"]
    env.close()


def _direct_actions(source, frames_per_scan, scans, goal):
    """Runs the policy network on hand-built inputs: stack, target, previous action."""
    from tentarl.primitives import MotionPrimitives
    from tentarl.transforms.robot_state import goal_in_robot_frame

    spec = source.spec
    obs = spec.observation
    net = spec.make_policy_net()
    net.load_state_dict(source._state["policy"])
    net.eval()
    prims = MotionPrimitives.from_preset(spec.robot)
    history = (obs.n_stack - 1) * obs.n_skip
    previous = prims.actions[prims.rest_action_index].to(torch.float32)
    out = []
    for t in range(scans.num_scans):
        idx = [max(t - history + i * obs.n_skip, 0) for i in range(obs.n_stack)]
        frames = torch.cat([frames_per_scan[i] for i in idx]).unsqueeze(0)
        target = goal_in_robot_frame(scans.pose[t:t + 1], torch.tensor([goal], dtype=torch.float32))
        with torch.no_grad():
            a = int(net(frames, target, previous.unsqueeze(0)).argmax(-1))
        out.append(a)
        previous = prims.actions[a].to(torch.float32)
    return out


def _read_actions(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def test_tentabot_replay_matches_the_policy_on_the_same_points(bags, tmp_path):
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.transforms import OccupancyEncoder

    scans = read_bag(bags["ros1"])
    goal = _goal(scans)
    result = replay(bags["ros1"], policy="pretrained:tentabot_fc", goal=goal, output_dir=tmp_path, plot=False)
    source = resolve_policy("pretrained:tentabot_fc")
    obs = source.spec.observation
    encoder = OccupancyEncoder.from_preset("turtlebot3", mode=obs.occupancy_mode, sensors=("lidar",),
                                           min_height=obs.min_height, sigma_max=obs.sigma_max)
    H = [encoder.encode(scans.points[t:t + 1], scans.valid[t:t + 1])[0] for t in range(scans.num_scans)]
    torch.testing.assert_close(result.occupancy, torch.stack(H))
    assert result.actions.tolist() == _direct_actions(source, H, scans, goal)
    rows = _read_actions(result.files["actions_csv"])
    assert [int(r["action"]) for r in rows] == result.actions.tolist()
    assert len(rows[0]) == 5 + 105 and float(rows[1]["time"]) == pytest.approx(0.15)
    v, w = result.velocities[0].tolist()
    assert float(rows[0]["v"]) == pytest.approx(v, rel=1e-5) and float(rows[0]["w"]) == pytest.approx(w, abs=1e-6)


def test_laser_replay_matches_the_policy_on_the_same_ranges(bags, tmp_path):
    from tentarl.evaluation.policies import resolve_policy
    from tentarl.transforms.laser import normalize_scan

    scans = read_bag(bags["ros2"])
    goal = _goal(scans)
    result = replay(bags["ros2"], policy="pretrained:laser_fc", goal=goal, output_dir=tmp_path, plot=False)
    source = resolve_policy("pretrained:laser_fc")
    obs = source.spec.observation
    r = scans.ranges.clone()
    r = torch.where(r > 3.5, torch.full_like(r, math.inf), r)
    r = torch.where(r < 0.12, torch.full_like(r, math.nan), r)
    frames = [normalize_scan(r[t], range_min=0.12, range_max=3.5, downsample=obs.scan_downsample)
              for t in range(scans.num_scans)]
    assert result.actions.tolist() == _direct_actions(source, frames, scans, goal)


def test_cli_writes_actions_plot_and_summary(bags, tmp_path):
    scans = read_bag(bags["ros2"], cloud_topic="/camera/depth/points")
    goal = _goal(scans)
    out = tmp_path / "out"
    result = replay_cli([f"bag={bags['ros2']}", "policy=pretrained:tentabot_fc", f"goal=[{goal[0]},{goal[1]}]",
                         f"output_dir={out}", "cloud_topic=/camera/depth/points"])
    assert sorted(p.name for p in out.iterdir()) == ["actions.csv", "replay.png", "summary.json"]
    assert len(_read_actions(out / "actions.csv")) == STEPS == len(result.actions)
    assert (out / "replay.png").stat().st_size > 10_000


def _fails(capsys, argv, *fragments):
    with pytest.raises(SystemExit) as exc:
        replay_cli(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    for fragment in fragments:
        assert fragment in err, err
    return err


def test_missing_topic_lists_the_bag_topics(bags, capsys):
    _fails(capsys, [f"bag={bags['ros1']}", "policy=tentabot_heuristic", "goal=[0,0]", "scan_topic=/front/scan"],
           "has no topic '/front/scan'", "its topics: {'/scan': 'sensor_msgs/msg/LaserScan'")


def test_topic_of_another_type_is_refused(bags, capsys):
    _fails(capsys, [f"bag={bags['ros1']}", "policy=tentabot_heuristic", "goal=[0,0]", "odom_topic=/scan"],
           "topic '/scan' holds sensor_msgs/msg/LaserScan, not nav_msgs/msg/Odometry")


def test_unreadable_message_is_named(tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp_path / "broken"
    with Writer(path, version=9) as w:
        c = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ts)
        w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        w.write(c, 1, b"\x00\x01\x00\x00garbage")
    with pytest.raises(BagError, match=r"message 0 of '/scan' \(sensor_msgs/msg/LaserScan\) could not be read"):
        read_bag(path)


def test_goal_outside_the_odometry_range(bags, capsys):
    scans = read_bag(bags["ros1"])
    far = float(scans.pose[:, 0].max()) + 50.0
    _fails(capsys, [f"bag={bags['ros1']}", "policy=tentabot_heuristic", f"goal=[{far},0]"],
           "is outside the range of the odometry frame 'odom'")


def test_bad_overrides_exit_2(capsys):
    _fails(capsys, ["bag=x.bag", "policy=dwa"], "missing required option(s) ['goal']")
    _fails(capsys, ["bag=x.bag", "policy=dwa", "goal=[1,1]", "scan_topik=/s"], "unknown option 'scan_topik'")
    _fails(capsys, ["bag=/no/such.bag", "policy=dwa", "goal=[1,1]"], "bag '/no/such.bag' does not exist")


def test_docs_page_snippet_runs():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "replay.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/replay.md", "exec"), namespace)  # noqa: S102 - the page's own example
    assert len(namespace["result"].actions) == namespace["scans"].num_scans


@pytest.mark.parametrize("policy", ["pretrained:laser_image_2dcnn_fc", "dwa"])
def test_other_policies_run_on_a_replay(bags, tmp_path, policy):
    scans = read_bag(bags["ros1"])
    result = replay(bags["ros1"], policy=policy, goal=_goal(scans), output_dir=tmp_path, plot=False)
    assert len(result.actions) == scans.num_scans and result.occupancy.shape == (scans.num_scans, 105)
    assert bool((result.occupancy >= 0).all() and (result.occupancy <= 1).all())


def _depth_bag(path, *, encoding="32FC1", wall=1.5):
    """A ROS 2 bag: 3 scans, odometry, a camera 0.1 m ahead / 0.3 m up looking forward (optical
    frame via /tf_static) and depth images of a flat wall ``wall`` metres in front of it."""
    import numpy as np
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    stamp = lambda t: T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int((t % 1) * 1e9))  # noqa: E731
    header = lambda t, f: T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=f)  # noqa: E731
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    h, w = 24, 32
    K = np.array([20.0, 0, 16.0, 0, 20.0, 12.0, 0, 0, 1.0])
    depth = np.full((h, w), wall, dtype="<f4")
    if encoding == "16UC1":
        depth = (depth * 1000).astype("<u2")
    with Writer(path, version=9) as wr:
        c = {n: wr.add_connection(n, t, typestore=ts) for n, t in [
            ("/scan", "sensor_msgs/msg/LaserScan"), ("/odom", "nav_msgs/msg/Odometry"),
            ("/tf_static", "tf2_msgs/msg/TFMessage"), ("/camera/depth/image_raw", "sensor_msgs/msg/Image"),
            ("/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo")]}
        # optical frame: z forward, x right, y down = rotation (-90 deg about z, then -90 deg about x)
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=header(1.0, "base_link"), child_frame_id="camera_optical",
            transform=T["geometry_msgs/msg/Transform"](translation=V3(x=0.1, y=0.0, z=0.3),
                                                       rotation=Q(x=-0.5, y=0.5, z=-0.5, w=0.5)))
        wr.write(c["/tf_static"], 1, ts.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=[tf]), "tf2_msgs/msg/TFMessage"))
        info = T["sensor_msgs/msg/CameraInfo"](
            header=header(1.0, "camera_optical"), height=h, width=w, distortion_model="plumb_bob", d=np.zeros(5),
            k=K, r=np.eye(3).reshape(-1), p=np.zeros(12), binning_x=0, binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
        wr.write(c["/camera/depth/camera_info"], 1, ts.serialize_cdr(info, "sensor_msgs/msg/CameraInfo"))
        for i in range(3):
            t = 1.0 + 0.1 * i
            ns = int(t * 1e9)
            scan = T["sensor_msgs/msg/LaserScan"](
                header=header(t, "base_link"), angle_min=0.0, angle_max=2 * math.pi * 359 / 360,
                angle_increment=2 * math.pi / 360, time_increment=0.0, scan_time=0.1, range_min=0.12, range_max=3.5,
                ranges=np.full(360, 2.0, dtype=np.float32), intensities=np.zeros(0, dtype=np.float32))
            wr.write(c["/scan"], ns, ts.serialize_cdr(scan, "sensor_msgs/msg/LaserScan"))
            odom = T["nav_msgs/msg/Odometry"](
                header=header(t, "odom"), child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=0.05 * i, y=0.0, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](
                    linear=V3(x=0.5, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)), covariance=np.zeros(36)))
            wr.write(c["/odom"], ns, ts.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
            img = T["sensor_msgs/msg/Image"](header=header(t, "camera_optical"), height=h, width=w, encoding=encoding,
                                             is_bigendian=0, step=w * depth.itemsize,
                                             data=np.frombuffer(depth.tobytes(), dtype=np.uint8))
            wr.write(c["/camera/depth/image_raw"], ns, ts.serialize_cdr(img, "sensor_msgs/msg/Image"))
    return path


@pytest.mark.parametrize("encoding", ["32FC1", "16UC1"])
def test_depth_image_becomes_points_in_the_base_frame(tmp_path, encoding):
    bag = _depth_bag(tmp_path / "depth", encoding=encoding)
    scans = read_bag(bag, cloud_topic="/camera/depth/image_raw", depth_stride=2)
    pts = scans.cloud_points[0][scans.cloud_valid[0]]
    assert pts.shape == (12 * 16, 3)
    # the wall is 1.5 m ahead of the camera (0.1 m ahead of the base): x = 1.6 in R
    torch.testing.assert_close(pts[:, 0], torch.full((len(pts),), 1.6), atol=1e-5, rtol=0)
    # pixel (u, v) = (0, 0): y = (16 - 0) * 1.5 / 20 to the left, z = 0.3 + 12 * 1.5 / 20 up
    torch.testing.assert_close(pts[0], torch.tensor([1.6, 1.2, 1.2]), atol=1e-5, rtol=0)
    assert float(pts[:, 1].min()) < 0 < float(pts[:, 1].max())


def test_depth_image_without_camera_info_is_refused(tmp_path):
    bag = _depth_bag(tmp_path / "depth")
    with pytest.raises(BagError, match=r"has no topic '/cam/info' \(sensor_msgs/msg/CameraInfo\)"):
        read_bag(bag, cloud_topic="/camera/depth/image_raw", camera_info_topic="/cam/info")


def test_depth_image_replay_runs_a_tentabot_policy(tmp_path):
    bag = _depth_bag(tmp_path / "depth")
    result = replay(bag, policy="pretrained:tentabot_fc", goal=[1.0, 0.0], output_dir=tmp_path / "out",
                    cloud_topic="/camera/depth/image_raw", plot=False)
    assert len(result.actions) == 3


def test_a_subgoal_policy_replays_with_the_goal_as_its_target(bags, tmp_path):
    """pretrained:tentabot_1dcnn_fc steers to a geodesic subgoal in training; a bag has no map, so
    replay gives it the goal and says so (it used to stop: 'observation.subgoal needs the env's maps')."""
    from tentarl.evaluation.policies import resolve_policy

    assert resolve_policy("pretrained:tentabot_1dcnn_fc").spec.observation.subgoal == 2.5
    scans = read_bag(bags["ros1"])
    result = replay(bags["ros1"], policy="pretrained:tentabot_1dcnn_fc", goal=_goal(scans), output_dir=tmp_path,
                    plot=False)
    summary = json.loads(open(result.files["summary"]).read())
    assert any("subgoal 2.5 m" in n and "its target is the goal itself" in n for n in summary["notes"])
    assert len(result.actions) == scans.num_scans
