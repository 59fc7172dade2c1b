"""Tests of the synthetic omnidirectional demo input (hct.synth)."""

import math
import os
import re

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hct.synth import (
    FloorPlan,
    Lighting,
    Renderer,
    RingGeometry,
    SynthFrame,
    Tour,
    cold_filename,
    render_tour,
    ring_geometry,
    write_sequence,
)

SIZE = (512, 384)
CLEAN = Lighting(noise_sigma=0.0)


@pytest.fixture(scope="module")
def plan():
    return FloorPlan.generate(seed=0)


@pytest.fixture(scope="module")
def clean(plan):
    return Renderer(plan, size=SIZE, lighting=CLEAN)


def _in_rect(rect, x, y):
    x0, y0, x1, y1 = rect
    return x0 <= x <= x1 and y0 <= y <= y1


# -- plan ---------------------------------------------------------------------

def test_plan_structure(plan):
    assert plan.rooms[0] == "corridor"
    assert 4 <= len(plan.rooms) <= 6
    assert len(set(plan.rooms)) == len(plan.rooms)
    assert len(plan.regions) == len(plan.styles) == len(plan.rooms)
    assert len(plan.doors) == len(plan.rooms) - 1
    # Room floors do not overlap each other (they may touch).
    for i in range(1, len(plan.rooms)):
        for j in range(i + 1, len(plan.rooms)):
            a, b = plan.regions[i], plan.regions[j]
            overlap_x = min(a[2], b[2]) - max(a[0], b[0])
            overlap_y = min(a[3], b[3]) - max(a[1], b[1])
            assert overlap_x <= 1e-9 or overlap_y <= 1e-9
    # Every door opens from the corridor wall into its room.
    cx0, cy0, cx1, cy1 = plan.region("corridor")
    for d in plan.doors:
        x, y = d.center
        assert y == pytest.approx(cy1 if d.inward > 0 else cy0)
        assert plan.room_at(x, y + 0.3 * d.inward) == plan.rooms[d.room]
        assert plan.room_at(x, y - 0.3 * d.inward) == "corridor"
    # Distinct room looks: wall colours all different.
    assert len({s.wall_colour for s in plan.styles}) == len(plan.styles)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32), rooms=st.one_of(st.none(), st.integers(1, 8)))
def test_generated_plans_and_tours_are_sound(seed, rooms):
    plan = FloorPlan.generate(seed=seed, rooms=rooms)
    if rooms is not None:
        assert len(plan.rooms) == rooms + 1
    walls = [(np.array(s.a), np.array(s.b)) for s in plan.segments if s.kind != "lintel"]
    for make in (Tour.mapping, Tour.second):
        p = make(plan, frames=250, spin=1).poses[:, :2]
        assert {plan.room_at(x, y) for x, y in p} == set(plan.rooms)
        # The robot keeps clear of walls and furniture (door gaps are ~1 m wide).
        for a, b in walls:
            e = b - a
            t = np.clip((p - a) @ e / (e @ e), 0.0, 1.0)
            assert np.hypot(*(p - (a + t[:, None] * e)).T).min() > 0.4


def test_room_count_option():
    assert len(FloorPlan.generate(seed=5, rooms=3).rooms) == 4
    assert len(FloorPlan.generate(seed=5, rooms=5).rooms) == 6
    with pytest.raises(ValueError):
        FloorPlan.generate(seed=5, rooms=0)
    with pytest.raises(ValueError):
        FloorPlan.generate(seed=-1)


# -- determinism ----------------------------------------------------------------

def _first_frames(seed, n=3):
    p = FloorPlan.generate(seed=seed)
    return p, [f.image for f in render_tour(p, Tour.mapping(p, frames=n), size=(256, 192), seed=7)]


def test_same_seed_same_bytes():
    p1, a = _first_frames(11)
    p2, b = _first_frames(11)
    assert p1 == p2 and hash(p1) == hash(p2)
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b))


def test_other_seed_other_plan():
    p1, a = _first_frames(11)
    p2, b = _first_frames(12)
    assert p1 != p2 and p1.segments != p2.segments
    assert any(x.tobytes() != y.tobytes() for x, y in zip(a, b))


def test_noise_seed_changes_only_noise(plan):
    tour = Tour.mapping(plan, frames=2)
    a = next(render_tour(plan, tour, size=(256, 192), seed=0)).image
    b = next(render_tour(plan, tour, size=(256, 192), seed=1)).image
    assert a.tobytes() != b.tobytes()
    assert np.abs(a.astype(int) - b.astype(int)).mean() < 4


# -- tours and labels -------------------------------------------------------------

@pytest.mark.parametrize("make", [Tour.mapping, Tour.second])
def test_labels_match_room_containing_pose(plan, make):
    tour = make(plan, frames=400)
    assert len(tour) == 400
    seen = set()
    for x, y, _ in tour.poses:
        name = plan.room_at(x, y)
        assert name is not None
        assert _in_rect(plan.region(name), x, y)
        # Outside the doorway line, exactly one room contains the pose.
        if all(abs(y - d.center[1]) > 1e-9 for d in plan.doors):
            assert sum(_in_rect(r, x, y) for r in plan.regions) == 1
        seen.add(name)
    assert seen == set(plan.rooms)
    # Timestamps increase at a constant rate.
    dt = np.diff(tour.timestamps)
    assert np.all(dt > 0) and np.allclose(dt, dt[0])


def test_rendered_frames_carry_labels_and_poses(plan):
    tour = Tour.mapping(plan, frames=120)
    frames = render_tour(plan, tour, size=(128, 96))
    assert len(frames) == 120
    n = 0
    for f in frames:
        assert isinstance(f, SynthFrame)
        assert f.index == n and f.image.shape == (96, 128, 3) and f.image.dtype == np.uint8
        assert f.pose == tuple(tour.poses[n]) and f.timestamp == tour.timestamps[n]
        assert _in_rect(plan.region(f.label), f.pose[0], f.pose[1])
        n += 1
    assert n == 120
    with pytest.raises(StopIteration):
        next(frames)


def test_random_access_equals_iteration(plan):
    tour = Tour.mapping(plan, frames=5)
    frames = render_tour(plan, tour, size=(128, 96), seed=3)
    listed = list(render_tour(plan, tour, size=(128, 96), seed=3))
    assert frames.frame(4).image.tobytes() == listed[4].image.tobytes()


def test_second_tour_is_a_different_path(plan):
    a = Tour.mapping(plan, frames=300).poses
    b = Tour.second(plan, frames=300).poses
    d = np.hypot(b[:, None, 0] - a[None, :, 0], b[:, None, 1] - a[None, :, 1]).min(axis=1)
    # Mostly off the mapping path, but in the same rooms.
    assert np.median(d) > 0.15
    assert {plan.room_at(x, y) for x, y, _ in b} == {plan.room_at(x, y) for x, y, _ in a}
    # Opposite direction: starts where the mapping tour ends.
    assert abs(b[0, 0] - a[-1, 0]) < 1.0 and abs(b[0, 0] - a[0, 0]) > 3.0


def test_spin_turns_on_the_spot(plan):
    plain = Tour.mapping(plan, frames=300)
    spun = Tour.mapping(plan, frames=300, spin=2)
    assert spun.timestamps[-1] > plain.timestamps[-1]
    # Longest run of frames at one position turning one way: a full circle.
    p = spun.poses
    dh = (np.diff(p[:, 2]) + math.pi) % (2 * math.pi) - math.pi
    still = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])) < 1e-9
    best_run, best_turn, run, turn = 0, 0.0, 0, 0.0
    for k in range(len(dh)):
        same_way = run and np.sign(dh[k]) == np.sign(turn)
        run, turn = (run + 1, turn + dh[k]) if still[k] and (same_way or not run) else \
            ((1, dh[k]) if still[k] else (0, 0.0))
        if abs(turn) > abs(best_turn):
            best_run, best_turn = run, turn
    assert best_run >= 12
    assert abs(best_turn) > 1.8 * math.pi
    centres = {plan.center(n) for n in plan.rooms[1:]}
    assert any(np.hypot(x - cx, y - cy) < 1e-6 for x, y, _ in p for cx, cy in centres)


# -- image geometry ---------------------------------------------------------------

@pytest.mark.parametrize("size,lighting,black", [
    ((512, 384), Lighting.day(), 12), ((640, 480), Lighting.day(), 12), ((300, 300), Lighting.day(), 12),
    ((512, 384), Lighting.night(), 25),  # night lifts the black level a little
])
def test_ring_geometry(size, lighting, black):
    g = ring_geometry(size)
    assert isinstance(g, RingGeometry)
    assert g.center == (size[0] / 2, size[1] / 2)
    assert 0 < g.inner < g.outer <= min(size) / 2
    p = FloorPlan.generate(seed=2)
    frames = render_tour(p, Tour.mapping(p, frames=4), size=size, lighting=lighting)
    assert frames.ring == g
    r = g.radius(size)
    for f in frames:
        grey = cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY)
        inside = grey[g.mask(size, margin=3)].mean()
        for dark in (r > g.outer + 2, r < g.inner - 2):
            assert grey[dark].mean() < black
            assert np.percentile(grey[dark], 99.5) < black + 18
            assert grey[dark].mean() < 0.4 * inside


def test_turning_on_the_spot_rotates_the_image(plan, clean):
    m = clean.ring.mask(SIZE, margin=4)
    for name in plan.rooms[:3]:
        x, y = plan.center(name)
        base = clean.render((x, y, 0.3))
        for theta in (0.7, -2.0):
            turned = clean.render((x, y, 0.3 + theta))
            M = cv2.getRotationMatrix2D(clean.ring.center, math.degrees(theta), 1.0)
            rotated = cv2.warpAffine(base, M, SIZE, flags=cv2.INTER_LINEAR)
            d = np.abs(rotated.astype(int) - turned.astype(int)).max(axis=2)[m]
            assert d.mean() < 6.0
            assert np.percentile(d, 90) < 20
            # The opposite rotation is clearly wrong (so the test has teeth).
            M2 = cv2.getRotationMatrix2D(clean.ring.center, -math.degrees(theta), 1.0)
            wrong = np.abs(cv2.warpAffine(base, M2, SIZE).astype(int) - turned.astype(int)).max(axis=2)[m]
            assert wrong.mean() > 4 * d.mean()


def test_image_orientation(plan, clean):
    # Robot at the west end of the corridor facing east: far ahead, walls close
    # on the left and right. Ahead is the right of the image, the robot's left
    # (north) is at the bottom (a mirror view), as the module documents.
    x0, _, _, _ = plan.region("corridor")
    pose = (x0 + 1.0, 0.0, 0.0)
    pano = clean.panorama(pose).astype(int)
    img = clean.render(pose).astype(int)
    rows, cols = pano.shape[:2]
    g = clean.ring
    row = rows // 2
    r = g.inner + row * (g.outer - g.inner) / (rows - 1)
    cx, cy = g.center
    for angle, col in ((0.0, 0), (math.pi / 2, cols // 4), (math.pi, cols // 2)):
        px = int(round(cx + r * math.cos(angle)))
        py = int(round(cy + r * math.sin(angle)))
        assert np.abs(img[py, px] - pano[row, col]).max() <= 12
    # Internal depth map: ahead (column 0) is the far end of the corridor, the
    # robot's left (column cols/4) the near north wall at half the corridor width.
    depth = clean._panorama_maps(*pose)[2]
    half = plan.region("corridor")[3]
    horizon = int(np.argmin(np.abs(clean._tan)))
    assert depth[horizon, 0] > 5.0
    assert depth[horizon, cols // 4] == pytest.approx(half, rel=1e-3)


# -- lighting ------------------------------------------------------------------------

def test_night_is_darker_but_keeps_structure(plan):
    day = Renderer(plan, size=SIZE, lighting=Lighting.day())
    night = Renderer(plan, size=SIZE, lighting=Lighting.night())
    m = day.ring.mask(SIZE, margin=3)
    orb = cv2.ORB_create(nfeatures=1000)
    for name in plan.rooms:
        pose = (*plan.center(name), 1.0)
        rng = np.random.default_rng(0)
        a = cv2.cvtColor(day.render(pose, rng=rng), cv2.COLOR_BGR2GRAY)[m].astype(float)
        img = night.render(pose, rng=rng)
        b = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)[m].astype(float)
        assert b.mean() < 0.7 * a.mean()
        assert b.std() < a.std()  # lower contrast
        assert np.corrcoef(a, b)[0, 1] > 0.9
        assert len(orb.detect(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), m.astype(np.uint8))) >= 80
        # Warm cast: red gains on blue.
        ch_day = day.render(pose)[m].mean(axis=0)
        ch_night = night.render(pose)[m].mean(axis=0)
        assert ch_night[2] / ch_night[0] > ch_day[2] / ch_day[0]


def test_lighting_parameters():
    with pytest.raises(ValueError):
        Lighting(gamma=0.0)
    with pytest.raises(ValueError):
        Lighting(colour=(1.0, 1.0))
    lut = Lighting(gain=0.8, colour=(1.0, 0.9, 1.2), gamma=1.3, contrast=0.7).lut()
    assert lut.shape == (1, 256, 3)
    assert np.all(np.diff(lut[0].astype(int), axis=0) >= 0)
    assert Lighting().lut()[0, :, 0].tolist() == list(range(256))
    img = np.full((8, 8, 3), 100, np.uint8)
    noisy = Lighting(noise_sigma=5.0).apply(img, np.random.default_rng(0))
    assert 2.0 < noisy.astype(float).std() < 8.0
    assert Lighting(noise_sigma=5.0).apply(img).tobytes() == img.tobytes()


# -- image content ---------------------------------------------------------------------

def test_keypoints_inside_the_ring(plan):
    frames = render_tour(plan, Tour.mapping(plan, frames=30), size=SIZE)
    m = frames.ring.mask(SIZE, margin=3).astype(np.uint8)
    orb = cv2.ORB_create(nfeatures=1000)
    counts = [len(orb.detect(cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY), m)) for f in frames]
    assert np.mean(np.array(counts) >= 80) >= 0.9
    assert min(counts) >= 40


def _hist(img, mask):
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    h = cv2.calcHist([hsv], [0, 1], mask, [18, 8], [0, 180, 0, 256])
    return cv2.normalize(h, None, 1.0, 0, cv2.NORM_L1)


def test_rooms_look_different(plan, clean):
    m = clean.ring.mask(SIZE, margin=3).astype(np.uint8)
    hists = {}
    for name in plan.rooms:
        x0, y0, x1, y1 = plan.region(name)
        cx, cy = plan.center(name)
        # Two views per room: centre, and off-centre facing elsewhere.
        dx = 0.25 * (x1 - x0) if name != "corridor" else 2.0
        hists[name] = [_hist(clean.render((cx, cy, 0.0)), m), _hist(clean.render((cx + dx, cy, 2.0)), m)]
    d = lambda a, b: cv2.compareHist(a, b, cv2.HISTCMP_BHATTACHARYYA)  # noqa: E731
    for a in plan.rooms:
        intra = d(*hists[a])
        for b in plan.rooms:
            if a != b:
                inter = min(d(p, q) for p in hists[a] for q in hists[b])
                assert inter > intra, (a, b, inter, intra)
                assert inter > 0.2


# -- writing ---------------------------------------------------------------------------

def test_write_sequence_cold_layout(plan, tmp_path):
    tour = Tour.mapping(plan, frames=6, start_time=1152886489.5)
    out = tmp_path / "seq"
    paths = write_sequence(render_tour(plan, tour, size=(128, 96)), out, labels={"corridor": "CR"})
    assert len(paths) == 6
    names = sorted(os.listdir(out / "omni_cam"))
    assert names == sorted(os.path.basename(p) for p in paths)
    lines = (out / "localization" / "places.lst").read_text().splitlines()
    assert len(lines) == 6
    pat = re.compile(r"^t(\d+\.\d{6})_x(-?\d+\.\d{6})_y(-?\d+\.\d{6})_a(-?\d+\.\d{6})\.jpeg (\S+)$")
    for line, (x, y, a), t in zip(lines, tour.poses, tour.timestamps):
        mt = pat.match(line)
        assert mt, line
        assert float(mt.group(1)) == pytest.approx(t, abs=1e-6)
        assert (float(mt.group(2)), float(mt.group(3)), float(mt.group(4))) == pytest.approx((x, y, a), abs=1e-6)
        assert mt.group(5) == ("CR" if plan.room_at(x, y) == "corridor" else plan.room_at(x, y))
        img = cv2.imread(str(out / "omni_cam" / line.split()[0]))
        assert img.shape == (96, 128, 3)
    # No temporary files left behind.
    assert not [n for n in os.listdir(out / "omni_cam") if n.startswith(".tmp")]
    assert os.listdir(out / "localization") == ["places.lst"]
    assert cold_filename(1.0, (0.0, 0.0, 0.0)) == "t1.000000_x0.000000_y0.000000_a0.000000.jpeg"


def test_write_sequence_png(plan, tmp_path):
    tour = Tour.from_poses([(*plan.center("corridor"), 0.0)] * 2)
    frames = list(render_tour(plan, tour, size=(64, 48), lighting=CLEAN))
    write_sequence(frames, tmp_path, ext="png")
    name = (tmp_path / "localization" / "places.lst").read_text().split()[0]
    back = cv2.imread(str(tmp_path / "omni_cam" / name))
    assert back.tobytes() == frames[0].image.tobytes()  # PNG is lossless
    with pytest.raises(ValueError):
        write_sequence(frames, tmp_path, ext="bmp")


def test_sequence_reads_back_with_hct_io(plan, tmp_path):
    io = pytest.importorskip("hct.io")
    tour = Tour.mapping(plan, frames=4, start_time=1000.0)
    write_sequence(render_tour(plan, tour, size=(128, 96)), tmp_path)
    seq = list(io.read_sequence(tmp_path))
    assert [f.label for f in seq] == [plan.room_at(x, y) for x, y, _ in tour.poses]
    for f, (x, y, a), t in zip(seq, tour.poses, tour.timestamps):
        assert f.timestamp == pytest.approx(t, abs=1e-6)
        assert tuple(f.pose) == pytest.approx((x, y, a), abs=1e-6)


def test_module_main(tmp_path, capsys):
    from hct.synth.__main__ import main

    assert main(["--frames", "3", "--size", "96x64", "--tour", "second", "--lighting", "night",
                 "--out", str(tmp_path)]) == 0
    assert "ms/frame" in capsys.readouterr().out
    assert len(os.listdir(tmp_path / "omni_cam")) == 3
