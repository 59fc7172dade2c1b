"""The code kinds behind one protocol: every kind gives an :class:`hct.Code` with a
``kind`` and ``params``, ``bytes(code)`` / ``Code.from_bytes``, :func:`hct.distance`,
:func:`hct.similarity` and an exact :class:`hct.Index`.

- :mod:`.hull`: the paper's Hull Census Transform of keypoints (:func:`hct.encode`);
- :mod:`.polar`: census of a mirror-ring image unwrapped into sectors x bands;
- :mod:`.panorama`: census of a 360-degree panorama's columns x bands;
- :mod:`.grid`: census of a plain thumbnail, for ordinary cameras.

Each kind owns an encoder (:mod:`.base`); :data:`ENCODERS` maps names to them, and
:func:`choose_kind` picks one from the first frames for ``code="auto"``.
:func:`encode_image` encodes one image with a kind named.
"""

from __future__ import annotations

from .base import Encoder
from .choose import Choice, choose_kind
from .grid import GridEncoder
from .hull import HullEncoder
from .panorama import PanoramaEncoder
from .polar import PolarEncoder

__all__ = ["CODES", "ENCODERS", "KINDS", "Choice", "Encoder", "choose_kind", "encode_image", "encoder_for",
           "options_of"]

#: The encoder of every code kind, by name.
ENCODERS: dict[str, type[Encoder]] = {e.kind: e for e in (PolarEncoder, PanoramaEncoder, GridEncoder, HullEncoder)}
#: Every code kind.
KINDS = tuple(ENCODERS)
#: What ``Settings.code`` and ``--code`` accept: a kind, or "auto" (:func:`choose_kind`).
CODES = ("auto",) + KINDS


def encoder_class(kind: str) -> type[Encoder]:
    """The encoder class of ``kind``; an unknown name raises ``ValueError``."""
    if not isinstance(kind, str):
        raise TypeError(f"kind must be a string, got {type(kind).__name__}")
    try:
        return ENCODERS[kind]
    except KeyError:
        raise ValueError(f"unknown code kind {kind!r}; choose one of {', '.join(KINDS)}") from None


def encoder_for(settings) -> Encoder:
    """A new encoder for concrete :class:`hct.pipeline.Settings` (not ``code="auto"``)."""
    return encoder_class(settings.code)(settings)


def options_of(kind: str, options: dict | None = None) -> dict:
    """The kind's default options updated with ``options``; unknown names raise."""
    return encoder_class(kind).merged(options)


def encode_image(image, *, kind: str = "auto", mask=None, **options):
    """The code of one image, of any kind.

    Parameters
    ----------
    image : array or path
        uint8 or uint16, ``(H, W)`` gray, ``(H, W, 3)`` BGR or ``(H, W, 4)`` BGRA, or
        a path to an image file.
    kind : {"grid", "polar", "panorama", "hull", "auto"}
        ``"polar"`` for mirror-ring (catadioptric) images, ``"panorama"`` for 360-degree
        panoramas, ``"grid"`` for ordinary cameras, ``"hull"`` for the paper's
        hull census of keypoints (``hct.encode(*hct.extract(image, ...))``), ``"auto"`` (default):
        the kind :func:`choose_kind` picks for this image.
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
    >>> hct.encode_image(img, kind="auto").kind          # no mirror ring, aspect 4:3
    'grid'
    """
    if isinstance(kind, str) and kind == "auto":
        from .census import as_image

        image = as_image(image)
        choice = choose_kind([image], mask=mask)
        kind, mask = choice.kind, choice.mask if choice.kind == "polar" else mask
    return encoder_class(kind).encode_one(image, mask=mask, **options)
