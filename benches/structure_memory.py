"""Peak memory and time of one panorama `structure` encode of a 64 MB gray image
(issue 19): run as `PYTHONPATH=python python3 benches/structure_memory.py`."""

import resource
import time

import numpy as np

import hct

img = np.random.default_rng(0).integers(0, 255, (4096, 16384), np.uint8)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t = time.perf_counter()
hct.encode_image(img, kind="panorama", rows=(0, 1))
took = time.perf_counter() - t
added = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) / 1024
print(f"peak RSS added by the encode: {added:.0f} MB, {took:.2f} s")
