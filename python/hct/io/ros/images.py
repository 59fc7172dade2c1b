"""``sensor_msgs/Image`` and ``sensor_msgs/CompressedImage`` messages to OpenCV images.

Only numpy and OpenCV are used here; the messages are the deserialised objects of
``rosbags`` (any object with the message's fields will do).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..header import too_many_pixels
from ..sources import decode_bytes

__all__ = [
    "COMPRESSED",
    "ENCODINGS",
    "IMAGE_TYPES",
    "RAW",
    "UnsupportedImageError",
    "decode",
]

RAW = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
#: Message types read as frames.
IMAGE_TYPES = (RAW, COMPRESSED)

#: Raw encodings read: name -> (channels, bytes per channel, conversion to BGR).
ENCODINGS = {
    "mono8": (1, 1, None),
    "mono16": (1, 2, None),
    "rgb8": (3, 1, cv2.COLOR_RGB2BGR),
    "bgr8": (3, 1, None),
    "rgba8": (4, 1, cv2.COLOR_RGBA2BGR),
    "bgra8": (4, 1, cv2.COLOR_BGRA2BGR),
}
_COMPRESSED_FORMATS = ("jpeg", "jpg", "png")


class UnsupportedImageError(ValueError):
    """A topic's images come in an encoding or format this reader does not read.

    Raised for the whole topic, unlike a single corrupt frame, which is skipped.
    """


def check_supported(msgtype: str, msg) -> None:
    """Raise :class:`UnsupportedImageError` naming the encoding or format of ``msg``."""
    if msgtype == RAW:
        enc = str(msg.encoding)
        if enc.lower() not in ENCODINGS:
            raise UnsupportedImageError(
                f"image encoding {enc!r} is not supported (supported: {', '.join(ENCODINGS)})"
            )
    else:
        fmt = str(msg.format).lower()
        # "compressedDepth png" is a depth image with its own header in front of the PNG.
        if "compresseddepth" in fmt or (fmt and not any(f in fmt for f in _COMPRESSED_FORMATS)):
            raise UnsupportedImageError(
                f"compressed image format {str(msg.format)!r} is not supported (supported: jpeg, png)"
            )


def _raw(msg, grayscale: bool) -> tuple[np.ndarray | None, str]:
    channels, depth, conversion = ENCODINGS[str(msg.encoding).lower()]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h == 0 or w == 0:
        return None, f"empty image ({w}x{h})"
    if too_many_pixels(w, h):
        return None, too_many_pixels(w, h)
    row = w * channels * depth
    data = np.asarray(msg.data, dtype=np.uint8)
    if step < row or data.size < step * (h - 1) + row:
        return None, (f"{msg.encoding} image {w}x{h} needs {row} bytes per row, but step is {step} "
                      f"and the data has {data.size} bytes")
    # A strided view, not a padded copy: the last row may come without its padding,
    # and `step` is the message's word (2**32 - 1 would pad a 1-pixel image to 4 GB).
    # The check above keeps every row inside the data.
    rows = np.lib.stride_tricks.as_strided(data, shape=(h, row), strides=(step, 1), writeable=False)
    if depth == 2:
        big = bool(msg.is_bigendian)
        # The high byte: a fixed scale, so that every frame of a run maps alike.
        img = (rows.copy().view(">u2" if big else "<u2").reshape(h, w) >> 8).astype(np.uint8)
    else:
        img = rows.reshape(h, w, channels) if channels > 1 else rows
    if conversion is not None:
        img = cv2.cvtColor(np.ascontiguousarray(img), conversion)
    if grayscale and img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    elif not grayscale and img.ndim == 2:
        img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(img), ""


def _compressed(msg, grayscale: bool) -> tuple[np.ndarray | None, str]:
    data = np.asarray(msg.data, dtype=np.uint8)
    if data.size == 0:
        return None, "empty compressed image"
    img, reason = decode_bytes(data.tobytes(), grayscale)
    if img is None and reason == "not a decodable image":
        reason = f"not a decodable {msg.format or 'compressed'} image"
    return img, reason


def decode(msgtype: str, msg, *, grayscale: bool = False) -> tuple[np.ndarray | None, str]:
    """The image of one message as ``uint8`` BGR ``(H, W, 3)`` or grey ``(H, W)``.

    Returns ``(image, "")``, or ``(None, reason)`` for a frame that cannot be decoded
    (to be skipped). An encoding or format that is not read at all raises
    :class:`UnsupportedImageError`. ``mono16`` keeps the high byte of each pixel.

    Examples
    --------
    >>> from types import SimpleNamespace as M
    >>> msg = M(height=1, width=2, step=6, encoding="rgb8", is_bigendian=0,
    ...         data=np.array([255, 0, 0, 0, 0, 255], np.uint8))
    >>> img, _ = decode(RAW, msg)
    >>> img.tolist()                       # red then blue, in BGR order
    [[[0, 0, 255], [255, 0, 0]]]
    """
    check_supported(msgtype, msg)
    if msgtype == RAW:
        return _raw(msg, grayscale)
    return _compressed(msg, grayscale)
