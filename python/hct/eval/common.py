"""Shared helpers: keypoints extracted once per image and detector, codes built from
them for any layer count / strength, similarity matrices, timing."""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

import hct
from hct.codes.hull import _keypoint_attr, _positions_and_keypoints

__all__ = ["Features", "extract_all", "codes_of", "similarity_matrix", "code_bytes", "Timer", "code_bits",
           "hamming_matrix"]


@dataclass
class Features:
    """Keypoints of one image as plain arrays (cv2.KeyPoint objects do not pickle)."""

    pos: np.ndarray  # (N, 2) float64
    response: np.ndarray  # (N,)
    size: np.ndarray  # (N,)
    desc: np.ndarray | None  # (N, D) or None
    seconds: float = 0.0  # detect + describe time

    def __len__(self) -> int:
        return len(self.pos)

    @property
    def desc_bytes(self) -> int:
        return 0 if self.desc is None else int(self.desc.nbytes)

    def strength(self, which: str) -> np.ndarray:
        if which == "response":
            return self.response
        if which == "size":
            return self.size
        if which == "norm":
            if self.desc is None:
                return np.zeros(len(self.pos))
            return np.linalg.norm(self.desc.astype(np.float64), axis=1)
        raise ValueError(f"unknown strength {which!r}")


def extract_one(image, detector: str, mask=None) -> Features:
    t0 = time.perf_counter()
    kps, desc = hct.extract(image, detector=detector, mask=mask)
    dt = time.perf_counter() - t0
    pos, kp_list = _positions_and_keypoints(kps)
    kp_list = kp_list or []
    resp, size = _keypoint_attr(kp_list, "response"), _keypoint_attr(kp_list, "size")
    return Features(pos, resp, size, desc, dt)


def extract_all(images, detector: str, mask=None, *, progress=None) -> list[Features]:
    out = []
    for img in images:
        out.append(extract_one(img, detector, mask))
        if progress is not None:
            progress.update(1)
    return out


def encode_features(f: Features, *, layers=2, strength: str = "response"):
    """The HCT code of pre-extracted features (same as hct.encode on the keypoints)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hct.FlatStrengthWarning)
        return hct.encode(f.pos, strength=f.strength(strength), layers=layers)


def codes_of(feats: list[Features], *, layers=2, strength: str = "response") -> tuple[list, float]:
    """Codes for many images, and the mean encode time per image in seconds."""
    t0 = time.perf_counter()
    codes = [encode_features(f, layers=layers, strength=strength) for f in feats]
    dt = (time.perf_counter() - t0) / max(1, len(feats))
    return codes, dt


def similarity_matrix(queries, refs, fn=None) -> np.ndarray:
    """``M[q, r] = fn(queries[q], refs[r])`` (default hct.query_similarity: a query's own
    weights weigh its bits, as in every search of the package; hct.similarity for codes
    without them)."""
    fn = hct.query_similarity if fn is None else fn
    m = np.empty((len(queries), len(refs)), dtype=np.float64)
    for i, q in enumerate(queries):
        for j, r in enumerate(refs):
            m[i, j] = fn(q, r)
    return m


def code_bytes(code) -> int:
    return len(bytes(code))


class Timer:
    """``with Timer() as t: ...``; ``t.seconds`` afterwards."""

    def __enter__(self):
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self._t0
        return False


class Context:
    """What every experiment gets: where to read and write, the size of the run, a
    logger, and a memo so that keypoints are extracted once per (set, detector, mask)."""

    def __init__(self, *, data_dir, img_dir, quick: bool, log=print, seed: int = 0, cache_dir=None):
        from pathlib import Path

        self.data_dir = Path(data_dir) if data_dir is not None else None
        self.img_dir = Path(img_dir)
        self.quick = bool(quick)
        self.log = log
        self.seed = seed
        self._memo: dict = {}
        self.timings: dict[str, float] = {}
        #: A folder shared by the processes of one run (None: memo in this process only).
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None

    def memo(self, key, make):
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    def shared(self, key, make):
        """Like :meth:`memo`, but computed once per run across the worker processes: the
        first process to ask computes under a file lock and pickles the value into
        ``cache_dir``; the others wait for it and load it. The folder belongs to one run
        (``hct.eval.run`` makes it and deletes it), so an entry is never stale."""
        if self.cache_dir is None or key in self._memo:
            return self.memo(key, make)
        import fcntl
        import hashlib
        import os
        import pickle

        path = self.cache_dir / hashlib.sha1(repr(key).encode()).hexdigest()
        with open(path.with_suffix(".lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
            if path.is_file():
                with open(path, "rb") as fh:
                    value = pickle.load(fh)
            else:
                value = make()
                tmp = path.with_suffix(f".tmp{os.getpid()}")
                with open(tmp, "wb") as fh:
                    pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
                os.replace(tmp, path)
        self._memo[key] = value
        return value

    def features(self, name: str, images_fn, detector: str, mask=None, mask_name: str = "none") -> list[Features]:
        """Keypoints of the image set ``name`` (images from ``images_fn()``), memoised."""

        def make():
            imgs = images_fn()
            with Timer() as t:
                out = extract_all(imgs, detector, mask)
            self.log(f"  features {name:<22} {detector:<6} mask={mask_name:<5} {len(out)} images {t.seconds:6.1f} s")
            return out

        return self.shared(("features", name, detector, mask_name), make)

    def features_at(self, name: str, images_fn, detector: str, indices, mask=None,
                    mask_name: str = "none") -> list[Features]:
        """Keypoints of the frames ``indices`` of the image set ``name`` only, each frame
        extracted once per run (for what reads a few frames of a set)."""
        images = []  # read once, and only when a frame is missing

        def one(i):
            if not images:
                images.extend(images_fn())
            return extract_one(images[i], detector, mask)

        return [self.shared(("feature", name, detector, mask_name, int(i)), lambda i=i: one(i)) for i in indices]


def savefig(fig, path) -> None:
    from hct.plot import save_figure

    fig.tight_layout()
    save_figure(fig, path, dpi=110)  # atomic, like every file the library writes
    import matplotlib.pyplot as plt

    plt.close(fig)


# ------------------------------------------------------------------------ census codes
#: Short names of the census variants the evaluation reports.
def census_name(kind: str, ring: str | None = None, opts: dict | None = None) -> str:
    """'polar (true ring)', 'grid', 'grid 16x8 mean h+v'..."""
    base = kind if not ring else f"{kind} ({ring} ring)"
    return base if opts is None else f"{base} {describe_options(kind, opts)}"


def describe_options(kind: str, opts: dict) -> str:
    from hct.codes import options_of

    o = options_of(kind, opts)
    planes = {(0, 1): "h" if kind == "grid" else "az", (1, 0): "v" if kind == "grid" else "rad"}
    pl = "+".join(planes.get(tuple(p), f"{p[0]},{p[1]}") for p in o["planes"])
    size = f"{o['cols']}x{o['rows']}" if kind == "grid" else f"{o['sectors']}x{o['bands']}"
    return f"{size} {pl} {o['stat']}"


def census_codes(ctx, name: str, images_fn, kind: str, mask=None, mask_name: str = "none", **opts):
    """``(codes, seconds per image)`` of ``hct.encode_image(kind=...)`` over the image set
    ``name`` (images from ``images_fn()``), memoised per (set, kind, mask, options)."""
    key = ("census", name, kind, mask_name, tuple(sorted((k, repr(v)) for k, v in opts.items())))

    def make():
        imgs = images_fn()
        t0 = time.perf_counter()
        codes = [hct.encode_image(im, kind=kind, mask=mask, **opts) for im in imgs]
        return codes, (time.perf_counter() - t0) / max(1, len(imgs))

    return ctx.memo(key, make)


def code_bits(code) -> np.ndarray:
    """A census code's bits as a 0/1 uint8 vector, planes one after the other."""
    return np.frombuffer("".join(code.bits).encode(), np.uint8) - 48


def hamming_matrix(q: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Hamming distances of every row of ``q`` to every row of ``d`` (0/1 bit matrices)
    as one matrix product: disagreements are ``a (1 - b) + (1 - a) b``."""
    qf, df = q.astype(np.float32), d.astype(np.float32)
    return qf @ (1 - df).T + (1 - qf) @ df.T
