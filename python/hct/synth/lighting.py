"""Global lighting and sensor model applied to a rendered image."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from statistics import NormalDist

import cv2
import numpy as np

__all__ = ["Lighting"]


@dataclass(frozen=True, kw_only=True)
class Lighting:
    """Per-channel tone curve plus sensor noise.

    A rendered value ``v`` in [0, 1] becomes, for channel ``c``,
    ``255 * gain * colour[c] * (0.5 + contrast * (v**gamma - 0.5))``, then
    Gaussian noise of ``noise_sigma`` grey levels is added and the result is
    clipped to 0..255.

    Parameters
    ----------
    gain : float
        Overall brightness multiplier.
    colour : tuple of float
        ``(b, g, r)`` multipliers: a colour cast.
    noise_sigma : float
        Standard deviation of the additive noise, in grey levels.
    gamma : float
        Exponent of the tone curve (>1 darkens the mid-tones).
    contrast : float
        1 keeps the contrast, smaller values pull values towards mid-grey.

    Examples
    --------
    >>> Lighting.night().gain < Lighting.day().gain
    True
    >>> Lighting(gain=0.8, colour=(1.0, 1.0, 1.1), noise_sigma=2.0).gamma
    1.0
    """

    gain: float = 1.0
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    noise_sigma: float = 0.0
    gamma: float = 1.0
    contrast: float = 1.0

    def __post_init__(self):
        if len(self.colour) != 3:
            raise ValueError("colour must have three (b, g, r) multipliers")
        if self.gain < 0 or self.noise_sigma < 0 or self.gamma <= 0 or self.contrast < 0:
            raise ValueError("gain, noise_sigma, contrast must be >= 0 and gamma > 0")

    @classmethod
    def day(cls) -> Lighting:
        """Bright, neutral, a little sensor noise."""
        return cls(gain=1.0, colour=(1.0, 1.0, 1.0), noise_sigma=1.5, gamma=1.0, contrast=1.0)

    @classmethod
    def night(cls) -> Lighting:
        """Artificial light at night: darker, flatter, warm (tungsten) cast, noisier."""
        return cls(gain=0.55, colour=(0.78, 0.95, 1.15), noise_sigma=3.0, gamma=1.1, contrast=0.9)

    @classmethod
    def cloudy(cls) -> Lighting:
        """Dimmer daylight with a cool (bluish) cast."""
        return cls(gain=0.8, colour=(1.12, 1.0, 0.88), noise_sigma=2.0, gamma=1.0, contrast=0.9)

    def lut(self) -> np.ndarray:
        """The tone curve as a ``(1, 256, 3)`` uint8 table for ``cv2.LUT``."""
        v = np.arange(256, dtype=np.float64) / 255.0
        curve = 0.5 + self.contrast * (v ** self.gamma - 0.5)
        t = 255.0 * self.gain * curve[:, None] * np.asarray(self.colour, np.float64)[None, :]
        return np.clip(np.round(t), 0, 255).astype(np.uint8)[None]

    def apply(self, image: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """Apply to a BGR uint8 image; ``rng`` draws the noise (none if ``None``)."""
        out = cv2.LUT(image, self.lut())
        if self.noise_sigma > 0 and rng is not None:
            # Random bytes through the Gaussian quantile table: a 256-level
            # Gaussian (tails cut at 2.9 sigma) ten times faster than drawing
            # normal variates, which dominated the frame time.
            u = np.frombuffer(rng.bytes(out.size), np.uint8).reshape(out.shape)
            noise = cv2.LUT(u, _gauss_table() * np.float32(self.noise_sigma))
            out = cv2.add(out, noise, dtype=cv2.CV_8U)
        return out


@lru_cache(maxsize=1)
def _gauss_table() -> np.ndarray:
    nd = NormalDist()
    t = np.array([nd.inv_cdf((k + 0.5) / 256.0) for k in range(256)], np.float32)
    t /= t.std()  # unit variance after the tails are cut
    t.setflags(write=False)
    return t
