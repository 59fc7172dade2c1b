"""hct.demo: a very small run produces its files and a summary with numbers."""

from __future__ import annotations

import re

import pytest

import hct
import hct.demo


def test_small_demo(tmp_path):
    summary = hct.demo.run(out_dir=tmp_path, frames=16, seed=3, progress=False)
    for name in ("map.png", "hull.png", "frames.png", "map.hctmap", "recognition.csv", "summary.txt"):
        assert (tmp_path / name).is_file(), name
        assert (tmp_path / name).stat().st_size > 0
    assert "nodes" in summary
    for row in ("polar census", "polar census, every frame a node", "HCT (hull census)", "SIFT ratio-test matching",
                "pHash 64 bit", "majority area", "previous true label"):
        assert row in summary
    # Each row says on how many frames and against which map it was measured.
    assert "polar map's node frames" in summary and "frames  map" in summary
    rates = re.findall(r"(\d+\.\d) %", summary)
    assert len(rates) >= 10
    assert all(0.0 <= float(r) <= 100.0 for r in rates)
    assert (tmp_path / "summary.txt").read_text().strip() == summary.strip()
    m = hct.Map.load(tmp_path / "map.hctmap")
    assert len(m) >= 1 and m.settings.code == "polar"
    lines = (tmp_path / "recognition.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * 16


@pytest.mark.slow  # two more renders; test_small_demo covers the pipeline
def test_demo_is_deterministic(tmp_path):
    a = hct.demo.run(out_dir=tmp_path / "a", frames=8, seed=5, progress=False)
    b = hct.demo.run(out_dir=tmp_path / "b", frames=8, seed=5, progress=False)
    strip = lambda s: "\n".join(l for l in s.splitlines() if "ms" not in l and not l.startswith("(") and "files in" not in l)  # noqa: E731
    assert strip(a) == strip(b)


def test_slow_baselines_use_a_stated_subsample(tmp_path, monkeypatch):
    monkeypatch.setattr(hct.demo, "BASELINE_FRAMES", 4)
    summary = hct.demo.run(out_dir=tmp_path, frames=12, seed=1, progress=False)
    assert "1 test frame in 3 (4 per lighting)" in summary
    sift_row = next(line for line in summary.splitlines() if line.startswith("SIFT ratio-test matching"))
    polar_row = next(line for line in summary.splitlines() if line.startswith("polar census   "))
    assert sift_row.split()[-5] == "4" and polar_row.split()[-5] == "12"
