"""What ``code="auto"`` chooses on every image folder of the real data (docs/design.md,
"The rule of code=auto"): the first 8 frames, every 8-frame window (starting every
~1/40 of the folder), and single frames; plus the seam ratios behind the panorama rule.

    PYTHONPATH=python python3 benches/choose_kind.py
"""

from __future__ import annotations

import collections
import glob
import os

import cv2
import numpy as np

from hct._datadir import default_data_dir
from hct.codes import choose_kind
from hct.codes.choose import FRAMES, _seam_ratio


def main() -> None:
    data = default_data_dir()
    if data is None:
        raise SystemExit("no real data: set HCT_DATA_DIR or put it in ../shared/data")
    folders = sorted({os.path.dirname(p) for p in glob.glob(str(data / "**" / "*"), recursive=True)
                      if p.endswith((".jpg", ".png"))})
    for d in folders:
        files = sorted(glob.glob(d + "/*.jpg") + glob.glob(d + "/*.png"))
        imgs = [cv2.imread(f, cv2.IMREAD_UNCHANGED) for f in files]
        step = max(1, len(imgs) // 40)
        windows = collections.Counter(choose_kind(imgs[i:i + FRAMES]).kind
                                      for i in range(0, max(1, len(imgs) - FRAMES + 1), step))
        singles = collections.Counter(choose_kind([im]).kind for im in imgs[::step])
        ratios = [r for r in map(_seam_ratio, imgs[::step]) if r is not None]
        seam = f"seam ratio median {np.median(ratios):.2f}" if ratios else "seam not judged"
        print(f"{os.path.relpath(d, data):26s} first {FRAMES}: {choose_kind(imgs[:FRAMES])}\n"
              f"{'':26s} windows {dict(windows)}, single frames {dict(singles)}, {seam}")


if __name__ == "__main__":
    main()
