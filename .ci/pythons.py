"""Prints the oldest and the newest CPython on this machine that the project supports.

Usage: python3 pythons.py   ->  one line "VERSION PATH" for the oldest, one for the
newest (one line only when the machine has a single usable version).

Supported: `requires-python` in pyproject.toml (a lower bound), GIL builds only (the
wheel is abi3, which free-threaded builds cannot load). Usable: runs and has venv with
ensurepip (Debian's python3.X needs python3.X-venv for that). Looked for: python3.N on
PATH and the interpreters of pyenv (PYENV_ROOT, default ~/.pyenv), which is where this
project's machines keep Python versions other than the system's.
"""

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

root = Path(__file__).resolve().parent.parent
spec = tomllib.loads((root / "pyproject.toml").read_text())["project"]["requires-python"]
m = re.fullmatch(r"\s*>=\s*(\d+)\.(\d+)\s*", spec)
if not m:
    sys.exit(f"pythons.py understands requires-python '>=X.Y' only, not {spec!r}")
minimum = (int(m.group(1)), int(m.group(2)))

candidates = [shutil.which(f"python3.{n}") for n in range(minimum[1], 30)] + [sys.executable]
pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
candidates += sorted(str(p) for p in pyenv.glob("3.*/bin/python3"))

PROBE = (
    "import sys, sysconfig, venv, ensurepip; "
    "print(*sys.version_info[:3], int(bool(sysconfig.get_config_var('Py_GIL_DISABLED'))))"
)
found = {}
for exe in candidates:
    if not exe:
        continue
    try:
        r = subprocess.run([exe, "-c", PROBE], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        continue
    if r.returncode != 0:  # e.g. a pyenv shim of a version not selected, or no ensurepip
        continue
    major, minor, micro, free_threaded = map(int, r.stdout.split())
    if (major, minor) >= minimum and not free_threaded:
        found.setdefault((major, minor), (f"{major}.{minor}.{micro}", exe))

if not found:
    sys.exit(f"no usable Python {spec} found")
keys = sorted(found)
for key in dict.fromkeys([keys[0], keys[-1]]):
    print(*found[key])
print(f"Pythons {spec} found: {', '.join(found[k][0] for k in keys)}", file=sys.stderr)
