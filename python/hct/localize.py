"""Place recognition against a topological map (paper Section III-C).

:class:`Localizer` gives every frame of a run the map node it most resembles.

Rules (``rule=``)
-----------------
``"hamming"`` (default)
    The node with the highest rotation-minimised similarity
    (:func:`hct.similarity`), ties to the smaller node id. Score: that similarity, in
    [0, 1]. Distances come from an :class:`hct.Index` over the node codes; the result
    equals a brute-force scan of ``hct.similarity`` over all nodes.
``"paper"``
    Eq. 11 read as "the node with the highest similarity", i.e. the **smallest** Psi
    (Eq. 8, exact integers), ties broken by the distance, then the node id
    (docs/design.md). Eq. 11's side condition ``Omega(i, i-1) <= eta1`` is not applied:
    every frame is recognised, as in the paper's experiments. Score:
    ``clip(1 - log2(1 + Psi) / B, 0, 1)`` with ``B`` the query's total bits: 1 when
    Psi = 0, falling with the number of binary digits of Psi, 0 once Psi has ``B`` or more
    digits. It decreases with Psi, so it orders the nodes like Psi does.

Sequence filter (``filter="hmm"``)
----------------------------------
The paper recognises each frame on its own ("no refinement strategy"). With
``filter="hmm"`` a discrete Bayes (HMM forward) filter over the nodes smooths the
answers causally, using only the past and the current frame:

- transition: stay at the node with ``p_stay``; move to one of its neighbours along
  the map's edges with ``1 - p_stay - p_jump`` (split evenly; added to staying for a
  node without neighbours); jump anywhere (uniform over all nodes) with ``p_jump``
  (kidnapping, map errors);
- emission: ``exp(beta * score)`` of each node's rule score, normalised;
- the belief starts uniform at each :meth:`Localizer.localize` call (or
  :meth:`Localizer.reset`).

The answer is the node of highest posterior; its score is that posterior
probability; the per-frame answer of the rule is kept in ``raw_node`` / ``raw_score``.
A wrong frame that resembles a *non-neighbouring* node is outvoted by the belief; a
causal filter cannot tell a one-frame glitch towards a neighbour from a real move.

Sequence filter (``filter="sequence"``)
---------------------------------------
The last ``length`` frames are matched against runs of the map's mapping frames
(:class:`hct.sequence.SequenceMatcher`; SeqSLAM-class, with a range of speeds, stops,
runs in either direction and jumps at the map's junctions). The answer is the mapping
frame where the cheapest path ends, and its node; a node's score is minus the mean
z-scored distance along its cheapest path (higher is better). Frame indices set the
elapsed time (a gap of ``g`` frames lets a path move ``g`` times as far); timestamps
are not used, so repeated or decreasing timestamps change nothing, and a repeated or
decreasing index counts as the next frame. Maps without frame codes match their nodes.

Every filter sets ``map_frame`` (the matched mapping frame, the nearest one of the
answer's node for single frames and the HMM; None when the map keeps no frame codes),
``confidence`` (:func:`hct.confidence.confidence`, calibrated on the dev data) and
``new_place`` (:func:`hct.confidence.new_place`).

Example
-------
>>> import hct
>>> from hct.pipeline import Settings
>>> from hct.topomap import build_map
>>> codes = [hct.Code.from_bits([b]) for b in ["00000000", "01010101", "00110011"]]
>>> m = build_map(codes, settings=Settings(code="hull"), criterion="distance", min_gap=1)
>>> loc = Localizer(m, k=2)
>>> r = loc.localize_codes([codes[1]], settings=m.settings)[0]
>>> r.node, r.score, r.top_k
(1, 1.0, ((1, 1.0), (0, 0.5)))
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from . import _core
from .confidence import confidence as _confidence
from .confidence import new_place as _new_place
from .pipeline import FrameCode, Settings, encode_frames
from .sequence import DEFAULT_LENGTH, DEFAULT_MAX_STEP, SequenceMatcher, UnitDistances
from .topomap import Map

__all__ = ["FILTERS", "RULES", "HMMFilter", "Localizer", "Recognition", "Recognitions"]

RULES = ("hamming", "paper")
FILTERS = (None, "hmm", "sequence")


@dataclass(frozen=True)
class Recognition:
    """What the localiser says about one frame.

    Attributes
    ----------
    frame : int
        The frame's index (see :class:`hct.pipeline.FrameCode`).
    node : int
        Recognised node id.
    score : float
        The rule's score of ``node`` (similarity, or the paper score), or with the HMM
        filter the posterior probability of ``node``.
    label : str or None
        The recognised node's label.
    top_k : tuple of (node id, score)
        The ``k`` best nodes, best first (``top_k[0][0] == node``).
    true_label : str or None
        The frame's own label, when known.
    timestamp, pose, path :
        Of the frame, when known.
    raw_node, raw_score :
        The rule's own per-frame answer (equal to ``node`` / ``score`` without a filter).
    map_frame : int or None
        Index in ``map.frames`` of the matched mapping frame (None when the map keeps
        no frame codes).
    confidence : float or None
        Calibrated probability that ``node`` is right (see :mod:`hct.confidence`).
    new_place : bool or None
        True when no known place is likely (``confidence`` below
        :data:`hct.confidence.NEW_PLACE_BELOW`).
    margin : float or None
        What ``confidence`` was computed from: how far ``node`` is ahead of the best
        other node.
    """

    frame: int
    node: int
    score: float
    label: str | None
    top_k: tuple[tuple[int, float], ...]
    true_label: str | None = None
    timestamp: float | None = None
    pose: tuple[float, ...] | None = None
    path: str | None = None
    raw_node: int | None = None
    raw_score: float | None = None
    map_frame: int | None = None
    confidence: float | None = None
    new_place: bool | None = None
    margin: float | None = None

    @property
    def correct(self) -> bool | None:
        """``label == true_label``; None when either is unknown."""
        if self.label is None or self.true_label is None:
            return None
        return self.label == self.true_label


class Recognitions(list):
    """The list of :class:`Recognition` of a run, with frame counts.

    Attributes
    ----------
    frames_read : int
    skipped : tuple of (index, path or None, reason)
        Frames that could not be read (and got no recognition).
    """

    def __init__(self, items=(), *, skipped=()):
        super().__init__(items)
        self.skipped = tuple(skipped)

    @property
    def frames_read(self) -> int:
        return len(self)

    @property
    def frames_skipped(self) -> int:
        return len(self.skipped)

    def label_accuracy(self) -> float | None:
        """Fraction of frames whose recognised label equals their own, over frames with both known."""
        ok = [r.correct for r in self if r.correct is not None]
        return sum(ok) / len(ok) if ok else None


def _prob(name: str, v) -> float:
    f = float(v)
    if not (0.0 <= f <= 1.0) or math.isnan(f):
        raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    return f


class HMMFilter:
    """Discrete Bayes filter over map nodes (see the module docstring).

    Parameters
    ----------
    n_nodes : int
    edges : iterable of (int, int)
        Undirected neighbourhood.
    p_stay : float
        Probability of staying at the same node from one frame to the next.
    p_jump : float
        Probability of a jump to any node (uniform).
    beta : float >= 0
        Emission sharpness: the likelihood of a node is ``exp(beta * score)``.

    Examples
    --------
    >>> f = HMMFilter(3, [(0, 1), (1, 2)], p_stay=0.8, p_jump=0.0, beta=0.0)
    >>> f.step(np.zeros(3)).round(3).tolist()    # the middle node has two neighbours
    [0.3, 0.4, 0.3]
    """

    def __init__(self, n_nodes: int, edges: Iterable[tuple[int, int]], *, p_stay: float = 0.9, p_jump: float = 0.01, beta: float = 10.0):
        if n_nodes < 1:
            raise ValueError("an HMM filter needs at least one node")
        self.p_stay = _prob("p_stay", p_stay)
        self.p_jump = _prob("p_jump", p_jump)
        if self.p_stay + self.p_jump > 1.0 + 1e-12:
            raise ValueError(f"p_stay + p_jump must be <= 1, got {p_stay} + {p_jump}")
        beta = float(beta)
        if not math.isfinite(beta) or beta < 0:
            raise ValueError(f"beta must be finite and >= 0, got {beta!r}")
        self.beta = beta
        self.n = int(n_nodes)
        adj: list[set[int]] = [set() for _ in range(self.n)]
        for a, b in edges:
            if a != b:
                adj[a].add(b)
                adj[b].add(a)
        p_move = max(0.0, 1.0 - self.p_stay - self.p_jump)
        deg = np.array([len(s) for s in adj], dtype=np.float64)
        # Nodes without neighbours keep their move mass, so every row sums to 1.
        self._stay = self.p_stay + np.where(deg == 0, p_move, 0.0)
        src = [a for a in range(self.n) for _ in adj[a]]
        dst = [b for a in range(self.n) for b in sorted(adj[a])]
        self._src = np.array(src, dtype=np.intp)
        self._dst = np.array(dst, dtype=np.intp)
        self._w = np.where(deg > 0, p_move / np.maximum(deg, 1), 0.0)[self._src]
        self.reset()

    def reset(self) -> None:
        """Back to the uniform belief."""
        self.belief = np.full(self.n, 1.0 / self.n)

    def predict(self) -> np.ndarray:
        """The prior for the next frame (the belief pushed through the transition)."""
        b = self.belief
        prior = self._stay * b + self.p_jump / self.n
        np.add.at(prior, self._dst, b[self._src] * self._w)
        return prior

    def step(self, scores) -> np.ndarray:
        """Fold in one frame's per-node scores; returns (and keeps) the posterior."""
        s = np.asarray(scores, dtype=np.float64)
        if s.shape != (self.n,):
            raise ValueError(f"expected {self.n} scores, got shape {s.shape}")
        # Shifting by the maximum keeps exp() finite; the normalisation removes it.
        like = np.exp(self.beta * (s - s.max()))
        post = self.predict() * like
        total = post.sum()
        if not total > 0 or not math.isfinite(total):
            post = like / like.sum()
        else:
            post /= total
        self.belief = post
        return post


class Localizer:
    """Recognise frames against a map.

    Parameters
    ----------
    map : hct.topomap.Map
    rule : {"hamming", "paper"}
        See the module docstring.
    filter : None, "hmm" or "sequence"
        Per-frame answers (the paper), the causal HMM filter over nodes, or sequence
        matching against the mapping frames.
    k : int >= 1
        Number of alternatives in :attr:`Recognition.top_k` (capped at the map size).
    p_stay, p_jump, beta : float
        HMM parameters (used with ``filter="hmm"``); see :class:`HMMFilter`.
    length, max_step : int; speed_prior : bool
        Sequence parameters (used with ``filter="sequence"``); see
        :class:`hct.sequence.SequenceMatcher`. While the speed prior answers, nodes that
        no prior line reaches score ``-inf``.

    Examples
    --------
    >>> import hct
    >>> from hct.pipeline import Settings
    >>> from hct.topomap import build_map
    >>> m = build_map([hct.Code.from_bits(["0110", "11"])], settings=Settings(code="hull"))
    >>> Localizer(m, rule="paper", filter="hmm").localize_codes(
    ...     [hct.Code.from_bits(["0110", "11"])], settings=m.settings)[0].node
    0
    """

    def __init__(self, map: Map, *, rule: str = "hamming", filter: str | None = None, k: int = 3,
                 p_stay: float = 0.9, p_jump: float = 0.01, beta: float = 10.0,
                 length: int = DEFAULT_LENGTH, max_step: int = DEFAULT_MAX_STEP, speed_prior: bool = True):
        if not isinstance(map, Map):
            raise TypeError(f"expected a hct.topomap.Map, got {type(map).__name__}")
        if len(map) == 0:
            raise ValueError("the map has no nodes")
        if rule not in RULES:
            raise ValueError(f"rule must be one of {', '.join(RULES)}, got {rule!r}")
        if filter not in FILTERS:
            raise ValueError(f"filter must be None, 'hmm' or 'sequence', got {filter!r}")
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ValueError(f"k must be an int >= 1, got {k!r}")
        if rule == "paper" and map.settings.code != "hull":
            raise ValueError(
                f"rule='paper' (Eq. 11, Psi) is defined for hull codes; this map holds {map.settings.code} codes: "
                "use rule='hamming' (hct: --rule hamming)"
            )
        self.map = map
        self.rule = rule
        self.filter = filter
        self.k = min(k, len(map))
        self._codes = map.codes
        n_layers = max((c.num_layers for c in self._codes), default=0)
        self._lengths = np.zeros((len(map), n_layers), dtype=np.int64)
        for i, c in enumerate(self._codes):
            self._lengths[i, : c.num_layers] = c.lengths
        self._hmm = HMMFilter(len(map), map.edges, p_stay=p_stay, p_jump=p_jump, beta=beta) if filter == "hmm" else None
        self._seq = (SequenceMatcher(map, length=length, max_step=max_step, speed_prior=speed_prior)
                     if filter == "sequence" else None)
        self._frames: UnitDistances | None = None
        if self._seq is not None and self._seq.uses_frames:
            self._frames = self._seq.distances
        elif self._seq is None and map.has_frame_codes:
            self._frames = UnitDistances(map.frame_codes)
        self._assignment = np.asarray(map.assignment, dtype=np.intp)

    def reset(self) -> None:
        """Forget the sequence (the HMM belief goes back to uniform, the sequence is emptied)."""
        if self._hmm is not None:
            self._hmm.reset()
        if self._seq is not None:
            self._seq.reset()

    # -- per-frame scores ----------------------------------------------------------
    def _distances(self, code: _core.Code) -> np.ndarray:
        ids, dists = self.map.index.search(code, len(self.map))
        out = np.empty(len(self.map), dtype=np.int64)
        out[np.asarray(ids)] = np.asarray(dists)
        return out

    def _similarities(self, code: _core.Code, dist: np.ndarray) -> np.ndarray:
        if code.weighted:  # as hct.query_similarity
            return 1.0 - dist.astype(np.float64) / code.weight_total
        width = max(self._lengths.shape[1], code.num_layers)
        nodes = np.zeros((len(self.map), width), dtype=np.int64)
        nodes[:, : self._lengths.shape[1]] = self._lengths
        q = np.zeros(width, dtype=np.int64)
        q[: code.num_layers] = code.lengths
        denom = np.maximum(nodes, q).sum(axis=1)
        # Same float operations as hct.similarity, so the values are bit-identical.
        with np.errstate(divide="ignore", invalid="ignore"):
            sim = 1.0 - dist.astype(np.float64) / denom.astype(np.float64)
        sim[denom == 0] = 1.0
        return sim

    def scores(self, code: _core.Code) -> tuple[np.ndarray, np.ndarray]:
        """The rule's ranking of all nodes for one code.

        Returns
        -------
        order : int array
            Node ids, best first.
        scores : float array
            Score of each node, indexed by node id.

        Examples
        --------
        >>> import hct
        >>> from hct.pipeline import Settings
        >>> from hct.topomap import build_map
        >>> codes = [hct.Code.from_bits([b]) for b in ["0000", "0101"]]
        >>> m = build_map(codes, settings=Settings(code="hull"), criterion="distance", min_gap=1)
        >>> order, s = Localizer(m).scores(hct.Code.from_bits(["0100"]))
        >>> order.tolist(), s.tolist()
        ([0, 1], [0.75, 0.75])
        """
        if not isinstance(code, _core.Code):
            raise TypeError(f"expected a hct.Code, got {type(code).__name__}")
        dist = self._distances(code)
        ids = np.arange(len(self.map))
        if self.rule == "hamming":
            sim = self._similarities(code, dist)
            order = np.lexsort((ids, -sim))
            return order, sim
        psis = [_core.psi(code, c) for c in self._codes]
        bits = max(code.total_bits, 1)
        score = np.array([min(1.0, max(0.0, 1.0 - math.log2(1 + p) / bits)) for p in psis])
        order = np.array(sorted(ids, key=lambda j: (psis[j], dist[j], j)), dtype=np.intp)
        return order, score

    def step(self, fc: FrameCode | _core.Code) -> Recognition:
        """Recognise one frame's code, updating the filter (for online use).

        ``fc`` is a :class:`~hct.pipeline.FrameCode` or a bare :class:`hct.Code`
        (frame index 0); the caller vouches that it was made with the map's settings.
        """
        if isinstance(fc, _core.Code):
            fc = FrameCode(0, fc)
        order, score = self.scores(fc.code)
        raw, raw_score = int(order[0]), float(score[order[0]])
        map_frame = None
        if self._seq is not None:
            unit, costs = self._seq.push(fc.code, index=fc.index)
            node_cost = np.full(len(self.map), np.inf)
            np.minimum.at(node_cost, self._seq.node_of, costs)
            value = -node_cost / max(self._seq.rows, 1)
            best = int(self._seq.node_of[unit])
            # the node of the cheapest path first, then the others by cost
            rest = [int(j) for j in np.lexsort((np.arange(len(value)), -value)) if j != best]
            ranked = [best] + rest
            top = tuple((j, float(value[j])) for j in ranked[: self.k])
            margin = float(value[best] - value[rest[0]]) if rest else math.inf
            map_frame = unit if self._seq.uses_frames else None
        else:
            if self._hmm is None:
                value, ranked = score, order
            else:
                value = self._hmm.step(score)
                ranked = np.lexsort((np.arange(len(value)), -value))
            top = tuple((int(j), float(value[j])) for j in ranked[: self.k])
            margin = float(value[ranked[0]] - value[ranked[1]]) if len(ranked) > 1 else math.inf
            if self._frames is not None:
                map_frame = self._nearest_frame(fc.code, top[0][0])
        node, s = top[0]
        conf = _confidence(margin, s, filter=self.filter)
        return Recognition(
            frame=fc.index, node=node, score=s, label=self.map.nodes[node].label, top_k=top,
            true_label=fc.label, timestamp=fc.timestamp, pose=fc.pose, path=fc.path,
            raw_node=raw, raw_score=raw_score, map_frame=map_frame, confidence=conf,
            new_place=_new_place(conf), margin=margin,
        )

    def _nearest_frame(self, code: _core.Code, node: int) -> int:
        """The mapping frame of ``node`` nearest to ``code`` (ties to the first)."""
        d = self._frames(code)
        d = np.where(self._assignment == node, d, np.inf)
        return int(np.argmin(d))

    # -- runs ------------------------------------------------------------------------
    def localize_iter(self, frames, *, settings: Settings | None = None, progress: bool = False, reset: bool = True) -> Iterator[Recognition]:
        """Like :meth:`localize`, but yields each recognition as soon as its frame is read.

        For a robot running online. Unreadable frames are skipped with a warning (use
        :meth:`localize` to get them listed). ``reset=False`` continues from the current
        filter belief instead of starting afresh.
        """
        stream = self._stream(frames, settings, progress)
        if reset:
            self.reset()
        for fc in stream:
            yield self.step(fc)

    def _stream(self, frames, settings, progress):
        if settings is not None:
            if not isinstance(settings, Settings):
                raise TypeError(f"settings must be a hct.pipeline.Settings, got {type(settings).__name__}")
            self.map.settings.check_compatible(settings)
        # Images are always encoded the map's way (size, mask, detector...).
        return encode_frames(frames, self.map.settings, progress=progress, allow_codes=settings is not None)

    def localize(self, frames, *, settings: Settings | None = None, progress: bool = False) -> Recognitions:
        """Recognise every frame of a run.

        Parameters
        ----------
        frames : iterable of frames, hct.io.Sequence, or a folder / video path
            Any form accepted by :func:`hct.pipeline.encode_frames`; images are encoded
            with the map's settings (resized to its image size, with its mask).
            Unreadable frames are skipped with a warning and listed in the result's
            ``skipped``.
        settings : Settings, optional
            The settings precomputed :class:`hct.Code` items were made with; needed when
            there are any, and checked against the map's
            (:class:`~hct.pipeline.SettingsMismatchError` on detector, strength or
            layers).
        progress : bool
            tqdm progress bar on stderr.

        Returns
        -------
        Recognitions
            A list of :class:`Recognition`, one per frame read, in input order.
            The filter starts afresh.
        """
        stream = self._stream(frames, settings, progress)
        self.reset()
        out = [self.step(fc) for fc in stream]
        return Recognitions(out, skipped=stream.skipped)

    def localize_codes(self, codes, *, settings: Settings, progress: bool = False) -> Recognitions:
        """Recognise precomputed codes (:class:`hct.Code` or :class:`~hct.pipeline.FrameCode`).

        ``settings`` (required) are the settings the codes were made with; a different
        detector, strength or layer count than the map's raises
        :class:`~hct.pipeline.SettingsMismatchError` naming the fields.
        """
        if settings is None:
            raise TypeError("localize_codes() needs settings=: the settings the codes were made with")
        return self.localize(codes, settings=settings, progress=progress)
