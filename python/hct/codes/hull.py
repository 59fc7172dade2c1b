"""``hct.encode``: from OpenCV keypoints (or plain arrays) to an :class:`hct.Code`."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Literal, Union

import numpy as np

from .. import _core
from .base import Encoder

Strength = Union[Literal["response", "norm", "size"], np.ndarray, Sequence[float]]
Layers = Union[int, Literal["all"]]

#: Default strength source; see docs/design.md and docs/results.md for the choice.
DEFAULT_STRENGTH = "response"
#: Default number of hull layers (the paper recommends 2-3).
DEFAULT_LAYERS = 2
# More layers than this many points could make is "all", and fits a machine word.
_ALL_LAYERS = 1 << 62


class FlatStrengthWarning(UserWarning):
    """The strengths on a hull layer are (nearly) all equal, so its bits are noise."""


def _keypoint_attr(kps, name: str) -> np.ndarray:
    return np.fromiter((getattr(k, name) for k in kps), np.float64, len(kps))


def _positions_and_keypoints(keypoints) -> tuple[np.ndarray, list | None]:
    """Positions (N, 2) float64, and the keypoint list when they are cv2.KeyPoint."""
    if isinstance(keypoints, np.ndarray):
        pos = keypoints
    else:
        kps = list(keypoints)
        if kps and all(hasattr(k, "pt") for k in kps):
            import cv2

            # KeyPoint_convert reads the float32 positions in C++; exact in float64.
            try:
                pos = cv2.KeyPoint_convert(kps).astype(np.float64).reshape(-1, 2)
            except cv2.error:
                pos = np.array([k.pt for k in kps], dtype=np.float64).reshape(-1, 2)
            return pos, kps
        if kps and any(hasattr(k, "pt") for k in kps):
            raise TypeError("keypoints mixes cv2.KeyPoint objects with other values")
        pos = np.asarray(kps, dtype=np.float64) if kps else np.empty((0, 2))
    if pos.dtype.kind not in "biuf":
        raise TypeError(f"keypoint positions must be numeric, got dtype {pos.dtype}")
    pos = np.asarray(pos, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"keypoint positions must have shape (N, 2), got {pos.shape}")
    return pos, None


def _descriptor_norms(descriptors, n: int) -> np.ndarray:
    if descriptors is None:
        if n == 0:
            return np.empty(0)
        raise ValueError("strength='norm' needs descriptors, but descriptors is None")
    d = np.asarray(descriptors)
    if d.ndim != 2:
        raise ValueError(f"descriptors must have shape (N, D), got {d.shape}")
    if d.dtype.kind not in "biuf":
        raise TypeError(f"descriptors must be numeric (float32 or uint8), got dtype {d.dtype}")
    return np.linalg.norm(d.astype(np.float64), axis=1)


def strengths_of(keypoints, descriptors=None, *, strength: Strength = DEFAULT_STRENGTH) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 2) and strengths (N,) as float64 arrays, validated.

    Example
    -------
    >>> pos, s = strengths_of(np.array([[0., 0.], [4., 0.], [0., 3.]]), strength=[1., 2., 3.])
    >>> s.tolist()
    [1.0, 2.0, 3.0]
    """
    pos, kps = _positions_and_keypoints(keypoints)
    n = len(pos)
    if descriptors is not None and len(descriptors) != n:
        raise ValueError(f"descriptors has {len(descriptors)} rows but there are {n} keypoints")
    if isinstance(strength, str):
        if strength == "norm":
            s = _descriptor_norms(descriptors, n)
        elif strength in ("response", "size"):
            if kps is not None:
                vals = _keypoint_attr(kps, strength)
            elif n == 0:
                vals = np.empty(0)
            else:
                raise TypeError(
                    f"strength={strength!r} needs cv2.KeyPoint objects; with an array of "
                    "positions pass strength=<array of N values> (or 'norm' with descriptors)"
                )
            s = vals
        else:
            raise ValueError(f"strength must be 'response', 'norm', 'size' or an array, got {strength!r}")
    else:
        s = np.asarray(strength)
        if s.dtype.kind not in "biuf":
            raise TypeError(f"strength array must be numeric, got dtype {s.dtype}")
        s = s.astype(np.float64).reshape(-1) if s.ndim <= 1 else s
        if s.ndim != 1 or len(s) != n:
            raise ValueError(f"strength must have one value per keypoint ({n}), got shape {np.shape(strength)}")
    return np.ascontiguousarray(pos), np.ascontiguousarray(s, dtype=np.float64)


def _depth(layers: Layers) -> int | None:
    if isinstance(layers, str):
        if layers == "all":
            return None
        raise ValueError(f"layers must be a positive int or 'all', got {layers!r}")
    if isinstance(layers, bool) or not isinstance(layers, (int, np.integer)):
        raise TypeError(f"layers must be a positive int or 'all', got {type(layers).__name__}")
    if layers < 1:
        raise ValueError(f"layers must be at least 1, got {layers}")
    return int(layers)


def encode(keypoints, descriptors=None, *, layers: Layers = DEFAULT_LAYERS, strength: Strength = DEFAULT_STRENGTH) -> _core.Code:
    """Hull Census Transform code of one image's keypoints.

    The keypoint positions are peeled into convex hull layers (outermost first); each
    hull site gets one bit, 0 when its strength is below that of the previous site
    clockwise (as seen in the image), else 1.

    Parameters
    ----------
    keypoints : list of cv2.KeyPoint, or array (N, 2) of pixel positions (x, y)
    descriptors : array (N, D) or None
        Only used by ``strength="norm"``; OpenCV returns None when it finds nothing.
    layers : int or "all"
        Number of hull layers to keep (default 2). A code can have fewer layers when the
        points run out; peeling stops when the rest is fewer than 3 points or collinear.
    strength : "response", "norm", "size" or array (N,)
        What is compared along a hull: the keypoint response (default), the
        descriptor's L2 norm (the paper's literal Eq. 3; unit-length for SURF/KAZE, so
        the bits are noise and a FlatStrengthWarning is raised), the keypoint size, or
        your own values.

    Returns
    -------
    hct.Code

    Example
    -------
    >>> import numpy as np, hct
    >>> pts = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5]], float)
    >>> hct.encode(pts, strength=[1, 3, 2, 4, 0], layers=1)
    hct.Code(['0101'])
    """
    depth = layers if type(layers) is int and layers >= 1 else _depth(layers)
    if depth is not None and depth > _ALL_LAYERS:
        depth = None  # every layer takes at least 3 points: that many is "all"
    fast = None
    if descriptors is None or (hasattr(keypoints, "__len__") and len(descriptors) == len(keypoints)):
        # KeyPoint lists and float64 arrays are read in Rust; the rest is checked here.
        fast = _core.encode_fast(keypoints, strength, depth)
    if fast is None:
        pos, s = strengths_of(keypoints, descriptors, strength=strength)
        code, flat = _core.encode_arrays(pos, s, depth)
    else:
        code, flat = fast
    if flat:
        what = "descriptor norms" if isinstance(strength, str) and strength == "norm" else "strengths"
        warnings.warn(
            f"the {what} on hull layer(s) {flat} are all equal within a relative "
            f"{_core.FLAT_TOLERANCE:g}: those bits carry no information"
            + (" (SURF/KAZE-style descriptors are unit length; use strength='response')" if what != "strengths" else ""),
            FlatStrengthWarning,
            stacklevel=2,
        )
    return code


class HullEncoder(Encoder):
    """The hull kind's encoder: one OpenCV detector for the whole run (creating it per
    frame costs as much as a small image), keypoints kept inside the settings' ring."""

    kind = "hull"
    FEATURES = True

    def __init__(self, settings):
        super().__init__(settings)
        self._detector = None
        self._masks: dict = {}

    @classmethod
    def merged(cls, options: dict | None) -> dict:
        if options:
            raise ValueError(
                f"the hull kind takes no code options (use detector=, strength=, layers=), got {sorted(options)}"
            )
        return {}

    def prepare(self, images: list) -> None:
        from ..features import make_detector

        s = self.settings
        self._detector = make_detector(s.detector, max_features=s.max_features)

    @staticmethod
    def pixels(image):
        from ..features import _gray

        return _gray(image)

    def encode(self, image):
        mask = None
        ring = self.settings.mask
        if ring is not None:
            mask = self._masks.get(image.shape)
            if mask is None:
                mask = self._masks[image.shape] = ring.to_image(image.shape)
        kps, desc = self._detector.detectAndCompute(image, mask)
        return self.encode_keypoints(kps, desc)

    def encode_keypoints(self, keypoints, descriptors):
        s = self.settings
        return encode(keypoints, descriptors, layers=s.layers, strength=s.strength), len(keypoints)

    @classmethod
    def encode_one(cls, image, *, mask=None, **options):
        from ..features import DEFAULT_DETECTOR, extract
        from .census import as_image

        extra = sorted(set(options) - {"detector", "layers", "strength", "max_features"})
        if extra:
            raise ValueError(f"unknown option(s) for kind 'hull': {', '.join(extra)}")
        kps, desc = extract(as_image(image), detector=options.get("detector", DEFAULT_DETECTOR), mask=mask,
                            max_features=options.get("max_features"))
        return encode(kps, desc, layers=options.get("layers", DEFAULT_LAYERS),
                      strength=options.get("strength", DEFAULT_STRENGTH))

    def describe(self) -> str:
        s = self.settings
        cap = "" if s.max_features is None else f", at most {s.max_features} keypoints"
        ring = "" if s.mask is None else ", keypoints inside the ring"
        return f"hull census of {s.detector} keypoints, {s.layers} layers, strength {s.strength}{cap}{ring}"
