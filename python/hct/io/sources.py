"""Lazy frame sources: videos, image folders, path lists, COLD sequences, arrays."""

from __future__ import annotations

import math
import numbers
import os
import re
import stat
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from .._lru import LRU
from . import cold
from .frames import Frame, FrameSkippedWarning
from .quiet import c_stderr_silenced

__all__ = ["IMAGE_EXTENSIONS", "Sequence", "natural_key", "read_sequence"]

#: File extensions (lower case, with the dot) recognised as images in folders.
IMAGE_EXTENSIONS = (
    ".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm",
)

_DIGITS = re.compile(r"(\d+)")


def natural_key(name: str) -> tuple:
    """Sort key that orders embedded numbers by value: ``img2 < img10``.

    Text is compared case-insensitively; the original string breaks ties so
    that the order is total (``img01`` and ``img1`` stay distinct).

    Examples
    --------
    >>> sorted(["img10.png", "img2.png", "IMG1.png"], key=natural_key)
    ['IMG1.png', 'img2.png', 'img10.png']
    """
    parts = _DIGITS.split(name)
    # re.split with a capture group alternates text, number, text, ... so
    # position parity tells the types apart and str is never compared to int.
    key = tuple(int(p) if i % 2 else p.casefold() for i, p in enumerate(parts))
    return (key, name)


@dataclass(frozen=True)
class _Entry:
    """A file-backed frame known before decoding."""

    index: int
    path: str
    timestamp: float | None = None
    pose: tuple[float, float, float] | None = None
    label: str | None = None
    missing: str | None = None  # reason known in advance (e.g. listed but absent)


class Sequence:
    """A lazily decoded sequence of :class:`~hct.io.Frame`.

    Created by :func:`read_sequence`. Iterating decodes one frame at a time and
    keeps no image, so arbitrarily long sequences stream in constant memory.

    Attributes
    ----------
    kind : str
        ``"folder"``, ``"paths"``, ``"cold"``, ``"video"``, ``"arrays"`` or ``"bag"``
        (a :class:`hct.io.ros.BagSequence`).
    source : str or None
        The path given (``None`` for paths lists and arrays).
    skipped : list of (int, str or None, str)
        ``(index, path_or_None, reason)`` of frames that could not be read, for
        the current or most recent iteration (reset when a new iteration starts).
    camera : str or None
        ``"omni_cam"`` or ``"std_cam"`` for COLD sequences.

    Notes
    -----
    ``len(seq)`` is the number of frames *selected* (after start/stop, time
    range and stride); iteration yields ``len(seq) - len(seq.skipped)`` frames.
    It is exact for folders, path lists, COLD sequences and list/array inputs.
    For videos it comes from ``CAP_PROP_FRAME_COUNT``, which containers may
    only estimate (and it is unavailable when a time range is given); iteration
    then simply ends where the decoder does. When the length is unknown,
    ``len()`` raises ``TypeError`` and :attr:`length` is ``None``.

    Each ``iter()`` starts from the beginning again (a video is reopened),
    except for a one-shot iterator of arrays, which can only be consumed once.

    Examples
    --------
    >>> seq = read_sequence("frames/", stride=2)       # doctest: +SKIP
    >>> for frame in seq:                              # doctest: +SKIP
    ...     print(frame.index, frame.image.shape)
    >>> seq.skipped                                    # doctest: +SKIP
    []
    """

    def __init__(
        self,
        kind: str,
        source: str | None,
        frames: Callable[["Sequence"], Iterator[Frame]],
        length: int | None,
        camera: str | None = None,
    ) -> None:
        self.kind = kind
        self.source = source
        self.camera = camera
        self.skipped: list[tuple[int, str | None, str]] = []
        self._frames = frames
        self._length = length

    @property
    def length(self) -> int | None:
        """Number of selected frames if known in advance, else ``None``."""
        return self._length

    def __len__(self) -> int:
        if self._length is None:
            raise TypeError(
                f"the number of frames of this {self.kind} source is not known in advance"
            )
        return self._length

    def __iter__(self) -> Iterator[Frame]:
        self.skipped = []
        return self._frames(self)

    def __repr__(self) -> str:
        n = "?" if self._length is None else self._length
        cam = f", camera={self.camera!r}" if self.camera else ""
        return f"Sequence(kind={self.kind!r}, source={self.source!r}{cam}, len={n})"

    def _skip(self, index: int, path: str | None, reason: str) -> None:
        self.skipped.append((index, path, reason))
        where = f" ({path})" if path else ""
        warnings.warn(
            f"frame {index}{where} skipped: {reason}", FrameSkippedWarning, stacklevel=3
        )


# --------------------------------------------------------------------------- #
# decoding

def _truncated_jpeg(data: bytes) -> bool:
    # libjpeg decodes a truncated file without error (it pads the missing rows
    # with grey and only prints "Premature end of JPEG file"), so check that an
    # end-of-image marker follows the last start-of-scan. Entropy-coded data
    # stuffs 0xFF bytes, so neither marker can occur inside a scan by chance.
    if data[:2] != b"\xff\xd8":
        return False
    sos = data.rfind(b"\xff\xda")
    return sos < 0 or data.find(b"\xff\xd9", sos) < 0


def input_kind(mode: int) -> str | None:
    """What a non-regular, non-folder input is, in words; None for files and folders.

    >>> input_kind(os.stat(".").st_mode) is None
    True
    """
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    kinds = ((stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def check_input(path: str) -> None:
    """Refuse at once a path that is neither a regular file nor a folder: reading a FIFO
    or a device would block (or never end) and Ctrl-C could not stop it."""
    kind = input_kind(os.stat(path).st_mode)
    if kind is not None:
        raise ValueError(f"{path}: is {kind}, not a regular file or a folder")


def _read_regular(path: str) -> bytes:
    # O_NONBLOCK: a FIFO put in place of an image must not block the open.
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        kind = input_kind(os.fstat(fd).st_mode)
        if kind is not None:
            raise OSError(f"is {kind}, not a regular file")
        return fh.read()


def _decode_file(path: str, grayscale: bool) -> tuple[np.ndarray | None, str]:
    try:
        data = _read_regular(path)
    except OSError as exc:
        return None, f"cannot read file: {exc.strerror or exc}"
    if not data:
        return None, "empty file"
    return decode_bytes(data, grayscale)


def decode_bytes(data: bytes, grayscale: bool) -> tuple[np.ndarray | None, str]:
    """An encoded image (a file's or a message's bytes) as an OpenCV image, or
    ``(None, reason)``: truncated, undecodable, or over the pixel limit."""
    from .header import header_size, too_many_pixels

    size = header_size(data)
    reason = too_many_pixels(*size) if size else ""
    if reason:
        return None, reason
    if _truncated_jpeg(data):
        return None, "truncated JPEG (no end-of-image marker)"
    flag = cv2.IMREAD_GRAYSCALE if grayscale else cv2.IMREAD_COLOR
    try:
        # imdecode instead of imread: same decoders, but it also handles
        # non-ASCII paths on every platform. libjpeg's own stderr lines silenced.
        with c_stderr_silenced():
            img = cv2.imdecode(np.frombuffer(data, np.uint8), flag)
    except cv2.error as exc:
        return None, f"decoder error: {str(exc).strip()}"
    if img is None or img.size == 0:
        return None, "not a decodable image"
    reason = too_many_pixels(img.shape[1], img.shape[0])  # formats without a header read here
    return (None, reason) if reason else (img, "")


def _normalise_array(img: np.ndarray, index: int, grayscale: bool) -> np.ndarray:
    if img.dtype != np.uint8:
        raise TypeError(f"array frame {index}: expected dtype uint8, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if grayscale else cv2.COLOR_BGRA2BGR)
    elif img.ndim == 3 and img.shape[2] == 3:
        if grayscale:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    elif img.ndim != 2:
        raise ValueError(
            f"array frame {index}: expected shape (H, W), (H, W, 1), (H, W, 3) or "
            f"(H, W, 4), got {img.shape}"
        )
    if img.shape[0] == 0 or img.shape[1] == 0:
        raise ValueError(f"array frame {index}: empty image of shape {img.shape}")
    return img


# --------------------------------------------------------------------------- #
# argument checks

def _check_int(name: str, value, *, minimum: int | None = None):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an int, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def _check_time(name: str, value):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number of seconds, got {value!r}")
    value = float(value)
    if math.isnan(value):
        raise ValueError(f"{name} must not be NaN")
    return value


def _in_time(t: float, t_start: float | None, t_stop: float | None) -> bool:
    return (t_start is None or t >= t_start) and (t_stop is None or t < t_stop)


# --------------------------------------------------------------------------- #
# file-backed sources (folder, paths, COLD)

def _is_image_name(name: str) -> bool:
    return os.path.splitext(name)[1].lower() in IMAGE_EXTENSIONS


def _list_images(folder: str) -> list[str]:
    names = []
    with os.scandir(folder) as it:
        for e in it:
            # Dot files are skipped: macOS "._x.jpg" resource forks would
            # otherwise show up as corrupt frames.
            if e.name.startswith(".") or not _is_image_name(e.name):
                continue
            try:
                if e.is_file():
                    names.append(e.name)
            except OSError:
                continue
    return names


def _meta_from_name(path: str):
    try:
        t, x, y, a = cold.parse_cold_name(path)
    except ValueError:
        return None, None
    return t, (x, y, a)


def _plain_entries(paths: list[str]) -> list[_Entry]:
    out = []
    for i, p in enumerate(paths):
        t, pose = _meta_from_name(p)
        out.append(_Entry(i, p, t, pose))
    return out


#: Recent folder listings (sorted entries), keyed by the folder and its modification
#: stamps: reading many ranges of one big folder (the partitions of an hct.dask
#: archive) lists and parses it once per process instead of once per range. Adding,
#: removing or renaming a file changes the folder's stamp, and so the key.
_LISTINGS = LRU(4)


def _stamp(path: str):
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_ino, st.st_mtime_ns, st.st_size)


def _folder_entries(path: str) -> tuple[_Entry, ...]:
    def make():
        names = sorted(_list_images(path), key=natural_key)
        return tuple(_plain_entries([os.path.join(path, n) for n in names]))

    return _LISTINGS.get(("folder", os.path.realpath(path), _stamp(path)), make)


def _cold_entries(seq_dir: str, camera: str) -> tuple[tuple[_Entry, ...], str]:
    cam_dir = os.path.join(seq_dir, camera)
    places = os.path.join(seq_dir, cold.PLACES_FILE)
    key = ("cold", os.path.realpath(seq_dir), camera, _stamp(cam_dir), _stamp(places))
    return _LISTINGS.get(key, lambda: _read_cold_entries(seq_dir, camera))


def _read_cold_entries(seq_dir: str, camera: str) -> tuple[tuple[_Entry, ...], str]:
    cam_dir = os.path.join(seq_dir, camera)
    if not os.path.isdir(cam_dir):
        others = [c for c in cold.CAMERAS if c != camera and os.path.isdir(os.path.join(seq_dir, c))]
        hint = f"; it has {others[0]}/, pass camera={others[0]!r}" if others else ""
        raise FileNotFoundError(
            f"{cam_dir}: no such folder (COLD camera {camera!r}){hint}"
        )

    places = os.path.join(seq_dir, cold.PLACES_FILE)
    labels: dict[str, str] = {}
    if os.path.lexists(places):  # a places.lst that is not a file is refused, not ignored
        labels = dict(cold.read_places(places))

    meta: dict[str, tuple[float, tuple[float, float, float]]] = {}
    files = set()
    for name in _list_images(cam_dir):
        try:
            t, x, y, a = cold.parse_cold_name(name)
        except ValueError:
            warnings.warn(
                f"{os.path.join(cam_dir, name)}: ignored, not a COLD image name",
                UserWarning,
                stacklevel=4,
            )
            continue
        files.add(name)
        meta[name] = (t, (x, y, a))
    if not files:
        raise ValueError(
            f"{cam_dir}: no COLD images found (expected "
            "t<unix_time>_x<m>_y<m>_a<rad>.jpeg files)"
        )
    for name in labels:
        if name not in meta:
            t, x, y, a = cold.parse_cold_name(name)
            meta[name] = (t, (x, y, a))

    # Labelled-but-absent frames keep their place in time order (and are
    # reported as skipped) so that indices stay aligned with places.lst.
    names = sorted(meta, key=lambda n: (meta[n][0], n))
    entries = []
    for i, name in enumerate(names):
        t, pose = meta[name]
        missing = None if name in files else f"listed in {cold.PLACES_FILE} but missing from {camera}/"
        entries.append(_Entry(i, os.path.join(cam_dir, name), t, pose, labels.get(name), missing))
    return tuple(entries), camera


def _select_entries(entries, start, stop, t_start, t_stop, stride, what):
    sel = entries[start:stop]
    if t_start is not None or t_stop is not None:
        for e in sel:
            if e.timestamp is None:
                raise ValueError(
                    f"t_start/t_stop need timestamps, but {e.path} has none "
                    f"({what}; timestamps come from COLD file names)"
                )
        kept = [e for e in sel if _in_time(e.timestamp, t_start, t_stop)]
        if sel and not kept:
            lo = min(e.timestamp for e in sel)
            hi = max(e.timestamp for e in sel)
            raise ValueError(
                f"time range [{t_start}, {t_stop}) selects no frame of {what}; "
                f"its timestamps run from {lo!r} to {hi!r} s"
            )
        sel = kept
    return sel[::stride]


#: Files decoded ahead of the consumer, on a small thread pool (OpenCV's decoders
#: release the GIL): decoding is most of the cost of a census code.
_READ_AHEAD = 4


def _file_frames(entries: list[_Entry], grayscale: bool):
    def gen(seq: Sequence) -> Iterator[Frame]:
        from collections import deque
        from concurrent.futures import ThreadPoolExecutor

        todo = iter(entries)
        with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
            pending: deque = deque()

            def submit() -> None:
                e = next(todo, None)
                if e is not None:
                    fut = None if e.missing is not None else pool.submit(_decode_file, e.path, grayscale)
                    pending.append((e, fut))

            for _ in range(_READ_AHEAD):
                submit()
            while pending:
                e, fut = pending.popleft()
                submit()
                if fut is None:
                    seq._skip(e.index, e.path, e.missing)
                    continue
                img, reason = fut.result()
                if img is None:
                    seq._skip(e.index, e.path, reason)
                    continue
                yield Frame(e.index, img, e.path, e.timestamp, e.pose, e.label)

    return gen


# --------------------------------------------------------------------------- #
# video

def _video_frames(path, start, stop, t_start, t_stop, stride, grayscale):
    start = start or 0

    def gen(seq: Sequence) -> Iterator[Frame]:
        cap = cv2.VideoCapture(path)
        if not cap.isOpened():
            raise ValueError(f"{path}: cannot be opened as a video")
        try:
            index = 0
            selected = 0
            while stop is None or index < stop:
                # grab() without retrieve() for frames we do not keep: it
                # advances the decoder but skips the colour conversion.
                if not cap.grab():
                    break
                ts = cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
                if t_stop is not None and ts >= t_stop:
                    break
                if index >= start and _in_time(ts, t_start, None):
                    if selected % stride == 0:
                        ok, img = cap.retrieve()
                        if not ok or img is None or img.size == 0:
                            seq._skip(index, None, "video frame could not be decoded")
                        else:
                            if img.ndim == 3 and grayscale:
                                img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
                            elif img.ndim == 3 and img.shape[2] == 4:
                                img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
                            yield Frame(index, np.ascontiguousarray(img), None, ts, None, None)
                    selected += 1
                index += 1
        finally:
            cap.release()

    return gen


def _open_video(path: str) -> int | None:
    cap = cv2.VideoCapture(path)
    try:
        if not cap.isOpened():
            raise ValueError(
                f"{path}: not a readable video (cv2.VideoCapture cannot open it), nor "
                f"an image ({', '.join(IMAGE_EXTENSIONS)}) or a folder"
            )
        n = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        from .header import too_many_pixels

        big = too_many_pixels(int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        if big:
            raise ValueError(f"{path}: video frames of {big}")
        if not cap.grab():
            raise ValueError(f"{path}: opened as a video but no frame could be read")
    finally:
        cap.release()
    if not math.isfinite(n) or n <= 0:
        return None
    return int(round(n))


# --------------------------------------------------------------------------- #
# arrays

def _array_frames(items: Iterable, start, stop, stride, grayscale):
    start = start or 0

    def gen(seq: Sequence) -> Iterator[Frame]:
        selected = 0
        for index, item in enumerate(items):
            if stop is not None and index >= stop:
                break
            if index < start:
                continue
            keep = selected % stride == 0
            selected += 1
            if not keep:
                continue
            if item is None:
                # A capture loop's failed read; treated like an undecodable frame.
                seq._skip(index, None, "frame is None")
                continue
            if not isinstance(item, np.ndarray):
                raise TypeError(
                    f"array frame {index}: expected a numpy array, got {type(item).__name__}"
                )
            yield Frame(index, _normalise_array(item, index, grayscale), None, None, None, None)

    return gen


# --------------------------------------------------------------------------- #

def _is_pathlike(x) -> bool:
    return isinstance(x, (str, os.PathLike))


def read_sequence(
    source,
    *,
    stride: int = 1,
    start: int | None = None,
    stop: int | None = None,
    t_start: float | None = None,
    t_stop: float | None = None,
    grayscale: bool = False,
    camera: str = "omni_cam",
    topic: str | None = None,
    odometry: str | None = None,
) -> Sequence:
    """Open a sequence of frames for lazy, one-at-a-time reading.

    Parameters
    ----------
    source : path, list of paths, or iterable of arrays
        - a **video** file (anything ``cv2.VideoCapture`` opens);
        - a single image file;
        - a **folder of images** (``.jpg .jpeg .png .bmp .tif .tiff .webp .pgm
          .ppm``, any case; not recursive; dot files ignored), read in natural
          order (``img2`` before ``img10``);
        - a **COLD sequence folder** (``<seq>/omni_cam/``, ``<seq>/std_cam/``,
          optional ``<seq>/localization/places.lst``), or its camera folder
          when the sequence has a ``places.lst``.
          Frames are in timestamp order and carry timestamp, pose and label;
          frames listed in ``places.lst`` but absent are reported as skipped;
        - a **ROS 1 bag** (``.bag``), a **ROS 2 bag** folder (sqlite3 or MCAP
          storage, with ``metadata.yaml``), or an **MCAP** / ``.db3`` file:
          the frames of one ``sensor_msgs/Image`` (mono8, mono16, rgb8, bgr8,
          rgba8, bgra8) or ``sensor_msgs/CompressedImage`` (jpeg, png) topic,
          streamed, with header stamps (seconds) as timestamps; needs
          ``pip install 'hull-census[ros]'`` (see :mod:`hct.io.ros`);
        - an explicit **list or tuple of paths**, read in the given order;
        - a list/tuple/iterable of **numpy arrays** (``uint8``, ``(H, W)``,
          ``(H, W, 1)``, ``(H, W, 3)`` BGR or ``(H, W, 4)`` BGRA), or an array
          stack of shape ``(N, H, W)`` / ``(N, H, W, C)``. ``None`` items are
          skipped like undecodable frames.

        Folders and path lists whose file names are COLD names also get
        timestamps and poses from the names.
    stride : int, default 1
        Keep every ``stride``-th selected frame, starting with the first.
    start, stop : int, optional
        Index range ``[start, stop)`` in source order (before stride), as in
        slicing. Negative values count from the end and need a source of
        known length other than a video.
    t_start, t_stop : float, optional
        Time range ``[t_start, t_stop)`` in seconds, in the source's own clock:
        Unix time for COLD names, seconds from the start for videos, header
        stamps for bags. Raises
        ``ValueError`` for sources without timestamps, or when it selects
        nothing at all on a source whose timestamps are known in advance.
    grayscale : bool, default False
        Yield ``(H, W)`` grey images instead of ``(H, W, 3)`` BGR.
    camera : {"omni_cam", "std_cam"}, default "omni_cam"
        Camera folder of a COLD sequence. Ignored for other sources, and when
        a camera folder itself is given as ``source``.
    topic : str, optional
        Bags only: the image topic. Without it, the bag's only image topic;
        several raise ``ValueError`` listing them with their message counts.
    odometry : str, optional
        Bags only: a ``nav_msgs/Odometry`` or ``geometry_msgs/PoseStamped``
        topic; each frame gets the pose ``(x, y, yaw)`` interpolated at its
        stamp, ``None`` outside the odometry's time span.

    Returns
    -------
    Sequence
        Lazy and re-iterable; see :class:`Sequence` for ``len()`` and
        ``skipped``. Unreadable or corrupt frames (including truncated JPEGs)
        are skipped with a :class:`~hct.io.FrameSkippedWarning`, never raised.

    Raises
    ------
    FileNotFoundError
        The path (or a path of an explicit list) does not exist.
    ValueError
        An empty folder, a file that is neither image nor readable video, bad
        arguments, or a time range on a source without timestamps.

    Examples
    --------
    >>> seq = read_sequence("cold/seq1_cloudy1", stride=5)       # doctest: +SKIP
    >>> [(f.index, f.label) for f in seq][:2]                    # doctest: +SKIP
    [(0, 'CR-A'), (5, 'CR-A')]
    >>> import numpy as np
    >>> seq = read_sequence([np.zeros((4, 4), np.uint8)] * 3, stride=2)
    >>> len(seq), [f.index for f in seq]
    (2, [0, 2])
    """
    stride = _check_int("stride", stride, minimum=1)
    start = _check_int("start", start)
    stop = _check_int("stop", stop)
    t_start = _check_time("t_start", t_start)
    t_stop = _check_time("t_stop", t_stop)
    grayscale = bool(grayscale)
    if camera not in cold.CAMERAS:
        raise ValueError(f"camera must be one of {cold.CAMERAS}, got {camera!r}")
    timed = t_start is not None or t_stop is not None

    if _is_pathlike(source):
        path = os.fspath(source)
        if not os.path.exists(path):
            raise FileNotFoundError(
                f"{path}: no such file or folder (expected a video, an image, a "
                "folder of images, a COLD sequence folder or a ROS bag)"
            )
        check_input(path)
        # Imported here: hct.io.ros builds on this module (and needs rosbags only to open a bag).
        from . import ros

        if ros.is_bag(path):
            return ros.read_bag(path, topic=topic, odometry=odometry, stride=stride, start=start,
                                stop=stop, t_start=t_start, t_stop=t_stop, grayscale=grayscale)
    if topic is not None or odometry is not None:
        what = os.fspath(source) if _is_pathlike(source) else "this source"
        raise ValueError(f"--topic and --odom (Python: topic=, odometry=) select topics of a ROS bag or MCAP "
                         f"file; {what} is not one")

    if _is_pathlike(source):
        if os.path.isdir(path):
            seq_dir = None
            if cold.is_cold_sequence(path):
                seq_dir = path
            elif os.path.basename(os.path.normpath(path)) in cold.CAMERAS and os.path.isfile(
                os.path.join(os.path.dirname(os.path.normpath(path)), cold.PLACES_FILE)
            ):
                # The camera folder itself was given: still use its labels.
                seq_dir = os.path.dirname(os.path.normpath(path))
                camera = os.path.basename(os.path.normpath(path))
            if seq_dir is not None:
                entries, cam = _cold_entries(seq_dir, camera)
                sel = _select_entries(entries, start, stop, t_start, t_stop, stride, path)
                return Sequence("cold", path, _file_frames(sel, grayscale), len(sel), cam)
            if os.path.isfile(os.path.join(path, cold.PLACES_FILE)):
                raise ValueError(
                    f"{path}: COLD sequence folder without an omni_cam/ or std_cam/ image "
                    "folder (the labels alone come without images)"
                )
            entries = _folder_entries(path)
            if not entries:
                hint = ros.folder_hint(path)
                raise ValueError(
                    f"{path}: no images found (expected files ending in "
                    f"{', '.join(IMAGE_EXTENSIONS)}, any case"
                    + (f"); {hint}" if hint else ", or a ROS 2 bag with metadata.yaml)")
                )
            sel = _select_entries(entries, start, stop, t_start, t_stop, stride, path)
            return Sequence("folder", path, _file_frames(sel, grayscale), len(sel))
        if _is_image_name(path):
            entries = _plain_entries([path])
            sel = _select_entries(entries, start, stop, t_start, t_stop, stride, path)
            return Sequence("paths", path, _file_frames(sel, grayscale), len(sel))
        count = _open_video(path)
        if (start is not None and start < 0) or (stop is not None and stop < 0):
            raise ValueError("negative start/stop are not supported for videos "
                             "(their frame count is only approximate)")
        length = None
        if count is not None and not timed:
            length = len(range(start or 0, count if stop is None else min(stop, count), stride))
        gen = _video_frames(path, start, stop, t_start, t_stop, stride, grayscale)
        return Sequence("video", path, gen, length)

    if isinstance(source, np.ndarray):
        if source.ndim not in (3, 4) or (source.ndim == 3 and source.shape[-1] in (3, 4)):
            raise ValueError(
                f"an array source must be a stack (N, H, W) or (N, H, W, C), got shape "
                f"{source.shape}; wrap a single image in a list: [image]"
            )
        source = list(source)

    if isinstance(source, (list, tuple)):
        if not source:
            raise ValueError("empty list of frames (expected paths or numpy arrays)")
        if all(_is_pathlike(p) for p in source):
            paths = [os.fspath(p) for p in source]
            missing = [p for p in paths if not os.path.exists(p)]
            if missing:
                more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
                raise FileNotFoundError(f"{missing[0]}: no such file{more} (expected an image)")
            for p in paths:
                check_input(p)
            entries = _plain_entries(paths)
            sel = _select_entries(entries, start, stop, t_start, t_stop, stride, "the path list")
            return Sequence("paths", None, _file_frames(sel, grayscale), len(sel))
        if any(_is_pathlike(p) for p in source):
            raise TypeError("a list source must hold only paths or only numpy arrays")
        if timed:
            raise ValueError("t_start/t_stop need timestamps; arrays have none")
        n = len(source)
        rng = range(n)[start:stop:stride]
        items = source
        if start is not None and start < 0 or stop is not None and stop < 0:
            s, e, _ = slice(start, stop).indices(n)
            start, stop = s, e
        return Sequence("arrays", None, _array_frames(items, start, stop, stride, grayscale), len(rng))

    if isinstance(source, Iterable) and not isinstance(source, (bytes, bytearray, dict)):
        if timed:
            raise ValueError("t_start/t_stop need timestamps; arrays have none")
        if (start is not None and start < 0) or (stop is not None and stop < 0):
            raise ValueError("negative start/stop need a source of known length")
        return Sequence("arrays", None, _array_frames(source, start, stop, stride, grayscale), None)

    raise TypeError(
        f"unsupported source {type(source).__name__}: expected a path, a list of paths "
        "or an iterable of numpy arrays"
    )
