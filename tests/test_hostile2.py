"""Hostile inputs, round 2 (issue 19): each test is one of the issue's reproducers, made
self-contained, plus the classes behind them. Rules: docs/reliability.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hct

rosbags = pytest.importorskip("rosbags")

from rosbags.typesys import Stores, get_typestore  # noqa: E402

ROS1 = get_typestore(Stores.ROS1_NOETIC)
ROS2 = get_typestore(Stores.ROS2_HUMBLE)


def header(T, i, sec, ros1=True):
    stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=0)
    kw = {"seq": i} if ros1 else {}
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id="c", **kw)


def image_msg(T, i, sec, img, *, ros1=True, step=None):
    h, w = img.shape[:2]
    return T["sensor_msgs/msg/Image"](
        header=header(T, i, sec, ros1), height=h, width=w, encoding="bgr8" if img.ndim == 3 else "mono8",
        is_bigendian=0, step=img.strides[0] if step is None else step, data=img.reshape(-1))


def noise(h=72, w=96, seed=0):
    return np.random.default_rng(seed).integers(0, 255, (h, w, 3), np.uint8)


def odometry_msg(T, i, x, yaw):
    q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    p = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0), orientation=q)
    z = np.zeros(36)
    v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    tw = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=v, angular=v), covariance=z)
    return T["nav_msgs/msg/Odometry"](header=header(T, i, 10 + i), child_frame_id="b",
                                      pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=p, covariance=z), twist=tw)


# --------------------------------------------------------------------------- D3, D4: bag messages


def test_a_huge_step_is_not_padded_to(tmp_path):
    from rosbags.rosbag1 import Writer

    T = ROS1.types
    path = tmp_path / "step.bag"
    m = T["sensor_msgs/msg/Image"](header=header(T, 0, 1), height=1, width=1, encoding="mono8",
                                   is_bigendian=0, step=2**32 - 1, data=np.array([7], np.uint8))
    two = T["sensor_msgs/msg/Image"](header=header(T, 1, 2), height=2, width=3, encoding="mono8",
                                     is_bigendian=0, step=5, data=np.arange(8, dtype=np.uint8))  # last row unpadded
    with Writer(path) as w:
        c = w.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ROS1)
        w.write(c, 10**9, ROS1.serialize_ros1(m, "sensor_msgs/msg/Image"))
        w.write(c, 2 * 10**9, ROS1.serialize_ros1(two, "sensor_msgs/msg/Image"))
    frames = list(hct.read_sequence(path, grayscale=True))
    assert frames[0].image.tolist() == [[7]]                       # one byte, no 4 GB row
    assert frames[1].image.tolist() == [[0, 1, 2], [5, 6, 7]]     # strided rows, last one short


def test_one_nan_yaw_stays_in_its_own_frame(tmp_path):
    from rosbags.rosbag1 import Writer

    T = ROS1.types
    path = tmp_path / "nanyaw.bag"
    with Writer(path) as w:
        ci = w.add_connection("/cam", "sensor_msgs/msg/Image", typestore=ROS1)
        co = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ROS1)
        for i in range(8):
            w.write(ci, (10 + i) * 10**9, ROS1.serialize_ros1(image_msg(T, i, 10 + i, noise()), "sensor_msgs/msg/Image"))
            yaw = float("nan") if i == 2 else 0.1 * i
            w.write(co, (10 + i) * 10**9, ROS1.serialize_ros1(odometry_msg(T, i, float(i), yaw), "nav_msgs/msg/Odometry"))
    poses = [f.pose for f in hct.read_sequence(path, odometry="/odom")]
    assert math.isnan(poses[2][2])
    for i in (0, 1, 3, 4, 5, 6, 7):
        assert poses[i][2] == pytest.approx(0.1 * i)


def test_pose_track_unwraps_around_non_finite_yaws():
    from hct.io.ros import PoseTrack

    track = PoseTrack([0, 1, 2, 3], [(0, 0, 3.0), (0, 0, float("nan")), (0, 0, -3.0), (0, 0, float("inf"))])
    assert abs(track.at(2.0)[2] + 3.0) < 1e-9
    assert track.yaw[2] == pytest.approx(2 * math.pi - 3.0)      # unwrapped past the NaN
    assert math.isnan(track.at(1.0)[2])
