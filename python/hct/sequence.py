"""Sequence matching against a map's mapping frames: :class:`SequenceMatcher`.

The last ``length`` query frames are matched against runs of mapping frames (exact
definition in docs/design.md, "Sequence localisation"): each query frame's distances
to every mapping frame are z-scored over the row; a path moves monotonically forward
or backward along a session's frames by at most ``max_step`` frames per elapsed query
frame (stops included), or jumps where the map's graph joins two parts of the run
(another pass over the same node; a map edge that no consecutive frames make). With
the speed prior (the default), the run's speed is measured from those answers over
the last 100 frames; while the estimate is sure, straight lines at 0.8-1.2 times that
speed over the last ``3 x length`` query frames answer instead (docs/design.md, "online
speed prior" and "Longer lines while the speed is sure"). The accumulation runs in
the Rust core (:class:`hct._core.SequenceFilter`).

Where the map keeps no frame codes (maps written before format version 2, or
``Map.without_frames()``), the nodes stand in for the frames, in node order.

Example
-------
>>> import hct
>>> from hct.pipeline import Settings
>>> from hct.topomap import build_map
>>> codes = [hct.Code.from_bits([b]) for b in ["00000000", "01010101", "00110011", "11111111"]]
>>> m = build_map(codes, settings=Settings(code="hull"), criterion="distance", min_gap=1)
>>> s = SequenceMatcher(m, length=3)
>>> [s.push(c)[0] for c in codes[1:]]
[1, 2, 3]
"""

from __future__ import annotations

import numpy as np

from . import _core
from .topomap import Map

__all__ = ["DEFAULT_LENGTH", "DEFAULT_MAX_STEP", "SequenceMatcher", "UnitDistances"]

#: Query frames a path spans. SeqSLAM's sequences are 10-20 frames; longer ones react
#: later to a change of place. 20 by the rule of docs/design.md ("The sequence length,
#: by a rule"): against 10, +0.83 points mean over 20 dev sets, none lower.
DEFAULT_LENGTH = 20
#: Mapping frames a path may advance per query frame: the query may move up to twice
#: as fast as the mapping run.
DEFAULT_MAX_STEP = 2


def _count(name: str, v) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise ValueError(f"{name} must be an int >= 1, got {v!r}")
    return int(v)


class SequenceMatcher:
    """Streaming sequence matcher over a map's mapping frames (or nodes).

    Parameters
    ----------
    map : hct.Map
    length : int >= 1
        Query frames a path spans (1: single frames, z-scored; the speed prior's lines
        still span up to 3 frames).
    max_step : int >= 1
        Mapping frames a path may move per elapsed query frame.
    speed_prior : bool
        Answer by straight lines at the run's measured speed, over the last
        ``3 x length`` query frames, while that estimate is sure (True, the default);
        False: the free path search alone.

    Attributes
    ----------
    uses_frames : bool
        True when matching mapping frames, False when the map keeps no frame codes and
        its nodes stand in.
    node_of : int array
        Node of each unit (mapping frame or node).
    distances : UnitDistances
        Distances of a query code to every unit.
    """

    def __init__(self, map: Map, *, length: int = DEFAULT_LENGTH, max_step: int = DEFAULT_MAX_STEP,
                 speed_prior: bool = True):
        if not isinstance(map, Map):
            raise TypeError(f"expected a hct.Map, got {type(map).__name__}")
        self.length = _count("length", length)
        self.max_step = _count("max_step", max_step)
        if not isinstance(speed_prior, (bool, np.bool_)):
            raise TypeError(f"speed_prior must be True or False, got {speed_prior!r}")
        self.speed_prior = bool(speed_prior)
        self.map = map
        self.uses_frames = map.has_frame_codes
        if self.uses_frames:
            codes = map.frame_codes
            nodes = list(map.assignment)
            sessions = [f.session for f in map.frames]
        else:
            codes = map.codes
            nodes = list(range(len(map)))
            sessions = [0] * len(map)
        self.codes = codes
        self.node_of = np.asarray(nodes, dtype=np.intp)
        self.distances = UnitDistances(codes)
        self._filter = _core.SequenceFilter(nodes, sessions, list(map.edges), len(map),
                                            length=self.length, max_step=self.max_step,
                                            speed_prior=self.speed_prior)
        self._last: int | None = None

    def __len__(self) -> int:
        return len(self.codes)

    def reset(self) -> None:
        """Forget the query frames seen so far."""
        self._filter.reset()
        self._last = None

    @property
    def speed(self) -> float | None:
        """The measured speed (mapping frames per query frame, negative: backwards) when
        the prior answered the last push; None when the path search did."""
        return self._filter.speed

    @property
    def rows(self) -> int:
        """Query frames the current costs sum over: up to ``length`` for the path search,
        up to ``3 x length`` while the speed prior's lines answer."""
        return self._filter.rows

    def gap(self, index: int | None) -> int:
        """Query frames elapsed since the previous push: the frame-index difference,
        at least 1 (repeated or decreasing indices count as one frame)."""
        if index is None or self._last is None:
            return 1
        return max(1, int(index) - self._last)

    def push_distances(self, d, *, index: int | None = None) -> tuple[int, np.ndarray]:
        """Fold in one query frame's distances to every unit; returns (best unit, costs)."""
        g = self.gap(index)
        self._filter.push(np.ascontiguousarray(d, dtype=np.float64), g)
        if index is not None:
            self._last = int(index)
        costs = self._filter.costs()
        return int(np.argmin(costs)), costs

    def push(self, code: _core.Code, *, index: int | None = None) -> tuple[int, np.ndarray]:
        """Fold in one query code; returns (best unit, cost of the best path ending at each unit;
        while the speed prior answers, of the best prior line, infinite where none ends).

        ``index`` is the query frame's index (gaps widen the step bound); None counts
        as the next frame. Ties go to the smaller unit.
        """
        return self.push_distances(self.distances(code), index=index)


class UnitDistances:
    """``1 - hct.query_similarity(query, c)`` for every code ``c`` of a list, from one index scan.

    >>> import hct
    >>> d = UnitDistances([hct.Code.from_bits(["0000"]), hct.Code.from_bits(["0101"])])
    >>> d(hct.Code.from_bits(["0100"])).tolist()
    [0.25, 0.25]
    """

    def __init__(self, codes):
        self.codes = tuple(codes)
        self.index = _core.Index(list(self.codes))
        self._lengths = _lengths(self.codes)
        self._denoms: dict[tuple[int, ...], np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.codes)

    def __call__(self, code: _core.Code) -> np.ndarray:
        d = self.index.distances(code)
        if code.weighted:  # weighted by the query's own weights (grid codes)
            return d / code.weight_total
        # the denominators depend on the query's layer lengths only (one for census codes)
        key = tuple(code.lengths)
        denom = self._denoms.get(key)
        if denom is None:
            if len(self._denoms) > 256:
                self._denoms.clear()
            denom = self._denoms[key] = _denominators(code, self._lengths)
        with np.errstate(divide="ignore", invalid="ignore"):
            sim = 1.0 - d.astype(np.float64) / denom
        sim[denom == 0] = 1.0
        return 1.0 - sim


def _lengths(codes) -> np.ndarray:
    width = max((c.num_layers for c in codes), default=0)
    out = np.zeros((len(codes), width), dtype=np.int64)
    for i, c in enumerate(codes):
        out[i, : c.num_layers] = c.lengths
    return out


def _denominators(code: _core.Code, lengths: np.ndarray) -> np.ndarray:
    """hct.similarity's denominator against every unit: the summed longer layer lengths."""
    width = max(lengths.shape[1], code.num_layers)
    units = np.zeros((len(lengths), width), dtype=np.int64)
    units[:, : lengths.shape[1]] = lengths
    q = np.zeros(width, dtype=np.int64)
    q[: code.num_layers] = code.lengths
    return np.maximum(units, q).sum(axis=1).astype(np.float64)
