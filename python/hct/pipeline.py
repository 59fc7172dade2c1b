"""From frames to per-frame HCT codes: :class:`Settings`, :class:`FrameCode`, :func:`encode_frames`.

Everything that changes a frame's code is gathered in one frozen :class:`Settings`
(detector, strength, layers, max_features, ring mask, image size). A map records the
settings it was built with; codes made with other settings are not comparable with it,
and :meth:`Settings.check_compatible` refuses them with :class:`SettingsMismatchError`.

Frames may be given in any of these forms (mixed freely in one iterable):

- a path (``str`` / ``os.PathLike``) to an image file;
- a numpy image, ``(H, W)`` grey or ``(H, W, 3)`` BGR;
- an :class:`hct.io.Frame` (its index, path, timestamp, pose and label are kept), or
  any object with ``index`` and ``image`` attributes (and optionally ``path``,
  ``timestamp``, ``pose``, ``label``), such as :class:`hct.synth.SynthFrame`;
- a ``(keypoints, descriptors)`` pair, as returned by :func:`hct.extract`;
- a precomputed :class:`hct.Code` or :class:`FrameCode` -- only where the caller has
  declared the settings they were made with (``allow_codes=True``).

The whole source may also be an :class:`hct.io.Sequence`, a folder / video path
(opened with :func:`hct.io.read_sequence`), or a numpy stack ``(N, H, W[, C])``.

Frames that cannot be read (missing or undecodable files, ``None`` items, empty
images) are skipped with an :class:`hct.io.FrameSkippedWarning` and counted in
:attr:`EncodedFrames.skipped`; they never stop a long run.

Example
-------
>>> import numpy as np
>>> from hct.pipeline import Settings, encode_frames
>>> rng = np.random.default_rng(0)
>>> frames = [rng.integers(0, 255, (120, 160), dtype=np.uint8) for _ in range(3)]
>>> out = encode_frames(frames, Settings(code="hull", detector="orb"))
>>> [fc.index for fc in out], out.read, out.skipped
([0, 1, 2], 3, [])
"""

from __future__ import annotations

import dataclasses
import os
import sys
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, fields
from typing import Any, Union

import numpy as np

from . import _core
from .codes import CODES, Choice, choose_kind, encoder_class, encoder_for
from .codes.base import Encoder
from .codes.choose import FRAMES as _CHOICE_FRAMES
from .codes.hull import DEFAULT_LAYERS, DEFAULT_STRENGTH
from .features import DEFAULT_DETECTOR, DETECTORS
from .limits import MAX_FEATURES, MAX_IMAGE_SIDE

try:  # the frame sources are optional at import time (they are developed alongside)
    from .io import Frame as _IoFrame
    from .io import FrameSkippedWarning, read_sequence
    from .io import Sequence as _IoSequence
except ImportError:  # pragma: no cover - only while hct.io is missing
    _IoFrame = _IoSequence = None
    read_sequence = None

    class FrameSkippedWarning(UserWarning):  # type: ignore[no-redef]
        """A frame could not be read and was left out."""

try:
    from .mask import RingMask
except ImportError:  # pragma: no cover
    RingMask = None  # type: ignore[assignment,misc]

__all__ = [
    "DEFAULT_CODE",
    "CameraMismatchWarning",
    "STRENGTHS",
    "EncodedFrames",
    "FrameCode",
    "Settings",
    "SettingsMismatchError",
    "SettingsWarning",
    "encode_frames",
]

#: Strength sources a pipeline can use (per-frame user arrays make no sense for a map).
STRENGTHS = ("response", "norm", "size")

#: Code kind of ``Settings()``: "auto", the kind :func:`hct.codes.choose_kind` picks from
#: the first frames (polar for mirror-ring cameras, panorama for 360-degree panoramas,
#: grid for the rest); "hull" is the paper's method.
DEFAULT_CODE = "auto"

# Fields that make codes incomparable when they differ: refused.
_HARD_FIELDS = ("code", "code_options", "detector", "strength", "layers")
# ... of which these only matter to the hull kind (they choose its keypoints).
_HULL_FIELDS = ("detector", "strength", "layers", "max_features")
# Fields that change codes only gradually (more / fewer keypoints): warned about.
_SOFT_FIELDS = ("max_features", "mask", "image_size")


class SettingsMismatchError(ValueError):
    """Codes were made with other settings than the map's (detector, strength, layers...).

    ``.fields`` holds the names of the differing fields.
    """

    def __init__(self, message: str, fields: tuple[str, ...] = ()):
        super().__init__(message)
        self.fields = tuple(fields)


class SettingsWarning(UserWarning):
    """Settings differ in a field that changes codes only gradually (mask, size, max_features)."""


class CameraMismatchWarning(UserWarning):
    """The frames look as if they come from another kind of camera than the settings' (once per run)."""


def _package_version() -> str:
    from . import __version__

    return __version__


def _library_version_default() -> str:
    try:
        return _package_version()
    except ImportError:  # pragma: no cover - partial import during package init
        return "0+unknown"


@dataclass(frozen=True)
class Settings:
    """Everything that determines a frame's code.

    Parameters
    ----------
    code : {"auto", "polar", "panorama", "grid", "hull"}
        Code kind (see :func:`hct.encode_image`). ``"auto"`` (default): chosen from the
        first frames by :func:`hct.codes.choose_kind`; the map records the kind chosen.
    code_options : dict, optional
        Options of a census kind (``sectors``, ``bands``, ``planes``, ...); missing ones
        take the kind's defaults, and the full set is stored. Not with ``"auto"``.
    detector : str
        OpenCV detector: ``"sift"`` (default), ``"orb"``, ``"akaze"``, ``"kaze"``,
        ``"brisk"`` or ``"surf"`` (only in non-free OpenCV builds).
    strength : {"response", "norm", "size"}
        What is compared along a hull (see :func:`hct.encode`).
    layers : int or "all"
        Number of hull layers per code (default 2).
    max_features : int or None
        Cap on keypoints per frame (SIFT ``nfeatures``, ORB ``nfeatures``; ORB's own
        default of 1000 applies when None). Ignored by the other detectors.
    mask : hct.mask.RingMask or None
        The mirror ring, in the pixel coordinates of the (resized) image: the polar
        kind's geometry (estimated from the first frames when None), and for the hull
        kind the annulus where keypoints are kept. A dict from ``RingMask.to_dict()``
        is accepted.
    image_size : (width, height) or None
        When given, every image is resized to this size (``cv2.INTER_AREA``) before
        detection, so that mapping and query runs are encoded at the same scale and
        the mask fits. ``None``: images are used as they come. :func:`hct.topomap.build_map`
        fills this in with the mapping images' size when they all share one.
    version : str
        ``hct.__version__`` of the library that made the codes (recorded, not compared).
    chosen : str or None
        Why ``code="auto"`` chose this kind (``"no mirror ring, aspect 4:3"``); None when
        the kind was given. Recorded, not compared.

    Examples
    --------
    >>> s = Settings(code="hull", detector="orb", layers=3)
    >>> s.detector, s.strength, s.layers
    ('orb', 'response', 3)
    >>> Settings.from_dict(s.to_dict()) == s
    True
    >>> Settings(code="grid", code_options={"cols": 16}).options
    {'cols': 16, 'planes': ((1, 0),), 'rows': 12, 'scale': 'auto', 'stat': 'two-scale', 'weights': True}
    >>> Settings().code
    'auto'
    """

    code: str = DEFAULT_CODE
    code_options: Any = None
    detector: str = DEFAULT_DETECTOR
    strength: str = DEFAULT_STRENGTH
    layers: Union[int, str] = DEFAULT_LAYERS
    max_features: int | None = None
    mask: Any = None
    image_size: tuple[int, int] | None = None
    version: str = field(default_factory=_library_version_default)
    chosen: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.code, str) or self.code not in CODES:
            raise ValueError(f"Settings.code must be one of {', '.join(CODES)}, got {self.code!r}")
        opts = self.code_options
        if isinstance(opts, tuple):
            opts = dict(opts)
        if opts is not None and not isinstance(opts, dict):
            raise TypeError(f"Settings.code_options must be a dict or None, got {type(opts).__name__}")
        if self.code == "auto":
            if opts:
                raise ValueError(
                    f"Settings.code_options {sorted(opts)} need a code kind: code='auto' chooses the kind "
                    "(and its default options) from the first frames"
                )
            full = {}
        else:
            full = encoder_class(self.code).check_options(opts)
        object.__setattr__(self, "code_options", tuple(sorted(full.items())))
        if self.chosen is not None and not isinstance(self.chosen, str):
            raise TypeError(f"Settings.chosen must be a string or None, got {self.chosen!r}")
        if not isinstance(self.detector, str):
            raise TypeError(f"Settings.detector must be a string, got {self.detector!r}")
        det = self.detector.lower()
        if det not in DETECTORS:
            raise ValueError(f"Settings.detector: unknown detector {self.detector!r}; choose one of {', '.join(DETECTORS)}")
        object.__setattr__(self, "detector", det)
        if not isinstance(self.strength, str) or self.strength not in STRENGTHS:
            raise ValueError(
                f"Settings.strength must be one of {', '.join(STRENGTHS)}, got {self.strength!r} "
                "(per-frame strength arrays are for hct.encode, not for a pipeline)"
            )
        layers = self.layers
        if isinstance(layers, str):
            if layers != "all":
                raise ValueError(f"Settings.layers must be a positive int or 'all', got {layers!r}")
        elif isinstance(layers, bool) or not isinstance(layers, (int, np.integer)):
            raise TypeError(f"Settings.layers must be a positive int or 'all', got {layers!r}")
        elif layers < 1:
            raise ValueError(f"Settings.layers must be at least 1, got {layers}")
        else:
            object.__setattr__(self, "layers", int(layers))
        mf = self.max_features
        if mf is not None:
            if isinstance(mf, bool) or not isinstance(mf, (int, np.integer)) or not 1 <= mf <= MAX_FEATURES:
                raise ValueError(f"Settings.max_features must be None or an int in 1..{MAX_FEATURES}, got {mf!r}")
            object.__setattr__(self, "max_features", int(mf))
        if isinstance(self.mask, dict):
            if RingMask is None:  # pragma: no cover
                raise ValueError("a mask dict needs hct.mask.RingMask, which is not available")
            object.__setattr__(self, "mask", RingMask.from_dict(self.mask))
        elif self.mask is not None and not hasattr(self.mask, "to_image"):
            raise TypeError(f"Settings.mask must be None or a hct.mask.RingMask, got {type(self.mask).__name__}")
        size = self.image_size
        if size is not None:
            try:
                w, h = size
                ok = all(not isinstance(v, bool) and isinstance(v, (int, np.integer)) and 0 < v <= MAX_IMAGE_SIDE
                         for v in (w, h))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ValueError(
                    f"Settings.image_size must be None or (width, height) of ints in 1..{MAX_IMAGE_SIDE}, got {size!r}"
                )
            object.__setattr__(self, "image_size", (int(w), int(h)))
        if not isinstance(self.version, str):
            raise TypeError(f"Settings.version must be a string, got {self.version!r}")

    @property
    def options(self) -> dict:
        """The census kind's options (all of them), empty for the hull kind and "auto"."""
        return dict(self.code_options)

    def resolved(self, choice: Choice) -> "Settings":
        """These settings with the kind :func:`hct.codes.choose_kind` chose (``code="auto"`` only).

        >>> from hct.codes import Choice
        >>> s = Settings().resolved(Choice("grid", "no mirror ring, aspect 4:3"))
        >>> s.code, s.chosen, s.options["cols"]
        ('grid', 'no mirror ring, aspect 4:3', 24)
        """
        if self.code != "auto":
            raise ValueError(f"these settings have code={self.code!r}; only code='auto' is resolved")
        mask = choice.mask if choice.kind == "polar" and choice.mask is not None else self.mask
        return dataclasses.replace(self, code=choice.kind, mask=mask, chosen=choice.reason)

    def to_dict(self) -> dict:
        """Plain JSON-serialisable form (the mask as ``RingMask.to_dict()``).

        >>> Settings(code="hull", detector="orb", version="0.1.0").to_dict()["detector"]
        'orb'
        """
        return {
            "code": self.code,
            "code_options": {k: _jsonable(v) for k, v in self.code_options},
            "detector": self.detector,
            "strength": self.strength,
            "layers": self.layers,
            "max_features": self.max_features,
            "mask": None if self.mask is None else self.mask.to_dict(),
            "image_size": None if self.image_size is None else list(self.image_size),
            "version": self.version,
            **({} if self.chosen is None else {"chosen": self.chosen}),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Settings":
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``. A dict without
        ``code`` (written before census codes existed) is a hull kind's.

        >>> Settings.from_dict({"detector": "orb", "layers": 2}).code
        'hull'
        """
        if not isinstance(d, dict):
            raise ValueError(f"settings must be a dict, got {type(d).__name__}")
        known = {f.name for f in fields(cls)}
        extra = sorted(set(d) - known)
        if extra:
            raise ValueError(f"unknown settings field(s): {', '.join(extra)}")
        kw = dict(d)
        kw.setdefault("code", "hull")
        opts = kw.get("code_options")
        if kw["code"] == "grid" and isinstance(opts, dict) and opts and "scale" not in opts:
            # written before the grid kind had a working scale: its codes are full-resolution
            opts = kw["code_options"] = {**opts, "scale": 1}
        if kw["code"] == "grid" and isinstance(opts, dict) and opts and "weights" not in opts:
            # written before query weights: its queries were plain codes
            kw["code_options"] = {**opts, "weights": False}
        if kw.get("image_size") is not None:
            kw["image_size"] = tuple(kw["image_size"])
        return cls(**kw)

    def differences(self, other: "Settings") -> tuple[str, ...]:
        """Names of the code-relevant fields that differ (``image_size`` None matches any).

        >>> Settings(code="hull", layers=2).differences(Settings(code="hull", layers=3, detector="orb"))
        ('detector', 'layers')
        """
        out = []
        for name in _HARD_FIELDS + _SOFT_FIELDS:
            if name in _HULL_FIELDS and "hull" not in (self.code, other.code):
                continue
            a, b = getattr(self, name), getattr(other, name)
            if name == "image_size" and (a is None or b is None):
                continue
            if a != b:
                out.append(name)
        return tuple(out)

    def check_compatible(self, other: "Settings", *, strict: bool = False) -> None:
        """Refuse codes made with ``other`` settings when they cannot be compared with ours.

        A different ``code`` kind or ``code_options`` (and for the hull kind a
        different ``detector``, ``strength`` or ``layers``) makes the codes
        incomparable: :class:`SettingsMismatchError` naming the fields. A different
        ``max_features``, ``mask`` or ``image_size`` only shifts the statistics: a
        :class:`SettingsWarning`, or the error too with ``strict=True``. The library
        ``version`` is not compared (the code format is versioned on its own).

        Examples
        --------
        >>> Settings(code="grid").check_compatible(Settings(code="polar"))
        Traceback (most recent call last):
        ...
        hct.pipeline.SettingsMismatchError: settings differ in code, code_options: these codes were made with code='polar', code_options=(('bands', 4), ('planes', ((0, 1), (1, 0))), ('sectors', 64), ('stat', 'mean+rg')), but the reference uses code='grid', code_options=(('cols', 24), ('planes', ((1, 0),)), ('rows', 12), ('scale', 'auto'), ('stat', 'two-scale'), ('weights', True))
        """
        if not isinstance(other, Settings):
            raise TypeError(f"expected hct.pipeline.Settings, got {type(other).__name__}")
        diff = self.differences(other)
        hard = tuple(n for n in diff if n in _HARD_FIELDS or strict)
        soft = tuple(n for n in diff if n not in hard)

        def describe(names, who):
            return ", ".join(f"{n}={getattr(who, n)!r}" for n in names)

        if hard:
            raise SettingsMismatchError(
                f"settings differ in {', '.join(hard)}: these codes were made with "
                f"{describe(hard, other)}, but the reference uses {describe(hard, self)}",
                hard,
            )
        if soft:
            warnings.warn(
                f"settings differ in {', '.join(soft)} ({describe(soft, other)} vs the reference's "
                f"{describe(soft, self)}): the codes are comparable but their statistics shift",
                SettingsWarning,
                stacklevel=3,
            )


def _jsonable(v):
    return [_jsonable(x) for x in v] if isinstance(v, tuple) else v


@dataclass(frozen=True)
class FrameCode:
    """The code of one frame, with what is known about the frame.

    Attributes
    ----------
    index : int
        Frame index: ``Frame.index`` for :class:`hct.io.Frame` inputs, else the position
        in the input (skipped frames keep their position, so indices stay aligned).
    code : hct.Code
    n_keypoints : int or None
        Keypoints found (None for precomputed codes).
    timestamp, pose, label, path :
        From the input frame when known, else None.
    """

    index: int
    code: _core.Code
    n_keypoints: int | None = None
    timestamp: float | None = None
    pose: tuple[float, ...] | None = None
    label: str | None = None
    path: str | None = None


def _is_pathlike(x) -> bool:
    return isinstance(x, (str, os.PathLike))


def _is_keypoint_pair(item) -> bool:
    if not isinstance(item, tuple) or len(item) != 2:
        return False
    kps, desc = item
    if desc is not None and not isinstance(desc, np.ndarray):
        return False
    if isinstance(kps, np.ndarray):
        return kps.ndim == 2 and kps.shape[1] == 2
    return isinstance(kps, (tuple, list)) and all(hasattr(k, "pt") for k in kps)


def _check_stack(arr: np.ndarray) -> None:
    if arr.ndim == 2 or (arr.ndim == 3 and arr.shape[-1] in (3, 4)) or arr.ndim not in (3, 4):
        raise ValueError(
            f"an array of frames must be a stack (N, H, W) or (N, H, W, C), got shape {arr.shape}; "
            "wrap a single image in a list: [image]"
        )


class _Image:
    """A frame read and resized, waiting for its code."""

    __slots__ = ("index", "image", "path", "timestamp", "pose", "label")

    def __init__(self, index, image, path, timestamp, pose, label):
        self.index, self.image, self.path = index, image, path
        self.timestamp, self.pose, self.label = timestamp, pose, label


class EncodedFrames(Iterator[FrameCode]):
    """Lazy iterator of :class:`FrameCode`, returned by :func:`encode_frames`.

    The kind's encoder (:mod:`hct.codes.base`) is prepared from the first frames:
    with ``code="auto"`` the first :data:`hct.codes.choose.FRAMES` images decide the
    kind (:func:`hct.codes.choose_kind`), and are encoded once it is known.

    Attributes
    ----------
    settings : Settings
        The settings the codes are made with: those given, with the kind chosen
        (``code="auto"``) and what preparing found (the polar ring) once the first
        frames are read.
    choice : hct.codes.Choice or None
        What ``code="auto"`` chose, once the first frames are read.
    read : int
        Frames encoded so far.
    skipped : list of (index, path or None, reason)
        Frames that could not be read, so far (complete once the iterator is exhausted).
    image_size : (width, height) or None
        Size of the encoded images (after resizing) when they all share one.
    """

    def __init__(self, frames, settings: Settings, *, progress: bool = False, allow_codes: bool = False):
        if not isinstance(settings, Settings):
            raise TypeError(f"settings must be a hct.pipeline.Settings, got {type(settings).__name__}")
        self.settings = settings
        self.choice: Choice | None = None
        self.allow_codes = allow_codes
        self.read = 0
        self.skipped: list[tuple[int, str | None, str]] = []
        self._sizes: set[tuple[int, int]] = set()
        self._encoder: Encoder | None = None
        # Auto resolves to a census kind, which reads pixels as the base encoder does.
        self._pixels = Encoder.pixels if settings.code == "auto" else encoder_class(settings.code).pixels
        self._first: np.ndarray | None = None  # the first image as it came, for the camera check
        self._misfit: ValueError | None = None  # the first frame the census cells did not fit
        # Resolve the source now, so that a missing folder fails at the call, not later.
        if _is_pathlike(frames):
            if read_sequence is None:  # pragma: no cover
                raise TypeError("reading a folder or video needs hct.io")
            frames = read_sequence(frames)
        elif isinstance(frames, np.ndarray):
            _check_stack(frames)
        elif isinstance(frames, (_core.Code, FrameCode)) or (_IoFrame is not None and isinstance(frames, _IoFrame)):
            raise TypeError("frames must be an iterable of frames; wrap a single frame in a list: [frame]")
        elif not isinstance(frames, Iterable):
            raise TypeError(f"frames must be an iterable of frames or a path, got {type(frames).__name__}")
        self._source = frames
        total = None
        try:
            total = len(frames)  # type: ignore[arg-type]
        except TypeError:
            pass
        self._progress = progress
        self._total = total
        self._gen = self._run()

    def __iter__(self) -> "EncodedFrames":
        return self

    def __next__(self) -> FrameCode:
        return next(self._gen)

    @property
    def image_size(self) -> tuple[int, int] | None:
        return next(iter(self._sizes)) if len(self._sizes) == 1 else None

    @property
    def mask(self):
        """The ring the codes use (the settings' mask; the polar kind's estimate once prepared)."""
        return self.settings.mask

    # -- internals ---------------------------------------------------------------
    def _skip(self, index: int, path: str | None, reason: str) -> None:
        self.skipped.append((index, path, reason))
        where = f" ({path})" if path else ""
        warnings.warn(f"frame {index}{where} skipped: {reason}", FrameSkippedWarning, stacklevel=4)

    def _wanted(self) -> int:
        """Images to read before the encoder can start."""
        if self.settings.code == "auto":
            return _CHOICE_FRAMES
        return encoder_for(self.settings).wants_frames

    def _run(self) -> Iterator[FrameCode]:
        bar = None
        if self._progress:
            from tqdm import tqdm

            bar = tqdm(total=self._total, unit="frame", desc="encoding", file=sys.stderr, leave=False)
        pending: list = []  # what was read before the encoder could start, in order
        try:
            wanted = self._wanted()
            for pos, item in enumerate(self._source):
                rec = self._read(pos, item)
                if bar is not None:
                    bar.update(1)
                if rec is None:
                    continue
                if self._encoder is None:
                    if isinstance(rec, FrameCode) and not pending:
                        self.read += 1
                        yield rec  # precomputed: no encoder needed
                        continue
                    pending.append(rec)
                    images = [r.image for r in pending if isinstance(r, _Image)]
                    if len(images) < wanted:
                        continue
                    self._start(images)
                for r in pending or [rec]:
                    fc = self._finish(r)
                    if fc is not None:
                        self.read += 1
                        yield fc
                pending = []
            if pending:
                self._start([r.image for r in pending if isinstance(r, _Image)])
                for r in pending:
                    fc = self._finish(r)
                    if fc is not None:
                        self.read += 1
                        yield fc
            if self.read == 0 and self._misfit is not None:
                # No frame fits the cells at all: the settings (a ring outside the
                # images, too many cells), not the frames, are wrong.
                raise self._misfit
        finally:
            if bar is not None:
                bar.close()
            if _IoSequence is not None and isinstance(self._source, _IoSequence):
                # The Sequence warned already; count its skips without warning twice.
                self.skipped.extend(self._source.skipped)

    def _start(self, images: list) -> None:
        """Choose the kind (``code="auto"``) and prepare its encoder from the first images."""
        if self.settings.code == "auto":
            if not images:
                raise TypeError("code='auto' chooses the kind from images, and the first frames hold none: "
                                "pass images, or settings with the code kind")
            self.choice = choose_kind(images, mask=self.settings.mask)
            self.settings = self.settings.resolved(self.choice)
        elif self._first is not None:
            self._check_camera(self._first)
        enc = encoder_for(self.settings)
        enc.prepare(images[: enc.wants_frames])
        learned = {k: v for k, v in enc.learned().items() if getattr(self.settings, k) is None}
        if learned:
            self.settings = dataclasses.replace(self.settings, **learned)
        self._encoder = enc

    def _check_camera(self, image: np.ndarray) -> None:
        """Warn (once) when the frames clearly come from another kind of camera than the
        settings' census kind and image size (a map's: mapping frames' geometry)."""
        s = self.settings
        if s.code == "hull" or s.image_size is None:
            return
        from .codes.choose import aspect_text

        h, w = image.shape[:2]
        mw, mh = s.image_size
        ours, theirs = w / h, mw / mh
        codes = f"{encoder_for(s).describe()}, of {mw}x{mh} frames (aspect {aspect_text(mw, mh)})"
        what = None
        if max(ours / theirs, theirs / ours) > 1.5:
            what = f"frames of {w}x{h} (aspect {aspect_text(w, h)}), but the settings are for {codes}"
        else:
            try:
                look = choose_kind([self._pixels(image)])
            except (TypeError, ValueError):
                return
            if look.kind != s.code:
                what = f"frames that look like {look.kind} frames ({look.reason}), but the settings are for {codes}"
        if what is not None:
            warnings.warn(f"another camera? {what}: their codes will not match", CameraMismatchWarning, stacklevel=5)

    def _finish(self, rec) -> FrameCode | None:
        if isinstance(rec, FrameCode):
            return rec
        if isinstance(rec, tuple):  # (position, keypoints, descriptors)
            pos, kps, desc = rec
            code, n = self._encoder.encode_keypoints(kps, desc)
            return FrameCode(pos, code, n)
        try:
            code, n = self._encoder.encode(rec.image)
        except ValueError as exc:
            if "covers no pixel" not in str(exc):
                raise
            # This frame is too small for the cells: skipped and named, as an unreadable one.
            self._misfit = self._misfit or exc
            self._skip(rec.index, rec.path, str(exc))
            return None
        return FrameCode(int(rec.index), code, n, rec.timestamp, rec.pose, rec.label, rec.path)

    def _read(self, pos: int, item):
        """The item as a FrameCode (precomputed), a keypoint triple, an _Image, or None (skipped)."""
        if isinstance(item, FrameCode):
            self._need_codes(pos, item.code)
            return item
        if isinstance(item, _core.Code):
            self._need_codes(pos, item)
            return FrameCode(pos, item)
        if (_IoFrame is not None and isinstance(item, _IoFrame)) or (
            hasattr(item, "image") and hasattr(item, "index") and not isinstance(item, np.ndarray)
        ):
            # hct.io.Frame, or a frame-like object such as hct.synth.SynthFrame.
            return self._from_image(
                int(item.index), item.image, getattr(item, "path", None), getattr(item, "timestamp", None),
                getattr(item, "pose", None), getattr(item, "label", None),
            )
        if item is None:
            self._skip(pos, None, "frame is None")
            return None
        if _is_pathlike(item):
            return self._from_path(pos, os.fspath(item))
        if isinstance(item, np.ndarray):
            return self._from_image(pos, item, None, None, None, None)
        if _is_keypoint_pair(item):
            if self.settings.code != "hull":
                raise TypeError(
                    f"frame {pos} is a (keypoints, descriptors) pair, which makes a hull code, but the settings "
                    f"ask for code={self.settings.code!r}: pass images, or Settings(code='hull')"
                )
            return (pos, *item)
        raise TypeError(
            f"frame {pos}: unsupported frame type {type(item).__name__} (expected a path, a numpy "
            "image, a (keypoints, descriptors) pair, a hct.io.Frame, or a hct.Code with settings declared)"
        )

    def _need_codes(self, pos: int, code) -> None:
        if not self.allow_codes:
            raise TypeError(
                f"frame {pos} is a precomputed hct.Code: declare the settings it was made with "
                "(build_map(..., settings=...), Localizer.localize_codes(codes, settings=...))"
            )
        if code.kind != self.settings.code:
            hint = " (code='auto' is for images: give the settings the codes were made with)" \
                if self.settings.code == "auto" else ""
            raise SettingsMismatchError(
                f"frame {pos} is a {code.kind} code, but the settings are for code={self.settings.code!r}{hint}",
                ("code",),
            )

    def _from_path(self, pos: int, path: str) -> _Image | None:
        if os.path.isdir(path):
            self._skip(pos, path, "is a folder, not an image file")
            return None
        if not os.path.exists(path):
            self._skip(pos, path, "no such file")
            return None
        f, reason = None, "not a decodable image"
        with warnings.catch_warnings():
            # The reader's own warning is replaced by one below, with the position in *this*
            # stream (warnings raised inside this block would be swallowed too).
            warnings.simplefilter("ignore", FrameSkippedWarning)
            try:
                seq = read_sequence(path)
                if seq.kind == "video":
                    reason = "is a video, not an image (pass the video itself as the source)"
                else:
                    f = next(iter(seq), None)
                    if f is None and seq.skipped:
                        reason = seq.skipped[0][2]
            except (OSError, ValueError) as exc:
                reason = str(exc)
        if f is None:
            self._skip(pos, path, reason)
            return None
        return self._from_image(pos, f.image, path, f.timestamp, f.pose, f.label)

    def _from_image(self, index, image, path, timestamp, pose, label) -> _Image | None:
        img = np.asarray(image)
        if img.size == 0:
            self._skip(index, path, f"empty image of shape {img.shape}")
            return None
        img = self._pixels(img)
        if self._first is None:
            self._first = img
        size = self.settings.image_size
        if size is not None and (img.shape[1], img.shape[0]) != size:
            import cv2

            img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        self._sizes.add((img.shape[1], img.shape[0]))
        pose = None if pose is None else tuple(float(v) for v in pose)
        return _Image(int(index), img, path, timestamp, pose, label)


def encode_frames(frames, settings: Settings | None = None, *, progress: bool = False, allow_codes: bool = False) -> EncodedFrames:
    """Encode frames one at a time (lazily; no image is kept).

    Parameters
    ----------
    frames : iterable of frames, hct.io.Sequence, folder / video path, or array stack
        See the module docstring for the accepted frame forms.
    settings : Settings, optional
        Default ``Settings()``: ``code="auto"``, the kind chosen from the first frames.
    progress : bool
        Show a tqdm progress bar on stderr.
    allow_codes : bool
        Accept precomputed :class:`hct.Code` / :class:`FrameCode` items, passed through
        unchanged. Only set this when the caller knows they were made with ``settings``.

    Returns
    -------
    EncodedFrames
        An iterator of :class:`FrameCode`; ``.read`` and ``.skipped`` count the frames.

    Raises
    ------
    FileNotFoundError
        ``frames`` is a path that does not exist.
    TypeError
        An unsupported frame type, or a precomputed code without ``allow_codes``.

    Example
    -------
    >>> import numpy as np
    >>> out = encode_frames([np.zeros((64, 64), np.uint8), None], Settings(code="hull", detector="orb"))
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     codes = list(out)
    >>> len(codes), out.skipped
    (1, [(1, None, 'frame is None')])
    """
    return EncodedFrames(frames, settings if settings is not None else Settings(), progress=progress,
                         allow_codes=allow_codes)
