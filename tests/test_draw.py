"""Hull drawing (hct.draw) and map plots (hct.plot)."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest

import hct
from hct import draw, plot
from realdata import DATA, require

PEPPER = DATA / "pepper" / "tmap" / "Branch_17a"
CATADIOPTRIC = DATA / "catadioptric" / "example.jpg"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# A square with a point inside and a smaller inner triangle: two layers, known bits.
POINTS = np.array([[20, 20], [140, 22], [138, 100], [22, 98], [60, 45], [100, 50], [80, 80], [81, 60]], float)
STRENGTH = [5.0, 1.0, 4.0, 2.0, 3.0, 6.0, 1.5, 0.5]


def _grey(h=120, w=160, value=90):
    return np.full((h, w, 3), value, np.uint8)


def _pepper_image():
    path = PEPPER / "img_03604.png"
    return cv2.imread(str(require(path)))


def _check_png(path, min_bytes=5000, min_colours=10):
    data = Path(path).read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > min_bytes
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None and img.shape[0] > 100 and img.shape[1] > 100
    # Not a blank canvas: several colours and some contrast.
    colours = np.unique(img.reshape(-1, 3)[:: max(1, img.shape[0] * img.shape[1] // 50000)], axis=0)
    assert len(colours) >= min_colours
    assert img.std() > 5
    return img


# --------------------------------------------------------------------------- draw

def test_shape_without_legend_and_scale():
    img = _grey()
    out = draw.draw_hull(img, POINTS, strength=STRENGTH, scale=1, legend=False)
    assert out.shape == img.shape and out.dtype == np.uint8
    out2 = draw.draw_hull(img, POINTS, strength=STRENGTH, scale=3, legend=False)
    assert out2.shape == (360, 480, 3)
    # The input is not modified.
    assert (img == 90).all()


def test_auto_scale_and_legend_band():
    img = _grey()
    out = draw.draw_hull(img, POINTS, strength=STRENGTH)  # auto: 120 -> 480 rows
    assert out.shape[1] == 160 * 4
    assert out.shape[0] > 120 * 4  # the legend band is appended below
    assert (out[120 * 4:] != out[120 * 4:][0, 0]).any()  # the band has text


def test_grey_input_gives_bgr():
    out = draw.draw_hull(np.full((100, 150), 128, np.uint8), POINTS * 0.6, strength=STRENGTH, scale=1, legend=False)
    assert out.shape == (100, 150, 3)


def test_pixels_change_along_the_hull():
    img = _grey()
    code = hct.encode(POINTS, strength=STRENGTH, layers=2)
    assert code.num_layers == 2
    out = draw.draw_hull(img, POINTS, code, scale=1, legend=False, show_keypoints=False)
    for layer, idx in enumerate(code.indices):
        verts = POINTS[idx]
        for a, b in zip(verts, np.roll(verts, -1, axis=0)):
            for t in (0.3, 0.5, 0.7):
                x, y = np.round(a + t * (b - a)).astype(int)
                assert (out[y, x] != 90).any(), f"layer {layer}: no line at {(x, y)}"
    # Far from the hull the image is untouched.
    assert (out[5, 80] == 90).all() and (out[115, 5] == 90).all()


def test_bit_labels_count_and_bits():
    code = hct.encode(POINTS, strength=STRENGTH, layers=2)
    labels = draw.bit_labels(code, POINTS)
    assert len(labels) == code.total_bits == sum(code.lengths)
    for layer, bits in enumerate(code.bits):
        assert "".join(lb.bit for lb in labels if lb.layer == layer) == bits
    # Outer layer labels outside the hull, inner layer labels inside their layer.
    centre = POINTS[code.indices[0]].mean(axis=0)
    for lb in labels:
        d_vertex = np.hypot(*(np.array(lb.vertex) - centre))
        d_anchor = np.hypot(*(np.array(lb.anchor) - centre))
        assert (d_anchor > d_vertex) if lb.layer == 0 else True


def test_bit_labels_on_a_real_image():
    img = _pepper_image()
    kps, desc = hct.extract(img, detector="orb")
    code = hct.encode(kps, desc, layers=3)
    labels = draw.bit_labels(code, kps, scale=2)
    assert len(labels) == code.total_bits
    out = draw.draw_hull(img, kps, code, scale=2)
    assert out.shape[1] == img.shape[1] * 2 and out.shape[0] > img.shape[0] * 2


def test_detects_keypoints_itself_with_mask():
    img = cv2.imread(str(require(CATADIOPTRIC)))
    img = cv2.resize(img, (640, 360), interpolation=cv2.INTER_AREA)
    from hct.mask import RingMask

    ring = RingMask((327.0, 185.0), 80.0, 195.0)
    out = draw.draw_hull(img, detector="orb", mask=ring, layers=2, scale=1, legend=False)
    assert out.shape == img.shape
    # The ring circles are drawn (yellow) at their radius.
    y, x = 185, int(327 + 195)
    assert tuple(out[y, x]) != tuple(img[y, x])


def test_no_layers_still_draws():
    out = draw.draw_hull(_grey(), np.array([[10.0, 10.0], [20.0, 20.0]]), strength=[1, 2], scale=1)
    assert out.shape[1] == 160 and out.shape[0] > 120


def test_code_from_other_keypoints_is_rejected():
    code = hct.encode(POINTS, strength=STRENGTH)
    with pytest.raises(ValueError, match="keypoint"):
        draw.draw_hull(_grey(), POINTS[:3], code)
    with pytest.raises(ValueError):
        draw.draw_hull(_grey(), None, code)


def test_save_png_atomic(tmp_path):
    img = draw.draw_hull(_grey(), POINTS, strength=STRENGTH, scale=1)
    p = tmp_path / "hull.png"
    n = draw.save_png(img, p)
    assert n == p.stat().st_size
    assert p.read_bytes()[:8] == PNG_MAGIC
    back = cv2.imread(str(p))
    assert np.array_equal(back, img)
    assert sorted(os.listdir(tmp_path)) == ["hull.png"]  # no temporary left over
    draw.save_png(_grey(), p)  # replacing works
    assert cv2.imread(str(p)).shape == (120, 160, 3)
    with pytest.raises(ValueError):
        draw.save_png(np.zeros((4, 4), np.float32), tmp_path / "x.png")
    with pytest.raises(FileNotFoundError):
        draw.save_png(_grey(), tmp_path / "missing" / "x.png")


def test_draws_a_real_image(tmp_path):
    img = _pepper_image()
    out = draw.draw_hull(img, detector="orb", layers=2)
    p = tmp_path / "pepper_hull.png"
    draw.save_png(out, p)
    _check_png(p)


# --------------------------------------------------------------------------- plot

def _toy_map(with_poses=True, labels=True):
    from hct.pipeline import Settings
    from hct.topomap import FrameInfo, Map, Node

    rng = np.random.default_rng(0)
    codes = [hct.Code.from_bits(["".join(rng.choice(["0", "1"], 12)), "".join(rng.choice(["0", "1"], 8))])
             for _ in range(5)]
    rooms = ["corridor", "office", "kitchen", "corridor", "lab"]
    assignment, frames = [], []
    for i in range(100):
        node = min(i // 20, 4)
        pose = (float(i) * 0.1, float(np.sin(i / 10.0)), 0.0) if with_poses else None
        assignment.append(node)
        frames.append(FrameInfo(i, float(i), pose, rooms[node] if labels else None))
    nodes = tuple(Node(k, codes[k], 20 * k, float(20 * k), frames[20 * k].pose, rooms[k] if labels else None)
                  for k in range(5))
    return Map(nodes=nodes, edges=tuple((k, k + 1) for k in range(4)), assignment=tuple(assignment),
               frames=tuple(frames), settings=Settings(code="hull", detector="orb"))


def _toy_results(m, with_poses=True):
    out = []
    for i in range(0, 100, 2):
        node = (min(i // 20, 4) + (1 if i % 10 == 0 else 0)) % 5
        f = m.frames[i]
        out.append({"frame": i, "node": node, "score": 0.8, "label": m.nodes[node].label,
                    "true_label": f.label, "timestamp": f.timestamp,
                    "pose": (f.pose[0], f.pose[1] + 0.2, 0.0) if with_poses else None,
                    "top_k": [(node, 0.8)]})
    return out


def test_plot_map_with_poses(tmp_path):
    m = _toy_map()
    p = plot.plot_map(m, None, tmp_path / "map.png")
    assert Path(p).name == "map.png"
    _check_png(p)


def test_plot_map_with_results_and_poses(tmp_path):
    m = _toy_map()
    p = plot.plot_map(m, _toy_results(m), tmp_path / "map2.png", title="toy")
    img = _check_png(p)
    assert img.shape[1] > img.shape[0]  # two panels side by side


def test_plot_map_timeline(tmp_path):
    m = _toy_map(with_poses=False)
    p = plot.plot_map(m, _toy_results(m, with_poses=False), tmp_path / "tl.png")
    img = _check_png(p)
    assert img.shape[0] > 600  # two stacked timelines
    fig = plot.plot_map(m)  # no path: a Figure
    assert len(fig.axes) == 2  # timeline and true-label band


def test_plot_map_timeline_without_labels(tmp_path):
    m = _toy_map(with_poses=False, labels=False)
    fig = plot.plot_map(m, _toy_results(m, with_poses=False))
    assert len(fig.axes) == 2  # no label bands
    _check_png(plot.save_figure(fig, tmp_path / "nolab.png"))


def test_plot_map_results_from_csv(tmp_path):
    from hct.cli.results import format_records

    m = _toy_map()
    csv_path = tmp_path / "r.csv"
    csv_path.write_text(format_records(_toy_results(m), "csv"))
    _check_png(plot.plot_map(m, str(csv_path), tmp_path / "fromcsv.png"))


def test_plot_similarity_distributions(tmp_path):
    rng = np.random.default_rng(1)
    p = plot.plot_similarity_distributions(
        {"same place": rng.beta(8, 3, 400), "different places": rng.beta(4, 4, 400)},
        tmp_path / "hist.png", title="similarities")
    _check_png(p)
    fig = plot.plot_similarity_distributions([("a", [0.1, 0.2]), ("empty", [])], range=None)
    assert len(fig.axes) == 1
    with pytest.raises(ValueError):
        plot.plot_similarity_distributions({})


def test_node_and_label_colours():
    cols = plot.node_colors(50)
    assert len(set(cols)) == 50
    assert all(0 <= c <= 1 for rgb in cols for c in rgb)
    assert plot.label_colors(["b", "a"]) == plot.label_colors(["a", "b", None])


def test_plot_timeline_lays_restarting_runs_end_to_end():
    # a map that grew: the second session numbers its frames from 0 again
    from dataclasses import replace

    m = _toy_map(with_poses=False)
    frames = tuple(replace(f, index=f.index if i < 60 else f.index - 60) for i, f in enumerate(m.frames))
    m2 = replace(m, frames=frames)
    fig = plot.plot_map(m2)
    ax = fig.axes[0]
    xs = np.concatenate([c.get_offsets()[:, 0] for c in ax.collections if len(c.get_offsets()) == 100])
    assert np.all(np.diff(xs) > 0)  # one run after the other, not on top of each other
    assert "restart" in fig.axes[1].get_xlabel()
    assert any(line.get_linestyle() == ":" for line in ax.lines)
    # results of two runs, frame numbers restarting, likewise
    res = _toy_results(m, with_poses=False)
    res = [dict(r, frame=r["frame"] % 50) for r in res]
    fig = plot.plot_map(m, res)
    x = fig.axes[2].collections[0].get_offsets()[:, 0]
    assert np.all(np.diff(x) > 0) and "restart" in fig.axes[3].get_xlabel()
    # frame numbers that only grow are drawn as they are
    fig = plot.plot_map(m)
    assert fig.axes[1].get_xlabel() == "frame index"
