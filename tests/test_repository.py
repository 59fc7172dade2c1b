"""The repository itself: no absolute path of one machine in any tracked file."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# A machine's folders: /work/<x>, /home/<user>/<x>, /Users/<user>/<x>, /root/<x>
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(?:work|home|Users|root)/[\w.-]+")
SKIP_DIRS = {".git", "target", "node_modules", "__pycache__", ".pytest_cache", ".hypothesis"}


def _files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        return [ROOT / p for p in out.decode("utf-8", "surrogateescape").split("\0") if p]
    except (OSError, subprocess.CalledProcessError):  # an sdist: no git
        return [p for p in ROOT.rglob("*") if p.is_file() and not SKIP_DIRS & set(p.relative_to(ROOT).parts)]


def test_no_absolute_path_of_a_machine():
    hits = []
    for path in _files():
        if not path.is_file() or path.suffix in (".so", ".png", ".jpg", ".hctmap", ".whl"):
            continue
        data = path.read_bytes()
        if b"\0" in data[:4096]:  # binary
            continue
        for n, line in enumerate(data.decode("utf-8", "replace").splitlines(), 1):
            if MACHINE_PATH.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:120]}")
    assert not hits, "absolute paths of one machine:\n" + "\n".join(hits)


def test_the_pattern_finds_what_it_should():
    assert MACHINE_PATH.search("data in " + "/wo" + "rk/shared/data")
    assert MACHINE_PATH.search("/ho" + "me/alice/x.png")
    assert not MACHINE_PATH.search("../shared/data and ~/x and /tmp/y")
