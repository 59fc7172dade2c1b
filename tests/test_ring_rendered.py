"""Issue 17: the ring that `code="auto"` finds on the demo's rendered frames is the
renderer's own ring to a fraction of a pixel, by day and at night, from one frame or
several; and a map's ring is the one its queries are encoded with
(docs/design.md, "Polar codes and the sub-pixel ring")."""

from __future__ import annotations

import numpy as np
import pytest

import hct
from hct.localize import Localizer
from hct.mask import RingMask, estimate_ring, mirror_ring
from hct.pipeline import Settings, encode_frames
from hct.synth import FloorPlan, Lighting, Renderer
from hct.topomap import build_map


@pytest.fixture(scope="module")
def scene():
    plan = FloorPlan.generate(seed=3)
    poses = [(*plan.center(room), h) for room in plan.rooms[:2] for h in (0.0, 2.0)]
    out = {}
    for name in ("day", "night"):
        r = Renderer(plan, lighting=getattr(Lighting, name)())
        rng = np.random.default_rng(5)
        out[name] = [r.render(p, rng=rng) for p in poses]
    return r.ring, out


@pytest.mark.parametrize("light", ["day", "night"])
@pytest.mark.parametrize("n", [1, 4])
def test_estimated_ring_is_the_renderers(scene, light, n):
    truth, frames = scene
    m = mirror_ring(frames[light][:n])
    # Centre: measured within 0.16 px on the demo's tours (seeds 0-4).
    assert np.hypot(m.center[0] - truth.center[0], m.center[1] - truth.center[1]) < 0.3
    # The renderer blends the rim over one pixel (its ring maps interpolate up to
    # radius outer + 1 and down to inner - 1), so the bright annulus reaches about
    # half a pixel past both of its radii: the estimate lies there, not inside.
    assert truth.outer <= m.outer <= truth.outer + 1.0
    assert truth.inner - 1.0 <= m.inner <= truth.inner


def test_a_maps_ring_encodes_its_queries(scene):
    truth, frames = scene
    m = build_map(frames["day"], settings=Settings())
    assert m.settings.code == "polar" and m.settings.mask == estimate_ring(frames["day"])
    night = frames["night"]
    # A night frame alone gives another sub-pixel ring; the map's ring is used anyway.
    assert estimate_ring(night[0]) != m.settings.mask
    own = [fc.code for fc in encode_frames(night, m.settings)]
    assert own == [hct.encode_image(im, kind="polar", mask=m.settings.mask) for im in night]
    ring = m.settings.mask
    shifted = RingMask((ring.center[0] + 0.5, ring.center[1]), ring.inner, ring.outer)
    assert [hct.encode_image(im, kind="polar", mask=shifted) for im in night] != own
    got = Localizer(m).localize(night)
    want = Localizer(m).localize_codes(own, settings=m.settings)
    assert [(r.node, r.score) for r in got] == [(r.node, r.score) for r in want]
