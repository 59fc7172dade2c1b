"""Tests for hct.mask: RingMask geometry and estimate_ring on synthetic and real images."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from hct.mask import RingMask, estimate_ring
from realdata import DATA, require

MIRROR = DATA / "catadioptric" / "example.jpg"


# --------------------------------------------------------------------------- #
# RingMask

def test_contains_exact_boundaries():
    m = RingMask(center=(10.0, 20.0), inner=3.0, outer=5.0)
    pts = np.array([
        [10, 20],        # centre: in the blind disc
        [13, 20],        # r = 3 exactly (inner boundary, included)
        [10, 17],        # r = 3
        [15, 20],        # r = 5 exactly (outer boundary, included)
        [13, 24],        # r = 5 via 3-4-5
        [6, 17],         # r = 5 via 4-3-5
        [14, 20],        # r = 4
        [12.999999, 20],  # just inside the blind disc
        [15.000001, 20],  # just outside the rim
        [10, 25.000001],
    ], dtype=np.float64)
    assert m.contains(pts).tolist() == [False, True, True, True, True, True, True, False, False, False]
    # Dyadic centre and radii: boundaries are exact in floating point too.
    m = RingMask(center=(0.5, 0.25), inner=1.5, outer=2.5)
    assert m.contains([[2.0, 0.25], [0.5, 2.75], [3.0, 0.25], [0.5, -2.25], [0.5, 0.25]]).tolist() == [
        True, True, True, True, False]
    assert m.contains(np.empty((0, 2))).shape == (0,)
    assert m.contains([]).shape == (0,)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        m.contains([1.0, 2.0, 3.0])


def test_inner_zero_contains_centre():
    m = RingMask((5.0, 5.0), 0.0, 2.0)
    assert m.contains([[5, 5], [7, 5], [7.0001, 5]]).tolist() == [True, True, False]


def test_to_image_matches_contains():
    m = RingMask(center=(31.5, 20.25), inner=6.0, outer=17.0)
    img = m.to_image((40, 64))
    assert img.dtype == np.uint8 and img.shape == (40, 64)
    assert set(np.unique(img).tolist()) == {0, 255}
    ys, xs = np.mgrid[0:40, 0:64]
    inside = m.contains(np.column_stack([xs.ravel(), ys.ravel()])).reshape(40, 64)
    assert np.array_equal(img == 255, inside)
    assert m.to_image((40, 64, 3)).shape == (40, 64)
    # Works as a detector mask.
    kps = cv2.ORB_create().detect(np.zeros((40, 64), np.uint8), img)
    assert kps == () or all(m.contains([kp.pt])[0] for kp in kps)
    with pytest.raises(ValueError):
        m.to_image((5,))


@pytest.mark.parametrize("kwargs", [
    dict(center=(0, 0), inner=5, outer=5),
    dict(center=(0, 0), inner=6, outer=5),
    dict(center=(0, 0), inner=-1, outer=5),
    dict(center=(0, 0), inner=0, outer=-1),
    dict(center=(0, 0), inner=float("nan"), outer=5),
    dict(center=(0, 0), inner=0, outer=float("inf")),
    dict(center=(float("nan"), 0), inner=0, outer=5),
    dict(center=(0, float("-inf")), inner=0, outer=5),
    dict(center=(0,), inner=0, outer=5),
    dict(center=None, inner=0, outer=5),
    dict(center=(0, 0), inner="a", outer=5),
])
def test_validation(kwargs):
    with pytest.raises(ValueError):
        RingMask(**kwargs)


def test_dict_roundtrip_and_immutability():
    m = RingMask(center=(np.float32(974.25), 545), inner=np.int64(235), outer=600.5)
    assert type(m.center[0]) is float and type(m.inner) is float
    d = m.to_dict()
    assert d == {"center": [974.25, 545.0], "inner": 235.0, "outer": 600.5}
    back = RingMask.from_dict(json.loads(json.dumps(d)))
    assert back == m and hash(back) == hash(m)
    with pytest.raises(AttributeError):
        m.inner = 3.0
    with pytest.raises(ValueError, match="keys"):
        RingMask.from_dict({"center": [0, 0], "outer": 3})
    with pytest.raises(ValueError):
        RingMask.from_dict({"center": [0, 0], "inner": 4, "outer": 3})
    with pytest.raises(ValueError):
        RingMask.from_dict({"center": 7, "inner": 0, "outer": 3})


# --------------------------------------------------------------------------- #
# synthetic mirrors

def _disc(img, c, r, value):
    # Sub-pixel centre and radius via the fixed-point shift of cv2.circle.
    s = 16
    cv2.circle(img, (round(c[0] * s), round(c[1] * s)), round(r * s), value, -1, cv2.LINE_AA, shift=4)


def _drawn_radius(c, r):
    """Radius of the disc cv2.circle really draws (area-equivalent).

    LINE_AA discs come out about half a pixel wider than asked, so the truth
    is measured on the drawing rather than taken from the argument.
    """
    # On a canvas big enough for the whole disc (the test image may clip it),
    # keeping the fractional part of the centre.
    pad = int(math.ceil(r)) + 10
    cc = (c[0] % 1 + pad, c[1] % 1 + pad)
    img = np.zeros((2 * pad + 2, 2 * pad + 2), np.uint8)
    _disc(img, cc, r, 255)
    return math.sqrt(img.astype(np.float64).sum() / 255.0 / math.pi)


def synthetic_mirror(shape, c, outer, inner, *, rng, bg=30, fg=190, dark=12, blobs=15, noise=5.0):
    img = np.full(shape, bg, np.uint8)
    _disc(img, c, outer, fg)
    # Dark scene objects reflected in the mirror, some touching the rim.
    for _ in range(blobs):
        a = rng.uniform(0, 2 * np.pi)
        r = rng.uniform(inner + 20, outer + 5)
        cv2.circle(img, (int(c[0] + r * np.cos(a)), int(c[1] + r * np.sin(a))),
                   int(rng.uniform(4, 25)), int(rng.uniform(0, 70)), -1)
    if inner > 0:
        _disc(img, c, inner, dark)
    img = img.astype(np.float64) + rng.normal(0, noise, shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("shape,c,outer,inner", [
    ((480, 640), (321.3, 238.7), 200.4, 55.2),
    ((600, 800), (410.0, 290.5), 270.0, 80.0),
    ((480, 640), (300.75, 250.25), 230.5, 40.0),
])
def test_estimate_synthetic_ring(shape, c, outer, inner):
    rng = np.random.default_rng(7)
    img = synthetic_mirror(shape, c, outer, inner, rng=rng)
    m = estimate_ring(img)
    true_outer = _drawn_radius(c, outer)
    true_inner = _drawn_radius(c, inner)
    assert math.hypot(m.center[0] - c[0], m.center[1] - c[1]) < 1.0
    assert abs(m.outer - true_outer) < 1.0
    assert abs(m.inner - true_inner) < 1.5


def test_estimate_clipped_mirror_colour_and_frames():
    # The mirror runs off the top and bottom of the frame, as in the real image.
    rng = np.random.default_rng(3)
    shape, c, outer, inner = (400, 700), (352.5, 205.0), 230.0, 70.0
    frames = [synthetic_mirror(shape, c, outer, inner, rng=rng, blobs=30) for _ in range(6)]
    colour = [cv2.cvtColor(f, cv2.COLOR_GRAY2BGR) for f in frames]
    true_outer = _drawn_radius(c, outer)
    for m in (estimate_ring(frames), estimate_ring(colour[0]), estimate_ring(iter(colour))):
        assert math.hypot(m.center[0] - c[0], m.center[1] - c[1]) < 1.5
        assert abs(m.outer - true_outer) < 1.5
        assert abs(m.inner - _drawn_radius(c, inner)) < 1.5


def test_estimate_accepts_frames_and_margin():
    from hct.io import Frame

    rng = np.random.default_rng(5)
    img = synthetic_mirror((300, 400), (200.0, 150.0), 120.0, 30.0, rng=rng, blobs=0)
    f = Frame(0, img, None, None, None, None)
    m0 = estimate_ring([f, f])
    m1 = estimate_ring(f, margin=4.0)
    assert m1.outer == pytest.approx(m0.outer - 4.0)
    assert m1.inner == pytest.approx(m0.inner + 4.0)
    assert estimate_ring(img, inner=0.0).inner == 0.0


def test_estimate_without_blind_disc():
    img = np.full((300, 400), 25, np.uint8)
    cv2.circle(img, (210, 140), 110, 200, -1)
    m = estimate_ring(img)
    assert m.inner == 0.0
    assert m.center == pytest.approx((210.0, 140.0), abs=0.5)
    assert m.outer == pytest.approx(110.0, abs=1.0)


def test_estimate_picks_disc_over_bright_housing():
    # A bright arc-shaped housing larger than the mirror must not win.
    img = np.full((500, 900), 30, np.uint8)
    cv2.ellipse(img, (450, 250), (440, 440), 0, 120, 240, 160, 120)
    cv2.circle(img, (450, 250), 180, 200, -1)
    cv2.circle(img, (450, 250), 50, 10, -1)
    m = estimate_ring(img)
    assert m.center == pytest.approx((450.0, 250.0), abs=1.0)
    assert m.outer == pytest.approx(180.0, abs=1.0)
    assert m.inner == pytest.approx(50.0, abs=1.5)


@pytest.mark.parametrize("img", [
    np.zeros((240, 320), np.uint8),
    np.full((240, 320), 255, np.uint8),
    np.full((240, 320, 3), 128, np.uint8),
])
def test_estimate_degenerate_raises(img):
    with pytest.raises(ValueError, match="no bright mirror disc|no mirror rim"):
        estimate_ring(img)


def test_estimate_input_errors():
    with pytest.raises(ValueError, match="at least one image"):
        estimate_ring([])
    with pytest.raises(ValueError, match="differs"):
        estimate_ring([np.zeros((50, 60), np.uint8), np.zeros((50, 61), np.uint8)])
    with pytest.raises(ValueError, match="shape"):
        estimate_ring(np.zeros((10,), np.uint8))
    # Bright everywhere except a dark corner: no rim inside the image.
    img = np.full((240, 320), 200, np.uint8)
    img[:5, :5] = 0
    with pytest.raises(ValueError):
        estimate_ring(img)


# --------------------------------------------------------------------------- #
# the real catadioptric image

def test_estimate_real_mirror_image():
    img = cv2.imread(str(require(MIRROR)))
    assert img.shape == (1080, 1920, 3)
    m = estimate_ring(img)

    # Ground truth, two sources:
    #
    # 1. Calibration (calib_results.txt): centre (row 545.87, col 674.32) on a
    #    1080x1300 image with "left right cropped pixel 300 320", i.e. columns
    #    300..1599 of this 1920-wide JPEG (1920 - 300 - 320 = 1300). In full
    #    image pixels the centre is (x, y) = (674.32 + 300, 545.87) =
    #    (974.32, 545.87); the calibration's ROI radii are 600 (max) and 235
    #    (min). That centre is the optical axis OCamCalib estimated, not the
    #    rim's centre, so it is used with a loose tolerance.
    # 2. Measured on the image pixels (grey levels, half-way crossings): row
    #    554 crosses the mirror rim at x = 388.5 and 1575.0 (centre x 981.8,
    #    half-chord 593.2) and the camera's dark lens disc at x = 746 and
    #    1218.5; column 981 enters the lens disc at y = 314. So the lens disc
    #    is centred at about (982.2, 550.2) with radius 236.2. The rim runs off
    #    the top and bottom of the frame, so its vertical centre is not
    #    directly measurable; the lens centre stands in for it.
    cal_x, cal_y = 674.32 + 300, 545.87
    assert math.hypot(m.center[0] - cal_x, m.center[1] - cal_y) < 15
    assert abs(m.outer - 600) < 10 and abs(m.inner - 235) < 10

    assert abs(m.center[0] - 981.8) < 3
    assert abs(m.center[1] - 550.2) < 6
    assert abs(m.outer - 593.2) < 3
    assert abs(m.inner - 236.2) < 3

    # The checkerboard (lower right of the mirror) lies in the ring; the dark
    # housing outside the rim and the lens in the middle do not.
    assert m.contains([[1300, 700], [1350, 750]]).all()
    assert not m.contains([[200, 540], [1750, 540], [981, 550], [900, 500]]).any()


def test_estimate_real_mirror_is_stable_under_scale_flip_and_gain():
    img = cv2.imread(str(require(MIRROR)))
    h, w = img.shape[:2]
    ref = estimate_ring(img)
    half = estimate_ring(cv2.resize(img, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA))
    # INTER_AREA maps full-image x to half-image (x + 0.5) / 2 - 0.5.
    assert (half.center[0] + 0.5) * 2 - 0.5 == pytest.approx(ref.center[0], abs=2.0)
    assert (half.center[1] + 0.5) * 2 - 0.5 == pytest.approx(ref.center[1], abs=2.0)
    assert half.outer * 2 == pytest.approx(ref.outer, abs=2.0)
    assert half.inner * 2 == pytest.approx(ref.inner, abs=2.0)
    flipped = estimate_ring(np.ascontiguousarray(img[::-1, ::-1]))
    assert (w - 1 - flipped.center[0], h - 1 - flipped.center[1]) == pytest.approx(ref.center, abs=0.05)
    assert flipped.outer == pytest.approx(ref.outer, abs=0.05)
    dim = estimate_ring((img * 0.6).astype(np.uint8))
    assert dim.center == pytest.approx(ref.center, abs=0.5) and dim.outer == pytest.approx(ref.outer, abs=0.5)
