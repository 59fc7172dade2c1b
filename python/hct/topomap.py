"""Topological maps from a mapping run: :class:`Node`, :class:`Map`, :func:`build_map`.

A map is the paper's "nodelist" (Section III-B): every scene change in the mapping run
starts a node, whose code is the code of that frame. Nodes are joined by edges in
mapping order (node ``i`` to node ``i + 1``). The map also keeps, per mapping frame,
the node it was assigned to (the node whose start it followed) and its index,
timestamp, pose, label and code (for sequence localisation), plus the :class:`~hct.pipeline.Settings` it was built with,
so that later runs are encoded the same way.

Example
-------
>>> import hct
>>> from hct.pipeline import Settings
>>> from hct.topomap import build_map
>>> a, b = hct.Code.from_bits(["00000000"]), hct.Code.from_bits(["01010101"])
>>> m = build_map([a, a, a, b, b, b], settings=Settings(code="hull"), criterion="distance", min_gap=2)
>>> len(m), m.edges, m.assignment
(2, ((0, 1),), (0, 0, 0, 1, 1, 1))
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

from . import _core, mapfile
from .closure import LoopCloser
from .mapping import Mapper
from .pipeline import Settings, encode_frames
from .scene import DEFAULT_MAP_CRITERION, DEFAULT_MIN_GAP, SceneChangeDetector, paper_needs_hull

__all__ = ["FrameInfo", "Map", "Node", "build_map"]


@dataclass(frozen=True)
class Node:
    """One place of the map.

    Attributes
    ----------
    id : int
        0-based, in mapping order.
    code : hct.Code
        Code of the frame that started the node (the scene-change frame).
    frame : int
        Index of that frame in the mapping run.
    timestamp, pose :
        Of that frame, when known.
    label : str or None
        Most common label among the mapping frames assigned to the node (labels
        that are None are not counted); a tie goes to the start frame's label when it
        is one of the tied labels, else to the tied label seen first. None when no
        assigned frame has a label.
    """

    id: int
    code: _core.Code
    frame: int
    timestamp: float | None = None
    pose: tuple[float, ...] | None = None
    label: str | None = None


@dataclass(frozen=True)
class FrameInfo:
    """What the map keeps of one mapping frame (no image).

    Attributes
    ----------
    index : int
        The frame's index in its mapping run.
    timestamp, pose, label :
        When known.
    code : hct.Code or None
        The frame's own code (for sequence localisation); None in maps written before
        format version 2 or built from frames whose codes were not kept.
    session : int
        Which mapping session the frame came from (0 for a map built in one run).
    """

    index: int
    timestamp: float | None = None
    pose: tuple[float, ...] | None = None
    label: str | None = None
    code: _core.Code | None = None
    session: int = 0

    def __post_init__(self) -> None:
        if self.code is not None and not isinstance(self.code, _core.Code):
            raise TypeError(f"frame {self.index}: code must be a hct.Code or None, got {type(self.code).__name__}")
        if isinstance(self.session, bool) or not isinstance(self.session, int) or self.session < 0:
            raise ValueError(f"frame {self.index}: session must be an int >= 0, got {self.session!r}")


@dataclass(frozen=True)
class Map:
    """A topological map: nodes, edges, the mapping run's frame assignment, settings.

    Attributes
    ----------
    nodes : tuple of Node
    edges : tuple of (int, int)
        Pairs of nodes that the mapping run went between, each pair once, in the order
        first travelled. Without loop closures: ``(0, 1), (1, 2), ...``.
    loop_edges : tuple of (int, int)
        The edges that loop closures made (a subset of :attr:`edges`): the run went
        back onto a node that it had mapped before.
    assignment : tuple of int
        Node id of each mapping frame, aligned with :attr:`frames`. Empty when the map
        was saved without its per-frame section.
    frames : tuple of FrameInfo
        Index, timestamp, pose, label, code and session of each mapping frame that was
        read.
    settings : hct.pipeline.Settings
        How the codes were made; later runs must use the same.
    frames_read, frames_skipped : int
        Frames of the mapping run that were encoded / could not be read.
    detection : dict
        Parameters of the scene-change detector (criterion, eta1, eta2,
        min_similarity, min_gap) and, under ``"closure"``, of loop closure as one short
        string ``"window,length,min_similarity,min_z,min_margin,step_floor"``, e.g.
        ``"30,5,0.69,3.5,1.0,1"`` (absent when the map was built without it; maps made
        before ``min_margin`` and ``step_floor`` existed have four values).

    Notes
    -----
    Maps compare equal field by field (codes by their bits). ``len(map)`` is the
    number of nodes.
    """

    #: The node and frame types the map files build (hct.mapfile takes the map type as
    #: ``cls=`` instead of importing it, so that the two modules do not import each other).
    Node: ClassVar[type] = Node
    FrameInfo: ClassVar[type] = FrameInfo

    nodes: tuple[Node, ...]
    edges: tuple[tuple[int, int], ...]
    assignment: tuple[int, ...]
    frames: tuple[FrameInfo, ...]
    settings: Settings
    frames_read: int = 0
    frames_skipped: int = 0
    detection: dict[str, Any] = field(default_factory=dict)
    loop_edges: tuple[tuple[int, int], ...] = ()

    __hash__ = None  # type: ignore[assignment]  # holds a dict; maps are values, not keys

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", tuple(self.nodes))
        object.__setattr__(self, "edges", tuple((int(a), int(b)) for a, b in self.edges))
        object.__setattr__(self, "loop_edges", tuple((int(a), int(b)) for a, b in self.loop_edges))
        object.__setattr__(self, "assignment", tuple(int(a) for a in self.assignment))
        object.__setattr__(self, "frames", tuple(self.frames))
        n = len(self.nodes)
        for i, node in enumerate(self.nodes):
            if not isinstance(node, Node) or node.id != i:
                raise ValueError(f"node {i}: expected a Node with id {i}, got {node!r}")
            if not isinstance(node.code, _core.Code):
                raise ValueError(f"node {i}: code must be a hct.Code")
        for a, b in self.edges:
            if not (0 <= a < n and 0 <= b < n):
                raise ValueError(f"edge ({a}, {b}) refers to a node outside 0..{n - 1}")
        missing = set(self.loop_edges) - set(self.edges)
        if missing:
            raise ValueError(f"loop edge {sorted(missing)[0]} is not one of the edges")
        if len(self.assignment) != len(self.frames):
            raise ValueError(f"{len(self.assignment)} assignments for {len(self.frames)} frames")
        bad = [a for a in self.assignment if not 0 <= a < n]
        if bad:
            raise ValueError(f"assignment refers to node {bad[0]}, outside 0..{n - 1}")
        if not isinstance(self.settings, Settings):
            raise TypeError("settings must be a hct.pipeline.Settings")
        if self.settings.code == "auto":
            raise ValueError("a map's settings must name the code kind of its codes, not code='auto'")

    def __len__(self) -> int:
        return len(self.nodes)

    def __getstate__(self) -> dict:
        # The cached search index is a native object that cannot be pickled; it is rebuilt on demand.
        state = dict(self.__dict__)
        for cached in ("index", "_neighbours"):
            state.pop(cached, None)
        return state

    def __repr__(self) -> str:
        s = self.settings
        params = ({"detector": s.detector, "strength": s.strength, "layers": s.layers} if s.code == "hull"
                  else s.options)
        counts = ", ".join(f"{n} {w}{'' if n == 1 else 's'}" for n, w in
                           ((len(self.nodes), "node"), (len(self.edges), "edge"), (len(self.frames), "frame")))
        return f"Map({counts}, code={s.code!r}, " + ", ".join(f"{k}={v!r}" for k, v in params.items()) + ")"

    @property
    def codes(self) -> tuple[_core.Code, ...]:
        """The node codes, by node id."""
        return tuple(n.code for n in self.nodes)

    @property
    def labels(self) -> tuple[str | None, ...]:
        """The node labels, by node id."""
        return tuple(n.label for n in self.nodes)

    @property
    def has_frame_codes(self) -> bool:
        """True when every mapping frame keeps its code (and there is at least one frame)."""
        return bool(self.frames) and all(f.code is not None for f in self.frames)

    @property
    def frame_codes(self) -> tuple[_core.Code, ...]:
        """The mapping frames' codes, aligned with :attr:`frames`.

        Raises
        ------
        ValueError
            Some frame has no code (see :attr:`has_frame_codes`).
        """
        if not self.has_frame_codes:
            raise ValueError("this map keeps no code for some of its mapping frames")
        return tuple(f.code for f in self.frames)

    @cached_property
    def index(self) -> _core.Index:
        """A :class:`hct.Index` over the node codes (built once, on first use)."""
        return _core.Index(list(self.codes))

    @cached_property
    def _neighbours(self) -> tuple[tuple[int, ...], ...]:
        adj: list[set[int]] = [set() for _ in self.nodes]
        for a, b in self.edges:
            if a != b:
                adj[a].add(b)
                adj[b].add(a)
        return tuple(tuple(sorted(s)) for s in adj)

    def neighbours(self, node: int) -> tuple[int, ...]:
        """Ids of the nodes joined to ``node`` by an edge (either direction)."""
        return self._neighbours[node]

    def without_frames(self) -> "Map":
        """The same map without the per-frame section (assignment, frame metadata and codes)."""
        return dataclasses.replace(self, assignment=(), frames=())

    # -- files (see hct.mapfile for the formats) ---------------------------------
    def save(self, path, *, frames: bool = True):
        """Save in the compact binary format, atomically; see :func:`hct.mapfile.save`."""
        return mapfile.save(self, path, frames=frames)

    @classmethod
    def load(cls, path) -> "Map":
        """Load a binary map file; see :func:`hct.mapfile.load`."""
        return mapfile.load(path, cls=cls)

    def to_bytes(self, *, frames: bool = True) -> bytes:
        """The binary map file's content."""
        return mapfile.dumps(self, frames=frames)

    @classmethod
    def from_bytes(cls, data: bytes) -> "Map":
        return mapfile.loads(data, cls=cls)

    def to_json(self, *, frames: bool = True, indent: int | None = None) -> str:
        """A JSON document of the map, for people and other tools; see :mod:`hct.mapfile`."""
        return mapfile.to_json(self, frames=frames, indent=indent)

    @classmethod
    def from_json(cls, text: str) -> "Map":
        return mapfile.from_json(text, cls=cls)

    def save_json(self, path, *, frames: bool = True, indent: int | None = 1) -> int:
        """Write :meth:`to_json` to ``path`` atomically; returns the bytes written."""
        return mapfile.save_json(self, path, frames=frames, indent=indent)

    @classmethod
    def load_json(cls, path) -> "Map":
        return mapfile.load_json(path, cls=cls)

    def to_networkx(self):
        """The map as a ``networkx.Graph`` (extra ``hull-census[graph]``); see :mod:`hct.graph`."""
        from . import graph

        return graph.to_networkx(self)


def _node_label(counts: Counter, start_label: str | None) -> str | None:
    if not counts:
        return None
    best = max(counts.values())
    tied = [lab for lab, c in counts.items() if c == best]  # Counter keeps first-seen order
    if start_label in tied:
        return start_label
    return tied[0]


_SETTINGS_FIELDS = ("code", "code_options", "detector", "strength", "layers", "max_features", "mask", "image_size")


def build_map(
    frames,
    *,
    settings: Settings | None = None,
    code: str | None = None,
    code_options: dict | None = None,
    detector: str | None = None,
    strength: str | None = None,
    layers=None,
    max_features: int | None = None,
    mask=None,
    image_size: tuple[int, int] | None = None,
    criterion: str = DEFAULT_MAP_CRITERION,
    eta1: float = 0.75,
    eta2: float = 0.25,
    min_similarity: float | None = None,
    min_gap: int = DEFAULT_MIN_GAP,
    loop_closure=True,
    extend: "Map | None" = None,
    progress: bool = False,
) -> Map:
    """Build a topological map from a mapping run, streaming (no image is kept).

    Parameters
    ----------
    frames : iterable of frames, hct.io.Sequence, or a folder / video path
        Any form accepted by :func:`hct.pipeline.encode_frames`. Precomputed
        :class:`hct.Code` s are accepted only with ``settings=`` (the settings they were
        made with). Unreadable frames are skipped with a warning and counted.
    settings : Settings, optional
        How to encode. Either this or the individual fields below, not both.
    code, code_options, detector, strength, layers, max_features, mask, image_size :
        Fields of a new :class:`~hct.pipeline.Settings` (library defaults otherwise:
        ``code="auto"``, the kind chosen from the first frames and recorded in the
        map's settings, with the reason in ``settings.chosen``). When ``image_size`` is not set and all mapping images
        share one size, the map's settings record that size, and later runs are
        resized to it; likewise the ring that the polar kind estimated from the
        first frame when ``mask`` is not set.
    criterion, eta1, eta2, min_similarity, min_gap :
        The scene-change detector, see :class:`hct.scene.SceneChangeDetector`:
        ``"distance"`` (default: similarity to the current node below
        ``min_similarity``, by default the code kind's
        :data:`hct.scene.DEFAULT_MIN_SIMILARITY`) or ``"paper"`` (Eq. 10 between
        consecutive frames, eta1=0.75, eta2=0.25; hull codes only). The default is
        "distance" because Eq. 10 never fired on the measured runs
        (docs/results.md), which gives one-node maps.
    loop_closure : bool or hct.closure.LoopCloser
        True (default): a frame that the run has mapped before goes back onto that
        place's node instead of starting a new one (see :mod:`hct.closure`; the
        detector's defaults). A :class:`~hct.closure.LoopCloser` to set its
        parameters; False for the paper's chain of nodes.
    extend : Map, optional
        Grow this map with a new session: its nodes (ids, codes, labels) and frames
        are kept as they are, the new frames are encoded with its settings (passing
        other settings is refused), close onto its frames where they revisit its
        places (with ``loop_closure``), and start new nodes elsewhere. The new frames
        are tagged with the next session number.
    progress : bool
        tqdm progress bar on stderr.

    Returns
    -------
    Map

    Raises
    ------
    ValueError
        No frame could be read; ``extend`` given with settings that differ from the
        map's, or with a map whose detector settings differ.
    FileNotFoundError
        ``frames`` is a path that does not exist.

    Example
    -------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> imgs = (rng.integers(0, 255, (96, 128), dtype=np.uint8) for _ in range(4))
    >>> m = build_map(imgs, code="hull", detector="orb", criterion="distance", min_similarity=0.99, min_gap=2)
    >>> m.assignment, m.settings.image_size
    ((0, 0, 1, 1), (128, 96))
    """
    given = {
        "code": code, "code_options": code_options, "detector": detector, "strength": strength, "layers": layers,
        "max_features": max_features, "mask": mask, "image_size": image_size,
    }
    if extend is not None:
        settings = _extension_settings(extend, settings, given)
        declared = True
    elif settings is not None:
        clash = [k for k, v in given.items() if v is not None]
        if clash:
            raise TypeError(f"pass either settings= or {', '.join(clash)}=, not both")
        declared = True
    else:
        settings = Settings(**{k: v for k, v in given.items() if v is not None})
        declared = False
    # min_similarity None: the detector takes the default of the first code's kind (a map
    # that grows keeps its own).
    if extend is not None and min_similarity is None:
        min_similarity = extend.detection.get("min_similarity")
    scene = SceneChangeDetector(criterion=criterion, eta1=eta1, eta2=eta2, min_similarity=min_similarity, min_gap=min_gap)
    if criterion == "paper" and settings.code not in ("hull", "auto"):
        raise ValueError(paper_needs_hull(settings.code))  # before any frame is read
    closer = _closer(loop_closure, min_similarity)
    if extend is not None:
        _check_detection(extend, scene, closer)
    mapper = Mapper(scene, closer, base=extend)
    session = 0 if extend is None else 1 + max((f.session for f in extend.frames), default=0)
    stream = encode_frames(frames, settings, progress=progress, allow_codes=declared)

    infos: list[FrameInfo] = []
    for fc in stream:
        mapper.add(fc.code)
        infos.append(FrameInfo(fc.index, fc.timestamp, fc.pose, fc.label, fc.code, session))

    if not infos:
        raise ValueError(
            f"no frame could be read ({len(stream.skipped)} skipped): cannot build a map from nothing"
        )
    if extend is None:
        # The kind chosen (code="auto") and what its encoder found (the polar ring).
        settings = stream.settings
        if settings.image_size is None and stream.image_size is not None:
            settings = dataclasses.replace(settings, image_size=stream.image_size)
    new_nodes = _new_nodes(mapper, infos)
    detection = scene.params()
    if closer is not None:
        detection["closure"] = ",".join(str(v) for v in closer.params().values())  # short: 12 nodes fit in 1 kB
    if extend is None:
        return Map(
            nodes=new_nodes, edges=tuple(mapper.edges()), assignment=tuple(mapper.assignment), frames=tuple(infos),
            settings=settings, frames_read=stream.read, frames_skipped=len(stream.skipped), detection=detection,
            loop_edges=tuple(mapper.loop_edges()),
        )
    return Map(
        nodes=extend.nodes + new_nodes,
        edges=tuple(mapper.edges(extend.edges)),
        assignment=extend.assignment + tuple(mapper.assignment),
        frames=extend.frames + tuple(infos),
        settings=extend.settings,
        frames_read=extend.frames_read + stream.read,
        frames_skipped=extend.frames_skipped + len(stream.skipped),
        detection=detection,
        loop_edges=tuple(mapper.loop_edges(extend.edges, extend.loop_edges)),
    )


def _new_nodes(mapper: Mapper, infos: list[FrameInfo]) -> tuple[Node, ...]:
    counts = [Counter() for _ in mapper.starts]
    for node, info in zip(mapper.assignment, infos):
        if node >= mapper.base_nodes and info.label is not None:
            counts[node - mapper.base_nodes][info.label] += 1
    out = []
    for k, start in enumerate(mapper.starts):
        f = infos[start]
        out.append(Node(mapper.base_nodes + k, f.code, f.index, f.timestamp, f.pose, _node_label(counts[k], f.label)))
    return tuple(out)


def _closer(loop_closure, min_similarity: float) -> LoopCloser | None:
    if isinstance(loop_closure, LoopCloser):
        if loop_closure.frames_seen:
            raise ValueError("loop_closure: this LoopCloser has already seen frames; pass a new one")
        return loop_closure
    if loop_closure is True:  # the run closes on what would keep it on a node
        return LoopCloser(min_similarity=min_similarity)
    if loop_closure is False or loop_closure is None:
        return None
    raise TypeError(f"loop_closure must be True, False or a hct.closure.LoopCloser, got {loop_closure!r}")


def _extension_settings(base: "Map", settings: Settings | None, given: dict) -> Settings:
    if not isinstance(base, Map):
        raise TypeError(f"extend must be a hct.Map, got {type(base).__name__}")
    if not base.frames:
        raise ValueError("extend: the map was saved without its frames; a map grows from a map that keeps them")
    if settings is not None and settings != base.settings:
        raise ValueError(
            f"extend: the map was made with other settings ({_describe(base.settings)}) than the ones "
            f"given ({_describe(settings)}); a map only grows with codes of its own kind and settings"
        )
    clash = {k: v for k, v in given.items() if v is not None and not _same_field(base.settings, k, v)}
    if clash:
        k, v = next(iter(clash.items()))
        raise ValueError(
            f"extend: {k}={v!r} differs from the map's {k}={getattr(base.settings, k)!r}; a map only grows "
            f"with codes of its own kind and settings"
        )
    return base.settings


def _same_field(s: Settings, name: str, value) -> bool:
    """Whether a field given with ``extend`` agrees with the map's settings; code options
    are compared option by option, in canonical form (``--cells 24x12`` agrees with a
    24 x 12 map whatever its other options)."""
    if name != "code_options":
        return getattr(s, name) == value
    from .codes import encoder_class

    if not isinstance(value, dict) or s.code == "auto":
        return False
    enc = encoder_class(s.code)
    mine = s.options
    try:
        return all(k in mine and enc.normalise(k, v) == mine[k] for k, v in value.items())
    except (TypeError, ValueError):
        return False


def _describe(s: Settings) -> str:
    return f"code {s.code!r}" + (f", {s.code_options}" if s.code_options else "")


def _check_detection(base: "Map", scene: SceneChangeDetector, closer: LoopCloser | None) -> None:
    # A map grows with the detector it was built with; detection parameters of another
    # kind would make nodes of another size.
    old = {k: base.detection.get(k) for k in ("criterion", "min_similarity", "min_gap")}
    new = {k: scene.params()[k] for k in old}
    diff = [k for k in old if old[k] is not None and old[k] != new[k]]
    if diff:
        k = diff[0]
        raise ValueError(f"extend: {k}={new[k]!r} differs from the map's {k}={old[k]!r}")
