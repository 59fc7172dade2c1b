"""``hct.extract``: keypoints and descriptors from an image with a stock OpenCV build."""

from __future__ import annotations

import numpy as np

from .limits import MAX_FEATURES

#: Default detector; chosen by measurement in docs/results.md.
DEFAULT_DETECTOR = "sift"

DETECTORS = ("sift", "orb", "akaze", "kaze", "brisk", "surf")

_NONFREE_HELP = (
    "SURF is patented and is not in the pip builds of OpenCV (opencv-contrib-python-headless "
    "is built without OPENCV_ENABLE_NONFREE). Use a free detector instead: 'kaze' (a SURF-like "
    "64-float descriptor), 'akaze', 'sift' or 'orb' -- or build OpenCV with "
    "-DOPENCV_ENABLE_NONFREE=ON yourself."
)


class DetectorUnavailableError(RuntimeError):
    """The requested detector is not in this OpenCV build."""


def _factory(cv2, name: str):
    # OpenCV 5 moved KAZE/AKAZE/BRISK into xfeatures2d; 4.x has them at the top level.
    for where in (cv2, getattr(cv2, "xfeatures2d", None)):
        if where is not None and hasattr(where, name):
            return getattr(where, name)
    return None


def make_detector(detector: str = DEFAULT_DETECTOR, *, max_features: int | None = None):
    """An OpenCV Feature2D for ``detector`` (see :data:`DETECTORS`)."""
    import cv2

    if max_features is not None and not 1 <= max_features <= MAX_FEATURES:
        raise ValueError(f"max_features must be in 1..{MAX_FEATURES} (OpenCV takes a C int), got {max_features}")
    name = detector.lower()
    if name == "surf":
        create = _factory(cv2, "SURF_create")
        if create is None:
            raise DetectorUnavailableError(_NONFREE_HELP)
        try:
            return create()
        except cv2.error as e:
            raise DetectorUnavailableError(_NONFREE_HELP) from e
    if name == "sift":
        return cv2.SIFT_create(nfeatures=max_features or 0)
    if name == "orb":
        return cv2.ORB_create(nfeatures=max_features or 1000)
    names = {"akaze": "AKAZE_create", "kaze": "KAZE_create", "brisk": "BRISK_create"}
    if name not in names:
        raise ValueError(f"unknown detector {detector!r}; choose one of {', '.join(DETECTORS)}")
    create = _factory(cv2, names[name])
    if create is None:
        raise DetectorUnavailableError(f"this OpenCV build has no {names[name]}")
    return create()


def _gray(image: np.ndarray) -> np.ndarray:
    import cv2

    img = np.asarray(image)
    if img.dtype.kind == "u" and img.dtype.itemsize == 2:
        # the high byte, as cv2.imread gives a 16-bit file in 8 bits: the same keypoints
        # from an array as from the file through the CLI (before: clipped at 255)
        img = (img.astype(np.uint16) >> 8).astype(np.uint8)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    elif img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    elif img.ndim != 2:
        raise ValueError(f"image must be (H, W) or (H, W, 3), got shape {img.shape}")
    if img.dtype != np.uint8:
        if img.dtype.kind == "f":
            img = np.clip(img * (255.0 if img.max(initial=0) <= 1.0 else 1.0), 0, 255).astype(np.uint8)
        else:
            img = np.clip(img, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


def extract(image: np.ndarray, *, detector: str = DEFAULT_DETECTOR, mask=None, max_features: int | None = None):
    """Detect keypoints and compute descriptors.

    Parameters
    ----------
    image : array (H, W) gray or (H, W, 3) BGR
    detector : "sift" (default), "orb", "akaze", "kaze", "brisk" or "surf"
        "surf" works only where OpenCV was built with OPENCV_ENABLE_NONFREE; the pip build
        raises :class:`DetectorUnavailableError` naming the free alternatives.
    mask : None, a uint8 image mask (nonzero = keep), or an object with ``to_image(shape)``
        such as :class:`hct.mask.RingMask`.

    Returns
    -------
    (keypoints, descriptors) : tuple of cv2.KeyPoint, and an (N, D) array or None

    Example
    -------
    >>> import numpy as np, hct
    >>> kps, desc = hct.extract(np.zeros((64, 64), np.uint8))
    >>> len(kps)
    0
    """
    gray = _gray(image)
    m = None
    if mask is not None:
        m = mask.to_image(gray.shape) if hasattr(mask, "to_image") else np.asarray(mask)
        if m.shape[:2] != gray.shape:
            raise ValueError(f"mask shape {m.shape[:2]} does not match image shape {gray.shape}")
        m = np.ascontiguousarray((m > 0).astype(np.uint8) * 255)
    kps, desc = make_detector(detector, max_features=max_features).detectAndCompute(gray, m)
    return tuple(kps), desc
