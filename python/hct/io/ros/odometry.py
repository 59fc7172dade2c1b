"""Planar poses from odometry messages, interpolated at image stamps."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ODOMETRY_TYPES", "PoseTrack", "pose_of", "yaw_of"]

#: Message types read as odometry, and how to reach their ``geometry_msgs/Pose``.
ODOMETRY_TYPES = {
    "nav_msgs/msg/Odometry": lambda m: m.pose.pose,
    "geometry_msgs/msg/PoseStamped": lambda m: m.pose,
    "geometry_msgs/msg/PoseWithCovarianceStamped": lambda m: m.pose.pose,
}


def yaw_of(q) -> float:
    """Heading (rotation about z, radians in [-pi, pi]) of a quaternion with x, y, z, w.

    Examples
    --------
    >>> from types import SimpleNamespace as Q
    >>> round(yaw_of(Q(x=0.0, y=0.0, z=math.sin(0.5), w=math.cos(0.5))), 12)
    1.0
    """
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose_of(msgtype: str, msg) -> tuple[float, float, float]:
    """``(x, y, yaw)`` of an odometry message of one of :data:`ODOMETRY_TYPES`."""
    pose = ODOMETRY_TYPES[msgtype](msg)
    return (float(pose.position.x), float(pose.position.y), yaw_of(pose.orientation))


class PoseTrack:
    """Timed planar poses; :meth:`at` interpolates linearly (yaw the short way round).

    Parameters
    ----------
    stamps : sequence of float
        Seconds, in any order (sorted here; a stable sort keeps equal stamps in
        recording order).
    poses : sequence of (x, y, yaw)

    Examples
    --------
    >>> track = PoseTrack([0.0, 1.0], [(0.0, 0.0, 3.0), (2.0, 0.0, -3.0)])
    >>> x, y, yaw = track.at(0.5)
    >>> x, round(abs(yaw), 4)                 # through pi, not through 0
    (1.0, 3.1416)
    >>> track.at(1.5) is None                 # outside the odometry's time span
    True
    """

    def __init__(self, stamps, poses) -> None:
        t = np.asarray(stamps, dtype=np.float64).reshape(-1)
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        if len(t) != len(p):
            raise ValueError(f"{len(t)} stamps for {len(p)} poses")
        order = np.argsort(t, kind="stable")
        self.t = t[order]
        self.x = p[order, 0]
        self.y = p[order, 1]
        # Unwrapped, so that interpolating between 179 and -179 degrees passes 180.
        # Only the finite yaws: np.unwrap would carry one NaN into every later one.
        self.yaw = p[order, 2].copy()
        finite = np.isfinite(self.yaw)
        self.yaw[finite] = np.unwrap(self.yaw[finite])

    def __len__(self) -> int:
        return len(self.t)

    @property
    def span(self) -> tuple[float, float] | None:
        """First and last stamp, or ``None`` for an empty track."""
        return (float(self.t[0]), float(self.t[-1])) if len(self.t) else None

    def at(self, stamp: float) -> tuple[float, float, float] | None:
        """The pose at ``stamp``, or ``None`` outside the track's time span."""
        if not len(self.t) or not (self.t[0] <= stamp <= self.t[-1]):
            return None
        x = float(np.interp(stamp, self.t, self.x))
        y = float(np.interp(stamp, self.t, self.y))
        yaw = float(np.interp(stamp, self.t, self.yaw))
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        return (x, y, yaw)
