"""Checks a built wheel: its platform tag (by auditwheel), its contents and its size.

Usage: python check_wheel.py WHEEL [MAX_GLIBC]   (MAX_GLIBC default 2.17 = manylinux2014)

- `auditwheel show` must find the wheel consistent with manylinux_X_Y for X.Y no later
  than MAX_GLIBC, and the file name must claim manylinux_2_17 (what pip matches on);
- the wheel holds only the package (no tests, no data) and its extension module has no
  debug sections and no symbol table;
- prints the wheel's size and fails when it exceeds 2 MB.
Needs auditwheel (which brings pyelftools).
"""

import io
import re
import subprocess
import sys
import zipfile
from pathlib import Path

from elftools.elf.elffile import ELFFile

MAX_BYTES = 2_000_000

wheel = Path(sys.argv[1])
max_glibc = tuple(int(x) for x in (sys.argv[2] if len(sys.argv) > 2 else "2.17").split("."))
failures = []

show = subprocess.run(["auditwheel", "show", str(wheel)], capture_output=True, text=True)
print(show.stdout.strip() or show.stderr.strip())
if show.returncode != 0:
    sys.exit(f"auditwheel show failed: {show.stderr.strip()}")
m = re.search(r'following platform tag:\s*"([^"]+)"', show.stdout)
if not m:
    sys.exit("auditwheel show named no platform tag")
seen = m.group(1)
g = re.fullmatch(r"manylinux_(\d+)_(\d+)_x86_64", seen)
if not g or (int(g.group(1)), int(g.group(2))) > max_glibc:
    failures.append(f"auditwheel: consistent with {seen}, need manylinux_{max_glibc[0]}_{max_glibc[1]} or older")
platform_tags = wheel.name.removesuffix(".whl").split("-")[-1].split(".")
if f"manylinux_{max_glibc[0]}_{max_glibc[1]}_x86_64" not in platform_tags:
    failures.append(f"file name claims {platform_tags}, not manylinux_{max_glibc[0]}_{max_glibc[1]}_x86_64")

with zipfile.ZipFile(wheel) as z:
    names = z.namelist()
    stray = [n for n in names if not (n.startswith("hct/") or ".dist-info/" in n)]
    stray += [n for n in names if re.search(r"\.(jpe?g|png|npy|csv|hctmap|mp4|avi)$", n, re.I)]
    if stray:
        failures.append(f"files outside the package or data files: {stray[:10]}")
    modules = [n for n in names if n.endswith(".so")]
    if len(modules) != 1:
        failures.append(f"expected one extension module, found {modules}")
    for n in modules:
        raw = z.read(n)
        sections = [s.name for s in ELFFile(io.BytesIO(raw)).iter_sections()]
        debug = [s for s in sections if s.startswith((".debug", ".zdebug")) or s == ".symtab"]
        if debug:
            failures.append(f"{n} is not stripped: {debug}")
        print(f"{n}: {len(raw):,} bytes uncompressed")

size = wheel.stat().st_size
print(f"wheel size: {size:,} bytes ({size / 1e6:.2f} MB): {wheel.name}")
if size > MAX_BYTES:
    failures.append(f"wheel is {size:,} bytes, more than {MAX_BYTES:,}")

if failures:
    sys.exit("wheel check failed:\n  " + "\n  ".join(failures))
print("wheel check ok")
