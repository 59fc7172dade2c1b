"""hct.eval.loops: the loop-closure and growth metrics on hand-made runs, and the
section end to end on a quick run."""

import numpy as np
import pytest

from hct.eval import loops as L


def test_closure_recall_precision_by_hand():
    # A run east, then back west along the same line; gap 3.
    xs = [0, 1, 2, 3, 4, 5, 4, 3, 2, 1, 0]
    poses = [(x, 0.0) for x in xs]
    chain = list(range(11))  # every frame a node: no frame is back on an earlier node
    r = L.closure_recall_precision(chain, poses, gap=3)
    assert r["revisits"] == 4 and r["recall"] == 0.0 and r["entries"] == 0 and np.isnan(r["precision"])
    closed = [0, 1, 2, 3, 4, 5, 6, 3, 2, 1, 0]  # frames 7..10 back on the nodes of x = 3..0
    r = L.closure_recall_precision(closed, poses, gap=3)
    # each of frames 7..10 is put onto a node it left at least 3 frames before
    assert r["recall"] == 1.0 and r["entries"] == 4 and r["precision"] == 1.0
    wrong = [0, 1, 2, 3, 4, 5, 6, 0, 8, 9, 10]  # frame 7 (x = 3) put onto node 0 (x = 0): 3 m off
    r = L.closure_recall_precision(wrong, poses, gap=3)
    assert r["entries"] == 1 and r["precision"] == 0.0 and r["recall"] == 0.0


def test_average_precision_and_recall_at_full_precision():
    assert L.average_precision([3, 2, 1], [True, True, False]) == 1.0
    assert L.recall_at_full_precision([3, 2, 1], [True, True, False]) == 1.0
    assert L.recall_at_full_precision([3, 2, 1], [False, True, True]) == 0.0
    # Ties cannot be split by a threshold.
    assert L.recall_at_full_precision([1, 1, 1], [True, False, True]) == 0.0
    assert L.average_precision([1, 1, 1, 1], [True, True, False, False]) == 0.5
    assert np.isnan(L.average_precision([1, 2], [False, False]))


def test_label_purity():
    from types import SimpleNamespace as NS

    m = NS(nodes=[NS(label="a"), NS(label="b")], assignment=[0, 0, 1, 1],
           frames=[NS(label="a"), NS(label="b"), NS(label="b"), NS(label=None)])
    assert L.label_purity(m) == pytest.approx(2 / 3)


def test_quick_section_end_to_end(tmp_path):
    from hct.eval.common import Context
    from hct.eval.datasets import default_data_dir

    ctx = Context(data_dir=default_data_dir(), img_dir=tmp_path, quick=True, log=lambda m: None)
    sec = L.run(ctx)
    md = sec.markdown()
    assert md.startswith("## Loop closure and maps that grow")
    for part in ("| seed | frames | revisits |", "| second tour | map |", "| seed | frames (old + new) |",
                 "| case | map nodes | filter | known |"):
        assert part in md, part
    assert (tmp_path / "loops_growth.png").is_file() and (tmp_path / "loops_closure.png").is_file()
    assert "NO" not in [c.strip() for c in md.split("|")]  # every old node kept
