"""The code kinds behind one protocol: every kind gives an :class:`hct.Code` with a
``kind`` and ``params``, ``bytes(code)`` / ``Code.from_bytes``, :func:`hct.distance`,
:func:`hct.similarity` and an exact :class:`hct.Index`.

- :mod:`.hull`: the paper's Hull Census Transform of keypoints (:func:`hct.encode`);
- :mod:`.polar`: census of a mirror-ring image unwrapped into sectors x bands;
- :mod:`.panorama`: census of a 360-degree panorama's columns x bands;
- :mod:`.grid`: census of a plain thumbnail, for ordinary cameras.

:func:`encode_image` picks the kind by name.
"""

from __future__ import annotations

from . import grid, panorama, polar

__all__ = ["KINDS", "IMAGE_KINDS", "encode_image", "options_of"]

#: Every code kind.
KINDS = ("polar", "panorama", "grid", "hull")
#: Census kinds and their defaults (the hull kind's options are the detector's).
IMAGE_KINDS = {"polar": polar, "panorama": panorama, "grid": grid}


def options_of(kind: str, options: dict | None = None) -> dict:
    """The kind's default options updated with ``options``; unknown names raise."""
    if kind == "hull":
        if options:
            raise ValueError(
                f"the hull kind takes no code options (use detector=, strength=, layers=), got {sorted(options)}"
            )
        return {}
    if kind not in IMAGE_KINDS:
        raise ValueError(f"unknown code kind {kind!r}; choose one of {', '.join(KINDS)}")
    out = dict(IMAGE_KINDS[kind].DEFAULTS)
    extra = sorted(set(options or {}) - set(out))
    if extra:
        raise ValueError(f"unknown option(s) for kind {kind!r}: {', '.join(extra)}; it takes {', '.join(sorted(out))}")
    out.update(options or {})
    return out


def encode_image(image, *, kind: str = "polar", mask=None, **options):
    """The code of one image, of any kind.

    Parameters
    ----------
    image : array or path
        uint8 or uint16, ``(H, W)`` gray, ``(H, W, 3)`` BGR or ``(H, W, 4)`` BGRA, or
        a path to an image file.
    kind : {"polar", "panorama", "grid", "hull"}
        ``"polar"`` for mirror-ring (catadioptric) images, ``"panorama"`` for 360-degree
        panoramas, ``"grid"`` for ordinary cameras, ``"hull"`` for the paper's hull
        census of keypoints (``hct.encode(*hct.extract(image, ...))``).
    mask : hct.RingMask, optional
        ``polar``: the ring (estimated from the image when None). ``hull``: keypoints
        are only detected inside it. Not used by the other kinds.
    **options
        The kind's options (see :func:`hct.codes.polar.encode`,
        :func:`hct.codes.panorama.encode`, :func:`hct.codes.grid.encode`); for
        ``hull``: ``detector``, ``layers``, ``strength``, ``max_features``.

    Returns
    -------
    hct.Code

    Examples
    --------
    >>> import numpy as np, hct
    >>> img = np.full((120, 160), 7, np.uint8)          # every cell ties: every bit is 1
    >>> c = hct.encode_image(img, kind="grid")
    >>> set("".join(c.bits)), c.kind
    ({'1'}, 'grid')
    """
    if not isinstance(kind, str):
        raise TypeError(f"kind must be a string, got {type(kind).__name__}")
    if kind == "hull":
        from .census import as_image
        from ..features import DEFAULT_DETECTOR, extract
        from .hull import DEFAULT_LAYERS, DEFAULT_STRENGTH, encode

        extra = sorted(set(options) - {"detector", "layers", "strength", "max_features"})
        if extra:
            raise ValueError(f"unknown option(s) for kind 'hull': {', '.join(extra)}")
        kps, desc = extract(as_image(image), detector=options.get("detector", DEFAULT_DETECTOR), mask=mask,
                            max_features=options.get("max_features"))
        return encode(kps, desc, layers=options.get("layers", DEFAULT_LAYERS),
                      strength=options.get("strength", DEFAULT_STRENGTH))
    opts = options_of(kind, options)
    if kind == "polar":
        return polar.encode(image, mask=mask, **opts)
    if mask is not None:
        raise ValueError(f"mask is for the polar and hull kinds; the {kind} kind takes field options instead")
    return IMAGE_KINDS[kind].encode(image, **opts)
