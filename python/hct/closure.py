"""Loop closure while mapping: does the run pass a place that it has already mapped?

:class:`LoopCloser` takes the mapping run's codes one at a time. For each frame it
keeps the similarity to every earlier frame outside a window of recent ones (those
cannot close: a robot is always near where it just was). A frame closes a loop when
the last ``length`` frames, itself included, agree with a straight run of earlier
frames -- the robot retracing an earlier stretch, in the same or the opposite
direction, at the same speed, half of it or twice it -- whose mean similarity stands
``min_z`` standard deviations above the frames' similarity to the rest of the run. One look-alike frame is not enough; a run of them has to
line up, which is what keeps false closures rare (SeqSLAM's idea, Milford & Wyeth 2012,
used here for detection rather than localisation). The run must also look at least as
alike as the run's consecutive frames typically do (their median similarity,
``step_floor``), and it must match one place: when a line at another place stands
almost as high (``min_margin``), the frames look like a *kind* of place (tunnels, blank
frames, look-alike doors) and nothing closes.

Example
-------
>>> import hct, numpy as np
>>> rng = np.random.default_rng(0)
>>> codes = [hct.Code.from_bits(["".join(rng.choice(["0", "1"], 64))]) for _ in range(8)]
>>> loop = LoopCloser(window=2, length=3, min_similarity=0.99, min_z=0.0)
>>> hits = [loop.step(c) for c in codes[:6] + codes[:3]]     # the run goes back to its start
>>> [h.frame for h in hits if h is not None]
[8]
>>> hits[8].path        # frames 6, 7, 8 matched earlier frames 0, 1, 2
(0, 1, 2)
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from . import _core
from .scene import DEFAULT_MIN_SIMILARITY

__all__ = ["Closure", "LoopCloser", "DEFAULT_WINDOW", "DEFAULT_LENGTH", "DEFAULT_MIN_Z", "DEFAULT_MIN_MARGIN",
           "SLOPES"]

#: Recent frames that cannot close (the frame itself not counted).
DEFAULT_WINDOW = 30
#: Consecutive frames that must agree on a run of earlier frames.
DEFAULT_LENGTH = 5
#: Earlier frames per frame of the run: the earlier pass at half, the same and twice the
#: speed (both directions are tried).
SLOPES = (0.5, 1.0, 2.0)
#: How many standard deviations the run's mean similarity must stand above the frames'
#: similarity to the rest of the run, to start a closure.
DEFAULT_MIN_Z = 3.5
#: How far (in the same standard deviations) a closure's line must stand above the best
#: line at any other place (docs/design.md, "A closure needs one place").
DEFAULT_MIN_MARGIN = 1.0
#: Frames either side of the expected next match that a tracked closure may continue on.
REACH = 2
#: Bins of the step-similarity histogram (the median is taken to 1 / STEP_BINS).
STEP_BINS = 4096


@dataclass(frozen=True)
class Closure:
    """A detected loop closure.

    Attributes
    ----------
    frame : int
        Position (0-based count of :meth:`LoopCloser.step` calls) of the closing frame.
    path : tuple of int
        The earlier frames matched by frames ``frame - length + 1 .. frame``, in that
        order (``path[-1]`` is the match of ``frame``).
    score : float
        Mean similarity along the path.
    z : float
        Mean z-score along the path (similarity against the frame's similarities to the
        rest of the run, in standard deviations).
    tracked : bool
        True when the frame continues the closure of the frame before it along the
        same run of earlier frames (that continuation is preferred to any other match;
        it needs the same evidence).
    """

    frame: int
    path: tuple[int, ...]
    score: float
    z: float = 0.0
    tracked: bool = False

    @property
    def match(self) -> int:
        """The earlier frame matched by :attr:`frame`."""
        return self.path[-1]


def _check_int(name: str, v, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise ValueError(f"{name} must be an int >= {low}, got {v!r}")
    return int(v)


class LoopCloser:
    """Streaming loop-closure detector over a mapping run's codes.

    Parameters
    ----------
    window : int >= 0
        A frame can only match frames more than ``window`` frames before it.
    length : int >= 1
        Frames that must agree (the closing frame and the ``length - 1`` before it).
    min_similarity : float, optional
        Floor on the mean similarity along the matched run. Default: the code kind's
        :data:`hct.scene.DEFAULT_MIN_SIMILARITY`, the similarity that keeps a frame on
        its node while mapping (fixed at the first frame).
    min_z : float
        How far the run's mean similarity must stand above the frames' similarity to the
        rest of the run, in standard deviations, for a frame to close (a closure being
        tracked needs it too: with less, tracks wandered onto look-alike places of the
        demo, docs/design.md). This is what carries across code
        kinds and data sets, whose similarity levels differ (docs/design.md).
    step_floor : bool
        The matched run's mean similarity must also reach the median similarity of this
        session's consecutive frames so far (in steps of 1/4096, rounded down), when that
        is above ``min_similarity``, but never more than halfway from ``min_similarity``
        to 1 (frames of a high frame rate are nearly equal): a revisit must look at least
        as alike as the next frame typically does. Weak look-alikes 2-5 m off closed on
        held-out demo layouts without it (docs/design.md, "A closure must look like the
        run's next frame").
    min_margin : float >= 0
        A closure that starts (not a tracked continuation) also needs its line's mean z
        to stand at least this far above every line at another place: ending more than
        ``window`` frames from the line's frames and, given :meth:`track_places`, on
        none of their places. Black tunnel frames match every earlier tunnel; this is
        what keeps them from closing (docs/design.md). 0 turns the test off.

    Notes
    -----
    Memory: one code per frame plus ``length`` rows of similarities; time: one scan of
    the earlier frames per frame (:meth:`hct.Index.distances`, in the Rust core) and a
    NumPy line search over those rows.
    """

    def __init__(self, *, window: int = DEFAULT_WINDOW, length: int = DEFAULT_LENGTH,
                 min_similarity: float | None = None, min_z: float = DEFAULT_MIN_Z,
                 min_margin: float = DEFAULT_MIN_MARGIN, step_floor: bool = True):
        self.window = _check_int("window", window, 0)
        self.length = _check_int("length", length, 1)
        if min_similarity is not None:
            min_similarity = float(min_similarity)
            if not math.isfinite(min_similarity):  # above 1: never closes, like the detector
                raise ValueError(f"min_similarity must be finite, got {min_similarity!r}")
        self.min_similarity = min_similarity
        self.min_z = float(min_z)
        if not np.isfinite(self.min_z):
            raise ValueError(f"min_z must be finite, got {min_z!r}")
        self.min_margin = float(min_margin)
        if not (np.isfinite(self.min_margin) and self.min_margin >= 0):
            raise ValueError(f"min_margin must be a finite number >= 0, got {min_margin!r}")
        self._places = None
        if not isinstance(step_floor, (bool, np.bool_)):
            raise TypeError(f"step_floor must be True or False, got {step_floor!r}")
        self.step_floor = bool(step_floor)
        self._steps = np.zeros(STEP_BINS + 1, np.int64)  # this session's step similarities
        self._floor = -np.inf
        self._codes: list[_core.Code] = []
        self._index = _core.Index()
        self._rows: deque[np.ndarray] = deque(maxlen=self.length)
        self._last: Closure | None = None
        self._seeded = 0
        self._sign = 1

    def seed(self, codes) -> None:
        """Frames of an earlier session, before the first :meth:`step`: all of them can be
        matched at once (the window is about the same run). Positions in
        :attr:`Closure.path` count these first."""
        if self._codes:
            raise RuntimeError("seed() must come before the first step()")
        codes = list(codes)
        for c in codes:
            if not isinstance(c, _core.Code):
                raise TypeError(f"seed() expects hct.Code s, got {type(c).__name__}")
        self._codes.extend(codes)
        self._index.extend(codes)
        self._seeded = len(codes)

    def track_places(self, places) -> None:
        """Tell the closer where earlier frames are: ``places(n)`` returns the place (a node
        id) of frames 0 .. n - 1 as an int array. Frames on one place are then one place for
        ``min_margin`` however far apart in time (a loop's earlier passes).
        :class:`hct.mapping.Mapper` (``build_map``) sets it to its nodes, replacing one set
        before."""
        self._places = places

    @property
    def frames_seen(self) -> int:
        return len(self._codes)

    def params(self) -> dict:
        """The parameters as a plain dict (recorded in maps)."""
        return {"window": self.window, "length": self.length, "min_similarity": self.min_similarity,
                "min_z": self.min_z, "min_margin": self.min_margin, "step_floor": int(self.step_floor)}

    def _row(self, code: _core.Code) -> np.ndarray:
        # Similarity to every frame now eligible (frames 0 .. len(index) - 1), as a z-score
        # against the row's own mean and spread: how far this earlier frame stands out
        # from the run's other frames, whatever the code kind's level of similarity.
        n = len(self._index)
        if not n:
            sim = np.zeros(0)
        elif code.total_bits:
            sim = 1.0 - self._index.distances(code) / code.weight_total  # weighted by the query's own weights
        else:  # a code without bits (a hull code of no keypoints): hct.similarity's 1 or 0
            sim = np.array([_core.similarity(code, c) for c in self._codes[:n]])
        sd = sim.std() if n >= 2 else 0.0
        z = (sim - sim.mean()) / sd if sd > 0 else np.zeros(n)
        return np.stack([sim, z])

    def step(self, code: _core.Code) -> Closure | None:
        """Consume the next frame's code; a :class:`Closure` when it closes a loop."""
        if not isinstance(code, _core.Code):
            raise TypeError(f"step() expects a hct.Code, got {type(code).__name__}")
        if self.min_similarity is None:
            self.min_similarity = DEFAULT_MIN_SIMILARITY[code.kind]
        pos = len(self._codes)
        if self._codes and self._codes[0].kind != code.kind:
            raise ValueError(f"frame {pos}: a {code.kind} code in a run of {self._codes[0].kind} codes")
        if pos > self._seeded:  # a step of this session, measured as a row measures (_row)
            prev = self._codes[-1]
            bits = code.total_bits
            sim = 1.0 - _core.query_distance(code, prev) / code.weight_total if bits else _core.similarity(code, prev)
            self._steps[int(np.floor(min(max(sim, 0.0), 1.0) * STEP_BINS))] += 1
        self._codes.append(code)
        self._floor = self.min_similarity
        if self.step_floor:
            # at a high frame rate the steps are near 1: never above halfway to identity
            cap = (1.0 + self.min_similarity) / 2
            self._floor = max(self.min_similarity, min(self._median_step(), cap))
        # Frames 0 .. eligible - 1 may be matched by this frame: the seeded ones, and this
        # session's up to `window` frames back.
        eligible = self._seeded + max(0, pos - self._seeded - self.window)
        while len(self._index) < eligible:
            self._index.add(self._codes[len(self._index)])
        self._rows.append(self._row(code))
        if len(self._rows) < self.length:
            self._last = None
            return None
        hit = None
        if self._last is not None:  # tracking an established closure: its continuation only
            hit = self._best(pos, near=self._last.match + self._sign, z_min=self.min_z)
            if hit is not None:
                hit = dataclasses.replace(hit, tracked=True)
        if hit is None:
            hit = self._best(pos, near=None, z_min=self.min_z)
        self._last = hit
        return hit

    def _best(self, pos: int, *, near: int | None, z_min: float) -> Closure | None:
        rows = list(self._rows)[::-1]  # rows[q] is frame pos - q
        n = rows[0].shape[1]
        if n == 0:
            return None
        lens = np.array([r.shape[1] for r in rows])
        q = np.arange(self.length)
        ends = np.arange(n) if near is None else np.arange(max(0, near - REACH), min(n, near + REACH + 1))
        best = None
        # per end, the best mean z of any line (new closures only: the margin test)
        end_z = np.full(n, -np.inf) if near is None else None
        for slope in SLOPES:
            step = np.rint(slope * q).astype(np.int64)
            for sign in (1, -1):
                # Frame pos - q matched earlier frame j - sign * step[q], for every end j.
                j = ends[:, None] - sign * step[None, :]
                ok = np.all((j >= 0) & (j < lens[None, :]), axis=1)
                if not ok.any():
                    continue
                jj = j[ok]
                sim = np.mean(np.stack([rows[k][0, jj[:, k]] for k in range(self.length)], axis=1), axis=1)
                z = np.mean(np.stack([rows[k][1, jj[:, k]] for k in range(self.length)], axis=1), axis=1)
                if end_z is not None:
                    e = ends[ok]
                    end_z[e] = np.maximum(end_z[e], z)
                good = (sim >= self._floor) & (z >= z_min)
                if not good.any():
                    continue
                t = int(np.flatnonzero(good)[np.argmax(sim[good])])
                if best is None or sim[t] > best[0]:
                    best = (float(sim[t]), float(z[t]), jj[t], sign)
        if best is None:
            return None
        sim, z, path, sign = best
        if end_z is not None and self.min_margin > 0 and self._elsewhere(end_z, path) > z - self.min_margin:
            return None  # as good a match at another place: a kind of place, not this one
        self._sign = sign
        return Closure(frame=pos, path=tuple(int(p) for p in path[::-1]), score=sim, z=z)

    def _median_step(self) -> float:
        """The median similarity of this session's consecutive frames (the lower of the two
        middle ones when their number is even), to 1 / STEP_BINS; -inf before the first."""
        n = int(self._steps.sum())
        if not n:
            return -np.inf
        # counting from the highest bin, the median (or the lower middle one) is the n // 2 + 1-th
        k = int(np.searchsorted(np.cumsum(self._steps[::-1]), n // 2 + 1))
        return (STEP_BINS - k) / STEP_BINS

    def _elsewhere(self, end_z: np.ndarray, path: np.ndarray) -> float:
        """The best line's z among those ending at another place than ``path``'s frames."""
        n = len(end_z)
        other = np.ones(n, bool)
        for p in path:
            other[max(0, p - self.window):p + self.window + 1] = False
        if self._places is not None:
            places = np.asarray(self._places(n))
            if places.shape != (n,):
                raise ValueError(f"track_places: places({n}) gave shape {places.shape}, expected ({n},)")
            other &= ~np.isin(places, places[path])
        return float(end_z[other].max()) if other.any() else -np.inf
