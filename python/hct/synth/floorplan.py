"""A small generated indoor floor plan: a corridor with rooms off it.

Coordinates are metres in a right-handed plan frame: ``x`` along the corridor
(east), ``y`` to the north, headings counter-clockwise from ``+x``. Walls are
zero-thickness line segments with a front face; a ray only sees a wall from its
front, which lets a room wall and the corridor wall lie on the same line without
fighting over which one is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FloorPlan", "Segment", "Door", "RoomStyle"]

Rect = tuple[float, float, float, float]

# Names of the rooms a plan can have; "corridor" is always there as well.
ROOM_POOL = (
    "office-1",
    "office-2",
    "kitchen",
    "printer-area",
    "meeting-room",
    "lab",
    "bathroom",
    "storage",
)

WALL_PATTERNS = ("wainscot", "stripes", "tiles", "brick", "blobs", "grid")
FLOOR_PATTERNS = ("tiles", "planks", "carpet", "checker")


@dataclass(frozen=True)
class Segment:
    """One vertical face of the plan.

    Attributes
    ----------
    a, b : tuple of float
        End points ``(x, y)`` in metres.
    normal : tuple of float or None
        Unit normal of the visible side; ``None`` means visible from both sides.
    z0, z1 : float
        Vertical extent in metres above the floor.
    room : int
        Index into ``FloorPlan.rooms`` of the room whose look the face takes.
    kind : str
        ``"wall"``, ``"lintel"`` (strip above a door gap) or ``"shelf"`` /
        ``"cabinet"`` (furniture faces).
    door_start, door_end : bool
        Whether a door gap adjoins the ``a`` / ``b`` end (a door frame is painted).
    exterior : bool
        Wall on the outside of the building (windows may be painted on it).
    """

    a: tuple[float, float]
    b: tuple[float, float]
    normal: tuple[float, float] | None
    z0: float
    z1: float
    room: int
    kind: str = "wall"
    door_start: bool = False
    door_end: bool = False
    exterior: bool = False

    @property
    def length(self) -> float:
        return float(np.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1]))


@dataclass(frozen=True)
class Door:
    """A door gap between a room and the corridor.

    ``center`` lies on the wall line; ``inward`` is the unit ``y`` direction from
    the corridor into the room (+1 for rooms north of the corridor, -1 south).
    """

    room: int
    center: tuple[float, float]
    width: float
    inward: int


@dataclass(frozen=True)
class RoomStyle:
    """Appearance parameters of one room (colours are BGR in 0..255)."""

    wall_pattern: str
    wall_colour: tuple[int, int, int]
    accent_colour: tuple[int, int, int]
    floor_pattern: str
    floor_colour: tuple[int, int, int]
    posters: float  # posters per metre of wall


def _hsv_to_bgr(h: float, s: float, v: float) -> tuple[int, int, int]:
    """Hue in [0, 1), saturation and value in [0, 1] to a BGR triple."""
    i = int(h * 6.0) % 6
    f = h * 6.0 - int(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    r, g, b = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]
    return (int(round(b * 255)), int(round(g * 255)), int(round(r * 255)))


@dataclass(frozen=True)
class FloorPlan:
    """A corridor with 3-5 rooms off it, generated from a seed.

    Use :meth:`generate`; the constructor is for code that builds plans by hand.
    Plans are immutable and compare equal when all their fields do.

    Attributes
    ----------
    seed : int
        Seed the plan (and its textures) were generated from.
    rooms : tuple of str
        Room names, ``"corridor"`` first, then the rooms in order along the
        corridor (west to east).
    regions : tuple of (x0, y0, x1, y1)
        Axis-aligned floor area of each room, aligned with ``rooms``.
    segments : tuple of Segment
        Every visible face: walls, lintels above doors, furniture.
    doors : tuple of Door
        One door per room (not the corridor), aligned with ``rooms[1:]``.
    styles : tuple of RoomStyle
        Appearance of each room, aligned with ``rooms``.
    wall_height, door_height, camera_height : float
        Metres.

    Examples
    --------
    >>> plan = FloorPlan.generate(seed=0)
    >>> plan.rooms[0]
    'corridor'
    >>> plan.room_at(*plan.center(plan.rooms[1])) == plan.rooms[1]
    True
    """

    seed: int
    rooms: tuple[str, ...]
    regions: tuple[Rect, ...]
    segments: tuple[Segment, ...]
    doors: tuple[Door, ...]
    styles: tuple[RoomStyle, ...]
    wall_height: float = 2.6
    door_height: float = 2.05
    camera_height: float = 1.0

    # -- queries -------------------------------------------------------------
    @property
    def bounds(self) -> Rect:
        """``(x0, y0, x1, y1)`` enclosing every room."""
        r = np.array(self.regions)
        return (float(r[:, 0].min()), float(r[:, 1].min()), float(r[:, 2].max()), float(r[:, 3].max()))

    def region(self, name: str) -> Rect:
        """Floor rectangle ``(x0, y0, x1, y1)`` of room ``name``."""
        return self.regions[self.rooms.index(name)]

    def center(self, name: str) -> tuple[float, float]:
        """Centre ``(x, y)`` of room ``name``."""
        x0, y0, x1, y1 = self.region(name)
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)

    def door(self, name: str) -> Door:
        """The door of room ``name`` (the corridor has none of its own)."""
        i = self.rooms.index(name)
        if i == 0:
            raise ValueError("the corridor has no door of its own")
        return self.doors[i - 1]

    def room_at(self, x: float, y: float) -> str | None:
        """Name of the room whose rectangle contains ``(x, y)``, else ``None``.

        Rectangles are closed; on a shared boundary (a door line) the room
        wins over the corridor, so a robot standing in a doorway is "in" the
        room it is entering.
        """
        for i in list(range(1, len(self.rooms))) + [0]:
            x0, y0, x1, y1 = self.regions[i]
            if x0 <= x <= x1 and y0 <= y <= y1:
                return self.rooms[i]
        return None

    # -- generation ----------------------------------------------------------
    @classmethod
    def generate(cls, seed: int = 0, *, rooms: int | None = None) -> FloorPlan:
        """Generate a plan: a straight corridor with rooms on both sides.

        Parameters
        ----------
        seed : int
            Everything (layout, furniture, colours, textures) follows from it.
        rooms : int, optional
            Number of rooms besides the corridor, 1..8; by default 3-5 drawn
            from the seed.

        Returns
        -------
        FloorPlan

        Examples
        --------
        >>> p = FloorPlan.generate(seed=3, rooms=4)
        >>> len(p.rooms)
        5
        """
        seed = int(seed)
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        rng = np.random.default_rng([seed, 0x5EED])
        n = int(rng.integers(3, 6)) if rooms is None else int(rooms)
        if not 1 <= n <= len(ROOM_POOL):
            raise ValueError(f"rooms must be in 1..{len(ROOM_POOL)}, got {n}")
        wall_h, door_h = 2.6, 2.05
        cw = float(rng.uniform(1.9, 2.4))  # corridor width
        half = cw / 2.0

        # Balanced sides so that both corridor walls have doors.
        sides = np.array([1 if k % 2 == 0 else -1 for k in range(n)])
        rng.shuffle(sides)
        cursor = {1: float(rng.uniform(1.0, 2.0)), -1: float(rng.uniform(1.0, 2.0))}
        rects: list[tuple[Rect, int]] = []
        for s in sides:
            w = float(rng.uniform(3.6, 5.2))
            d = float(rng.uniform(3.6, 5.0))
            x0 = cursor[int(s)]
            cursor[int(s)] = x0 + w + float(rng.choice([0.0, rng.uniform(0.4, 1.5)]))
            y0, y1 = (half, half + d) if s > 0 else (-half - d, -half)
            rects.append(((x0, y0, x0 + w, y1), int(s)))
        length = max(r[0][2] for r in rects) + float(rng.uniform(1.2, 2.2))

        # Visiting order along the corridor defines the room order.
        door_x = []
        for (x0, _, x1, _), _ in rects:
            dw = float(rng.uniform(0.95, 1.1))
            door_x.append((float(rng.uniform(x0 + 0.4 + dw / 2, x1 - 0.4 - dw / 2)), dw))
        order = sorted(range(n), key=lambda k: door_x[k][0])
        rects = [rects[k] for k in order]
        door_x = [door_x[k] for k in order]
        names = ["corridor"] + [str(x) for x in rng.permutation(ROOM_POOL)[:n]]

        regions: list[Rect] = [(0.0, -half, length, half)] + [r for r, _ in rects]
        doors = tuple(
            Door(room=k + 1, center=(dx, half * s), width=dw, inward=s)
            for k, ((_, s), (dx, dw)) in enumerate(zip(rects, door_x))
        )

        segs: list[Segment] = []

        def wall_with_gaps(a, b, normal, room, gaps, exterior=False):
            """Split the wall a->b (axis-aligned) at door gaps given as
            (centre, width) along its main axis."""
            ax = 0 if a[1] == b[1] else 1
            lo, hi = a[ax], b[ax]
            sgn = 1.0 if hi >= lo else -1.0
            cuts = sorted(gaps, key=lambda g: sgn * g[0])
            pos, start_door = lo, False
            for c, w in cuts:
                g0, g1 = c - sgn * w / 2, c + sgn * w / 2
                segs.append(_axis_segment(a, ax, pos, g0, normal, room, wall_h,
                                          door_start=start_door, door_end=True, exterior=exterior))
                pos, start_door = g1, True
            segs.append(_axis_segment(a, ax, pos, hi, normal, room, wall_h,
                                      door_start=start_door, door_end=False, exterior=exterior))

        # Corridor: the north wall runs west->east with its normal facing south
        # (into the corridor), the south wall the other way round.
        north_gaps = [(d.center[0], d.width) for d in doors if d.inward > 0]
        south_gaps = [(d.center[0], d.width) for d in doors if d.inward < 0]
        wall_with_gaps((0.0, half), (length, half), (0.0, -1.0), 0, north_gaps)
        wall_with_gaps((length, -half), (0.0, -half), (0.0, 1.0), 0, south_gaps)
        segs.append(Segment((0.0, -half), (0.0, half), (1.0, 0.0), 0.0, wall_h, 0, exterior=True))
        segs.append(Segment((length, half), (length, -half), (-1.0, 0.0), 0.0, wall_h, 0, exterior=True))

        for k, ((x0, y0, x1, y1), s) in enumerate(rects):
            room = k + 1
            dx, dw = door_x[k]
            # Walls in counter-clockwise order so that "left" is inside.
            near_y = y0 if s > 0 else y1  # the wall shared with the corridor
            if s > 0:
                wall_with_gaps((x0, y0), (x1, y0), (0.0, 1.0), room, [(dx, dw)])
                segs.append(Segment((x1, y0), (x1, y1), (-1.0, 0.0), 0.0, wall_h, room))
                segs.append(Segment((x1, y1), (x0, y1), (0.0, -1.0), 0.0, wall_h, room, exterior=True))
                segs.append(Segment((x0, y1), (x0, y0), (1.0, 0.0), 0.0, wall_h, room))
            else:
                wall_with_gaps((x1, y1), (x0, y1), (0.0, -1.0), room, [(dx, dw)])
                segs.append(Segment((x0, y1), (x0, y0), (1.0, 0.0), 0.0, wall_h, room))
                segs.append(Segment((x0, y0), (x1, y0), (0.0, 1.0), 0.0, wall_h, room, exterior=True))
                segs.append(Segment((x1, y0), (x1, y1), (-1.0, 0.0), 0.0, wall_h, room))
            # Lintel above the door, seen from both the room and the corridor.
            segs.append(Segment((dx - dw / 2, near_y), (dx + dw / 2, near_y), None,
                                door_h, wall_h, room, kind="lintel"))
            segs.extend(_furniture(rng, (x0, y0, x1, y1), s, room))

        # Styles: hues spread around the colour wheel so rooms differ.
        hue0 = float(rng.uniform(0, 1))
        wall_pats = list(rng.permutation(WALL_PATTERNS))
        floor_pats = list(rng.permutation(FLOOR_PATTERNS))
        styles = [RoomStyle(
            wall_pattern="wainscot",
            wall_colour=_hsv_to_bgr(float(rng.uniform(0.08, 0.15)), 0.12, 0.82),
            accent_colour=_hsv_to_bgr(float(rng.uniform(0.55, 0.65)), 0.35, 0.45),
            floor_pattern="tiles",
            floor_colour=_hsv_to_bgr(0.1, 0.08, 0.62),
            posters=0.25,
        )]
        for k in range(n):
            h = (hue0 + k * 0.618034) % 1.0
            styles.append(RoomStyle(
                wall_pattern=str(wall_pats[k % len(wall_pats)]),
                wall_colour=_hsv_to_bgr(h, float(rng.uniform(0.3, 0.55)), float(rng.uniform(0.62, 0.85))),
                accent_colour=_hsv_to_bgr((h + rng.uniform(0.3, 0.7)) % 1.0,
                                          float(rng.uniform(0.4, 0.7)), float(rng.uniform(0.3, 0.6))),
                floor_pattern=str(floor_pats[k % len(floor_pats)]),
                floor_colour=_hsv_to_bgr((h + 0.5) % 1.0, float(rng.uniform(0.15, 0.45)),
                                         float(rng.uniform(0.35, 0.65))),
                posters=float(rng.uniform(0.2, 0.45)),
            ))
        return cls(seed=seed, rooms=tuple(names), regions=tuple(regions), segments=tuple(segs),
                   doors=doors, styles=tuple(styles), wall_height=wall_h, door_height=door_h)


def _axis_segment(a, ax, lo, hi, normal, room, wall_h, *, door_start, door_end, exterior):
    """Segment along axis ``ax`` (0: x, 1: y) from ``lo`` to ``hi`` on the line through ``a``."""
    if ax == 0:
        p, q = (lo, a[1]), (hi, a[1])
    else:
        p, q = (a[0], lo), (a[0], hi)
    return Segment(p, q, normal, 0.0, wall_h, room, door_start=door_start, door_end=door_end,
                   exterior=exterior)


def _furniture(rng, rect, side, room):
    """One to three tall boxes (shelves, cabinets) against the walls away from
    the door, taller than the camera so their tops never show."""
    x0, y0, x1, y1 = rect
    out: list[Segment] = []
    used: dict[str, list[tuple[float, float]]] = {"far": [], "left": [], "right": []}
    for _ in range(int(rng.integers(1, 4))):
        wall = str(rng.choice(["far", "left", "right"]))
        w = float(rng.uniform(0.7, 1.5))
        depth = float(rng.uniform(0.35, 0.5))
        h = float(rng.uniform(1.3, 2.0))
        kind = str(rng.choice(["shelf", "cabinet"]))
        span = (x1 - x0) if wall == "far" else (y1 - y0)
        # Keep side furniture away from the door wall's corner region.
        lo, hi = 0.25, span - 0.25 - w
        if wall != "far":
            lo = 1.2 if side > 0 else 0.25
            hi = span - w - (0.25 if side > 0 else 1.2)
        if hi <= lo:
            continue
        for _try in range(6):
            p = float(rng.uniform(lo, hi))
            if all(p + w + 0.1 <= q0 or p >= q1 + 0.1 for q0, q1 in used[wall]):
                break
        else:
            continue
        used[wall].append((p, p + w))
        # Box corners; faces listed with outward normals, the face against the
        # wall is left out (it would coincide with the wall).
        if wall == "far":
            if side > 0:
                bx0, bx1, by0, by1 = x0 + p, x0 + p + w, y1 - depth, y1
                faces = [((bx0, by0), (bx1, by0), (0.0, -1.0)), ((bx0, by1), (bx0, by0), (-1.0, 0.0)),
                         ((bx1, by0), (bx1, by1), (1.0, 0.0))]
            else:
                bx0, bx1, by0, by1 = x0 + p, x0 + p + w, y0, y0 + depth
                faces = [((bx1, by1), (bx0, by1), (0.0, 1.0)), ((bx0, by1), (bx0, by0), (-1.0, 0.0)),
                         ((bx1, by0), (bx1, by1), (1.0, 0.0))]
        elif wall == "left":
            bx0, bx1, by0, by1 = x0, x0 + depth, y0 + p, y0 + p + w
            faces = [((bx1, by0), (bx1, by1), (1.0, 0.0)), ((bx0, by0), (bx1, by0), (0.0, -1.0)),
                     ((bx1, by1), (bx0, by1), (0.0, 1.0))]
        else:
            bx0, bx1, by0, by1 = x1 - depth, x1, y0 + p, y0 + p + w
            faces = [((bx0, by1), (bx0, by0), (-1.0, 0.0)), ((bx0, by0), (bx1, by0), (0.0, -1.0)),
                     ((bx1, by1), (bx0, by1), (0.0, 1.0))]
        for a, b, nrm in faces:
            out.append(Segment(a, b, nrm, 0.0, h, room, kind=kind))
    return out
