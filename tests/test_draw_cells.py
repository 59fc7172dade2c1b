"""Census cells drawn on an image (hct.draw.draw_cells) and `hct show --code`."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

import hct
from hct import draw
from hct.cli import main
from cli_run import run

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
CYAN, ORANGE = (255, 255, 0), (0, 140, 255)


@pytest.fixture(scope="module")
def ring_frame(tmp_path_factory):
    """One synthetic mirror-ring frame (256x192) as a PNG, and its true ring."""
    from hct.synth import FloorPlan, Lighting, Tour, render_tour

    plan = FloorPlan.generate(seed=3)
    tour = render_tour(plan, Tour.mapping(plan, frames=3), size=(256, 192), lighting=Lighting.day(), seed=0)
    frame = list(tour)[1]
    path = tmp_path_factory.mktemp("show") / "ring.png"
    cv2.imwrite(str(path), frame.image)
    g = tour.ring
    return path, frame.image, hct.RingMask(center=g.center, inner=g.inner, outer=g.outer)


@pytest.fixture(scope="module")
def pano(tmp_path_factory):
    """A small panorama-like array (96x320 BGR, gradient with a block) as a PNG."""
    p = np.tile(np.linspace(0, 255, 320).astype(np.uint8)[None, :, None], (96, 1, 3))
    p[40:70, 50:120] = (30, 200, 60)
    path = tmp_path_factory.mktemp("show") / "pano.png"
    cv2.imwrite(str(path), p)
    return path, p


def _png(path):
    data = Path(path).read_bytes()
    assert data[:8] == PNG_MAGIC
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def _has(img, colour, tol=40):
    """Whether some pixel is within ``tol`` (per channel) of ``colour``: lines are
    antialiased, so a line on a pixel edge is only close to its colour."""
    d = np.abs(img.reshape(-1, 3).astype(int) - np.array(colour)).max(axis=1)
    return bool((d <= tol).any())


# --------------------------------------------------------------------------- library

def test_grid_shape_lines_and_legend():
    img = np.full((60, 80), 100, np.uint8)
    c = hct.encode_image(img, kind="grid", cols=8, rows=4)
    out = draw.draw_cells(img, c, scale=2, legend=False)
    assert out.shape == (120, 160, 3) and (img == 100).all()
    # Cell edges every 10 (x) / 15 (y) image pixels: x = 20 k - 0.5 at scale 2.
    assert _has(out[:, 39:41], CYAN) and not _has(out[:, 30:35], CYAN)
    assert _has(out[:, 0:2], ORANGE)  # column 0's left edge
    with_legend = draw.draw_cells(img, c, scale=2)
    assert with_legend.shape[0] > 120 and (with_legend[:120] == out).all()
    # The legend raster: a constant image gives all ones: white, no black cells in it.
    band = with_legend[120:]
    assert _has(band, (255, 255, 255))


def test_bit_raster_matches_code():
    img = np.random.default_rng(0).integers(0, 255, (64, 256, 3), dtype=np.uint8)
    c = hct.encode_image(img, kind="panorama")
    raster, starts = draw._bit_raster(c, 32)
    n = len(c.bits)
    assert raster.shape == (n, 32) and starts == list(range(n))
    assert "".join("".join("01"[v] for v in row) for row in raster) == "".join(c.bits)
    g = hct.encode_image(img, kind="grid", stat="structure+colour")  # one row of 1632 bits wraps at 24
    raster, starts = draw._bit_raster(g, 24)
    assert raster.shape == (68, 24) and starts == [0]
    assert "".join("".join("01"[v] for v in row) for row in raster) == g.bits[0]


def test_polar_draws_ring(ring_frame):
    _, img, ring = ring_frame
    c = hct.encode_image(img, kind="polar", mask=ring)
    out = draw.draw_cells(img, c, ring=ring, scale=1, legend=False)
    assert out.shape == img.shape
    changed = (out != img).any(axis=2)
    # Lines on the ring, none far outside it or inside the hole's centre.
    yy, xx = np.nonzero(changed)
    r = np.hypot(xx - ring.center[0], yy - ring.center[1])
    assert r.min() > ring.inner - 3 and r.max() < ring.outer + 3
    # Sector 0 is the +x ray.
    cx, cy = int(ring.center[0]), int(ring.center[1])
    assert _has(out[cy - 1:cy + 2, cx + int(ring.inner) + 5:cx + int(ring.outer) - 5], ORANGE)


def test_draw_cells_refuses_bad_input(ring_frame):
    _, img, ring = ring_frame
    polar = hct.encode_image(img, kind="polar", mask=ring)
    grid = hct.encode_image(img, kind="grid")
    with pytest.raises(ValueError, match="ring"):
        draw.draw_cells(img, polar)
    with pytest.raises(ValueError, match="ring is for the polar"):
        draw.draw_cells(img, grid, ring=ring)
    with pytest.raises(ValueError, match="outside"):
        draw.draw_cells(img, grid, field=(0, 0, 999, 10))
    with pytest.raises(ValueError, match="draw_hull"):
        draw.draw_cells(img, hct.encode_image(img, kind="hull", detector="orb"))
    with pytest.raises(ValueError, match="scale"):
        draw.draw_cells(img, grid, scale=0)


# --------------------------------------------------------------------------- CLI

@pytest.mark.parametrize("extra", [[], ["--mask", "auto"], ["--mask", "128,96,19.85,90.24", "--cells", "32x3"]])
def test_show_polar(capsys, tmp_path, ring_frame, extra):
    path, img, _ = ring_frame
    out = tmp_path / "polar.png"
    rc, _, err = run(capsys, "show", path, "-o", out, *extra)
    assert rc == 0, err
    assert "polar" in err
    drawn = _png(out)
    assert drawn.shape[1] == 768 and drawn.shape[0] > 576  # scale 3 plus the legend
    assert _has(drawn[:576], ORANGE) and _has(drawn[:576], CYAN)


def test_show_grid_and_hull(capsys, tmp_path, ring_frame):
    path, _, _ = ring_frame
    rc, _, err = run(capsys, "show", path, "-o", tmp_path / "g.png", "--code", "grid", "--cells", "16x8",
                     "--scale", "2")
    assert rc == 0, err
    g = _png(tmp_path / "g.png")
    assert g.shape[1] == 512 and g.shape[0] > 384
    rc, _, err = run(capsys, "show", path, "-o", tmp_path / "h.png", "--code", "hull", "--detector", "orb",
                     "--scale", "2", "--no-legend")
    assert rc == 0, err
    # --code hull draws exactly what draw_hull draws.
    expect = draw.draw_hull(cv2.imread(str(path)), detector="orb", scale=2, legend=False)
    assert (_png(tmp_path / "h.png") == expect).all()


def test_show_panorama(capsys, tmp_path, pano):
    path, p = pano
    out = tmp_path / "pano.png"
    rc, _, err = run(capsys, "show", path, "-o", out, "--code", "panorama", "--field", "0.25,1", "--scale", "2")
    assert rc == 0, err
    drawn = _png(out)
    assert drawn.shape[1] == 640 and drawn.shape[0] > 192
    # Nothing drawn above the field (rows 0..24 of the image, 0..47 at scale 2).
    assert (drawn[:46] == cv2.resize(p, (640, 192), interpolation=cv2.INTER_LINEAR)[:46]).all()
    assert _has(drawn[48:192], CYAN)
    rc, _, err = run(capsys, "show", path, "-o", tmp_path / "n.png", "--code", "panorama", "--no-legend",
                     "--scale", "1")
    assert rc == 0, err
    assert _png(tmp_path / "n.png").shape == (96, 320, 3)


def test_show_bad_input(capsys, tmp_path, ring_frame, pano):
    ring_png, _, _ = ring_frame
    pano_png, _ = pano
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.zeros((60, 80, 3), np.uint8))
    out = tmp_path / "s.png"
    cases = [
        ("show", ring_png, "-o", out, "--code", "fisheye"),
        ("show", ring_png, "-o", out, "--code", "grid", "--mask", "auto"),
        ("show", pano_png, "-o", out, "--code", "panorama", "--mask", "10,10,2,5"),
        ("show", ring_png, "-o", out, "--code", "hull", "--cells", "8x4"),
        ("show", ring_png, "-o", out, "--code", "grid", "--field", "0.1,0.9"),
        ("show", ring_png, "-o", out, "--no-keypoints"),
        ("show", ring_png, "-o", out, "--cells", "0x4"),
        ("show", blank, "-o", out, "--code", "polar"),  # --mask auto finds no ring in a black frame
        ("show", tmp_path / "nope.png", "-o", out, "--code", "grid"),
        ("show", ring_png, "-o", out, "--scale", "0"),
    ]
    for argv in cases:
        rc, _, err = run(capsys, *argv)
        assert rc == 2, (argv, err)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("hct: error: "), (argv, err)
        assert "Traceback" not in err
    assert not out.exists()
    # --code auto (the default) on a black frame says what it chose and why.
    rc, _, err = run(capsys, "show", blank, "-o", out)
    assert rc == 0 and "grid (auto: flat frames (grey levels 0..0), nothing to judge" in err


def test_show_help_mentions_kinds(capsys):
    assert main(["show", "--help"]) == 0
    text = capsys.readouterr().out
    for word in ("--code", "--cells", "--field", "polar", "panorama", "grid", "hull", "raster"):
        assert word in text
