"""Write rendered frames to disk in the layout of the COLD database."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping

import cv2

from .._atomic import write_atomic

__all__ = ["write_sequence", "cold_filename"]


def cold_filename(timestamp: float, pose, ext: str = "jpeg") -> str:
    """COLD image name, e.g. ``t1152886489.631946_x0.200554_y0.000158_a0.000639.jpeg``.

    Examples
    --------
    >>> cold_filename(1.5, (0.2, -1.0, 3.0))
    't1.500000_x0.200000_y-1.000000_a3.000000.jpeg'
    """
    x, y, a = pose
    return f"t{timestamp:.6f}_x{x:.6f}_y{y:.6f}_a{a:.6f}.{ext}"


def write_sequence(frames: Iterable, folder, *, ext: str = "jpeg", quality: int = 95,
                   labels: Mapping[str, str] | None = None) -> list[str]:
    """Write frames as ``<folder>/omni_cam/<name>`` plus ``<folder>/localization/places.lst``.

    ``places.lst`` has one line ``<filename> <LABEL>`` per frame, in frame order,
    as in COLD. Every file is written atomically (temporary file, then
    ``os.replace``); ``places.lst`` is written last, so its presence means the
    sequence is complete.

    Parameters
    ----------
    frames : iterable of SynthFrame
        Consumed once (a :func:`render_tour` iterator is fine).
    folder : str or path-like
        Created if missing.
    ext : str
        ``"jpeg"`` (as COLD) or ``"png"``.
    quality : int
        JPEG quality.
    labels : mapping, optional
        Renames labels (e.g. ``{"corridor": "CR"}``); unmapped ones are kept.

    Returns
    -------
    list of str
        Paths of the written images, in frame order.

    Examples
    --------
    >>> import tempfile
    >>> from hct.synth import FloorPlan, Tour, render_tour
    >>> plan = FloorPlan.generate(seed=0)
    >>> d = tempfile.mkdtemp()
    >>> paths = write_sequence(render_tour(plan, Tour.mapping(plan, frames=2), size=(128, 96)), d)
    >>> len(paths), open(os.path.join(d, "localization", "places.lst")).read().split()[1]
    (2, 'corridor')
    """
    ext = ext.lower().lstrip(".")
    if ext in ("jpeg", "jpg"):
        params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)]
        enc = ".jpg"
    elif ext == "png":
        params, enc = [], ".png"
    else:
        raise ValueError(f"ext must be 'jpeg' or 'png', got {ext!r}")
    folder = os.fspath(folder)
    img_dir = os.path.join(folder, "omni_cam")
    loc_dir = os.path.join(folder, "localization")
    os.makedirs(img_dir, exist_ok=True)
    os.makedirs(loc_dir, exist_ok=True)
    lines, paths = [], []
    for fr in frames:
        name = cold_filename(fr.timestamp, fr.pose, ext)
        ok, buf = cv2.imencode(enc, fr.image, params)
        if not ok:
            raise OSError(f"could not encode frame {fr.index}")
        path = os.path.join(img_dir, name)
        write_atomic(path, buf.tobytes())
        label = labels.get(fr.label, fr.label) if labels else fr.label
        if any(c.isspace() for c in label) or not label:
            raise ValueError(f"label {label!r} must be a non-empty word")
        lines.append(f"{name} {label}\n")
        paths.append(path)
    write_atomic(os.path.join(loc_dir, "places.lst"), "".join(lines).encode())
    return paths
