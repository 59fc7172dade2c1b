"""Streaming scene-change detection (paper Section III-B).

:class:`SceneChangeDetector` consumes one frame's code at a time and says whether the
frame starts a new node of the topological map. Two criteria are offered:

``criterion="paper"`` (default)
    Eq. 10 between consecutive frames: a change at frame ``i`` when
    ``Omega(i, i-1) >= eta1`` **and** ``Phi(i, i-1) >= eta2``
    (:func:`hct.is_scene_change`; defaults 0.75 and 0.25 as in the paper). Omega is
    ``sqrt(|phi_i^2 - phi_{i-1}^2|)`` of the normalised rank products (Eq. 6-7). On
    real data Omega >= 0.75 is rare: a 2-layer rank product is a product of two
    ratios near 0.5, so it is usually far below 0.75 and the difference of squares
    rarely reaches 0.56. Expect few or no changes with the paper's thresholds (see
    PAPER-NOTES 6-10); they are configurable.

``criterion="distance"``
    A change when the rotation-minimised similarity (:func:`hct.similarity`) between
    the frame and the **current node's code** (the code of the frame that started the
    node) drops below ``min_similarity``. Comparing with the node rather than with the
    previous frame catches slow drifts that no single step reveals.

Both criteria share the minimum gap: a change is only accepted when at least
``min_gap`` frames (calls to :meth:`~SceneChangeDetector.update`) have passed since
the current node started; a change signalled earlier is dropped, not postponed, so
one event cannot make a burst of nodes. ``min_gap=1`` disables it. The first frame
always starts node 0.

Example
-------
>>> import hct
>>> from hct.scene import SceneChangeDetector
>>> a, b = hct.Code.from_bits(["00000000"]), hct.Code.from_bits(["01010101"])
>>> det = SceneChangeDetector(criterion="distance", min_similarity=0.7, min_gap=2)
>>> [det.update(c) for c in [a, a, a, b, b, a]]
[True, False, False, True, False, True]
>>> det.changes
(0, 3, 5)
"""

from __future__ import annotations

import math

import numpy as np

from . import _core

__all__ = ["CRITERIA", "DEFAULT_MAP_CRITERION", "DEFAULT_MIN_GAP", "DEFAULT_MIN_SIMILARITY", "SceneChangeDetector"]

#: Available criteria.
CRITERIA = ("paper", "distance")
#: Criterion that :func:`hct.build_map` uses by default. The detector itself defaults to
#: the paper's Eq. 10, but measured on the demo tours and the real Pepper runs Eq. 10 with
#: eta1 = 0.75 never fired (one-node maps, scene-change F1 0.00, against 0.30 for
#: "distance"; docs/results.md), so maps default to "distance".
DEFAULT_MAP_CRITERION = "distance"
#: Default minimum gap in frames between two node starts. At the paper's ~0.3 m/s and
#: a few frames per second this is one to two metres of travel.
DEFAULT_MIN_GAP = 5
#: Default similarity threshold of ``criterion="distance"``, per code kind. Hull:
#: unrelated 2-layer SIFT codes of real indoor images have a similarity of about 0.68
#: (median, Pepper data), so 0.6 asks for a frame clearly less similar to the node than
#: a random one. Polar and panorama: chosen by the scene-change F1 on the demo tours
#: (docs/results.md). Grid: halfway from the next frame to an unrelated one, averaged
#: over five ordinary-camera runs, with the query-weighted similarity of the
#: two-scale default (``hct.eval.map_threshold``, docs/design.md).
DEFAULT_MIN_SIMILARITY = {"hull": 0.6, "polar": 0.58, "panorama": 0.58, "grid": 0.72}


def _check_unit(name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return f


def paper_needs_hull(kind: str) -> str:
    """Why ``criterion="paper"`` cannot run on codes of ``kind``."""
    return (f"criterion 'paper' (Eq. 10 on Omega and Phi) is defined for hull codes only, and these are {kind} "
            f"codes: use criterion='distance' (hct: --criterion distance) or code='hull'")


class SceneChangeDetector:
    """Online scene-change detector over a stream of codes.

    Parameters
    ----------
    criterion : {"paper", "distance"}
        See the module docstring.
    eta1, eta2 : float
        Thresholds of Eq. 10 on Omega and Phi (``criterion="paper"``).
    min_similarity : float in [0, 1], optional
        Threshold of ``criterion="distance"``: a change when
        ``hct.query_similarity(code, node_code) < min_similarity`` (``hct.similarity``
        for codes without query weights). Default: the first
        code's kind's :data:`DEFAULT_MIN_SIMILARITY`.
    min_gap : int >= 1
        Minimum number of frames from one node start to the next.

    Attributes
    ----------
    changes : tuple of int
        Positions (0-based update counts) of the frames that started a node.
    node_code : hct.Code or None
        Code of the frame that started the current node.
    frames_seen : int

    Examples
    --------
    >>> import hct
    >>> det = SceneChangeDetector()            # the paper's Eq. 10, eta1=0.75, eta2=0.25
    >>> det.update(hct.Code.from_bits(["1111", "1111"]))    # the first frame starts node 0
    True
    """

    def __init__(
        self,
        *,
        criterion: str = "paper",
        eta1: float = 0.75,
        eta2: float = 0.25,
        min_similarity: float | None = None,
        min_gap: int = DEFAULT_MIN_GAP,
    ):
        if criterion not in CRITERIA:
            raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
        self.criterion = criterion
        self.eta1 = _check_unit("eta1", eta1)
        self.eta2 = _check_unit("eta2", eta2)
        # None: the default of the first code's kind, fixed at the first update.
        self.min_similarity = None if min_similarity is None else _check_unit("min_similarity", min_similarity)
        if isinstance(min_gap, bool) or not isinstance(min_gap, (int, np.integer)) or min_gap < 1:
            raise ValueError(f"min_gap must be an int >= 1, got {min_gap!r}")
        self.min_gap = int(min_gap)
        self.reset()

    def reset(self) -> None:
        """Forget the stream; the next frame starts node 0 again."""
        self.frames_seen = 0
        self.node_code: _core.Code | None = None
        self._prev: _core.Code | None = None
        self._node_start = 0
        self._changes: list[int] = []

    @property
    def changes(self) -> tuple[int, ...]:
        return tuple(self._changes)

    def params(self) -> dict:
        """The detector's parameters as a plain dict (recorded in maps)."""
        return {
            "criterion": self.criterion,
            "eta1": self.eta1,
            "eta2": self.eta2,
            "min_similarity": self.min_similarity,
            "min_gap": self.min_gap,
        }

    def signal(self, code: _core.Code) -> bool:
        """Whether the criterion alone (without the minimum gap) fires for ``code``.

        Does not change the detector's state. False before the first frame.
        """
        if self._prev is None:
            return False
        if self.criterion == "paper":
            return bool(_core.is_scene_change(self._prev, code, self.eta1, self.eta2))
        # the new frame is the query: its own weights, if it has any, weigh the bits
        return _core.query_similarity(code, self.node_code) < self.min_similarity

    def update(self, code: _core.Code) -> bool:
        """Consume the next frame's code; True when it starts a new node.

        >>> import hct
        >>> det = SceneChangeDetector(criterion="distance", min_similarity=0.9, min_gap=1)
        >>> det.update(hct.Code.from_bits(["0000"])), det.update(hct.Code.from_bits(["0101"]))
        (True, True)
        """
        if not isinstance(code, _core.Code):
            raise TypeError(f"update() expects a hct.Code, got {type(code).__name__}")
        pos = self.frames_seen
        if self.criterion == "paper" and code.kind != "hull":
            raise ValueError(paper_needs_hull(code.kind))
        if self.min_similarity is None:
            self.min_similarity = DEFAULT_MIN_SIMILARITY[code.kind]
        if self._prev is None:
            start = True
        else:
            start = pos - self._node_start >= self.min_gap and self.signal(code)
        if start:
            self._node_start = pos
            self.node_code = code
            self._changes.append(pos)
        self._prev = code
        self.frames_seen += 1
        return start

    def rejoin(self, code: _core.Code) -> None:
        """Continue on an existing node whose code is ``code``, as if it had started at the
        last frame (a loop closure moved the run back onto that node).

        >>> import hct
        >>> det = SceneChangeDetector(criterion="distance", min_similarity=0.9, min_gap=1)
        >>> a, b = hct.Code.from_bits(["0000"]), hct.Code.from_bits(["0101"])
        >>> det.update(a), det.update(b)
        (True, True)
        >>> det.rejoin(a); det.update(a)
        False
        """
        if not isinstance(code, _core.Code):
            raise TypeError(f"rejoin() expects a hct.Code, got {type(code).__name__}")
        self.node_code = code
        self._node_start = max(0, self.frames_seen - 1)

    def __repr__(self) -> str:
        p = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"SceneChangeDetector({p})"
