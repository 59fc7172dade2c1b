"""Write rendered frames as a ROS 1 bag, a ROS 2 bag (sqlite3 or MCAP) or an MCAP file.

Uses ``rosbags``' own writers (the optional extra ``hull-census[ros]``), so the files
are what a robot's recorder would leave: for the tests, the examples and for trying
``hct map run.bag`` without a robot.

Examples
--------
>>> from hct.synth import FloorPlan, Tour, render_tour
>>> from hct.synth.bag import write_bag
>>> plan = FloorPlan.generate(seed=0)                                     # doctest: +SKIP
>>> frames = render_tour(plan, Tour.mapping(plan, frames=20), size=(256, 192))  # doctest: +SKIP
>>> write_bag(frames, "run.bag", odometry="/odom")                        # doctest: +SKIP
20
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np

from .._extras import require

__all__ = ["STORAGES", "write_bag"]

#: ``storage=`` values: ROS 1 bag, ROS 2 bag folders, a bare MCAP file.
STORAGES = ("ros1", "sqlite3", "mcap", "mcap-file")
#: Seconds added to the frames' own timestamps (a plausible Unix time).
DEFAULT_T0 = 1_700_000_000.0
_PURPOSE = "writing ROS bags"


def _ns(t: float) -> int:
    return int(round(t * 1e9))


def _stamp(types, t: float):
    ns = _ns(t)
    return types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(types, ros1: bool, seq: int, t: float | None, frame_id: str):
    stamp = _stamp(types, 0.0 if t is None else t)
    kw = {"seq": seq} if ros1 else {}
    return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id, **kw)


def _raw_image(types, header, img: np.ndarray, encoding: str):
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
    conv = {
        "bgr8": lambda: img,
        "rgb8": lambda: cv2.cvtColor(img, cv2.COLOR_BGR2RGB),
        "bgra8": lambda: cv2.cvtColor(img, cv2.COLOR_BGR2BGRA),
        "rgba8": lambda: cv2.cvtColor(img, cv2.COLOR_BGR2RGBA),
        "mono8": lambda: gray,
        "mono16": lambda: gray.astype("<u2") * 257,
    }
    if encoding not in conv:
        # Any other name is written as 8-bit BGR bytes: a way to make bags a reader must refuse.
        data = img
    else:
        data = np.ascontiguousarray(conv[encoding]())
    h, w = data.shape[:2]
    return types["sensor_msgs/msg/Image"](
        header=header, height=h, width=w, encoding=encoding, is_bigendian=0,
        step=data.strides[0], data=np.frombuffer(data.tobytes(), np.uint8),
    )


def _compressed_image(types, header, img: np.ndarray, fmt: str):
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", img)
    if not ok:
        raise ValueError(f"could not encode a frame as {fmt}")
    return types["sensor_msgs/msg/CompressedImage"](header=header, format=fmt, data=buf.reshape(-1))


def _quaternion(types, yaw: float):
    return types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _odometry(types, header, pose, msgtype: str):
    x, y, yaw = (float(v) for v in pose)
    p = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=_quaternion(types, yaw)
    )
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return types[msgtype](header=header, pose=p)
    zeros = np.zeros(36, np.float64)
    twist = types["geometry_msgs/msg/TwistWithCovariance"](
        twist=types["geometry_msgs/msg/Twist"](
            linear=types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            angular=types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
        ),
        covariance=zeros,
    )
    return types[msgtype](
        header=header, child_frame_id="base_link",
        pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=p, covariance=zeros), twist=twist,
    )


def write_bag(
    frames: Iterable,
    path,
    *,
    storage: str = "ros1",
    topic: str = "/camera/image_raw",
    encoding: str = "bgr8",
    compressed: str | None = None,
    odometry: str | None = None,
    odometry_type: str = "nav_msgs/msg/Odometry",
    poses: Iterable | None = None,
    t0: float = DEFAULT_T0,
    latency: float = 0.005,
    zero_stamps: bool = False,
) -> int:
    """Write ``frames`` (with ``image``, ``timestamp``, ``pose``) as a bag; returns the count.

    Parameters
    ----------
    frames : iterable of SynthFrame (or anything with those attributes)
        Consumed once, one frame in memory at a time.
    path : str or path-like
        Must not exist. A ``.bag`` file for ``"ros1"``, a folder for ``"sqlite3"`` /
        ``"mcap"``, a ``.mcap`` file for ``"mcap-file"``.
    storage : {"ros1", "sqlite3", "mcap", "mcap-file"}
    topic : str
        Image topic.
    encoding : str
        ``sensor_msgs/Image`` encoding (mono8, mono16, rgb8, bgr8, rgba8, bgra8;
        another name writes BGR bytes under that name).
    compressed : {"jpeg", "png"}, optional
        Write ``sensor_msgs/CompressedImage`` instead.
    odometry : str, optional
        Also write the frames' poses on this topic, as ``odometry_type`` messages.
    poses : iterable of (t, (x, y, yaw)), optional
        Odometry to write instead of one message per frame (``t`` in the frames' clock).
    t0 : float
        Added to every timestamp (header stamps are then plausible Unix times).
    latency : float
        Receive time minus header stamp, seconds: the two clocks differ, as on a robot.
    zero_stamps : bool
        Leave the image header stamps at zero (readers then use the receive time).
    """
    if storage not in STORAGES:
        raise ValueError(f"storage must be one of {STORAGES}, got {storage!r}")
    if compressed not in (None, "jpeg", "png"):
        raise ValueError(f"compressed must be None, 'jpeg' or 'png', got {compressed!r}")
    typesys = require("rosbags.typesys", "ros", _PURPOSE)
    path = Path(path)
    ros1 = storage == "ros1"
    store = typesys.get_typestore(typesys.Stores.ROS1_NOETIC if ros1 else typesys.Stores.ROS2_HUMBLE)
    types = store.types
    if ros1:
        writer = require("rosbags.rosbag1", "ros", _PURPOSE).Writer(path)
        serialize = store.serialize_ros1
    else:
        rosbag2 = require("rosbags.rosbag2", "ros", _PURPOSE)
        plugin = rosbag2.StoragePlugin.SQLITE3 if storage == "sqlite3" else rosbag2.StoragePlugin.MCAP
        target = path.with_suffix("") if storage == "mcap-file" else path
        writer = rosbag2.Writer(target, version=9, storage_plugin=plugin)
        serialize = store.serialize_cdr
    image_type = "sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image"
    n = 0
    with writer:
        img_conn = writer.add_connection(topic, image_type, typestore=store)
        odom_conn = writer.add_connection(odometry, odometry_type, typestore=store) if odometry else None
        for i, f in enumerate(frames):
            t = t0 + float(f.timestamp)
            header = _header(types, ros1, i, None if zero_stamps else t, "camera")
            msg = (_compressed_image(types, header, f.image, compressed) if compressed
                   else _raw_image(types, header, f.image, encoding))
            writer.write(img_conn, _ns(t + latency), serialize(msg, image_type))
            if odom_conn is not None and poses is None:
                odom = _odometry(types, _header(types, ros1, i, t, "odom"), f.pose, odometry_type)
                writer.write(odom_conn, _ns(t + latency), serialize(odom, odometry_type))
            n += 1
        if odom_conn is not None and poses is not None:
            for i, (t, pose) in enumerate(poses):
                odom = _odometry(types, _header(types, ros1, i, t0 + t, "odom"), pose, odometry_type)
                writer.write(odom_conn, _ns(t0 + t + latency), serialize(odom, odometry_type))
    if storage == "mcap-file":
        # A bare .mcap: the storage file of a ROS 2 bag folder, without its metadata.
        folder = path.with_suffix("")
        os.replace(folder / f"{folder.name}.mcap", path)
        shutil.rmtree(folder)
    return n
