"""Smoke test of an installed wheel, run by .ci/run in a fresh venv of each Python.

Usage: python smoke_wheel.py DATA_DIR   (DATA_DIR = the repository's ../shared/data)

Encodes real images with the default detector, builds a map on a few real frames,
saves it, loads it back and compares; also runs the `hct` command. Run it from a
folder outside the checkout, so that `import hct` is the installed wheel.
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import hct

data = Path(sys.argv[1]).resolve()
frames = sorted((data / "corridor" / "query").glob("*.jpg"))[:12]
assert len(frames) == 12, f"expected corridor frames in {data}"
assert "site-packages" in hct.__file__, f"hct imported from {hct.__file__}, not from the installed wheel"

import cv2  # noqa: E402  (after the check above: hct must import without cv2)

img = cv2.imread(str(frames[0]))
assert img is not None, frames[0]
code = hct.encode(*hct.extract(img))
assert code.num_layers >= 1 and code.total_bits >= 6, code
assert hct.distance(code, code) == 0 and hct.similarity(code, code) == 1.0
assert hct.Code.from_bytes(bytes(code)) == code

# The census kinds on real images: the grid code for this ordinary camera, the polar
# code on the real mirror image (a quarter turn is an exact shift of 16 sectors).
ring_img = cv2.imread(str(data / "catadioptric" / "example.jpg"))
ring = hct.estimate_ring(ring_img)
polar = hct.encode_image(ring_img, kind="polar", mask=ring)
h, w = ring_img.shape[:2]
turned = hct.encode_image(cv2.rotate(ring_img, cv2.ROTATE_90_COUNTERCLOCKWISE), kind="polar",
                          mask=hct.RingMask(center=(ring.center[1], w - 1 - ring.center[0]), inner=ring.inner,
                                            outer=ring.outer))
assert hct.distance(polar, turned) == 0, hct.align(polar, turned)

m = hct.build_map(frames, code="grid")
assert len(m.frames) == len(frames) and len(m) >= 1, m
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "corridor.hctmap"
    m.save(path)
    back = hct.Map.load(path)
assert back == m, "map changed in a save/load round trip"
assert hct.Map.from_json(m.to_json()) == m, "map changed in a JSON round trip"
grid = hct.encode_image(img, kind="grid")
ids, dists = back.index.search(grid, k=1)
assert dists[0] <= hct.distance(grid, m.nodes[0].code)

out = subprocess.run(
    [str(Path(sys.executable).with_name("hct")), "encode", str(frames[0]), "--code", "grid"],
    capture_output=True, text=True, check=True
).stdout
assert out.strip(), "hct encode printed nothing"

print(
    f"wheel ok: Python {sys.version.split()[0]}, hct {hct.__version__}, {code.total_bits}-bit code, "
    f"map of {len(m)} nodes from {len(frames)} frames round-tripped"
)
