"""The generic (no AVX2/POPCNT) kernels give exactly the fast kernels' results.

The core chooses its kernels once per process (rust/core/src/cpu.rs), so each side runs
in its own subprocess: tests/dispatch_probe.py prints every result as JSON, once with
``HCT_FORCE_SCALAR=1`` and once without. On a CPU without AVX2 both runs take the generic
path and the comparison is trivially true; ``test_cpu_has_the_fast_path`` says so.
New code kinds are covered by adding them to ``KINDS`` in the probe.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PROBE = Path(__file__).with_name("dispatch_probe.py")


def run_probe(seed: int, *, force_scalar: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "HCT_FORCE_SCALAR"}
    if force_scalar:
        env["HCT_FORCE_SCALAR"] = "1"
    r = subprocess.run(
        [sys.executable, str(PROBE), "--seed", str(seed)], env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, f"probe failed (HCT_FORCE_SCALAR={env.get('HCT_FORCE_SCALAR')}):\n{r.stderr}"
    return json.loads(r.stdout)


def first_difference(a, b, path: str = "") -> str | None:
    """Where two JSON values first differ, e.g. ``distance[3][17]: 5 != 6``."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return f"{path or '.'}: keys {sorted(a)} != {sorted(b)}"
        return next((d for k in a if (d := first_difference(a[k], b[k], f"{path}.{k}")) is not None), None)
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        return next((d for i, (x, y) in enumerate(zip(a, b)) if (d := first_difference(x, y, f"{path}[{i}]")) is not None), None)
    return None if a == b else f"{path}: {a!r} != {b!r}"


@pytest.fixture(scope="module", params=[0, 1])
def both(request):
    seed = request.param
    return run_probe(seed, force_scalar=False), run_probe(seed, force_scalar=True)


def test_scalar_and_fast_paths_agree(both):
    fast, scalar = both
    assert fast["kinds"], "the probe computed nothing"
    diff = first_difference(fast["kinds"], scalar["kinds"])
    assert diff is None, f"AVX2 and HCT_FORCE_SCALAR=1 results differ at {diff}"


def test_probe_is_not_trivial(both):
    """The hull inputs span every representation and the results are not degenerate."""
    hull = both[0]["kinds"]["hull"]
    lengths = {len(layer) for code in hull["bits"] for layer in code}
    assert min(lengths) == 0 and max(lengths) > 128 and lengths & {63, 64, 65}
    flat = [d for row in hull["distance"] for d in row]
    assert 0 in flat and max(flat) > 50
    # Near copies give small non-zero distances, where the kernels stop early.
    assert any(0 < d <= 3 for d in flat)
    assert any(0 < d <= 3 for row in hull["search_short_k7"]["distances"] for d in row)


def test_cpu_has_the_fast_path():
    """Reports whether the comparison above exercised two different paths here."""
    try:
        flags = next(
            (line.split(":", 1)[1].split() for line in open("/proc/cpuinfo") if line.startswith("flags")), []
        )
    except OSError:
        pytest.skip("no /proc/cpuinfo")
    if not {"avx2", "popcnt"} <= set(flags):
        pytest.skip("this CPU has no AVX2+POPCNT: both runs took the generic path")
