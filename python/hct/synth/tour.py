"""Robot trajectories through a floor plan.

A tour is a sequence of poses sampled at a constant frame rate from a
differential-drive motion: drive straight between waypoints, turn on the spot
at each corner. Sampling in time (not in distance) is what a real camera does,
and it makes spins on the spot give many frames at one position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .floorplan import FloorPlan

__all__ = ["Tour"]

_TWO_PI = 2.0 * np.pi


def _wrap(a):
    return (a + np.pi) % _TWO_PI - np.pi


@dataclass(frozen=True, eq=False)
class Tour:
    """Poses ``(x, y, heading)`` (metres, radians) and timestamps (seconds).

    Build one with :meth:`mapping`, :meth:`second` or :meth:`from_poses`.

    Attributes
    ----------
    poses : numpy.ndarray
        ``(N, 3)`` float64, read-only.
    timestamps : numpy.ndarray
        ``(N,)`` float64, increasing, read-only.

    Examples
    --------
    >>> from hct.synth import FloorPlan
    >>> plan = FloorPlan.generate(seed=0)
    >>> tour = Tour.mapping(plan, frames=100)
    >>> len(tour), tour.poses.shape
    (100, (100, 3))
    """

    poses: np.ndarray
    timestamps: np.ndarray

    def __post_init__(self):
        p = np.array(self.poses, dtype=np.float64).reshape(-1, 3)
        t = np.array(self.timestamps, dtype=np.float64).reshape(-1)
        if len(p) != len(t):
            raise ValueError(f"{len(p)} poses but {len(t)} timestamps")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(t))):
            raise ValueError("poses and timestamps must be finite")
        p.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "poses", p)
        object.__setattr__(self, "timestamps", t)

    def __len__(self) -> int:
        return len(self.poses)

    @classmethod
    def from_poses(cls, poses, *, timestamps=None, fps: float = 5.0, start_time: float = 0.0) -> Tour:
        """Tour from explicit ``(x, y, heading)`` poses; timestamps default to ``fps``.

        Examples
        --------
        >>> Tour.from_poses([(1.0, 0.0, 0.0), (1.0, 0.0, 0.5)]).timestamps.tolist()
        [0.0, 0.2]
        """
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        if timestamps is None:
            timestamps = start_time + np.arange(len(p)) / float(fps)
        return cls(poses=p, timestamps=np.asarray(timestamps, dtype=np.float64))

    @classmethod
    def mapping(cls, plan: FloorPlan, *, frames: int = 300, spin: int = 0, speed: float = 0.4,
                turn_rate: float = 1.2, spin_rate: float = 0.5, start_time: float = 0.0) -> Tour:
        """Drive the corridor west to east, entering every room and circling it.

        Parameters
        ----------
        plan : FloorPlan
        frames : int
            Number of poses; they are spread evenly in time over the whole drive.
        spin : int
            Number of full turns on the spot, made at room centres (first
            room first, wrapping round when ``spin`` exceeds the room count).
        speed : float
            Driving speed in m/s (fixes the timestamps, not the frame count).
        turn_rate : float
            Turning speed at corners in rad/s.
        spin_rate : float
            Turning speed of the full turns in rad/s (slower, so that a spin
            spans many frames).
        start_time : float
            Timestamp of the first frame.

        Examples
        --------
        >>> from hct.synth import FloorPlan
        >>> plan = FloorPlan.generate(seed=1)
        >>> t = Tour.mapping(plan, frames=50, spin=1)
        >>> {plan.room_at(x, y) for x, y, _ in t.poses} == set(plan.rooms)
        True
        """
        return cls._drive(plan, frames=frames, spin=spin, speed=speed, turn_rate=turn_rate,
                          spin_rate=spin_rate, start_time=start_time, reverse=False, lane=0.0, margin=1.1, clockwise=False)

    @classmethod
    def second(cls, plan: FloorPlan, *, frames: int = 300, spin: int = 0, speed: float = 0.4,
               turn_rate: float = 1.2, spin_rate: float = 0.5, start_time: float = 0.0,
               offset: float = 0.35) -> Tour:
        """A different drive through the same rooms, for recognition tests.

        It runs east to west (rooms in reverse order, seen from the other
        side), keeps ``offset`` metres to one side of the corridor axis, and
        circles each room clockwise on a tighter loop. Parameters as in
        :meth:`mapping`.

        Examples
        --------
        >>> from hct.synth import FloorPlan
        >>> plan = FloorPlan.generate(seed=1)
        >>> a, b = Tour.mapping(plan, frames=50), Tour.second(plan, frames=50)
        >>> bool(abs(a.poses[0, 0] - b.poses[0, 0]) > 1.0)
        True
        """
        return cls._drive(plan, frames=frames, spin=spin, speed=speed, turn_rate=turn_rate,
                          spin_rate=spin_rate, start_time=start_time, reverse=True, lane=offset, margin=1.35, clockwise=True)

    # ------------------------------------------------------------------------
    @classmethod
    def _drive(cls, plan, *, frames, spin, speed, turn_rate, spin_rate, start_time, reverse, lane, margin,
               clockwise) -> Tour:
        frames = int(frames)
        if frames < 1:
            raise ValueError(f"frames must be >= 1, got {frames}")
        if speed <= 0 or turn_rate <= 0 or spin_rate <= 0:
            raise ValueError("speed, turn_rate and spin_rate must be > 0")
        if int(spin) < 0:
            raise ValueError("spin must be >= 0")
        # Waypoints: ("go", x, y) or ("spin", turns).
        x_min, _, x_max, _ = plan.region("corridor")
        order = list(range(1, len(plan.rooms)))
        if reverse:
            order = order[::-1]
        spins = {}
        for k in range(int(spin)):
            r = order[k % len(order)] if order else 0
            spins[r] = spins.get(r, 0) + 1
        start_x, end_x = (x_min + 0.8, x_max - 0.8) if not reverse else (x_max - 0.8, x_min + 0.8)
        steps: list[tuple] = [("go", start_x, lane)]
        if not order and spins.get(0):
            steps.append(("spin", spins[0]))
        for r in order:
            d = plan.doors[r - 1]
            x0, y0, x1, y1 = plan.regions[r]
            dx, wy = d.center
            s = d.inward
            m = min(margin, (x1 - x0) / 2 - 0.3, (y1 - y0) / 2 - 0.3)
            lx0, lx1, ly0, ly1 = x0 + m, x1 - m, y0 + m, y1 - m
            near_y = ly0 if s > 0 else ly1
            far_y = ly1 if s > 0 else ly0
            ex = float(np.clip(dx, lx0, lx1))
            steps += [("go", dx, lane), ("go", dx, wy), ("go", dx, near_y)]
            if ex != dx:
                steps.append(("go", ex, near_y))
            # Loop round the room; direction depends on the side and on clockwise.
            first_x = lx1 if (s > 0) != clockwise else lx0
            other_x = lx0 if first_x == lx1 else lx1
            steps += [("go", first_x, near_y), ("go", first_x, far_y), ("go", other_x, far_y),
                      ("go", other_x, near_y), ("go", ex, near_y)]
            if spins.get(r):
                c = plan.center(plan.rooms[r])
                steps += [("go", c[0], c[1]), ("spin", spins[r] * (-1 if clockwise else 1)),
                          ("go", ex, near_y)]
            if ex != dx:
                steps.append(("go", dx, near_y))
            steps += [("go", dx, wy), ("go", dx, lane)]
        steps.append(("go", end_x, lane))

        # Motion primitives: (duration, x0, y0, h0, x1, y1, h1).
        prims = []
        x, y = steps[0][1], steps[0][2]
        h = 0.0 if not reverse else np.pi
        for st in steps[1:]:
            if st[0] == "spin":
                turn = _TWO_PI * st[1]
                prims.append((abs(turn) / spin_rate, x, y, h, x, y, h + turn))
                h = h + turn
                continue
            nx, ny = st[1], st[2]
            dist = float(np.hypot(nx - x, ny - y))
            if dist < 1e-9:
                continue
            nh = float(np.arctan2(ny - y, nx - x))
            dh = float(_wrap(nh - h))
            if abs(dh) > 1e-9:
                prims.append((abs(dh) / turn_rate, x, y, h, x, y, h + dh))
                h = h + dh
            prims.append((dist / speed, x, y, h, nx, ny, h))
            x, y = nx, ny
        if not prims:
            prims.append((1.0, x, y, h, x, y, h))
        dur = np.array([p[0] for p in prims])
        ends = np.cumsum(dur)
        total = float(ends[-1])
        t = np.linspace(0.0, total, frames) if frames > 1 else np.zeros(1)
        k = np.minimum(np.searchsorted(ends, t, side="left"), len(prims) - 1)
        P = np.array([p[1:] for p in prims])[k]
        begin = ends[k] - dur[k]
        f = np.clip((t - begin) / np.maximum(dur[k], 1e-12), 0.0, 1.0)
        poses = np.empty((frames, 3))
        poses[:, 0] = P[:, 0] + f * (P[:, 3] - P[:, 0])
        poses[:, 1] = P[:, 1] + f * (P[:, 4] - P[:, 1])
        poses[:, 2] = _wrap(P[:, 2] + f * (P[:, 5] - P[:, 2]))
        return cls(poses=poses, timestamps=start_time + t)
