"""``encode_archive``: frames of many sources -> a Parquet dataset of codes, resumable.

The work is cut into partitions (:mod:`hct.dask.partition`) by a deterministic plan
recorded in the manifest (:mod:`hct.dask.manifest`). Each partition is one task that
reads its own frames (only the source path and range travel) and writes its own file
atomically, so a killed worker or a killed run loses at most the partitions that were
being written, and a re-run with the same arguments writes exactly those.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass

import hct

from .._atomic import remove_stale_temporaries
from ..pipeline import Settings
from .manifest import MANIFEST, Manifest, load_manifest, plan_source, read_options_of
from .partition import ArchiveError, Partition, _metadata, _skipped, encode_partition
from .runlock import RunLock

__all__ = ["DEFAULT_PARTITION_FRAMES", "ArchiveMismatchError", "ArchiveSummary", "encode_archive"]

#: Frames per partition: about 120 kB of polar codes and a few seconds of work per task.
DEFAULT_PARTITION_FRAMES = 1000

#: Frames sampled over the first source to estimate the polar kind's ring (as ``hct map``).
_RING_SAMPLE = 24


class ArchiveMismatchError(ArchiveError):
    """A re-run into an existing archive asked for other sources, settings or partitions."""


@dataclass(frozen=True)
class ArchiveSummary:
    """What :func:`encode_archive` did.

    Attributes
    ----------
    path : str
        The archive folder.
    partitions : int
        Partitions in the plan.
    written, skipped : int
        Partitions encoded by this call, and those found finished already.
    frames : int
        Rows (encoded frames) in the whole archive.
    frames_written : int
        Rows written by this call.
    frames_skipped : int
        Frames that could not be read (in the whole archive).
    seconds : float
        Wall time of this call.
    """

    path: str
    partitions: int
    written: int
    skipped: int
    frames: int
    frames_written: int
    frames_skipped: int
    seconds: float

    def __str__(self) -> str:
        return (f"{self.path}: {self.partitions} partitions ({self.written} written, {self.skipped} already done), "
                f"{self.frames} frames, {self.frames_skipped} unreadable, {self.seconds:.1f} s")


def _sources(sources) -> list[str]:
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    if not isinstance(sources, (list, tuple)) or not sources:
        raise TypeError("sources must be a path (video, image folder, COLD sequence, bag) or a non-empty "
                        f"list of them, got {type(sources).__name__}; the workers read them, so give paths")
    out = []
    for s in sources:
        if not isinstance(s, (str, os.PathLike)):
            raise TypeError(f"each source must be a path, got {type(s).__name__} (the workers read the "
                            "frames themselves: arrays cannot be archived)")
        path = os.path.abspath(os.fspath(s))
        if not os.path.exists(path):
            raise FileNotFoundError(f"{os.fspath(s)}: no such file or folder")
        if path in out:
            raise ValueError(f"{os.fspath(s)}: source given twice (its rows could not be told apart)")
        out.append(path)
    return out


def _jsonable(d):
    return json.loads(json.dumps(d))


def _requested(settings: Settings) -> dict:
    d = settings.to_dict()
    d.pop("version")
    return d


def _resolve(settings: Settings, path: str, start, stop, stride: int, options: dict) -> Settings:
    """Settings every partition can use alone: code="auto" resolved from the first frames
    of the first source, as hct.build_map would, and the polar ring fixed from a sample
    of it (each partition choosing or estimating its own could give codes of other kinds
    or rings)."""
    if settings.code == "auto":
        settings = _choose(settings, path, start, stop, stride, options)
    if settings.code != "polar" or settings.mask is not None:
        return settings
    from ..mask import estimate_ring

    seq = hct.read_sequence(path, start=start, stop=stop, stride=stride, **options)
    step = max(1, (seq.length or 0) // _RING_SAMPLE)
    size = settings.image_size
    images = _first_images(path, start, stop, stride * step, options, _RING_SAMPLE, size,
                           "to estimate the mirror ring from")
    try:
        ring = estimate_ring(images)
    except ValueError as exc:
        raise ValueError(f"{path}: could not estimate the mirror ring ({exc}); give it: "
                         "Settings(mask=hct.RingMask(center=..., inner=..., outer=...))") from None
    h, w = images[0].shape[:2]
    return dataclasses.replace(settings, mask=ring, image_size=size or (w, h))


def _first_images(path: str, start, stop, stride: int, options: dict, n: int, size, purpose: str) -> list:
    """The first ``n`` readable frames of the selection, resized to ``size`` when given."""
    images = []
    for frame in hct.read_sequence(path, start=start, stop=stop, stride=stride, **options):
        images.append(frame.image)
        if len(images) >= n:
            break
    if not images:
        raise ValueError(f"{path}: no readable frame {purpose}")
    if size is not None:
        import cv2

        images = [cv2.resize(im, size, interpolation=cv2.INTER_AREA) for im in images]
    return images


def _choose(settings: Settings, path: str, start, stop, stride: int, options: dict) -> Settings:
    from ..codes import choose_kind
    from ..codes.choose import FRAMES

    size = settings.image_size
    images = _first_images(path, start, stop, stride, options, FRAMES, size, "to choose the code kind from")
    settings = settings.resolved(choose_kind(images, mask=settings.mask))
    if settings.code == "polar" and size is None:
        h, w = images[0].shape[:2]
        settings = dataclasses.replace(settings, image_size=(w, h))  # the size the ring belongs to
    return settings


def _check_folder(out: str) -> None:
    if os.path.exists(out) and not os.path.isdir(out):
        raise ArchiveError(f"{out}: exists and is not a folder")
    if not os.path.isdir(out):
        return
    # List first, then look for the manifest: a run starting beside this one creates the
    # manifest before any other file, so a file listed here with no manifest after the
    # listing is not an archive's (the other order refused a folder that another run had
    # just made into an archive).
    names = [n for n in os.listdir(out) if not n.startswith(".")]
    if names and not os.path.exists(os.path.join(out, MANIFEST)):
        raise ArchiveError(f"{out}: a non-empty folder that is not an hct archive; refusing to write into it")


def _mismatch(old: Manifest, new: Manifest, out: str) -> ArchiveMismatchError:
    a, b = _jsonable(old.request()), _jsonable(new.request())
    fields = [k for k in a if a[k] != b[k]]
    detail = []
    if "requested" in fields:
        diff = [k for k in a["requested"] if a["requested"][k] != b["requested"].get(k)]
        detail.append("settings (" + ", ".join(f"{k}: archive {a['requested'][k]!r}, now {b['requested'][k]!r}"
                                               for k in diff) + ")")
    detail += [k.replace("_", " ") for k in fields if k != "requested"]
    return ArchiveMismatchError(
        f"{out}: an archive made with other {', '.join(detail)}; refusing to mix them: "
        "use another folder, or re-run with the arguments it was made with")


def _plan(sources, options, stride, start, stop, partition_frames) -> list[Partition]:
    parts = []
    for number, path in enumerate(sources):
        parts += plan_source(number, path, partition_frames=partition_frames, stride=stride, start=start,
                             stop=stop, options=options)
    return parts


def encode_archive(sources, out, *, settings: Settings | None = None, client=None,
                   partition_frames: int = DEFAULT_PARTITION_FRAMES, progress: bool = True,
                   **read_options) -> ArchiveSummary:
    """Encode every frame of ``sources`` into a Parquet dataset folder ``out``.

    Parameters
    ----------
    sources : path or list of paths
        Anything :func:`hct.read_sequence` reads from a path: videos, image folders,
        COLD sequences, ROS bags, single images. Each is one source (number = its
        position); a list is always a list of sources.
    out : path
        The archive folder (created). With ``client=``, it and the sources must be
        at the same paths on every worker (a shared file system).
    settings : hct.pipeline.Settings, optional
        How to encode (default ``Settings()``: ``code="auto"``, the kind chosen from the
        first frames of the first source). A polar ring not
        given is estimated once, from frames spread over the first source, and
        recorded (with the image size) in the manifest.
    client : distributed.Client, optional
        Run one task per partition on this cluster; without it, a serial loop here.
    partition_frames : int
        Selected frames per partition (default 1000).
    progress : bool
        A progress bar (tqdm, on stderr) over the partitions.
    **read_options
        ``stride``, ``start``, ``stop`` (frame indices, as in slicing), ``grayscale``,
        ``camera``, ``topic``, ``odometry``: as for :func:`hct.read_sequence`, applied to
        every source. Time ranges are not supported.

    Returns
    -------
    ArchiveSummary

    Raises
    ------
    ArchiveMismatchError
        ``out`` holds an archive made with other sources, settings, options or
        partition size.
    ArchiveError
        ``out`` is not a folder, not empty and not an archive, or holds a corrupt
        partition (named).
    FileNotFoundError, ValueError, TypeError
        Bad sources or options.

    Notes
    -----
    Each row is one readable frame: ``code`` (``bytes(code)``), ``source`` (absolute
    path), ``frame`` (its index in the source), ``timestamp``, ``pose_x``,
    ``pose_y``, ``pose_theta``, ``label``, ``path`` (null when unknown). Archive
    order -- partitions in manifest order (= file name order), rows in file order --
    is the order of :func:`hct.dask.search`'s ids and of
    ``pyarrow.dataset.dataset(out)``. A re-run after a kill writes only what is
    missing; stray temporaries of killed writers are removed at the end.

    Example
    -------
    >>> from hct.dask import encode_archive
    >>> s = encode_archive(["run1/", "run2.mp4"], "archive/", partition_frames=500)  # doctest: +SKIP
    >>> s.frames, s.written                                                         # doctest: +SKIP
    (12840, 26)
    """
    t0 = time.perf_counter()
    if settings is None:
        settings = Settings()
    if not isinstance(settings, Settings):
        raise TypeError(f"settings must be a hct.pipeline.Settings, got {type(settings).__name__}")
    if isinstance(partition_frames, bool) or not isinstance(partition_frames, int) or partition_frames < 1:
        raise ValueError(f"partition_frames must be a positive int, got {partition_frames!r}")
    out = os.path.abspath(os.fspath(out))
    paths = _sources(sources)
    options, stride, start, stop = read_options_of(read_options)
    _check_folder(out)
    parts = _plan(paths, options, stride, start, stop, partition_frames)
    if not parts:
        raise ValueError("the sources have no frame in the selected range: nothing to archive")
    wanted = Manifest(settings, _requested(settings), tuple(paths),
                      {"stride": stride, "start": start, "stop": stop, **options}, partition_frames, tuple(parts))

    def resolve() -> Manifest:
        return dataclasses.replace(wanted, settings=_resolve(settings, paths[0], start, stop, stride, options))

    with RunLock(out) as lock:
        created = False
        try:
            manifest, created = _manifest(out, wanted, resolve, lock)
            summary = _encode(out, manifest, options, client, progress)
        except BaseException:
            _undo(out, lock, created)
            raise
    return dataclasses.replace(summary, seconds=time.perf_counter() - t0)


def _has_partitions(out: str, manifest: Manifest | None) -> bool:
    names = {p.file for p in manifest.partitions} if manifest is not None else set()
    return any(n in names or n.endswith(".parquet") for n in os.listdir(out))


def _manifest(out: str, wanted: Manifest, resolve, lock: RunLock) -> tuple[Manifest, bool]:
    """The archive's manifest, and whether this run created it.

    Created exclusively, so that of two runs starting together one writes it and the
    other is held to it. A manifest that no partition was written for, and that no
    other run is using, binds nothing (a run that failed before its first partition):
    a run with other settings replaces it.
    """
    where = os.path.join(out, MANIFEST)
    if not os.path.exists(where):
        manifest = resolve()
        if manifest.create(out):
            return manifest, True
    manifest = load_manifest(out)
    if _jsonable(manifest.request()) == _jsonable(wanted.request()):
        return manifest, False
    if lock.alone() and not _has_partitions(out, manifest):
        manifest = resolve()
        manifest.write(out)
        lock.share()
        return manifest, True
    raise _mismatch(manifest, wanted, out)


def _undo(out: str, lock: RunLock, created: bool) -> None:
    """After a failure: a manifest this run wrote, with no partition written and no other
    run using it, is removed (and the folder, when this run made it and it is empty), so
    that a corrected re-run is not refused as "other settings"."""
    try:
        if not (created or lock.created) or not lock.alone() or _has_partitions(out, None):
            return
        if created:
            os.unlink(os.path.join(out, MANIFEST))
        if lock.created:
            os.rmdir(out)
    except OSError:
        pass  # a best effort: the failure itself is what the caller must see


def _encode(out: str, manifest: Manifest, options: dict, client, progress: bool) -> ArchiveSummary:
    done = {}
    for p in manifest.partitions:
        target = os.path.join(out, p.file)
        if os.path.lexists(target):
            meta = _metadata(target)
            if meta.num_rows > manifest.capacity(p):
                raise ArchiveError(f"{target}: {meta.num_rows} rows, more than the {manifest.capacity(p)} frames "
                                   "of its range (a tampered or foreign file); delete it and re-run")
            done[p.file] = {"rows": meta.num_rows, "skipped": _skipped(meta, target)}
    todo = [p for p in manifest.partitions if p.file not in done]
    run = _run_local if client is None else _run_client
    results = run(todo, out, manifest.settings.to_dict(), options, client=client, progress=progress)
    for p in manifest.partitions:
        remove_stale_temporaries(os.path.join(out, p.file))
    counts = list(done.values()) + results
    return ArchiveSummary(
        path=out,
        partitions=len(manifest.partitions),
        written=sum(1 for r in results if r["written"]),
        skipped=len(manifest.partitions) - sum(1 for r in results if r["written"]),
        frames=sum(r["rows"] for r in counts),
        frames_written=sum(r["rows"] for r in results if r["written"]),
        frames_skipped=sum(r["skipped"] for r in counts),
        seconds=0.0,
    )


def _bar(total: int, progress: bool):
    if not progress or not total:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="partition", desc="archive", file=sys.stderr, leave=False)


def _run_local(todo, out, settings, options, *, client, progress) -> list[dict]:
    bar = _bar(len(todo), progress)
    results = []
    try:
        for p in todo:
            results.append(encode_partition(out, p.to_dict(), settings, options))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return results


def _run_client(todo, out, settings, options, *, client, progress) -> list[dict]:
    from distributed import as_completed

    # pure=False: a fresh key per call, so a failed attempt of an earlier call is never reused.
    futures = [client.submit(encode_partition, out, p.to_dict(), settings, options, pure=False,
                             key=f"hct-encode-{p.file}-{os.urandom(4).hex()}") for p in todo]
    bar = _bar(len(futures), progress)
    results = []
    try:
        for fut in as_completed(futures):
            results.append(fut.result())  # raises the task's own exception
            if bar is not None:
                bar.update(1)
    except BaseException:
        # Finished partitions stay written; the rest is not worth finishing after a failure.
        client.cancel(futures)
        raise
    finally:
        if bar is not None:
            bar.close()
    return results
