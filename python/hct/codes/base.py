"""The encoder protocol every code kind implements, so that the pipeline, the maps and
the CLI hold no per-kind branches (docs/design.md, "Each kind owns its encoder").

A kind's :class:`Encoder` is made from a :class:`hct.pipeline.Settings`; it is
*prepared* once from the first frames of a run (the ring of the polar kind, the
detector of the hull kind), then *encodes* frame after frame, and *describes*
itself for ``hct info`` and messages. What preparing found (the polar ring) is
given back by :meth:`Encoder.learned`, so a map records the geometry its codes used.

Example
-------
>>> import numpy as np
>>> from hct.codes import encoder_for
>>> from hct.pipeline import Settings
>>> enc = encoder_for(Settings(code="grid"))
>>> enc.prepare([])
>>> code, n_keypoints = enc.encode(np.zeros((120, 160), np.uint8))
>>> code.kind, n_keypoints, enc.describe()
('grid', None, 'grid census 24x12 cells, stat two-scale, query weights')
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

__all__ = ["CensusEncoder", "Encoder"]


class Encoder:
    """One code kind's encoder; subclasses set :attr:`kind` and implement :meth:`encode`."""

    #: The kind's name, as in ``Settings.code`` and ``Code.kind``.
    kind: ClassVar[str] = ""
    #: Default options (the census kinds'; the hull kind has none).
    DEFAULTS: ClassVar[dict] = {}
    #: The two options ``--cells CxR`` sets (None: the kind has no cells).
    CELLS: ClassVar[tuple[str, str] | None] = None
    #: The option ``--field TOP,BOTTOM`` sets (None: the kind takes no field).
    FIELD: ClassVar[str | None] = None
    #: Whether the keypoint options (detector, strength, layers, max_features) apply.
    FEATURES: ClassVar[bool] = False

    def __init__(self, settings: Any):
        self.settings = settings
        self.options = dict(settings.code_options)

    @classmethod
    def merged(cls, options: dict | None) -> dict:
        """The kind's defaults updated with ``options``; unknown names raise."""
        out = dict(cls.DEFAULTS)
        extra = sorted(set(options or {}) - set(out))
        if extra:
            raise ValueError(
                f"unknown option(s) for kind {cls.kind!r}: {', '.join(extra)}; it takes {', '.join(sorted(out))}"
            )
        out.update(options or {})
        return out

    @classmethod
    def check_options(cls, options: dict | None) -> dict:
        """:meth:`merged`, each option in canonical form (for :class:`hct.pipeline.Settings`)."""
        return {k: cls.normalise(k, v) for k, v in cls.merged(options).items()}

    @classmethod
    def normalise(cls, name: str, value):
        """One option in canonical form (ints, tuples), so equal settings compare equal."""
        from .census import check_planes, check_stat

        if name == "planes":
            return check_planes(value)
        if name == "stat":
            return check_stat(value)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 1024:
            raise ValueError(f"Settings.code_options: {name} must be an int in 1..1024, got {value!r}")
        return int(value)

    #: How many first frames :meth:`prepare` wants (0: it needs none).
    @property
    def wants_frames(self) -> int:
        return 0

    def prepare(self, images: list) -> None:
        """Get ready from the run's first frames (as many as :attr:`wants_frames`)."""

    @staticmethod
    def pixels(image: np.ndarray) -> np.ndarray:
        """The image as this kind reads it, before resizing (census kinds: floats to gray)."""
        if image.dtype not in (np.uint8, np.uint16) or image.ndim not in (2, 3):
            from ..features import _gray

            return _gray(image)  # lenient, as for the hull kind: floats in [0, 1] or [0, 255]
        return image

    def learned(self) -> dict:
        """Settings fields that :meth:`prepare` found (e.g. ``{"mask": ring}``)."""
        return {}

    def encode(self, image: np.ndarray):
        """``(code, n_keypoints or None)`` of one image (uint8/uint16 after resizing)."""
        raise NotImplementedError

    def encode_keypoints(self, keypoints, descriptors):
        """``(code, n_keypoints)`` of a ``(keypoints, descriptors)`` pair (hull kind only)."""
        raise TypeError(
            f"a (keypoints, descriptors) pair makes a hull code, but the settings ask for code={self.kind!r}: "
            "pass images, or Settings(code='hull')"
        )

    def describe(self) -> str:
        """One line for people: the kind and what shapes its codes."""
        return self.kind

    @classmethod
    def encode_one(cls, image, *, mask=None, **options):
        """The code of one image (:func:`hct.encode_image` for this kind)."""
        raise NotImplementedError


class CensusEncoder(Encoder):
    """A census kind: the image goes to the kind module's ``encode(image, **options)``."""

    #: The kind's module function ``encode(image, **options)``.
    @staticmethod
    def encode_image(image, **options):
        raise NotImplementedError

    def encode(self, image: np.ndarray):
        from .census import as_image

        return type(self).encode_image(as_image(image), **self.options), None

    @classmethod
    def cells_drawn(cls, shape, options: dict, mask=None) -> dict:
        """Where the cells lie, for :func:`hct.draw.draw_cells`: ``{"field": (x0, y0, x1, y1)}``
        (the whole image here) or ``{"ring": mask}``."""
        h, w = shape[:2]
        return {"field": (0, 0, w, h)}

    @classmethod
    def encode_one(cls, image, *, mask=None, **options):
        if mask is not None:
            raise ValueError(f"mask is for the polar and hull kinds; the {cls.kind} kind takes field options instead")
        return cls.encode_image(image, **cls.merged(options))
