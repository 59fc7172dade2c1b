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

import os
import sys
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, fields
from typing import Any, Union

import numpy as np

from . import _core
from .codes import IMAGE_KINDS, KINDS, options_of
from .codes.census import as_image
from .codes.hull import DEFAULT_LAYERS, DEFAULT_STRENGTH, encode
from .features import DEFAULT_DETECTOR, DETECTORS, _gray, make_detector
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

#: Code kind of ``Settings(code="hull")``: the polar census, for mirror-ring cameras (chosen by
#: measurement, docs/results.md); "grid" for ordinary cameras, "panorama" for 360-degree
#: panoramas, "hull" for the paper's method.
DEFAULT_CODE = "polar"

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
    code : {"polar", "panorama", "grid", "hull"}
        Code kind (default ``"polar"``, see :func:`hct.encode_image`).
    code_options : dict, optional
        Options of a census kind (``sectors``, ``bands``, ``planes``, ...); missing ones
        take the kind's defaults, and the full set is stored.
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

    Examples
    --------
    >>> s = Settings(code="hull", detector="orb", layers=3)
    >>> s.detector, s.strength, s.layers
    ('orb', 'response', 3)
    >>> Settings.from_dict(s.to_dict()) == s
    True
    >>> Settings(code="grid", code_options={"cols": 16}).options
    {'cols': 16, 'planes': ((1, 0),), 'rows': 12, 'stat': 'opponent'}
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

    def __post_init__(self) -> None:
        if not isinstance(self.code, str) or self.code not in KINDS:
            raise ValueError(f"Settings.code must be one of {', '.join(KINDS)}, got {self.code!r}")
        opts = self.code_options
        if isinstance(opts, tuple):
            opts = dict(opts)
        if opts is not None and not isinstance(opts, dict):
            raise TypeError(f"Settings.code_options must be a dict or None, got {type(opts).__name__}")
        full = _normalise_options(self.code, options_of(self.code, opts))
        object.__setattr__(self, "code_options", tuple(sorted(full.items())))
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
        """The census kind's options (all of them), empty for the hull kind."""
        return dict(self.code_options)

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
        hct.pipeline.SettingsMismatchError: settings differ in code, code_options: these codes were made with code='polar', code_options=(('bands', 4), ('planes', ((0, 1), (1, 0))), ('sectors', 64), ('stat', 'mean+rg')), but the reference uses code='grid', code_options=(('cols', 24), ('planes', ((1, 0),)), ('rows', 12), ('stat', 'opponent'))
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


def _normalise_options(kind: str, opts: dict) -> dict:
    """Options in one canonical form (ints, tuples), so equal settings compare equal."""
    from .codes.census import check_planes

    out = {}
    for k, v in opts.items():
        if k == "planes":
            out[k] = check_planes(v)
        elif k == "stat":
            from .codes.census import check_stat

            out[k] = check_stat(v)
        elif k == "rows" and kind == "panorama":
            try:
                top, bottom = (float(x) for x in v)
            except (TypeError, ValueError):
                raise ValueError(f"Settings.code_options: rows must be (top, bottom) fractions, got {v!r}") from None
            if not 0.0 <= top < bottom <= 1.0:
                raise ValueError(f"Settings.code_options: rows must satisfy 0 <= top < bottom <= 1, got {v!r}")
            out[k] = (top, bottom)
        else:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 1024:
                raise ValueError(f"Settings.code_options: {k} must be an int in 1..1024, got {v!r}")
            out[k] = int(v)
    return out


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


class EncodedFrames(Iterator[FrameCode]):
    """Lazy iterator of :class:`FrameCode`, returned by :func:`encode_frames`.

    Attributes
    ----------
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
        self.allow_codes = allow_codes
        self.read = 0
        self.skipped: list[tuple[int, str | None, str]] = []
        self._sizes: set[tuple[int, int]] = set()
        self._detector = None
        self._mask_cache: dict[tuple[int, int], np.ndarray] = {}
        self._misfit: ValueError | None = None  # the first frame the census cells did not fit
        #: The polar kind's ring: the settings' mask, or the one estimated from the first frame.
        self.mask = settings.mask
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

    # -- internals ---------------------------------------------------------------
    def _skip(self, index: int, path: str | None, reason: str) -> None:
        self.skipped.append((index, path, reason))
        where = f" ({path})" if path else ""
        warnings.warn(f"frame {index}{where} skipped: {reason}", FrameSkippedWarning, stacklevel=4)

    def _run(self) -> Iterator[FrameCode]:
        bar = None
        if self._progress:
            from tqdm import tqdm

            bar = tqdm(total=self._total, unit="frame", desc="encoding", file=sys.stderr, leave=False)
        try:
            for pos, item in enumerate(self._source):
                fc = self._one(pos, item)
                if bar is not None:
                    bar.update(1)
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

    def _one(self, pos: int, item) -> FrameCode | None:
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
            kps, desc = item
            code = encode(kps, desc, layers=self.settings.layers, strength=self.settings.strength)
            return FrameCode(pos, code, len(kps))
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
            raise SettingsMismatchError(
                f"frame {pos} is a {code.kind} code, but the settings are for code={self.settings.code!r}",
                ("code",),
            )

    def _from_path(self, pos: int, path: str) -> FrameCode | None:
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

    def _from_image(self, index, image, path, timestamp, pose, label) -> FrameCode | None:
        img = np.asarray(image)
        if img.size == 0:
            self._skip(index, path, f"empty image of shape {img.shape}")
            return None
        if self.settings.code == "hull":
            img = _gray(img)
        elif img.dtype not in (np.uint8, np.uint16) or img.ndim not in (2, 3):
            img = _gray(img)  # lenient, as for the hull kind: floats in [0, 1] or [0, 255]
        size = self.settings.image_size
        if size is not None and (img.shape[1], img.shape[0]) != size:
            import cv2

            img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        self._sizes.add((img.shape[1], img.shape[0]))
        pose = None if pose is None else tuple(float(v) for v in pose)
        if self.settings.code != "hull":
            try:
                code = self._census(as_image(img))
            except ValueError as exc:
                if "covers no pixel" not in str(exc):
                    raise
                # This frame is too small for the cells: skipped and named, as an unreadable one.
                self._misfit = self._misfit or exc
                self._skip(index, path, str(exc))
                return None
            return FrameCode(int(index), code, None, timestamp, pose, label, path)
        mask = None
        if self.settings.mask is not None:
            mask = self._mask_cache.get(img.shape)
            if mask is None:
                mask = self._mask_cache[img.shape] = self.settings.mask.to_image(img.shape)
        if self._detector is None:
            # One detector for the whole run: creating it per frame costs as much as a small image.
            self._detector = make_detector(self.settings.detector, max_features=self.settings.max_features)
        kps, desc = self._detector.detectAndCompute(img, mask)
        code = encode(kps, desc, layers=self.settings.layers, strength=self.settings.strength)
        return FrameCode(int(index), code, len(kps), timestamp, pose, label, path)

    def _census(self, img: np.ndarray) -> _core.Code:
        kind, opts = self.settings.code, self.settings.options
        if kind != "polar":
            return IMAGE_KINDS[kind].encode(img, **opts)
        if self.mask is None:
            from .mask import estimate_ring

            # One ring for the whole run, from its first frame: a ring estimated per
            # frame would wobble, and the map must record the one its codes used.
            self.mask = estimate_ring(img)
        return IMAGE_KINDS["polar"].encode(img, mask=self.mask, **opts)


def encode_frames(frames, settings: Settings | None = None, *, progress: bool = False, allow_codes: bool = False) -> EncodedFrames:
    """Encode frames one at a time (lazily; no image is kept).

    Parameters
    ----------
    frames : iterable of frames, hct.io.Sequence, folder / video path, or array stack
        See the module docstring for the accepted frame forms.
    settings : Settings, optional
        Default ``Settings(code="hull")``.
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
    return EncodedFrames(frames, settings if settings is not None else Settings(code="hull"), progress=progress, allow_codes=allow_codes)
