"""Image sizes from file headers (JPEG, PNG, BMP), read before decoding, so that a tiny
file claiming 20000 x 20000 pixels is refused instead of decoded into gigabytes.

>>> import cv2, numpy as np
>>> ok, png = cv2.imencode(".png", np.zeros((3, 5), np.uint8))
>>> header_size(png.tobytes())
(5, 3)
"""

from __future__ import annotations

import struct

from ..limits import MAX_FRAME_PIXELS

__all__ = ["check_pixels", "header_size", "too_many_pixels"]

# JPEG start-of-frame markers (the frame size follows); C4, C8 and CC are other segments.
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def _jpeg(data: bytes) -> tuple[int, int] | None:
    pos = 2
    while pos + 4 <= len(data):
        if data[pos] != 0xFF:
            return None
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # no length field
            pos += 2
            continue
        (length,) = struct.unpack(">H", data[pos + 2:pos + 4])
        if marker in _SOF and pos + 9 <= len(data):
            h, w = struct.unpack(">HH", data[pos + 5:pos + 9])
            return w, h
        if marker == 0xDA or length < 2:  # start of scan: no frame header before it
            return None
        pos += 2 + length
    return None


def header_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` declared by a JPEG, PNG or BMP header, or None (other formats)."""
    if data[:2] == b"\xff\xd8":
        return _jpeg(data)
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and len(data) >= 24:
        return struct.unpack(">II", data[16:24])
    if data[:2] == b"BM" and len(data) >= 26:
        w, h = struct.unpack("<ii", data[18:26])
        return abs(w), abs(h)
    return None


def too_many_pixels(width: int, height: int) -> str:
    """The reason a frame of ``width x height`` is refused, or "" when it is within the limit."""
    if width * height > MAX_FRAME_PIXELS:
        return (f"{width}x{height} pixels, more than the limit of {MAX_FRAME_PIXELS} per frame "
                "(hct.limits.MAX_FRAME_PIXELS)")
    return ""


def check_pixels(data: bytes, where: str) -> None:
    """Raise ``ValueError`` when the header of ``data`` declares more than the pixel limit."""
    size = header_size(data)
    reason = too_many_pixels(*size) if size else ""
    if reason:
        raise ValueError(f"{where}: {reason}")
