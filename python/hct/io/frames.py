"""The :class:`Frame` type yielded by every frame source."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Frame", "FrameSkippedWarning"]


class FrameSkippedWarning(UserWarning):
    """A frame could not be read or decoded and was left out of the sequence.

    The frame is also recorded in ``Sequence.skipped`` as
    ``(index, path_or_None, reason)``.
    """


@dataclass(frozen=True, eq=False)
class Frame:
    """One image of a sequence, with what is known about it.

    Parameters
    ----------
    index : int
        Position in the source sequence, 0-based, counted before ``stride`` and
        before any frame was skipped (so it stays aligned with, e.g., the lines
        of a COLD ``places.lst``).
    image : numpy.ndarray
        ``uint8`` image, ``(H, W)`` grey or ``(H, W, 3)`` BGR (OpenCV order).
    path : str or None
        File the image was read from; ``None`` for video frames and arrays.
    timestamp : float or None
        Seconds. From COLD file names (Unix time), from the video position
        (``CAP_PROP_POS_MSEC``, seconds since the start), else ``None``.
    pose : tuple of float or None
        ``(x metres, y metres, heading radians)`` odometry from COLD names.
    label : str or None
        Room / place label when known (COLD ``places.lst``).

    Notes
    -----
    Frames compare and hash by identity: comparing the pixel arrays field by
    field would be slow and ambiguous. The image is left out of ``repr``.

    Examples
    --------
    >>> import numpy as np
    >>> f = Frame(index=0, image=np.zeros((4, 6), np.uint8), path=None,
    ...           timestamp=None, pose=None, label=None)
    >>> f.image.shape
    (4, 6)
    """

    index: int
    image: np.ndarray = field(repr=False)
    path: str | None = None
    timestamp: float | None = None
    pose: tuple[float, float, float] | None = None
    label: str | None = None

    def __post_init__(self) -> None:
        # Checked once here so that every consumer can rely on the layout.
        img = self.image
        if not isinstance(img, np.ndarray) or img.dtype != np.uint8:
            raise TypeError(
                f"Frame {self.index}: image must be a uint8 numpy array, got "
                f"{type(img).__name__}"
                + (f" of dtype {img.dtype}" if isinstance(img, np.ndarray) else "")
            )
        if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
            raise ValueError(
                f"Frame {self.index}: image must have shape (H, W) or (H, W, 3), "
                f"got {img.shape}"
            )
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)):
            raise TypeError(f"Frame index must be an int, got {self.index!r}")
        if self.index < 0:
            raise ValueError(f"Frame index must be >= 0, got {self.index}")
        object.__setattr__(self, "index", int(self.index))

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of :attr:`image`."""
        return self.image.shape
