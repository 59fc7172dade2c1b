"""The mapping loop behind :func:`hct.build_map`: scene changes, loop closures, and
maps that grow over sessions.

:class:`Mapper` takes one frame's code at a time. A scene change starts a node, as in
the paper; a loop closure (:class:`hct.closure.LoopCloser`) puts the frame, and the
frames whose sequence established the closure, back onto the nodes of the earlier
frames they matched, and the run carries on from there. Given an existing map, the
mapper starts from its nodes and frames (kept as they are) and the new session's
frames close onto them the same way.

Example
-------
>>> import hct, numpy as np
>>> from hct.closure import LoopCloser
>>> from hct.scene import SceneChangeDetector
>>> rng = np.random.default_rng(0)
>>> codes = [hct.Code.from_bits(["".join(rng.choice(["0", "1"], 64))]) for _ in range(8)]
>>> m = Mapper(SceneChangeDetector(criterion="distance", min_similarity=0.99, min_gap=1),
...            LoopCloser(window=2, length=3, min_similarity=0.99, min_z=0.0))
>>> for c in codes[:6] + codes[:3]:
...     m.add(c)
>>> m.assignment     # the last three frames went back onto nodes 0, 1, 2
[0, 1, 2, 3, 4, 5, 0, 1, 2]
>>> m.loop_edges()
[(5, 0)]
"""

from __future__ import annotations

import numpy as np

from . import _core
from .closure import LoopCloser
from .scene import SceneChangeDetector

__all__ = ["Mapper", "reentries"]


class Mapper:
    """Node assignment of a mapping run, with loop closure, optionally on top of a map.

    Parameters
    ----------
    scene : SceneChangeDetector
    closer : LoopCloser or None
        None: no loop closure (every scene change starts a node).
    base : Map, optional
        The map to extend. Its frames' codes (or, in maps without them, its node
        codes) are what the new frames can close onto; its nodes and frames stay as
        they are.

    Attributes
    ----------
    assignment : list of int
        Node id of every frame of the new session, in order.
    starts : list of int
        For each node made by this session, the session frame that started it.
    closures : list of hct.closure.Closure
        Closures that moved the run onto an earlier node (not the tracked
        continuations along it).
    """

    def __init__(self, scene: SceneChangeDetector, closer: LoopCloser | None = None, *, base=None):
        self.scene = scene
        self.closer = closer
        self.base_nodes = 0 if base is None else len(base.nodes)
        self.assignment: list[int] = []
        self.starts: list[int] = []
        self.closures: list = []
        self._codes: list[_core.Code] = []
        self._closed: list[bool] = []
        # History that the closer matches, position by position: the node of each entry.
        self._history_node: list[int] = []
        if base is not None and closer is not None:
            if base.has_frame_codes:
                history, nodes = list(base.frame_codes), list(base.assignment)
            else:  # an old map without frame codes: its nodes are all there is to match
                history, nodes = list(base.codes), list(range(len(base.nodes)))
            closer.seed(history)
            self._history_node = nodes
        if closer is not None:
            closer.track_places(self._places)
        self._base_codes = () if base is None else base.codes

    # -- nodes -----------------------------------------------------------------
    def _node_code(self, node: int) -> _core.Code:
        if node < self.base_nodes:
            return self._base_codes[node]
        return self._codes[self.starts[node - self.base_nodes]]

    def _node_of(self, history_pos: int) -> int:
        if history_pos < len(self._history_node):
            return self._history_node[history_pos]
        return self.assignment[history_pos - len(self._history_node)]

    def _places(self, n: int) -> np.ndarray:
        hist = self._history_node[:n]
        return np.asarray(hist + self.assignment[:n - len(hist)], dtype=np.int64)

    @property
    def current(self) -> int | None:
        return self.assignment[-1] if self.assignment else None

    # -- the loop ----------------------------------------------------------------
    def add(self, code: _core.Code) -> None:
        """Assign the next frame of the session."""
        i = len(self.assignment)
        self._codes.append(code)
        started = self.scene.update(code)
        hit = self.closer.step(code) if self.closer is not None else None
        known = self._known_start(code) if i == 0 else None
        if known is not None:
            # A session that starts at a mapped place starts on that place's node, by the
            # detector's own rule (similar enough to stay on it).
            self.assignment.append(known)
            self.scene.rejoin(self._node_code(known))
        elif started:
            self.starts.append(i)
            self.assignment.append(self.base_nodes + len(self.starts) - 1)
        else:  # (the detector starts a node at the first frame)
            self.assignment.append(self.assignment[-1])
        self._closed.append(False)
        if hit is None:
            return
        span = len(hit.path)
        # The frames of the sequence that established the closure go back onto the nodes
        # of the frames they matched (those already closed keep their own match).
        for q, pos in enumerate(hit.path):
            f = i - span + 1 + q
            if f < 0 or (self._closed[f] and f != i):
                continue
            self.assignment[f] = self._node_of(pos)
            self._closed[f] = True
        self._drop_empty_tail()
        if not hit.tracked:
            self.closures.append(hit)
        self.scene.rejoin(self._node_code(self.assignment[i]))

    def _known_start(self, code: _core.Code) -> int | None:
        if not self.base_nodes or self.scene.min_similarity is None:
            return None
        sims = [_core.query_similarity(code, c) for c in self._base_codes]
        best = int(np.argmax(sims))
        return best if sims[best] >= self.scene.min_similarity else None

    def _drop_empty_tail(self) -> None:
        used = set(self.assignment)
        while self.starts and self.base_nodes + len(self.starts) - 1 not in used:
            self.starts.pop()

    # -- results ---------------------------------------------------------------
    def edges(self, base_edges=()) -> list[tuple[int, int]]:
        """The base map's edges, then each new pair of consecutive nodes (either direction
        counts once)."""
        out = [tuple(e) for e in base_edges]
        seen = {frozenset(e) for e in out}
        for a, b in zip(self.assignment, self.assignment[1:]):
            if a != b and frozenset((a, b)) not in seen:
                seen.add(frozenset((a, b)))
                out.append((a, b))
        return out

    def loop_edges(self, base_edges=(), base_loop_edges=()) -> list[tuple[int, int]]:
        """The edges that a loop closure made: into a node that existed before the move."""
        out = [tuple(e) for e in base_loop_edges]
        seen = {frozenset(e) for e in base_edges}
        for f in range(1, len(self.assignment)):
            a, b = self.assignment[f - 1], self.assignment[f]
            if a == b or frozenset((a, b)) in seen:
                continue
            seen.add(frozenset((a, b)))
            fresh = b >= self.base_nodes and self.starts[b - self.base_nodes] == f
            if not fresh:
                out.append((a, b))
        return out


def reentries(m) -> list[int]:
    """Positions in ``m.frames`` where the run went back onto a node it had left: the
    loop closures that the map records, one per return (a stretch of frames on nodes
    mapped before counts once, however many of those nodes it passes), whichever
    session made them.

    >>> from types import SimpleNamespace as NS
    >>> reentries(NS(assignment=[0, 0, 1, 2, 1, 0, 3, 3, 1]))
    [4, 8]
    """
    seen: set[int] = set()
    out = []
    back = False  # on nodes mapped before, since the last return
    prev = None
    for f, node in enumerate(m.assignment):
        if node != prev:
            if node in seen and not back:
                out.append(f)
            back = node in seen
        seen.add(node)
        prev = node
    return out
