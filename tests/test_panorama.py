"""The panorama kind's default code (issues 10 and 16) on the real TSUNAMI panoramas
(DATA/tsunami, see its PROVENANCE.txt and tests/realdata.py; used for tests only, not copied):
its bits against a direct numpy computation of the definition, exact heading
invariance, gain invariance, and place recognition under random headings.
"""

from __future__ import annotations


import numpy as np
import pytest

import hct
from realdata import DATA, needs

cv2 = pytest.importorskip("cv2")

TSUNAMI = DATA / "tsunami"
pytestmark = needs("tsunami", "t0")
N = 100


def load(split: str, i: int) -> np.ndarray:
    return cv2.imread(str(TSUNAMI / split / f"{i:08d}.jpg"))


def reference_bits(img: np.ndarray, B: int = 32, R: int = 8, y0: int = 34, y1: int = 190) -> list[str]:
    """The structure code straight from its definition (docs/design.md)."""
    b, g, r = (img[..., k].astype(np.int64) for k in range(3))
    gray = 1868 * b + 9617 * g + 4899 * r  # 2^-14 units
    gx = np.roll(gray, -1, axis=1) - np.roll(gray, 1, axis=1)  # wraps at the seam
    gy = np.empty_like(gray)
    gy[1:-1] = gray[2:] - gray[:-2]
    gy[0] = 2 * (gray[1] - gray[0])
    gy[-1] = 2 * (gray[-1] - gray[-2])
    gxf, gyf = gx.astype(float), gy.astype(float)
    m = np.sqrt(gxf * gxf + gyf * gyf)
    with np.errstate(invalid="ignore", divide="ignore"):
        c2 = np.where(m > 0, (gxf * gxf - gyf * gyf) / m, 0.0)
        s2 = np.where(m > 0, 2 * gxf * gyf / m, 0.0)
    H, W = gray.shape
    # row offset o of the field is in band o * R // (y1 - y0): band k starts at ceil(k (y1 - y0) / R)
    ys = [y0 + -(-(y1 - y0) * k // R) for k in range(R + 1)]

    def cells(p):
        return np.array([[p[ys[k]:ys[k + 1], W * c // B:W * (c + 1) // B].sum() for c in range(B)] for k in range(R)])

    rows = []
    for T in (cells(gray).astype(float), cells(m)):
        rows += list(T >= np.roll(T, -1, axis=1))  # next sector, wrapping
        Tn = T / T.mean(axis=1, keepdims=True)  # each band over its mean
        rows += list(Tn[:-1] >= Tn[1:])  # next band down
    rows += list(cells(c2) >= 0) + list(cells(s2) >= 0)
    return ["".join("1" if v else "0" for v in row) for row in rows]


def test_default_is_the_measured_code():
    c = hct.encode_image(load("t0", 0), kind="panorama")
    assert c.params["stat"] == "structure" and (c.params["cols"], c.params["rows"]) == (32, 8)
    assert len(c.bits) == 46 and {len(r) for r in c.bits} == {32}  # rows 34..190 of 224
    assert len(bytes(c)) <= 256
    assert hct.Code.from_bytes(bytes(c)) == c


@pytest.mark.parametrize("i", [0, 17, 63])
def test_bits_match_a_direct_computation(i):
    img = load("t1", i)
    got = hct.encode_image(img, kind="panorama").bits
    want = reference_bits(img)
    diff = sum(a != b for x, y in zip(got, want) for a, b in zip(x, y))
    assert diff == 0, f"{diff} of {32 * len(want)} bits differ"


@pytest.mark.parametrize("i", [3, 42])
def test_heading_roll_by_whole_sectors_is_exact(i):
    img = load("t0", i)
    a = hct.encode_image(img, kind="panorama")
    for k in (1, 7, 19, 31):
        b = hct.encode_image(np.ascontiguousarray(np.roll(img, k * 32, axis=1)), kind="panorama")
        assert hct.distance(a, b) == 0


@pytest.mark.parametrize("i", [5, 88])
def test_gain_does_not_change_bits(i):
    img = load("t0", i)
    a = hct.encode_image(img, kind="panorama")
    assert hct.encode_image(img.astype(np.uint16) * 3, kind="panorama") == a
    assert hct.encode_image(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), kind="panorama").kind == "panorama"


def test_mean_statistic_is_still_available():
    img = load("t0", 1)
    m = hct.encode_image(img, kind="panorama", stat="mean", sectors=64, bands=6, rows=(0, 1))
    assert m.params["stat"] == "mean" and len(m.bits) == 11
    rolled = np.ascontiguousarray(np.roll(img, 5 * 16, axis=1))
    assert hct.distance(m, hct.encode_image(rolled, kind="panorama", stat="mean", sectors=64, bands=6, rows=(0, 1))) == 0


def recall(D: np.ndarray, k: int) -> float:
    """Expected recall@k with random tie-breaking (distance matrix, truth on the diagonal)."""
    t = np.diag(D)[:, None]
    off = ~np.eye(len(D), dtype=bool)
    better = ((D < t) & off).sum(1)
    ties = ((D == t) & off).sum(1)
    return float(np.clip((k - better) / (ties + 1.0), 0, 1).mean())


@pytest.mark.slow  # 100 places of the real data
def test_place_recognition_under_random_headings(capsys):
    """t0 as the database, t1 queries turned by a random whole-pixel heading."""
    rng = np.random.default_rng(0)
    db = [hct.encode_image(load("t0", i), kind="panorama") for i in range(N)]
    rolls = rng.integers(0, 1024, N)
    qs = [hct.encode_image(np.ascontiguousarray(np.roll(load("t1", i), int(rolls[i]), axis=1)), kind="panorama")
          for i in range(N)]
    D = np.array([[hct.distance(q, d) for d in db] for q in qs], float)
    r1, r5 = recall(D, 1), recall(D, 5)
    with capsys.disabled():
        print(f"\nTSUNAMI panorama default code, pixel rolls seed 0: R@1 {r1:.2f} R@5 {r5:.2f}")
    assert r1 > 0.5, (r1, r5)
    assert r5 > r1 or r5 == 1.0
