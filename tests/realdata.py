"""The real data for the tests: found as ``hct eval`` finds it (``$HCT_DATA_DIR``, else
``../shared/data`` beside the checkout), and one rule when it is missing: skip, except
in CI (``CI=true``), where a missing data set is a failure, so CI never passes by
skipping."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hct._datadir import default_data_dir

#: The data folder; where it is expected when there is none, so that paths built
#: from it at import time stay paths (that do not exist).
DATA = default_data_dir() or Path(__file__).resolve().parents[2] / "shared" / "data"


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def needs(*parts: str):
    """Mark a test (or, as ``pytestmark``, a module) as needing ``DATA/parts``."""
    return pytest.mark.realdata(*parts)


def require(*parts: str) -> Path:
    """``DATA/parts``; skips the test when missing (fails it in CI)."""
    path = DATA.joinpath(*parts)
    if not path.exists():
        msg = (f"real data not found: {path} (set HCT_DATA_DIR, or put the data in "
               "../shared/data beside the checkout)")
        if in_ci():
            pytest.fail(msg + "; CI=true, so this is a failure", pytrace=False)
        pytest.skip(msg)
    return path
