"""The ``hct`` command: encode images, build and use topological maps, draw and plot.

Run ``hct --help`` or ``hct COMMAND --help``. Every command can also be run
in-process, which is how the tests drive it:

>>> from hct.cli import main
>>> main(["encode", "--help"])            # doctest: +SKIP
0

Exit status: 0 on success, 2 for usage and input errors (bad options, missing or
unreadable files, corrupt maps, unavailable detectors), 1 for unexpected internal
errors, 130 when interrupted. Errors are one line on stderr, ``hct: error: ...``;
``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
import warnings

from .common import CLIError

__all__ = ["CLIError", "build_parser", "main"]

PROG = "hct"


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and no SystemExit on errors."""

    def error(self, message):  # noqa: D401 - argparse API
        # argparse prints the whole usage block; one line pointing at --help is
        # easier to read in scripts and logs.
        raise CLIError(f"{message} (see '{self.prog} --help')")


def _formatter(prog):
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=32, width=100)


def _common() -> argparse.ArgumentParser:
    # default=SUPPRESS so that a flag given before the command is not reset by the
    # subparser's default.
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the Python traceback on errors")
    p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no progress bar and no summary on stderr")
    return p


def _doc(text: str) -> str:
    return textwrap.dedent(text).strip("\n")


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of the ``hct`` command (all subcommands).

    Examples
    --------
    >>> p = build_parser()
    >>> p.parse_args(["encode", "a.png", "--layers", "all"]).layers
    'all'
    """
    from .verbs import COMMANDS

    common = _common()
    parser = _Parser(
        prog=PROG,
        formatter_class=_formatter,
        description=_doc("""
            Visual place recognition with binary census scene codes: each image becomes a code of
            a few hundred bits (one per pair of neighbouring cells of the image: a mirror ring,
            a panorama or an ordinary camera's grid), compared by Hamming distance. From a robot's
            video or images hct builds a topological map (a node per scene), recognises the
            node of every frame of a later run, and archives and searches many runs. The
            paper's Hull Census Transform (the bits of the convex-hull layers of an image's
            keypoints) is kept as --code hull.
            """),
        epilog=_doc("""
            typical session:
              hct encode frame.png                      # print the code of one image
              hct show frame.png -o cells.png           # draw its cells and bits
              hct map run1/                             # build a map from a sequence -> run1.hctmap
              hct info run1.hctmap                      # what the map holds
              hct localize run1.hctmap run2/ -o run2.csv
              hct plot run1.hctmap run2.csv -o map.png
              hct demo -o demo/                         # everything on synthetic data
              hct archive run1/ run2/ -o archive/       # many runs -> a Parquet archive of codes (Dask)
              hct search archive/ query.jpg -k 5        # the archive's frames nearest to a query

            INPUT (map, localize) is a video file, a folder of images, a COLD sequence
            folder (<seq>/omni_cam + localization/places.lst), a ROS 1/ROS 2 bag or MCAP file
            (--topic, --odom; 'hct info BAG' lists its topics) or image paths; several
            INPUTs are read in order as one run. A camera without a mirror: --code grid.
            """),
    )
    parser.add_argument("--debug", action="store_true", default=False, help="show the Python traceback on errors")
    parser.add_argument("-q", "--quiet", action="store_true", default=False,
                        help="no progress bar and no summary on stderr")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    sub.required = True
    for _name, module_fn in COMMANDS:
        module_fn(sub, common, _formatter)
    return parser


def _version() -> str:
    try:
        import hct

        return hct.__version__
    except Exception:  # the version line must never break --help
        return "unknown"


def _expected_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean "bad input", reported in one line with exit status 2."""
    errs: list[type[BaseException]] = [CLIError, ValueError, OSError, UnicodeError]
    import importlib

    for mod, name in (
        ("hct", "CodeDecodeError"),
        ("hct", "DetectorUnavailableError"),
        ("hct", "MapFileError"),
        ("hct", "SettingsMismatchError"),
        ("hct.mapfile", "MapFileError"),
        ("hct.pipeline", "SettingsMismatchError"),
        ("hct.features", "DetectorUnavailableError"),
        ("hct._extras", "MissingExtraError"),
    ):
        try:
            cls = getattr(importlib.import_module(mod), name, None)
        except Exception:  # a module not written yet, or broken: nothing to catch from it
            cls = None
        if isinstance(cls, type) and issubclass(cls, BaseException):
            errs.append(cls)
    return tuple(errs)


def _one_line(exc: BaseException) -> str:
    msg = " ".join(str(exc).split()) or type(exc).__name__
    # FileNotFoundError from open() says "[Errno 2] No such file or directory: 'x'".
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        msg = f"{exc.filename}: {exc.strerror}"
    return msg


def _show_warning(message, category, filename, lineno, file=None, line=None):
    # Library warnings (skipped frames, flat strengths) as one line each, without
    # the source line Python prints by default.
    print(f"{PROG}: warning: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the ``hct`` command line; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success, 2 for usage or input errors, 1 for internal errors, 130 on
        Ctrl-C.

    Examples
    --------
    >>> main(["encode", "/no/such/image.png"])   # doctest: +SKIP
    hct: error: /no/such/image.png: no such file
    2
    """
    args_list = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in args_list
    old_show = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        try:
            parser = build_parser()
            args = parser.parse_args(args_list)
        except SystemExit as e:  # --help and --version
            return int(e.code or 0) if not isinstance(e.code, str) else 2
        debug = args.debug
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `hct localize ... | head`: the reader left, which is not an error.
        # Point stdout at /dev/null so the interpreter's final flush stays quiet.
        try:
            import os

            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 0
    except Exception as exc:
        if debug:
            raise
        if isinstance(exc, _expected_errors()):
            print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        print(f"{PROG}: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(run with --debug for the traceback)", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = old_show
