"""Several INPUTs read in order as one run (``hct map``, ``hct localize``).

Image files alone stay one path list, as before. Otherwise each input (folder, COLD
sequence, video, bag, image file) is opened on its own with the same selection
options and the frames follow each other: indices run on across the inputs (each
input starts after the last index of the one before), so frames stay in order and
never share an index; skipped frames are counted with the same offsets.

Examples
--------
>>> import numpy as np
>>> from hct.io import read_sequence
>>> a = read_sequence([np.zeros((4, 4), np.uint8)] * 2)
>>> b = read_sequence([np.ones((4, 4), np.uint8)] * 3)
>>> run = chain([a, b], ["a", "b"])
>>> len(run), [f.index for f in run]
(5, [0, 1, 2, 3, 4])
"""

from __future__ import annotations

import dataclasses
import os

from .common import CLIError

__all__ = ["chain", "is_image_file", "one_run"]


def is_image_file(path: str) -> bool:
    from ..io import IMAGE_EXTENSIONS

    return os.path.isfile(path) and os.path.splitext(path)[1].lower() in IMAGE_EXTENSIONS


def chain(seqs, names):
    """One :class:`hct.io.Sequence` of ``seqs`` read one after the other."""
    from ..io import Sequence

    def frames(run):
        offset = 0
        for seq in seqs:
            last = -1
            for f in seq:
                last = max(last, f.index)
                yield dataclasses.replace(f, index=offset + f.index)
            run.skipped.extend((offset + i, p, r) for i, p, r in seq.skipped)
            last = max([last] + [i for i, _, _ in seq.skipped])
            offset += last + 1

    lengths = [s.length for s in seqs]
    total = None if any(n is None for n in lengths) else sum(lengths)
    return Sequence("runs", " + ".join(names), frames, total)


def one_run(inputs: list[str], open_one, *, start=None, stop=None):
    """The INPUT list as one source: a path, a list of image paths, or a chain.

    ``open_one(path)`` opens one input with the selection options.
    """
    if len(inputs) == 1:
        return open_one(inputs[0])
    if all(is_image_file(p) for p in inputs):
        return open_one(list(inputs))
    if start is not None or stop is not None:
        raise CLIError("--start/--stop select frames of one input; with several folders, videos or bags "
                       "give them one at a time, or use --stride")
    return chain([open_one(p) for p in inputs], list(inputs))
